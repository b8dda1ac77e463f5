// Request folders and kept results (see results.h).
#include "serve/results.h"

#include <stdlib.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "common/error.h"

namespace ha2g::serve {
namespace fs = std::filesystem;

namespace {
std::string random_id() {
  unsigned char b[16];
  std::ifstream u("/dev/urandom", std::ios::binary);
  require(u.read(reinterpret_cast<char*>(b), sizeof b).good(), "/dev/urandom", "cannot read random bytes");
  static const char* hex = "0123456789abcdef";
  std::string s;
  for (unsigned char c : b) {
    s += hex[c >> 4];
    s += hex[c & 15];
  }
  return s;
}
}  // namespace

ResultStore::ResultStore(const std::string& parent, size_t capacity, double ttl_s)
    : capacity_(std::max<size_t>(1, capacity)), ttl_s_(ttl_s) {
  std::error_code ec;
  require(fs::is_directory(parent, ec), parent, "the temporary folder does not exist");
  std::string tmpl = (fs::path(parent) / "ha2g-serve-XXXXXX").string();
  require(::mkdtemp(tmpl.data()) != nullptr, parent, "cannot create a folder in it (not writable?)");
  root_ = tmpl;
}

ResultStore::~ResultStore() {
  std::error_code ec;
  fs::remove_all(root_, ec);
}

std::shared_ptr<Result> ResultStore::create() {
  auto r = std::make_shared<Result>();
  r->id = random_id();
  r->dir = (fs::path(root_) / r->id).string();
  r->created = std::chrono::steady_clock::now();
  std::error_code ec;
  fs::create_directory(r->dir, ec);
  require(!ec, r->dir, "cannot create a request folder: " + ec.message());
  std::lock_guard<std::mutex> lk(m_);
  all_[r->id] = r;
  return r;
}

void ResultStore::publish(const std::shared_ptr<Result>& r, nlohmann::json summary) {
  std::lock_guard<std::mutex> lk(m_);
  if (!all_.count(r->id)) return;
  r->summary = std::move(summary);
  r->complete = true;
  r->created = std::chrono::steady_clock::now();
  order_.push_back(r->id);
  while (order_.size() > capacity_) remove_locked(order_.front());
}

void ResultStore::discard(const std::string& id) {
  std::lock_guard<std::mutex> lk(m_);
  remove_locked(id);
}

void ResultStore::remove_locked(const std::string& id) {
  auto it = all_.find(id);
  if (it != all_.end()) {
    std::error_code ec;
    fs::remove_all(it->second->dir, ec);  // open downloads keep their file handles (POSIX unlink)
    all_.erase(it);
  }
  order_.erase(std::remove(order_.begin(), order_.end(), id), order_.end());
}

std::shared_ptr<Result> ResultStore::find(const std::string& id) {
  if (!valid_id(id)) return nullptr;
  std::lock_guard<std::mutex> lk(m_);
  auto it = all_.find(id);
  return it == all_.end() ? nullptr : it->second;
}

void ResultStore::sweep() {
  std::lock_guard<std::mutex> lk(m_);
  const auto now = std::chrono::steady_clock::now();
  while (!order_.empty()) {
    auto it = all_.find(order_.front());
    if (it != all_.end() && std::chrono::duration<double>(now - it->second->created).count() < ttl_s_) break;
    remove_locked(order_.front());
  }
}

size_t ResultStore::complete_count() const {
  std::lock_guard<std::mutex> lk(m_);
  return order_.size();
}

bool ResultStore::valid_id(const std::string& id) {
  return id.size() == 32 && std::all_of(id.begin(), id.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

}  // namespace ha2g::serve
