// The HTTP server of `ha2g serve` (see server.h): routes, limits, authentication, jobs and streaming.
#include "serve/server.h"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "app/pipeline.h"
#include "app/words.h"
#include "audio/audio.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/runtime.h"
#include "ha2g/version.h"
#include "media/audio_input.h"
#include "render/motion.h"
#include "serve/assets.h"
#include "serve/metrics.h"
#include "serve/request.h"
#include "serve/results.h"
#include "serve/work_queue.h"
#include "text/tts.h"
#include "text/words.h"

namespace ha2g::serve {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using httplib::Request;
using httplib::Response;

namespace {

// cpp-httplib compresses bodies of exactly "application/json", "application/javascript" and text/* types
// when the client accepts it, with Brotli at its slowest setting (seconds of CPU per MB; browsers always
// ask). These types (charset given) and octet-stream downloads are sent as they are.
constexpr const char* kJson = "application/json; charset=utf-8";

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void send_json(Response& res, int status, const nlohmann::json& j) {
  res.status = status;
  res.set_content(j.dump() + "\n", kJson);
}

void send_error(Response& res, int status, const std::string& msg) { send_json(res, status, {{"error", msg}}); }

bool is_api(const std::string& path) { return path.rfind("/v1/", 0) == 0 || path == "/metrics"; }

// Length-independent comparison, so the token cannot be guessed byte by byte from response times.
bool same_secret(const std::string& a, const std::string& b) {
  unsigned char d = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i % std::max<size_t>(1, b.size())]);
  return d == 0;
}

// Thrown from the frame callback when the client of a stream has gone away: unwinds the generation.
struct Cancelled {};

thread_local Clock::time_point tl_request_start;

// The upload's audio as `generate` reads it (any audio or video file, media/), with the limits checked from
// the header before decoding and again while decoding (a header may lie): 415 not readable as speech,
// 413 too long, 422 damaged or otherwise unusable. Messages leave out the server's temporary file name.
std::vector<float> decode_upload(const std::string& path, const std::string& resampler, double max_seconds) {
  media::AudioInput in;
  in.path = path;
  in.read.limits.max_seconds = max_seconds;
  in.read.limits.duration_option = "--max-seconds";
  in.read.resampler = parse_resampler(resampler, "resampler");
  auto refused = [](const AudioLimitError& e) { return HttpError(e.too_long() ? 413 : 422, "audio: " + e.detail()); };
  std::unique_ptr<AudioReader> reader;
  try {
    reader = media::open_audio_input(in);
  } catch (const AudioLimitError& e) {
    throw refused(e);
  } catch (const Error& e) {
    throw HttpError(415, "the upload is not audio or video this server can read: " + e.detail());
  }
  try {
    return reader->read_all();
  } catch (const AudioLimitError& e) {
    throw refused(e);
  } catch (const Error& e) {
    throw HttpError(422, "audio: " + e.detail());
  }
}

nlohmann::json words_json(const std::vector<Word>& words) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& w : words) a.push_back({{"word", w.word}, {"start", w.start}, {"end", w.end}});
  return a;
}

const char* content_type_of(const std::string& name) {
  auto ext = name.substr(name.find_last_of('.') + 1);
  if (ext == "json") return kJson;
  if (ext == "mp4") return "video/mp4";
  if (ext == "wav") return "audio/wav";
  return "application/octet-stream";  // npy, bvh
}

// Streams a file from disk; the open handle keeps it readable even if the result is evicted meanwhile.
// `keep` lives until the body is written (the provider owns it): httplib stops running content providers
// once the server is stopped, so a shutdown drain must wait for this body, not only for the handler.
void send_file(Response& res, const std::string& path, const std::string& name, std::shared_ptr<void> keep) {
  auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (!*in || ec) return send_error(res, 404, "no file " + name);
  res.status = 200;
  res.set_header("Content-Disposition", "attachment; filename=\"" + name + "\"");
  if (size == 0) return res.set_content("", content_type_of(name));
  res.set_content_provider(size_t(size), content_type_of(name), [in, keep](size_t offset, size_t length, httplib::DataSink& sink) {
    std::vector<char> buf(std::min<size_t>(length, size_t(1) << 16));
    in->seekg(std::streamoff(offset));
    in->read(buf.data(), std::streamsize(buf.size()));
    const auto got = in->gcount();
    return got > 0 && sink.write(buf.data(), size_t(got));
  });
}

std::string base64(const std::string& bytes) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16 | uint32_t(uint8_t(bytes[i + 1])) << 8 | uint8_t(bytes[i + 2]);
    for (int k = 18; k >= 0; k -= 6) out += t[(v >> k) & 63];
  }
  if (i < bytes.size()) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    out += t[(v >> 18) & 63];
    out += t[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? t[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// The model as clients need it: config, sizes, skeleton (joints, bones, levels, rest pose), speakers.
nlohmann::json describe_model(const PipelineModel& pm, int64_t max_upload_mb, double max_seconds) {
  const ModelConfig& cfg = pm.config();
  const Skeleton& sk = config_skeleton(cfg);
  const int64_t n_params = pm.n_parameters();
  std::error_code ec;
  const auto bytes = fs::file_size(pm.path, ec);
  nlohmann::json bones = nlohmann::json::array();
  for (const auto& b : sk.bones) bones.push_back({b.parent, b.child, b.length});
  Motion rest = motion_from_normalized(torch::zeros({1, sk.pose_dim()}), sk, double(cfg.motion_resampling_framerate));
  std::ostringstream rest_json;
  write_json_array(rest_json, rest.keypoints[0]);
  const int64_t stride = cfg.n_poses - cfg.n_pre_poses;
  return {{"name", cfg.name},
          {"file", fs::path(pm.path).filename().string()},
          {"file_bytes", ec ? 0 : uint64_t(bytes)},
          {"hint", pm.info().hint},
          {"method", method_name(cfg.model)},
          {"dataset", cfg.dataset},
          {"parameters", n_params},
          {"device", pm.device},
          {"fps", cfg.motion_resampling_framerate},
          {"chunk", {{"frames", cfg.n_poses},
                     {"stride_frames", stride},
                     {"stride_seconds", double(stride) / double(cfg.motion_resampling_framerate)},
                     {"blend_frames", cfg.n_pre_poses}}},
          {"skeleton", {{"name", sk.name},
                        {"n_joints", sk.n_joints},
                        {"joint_names", sk.joint_names},
                        {"bones", bones},
                        {"levels", sk.level_bones},
                        {"rest_pose", nlohmann::json::parse(rest_json.str())}}},
          {"n_speakers", cfg.n_speakers},
          {"speakers", pm.info().speakers},
          {"vocabulary_size", pm.info().words.size()},
          {"formats", {"json", "npy", "bvh", "mp4"}},
          {"limits", {{"max_upload_mb", max_upload_mb}, {"max_seconds", max_seconds}}},
          {"config", config_to_json(cfg)}};
}

// gestures.mp4 of a finished result, made from its gestures.json and audio as run_pipeline would.
void render_result_video(const std::string& dir) {
  Motion m = load_motion(dir + "/gestures.json");
  std::error_code ec;
  const std::string wav = fs::exists(dir + "/speech.wav", ec) ? dir + "/speech.wav" : dir + "/audio.wav";
  Audio a = load_audio(wav);
  PipelineOptions po;
  po.progress = false;
  write_pipeline_output("mp4", dir, m, downmix_mean(a), po);
}

}  // namespace

// One generation request from the HTTP handler's point of view: input, progress messages, outcome.
struct Job {
  // input
  std::shared_ptr<Result> result;
  GenParams params;
  std::string upload_path, upload_name, words_text, words_name;  // /v1/gestures
  bool say = false;                                              // /v1/say
  Clock::time_point t0 = Clock::now();

  // progress and outcome (guarded by m)
  std::mutex m;
  std::condition_variable cv;
  std::deque<std::string> messages;  // stream messages not yet sent
  bool started = false;              // the first frames exist: a stream may begin
  bool finished = false;
  bool cancelled = false;            // the client left: stop at the next chunk
  int status = 200;
  std::string error;
  nlohmann::ordered_json done;       // the "done" message
  std::string audio_url;
  std::vector<Word> words;           // the words the model sees, with their times (say: spoken)

  void push(std::string msg, bool start = false) {
    std::lock_guard<std::mutex> lk(m);
    messages.push_back(std::move(msg));
    if (start) started = true;
    cv.notify_all();
  }
  void finish(int st, std::string err = {}) {
    std::lock_guard<std::mutex> lk(m);
    status = st;
    error = std::move(err);
    finished = true;
    cv.notify_all();
  }
  bool is_cancelled() {
    std::lock_guard<std::mutex> lk(m);
    return cancelled;
  }
  void cancel() {
    std::lock_guard<std::mutex> lk(m);
    cancelled = true;
  }
};

struct GestureServer::Impl {
  ServeOptions opt;
  PipelineModel model;
  nlohmann::json model_json;
  const Skeleton* skeleton = nullptr;
  Assets assets;
  std::unique_ptr<ResultStore> store;
  std::unique_ptr<WorkQueue> queue;
  Metrics metrics;
  httplib::Server http;
  int port = -1;
  Clock::time_point started_at = Clock::now();
  std::mt19937_64 seed_rng{std::random_device{}()};
  std::mutex seed_m;

  // In-flight API requests (a stream counts until its last byte) and the drain on shutdown.
  std::mutex drain_m;
  std::condition_variable drain_cv;
  int in_flight = 0;
  std::atomic<int> streams{0};
  std::atomic<bool> draining{false};
  std::once_flag stop_once;

  struct InFlight {
    Impl* s;
    explicit InFlight(Impl* i) : s(i) {
      std::lock_guard<std::mutex> lk(s->drain_m);
      ++s->in_flight;
    }
    ~InFlight() {
      std::lock_guard<std::mutex> lk(s->drain_m);
      --s->in_flight;
      s->drain_cv.notify_all();
    }
  };

  uint64_t new_seed() {
    std::lock_guard<std::mutex> lk(seed_m);
    return seed_rng() >> 11;  // < 2^53: exact for JSON readers that hold numbers as doubles (JavaScript)
  }

  void setup_routes();
  void handle_gestures(const Request& req, Response& res, const httplib::ContentReader& reader);
  void handle_say(const Request& req, Response& res, const httplib::ContentReader& reader);
  void handle_result_file(const Request& req, Response& res);
  void start_job(const std::shared_ptr<Job>& job, const Request& req, Response& res);
  void run_job(const std::shared_ptr<Job>& job);
  std::string frames_message(const Job& job, const FrameBlock& b) const;
  nlohmann::ordered_json start_message(const Job& job, const FrameBlock& b) const;
  std::string encode(const Job& job, const std::string& type, const std::string& json) const;
  Gauges gauges() const;
};

// ---- jobs ------------------------------------------------------------------------------------------

std::string GestureServer::Impl::encode(const Job& job, const std::string& type, const std::string& json) const {
  if (job.params.stream == StreamMode::sse) return "event: " + type + "\ndata: " + json + "\n\n";
  return json + "\n";
}

nlohmann::ordered_json GestureServer::Impl::start_message(const Job& job, const FrameBlock& b) const {
  nlohmann::ordered_json j = {{"type", "start"},
                      {"id", job.result->id},
                      {"fps", model.config().motion_resampling_framerate},
                      {"n_frames", b.total_frames},
                      {"n_chunks", b.n_chunks},
                      {"speaker", b.speaker},
                      {"seed", job.params.seed},
                      {"skeleton", skeleton->name},
                      {"audio", {{"url", job.audio_url}}}};
  if (job.say || !job.words.empty()) j["words"] = words_json(job.words);
  return j;
}

std::string GestureServer::Impl::frames_message(const Job& job, const FrameBlock& b) const {
  Motion m = motion_from_normalized(b.normalized, *skeleton, double(model.config().motion_resampling_framerate),
                                    parse_bone_lengths(job.params.bone_lengths));
  std::ostringstream os;
  os << "{\"type\":\"frames\",\"chunk\":" << b.chunk << ",\"n_chunks\":" << b.n_chunks << ",\"start\":" << b.first
     << ",\"n\":" << b.normalized.size(0) << ",\"keypoints\":";
  write_json_array(os, m.keypoints);
  os << '}';
  return os.str();
}

void GestureServer::Impl::run_job(const std::shared_ptr<Job>& job) {
  const auto t_start = Clock::now();
  Result& r = *job->result;
  try {
    if (job->is_cancelled()) throw Cancelled{};
    const GenParams& p = job->params;
    std::vector<float> samples;
    ResolvedWords words;
    nlohmann::json audio_info;
    if (job->say) {
      SpeechOptions so;
      so.voice = p.voice;
      so.rate_wpm = p.rate;
      SpokenText s;
      try {
        s = speak_for_pipeline(p.text, so);
      } catch (const Error& e) {
        throw HttpError(400, "say: " + e.detail());
      }
      if (s.speech.duration_s() > opt.max_seconds)
        throw HttpError(413, "the speech is " + fmt_seconds(s.speech.duration_s()) +
                                 " long; this server takes at most " + fmt_seconds(opt.max_seconds) + " (--max-seconds)");
      write_wav(r.dir + "/speech.wav", s.speech.samples, s.speech.sample_rate);
      samples = std::move(s.speech.samples);
      words = known_words(s.speech.words, "tts");
      audio_info = {{"file", "speech.wav"}, {"text", p.text}, {"voice", p.voice}};
    } else {
      samples = decode_upload(job->upload_path, p.resampler, opt.max_seconds);
      std::error_code ec;
      fs::remove(job->upload_path, ec);  // the decoded copy below is what the result keeps
      write_wav(r.dir + "/audio.wav", samples, 16000, WavEncoding::kFloat32);
      audio_info = {{"file", job->upload_name}, {"resampler", p.resampler}};
      if (!job->words_name.empty()) audio_info["words_file"] = job->words_name;
      // The CLI's rules: word timings as given, else the transcript aligned, else recognized (asr=false: none).
      WordsRequest wr;
      wr.words_text = job->words_text;
      if (!job->words_name.empty()) wr.words_name = "words (" + job->words_name + ")";
      wr.transcript = p.transcript;
      wr.transcript_is_text = true;  // a client's text is never opened as a server path
      wr.asr = p.asr;
      wr.asr_options = opt.asr;
      wr.progress = false;
      try {
        words = resolve_words(samples, wr);
      } catch (const Error& e) {
        // Bad word timings are a bad request; a transcript or speech that cannot be aligned/recognized is
        // well-formed input the server cannot process.
        throw HttpError(wr.words_text.empty() ? 422 : 400, api_message(e));
      }
      if (job->is_cancelled()) throw Cancelled{};
    }

    {
      std::lock_guard<std::mutex> lk(job->m);
      job->words = words.words;
    }
    PipelineOptions po;
    po.out_dir = r.dir;
    po.device = opt.device;
    po.speaker = p.speaker;
    po.seed = p.seed;
    po.trim_to_audio = p.trim;
    po.bone_lengths = parse_bone_lengths(p.bone_lengths);
    po.formats = {"json", "npy", "bvh"};
    if (p.format == "mp4") po.formats.push_back("mp4");
    po.progress = false;
    po.words_info = words.info();

    FrameCallback on_frames;
    if (p.stream != StreamMode::none) {
      on_frames = [&](const FrameBlock& b) {
        if (job->is_cancelled()) throw Cancelled{};
        bool first = false;
        {
          std::lock_guard<std::mutex> lk(job->m);
          first = !job->started;
        }
        if (first) {
          job->push(encode(*job, "start", start_message(*job, b).dump()));
          metrics.first_frames(since(job->t0));
        }
        job->push(encode(*job, "frames", frames_message(*job, b)), true);
      };
    }
    PipelineReport rep = run_pipeline(model, samples, words.words, audio_info, po, on_frames);
    if (job->is_cancelled()) throw Cancelled{};
    if (words.source != "none") write_words_json(r.dir, words);

    const std::string base = "/v1/results/" + r.id + "/";
    nlohmann::ordered_json downloads = {{"json", base + "gestures.json"},
                                {"npy", base + "gestures.npy"},
                                {"bvh", base + "gestures.bvh"},
                                {"mp4", base + "gestures.mp4"},
                                {"audio", job->audio_url}};
    if (words.source != "none") downloads["words"] = base + "words.json";
    const double compute = since(t_start);
    nlohmann::ordered_json done = {{"type", "done"},
                           {"id", r.id},
                           {"n_frames", rep.result.n_frames},
                           {"fps", model.config().motion_resampling_framerate},
                           {"audio_seconds", rep.result.audio_seconds},
                           {"generate_seconds", rep.result.compute_seconds},
                           {"compute_seconds", compute},
                           {"queue_seconds", std::chrono::duration<double>(t_start - job->t0).count()},
                           {"realtime_factor", rep.result.audio_seconds / std::max(compute, 1e-9)},
                           {"speaker", rep.result.speaker},
                           {"seed", p.seed},
                           {"words", {{"source", words.source}, {"n_words", words.words.size()}}},
                           {"summary", rep.summary},
                           {"downloads", downloads}};
    metrics.generation(rep.result.audio_seconds, compute);
    store->publish(job->result, nlohmann::json::parse(done.dump()));
    {
      std::lock_guard<std::mutex> lk(job->m);
      job->done = done;
    }
    if (p.stream != StreamMode::none) job->push(encode(*job, "done", done.dump()), true);
    job->finish(200);
  } catch (const Cancelled&) {
    metrics.cancelled();
    store->discard(r.id);
    job->finish(499, "cancelled: the client went away");
  } catch (const HttpError& e) {
    metrics.failed();
    store->discard(r.id);
    job->finish(e.status, e.what());
  } catch (const Error& e) {
    // Input errors of the pipeline (unknown speaker, bad words, ...): the option names are the CLI's.
    metrics.failed();
    store->discard(r.id);
    job->finish(400, api_message(e));
  } catch (const std::exception& e) {
    metrics.failed();
    store->discard(r.id);
    if (opt.log) std::fprintf(stderr, "serve: internal error in job %s: %s\n", r.id.c_str(), e.what());
    job->finish(500, "internal error (see the server log)");
  }
}

void GestureServer::Impl::start_job(const std::shared_ptr<Job>& job, const Request& req, Response& res) {
  (void)req;
  job->audio_url = "/v1/results/" + job->result->id + (job->say ? "/speech.wav" : "/audio.wav");
  auto guard = std::make_shared<InFlight>(this);
  if (!queue->try_submit([this, job] { run_job(job); })) {
    metrics.rejected();
    store->discard(job->result->id);
    // A hint from the work ahead: queued jobs at the recent speed would be better, this is simple and safe.
    const size_t wait = 1 + queue->waiting() / size_t(std::max(1, queue->workers()));
    res.set_header("Retry-After", std::to_string(wait));
    send_error(res, 503, "the server is busy (" + std::to_string(queue->capacity()) +
                             " requests queued); retry later");
    return;
  }
  const GenParams& p = job->params;
  if (p.stream == StreamMode::none) {
    std::unique_lock<std::mutex> lk(job->m);
    job->cv.wait(lk, [&] { return job->finished; });
    if (job->status != 200) {
      send_error(res, job->status, job->error);
      return;
    }
    const Result& r = *job->result;
    res.set_header("X-Ha2g-Result", r.id);
    res.set_header("X-Ha2g-Seed", std::to_string(p.seed));
    res.set_header("X-Ha2g-Speaker", std::to_string(job->done.value("speaker", int64_t(-1))));
    res.set_header("X-Ha2g-Summary", job->done.value("summary", std::string()));
    if (job->say && p.format == "json") {
      // {"id", "audio": {url, seconds, [base64]}, "words", "gestures": <gestures.json>, "done"}, with the file
      // spliced in as it is (no DOM of the frames).
      nlohmann::json audio = {{"url", job->audio_url}, {"seconds", job->done.value("audio_seconds", 0.0)},
                              {"sample_rate", 16000}};
      if (p.audio_base64) audio["base64"] = base64(read_file(r.dir + "/speech.wav"));
      std::string body = "{\"id\":" + nlohmann::json(r.id).dump() + ",\"audio\":" + audio.dump() +
                         ",\"words\":" + words_json(job->words).dump() + ",\"done\":" + job->done.dump() +
                         ",\"gestures\":" + read_file(r.dir + "/gestures.json") + "}\n";
      res.status = 200;
      res.set_content(body, kJson);
      return;
    }
    send_file(res, r.dir + "/gestures." + p.format, "gestures." + p.format, guard);
    return;
  }
  // Streaming: answer with a proper error status while nothing has been sent; from the first frames on,
  // errors travel in the stream as {"type": "error"} messages.
  {
    std::unique_lock<std::mutex> lk(job->m);
    job->cv.wait(lk, [&] { return job->started || job->finished; });
    if (!job->started) {
      send_error(res, job->status == 200 ? 500 : job->status, job->error);
      return;
    }
  }
  ++streams;
  res.set_header("X-Ha2g-Result", job->result->id);
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Accel-Buffering", "no");
  const char* type = p.stream == StreamMode::sse ? "text/event-stream" : "application/x-ndjson";
  res.set_chunked_content_provider(
      type,
      [this, job, guard](size_t, httplib::DataSink& sink) {
        std::unique_lock<std::mutex> lk(job->m);
        job->cv.wait_for(lk, std::chrono::milliseconds(200), [&] { return !job->messages.empty() || job->finished; });
        while (!job->messages.empty()) {
          std::string msg = std::move(job->messages.front());
          job->messages.pop_front();
          lk.unlock();
          if (!sink.write(msg.data(), msg.size())) {
            job->cancel();
            return false;
          }
          lk.lock();
        }
        if (job->finished) {
          if (job->status != 200) {
            std::string e = encode(*job, "error", nlohmann::json{{"type", "error"}, {"status", job->status},
                                                                  {"error", job->error}}.dump());
            lk.unlock();
            sink.write(e.data(), e.size());
          } else {
            lk.unlock();
          }
          sink.done();
        }
        return true;  // nothing new yet: httplib checks the socket is still writable and calls again
      },
      [this, job](bool success) {
        if (!success) job->cancel();
        --streams;
      });
}

// ---- handlers --------------------------------------------------------------------------------------

void GestureServer::Impl::handle_gestures(const Request& req, Response& res, const httplib::ContentReader& reader) {
  auto job = std::make_shared<Job>();
  job->result = store->create();
  try {
    UploadLimits lim;
    lim.max_audio_bytes = uint64_t(opt.max_upload_mb) << 20;
    lim.deadline = tl_request_start + std::chrono::seconds(opt.upload_timeout_s);
    lim.read_timeout_s = opt.read_timeout_s;
    Upload up = read_upload(req, reader, job->result->dir, lim);
    job->params = parse_params(req, up.fields);
    if (!job->params.seed_given) job->params.seed = new_seed();
    job->upload_path = up.audio_path;
    job->upload_name = up.audio_name;
    job->words_text = std::move(up.words_text);
    job->words_name = up.words_name;
  } catch (const HttpError& e) {
    store->discard(job->result->id);
    send_error(res, e.status, e.what());
    return;
  } catch (...) {
    store->discard(job->result->id);
    throw;
  }
  start_job(job, req, res);
}

void GestureServer::Impl::handle_say(const Request& req, Response& res, const httplib::ContentReader& reader) {
  auto job = std::make_shared<Job>();
  job->say = true;
  try {
    if (req.is_multipart_form_data())
      throw HttpError(415, "POST /v1/say takes a JSON body (Content-Type: application/json), not a form");
    std::string body = read_small_body(req, reader, size_t(1) << 20, opt.read_timeout_s);
    job->params = parse_say_body(req, body);
    if (!job->params.seed_given) job->params.seed = new_seed();
  } catch (const HttpError& e) {
    send_error(res, e.status, e.what());
    return;
  }
  job->result = store->create();
  start_job(job, req, res);
}

void GestureServer::Impl::handle_result_file(const Request& req, Response& res) {
  const std::string id = req.matches[1], name = req.matches[2];
  auto guard = std::make_shared<InFlight>(this);  // a download that began before a shutdown is finished
  std::shared_ptr<Result> r = store->find(id);
  if (!r) return send_error(res, 404, "no result " + id + " (finished results are kept for a while, then removed)");
  static const std::vector<std::string> files = {"gestures.json", "gestures.npy", "gestures.bvh", "gestures.mp4",
                                                 "words.json",    "audio.wav",    "speech.wav"};
  if (std::find(files.begin(), files.end(), name) == files.end())
    return send_error(res, 404, "no file '" + name + "' (results have gestures.json/.npy/.bvh/.mp4, words.json and the audio)");
  const std::string path = r->dir + "/" + name;
  const bool is_audio = name == "audio.wav" || name == "speech.wav";
  if (!r->complete && !is_audio) return send_error(res, 409, "result " + id + " is still being generated");
  std::error_code ec;
  if (name == "gestures.mp4" && !fs::exists(path, ec)) {
    // Rendered on first request, by a worker (it is real CPU work), once per result.
    auto job_done = std::make_shared<std::promise<std::string>>();
    auto fut = job_done->get_future();
    if (!queue->try_submit([this, r, job_done] {
          try {
            std::lock_guard<std::mutex> lk(r->render_mutex);
            std::error_code e2;
            if (!fs::exists(r->dir + "/gestures.mp4", e2)) render_result_video(r->dir);
            job_done->set_value("");
          } catch (const std::exception& e) {
            job_done->set_value(e.what());
          }
        })) {
      metrics.rejected();
      res.set_header("Retry-After", "5");
      return send_error(res, 503, "the server is busy; retry later");
    }
    std::string err = fut.get();
    if (!err.empty()) return send_error(res, 500, "rendering the video failed: " + err);
  }
  if (!fs::exists(path, ec)) return send_error(res, 404, "result " + id + " has no " + name);
  send_file(res, path, name, guard);
}

Gauges GestureServer::Impl::gauges() const {
  Gauges g;
  g.queue_waiting = queue->waiting();
  g.queue_capacity = queue->capacity();
  g.jobs_running = queue->running();
  g.workers = queue->workers();
  g.results_stored = store->complete_count();
  g.streams_open = streams.load();
  g.draining = draining.load();
  return g;
}

void GestureServer::Impl::setup_routes() {
  http.set_keep_alive_max_count(1);  // one request per connection: a refused body is never parsed as a request
  http.set_read_timeout(opt.read_timeout_s, 0);
  http.set_write_timeout(opt.read_timeout_s, 0);
  http.set_payload_max_length((uint64_t(opt.max_upload_mb) << 20) + kFormSlackBytes);
  const size_t threads = std::max<size_t>(16, size_t(opt.workers) + opt.queue + 8);
  http.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };

  http.set_pre_routing_handler([this](const Request& req, Response& res) {
    tl_request_start = Clock::now();
    if (!opt.allow_origin.empty()) {
      res.set_header("Access-Control-Allow-Origin", opt.allow_origin);
      res.set_header("Vary", "Origin");
    }
    if (req.method == "OPTIONS" && !opt.allow_origin.empty()) {
      res.set_header("Access-Control-Allow-Methods", "GET, POST, DELETE, OPTIONS");
      res.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type");
      res.set_header("Access-Control-Max-Age", "600");
      res.status = 204;
      return httplib::Server::HandlerResponse::Handled;
    }
    const bool upload = req.path == "/v1/gestures" || req.path == "/v1/say";
    // Bodies are refused from the headers alone: a huge upload is never read. Only the two upload routes
    // read bodies themselves (streamed, under their limits); elsewhere the library would buffer a
    // chunked body without a bound, so none is taken there.
    if (!upload && req.get_header_value("Transfer-Encoding").find("chunked") != std::string::npos) {
      send_error(res, 411, "a chunked body is only accepted by POST /v1/gestures and /v1/say");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.has_header("Content-Length")) {
      const std::string v = req.get_header_value("Content-Length");
      char* end = nullptr;
      errno = 0;
      unsigned long long n = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || !end || *end || errno == ERANGE || v[0] == '-') {
        send_error(res, 400, "invalid Content-Length '" + v + "'");
        return httplib::Server::HandlerResponse::Handled;
      }
      const bool audio = req.path == "/v1/gestures";
      const uint64_t limit = audio ? (uint64_t(opt.max_upload_mb) << 20) + kFormSlackBytes : uint64_t(1) << 20;
      if (n > limit) {
        send_error(res, 413, "the request body is " + fmt_bytes(n) + "; this server takes at most " +
                                 (audio ? std::to_string(opt.max_upload_mb) + " MB of audio (--max-upload-mb)"
                                        : std::string("1 MB here")));
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (!is_api(req.path)) return httplib::Server::HandlerResponse::Unhandled;
    store->sweep();
    if (!opt.token.empty()) {
      const std::string auth = req.get_header_value("Authorization");
      if (!same_secret(auth, "Bearer " + opt.token)) {
        res.set_header("WWW-Authenticate", "Bearer realm=\"ha2g\"");
        send_error(res, 401, auth.empty() ? "this server needs a token: send Authorization: Bearer <token>"
                                          : "wrong token");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (draining && req.path != "/v1/health") {
      res.set_header("Retry-After", "10");
      send_error(res, 503, "the server is shutting down");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  http.set_error_handler([](const Request& req, Response& res) {
    if (!res.body.empty()) return;
    // Statuses set by the HTTP library itself (no handler ran).
    std::string msg = "HTTP status " + std::to_string(res.status);
    if (res.status == 404) msg = "not found: " + req.method + " " + req.path;
    if (res.status == 413) msg = "the request body is too large";
    if (res.status == 414) msg = "the request line is too long";
    if (res.status == 400) msg = "bad request (malformed HTTP, body or multipart form)";
    res.set_content(nlohmann::json{{"error", msg}}.dump() + "\n", kJson);
  });
  http.set_exception_handler([this](const Request&, Response& res, std::exception_ptr ep) {
    std::string what = "unknown";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    if (opt.log) std::fprintf(stderr, "serve: internal error: %s\n", what.c_str());
    send_error(res, 500, "internal error (see the server log)");
  });
  http.set_logger([this](const Request& req, const Response& res) {
    // Requests the library refused before routing never set the start time.
    const double dt = tl_request_start == Clock::time_point{} ? 0.0 : since(tl_request_start);
    tl_request_start = Clock::time_point{};
    metrics.request(route_label(req.path), res.status, dt);
    if (opt.log)
      std::fprintf(stderr, "%s %s %s %d %.3fs\n", req.remote_addr.c_str(), req.method.c_str(), req.path.c_str(),
                   res.status, dt);
  });

  // API
  http.Get("/v1/health", [this](const Request&, Response& res) {
    Gauges g = gauges();
    send_json(res, draining ? 503 : 200,
              {{"status", draining ? "draining" : "ok"},
               {"version", HA2G_VERSION},
               {"uptime_s", since(started_at)},
               {"queue", {{"waiting", g.queue_waiting}, {"capacity", g.queue_capacity}}},
               {"jobs_running", g.jobs_running},
               {"workers", g.workers},
               {"streams_open", g.streams_open}});
  });
  http.Get("/v1/model", [this](const Request&, Response& res) { send_json(res, 200, model_json); });
  http.Get("/metrics", [this](const Request&, Response& res) {
    res.set_content(metrics.prometheus(gauges()), "text/plain; version=0.0.4; charset=utf-8");
  });
  http.Post("/v1/gestures", [this](const Request& req, Response& res, const httplib::ContentReader& reader) {
    InFlight g(this);
    handle_gestures(req, res, reader);
  });
  http.Post("/v1/say", [this](const Request& req, Response& res, const httplib::ContentReader& reader) {
    InFlight g(this);
    handle_say(req, res, reader);
  });
  for (const char* p : {"/v1/gestures", "/v1/say"})
    http.Get(p, [](const Request& req, Response& res) {
      res.set_header("Allow", "POST");
      send_error(res, 405, req.path + " takes POST (see docs/api.md)");
    });
  http.Get(R"(/v1/results/([0-9a-f]{32})/([A-Za-z0-9_.\-]+))",
           [this](const Request& req, Response& res) { handle_result_file(req, res); });
  http.Get(R"(/v1/results/([0-9a-f]{32}))", [this](const Request& req, Response& res) {
    std::shared_ptr<Result> r = store->find(req.matches[1]);
    if (!r) return send_error(res, 404, "no result " + std::string(req.matches[1]));
    send_json(res, 200, {{"id", r->id}, {"complete", r->complete}, {"summary", r->summary}});
  });
  http.Delete(R"(/v1/results/([0-9a-f]{32}))", [this](const Request& req, Response& res) {
    std::shared_ptr<Result> r = store->find(req.matches[1]);
    if (!r || !r->complete) return send_error(res, 404, "no finished result " + std::string(req.matches[1]));
    store->discard(r->id);
    res.status = 204;
  });

  // The page
  http.Get(R"(/|/index\.html|/app\.js|/style\.css|/vendor/three\.min\.js|/vendor/OrbitControls\.js)",
           [this](const Request& req, Response& res) {
             const Asset* a = assets.find(req.path == "/" ? "/index.html" : req.path);
             if (!a) return send_error(res, 404, assets.missing_message(req.path));
             res.set_header("Cache-Control", "no-cache");
             res.set_content(a->body, a->content_type);
           });
}

// ---- GestureServer ---------------------------------------------------------------------------------

GestureServer::GestureServer(const ServeOptions& o) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.opt = o;
  require(o.port >= 0 && o.port <= 65535, "--port", "must be 0..65535");
  require(o.workers >= 1 && o.workers <= 64, "--workers", "must be 1..64");
  require(o.queue >= 1 && o.queue <= 10000, "--queue", "must be 1..10000");
  require(o.max_upload_mb >= 1 && o.max_upload_mb <= 4096, "--max-upload-mb", "must be 1..4096");
  require(o.max_seconds > 0 && o.max_seconds <= 24 * 3600, "--max-seconds", "must be in (0, 86400]");
  require(o.read_timeout_s >= 1 && o.upload_timeout_s >= 1, "--read-timeout", "timeouts must be ≥ 1 s");
  use_all_cores(o.threads);
  reuse_freed_memory();
  s.model = load_pipeline_model(o.model_path, o.device);
  s.skeleton = &config_skeleton(s.model.config());
  s.model_json = describe_model(s.model, o.max_upload_mb, o.max_seconds);
  s.assets = load_assets(o.web_dir, o.three_dir);
  std::string parent = o.temp_dir;
  if (parent.empty()) {
    const char* t = std::getenv("TMPDIR");
    parent = t && *t ? t : "/tmp";
  }
  s.store = std::make_unique<ResultStore>(parent, o.keep_results, o.results_ttl_s);
  s.queue = std::make_unique<WorkQueue>(o.workers, o.queue);
  s.setup_routes();
}

GestureServer::~GestureServer() {
  if (impl_) impl_->queue->finish();  // no job may outlive the store it writes into
}

int GestureServer::bind() {
  Impl& s = *impl_;
  if (s.opt.port == 0) {
    s.port = s.http.bind_to_any_port(s.opt.host);
  } else {
    s.port = s.http.bind_to_port(s.opt.host, s.opt.port) ? s.opt.port : -1;
  }
  require(s.port > 0, s.opt.host + ":" + std::to_string(s.opt.port),
          "cannot listen there (address in use, or not an address of this machine)");
  return s.port;
}

void GestureServer::run() {
  Impl& s = *impl_;
  require(s.port > 0, "serve", "bind() first");
  s.http.listen_after_bind();
  s.queue->finish();
}

void GestureServer::shutdown() {
  Impl& s = *impl_;
  s.draining = true;
  {
    std::unique_lock<std::mutex> lk(s.drain_m);
    s.drain_cv.wait_for(lk, std::chrono::duration<double>(s.opt.shutdown_timeout_s), [&] { return s.in_flight == 0; });
  }
  std::call_once(s.stop_once, [&] { s.http.stop(); });
}

std::string GestureServer::url() const {
  const std::string& h = impl_->opt.host;
  const bool v6 = h.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + h + "]" : h) + ":" + std::to_string(impl_->port);
}

std::string GestureServer::describe() const {
  const Impl& s = *impl_;
  char b[512];
  std::snprintf(b, sizeof b, "model %s (%s), %d worker%s, queue %zu, uploads ≤ %lld MB, speech ≤ %.0f s%s%s",
                s.model.path.c_str(), s.model.config().name.c_str(), s.opt.workers, s.opt.workers == 1 ? "" : "s",
                s.opt.queue, (long long)s.opt.max_upload_mb, s.opt.max_seconds,
                s.opt.token.empty() ? "" : ", token required", s.assets.page_found() ? "" : ", NO PAGE (web files not found)");
  return b;
}

}  // namespace ha2g::serve
