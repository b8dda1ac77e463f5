// Server metrics in the Prometheus text exposition format (GET /metrics): requests by route and status,
// a latency histogram per route, queue length, jobs, generated audio and compute time, real-time factor.
#pragma once
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace ha2g::serve {

// What only the server knows at scrape time.
struct Gauges {
  size_t queue_waiting = 0, queue_capacity = 0;
  int jobs_running = 0, workers = 0;
  size_t results_stored = 0;
  int streams_open = 0;
  bool draining = false;
};

class Metrics {
 public:
  Metrics();
  // One finished HTTP request: `route` is a fixed label ("/v1/gestures", "static", ...), never a raw path.
  void request(const std::string& route, int status, double seconds);
  // One finished generation: seconds of speech in, seconds of compute (decode + generate + outputs).
  void generation(double audio_seconds, double compute_seconds);
  // Time from the request to the first streamed frames.
  void first_frames(double seconds);
  void rejected();   // 503: queue full
  void cancelled();  // the client went away before the end
  void failed();     // a job ended in an error

  std::string prometheus(const Gauges& g) const;

  // Latency buckets (seconds) of the histograms.
  static const std::vector<double>& buckets();

 private:
  struct Histogram {
    std::vector<uint64_t> counts;  // per bucket (not cumulative), last = +Inf
    double sum = 0;
    uint64_t n = 0;
    void observe(double v);
  };
  mutable std::mutex m_;
  std::chrono::system_clock::time_point start_;
  std::map<std::pair<std::string, int>, uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  Histogram first_frames_;
  uint64_t generations_ = 0, rejected_ = 0, cancelled_ = 0, failed_ = 0;
  double audio_seconds_ = 0, compute_seconds_ = 0, last_rtf_ = 0;
};

// The metric label of a request path: one of a fixed set (never a raw path: result ids would make the
// label set unbounded): the API routes, "/v1/results", "/v1/other", "/metrics", "static".
std::string route_label(const std::string& path);

// Resident set size of this process in bytes (/proc/self/statm), 0 when unknown.
uint64_t resident_bytes();

}  // namespace ha2g::serve
