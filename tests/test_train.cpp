// Tests of train/: every loss against hand computations, the training step against the published fixture,
// checkpoints/resume and an end-to-end "it learns" run on a tiny synthetic corpus.
#include <torch/torch.h>

#include <cmath>

#include "common/error.h"
#include "skeleton/skeleton.h"
#include "testing.h"
#include "train/losses.h"

using namespace ha2g;
using namespace ha2g::train;

namespace {
double item(const torch::Tensor& t) { return t.item<double>(); }
double huber1(double x) { return std::abs(x) < 1 ? 0.5 * x * x : std::abs(x) - 0.5; }
}  // namespace

TEST(Losses, ScaledSmoothL1MatchesHandComputation) {
  // a−b = {0.05, −0.3, 0, 0.1}: with β = 0.1 the per-element values are 0.5·0.05²/0.1, 0.3 − 0.05, 0, 0.05.
  auto a = torch::tensor({0.05, -0.3, 0.0, 0.1}, torch::kFloat64);
  auto b = torch::zeros({4}, torch::kFloat64);
  double expect = (0.5 * 0.05 * 0.05 / 0.1 + (0.3 - 0.05) + 0.0 + 0.05) / 4;
  EXPECT_NEAR(item(scaled_smooth_l1(a, b, 0.1)), expect, 1e-12);
  // Equal to PyTorch's own beta parameter (smooth_l1 with β divides the quadratic part by β).
  auto x = torch::randn({3, 34, 24}, torch::kFloat64), y = torch::randn({3, 34, 24}, torch::kFloat64);
  EXPECT_NEAR(item(scaled_smooth_l1(x, y, 0.1)), item(torch::smooth_l1_loss(x, y, at::Reduction::Mean, 0.1)), 1e-12);
  EXPECT_THROW(scaled_smooth_l1(x, torch::zeros({3}), 0.1), Error);
}

TEST(Losses, ReconstructionSumsLevels) {
  std::vector<torch::Tensor> outs{torch::full({2, 3}, 0.5, torch::kFloat64), torch::full({2, 5}, -0.02, torch::kFloat64)};
  std::vector<torch::Tensor> tgts{torch::zeros({2, 3}, torch::kFloat64), torch::zeros({2, 5}, torch::kFloat64)};
  double expect = 0.1 * (huber1(5.0)) + 0.1 * huber1(0.2);
  EXPECT_NEAR(item(reconstruction_loss(outs, tgts, 0.1)), expect, 1e-12);
  EXPECT_THROW(reconstruction_loss(outs, {tgts[0]}, 0.1), Error);
}

TEST(Losses, GanAndDiscriminator) {
  auto fake = torch::tensor({0.25, 0.5}, torch::kFloat64);
  auto real = torch::tensor({0.8, 0.9}, torch::kFloat64);
  EXPECT_NEAR(item(gan_generator_loss(fake)), -(std::log(0.25 + 1e-8) + std::log(0.5 + 1e-8)) / 2, 1e-12);
  double d = -((std::log(0.8 + 1e-8) + std::log(1 - 0.25 + 1e-8)) + (std::log(0.9 + 1e-8) + std::log(1 - 0.5 + 1e-8))) / 2;
  EXPECT_NEAR(item(discriminator_loss(real, fake)), d, 1e-12);
  // The 1e-8 keeps a perfectly confident discriminator finite.
  EXPECT_TRUE(std::isfinite(item(gan_generator_loss(torch::zeros({3})))));
}

TEST(Losses, Kld) {
  auto mu = torch::tensor({{0.5, -1.0}}, torch::kFloat64);
  auto lv = torch::tensor({{0.0, std::log(2.0)}}, torch::kFloat64);
  double e = -0.5 * ((1 + 0 - 0.25 - 1) + (1 + std::log(2.0) - 1 - 2)) / 2;
  EXPECT_NEAR(item(kld_loss(mu, lv)), e, 1e-12);
  EXPECT_NEAR(item(kld_loss(torch::zeros({4, 16}), torch::zeros({4, 16}))), 0.0, 1e-12);
}

TEST(Losses, DiversityRegularization) {
  // Two samples, T=1, D=2; sample 0 differs by 0.02 (quadratic zone of β=0.05), sample 1 by 1.0.
  auto out = torch::tensor({{{0.02, 0.0}}, {{1.0, 0.0}}}, torch::kFloat64);
  auto rnd = torch::zeros({2, 1, 2}, torch::kFloat64);
  auto z = torch::tensor({{1.0, 1.0}, {0.0, 0.0}}, torch::kFloat64);
  auto zr = torch::tensor({{0.0, 0.0}, {0.0, 0.0}}, torch::kFloat64);
  auto t = diversity_regularization(out, rnd, z, zr);
  double p0 = 0.05 * huber1(0.02 / 0.05), p1 = 0.05 * huber1(1.0 / 0.05);
  EXPECT_NEAR(item(t.pose_l1[0]), p0, 1e-12);
  EXPECT_NEAR(item(t.pose_l1[1]), p1, 1e-12);
  EXPECT_NEAR(item(t.z_l1[0]), 1.0, 1e-12);
  EXPECT_NEAR(item(t.z_l1[1]), 0.0, 1e-12);
  // Sample 1 has z_l1 = 0 → −p1/1e-5 is clamped at −1000.
  EXPECT_NEAR(item(t.loss), (-(p0 / (1 + 1e-5)) + -1000.0) / 2, 1e-9);
  // Gradient reaches `out` only (the shuffled branch and z are detached).
  auto o = out.clone().requires_grad_(true), r = rnd.clone().requires_grad_(true);
  diversity_regularization(o, r, z, zr).loss.backward();
  EXPECT_TRUE(o.grad().defined());
  EXPECT_FALSE(r.grad().defined());
}

TEST(Losses, ContrastiveInverseDistance) {
  // Three 2-d rows; after normalisation t = a for row 0, so its own logit is 1/0 = inf in the published
  // form: use distinct rows instead and compare with a hand-built softmax.
  auto t = torch::tensor({{1.0, 0.0}, {0.0, 1.0}, {-1.0, 0.0}}, torch::kFloat64);
  auto a = torch::tensor({{0.6, 0.8}, {-0.8, 0.6}, {-0.6, -0.8}}, torch::kFloat64);
  auto d = torch::zeros({3, 3}, torch::kFloat64);
  double ce = 0;
  for (int i = 0; i < 3; ++i) {
    double lse = 0, pos = 0;
    for (int j = 0; j < 3; ++j) {
      double dx = t[i][0].item<double>() - a[j][0].item<double>(), dy = t[i][1].item<double>() - a[j][1].item<double>();
      double logit = 1.0 / std::sqrt(dx * dx + dy * dy);
      lse += std::exp(logit);
      if (i == j) pos = logit;
    }
    ce += std::log(lse) - pos;
  }
  EXPECT_NEAR(item(contrastive_ce(t, a, ContrastiveLogits::kInverse)), ce / 3, 1e-10);
  // Scale does not matter (rows are L2-normalised), (B, T, C) is flattened.
  EXPECT_NEAR(item(contrastive_ce(3 * t.view({1, 3, 2}), 0.5 * a.view({1, 3, 2}))), ce / 3, 1e-10);
  // TED Gesture form: identical rows give 1/(0 + 1e-8) = 1e8 instead of inf, so the loss stays finite.
  auto g = contrastive_ce(t, t, ContrastiveLogits::kInverseClamped);
  EXPECT_TRUE(std::isfinite(item(g)));
  EXPECT_NEAR(item(g), 0.0, 1e-6);
  EXPECT_THROW(contrastive_ce(t, a.slice(0, 0, 2)), Error);
}

TEST(Losses, PhysicalLossIsZeroAtTheMeanAngles) {
  const Skeleton& sk = ted_gesture();
  // Hand computation on one frame: angles of out + mean_dir_vec, then Σ (a − avg)²/(2 var).
  auto out = torch::randn({1, 1, sk.pose_dim()}, torch::kFloat64) * 0.1;
  auto ang = joint_angles(out + sk.mean_dir_vec_tensor().to(torch::kFloat64), sk, 1e-7).view({-1});
  double expect = 0;
  for (size_t p = 0; p < sk.angle_pairs.size(); ++p) {
    double a = ang[int64_t(p)].item<double>();
    expect += (a - sk.avg_angle[p]) * (a - sk.avg_angle[p]) / (2 * sk.var_angle[p]);
  }
  EXPECT_NEAR(item(physical_loss(out, sk)), expect, 1e-9);
  // Mean over frames: two identical frames give the same value.
  EXPECT_NEAR(item(physical_loss(torch::cat({out, out}, 1), sk)), expect, 1e-9);
  EXPECT_THROW(physical_loss(torch::zeros({1, 1, 5}), sk), Error);
  // TED-Expressive includes the palm normals (41 pairs); finite and differentiable at the mean pose.
  const Skeleton& ex = ted_expressive();
  auto z = torch::zeros({2, 34, ex.pose_dim()}, torch::requires_grad());
  auto l = physical_loss(z, ex);
  l.backward();
  EXPECT_TRUE(std::isfinite(item(l)));
  EXPECT_TRUE(torch::isfinite(z.grad()).all().item<bool>());
}

TEST(Losses, AutoencoderLoss) {
  auto tgt = torch::zeros({2, 3, 6}, torch::kFloat64);
  tgt.select(2, 0).fill_(1.0);  // bone 0 along x
  tgt.select(2, 3).fill_(1.0);  // bone 1 along x
  auto rec = tgt.clone();
  rec[1][2][4] = 1.0;  // sample 1, frame 2: bone 1 becomes (1,1,0)/… → cos = 1/√2
  auto t = autoencoder_loss(rec, tgt, 0.001);
  EXPECT_NEAR(item(t.l1), 1.0 / 18, 1e-12);           // one element of 18 in sample 1
  EXPECT_NEAR(item(t.diff_l1), 1.0 / 12, 1e-12);      // one frame difference of 12 in sample 1
  EXPECT_NEAR(item(t.cos), 1 - 1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(item(t.loss), 1.0 / 18 + 1.0 / 12 + 0.001 * (1 - 1 / std::sqrt(2.0)), 1e-12);
}
