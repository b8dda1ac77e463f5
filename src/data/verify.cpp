// Whole-dataset verification (see verify.h).
#include "data/verify.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "common/error.h"
#include "common/progress.h"
#include "data/lmdb_check.h"
#include "data/store.h"

namespace ha2g::data {
namespace fs = std::filesystem;

std::string VerifyReport::line() const {
  char b[256];
  std::snprintf(b, sizeof b, "dataset verify: %s: %lld records (train %lld, val %lld, test %lld), %.1f MB, %llu pages in %.1f s: %s",
                dir.c_str(), (long long)(records[0] + records[1] + records[2]), (long long)records[0], (long long)records[1],
                (long long)records[2], double(bytes) / 1e6, (unsigned long long)pages, seconds,
                ok() ? "OK" : (std::to_string(bad) + " bad record(s)").c_str());
  return b;
}

VerifyReport verify_dataset(const std::string& dir, bool progress, size_t max_problems) {
  const auto t0 = std::chrono::steady_clock::now();
  VerifyReport rep;
  rep.dir = dir;
  const LmdbFileInfo lf = check_lmdb_file((fs::path(dir) / "data.mdb").string());
  rep.bytes = lf.file_bytes;
  rep.pages = lf.pages_checked;
  auto ds = Dataset::open(dir);  // metadata, split sizes
  const DatasetMeta& m = ds->meta();
  const WindowGeometry& g = m.geometry;
  auto problem = [&](const std::string& s) {
    if (rep.problems.size() < max_problems) rep.problems.push_back(s);
  };
  int64_t total = 0;
  for (int sp = 0; sp < kNumSplits; ++sp) total += ds->size(sp);
  Progress bar("verify", total, progress);
  for (int sp = 0; sp < kNumSplits; ++sp) {
    for (int64_t i = 0; i < ds->size(sp); ++i) {
      try {
        WindowRecord r = ds->record(sp, i);  // structure, shapes, finiteness, index ranges
        // The stored slots must be the ones the record's own words give with the dataset vocabulary.
        torch::Tensor expect = window_word_slots(r, g, m.words);
        if (!torch::equal(expect, r.word_slots))
          throw Error(dir + " (" + kSplitNames[sp] + " record " + std::to_string(i) + ")",
                      "word slots do not match the record's words");
        if (r.clip.empty() || r.vid.empty())
          throw Error(dir + " (" + kSplitNames[sp] + " record " + std::to_string(i) + ")", "record without clip or video name");
      } catch (const Error& e) {
        ++rep.bad;
        problem(e.what());
      }
      ++rep.records[sp];
      bar.step();
    }
  }
  bar.finish();
  if (lf.entries.count("meta") && lf.entries.at("meta") != 1) problem(dir + ": the metadata table holds more than one record");
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace ha2g::data
