// End-to-end tests of `ha2g serve` over loopback HTTP: the API against the CLI's outputs, streaming,
// results, metrics, authentication, every kind of bad input, then load (8 clients × 20 requests, no
// failure, no leak) and faults (a client vanishing mid-stream, stalled clients, a full queue, SIGTERM).
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <mutex>
#include <numeric>
#include <regex>
#include <condition_variable>
#include <thread>

#include "serve/metrics.h"
#include "serve/request.h"
#include "serve/results.h"
#include "serve/work_queue.h"
#include "media_maker.h"
#include "serve_harness.h"

namespace fs = std::filesystem;
using ha2g::test::RawConnection;
using ha2g::test::ServerProcess;
using ha2g::test::slurp_file;
using ha2g::test::status_of;
using ha2g::test::write_test_wav;
using nlohmann::json;

namespace {

const char* kToken = "test-token-1234";

std::string model_path() { return ha2g::test::source_dir() + "/models/ha2g_default.safetensors"; }
std::string exe() { return ha2g::test::binary_dir() + "/ha2g"; }

httplib::Client client(const ServerProcess& s, bool auth = true) {
  httplib::Client c(s.host(), s.port());
  c.set_read_timeout(120, 0);
  c.set_write_timeout(60, 0);
  c.set_connection_timeout(10, 0);
  if (auth) c.set_default_headers({{"Authorization", std::string("Bearer ") + kToken}});
  return c;
}

httplib::MultipartFormDataItems form(const std::string& wav_path, const std::vector<std::pair<std::string, std::string>>& fields,
                                     const std::string& filename = "speech.wav") {
  httplib::MultipartFormDataItems items = {{"audio", slurp_file(wav_path), filename, "audio/wav"}};
  for (const auto& [k, v] : fields) items.push_back({k, v, "", ""});
  return items;
}

// One message per line of an NDJSON body.
std::vector<json> ndjson(const std::string& body) {
  std::vector<json> out;
  std::istringstream in(body);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(json::parse(line));
  return out;
}

// keypoints of frames messages, concatenated: T × J × 3.
json stream_keypoints(const std::vector<json>& msgs) {
  json all = json::array();
  int64_t next = 0;
  for (const auto& m : msgs) {
    if (m["type"] != "frames") continue;
    EXPECT_EQ(m["start"].get<int64_t>(), next) << "frames must come in order, without gaps";
    for (const auto& f : m["keypoints"]) all.push_back(f);
    next += m["n"].get<int64_t>();
  }
  return all;
}

int64_t metric(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(name + " ", 0) == 0) return int64_t(std::stod(line.substr(name.size() + 1)));
  return -1;
}

// A server with a token, small limits and short timeouts, shared by the tests of one process.
class ServeApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(ha2g::test::temp_dir("serve_api"));
    server_ = new ServerProcess();
    ASSERT_TRUE(server_->start(*dir_ + "/tmp",
                               {"--model", model_path(), "--token", kToken, "--max-upload-mb", "2", "--max-seconds",
                                "20", "--read-timeout", "2", "--upload-timeout", "6", "--queue", "8"}))
        << server_->log();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static ServerProcess& srv() { return *server_; }
  static std::string dir() { return *dir_; }
  static std::string wav(double seconds, int rate = 16000) {
    const std::string p = dir() + "/speech_" + std::to_string(int(seconds * 1000)) + "_" + std::to_string(rate) + ".wav";
    if (!fs::exists(p)) write_test_wav(p, seconds, rate);
    return p;
  }
  static std::string* dir_;
  static ServerProcess* server_;
};
std::string* ServeApi::dir_ = nullptr;
ServerProcess* ServeApi::server_ = nullptr;

}  // namespace

// ---- the server's parts on their own ----------------------------------------------------------------

TEST(ServeParts, WorkQueueIsBoundedAndDrainsOnFinish) {
  ha2g::serve::WorkQueue q(1, 2);
  std::mutex m;
  std::condition_variable cv;
  bool release = false;
  std::atomic<int> ran{0};
  auto blocker = [&] {
    std::unique_lock<std::mutex> lk(m);
    cv.wait(lk, [&] { return release; });
    ++ran;
  };
  ASSERT_TRUE(q.try_submit(blocker));
  while (q.running() == 0) std::this_thread::yield();
  EXPECT_TRUE(q.try_submit([&] { ++ran; }));
  EXPECT_TRUE(q.try_submit([&] { throw std::runtime_error("a job that throws does not kill its worker"); }));
  EXPECT_FALSE(q.try_submit([&] { ++ran; })) << "capacity 2 waiting";
  EXPECT_EQ(q.waiting(), 2u);
  {
    std::lock_guard<std::mutex> lk(m);
    release = true;
  }
  cv.notify_all();
  q.finish();
  EXPECT_EQ(ran.load(), 2);
  EXPECT_FALSE(q.try_submit([] {})) << "finished queues take nothing";
}

TEST(ServeParts, MetricsAreValidPrometheusText) {
  ha2g::serve::Metrics mt;
  mt.request("/v1/gestures", 200, 0.3);
  mt.request("/v1/gestures", 200, 7.0);
  mt.request("/v1/gestures", 413, 0.001);
  mt.generation(10.0, 2.0);
  ha2g::serve::Gauges g;
  g.queue_waiting = 3;
  const std::string t = mt.prometheus(g);
  EXPECT_NE(t.find("ha2g_http_requests_total{route=\"/v1/gestures\",code=\"200\"} 2\n"), std::string::npos) << t;
  EXPECT_NE(t.find("ha2g_http_request_duration_seconds_bucket{route=\"/v1/gestures\",le=\"0.5\"} 2\n"), std::string::npos);
  EXPECT_NE(t.find("ha2g_http_request_duration_seconds_bucket{route=\"/v1/gestures\",le=\"+Inf\"} 3\n"), std::string::npos);
  EXPECT_NE(t.find("ha2g_http_request_duration_seconds_count{route=\"/v1/gestures\"} 3\n"), std::string::npos);
  EXPECT_NE(t.find("ha2g_queue_length 3\n"), std::string::npos);
  EXPECT_NE(t.find("ha2g_realtime_factor 5\n"), std::string::npos);
  // Every line is a comment or "name{labels} value".
  std::istringstream in(t);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# ", 0) == 0) continue;
    EXPECT_TRUE(std::regex_match(line, std::regex(R"([a-z_0-9]+(\{[^}]*\})? [-+0-9.e]+)")))
        << line;
  }
}

TEST(ServeParts, ResultStoreKeepsTheNewestAndCleansUp) {
  const std::string parent = ha2g::test::temp_dir("serve_store");
  std::string root;
  {
    ha2g::serve::ResultStore st(parent, 2, 3600);
    root = st.root();
    EXPECT_EQ(fs::status(root).permissions() & fs::perms::all, fs::perms::owner_all);
    auto a = st.create(), b = st.create(), c = st.create();
    EXPECT_TRUE(ha2g::serve::ResultStore::valid_id(a->id));
    EXPECT_NE(a->id, b->id);
    std::ofstream(a->dir + "/gestures.json") << "{}";
    st.publish(a, {});
    st.publish(b, {});
    st.publish(c, {});  // a is evicted
    EXPECT_EQ(st.find(a->id), nullptr);
    EXPECT_FALSE(fs::exists(a->dir));
    EXPECT_NE(st.find(c->id), nullptr);
    EXPECT_EQ(st.complete_count(), 2u);
    auto d = st.create();
    st.discard(d->id);
    EXPECT_FALSE(fs::exists(d->dir));
    EXPECT_EQ(st.find("../../etc"), nullptr);
  }
  EXPECT_FALSE(fs::exists(root)) << "the store's folder goes with it";
  EXPECT_TRUE(fs::is_empty(parent));
}

TEST(ServeParts, RequestParameters) {
  using ha2g::serve::HttpError;
  httplib::Request req;
  req.params.emplace("seed", "42");
  req.params.emplace("stream", "1");
  auto p = ha2g::serve::parse_params(req, {{"format", "bvh"}, {"speaker", "3"}});
  EXPECT_EQ(p.seed, 42u);
  EXPECT_TRUE(p.seed_given);
  EXPECT_EQ(p.format, "bvh");
  EXPECT_EQ(p.speaker, "3");
  EXPECT_EQ(p.stream, ha2g::serve::StreamMode::ndjson);
  req.set_header("Accept", "text/event-stream");
  EXPECT_EQ(ha2g::serve::parse_params(req, {}).stream, ha2g::serve::StreamMode::sse);
  httplib::Request plain;
  for (const auto& [k, v] : std::vector<std::pair<std::string, std::string>>{
           {"seed", "18446744073709551616"}, {"seed", "1x"}, {"format", "wav"}, {"trim", "maybe"}, {"voice", "en"},
           {"resampler", "linear"}, {"bone_lengths", "long"}}) {
    try {
      ha2g::serve::parse_params(plain, {{k, v}});
      ADD_FAILURE() << k << "=" << v << " accepted";
    } catch (const HttpError& e) {
      EXPECT_EQ(e.status, 400);
    }
  }
  auto s = ha2g::serve::parse_say_body(plain, R"({"text": "Hi there", "voice": "en-gb", "rate": 200, "seed": 9, "stream": true})");
  EXPECT_EQ(s.text, "Hi there");
  EXPECT_EQ(s.voice, "en-gb");
  EXPECT_EQ(s.rate, 200);
  EXPECT_EQ(s.seed, 9u);
  EXPECT_EQ(s.stream, ha2g::serve::StreamMode::ndjson);
  for (const char* bad : {"", "{", "{\"text\": 1}", "{\"text\": \"  \"}", "{\"text\": \"a\", \"rate\": 1e999}",
                          "{\"text\": \"a\", \"seed\": 1.5}", "{\"text\": \"a\", \"rate\": 5}"}) {
    try {
      ha2g::serve::parse_say_body(plain, bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const HttpError& e) {
      EXPECT_EQ(e.status, 400) << bad;
    }
  }
  try {
    ha2g::serve::parse_say_body(plain, "{\"text\": \"" + std::string(30000, 'a') + "\"}");
    ADD_FAILURE();
  } catch (const HttpError& e) {
    EXPECT_EQ(e.status, 413);
  }
  EXPECT_EQ(ha2g::serve::safe_file_name("../../etc/passwd"), "passwd");
  EXPECT_EQ(ha2g::serve::safe_file_name("C:\\Users\\x\\talk.wav"), "talk.wav");
  EXPECT_EQ(ha2g::serve::safe_file_name(".."), "upload");
  EXPECT_EQ(ha2g::serve::safe_file_name("a\nb\x01.wav"), "ab.wav");
  EXPECT_EQ(ha2g::serve::safe_file_name(std::string(500, 'x')).size(), 100u);
}

TEST_F(ServeApi, HealthModelMetricsAndPage) {
  auto c = client(srv());
  auto h = c.Get("/v1/health");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(json::parse(h->body)["status"], "ok");
  auto m = c.Get("/v1/model");
  ASSERT_TRUE(m);
  ASSERT_EQ(m->status, 200);
  json mj = json::parse(m->body);
  EXPECT_EQ(mj["fps"], 15);
  EXPECT_EQ(mj["skeleton"]["n_joints"], 43);
  EXPECT_EQ(mj["skeleton"]["joint_names"].size(), 43u);
  EXPECT_EQ(mj["skeleton"]["bones"].size(), 42u);
  EXPECT_EQ(mj["skeleton"]["levels"].size(), 6u);
  EXPECT_EQ(mj["skeleton"]["rest_pose"].size(), 43u);
  EXPECT_GT(mj["parameters"].get<int64_t>(), 1000);
  EXPECT_EQ(mj["chunk"]["stride_frames"], 30);
  EXPECT_EQ(mj["limits"]["max_seconds"], 20.0);
  auto met = c.Get("/metrics");
  ASSERT_TRUE(met);
  EXPECT_EQ(met->status, 200);
  EXPECT_NE(met->get_header_value("Content-Type").find("text/plain"), std::string::npos);
  for (const char* name : {"ha2g_http_requests_total", "ha2g_http_request_duration_seconds_bucket", "ha2g_queue_length",
                           "ha2g_realtime_factor", "process_resident_memory_bytes"})
    EXPECT_NE(met->body.find(name), std::string::npos) << name;
  // The page needs no token (its API calls do); it is served from files, never the network.
  auto page = client(srv(), false).Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("id=\"view\""), std::string::npos);
  EXPECT_EQ(page->body.find("http://"), std::string::npos) << "the page must not load anything from the network";
  EXPECT_EQ(page->body.find("https://"), std::string::npos);
  auto js = client(srv(), false).Get("/app.js");
  ASSERT_TRUE(js);
  EXPECT_EQ(js->status, 200);
  if (fs::exists("/usr/share/javascript/three/build/three.min.js")) {
    auto three = client(srv(), false).Get("/vendor/three.min.js");
    ASSERT_TRUE(three);
    EXPECT_EQ(three->status, 200);
    EXPECT_GT(three->body.size(), 100000u);
  }
  auto nf = c.Get("/no/such/thing");
  ASSERT_TRUE(nf);
  EXPECT_EQ(nf->status, 404);
  EXPECT_TRUE(json::parse(nf->body).contains("error"));
}

TEST_F(ServeApi, TokenIsRequiredOnEveryApiCall) {
  auto anon = client(srv(), false);
  for (const char* p : {"/v1/health", "/v1/model", "/metrics"}) {
    auto r = anon.Get(p);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401) << p;
    EXPECT_TRUE(json::parse(r->body).contains("error"));
    EXPECT_NE(r->get_header_value("WWW-Authenticate").find("Bearer"), std::string::npos);
  }
  auto up = anon.Post("/v1/gestures", form(wav(1.0), {}));
  ASSERT_TRUE(up);
  EXPECT_EQ(up->status, 401);
  httplib::Client wrong(srv().host(), srv().port());
  wrong.set_default_headers({{"Authorization", "Bearer nope"}});
  auto w = wrong.Get("/v1/model");
  ASSERT_TRUE(w);
  EXPECT_EQ(w->status, 401);
  EXPECT_EQ(json::parse(w->body)["error"], "wrong token");
}

// The server's gestures.json is the CLI's: same keypoints, vectors and settings for the same seed/speaker.
TEST_F(ServeApi, GesturesMatchTheGenerateCommand) {
  const std::string audio = wav(3.0, 22050);
  auto c = client(srv());
  auto r = c.Post("/v1/gestures", form(audio, {{"seed", "5"}, {"speaker", "1"}}));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("application/json", 0), 0u);
  EXPECT_EQ(r->get_header_value("X-Ha2g-Seed"), "5");
  json s = json::parse(r->body);
  EXPECT_EQ(s["n_frames"], 45);
  EXPECT_EQ(s["keypoints"].size(), 45u);

  const std::string out = dir() + "/cli_out";
  std::string log;
  ASSERT_EQ(ha2g::test::run(exe() + " generate -q --audio " + audio + " --model " + model_path() +
                                " --seed 5 --speaker 1 --formats json --out " + out, &log),
            0)
      << log;
  json cli = json::parse(slurp_file(out + "/gestures.json"));
  EXPECT_EQ(s["keypoints"], cli["keypoints"]);
  EXPECT_EQ(s["dir_vec_normalized"], cli["dir_vec_normalized"]);
  // Both recognized the same words; only the recognizer's time differs.
  EXPECT_EQ(s["settings"]["words"]["source"], "asr");
  for (json* j : {&s, &cli}) (*j)["settings"]["words"].erase("compute_seconds");
  EXPECT_EQ(s["settings"], cli["settings"]);
  EXPECT_EQ(s["model"]["name"], cli["model"]["name"]);

  // The raw body with the parameters in the query string gives the same.
  auto raw = c.Post("/v1/gestures?seed=5&speaker=1", slurp_file(audio), "audio/wav");
  ASSERT_TRUE(raw);
  ASSERT_EQ(raw->status, 200) << raw->body;
  EXPECT_EQ(json::parse(raw->body)["keypoints"], cli["keypoints"]);
  // The other formats, on one chunk; without a seed every request draws its own (and says which).
  auto npy = c.Post("/v1/gestures", form(wav(1.0), {{"seed", "5"}, {"speaker", "1"}, {"format", "npy"}}));
  ASSERT_TRUE(npy);
  ASSERT_EQ(npy->status, 200);
  EXPECT_EQ(npy->body.rfind("\x93NUMPY", 0), 0u);
  EXPECT_NE(npy->body.find("(15, 43, 3)"), std::string::npos);
  auto bvh = c.Post("/v1/gestures", form(wav(1.0), {{"format", "bvh"}}));
  ASSERT_TRUE(bvh);
  ASSERT_EQ(bvh->status, 200);
  EXPECT_EQ(bvh->body.rfind("HIERARCHY", 0), 0u);
  EXPECT_NE(bvh->body.find("Frames: 15"), std::string::npos);
  auto mp4 = c.Post("/v1/gestures", form(wav(1.0), {{"format", "mp4"}}));
  ASSERT_TRUE(mp4);
  ASSERT_EQ(mp4->status, 200);
  EXPECT_EQ(mp4->get_header_value("Content-Type"), "video/mp4");
  EXPECT_EQ(mp4->body.substr(4, 4), "ftyp");
  EXPECT_FALSE(bvh->get_header_value("X-Ha2g-Seed").empty());
  EXPECT_NE(bvh->get_header_value("X-Ha2g-Seed"), mp4->get_header_value("X-Ha2g-Seed"));
}

// Uploads are read as `generate` reads files: any audio or video container, the same gestures as the CLI
// gives for the same file; a video without sound, a cut file and a long one get 415, 422 and 413.
TEST_F(ServeApi, AnyContainerUploadMatchesTheCli) {
  const std::string d = dir() + "/containers";
  fs::create_directories(d);
  ha2g::test::AudioTrack t;
  t.samples = ha2g::test::speechlike_audio(1.0, 22050);
  t.sample_rate = 22050;
  ha2g::test::VideoTrack v;
  ha2g::test::write_media(d + "/talk.m4a", "ipod", {t});
  ha2g::test::write_media(d + "/talk.mp4", "mp4", {t}, &v);
  ha2g::test::write_media(d + "/silent.mp4", "mp4", {}, &v);
  ha2g::test::AudioTrack t3 = t;  // 3 s, cut in half: more audio lost than a codec's padding explains
  t3.samples = ha2g::test::speechlike_audio(3.0, 22050);
  ha2g::test::VideoTrack v3 = v;
  v3.frames = 75;
  ha2g::test::write_media(d + "/fast.mp4", "mp4", {t3}, &v3, true);
  const std::string fast = slurp_file(d + "/fast.mp4");
  std::ofstream(d + "/cut.mp4", std::ios::binary) << fast.substr(0, fast.size() / 2);  // index kept, data cut
  ha2g::test::AudioTrack long_track = t;
  long_track.samples = ha2g::test::speechlike_audio(25.0, 22050);
  ha2g::test::write_media(d + "/long.m4a", "ipod", {long_track});

  auto c = client(srv());
  for (const char* name : {"talk.m4a", "talk.mp4"}) {
    auto r = c.Post("/v1/gestures", form(d + "/" + name, {{"seed", "5"}, {"speaker", "1"}, {"asr", "off"}}, name));
    ASSERT_TRUE(r) << name;
    ASSERT_EQ(r->status, 200) << name << ": " << r->body;
    json s = json::parse(r->body);
    // 1 s at 15 fps; AAC's padding may add a frame.
    EXPECT_GE(s["n_frames"].get<int>(), 15) << name;
    EXPECT_LE(s["n_frames"].get<int>(), 16) << name;
    const std::string out = dir() + "/cli_" + name;
    std::string log;
    ASSERT_EQ(ha2g::test::run(exe() + " generate -q --audio " + d + "/" + name + " --model " + model_path() +
                                  " --seed 5 --speaker 1 --asr off --formats json --out " + out, &log),
              0)
        << log;
    const json cli = json::parse(slurp_file(out + "/gestures.json"));
    EXPECT_EQ(s["keypoints"], cli["keypoints"]) << name;
    EXPECT_EQ(s["settings"], cli["settings"]) << name;
  }
  auto expect = [&](const std::string& file, int status, const std::string& part) {
    auto r = c.Post("/v1/gestures", form(d + "/" + file, {}, file));
    ASSERT_TRUE(r) << file;
    EXPECT_EQ(r->status, status) << file << ": " << r->body;
    const std::string err = json::parse(r->body).value("error", "");
    EXPECT_NE(err.find(part), std::string::npos) << file << ": " << err;
    EXPECT_EQ(err.find(dir()), std::string::npos) << "the server's temporary path leaked: " << err;
  };
  expect("silent.mp4", 415, "no audio stream");
  expect("cut.mp4", 422, "truncated");
  expect("long.m4a", 413, "--max-seconds");
}

TEST_F(ServeApi, WordsUploadAndRealSpeech) {
  HA2G_REQUIRE_SHARED("data/speech/praatio_bobby.wav");
  const std::string sp = ha2g::test::shared_dir() + "/data/speech/";
  auto items = form(sp + "praatio_bobby.wav", {{"seed", "2"}}, "praatio_bobby.wav");
  items.push_back({"words", slurp_file(sp + "praatio_bobby_words.TextGrid"), "bobby.TextGrid", "text/plain"});
  auto r = client(srv()).Post("/v1/gestures", items);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  json j = json::parse(r->body);
  EXPECT_GT(j["settings"]["n_words"].get<int>(), 0);
  EXPECT_EQ(j["audio"]["file"], "praatio_bobby.wav");
  EXPECT_EQ(j["audio"]["words_file"], "bobby.TextGrid");
  // The same with the CLI (48 kHz input: the same resampling path).
  const std::string out = dir() + "/cli_words";
  std::string log;
  ASSERT_EQ(ha2g::test::run(exe() + " generate -q --audio " + sp + "praatio_bobby.wav --words " + sp +
                                "praatio_bobby_words.TextGrid --model " + model_path() + " --seed 2 --formats json --out " + out,
                            &log),
            0)
      << log;
  EXPECT_EQ(j["keypoints"], json::parse(slurp_file(out + "/gestures.json"))["keypoints"]);
}

// Words without timings follow the CLI's rules (app/words): a transcript is aligned, otherwise the speech
// is recognized unless asr=off; the words used are downloadable as words.json; a transcript is text, never
// a path on the server.
TEST_F(ServeApi, TranscriptAlignedOrSpeechRecognized) {
  HA2G_REQUIRE_SHARED("data/speech/praatio_bobby.wav");
  const std::string sp = ha2g::test::shared_dir() + "/data/speech/";
  auto c = client(srv());
  auto post = [&](const std::vector<std::pair<std::string, std::string>>& fields) {
    auto r = c.Post("/v1/gestures?stream=1", form(sp + "praatio_bobby.wav", fields, "bobby.wav"));
    EXPECT_TRUE(r);
    return r;
  };
  {
    auto r = post({{"seed", "2"}, {"transcript", "Bobby ripped the ledger"}});
    ASSERT_EQ(r->status, 200) << r->body;
    const auto msgs = ndjson(r->body);
    const json done = msgs.back();
    ASSERT_EQ(done["type"], "done");
    EXPECT_EQ(done["words"]["source"], "aligned");
    EXPECT_EQ(done["words"]["n_words"], 4);
    ASSERT_EQ(msgs[0]["type"], "start");
    ASSERT_EQ(msgs[0]["words"].size(), 4u);
    EXPECT_EQ(msgs[0]["words"][0]["word"], "bobby");
    EXPECT_LT(msgs[0]["words"][0]["start"].get<double>(), msgs[0]["words"][3]["start"].get<double>());
    auto w = c.Get(done["downloads"]["words"].get<std::string>());
    ASSERT_TRUE(w);
    ASSERT_EQ(w->status, 200);
    const json wj = json::parse(w->body);
    EXPECT_EQ(wj["source"], "aligned");
    ASSERT_EQ(wj["words"].size(), 4u);
    EXPECT_EQ(wj["words"][3]["word"], "ledger");
    auto g = json::parse(c.Get(done["downloads"]["json"].get<std::string>())->body);
    EXPECT_EQ(g["settings"]["words"]["source"], "aligned");
    // The same alignment as the CLI's --transcript.
    const std::string out = dir() + "/cli_transcript";
    std::string log;
    ASSERT_EQ(ha2g::test::run(exe() + " generate -q --audio " + sp + "praatio_bobby.wav --transcript 'Bobby ripped the ledger'" +
                                  " --model " + model_path() + " --seed 2 --formats json --out " + out,
                              &log),
              0)
        << log;
    EXPECT_EQ(g["keypoints"], json::parse(slurp_file(out + "/gestures.json"))["keypoints"]);
  }
  {
    auto r = post({{"asr", "off"}});
    ASSERT_EQ(r->status, 200) << r->body;
    const json done = ndjson(r->body).back();
    EXPECT_EQ(done["words"]["source"], "none");
    EXPECT_EQ(done["words"]["n_words"], 0);
    EXPECT_FALSE(done["downloads"].contains("words"));
  }
  {
    auto r = post({});  // neither: recognized
    ASSERT_EQ(r->status, 200) << r->body;
    const json done = ndjson(r->body).back();
    EXPECT_EQ(done["words"]["source"], "asr");
    EXPECT_TRUE(done["downloads"].contains("words"));
  }
  {
    // A transcript naming a server file is aligned as text (the words "/etc/passwd"), not read.
    auto r = post({{"transcript", "/etc/passwd"}});
    ASSERT_TRUE(r->status == 200 || r->status == 422) << r->body;
    EXPECT_EQ(r->body.find("root:"), std::string::npos);
  }
  auto items = form(sp + "praatio_bobby.wav", {{"transcript", "Bobby ripped the ledger"}}, "bobby.wav");
  items.push_back({"words", slurp_file(sp + "praatio_bobby_words.TextGrid"), "bobby.TextGrid", "text/plain"});
  auto both = c.Post("/v1/gestures", items);
  ASSERT_TRUE(both);
  EXPECT_EQ(both->status, 400) << both->body;
  EXPECT_NE(both->body.find("not both"), std::string::npos) << both->body;
  auto bad = c.Post("/v1/gestures", form(sp + "praatio_bobby.wav", {{"asr", "maybe"}}, "bobby.wav"));
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
}

// Streaming: one message per 2-s chunk as soon as it is done; together they are exactly the result.
TEST_F(ServeApi, StreamDeliversFramesPerChunkBeforeTheEnd) {
  auto c = client(srv());
  const std::string audio = wav(10.0);
  httplib::Request req;
  req.method = "POST";
  // asr=off: what is measured is the model's streaming (recognition first would delay every chunk alike).
  req.path = "/v1/gestures?stream=1&seed=9&asr=off";
  const std::string boundary = "----ha2gtestboundary";
  req.body = "--" + boundary + "\r\nContent-Disposition: form-data; name=\"audio\"; filename=\"a.wav\"\r\n"
             "Content-Type: audio/wav\r\n\r\n" + slurp_file(audio) + "\r\n--" + boundary + "--\r\n";
  req.set_header("Content-Type", "multipart/form-data; boundary=" + boundary);
  std::string all, pending;
  std::vector<std::pair<double, std::string>> arrivals;  // (seconds since the request, message type)
  const auto t0 = std::chrono::steady_clock::now();
  req.content_receiver = [&](const char* d, size_t n, uint64_t, uint64_t) {
    all.append(d, n);
    pending.append(d, n);
    size_t nl;
    while ((nl = pending.find('\n')) != std::string::npos) {
      json m = json::parse(pending.substr(0, nl));
      arrivals.emplace_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                            m["type"].get<std::string>());
      pending.erase(0, nl + 1);
    }
    return true;
  };
  auto res = c.send(req);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/x-ndjson");
  std::vector<json> msgs = ndjson(all);
  ASSERT_GE(msgs.size(), 3u);
  EXPECT_EQ(msgs.front()["type"], "start");
  EXPECT_EQ(msgs.back()["type"], "done");
  const int64_t n_chunks = msgs.front()["n_chunks"];
  EXPECT_EQ(n_chunks, 5);
  EXPECT_EQ(std::count_if(msgs.begin(), msgs.end(), [](const json& m) { return m["type"] == "frames"; }), n_chunks);
  json streamed = stream_keypoints(msgs);
  EXPECT_EQ(int64_t(streamed.size()), msgs.front()["n_frames"].get<int64_t>());
  // The first frames come long before the last: each chunk is sent when it is done.
  double t_first = -1, t_done = -1;
  for (const auto& [t, type] : arrivals) {
    if (type == "frames" && t_first < 0) t_first = t;
    if (type == "done") t_done = t;
  }
  std::printf("stream of 10 s: first frames after %.3f s, done after %.3f s\n", t_first, t_done);
  EXPECT_LT(t_first, 0.5 * t_done);
  // Exactly the stored result.
  const std::string id = msgs.back()["id"];
  auto full = c.Get("/v1/results/" + id + "/gestures.json");
  ASSERT_TRUE(full);
  ASSERT_EQ(full->status, 200);
  EXPECT_EQ(json::parse(full->body)["keypoints"], streamed);
  // Server-Sent Events framing of the same messages.
  auto sse = c.Post("/v1/gestures?stream=sse&seed=9", form(wav(1.0), {}));
  ASSERT_TRUE(sse);
  ASSERT_EQ(sse->status, 200);
  EXPECT_EQ(sse->get_header_value("Content-Type"), "text/event-stream");
  EXPECT_EQ(sse->body.rfind("event: start\ndata: {", 0), 0u) << sse->body.substr(0, 100);
  EXPECT_NE(sse->body.find("event: frames\ndata: "), std::string::npos);
  EXPECT_NE(sse->body.find("event: done\ndata: "), std::string::npos);
}

TEST_F(ServeApi, SayReturnsSpeechWordsAndGestures) {
  auto c = client(srv());
  const std::string text = "Hello there. This is a short test.";
  auto r = c.Post("/v1/say", json{{"text", text}, {"seed", 3}, {"speaker", "1"}, {"audio", "base64"}}.dump(),
                  "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  json j = json::parse(r->body);
  ASSERT_TRUE(j["audio"].contains("url"));
  EXPECT_GT(j["audio"]["seconds"].get<double>(), 1.0);
  EXPECT_GT(j["audio"]["base64"].get<std::string>().size(), 1000u);
  EXPECT_EQ(j["words"].size(), 7u);
  EXPECT_EQ(j["gestures"]["n_frames"], j["done"]["n_frames"]);
  auto wavr = c.Get(j["audio"]["url"].get<std::string>());
  ASSERT_TRUE(wavr);
  ASSERT_EQ(wavr->status, 200);
  EXPECT_EQ(wavr->body.rfind("RIFF", 0), 0u);
  // As `ha2g say` with the same seed and speaker.
  const std::string out = dir() + "/cli_say";
  std::string log;
  ASSERT_EQ(ha2g::test::run(exe() + " say -q \"" + text + "\" --model " + model_path() +
                                " --seed 3 --speaker 1 --formats json --out " + out, &log),
            0)
      << log;
  EXPECT_EQ(j["gestures"]["keypoints"], json::parse(slurp_file(out + "/gestures.json"))["keypoints"]);
  EXPECT_EQ(wavr->body, slurp_file(out + "/speech.wav"));
  // Streaming say: the start message points at the speech before the frames arrive. (espeak-ng carries
  // state from one utterance to the next within a process: the same text comes out a few ms longer or
  // shorter the second time, so this one is compared with its own stored result.)
  auto s = c.Post("/v1/say?stream=1", json{{"text", text}, {"seed", 3}, {"speaker", "1"}}.dump(), "application/json");
  ASSERT_TRUE(s);
  ASSERT_EQ(s->status, 200);
  auto msgs = ndjson(s->body);
  ASSERT_GE(msgs.size(), 3u);
  EXPECT_EQ(msgs[0]["type"], "start");
  EXPECT_TRUE(msgs[0]["audio"].contains("url"));
  EXPECT_EQ(msgs[0]["words"].size(), 7u);
  EXPECT_NEAR(msgs.back()["audio_seconds"].get<double>(), j["audio"]["seconds"].get<double>(), 0.05);
  auto stored = c.Get(msgs.back()["downloads"]["json"].get<std::string>());
  ASSERT_TRUE(stored);
  EXPECT_EQ(stream_keypoints(msgs), json::parse(stored->body)["keypoints"]);
}

TEST_F(ServeApi, ResultsDownloadRenderAndDelete) {
  auto c = client(srv());
  auto r = c.Post("/v1/gestures?stream=1", form(wav(2.0), {}));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json done = ndjson(r->body).back();
  ASSERT_EQ(done["type"], "done");
  const std::string id = done["id"];
  auto meta = c.Get("/v1/results/" + id);
  ASSERT_TRUE(meta);
  EXPECT_EQ(json::parse(meta->body)["complete"], true);
  for (const auto& [name, magic] : std::vector<std::pair<std::string, std::string>>{
           {"gestures.bvh", "HIERARCHY"}, {"gestures.npy", "\x93NUMPY"}, {"audio.wav", "RIFF"}}) {
    auto f = c.Get(done["downloads"][name == "audio.wav" ? "audio" : name.substr(9)].get<std::string>());
    ASSERT_TRUE(f) << name;
    EXPECT_EQ(f->status, 200) << name;
    EXPECT_EQ(f->body.rfind(magic, 0), 0u) << name;
  }
  auto v = c.Get("/v1/results/" + id + "/gestures.mp4");  // rendered on demand
  ASSERT_TRUE(v);
  ASSERT_EQ(v->status, 200) << v->body;
  EXPECT_EQ(v->body.substr(4, 4), "ftyp");
  EXPECT_EQ(c.Get("/v1/results/" + id + "/../../etc/passwd")->status, 404);
  EXPECT_EQ(c.Get("/v1/results/" + id + "/secret.txt")->status, 404);
  EXPECT_EQ(c.Get("/v1/results/0123456789abcdef0123456789abcdef/gestures.json")->status, 404);
  EXPECT_EQ(c.Delete("/v1/results/" + id)->status, 204);
  EXPECT_EQ(c.Get("/v1/results/" + id + "/gestures.json")->status, 404);
}

// Every kind of bad input: the right 4xx with a JSON error, and the server keeps serving.
TEST_F(ServeApi, BadInputGetsTheRightStatus) {
  auto c = client(srv());
  auto expect = [&](const httplib::Result& r, int status, const std::string& part, const char* what) {
    ASSERT_TRUE(r) << what;
    EXPECT_EQ(r->status, status) << what << ": " << r->body;
    json j = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object() && j.contains("error")) << what << ": " << r->body;
    EXPECT_NE(j["error"].get<std::string>().find(part), std::string::npos) << what << ": " << j["error"];
  };
  expect(c.Post("/v1/gestures", "this is not audio at all, just text", "audio/wav"), 415, "not audio", "not audio");
  {
    const std::string empty = dir() + "/empty.wav";
    ha2g::write_wav(empty, std::vector<float>{}, 16000);
    expect(c.Post("/v1/gestures", slurp_file(empty), "audio/wav"), 422, "no audio samples", "empty audio");
  }
  expect(c.Post("/v1/gestures", "", "audio/wav"), 400, "no audio", "empty body");
  expect(c.Post("/v1/gestures", form(wav(25.0), {})), 413, "--max-seconds", "too long");
  expect(c.Post("/v1/gestures", form(wav(1.0), {{"speaker", "nobody"}})), 400, "speaker", "unknown speaker");
  expect(c.Post("/v1/gestures", form(wav(1.0), {{"speaker", "999"}})), 400, "speaker", "speaker out of range");
  expect(c.Post("/v1/gestures", form(wav(1.0), {{"format", "gif"}})), 400, "format", "bad format");
  expect(c.Post("/v1/gestures", form(wav(1.0), {{"seed", "-3"}})), 400, "seed", "bad seed");
  expect(c.Post("/v1/gestures", form(wav(1.0), {{"colour", "red"}})), 400, "unknown parameter", "unknown field");
  {
    auto items = form(wav(1.0), {});
    items.push_back({"words", "this is not a word file {", "w.json", "application/json"});
    expect(c.Post("/v1/gestures", items), 400, "words", "bad words");
  }
  expect(c.Post("/v1/say", "{\"text\": \"hello", "application/json"), 400, "malformed JSON", "malformed JSON");
  expect(c.Post("/v1/say", "[1, 2]", "application/json"), 400, "JSON object", "not an object");
  expect(c.Post("/v1/say", "{\"voice\": \"en\"}", "application/json"), 400, "text", "no text");
  expect(c.Post("/v1/say", "{\"text\": \"hi\", \"volume\": 3}", "application/json"), 400, "unknown parameter", "unknown key");
  expect(c.Post("/v1/say", "{\"text\": \"hi\", \"voice\": \"../../x\"}", "application/json"), 400, "voice", "bad voice");
  expect(c.Post("/v1/say", "{\"text\": \"hi\", \"voice\": \"xx-nope\"}", "application/json"), 400, "say", "unknown voice");
  expect(c.Post("/v1/say", httplib::MultipartFormDataItems{{"text", "hi", "", ""}}), 415, "JSON body", "say as a form");
  expect(c.Get("/v1/gestures"), 405, "POST", "wrong method");
  // An upload over --max-upload-mb (2 MB here) is refused while it is read.
  {
    const std::string big = dir() + "/big.wav";
    write_test_wav(big, 70.0);  // 2.2 MB
    expect(c.Post("/v1/gestures", form(big, {})), 413, "larger than", "upload too large");
  }
  auto h = c.Get("/v1/health");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
}

// A 2 GB upload is refused from its headers: the answer comes at once, nothing is read.
TEST_F(ServeApi, HugeUploadIsRefusedBeforeReading) {
  RawConnection raw(srv().port());
  ASSERT_TRUE(raw.ok());
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(raw.send(std::string("POST /v1/gestures HTTP/1.1\r\nHost: localhost\r\nAuthorization: Bearer ") + kToken +
                       "\r\nContent-Type: audio/wav\r\nContent-Length: 2147483648\r\n\r\nRIFF"));
  std::string resp = raw.read(10, "}\n");
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(status_of(resp), 413) << resp;
  EXPECT_NE(resp.find("2.0 GB"), std::string::npos) << resp;
  EXPECT_LT(dt, 1.5);
  raw.read(3);
  EXPECT_TRUE(raw.peer_closed()) << "the connection must be closed after refusing the body";
}

TEST_F(ServeApi, TruncatedAndStalledUploads) {
  const std::string head = std::string("POST /v1/gestures HTTP/1.1\r\nHost: localhost\r\nAuthorization: Bearer ") + kToken +
                           "\r\nContent-Type: audio/wav\r\nContent-Length: 100000\r\n\r\n";
  const std::string bytes = slurp_file(wav(1.0)).substr(0, 5000);
  {
    // Truncated: the client sends part of the body and goes away. (No answer can reach it; what matters is
    // that the server cleans up and carries on.)
    RawConnection raw(srv().port());
    ASSERT_TRUE(raw.send(head + bytes));
    raw.close();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    for (const auto& e : fs::recursive_directory_iterator(dir() + "/tmp"))
      EXPECT_NE(e.path().filename(), "upload.bin") << "the truncated upload must be removed";
  }
  {
    // Stalled body (slow loris): the server gives up after --read-timeout (2 s) with 408.
    RawConnection raw(srv().port());
    ASSERT_TRUE(raw.send(head + bytes));
    const auto t0 = std::chrono::steady_clock::now();
    std::string resp = raw.read(10, "}\n");
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(status_of(resp), 408) << resp;
    EXPECT_LT(dt, 6.0);
  }
  {
    // Stalled headers: the connection is closed after the read timeout; meanwhile others are served.
    RawConnection raw(srv().port());
    ASSERT_TRUE(raw.send("POST /v1/gestures HTTP/1.1\r\nHost: localhost\r\nX-Slow: "));
    auto h = client(srv()).Get("/v1/health");
    ASSERT_TRUE(h);
    EXPECT_EQ(h->status, 200);
    const auto t0 = std::chrono::steady_clock::now();
    raw.read(10);
    EXPECT_TRUE(raw.peer_closed());
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 6.0);
  }
  auto h = client(srv()).Get("/v1/health");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
}

// Client file names never become paths; nothing is written outside the server's temporary folder, and
// failed requests leave nothing behind.
TEST_F(ServeApi, FileNamesStayInsideTheTemporaryFolder) {
  const std::string evil = "/tmp/ha2g_serve_evil_" + std::to_string(::getpid()) + ".wav";
  fs::remove(evil);
  auto c = client(srv());
  auto r = c.Post("/v1/gestures", form(wav(1.0), {}, "../../../../../.." + evil));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_FALSE(fs::exists(evil));
  EXPECT_EQ(json::parse(r->body)["audio"]["file"], fs::path(evil).filename().string());
  auto bad = c.Post("/v1/gestures", form(wav(1.0), {{"format", "nope"}}, "../x.wav"));
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  // Only the server's own folder exists under --temp-dir, holding only finished results.
  std::vector<fs::path> tops(fs::directory_iterator(dir() + "/tmp"), fs::directory_iterator());
  ASSERT_EQ(tops.size(), 1u);
  EXPECT_EQ(tops[0].filename().string().rfind("ha2g-serve-", 0), 0u);
  for (const auto& e : fs::recursive_directory_iterator(tops[0])) {
    EXPECT_NE(e.path().filename(), "upload.bin") << "uploads are removed once decoded";
    if (e.is_regular_file())
      EXPECT_TRUE(e.path().extension() == ".json" || e.path().extension() == ".npy" || e.path().extension() == ".bvh" ||
                  e.path().extension() == ".wav" || e.path().extension() == ".mp4")
          << e.path();
  }
}

// ---- load and faults: each test has its own server -------------------------------------------------

TEST(ServeLoad, EightClientsTwentyRequestsEachNoFailureNoLeak) {
  const std::string dir = ha2g::test::temp_dir("serve_load");
  ServerProcess srv;
  ASSERT_TRUE(srv.start(dir + "/tmp", {"--model", model_path(), "--token", kToken, "--queue", "16", "-q"})) << srv.log();
  const std::vector<double> sizes = {0.3, 0.6, 1.0, 1.6, 2.2};  // one chunk each: the suite stays short
  std::vector<std::string> files;
  for (size_t i = 0; i < sizes.size(); ++i)
    files.push_back(write_test_wav(dir + "/s" + std::to_string(i) + ".wav", sizes[i], 16000, uint32_t(i + 1)));

  constexpr int kClients = 8, kPerClient = 20;
  std::mutex m;
  std::vector<double> latencies;
  std::vector<std::string> failures;
  std::atomic<int> done{0};
  std::atomic<uint64_t> rss_after_20{0};
  auto worker = [&](int ci) {
    auto c = client(srv);
    for (int k = 0; k < kPerClient; ++k) {
      const int pick = (ci * 7 + k * 3) % int(files.size());
      const char* format = k % 5 == 1 ? "npy" : k % 7 == 2 ? "bvh" : "json";
      const bool stream = k % 6 == 3;
      const auto t0 = std::chrono::steady_clock::now();
      auto r = c.Post(std::string("/v1/gestures?format=") + format + (stream ? "&stream=1" : ""),
                      // asr off: the load on the model and the server is measured, not the recognizer's
                      form(files[size_t(pick)], {{"seed", std::to_string(ci * 100 + k)}, {"asr", "off"}}));
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::lock_guard<std::mutex> lk(m);
      if (!r || r->status != 200 || (stream && r->body.find("\"type\":\"done\"") == std::string::npos)) {
        failures.push_back(r ? std::to_string(r->status) + " " + r->body.substr(0, 200) : httplib::to_string(r.error()));
      } else {
        latencies.push_back(dt);
      }
      if (++done == 20) rss_after_20 = srv.rss_bytes();
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  for (int i = 0; i < kClients; ++i) threads.emplace_back(worker, i);
  for (auto& t : threads) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const uint64_t rss_end = srv.rss_bytes();
  EXPECT_TRUE(failures.empty()) << failures.size() << " failed, first: " << (failures.empty() ? "" : failures[0]);
  ASSERT_EQ(latencies.size(), size_t(kClients * kPerClient));
  std::sort(latencies.begin(), latencies.end());
  const double p50 = latencies[latencies.size() / 2], p95 = latencies[latencies.size() * 95 / 100];
  std::printf("load: %d requests from %d clients in %.1f s: latency p50 %.3f s, p95 %.3f s, max %.3f s; "
              "RSS %.1f MB after 20, %.1f MB at the end (%.2fx)\n",
              kClients * kPerClient, kClients, wall, p50, p95, latencies.back(), rss_after_20 / 1e6, rss_end / 1e6,
              double(rss_end) / double(std::max<uint64_t>(1, rss_after_20)));
  EXPECT_LE(double(rss_end), 1.2 * double(rss_after_20));
  auto met = client(srv).Get("/metrics");
  ASSERT_TRUE(met);
  EXPECT_EQ(metric(met->body, "ha2g_generations_total"), kClients * kPerClient);
  EXPECT_EQ(metric(met->body, "ha2g_jobs_failed_total"), 0);
  EXPECT_EQ(srv.stop(SIGTERM), 0) << srv.log();
  EXPECT_TRUE(fs::is_empty(dir + "/tmp")) << "the server's temporary folder must be gone after exit";
}

TEST(ServeFaults, ClientVanishingMidStreamDoesNotStallTheServer) {
  const std::string dir = ha2g::test::temp_dir("serve_vanish");
  ServerProcess srv;
  ASSERT_TRUE(srv.start(dir + "/tmp", {"--model", model_path(), "--token", kToken, "--max-seconds", "120"})) << srv.log();
  const std::string audio = write_test_wav(dir + "/long.wav", 90.0);
  const std::string boundary = "b0undary";
  const std::string body = "--" + boundary + "\r\nContent-Disposition: form-data; name=\"audio\"; filename=\"l.wav\"\r\n\r\n" +
                           slurp_file(audio) + "\r\n--" + boundary + "--\r\n";
  {
    RawConnection raw(srv.port());
    ASSERT_TRUE(raw.send("POST /v1/gestures?stream=1&asr=off HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + std::string(kToken) +
                         "\r\nContent-Type: multipart/form-data; boundary=" + boundary +
                         "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body));
    std::string got = raw.read(60, "\"type\":\"frames\"");
    ASSERT_NE(got.find("\"type\":\"frames\""), std::string::npos) << got.substr(0, 300);
  }  // gone, 43 chunks before the end
  auto c = client(srv);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Post("/v1/gestures", form(write_test_wav(dir + "/short.wav", 1.0), {}));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("a request right after a client vanished mid-stream took %.2f s\n", dt);
  int64_t cancelled = 0;
  for (int i = 0; i < 100 && cancelled < 1; ++i) {
    cancelled = metric(c.Get("/metrics")->body, "ha2g_jobs_cancelled_total");
    if (cancelled < 1) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(cancelled, 1) << "the abandoned generation must stop";
  EXPECT_EQ(metric(c.Get("/metrics")->body, "ha2g_streams_open"), 0);
  EXPECT_EQ(srv.stop(SIGTERM), 0) << srv.log();
}

TEST(ServeFaults, FullQueueAnswers503WithRetryAfter) {
  const std::string dir = ha2g::test::temp_dir("serve_busy");
  ServerProcess srv;
  ASSERT_TRUE(srv.start(dir + "/tmp", {"--model", model_path(), "--workers", "1", "--queue", "1", "-q"})) << srv.log();
  const std::string audio = write_test_wav(dir + "/a.wav", 6.0);
  std::mutex m;
  std::vector<int> statuses;
  std::vector<std::string> retry_after;
  std::vector<std::thread> t;
  for (int i = 0; i < 4; ++i)
    t.emplace_back([&] {
      httplib::Client c(srv.host(), srv.port());
      c.set_read_timeout(120, 0);
      auto r = c.Post("/v1/gestures", form(audio, {}));
      std::lock_guard<std::mutex> lk(m);
      statuses.push_back(r ? r->status : -1);
      if (r && r->status == 503) retry_after.push_back(r->get_header_value("Retry-After"));
    });
  for (auto& x : t) x.join();
  EXPECT_EQ(std::count(statuses.begin(), statuses.end(), 200) + std::count(statuses.begin(), statuses.end(), 503), 4);
  EXPECT_GE(std::count(statuses.begin(), statuses.end(), 503), 1);
  EXPECT_GE(std::count(statuses.begin(), statuses.end(), 200), 1);
  for (const auto& ra : retry_after) EXPECT_GE(std::atoi(ra.c_str()), 1);
  EXPECT_EQ(srv.stop(SIGTERM), 0) << srv.log();
}

TEST(ServeFaults, SigtermFinishesInFlightRequestsAndExitsZero) {
  const std::string dir = ha2g::test::temp_dir("serve_term");
  ServerProcess srv;
  ASSERT_TRUE(srv.start(dir + "/tmp", {"--model", model_path(), "--workers", "1"})) << srv.log();
  const std::string audio = write_test_wav(dir + "/a.wav", 6.0);
  int plain = 0, streamed = 0;
  std::string stream_body, plain_body, plain_error;
  auto metrics_say = [&](const char* name, int64_t want) {
    for (int i = 0; i < 400; ++i) {
      auto met = client(srv, false).Get("/metrics");
      if (met && metric(met->body, name) == want) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return false;
  };
  // A stream generating, then a plain request queued behind it: the plain one finishes last, so its
  // body is written while the drain ends (a body cut off by the stopping server would fail here).
  std::thread b([&] {
    auto r = client(srv, false).Post("/v1/gestures?stream=1", form(audio, {}));
    streamed = r ? r->status : -1;
    if (r) stream_body = r->body;
  });
  EXPECT_TRUE(metrics_say("ha2g_jobs_running", 1));
  std::thread a([&] {
    auto r = client(srv, false).Post("/v1/gestures", form(audio, {}));
    plain = r ? r->status : -1;
    if (r) plain_body = r->body;
    if (!r) plain_error = httplib::to_string(r.error());
  });
  EXPECT_TRUE(metrics_say("ha2g_queue_length", 1)) << "the second request must be queued when the signal comes";
  ::kill(srv.pid(), SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto late = client(srv, false).Post("/v1/gestures", form(audio, {}));
  EXPECT_TRUE(!late || late->status == 503) << "new work is refused while draining";
  const int rc = srv.wait_exit(120);
  a.join();
  b.join();
  EXPECT_EQ(rc, 0) << srv.log();
  EXPECT_EQ(plain, 200) << plain_error << "\n" << srv.log();
  if (plain == 200) EXPECT_EQ(json::parse(plain_body)["n_frames"], 90) << "the whole body";
  EXPECT_EQ(streamed, 200);
  EXPECT_NE(stream_body.find("\"type\":\"done\""), std::string::npos) << "the stream in flight must be finished";
  EXPECT_TRUE(fs::is_empty(dir + "/tmp"));
}
