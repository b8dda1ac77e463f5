// ZIP reading with libzip (see zip_reader.h): every declared size is checked before anything is allocated.
#include "io/zip_reader.h"

#include <zip.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <functional>
#include <unordered_map>

#include "common/error.h"

namespace ha2g {

struct ZipReader::Impl {
  std::string source;
  std::string path;    // the file (open), empty for from_memory
  std::string memory;  // backing bytes for from_memory (must outlive the archive)
  zip_t* za = nullptr;
  uint64_t archive_size = 0;
  ZipLimits limits;
  std::vector<ZipEntry> entries;
  std::unordered_map<std::string, size_t> by_name;
  ~Impl() {
    if (za) zip_discard(za);
  }
};

namespace {

std::string zip_error_text(int code) {
  zip_error_t e;
  zip_error_init_with_code(&e, code);
  std::string s = zip_error_strerror(&e);
  zip_error_fini(&e);
  return s;
}

[[noreturn]] void open_failed(const std::string& source, int code) {
  switch (code) {
    case ZIP_ER_NOZIP: fail(source, "not a ZIP archive (no central directory; truncated or another format)");
    case ZIP_ER_INCONS: fail(source, "inconsistent or truncated ZIP archive");
    case ZIP_ER_NOENT: fail(source, "no such file");
    case ZIP_ER_OPEN: fail(source, "cannot open file");
    case ZIP_ER_READ: fail(source, "read error");
    case ZIP_ER_MEMORY: fail(source, "out of memory while opening the ZIP archive");
    default: fail(source, "cannot open ZIP archive: " + zip_error_text(code));
  }
}

// Exactly `n` bytes at `off` of the archive (Error when they are not there).
using ReadAt = std::function<std::string(uint64_t off, uint64_t n)>;

uint64_t le(const std::string& b, size_t off, int n) {
  uint64_t v = 0;
  for (int k = n - 1; k >= 0; --k) v = (v << 8) | uint8_t(b[off + size_t(k)]);
  return v;
}

struct CdEntry {
  std::string name;
  uint64_t local = 0, csize = 0;
  uint16_t flags = 0;
};

// The central directory as written (end record, ZIP64 end record, entries with their ZIP64 extra fields).
std::vector<CdEntry> read_central_directory(const ReadAt& at, uint64_t size, const std::string& src, uint64_t* cd_start) {
  // The end record is the last signature whose comment reaches exactly the end of the file.
  const uint64_t tail = std::min<uint64_t>(size, 22 + 65535);
  const std::string t = at(size - tail, tail);
  int64_t eocd = -1;
  for (int64_t p = int64_t(tail) - 22; p >= 0; --p)
    if (le(t, size_t(p), 4) == 0x06054b50 && uint64_t(p) + 22 + le(t, size_t(p) + 20, 2) == tail) {
      eocd = p;
      break;
    }
  if (eocd < 0) fail(src, "no ZIP end-of-central-directory record");
  const uint64_t eocd_abs = size - tail + uint64_t(eocd);
  uint64_t count = le(t, size_t(eocd) + 10, 2), cd_size = le(t, size_t(eocd) + 12, 4), cd_off = le(t, size_t(eocd) + 16, 4);
  if (le(t, size_t(eocd) + 4, 2) != 0 || le(t, size_t(eocd) + 6, 2) != 0) fail(src, "multi-disk ZIP archives are not supported");
  if (count == 0xFFFF || cd_size == 0xFFFFFFFF || cd_off == 0xFFFFFFFF) {
    if (eocd_abs < 20) fail(src, "ZIP64 archive without its locator");
    const std::string loc = at(eocd_abs - 20, 20);
    if (le(loc, 0, 4) != 0x07064b50) fail(src, "ZIP64 archive without its locator");
    const uint64_t z = le(loc, 8, 8);
    if (z > size || size - z < 56) fail(src, "ZIP64 end record outside the file");
    const std::string r = at(z, 56);
    if (le(r, 0, 4) != 0x06064b50) fail(src, "bad ZIP64 end record");
    count = le(r, 32, 8);
    cd_size = le(r, 40, 8);
    cd_off = le(r, 48, 8);
  }
  if (cd_off > size || cd_size > size - cd_off) fail(src, "ZIP central directory outside the file");
  if (count > cd_size / 46) fail(src, "ZIP central directory too small for its " + std::to_string(count) + " entries");
  const std::string cd = at(cd_off, cd_size);
  std::vector<CdEntry> out;
  out.reserve(size_t(count));
  size_t p = 0;
  for (uint64_t i = 0; i < count; ++i) {
    if (cd.size() - p < 46 || le(cd, p, 4) != 0x02014b50) fail(src, "malformed ZIP central directory entry " + std::to_string(i));
    CdEntry e;
    e.flags = uint16_t(le(cd, p + 8, 2));
    e.csize = le(cd, p + 20, 4);
    uint64_t usize = le(cd, p + 24, 4);
    const size_t nlen = size_t(le(cd, p + 28, 2)), xlen = size_t(le(cd, p + 30, 2)), clen = size_t(le(cd, p + 32, 2));
    e.local = le(cd, p + 42, 4);
    if (cd.size() - p - 46 < nlen + xlen + clen) fail(src, "malformed ZIP central directory entry " + std::to_string(i));
    e.name = cd.substr(p + 46, nlen);
    // ZIP64 extra field: the 64-bit values of exactly the fields saturated above, in this order.
    for (size_t x = p + 46 + nlen, xe = x + xlen; x + 4 <= xe;) {
      const uint64_t id = le(cd, x, 2), n = le(cd, x + 2, 2);
      if (x + 4 + n > xe) break;
      if (id == 0x0001) {
        size_t q = x + 4, qe = q + size_t(n);
        auto take = [&](uint64_t& field, uint64_t sat) {
          if (field != sat) return;
          if (q + 8 > qe) fail(src, "truncated ZIP64 extra field of '" + e.name + "'");
          field = le(cd, q, 8);
          q += 8;
        };
        take(usize, 0xFFFFFFFF);
        take(e.csize, 0xFFFFFFFF);
        take(e.local, 0xFFFFFFFF);
      }
      x += 4 + size_t(n);
    }
    p += 46 + nlen + xlen + clen;
    out.push_back(std::move(e));
  }
  *cd_start = cd_off;
  return out;
}

// Every entry's local header matches its central-directory entry; the entries' spans (local header to
// the end of the data) lie before the central directory, in order and without overlapping.
void check_layout(const ReadAt& at, uint64_t size, const std::string& src, const std::vector<ZipEntry>& entries) {
  uint64_t cd_start = 0;
  const std::vector<CdEntry> cd = read_central_directory(at, size, src, &cd_start);
  if (cd.size() != entries.size()) fail(src, "ZIP central directory and end record disagree on the entry count");
  uint64_t prev_end = 0;
  std::string prev;
  for (size_t i = 0; i < cd.size(); ++i) {
    const CdEntry& e = cd[i];
    const std::string where = src + ": " + e.name;
    if (e.name != entries[i].name) fail(src, "inconsistent ZIP central directory (entry " + std::to_string(i) + ")");
    if (e.local > cd_start || cd_start - e.local < 30) fail(where, "local header outside the archive's data");
    const std::string h = at(e.local, 30);
    if (le(h, 0, 4) != 0x04034b50) fail(where, "no local header where the central directory points");
    const uint64_t nlen = le(h, 26, 2), xlen = le(h, 28, 2);
    if (cd_start - e.local - 30 < nlen + xlen) fail(where, "local header runs into the central directory");
    if (at(e.local + 30, nlen) != e.name) fail(where, "local header names another file");
    const uint64_t data = e.local + 30 + nlen + xlen;
    if (e.csize > cd_start - data) fail(where, "entry data runs into the central directory");
    uint64_t end = data + e.csize;
    if (e.flags & 0x08) end += std::min<uint64_t>(cd_start - end, 12);  // data descriptor (its CRC + sizes)
    if (i > 0 && e.local < prev_end)
      fail(where, "starts inside the data of '" + prev + "' or before it (overlapping or out-of-order ZIP entries)");
    prev_end = end;
    prev = e.name;
  }
}

}  // namespace

ZipReader::ZipReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {
  Impl& m = *impl_;
  zip_int64_t n = zip_get_num_entries(m.za, 0);
  if (n < 0) fail(m.source, "cannot count ZIP entries");
  if (uint64_t(n) > m.limits.max_entries)
    fail(m.source, "ZIP archive has " + std::to_string(n) + " entries (limit " + std::to_string(m.limits.max_entries) + ")");
  m.entries.reserve(size_t(n));
  uint64_t total = 0;
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(m.za, zip_uint64_t(i), ZIP_FL_ENC_RAW, &st) != 0)
      fail(m.source, "cannot read ZIP entry " + std::to_string(i) + ": " + zip_strerror(m.za));
    const zip_uint64_t need = ZIP_STAT_NAME | ZIP_STAT_SIZE | ZIP_STAT_COMP_SIZE | ZIP_STAT_COMP_METHOD;
    if ((st.valid & need) != need || st.name == nullptr) fail(m.source, "ZIP entry " + std::to_string(i) + " lacks name or sizes");
    ZipEntry e;
    e.name = st.name;
    e.index = uint64_t(i);
    e.size = st.size;
    e.compressed_size = st.comp_size;
    e.method = st.comp_method;
    e.encrypted = (st.valid & ZIP_STAT_ENCRYPTION_METHOD) && st.encryption_method != ZIP_EM_NONE;
    const std::string where = m.source + ": " + e.name;
    if (e.size > m.limits.max_entry_bytes)
      fail(where, "ZIP entry declares " + std::to_string(e.size) + " bytes (limit " + std::to_string(m.limits.max_entry_bytes) + ")");
    if (e.compressed_size > m.archive_size)
      fail(where, "ZIP entry declares " + std::to_string(e.compressed_size) + " compressed bytes, more than the archive holds");
    if (e.method == ZIP_CM_STORE && e.size != e.compressed_size)
      fail(where, "stored ZIP entry with different sizes (" + std::to_string(e.size) + " vs " + std::to_string(e.compressed_size) + ")");
    if (e.method != ZIP_CM_STORE && e.size > 4096 && e.size / m.limits.max_ratio > e.compressed_size)
      fail(where, "compressed ZIP entry claims an implausible size " + std::to_string(e.size));
    if (!m.by_name.emplace(e.name, m.entries.size()).second) fail(where, "duplicate ZIP entry name");
    total += e.size;
    m.entries.push_back(std::move(e));
  }
  const uint64_t budget =
      std::min(m.limits.max_total_bytes,
               std::max(m.limits.total_floor, m.archive_size > UINT64_MAX / m.limits.total_ratio ? UINT64_MAX : m.archive_size * m.limits.total_ratio));
  if (total > budget)
    fail(m.source, "ZIP entries declare " + std::to_string(total) + " bytes in all, more than this " +
                       std::to_string(m.archive_size) + "-byte archive may hold (limit " + std::to_string(budget) + ")");
  // Our own walk of the central directory: overlapping or out-of-order entries are refused.
  if (!m.memory.empty() || m.path.empty()) {
    const std::string& mem = m.memory;
    check_layout([&](uint64_t off, uint64_t n) {
      if (off > mem.size() || n > mem.size() - off) fail(m.source, "ZIP structure points beyond the end of the archive");
      return mem.substr(size_t(off), size_t(n));
    }, mem.size(), m.source, m.entries);
  } else {
    int fd = ::open(m.path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(m.source, std::string("cannot open: ") + std::strerror(errno));
    auto close_fd = [&] { ::close(fd); };
    try {
      check_layout([&](uint64_t off, uint64_t n) {
        if (off > m.archive_size || n > m.archive_size - off) fail(m.source, "ZIP structure points beyond the end of the archive");
        std::string b(size_t(n), '\0');
        size_t done = 0;
        while (done < b.size()) {
          ssize_t r = ::pread(fd, b.data() + done, b.size() - done, off_t(off + done));
          if (r < 0 && errno == EINTR) continue;
          if (r <= 0) fail(m.source, "read error or file shrank");
          done += size_t(r);
        }
        return b;
      }, m.archive_size, m.source, m.entries);
    } catch (...) {
      close_fd();
      throw;
    }
    close_fd();
  }
}

ZipReader ZipReader::open(const std::string& path, const ZipLimits& limits) {
  struct stat sb;
  if (::stat(path.c_str(), &sb) != 0) fail(path, "no such file");
  if (!S_ISREG(sb.st_mode)) fail(path, "not a regular file");
  auto impl = std::make_unique<Impl>();
  impl->source = path;
  impl->path = path;
  impl->limits = limits;
  impl->archive_size = uint64_t(sb.st_size);
  int err = 0;
  impl->za = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &err);
  if (!impl->za) open_failed(path, err);
  return ZipReader(std::move(impl));
}

ZipReader ZipReader::from_memory(std::string bytes, const std::string& source, const ZipLimits& limits) {
  auto impl = std::make_unique<Impl>();
  impl->source = source;
  impl->limits = limits;
  impl->memory = std::move(bytes);
  impl->archive_size = impl->memory.size();
  zip_error_t zerr;
  zip_error_init(&zerr);
  zip_source_t* src = zip_source_buffer_create(impl->memory.data(), impl->memory.size(), 0, &zerr);
  if (!src) {
    zip_error_fini(&zerr);
    fail(source, "cannot create ZIP source");
  }
  impl->za = zip_open_from_source(src, ZIP_RDONLY | ZIP_CHECKCONS, &zerr);
  if (!impl->za) {
    int code = zip_error_code_zip(&zerr);
    zip_source_free(src);
    zip_error_fini(&zerr);
    open_failed(source, code);
  }
  zip_error_fini(&zerr);
  return ZipReader(std::move(impl));
}

ZipReader::ZipReader(ZipReader&&) noexcept = default;
ZipReader& ZipReader::operator=(ZipReader&&) noexcept = default;
ZipReader::~ZipReader() = default;

const std::vector<ZipEntry>& ZipReader::entries() const { return impl_->entries; }
const std::string& ZipReader::source() const { return impl_->source; }

const ZipEntry* ZipReader::find(const std::string& name) const {
  auto it = impl_->by_name.find(name);
  return it == impl_->by_name.end() ? nullptr : &impl_->entries[it->second];
}

namespace {

// Streams one entry: into `fixed` (exactly e.size bytes) or, when `grow` is given, into a string that grows
// by doubling as bytes arrive (so a declared size is never allocated before the data is there).
void read_entry(zip_t* za, const std::string& source, const ZipEntry& e, char* fixed, std::string* grow) {
  const std::string where = source + ": " + e.name;
  if (e.encrypted) fail(where, "encrypted ZIP entries are not supported");
  if (e.method != ZIP_CM_STORE && e.method != ZIP_CM_DEFLATE)
    fail(where, "unsupported ZIP compression method " + std::to_string(e.method));
  zip_file_t* zf = zip_fopen_index(za, e.index, 0);
  if (!zf) fail(where, std::string("cannot open ZIP entry: ") + zip_strerror(za));
  auto close = [&] { zip_fclose(zf); };
  uint64_t done = 0;
  try {
    while (done < e.size) {
      uint64_t want = std::min<uint64_t>(e.size - done, uint64_t(1) << 26);
      char* dst = nullptr;  // not `fixed + done` up front: `fixed` is null when growing (UB found by fuzz_zip_file)
      if (!grow) {
        dst = fixed + done;
      } else {
        if (grow->size() < done + want) {
          const uint64_t cap = std::min<uint64_t>(e.size, std::max<uint64_t>(uint64_t(1) << 16, 2 * uint64_t(grow->size())));
          grow->resize(size_t(std::max(cap, done + std::min<uint64_t>(want, uint64_t(1) << 16))));
        }
        want = std::min<uint64_t>(want, grow->size() - done);
        dst = grow->data() + done;
      }
      zip_int64_t got = zip_fread(zf, dst, want);
      if (got < 0) fail(where, std::string("corrupt or truncated ZIP entry: ") + zip_error_strerror(zip_file_get_error(zf)));
      if (got == 0)
        fail(where, "ZIP entry truncated after " + std::to_string(done) + " of " + std::to_string(e.size) + " bytes");
      done += uint64_t(got);
    }
    // One more read reaches the end of the entry, which is where libzip verifies the CRC.
    char extra;
    zip_int64_t got = zip_fread(zf, &extra, 1);
    if (got != 0)
      fail(where, std::string("corrupt ZIP entry: ") + (got < 0 ? zip_error_strerror(zip_file_get_error(zf)) : "more data than declared"));
  } catch (...) {
    close();
    throw;
  }
  close();
  if (grow) grow->resize(size_t(done));
}

}  // namespace

void ZipReader::read_into(const ZipEntry& e, void* dst, uint64_t capacity) const {
  if (e.size > capacity)
    fail(impl_->source + ": " + e.name, "entry of " + std::to_string(e.size) + " bytes does not fit its buffer");
  read_entry(impl_->za, impl_->source, e, static_cast<char*>(dst), nullptr);
}

std::string ZipReader::read(const ZipEntry& e, uint64_t max_bytes) const {
  if (e.size > max_bytes)
    fail(impl_->source + ": " + e.name, "entry of " + std::to_string(e.size) + " bytes exceeds the limit of " + std::to_string(max_bytes));
  std::string out;
  read_entry(impl_->za, impl_->source, e, nullptr, &out);
  return out;
}

std::string ZipReader::read(const std::string& name, uint64_t max_bytes) const {
  const ZipEntry* e = find(name);
  if (!e) fail(impl_->source, "ZIP entry '" + name + "' not found");
  return read(*e, max_bytes);
}

}  // namespace ha2g
