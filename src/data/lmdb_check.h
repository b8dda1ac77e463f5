// Structural check of an LMDB data file before LMDB maps it: LMDB trusts its pages (a crafted or truncated
// data.mdb makes it read outside the file), so every page a reader can reach is validated here first.
#pragma once
#include <cstdint>
#include <map>
#include <string>

namespace ha2g::data {

struct LmdbFileInfo {
  uint32_t page_size = 0;
  uint64_t last_page = 0;     // highest page in use (the file holds at least last_page + 1 pages)
  uint64_t file_bytes = 0;
  uint64_t pages_checked = 0; // branch, leaf and overflow pages reachable from the named databases
  std::map<std::string, uint64_t> entries;  // named database → records (each checked)
};

// Reads the meta pages and walks the main database and every named database below it: page numbers inside
// the file and used once, page headers, node offsets and key/value sizes inside their page, overflow chains
// inside the file, entry counts equal to what the tree holds, nesting bounded. Error naming `path` on the
// first violation. Cost: one read of every branch/leaf page and of one header per stored large value.
LmdbFileInfo check_lmdb_file(const std::string& path);

}  // namespace ha2g::data
