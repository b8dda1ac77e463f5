// Speech2Gesture baseline: one published training iteration.
#include "train/train_speech2gesture.h"

#include "common/error.h"

namespace ha2g::train {

Speech2GestureStepResult train_step_speech2gesture(Speech2GestureGenerator& gen, Speech2GestureDiscriminator& dis,
                                                   torch::optim::Adam& gen_opt, torch::optim::Adam& dis_opt,
                                                   const torch::Tensor& spec, const torch::Tensor& target,
                                                   const Speech2GestureStepOptions& so) {
  const int64_t n_pre = gen->options.n_pre_poses();
  require(target.defined() && target.dim() == 3 && target.size(1) == gen->options.n_frames(), "speech2gesture step",
          "target must be (B, n_frames, pose_dim)");
  Speech2GestureStepResult r;
  auto out_poses = gen->forward(spec, target.slice(1, 0, n_pre)).poses;
  auto motion = [&](const torch::Tensor& x) { return so.dis_double_diff ? x.slice(1, 1) - x.slice(1, 0, x.size(1) - 1) : x; };
  auto target_motion = motion(target), out_motion = motion(out_poses);

  dis_opt.zero_grad();
  auto dis_real = dis->forward(target_motion);
  auto dis_fake = dis->forward(out_motion.detach());
  auto dis_error = torch::mse_loss(torch::ones_like(dis_real), dis_real) + torch::mse_loss(torch::zeros_like(dis_fake), dis_fake);
  dis_error.backward();
  if (so.capture_d_grads)
    for (const auto& p : dis->named_parameters())
      if (p.value().grad().defined()) r.d_grads[p.key()] = p.value().grad().clone();
  dis_opt.step();

  gen_opt.zero_grad();
  auto l1 = torch::l1_loss(out_poses, target);
  auto dis_output = dis->forward(out_motion);
  auto gen_error = torch::mse_loss(torch::ones_like(dis_output), dis_output);
  auto loss = so.regression_weight * l1 + so.gan_weight * gen_error;
  loss.backward();
  gen_opt.step();

  r.l1 = l1.detach();
  r.dis_error = dis_error.detach();
  r.gen_error = gen_error.detach();
  r.total = loss.detach();
  r.out_poses = out_poses.detach();
  r.dis_real = dis_real.detach();
  r.dis_fake = dis_fake.detach();
  r.dis_output = dis_output.detach();
  r.ret["loss"] = so.regression_weight * l1.item<double>();
  r.ret["gen"] = so.gan_weight * gen_error.item<double>();
  r.ret["dis"] = dis_error.item<double>();
  return r;
}

}  // namespace ha2g::train
