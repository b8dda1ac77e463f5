// BaselineModel: the four baselines behind one module (see baseline_model.h).
#include "baselines/baseline_model.h"

#include <algorithm>
#include <numeric>

#include "baselines/options.h"
#include "common/error.h"

namespace ha2g {

WordSequences word_sequences(const torch::Tensor& slots) {
  require(slots.defined() && slots.dim() == 2 && slots.scalar_type() == torch::kInt64, "seq2seq words",
          "word slots must be (B, T) int64");
  auto s = slots.to(torch::kCPU).contiguous();
  const int64_t B = s.size(0), T = s.size(1);
  std::vector<std::vector<int64_t>> rows(static_cast<size_t>(B));
  const int64_t* p = s.data_ptr<int64_t>();
  for (int64_t b = 0; b < B; ++b) {
    auto& r = rows[size_t(b)];
    r.push_back(1);  // SOS
    int64_t prev = 0;
    for (int64_t t = 0; t < T; ++t) {
      const int64_t w = p[b * T + t];
      if (w != 0 && w != prev) r.push_back(w);
      prev = w;
    }
    r.push_back(2);  // EOS
  }
  std::vector<int64_t> order(static_cast<size_t>(B));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return rows[size_t(a)].size() > rows[size_t(b)].size(); });
  const int64_t L = B ? int64_t(rows[size_t(order[0])].size()) : 0;
  WordSequences w;
  w.text = torch::zeros({B, L}, torch::kInt64);
  w.lengths = torch::zeros({B}, torch::kInt64);
  for (int64_t i = 0; i < B; ++i) {
    const auto& r = rows[size_t(order[size_t(i)])];
    for (size_t j = 0; j < r.size(); ++j) w.text[i][int64_t(j)] = r[j];
    w.lengths[i] = int64_t(r.size());
  }
  w.order = torch::tensor(order, torch::kInt64);
  return w;
}

BaselineModelImpl::BaselineModelImpl(const ModelConfig& cfg) : cfg_(cfg) {
  validate_config(cfg_, "model config");
  require(cfg_.model != ModelKind::kHierarchy, "model config", "model: hierarchy is HA2G, not a baseline");
  require(cfg_.n_words >= 3, "model config", "n_words (word vocabulary size) must be set to build a baseline");
  switch (cfg_.model) {
    case ModelKind::kSeq2Seq:
      seq2seq = register_module("gen", Seq2SeqNet(seq2seq_options(cfg_)));
      break;
    case ModelKind::kSpeech2Gesture:
      s2g = register_module("gen", Speech2GestureGenerator(speech2gesture_options(cfg_)));
      s2g_dis = register_module("dis", Speech2GestureDiscriminator(speech2gesture_options(cfg_)));
      break;
    case ModelKind::kJointEmbedding:
      embed = register_module("gen", EmbeddingNet(embedding_net_options(cfg_, EmbedMode::Random)));
      break;
    case ModelKind::kMultimodalContext:
      require(cfg_.z_type != ZType::kSpeaker || cfg_.n_speakers >= 1, "model config",
              "n_speakers must be set for z_type speaker");
      trimodal = register_module("gen", make_trimodal_generator(cfg_));
      trimodal_dis = register_module("dis", make_trimodal_discriminator(cfg_));
      break;
    case ModelKind::kHierarchy:
      break;
  }
}

torch::nn::Module& BaselineModelImpl::generator() {
  if (seq2seq) return *seq2seq;
  if (s2g) return *s2g;
  if (embed) return *embed;
  return *trimodal;
}

torch::nn::Module* BaselineModelImpl::discriminator() {
  if (s2g_dis) return s2g_dis.get();
  if (trimodal_dis) return trimodal_dis.get();
  return nullptr;
}

torch::Tensor BaselineModelImpl::generate(const BaselineInputs& in, const torch::Tensor& eps) {
  require(in.poses.defined() && in.poses.dim() == 3 && in.poses.size(1) >= cfg_.n_pre_poses, "baseline inputs",
          "seed poses must be (B, >= n_pre_poses, D)");
  const auto seed = in.poses.slice(1, 0, cfg_.n_pre_poses);
  switch (cfg_.model) {
    case ModelKind::kSeq2Seq: {
      const WordSequences w = in.seq.text.defined() ? in.seq : word_sequences(in.words);
      auto order = w.order.to(in.poses.device());
      auto out = seq2seq->forward(w.text.to(in.poses.device()), w.lengths, in.poses.index_select(0, order)).poses;
      return torch::empty_like(out).index_copy_(0, order, out);  // back to batch order
    }
    case ModelKind::kSpeech2Gesture:
      return s2g->forward(in.spec, seed).poses;
    case ModelKind::kJointEmbedding: {
      EmbeddingInputs e;
      e.text = in.words;
      e.wav = in.audio;
      e.pre_poses = seed;
      e.context_eps = eps;
      return embed->forward(e, EmbedMode::Speech).out_poses;  // published eval_embed(..., mode='speech')
    }
    case ModelKind::kMultimodalContext: {
      auto pre = torch::zeros({in.poses.size(0), cfg_.n_poses, in.poses.size(2)}, in.poses.options());
      pre.slice(1, 0, cfg_.n_pre_poses).copy_(seed);
      return trimodal->forward(seed_pre_seq(pre, cfg_.n_pre_poses), in.words, in.audio, in.vid, eps).out;
    }
    case ModelKind::kHierarchy:
      break;
  }
  fail("baseline", "not a baseline kind");
}

const char* method_name(ModelKind k) {
  switch (k) {
    case ModelKind::kHierarchy: return "HA2G";
    case ModelKind::kSeq2Seq: return "Seq2Seq";
    case ModelKind::kSpeech2Gesture: return "Speech2Gesture";
    case ModelKind::kJointEmbedding: return "Joint Embedding";
    case ModelKind::kMultimodalContext: return "Trimodal";
  }
  return "?";
}

torch::Tensor draw_baseline_eps(const ModelConfig& cfg, int64_t B, torch::Generator& gen) {
  if (cfg.model == ModelKind::kJointEmbedding)
    return torch::randn({B, 32}, gen, torch::kFloat32);  // the ContextEncoder's 32-d z
  if (cfg.model == ModelKind::kMultimodalContext && cfg.z_type != ZType::kNone)
    return torch::randn({B, cfg.z_size}, gen, torch::kFloat32);
  return {};
}

}  // namespace ha2g
