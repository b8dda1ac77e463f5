// Prometheus text output of the server's counters (see metrics.h).
#include "serve/metrics.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace ha2g::serve {

const std::vector<double>& Metrics::buckets() {
  static const std::vector<double> b = {0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300};
  return b;
}

void Metrics::Histogram::observe(double v) {
  if (counts.empty()) counts.assign(buckets().size() + 1, 0);
  size_t i = 0;
  while (i < buckets().size() && v > buckets()[i]) ++i;
  ++counts[i];
  sum += v;
  ++n;
}

namespace {
const char* const kRoutes[] = {"/v1/gestures", "/v1/say", "/v1/health", "/v1/model", "/metrics"};
}  // namespace

std::string route_label(const std::string& path) {
  for (const char* r : kRoutes)
    if (path == r) return r;
  if (path.rfind("/v1/results/", 0) == 0) return "/v1/results";
  if (path.rfind("/v1/", 0) == 0) return "/v1/other";
  return "static";
}

Metrics::Metrics() : start_(std::chrono::system_clock::now()) {
  // Every route's histogram exists from the start (scrapers see zeros, not missing series).
  for (const char* r : kRoutes) latency_[r].counts.assign(buckets().size() + 1, 0);
  for (const char* r : {"/v1/results", "/v1/other", "static"}) latency_[r].counts.assign(buckets().size() + 1, 0);
}

void Metrics::request(const std::string& route, int status, double seconds) {
  std::lock_guard<std::mutex> lk(m_);
  ++requests_[{route, status}];
  latency_[route].observe(seconds);
}

void Metrics::generation(double audio_seconds, double compute_seconds) {
  std::lock_guard<std::mutex> lk(m_);
  ++generations_;
  audio_seconds_ += audio_seconds;
  compute_seconds_ += compute_seconds;
  if (compute_seconds > 0) last_rtf_ = audio_seconds / compute_seconds;
}

void Metrics::first_frames(double seconds) {
  std::lock_guard<std::mutex> lk(m_);
  first_frames_.observe(seconds);
}

void Metrics::rejected() {
  std::lock_guard<std::mutex> lk(m_);
  ++rejected_;
}
void Metrics::cancelled() {
  std::lock_guard<std::mutex> lk(m_);
  ++cancelled_;
}
void Metrics::failed() {
  std::lock_guard<std::mutex> lk(m_);
  ++failed_;
}

namespace {

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

void header(std::ostringstream& o, const char* name, const char* type, const char* help) {
  o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

}  // namespace

std::string Metrics::prometheus(const Gauges& g) const {
  std::lock_guard<std::mutex> lk(m_);
  std::ostringstream o;
  auto histogram = [&](const char* name, const std::string& labels, const Histogram& h) {
    uint64_t cum = 0;
    const std::string sep = labels.empty() ? "" : ",";
    for (size_t i = 0; i <= buckets().size(); ++i) {
      cum += h.counts.empty() ? 0 : h.counts[i];
      char le[32];
      std::snprintf(le, sizeof le, "%g", i < buckets().size() ? buckets()[i] : 0.0);
      o << name << "_bucket{" << labels << sep << "le=\"" << (i < buckets().size() ? std::string(le) : "+Inf")
        << "\"} " << cum << '\n';
    }
    const std::string l = labels.empty() ? "" : "{" + labels + "}";
    o << name << "_sum" << l << ' ' << num(h.sum) << '\n' << name << "_count" << l << ' ' << h.n << '\n';
  };

  header(o, "ha2g_http_requests_total", "counter", "HTTP requests answered, by route and status code.");
  for (const auto& [k, v] : requests_)
    o << "ha2g_http_requests_total{route=\"" << k.first << "\",code=\"" << k.second << "\"} " << v << '\n';
  header(o, "ha2g_http_request_duration_seconds", "histogram",
         "Time from the request headers to the last byte of the response (whole stream for streaming).");
  for (const auto& [route, h] : latency_) histogram("ha2g_http_request_duration_seconds", "route=\"" + route + "\"", h);
  header(o, "ha2g_stream_first_frames_seconds", "histogram", "Time from a streaming request to its first frames.");
  histogram("ha2g_stream_first_frames_seconds", "", first_frames_);

  auto single = [&](const char* name, const char* type, const char* help, const std::string& value) {
    header(o, name, type, help);
    o << name << ' ' << value << '\n';
  };
  auto n = [](auto v) { return std::to_string(v); };
  single("ha2g_queue_length", "gauge", "Generation jobs waiting for a worker.", n(g.queue_waiting));
  single("ha2g_queue_capacity", "gauge", "Most jobs that may wait (beyond it requests get 503).", n(g.queue_capacity));
  single("ha2g_jobs_running", "gauge", "Generation jobs running now.", n(g.jobs_running));
  single("ha2g_workers", "gauge", "Generation worker threads.", n(g.workers));
  single("ha2g_streams_open", "gauge", "Streaming responses being sent.", n(g.streams_open));
  single("ha2g_results_stored", "gauge", "Finished results kept for download.", n(g.results_stored));
  single("ha2g_draining", "gauge", "1 after SIGTERM while in-flight requests finish.", n(int(g.draining)));
  single("ha2g_generations_total", "counter", "Generations finished.", n(generations_));
  single("ha2g_jobs_rejected_total", "counter", "Requests refused with 503 because the queue was full.", n(rejected_));
  single("ha2g_jobs_cancelled_total", "counter", "Jobs stopped because the client disconnected.", n(cancelled_));
  single("ha2g_jobs_failed_total", "counter", "Jobs that ended in an error (bad input included).", n(failed_));
  single("ha2g_generated_audio_seconds_total", "counter", "Seconds of speech turned into gestures.", num(audio_seconds_));
  single("ha2g_generation_compute_seconds_total", "counter", "Compute seconds spent on generations.",
         num(compute_seconds_));
  single("ha2g_realtime_factor", "gauge",
         "Seconds of speech per compute second: last job (overall: rate of the two totals above).", num(last_rtf_));
  single("process_resident_memory_bytes", "gauge", "Resident memory size in bytes.", n(resident_bytes()));
  single("process_start_time_seconds", "gauge", "Start time of the process since the Unix epoch.",
         num(std::chrono::duration<double>(start_.time_since_epoch()).count()));
  return o.str();
}

uint64_t resident_bytes() {
  std::ifstream f("/proc/self/statm");
  uint64_t size = 0, rss = 0;
  if (!(f >> size >> rss)) return 0;
  return rss * uint64_t(::sysconf(_SC_PAGESIZE));
}

}  // namespace ha2g::serve
