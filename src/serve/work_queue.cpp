// Bounded job queue (see work_queue.h).
#include "serve/work_queue.h"

#include <algorithm>

namespace ha2g::serve {

WorkQueue::WorkQueue(int workers, size_t capacity) : capacity_(capacity) {
  for (int i = 0; i < std::max(1, workers); ++i) threads_.emplace_back([this] { loop(); });
}

WorkQueue::~WorkQueue() { finish(); }

bool WorkQueue::try_submit(std::function<void()> job) {
  {
    std::lock_guard<std::mutex> lk(m_);
    if (finishing_ || jobs_.size() >= capacity_) return false;
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
  return true;
}

size_t WorkQueue::waiting() const {
  std::lock_guard<std::mutex> lk(m_);
  return jobs_.size();
}

int WorkQueue::running() const {
  std::lock_guard<std::mutex> lk(m_);
  return running_;
}

void WorkQueue::finish() {
  {
    std::lock_guard<std::mutex> lk(m_);
    finishing_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
}

void WorkQueue::loop() {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lk(m_);
      cv_.wait(lk, [&] { return finishing_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // finishing and drained
      job = std::move(jobs_.front());
      jobs_.pop_front();
      ++running_;
    }
    try {
      job();
    } catch (...) {
    }
    std::lock_guard<std::mutex> lk(m_);
    --running_;
  }
}

}  // namespace ha2g::serve
