// The speech-recognition options shared by `transcribe`, `generate` and `dataset build`.
#pragma once
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "asr/options.h"

namespace ha2g::cli {

struct AsrArgs {
  std::string config;             // YAML file of asr settings
  std::vector<std::string> sets;  // key=value overrides
};

inline void add_asr_options(CLI::App& app, AsrArgs& a) {
  app.add_option("--asr-config", a.config, "YAML file of speech-recognition settings (see configs/asr.yml)");
  app.add_option("--asr-set", a.sets,
                 "override one speech-recognition setting, e.g. --asr-set max_chunk_s=15 (repeatable; "
                 "`ha2g transcribe --help` lists them)");
}

// Defaults, then the file, then the overrides; `threads` > 0 caps the decoders.
inline asr::AsrOptions asr_options_from(const AsrArgs& a, int threads) {
  asr::AsrOptions o = a.config.empty() ? asr::AsrOptions{} : asr::load_asr_options(a.config);
  if (threads > 0) o.threads = threads;
  for (const auto& kv : a.sets) asr::apply_asr_override(o, kv, "--asr-set");
  o.validate("--asr-set");
  return o;
}

}  // namespace ha2g::cli
