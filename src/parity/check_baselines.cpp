// Parity checkers of the paper's baselines and the TED Gesture FGD network (../shared/parity/baselines):
// baseline_seq2seq, baseline_speech2gesture, baseline_joint_embed, baseline_trimodal, embedding_net_fgd —
// each the published evaluation call (eval mode) and one published training iteration per case (every
// loss term, gradient, Adam step and BatchNorm buffer). Sizes come from the fixture's config (mapped onto
// ModelConfig keys), never from the weight shapes.
#include <algorithm>

#include "baselines/options.h"
#include "common/error.h"
#include "eval/metrics.h"
#include "model/motion_ae.h"
#include "model/weights.h"
#include "parity/checks.h"
#include "parity/train_checks.h"
#include "train/losses.h"
#include "train/train_embed.h"
#include "train/train_seq2seq.h"
#include "train/train_speech2gesture.h"
#include "train/train_trimodal.h"

namespace ha2g::parity {
namespace {

torch::Tensor f64(double v) { return torch::scalar_tensor(v, torch::kFloat64); }

// The fixture's config as a ModelConfig: the keys that are ours (fixture_model_config), the dataset from the
// metadata, and the published literal sizes the fixtures shrink (recorded as [size, layers] pairs and the
// speech2gesture channel map) onto their config keys.
ModelConfig baseline_config(const Fixture& f) {
  Fixture g = f;
  nlohmann::json& c = g.config;
  const std::string ds = f.file.meta("dataset");
  if (!ds.empty()) c["dataset"] = ds;
  // Descriptive keys that share a name with ours: the per-case epochs ({"warmup": 10, "gan": 11}).
  if (c.contains("epochs") && !c["epochs"].is_number_integer()) c.erase("epochs");
  auto pair = [&](const char* key, const char* size, const char* layers) {
    if (!c.contains(key)) return;
    require(c[key].is_array() && c[key].size() == 2, f.path, std::string("config.") + key + " is not [size, layers]");
    c[size] = c[key][0];
    c[layers] = c[key][1];
  };
  pair("tcn", "hidden_size", "n_layers");
  pair("context_gru", "context_gru_hidden", "context_gru_layers");
  pair("decoder_gru", "decoder_gru_hidden", "decoder_gru_layers");
  pair("discriminator_gru", "conv_dis_hidden", "conv_dis_layers");
  if (c.contains("clip_max_norm")) c["clip_grad_norm"] = c["clip_max_norm"];
  if (c.contains("channel_map")) {
    const nlohmann::json m = c["channel_map"];
    require(m.is_object() && m.contains("64") && m.contains("128") && m.contains("256"), f.path,
            "config.channel_map needs 64, 128 and 256");
    c["s2g_width1"] = m["64"];
    c["s2g_width2"] = m["128"];
    c["s2g_width3"] = m["256"];
    // The published decoder input 256 + 16 follows the mapped width (the pre-pose feature is 16).
    require(!m.contains("272") || m["272"].get<int64_t>() == m["256"].get<int64_t>() + 16, f.path,
            "config.channel_map 272 is not the mapped 256 + 16");
  }
  return fixture_model_config(g);
}

torch::optim::Adam adam(const std::vector<torch::Tensor>& params, double lr, double b1, double b2) {
  return torch::optim::Adam(params, torch::optim::AdamOptions(lr).betas({b1, b2}).eps(1e-8));
}
torch::optim::Adam adam(const std::vector<torch::Tensor>& params, double lr, const ModelConfig& cfg) {
  return adam(params, lr, cfg.adam_beta1, cfg.adam_beta2);
}

template <class M>
void load(M& m, const Fixture& f, const std::string& module) {
  load_state_dict(*m, f.module_weights(module), f.path);
}

void check_ret(const Fixture& f, Report& r, const std::string& prefix, const std::map<std::string, double>& ret) {
  for (const auto& [key, t] : f.file.tensors) {
    const std::string p = "out." + prefix + "ret.";
    if (key.rfind(p, 0) != 0) continue;
    const std::string k = key.substr(p.size());
    auto it = ret.find(k);
    r.check_true(prefix + "ret." + k + " present", it != ret.end(), it == ret.end() ? "not returned" : "");
    if (it != ret.end()) r.check_out(f, prefix + "ret." + k, f64(it->second));
  }
  for (const auto& [k, v] : ret)
    r.check_true(prefix + "ret." + k + " expected", f.has("out." + prefix + "ret." + k),
                 f.has("out." + prefix + "ret." + k) ? "" : "returned, the published dict has no such key");
}

}  // namespace

void check_baseline_seq2seq(const Fixture& f, Report& r) {
  const ModelConfig cfg = baseline_config(f);
  const auto &text = f.in("text"), &lengths = f.in("text_lengths"), &target = f.in("target");
  if (f.has("out.eval.out_dir_vec")) {
    Seq2SeqNet net(seq2seq_options(cfg));
    load(net, f, "gen");
    net->eval();
    torch::NoGradGuard ng;
    auto o = net->forward(text, lengths, target);
    r.check_out(f, "eval.out_dir_vec", o.poses);
    r.check_out(f, "eval.loss", torch::l1_loss(o.poses, target));
    r.check_out(f, "eval.dbg.encoder_outputs", o.encoder_outputs);
    r.check_out(f, "eval.dbg.encoder_hidden", o.encoder_hidden);
    r.check_out(f, "eval.dbg.attn", o.attn);
    r.check_out(f, "eval.dbg.step_out", o.poses.slice(1, 1));
  }
  if (f.has("out.train.out_dir_vec")) {
    Seq2SeqNet net(seq2seq_options(cfg));
    load(net, f, "gen");
    disable_dropout(*net);
    net->train();
    auto opt = adam(net->parameters(), cfg.learning_rate, cfg);
    train::Seq2SeqLossWeights w{cfg.loss_regression_weight, cfg.loss_kld_weight, cfg.loss_reg_weight};
    auto res = train::train_step_seq2seq(net, opt, text, lengths, target, w, cfg.clip_grad_norm, true);
    r.check_out(f, "train.out_dir_vec", res.out);
    check_ret(f, r, "train.", res.ret);
    r.check_out(f, "train.term.mse_loss", res.loss.mse);
    r.check_out(f, "train.term.cont_loss", res.loss.cont);
    r.check_out(f, "train.term.var_loss", res.loss.var);
    r.check_out(f, "train.term.loss", res.loss.total);
    r.check_out(f, "train.clip.total_norm", res.total_norm);
    r.check_out(f, "train.clip.coef", res.clip_coef);
    check_module_step(f, r, "out.train.", "gen", *net, &res.raw_grads);
  }
}

void check_baseline_speech2gesture(const Fixture& f, Report& r) {
  const ModelConfig cfg = baseline_config(f);
  const auto &spec = f.in("spec"), &target = f.in("target");
  const auto opts = speech2gesture_options(cfg);
  if (f.has("out.eval.out_dir_vec")) {
    Speech2GestureGenerator gen(opts);
    load(gen, f, "gen");
    gen->eval();
    torch::NoGradGuard ng;
    auto o = gen->forward(spec, target.slice(1, 0, cfg.n_pre_poses));
    r.check_out(f, "eval.out_dir_vec", o.poses);
    r.check_out(f, "eval.loss", torch::l1_loss(o.poses, target));
    r.check_out(f, "eval.dbg.first_net", o.first_net);
    r.check_out(f, "eval.dbg.audio_feat", o.audio_feat);
    r.check_out(f, "eval.dbg.pre_pose_feat", o.pre_pose_feat);
  }
  if (f.has("out.train.out_poses")) {
    Speech2GestureGenerator gen(opts);
    Speech2GestureDiscriminator dis(opts);
    load(gen, f, "gen");
    load(dis, f, "dis");
    gen->train();
    dis->train();
    auto gopt = adam(gen->parameters(), cfg.learning_rate, cfg);
    auto dopt = adam(dis->parameters(), cfg.learning_rate * cfg.discriminator_lr_weight, cfg);
    train::Speech2GestureStepOptions so;
    so.regression_weight = cfg.loss_regression_weight;
    so.gan_weight = cfg.loss_gan_weight;
    so.dis_double_diff = cfg.quirks.s2g_dis_double_diff;
    so.capture_d_grads = true;
    auto res = train::train_step_speech2gesture(gen, dis, gopt, dopt, spec, target, so);
    r.check_out(f, "train.out_poses", res.out_poses);
    r.check_out(f, "train.dis_real", res.dis_real);
    r.check_out(f, "train.dis_fake", res.dis_fake);
    r.check_out(f, "train.dis_output", res.dis_output);
    check_ret(f, r, "train.", res.ret);
    r.check_out(f, "train.term.l1_loss", res.l1);
    r.check_out(f, "train.term.dis_error", res.dis_error);
    r.check_out(f, "train.term.gen_error", res.gen_error);
    {
      // loss = w_reg·l1 + w_gan·gen_error in float32. Its stored tolerance comes from the published run's own
      // noise on the loss alone, which can be tighter than what its (checked) terms carry: the bound is the
      // larger of that tolerance and the terms' actual differences propagated, plus one float32 rounding.
      auto diff = [&](const torch::Tensor& got, const std::string& name) {
        return (got.to(torch::kFloat64) - f.out(name).to(torch::kFloat64)).abs().item<double>();
      };
      const double ref = f.out("train.term.loss").abs().item<double>();
      const double prop = so.regression_weight * diff(res.l1, "train.term.l1_loss") +
                          so.gan_weight * diff(res.gen_error, "train.term.gen_error") + ref * 1.2e-7;
      r.check("train.term.loss", res.total, f.out("train.term.loss"), std::max(f.tol("out.train.term.loss", 2.5e-6), prop));
    }
    check_module_step(f, r, "out.train.", "gen", *gen);
    check_module_step(f, r, "out.train.", "dis", *dis, &res.d_grads);
  }
}

namespace {
void check_encodings(const Fixture& f, Report& r, const std::string& p, const EmbeddingOutput& o) {
  r.check_out(f, p + "net.context_feat", o.context.z);
  r.check_out(f, p + "net.context_mu", o.context.mu);
  r.check_out(f, p + "net.context_logvar", o.context.logvar);
  r.check_out(f, p + "net.poses_feat", o.pose.z);
  r.check_out(f, p + "net.pose_mu", o.pose.mu);
  r.check_out(f, p + "net.pose_logvar", o.pose.logvar);
  r.check_out(f, p + "net.out_poses", o.out_poses);
}
}  // namespace

void check_baseline_joint_embed(const Fixture& f, Report& r) {
  const ModelConfig cfg = baseline_config(f);
  const auto opts = embedding_net_options(cfg, EmbedMode::Random);
  const auto &text = f.in("text"), &audio = f.in("audio"), &target = f.in("target");
  EmbeddingInputs in;
  in.text = text;
  in.wav = audio;
  in.poses = target;
  in.pre_poses = target.slice(1, 0, cfg.n_pre_poses);
  if (f.has("out.eval.out_dir_vec")) {
    EmbeddingNet net(opts);
    load(net, f, "gen");
    net->eval();
    torch::NoGradGuard ng;
    EmbeddingInputs e = in;
    e.context_eps = f.in("eval.eps");
    auto o = net->forward(e, EmbedMode::Speech);  // published eval_embed(..., mode='speech')
    r.check_out(f, "eval.out_dir_vec", o.out_poses);
    r.check_out(f, "eval.loss", torch::l1_loss(o.out_poses, target, torch::Reduction::None).mean({1, 2}).mean());
    check_encodings(f, r, "eval.", o);
    r.check_out(f, "eval.dbg.audio_feat", o.audio_feat);
    r.check_out(f, "eval.dbg.text_feat", o.text_feat);
  }
  for (const std::string c : {"speech", "pose"}) {
    if (!f.has("in." + c + ".draw")) continue;
    EmbeddingNet net(opts);
    load(net, f, "gen");
    disable_dropout(*net);
    net->train();
    auto opt = adam(net->parameters(), cfg.learning_rate, cfg);
    EmbeddingInputs t = in;
    t.context_eps = f.in(c + ".eps");
    t.draw = f.in(c + ".draw").item<double>();
    auto res = train::train_step_embed(net, opt, t);
    r.check_true(c + " branch", (res.out.used == EmbedMode::Speech) == (c == "speech"));
    check_encodings(f, r, c + ".", res.out);
    check_ret(f, r, c + ".", res.ret);
    r.check_out(f, c + ".term.recon_loss", res.recon_loss);
    check_module_step(f, r, "out." + c + ".", "gen", *net);
  }
}

void check_baseline_trimodal(const Fixture& f, Report& r) {
  const ModelConfig cfg = baseline_config(f);
  const auto &text = f.in("text"), &audio = f.in("audio"), &target = f.in("target");
  if (f.has("out.eval.out_dir_vec")) {
    TrimodalGenerator gen = make_trimodal_generator(cfg);
    load(gen, f, "gen");
    gen->eval();
    torch::NoGradGuard ng;
    auto pre = seed_pre_seq(target, cfg.n_pre_poses);
    r.check_out(f, "eval.pre_seq", pre);
    torch::Tensor audio_feat;
    auto o = gen->forward(pre, text, audio, f.in("eval.vid"), f.in("eval.eps"), &audio_feat);
    r.check_out(f, "eval.out_dir_vec", o.out);
    r.check_out(f, "eval.loss", torch::l1_loss(o.out, target));
    r.check_out(f, "eval.z", o.z);
    r.check_out(f, "eval.mu", o.mu);
    r.check_out(f, "eval.logvar", o.logvar);
    r.check_out(f, "eval.dbg.audio_feat", audio_feat);
    r.check_out(f, "eval.dbg.text_feat", o.text_feat);
  }
  const nlohmann::json epochs = f.config.contains("epochs") ? f.config["epochs"] : nlohmann::json::object();
  for (const std::string c : {"warmup", "gan"}) {
    if (!f.has("in." + c + ".eps_gstep")) continue;
    require(epochs.contains(c), f.path, "config.epochs has no '" + c + "'");
    TrimodalGenerator gen = make_trimodal_generator(cfg);
    Discriminator dis = make_trimodal_discriminator(cfg);
    load(gen, f, "gen");
    load(dis, f, "dis");
    disable_dropout(*gen);
    disable_dropout(*dis);
    gen->train();
    dis->train();
    auto gopt = adam(gen->parameters(), cfg.learning_rate, cfg);
    auto dopt = adam(dis->parameters(), cfg.learning_rate * cfg.discriminator_lr_weight, cfg);
    train::TrimodalStepInputs in;
    in.text = text;
    in.wav = audio;
    in.target = target;
    in.vid = f.in("vid");
    if (f.has("in." + c + ".eps_dstep")) in.eps_dstep = f.in(c + ".eps_dstep");
    in.eps_gstep = f.in(c + ".eps_gstep");
    in.eps_rand = f.in(c + ".eps_rand");
    in.randperm = f.in(c + ".randperm");
    auto res = train::train_step_trimodal(gen, dis, gopt, dopt, in, cfg, epochs[c].get<int64_t>(), true);
    const std::string p = c + ".";
    if (res.d_step) {
      r.check_out(f, p + "dstep.out_dir_vec", res.dstep.out);
      r.check_out(f, p + "dis_real", res.dis_real);
      r.check_out(f, p + "dis_fake", res.dis_fake);
      r.check_out(f, p + "term.dis_error", res.dis_error);
    }
    r.check_out(f, p + "gstep.out_dir_vec", res.gstep.out);
    r.check_out(f, p + "gstep.z", res.gstep.z);
    r.check_out(f, p + "gstep.mu", res.gstep.mu);
    r.check_out(f, p + "gstep.logvar", res.gstep.logvar);
    r.check_out(f, p + "rand.out_dir_vec", res.rand.out);
    r.check_out(f, p + "rand.z", res.rand.z);
    r.check_out(f, p + "dis_output", res.dis_output);
    check_ret(f, r, p, res.ret);
    r.check_out(f, p + "term.huber_loss", res.huber);
    r.check_out(f, p + "term.gen_error", res.gen_error);
    r.check_out(f, p + "term.kld", res.kld);
    r.check_out(f, p + "term.div_reg", res.div_reg);
    r.check_out(f, p + "term.pose_l1", res.pose_l1);
    r.check_out(f, p + "term.z_l1", res.z_l1);
    r.check_out(f, p + "term.rand_vids", res.rand_vids);
    r.check_out(f, p + "term.loss", res.total);
    check_module_step(f, r, "out." + p, "gen", *gen);
    check_module_step(f, r, "out." + p, "dis", *dis, &res.d_grads);
  }
}

namespace {

// push_samples diagnostics: Σ over the batch of (mean L1 + mean L1 of frame differences) of the
// reconstruction, and Σ (1 − cos) over 3-vectors.
std::pair<torch::Tensor, torch::Tensor> recon_errors(const torch::Tensor& recon, const torch::Tensor& poses) {
  auto t = train::autoencoder_loss(recon, poses, 0.0);
  return {t.l1 + t.diff_l1, t.cos};
}

}  // namespace

namespace {
// The FGD fixture's config as an AeConfig (dataset from the metadata; the published key names mapped).
AeConfig fgd_config(const Fixture& f) {
  const nlohmann::json& c = f.config;
  nlohmann::json j = nlohmann::json::object();
  const std::string ds = f.file.meta("dataset");
  if (!ds.empty()) j["dataset"] = ds;
  for (const char* k : {"pose_dim", "n_poses", "latent_dim", "learning_rate"})
    if (c.contains(k)) j[k] = c[k];
  if (c.contains("cos_loss_weight")) j["cos_weight"] = c["cos_loss_weight"];
  if (c.contains("adam_betas") && c["adam_betas"].is_array() && c["adam_betas"].size() == 2) {
    j["adam_beta1"] = c["adam_betas"][0];
    j["adam_beta2"] = c["adam_betas"][1];
  }
  AeConfig cfg = config_from_json_as<AeConfig>(j, f.path + " (config)");
  resolve_config(cfg);
  return cfg;
}
}  // namespace

void check_embedding_net_fgd(const Fixture& f, Report& r) {
  const AeConfig cfg = fgd_config(f);
  const bool gesture = fgd_net_kind(cfg) == FgdNet::kEmbeddingNet;
  const int64_t n_pre = f.config.value("n_pre_poses", int64_t(4));
  EmbeddingNet embed{nullptr};
  MotionAE ae{nullptr};
  auto build = [&] {
    if (gesture) {
      embed = EmbeddingNet(fgd_embedding_options(cfg));
      load(embed, f, "net");
    } else {
      ae = MotionAE(MotionAEOptions(cfg.pose_dim).latent_dim(cfg.latent_dim).linear_leaky_slope(cfg.linear_leaky_slope));
      load(ae, f, "net");
    }
  };
  // (recon, feature) of a batch, as the published evaluator's branch for this pose_dim.
  auto run = [&](const torch::Tensor& poses) -> std::pair<torch::Tensor, torch::Tensor> {
    if (gesture) {
      EmbeddingInputs in;
      in.poses = poses;
      in.pre_poses = poses.slice(1, 0, n_pre);
      auto o = embed->forward(in, EmbedMode::Pose);
      return {o.out_poses, o.pose.z};
    }
    auto o = ae->forward(poses);
    return {o.recon, o.latent};
  };
  if (f.has("in.fgd.real")) {
    build();
    gesture ? embed->eval() : ae->eval();
    torch::NoGradGuard ng;
    const auto &real = f.in("fgd.real"), &gen = f.in("fgd.generated");
    const int64_t bs = f.in("fgd.batch_size").item<int64_t>();
    require(bs >= 1 && real.size(0) % bs == 0 && gen.sizes() == real.sizes(), f.path, "bad fgd batch layout");
    std::vector<torch::Tensor> rf, gf, gbatches, rdiff, cdiff;
    for (int64_t i = 0; i * bs < real.size(0); ++i) {
      auto rb = real.slice(0, i * bs, (i + 1) * bs), gb = gen.slice(0, i * bs, (i + 1) * bs);
      auto [rrec, rfeat] = run(rb);
      auto [grec, gfeat] = run(gb);
      if (i == 0 && f.has("out.fgd.dbg.real_recon_b0")) r.check_out(f, "fgd.dbg.real_recon_b0", rrec);
      rf.push_back(rfeat);
      gf.push_back(gfeat);
      auto [re, rc] = recon_errors(rrec, rb);
      auto [ge, gc] = recon_errors(grec, gb);
      rdiff.push_back(ge - re);
      cdiff.push_back(gc - rc);
    }
    auto real_feat = torch::cat(rf), gen_feat = torch::cat(gf);
    r.check_out(f, "fgd.real_feat", real_feat);
    r.check_out(f, "fgd.generated_feat", gen_feat);
    r.check_out(f, "fgd.recon_err_diff", torch::stack(rdiff));
    r.check_out(f, "fgd.cos_err_diff", torch::stack(cdiff));
    r.check_out(f, "fgd.frechet", f64(eval::frechet_distance(gen_feat, real_feat).value));
    r.check_out(f, "fgd.feat_dist", f64(eval::feature_distance(real_feat, gen_feat)));
    auto perm = f.in("fgd.diversity_perm").to(torch::kInt64).contiguous();
    std::vector<int64_t> pv(perm.data_ptr<int64_t>(), perm.data_ptr<int64_t>() + perm.numel());
    r.check_out(f, "fgd.diversity", f64(eval::diversity_batch_pairs(gf, pv)));
  }
  for (const std::string c : {"embed", "fe"}) {
    if (!f.has("out." + c + ".term." + (gesture ? "recon_loss" : "loss"))) continue;
    build();
    const auto& target = f.in("train.target");
    if (gesture) {
      disable_dropout(*embed);
      embed->train();
      auto opt = adam(embed->parameters(), cfg.learning_rate, cfg.adam_beta1, cfg.adam_beta2);
      EmbeddingInputs in;
      in.poses = target;
      train::EmbedStepOptions so;
      so.pose_diff = c == "fe";  // train_feature_extractor.train_iter (`if True`) vs train_iter_embed (`if False`)
      so.mode = EmbedMode::Pose;
      auto res = train::train_step_embed(embed, opt, in, so);
      r.check_out(f, c + ".recon", res.out.out_poses);
      r.check_out(f, c + ".poses_feat", res.out.pose.z);
      check_ret(f, r, c + ".", res.ret);
      r.check_out(f, c + ".term.recon_loss", res.recon_loss);
      check_module_step(f, r, "out." + c + ".", "net", *embed);
    } else {
      ae->train();
      auto opt = adam(ae->parameters(), cfg.learning_rate, cfg.adam_beta1, cfg.adam_beta2);
      auto res = train::train_step_motion_ae(ae, opt, target, cfg.cos_weight);
      r.check_out(f, c + ".pred", res.recon);
      r.check_out(f, c + ".z", res.latent);
      r.check_out(f, c + ".term.reconstruction_loss", res.terms.l1 + res.terms.diff_l1);
      r.check_out(f, c + ".term.cos_loss", res.terms.cos);
      r.check_out(f, c + ".term.loss", res.terms.loss);
      check_module_step(f, r, "out." + c + ".", "net", *ae);
    }
  }
}

}  // namespace ha2g::parity
