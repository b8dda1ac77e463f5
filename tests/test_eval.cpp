// Tests of the evaluation metrics: Fréchet distance, Diversity, Beat Consistency (hand cases, synthetic
// motion with its own click audio) and the parity fixtures frechet / diversity / bc_motion.
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "audio/features.h"
#include "common/error.h"
#include "data/loader.h"
#include "data/store.h"
#include "eval/beat.h"
#include "eval/compare.h"
#include "eval/evaluator.h"
#include "eval/metrics.h"
#include "parity/checks.h"
#include "render/plot.h"
#include "skeleton/skeleton.h"
#include "testing.h"
#include "tiny_eval_data.h"

namespace {
using namespace ha2g;
using namespace ha2g::eval;
using ha2g::test::click_track;
using ha2g::test::tiny_config;
using ha2g::test::tiny_dataset;

torch::Tensor randn(std::vector<int64_t> shape, uint64_t seed) {
  auto g = at::detail::createCPUGenerator(seed);
  return torch::randn(shape, g, torch::TensorOptions().dtype(torch::kFloat64));
}

// ---------------------------------------------------------------- Fréchet

TEST(Frechet, IdenticalSetsGiveZero) {
  auto x = randn({300, 16}, 1);
  auto r = frechet_distance(x, x);
  EXPECT_FALSE(r.failed);
  EXPECT_FALSE(r.retried);
  EXPECT_NEAR(r.value, 0.0, 1e-8);
  EXPECT_NEAR(r.mean_term, 0.0, 1e-20);
}

TEST(Frechet, ShiftedMeansGiveSquaredShift) {
  auto x = randn({400, 12}, 2);
  auto delta = torch::linspace(-1.0, 2.0, 12, torch::kFloat64);
  auto r = frechet_distance(x + delta, x);
  const double expect = delta.dot(delta).item<double>();
  EXPECT_NEAR(r.value, expect, 1e-8 * expect);
  EXPECT_NEAR(r.mean_term, expect, 1e-10 * expect);
}

TEST(Frechet, DiagonalGaussiansClosedForm) {
  // FD of N(μ1, diag s1²) and N(μ2, diag s2²) = ‖μ1−μ2‖² + Σ (s1 − s2)².
  FeatureStats a, b;
  a.mu = torch::tensor({0.0, 1.0, 2.0}, torch::kFloat64);
  b.mu = torch::tensor({1.0, 1.0, 0.0}, torch::kFloat64);
  a.sigma = torch::diag(torch::tensor({4.0, 1.0, 9.0}, torch::kFloat64));
  b.sigma = torch::diag(torch::tensor({1.0, 1.0, 1.0}, torch::kFloat64));
  a.n = b.n = 10;
  auto r = frechet_distance(a, b);
  EXPECT_NEAR(r.value, 1.0 + 4.0 + (1.0 + 0.0 + 4.0), 1e-10);
  EXPECT_NEAR(r.tr_sqrt, 2.0 + 1.0 + 3.0, 1e-10);
}

TEST(Frechet, SingularCovarianceIsHandled) {
  // Fewer samples than dimensions (rank-deficient covariance) and a constant feature set (zero covariance).
  auto few = randn({5, 32}, 3), other = randn({7, 32}, 4);
  auto r = frechet_distance(few, other);
  EXPECT_FALSE(r.failed);
  EXPECT_TRUE(std::isfinite(r.value));
  EXPECT_GT(r.value, 0.0);
  auto c1 = torch::ones({10, 8}, torch::kFloat64), c2 = torch::zeros({10, 8}, torch::kFloat64);
  auto z = frechet_distance(c1, c2);
  EXPECT_FALSE(z.failed);
  EXPECT_NEAR(z.value, 8.0, 1e-12);  // only the mean term survives
}

TEST(Frechet, NonFiniteFeaturesGiveDefinedFailureValue) {
  auto x = randn({20, 4}, 5);
  auto y = x.clone();
  y[3][1] = std::numeric_limits<double>::quiet_NaN();
  auto r = frechet_distance(y, x);
  EXPECT_TRUE(r.failed);
  EXPECT_TRUE(r.retried);
  EXPECT_EQ(r.value, 1e10);
  EXPECT_FALSE(r.note.empty());
}

TEST(Frechet, BadInputIsAnError) {
  EXPECT_THROW(frechet_distance(randn({1, 4}, 6), randn({10, 4}, 7)), Error);   // one sample: no covariance
  EXPECT_THROW(frechet_distance(randn({10, 4}, 6), randn({10, 5}, 7)), Error);  // dimensions differ
  EXPECT_THROW(frechet_distance(randn({10}, 6), randn({10}, 7)), Error);        // not (N, D)
  EXPECT_THROW(feature_distance(randn({10, 4}, 6), randn({9, 4}, 7)), Error);
}

TEST(Frechet, FeatureDistanceHandCase) {
  auto a = torch::tensor({{0.0, 0.0}, {1.0, 1.0}}, torch::kFloat64);
  auto b = torch::tensor({{1.0, -2.0}, {1.0, 3.0}}, torch::kFloat64);
  EXPECT_DOUBLE_EQ(feature_distance(a, b), (3.0 + 2.0) / 2.0);
}

// ---------------------------------------------------------------- Diversity

TEST(Diversity, RandomPairsHandCases) {
  // Two samples: every pair is (0,1) or (1,0), distance = L1 between them.
  auto two = torch::tensor({{0.0, 0.0, 0.0}, {1.0, -2.0, 3.0}}, torch::kFloat64);
  auto r = diversity_random_pairs(two, 500, 10, 0);
  EXPECT_DOUBLE_EQ(r.mean, 6.0);
  EXPECT_DOUBLE_EQ(r.std, 0.0);
  ASSERT_EQ(r.per_group.size(), 10u);
  // Identical samples: 0.
  EXPECT_DOUBLE_EQ(diversity_random_pairs(torch::ones({50, 4}), 100, 3, 1).mean, 0.0);
}

TEST(Diversity, RandomPairsDeterministicAndSpread) {
  auto x = randn({200, 16}, 8);
  auto a = diversity_random_pairs(x, 500, 10, 42), b = diversity_random_pairs(x, 500, 10, 42);
  ASSERT_EQ(a.per_group, b.per_group);
  auto c = diversity_random_pairs(x, 500, 10, 43);
  EXPECT_NE(a.per_group, c.per_group);
  EXPECT_GT(a.std, 0.0);
  // E|X−Y| per dim for X, Y ~ N(0,1) is 2/√π: 16 dims → ≈ 18.05.
  EXPECT_NEAR(a.mean, 16 * 2 / std::sqrt(M_PI), 1.0);
}

TEST(Diversity, PublishedBatchPairing) {
  std::vector<torch::Tensor> batches = {torch::zeros({2, 2}), torch::ones({2, 2}), torch::full({2, 2}, 3.0)};
  // perm (2, 0, 1): rows pair batch0↔batch2 (6), batch1↔batch0 (2), batch2↔batch1 (4) → mean 4.
  EXPECT_DOUBLE_EQ(diversity_batch_pairs(batches, std::vector<int64_t>{2, 0, 1}), 4.0);
  EXPECT_DOUBLE_EQ(diversity_batch_pairs(batches, std::vector<int64_t>{0, 1, 2}), 0.0);  // self pairs
  EXPECT_THROW(diversity_batch_pairs(batches, std::vector<int64_t>{0, 0, 1}), Error);
  std::vector<torch::Tensor> uneven = {torch::zeros({2, 2}), torch::ones({3, 2})};
  EXPECT_THROW(diversity_batch_pairs(uneven, std::vector<int64_t>{1, 0}, 1), Error);  // 2 rows vs 3 rows
  EXPECT_THROW(diversity_random_pairs(torch::zeros({1, 3})), Error);
}

// ---------------------------------------------------------------- Beat Consistency

TEST(BeatConsistency, MotionBeatsFollowTheSeedRules) {
  // Seed §5 example: 0.11, 0.1, 0.11, 0.1, 0.11 has local minima but drops of 0.01 < threshold.
  std::vector<double> flat = {0, 0.11, 0.11, 0.10, 0.11, 0.10, 0.11, 0.11};
  EXPECT_TRUE(motion_beat_frames(flat, 0.03).empty());
  EXPECT_EQ(motion_beat_frames(flat, 0.005), (std::vector<int64_t>{3, 5}));
  // Frame 1 is never a beat (the curve starts with the prepended 0); the last frame neither.
  std::vector<double> c = {0, 0.5, 0.9, 0.2, 0.3, 0.29, 0.8, 0.1};
  EXPECT_EQ(motion_beat_frames(c, 0.03), (std::vector<int64_t>{3, 5}));  // 0.29: drops 0.01 / 0.51
  EXPECT_EQ(motion_beat_frames(c, 0.6), (std::vector<int64_t>{3}));
  // Frame 1 is never a beat even when it is a minimum; frame T−1 neither (no right neighbour).
  EXPECT_TRUE(motion_beat_frames(std::vector<double>{0.9, 0.1, 0.9, 0.9, 0.2}, 0.03).empty());
}

TEST(BeatConsistency, AlignmentAndAggregation) {
  const double s = 0.1;
  EXPECT_DOUBLE_EQ(beat_alignment_sum({1.0}, {1.0}, s), 1.0);
  EXPECT_NEAR(beat_alignment_sum({1.0, 2.0}, {1.1, 5.0}, s), std::exp(-0.5) + std::exp(-0.81 / 0.02), 1e-12);
  BeatAccumulator acc;
  EXPECT_FALSE(acc.add({0.5}, {}, s));     // no motion beat: skipped
  EXPECT_FALSE(acc.add({}, {0.5}, s));     // no onset: skipped (the published code would divide by 0)
  EXPECT_FALSE(acc.defined());
  EXPECT_EQ(acc.value(), 0.0);
  EXPECT_TRUE(acc.add({0.5, 1.5}, {0.5}, s));
  EXPECT_TRUE(acc.add({1.0}, {1.0}, s));
  EXPECT_EQ(acc.onsets, 3);
  EXPECT_EQ(acc.samples, 2);
  EXPECT_EQ(acc.skipped_no_motion_beat, 1);
  EXPECT_EQ(acc.skipped_no_onset, 1);
  EXPECT_NEAR(acc.value(), (1.0 + std::exp(-1.0 / 0.02) + 1.0) / 3.0, 1e-12);
}

TEST(BeatConsistency, StillMotionHasNoBeatsAndNoNaN) {
  const auto& sk = ted_expressive();
  auto still = torch::zeros({2, 34, sk.pose_dim()});
  auto rate = angle_change_rate(still, sk, true);
  ASSERT_EQ(rate.sizes(), (std::vector<int64_t>{2, 34}));
  EXPECT_EQ(rate.abs().max().item<double>(), 0.0);
  BeatAccumulator acc;
  accumulate_bc(still, {{0.5, 1.0}, {0.2}}, sk, BeatOptions{}, acc);
  EXPECT_EQ(acc.skipped_no_motion_beat, 2);
  EXPECT_EQ(acc.value(), 0.0);
  EXPECT_THROW(angle_change_rate(torch::zeros({2, 34, 27}), sk, true), Error);
  EXPECT_THROW(accumulate_bc(still, {{0.5}}, sk, BeatOptions{}, acc), Error);  // onset lists ≠ batch
}

// Synthetic motion: the right forearm and hand swing rigidly about the elbow's hinge axis
// (normalize(m20 × m21), bones 20 = upper arm, 21 = forearm), so only the elbow angle (20, 21) changes,
// by exactly the swing angle. The swing is a cosine ease between turning points placed half a frame before
// a frame: the angle is symmetric about each turning point, so the change rate is exactly 0 on the frame
// after it and that frame is a motion beat. Before the first / after the last turning point it holds still.
// Returns (T, 126) normalized direction vectors (minus the mean, like generator output).
torch::Tensor swinging_motion(const std::vector<double>& turns, int64_t T, const Skeleton& sk, double amplitude = 0.5,
                              bool both_arms = false) {
  auto mean = torch::tensor(sk.mean_dir_vec, torch::kFloat64).view({-1, 3});
  // (upper arm, first moving bone, end) per arm: right 20 / 21..36, left 3 / 4..19.
  std::vector<std::array<int, 3>> arms = {{20, 21, 37}};
  if (both_arms) arms.push_back({3, 4, 20});
  std::vector<double> alpha(static_cast<size_t>(T));
  for (int64_t t = 0; t < T; ++t) {
    const double x = double(t);
    double a;
    if (x <= turns.front()) {
      a = 1.0;
    } else if (x >= turns.back()) {
      a = (turns.size() % 2 == 1) ? 1.0 : -1.0;
    } else {
      size_t k = 0;
      while (turns[k + 1] <= x) ++k;
      const double u = (x - turns[k]) / (turns[k + 1] - turns[k]);
      a = (k % 2 == 0 ? 1.0 : -1.0) * std::cos(M_PI * u);
    }
    alpha[size_t(t)] = amplitude * (1.0 + a);  // in [0, 2·amplitude]: the elbow only opens further
  }
  std::vector<torch::Tensor> frames;
  for (int64_t t = 0; t < T; ++t) {
    // Rodrigues rotation of the forearm and hand bones by alpha about the hinge axis.
    const double c = std::cos(alpha[size_t(t)]), s = std::sin(alpha[size_t(t)]);
    auto f = mean.clone();
    for (const auto& arm : arms) {
      auto axis = torch::cross(mean[arm[0]], mean[arm[1]], 0);
      axis = axis / axis.norm();
      auto rows = f.slice(0, arm[1], arm[2]).clone();
      auto k = axis.unsqueeze(0).expand_as(rows);
      auto kxv = torch::cross(k, rows, 1);
      auto kdv = (rows * k).sum(1, true);
      f.slice(0, arm[1], arm[2]).copy_(rows * c + kxv * s + k * kdv * (1 - c));
    }
    frames.push_back((f - mean).reshape({-1}));
  }
  return torch::stack(frames);
}

TEST(BeatConsistency, SyntheticMotionBeatsAtTurningPoints) {
  const auto& sk = ted_expressive();
  auto motion = swinging_motion({2.5, 10.5, 18.5, 26.5, 34.5}, 34, sk);
  auto rate = angle_change_rate(motion.unsqueeze(0), sk, true)[0];
  EXPECT_EQ(motion_beat_frames(rate, 0.03), (std::vector<int64_t>{11, 19, 27}));
  // Onsets at the beats score 1; onsets half-way between beats score far lower.
  BeatAccumulator on, off;
  accumulate_bc(motion.unsqueeze(0), {{11 / 15.0, 19 / 15.0, 27 / 15.0}}, sk, BeatOptions{}, on);
  accumulate_bc(motion.unsqueeze(0), {{15 / 15.0, 23 / 15.0, 31 / 15.0}}, sk, BeatOptions{}, off);
  EXPECT_NEAR(on.value(), 1.0, 1e-12);
  EXPECT_LT(off.value(), 0.2);
  EXPECT_EQ(on.motion_beats, 3);
}

TEST(BeatConsistency, MotionAlignedWithItsOwnAudioBeatsShiftedAudio) {
  // Ground-truth synthetic motion (both forearms swinging, turning points 8–10 frames apart) and its own
  // audio: a click at every motion beat. BC against that audio must beat BC against the same clicks shifted
  // by 0.3 s (half a beat period), with real onset detection in between.
  const auto& sk = ted_expressive();
  std::vector<double> turns;
  for (double f = 5.5; f < 140; f += (turns.size() % 3 == 0 ? 8 : turns.size() % 3 == 1 ? 9 : 10)) turns.push_back(f);
  const int64_t T = 150;  // 10 s
  auto motion = swinging_motion(turns, T, sk, 0.5, true);
  auto beats = motion_beat_frames(angle_change_rate(motion.unsqueeze(0), sk, true)[0], 0.03);
  ASSERT_GE(beats.size(), turns.size() - 2);
  auto beat_times = frames_to_times(beats, 15.0);
  std::vector<double> shifted;
  for (double t : beat_times) shifted.push_back(t + 0.3);
  auto own = click_track(beat_times, 10.0), off = click_track(shifted, 10.0);
  auto detected = onset_times(own.data(), int64_t(own.size()));
  EXPECT_GE(detected.size(), beat_times.size() - 1);  // the clicks are found as onsets
  MotionBCOptions o;
  auto a = motion_bc(motion.to(torch::kFloat32), sk, own, o);
  auto b = motion_bc(motion.to(torch::kFloat32), sk, off, o);
  ASSERT_TRUE(a.with_mean.defined());
  ASSERT_TRUE(b.with_mean.defined());
  EXPECT_GT(a.with_mean.value(), 0.6);
  EXPECT_LT(b.with_mean.value(), 0.3);
  EXPECT_GT(a.with_mean.value(), b.with_mean.value() + 0.3);
  EXPECT_EQ(a.beats_with_mean, int64_t(beats.size()));
  EXPECT_EQ(a.frames, T);
  // Still motion: no beats → BC undefined (reported as n/a, never NaN).
  auto still = motion_bc(torch::zeros({T, sk.pose_dim()}), sk, own, o);
  EXPECT_FALSE(still.with_mean.defined());
  EXPECT_EQ(still.beats_with_mean, 0);
  EXPECT_TRUE(still.to_json()["bc_with_mean"].is_null());
}

TEST(BeatConsistency, SweepWritesCsvAndPng) {
  const auto& sk = ted_expressive();
  auto motion = swinging_motion({2.5, 10.5, 18.5, 26.5, 34.5}, 34, sk).unsqueeze(0);
  BeatSweep sweep;
  sweep.add(motion, {{11 / 15.0, 20 / 15.0}}, sk);
  ASSERT_EQ(sweep.points().size(), 30u);
  EXPECT_NEAR(sweep.points().front().threshold, 0.01, 1e-15);
  EXPECT_NEAR(sweep.points().back().threshold, 0.30, 1e-15);
  for (const auto& p : sweep.points()) {
    EXPECT_TRUE(std::isfinite(p.with_mean.value()));
    EXPECT_TRUE(std::isfinite(p.without_mean.value()));
  }
  auto dir = test::temp_dir("eval_sweep");
  write_sweep_csv(dir + "/bc_sweep.csv", sweep.points());
  write_line_plot_png(dir + "/bc_sweep.png", sweep_plot(sweep.points()));
  std::ifstream csv(dir + "/bc_sweep.csv");
  std::string line;
  int lines = 0;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("threshold,bc_with_mean,bc_without_mean", 0), 0u);
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, 30);
  std::ifstream png(dir + "/bc_sweep.png", std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  EXPECT_GT(std::filesystem::file_size(dir + "/bc_sweep.png"), 5000u);
  std::filesystem::remove_all(dir);
}

// ---------------------------------------------------------------- the protocol end to end

EvalOptions tiny_options(int64_t diversity_groups) {
  EvalOptions o;
  o.batch_size = 8;
  o.progress = false;
  o.workers = 0;
  o.seed = 5;
  o.diversity_groups = diversity_groups;
  return o;
}

TEST(Evaluate, TinyModelEndToEnd) {
  torch::manual_seed(3);
  auto dir = tiny_dataset(test::temp_dir("eval_ds") + "/ds", 20);
  auto ds = data::Dataset::open(dir);
  ModelConfig cfg = tiny_config(*ds, 1);
  HA2GModel model(cfg);
  MotionAE ae(MotionAEOptions(126));
  EvalOptions o = tiny_options(3);
  auto rep = evaluate(model, ae, ds, {}, o);
  EXPECT_EQ(rep.windows, 16);  // 20 windows, batches of 8, the last partial one dropped
  EXPECT_EQ(rep.batches, 2);
  EXPECT_FALSE(rep.fgd.failed);
  EXPECT_TRUE(std::isfinite(rep.fgd.value));
  EXPECT_GT(rep.fgd.value, 0.0);
  EXPECT_GT(rep.l1, 0.0);
  EXPECT_GE(rep.diversity_batch, 0.0);  // 0 when the random batch permutation is the identity
  EXPECT_GT(rep.diversity_random.mean, 0.0);
  EXPECT_EQ(rep.diversity_random.per_group.size(), 3u);
  EXPECT_EQ(rep.bc_with_mean.samples + rep.bc_with_mean.skipped_no_motion_beat + rep.bc_with_mean.skipped_no_onset,
            16);
  auto j = nlohmann::json::parse(rep.to_json().dump());  // valid JSON: no NaN anywhere
  EXPECT_EQ(j["windows"], 16);
  EXPECT_TRUE(j["fgd"].is_number());
  EXPECT_FALSE(rep.table().empty());
  // Same seed → same numbers.
  auto rep2 = evaluate(model, ae, ds, {}, o);
  EXPECT_EQ(rep2.fgd.value, rep.fgd.value);
  EXPECT_EQ(rep2.diversity_random.per_group, rep.diversity_random.per_group);

  // Bad input: clear errors.
  MotionAE wrong(MotionAEOptions(27));
  EXPECT_THROW(evaluate(model, wrong, ds, {}, o), Error);     // autoencoder for another pose size
  EvalOptions t = o;
  t.split = "test";
  EXPECT_THROW(evaluate(model, ae, ds, {}, t), Error);        // zero windows
  EvalOptions big = o;
  big.batch_size = 32;
  EXPECT_THROW(evaluate(model, ae, ds, {}, big), Error);      // no full batch
  EvalOptions spk = o;
  spk.speaker = 99;
  EXPECT_THROW(evaluate(model, ae, ds, {}, spk), Error);      // speaker out of range
  std::filesystem::remove_all(std::filesystem::path(dir).parent_path());
}

TEST(Evaluate, TedGestureWithTheEmbeddingNet) {
  // The published TED Gesture FGD network (EmbeddingNet, pose mode) behind the same protocol: its 32-d
  // features of the real and generated windows.
  torch::manual_seed(6);
  auto dir = tiny_dataset(test::temp_dir("eval_tg") + "/ds", 16, ted_gesture());
  auto ds = data::Dataset::open(dir);
  ModelConfig cfg;
  cfg.dataset = "ted_gesture";
  cfg.n_words = ds->meta().words.size();
  cfg.n_speakers = ds->meta().speakers.size();
  resolve_config(cfg);
  FeatureNet ae = EmbeddingNet(EmbeddingNetOptions(27, 1).mode(EmbedMode::Pose));
  EXPECT_EQ(ae.feature_dim(), 32);
  EvalOptions o = tiny_options(2);
  auto truth = [](const data::Batch& b, torch::Generator&) { return b.poses; };
  auto moved = [](const data::Batch& b, torch::Generator&) { return b.poses * 4.0 + 0.3; };
  auto same = evaluate(cfg, truth, ae, ds, {}, o);
  auto off = evaluate(cfg, moved, ae, ds, {}, o);
  EXPECT_EQ(off.windows, 16);
  EXPECT_EQ(off.settings["fgd_net"], "embedding_net");
  EXPECT_GT(off.fgd.value, 1e-4);
  EXPECT_LT(std::abs(same.fgd.value), 0.01 * off.fgd.value);  // the same windows: the same features
  EXPECT_GT(off.feat_dist, 0.0);
  // A network for the other skeleton is refused either way round.
  EXPECT_THROW(evaluate(cfg, truth, FeatureNet(MotionAE(MotionAEOptions(126))), ds, {}, o), Error);
  auto ex = data::Dataset::open(tiny_dataset(test::temp_dir("eval_tg_ex") + "/ex", 8));
  ModelConfig ecfg = tiny_config(*ex, 1);
  resolve_config(ecfg);
  EXPECT_THROW(evaluate(ecfg, truth, ae, ex, {}, o), Error);
}

TEST(Compare, HA2GAndTheFourBaselinesOnTheSameWindows) {
  torch::manual_seed(4);
  auto dir = tiny_dataset(test::temp_dir("eval_cmp") + "/ds", 20);
  auto ds = data::Dataset::open(dir);
  ModelConfig cfg = tiny_config(*ds, 2);
  cfg.s2g_width1 = 4;
  cfg.s2g_width2 = 6;
  cfg.s2g_width3 = 8;
  cfg.context_gru_hidden = 8;
  cfg.decoder_gru_hidden = 8;
  cfg.decoder_gru_layers = 2;
  cfg.conv_dis_hidden = 8;
  MotionAE ae(MotionAEOptions(126));
  EvalOptions o = tiny_options(2);
  o.bc_sweep = true;
  std::vector<CompareRow> rows;
  HA2GModel h(cfg);
  rows.push_back({"HA2G", "ha2g.safetensors", evaluate(h, ae, ds, {}, o)});
  for (ModelKind k : {ModelKind::kSeq2Seq, ModelKind::kSpeech2Gesture, ModelKind::kJointEmbedding,
                      ModelKind::kMultimodalContext}) {
    ModelConfig c = cfg;
    c.model = k;
    BaselineModel m(c);
    rows.push_back({enum_name(k), "m.safetensors", evaluate(m, ae, ds, {}, o)});
  }
  rows.push_back({"Ground truth", "",
                  evaluate(cfg, [](const data::Batch& b, torch::Generator&) { return b.poses; }, ae, ds, {}, o)});
  for (const auto& r : rows) {
    EXPECT_EQ(r.report.windows, 16) << r.method;  // the same windows for every method
    EXPECT_TRUE(std::isfinite(r.report.fgd.value)) << r.method;
    EXPECT_EQ(r.report.sweep.size(), 30u) << r.method;
  }
  EXPECT_LT(rows.back().report.fgd.value, rows[0].report.fgd.value);  // the ground truth against itself
  EXPECT_EQ(rows.back().report.l1, 0.0);
  EXPECT_GT(rows[1].report.l1, 0.0);

  const std::string out = std::filesystem::path(dir).parent_path().string();
  const std::string md = compare_markdown(rows);
  EXPECT_EQ(std::count(md.begin(), md.end(), '\n'), 2 + 6);  // header, rule, six rows
  for (const auto& r : rows) EXPECT_NE(md.find("| " + r.method + " |"), std::string::npos) << r.method;
  write_compare_csv(out + "/compare.csv", rows);
  write_bc_curves_csv(out + "/bc.csv", rows);
  std::ifstream f(out + "/bc.csv");
  std::string header, line;
  std::getline(f, header);
  EXPECT_EQ(header, "threshold,HA2G,seq2seq,speech2gesture,joint_embedding,multimodal_context,Ground truth");
  int n = 0;
  while (std::getline(f, line)) ++n;
  EXPECT_EQ(n, 30);
  auto plot = bc_curves_plot(rows, "t");
  ASSERT_EQ(plot.series.size(), 6u);
  EXPECT_TRUE(plot.series.back().dashed);  // the ground truth
  write_line_plot_png(out + "/bc.png", plot);
  EXPECT_GT(std::filesystem::file_size(out + "/bc.png"), 1000u);
  auto j = nlohmann::json::parse(compare_json(rows).dump());
  EXPECT_EQ(j["methods"].size(), 6u);
  rows[2].report.sweep.clear();  // a method evaluated without the sweep cannot be drawn
  EXPECT_THROW(write_bc_curves_csv(out + "/bad.csv", rows), Error);
  std::filesystem::remove_all(out);
}

TEST(Evaluate, AblationConfigMustMatchTheModel) {
  ModelConfig m, c;
  EXPECT_NO_THROW(require_same_architecture(m, c, "cfg"));
  c.holistic = true;
  EXPECT_THROW(require_same_architecture(m, c, "cfg"), Error);
  c = m;
  c.n_pre_poses = 7;
  EXPECT_THROW(require_same_architecture(m, c, "cfg"), Error);
  c = m;
  c.loss_physical_weight = 0;  // a training-only difference is fine
  c.quirks.bc_add_mean = false;
  EXPECT_NO_THROW(require_same_architecture(m, c, "cfg"));
  // Every shipped ablation config parses.
  for (const char* f : {"ablation_fhigh_only", "ablation_holistic", "ablation_no_phy", "ablation_no_contrastive",
                        "ablation_m1", "ablation_m4", "ablation_m7"})
    EXPECT_NO_THROW(load_model_config(test::source_dir() + "/configs/" + f + ".yml")) << f;
}

// ---------------------------------------------------------------- parity fixtures

void run_fixture(const std::string& name, void (*fn)(const parity::Fixture&, parity::Report&)) {
  auto f = parity::load_fixture(test::shared_dir() + "/parity/" + name + ".safetensors");
  parity::Report r(name);
  fn(f, r);
  ASSERT_FALSE(r.lines().empty());
  for (const auto& l : r.lines())
    EXPECT_TRUE(l.pass) << name << " " << l.output << ": max|diff| " << l.max_abs << " > tol " << l.tol << " "
                        << l.note;
}

TEST(EvalParity, Frechet) {
  HA2G_REQUIRE_SHARED("parity/frechet.safetensors");
  run_fixture("frechet", parity::check_frechet);
}
TEST(EvalParity, Diversity) {
  HA2G_REQUIRE_SHARED("parity/diversity.safetensors");
  run_fixture("diversity", parity::check_diversity);
}
TEST(EvalParity, BcMotion) {
  HA2G_REQUIRE_SHARED("parity/bc_motion.safetensors");
  run_fixture("bc_motion", parity::check_bc_motion);
}

}  // namespace
