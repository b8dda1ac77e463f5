// Parity checker for long-audio generation (fixture kind long_audio): the published
// generate_gestures_hierarchy on a 10 s spectrogram — chunk plan, word slots, per-chunk pre_seq and level
// outputs, the cross-faded result, with each level's own word embedding and with the published loader's
// shared (level 6) embedding.
#include "infer/generate.h"
#include "model/config.h"
#include "model/ha2g_model.h"
#include "model/weights.h"
#include "parity/checks.h"

namespace ha2g::parity {
namespace {

HA2GModel build_model(const Fixture& f, bool shared_embedding) {
  HA2GModel model(fixture_model_config(f));
  StateDict sd;
  for (const auto& [k, v] : f.weights)
    if (k.rfind("w.", 0) == 0) sd[k.substr(2)] = v;
  if (shared_embedding) {
    // The published loader leaves every level with level 6's embedding (storage shared across levels).
    const std::string last = "g" + std::to_string(model->n_levels()) + ".text_encoder.embedding.weight";
    for (int k = 1; k <= model->n_levels(); ++k) sd["g" + std::to_string(k) + ".text_encoder.embedding.weight"] = sd.at(last);
  }
  LoadOptions lo;
  lo.allow_missing = true;  // the fixture has no contrastive text encoder or discriminator
  load_state_dict(*model, sd, f.path, lo);
  model->eval();
  return model;
}

}  // namespace

void check_long_audio(const Fixture& f, Report& r) {
  const torch::Tensor spec = f.in("spectrogram").to(torch::kFloat32);
  const int64_t n_samples = f.in("n_audio_samples").item<int64_t>();

  GenerateOptions opt;
  opt.eps = f.in("eps");
  opt.speaker = f.in("vid")[0].item<int64_t>();
  opt.seed_poses = f.in("seed_dir_vec")[0];
  opt.trim_to_audio = false;  // the published function returns all 34 + 30(N−1) frames
  // Word ids stand in for the strings; the fixture gives each word's vocabulary index directly.
  const auto ws = f.in("word_start").to(torch::kFloat64), we = f.in("word_end").to(torch::kFloat64);
  const auto wi = f.in("word_vocab_index").to(torch::kInt64);
  for (int64_t i = 0; i < ws.size(0); ++i)
    opt.words.push_back({std::to_string(wi[i].item<int64_t>()), ws[i].item<double>(), we[i].item<double>()});
  opt.word_index = [](const std::string& w) { return int64_t(std::stoll(w)); };

  for (bool shared : {false, true}) {
    HA2GModel model = build_model(f, shared);
    opt.quirks = model->config().quirks;  // defaults: the published behaviour
    const int L = model->n_levels();
    std::vector<int64_t> starts;
    std::vector<torch::Tensor> texts;
    std::vector<std::vector<torch::Tensor>> pre(static_cast<size_t>(L)), outs(static_cast<size_t>(L));
    GenerateResult res = generate_from_spectrogram(model, spec, n_samples, MelOptions{}.sample_rate, opt, [&](const ChunkTrace& t) {
      starts.push_back(t.spec_start);
      texts.push_back(t.text[0]);
      for (int k = 0; k < L; ++k) {
        pre[size_t(k)].push_back(t.out->pre_seq[size_t(k)][0].cpu());
        outs[size_t(k)].push_back(t.out->out[size_t(k)][0].cpu());
      }
    });
    if (shared) {
      r.check_out(f, "loader_quirk.dir_vec", res.normalized);
      continue;
    }
    r.check_out(f, "dir_vec", res.normalized);
    r.check_out(f, "chunk_spec_start", torch::tensor(starts, torch::kInt64));
    r.check_out(f, "chunk_text", torch::stack(texts));
    for (int k = 0; k < L; ++k) {
      r.check_out(f, "chunk_pre_seq_l" + std::to_string(k + 1), torch::stack(pre[size_t(k)]));
      r.check_out(f, "chunk_out_l" + std::to_string(k + 1), torch::stack(outs[size_t(k)]));
    }
  }
}

}  // namespace ha2g::parity
