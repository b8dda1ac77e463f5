// Atomic, race-free file output: a new temporary file with an unpredictable name in the target's folder
// (created O_EXCL|O_NOFOLLOW, so never an existing file or a planted symlink), fsync, renameat over the
// target, fsync of the folder — no half-written file is ever visible under the final name, and a crash
// leaves at most a hidden ".<name>.<random>.tmp" that remove_stale_temps() cleans up.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>

namespace ha2g {

// Calls `write(stream)` on a temporary file next to `path`, flushes, fsyncs and renames it to `path`.
// On any failure (exception from `write`, I/O error) the temporary file is removed and Error thrown.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write);

// Same for a byte buffer.
void write_bytes_atomic(const std::string& path, std::string_view bytes);

// write_file_atomic for output produced over time (a writer fed a block at a time): the constructor
// creates the temporary, stream() writes it, commit() flushes, fsyncs and renames it to `path`; destroyed
// without commit() (an exception, an abandoned run), the temporary is removed.
class AtomicOutput {
 public:
  explicit AtomicOutput(const std::string& path);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  std::ostream& stream();
  void commit();
  const std::string& path() const { return path_; }

 private:
  struct State;
  std::string path_;
  std::unique_ptr<State> s_;
};

// An unnamed read-write file (O_TMPFILE, or created and unlinked at once) in `dir`, "" = the system's temp
// folder (TMPDIR): scratch space that disappears when closed or when the process dies. Error naming `dir`
// when none can be made.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& dir = "");
  ~ScratchFile();
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  void append(const void* data, size_t n);           // at the end; Error when the disk is full
  void read_at(uint64_t offset, void* dst, size_t n) const;  // Error on a short read
  uint64_t size() const { return size_; }
  void copy_to(std::ostream& os) const;              // the whole content, in blocks

 private:
  int fd_ = -1;
  uint64_t size_ = 0;
  std::string where_;
};

// For tools that write through a C API (cairo, FFmpeg, libsndfile): creates (exclusively, mode 0666 & umask)
// an empty temporary file next to `path` and returns its name; the tool then writes it by name. Commit with
// rename_atomic, or remove it (std::remove) on failure.
std::string temp_path_for(const std::string& path);
void rename_atomic(const std::string& tmp, const std::string& path);

// True for the names temp_path_for / write_file_atomic / make_temp_dir_for give their temporaries.
bool is_temp_name(const std::string& filename);
// Removes the temporaries a crashed writer left in `dir` (only our own ".<name>.<random>.tmp" files and
// ".<name>.<random>.partial" folders; symlinks are unlinked, never followed). Returns how many were removed.
int remove_stale_temps(const std::string& dir);

// A new empty folder ".<name>.<random>.partial" (mode 0700) beside `path`, for building a folder that is
// moved into place at the end (replace_dir_atomic).
std::string make_temp_dir_for(const std::string& path);
// Moves the folder `built` to `target`. An existing `target` is swapped out in one step (renameat2
// RENAME_EXCHANGE) and then removed with remove_tree; `target` must then be a real folder, not a symlink.
void replace_dir_atomic(const std::string& built, const std::string& target);
// Deletes a file or folder tree without ever following a symlink (links are removed, not their targets);
// works on open folder descriptors, so a folder swapped for a link meanwhile is not descended into.
void remove_tree(const std::string& path);

// Whole file into memory, with a size limit (Error if larger, missing or unreadable).
std::string read_file(const std::string& path, size_t max_bytes = size_t(1) << 34);

// Creates a directory (and parents); Error naming it when impossible or not writable.
void ensure_dir(const std::string& dir);

}  // namespace ha2g
