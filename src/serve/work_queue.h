// A bounded job queue with a fixed set of worker threads: generation requests wait here, and a full
// queue is refused at once (the server answers 503) instead of piling up work without limit.
#pragma once
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace ha2g::serve {

class WorkQueue {
 public:
  // `workers` threads (≥ 1); at most `capacity` jobs wait besides the ones running.
  WorkQueue(int workers, size_t capacity);
  ~WorkQueue();  // finish()
  WorkQueue(const WorkQueue&) = delete;
  WorkQueue& operator=(const WorkQueue&) = delete;

  // Queues `job`; false when `capacity` jobs are already waiting or the queue is finishing. A job must
  // not throw (an escaping exception is swallowed so a worker never dies).
  bool try_submit(std::function<void()> job);

  size_t waiting() const;
  int running() const;
  int workers() const { return int(threads_.size()); }
  size_t capacity() const { return capacity_; }

  // Refuses new jobs, runs every job already queued, joins the workers. Idempotent.
  void finish();

 private:
  void loop();
  const size_t capacity_;
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  int running_ = 0;
  bool finishing_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace ha2g::serve
