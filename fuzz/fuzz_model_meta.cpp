// libFuzzer target: the metadata of a model file (format, version, config JSON → config_from_json,
// vocabularies, statistics) parses and is checked, or fails with ha2g::Error; a model file that passes is
// sized against its own tensors (check_model_size) as load_model_file does before building anything.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "model/model_size.h"
#include "modelfile/model_meta.h"
#include "seeds.h"

namespace {
ha2g::fuzz::Seeds make_seeds() {
  ha2g::ModelConfig c;
  c.n_words = 6;
  c.n_speakers = 3;
  std::map<std::string, std::string> meta{{"format", ha2g::kModelFileFormat},
                                          {"version", "1"},
                                          {"hint", "fuzz seed"},
                                          {"config", ha2g::config_to_json(c).dump()},
                                          {"words", "[\"<PAD>\", \"<SOS>\", \"<EOS>\", \"<UNK>\", \"a\", \"b\"]"},
                                          {"speakers", "[\"\", \"s1\", \"s2\"]"},
                                          {"training", "{\"epoch\": 1}"}};
  const std::map<std::string, torch::Tensor> t{{"g1.out.0.weight", torch::zeros({2, 3})}};
  std::string good = ha2g::serialize_safetensors(t, meta, true);
  ha2g::ModelConfig big = c;
  big.n_words = 50000000;
  meta["config"] = ha2g::config_to_json(big).dump();
  meta["words"] = "[]";
  std::string huge = ha2g::serialize_safetensors(t, meta);
  return {{"model.safetensors", good}, {"huge_vocab.safetensors", huge}};
}
}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    ha2g::TensorFile tf = ha2g::parse_safetensors(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
    ha2g::ModelFileMeta m = ha2g::parse_model_file_meta(tf, "fuzz");
    int64_t values = 0;
    for (const auto& [k, t] : tf.tensors) values += t.numel();
    ha2g::check_model_size(m.config, "fuzz", values);
  } catch (const ha2g::Error&) {
  }
  return 0;
}
