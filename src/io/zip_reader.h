// Read-only ZIP archive access through libzip, with strict limits: the container of PyTorch checkpoints.
// Besides libzip's own consistency checks, the central directory is walked here: every entry's local header
// must match it, and the entries' data must not overlap and must appear in central-directory order.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ha2g {

struct ZipEntry {
  std::string name;
  uint64_t index = 0;            // libzip index
  uint64_t size = 0;             // uncompressed bytes (as declared by the central directory)
  uint64_t compressed_size = 0;
  uint16_t method = 0;           // 0 stored, 8 deflate (others are refused when read)
  bool encrypted = false;
};

struct ZipLimits {
  uint64_t max_entries = uint64_t(1) << 20;
  uint64_t max_entry_bytes = uint64_t(1) << 36;  // one entry (64 GiB)
  // A compressed entry may not claim more than this many uncompressed bytes per compressed byte (deflate's
  // own maximum is about 1032), so a tiny archive cannot make us allocate gigabytes.
  uint64_t max_ratio = 1100;
  // All entries together may not declare more than max(total_floor, total_ratio × archive size) bytes,
  // and never more than max_total_bytes: a deflate bomb (or many entries over the same data) cannot
  // promise more than a bounded multiple of what the file holds.
  uint64_t total_ratio = 64;
  uint64_t total_floor = uint64_t(1) << 30;
  uint64_t max_total_bytes = uint64_t(16) << 30;
};

class ZipReader {
 public:
  // Opens a file; Error naming it when missing, not a ZIP archive, truncated or inconsistent.
  static ZipReader open(const std::string& path, const ZipLimits& limits = {});
  // Opens an archive held in memory (tests, fuzzing); `source` names it in errors.
  static ZipReader from_memory(std::string bytes, const std::string& source, const ZipLimits& limits = {});

  ZipReader(ZipReader&&) noexcept;
  ZipReader& operator=(ZipReader&&) noexcept;
  ~ZipReader();

  const std::vector<ZipEntry>& entries() const;
  // The entry called `name` or nullptr.
  const ZipEntry* find(const std::string& name) const;
  // Whole entry; Error when it is larger than `max_bytes`, its data is truncated/corrupt (CRC), encrypted or
  // compressed with an unsupported method. Memory grows as the data arrives (never the declared size up
  // front), so a lying header costs at most what the entry really inflates to.
  std::string read(const ZipEntry& e, uint64_t max_bytes = uint64_t(1) << 32) const;
  std::string read(const std::string& name, uint64_t max_bytes = uint64_t(1) << 32) const;
  // Reads exactly e.size bytes into `dst` (which holds `capacity` bytes; Error if too small).
  void read_into(const ZipEntry& e, void* dst, uint64_t capacity) const;

  const std::string& source() const;

 private:
  struct Impl;
  explicit ZipReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ha2g
