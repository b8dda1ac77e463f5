// Builders of valid and hostile inputs for the fuzz targets' seeds and the crafted-file regression tests
// (tests/test_parsers.cpp, tests/test_hostile.cpp): a protocol-2 pickle writer, ZIP archives (libzip, or by
// hand where the point is a structure libzip would not write), torch.save-style checkpoints and the
// published HA2G checkpoint layout. Everything is generated; no file is copied from anywhere.
#pragma once
#include <zip.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ha2g::craft {

// Minimal pickle writer (the opcodes torch.save uses).
struct Pickle {
  std::string b = std::string("\x80\x02", 2);
  Pickle& op(char c) { b.push_back(c); return *this; }
  Pickle& raw(std::string_view s) { b.append(s); return *this; }
  Pickle& u32(uint32_t v) { for (int k = 0; k < 4; ++k) b.push_back(char((v >> (8 * k)) & 0xff)); return *this; }
  Pickle& str(std::string_view s) { op('X').u32(uint32_t(s.size())); return raw(s); }
  Pickle& bytes(std::string_view s) { op('B').u32(uint32_t(s.size())); return raw(s); }
  Pickle& i(int64_t v) {
    if (v >= 0 && v < 256) return op('K').op(char(v));
    if (v >= INT32_MIN && v <= INT32_MAX) return op('J').u32(uint32_t(int32_t(v)));
    op('\x8a').op(8);
    for (int k = 0; k < 8; ++k) b.push_back(char((uint64_t(v) >> (8 * k)) & 0xff));
    return *this;
  }
  Pickle& f(double v) {
    uint64_t u;
    std::memcpy(&u, &v, 8);
    op('G');
    for (int k = 7; k >= 0; --k) b.push_back(char((u >> (8 * k)) & 0xff));
    return *this;
  }
  Pickle& glob(std::string_view m, std::string_view n) { return op('c').raw(m).op('\n').raw(n).op('\n'); }
  Pickle& mark() { return op('('); }
  Pickle& tuple() { return op('t'); }
  Pickle& put(uint32_t k) { return k < 256 ? op('q').op(char(k)) : op('r').u32(k); }
  Pickle& get(uint32_t k) { return k < 256 ? op('h').op(char(k)) : op('j').u32(k); }
  std::string done() const { return b + "."; }
};

using Files = std::vector<std::pair<std::string, std::string>>;

// A ZIP archive built in memory with libzip (stored or deflated entries).
inline std::string make_zip(const Files& files, bool deflate = false) {
  zip_error_t er;
  zip_error_init(&er);
  zip_source_t* src = zip_source_buffer_create(nullptr, 0, 0, &er);
  zip_source_keep(src);
  zip_t* z = zip_open_from_source(src, ZIP_TRUNCATE, &er);
  for (const auto& [name, data] : files) {
    zip_source_t* s = zip_source_buffer(z, data.data(), data.size(), 0);
    zip_int64_t idx = zip_file_add(z, name.c_str(), s, ZIP_FL_OVERWRITE);
    zip_set_file_compression(z, zip_uint64_t(idx), deflate ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0);
  }
  zip_close(z);
  std::string out;
  if (zip_source_open(src) == 0) {
    char buf[4096];
    zip_int64_t n;
    while ((n = zip_source_read(src, buf, sizeof buf)) > 0) out.append(buf, size_t(n));
    zip_source_close(src);
  }
  zip_source_free(src);
  zip_error_fini(&er);
  return out;
}

// A ZIP written by hand: entries whose local headers sit at given offsets with given declared sizes, so
// tests can build what no archiver writes (overlapping or reordered entries, lying sizes).
// CRC-32 (ZIP's polynomial), for stored entries whose data must read back intact.
inline uint32_t crc32(std::string_view s) {
  uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

struct RawEntry {
  std::string name;
  uint16_t method = 0;      // 0 stored, 8 deflate
  std::string data;         // the bytes after the local header (compressed form for deflate)
  uint64_t usize = 0;       // declared uncompressed size (stored: data.size() when 0)
  uint32_t crc = 0;         // stored entries: computed when 0
  int64_t local_at = -1;    // -1: appended; else the offset of an already written local header (overlap)
};

inline void put16(std::string& s, uint32_t v) { s.push_back(char(v & 0xff)); s.push_back(char((v >> 8) & 0xff)); }
inline void put32(std::string& s, uint32_t v) { for (int k = 0; k < 4; ++k) s.push_back(char((v >> (8 * k)) & 0xff)); }

// `order`: the central-directory order (indices into entries); empty = as given.
inline std::string raw_zip(std::vector<RawEntry> entries, std::vector<size_t> order = {}) {
  std::string out;
  std::vector<uint32_t> offsets(entries.size());
  for (size_t i = 0; i < entries.size(); ++i) {
    RawEntry& e = entries[i];
    if (e.method == 0 && e.usize == 0) e.usize = e.data.size();
    if (e.method == 0 && e.crc == 0) e.crc = crc32(e.data);
    if (e.local_at >= 0) {
      offsets[i] = uint32_t(e.local_at);
      continue;
    }
    offsets[i] = uint32_t(out.size());
    put32(out, 0x04034b50);
    put16(out, 20); put16(out, 0); put16(out, e.method); put16(out, 0); put16(out, 0x21);
    put32(out, e.crc); put32(out, uint32_t(e.data.size())); put32(out, uint32_t(e.usize));
    put16(out, uint32_t(e.name.size())); put16(out, 0);
    out += e.name;
    out += e.data;
  }
  if (order.empty())
    for (size_t i = 0; i < entries.size(); ++i) order.push_back(i);
  const uint32_t cd = uint32_t(out.size());
  for (size_t i : order) {
    const RawEntry& e = entries[i];
    put32(out, 0x02014b50);
    put16(out, 20); put16(out, 20); put16(out, 0); put16(out, e.method); put16(out, 0); put16(out, 0x21);
    put32(out, e.crc); put32(out, uint32_t(e.data.size())); put32(out, uint32_t(e.usize));
    put16(out, uint32_t(e.name.size())); put16(out, 0); put16(out, 0); put16(out, 0); put16(out, 0); put32(out, 0);
    put32(out, offsets[i]);
    out += e.name;
  }
  const uint32_t cd_size = uint32_t(out.size()) - cd;
  put32(out, 0x06054b50);
  put16(out, 0); put16(out, 0); put16(out, uint32_t(order.size())); put16(out, uint32_t(order.size()));
  put32(out, cd_size); put32(out, cd); put16(out, 0);
  return out;
}

// torch.save archive: <prefix>/data.pkl, <prefix>/data/<key> storages, <prefix>/version.
inline std::string torch_zip(const std::string& pickle, const Files& storages = {}, const std::string& prefix = "archive") {
  Files f{{prefix + "/data.pkl", pickle}};
  for (const auto& [k, d] : storages) f.push_back({prefix + "/data/" + k, d});
  f.push_back({prefix + "/version", "3\n"});
  return make_zip(f);
}

// _rebuild_tensor_v2(pid('storage', <type>, key, 'cpu', numel), offset, size, stride, False, OrderedDict()).
inline void tensor(Pickle& p, const std::string& key, int64_t numel, int64_t offset, const std::vector<int64_t>& size,
                   const std::vector<int64_t>& stride, const char* storage_type = "FloatStorage") {
  p.glob("torch._utils", "_rebuild_tensor_v2");
  p.mark().mark().str("storage").glob("torch", storage_type).str(key).str("cpu").i(numel).tuple().op('Q');
  p.i(offset).mark();
  for (int64_t s : size) p.i(s);
  p.tuple().mark();
  for (int64_t s : stride) p.i(s);
  p.tuple().op('\x89').glob("collections", "OrderedDict").op(')').op('R').tuple().op('R');
}

// The pickle of t_k = (t_{k-1}, t_{k-1}), t_0 = 1, all memoised: 8 bytes per level, 2^levels leaves. Leaves
// the stack as it was: t_k is reachable through the memo only (index k).
inline void doubling_tuple(Pickle& p, int levels) {
  p.i(1).put(0).op('0');
  for (int k = 1; k <= levels; ++k) p.get(uint32_t(k - 1)).get(uint32_t(k - 1)).op('\x86').put(uint32_t(k)).op('0');
}

// A published-style HA2G checkpoint pickle: {'args': Namespace(...), 'epoch', 'pose_dim', 'lang_model':
// Vocab, 'speaker_model': Vocab, 'gen_dict_1': OrderedDict of one tensor}; `extra_args` is written inside
// the Namespace's attribute dict (already-serialized key/value pickle ops).
inline std::string published_pickle(int64_t n_words = 6, const std::string& extra_args = "", int64_t pose_dim = 126) {
  Pickle p;
  p.op('}').mark();
  p.str("args").glob("argparse", "Namespace").op(')').op('\x81').op('}').mark();
  p.str("hidden_size").i(8).str("n_layers").i(1);
  p.raw(extra_args);
  p.op('u').op('b');
  p.str("epoch").i(3).str("pose_dim").i(pose_dim);
  p.str("lang_model").glob("model.vocab", "Vocab").op(')').op('\x81').op('}').mark();
  p.str("name").str("words").str("n_words").i(n_words).str("word2index").op('}').mark();
  for (int64_t w = 4; w < n_words && w < 64; ++w) p.str("w" + std::to_string(w)).i(w);
  p.op('u').op('u').op('b');
  p.str("gen_dict_1").glob("collections", "OrderedDict").op(')').op('R').mark();
  p.str("out.0.weight");
  tensor(p, "0", 8, 0, {2, 4}, {4, 1});
  p.op('u');
  p.op('u');
  return p.done();
}

inline std::string published_checkpoint(int64_t n_words = 6, const std::string& extra_args = "") {
  return torch_zip(published_pickle(n_words, extra_args), {{"0", std::string(32, '\0')}});
}

}  // namespace ha2g::craft
