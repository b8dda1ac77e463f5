// `ha2g dataset verify`: every record of a dataset read and checked, so a dataset folder from a stranger can
// be trusted (its LMDB structure, metadata, tensor sizes, values and vocabulary indices) before training.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace ha2g::data {

struct VerifyReport {
  std::string dir;
  int64_t records[3] = {0, 0, 0};  // checked per split (train, val, test)
  int64_t bad = 0;                 // records that failed
  std::vector<std::string> problems;  // the first problems, one line each
  uint64_t bytes = 0;              // data.mdb size
  uint64_t pages = 0;              // LMDB pages checked
  double seconds = 0;
  bool ok() const { return bad == 0 && problems.empty(); }
  std::string line() const;        // the summary line
};

// Opens `dir` (LMDB structure and metadata checked: Error when that fails), then reads every record of
// every split and checks it against the metadata: shapes and dtypes, finite values, word slots inside the
// vocabulary and equal to what the record's words give, speaker inside the speaker list, frame and time
// ranges. Problems are collected (up to `max_problems` lines), not thrown.
VerifyReport verify_dataset(const std::string& dir, bool progress = true, size_t max_problems = 20);

}  // namespace ha2g::data
