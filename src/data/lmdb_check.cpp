// LMDB file structure check (see lmdb_check.h). The layout constants are LMDB's on-disk format (mdb.c,
// format version 1, 64-bit builds): 16-byte page headers, 8-byte node headers, 48-byte database records.
#include "data/lmdb_check.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <unordered_set>
#include <vector>

#include "common/error.h"

namespace ha2g::data {
namespace {

constexpr uint32_t kMagic = 0xBEEFC0DE;
constexpr uint32_t kDataVersion = 1;
constexpr size_t kPageHeader = 16;  // pgno(8) pad(2) flags(2) lower(2) upper(2) | overflow: pages(4)
constexpr size_t kNodeHeader = 8;   // lo(2) hi(2) flags(2) ksize(2)
constexpr size_t kDbRecord = 48;    // pad(4) flags(2) depth(2) branch leaf overflow entries root (8 each)
constexpr uint16_t kBranch = 0x01, kLeaf = 0x02, kOverflow = 0x04, kLeaf2 = 0x20, kSubPage = 0x40;
constexpr uint16_t kBigData = 0x01, kSubData = 0x02, kDupData = 0x04;
constexpr uint64_t kInvalidPage = ~uint64_t(0);
constexpr int kMaxDepth = 32;

template <class T>
T get(const std::vector<char>& b, size_t off) {
  T v;
  std::memcpy(&v, b.data() + off, sizeof v);
  return v;
}

struct Db {
  uint16_t flags = 0, depth = 0;
  uint64_t entries = 0, root = kInvalidPage;
};

Db parse_db(const std::vector<char>& b, size_t off) {
  Db d;
  d.flags = get<uint16_t>(b, off + 4);
  d.depth = get<uint16_t>(b, off + 6);
  d.entries = get<uint64_t>(b, off + 32);
  d.root = get<uint64_t>(b, off + 40);
  return d;
}

class Checker {
 public:
  Checker(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) fail(path, std::string("cannot open: ") + std::strerror(errno));
    struct stat st;
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) bad("not a regular file");
    info_.file_bytes = uint64_t(st.st_size);
  }
  ~Checker() {
    if (fd_ >= 0) ::close(fd_);
  }

  LmdbFileInfo run() {
    // Meta pages 0 and 1; the page size is recorded in the first one (free DB's pad field).
    std::vector<char> m0 = read(0, kPageHeader + 136, "meta page 0");
    const uint32_t psize = get<uint32_t>(m0, kPageHeader + 24);
    if (psize < 512 || psize > 65536 || (psize & (psize - 1)) != 0) bad("invalid page size " + std::to_string(psize));
    info_.page_size = psize;
    if (info_.file_bytes < 2ull * psize) bad("truncated (shorter than its two meta pages)");
    std::vector<char> m1 = read(psize, kPageHeader + 136, "meta page 1");
    struct Meta {
      uint64_t last, txn;
      Db main;
    } meta[2];
    for (int i = 0; i < 2; ++i) {
      const auto& m = i ? m1 : m0;
      const size_t o = kPageHeader;
      if (get<uint32_t>(m, o) != kMagic) bad("meta page " + std::to_string(i) + " is not an LMDB meta page");
      if (get<uint32_t>(m, o + 4) != kDataVersion) bad("unsupported LMDB data version");
      // LMDB takes the page size from the meta page it picks (the newer one): both must say the same, or
      // it maps pages where the check saw none (a fuzzed file made it read past the end: SIGBUS).
      if (get<uint32_t>(m, o + 24) != psize)
        bad("its meta pages disagree on the page size (" + std::to_string(psize) + " and " +
            std::to_string(get<uint32_t>(m, o + 24)) + ")");
      meta[i].main = parse_db(m, o + 24 + kDbRecord);
      meta[i].last = get<uint64_t>(m, o + 24 + 2 * kDbRecord);
      meta[i].txn = get<uint64_t>(m, o + 24 + 2 * kDbRecord + 8);
    }
    const Meta& cur = meta[0].txn < meta[1].txn ? meta[1] : meta[0];  // the one LMDB picks
    info_.last_page = cur.last;
    const uint64_t file_pages = info_.file_bytes / psize;
    if (cur.last < 1 || cur.last >= file_pages)
      bad("truncated: its last page is " + std::to_string(cur.last) + " but the file holds " + std::to_string(file_pages) +
          " pages (" + std::to_string(info_.file_bytes) + " bytes)");
    if (cur.main.flags != 0) bad("unexpected flags on the main database");
    walk(cur.main, "main", /*main=*/true);
    check_runs();
    return info_;
  }

 private:
  std::string path_;
  int fd_ = -1;
  LmdbFileInfo info_;
  std::unordered_set<uint64_t> seen_;                    // branch and leaf pages (a tree must not share them)
  std::vector<std::pair<uint64_t, uint64_t>> runs_;      // overflow runs [first, first + count)

  [[noreturn]] void bad(const std::string& what) const { fail(path_, "corrupt LMDB file: " + what); }

  std::vector<char> read(uint64_t off, size_t n, const std::string& what) {
    if (off > info_.file_bytes || n > info_.file_bytes - off) bad(what + " lies beyond the end of the file");
    std::vector<char> b(n);
    size_t done = 0;
    while (done < n) {
      ssize_t r = ::pread(fd_, b.data() + done, n - done, off_t(off + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) fail(path_, std::string("read error: ") + (r < 0 ? std::strerror(errno) : "short read"));
      done += size_t(r);
    }
    return b;
  }

  void claim(uint64_t pgno, const std::string& where) {
    if (pgno < 2 || pgno > info_.last_page) bad(where + ": page " + std::to_string(pgno) + " outside the database");
    if (!seen_.insert(pgno).second) bad(where + ": page " + std::to_string(pgno) + " is referenced twice");
    ++info_.pages_checked;
  }

  std::vector<char> page(uint64_t pgno, const std::string& where) {
    claim(pgno, where);
    std::vector<char> p = read(pgno * info_.page_size, info_.page_size, where + " page " + std::to_string(pgno));
    if (get<uint64_t>(p, 0) != pgno) bad(where + ": page " + std::to_string(pgno) + " has a wrong page number");
    return p;
  }

  // A value stored in overflow pages: `pages` consecutive pages from `pgno` that must hold `size` bytes.
  void overflow(uint64_t pgno, uint64_t size, const std::string& where) {
    const uint64_t ps = info_.page_size;
    const uint64_t need = (kPageHeader + size + ps - 1) / ps;
    if (pgno < 2 || pgno > info_.last_page || need > info_.last_page - pgno + 1)
      bad(where + ": large value of " + std::to_string(size) + " bytes at page " + std::to_string(pgno) + " runs beyond the database");
    std::vector<char> h = read(pgno * ps, kPageHeader, where + " overflow page");
    if (get<uint64_t>(h, 0) != pgno || (get<uint16_t>(h, 10) & kOverflow) == 0)
      bad(where + ": page " + std::to_string(pgno) + " is not the overflow page its value names");
    const uint32_t pages = get<uint32_t>(h, 12);
    if (pages < need || pages > info_.last_page - pgno + 1) bad(where + ": overflow page count does not fit its value");
    runs_.push_back({pgno, pages});
    info_.pages_checked += pages;
  }

  // No page may belong to two runs or to a run and a tree page.
  void check_runs() {
    std::sort(runs_.begin(), runs_.end());
    for (size_t i = 0; i < runs_.size(); ++i) {
      if (i > 0 && runs_[i].first < runs_[i - 1].first + runs_[i - 1].second)
        bad("two large values share page " + std::to_string(runs_[i].first));
    }
    for (uint64_t pg : seen_) {
      auto it = std::upper_bound(runs_.begin(), runs_.end(), std::make_pair(pg, ~uint64_t(0)));
      if (it != runs_.begin() && pg < std::prev(it)->first + std::prev(it)->second)
        bad("page " + std::to_string(pg) + " is both a tree page and part of a large value");
    }
  }

  void walk(const Db& db, const std::string& name, bool main) {
    if (db.root == kInvalidPage) {
      if (db.entries != 0) bad(name + ": empty tree that claims " + std::to_string(db.entries) + " entries");
      if (!main) info_.entries[name] = 0;
      return;
    }
    if (db.depth < 1 || db.depth > kMaxDepth) bad(name + ": tree depth " + std::to_string(db.depth));
    uint64_t entries = 0;
    node_page(db.root, 1, db.depth, name, main, &entries);
    if (entries != db.entries)
      bad(name + ": " + std::to_string(entries) + " records in the tree, " + std::to_string(db.entries) + " recorded");
    if (!main) info_.entries[name] = entries;
  }

  void node_page(uint64_t pgno, int level, int depth, const std::string& name, bool main, uint64_t* entries) {
    std::vector<char> p = page(pgno, name);
    const size_t ps = info_.page_size;
    const uint16_t flags = get<uint16_t>(p, 10);
    const uint16_t lower = get<uint16_t>(p, 12), upper = get<uint16_t>(p, 14);
    if (flags & (kLeaf2 | kSubPage | kOverflow)) bad(name + ": unsupported page kind at page " + std::to_string(pgno));
    const bool branch = flags & kBranch, leaf = flags & kLeaf;
    if (branch == leaf) bad(name + ": page " + std::to_string(pgno) + " is neither a branch nor a leaf");
    if (branch != (level < depth)) bad(name + ": tree depth does not match its pages");
    if (lower < kPageHeader || lower > upper || upper > ps || ((lower - kPageHeader) & 1))
      bad(name + ": bad free-space bounds on page " + std::to_string(pgno));
    const size_t n = (lower - kPageHeader) / 2;
    if (branch && n < 1) bad(name + ": empty branch page " + std::to_string(pgno));
    const std::string where = name + " page " + std::to_string(pgno);
    for (size_t i = 0; i < n; ++i) {
      const size_t off = get<uint16_t>(p, kPageHeader + 2 * i);
      if (off < upper || off + kNodeHeader > ps) bad(where + ": node " + std::to_string(i) + " outside the page");
      const uint16_t lo = get<uint16_t>(p, off), hi = get<uint16_t>(p, off + 2), nflags = get<uint16_t>(p, off + 4);
      const uint16_t ksize = get<uint16_t>(p, off + 6);
      const size_t data = off + kNodeHeader + ksize;
      if (data > ps) bad(where + ": key of node " + std::to_string(i) + " outside the page");
      if (branch) {
        const uint64_t child = uint64_t(lo) | (uint64_t(hi) << 16) | (uint64_t(nflags) << 32);
        node_page(child, level + 1, depth, name, main, entries);
        continue;
      }
      const uint64_t dsize = uint64_t(lo) | (uint64_t(hi) << 16);
      ++*entries;
      if (nflags & kDupData) bad(where + ": duplicate-key records are not used by datasets");
      if (nflags & kBigData) {
        if (data + 8 > ps) bad(where + ": large-value reference outside the page");
        overflow(get<uint64_t>(p, data), dsize, where);
      } else if (data + dsize > ps) {
        bad(where + ": value of node " + std::to_string(i) + " (" + std::to_string(dsize) + " bytes) outside the page");
      }
      if (nflags & kSubData) {
        if (!main || (nflags & kBigData) || dsize != kDbRecord) bad(where + ": misplaced named database");
        const std::string sub(p.data() + off + kNodeHeader, ksize);
        Db d = parse_db(p, data);
        if (d.flags != 0) bad("database '" + sub + "' has flags this format does not use");
        walk(d, sub, false);
      }
    }
  }
};

}  // namespace

LmdbFileInfo check_lmdb_file(const std::string& path) { return Checker(path).run(); }

}  // namespace ha2g::data
