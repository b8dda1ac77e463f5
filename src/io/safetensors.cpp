// safetensors reader/writer with strict validation (see safetensors.h).
#include "io/safetensors.h"

#include <fcntl.h>
#include <nlohmann/json.hpp>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

constexpr uint64_t kMaxHeader = 100ull << 20;  // 100 MiB of JSON is far beyond any real model
constexpr uint64_t kMaxElements = uint64_t(1) << 40;  // per tensor (4 TiB of float32)

struct DtypeInfo {
  const char* name;
  torch::ScalarType type;
  size_t size;
};
constexpr DtypeInfo kDtypes[] = {
    {"F64", torch::kFloat64, 8}, {"F32", torch::kFloat32, 4}, {"F16", torch::kFloat16, 2},
    {"BF16", torch::kBFloat16, 2}, {"I64", torch::kInt64, 8}, {"I32", torch::kInt32, 4},
    {"I16", torch::kInt16, 2},   {"I8", torch::kInt8, 1},     {"U8", torch::kUInt8, 1},
    {"BOOL", torch::kBool, 1},
};

const DtypeInfo* find_dtype(const std::string& n) {
  for (const auto& d : kDtypes)
    if (n == d.name) return &d;
  return nullptr;
}

uint64_t read_u64le(const char* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | uint8_t(p[i]);
  return v;
}

// A fast non-cryptographic 64-bit hash (four multiply-rotate lanes over 8-byte words) for detecting damage.
struct Digest {
  uint64_t v[4] = {0x243F6A8885A308D3ull, 0x13198A2E03707344ull, 0xA4093822299F31D0ull, 0x082EFA98EC4E6C89ull};
  uint64_t total = 0;
  static uint64_t rotl(uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
  static uint64_t round(uint64_t acc, uint64_t w) { return rotl(acc ^ (w * 0x9E3779B185EBCA87ull), 31) * 0xC2B2AE3D27D4EB4Full; }
  void bytes(const void* p0, size_t n) {
    const unsigned char* p = static_cast<const unsigned char*>(p0);
    total += n;
    size_t i = 0;
    for (; i + 32 <= n; i += 32)
      for (int l = 0; l < 4; ++l) {
        uint64_t w;
        std::memcpy(&w, p + i + 8 * l, 8);
        v[l] = round(v[l], w);
      }
    uint64_t tail = 0x80;
    for (; i < n; ++i) tail = round(tail, p[i]);
    v[0] = round(v[0], tail);
  }
  void str(const std::string& s) {
    const uint64_t n = s.size();
    bytes(&n, 8);
    bytes(s.data(), s.size());
  }
  std::string hex() const {
    uint64_t h = total * 0x165667B19E3779F9ull;
    for (uint64_t x : v) h = round(h ^ x, x) + 0x27D4EB2F165667C5ull;
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
    return b;
  }
};

}  // namespace

std::string tensor_digest(const std::map<std::string, torch::Tensor>& tensors,
                          const std::map<std::string, std::string>& metadata,
                          const std::function<void(const torch::Tensor&)>& after) {
  Digest d;
  for (const auto& [k, v] : metadata)
    if (k != kDigestKey) {
      d.str(k);
      d.str(v);
    }
  for (const auto& [name, t] : tensors) {
    d.str(name);
    d.str(safetensors_dtype_name(t.scalar_type()));
    for (int64_t x : t.sizes()) d.bytes(&x, 8);
    require(t.device().is_cpu() && t.is_contiguous(), name, "digest of a tensor that is not CPU-contiguous");
    d.bytes(t.data_ptr(), size_t(t.numel()) * t.element_size());
    if (after) after(t);
  }
  return d.hex();
}

const torch::Tensor& TensorFile::at(const std::string& name) const {
  auto it = tensors.find(name);
  if (it == tensors.end()) fail(source, "missing tensor '" + name + "'");
  return it->second;
}

std::string TensorFile::meta(const std::string& key, const std::string& def) const {
  auto it = metadata.find(key);
  return it == metadata.end() ? def : it->second;
}

std::string safetensors_dtype_name(torch::ScalarType t) {
  for (const auto& d : kDtypes)
    if (d.type == t) return d.name;
  fail("safetensors", std::string("unsupported dtype ") + c10::toString(t));
}

namespace {
// `mapping` set: `bytes` is that mapping, and aligned tensors view it instead of copying.
TensorFile parse_impl(std::string_view bytes, const std::string& source, std::shared_ptr<const void> mapping) {
  TensorFile tf;
  tf.source = source;
  tf.mapping = mapping;
  tf.mapping_size = mapping ? bytes.size() : 0;
  if (bytes.size() < 8) fail(source, "not a safetensors file (shorter than its 8-byte header length)");
  uint64_t n = read_u64le(bytes.data());
  if (n < 2 || n > kMaxHeader) fail(source, "not a safetensors file (header length " + std::to_string(n) + " out of range)");
  if (n > bytes.size() - 8) fail(source, "truncated: header length " + std::to_string(n) + " exceeds file size");
  const char* data = bytes.data() + 8 + n;
  const uint64_t data_size = bytes.size() - 8 - n;

  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.substr(8, n));
  } catch (const std::exception& e) {
    fail(source, std::string("invalid JSON header: ") + e.what());
  }
  if (!header.is_object()) fail(source, "header is not a JSON object");

  struct Span {
    uint64_t b, e;
    std::string name;
  };
  std::vector<Span> spans;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const auto& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) fail(source, "__metadata__ is not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) fail(source, "__metadata__ value '" + m.key() + "' is not a string");
        tf.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + name + "'";
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") || !v.contains("data_offsets"))
      fail(source, where + ": needs dtype, shape and data_offsets");
    if (!v["dtype"].is_string()) fail(source, where + ": dtype is not a string");
    const DtypeInfo* dt = find_dtype(v["dtype"].get<std::string>());
    if (!dt) fail(source, where + ": unsupported dtype " + v["dtype"].get<std::string>());
    const auto& sh = v["shape"];
    if (!sh.is_array() || sh.size() > 16) fail(source, where + ": shape must be an array of at most 16 dims");
    std::vector<int64_t> shape;
    // The product of the non-zero dimensions is bounded even when another dimension is 0: LibTorch
    // multiplies them when it computes strides, with no overflow check.
    uint64_t nonzero = 1;
    bool empty = false;
    for (const auto& d : sh) {
      if (!d.is_number_unsigned()) fail(source, where + ": shape entries must be non-negative integers");
      uint64_t x = d.get<uint64_t>();
      if (x == 0) {
        empty = true;
      } else {
        if (x > kMaxElements || nonzero > kMaxElements / x) fail(source, where + ": shape " + sh.dump() + " is too large");
        nonzero *= x;
      }
      shape.push_back(int64_t(x));
    }
    const uint64_t numel = empty ? 0 : nonzero;
    const auto& off = v["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      fail(source, where + ": data_offsets must be two non-negative integers");
    uint64_t b = off[0].get<uint64_t>(), e = off[1].get<uint64_t>();
    if (b > e || e > data_size)
      fail(source, where + ": data_offsets [" + std::to_string(b) + ", " + std::to_string(e) +
                       "] outside the data section of " + std::to_string(data_size) + " bytes");
    if (numel * dt->size != e - b)
      fail(source, where + ": " + std::to_string(e - b) + " bytes do not match dtype " + dt->name + " and shape " +
                       shape_str(shape));
    spans.push_back({b, e, name});
    torch::Tensor t;
    if (mapping && e > b && reinterpret_cast<uintptr_t>(data + b) % dt->size == 0) {
      // The private mapping is writable (copy-on-write): in-place use never reaches the file.
      t = torch::from_blob(const_cast<char*>(data + b), shape, [mapping](void*) {},
                           torch::TensorOptions().dtype(dt->type));
    } else {
      t = torch::empty(shape, torch::TensorOptions().dtype(dt->type));
      if (e > b) std::memcpy(t.data_ptr(), data + b, e - b);
    }
    tf.tensors.emplace(name, std::move(t));
  }
  // Every non-empty span against the furthest end seen so far (not only its neighbour: an empty span
  // between two overlapping ones must not hide the overlap).
  std::sort(spans.begin(), spans.end(), [](const Span& x, const Span& y) { return x.b < y.b; });
  const Span* furthest = nullptr;
  for (const Span& sp : spans) {
    if (sp.e == sp.b) continue;
    if (furthest && sp.b < furthest->e) fail(source, "tensors '" + furthest->name + "' and '" + sp.name + "' overlap");
    if (!furthest || sp.e > furthest->e) furthest = &sp;
  }
  if (auto it = tf.metadata.find(kDigestKey); it != tf.metadata.end() &&
                                              tensor_digest(tf.tensors, tf.metadata, [&](const torch::Tensor& t) {
                                                tf.release(t);
                                              }) != it->second)
    fail(source, "content digest mismatch: the file is damaged (its tensors are not the ones that were saved)");
  return tf;
}
}  // namespace

TensorFile parse_safetensors(std::string_view bytes, const std::string& source) { return parse_impl(bytes, source, {}); }

void TensorFile::release(const torch::Tensor& t) const {
  if (!mapping || !t.defined() || t.numel() == 0) return;
  const auto base = reinterpret_cast<uintptr_t>(mapping.get());
  const auto p = reinterpret_cast<uintptr_t>(t.data_ptr());
  const uintptr_t e = p + uintptr_t(t.numel()) * t.element_size();
  if (p < base || e > base + mapping_size) return;  // not a view of the mapping
  const uintptr_t page = uintptr_t(::sysconf(_SC_PAGESIZE));
  const uintptr_t a = (p + page - 1) / page * page, z = e / page * page;  // whole pages inside the tensor only
  if (a < z) ::madvise(reinterpret_cast<void*>(a), z - a, MADV_DONTNEED);
}

TensorFile map_safetensors(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat st {};
  if (fd < 0 || ::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size < 8) {
    if (fd >= 0) ::close(fd);
    return load_safetensors(path);  // its errors (missing, a directory, too short, ...)
  }
  const size_t size = size_t(st.st_size);
  void* p = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) return load_safetensors(path);
  std::shared_ptr<const void> mapping(p, [size](const void* q) { ::munmap(const_cast<void*>(q), size); });
  return parse_impl(std::string_view(static_cast<const char*>(p), size), path, mapping);
}

TensorFile load_safetensors(const std::string& path) { return parse_safetensors(read_file(path), path); }

std::string serialize_safetensors(const std::map<std::string, torch::Tensor>& tensors,
                                  const std::map<std::string, std::string>& metadata0, bool digest) {
  std::map<std::string, std::string> metadata = metadata0;
  nlohmann::json header = nlohmann::json::object();
  std::vector<torch::Tensor> cpu;
  uint64_t offset = 0;
  for (const auto& [name, t0] : tensors) {
    if (name == "__metadata__") fail(name, "reserved tensor name");
    torch::Tensor t = t0.detach().to(torch::kCPU).contiguous();
    uint64_t nbytes = uint64_t(t.numel()) * t.element_size();
    header[name] = {{"dtype", safetensors_dtype_name(t.scalar_type())},
                    {"shape", t.sizes().vec()},
                    {"data_offsets", {offset, offset + nbytes}}};
    offset += nbytes;
    cpu.push_back(t);
  }
  if (digest) {
    std::map<std::string, torch::Tensor> by_name;
    size_t i = 0;
    for (const auto& [name, t0] : tensors) by_name[name] = cpu[i++];
    metadata[kDigestKey] = tensor_digest(by_name, metadata);
  }
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::string h = header.dump();
  while (h.size() % 8) h.push_back(' ');
  std::string out;
  out.reserve(8 + h.size() + offset);
  uint64_t n = h.size();
  for (int i = 0; i < 8; ++i) out.push_back(char((n >> (8 * i)) & 0xff));
  out += h;
  for (const auto& t : cpu) out.append(static_cast<const char*>(t.data_ptr()), size_t(t.numel()) * t.element_size());
  return out;
}

void save_safetensors(const std::string& path, const std::map<std::string, torch::Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata, bool digest) {
  write_bytes_atomic(path, serialize_safetensors(tensors, metadata, digest));
}

}  // namespace ha2g
