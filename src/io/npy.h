// NumPy .npy reader and writer (format versions 1.0–3.0, little-endian, C order) for users' numpy interop.
#pragma once
#include <torch/torch.h>

#include <string>
#include <string_view>
#include <vector>

namespace ha2g {

// The header of an .npy image: dtype string as numpy writes it ("<f4", "<U9", "|O"), shape, order and
// where the data starts. Sizes are validated (numel·itemsize is checked by the readers).
struct NpyHeader {
  std::string descr;
  std::vector<int64_t> shape;
  uint64_t numel = 1;
  bool fortran_order = false;
  size_t data_offset = 0;
};
NpyHeader parse_npy_header(std::string_view bytes, const std::string& source);

// Parses an .npy image; supports <f8 <f4 <f2 <i8 <i4 <i2 |i1 |u1 |b1, C order (Fortran order is
// transposed on load). Every size is validated. Throws ha2g::Error naming `source`.
torch::Tensor parse_npy(std::string_view bytes, const std::string& source);
torch::Tensor load_npy(const std::string& path);

std::string serialize_npy(const torch::Tensor& t);
// The header (magic, version 1.0, padded dict) of a C-order .npy of that shape and dtype: what
// serialize_npy puts before the data, for writers that stream the data after it.
std::string npy_header(const std::vector<int64_t>& shape, torch::ScalarType type);
void save_npy(const std::string& path, const torch::Tensor& t);  // atomic

}  // namespace ha2g
