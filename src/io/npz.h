// NumPy .npz archives (numpy.savez / savez_compressed: a ZIP of .npy members, stored or deflated),
// read member by member with limits; pickled object arrays are refused, never unpickled.
#pragma once
#include <torch/torch.h>

#include <string>
#include <vector>

#include "io/zip_reader.h"

namespace ha2g {

struct NpzLimits {
  uint64_t max_members = 1024;
  uint64_t max_member_bytes = uint64_t(2) << 30;  // one array (uncompressed)
};

class NpzReader {
 public:
  // Opens the archive; Error naming `path` when it is not a ZIP or is inconsistent.
  static NpzReader open(const std::string& path, const NpzLimits& limits = {});
  static NpzReader from_memory(std::string bytes, const std::string& source, const NpzLimits& limits = {});

  // Array names (member names without ".npy"), in archive order.
  const std::vector<std::string>& names() const { return names_; }
  bool has(const std::string& name) const;
  // The array `name` (numeric dtypes of io/npy.h). Error "<source>: '<name>': …" when it is missing,
  // truncated, pickled (dtype object) or of an unsupported dtype.
  torch::Tensor array(const std::string& name) const;
  // A string array's first element (numpy '<U' or '|S', e.g. BEAT2's `gender`), "" when absent.
  std::string text(const std::string& name) const;
  const std::string& source() const { return zip_.source(); }

 private:
  NpzReader(ZipReader zip, const NpzLimits& limits);
  std::string member_bytes(const std::string& name) const;
  ZipReader zip_;
  NpzLimits limits_;
  std::vector<std::string> names_;
};

}  // namespace ha2g
