// Training losses of HA2G (DESIGN §7, §14 "Training") as pure functions on tensors; each reproduces the
// published arithmetic exactly (operation order included) so that one training step matches the fixture.
#pragma once
#include <torch/torch.h>

#include <vector>

#include "model/config.h"
#include "skeleton/skeleton.h"

namespace ha2g::train {

// Smooth-L1 with threshold β computed the published way: smooth_l1(a/β, b/β)·β (β=1 inside), mean over
// every element. Equal to Huber with δ=β divided by β, up to rounding.
torch::Tensor scaled_smooth_l1(const torch::Tensor& a, const torch::Tensor& b, double beta);

// Reconstruction: Σ over levels of scaled_smooth_l1(out_k, target_k, β) (all frames, seeds included).
// `outs` and `targets` are per level, same shapes pairwise. Error when the lists differ in length/shape.
torch::Tensor reconstruction_loss(const std::vector<torch::Tensor>& outs, const std::vector<torch::Tensor>& targets,
                                  double beta = 0.1);

// Non-saturating GAN generator term: −mean(log(D(fake) + 1e-8)).
torch::Tensor gan_generator_loss(const torch::Tensor& d_fake);

// Discriminator loss: −mean(log(D(real) + 1e-8) + log(1 − D(fake) + 1e-8)).
torch::Tensor discriminator_loss(const torch::Tensor& d_real, const torch::Tensor& d_fake);

// Speaker-VAE KL divergence: −0.5·mean(1 + logvar − mu² − exp(logvar)).
torch::Tensor kld_loss(const torch::Tensor& mu, const torch::Tensor& logvar);

// Diversity regularisation of the speaker-shuffled second cascade.
struct DiversityTerms {
  torch::Tensor loss;     // scalar: mean(clamp(−pose_l1/(z_l1 + 1e-5), min = clamp_min))
  torch::Tensor pose_l1;  // (B,) per-sample Σ smooth_l1(out/β, out_rand.detach()/β)·β, β = 0.05
  torch::Tensor z_l1;     // (B,) per-sample mean |z − z_rand| (both detached)
};
// out/out_rand: (B, T, D) final-level outputs of the true- and shuffled-speaker cascades; z/z_rand (B, Z).
DiversityTerms diversity_regularization(const torch::Tensor& out, const torch::Tensor& out_rand, const torch::Tensor& z,
                                        const torch::Tensor& z_rand, double beta = 0.05, double clamp_min = -1000.0);

// Cross-entropy over the rows of (N, C) features with labels = the diagonal (row i's positive is a_i).
// Inputs may be (B, T, C): they are flattened to (B·T, C). Returns a scalar (positive CE).
torch::Tensor contrastive_ce(const torch::Tensor& text_feat, const torch::Tensor& audio_feat,
                             ContrastiveLogits mode = ContrastiveLogits::kInverse);

// Physical (angle prior) loss on normalized final-level output (B, T, pose_dim): angles of
// `out + mean_dir_vec` (acos clamped to ±(1 − 1e-7), in units of π), Σ over angle pairs of
// mean((a − avg)² / (2·var)).
torch::Tensor physical_loss(const torch::Tensor& out, const Skeleton& sk, double clamp_eps = 1e-7);

// Motion autoencoder reconstruction loss (§6.6, §14) on (B, T, 3·n_bones) normalized dir vecs (the
// "mean-subtracted" vectors): L1 and frame-difference L1 as per-sample means summed over the batch, plus
// cos_weight·Σ over batch × frames × bones of (1 − cos(recon_bone, target_bone)).
struct AutoencoderTerms {
  torch::Tensor loss, l1, diff_l1, cos;
};
AutoencoderTerms autoencoder_loss(const torch::Tensor& recon, const torch::Tensor& target, double cos_weight = 0.001);

}  // namespace ha2g::train
