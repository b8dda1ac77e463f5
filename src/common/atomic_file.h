// Atomic file output: write to "<path>.tmp.<pid>" and rename over the target, so no half-written file
// is ever visible under the final name.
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

// Temporary path for tools that write through a C API (cairo, FFmpeg); commit with rename_atomic.
std::string temp_path_for(const std::string& path);
void rename_atomic(const std::string& tmp, const std::string& path);

// Whole file into memory, with a size limit (Error if larger, missing or unreadable).
std::string read_file(const std::string& path, size_t max_bytes = size_t(1) << 34);

// Creates a directory (and parents); Error naming it when impossible or not writable.
void ensure_dir(const std::string& dir);

}  // namespace ha2g
