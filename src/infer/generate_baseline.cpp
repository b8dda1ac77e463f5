// Long-audio synthesis with the baselines (see generate_baseline.h).
#include "infer/generate_baseline.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "audio/features.h"
#include "common/error.h"

namespace ha2g {

namespace {
// numpy.polyfit(x, y, 3) in the published smoothing.
constexpr int64_t kSmoothDegree = 3;
}  // namespace

BaselineChunkSizes baseline_chunk_sizes(const ChunkGeometry& g) {
  BaselineChunkSizes s;
  s.audio_samples = int64_t(g.unit_time() * g.sample_rate);                     // int(unit_time * audio_sr)
  s.spec_frames = int64_t(std::llround(g.unit_time() * g.sample_rate / g.hop));  // round(unit_time * sr / 512)
  return s;
}

void seq2seq_smooth_chunk(torch::Tensor& out, int64_t chunk, int64_t n_poses, int64_t n_pre) {
  const int64_t n_smooth = n_pre;
  int64_t start = n_pre + chunk * (n_poses - n_pre) - n_smooth, end = 0;
  if (start < 0) {
    start = 0;
    end = start + n_smooth * 2;
  } else {
    end = start + n_smooth * 3;
  }
  end = std::min(end, out.size(0));  // numpy slicing stops at the end
  const int64_t m = end - start;
  if (m <= 0) return;
  // The least-squares fit is the projection of y onto the span of the Vandermonde columns 1, x, x², x³:
  // Q·Qᵀ·y with Q from the reduced QR (polyfit's lstsq, in float64; fewer points than coefficients: exact).
  torch::Tensor x = torch::arange(m, torch::kFloat64).unsqueeze(1);
  torch::Tensor V = torch::cat({torch::ones_like(x), x, x.pow(2), x.pow(3)}, 1).narrow(1, 0, std::min(kSmoothDegree + 1, m));
  torch::Tensor Q = std::get<0>(torch::linalg_qr(V, "reduced"));
  torch::Tensor y = out.narrow(0, start, m).to(torch::kFloat64);
  out.narrow(0, start, m).copy_(Q.matmul(Q.transpose(0, 1).matmul(y)));
}

GenerateResult generate_baseline_from_audio(BaselineModel& model, const std::vector<float>& samples_16k,
                                            const GenerateOptions& opt) {
  const ModelConfig& cfg = model->config();
  require(!model->is_training(), "generate", "the model must be in eval mode");
  require(cfg.model != ModelKind::kSeq2Seq || cfg.n_poses >= 3 * cfg.n_pre_poses, "model config",
          "seq2seq smoothing needs n_poses >= 3 * n_pre_poses");
  return generate_padded(cfg, samples_16k, opt, [&](const float* x, int64_t n, const GenerateOptions& o) {
    const auto t_begin = std::chrono::steady_clock::now();
    const MelOptions mo = model_mel_options(cfg);
    const ChunkGeometry geo = chunk_geometry(cfg, mo);
    const BaselineChunkSizes sizes = baseline_chunk_sizes(geo);
    const torch::Device dev = model->parameters().empty() ? torch::Device(torch::kCPU) : model->parameters()[0].device();
    GenerateResult res;
    res.plan = plan_chunks(n, geo, o.quirks.spec_slice_bins_quirk);
    res.audio_seconds = double(n) / geo.sample_rate;
    const ChunkPlan& plan = res.plan;

    std::mt19937_64 rng(o.seed);
    torch::Generator gen = at::detail::createCPUGenerator(o.seed);
    res.speaker = resolve_generation_speaker(o, cfg.n_speakers, rng);
    const torch::Tensor vid = torch::full({1}, res.speaker, torch::kInt64).to(dev);

    // The kinds read different inputs: compute only those (the spectrogram of a long input is not small).
    torch::Tensor spec;
    float silence = 0;
    if (cfg.model == ModelKind::kSpeech2Gesture) {
      spec = log_mel_db_blockwise(x, n, mo);
      silence = spec.min().item<float>();
    }
    const bool uses_wave = cfg.model == ModelKind::kJointEmbedding || cfg.model == ModelKind::kMultimodalContext;
    const double clip_length = double(n) / geo.sample_rate;

    ChunkLoop loop;
    loop.n_poses = cfg.n_poses;
    loop.n_pre = cfg.n_pre_poses;
    loop.pose_dim = config_pose_dim(cfg);  // pose_dim 0 in a config means the dataset's
    loop.forward = [&](int64_t i, const torch::Tensor& seed) {
      BaselineInputs in;
      in.poses = seed.to(dev);
      in.vid = vid;
      std::vector<int64_t> slots(size_t(cfg.n_poses), 0);
      if (!o.words.empty() && o.word_index) slots = chunk_word_slots(o.words, o.word_index, i, geo);
      in.words = torch::tensor(slots, torch::kInt64).view({1, cfg.n_poses}).to(dev);
      if (cfg.model == ModelKind::kSeq2Seq) {
        // The published in_text: SOS, the index of every word overlapping the chunk's time range, EOS.
        std::vector<int64_t> seq = {1};
        const double t0 = double(i) * geo.stride_time(), t_end = t0 + geo.unit_time();
        if (o.word_index)
          for (const Word& w : o.words)
            if (word_in_window(w, t0, t_end)) seq.push_back(o.word_index(w.word));
        seq.push_back(2);
        in.seq.text = torch::tensor(seq, torch::kInt64).view({1, -1});
        in.seq.lengths = torch::full({1}, int64_t(seq.size()), torch::kInt64);
        in.seq.order = torch::zeros({1}, torch::kInt64);
      }
      if (cfg.model == ModelKind::kSpeech2Gesture) {
        torch::Tensor slice = torch::full({1, cfg.n_mels, sizes.spec_frames}, silence, torch::kFloat32);
        const int64_t c0 = plan.spec_start[size_t(i)];
        const int64_t avail = std::clamp<int64_t>(spec.size(1) - c0, 0, sizes.spec_frames);
        if (avail > 0) slice[0].narrow(1, 0, avail).copy_(spec.narrow(1, c0, avail));
        in.spec = slice.to(dev);
      }
      if (uses_wave) {
        torch::Tensor wav = torch::zeros({1, sizes.audio_samples}, torch::kFloat32);
        const double start_time = double(i) * geo.stride_time();
        const int64_t a0 = std::clamp<int64_t>(int64_t(std::floor(start_time / clip_length * double(n))), 0, n);
        const int64_t avail = std::min(sizes.audio_samples, n - a0);
        if (avail > 0) std::copy(x + a0, x + a0 + avail, wav.data_ptr<float>());
        in.audio = wav.to(dev);
      }
      torch::Tensor eps = draw_baseline_eps(cfg, 1, gen);
      return model->generate(in, eps.defined() ? eps.to(dev) : eps)[0];  // (n_poses, P)
    };
    if (cfg.model == ModelKind::kSeq2Seq)
      loop.after_chunk = [&](torch::Tensor& out, int64_t i) { seq2seq_smooth_chunk(out, i, cfg.n_poses, cfg.n_pre_poses); };
    res.normalized = run_chunk_loop(plan, loop, res.speaker, o);
    res.n_frames = o.trim_to_audio ? plan.audio_frames : plan.total_frames;
    res.compute_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
    return res;
  });
}

}  // namespace ha2g
