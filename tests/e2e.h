// Helpers of the end-to-end suites: a synthetic corpus built into a dataset, the ha2g executable, file text.
#pragma once
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>

#include "data/build.h"
#include "data/synth.h"
#include "testing.h"

namespace ha2g::test {

// Synthesizes `minutes` of speech by `speakers` speakers (7 s clips, corpus seed `seed`) into root/clips
// and builds root/dataset from them; returns the dataset folder. Throws what synthesis or the build throws.
inline std::string synth_dataset(const std::string& root, double minutes, int speakers, uint64_t seed) {
  data::SynthOptions so;
  so.minutes = minutes;
  so.speakers = speakers;
  so.seed = seed;
  so.clip_seconds = 7;
  so.progress = false;
  data::synth_corpus(root + "/clips", so);
  data::BuildOptions bo;
  bo.progress = false;
  data::build_dataset(root + "/clips", root + "/dataset", bo);
  return root + "/dataset";
}

inline std::string ha2g_exe() { return binary_dir() + "/ha2g"; }

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace ha2g::test
