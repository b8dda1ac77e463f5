// The server's temporary folder: one private folder per request, kept as a downloadable result when the
// generation succeeds (bounded in count and age), removed otherwise; the whole tree goes at shutdown.
#pragma once
#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ha2g::serve {

struct Result {
  std::string id;   // 32 hex digits from the OS random source: unguessable, safe as a path component
  std::string dir;  // <root>/<id>
  std::chrono::steady_clock::time_point created;
  bool complete = false;
  nlohmann::json summary;  // the "done" message of the generation
  std::mutex render_mutex;  // one MP4 render at a time per result
};

class ResultStore {
 public:
  // Creates a fresh folder <parent>/ha2g-serve-XXXXXX (0700). Keeps at most `capacity` complete results
  // for `ttl_s` seconds each.
  ResultStore(const std::string& parent, size_t capacity, double ttl_s);
  ~ResultStore();  // removes `root` and everything in it

  const std::string& root() const { return root_; }

  // A new empty folder for a request (not yet visible to downloads).
  std::shared_ptr<Result> create();
  // Makes a result downloadable; evicts the oldest complete results beyond the capacity.
  void publish(const std::shared_ptr<Result>& r, nlohmann::json summary);
  // Removes a result and its folder (failed or cancelled requests, DELETE).
  void discard(const std::string& id);
  // The result with this id when it exists (complete or still running), else null.
  std::shared_ptr<Result> find(const std::string& id);
  // Drops expired results.
  void sweep();
  size_t complete_count() const;

  static bool valid_id(const std::string& id);

 private:
  void remove_locked(const std::string& id);
  std::string root_;
  size_t capacity_;
  double ttl_s_;
  mutable std::mutex m_;
  std::map<std::string, std::shared_ptr<Result>> all_;
  std::vector<std::string> order_;  // complete ids, oldest first
};

}  // namespace ha2g::serve
