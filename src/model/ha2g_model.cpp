// HA2GModel (all networks of one config) and the coarse-to-fine cascade over the motion hierarchy.
#include <algorithm>

#include "common/error.h"
#include "model/ha2g_model.h"
#include "model/model_size.h"
#include "skeleton/skeleton.h"

namespace ha2g {

PoseGeneratorOptions generator_options(const ModelConfig& cfg, int level) {
  const auto dims = config_level_dims(cfg);
  require(level >= 0 && level < int(dims.size()), "model config", "level index out of range");
  return PoseGeneratorOptions(dims[size_t(level)], cfg.n_words, std::max<int64_t>(cfg.n_speakers, 1))
      .word_embed_size(cfg.wordembed_dim)
      .hidden_size(cfg.hidden_size)
      .n_layers(cfg.n_layers)
      .dropout(cfg.dropout_prob)
      .input_context(cfg.input_context)
      .z_type(cfg.z_type)
      .z_size(cfg.z_size)
      .speaker_embed_size(cfg.speaker_embed_size)
      .feat_size(cfg.feat_size);
}

namespace {
ModelConfig resolved(ModelConfig cfg) {
  resolve_config(cfg);
  return cfg;
}
}  // namespace

HA2GModelImpl::HA2GModelImpl(const ModelConfig& config) : cfg_(resolved(config)) {
  const ModelConfig& cfg = cfg_;
  validate_config(cfg, "model config");
  require(cfg.model == ModelKind::kHierarchy, "model config",
          std::string("model: ") + enum_name(cfg.model) +
              " is one of the baselines (src/baselines, docs/baselines.md), not HA2G");
  check_model_size(cfg, "model config");  // before a single tensor is allocated
  require(cfg.n_words >= 1, "model config", "n_words (word vocabulary size) must be set (> 0) to build a model");
  const bool need_speakers = cfg.z_type == ZType::kSpeaker || cfg.identity == IdentityInput::kSpeaker;
  require(!need_speakers || cfg.n_speakers >= 1, "model config",
          "n_speakers (speaker vocabulary size) must be set (> 0) to build a model");
  const int L = num_levels(cfg);
  const int64_t n_spk = std::max<int64_t>(cfg.n_speakers, 1);
  audio = register_module("audio", HierarchicalWavEncoder(AudioEncoderOptions(n_spk, L)
                                                              .out_size(cfg.feat_size)
                                                              .n_mels(cfg.n_mels)
                                                              .speaker_embed_size(cfg.speaker_embed_size)
                                                              .speaker_style(cfg.identity == IdentityInput::kSpeaker)));
  for (int k = 0; k < L; ++k) generators.push_back(register_module("g" + std::to_string(k + 1), PoseGenerator(generator_options(cfg, k))));
  text = register_module("text", TextEncoderTCN(TextEncoderTCNOptions(cfg.n_words, cfg.hidden_size, cfg.n_layers)
                                                    .embed_size(cfg.wordembed_dim)
                                                    .dropout(cfg.dropout_prob)
                                                    .out_size(cfg.feat_size)));
  dis = register_module("dis", Discriminator(DiscriminatorOptions(cfg.pose_dim).n_frames(cfg.n_poses)));
  if (cfg.identity == IdentityInput::kFrames)
    identity = register_module("identity", IdentityEncoder(IdentityEncoderOptions(L)
                                                               .image_size(cfg.id_image_size)
                                                               .n_ref_frames(cfg.n_ref_frames)));
}

void HA2GModelImpl::set_gru_backend(GruBackend b) {
  for (auto& g : generators) g->gru_backend = b;
  dis->gru_backend = b;
}

int64_t HA2GModelImpl::share_equal_embeddings() {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> kept;
  int64_t freed = 0;
  auto visit = [&](TextEncoderTCN& te) {
    if (!te || !te->embedding) return;
    torch::Tensor& w = te->embedding->weight;
    for (const auto& k : kept)
      if (k.sizes() == w.sizes() && k.scalar_type() == w.scalar_type() && k.device() == w.device() &&
          k.data_ptr() != w.data_ptr() && torch::equal(k, w)) {
        freed += w.numel() * int64_t(w.element_size());
        w.set_data(k);  // the parameter (member and registered entry alike) now views k's storage
        return;
      }
    kept.push_back(w);
  };
  for (auto& g : generators) visit(g->text_encoder);
  visit(text);
  return freed;
}

AudioFeatures HA2GModelImpl::encode_audio(const torch::Tensor& spec, const torch::Tensor& vid,
                                          const torch::Tensor& ref_frames) {
  if (cfg_.identity == IdentityInput::kFrames) {
    require(spec.defined() && spec.dim() == 3, "spectrogram", "expected (B, n_mels, 70)");
    return audio->forward_with_weight(spec, identity->forward(ref_frames, spec.size(0)));
  }
  return audio->forward(spec, vid);
}

std::vector<torch::Tensor> HA2GModelImpl::level_audio(const AudioFeatures& f) const {
  return select_audio_levels(f, cfg_.audio_levels);
}

torch::Tensor level_target(const ModelConfig& cfg, int level, const torch::Tensor& full) {
  const auto bones = config_level_bones(cfg);
  require(level >= 0 && level < int(bones.size()), "level", "level index out of range");
  require(full.dim() >= 1 && full.size(-1) == cfg.pose_dim, "poses",
          "last dimension must be pose_dim " + std::to_string(cfg.pose_dim) + ", got " + shape_str(full.sizes().vec()));
  std::vector<int64_t> cols;
  for (int b : bones[size_t(level)])
    for (int c = 0; c < 3; ++c) cols.push_back(3 * int64_t(b) + c);
  auto idx = torch::tensor(cols, torch::TensorOptions().dtype(torch::kInt64)).to(full.device());
  return full.index_select(full.dim() - 1, idx);
}

torch::Tensor build_pre_seq(const ModelConfig& cfg, int level, const torch::Tensor& seed, const torch::Tensor& prev_out,
                            int64_t n_frames, const ModelQuirks& quirks) {
  const auto bones = config_level_bones(cfg);
  const int64_t n_pre = cfg.n_pre_poses;
  require(seed.defined() && seed.dim() == 3 && seed.size(1) >= n_pre && seed.size(2) == cfg.pose_dim, "seed poses",
          "expected (B, >= " + std::to_string(n_pre) + ", " + std::to_string(cfg.pose_dim) + "), got " +
              (seed.defined() ? shape_str(seed.sizes().vec()) : std::string("nothing")));
  const int64_t B = seed.size(0);
  const int64_t dim = 3 * int64_t(bones[size_t(level)].size());
  auto pre = torch::zeros({B, n_frames, dim + 1}, seed.options());
  if (n_pre > 0) {
    pre.narrow(1, 0, n_pre).narrow(2, 0, dim).copy_(level_target(cfg, level, seed.narrow(1, 0, n_pre)));
    pre.narrow(1, 0, n_pre).select(2, dim).fill_(1.0);  // constraint bit
  }
  if (level > 0 && n_frames > n_pre) {
    const auto& prev = bones[size_t(level - 1)];
    const auto& cur = bones[size_t(level)];
    require(prev_out.defined() && prev_out.dim() == 3 && prev_out.size(0) == B && prev_out.size(1) == n_frames &&
                prev_out.size(2) == 3 * int64_t(prev.size()),
            "previous level output", "expected (B, T, " + std::to_string(3 * prev.size()) + ")");
    const Skeleton& sk = config_skeleton(cfg);
    // The published TED-Expressive cascade writes the face bones with `pre[:, 4:, -15:] = prev[:, 4:, -15:]`
    // on the (dim + 1)-wide pre_seq: one column right of their place (quirk face_column_shift).
    const bool shift = quirks.face_column_shift && !sk.face_bones.empty();
    std::vector<int64_t> src, dst;
    for (size_t p = 0; p < prev.size(); ++p) {
      auto it = std::find(cur.begin(), cur.end(), prev[p]);
      if (it == cur.end()) continue;
      const int64_t q = it - cur.begin();
      const bool face = std::find(sk.face_bones.begin(), sk.face_bones.end(), prev[p]) != sk.face_bones.end();
      const int64_t off = (shift && face) ? 1 : 0;
      for (int c = 0; c < 3; ++c) {
        src.push_back(3 * int64_t(p) + c);
        dst.push_back(3 * q + c + off);
      }
    }
    auto opt = torch::TensorOptions().dtype(torch::kInt64).device(seed.device());
    auto src_i = torch::tensor(src, torch::kInt64).to(opt.device());
    auto dst_i = torch::tensor(dst, torch::kInt64).to(opt.device());
    auto tail = pre.narrow(1, n_pre, n_frames - n_pre);
    tail.index_copy_(2, dst_i, prev_out.narrow(1, n_pre, n_frames - n_pre).index_select(2, src_i).to(pre.dtype()));
  }
  return pre;
}

CascadeOutput run_cascade(HA2GModel& model, const CascadeInput& in) {
  return run_cascade(model, in, model->config().quirks);
}

CascadeOutput run_cascade(HA2GModel& model, const CascadeInput& in, const ModelQuirks& quirks) {
  const ModelConfig& cfg = model->config();
  const int L = model->n_levels();
  const int64_t T = cfg.n_poses;
  const bool uses_audio = cfg.input_context == InputContext::kBoth || cfg.input_context == InputContext::kAudio;
  if (uses_audio)
    require(int(in.audio.size()) == L, "audio features",
            "expected one feature tensor per level (" + std::to_string(L) + "), got " + std::to_string(in.audio.size()));
  require(in.eps.empty() || int(in.eps.size()) == L, "eps",
          "expected none or one epsilon per level (" + std::to_string(L) + "), got " + std::to_string(in.eps.size()));
  require(in.text_feat.empty() || int(in.text_feat.size()) == L, "text features",
          "expected none or one per level (" + std::to_string(L) + "), got " + std::to_string(in.text_feat.size()));
  require(in.seed.defined(), "seed poses", "missing");
  CascadeOutput r;
  torch::Tensor prev;
  for (int k = 0; k < L; ++k) {
    auto& g = model->generator(k);
    auto pre = build_pre_seq(cfg, k, in.seed, prev, T, quirks);
    const torch::Tensor eps = in.eps.empty() ? torch::Tensor() : in.eps[size_t(k)];
    const torch::Tensor text_feat = in.text_feat.empty() ? torch::Tensor() : in.text_feat[size_t(k)];
    auto o = g->forward(pre, in.text, uses_audio ? in.audio[size_t(k)] : torch::Tensor(), in.vid, eps, text_feat);
    prev = o.out;
    r.pre_seq.push_back(pre);
    r.out.push_back(o.out);
    r.z.push_back(o.z);
    r.mu.push_back(o.mu);
    r.logvar.push_back(o.logvar);
    r.text_feat.push_back(o.text_feat);
  }
  return r;
}

}  // namespace ha2g
