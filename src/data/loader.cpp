// Multi-threaded batch loader (see loader.h).
#include "data/loader.h"

#include <random>

#include "common/error.h"

namespace ha2g::data {

Loader::Loader(std::shared_ptr<const Dataset> dataset, LoaderOptions options)
    : ds_(std::move(dataset)), opt_(std::move(options)) {
  require(ds_ != nullptr, "loader", "no dataset");
  split_ = split_index(opt_.split);
  require(opt_.batch_size > 0, "loader", "batch size must be positive");
  require(opt_.workers >= 0 && opt_.workers <= 64, "loader", "workers must be in 0..64");
  require(opt_.prefetch >= 1, "loader", "prefetch must be at least 1");
  require(opt_.world_size >= 1 && opt_.rank >= 0 && opt_.rank < opt_.world_size, "loader", "bad rank / world size");
  require(opt_.world_size == 1 || opt_.drop_last, "loader", "a distributed sampler drops the last partial batch");
  n_ = ds_->size(split_);
  if (opt_.limit > 0) n_ = std::min(n_, opt_.limit);
}

Loader::~Loader() { stop_workers(); }

int64_t Loader::num_batches() const {
  const int64_t global = opt_.batch_size * opt_.world_size;
  return opt_.drop_last ? n_ / global : (n_ + global - 1) / global;
}

void Loader::stop_workers() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

void Loader::start_epoch(int64_t epoch, int64_t first_batch) {
  stop_workers();
  order_.resize(size_t(n_));
  for (int64_t i = 0; i < n_; ++i) order_[size_t(i)] = i;
  if (opt_.shuffle) {
    // Own Fisher–Yates on a 64-bit Mersenne twister: the order is the same with every standard library.
    std::seed_seq seq{uint32_t(opt_.seed), uint32_t(opt_.seed >> 32), uint32_t(epoch), uint32_t(uint64_t(epoch) >> 32)};
    std::mt19937_64 rng(seq);
    for (int64_t i = n_ - 1; i > 0; --i) {
      const uint64_t j = rng() % uint64_t(i + 1);
      std::swap(order_[size_t(i)], order_[size_t(j)]);
    }
  }
  std::lock_guard<std::mutex> lk(mu_);
  ready_.clear();
  error_ = nullptr;
  error_batch_ = -1;
  total_ = num_batches();
  require(first_batch >= 0 && first_batch <= total_, "loader", "resume position past the end of the epoch");
  next_claim_ = next_out_ = first_batch;
  stopping_ = false;
  started_ = true;
  for (int w = 0; w < opt_.workers; ++w) threads_.emplace_back([this] { worker_loop(); });
}

Batch Loader::make_batch(int64_t b) const {
  const int64_t W = opt_.world_size, lo = b * opt_.batch_size * W,
                hi = std::min(n_, lo + opt_.batch_size * W);
  std::vector<Sample> samples;
  std::vector<int64_t> index;
  samples.reserve(size_t(opt_.batch_size));
  for (int64_t i = lo + opt_.rank; i < hi; i += W) {
    index.push_back(order_[size_t(i)]);
    samples.push_back(ds_->sample(split_, order_[size_t(i)], opt_.vocab.get()));
  }
  return collate(samples, index);
}

void Loader::worker_loop() {
  for (;;) {
    int64_t b;
    {
      std::unique_lock<std::mutex> lk(mu_);
      // Claim the next batch only while fewer than `prefetch` batches wait for the consumer.
      cv_.wait(lk, [&] { return stopping_ || next_claim_ >= total_ || next_claim_ < next_out_ + opt_.prefetch; });
      if (stopping_ || next_claim_ >= total_ || error_) return;
      b = next_claim_++;
    }
    try {
      Batch batch = make_batch(b);
      std::lock_guard<std::mutex> lk(mu_);
      ready_.emplace(b, std::move(batch));
    } catch (...) {
      // Keep the error of the earliest failing batch; batches before it still reach the consumer.
      std::lock_guard<std::mutex> lk(mu_);
      if (!error_ || b < error_batch_) {
        error_ = std::current_exception();
        error_batch_ = b;
      }
    }
    cv_.notify_all();
  }
}

std::optional<Batch> Loader::next() {
  if (!started_) start_epoch(0);
  if (opt_.workers == 0) {
    if (next_out_ >= total_) return std::nullopt;
    return make_batch(next_out_++);
  }
  std::unique_lock<std::mutex> lk(mu_);
  if (next_out_ >= total_) return std::nullopt;
  cv_.wait(lk, [&] { return (error_ != nullptr && error_batch_ == next_out_) || ready_.count(next_out_) != 0; });
  if (!ready_.count(next_out_)) {
    auto e = error_;
    lk.unlock();
    stop_workers();
    std::rethrow_exception(e);
  }
  auto node = ready_.extract(next_out_);
  ++next_out_;
  lk.unlock();
  cv_.notify_all();
  return std::move(node.mapped());
}

Batch Loader::collate(const std::vector<Sample>& samples, const std::vector<int64_t>& index) {
  require(!samples.empty(), "loader", "empty batch");
  require(samples.size() == index.size(), "loader", "index/sample count mismatch");
  std::vector<torch::Tensor> poses, kp, mel, audio, words;
  std::vector<int64_t> spk;
  std::vector<double> t0;
  Batch b;
  for (const auto& s : samples) {
    poses.push_back(s.poses);
    kp.push_back(s.keypoints);
    mel.push_back(s.mel);
    audio.push_back(s.audio);
    words.push_back(s.words);
    spk.push_back(s.speaker);
    t0.push_back(s.start_time);
    b.vid.push_back(s.vid);
  }
  b.poses = torch::stack(poses);
  b.keypoints = torch::stack(kp);
  b.mel = torch::stack(mel);
  b.audio = torch::stack(audio);
  b.words = torch::stack(words);
  b.speaker = torch::tensor(spk, torch::kInt64);
  b.start_time = torch::tensor(t0, torch::kFloat64);
  b.index = index;
  return b;
}

}  // namespace ha2g::data
