// EmbeddingNet (Joint Embedding baseline / TED Gesture FGD network): one published training iteration.
#include "train/train_embed.h"

#include "common/error.h"

namespace ha2g::train {

torch::Tensor embed_recon_loss(const torch::Tensor& recon, const torch::Tensor& target, bool pose_diff) {
  require(recon.sizes() == target.sizes() && recon.dim() == 3, "embedding loss", "shapes differ");
  auto l = torch::l1_loss(recon, target, torch::Reduction::None).mean({1, 2});
  if (pose_diff) {
    auto d = [](const torch::Tensor& x) { return x.slice(1, 1) - x.slice(1, 0, x.size(1) - 1); };
    l = l + torch::l1_loss(d(recon), d(target), torch::Reduction::None).mean({1, 2});
  }
  return l.sum();
}

EmbedStepResult train_step_embed(EmbeddingNet& net, torch::optim::Adam& opt, EmbeddingInputs in, const EmbedStepOptions& so) {
  require(in.poses.defined(), "embedding step", "needs the target windows");
  if (!in.pre_poses.defined()) in.pre_poses = in.poses.slice(1, 0, net->options.n_pre_poses());
  opt.zero_grad();
  EmbedStepResult r;
  auto out = net->forward(in, so.mode);
  auto loss = embed_recon_loss(out.out_poses, in.poses, so.pose_diff);
  loss.backward();
  opt.step();
  auto detach = [](PoseEncoding& e) {
    for (auto* t : {&e.z, &e.mu, &e.logvar})
      if (t->defined()) *t = t->detach();
  };
  detach(out.context);
  detach(out.pose);
  out.out_poses = out.out_poses.detach();
  r.out = out;
  r.recon_loss = loss.detach();
  r.ret["loss"] = loss.item<double>();
  return r;
}

}  // namespace ha2g::train

namespace ha2g::train {

MotionAEStepResult train_step_motion_ae(MotionAE& ae, torch::optim::Adam& opt, const torch::Tensor& target,
                                        double cos_weight) {
  opt.zero_grad();
  auto o = ae->forward(target);
  auto t = autoencoder_loss(o.recon, target, cos_weight);
  t.loss.backward();
  opt.step();
  MotionAEStepResult r;
  r.terms = {t.loss.detach(), t.l1.detach(), t.diff_l1.detach(), t.cos.detach()};
  r.recon = o.recon.detach();
  r.latent = o.latent.detach();
  return r;
}

}  // namespace ha2g::train
