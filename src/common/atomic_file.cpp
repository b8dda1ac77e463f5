// Atomic file output, safe temporaries and whole-file reads (see atomic_file.h).
#include "common/atomic_file.h"

#include <dirent.h>
#include <fcntl.h>
#include <stdio.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <streambuf>
#include <vector>

#include "common/error.h"

namespace ha2g {
namespace fs = std::filesystem;

namespace {

std::string errno_text() { return std::strerror(errno); }

// 16 hex digits from the kernel's random source (time and pid as a last resort).
std::string random_tag() {
  uint64_t v = 0;
  if (::getrandom(&v, sizeof v, GRND_NONBLOCK) != ssize_t(sizeof v)) {
    v = uint64_t(std::chrono::steady_clock::now().time_since_epoch().count()) * 0x9E3779B97F4A7C15ull;
    v ^= uint64_t(::getpid()) << 32;
  }
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

struct Split {
  std::string dir, name;  // dir "" = current folder
};

Split split_path(const std::string& path) {
  fs::path p(path);
  Split s;
  s.name = p.filename().string();
  s.dir = p.parent_path().string();
  if (s.name.empty() || s.name == "." || s.name == "..") fail(path, "not a file name");
  return s;
}

// ".<name>.<tag><suffix>", the name shortened so the whole stays under NAME_MAX.
std::string temp_name(const std::string& name, const char* suffix) {
  return "." + name.substr(0, 200) + "." + random_tag() + suffix;
}

struct Fd {
  int fd = -1;
  explicit Fd(int f = -1) : fd(f) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

int open_dir(const std::string& dir, const std::string& for_path) {
  int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) fail(for_path, "cannot open its folder: " + errno_text());
  return fd;
}

// A new file `name` in `dirfd`, never an existing file or symlink; retried with fresh names on collision.
int create_exclusive(int dirfd, const std::string& base, std::string* name, const std::string& for_path) {
  for (int attempt = 0; attempt < 16; ++attempt) {
    *name = temp_name(base, ".tmp");
    int fd = ::openat(dirfd, name->c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd >= 0) return fd;
    if (errno != EEXIST) fail(for_path, "cannot create a temporary file: " + errno_text());
  }
  fail(for_path, "cannot create a unique temporary file");
}

void write_all(int fd, const char* p, size_t n, const std::string& path) {
  while (n > 0) {
    ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail(path, "write failed: " + errno_text());
    }
    p += w;
    n -= size_t(w);
  }
}

// std::ostream onto a file descriptor (write errors surface as the stream's badbit).
class FdBuf : public std::streambuf {
 public:
  explicit FdBuf(int fd) : fd_(fd) { setp(buf_, buf_ + sizeof buf_); }
  int sync() override { return flush_buf() ? 0 : -1; }
  int_type overflow(int_type c) override {
    if (!flush_buf()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n >= std::streamsize(sizeof buf_)) {
      if (!flush_buf()) return 0;
      try {
        write_all(fd_, s, size_t(n), "");
      } catch (const Error&) {
        return 0;
      }
      return n;
    }
    return std::streambuf::xsputn(s, n);
  }

 private:
  bool flush_buf() {
    const size_t n = size_t(pptr() - pbase());
    if (n == 0) return true;
    try {
      write_all(fd_, pbase(), n, "");
    } catch (const Error&) {
      return false;
    }
    setp(buf_, buf_ + sizeof buf_);
    return true;
  }
  int fd_;
  char buf_[1 << 16];
};

void fsync_dirfd(int dirfd) { ::fsync(dirfd); }  // best effort: some filesystems refuse fsync on folders

}  // namespace

bool is_temp_name(const std::string& f) {
  if (f.size() < 2 || f[0] != '.') return false;
  for (const char* suffix : {".tmp", ".partial"}) {
    const size_t n = std::strlen(suffix);
    if (f.size() < n + 18 || f.compare(f.size() - n, n, suffix) != 0) continue;
    // ".<name>.<16 hex><suffix>"
    const size_t tag = f.size() - n - 16;
    if (f[tag - 1] != '.') continue;
    bool hex = true;
    for (size_t i = tag; i < tag + 16; ++i) hex = hex && std::isxdigit(static_cast<unsigned char>(f[i]));
    if (hex) return true;
  }
  return false;
}

std::string temp_path_for(const std::string& path) {
  const Split s = split_path(path);
  Fd dir(open_dir(s.dir, path));
  std::string name;
  Fd f(create_exclusive(dir.fd, s.name, &name, path));
  return (s.dir.empty() ? fs::path(name) : fs::path(s.dir) / name).string();
}

void rename_atomic(const std::string& tmp, const std::string& path) {
  int fd = ::open(tmp.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  const Split s = split_path(path);
  Fd dir(open_dir(s.dir, path));
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    std::string why = errno_text();
    ::unlink(tmp.c_str());
    fail(path, "cannot write: " + why);
  }
  fsync_dirfd(dir.fd);
}

struct AtomicOutput::State {
  Split split;
  Fd dir;
  Fd file;
  std::string name;
  std::unique_ptr<FdBuf> buf;
  std::unique_ptr<std::ostream> out;
  bool committed = false;
};

AtomicOutput::AtomicOutput(const std::string& path) : path_(path), s_(std::make_unique<State>()) {
  s_->split = split_path(path);
  s_->dir.fd = open_dir(s_->split.dir, path);
  s_->file.fd = create_exclusive(s_->dir.fd, s_->split.name, &s_->name, path);
  s_->buf = std::make_unique<FdBuf>(s_->file.fd);
  s_->out = std::make_unique<std::ostream>(s_->buf.get());
}

AtomicOutput::~AtomicOutput() {
  if (s_ && !s_->committed) ::unlinkat(s_->dir.fd, s_->name.c_str(), 0);
}

std::ostream& AtomicOutput::stream() { return *s_->out; }

void AtomicOutput::commit() {
  require(!s_->committed, path_, "already written");
  s_->out->flush();
  if (!*s_->out) fail(path_, "write failed (disk full?)");
  if (::fsync(s_->file.fd) != 0) fail(path_, "cannot sync to disk: " + errno_text());
  ::close(s_->file.fd);
  s_->file.fd = -1;
  if (::renameat(s_->dir.fd, s_->name.c_str(), s_->dir.fd, s_->split.name.c_str()) != 0) fail(path_, "cannot write: " + errno_text());
  s_->committed = true;
  fsync_dirfd(s_->dir.fd);
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write) {
  AtomicOutput out(path);
  write(out.stream());
  out.commit();
}

ScratchFile::ScratchFile(const std::string& dir) {
  where_ = dir;
  if (where_.empty()) {
    std::error_code ec;
    where_ = fs::temp_directory_path(ec).string();
    if (ec) fail(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "TMPDIR", "no temp folder: " + ec.message());
  }
  fd_ = ::open(where_.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd_ < 0) {
    // Filesystems without O_TMPFILE: a new name, unlinked at once.
    Fd d(open_dir(where_, where_));
    std::string name;
    for (int attempt = 0; attempt < 16 && fd_ < 0; ++attempt) {
      name = temp_name("scratch", ".tmp");
      fd_ = ::openat(d.fd, name.c_str(), O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
      if (fd_ < 0 && errno != EEXIST) break;
    }
    if (fd_ < 0) fail(where_, "cannot create a scratch file: " + errno_text());
    ::unlinkat(d.fd, name.c_str(), 0);
  }
}

ScratchFile::~ScratchFile() {
  if (fd_ >= 0) ::close(fd_);
}

void ScratchFile::append(const void* data, size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::pwrite(fd_, p, n, off_t(size_));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) fail(where_, "cannot write a scratch file (disk full?): " + errno_text());
    p += w;
    n -= size_t(w);
    size_ += uint64_t(w);
  }
}

void ScratchFile::read_at(uint64_t offset, void* dst, size_t n) const {
  require(offset <= size_ && n <= size_ - offset, where_, "scratch file read out of range");
  char* p = static_cast<char*>(dst);
  while (n > 0) {
    const ssize_t r = ::pread(fd_, p, n, off_t(offset));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) fail(where_, "cannot read a scratch file back: " + (r < 0 ? errno_text() : std::string("short read")));
    p += r;
    n -= size_t(r);
    offset += uint64_t(r);
  }
}

void ScratchFile::copy_to(std::ostream& os) const {
  std::vector<char> buf(size_t(1) << 20);
  for (uint64_t at = 0; at < size_;) {
    const size_t n = size_t(std::min<uint64_t>(buf.size(), size_ - at));
    read_at(at, buf.data(), n);
    os.write(buf.data(), std::streamsize(n));
    at += n;
  }
}

void write_bytes_atomic(const std::string& path, std::string_view bytes) {
  write_file_atomic(path, [&](std::ostream& o) { o.write(bytes.data(), std::streamsize(bytes.size())); });
}

std::string make_temp_dir_for(const std::string& path) {
  fs::path norm = fs::path(path).lexically_normal();
  if (!norm.has_filename()) norm = norm.parent_path();  // "out/" → "out"
  const Split s = split_path(norm.string());
  if (!s.dir.empty()) ensure_dir(s.dir);
  Fd dir(open_dir(s.dir, path));
  for (int attempt = 0; attempt < 16; ++attempt) {
    const std::string name = temp_name(s.name, ".partial");
    if (::mkdirat(dir.fd, name.c_str(), 0700) == 0)
      return (s.dir.empty() ? fs::path(name) : fs::path(s.dir) / name).string();
    if (errno != EEXIST) fail(path, "cannot create a temporary folder beside it: " + errno_text());
  }
  fail(path, "cannot create a unique temporary folder");
}

namespace {

// Removes every entry of the open folder `fd` (closed on return), depth-first, without following links.
void clear_dir_fd(int fd, int depth, const std::string& where) {
  DIR* d = ::fdopendir(fd);
  if (!d) {
    ::close(fd);
    fail(where, "cannot read folder: " + errno_text());
  }
  std::unique_ptr<DIR, int (*)(DIR*)> guard(d, ::closedir);
  while (true) {
    errno = 0;
    dirent* e = ::readdir(d);
    if (!e) {
      if (errno != 0) fail(where, "cannot read folder: " + errno_text());
      break;
    }
    const char* n = e->d_name;
    if (std::strcmp(n, ".") == 0 || std::strcmp(n, "..") == 0) continue;
    struct stat st;
    if (::fstatat(::dirfd(d), n, &st, AT_SYMLINK_NOFOLLOW) != 0) {
      if (errno == ENOENT) continue;
      fail(where, std::string("cannot inspect '") + n + "': " + errno_text());
    }
    if (S_ISDIR(st.st_mode)) {
      if (depth > 64) fail(where, "folder nested too deeply to remove");
      int sub = ::openat(::dirfd(d), n, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      if (sub < 0) fail(where, std::string("cannot open '") + n + "': " + errno_text());
      clear_dir_fd(sub, depth + 1, where + "/" + n);
      if (::unlinkat(::dirfd(d), n, AT_REMOVEDIR) != 0 && errno != ENOENT)
        fail(where, std::string("cannot remove '") + n + "': " + errno_text());
    } else if (::unlinkat(::dirfd(d), n, 0) != 0 && errno != ENOENT) {
      fail(where, std::string("cannot remove '") + n + "': " + errno_text());
    }
  }
  // Rewinding is unnecessary: every entry seen was removed; new entries appearing meanwhile make rmdir fail.
}

}  // namespace

void remove_tree(const std::string& path) {
  struct stat st;
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    fail(path, "cannot inspect: " + errno_text());
  }
  if (!S_ISDIR(st.st_mode)) {
    if (::unlink(path.c_str()) != 0 && errno != ENOENT) fail(path, "cannot remove: " + errno_text());
    return;
  }
  int fd = ::open(path.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) fail(path, "cannot open folder: " + errno_text());
  clear_dir_fd(fd, 0, path);
  if (::rmdir(path.c_str()) != 0 && errno != ENOENT) fail(path, "cannot remove folder: " + errno_text());
}

void replace_dir_atomic(const std::string& built, const std::string& target) {
  fs::path norm = fs::path(target).lexically_normal();
  if (!norm.has_filename()) norm = norm.parent_path();
  const std::string t = norm.string();
  // The temporary folder was private (0700); the result gets the permissions a plain mkdir would give it.
  const mode_t um = ::umask(0);
  ::umask(um);
  ::chmod(built.c_str(), 0777 & ~um);
  struct stat st;
  if (::lstat(t.c_str(), &st) != 0) {
    if (errno != ENOENT) fail(t, "cannot inspect: " + errno_text());
    if (::renameat2(AT_FDCWD, built.c_str(), AT_FDCWD, t.c_str(), RENAME_NOREPLACE) != 0)
      fail(t, "cannot move the new folder into place: " + errno_text());
  } else {
    if (!S_ISDIR(st.st_mode)) fail(t, "exists and is not a folder (a symlink or file is never replaced)");
    // One atomic swap: readers see the old folder or the new one, never neither; then the old one
    // (now at `built`) is removed without following links.
    if (::renameat2(AT_FDCWD, built.c_str(), AT_FDCWD, t.c_str(), RENAME_EXCHANGE) != 0)
      fail(t, "cannot move the new folder into place: " + errno_text());
    remove_tree(built);
  }
  const Split s = split_path(t);
  Fd dir(open_dir(s.dir, t));
  fsync_dirfd(dir.fd);
}

int remove_stale_temps(const std::string& dir) {
  int removed = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (!is_temp_name(n)) continue;
    try {
      remove_tree(e.path().string());
      ++removed;
    } catch (const Error&) {
      // Not ours to fight over: a temp that cannot be removed is left for the user.
    }
  }
  return removed;
}

std::string read_file(const std::string& path, size_t max_bytes) {
  // O_NONBLOCK: a FIFO given as input must not hang the open; only regular files are read.
  Fd f(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK));
  if (f.fd < 0) {
    if (errno == ENOENT) fail(path, "no such file");
    fail(path, "cannot open: " + errno_text());
  }
  struct stat st;
  if (::fstat(f.fd, &st) != 0) fail(path, "cannot inspect: " + errno_text());
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, expected a file");
  if (!S_ISREG(st.st_mode)) fail(path, "not a regular file");
  if (st.st_size < 0 || uint64_t(st.st_size) > max_bytes)
    fail(path, "file too large (" + std::to_string(st.st_size) + " bytes, limit " + std::to_string(max_bytes) + ")");
  std::string data(size_t(st.st_size), '\0');
  size_t done = 0;
  while (done < data.size()) {
    ssize_t r = ::read(f.fd, data.data() + done, data.size() - done);
    if (r < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      fail(path, "read error: " + errno_text());
    }
    if (r == 0) fail(path, "short read (file shrank while reading)");
    done += size_t(r);
  }
  return data;
}

void ensure_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) fail(dir, "cannot create directory: " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0) fail(dir, "directory is not writable");
}

}  // namespace ha2g
