// The baselines in the training loop: optimizers, the per-kind published iteration, the evaluation call.
#include "train/train_baseline.h"

#include "common/error.h"
#include "eval/evaluator.h"
#include "train/train_embed.h"
#include "train/train_seq2seq.h"
#include "train/train_speech2gesture.h"
#include "train/train_trimodal.h"

namespace ha2g::train {

namespace {
std::unique_ptr<torch::optim::Adam> adam(torch::nn::Module& m, double lr, const ModelConfig& cfg) {
  return std::make_unique<torch::optim::Adam>(
      m.parameters(), torch::optim::AdamOptions(lr).betas({cfg.adam_beta1, cfg.adam_beta2}).eps(1e-8));
}

}  // namespace

std::vector<NamedOptimizer> BaselineOptimizers::named(BaselineModel& model) {
  std::vector<NamedOptimizer> v{{"gen", gen.get(), &model->generator(), {}}};
  if (dis) v.push_back({"dis", dis.get(), model->discriminator(), {}});
  return v;
}

BaselineOptimizers make_baseline_optimizers(BaselineModel& model, const ModelConfig& cfg) {
  BaselineOptimizers o;
  o.gen = adam(model->generator(), cfg.learning_rate, cfg);
  if (auto* d = model->discriminator()) o.dis = adam(*d, cfg.learning_rate * cfg.discriminator_lr_weight, cfg);
  return o;
}

void set_word_embeddings(BaselineModel& model, const torch::Tensor& emb) {
  torch::nn::Embedding e{nullptr};
  if (model->seq2seq) e = model->seq2seq->embedding;
  if (model->embed && model->embed->context_encoder) e = model->embed->context_encoder->text_encoder->embedding;
  if (model->trimodal && model->trimodal->text_encoder) e = model->trimodal->text_encoder->embedding;
  if (!e) return;  // speech2gesture reads no words
  require(e->weight.sizes() == emb.sizes(), "word embeddings", "matrix shape differs from the model's embedding");
  torch::NoGradGuard ng;
  e->weight.copy_(emb);
}

BaselineStepResult baseline_train_step(BaselineModel& model, BaselineOptimizers& opt, const data::Batch& b,
                                       int64_t epoch, torch::Device dev) {
  const ModelConfig& cfg = model->config();
  const BaselineInputs in = eval::baseline_inputs(b, dev);
  BaselineStepResult r;
  switch (cfg.model) {
    case ModelKind::kSeq2Seq: {
      auto w = word_sequences(in.words);
      auto order = w.order.to(dev);
      Seq2SeqLossWeights lw{cfg.loss_regression_weight, cfg.loss_kld_weight, cfg.loss_reg_weight};
      auto s = train_step_seq2seq(model->seq2seq, *opt.gen, w.text.to(dev), w.lengths, in.poses.index_select(0, order),
                                  lw, cfg.clip_grad_norm);
      r.ret = s.ret;
      r.total = s.loss.total.item<double>();
      break;
    }
    case ModelKind::kSpeech2Gesture: {
      Speech2GestureStepOptions so;
      so.regression_weight = cfg.loss_regression_weight;
      so.gan_weight = cfg.loss_gan_weight;
      so.dis_double_diff = cfg.quirks.s2g_dis_double_diff;
      auto s = train_step_speech2gesture(model->s2g, model->s2g_dis, *opt.gen, *opt.dis, in.spec, in.poses, so);
      r.ret = s.ret;
      r.total = s.total.item<double>();
      break;
    }
    case ModelKind::kJointEmbedding: {
      EmbeddingInputs e;
      e.text = in.words;
      e.wav = in.audio;
      e.poses = in.poses;
      e.pre_poses = in.poses.slice(1, 0, cfg.n_pre_poses);
      auto s = train_step_embed(model->embed, *opt.gen, e);
      r.ret = s.ret;
      r.total = s.recon_loss.item<double>();
      break;
    }
    case ModelKind::kMultimodalContext: {
      TrimodalStepInputs t;
      t.text = in.words;
      t.wav = in.audio;
      t.target = in.poses;
      t.vid = in.vid;
      auto s = train_step_trimodal(model->trimodal, model->trimodal_dis, *opt.gen, *opt.dis, t, cfg, epoch);
      r.ret = s.ret;
      r.total = s.total.item<double>();
      break;
    }
    case ModelKind::kHierarchy:
      fail("train", "model: hierarchy is not a baseline");
  }
  return r;
}
}  // namespace ha2g::train
