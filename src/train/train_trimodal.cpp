// Trimodal baseline: one published train_iter_gan.
#include "train/train_trimodal.h"

#include "common/error.h"
#include "train/losses.h"

namespace ha2g::train {

namespace {
GeneratorOutput detached(GeneratorOutput g) {
  for (auto* t : {&g.out, &g.z, &g.mu, &g.logvar, &g.text_feat})
    if (t->defined()) *t = t->detach();
  return g;
}
}  // namespace

TrimodalStepResult train_step_trimodal(TrimodalGenerator& gen, Discriminator& dis, torch::optim::Adam& gen_opt,
                                       torch::optim::Adam& dis_opt, const TrimodalStepInputs& in,
                                       const ModelConfig& cfg, int64_t epoch, bool capture_d_grads) {
  require(in.target.defined() && in.target.dim() == 3, "trimodal step", "target must be (B, T, D)");
  const int64_t B = in.target.size(0);
  require(B >= 2, "trimodal step", "batch size must be at least 2");
  TrimodalStepResult r;
  auto pre_seq = seed_pre_seq(in.target, cfg.n_pre_poses);
  const bool gan = epoch > cfg.loss_warmup && cfg.loss_gan_weight > 0.0;
  torch::Tensor dis_error;
  if (gan) {
    r.d_step = true;
    dis_opt.zero_grad();
    auto g = gen->forward(pre_seq, in.text, in.wav, in.vid, in.eps_dstep);
    r.dis_real = dis->forward(in.target);
    r.dis_fake = dis->forward(g.out.detach());
    dis_error = discriminator_loss(r.dis_real, r.dis_fake);
    dis_error.backward();
    if (capture_d_grads)
      for (const auto& p : dis->named_parameters())
        if (p.value().grad().defined()) r.d_grads[p.key()] = p.value().grad().clone();
    dis_opt.step();
    r.dstep = detached(g);
  }

  gen_opt.zero_grad();
  auto g = gen->forward(pre_seq, in.text, in.wav, in.vid, in.eps_gstep);
  auto huber = scaled_smooth_l1(g.out, in.target, 0.1);
  auto dis_output = dis->forward(g.out);
  auto gen_error = gan_generator_loss(dis_output);
  const ZType zt = gen->options.z_type();
  torch::Tensor loss, kld, div_reg;
  if ((zt == ZType::kSpeaker || zt == ZType::kRandom) && cfg.loss_reg_weight > 0.0) {
    torch::Tensor rand_vids;
    if (zt == ZType::kSpeaker) {
      auto perm = in.randperm.defined() ? in.randperm.to(torch::kInt64) : torch::randperm(B, torch::kInt64);
      require(perm.dim() == 1 && perm.size(0) == B, "randperm", "expected (B,)");
      rand_vids = in.vid.index_select(0, perm.to(in.vid.device()));
      r.rand_vids = rand_vids;
    }
    auto gr = gen->forward(pre_seq, in.text, in.wav, rand_vids, in.eps_rand);
    auto div = diversity_regularization(g.out, gr.out, g.z, gr.z);
    div_reg = div.loss;
    r.pose_l1 = div.pose_l1.detach();
    r.z_l1 = div.z_l1.detach();
    r.rand = detached(gr);
    if (zt == ZType::kSpeaker) {
      kld = kld_loss(g.mu, g.logvar);
      loss = cfg.loss_regression_weight * huber + cfg.loss_kld_weight * kld + cfg.loss_reg_weight * div_reg;
    } else {
      loss = cfg.loss_regression_weight * huber + cfg.loss_reg_weight * div_reg;
    }
  } else {
    loss = cfg.loss_regression_weight * huber;
  }
  if (epoch > cfg.loss_warmup) loss = loss + cfg.loss_gan_weight * gen_error;
  loss.backward();
  gen_opt.step();

  r.gstep = detached(g);
  r.dis_output = dis_output.detach();
  r.huber = huber.detach();
  r.gen_error = gen_error.detach();
  r.total = loss.detach();
  r.ret["loss"] = cfg.loss_regression_weight * huber.item<double>();
  // Published `if kld:` / `if div_reg:` — the keys are absent when the value is exactly 0.
  if (kld.defined()) {
    r.kld = kld.detach();
    if (kld.item<double>() != 0.0) r.ret["KLD"] = cfg.loss_kld_weight * kld.item<double>();
  }
  if (div_reg.defined()) {
    r.div_reg = div_reg.detach();
    if (div_reg.item<double>() != 0.0) r.ret["DIV_REG"] = cfg.loss_reg_weight * div_reg.item<double>();
  }
  if (gan) {
    r.dis_error = dis_error.detach();
    r.ret["gen"] = cfg.loss_gan_weight * gen_error.item<double>();
    r.ret["dis"] = dis_error.item<double>();
  }
  return r;
}

}  // namespace ha2g::train
