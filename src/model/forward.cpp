// forward_window: the audio encoder, the level selector and the cascade under one explicit policy.
#include "model/forward.h"

#include "common/error.h"

namespace ha2g {

WindowAudio encode_window_audio(HA2GModel& model, const torch::Tensor& spec, const torch::Tensor& vid,
                                const torch::Tensor& ref_frames) {
  const ModelConfig& cfg = model->config();
  require(spec.defined() && spec.dim() == 3 && spec.size(1) == cfg.n_mels, "spectrogram",
          "expected (B, " + std::to_string(cfg.n_mels) + ", " + std::to_string(cfg.spec_frames) + "), got " +
              (spec.defined() ? shape_str(spec.sizes().vec()) : std::string("nothing")));
  WindowAudio a;
  a.features = model->encode_audio(spec, vid, ref_frames);
  a.levels = model->level_audio(a.features);
  return a;
}

WindowOutput forward_window(HA2GModel& model, const WindowInputs& in, const WindowPolicy& policy) {
  const ModelConfig& cfg = model->config();
  const ModelQuirks& quirks = policy.quirks ? *policy.quirks : cfg.quirks;
  const int L = model->n_levels();
  require(in.seed.defined() && in.seed.dim() == 3, "seed poses",
          "expected (B, >= n_pre_poses, pose_dim), got " +
              (in.seed.defined() ? shape_str(in.seed.sizes().vec()) : std::string("nothing")));
  const int64_t B = in.seed.size(0);
  require(policy.draw_stride >= 1 && policy.draw_offset >= 0 && policy.draw_offset < policy.draw_stride, "window policy",
          "draw_offset must be in [0, draw_stride)");
  require(in.eps.empty() || int(in.eps.size()) == L, "eps",
          "expected none or one epsilon per level (" + std::to_string(L) + "), got " + std::to_string(in.eps.size()));

  WindowOutput r;
  r.audio = in.audio ? *in.audio : encode_window_audio(model, in.spec, in.vid, in.ref_frames);

  if (cfg.z_type != ZType::kNone) {
    const bool training = L > 0 && model->generator(0)->is_training();
    const bool draw = policy.eps == EpsPolicy::Draw ||
                      (policy.eps == EpsPolicy::Auto && (training || quirks.eps_in_eval));
    const auto dev = in.seed.device();
    for (int k = 0; k < L; ++k) {
      torch::Tensor e = in.eps.empty() ? torch::Tensor() : in.eps[size_t(k)];
      if (!e.defined()) {
        if (!draw) e = torch::zeros({B, cfg.z_size}, in.seed.options());
        else if (policy.generator)
          e = shard_rows(torch::randn({B * policy.draw_stride, cfg.z_size}, *policy.generator, torch::kFloat32),
                         policy.draw_stride, policy.draw_offset)
                  .to(dev);
        else e = torch::randn({B, cfg.z_size}, in.seed.options());
      }
      r.eps.push_back(e.to(in.seed.options()));
    }
  }

  CascadeInput ci;
  ci.audio = r.audio.levels;
  ci.text = in.text;
  ci.text_feat = in.text_feat;
  ci.vid = in.vid;
  ci.seed = in.seed;
  ci.eps = r.eps;
  r.cascade = run_cascade(model, ci, quirks);
  return r;
}

torch::Tensor draw_eval_speakers(const ModelConfig& cfg, int64_t batch, torch::Generator& gen) {
  const auto i64 = torch::TensorOptions().dtype(torch::kInt64);
  if (cfg.n_speakers > 1) return torch::randint(1, cfg.n_speakers, {batch}, gen, i64);
  return torch::zeros({batch}, i64);
}

torch::Tensor shard_rows(const torch::Tensor& global, int64_t stride, int64_t offset) {
  if (stride == 1) return global;
  return global.slice(0, offset, global.size(0), stride);
}

}  // namespace ha2g
