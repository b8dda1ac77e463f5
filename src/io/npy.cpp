// .npy reader/writer (see npy.h).
#include "io/npy.h"

#include <cstring>
#include <limits>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

struct NpyType {
  const char* descr;
  torch::ScalarType type;
  size_t size;
};
constexpr NpyType kTypes[] = {{"<f8", torch::kFloat64, 8}, {"<f4", torch::kFloat32, 4}, {"<f2", torch::kFloat16, 2},
                              {"<i8", torch::kInt64, 8},   {"<i4", torch::kInt32, 4},   {"<i2", torch::kInt16, 2},
                              {"|i1", torch::kInt8, 1},    {"|u1", torch::kUInt8, 1},   {"|b1", torch::kBool, 1}};

// Value of `'key': ...` in the header dict (the text up to the next top-level comma or brace).
std::string dict_value(const std::string& h, const std::string& key, const std::string& src) {
  auto p = h.find("'" + key + "'");
  if (p == std::string::npos) fail(src, "npy header lacks '" + key + "'");
  p = h.find(':', p);
  if (p == std::string::npos) fail(src, "malformed npy header");
  ++p;
  while (p < h.size() && h[p] == ' ') ++p;
  size_t e = p;
  if (p < h.size() && h[p] == '(') {
    e = h.find(')', p);
    if (e == std::string::npos) fail(src, "malformed npy shape");
    return h.substr(p, e - p + 1);
  }
  while (e < h.size() && h[e] != ',' && h[e] != '}') ++e;
  std::string v = h.substr(p, e - p);
  while (!v.empty() && v.back() == ' ') v.pop_back();
  return v;
}

}  // namespace

NpyHeader parse_npy_header(std::string_view b, const std::string& src) {
  if (b.size() < 10 || std::memcmp(b.data(), "\x93NUMPY", 6) != 0) fail(src, "not an .npy file (bad magic)");
  int major = uint8_t(b[6]);
  size_t hlen, hstart;
  if (major == 1) {
    hlen = uint8_t(b[8]) | (size_t(uint8_t(b[9])) << 8);
    hstart = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) fail(src, "truncated .npy header");
    hlen = uint8_t(b[8]) | (size_t(uint8_t(b[9])) << 8) | (size_t(uint8_t(b[10])) << 16) | (size_t(uint8_t(b[11])) << 24);
    hstart = 12;
  } else {
    fail(src, "unsupported .npy version " + std::to_string(major));
  }
  if (hlen > (1u << 20) || hstart + hlen > b.size()) fail(src, "truncated or oversized .npy header");
  std::string h(b.substr(hstart, hlen));
  NpyHeader out;
  std::string descr = dict_value(h, "descr", src);
  std::string fortran = dict_value(h, "fortran_order", src);
  std::string shape_s = dict_value(h, "shape", src);
  if (descr.size() < 2) fail(src, "bad npy descr");
  descr = descr.substr(1, descr.size() - 2);  // strip quotes
  if (descr == "<u1" || descr == "|i1" || descr == "<i1") descr = descr == "<u1" ? "|u1" : "|i1";
  if (descr == "<b1") descr = "|b1";
  out.descr = descr;
  if (shape_s.size() < 2 || shape_s.front() != '(' || shape_s.back() != ')') fail(src, "bad npy shape");
  uint64_t nonzero = 1;
  bool empty = false;
  std::string inner = shape_s.substr(1, shape_s.size() - 2);
  size_t p = 0;
  while (p < inner.size()) {
    while (p < inner.size() && (inner[p] == ' ' || inner[p] == ',')) ++p;
    if (p >= inner.size()) break;
    size_t e = p;
    while (e < inner.size() && inner[e] >= '0' && inner[e] <= '9') ++e;
    if (e == p || e - p > 15) fail(src, "bad npy shape '" + shape_s + "'");
    uint64_t d = std::stoull(inner.substr(p, e - p));
    // Bounded even after a 0 dimension: LibTorch multiplies the others when computing strides.
    if (d != 0) {
      if (nonzero > (uint64_t(1) << 40) / d) fail(src, "npy array too large (shape " + shape_s + ")");
      nonzero *= d;
    } else {
      empty = true;
    }
    out.shape.push_back(int64_t(d));
    p = e;
    if (out.shape.size() > 16) fail(src, "too many npy dims");
  }
  out.numel = empty ? 0 : nonzero;
  out.fortran_order = fortran.find("True") != std::string::npos;
  out.data_offset = hstart + hlen;
  return out;
}

torch::Tensor parse_npy(std::string_view b, const std::string& src) {
  const NpyHeader hd = parse_npy_header(b, src);
  const std::string& descr = hd.descr;
  if (descr == "|O" || descr == "<O" || descr == "O")
    fail(src, "holds pickled Python objects (dtype object); only numeric arrays are read, nothing is unpickled");
  const NpyType* nt = nullptr;
  for (const auto& t : kTypes)
    if (descr == t.descr) nt = &t;
  if (!nt) fail(src, "unsupported npy dtype '" + descr + "' (need little-endian float/int/bool)");
  const std::vector<int64_t>& shape = hd.shape;
  const uint64_t numel = hd.numel;
  const size_t off = hd.data_offset;
  if (uint64_t(b.size() - off) < numel * nt->size)
    fail(src, "truncated npy data: need " + std::to_string(numel * nt->size) + " bytes, have " + std::to_string(b.size() - off));
  const bool f = hd.fortran_order;
  std::vector<int64_t> store = shape;
  if (f) std::reverse(store.begin(), store.end());
  torch::Tensor t = torch::empty(store, torch::TensorOptions().dtype(nt->type));
  if (numel) std::memcpy(t.data_ptr(), b.data() + off, numel * nt->size);
  if (f && shape.size() > 1) {
    std::vector<int64_t> perm;
    for (int64_t i = int64_t(shape.size()) - 1; i >= 0; --i) perm.push_back(i);
    t = t.permute(perm).contiguous();
  }
  return t;
}

torch::Tensor load_npy(const std::string& path) { return parse_npy(read_file(path), path); }

std::string npy_header(const std::vector<int64_t>& sizes, torch::ScalarType type) {
  const NpyType* nt = nullptr;
  for (const auto& x : kTypes)
    if (x.type == type) nt = &x;
  if (!nt) fail("npy", std::string("unsupported dtype ") + c10::toString(type));
  const size_t dim = sizes.size();
  std::string shape = "(";
  for (size_t i = 0; i < dim; ++i) shape += std::to_string(sizes[i]) + (dim == 1 || i + 1 < dim ? ", " : "");
  shape += ")";
  std::string h = std::string("{'descr': '") + nt->descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  while ((10 + h.size() + 1) % 64) h.push_back(' ');
  h.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(char(h.size() & 0xff));
  out.push_back(char(h.size() >> 8));
  out += h;
  return out;
}

namespace {
std::string npy_header(const torch::Tensor& t) { return ha2g::npy_header(t.sizes().vec(), t.scalar_type()); }
}  // namespace

std::string serialize_npy(const torch::Tensor& t0) {
  const torch::Tensor t = t0.detach().to(torch::kCPU).contiguous();
  std::string out = npy_header(t);
  out.append(static_cast<const char*>(t.data_ptr()), size_t(t.numel()) * t.element_size());
  return out;
}

void save_npy(const std::string& path, const torch::Tensor& t0) {
  // Written from the tensor's memory (no image of the file in memory: an hour of keypoints is 28 MB).
  const torch::Tensor t = t0.detach().to(torch::kCPU).contiguous();
  const std::string h = npy_header(t);
  write_file_atomic(path, [&](std::ostream& os) {
    os.write(h.data(), std::streamsize(h.size()));
    os.write(static_cast<const char*>(t.data_ptr()), std::streamsize(size_t(t.numel()) * t.element_size()));
  });
}

}  // namespace ha2g
