// libFuzzer target: configs from outside — YAML files (`ha2g train --config`), `--set key=value` overrides
// and the config JSON stored in model files (config_from_json) — parse and validate or fail with
// ha2g::Error; a config that passes is then sized (check_model_size) before anything would be built.
// The first byte picks the reader (YAML / JSON / override); the rest is the text.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "model/config.h"
#include "model/model_size.h"
#include "seeds.h"

namespace {
ha2g::fuzz::Seeds make_seeds() {
  const std::string yaml =
      "name: tiny\ndataset: ted_expressive\nn_layers: 2\nhidden_size: 48\nepochs: 4\nbatch_size: 16\n"
      "mean_pose: [0.0, 0.1]\nquirks:\n  face_column_shift: false\n";
  const std::string json = ha2g::config_to_json(ha2g::ModelConfig{}).dump();
  return {{"tiny.yml", std::string(1, char(0)) + yaml},
          {"flow.yml", std::string(1, char(0)) + "{name: x, n_layers: 3, mean_dir_vec: [1, 2, [3, 4]]}"},
          {"self_alias.yml", std::string(1, char(0)) + "mean_pose: &a [0.0, *a]\n"},
          {"laughs.yml", std::string(1, char(0)) + "a: &a [1, 1]\nb: &b [*a, *a]\nmean_pose: [*b, *b]\n"},
          {"deep.yml", std::string(1, char(0)) + "mean_pose: " + std::string(200, '[') + std::string(200, ']') + "\n"},
          {"config.json", std::string(1, char(1)) + json},
          {"huge_vocab.json", std::string(1, char(1)) + "{\"n_words\": 50000000, \"wordembed_dim\": 4096}"},
          {"set.txt", std::string(1, char(2)) + "hidden_size=64"},
          {"set_list.txt", std::string(1, char(2)) + "mean_dir_vec=[1, 2]"}};
}
}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    ha2g::ModelConfig cfg;
    switch (data[0] % 3) {
      case 0: cfg = ha2g::parse_model_config(text, "fuzz.yml"); break;
      case 1: {
        nlohmann::json j;
        try {
          j = nlohmann::json::parse(text);
        } catch (const nlohmann::json::exception&) {
          return 0;
        }
        cfg = ha2g::config_from_json(j, "fuzz.json");
        break;
      }
      default: ha2g::apply_config_override(cfg, text, "--set"); break;
    }
    ha2g::check_model_size(cfg, "fuzz");
    (void)ha2g::config_to_yaml(cfg);
  } catch (const ha2g::Error&) {
  }
  return 0;
}
