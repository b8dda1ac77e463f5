// Tests of the paper's baselines (Seq2Seq, Speech2Gesture, Joint Embedding, Trimodal) and the TED Gesture
// FGD network: shapes, the quirk switches both ways, long-audio generation through the shared chunk loop and
// the generate pipeline, and parity with ../shared/parity/baselines.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "app/pipeline.h"
#include "baselines/baseline_model.h"
#include "baselines/options.h"
#include "common/error.h"
#include "infer/generate_baseline.h"
#include "modelfile/model_file.h"
#include "render/motion.h"
#include "baselines/wav_encoder.h"
#include "model/config.h"
#include "parity/checks.h"
#include "parity/parity.h"
#include "testing.h"
#include "train/train_embed.h"
#include "train/train_seq2seq.h"

namespace ha2g {
namespace {

ModelConfig tiny(int64_t pose_dim = 27) {
  ModelConfig c;
  c.pose_dim = pose_dim;
  c.dataset = pose_dim == 27 ? "ted_gesture" : "ted_expressive";
  c.hidden_size = 8;
  c.n_layers = 2;
  c.n_words = 12;
  c.n_speakers = 5;
  c.s2g_width1 = 4;
  c.s2g_width2 = 6;
  c.s2g_width3 = 8;
  c.context_gru_hidden = 8;
  c.decoder_gru_hidden = 8;
  c.decoder_gru_layers = 2;
  c.conv_dis_hidden = 8;
  c.conv_dis_layers = 2;
  return c;
}

TEST(Baselines, WavEncoderFrames) {
  EXPECT_EQ(WavEncoderImpl::frames_for(36267), 34);
  EXPECT_EQ(WavEncoderImpl::frames_for(0), 1);  // the 1600-sample padding alone makes one frame
  WavEncoder w;
  w->eval();
  EXPECT_EQ(w->forward(torch::randn({2, 36267})).sizes(), (std::vector<int64_t>{2, 34, 32}));
  EXPECT_THROW(w->forward(torch::randn({36267})), Error);
}

TEST(Baselines, TfConvSamePadding) {
  TfConv c2(TfConvOptions(2, 1, 3, 4).stride(2));
  EXPECT_EQ(c2->forward(torch::randn({1, 1, 128, 70})).sizes(), (std::vector<int64_t>{1, 3, 64, 35}));
  TfConv c1(TfConvOptions(1, 2, 3, 3).same(false));
  EXPECT_EQ(c1->forward(torch::randn({1, 2, 10})).sizes(), (std::vector<int64_t>{1, 3, 8}));
  TfConv s1(TfConvOptions(1, 2, 3, 4));  // even kernel: the odd zero goes at the end
  EXPECT_EQ(s1->forward(torch::randn({1, 2, 9})).sizes(), (std::vector<int64_t>{1, 3, 9}));
}

TEST(Baselines, Seq2SeqShapesAndQuirks) {
  auto cfg = tiny();
  torch::manual_seed(1);
  Seq2SeqNet a(seq2seq_options(cfg));
  a->eval();
  auto text = torch::tensor({{1, 5, 6, 7, 2}, {1, 8, 2, 0, 0}}, torch::kInt64);
  auto len = torch::tensor({5, 3}, torch::kInt64);
  auto poses = torch::randn({2, 34, 27});
  torch::NoGradGuard ng;
  auto o = a->forward(text, len, poses);
  EXPECT_EQ(o.poses.sizes(), (std::vector<int64_t>{2, 34, 27}));
  EXPECT_TRUE(o.poses.select(1, 0).equal(poses.select(1, 0)));
  EXPECT_EQ(o.attn.sizes(), (std::vector<int64_t>{2, 33, 5}));
  // Unmasked attention puts weight on the padding of row 1; the fixed variant does not.
  EXPECT_GT(o.attn[1].slice(1, 3).sum().item<double>(), 0.0);
  cfg.quirks.seq2seq_unmasked_attention = false;
  cfg.quirks.seq2seq_decoder_layer0 = false;
  Seq2SeqNet b(seq2seq_options(cfg));
  b->eval();
  torch::NoGradGuard ng2;
  for (const auto& p : a->named_parameters()) b->named_parameters()[p.key()].copy_(p.value());
  for (const auto& p : a->named_buffers()) b->named_buffers()[p.key()].copy_(p.value());
  auto ob = b->forward(text, len, poses);
  EXPECT_EQ(ob.attn[1].slice(1, 3).abs().sum().item<double>(), 0.0);
  EXPECT_FALSE(torch::allclose(ob.poses, o.poses));
  // Unsorted lengths and out-of-vocabulary words are errors.
  EXPECT_THROW(a->forward(text, torch::tensor({3, 5}, torch::kInt64), poses), Error);
  EXPECT_THROW(a->forward(text + 20, len, poses), Error);
}

TEST(Baselines, Seq2SeqLossTerms) {
  auto out = torch::ones({1, 3, 2}), target = torch::zeros({1, 3, 2});
  train::Seq2SeqLossWeights w{1.0, 1.0, 1.0};
  auto l = train::seq2seq_loss(out, target, w);
  EXPECT_NEAR(l.mse.item<double>(), 1.0, 1e-7);
  EXPECT_NEAR(l.cont.item<double>(), 0.0, 1e-7);
  EXPECT_NEAR(l.var.item<double>(), -2 * std::sqrt(3.0) / 6, 1e-6);  // ‖·‖ over the time axis
}

TEST(Baselines, Speech2GestureAxisQuirk) {
  auto cfg = tiny();
  Speech2GestureGenerator g(speech2gesture_options(cfg));
  g->eval();
  torch::NoGradGuard ng;
  auto spec = torch::randn({2, 128, 70}) * 10 - 40;
  auto pre = torch::randn({2, 4, 27});
  auto o = g->forward(spec, pre);
  EXPECT_EQ(o.poses.sizes(), (std::vector<int64_t>{2, 34, 27}));
  EXPECT_EQ(o.first_net.sizes(), (std::vector<int64_t>{2, 8, 14, 7}));
  // Published: the frames follow the mel axis; changing only time columns other than the middle one
  // (3 of 7 after the encoder) barely matters, while the fixed variant reads the time axis.
  cfg.quirks.s2g_frames_from_mel_axis = false;
  Speech2GestureGenerator h(speech2gesture_options(cfg));
  h->eval();
  for (const auto& p : g->named_parameters()) h->named_parameters()[p.key()].copy_(p.value());
  for (const auto& p : g->named_buffers()) h->named_buffers()[p.key()].copy_(p.value());
  EXPECT_FALSE(torch::allclose(h->forward(spec, pre).poses, o.poses));
  Speech2GestureDiscriminator d(speech2gesture_options(cfg));
  d->eval();
  EXPECT_EQ(d->forward(torch::randn({2, 33, 27})).sizes(), (std::vector<int64_t>{2, 1, 8}));
}

TEST(Baselines, JointEmbeddingBranches) {
  auto cfg = tiny();
  EmbeddingNet net(embedding_net_options(cfg, EmbedMode::Random));
  net->train();
  EmbeddingInputs in;
  in.text = torch::randint(0, 12, {3, 34}, torch::kInt64);
  in.wav = torch::randn({3, 36267}) * 0.1;
  in.poses = torch::randn({3, 34, 27});
  auto opt = torch::optim::Adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  in.draw = 0.75;
  auto r = train::train_step_embed(net, opt, in);
  EXPECT_EQ(r.out.used, EmbedMode::Speech);
  EXPECT_FALSE(net->pose_encoder->fc_mu->weight.grad().defined());  // the branch not taken has no gradient
  EXPECT_TRUE(net->context_encoder->fc_mu->weight.grad().defined());
  in.draw = 0.5;  // published: speech iff draw > 0.5
  EXPECT_EQ(train::train_step_embed(net, opt, in).out.used, EmbedMode::Pose);
  EmbeddingNet fgd(embedding_net_options(cfg, EmbedMode::Pose));
  EXPECT_TRUE(fgd->context_encoder.is_empty());
  EXPECT_EQ(fgd->forward(in).out_poses.sizes(), (std::vector<int64_t>{3, 34, 27}));
  // The pose-difference switch of the FGD network's training adds a non-negative term.
  auto x = torch::randn({2, 34, 27}), y = torch::randn({2, 34, 27});
  EXPECT_GT(train::embed_recon_loss(x, y, true).item<double>(), train::embed_recon_loss(x, y, false).item<double>());
}

TEST(Baselines, TrimodalShapesAndSlope) {
  auto cfg = tiny();
  TrimodalGenerator g = make_trimodal_generator(cfg);
  g->eval();
  torch::NoGradGuard ng;
  auto target = torch::randn({2, 34, 27});
  auto pre = seed_pre_seq(target, 4);
  EXPECT_EQ(pre.select(2, 27).sum().item<double>(), 8.0);
  auto o = g->forward(pre, torch::randint(0, 12, {2, 34}, torch::kInt64), torch::randn({2, 36267}),
                      torch::tensor({1, 3}, torch::kInt64), torch::zeros({2, 16}));
  EXPECT_EQ(o.out.sizes(), (std::vector<int64_t>{2, 34, 27}));
  EXPECT_EQ(g->out[1]->as<torch::nn::LeakyReLU>()->options.negative_slope(), 1.0);
  cfg.quirks.leaky_relu_true_identity = false;
  TrimodalGenerator h = make_trimodal_generator(cfg);
  EXPECT_EQ(h->out[1]->as<torch::nn::LeakyReLU>()->options.negative_slope(), 0.01);
  Discriminator d = make_trimodal_discriminator(cfg);
  d->eval();
  EXPECT_EQ(d->forward(target).sizes(), (std::vector<int64_t>{2, 1}));
}

TEST(Baselines, WordSequencesFromSlots) {
  // Row 0: words 5 5 7 (runs) with PAD gaps → SOS 5 7 EOS; row 1: 4 6 4 9 → longer, so it sorts first.
  auto slots = torch::tensor({{0, 5, 5, 0, 7, 7}, {4, 6, 4, 9, 9, 0}}, torch::kInt64);
  auto w = word_sequences(slots);
  EXPECT_TRUE(torch::equal(w.order, torch::tensor({1, 0}, torch::kInt64)));
  EXPECT_TRUE(torch::equal(w.lengths, torch::tensor({6, 4}, torch::kInt64)));
  EXPECT_TRUE(torch::equal(w.text, torch::tensor({{1, 4, 6, 4, 9, 2}, {1, 5, 7, 2, 0, 0}}, torch::kInt64)));
  EXPECT_THROW(word_sequences(torch::zeros({2, 3})), Error);  // float slots
}

TEST(Baselines, ModelOfEachKindGeneratesWindows) {
  const int64_t B = 3;
  BaselineInputs in;
  in.spec = torch::rand({B, 128, 70}) * -80;
  in.audio = torch::randn({B, 36267}) * 0.1;
  in.words = torch::randint(0, 12, {B, 34}, torch::kInt64);
  in.vid = torch::tensor({1, 2, 4}, torch::kInt64);
  in.poses = torch::randn({B, 34, 27});
  for (ModelKind k : {ModelKind::kSeq2Seq, ModelKind::kSpeech2Gesture, ModelKind::kJointEmbedding,
                      ModelKind::kMultimodalContext}) {
    auto cfg = tiny();
    cfg.model = k;
    BaselineModel m(cfg);
    m->eval();
    torch::NoGradGuard ng;
    auto out = m->generate(in);
    EXPECT_EQ(out.sizes(), (std::vector<int64_t>{B, 34, 27})) << enum_name(k);
    EXPECT_TRUE(torch::isfinite(out).all().item<bool>()) << enum_name(k);
    EXPECT_EQ(m->discriminator() != nullptr, k == ModelKind::kSpeech2Gesture || k == ModelKind::kMultimodalContext);
    for (const auto& p : m->named_parameters())  // the published gen_dict / dis_dict prefixes
      EXPECT_TRUE(p.key().rfind("gen.", 0) == 0 || p.key().rfind("dis.", 0) == 0) << p.key();
    if (k == ModelKind::kSeq2Seq) {
      // Rows come back in batch order (they are sorted by sentence length inside): permuting the batch
      // permutes the windows.
      auto perm = torch::tensor({2, 0, 1}, torch::kInt64);
      auto p = in;
      p.words = in.words.index_select(0, perm);
      p.poses = in.poses.index_select(0, perm);
      EXPECT_TRUE(torch::allclose(m->generate(p), out.index_select(0, perm), 1e-5, 1e-6));
    }
  }
  auto cfg = tiny();
  EXPECT_THROW(BaselineModel{cfg}, Error);  // model: hierarchy is HA2GModel
}

// ---------------------------------------------------------------- long-audio generation

std::vector<float> tone(double seconds, uint32_t seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 0.05f);
  std::vector<float> x(size_t(seconds * 16000));
  for (size_t i = 0; i < x.size(); ++i) x[i] = float(0.3 * std::sin(2 * M_PI * 180 * double(i) / 16000)) + nd(rng);
  return x;
}

const std::vector<std::string> kVocab = {"<pad>", "<sos>", "<eos>", "<unk>", "hello", "world",
                                         "a",     "b",     "c",     "d",     "e",     "f"};  // n_words 12

BaselineModel tiny_model(ModelKind k) {
  torch::manual_seed(5);
  auto cfg = tiny();
  cfg.model = k;
  BaselineModel m(cfg);
  m->eval();
  return m;
}

constexpr ModelKind kBaselineKinds[] = {ModelKind::kSeq2Seq, ModelKind::kSpeech2Gesture, ModelKind::kJointEmbedding,
                                        ModelKind::kMultimodalContext};

TEST(BaselineGenerate, EveryKindGeneratesSeveralChunksLikeHa2g) {
  const double seconds = 5.0;  // three chunks of 34 frames at a stride of 30
  const auto x = tone(seconds);
  for (ModelKind k : kBaselineKinds) {
    BaselineModel m = tiny_model(k);
    const ModelConfig& cfg = m->config();
    GenerateOptions o;
    o.seed = 7;
    o.words = {{"hello", 0.2, 0.6}, {"world", 0.7, 1.1}, {"a", 2.5, 2.9}, {"b", 4.1, 4.4}};
    o.word_index = make_word_index(kVocab);
    std::vector<FrameBlock> blocks;
    o.on_frames = [&](const FrameBlock& b) { blocks.push_back(b); };
    GenerateResult r = generate_baseline_from_audio(m, x, o);
    // The HA2G chunk plan of the same audio, and frames covering the audio exactly.
    const ChunkPlan plan = plan_chunks(int64_t(x.size()), chunk_geometry(cfg, model_mel_options(cfg)), true);
    EXPECT_GT(r.plan.n_chunks, 1) << enum_name(k);
    EXPECT_EQ(r.plan.n_chunks, plan.n_chunks) << enum_name(k);
    EXPECT_EQ(r.normalized.size(0), int64_t(std::ceil(seconds * double(cfg.motion_resampling_framerate)))) << enum_name(k);
    EXPECT_EQ(r.normalized.size(1), cfg.pose_dim);
    EXPECT_TRUE(torch::isfinite(r.normalized).all().item<bool>()) << enum_name(k);
    EXPECT_GT(r.normalized.abs().sum().item<double>(), 0) << enum_name(k);
    // The streamed blocks are the result (seq2seq's smoothing included), in order, one per chunk.
    ASSERT_EQ(int64_t(blocks.size()), r.plan.n_chunks) << enum_name(k);
    std::vector<torch::Tensor> parts;
    for (const auto& b : blocks) parts.push_back(b.normalized);
    EXPECT_TRUE(torch::equal(torch::cat(parts), r.normalized)) << enum_name(k);
    // Seq2Seq's output is already its own smoothing (the fit is a projection); the others' is not.
    torch::Tensor again = r.normalized.clone();
    seq2seq_smooth_chunk(again, 1, cfg.n_poses, cfg.n_pre_poses);
    EXPECT_EQ(torch::allclose(again, r.normalized, 1e-4, 1e-4), k == ModelKind::kSeq2Seq) << enum_name(k);
    // The seed reproduces a run; the random kinds draw from it.
    o.on_frames = nullptr;
    EXPECT_TRUE(torch::equal(generate_baseline_from_audio(m, x, o).normalized, r.normalized)) << enum_name(k);
    if (k == ModelKind::kJointEmbedding || k == ModelKind::kMultimodalContext) {
      o.seed = 8;
      EXPECT_FALSE(torch::equal(generate_baseline_from_audio(m, x, o).normalized, r.normalized)) << enum_name(k);
    }
    // Short input (one chunk, padded) and trim off: the published 34 + 30·(N − 1) frames.
    GenerateOptions s;
    EXPECT_EQ(generate_baseline_from_audio(m, tone(0.5), s).normalized.size(0),
              int64_t(std::ceil(0.5 * double(cfg.motion_resampling_framerate))));
    s.trim_to_audio = false;
    EXPECT_EQ(generate_baseline_from_audio(m, x, s).normalized.size(0), plan.total_frames);
  }
}

TEST(BaselineGenerate, SeedPosesAndTextReachTheModel) {
  const auto x = tone(3.0);
  for (ModelKind k : {ModelKind::kSeq2Seq, ModelKind::kMultimodalContext}) {
    BaselineModel m = tiny_model(k);
    GenerateOptions o;
    const auto base = generate_baseline_from_audio(m, x, o).normalized;
    GenerateOptions w = o;
    w.words = {{"hello", 0.2, 0.6}, {"world", 0.7, 1.1}};
    w.word_index = make_word_index(kVocab);
    EXPECT_FALSE(torch::equal(generate_baseline_from_audio(m, x, w).normalized, base)) << enum_name(k);
    GenerateOptions p = o;
    p.seed_poses = torch::full({4, m->config().pose_dim}, 0.5);
    EXPECT_FALSE(torch::equal(generate_baseline_from_audio(m, x, p).normalized, base)) << enum_name(k);
    p.seed_poses = torch::full({2, m->config().pose_dim}, 0.5);  // fewer than n_pre_poses
    EXPECT_THROW(generate_baseline_from_audio(m, x, p), Error);
  }
}

TEST(BaselineGenerate, Seq2SeqSmoothingIsTheCubicLeastSquaresFit) {
  const int64_t n_poses = 34, n_pre = 4, T = 94;
  // A cubic in the frame index is its own fit; noise added to one window is reduced there only.
  torch::Tensor t = torch::arange(T, torch::kFloat64).unsqueeze(1);
  torch::Tensor cubic = (0.001 * t.pow(3) - 0.05 * t.pow(2) + 0.3 * t + 1).repeat({1, 3}).to(torch::kFloat32);
  torch::Tensor out = cubic.clone();
  seq2seq_smooth_chunk(out, 1, n_poses, n_pre);  // frames [30, 42)
  EXPECT_TRUE(torch::allclose(out, cubic, 1e-4, 1e-3));
  torch::manual_seed(2);
  torch::Tensor noisy = cubic + 0.5 * torch::randn_like(cubic);
  out = noisy.clone();
  seq2seq_smooth_chunk(out, 1, n_poses, n_pre);
  EXPECT_TRUE(torch::equal(out.narrow(0, 0, 30), noisy.narrow(0, 0, 30)));
  EXPECT_TRUE(torch::equal(out.narrow(0, 42, T - 42), noisy.narrow(0, 42, T - 42)));
  const double err_before = (noisy - cubic).narrow(0, 30, 12).pow(2).sum().item<double>();
  const double err_after = (out - cubic).narrow(0, 30, 12).pow(2).sum().item<double>();
  EXPECT_LT(err_after, 0.6 * err_before);
  // The fit's residual is orthogonal to the cubic polynomials (least squares): Vᵀ(y − ŷ) = 0.
  torch::Tensor x = torch::arange(12, torch::kFloat64).unsqueeze(1);
  torch::Tensor V = torch::cat({torch::ones_like(x), x, x.pow(2), x.pow(3)}, 1);
  torch::Tensor resid = (noisy - out).narrow(0, 30, 12).to(torch::kFloat64);
  EXPECT_LT(V.transpose(0, 1).matmul(resid).abs().max().item<double>(), 1e-2);
}

TEST(BaselineGenerate, PipelineWritesEveryOutputForABaselineFile) {
  namespace fs = std::filesystem;
  const std::string dir = test::temp_dir("baseline_pipeline");
  for (ModelKind k : kBaselineKinds) {
    BaselineModel m = tiny_model(k);
    ModelFileInfo info;
    info.hint = "tiny baseline";
    info.words = kVocab;
    info.speakers = {"", "alice", "bob", "carol", "dan"};
    const std::string file = dir + "/" + enum_name(k) + ".safetensors";
    save_baseline_file(file, m, info);
    PipelineOptions p;
    p.model_path = file;
    p.out_dir = dir + "/out_" + enum_name(k);
    p.speaker = "bob";
    p.width = 160;
    p.height = 120;
    p.progress = false;
    if (k != ModelKind::kMultimodalContext) p.formats = {"json", "npy", "bvh"};  // one video is enough
    auto rep = run_pipeline(tone(3.0), {{"hello", 0.1, 0.6}, {"world", 0.7, 1.2}}, {{"file", "synthetic"}}, p);
    EXPECT_EQ(rep.written.size(), p.formats.size()) << enum_name(k);
    for (const auto& f : p.formats) EXPECT_TRUE(fs::exists(p.out_dir + "/gestures." + f)) << f;
    EXPECT_EQ(rep.result.n_frames, 45);  // 3 s at 15 fps
    Motion back = load_motion(p.out_dir + "/gestures.json");
    EXPECT_EQ(back.n_frames(), 45);
    EXPECT_EQ(back.info["model"]["method"], method_name(k));
    EXPECT_EQ(back.info["settings"]["speaker_name"], "bob");
  }
}

// ---------------------------------------------------------------- parity fixtures

void run_fixture(const std::string& name) {
  auto f = parity::load_fixture(test::shared_dir() + "/parity/baselines/" + name + ".safetensors");
  auto fn = parity::find_checker(f.kind);
  ASSERT_NE(fn, nullptr) << f.kind;
  parity::Report r(name);
  fn(f, r);
  ASSERT_FALSE(r.lines().empty());
  for (const auto& l : r.lines())
    EXPECT_TRUE(l.pass) << name << " " << l.output << ": max|diff| " << l.max_abs << " > tol " << l.tol << " " << l.note;
  for (const auto& [k, t] : f.file.tensors)  // every stored output compared (as `ha2g parity` requires)
    if (k.rfind("out.", 0) == 0) EXPECT_TRUE(f.read_outputs.count(k)) << name << ": " << k << " not checked";
}

#define HA2G_BASELINE_PARITY(test, file)              \
  TEST(BaselineParity, test) {                        \
    HA2G_REQUIRE_SHARED("parity/baselines/" file ".safetensors"); \
    run_fixture(file);                                \
  }
HA2G_BASELINE_PARITY(Seq2SeqGesture, "seq2seq_gesture")
HA2G_BASELINE_PARITY(Seq2SeqExpressive, "seq2seq_expressive")
HA2G_BASELINE_PARITY(Speech2GestureGesture, "speech2gesture_gesture")
HA2G_BASELINE_PARITY(Speech2GestureExpressive, "speech2gesture_expressive")
HA2G_BASELINE_PARITY(JointEmbedGesture, "joint_embed_gesture")
HA2G_BASELINE_PARITY(JointEmbedPoseGesture, "joint_embed_pose_branch_gesture")
HA2G_BASELINE_PARITY(JointEmbedExpressive, "joint_embed_expressive")
HA2G_BASELINE_PARITY(JointEmbedPoseExpressive, "joint_embed_pose_branch_expressive")
HA2G_BASELINE_PARITY(TrimodalGesture, "trimodal_gesture")
HA2G_BASELINE_PARITY(TrimodalExpressive, "trimodal_expressive")
HA2G_BASELINE_PARITY(FgdGesture, "embedding_net_fgd_gesture")
HA2G_BASELINE_PARITY(FgdExpressive, "embedding_net_fgd_expressive")

}  // namespace
}  // namespace ha2g
