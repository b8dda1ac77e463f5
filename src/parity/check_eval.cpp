// Parity checkers for the evaluation metrics: frechet (FGD + feat_dist), diversity (published batch pairing),
// bc_motion (the BC change-rate curve, motion beats and the AverageMeter, both angle variants).
#include "common/error.h"
#include "eval/beat.h"
#include "eval/metrics.h"
#include "parity/checks.h"
#include "skeleton/skeleton.h"

namespace ha2g::parity {
namespace {

torch::Tensor scalar(double v) { return torch::scalar_tensor(v, torch::kFloat64); }

std::vector<int64_t> to_vec(const torch::Tensor& t) {
  auto c = t.to(torch::kInt64).contiguous();
  return std::vector<int64_t>(c.data_ptr<int64_t>(), c.data_ptr<int64_t>() + c.numel());
}

}  // namespace

void check_frechet(const Fixture& f, Report& r) {
  int64_t n_cases = 0;
  if (f.config.contains("cases") && f.config["cases"].is_array()) n_cases = int64_t(f.config["cases"].size());
  while (f.has("in.c" + std::to_string(n_cases) + ".generated")) ++n_cases;  // tolerate a missing config
  require(n_cases > 0, f.path, "frechet fixture has no cases");
  for (int64_t i = 0; i < n_cases; ++i) {
    const std::string c = "c" + std::to_string(i) + ".";
    if (!f.has("in." + c + "generated")) continue;
    const auto& gen = f.in(c + "generated");
    const auto& real = f.in(c + "real");
    auto sg = eval::feature_stats(gen, "generated"), sr = eval::feature_stats(real, "real");
    // The published means are float32 (np.mean of float32 features).
    r.check_out(f, c + "mu_generated", sg.mu.to(torch::kFloat32));
    r.check_out(f, c + "mu_real", sr.mu.to(torch::kFloat32));
    if (f.has("out." + c + "sigma_generated")) r.check_out(f, c + "sigma_generated", sg.sigma);
    if (f.has("out." + c + "sigma_real")) r.check_out(f, c + "sigma_real", sr.sigma);
    auto fd = eval::frechet_distance(sg, sr);
    r.check_out(f, c + "tr_sqrt", scalar(fd.tr_sqrt));
    r.check_out(f, c + "frechet", scalar(fd.value));
    r.check_out(f, c + "feat_dist", scalar(eval::feature_distance(real, gen)));
    // calculate_frechet_distance on the stored statistics (sigmas stored for some cases only).
    eval::FeatureStats a = sg, b = sr;
    a.mu = f.out(c + "mu_generated").to(torch::kFloat64);
    b.mu = f.out(c + "mu_real").to(torch::kFloat64);
    if (f.has("out." + c + "sigma_generated")) a.sigma = f.out(c + "sigma_generated");
    if (f.has("out." + c + "sigma_real")) b.sigma = f.out(c + "sigma_real");
    r.check_out(f, c + "frechet_from_stats", scalar(eval::frechet_distance(a, b).value));
  }
}

void check_diversity(const Fixture& f, Report& r) {
  const auto& feats = f.in("features");
  require(feats.dim() == 3, f.path, "in.features must be (n_batches, bs, D)");
  std::vector<torch::Tensor> batches;
  for (int64_t b = 0; b < feats.size(0); ++b) batches.push_back(feats[b]);
  r.check_out(f, "diversity", scalar(eval::diversity_batch_pairs(batches, to_vec(f.in("perm")))));
}

void check_bc_motion(const Fixture& f, Report& r) {
  const Skeleton& sk = skeleton_by_name(f.config.value("dataset", std::string("ted_expressive")));
  const auto& dv = f.in("out_dir_vec");
  const double sigma = f.config.value("sigma", 0.1), thres = f.config.value("thres", 0.03);
  auto counts = to_vec(f.in("audio_onset_count"));
  auto on = f.in("audio_onsets").to(torch::kFloat64).contiguous();
  require(on.dim() == 2 && on.size(0) == dv.size(0) && int64_t(counts.size()) == dv.size(0), f.path,
          "onset inputs do not match the batch");
  std::vector<std::vector<double>> onsets(counts.size());
  for (size_t b = 0; b < counts.size(); ++b) {
    require(counts[b] >= 0 && counts[b] <= on.size(1), f.path, "bad onset count");
    for (int64_t k = 0; k < counts[b]; ++k) onsets[b].push_back(on[int64_t(b)][k].item<double>());
  }
  for (int variant = 0; variant < 2; ++variant) {
    const std::string p = variant == 0 ? "" : "nomean.";
    if (!f.has("out." + p + "angle_diff")) continue;
    eval::BeatOptions opt;
    opt.threshold = thres;
    opt.sigma = sigma;
    opt.add_mean_dir_vec = variant == 0;
    auto rate = eval::angle_change_rate(dv, sk, opt.add_mean_dir_vec);
    r.check_out(f, p + "angle_diff", rate);
    const int64_t width = f.out(p + "beat_frames").size(1);
    auto frames = torch::full({dv.size(0), width}, -1, torch::kInt64);
    auto count = torch::zeros({dv.size(0)}, torch::kInt64);
    for (int64_t b = 0; b < dv.size(0); ++b) {
      auto beats = eval::motion_beat_frames(rate[b], thres);
      count[b] = int64_t(beats.size());
      for (size_t k = 0; k < beats.size() && int64_t(k) < width; ++k) frames[b][int64_t(k)] = beats[k];
    }
    r.check_out(f, p + "beat_frames", frames);
    r.check_out(f, p + "beat_count", count);
    eval::BeatAccumulator acc;
    eval::accumulate_bc(dv, onsets, sk, opt, acc);
    r.check_out(f, p + "bc", torch::tensor({acc.sum, double(acc.onsets), acc.value()}, torch::kFloat64));
  }
}

}  // namespace ha2g::parity
