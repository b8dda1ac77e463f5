// Tests of the paper's baselines (Seq2Seq, Speech2Gesture, Joint Embedding, Trimodal) and the TED Gesture
// FGD network: shapes, the quirk switches both ways, and parity with ../shared/parity/baselines.
#include <gtest/gtest.h>

#include "baselines/baseline_model.h"
#include "baselines/options.h"
#include "common/error.h"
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
