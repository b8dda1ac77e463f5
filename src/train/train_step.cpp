// One training iteration (see train_step.h), following train_iter_hierarchy_expressive line by line:
// audio and contrastive text encoders once; D step on a first cascade; G step on a second cascade plus a
// third, speaker-shuffled one for the diversity term; losses summed in the published order.
#include "train/train_step.h"

#include "common/error.h"
#include "model/forward.h"
#include "skeleton/skeleton.h"
#include "train/losses.h"

namespace ha2g::train {

std::vector<std::pair<std::string, torch::optim::Adam*>> Optimizers::all() {
  std::vector<std::pair<std::string, torch::optim::Adam*>> v;
  for (size_t k = 0; k < gen.size(); ++k) v.emplace_back("g" + std::to_string(k + 1), gen[k].get());
  v.emplace_back("audio", audio.get());
  v.emplace_back("text", text.get());
  v.emplace_back("dis", dis.get());
  return v;
}

Optimizers make_optimizers(HA2GModel& model, const ModelConfig& cfg) {
  auto adam = [&](std::vector<torch::Tensor> params, double lr) {
    auto o = torch::optim::AdamOptions(lr).betas({cfg.adam_beta1, cfg.adam_beta2}).eps(1e-8).weight_decay(0);
    return std::make_unique<torch::optim::Adam>(std::move(params), o);
  };
  Optimizers o;
  for (int k = 0; k < model->n_levels(); ++k) o.gen.push_back(adam(model->generator(k)->parameters(), cfg.learning_rate));
  auto audio_params = model->audio->parameters();
  // identity: frames — the identity encoder is trained with the audio encoder (it replaces its style head).
  if (model->identity) {
    auto p = model->identity->parameters();
    audio_params.insert(audio_params.end(), p.begin(), p.end());
  }
  o.audio = adam(audio_params, cfg.learning_rate);
  o.text = adam(model->text->parameters(), cfg.learning_rate);
  o.dis = adam(model->dis->parameters(), cfg.learning_rate * cfg.discriminator_lr_weight);
  return o;
}

std::vector<std::string> loss_term_names() { return {"loss", "KLD", "DIV_REG", "gen", "dis", "c_pos", "c_neg", "phy"}; }

namespace {

std::vector<torch::Tensor> level_targets(const ModelConfig& cfg, int n_levels, const torch::Tensor& target) {
  std::vector<torch::Tensor> t;
  for (int k = 0; k < n_levels; ++k) t.push_back(level_target(cfg, k, target));
  return t;
}

void check_inputs(const ModelConfig& cfg, const StepInputs& in) {
  require(in.target.defined() && in.target.dim() == 3 && in.target.size(2) == cfg.pose_dim, "train_step",
          "target must be (B, T, " + std::to_string(cfg.pose_dim) + ")");
  const int64_t b = in.target.size(0);
  require(b >= 2, "train_step", "batch size must be at least 2 (batch statistics and the contrastive loss)");
  require(in.spec.defined() && in.spec.dim() == 3 && in.spec.size(0) == b, "train_step",
          "spectrogram must be (B, n_mels, T) with the target's batch");
  require(in.text.defined() && in.text.dim() == 2 && in.text.size(0) == b && in.text.size(1) == in.target.size(1),
          "train_step", "words must be (B, T) int64 matching the target");
  require(in.vid.defined() && in.vid.dim() == 1 && in.vid.size(0) == b, "train_step", "speaker ids must be (B,)");
  if (in.randperm.defined())
    require(in.randperm.dim() == 1 && in.randperm.size(0) == b, "train_step", "randperm must be (B,)");
  if (in.rand_vids.defined())
    require(in.rand_vids.dim() == 1 && in.rand_vids.size(0) == b, "train_step", "rand_vids must be (B,)");
}

// One cascade of the iteration on the shared audio side (the encoder ran once for all three).
WindowOutput cascade(HA2GModel& model, const WindowAudio& audio, const StepInputs& in, const torch::Tensor& vid,
                     const std::vector<torch::Tensor>& eps) {
  WindowInputs w;
  w.audio = audio;
  w.text = in.text;
  w.vid = vid;
  w.seed = in.target;  // only the first n_pre_poses frames are read
  w.eps = eps;
  WindowPolicy p;
  p.eps = EpsPolicy::Draw;  // training draws ε (torch's default generator) where none is given
  return forward_window(model, w, p);
}

}  // namespace

StepResult train_step(HA2GModel& model, Optimizers& opt, const StepInputs& in, const StepOptions& so) {
  const ModelConfig& cfg = model->config();
  check_inputs(cfg, in);
  const Skeleton& sk = so.skeleton ? *so.skeleton : config_skeleton(cfg);
  const int L = model->n_levels();
  const bool gan_phase = so.epoch > cfg.loss_warmup;
  StepResult r;

  // Audio encoder and contrastive text encoder run once per iteration (their graphs serve both steps).
  const WindowAudio audio = encode_window_audio(model, in.spec, in.vid, in.ref_frames);
  const AudioFeatures& af = audio.features;
  torch::Tensor text_feat = model->text->forward(in.text);
  auto targets = level_targets(cfg, L, in.target);

  // ---- D step -------------------------------------------------------------------------------------
  if (gan_phase && cfg.loss_gan_weight > 0.0) {
    opt.dis->zero_grad();
    CascadeOutput dc;
    {
      // The fake poses are detached before D sees them, so the generators need no graph here.
      torch::NoGradGuard ng;
      dc = cascade(model, audio, in, in.vid, in.eps_dstep).cascade;
    }
    auto dis_real = model->dis->forward(in.target);
    auto dis_fake = model->dis->forward(dc.final_out().detach());
    auto dis_error = discriminator_loss(dis_real, dis_fake);
    if (so.before_backward) so.before_backward("dis");
    dis_error.backward();
    if (so.after_backward) so.after_backward("dis");
    if (so.capture_d_grads)
      for (const auto& p : model->dis->named_parameters())
        if (p.value().grad().defined()) r.d_grads["dis." + p.key()] = p.value().grad().clone();
    opt.dis->step();
    r.d_step = true;
    r.dis_error = dis_error.detach();
    if (so.keep_outputs) {
      r.dstep = dc;
      r.dis_real = dis_real.detach();
      r.dis_fake_dstep = dis_fake.detach();
    }
  }

  // ---- G step -------------------------------------------------------------------------------------
  for (auto& g : opt.gen) g->zero_grad();
  opt.audio->zero_grad();
  opt.text->zero_grad();

  const ContrastiveLogits logit_mode = config_contrastive_logits(cfg);
  torch::Tensor c_pos, c_neg;
  if (cfg.loss_contrastive_pos_weight > 0.0) c_pos = contrastive_ce(text_feat, af.high, logit_mode);
  if (cfg.loss_contrastive_neg_weight > 0.0) c_neg = -contrastive_ce(text_feat, af.low, logit_mode);

  CascadeOutput gc = cascade(model, audio, in, in.vid, in.eps_gstep).cascade;
  const torch::Tensor& out = gc.final_out();
  auto huber = reconstruction_loss(gc.out, targets, cfg.huber_beta);
  r.final_huber = scaled_smooth_l1(out.detach(), targets.back(), cfg.huber_beta).item<double>();
  // The published code runs D on the fake poses even during warm-up (its BatchNorm statistics move).
  auto dis_output = model->dis->forward(out);
  auto gen_error = gan_generator_loss(dis_output);

  torch::Tensor loss, kld, div_reg;
  const bool z_branch = (cfg.z_type == ZType::kSpeaker || cfg.z_type == ZType::kRandom) && cfg.loss_reg_weight > 0.0;
  if (z_branch) {
    torch::Tensor rand_vids = in.vid;
    if (cfg.z_type == ZType::kSpeaker && in.rand_vids.defined()) {
      rand_vids = in.rand_vids.to(in.vid.device(), torch::kInt64);
    } else if (cfg.z_type == ZType::kSpeaker) {
      auto perm = in.randperm.defined() ? in.randperm.to(in.vid.device(), torch::kInt64)
                                        : torch::randperm(in.vid.size(0), torch::TensorOptions().dtype(torch::kInt64)).to(in.vid.device());
      rand_vids = in.vid.index_select(0, perm);
    }
    // The shuffled-speaker cascade keeps the audio blend of the true speakers (published).
    CascadeOutput rc = cascade(model, audio, in, rand_vids, in.eps_rand).cascade;
    auto dv = diversity_regularization(out, rc.final_out(), gc.z.back(), rc.z.back(), cfg.diversity_huber_beta,
                                       cfg.diversity_clamp);
    div_reg = dv.loss;
    r.pose_l1 = dv.pose_l1.detach();
    r.z_l1 = dv.z_l1.detach();
    r.rand_vids = rand_vids;
    if (cfg.z_type == ZType::kSpeaker) {
      kld = kld_loss(gc.mu.back(), gc.logvar.back());
      loss = cfg.loss_regression_weight * huber + cfg.loss_kld_weight * kld + cfg.loss_reg_weight * div_reg;
    } else {
      loss = cfg.loss_regression_weight * huber + cfg.loss_reg_weight * div_reg;
    }
    if (so.keep_outputs) r.rand = rc;
  } else {
    loss = cfg.loss_regression_weight * huber;
  }
  if (gan_phase) loss = loss + cfg.loss_gan_weight * gen_error;
  if (c_pos.defined()) loss = loss + cfg.loss_contrastive_pos_weight * c_pos;
  if (c_neg.defined()) loss = loss + cfg.loss_contrastive_neg_weight * c_neg;
  torch::Tensor phy;
  if (cfg.loss_physical_weight > 0.0) {
    phy = physical_loss(out, sk, cfg.physical_clamp_eps);
    loss = loss + cfg.loss_physical_weight * phy;
  }
  require(torch::isfinite(loss).item<bool>(), "train_step",
          "the generator loss is not finite (diverged or bad input); lower the learning rate or check the data");
  if (so.before_backward) so.before_backward("gen");
  loss.backward();
  if (so.after_backward) so.after_backward("gen");
  for (auto& g : opt.gen) g->step();
  opt.audio->step();
  opt.text->step();

  // Published return dict (weight · term.item()); KLD/DIV_REG only when computed and non-zero (python
  // truthiness of a tensor), gen/dis only with the D step.
  r.ret["loss"] = cfg.loss_regression_weight * huber.item<double>();
  if (kld.defined() && kld.item<double>() != 0.0) r.ret["KLD"] = cfg.loss_kld_weight * kld.item<double>();
  if (div_reg.defined() && div_reg.item<double>() != 0.0) r.ret["DIV_REG"] = cfg.loss_reg_weight * div_reg.item<double>();
  if (gan_phase && cfg.loss_gan_weight > 0.0) {
    r.ret["gen"] = cfg.loss_gan_weight * gen_error.item<double>();
    r.ret["dis"] = r.dis_error.item<double>();
  }
  if (c_pos.defined()) r.ret["c_pos"] = cfg.loss_contrastive_pos_weight * c_pos.item<double>();
  if (c_neg.defined()) r.ret["c_neg"] = cfg.loss_contrastive_neg_weight * c_neg.item<double>();
  if (phy.defined()) r.ret["phy"] = cfg.loss_physical_weight * phy.item<double>();

  r.huber = huber.detach();
  if (kld.defined()) r.kld = kld.detach();
  if (div_reg.defined()) r.div_reg = div_reg.detach();
  r.gen_error = gen_error.detach();
  if (c_pos.defined()) r.c_pos = c_pos.detach();
  if (c_neg.defined()) r.c_neg = c_neg.detach();
  if (phy.defined()) r.phy = phy.detach();
  r.total = loss.detach();
  if (so.keep_outputs) {
    r.audio = af;
    r.text_feat = text_feat.detach();
    r.gstep = gc;
    r.dis_fake_gstep = dis_output.detach();
  }
  return r;
}

}  // namespace ha2g::train
