// Training losses (see losses.h); the arithmetic follows the published train_iter_hierarchy* line by line.
#include "train/losses.h"

#include "common/error.h"

namespace ha2g::train {
namespace F = torch::nn::functional;

torch::Tensor scaled_smooth_l1(const torch::Tensor& a, const torch::Tensor& b, double beta) {
  require(a.sizes() == b.sizes(), "smooth_l1",
          "shape " + shape_str(a.sizes().vec()) + " vs " + shape_str(b.sizes().vec()));
  require(beta > 0, "smooth_l1", "beta must be positive");
  // The published code divides by β and multiplies back instead of passing beta=β: same value up to
  // rounding, but we keep its exact operations.
  return torch::smooth_l1_loss(a / beta, b / beta, at::Reduction::Mean, 1.0) * beta;
}

torch::Tensor reconstruction_loss(const std::vector<torch::Tensor>& outs, const std::vector<torch::Tensor>& targets,
                                  double beta) {
  require(!outs.empty() && outs.size() == targets.size(), "reconstruction_loss",
          "need one target per level (" + std::to_string(outs.size()) + " outputs, " + std::to_string(targets.size()) +
              " targets)");
  torch::Tensor sum = scaled_smooth_l1(outs[0], targets[0], beta);
  for (size_t k = 1; k < outs.size(); ++k) sum = sum + scaled_smooth_l1(outs[k], targets[k], beta);
  return sum;
}

torch::Tensor gan_generator_loss(const torch::Tensor& d_fake) { return -torch::mean(torch::log(d_fake + 1e-8)); }

torch::Tensor discriminator_loss(const torch::Tensor& d_real, const torch::Tensor& d_fake) {
  require(d_real.sizes() == d_fake.sizes(), "discriminator_loss", "real and fake outputs differ in shape");
  return torch::sum(-torch::mean(torch::log(d_real + 1e-8) + torch::log(1 - d_fake + 1e-8)));
}

torch::Tensor kld_loss(const torch::Tensor& mu, const torch::Tensor& logvar) {
  require(mu.sizes() == logvar.sizes(), "kld_loss", "mu and logvar differ in shape");
  return -0.5 * torch::mean(1 + logvar - mu.pow(2) - logvar.exp());
}

DiversityTerms diversity_regularization(const torch::Tensor& out, const torch::Tensor& out_rand, const torch::Tensor& z,
                                        const torch::Tensor& z_rand, double beta, double clamp_min) {
  require(out.dim() == 3 && out.sizes() == out_rand.sizes(), "diversity_regularization",
          "outputs must be (B, T, D) of equal shape");
  require(z.dim() == 2 && z.sizes() == z_rand.sizes() && z.size(0) == out.size(0), "diversity_regularization",
          "z must be (B, Z) of equal shape with the outputs' batch");
  DiversityTerms t;
  auto pose_l1 = torch::smooth_l1_loss(out / beta, out_rand.detach() / beta, at::Reduction::None, 1.0) * beta;
  pose_l1 = pose_l1.sum(1).sum(1);
  t.pose_l1 = pose_l1.view({pose_l1.size(0), -1}).mean(1);
  auto z_l1 = torch::l1_loss(z.detach(), z_rand.detach(), at::Reduction::None);
  t.z_l1 = z_l1.view({z_l1.size(0), -1}).mean(1);
  auto div = -(t.pose_l1 / (t.z_l1 + 1.0e-5));
  t.loss = torch::clamp(div, clamp_min).mean();
  return t;
}

torch::Tensor contrastive_ce(const torch::Tensor& text_feat, const torch::Tensor& audio_feat, ContrastiveLogits mode) {
  require(mode != ContrastiveLogits::kDataset, "contrastive_ce", "resolve the logits mode first (config_contrastive_logits)");
  require(text_feat.sizes() == audio_feat.sizes() && text_feat.dim() >= 2, "contrastive_ce",
          "text and audio features must have the same shape, got " + shape_str(text_feat.sizes().vec()) + " and " +
              shape_str(audio_feat.sizes().vec()));
  const int64_t c = text_feat.size(-1);
  auto t = F::normalize(text_feat.reshape({-1, c}), F::NormalizeFuncOptions().p(2).dim(1));
  auto a = F::normalize(audio_feat.reshape({-1, c}), F::NormalizeFuncOptions().p(2).dim(1));
  // ‖t_i − a_j‖ by direct differences (compute_mode 2 = never the |x|²+|y|²−2xy shortcut): the published
  // code materialises the differences, and the matrix shortcut loses precision; cdist avoids holding the
  // (N, N, C) difference tensor that the published code needs (1.4 GB at batch 96).
  auto d = torch::cdist(t, a, 2.0, /*compute_mode=*/2);
  torch::Tensor logits;
  if (mode == ContrastiveLogits::kInverse) {
    logits = 1.0 / d;
  } else {
    logits = torch::clamp(1.0 / (d + 1e-8), 1e-8);
  }
  auto labels = torch::arange(t.size(0), torch::TensorOptions().dtype(torch::kInt64).device(t.device()));
  return torch::cross_entropy_loss(logits, labels);
}

torch::Tensor physical_loss(const torch::Tensor& out, const Skeleton& sk, double clamp_eps) {
  require(out.dim() >= 2 && out.size(-1) == sk.pose_dim(), "physical_loss",
          "expected (..., " + std::to_string(sk.pose_dim()) + ") poses, got " + shape_str(out.sizes().vec()));
  require(!sk.angle_pairs.empty() && sk.avg_angle.size() == sk.angle_pairs.size() &&
              sk.var_angle.size() == sk.angle_pairs.size(),
          "physical_loss", "skeleton " + sk.name + " has no angle statistics");
  auto raw = out + sk.mean_dir_vec_tensor().to(out.device(), out.scalar_type());
  auto ang = joint_angles(raw, sk, clamp_eps);  // (..., n_pairs)
  auto flat = ang.reshape({-1, ang.size(-1)});
  // Published: a python loop accumulating mean((a − avg)²/(2 var)) pair by pair (float scalars).
  torch::Tensor total;
  for (size_t p = 0; p < sk.angle_pairs.size(); ++p) {
    auto a = flat.select(1, int64_t(p));
    auto term = torch::mean((a - sk.avg_angle[p]).pow(2) / (2 * sk.var_angle[p]));
    total = p == 0 ? term : total + term;
  }
  return total;
}

AutoencoderTerms autoencoder_loss(const torch::Tensor& recon, const torch::Tensor& target, double cos_weight) {
  require(recon.dim() == 3 && recon.sizes() == target.sizes() && recon.size(2) % 3 == 0 && recon.size(1) >= 2,
          "autoencoder_loss", "expected equal (B, T, 3·bones) tensors, got " + shape_str(recon.sizes().vec()) +
                                  " and " + shape_str(target.sizes().vec()));
  const int64_t b = recon.size(0);
  AutoencoderTerms t;
  t.l1 = (recon - target).abs().reshape({b, -1}).mean(1).sum();
  auto dr = recon.slice(1, 1) - recon.slice(1, 0, -1);
  auto dt = target.slice(1, 1) - target.slice(1, 0, -1);
  t.diff_l1 = (dr - dt).abs().reshape({b, -1}).mean(1).sum();
  auto r3 = recon.reshape({b, recon.size(1), -1, 3});
  auto t3 = target.reshape({b, target.size(1), -1, 3});
  auto cos = F::cosine_similarity(r3, t3, F::CosineSimilarityFuncOptions().dim(3).eps(1e-8));
  t.cos = (1 - cos).sum();
  t.loss = t.l1 + t.diff_l1 + cos_weight * t.cos;
  return t;
}

}  // namespace ha2g::train
