// ZIP reading with libzip (see zip_reader.h): every declared size is checked before anything is allocated.
#include "io/zip_reader.h"

#include <zip.h>

#include <sys/stat.h>

#include <unordered_map>

#include "common/error.h"

namespace ha2g {

struct ZipReader::Impl {
  std::string source;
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

}  // namespace

ZipReader::ZipReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {
  Impl& m = *impl_;
  zip_int64_t n = zip_get_num_entries(m.za, 0);
  if (n < 0) fail(m.source, "cannot count ZIP entries");
  if (uint64_t(n) > m.limits.max_entries)
    fail(m.source, "ZIP archive has " + std::to_string(n) + " entries (limit " + std::to_string(m.limits.max_entries) + ")");
  m.entries.reserve(size_t(n));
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
    m.entries.push_back(std::move(e));
  }
}

ZipReader ZipReader::open(const std::string& path, const ZipLimits& limits) {
  struct stat sb;
  if (::stat(path.c_str(), &sb) != 0) fail(path, "no such file");
  if (!S_ISREG(sb.st_mode)) fail(path, "not a regular file");
  auto impl = std::make_unique<Impl>();
  impl->source = path;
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

void ZipReader::read_into(const ZipEntry& e, void* dst, uint64_t capacity) const {
  const std::string where = impl_->source + ": " + e.name;
  if (e.size > capacity) fail(where, "entry of " + std::to_string(e.size) + " bytes does not fit its buffer");
  if (e.encrypted) fail(where, "encrypted ZIP entries are not supported");
  if (e.method != ZIP_CM_STORE && e.method != ZIP_CM_DEFLATE)
    fail(where, "unsupported ZIP compression method " + std::to_string(e.method));
  zip_file_t* zf = zip_fopen_index(impl_->za, e.index, 0);
  if (!zf) fail(where, std::string("cannot open ZIP entry: ") + zip_strerror(impl_->za));
  auto close = [&] { zip_fclose(zf); };
  char* p = static_cast<char*>(dst);
  uint64_t done = 0;
  while (done < e.size) {
    uint64_t want = std::min<uint64_t>(e.size - done, uint64_t(1) << 26);
    zip_int64_t got = zip_fread(zf, p + done, want);
    if (got < 0) {
      std::string msg = zip_error_strerror(zip_file_get_error(zf));
      close();
      fail(where, "corrupt or truncated ZIP entry: " + msg);
    }
    if (got == 0) {
      close();
      fail(where, "ZIP entry truncated after " + std::to_string(done) + " of " + std::to_string(e.size) + " bytes");
    }
    done += uint64_t(got);
  }
  // One more read reaches the end of the entry, which is where libzip verifies the CRC.
  char extra;
  zip_int64_t got = zip_fread(zf, &extra, 1);
  if (got != 0) {
    std::string msg = got < 0 ? zip_error_strerror(zip_file_get_error(zf)) : "more data than declared";
    close();
    fail(where, "corrupt ZIP entry: " + msg);
  }
  close();
}

std::string ZipReader::read(const ZipEntry& e, uint64_t max_bytes) const {
  if (e.size > max_bytes)
    fail(impl_->source + ": " + e.name, "entry of " + std::to_string(e.size) + " bytes exceeds the limit of " + std::to_string(max_bytes));
  std::string out(size_t(e.size), '\0');
  read_into(e, out.data(), out.size());
  return out;
}

std::string ZipReader::read(const std::string& name, uint64_t max_bytes) const {
  const ZipEntry* e = find(name);
  if (!e) fail(impl_->source, "ZIP entry '" + name + "' not found");
  return read(*e, max_bytes);
}

}  // namespace ha2g
