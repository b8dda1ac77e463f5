// Unit tests of skeleton/: tables, conversions both ways, levels, angles, resampling, rounding.
#include <torch/torch.h>

#include "audio/features.h"
#include "common/error.h"
#include "io/safetensors.h"
#include "parity/parity.h"
#include "skeleton/skeleton.h"
#include "testing.h"

using namespace ha2g;

TEST(Skeleton, TablesHaveTheDocumentedSizes) {
  const Skeleton& e = ted_expressive();
  EXPECT_EQ(e.n_joints, 43);
  EXPECT_EQ(e.n_bones(), 42);
  EXPECT_EQ(e.n_levels(), 6);
  std::vector<int> dims;
  for (int l = 0; l < 6; ++l) dims.push_back(e.level_dim(l));
  EXPECT_EQ(dims, (std::vector<int>{24, 30, 36, 66, 96, 126}));
  EXPECT_EQ(e.angle_pairs.size(), 41u);
  EXPECT_EQ(e.mean_dir_vec.size(), 126u);
  EXPECT_EQ(e.mean_pose.size(), 129u);
  EXPECT_EQ(e.joint_names.size(), 43u);
  EXPECT_EQ(e.joint_names[7], "right_wrist");
  EXPECT_EQ(e.joint_names[38], "nose");
  const Skeleton& g = ted_gesture();
  EXPECT_EQ(g.n_joints, 10);
  EXPECT_EQ(g.n_bones(), 9);
  EXPECT_EQ(g.n_levels(), 3);
  EXPECT_EQ(g.angle_pairs.size(), 4u);
  EXPECT_EQ(g.level_dim(2), 27);
  // Level 6 is the natural order.
  for (int b = 0; b < 42; ++b) EXPECT_EQ(e.level_bones[5][size_t(b)], b);
  // Bones are in topological order (parent placed before child).
  for (const Skeleton* s : {&e, &g}) {
    std::vector<bool> placed(size_t(s->n_joints), false);
    placed[0] = true;
    for (const auto& b : s->bones) {
      EXPECT_TRUE(placed[size_t(b.parent)]);
      placed[size_t(b.child)] = true;
    }
  }
  EXPECT_THROW(skeleton_by_name("smpl"), Error);
  EXPECT_EQ(&skeleton_for_pose_dim(27), &g);
}

TEST(Skeleton, DirVecRoundTripRecoversKeypointsWithMeanLengths) {
  for (const Skeleton* s : {&ted_expressive(), &ted_gesture()}) {
    // Keypoints built from random unit directions and the mean bone lengths come back exactly.
    torch::manual_seed(0);
    auto d = torch::randn({5, s->n_bones(), 3});
    d = d / d.norm(2, -1, true);
    auto kp = dir_vec_to_keypoints(d, *s);
    ASSERT_EQ(kp.sizes(), (std::vector<int64_t>{5, s->n_joints, 3}));
    EXPECT_TRUE(kp.select(1, 0).abs().max().item<double>() == 0.0);
    auto d2 = keypoints_to_dir_vec(kp, *s);
    EXPECT_LT((d2 - d).abs().max().item<double>(), 1e-5);
    auto n = normalize_dir_vec(d.reshape({5, -1}), *s);
    EXPECT_LT((denormalize_dir_vec(n, *s) - d.reshape({5, -1})).abs().max().item<double>(), 1e-6);
  }
}

TEST(Skeleton, LevelSliceTakesTheLevelBones) {
  const Skeleton& e = ted_expressive();
  auto v = torch::arange(126, torch::kFloat32).unsqueeze(0);
  auto l1 = level_slice(v, e, 0);
  ASSERT_EQ(l1.size(1), 24);
  EXPECT_EQ(l1[0][0].item<float>(), 0.f);
  EXPECT_EQ(l1[0][9].item<float>(), 3 * 37);  // fourth bone of level 1 is bone 37 (nose)
}

TEST(Skeleton, AnglesOfTheMeanPoseAreNearTheirStatistics) {
  const Skeleton& e = ted_expressive();
  auto a = joint_angles(e.mean_dir_vec_tensor().unsqueeze(0), e);
  ASSERT_EQ(a.sizes(), (std::vector<int64_t>{1, 41}));
  EXPECT_GE(a.min().item<double>(), 0.0);
  EXPECT_LE(a.max().item<double>(), 1.0);
  // The mean pose's angles are close to the dataset's mean angles (statistics of the same data).
  auto avg = torch::tensor(e.avg_angle, torch::kFloat64).to(torch::kFloat32);
  EXPECT_LT((a[0] - avg).abs().mean().item<double>(), 0.1);
  // Identical vectors clamp instead of NaN.
  auto same = torch::ones({1, 126});
  EXPECT_FALSE(joint_angles(same, e, 1e-7).isnan().any().item<bool>());
}

TEST(Skeleton, RoundingAndSpectrogramLengths) {
  EXPECT_EQ(round_half_even(42.5), 42);
  EXPECT_EQ(round_half_even(86.5), 86);
  EXPECT_EQ(round_half_even(43.5), 44);
  EXPECT_EQ(spectrogram_length_from_motion_length(34), 70);
  EXPECT_EQ(spectrogram_length_from_motion_length(42), 86);
}

TEST(Skeleton, ResampleKeepsEndpointsAndCount) {
  auto src = torch::randn({50, 43, 3});
  auto out = resample_pose_seq(src, 50.0 / 25.0);  // 25 fps → 15 fps
  EXPECT_EQ(out.size(0), 30);
  EXPECT_LT((out[0] - src[0]).abs().max().item<double>(), 1e-7);
  EXPECT_THROW(resample_pose_seq(src.slice(0, 0, 1), 1.0), Error);
}

TEST(SkeletonParity, PoseConvertFixture) {
  HA2G_REQUIRE_SHARED("parity/pose_convert.safetensors");
  auto lines = parity::run_all({test::shared_dir() + "/parity/pose_convert.safetensors"}, false);
  ASSERT_FALSE(lines.empty());
  for (const auto& l : lines) EXPECT_TRUE(l.pass) << l.output << " " << l.max_abs << " " << l.note;
}
