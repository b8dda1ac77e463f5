// Tests of train/: every loss against hand computations, the training step against the published fixture,
// checkpoints/resume and an end-to-end "it learns" run on a tiny synthetic corpus.
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "data/build.h"
#include "data/loader.h"
#include "data/synth.h"
#include "eval/evaluator.h"
#include "modelfile/model_file.h"
#include "io/safetensors.h"
#include "model/config.h"
#include "model/ha2g_model.h"
#include "model/weights.h"
#include "parity/checks.h"
#include "skeleton/skeleton.h"
#include "e2e.h"
#include "testing.h"
#include "tiny_eval_data.h"
#include "train/checkpoint.h"
#include "train/losses.h"
#include "train/train_step.h"
#include "train/trainer.h"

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

// ---- training step parity --------------------------------------------------------------------------


namespace fs = std::filesystem;

TEST(TrainStep, MatchesPublishedIteration) {
  HA2G_REQUIRE_SHARED("parity/train_step.safetensors");
  auto f = parity::load_fixture(test::shared_dir() + "/parity/train_step.safetensors");
  parity::Report r("train_step");
  parity::check_train_step(f, r);
  int checked = 0;
  for (const auto& l : r.lines()) {
    EXPECT_TRUE(l.pass) << l.output << ": max |diff| " << l.max_abs << " > tol " << l.tol << " " << l.note;
    ++checked;
  }
  EXPECT_GT(checked, 150);  // every term, intermediate, gradient and Adam step of the fixture
}

TEST(TrainStep, RejectsBadShapes) {
  ModelConfig cfg;
  cfg.hidden_size = 16;
  cfg.n_layers = 1;
  cfg.n_words = 10;
  cfg.n_speakers = 3;
  HA2GModel model(cfg);
  auto opt = train::make_optimizers(model, cfg);
  EXPECT_EQ(opt.gen.size(), 6u);
  train::StepInputs in;
  in.spec = torch::zeros({2, 128, 70});
  in.text = torch::zeros({2, 34}, torch::kInt64);
  in.target = torch::zeros({2, 34, 27});  // wrong pose dim for TED-Expressive
  in.vid = torch::ones({2}, torch::kInt64);
  EXPECT_THROW(train::train_step(model, opt, in), Error);
  in.target = torch::zeros({1, 34, 126});  // batch of one
  EXPECT_THROW(train::train_step(model, opt, in), Error);
}

// ---- checkpoints -----------------------------------------------------------------------------------

namespace {
struct TinyNet : torch::nn::Module {
  TinyNet() { fc = register_module("fc", torch::nn::Linear(4, 3)); }
  torch::nn::Linear fc{nullptr};
};
void adam_steps(TinyNet& m, torch::optim::Adam& o, int n, uint64_t seed) {
  torch::manual_seed(seed);
  for (int i = 0; i < n; ++i) {
    o.zero_grad();
    auto x = torch::randn({5, 4});
    m.fc->forward(x).pow(2).sum().backward();
    o.step();
  }
}
}  // namespace

TEST(Checkpoint, RestoresParametersMomentsAndRng) {
  std::string dir = test::temp_dir("ckpt");
  auto a = std::make_shared<TinyNet>();
  torch::optim::Adam oa(a->parameters(), torch::optim::AdamOptions(1e-2).betas({0.5, 0.999}));
  adam_steps(*a, oa, 3, 1);
  train::TrainState st;
  st.next_epoch = 7;
  st.best_metric = 0.25;
  st.best_epoch = 5;
  torch::manual_seed(42);
  std::string path = dir + "/last.safetensors";
  train::save_train_state(path, *a, {{"net", &oa, a.get(), {}}}, st);
  auto after_save = torch::rand({3});  // what the generator yields after the saved point

  auto b = std::make_shared<TinyNet>();
  torch::optim::Adam ob(b->parameters(), torch::optim::AdamOptions(1e-2).betas({0.5, 0.999}));
  torch::manual_seed(999);
  auto got = train::load_train_state(path, *b, {{"net", &ob, b.get(), {}}});
  EXPECT_EQ(got.next_epoch, 7);
  EXPECT_EQ(got.best_epoch, 5);
  EXPECT_DOUBLE_EQ(got.best_metric, 0.25);
  EXPECT_TRUE(torch::equal(torch::rand({3}), after_save));  // RNG restored
  EXPECT_TRUE(torch::equal(a->fc->weight, b->fc->weight));
  // Continuing both gives identical parameters: the Adam moments and step counts came back.
  adam_steps(*a, oa, 2, 5);
  adam_steps(*b, ob, 2, 5);
  EXPECT_TRUE(torch::equal(a->fc->weight, b->fc->weight));
  EXPECT_TRUE(torch::equal(a->fc->bias, b->fc->bias));
  // No temporary file is left behind.
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().filename().string(), "last.safetensors");

  // Mismatched module, truncated file and wrong format are errors naming the file.
  struct Other : torch::nn::Module {
    Other() { fc = register_module("fc", torch::nn::Linear(4, 2)); }
    torch::nn::Linear fc{nullptr};
  };
  auto c = std::make_shared<Other>();
  torch::optim::Adam oc(c->parameters(), torch::optim::AdamOptions(1e-2));
  EXPECT_THROW(train::load_train_state(path, *c, {{"net", &oc, c.get(), {}}}), Error);
  std::string bytes = read_file(path);
  write_bytes_atomic(dir + "/torn.safetensors", bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(train::load_train_state(dir + "/torn.safetensors", *b, {{"net", &ob, b.get(), {}}}), Error);
  save_safetensors(dir + "/plain.safetensors", {{"x", torch::zeros({1})}});
  EXPECT_THROW(train::load_train_state(dir + "/plain.safetensors", *b, {{"net", &ob, b.get(), {}}}), Error);
  fs::remove_all(dir);
}

// ---- end to end: a tiny model on a synthetic corpus ---------------------------------------------------

namespace {
class TrainEndToEnd : public ::testing::Test {
 protected:
  static inline std::string root, dataset, setup_error;
  static void SetUpTestSuite() {
    root = test::temp_dir("train_e2e");
    try {
      dataset = test::synth_dataset(root, 2.5, 2, 7);
    } catch (const std::exception& e) {
      setup_error = e.what();
    }
  }
  static void TearDownTestSuite() { fs::remove_all(root); }
  void SetUp() override { ASSERT_TRUE(setup_error.empty()) << "synthetic corpus: " << setup_error; }

  static train::TrainOptions options(const std::string& out, int64_t epochs, int64_t limit_train, int64_t limit_val) {
    train::TrainOptions o;
    o.config = load_model_config(test::source_dir() + "/configs/tiny.yml");
    o.config_source = "configs/tiny.yml";
    // Batches of 8 keep one iteration (dominated by the full-size audio encoder) at a few seconds on 2 cores.
    apply_config_override(o.config, "batch_size=8");
    o.data_dir = dataset;
    o.out_dir = out;
    o.epochs = epochs;
    o.seed = 1;
    o.limit_train = limit_train;
    o.limit_val = limit_val;
    o.workers = 2;
    o.progress = false;
    o.quiet = true;
    return o;
  }
  static std::vector<nlohmann::json> metrics(const std::string& out) {
    std::vector<nlohmann::json> v;
    std::ifstream f(out + "/metrics.jsonl");
    std::string line;
    while (std::getline(f, line))
      if (!line.empty()) v.push_back(nlohmann::json::parse(line));
    return v;
  }
};
}  // namespace

TEST_F(TrainEndToEnd, ValidationLossFallsBelowFirstEpochAndMeanPose) {
  const int64_t epochs = 4, limit_train = 96, limit_val = 32;
  std::string out = root + "/learn";
  auto s = train::run_training(options(out, epochs, limit_train, limit_val));
  // Mean-pose baseline: predicting zeros (= the mean pose) on the same validation windows.
  auto ds = data::Dataset::open(dataset);
  data::LoaderOptions vo;
  vo.split = ds->size("val") >= 2 ? "val" : "train";
  vo.shuffle = false;
  vo.limit = limit_val;
  vo.batch_size = std::min<int64_t>(16, std::min<int64_t>(limit_val, ds->size(vo.split)));
  vo.workers = 0;
  data::Loader vl(ds, vo);
  double abs_sum = 0;
  int64_t n = 0;
  while (auto b = vl.next()) {
    abs_sum += b->poses.abs().mean().item<double>() * double(b->size());
    n += b->size();
  }
  ASSERT_GT(n, 0);
  const double baseline = abs_sum / double(n);
  std::printf("val L1: first %.4f final %.4f, mean-pose baseline %.4f (%s)\n", s.first_val_loss, s.final_val_loss,
              baseline, s.line().c_str());
  EXPECT_EQ(s.epochs_run, epochs);
  EXPECT_LT(s.final_val_loss, 0.8 * s.first_val_loss);
  EXPECT_LT(s.final_val_loss, baseline);

  // metrics.jsonl: one object per epoch with the loss terms, then the final validation.
  auto m = metrics(out);
  ASSERT_EQ(m.size(), size_t(epochs + 1));
  for (int64_t e = 0; e < epochs; ++e) {
    EXPECT_EQ(m[size_t(e)]["epoch"].get<int64_t>(), e);
    for (const char* k : {"train_loss", "val_loss", "seconds", "train_c_pos", "train_phy", "train_KLD"})
      EXPECT_TRUE(m[size_t(e)].contains(k)) << k;
  }
  // tiny.yml: loss_warmup 1, so the D step and the GAN term start in epoch 2.
  EXPECT_TRUE(m[2].contains("train_gen"));
  EXPECT_FALSE(m[1].contains("train_gen"));
  EXPECT_TRUE(m.back().contains("final"));
  // Best and periodic checkpoints are loadable model files; the resume state exists.
  auto best = load_model_file(out + "/best.safetensors");
  EXPECT_EQ(best.config.hidden_size, 48);
  EXPECT_TRUE(fs::exists(out + "/checkpoint_002.safetensors"));
  EXPECT_TRUE(fs::exists(out + "/last.safetensors"));
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST_F(TrainEndToEnd, ResumeContinuesExactly) {
  const int64_t limit_train = 16, limit_val = 8;
  std::string a = root + "/straight", b = root + "/resumed";
  // loss_warmup 0: the D step runs from epoch 1, so the discriminator's Adam state crosses the resume.
  auto opts = [&](const std::string& out, int64_t epochs) {
    auto o = options(out, epochs, limit_train, limit_val);
    apply_config_override(o.config, "loss_warmup=0");
    return o;
  };
  train::run_training(opts(a, 3));
  train::run_training(opts(b, 2));
  // A fresh run must not overwrite an existing one; resuming needs a state.
  EXPECT_THROW(train::run_training(opts(b, 3)), Error);
  auto ro = opts(b, 3);
  ro.resume = true;
  auto s = train::run_training(ro);
  EXPECT_EQ(s.first_epoch, 2);
  EXPECT_EQ(s.epochs_run, 1);
  auto no = opts(root + "/nothing", 3);
  no.resume = true;
  EXPECT_THROW(train::run_training(no), Error);

  // Same parameters, optimizer moments and epoch as the uninterrupted run.
  auto fa = load_safetensors(a + "/last.safetensors"), fb = load_safetensors(b + "/last.safetensors");
  EXPECT_EQ(fa.meta("next_epoch"), "3");
  EXPECT_EQ(fb.meta("next_epoch"), "3");
  ASSERT_EQ(fa.tensors.size(), fb.tensors.size());
  for (const auto& [k, t] : fa.tensors) {
    ASSERT_TRUE(fb.has(k)) << k;
    if (k == "rng.cpu") continue;
    EXPECT_TRUE(torch::allclose(t.to(torch::kFloat64), fb.at(k).to(torch::kFloat64), 1e-5, 1e-6)) << k;
  }
  auto m = metrics(b);
  ASSERT_EQ(m.size(), 4u);  // epochs 0, 1, 2 and the final validation
  for (int e = 0; e < 3; ++e) EXPECT_EQ(m[size_t(e)]["epoch"].get<int64_t>(), e);
}

namespace {
// train-ae settings of the fast tests: `epochs` epochs of batches of 16, quiet.
void quick_ae(train::AeTrainOptions& o, int64_t epochs) {
  o.config.epochs = epochs;
  o.config.batch_size = 16;
  o.progress = false;
  o.quiet = true;
}
// Runs train-ae, expecting every epoch run and a best validation loss below `factor` × the first; the best file.
FeatureNet train_ae_and_load(const train::AeTrainOptions& o, double factor, nlohmann::json* info) {
  auto s = train::run_ae_training(o);
  EXPECT_EQ(s.epochs_run, o.config.epochs);
  EXPECT_LT(s.best_val_loss, factor * s.first_val_loss) << s.line();
  return load_feature_net_file(o.out_dir + "/fgd_net.safetensors", torch::kCPU, info);
}
}  // namespace

TEST_F(TrainEndToEnd, MotionAutoencoderLearns) {
  train::AeTrainOptions o;
  o.data_dir = dataset;
  o.out_dir = root + "/ae";
  o.config = load_config_yaml<AeConfig>(test::source_dir() + "/configs/fgd_ae_ted_expressive.yml");
  o.config_source = "configs/fgd_ae_ted_expressive.yml";
  quick_ae(o, 6);
  o.limit_train = 96;
  o.limit_val = 32;
  nlohmann::json info;
  FeatureNet net = train_ae_and_load(o, 0.8, &info);
  EXPECT_EQ(net.kind(), FgdNet::kMotionAE);
  EXPECT_EQ(net.pose_dim(), 126);
}

TEST(TrainAe, TedGestureEmbeddingNetLearns) {
  // Without --config the data's skeleton (TED Gesture) picks the published EmbeddingNet and its
  // train_feature_extractor.py loss; then configs/fgd_ae_ted_gesture.yml with pose_diff_loss false
  // (train_iter_embed's loss; its other settings match the defaults' before epoch 30 at these sizes).
  const std::string root = test::temp_dir("train_ae_tg");
  const std::string data = test::tiny_dataset(root + "/ds", 16, ted_gesture(), 64, /*smooth=*/true);
  std::vector<StateDict> trained;
  for (bool pose_diff : {true, false}) {
    train::AeTrainOptions o;
    o.data_dir = data;
    o.out_dir = root + (pose_diff ? "/fe" : "/embed");
    if (!pose_diff) {
      o.config = load_config_yaml<AeConfig>(test::source_dir() + "/configs/fgd_ae_ted_gesture.yml");
      o.config_source = "configs/fgd_ae_ted_gesture.yml";
    }
    quick_ae(o, 10);
    o.config.learning_rate = 0.002;
    o.config.pose_diff_loss = pose_diff;
    o.workers = 0;
    nlohmann::json info;
    FeatureNet net = train_ae_and_load(o, 0.7, &info);
    EXPECT_EQ(net.kind(), FgdNet::kEmbeddingNet);
    EXPECT_EQ(net.pose_dim(), 27);
    EXPECT_EQ(info["net"], "embedding_net");
    EXPECT_EQ(info["config"]["pose_diff_loss"], pose_diff);
    trained.push_back(state_dict(net.module()));
  }
  // Same seed and data: only the loss differs, and so do the weights.
  EXPECT_FALSE(torch::equal(trained[0].at("pose_encoder.fc_mu.weight"), trained[1].at("pose_encoder.fc_mu.weight")));
  // A config for the other skeleton is refused.
  train::AeTrainOptions bad;
  bad.data_dir = data;
  bad.out_dir = root + "/bad";
  bad.config.dataset = "ted_expressive";
  bad.config_source = "--dataset";
  EXPECT_THROW(train::run_ae_training(bad), Error);
  std::filesystem::remove_all(root);
}

// ---- the baselines through the same loop (configs/baselines/*_expressive.yml, shrunk) ----------------

namespace {
struct BaselineCase {
  const char* config;
  std::vector<std::string> sets;  // sizes small enough for a few seconds on 2 cores
  ModelKind kind;
};
const BaselineCase kBaselineCases[] = {
    {"seq2seq_expressive.yml", {"hidden_size=32", "learning_rate=0.002"}, ModelKind::kSeq2Seq},
    {"speech2gesture_expressive.yml", {"s2g_width1=8", "s2g_width2=12", "s2g_width3=16", "learning_rate=0.002"},
     ModelKind::kSpeech2Gesture},
    {"joint_embed_expressive.yml",
     {"hidden_size=32", "context_gru_hidden=32", "decoder_gru_hidden=32", "decoder_gru_layers=2", "learning_rate=0.002"},
     ModelKind::kJointEmbedding},
    {"trimodal_expressive.yml", {"hidden_size=32", "n_layers=2", "conv_dis_hidden=16", "learning_rate=0.002"},
     ModelKind::kMultimodalContext},
};
}  // namespace

class BaselineTrains : public TrainEndToEnd, public ::testing::WithParamInterface<BaselineCase> {};

TEST_P(BaselineTrains, ValidationLossFalls) {
  const BaselineCase& c = GetParam();
  train::TrainOptions o = options(root + "/baseline_" + enum_name(c.kind), 3, 64, 16);
  o.config = load_model_config(test::source_dir() + "/configs/baselines/" + c.config);
  o.config_source = c.config;
  for (const auto& s : c.sets) apply_config_override(o.config, s);
  apply_config_override(o.config, "batch_size=8");
  apply_config_override(o.config, "loss_warmup=1");  // the trimodal D step runs in the last epochs
  auto s = train::run_training(o);
  std::printf("%s: %s\n", enum_name(c.kind), s.line().c_str());
  EXPECT_EQ(s.epochs_run, 3);
  EXPECT_LT(s.final_val_loss, 0.9 * s.first_val_loss);
  // The best model is a baseline file of the right kind, loadable, and refused by the HA2G loader.
  auto b = load_baseline_file(o.out_dir + "/best.safetensors");
  EXPECT_EQ(b.config.model, c.kind);
  EXPECT_EQ(model_file_kind(o.out_dir + "/best.safetensors"), c.kind);
  EXPECT_THROW(load_model_file(o.out_dir + "/best.safetensors"), Error);
  // `ha2g evaluate`'s protocol on it (a fresh FGD network suffices to exercise it) scores the windows the
  // validation scored; the kinds without random draws give exactly the validation L1 of the best epoch.
  auto ds = data::Dataset::open(dataset);
  MotionAE ae(MotionAEOptions(126));
  eval::EvalOptions eo;
  eo.split = ds->size("val") >= 2 ? "val" : "train";
  eo.limit = 16;
  eo.batch_size = std::min<int64_t>(8, std::min<int64_t>(16, ds->size(eo.split)));
  eo.quirks = b.config.quirks;
  eo.workers = 0;
  eo.progress = false;
  auto rep = eval::evaluate(b.model, ae, ds, b.info.words, eo);
  EXPECT_GE(rep.windows, 2);
  EXPECT_TRUE(std::isfinite(rep.fgd.value) && std::isfinite(rep.bc()) && std::isfinite(rep.diversity()));
  if (c.kind == ModelKind::kSeq2Seq || c.kind == ModelKind::kSpeech2Gesture)
    EXPECT_NEAR(rep.l1, b.info.training["val_loss"].get<double>(), 1e-5);
  // The resume state continues the run.
  o.resume = true;
  o.epochs = 4;
  auto r = train::run_training(o);
  EXPECT_EQ(r.first_epoch, 3);
  EXPECT_EQ(r.epochs_run, 1);
}

INSTANTIATE_TEST_SUITE_P(Kinds, BaselineTrains, ::testing::ValuesIn(kBaselineCases),
                         [](const auto& info) { return std::string(enum_name(info.param.kind)); });
