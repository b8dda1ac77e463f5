// .npz reader on the ZIP reader and the .npy parser (see npz.h).
#include "io/npz.h"

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "common/error.h"
#include "io/npy.h"

namespace ha2g {
namespace {

ZipLimits zip_limits(const NpzLimits& l) {
  ZipLimits z;
  z.max_entries = l.max_members;
  z.max_entry_bytes = l.max_member_bytes;
  return z;
}

std::string array_name(const std::string& member) {
  if (member.size() > 4 && member.compare(member.size() - 4, 4, ".npy") == 0) return member.substr(0, member.size() - 4);
  return member;
}

}  // namespace

NpzReader::NpzReader(ZipReader zip, const NpzLimits& limits) : zip_(std::move(zip)), limits_(limits) {
  for (const auto& e : zip_.entries()) {
    if (e.name.empty() || e.name.back() == '/') continue;  // folders
    names_.push_back(array_name(e.name));
  }
}

NpzReader NpzReader::open(const std::string& path, const NpzLimits& limits) {
  return NpzReader(ZipReader::open(path, zip_limits(limits)), limits);
}

NpzReader NpzReader::from_memory(std::string bytes, const std::string& source, const NpzLimits& limits) {
  return NpzReader(ZipReader::from_memory(std::move(bytes), source, zip_limits(limits)), limits);
}

bool NpzReader::has(const std::string& name) const { return zip_.find(name + ".npy") || zip_.find(name); }

std::string NpzReader::member_bytes(const std::string& name) const {
  const ZipEntry* e = zip_.find(name + ".npy");
  if (!e) e = zip_.find(name);
  if (!e) {
    std::string list;
    for (const auto& n : names_) list += (list.empty() ? "" : ", ") + n;
    fail(source(), "no array '" + name + "' (it has: " + (list.empty() ? "nothing" : list) + ")");
  }
  return zip_.read(*e, limits_.max_member_bytes);
}

torch::Tensor NpzReader::array(const std::string& name) const {
  const std::string b = member_bytes(name);
  const std::string where = source() + ": '" + name + "'";
  const NpyHeader h = parse_npy_header(b, where);
  // numpy writes index tables (SMPL-X's kintree_table) as unsigned ints, which LibTorch 1.13 lacks: widen.
  size_t width = h.descr == "<u2" ? 2 : h.descr == "<u4" ? 4 : h.descr == "<u8" ? 8 : 0;
  if (width == 0) return parse_npy(b, where);
  require(b.size() - h.data_offset >= h.numel * width, where, "truncated npy data");
  std::vector<int64_t> store = h.shape;
  if (h.fortran_order) std::reverse(store.begin(), store.end());
  torch::Tensor t = torch::empty(store, torch::kInt64);
  int64_t* out = t.data_ptr<int64_t>();
  const unsigned char* p = reinterpret_cast<const unsigned char*>(b.data() + h.data_offset);
  for (uint64_t i = 0; i < h.numel; ++i) {
    uint64_t v = 0;
    for (size_t k = 0; k < width; ++k) v |= uint64_t(p[i * width + k]) << (8 * k);
    require(v <= uint64_t(INT64_MAX), where, "unsigned value too large");
    out[i] = int64_t(v);
  }
  if (h.fortran_order && h.shape.size() > 1) {
    std::vector<int64_t> perm;
    for (int64_t i = int64_t(h.shape.size()) - 1; i >= 0; --i) perm.push_back(i);
    t = t.permute(perm).contiguous();
  }
  return t;
}

std::string NpzReader::text(const std::string& name) const {
  if (!has(name)) return "";
  const std::string b = member_bytes(name);
  const std::string where = source() + ": '" + name + "'";
  const NpyHeader h = parse_npy_header(b, where);
  if (h.descr.size() < 3 || (h.descr[0] != '<' && h.descr[0] != '|' && h.descr[0] != '>'))
    fail(where, "expected a string array, got dtype '" + h.descr + "'");
  const char kind = h.descr[1];
  require(kind == 'U' || kind == 'S', where, "expected a string array, got dtype '" + h.descr + "'");
  size_t chars = 0;
  for (size_t i = 2; i < h.descr.size(); ++i) {
    require(h.descr[i] >= '0' && h.descr[i] <= '9' && chars < 100000, where, "bad string dtype '" + h.descr + "'");
    chars = chars * 10 + size_t(h.descr[i] - '0');
  }
  if (h.numel == 0) return "";
  const size_t unit = kind == 'U' ? 4 : 1;
  require(b.size() >= h.data_offset + chars * unit, where, "truncated string data");
  std::string out;
  for (size_t i = 0; i < chars; ++i) {
    uint32_t c = 0;
    if (unit == 4) {
      // UTF-32, little-endian ('<U') unless '>U'.
      const unsigned char* p = reinterpret_cast<const unsigned char*>(b.data() + h.data_offset + 4 * i);
      c = h.descr[0] == '>' ? (uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3])
                            : (uint32_t(p[3]) << 24 | uint32_t(p[2]) << 16 | uint32_t(p[1]) << 8 | p[0]);
    } else {
      c = static_cast<unsigned char>(b[h.data_offset + i]);
    }
    if (c == 0) break;  // numpy pads with NULs
    // Metadata strings only: keep printable ASCII, replace anything else.
    out.push_back(c >= 32 && c < 127 ? char(c) : '?');
  }
  return out;
}

}  // namespace ha2g
