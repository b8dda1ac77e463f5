// Long-audio gesture synthesis (see generate.h).
#include "infer/generate.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <unordered_map>

#include "common/error.h"
#include "common/progress.h"
#include "model/forward.h"
#include "skeleton/skeleton.h"
#include "text/vocab.h"

namespace ha2g {

namespace {

// Chunks per batch of the text encoders (at batch 1 the six of them took a third of a chunk's time) and of
// the audio encoder, whose convolutions run about as fast per chunk at batch 2 as at 8 (2 cores) while its
// activations are ~10 MB per chunk. bench_generate (full size, 60 s, interleaved runs): audio batch 8
// 1.36–1.49 s and 505 MB peak RSS, 2: 1.43–1.52 s and 425 MB, 1: 1.44–1.55 s and 420 MB.
constexpr int64_t kChunkBatch = 8;
constexpr int64_t kAudioBatch = 2;
// Spectrogram frames per block of the log-mel pass: each block's STFT temporaries (~40 MB at 2048 frames)
// stay small beside the model.
constexpr int64_t kSpoolBlock = 512;

torch::Tensor row(const torch::Tensor& t, int64_t i) { return t.defined() ? t.narrow(0, i, 1) : t; }

// Row i of a batch's audio side, as the window of that chunk alone would have it.
WindowAudio chunk_rows(const WindowAudio& a, int64_t i) {
  WindowAudio r;
  const AudioFeatures& f = a.features;
  r.features.weight = row(f.weight, i);
  r.features.low = row(f.low, i);
  r.features.mid = row(f.mid, i);
  r.features.high = row(f.high, i);
  for (const auto& b : f.blend) r.features.blend.push_back(row(b, i));
  r.features.style_logits = row(f.style_logits, i);
  r.features.layer3 = row(f.layer3, i);
  r.features.layer4 = row(f.layer4, i);
  for (const auto& l : a.levels) r.levels.push_back(row(l, i));
  return r;
}

}  // namespace

ChunkGeometry chunk_geometry(const ModelConfig& cfg, const MelOptions& mel) {
  ChunkGeometry g;
  g.n_poses = cfg.n_poses;
  g.n_pre = cfg.n_pre_poses;
  g.fps = double(cfg.motion_resampling_framerate);
  g.sample_rate = mel.sample_rate;
  g.hop = mel.hop_length;
  g.n_mels = cfg.n_mels;
  g.slice_frames = cfg.spec_frames;
  return g;
}

MelOptions model_mel_options(const ModelConfig& cfg) {
  MelOptions mo;
  mo.n_mels = int(cfg.n_mels);
  mo.float16_output = true;  // the dataset's float16 rounding (DESIGN §8)
  return mo;
}

ChunkPlan plan_chunks(int64_t n_samples, const ChunkGeometry& g, bool bins_quirk) {
  require(n_samples > 0 && g.sample_rate > 0, "audio", "no samples");
  require(g.n_poses > g.n_pre && g.n_pre >= 0 && g.fps > 0 && g.hop > 0, "chunk geometry",
          "needs n_poses > n_pre_poses >= 0, fps > 0 and hop > 0");
  ChunkPlan p;
  // The published arithmetic, in the same double operations.
  const double clip_length = double(n_samples) / double(g.sample_rate);
  const double unit_time = g.unit_time(), stride_time = g.stride_time();
  p.n_chunks = clip_length < unit_time ? 1 : int64_t(std::ceil((clip_length - unit_time) / stride_time)) + 1;
  p.total_frames = g.n_poses + (g.n_poses - g.n_pre) * (p.n_chunks - 1);
  p.audio_frames = std::clamp<int64_t>(int64_t(std::ceil(clip_length * g.fps - 1e-9)), 1, p.total_frames);
  for (int64_t i = 0; i < p.n_chunks; ++i) {
    const double start_time = double(i) * stride_time;
    int64_t s = bins_quirk ? int64_t(std::floor(start_time / clip_length * double(g.n_mels)))
                           : int64_t(std::floor(start_time * g.sample_rate / g.hop));
    p.spec_start.push_back(std::max<int64_t>(0, s));
  }
  return p;
}

std::vector<int64_t> chunk_word_slots(const std::vector<Word>& words,
                                      const std::function<int64_t(const std::string&)>& index_of, int64_t chunk,
                                      const ChunkGeometry& g) {
  const double t0 = double(chunk) * g.stride_time();
  const double t_end = t0 + g.unit_time();
  // (t_end − t0) is not unit_time in floating point (6.0 + 34/15 − 6.0 < 34/15): the published division.
  return frame_word_slots(words, index_of, t0, t_end, g.n_poses, (t_end - t0) / double(g.n_poses));
}

std::function<int64_t(const std::string&)> make_word_index(const std::vector<std::string>& words) {
  if (words.empty()) return nullptr;
  auto map = std::make_shared<std::unordered_map<std::string, int64_t>>();
  for (size_t i = 0; i < words.size(); ++i) map->emplace(words[i], int64_t(i));
  return [map](const std::string& w) -> int64_t {
    auto it = map->find(w);
    return it == map->end() ? Vocab::kUnk : it->second;
  };
}

int64_t resolve_generation_speaker(const GenerateOptions& opt, int64_t n_speakers, std::mt19937_64& rng) {
  const int64_t n_spk = std::max<int64_t>(n_speakers, 1);
  int64_t speaker = opt.speaker;
  if (speaker < 0 || (speaker == 0 && opt.quirks.speaker0_random)) {
    const int64_t lo = opt.quirks.speaker0_random ? 0 : std::min<int64_t>(1, n_spk - 1);
    speaker = std::uniform_int_distribution<int64_t>(lo, n_spk - 1)(rng);
  }
  require(speaker < n_spk, "--speaker",
          "speaker id " + std::to_string(speaker) + " is out of range (the model has " + std::to_string(n_spk) +
              " speaker rows, ids 0.." + std::to_string(n_spk - 1) + ")");
  return speaker;
}

torch::Tensor run_chunk_loop(const ChunkPlan& plan, const ChunkLoop& loop, int64_t speaker, const GenerateOptions& opt) {
  const int64_t n_poses = loop.n_poses, n_pre = loop.n_pre, P = loop.pose_dim;
  require(n_poses > n_pre && n_pre >= 0 && P > 0 && bool(loop.forward), "chunk loop", "invalid chunk layout");
  torch::Tensor seed = torch::zeros({1, n_pre, P});
  if (opt.seed_poses.defined()) {
    require(opt.seed_poses.dim() == 2 && opt.seed_poses.size(0) >= n_pre && opt.seed_poses.size(1) == P,
            "seed poses", "expected (≥ " + std::to_string(n_pre) + ", " + std::to_string(P) + "), got " +
                              shape_str(opt.seed_poses.sizes().vec()));
    seed = opt.seed_poses.slice(0, 0, n_pre).to(torch::kFloat32).unsqueeze(0).clone();
    require(torch::isfinite(seed).all().item<bool>(), "seed poses", "contain NaN or Inf");
  }

  // The whole output, or (opt.keep_output off) a window of the current chunk's frames: frames before
  // base = i·(n_poses − n_pre) are final and already handed to opt.on_frames by then.
  const bool keep = opt.keep_output || bool(loop.after_chunk);
  require(keep || bool(opt.on_frames), "chunk loop", "keep_output off needs on_frames");
  torch::Tensor result = torch::zeros({keep ? plan.total_frames : n_poses, P}, torch::kFloat32);
  {
    torch::InferenceMode guard;
    Progress bar("generate", plan.n_chunks, opt.progress);
    // Frames [0, emitted) went to opt.on_frames; the output ends at `limit` once trimmed.
    const int64_t limit = opt.trim_to_audio ? plan.audio_frames : plan.total_frames;
    int64_t emitted = 0;
    for (int64_t i = 0; i < plan.n_chunks; ++i) {
      torch::Tensor o = loop.forward(i, seed).to(torch::kCPU, torch::kFloat32);
      require(o.dim() == 2 && o.size(0) == n_poses && o.size(1) == P, "chunk loop",
              "a chunk's forward returned " + shape_str(o.sizes().vec()));
      // Seeds of the next chunk: the last n_pre raw frames of this one (before any blending).
      seed = o.slice(0, n_poses - n_pre, n_poses).unsqueeze(0).clone();
      const int64_t base = i * (n_poses - n_pre);
      const int64_t at = keep ? base : 0;  // where frame `base` is in `result`
      if (i > 0) {
        // The window's last n_pre frames (the previous chunk's tail) move to its front.
        if (!keep) result.narrow(0, 0, n_pre).copy_(result.narrow(0, n_poses - n_pre, n_pre).clone());
        // The published cross-fade in float32: prev·(n−j)/(n+1) + next·(j+1)/(n+1).
        for (int64_t j = 0; j < n_pre; ++j) {
          torch::Tensor prev = result[at + j];
          torch::Tensor next = o[j];
          result[at + j].copy_(prev.mul(double(n_pre - j)).div(double(n_pre + 1)) +
                               next.mul(double(j + 1)).div(double(n_pre + 1)));
        }
        result.narrow(0, at + n_pre, n_poses - n_pre).copy_(o.narrow(0, n_pre, n_poses - n_pre));
      } else {
        result.narrow(0, 0, n_poses).copy_(o);
      }
      if (loop.after_chunk) loop.after_chunk(result, i);
      if (opt.on_frames) {
        // Everything before this chunk's last n_pre frames is final (the next chunk blends those).
        const bool last = i + 1 == plan.n_chunks;
        const int64_t end = std::min(limit, last ? plan.total_frames : base + n_poses - n_pre);
        if (end > emitted) {
          FrameBlock b;
          b.first = emitted;
          {
            torch::InferenceMode off(false);  // a normal tensor: the receiver may keep and modify it
            b.normalized = result.narrow(0, emitted - base + at, end - emitted).clone();
          }
          b.chunk = i;
          b.n_chunks = plan.n_chunks;
          b.total_frames = limit;
          b.speaker = speaker;
          emitted = end;
          opt.on_frames(b);
        }
      }
      bar.step();
    }
    bar.finish();
  }  // InferenceMode
  if (!keep) return torch::Tensor();
  return opt.trim_to_audio ? result.narrow(0, 0, plan.audio_frames).clone() : result;
}

namespace {
// The spectrogram as the chunk loop reads it: its length, its floor (what pads a slice past the end) and
// its frames [f0, f0 + n) as (n_mels, n) float32 or float16 — a tensor in memory or a LogMelSpool.
struct SpecFrames {
  int64_t n_frames = 0;
  int64_t n_mels = 0;
  float silence = 0;
  std::function<torch::Tensor(int64_t f0, int64_t n)> read;
};

SpecFrames spec_frames_of(const LogMelSpool& spool) {
  SpecFrames f;
  f.n_frames = spool.n_frames();
  f.n_mels = spool.n_mels();
  f.silence = spool.min_value();
  f.read = [&spool](int64_t f0, int64_t n) { return spool.frames(f0, n); };
  return f;
}

GenerateResult generate_from_frames(HA2GModel& model, const SpecFrames& spec, int64_t n_samples, int sample_rate,
                                    const GenerateOptions& opt, const std::function<void(const ChunkTrace&)>& trace) {
  const auto t_begin = std::chrono::steady_clock::now();
  const ModelConfig& cfg = model->config();
  const int L = model->n_levels();
  const int64_t n_poses = cfg.n_poses;
  require(spec.n_mels == cfg.n_mels && spec.n_frames > 0, "spectrogram",
          "expected (" + std::to_string(cfg.n_mels) + ", T), got (" + std::to_string(spec.n_mels) + ", " +
              std::to_string(spec.n_frames) + ")");
  require(!model->is_training(), "generate", "the model must be in eval mode");
  const torch::Device dev = model->parameters().empty() ? torch::Device(torch::kCPU) : model->parameters()[0].device();

  ChunkGeometry geo = chunk_geometry(cfg, model_mel_options(cfg));
  geo.sample_rate = sample_rate;
  GenerateResult res;
  res.plan = plan_chunks(n_samples, geo, opt.quirks.spec_slice_bins_quirk);
  res.audio_seconds = double(n_samples) / sample_rate;
  const ChunkPlan& plan = res.plan;

  // Random state: one generator for the speaker draw and every ε, so --seed reproduces a run.
  std::mt19937_64 rng(opt.seed);
  torch::Generator gen = at::detail::createCPUGenerator(opt.seed);
  const int64_t speaker = resolve_generation_speaker(opt, cfg.n_speakers, rng);
  res.speaker = speaker;

  if (opt.eps.defined())
    require(opt.eps.dim() == 4 && opt.eps.size(0) >= plan.n_chunks && opt.eps.size(1) == L &&
                opt.eps.size(3) == cfg.z_size,
            "eps", "expected (n_chunks, levels, 1, z_size), got " + shape_str(opt.eps.sizes().vec()));

  const int64_t T = spec.n_frames, S = cfg.spec_frames;
  const float silence = spec.silence;
  torch::Tensor vid = torch::full({1}, speaker, torch::kInt64).to(dev);
  WindowPolicy policy;
  policy.generator = &gen;
  policy.quirks = &opt.quirks;

  // The audio encoder and every level's text encoder do not depend on earlier chunks: they run for a group
  // of chunks in one batch (encode_window_audio, text_encoder; at batch 1 the six text encoders took
  // a third of a chunk's time), and each chunk's window gets its rows. The cascade then runs chunk by chunk
  // (a chunk's seed poses are the previous chunk's output). The first group is a single chunk so that
  // the first frames come out early; later groups are bounded so memory does not grow with the input.
  int64_t g0 = 0, g1 = 0, a0 = 0, a1 = 0;
  torch::Tensor group_slices;  // (G, n_mels, S) the group's 70-frame slices
  WindowAudio group_audio;     // of chunks [a0, a1)
  torch::Tensor group_text;
  std::vector<torch::Tensor> group_text_feat;  // per level (G, n_poses, feat_size)
  const bool uses_text = cfg.input_context == InputContext::kBoth || cfg.input_context == InputContext::kText;
  ChunkLoop loop;
  loop.n_poses = n_poses;
  loop.n_pre = cfg.n_pre_poses;
  loop.pose_dim = cfg.pose_dim;
  loop.forward = [&](int64_t i, const torch::Tensor& seed) {
    if (i == g1) {
      g0 = i;
      g1 = std::min(plan.n_chunks, i + (i == 0 ? int64_t(1) : kChunkBatch));
      const int64_t G = g1 - g0;
      torch::Tensor slices = torch::full({G, cfg.n_mels, S}, silence, torch::kFloat32);
      std::vector<int64_t> slots_all;
      slots_all.reserve(size_t(G * n_poses));
      // The group's spectrogram frames, read once.
      int64_t lo = T, hi = 0;
      for (int64_t c = g0; c < g1; ++c) {
        const int64_t c0 = plan.spec_start[size_t(c)];
        if (c0 < T) lo = std::min(lo, c0), hi = std::max(hi, std::min(T, c0 + S));
      }
      const torch::Tensor frames = hi > lo ? spec.read(lo, hi - lo) : torch::Tensor();
      for (int64_t c = g0; c < g1; ++c) {
        // 70-frame slice; past the end of the input it is padded with silence (the spectrogram's floor).
        const int64_t c0 = plan.spec_start[size_t(c)];
        const int64_t avail = std::clamp<int64_t>(T - c0, 0, S);
        if (avail > 0) slices[c - g0].narrow(1, 0, avail).copy_(frames.narrow(1, c0 - lo, avail));
        std::vector<int64_t> slots(size_t(n_poses), 0);
        if (!opt.words.empty() && opt.word_index) slots = chunk_word_slots(opt.words, opt.word_index, c, geo);
        slots_all.insert(slots_all.end(), slots.begin(), slots.end());
      }
      group_text = torch::tensor(slots_all, torch::kInt64).view({G, n_poses});
      group_slices = slices;
      group_text_feat.clear();
      if (uses_text) {
        const torch::Tensor text_dev = group_text.to(dev);  // one copy for the six levels
        for (int k = 0; k < L; ++k) group_text_feat.push_back(model->generator(k)->text_encoder(text_dev));
      }
    }
    if (i >= a1) {
      // The audio encoder's own, smaller groups within the group's slices.
      a0 = i;
      a1 = std::min(g1, i + kAudioBatch);
      group_audio = encode_window_audio(model, group_slices.narrow(0, a0 - g0, a1 - a0).to(dev),
                                        vid.repeat({a1 - a0}));
    }
    torch::Tensor text = group_text.narrow(0, i - g0, 1);
    WindowInputs in;
    in.audio = chunk_rows(group_audio, i - a0);
    in.text = text.to(dev);
    for (const auto& f : group_text_feat) in.text_feat.push_back(f.narrow(0, i - g0, 1));
    in.vid = vid;
    in.seed = seed.to(dev);
    if (opt.eps.defined() && cfg.z_type != ZType::kNone)
      for (int k = 0; k < L; ++k) in.eps.push_back(opt.eps[i][k].reshape({1, cfg.z_size}).to(dev, torch::kFloat32));
    WindowOutput w = forward_window(model, in, policy);
    if (trace) {
      ChunkTrace ct;
      ct.index = i;
      ct.spec_start = plan.spec_start[size_t(i)];
      ct.text = text;
      ct.out = &w.cascade;
      trace(ct);
    }
    return w.final_out()[0];  // (n_poses, P)
  };
  res.normalized = run_chunk_loop(plan, loop, speaker, opt);
  res.n_frames = opt.trim_to_audio ? plan.audio_frames : plan.total_frames;
  res.compute_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
  return res;
}
}  // namespace

GenerateResult generate_from_spectrogram(HA2GModel& model, const torch::Tensor& spec, int64_t n_samples,
                                         int sample_rate, const GenerateOptions& opt,
                                         const std::function<void(const ChunkTrace&)>& trace) {
  require(spec.defined() && spec.dim() == 2 && spec.size(1) > 0, "spectrogram",
          "expected (n_mels, T), got " + (spec.defined() ? shape_str(spec.sizes().vec()) : std::string("nothing")));
  // Half-precision spectrograms stay half: each group's frames are converted.
  const torch::Tensor spec_cpu =
      spec.to(torch::kCPU, spec.scalar_type() == torch::kHalf ? torch::kHalf : torch::kFloat32).contiguous();
  SpecFrames f;
  f.n_mels = spec_cpu.size(0);
  f.n_frames = spec_cpu.size(1);
  f.silence = spec_cpu.min().item<float>();
  f.read = [&spec_cpu](int64_t f0, int64_t n) { return spec_cpu.narrow(1, f0, n); };
  return generate_from_frames(model, f, n_samples, sample_rate, opt, trace);
}

namespace {
int64_t input_frames(int64_t n_samples, int rate, double fps) {
  return std::max<int64_t>(1, int64_t(std::ceil(double(n_samples) / rate * fps - 1e-9)));
}

// The result's length and times for `n_real` samples of input (after any padding).
void trim_to_input(GenerateResult& r, int64_t n_real, int rate, double fps, const GenerateOptions& opt,
                   std::chrono::steady_clock::time_point t_begin) {
  r.audio_seconds = double(n_real) / rate;
  if (opt.trim_to_audio) {
    const int64_t frames = std::min(input_frames(n_real, rate, fps), r.n_frames);
    if (r.normalized.defined()) r.normalized = r.normalized.narrow(0, 0, frames).clone();
    r.plan.audio_frames = frames;
    r.n_frames = frames;
  }
  r.compute_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
}

// Fewer samples than this are padded with silence to it (generate_padded).
int64_t padded_length(const ModelConfig& cfg, const MelOptions& mo) {
  return std::max<int64_t>(int64_t(std::floor(chunk_geometry(cfg, mo).unit_time() * mo.sample_rate)),
                           (cfg.spec_frames - 1) * mo.hop_length);
}
}  // namespace

GenerateResult generate_padded(const ModelConfig& cfg, const std::vector<float>& samples_16k, const GenerateOptions& opt,
                               const PaddedGenerate& run) {
  const auto t_begin = std::chrono::steady_clock::now();
  require(!samples_16k.empty(), "audio", "no samples");
  // Shorter input is padded with silence to just under one chunk (34/15 s → 36266 samples: still one chunk
  // by the published count, and its spectrogram has the 70 frames of a slice).
  const MelOptions mo = model_mel_options(cfg);
  const int kRate = mo.sample_rate;
  const int64_t min_samples = padded_length(cfg, mo);
  const int64_t n_real = int64_t(samples_16k.size());
  std::vector<float> padded;
  const float* x = samples_16k.data();
  int64_t n = n_real;
  if (n_real < min_samples) {
    padded = samples_16k;
    padded.resize(size_t(min_samples), 0.f);
    n = min_samples;
    x = padded.data();
  }
  GenerateOptions o = opt;
  const double fps = double(cfg.motion_resampling_framerate);
  const int64_t real_frames = input_frames(n_real, kRate, fps);
  if (opt.on_frames && opt.trim_to_audio) {
    // Padded short input: the chunk loop trims to the padded length; cut the blocks to the real one.
    o.on_frames = [&opt, real_frames](const FrameBlock& b) {
      if (b.first >= real_frames) return;
      FrameBlock c = b;
      c.total_frames = std::min(b.total_frames, real_frames);
      if (b.first + b.normalized.size(0) > real_frames)
        c.normalized = b.normalized.narrow(0, 0, real_frames - b.first);
      opt.on_frames(c);
    };
  }
  GenerateResult r = run(x, n, o);
  trim_to_input(r, n_real, kRate, fps, opt, t_begin);
  return r;
}

GenerateResult generate_from_audio(HA2GModel& model, const std::vector<float>& samples_16k,
                                   const GenerateOptions& opt) {
  const ModelConfig& cfg = model->config();
  return generate_padded(cfg, samples_16k, opt, [&](const float* x, int64_t n, const GenerateOptions& o) {
    const MelOptions mo = model_mel_options(cfg);
    const LogMelSpool spool(samples_from_memory(x, n), mo, kSpoolBlock);
    return generate_from_frames(model, spec_frames_of(spool), n, mo.sample_rate, o, {});
  });
}

GenerateResult generate_from_stream(HA2GModel& model, const SampleSource& read, const GenerateOptions& opt) {
  const auto t_begin = std::chrono::steady_clock::now();
  const ModelConfig& cfg = model->config();
  const MelOptions mo = model_mel_options(cfg);
  // The first padded_length samples decide: shorter input is padded (generate_from_audio does it).
  const int64_t min_samples = padded_length(cfg, mo);
  std::vector<float> head(static_cast<size_t>(min_samples), 0.f);
  int64_t got = 0;
  while (got < min_samples) {
    const int64_t k = read(head.data() + got, min_samples - got);
    require(k >= 0 && k <= min_samples - got, "audio", "the sample source returned " + std::to_string(k));
    if (k == 0) break;
    got += k;
  }
  if (got < min_samples) {
    head.resize(size_t(got));
    return generate_from_audio(model, head, opt);
  }
  size_t at = 0;
  const SampleSource all = [&](float* dst, int64_t max) -> int64_t {
    if (at < head.size()) {
      const int64_t k = std::min<int64_t>(max, int64_t(head.size() - at));
      std::copy(head.begin() + int64_t(at), head.begin() + int64_t(at) + k, dst);
      at += size_t(k);
      if (at == head.size()) std::vector<float>().swap(head), at = 0;
      return k;
    }
    return read(dst, max);
  };
  const LogMelSpool spool(all, mo, kSpoolBlock);
  const int64_t n = spool.n_samples();
  GenerateResult r = generate_from_frames(model, spec_frames_of(spool), n, mo.sample_rate, opt, {});
  trim_to_input(r, n, mo.sample_rate, double(cfg.motion_resampling_framerate), opt, t_begin);
  return r;
}

}  // namespace ha2g
