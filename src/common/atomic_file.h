// Atomic, race-free file output: a new temporary file with an unpredictable name in the target's folder
// (created O_EXCL|O_NOFOLLOW, so never an existing file or a planted symlink), fsync, renameat over the
// target, fsync of the folder — no half-written file is ever visible under the final name, and a crash
// leaves at most a hidden ".<name>.<random>.tmp" that remove_stale_temps() cleans up.
#pragma once
#include <functional>
#include <ostream>
#include <string>
#include <string_view>

namespace ha2g {

// Calls `write(stream)` on a temporary file next to `path`, flushes, fsyncs and renames it to `path`.
// On any failure (exception from `write`, I/O error) the temporary file is removed and Error thrown.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write);

// Same for a byte buffer.
void write_bytes_atomic(const std::string& path, std::string_view bytes);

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
