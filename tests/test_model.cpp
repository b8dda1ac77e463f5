// Unit tests of model/ and infer/model_file: configs, shapes, cascade + quirks, fast GRU, strict loader,
// model files, and parity of the network fixtures through the harness (skipped without ../shared).
#include <torch/torch.h>

#include <ATen/Parallel.h>

#include <cmath>
#include <fstream>
#include <random>

#include "common/error.h"
#include "baselines/feature_net.h"
#include "modelfile/model_file.h"
#include "io/safetensors.h"
#include "model/config.h"
#include "model/discriminator.h"
#include "model/forward.h"
#include "model/motion_ae.h"
#include "model/gru.h"
#include "model/gru_kernels.h"
#include "model/ha2g_model.h"
#include "model/weights.h"
#include "parity/parity.h"
#include "skeleton/skeleton.h"
#include "testing.h"

using namespace ha2g;

namespace {

ModelConfig small_config(const std::string& dataset = "ted_expressive") {
  ModelConfig c;
  c.dataset = dataset;
  c.pose_dim = dataset == "ted_gesture" ? 27 : 126;
  c.hidden_size = 16;
  c.n_layers = 2;
  c.n_words = 12;
  c.n_speakers = 5;
  c.wordembed_dim = 20;
  return c;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

CascadeInput random_input(HA2GModel& m, int64_t B, torch::Tensor* spec_out = nullptr) {
  const auto& cfg = m->config();
  auto spec = torch::rand({B, 128, 70}) * -80;
  auto vid = torch::randint(1, cfg.n_speakers, {B}, torch::kInt64);
  auto f = m->encode_audio(spec, vid);
  CascadeInput in;
  in.audio = m->level_audio(f);
  in.text = torch::randint(0, cfg.n_words, {B, 34}, torch::kInt64);
  in.vid = vid;
  in.seed = torch::randn({B, 34, cfg.pose_dim}) * 0.1;
  if (spec_out) *spec_out = spec;
  return in;
}

}  // namespace

// ---------------------------------------------------------------------------------------------- config

TEST(ModelConfig, UnknownKeyNamesKeyAndFile) {
  auto dir = test::temp_dir("cfg_unknown");
  write_text(dir + "/bad.yml", "hidden_size: 64\nhiden_layers: 2\n");
  auto msg = error_of([&] { load_model_config(dir + "/bad.yml"); });
  EXPECT_NE(msg.find("hiden_layers"), std::string::npos) << msg;
  EXPECT_NE(msg.find("bad.yml"), std::string::npos) << msg;
  auto qmsg = error_of([&] { parse_model_config("quirks:\n  face_shift: false\n", "q.yml"); });
  EXPECT_NE(qmsg.find("quirks.face_shift"), std::string::npos) << qmsg;
}

TEST(ModelConfig, WrongTypesAndValuesAreErrors) {
  EXPECT_NE(error_of([] { parse_model_config("hidden_size: abc\n", "t.yml"); }).find("hidden_size"), std::string::npos);
  EXPECT_NE(error_of([] { parse_model_config("z_type: gaussian\n", "t.yml"); }).find("z_type"), std::string::npos);
  // pose_dim follows the dataset unless given; a given one must match it.
  EXPECT_EQ(config_pose_dim(parse_model_config("dataset: ted_gesture\n", "t.yml")), 27);
  EXPECT_NE(error_of([] {
              ModelConfig c = parse_model_config("dataset: ted_gesture\npose_dim: 126\n", "t.yml");
              resolve_config(c);
            }).find("pose_dim"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_model_config("n_levels: 4\n", "t.yml"); }).find("n_levels"), std::string::npos);
  EXPECT_NE(error_of([] { parse_model_config("- a\n- b\n", "t.yml"); }).find("map"), std::string::npos);
  EXPECT_NE(error_of([] { parse_model_config("a: [1,\n", "t.yml"); }).find("t.yml"), std::string::npos);
}

TEST(ModelConfig, PublishedKeysAndQuirksParse) {
  // mean_pose as 43 nested triples (flattened to 129); the published configs write a flat list.
  std::string pose = "[";
  for (int j = 0; j < 43; ++j) pose += std::string(j ? ", " : "") + "[0.1, -0.2, 0.3]";
  pose += "]";
  auto c = parse_model_config(
      "name: ted_expressive_hierarchy\nwordembed_dim: 300\nwordembed_path: x.bin\nmodel: hierarchy\n"
      "n_layers: 4\nhidden_size: 300\nz_type: speaker\ninput_context: both\nepochs: 100\nbatch_size: 96\n"
      "learning_rate: 5e-4\nloss_regression_weight: 250\nmotion_resampling_framerate: 15\nn_poses: 34\n"
      "n_pre_poses: 4\nsubdivision_stride: 10\nloader_workers: 4\npose_dim: 126\nmean_pose: " + pose +
          "\nquirks:\n  face_column_shift: false\n",
      "mem");
  EXPECT_EQ(c.batch_size, 96);
  EXPECT_DOUBLE_EQ(c.learning_rate, 5e-4);
  EXPECT_DOUBLE_EQ(c.loss_regression_weight, 250.0);
  EXPECT_FALSE(c.quirks.face_column_shift);
  EXPECT_TRUE(c.quirks.eps_in_eval);
  ASSERT_EQ(c.mean_pose.size(), 129u);
  EXPECT_DOUBLE_EQ(c.mean_pose[4], -0.2);
  EXPECT_NE(error_of([] { parse_model_config("mean_pose: [1, 2]\n", "t.yml"); }).find("mean_pose"), std::string::npos);
}

TEST(ModelConfig, ShippedConfigsLoad) {
  auto e = load_model_config(test::source_dir() + "/configs/ted_expressive.yml");
  EXPECT_EQ(e.hidden_size, 300);
  EXPECT_EQ(e.batch_size, 96);
  EXPECT_DOUBLE_EQ(e.loss_regression_weight, 250.0);
  EXPECT_EQ(num_levels(e), 6);
  auto g = load_model_config(test::source_dir() + "/configs/ted_gesture.yml");
  EXPECT_EQ(g.pose_dim, 27);
  EXPECT_EQ(g.batch_size, 256);
  EXPECT_DOUBLE_EQ(g.loss_regression_weight, 70.0);
  EXPECT_EQ(num_levels(g), 3);
  auto t = load_model_config(test::source_dir() + "/configs/tiny.yml");
  EXPECT_LE(t.hidden_size, 64);
  EXPECT_LE(t.n_layers, 2);
}

TEST(ModelConfig, YamlJsonRoundTripAndOverrides) {
  ModelConfig c = small_config();
  c.quirks.bc_add_mean = false;
  c.mean_dir_vec.assign(126, 0.25);
  c.name = "with \"quotes\": and # hash";
  auto y = parse_model_config(config_to_yaml(c), "roundtrip");
  EXPECT_EQ(config_to_json(y), config_to_json(c));
  auto j = config_from_json(config_to_json(c), "json");
  EXPECT_EQ(config_to_json(j), config_to_json(c));
  apply_config_override(c, "hidden_size=64");
  apply_config_override(c, "quirks.eps_in_eval=false");
  EXPECT_EQ(c.hidden_size, 64);
  EXPECT_FALSE(c.quirks.eps_in_eval);
  EXPECT_THROW(apply_config_override(c, "nope=1"), Error);
  EXPECT_THROW(apply_config_override(c, "hidden_size"), Error);
  nlohmann::json bad = config_to_json(c);
  bad["extra"] = 1;
  EXPECT_NE(error_of([&] { config_from_json(bad, "m.ha2g"); }).find("extra"), std::string::npos);
  auto help = config_help();
  EXPECT_NE(help.find("hidden_size"), std::string::npos);
  EXPECT_NE(help.find("quirks.face_column_shift"), std::string::npos);
}

TEST(ModelConfig, DerivedSizes) {
  ModelConfig c;
  EXPECT_EQ(config_level_dims(c), (std::vector<int64_t>{24, 30, 36, 66, 96, 126}));
  std::vector<int64_t> in;
  for (auto d : config_level_dims(c)) in.push_back(generator_input_size(c, d));
  EXPECT_EQ(in, (std::vector<int64_t>{105, 111, 117, 147, 177, 207}));
  c.holistic = true;
  EXPECT_EQ(config_level_dims(c), (std::vector<int64_t>{126}));
}

// ---------------------------------------------------------------------------------------------- networks

TEST(Model, ShapesAndStateDictNames) {
  torch::manual_seed(0);
  HA2GModel m(small_config());
  m->eval();
  torch::NoGradGuard ng;
  auto sd = state_dict(*m);
  for (const char* k : {"audio.feat_extractor.layer4.2.se.fc.2.weight", "audio.feat_extractor.fc2.weight",
                        "g1.gru.weight_ih_l0_reverse", "g6.text_encoder.tcn.network.1.conv2.weight_g",
                        "g3.speaker_mu.bias", "text.decoder.weight", "dis.pre_conv.4.running_var",
                        "dis.gru.weight_hh_l3_reverse", "dis.out2.weight"})
    EXPECT_TRUE(sd.count(k)) << k;
  EXPECT_EQ(sd.at("audio.feat_extractor.fc2.weight").size(0), 18);
  EXPECT_EQ(sd.at("g1.gru.weight_ih_l0").size(1), 24 + 1 + 64 + 16);
  for (int64_t T : {69, 70}) {
    auto f = m->encode_audio(torch::rand({2, 128, T}) * -80, torch::tensor({1, 4}));
    EXPECT_EQ(f.weight.sizes(), (torch::IntArrayRef{2, 3, 6}));
    EXPECT_EQ(f.high.sizes(), (torch::IntArrayRef{2, 34, 32}));
    ASSERT_EQ(f.blend.size(), 6u);
    EXPECT_TRUE(torch::allclose(f.weight.sum(1), torch::ones({2, 6})));
  }
  auto in = random_input(m, 2);
  auto c = run_cascade(m, in);
  ASSERT_EQ(c.out.size(), 6u);
  auto dims = config_level_dims(m->config());
  for (size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(c.out[k].sizes(), (torch::IntArrayRef{2, 34, dims[k]}));
    EXPECT_EQ(c.pre_seq[k].sizes(), (torch::IntArrayRef{2, 34, dims[k] + 1}));
  }
  auto p = m->dis->forward(c.final_out());
  EXPECT_EQ(p.sizes(), (torch::IntArrayRef{2, 1}));
}

TEST(Model, BadInputsAreErrors) {
  HA2GModel m(small_config());
  m->eval();
  torch::NoGradGuard ng;
  auto msg = error_of([&] { m->encode_audio(torch::zeros({1, 128, 71}), torch::tensor({1})); });
  EXPECT_NE(msg.find("69 or 70"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] { m->encode_audio(torch::zeros({1, 64, 70}), torch::tensor({1})); }).find("mel"),
            std::string::npos);
  EXPECT_NE(error_of([&] { m->encode_audio(torch::zeros({1, 128, 70}), torch::tensor({7})); }).find("speaker id 7"),
            std::string::npos);
  auto in = random_input(m, 1);
  in.text = torch::full({1, 34}, 99, torch::kInt64);
  EXPECT_NE(error_of([&] { run_cascade(m, in); }).find("word index 99"), std::string::npos);
  in = random_input(m, 1);
  in.seed = torch::zeros({1, 2, 126});
  EXPECT_NE(error_of([&] { run_cascade(m, in); }).find("seed"), std::string::npos);
  in = random_input(m, 1);
  in.audio.pop_back();
  EXPECT_NE(error_of([&] { run_cascade(m, in); }).find("audio"), std::string::npos);
  ModelConfig c = small_config();
  c.n_words = 0;
  EXPECT_NE(error_of([&] { HA2GModel bad(c); }).find("n_words"), std::string::npos);
}

TEST(Model, TedGestureThreeLevelCascade) {
  torch::manual_seed(1);
  HA2GModel m(small_config("ted_gesture"));
  m->eval();
  torch::NoGradGuard ng;
  ASSERT_EQ(m->n_levels(), 3);
  auto in = random_input(m, 3);
  auto c = run_cascade(m, in);
  ASSERT_EQ(c.out.size(), 3u);
  EXPECT_EQ(c.final_out().sizes(), (torch::IntArrayRef{3, 34, 27}));
  // No face bones: the shifted and the aligned copy are the same.
  ModelQuirks q;
  q.face_column_shift = false;
  in.eps = {torch::zeros({3, 16}), torch::zeros({3, 16}), torch::zeros({3, 16})};
  auto a = run_cascade(m, in);
  auto b = run_cascade(m, in, q);
  EXPECT_TRUE(torch::equal(a.final_out(), b.final_out()));
  EXPECT_TRUE(torch::isfinite(a.final_out()).all().item<bool>());
}

TEST(Model, FaceColumnQuirkBothWays) {
  ModelConfig cfg = small_config();
  const auto& sk = config_skeleton(cfg);
  auto seed = torch::randn({2, 34, 126});
  auto prev = torch::randn({2, 34, 24});  // level 1 output
  ModelQuirks pub, fixed;
  fixed.face_column_shift = false;
  auto p = build_pre_seq(cfg, 1, seed, prev, 34, pub);
  auto f = build_pre_seq(cfg, 1, seed, prev, 34, fixed);
  ASSERT_EQ(p.size(2), 31);
  // Seed frames are identical: level columns + constraint bit 1.
  EXPECT_TRUE(torch::equal(p.narrow(1, 0, 4), f.narrow(1, 0, 4)));
  EXPECT_TRUE(torch::equal(p.narrow(1, 0, 4).select(2, 30), torch::ones({2, 4})));
  // Level 2 = [0,1,2,3,20,37..41]: the face bones (last 15 columns of level 1) land at columns 15..29
  // (fixed) or 16..30 (published, overwriting the constraint bit; column 15 stays 0).
  auto tail_p = p.narrow(1, 4, 30), tail_f = f.narrow(1, 4, 30), prev_t = prev.narrow(1, 4, 30);
  EXPECT_TRUE(torch::equal(tail_f.narrow(2, 15, 15), prev_t.narrow(2, 9, 15)));
  EXPECT_TRUE(torch::equal(tail_f.select(2, 30), torch::zeros({2, 30})));
  EXPECT_TRUE(torch::equal(tail_p.narrow(2, 16, 15), prev_t.narrow(2, 9, 15)));
  EXPECT_TRUE(torch::equal(tail_p.select(2, 15), torch::zeros({2, 30})));
  // Shared non-face bones (0,1,2 → columns 0..8) and new bones (3, 20 → 9..14, zeros) agree.
  EXPECT_TRUE(torch::equal(tail_p.narrow(2, 0, 9), prev_t.narrow(2, 0, 9)));
  EXPECT_TRUE(torch::equal(tail_p.narrow(2, 9, 6), torch::zeros({2, 30, 6})));
  EXPECT_EQ(sk.face_bones.size(), 5u);
}

TEST(Model, EpsInEvalQuirkBothWays) {
  torch::manual_seed(2);
  HA2GModel m(small_config());
  m->eval();
  torch::NoGradGuard ng;
  WindowInputs in;
  in.spec = torch::rand({2, 128, 70}) * -80;
  in.vid = torch::randint(1, m->config().n_speakers, {2}, torch::kInt64);
  in.text = torch::randint(0, m->config().n_words, {2, 34}, torch::kInt64);
  in.seed = torch::randn({2, 34, m->config().pose_dim}) * 0.1;
  ModelQuirks pub, fixed;
  fixed.eps_in_eval = false;
  WindowPolicy p_pub, p_fixed;
  p_pub.quirks = &pub;
  p_fixed.quirks = &fixed;
  auto a = forward_window(m, in, p_pub), b = forward_window(m, in, p_pub);
  EXPECT_FALSE(torch::equal(a.final_out(), b.final_out()));  // published: eps sampled in eval
  auto c = forward_window(m, in, p_fixed), d = forward_window(m, in, p_fixed);
  EXPECT_TRUE(torch::equal(c.final_out(), d.final_out()));
  EXPECT_TRUE(torch::allclose(c.cascade.z.back(), c.cascade.mu.back()));
  // Explicit zeros under the published policy are the fixed policy's result; Zero forces it too.
  for (int k = 0; k < 6; ++k) in.eps.push_back(torch::zeros({2, 16}));
  auto e = forward_window(m, in, p_pub);
  EXPECT_TRUE(torch::allclose(e.final_out(), c.final_out()));
  in.eps.clear();
  WindowPolicy p_zero = p_pub;
  p_zero.eps = EpsPolicy::Zero;
  EXPECT_TRUE(torch::allclose(forward_window(m, in, p_zero).final_out(), c.final_out()));
  // Training always draws under Auto, whatever the quirk says.
  m->train();
  auto t1 = forward_window(m, in, p_fixed), t2 = forward_window(m, in, p_fixed);
  EXPECT_FALSE(torch::allclose(t1.cascade.z.back(), t1.cascade.mu.back()));
  m->eval();
}

TEST(Model, AudioLevelsAblationAndHolistic) {
  ModelConfig cfg = small_config();
  cfg.audio_levels = AudioLevels::kHigh;
  cfg.holistic = true;
  HA2GModel m(cfg);
  m->eval();
  torch::NoGradGuard ng;
  ASSERT_EQ(m->n_levels(), 1);
  auto f = m->encode_audio(torch::rand({2, 128, 70}) * -80, torch::tensor({1, 2}));
  auto lv = m->level_audio(f);
  ASSERT_EQ(lv.size(), 1u);
  EXPECT_TRUE(torch::equal(lv[0], f.high));
  auto in = random_input(m, 2);
  EXPECT_EQ(run_cascade(m, in).final_out().sizes(), (torch::IntArrayRef{2, 34, 126}));
}

TEST(Model, IdentityFramesVariant) {
  ModelConfig cfg = small_config();
  cfg.identity = IdentityInput::kFrames;
  cfg.id_image_size = 32;
  cfg.n_ref_frames = 2;
  HA2GModel m(cfg);
  m->eval();
  torch::NoGradGuard ng;
  auto spec = torch::rand({2, 128, 70}) * -80;
  auto f = m->encode_audio(spec, torch::tensor({1, 2}), torch::rand({2, 3, 3, 32, 32}));
  EXPECT_EQ(f.weight.sizes(), (torch::IntArrayRef{2, 3, 6}));
  EXPECT_TRUE(torch::allclose(f.weight.sum(1), torch::ones({2, 6}), 1e-5, 1e-6));
  auto g = m->encode_audio(spec, torch::tensor({1, 2}));  // no frames: f_id ~ N(0, I)
  EXPECT_EQ(g.weight.sizes(), (torch::IntArrayRef{2, 3, 6}));
  EXPECT_FALSE(state_dict(*m).count("audio.feat_extractor.fc2.weight"));
  EXPECT_TRUE(state_dict(*m).count("identity.fc.weight"));
}

TEST(Model, MotionAESlopeQuirk) {
  torch::manual_seed(3);
  MotionAE pub(MotionAEOptions(126));
  MotionAE fixed(MotionAEOptions(126).linear_leaky_slope(0.2));
  load_state_dict(*fixed, state_dict(*pub), "copy");
  pub->eval();
  fixed->eval();
  torch::NoGradGuard ng;
  auto x = torch::randn({3, 34, 126});
  auto a = pub->forward(x), b = fixed->forward(x);
  EXPECT_EQ(a.latent.sizes(), (torch::IntArrayRef{3, 128}));
  EXPECT_EQ(a.recon.sizes(), (torch::IntArrayRef{3, 34, 126}));
  EXPECT_FALSE(torch::allclose(a.latent, b.latent));
}

// ---------------------------------------------------------------------------------------------- fast GRU

TEST(FastGru, MatchesStockGru) {
  torch::manual_seed(4);
  for (bool bi : {true, false}) {
    torch::nn::GRU gru(torch::nn::GRUOptions(20, 24).num_layers(3).batch_first(true).bidirectional(bi).dropout(0.3));
    gru->eval();
    auto x = torch::randn({5, 34, 20});
    torch::NoGradGuard ng;
    auto stock = std::get<0>(gru->forward(x));
    auto fast = fast_gru_forward(gru, x);
    EXPECT_EQ(fast.sizes(), stock.sizes());
    EXPECT_LT((fast - stock).abs().max().item<double>(), 2e-6) << "bidirectional " << bi;
    EXPECT_TRUE(torch::equal(run_gru(gru, x, GruBackend::Auto), fast));
  }
  // Batch 1 and a batch large enough for the parallel gate loop.
  torch::nn::GRU gru(torch::nn::GRUOptions(8, 300).num_layers(1).batch_first(true).bidirectional(true));
  gru->eval();
  torch::NoGradGuard ng;
  for (int64_t B : {1, 120}) {
    auto x = torch::randn({B, 34, 8});
    EXPECT_LT((fast_gru_forward(gru, x) - std::get<0>(gru->forward(x))).abs().max().item<double>(), 2e-6);
  }
}

TEST(FastGru, RefusedWhenTraining) {
  torch::nn::GRU gru(torch::nn::GRUOptions(4, 6).batch_first(true));
  gru->train();
  EXPECT_THROW(run_gru(gru, torch::randn({1, 5, 4}), GruBackend::Fast), Error);
  // Auto uses the stock GRU while training (gradients flow).
  auto y = run_gru(gru, torch::randn({1, 5, 4}), GruBackend::Auto);
  EXPECT_TRUE(y.requires_grad());
}

TEST(FastGru, KernelsOfEveryInstructionSetMatchAReference) {
  using namespace ha2g::kernels;
  std::mt19937 rng(11);
  std::normal_distribution<float> nd;
  int tested = 0;
  for (Isa isa : {Isa::Portable, Isa::Avx2, Isa::Avx512}) {
    const GruKernels* k = gru_kernels_for(isa);
    if (!k) continue;  // this CPU lacks it (the portable kernels always exist)
    ++tested;
    for (int64_t R : {1, 2, 3, 4, 5, 8, 16, 34, 49, 100})
      for (int64_t N : {1, 7, 900})
        for (int64_t K : {3, 17, 300}) {
          const int64_t ldw = K + 5;  // a row stride wider than the row
          std::vector<float> x(size_t(R * K)), w(size_t(N * ldw)), b(static_cast<size_t>(N)), y(size_t(R * N), 0.25f);
          for (auto& v : x) v = nd(rng);
          for (auto& v : w) v = nd(rng);
          for (auto& v : b) v = nd(rng);
          k->linear(x.data(), K, R, w.data(), ldw, N, K, b.data(), true, y.data(), N);
          double worst = 0;
          for (int64_t r = 0; r < R; ++r)
            for (int64_t n = 0; n < N; ++n) {
              double s = 0.25 + b[size_t(n)];
              for (int64_t q = 0; q < K; ++q) s += double(x[size_t(r * K + q)]) * w[size_t(n * ldw + q)];
              worst = std::max(worst, std::abs(s - y[size_t(r * N + n)]) / (1.0 + std::sqrt(double(K))));
            }
          // Few rows: lane-wise partial sums (tighter); many rows: one k-ordered sum per output, as
          // OpenBLAS's sgemm micro-kernels (the stock path) accumulate.
          EXPECT_LT(worst, R >= 2 * k->pad ? 6e-6 : 2e-6) << k->name << " R " << R << " N " << N << " K " << K;
        }
    for (int64_t H : {1, 8, 300}) {
      std::vector<float> gi(size_t(3 * H + k->pad)), gh(size_t(3 * H + k->pad)), h(size_t(H + k->pad)), out(size_t(H + k->pad));
      for (auto& v : gi) v = 4 * nd(rng);
      for (auto& v : gh) v = 4 * nd(rng);
      for (auto& v : h) v = nd(rng);
      gi[0] = 200.f, gh[1] = -200.f;  // saturated gates stay finite
      k->gates(gi.data(), gh.data(), h.data(), out.data(), H);
      for (int64_t j = 0; j < H; ++j) {
        const double r = 1 / (1 + std::exp(-double(gi[size_t(j)] + gh[size_t(j)])));
        const double z = 1 / (1 + std::exp(-double(gi[size_t(H + j)] + gh[size_t(H + j)])));
        const double n = std::tanh(double(gi[size_t(2 * H + j)]) + r * gh[size_t(2 * H + j)]);
        const double want = (h[size_t(j)] - n) * z + n;
        EXPECT_NEAR(out[size_t(j)], want, 3e-7 * (1 + std::abs(want))) << k->name << " H " << H << " j " << j;
      }
    }
  }
  EXPECT_GE(tested, 1);
}

TEST(FastGru, EveryInstructionSetMatchesStockGru) {
  using namespace ha2g::kernels;
  const Isa before = gru_kernels_isa();
  torch::manual_seed(12);
  torch::nn::GRU gru(torch::nn::GRUOptions(45, 300).num_layers(2).batch_first(true).bidirectional(true));
  gru->eval();
  torch::NoGradGuard ng;
  auto x = torch::randn({3, 34, 45});
  auto stock = std::get<0>(gru->forward(x));
  for (Isa isa : {Isa::Portable, Isa::Avx2, Isa::Avx512}) {
    if (!set_gru_kernels(isa)) continue;
    auto fast = fast_gru_forward(gru, x);
    EXPECT_LT((fast - stock).abs().max().item<double>(), 2e-6) << gru_kernels().name;
  }
  set_gru_kernels(before);
}

TEST(Model, PrecomputedTextFeaturesGiveTheSameCascade) {
  // Long-audio generation encodes the words of a group of chunks in one batch and hands each chunk its
  // rows (CascadeInput::text_feat); the cascade must not change.
  torch::manual_seed(3);
  HA2GModel m(small_config());
  m->eval();
  torch::InferenceMode g;
  auto in = random_input(m, 3);
  std::vector<torch::Tensor> feats;
  for (int k = 0; k < m->n_levels(); ++k) feats.push_back(m->generator(k)->text_encoder(in.text));
  for (int64_t row : {0, 2}) {
    CascadeInput one;
    for (const auto& a : in.audio) one.audio.push_back(a.narrow(0, row, 1));
    one.text = in.text.narrow(0, row, 1);
    one.vid = in.vid.narrow(0, row, 1);
    one.seed = in.seed.narrow(0, row, 1);
    for (int k = 0; k < m->n_levels(); ++k) one.eps.push_back(torch::zeros({1, m->config().z_size}));
    auto a = run_cascade(m, one);
    for (const auto& f : feats) one.text_feat.push_back(f.narrow(0, row, 1));
    auto b = run_cascade(m, one);
    EXPECT_TRUE(torch::allclose(a.final_out(), b.final_out(), 1e-5, 1e-6)) << "row " << row;
  }
  CascadeInput bad = in;
  bad.text_feat = {feats[0]};
  EXPECT_NE(error_of([&] { run_cascade(m, bad); }).find("one per level"), std::string::npos);
}

TEST(Model, EqualEmbeddingsShareOneStorageForInference) {
  torch::manual_seed(4);
  HA2GModel m(small_config());
  m->eval();
  {
    torch::NoGradGuard ng;  // the published loader's state: one table in every text encoder but the last level's
    const torch::Tensor table = m->generator(0)->text_encoder->embedding->weight.clone();
    for (int k = 0; k + 1 < m->n_levels(); ++k) m->generator(k)->text_encoder->embedding->weight.copy_(table);
    m->text->embedding->weight.copy_(table);
  }
  torch::InferenceMode g;
  auto in = random_input(m, 2);
  for (int k = 0; k < m->n_levels(); ++k) in.eps.push_back(torch::zeros({2, m->config().z_size}));
  const auto before = run_cascade(m, in).final_out().clone();
  const torch::Tensor& w0 = m->generator(0)->text_encoder->embedding->weight;
  const int64_t bytes = w0.numel() * int64_t(w0.element_size());
  EXPECT_EQ(m->share_equal_embeddings(), bytes * (m->n_levels() - 2 + 1));  // levels 2..L-1 and the contrastive one
  for (int k = 0; k + 1 < m->n_levels(); ++k)
    EXPECT_EQ(m->generator(k)->text_encoder->embedding->weight.data_ptr(), w0.data_ptr()) << k;
  EXPECT_NE(m->generator(m->n_levels() - 1)->text_encoder->embedding->weight.data_ptr(), w0.data_ptr());
  // The registered parameter is the same tensor as the member: state_dict sees the shared storage too.
  EXPECT_EQ(m->named_parameters()["g2.text_encoder.embedding.weight"].data_ptr(), w0.data_ptr());
  EXPECT_TRUE(torch::equal(run_cascade(m, in).final_out(), before));
  EXPECT_EQ(m->share_equal_embeddings(), 0);  // nothing left to share
}

TEST(FastGru, DirectionsRunInParallel) {
  // at::parallel_for is a header template: without OpenMP in gru.cpp its pragma is compiled out and the two
  // directions run one after the other (a 1.6x slower cascade on 2 cores, silently).
#if defined(__GNUC__) && !defined(__clang__)
  EXPECT_TRUE(fast_gru_directions_in_parallel());
#else
  GTEST_SKIP() << "only GCC builds use LibTorch's OpenMP pool in gru.cpp";
#endif
}

TEST(FastGru, SameBitsOnOneThreadAndTwo) {
  // Each output is one fixed sequence of operations, whatever the split of directions and batch rows.
  torch::manual_seed(13);
  torch::nn::GRU gru(torch::nn::GRUOptions(10, 40).num_layers(2).batch_first(true).bidirectional(true));
  torch::nn::GRU uni(torch::nn::GRUOptions(10, 40).num_layers(1).batch_first(true));
  gru->eval();
  uni->eval();
  torch::NoGradGuard ng;
  const int threads = at::get_num_threads();
  for (int64_t B : {1, 16}) {
    auto x = torch::randn({B, 34, 10});
    at::set_num_threads(1);
    auto a = fast_gru_forward(gru, x), ua = fast_gru_forward(uni, x);
    at::set_num_threads(2);
    auto b = fast_gru_forward(gru, x), ub = fast_gru_forward(uni, x);
    EXPECT_TRUE(torch::equal(a, b)) << "batch " << B;
    EXPECT_TRUE(torch::equal(ua, ub)) << "batch " << B;
    // A row's result does not depend on the other rows of its batch.
    EXPECT_TRUE(torch::equal(fast_gru_forward(gru, x.narrow(0, B - 1, 1)), b.narrow(0, B - 1, 1)));
  }
  at::set_num_threads(threads);
}

// ---------------------------------------------------------------------------------------------- weights

TEST(Weights, StrictLoaderReportsEveryProblemByName) {
  torch::manual_seed(5);
  Discriminator d(DiscriminatorOptions(126));
  auto good = state_dict(*d);
  auto before = state_dict(*d)["out.weight"].clone();
  auto sd = good;
  for (auto& [k, v] : sd) v = v.clone();
  sd.erase("gru.bias_hh_l2");
  sd["extra.weight"] = torch::zeros({3});
  sd["out.weight"] = torch::zeros({1, 65});
  sd["pre_conv.0.weight"] = torch::full({16, 126, 3}, std::nan(""));
  sd["out2.bias"] = torch::tensor({INFINITY});
  std::string msg = error_of([&] { load_state_dict(*d, sd, "bad.ha2g"); });
  EXPECT_NE(msg.find("bad.ha2g"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing tensors (1): gru.bias_hh_l2 [192]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unexpected tensors (1): extra.weight [3]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("out.weight got [1, 65] expected [1, 64]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("pre_conv.0.weight"), std::string::npos) << msg;
  EXPECT_NE(msg.find("out2.bias"), std::string::npos) << msg;
  EXPECT_TRUE(torch::equal(state_dict(*d)["out.weight"], before));  // nothing modified
  // Another config's weights: generator of another hidden size.
  PoseGenerator g1(PoseGeneratorOptions(24, 12, 5).hidden_size(16).n_layers(1));
  PoseGenerator g2(PoseGeneratorOptions(24, 12, 5).hidden_size(20).n_layers(1));
  msg = error_of([&] { load_state_dict(*g2, state_dict(*g1), "other.ha2g"); });
  EXPECT_NE(msg.find("gru.weight_hh_l0 got [48, 16] expected [60, 20]"), std::string::npos) << msg;
  // Good weights load (with dtype conversion from float16).
  auto half = good;
  for (auto& [k, v] : half)
    if (v.is_floating_point()) v = v.to(torch::kFloat16);
  load_state_dict(*d, half, "half");
  EXPECT_TRUE(torch::allclose(state_dict(*d)["out.weight"], good["out.weight"].to(torch::kFloat16).to(torch::kFloat32)));
}

// ---------------------------------------------------------------------------------------------- model file

TEST(ModelFile, RoundTripF32AndF16) {
  torch::manual_seed(6);
  ModelConfig cfg = small_config();
  cfg.quirks.face_column_shift = false;
  HA2GModel m(cfg);
  ModelFileInfo info;
  info.hint = "unit test";
  for (int i = 0; i < 12; ++i) info.words.push_back("w" + std::to_string(i));
  info.speakers = {"", "a", "b", "c", "d"};
  info.training = {{"epoch", 3}};
  auto dir = test::temp_dir("model_file");
  save_model_file(dir + "/m.ha2g", m, info);
  auto l = load_model_file(dir + "/m.ha2g");
  ModelConfig resolved = cfg;  // the file holds the config the model resolved
  resolve_config(resolved);
  EXPECT_EQ(config_to_json(l.config), config_to_json(resolved));
  EXPECT_EQ(l.info.words, info.words);
  EXPECT_EQ(l.info.speakers, info.speakers);
  EXPECT_EQ(l.info.hint, "unit test");
  EXPECT_EQ(l.info.training["epoch"], 3);
  EXPECT_FALSE(l.config.quirks.face_column_shift);
  auto a = state_dict(*m), b = state_dict(*l.model);
  ASSERT_EQ(a.size(), b.size());
  for (auto& [k, v] : a) EXPECT_TRUE(torch::equal(v, b.at(k))) << k;
  // Same outputs given the same inputs and eps.
  m->eval();
  torch::NoGradGuard ng;
  auto in = random_input(m, 2);
  for (int k = 0; k < 6; ++k) in.eps.push_back(torch::randn({2, 16}));
  EXPECT_TRUE(torch::equal(run_cascade(m, in).final_out(), run_cascade(l.model, in).final_out()));
  // float16 storage, float32 compute; smaller file; no discriminator.
  save_model_file(dir + "/h.ha2g", m, info, SaveModelOptions{true, false});
  auto h = load_model_file(dir + "/h.ha2g");
  EXPECT_FALSE(h.has_discriminator);
  EXPECT_EQ(state_dict(*h.model).at("g1.out.0.weight").scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::equal(state_dict(*h.model).at("g1.out.0.weight"),
                           a.at("g1.out.0.weight").to(torch::kFloat16).to(torch::kFloat32)));
  EXPECT_LT(std::filesystem::file_size(dir + "/h.ha2g"), std::filesystem::file_size(dir + "/m.ha2g") * 6 / 10);
  ModelConfig only;
  auto meta = read_model_file_info(dir + "/h.ha2g", &only);
  EXPECT_EQ(meta.words.size(), 12u);
  EXPECT_EQ(only.hidden_size, 16);
}

TEST(ModelFile, BadFilesAreErrors) {
  torch::manual_seed(7);
  HA2GModel m(small_config());
  auto dir = test::temp_dir("model_file_bad");
  save_model_file(dir + "/m.ha2g", m, {});
  TensorFile tf = load_safetensors(dir + "/m.ha2g");
  // Not our format.
  save_safetensors(dir + "/x.safetensors", {{"a", torch::zeros({1})}}, {{"format", "other"}});
  EXPECT_NE(error_of([&] { load_model_file(dir + "/x.safetensors"); }).find("ha2g-model"), std::string::npos);
  // The files below are crafted with a fresh content digest, so each reaches the check it is for; this one
  // is changed behind its digest's back.
  auto meta0 = tf.metadata;
  meta0["source"] = "edited";
  save_safetensors(dir + "/edited.ha2g", tf.tensors, meta0);
  EXPECT_NE(error_of([&] { load_model_file(dir + "/edited.ha2g"); }).find("digest"), std::string::npos);
  // A NaN weight is named.
  auto t = tf.tensors;
  t["g2.out.2.bias"] = t["g2.out.2.bias"].clone();
  t["g2.out.2.bias"][0] = NAN;
  save_safetensors(dir + "/nan.ha2g", t, tf.metadata, /*digest=*/true);
  EXPECT_NE(error_of([&] { load_model_file(dir + "/nan.ha2g"); }).find("g2.out.2.bias"), std::string::npos);
  // A missing tensor is named.
  t = tf.tensors;
  t.erase("audio.feat_extractor.bn1.running_var");
  save_safetensors(dir + "/miss.ha2g", t, tf.metadata, /*digest=*/true);
  EXPECT_NE(error_of([&] { load_model_file(dir + "/miss.ha2g"); }).find("audio.feat_extractor.bn1.running_var"),
            std::string::npos);
  // Config of another size than the tensors.
  auto meta = tf.metadata;
  auto cj = nlohmann::json::parse(meta["config"]);
  cj["hidden_size"] = 20;
  meta["config"] = cj.dump();
  save_safetensors(dir + "/cfg.ha2g", tf.tensors, meta, /*digest=*/true);
  EXPECT_NE(error_of([&] { load_model_file(dir + "/cfg.ha2g"); }).find("shape mismatch"), std::string::npos);
  // Newer version, broken JSON, vocabulary size mismatch.
  meta = tf.metadata;
  meta["version"] = "99";
  save_safetensors(dir + "/v.ha2g", tf.tensors, meta, /*digest=*/true);
  EXPECT_NE(error_of([&] { load_model_file(dir + "/v.ha2g"); }).find("version"), std::string::npos);
  meta = tf.metadata;
  meta["config"] = "{not json";
  save_safetensors(dir + "/j.ha2g", tf.tensors, meta, /*digest=*/true);
  EXPECT_NE(error_of([&] { load_model_file(dir + "/j.ha2g"); }).find("config"), std::string::npos);
  meta = tf.metadata;
  meta["words"] = "[\"a\"]";
  save_safetensors(dir + "/w.ha2g", tf.tensors, meta, /*digest=*/true);
  EXPECT_NE(error_of([&] { load_model_file(dir + "/w.ha2g"); }).find("vocabulary"), std::string::npos);
}

TEST(ModelFile, FgdNetRoundTrip) {
  torch::manual_seed(8);
  MotionAE ae(MotionAEOptions(126));
  auto dir = test::temp_dir("fgd_file");
  save_fgd_net_file(dir + "/ae.safetensors", ae, {{"epochs", 180}});
  nlohmann::json info;
  auto l = load_fgd_net_file(dir + "/ae.safetensors", torch::kCPU, &info);
  EXPECT_EQ(info["epochs"], 180);
  ae->eval();
  torch::NoGradGuard ng;
  auto x = torch::randn({2, 34, 126});
  EXPECT_TRUE(torch::equal(ae->encode(x), l->encode(x)));
  HA2GModel m(small_config());
  save_model_file(dir + "/m.ha2g", m, {});
  EXPECT_THROW(load_fgd_net_file(dir + "/m.ha2g"), Error);
}

TEST(ModelFile, TedGestureFgdNetRoundTripAndStrictLoad) {
  torch::manual_seed(9);
  EmbeddingNet net(EmbeddingNetOptions(27, 1).mode(EmbedMode::Pose));
  FeatureNet f(net);
  EXPECT_EQ(f.kind(), FgdNet::kEmbeddingNet);
  EXPECT_EQ(f.pose_dim(), 27);
  EXPECT_EQ(f.feature_dim(), 32);
  auto dir = test::temp_dir("fgd_tg_file");
  const std::string path = dir + "/tg.safetensors";
  save_fgd_net_file(path, f, {{"epochs", 3}});
  nlohmann::json info;
  FeatureNet l = load_feature_net_file(path, torch::kCPU, &info);
  EXPECT_EQ(info["epochs"], 3);
  ASSERT_EQ(l.kind(), FgdNet::kEmbeddingNet);
  net->eval();
  torch::NoGradGuard ng;
  auto x = torch::randn({3, 34, 27});
  // The feature is the published poses_feat of forward(..., 'pose', variational_encoding=False): fc_mu.
  EmbeddingInputs in;
  in.poses = x;
  auto published = net->forward(in, EmbedMode::Pose);
  EXPECT_TRUE(torch::equal(l.encode(x), published.pose.z));
  EXPECT_TRUE(torch::equal(l.reconstruct(x), published.out_poses));
  EXPECT_THROW(l.encode(torch::randn({3, 34, 126})), Error);
  // The MotionAE-only loader refuses it; the joint-embedding EmbeddingNet is no FGD network.
  EXPECT_NE(error_of([&] { load_fgd_net_file(path); }).find("EmbeddingNet"), std::string::npos);
  EXPECT_THROW(FeatureNet(EmbeddingNet(EmbeddingNetOptions(27, 8).hidden_size(8).context_gru_hidden(8)
                                           .decoder_gru_hidden(8).decoder_gru_layers(1))),
               Error);
  // Strict: an unknown net, a MotionAE's tensors labelled embedding_net, a missing tensor.
  TensorFile tf = load_safetensors(path);
  auto meta = tf.metadata;
  meta["net"] = "umap";
  save_safetensors(dir + "/bad_net.safetensors", tf.tensors, meta, true);
  EXPECT_NE(error_of([&] { load_feature_net_file(dir + "/bad_net.safetensors"); }).find("umap"), std::string::npos);
  auto tensors = tf.tensors;
  tensors.erase(tensors.begin());
  save_safetensors(dir + "/missing.safetensors", tensors, tf.metadata, true);
  EXPECT_THROW(load_feature_net_file(dir + "/missing.safetensors"), Error);
  MotionAE ae(MotionAEOptions(27).latent_dim(32));
  save_fgd_net_file(dir + "/ae.safetensors", ae);
  TensorFile ta = load_safetensors(dir + "/ae.safetensors");
  meta = ta.metadata;
  meta["net"] = "embedding_net";
  save_safetensors(dir + "/relabelled.safetensors", ta.tensors, meta, true);
  EXPECT_THROW(load_feature_net_file(dir + "/relabelled.safetensors"), Error);
  // Files written before the "net" key existed are MotionAE files.
  meta = ta.metadata;
  meta.erase("net");
  save_safetensors(dir + "/old.safetensors", ta.tensors, meta, true);
  EXPECT_EQ(load_feature_net_file(dir + "/old.safetensors").kind(), FgdNet::kMotionAE);
}

// ---------------------------------------------------------------------------------------------- parity

class ModelParity : public ::testing::TestWithParam<std::string> {};

TEST_P(ModelParity, FixturePasses) {
  const std::string rel = "parity/" + GetParam() + ".safetensors";
  HA2G_REQUIRE_SHARED(rel);
  auto lines = parity::run_all({test::shared_dir() + "/" + rel}, false);
  ASSERT_FALSE(lines.empty());
  int n = 0;
  for (const auto& l : lines) {
    EXPECT_TRUE(l.pass) << l.fixture << " " << l.output << " max " << l.max_abs << " tol " << l.tol << " " << l.note;
    ++n;
  }
  EXPECT_GT(n, 1);
}

INSTANTIATE_TEST_SUITE_P(Networks, ModelParity,
                         ::testing::Values("audio_encoder", "text_encoder", "generator_levels", "cascade",
                                           "discriminator", "motion_ae"));
