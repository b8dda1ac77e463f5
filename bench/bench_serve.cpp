// Benchmark of `ha2g serve` in process: C clients × R requests of S seconds of speech over loopback HTTP;
// prints throughput, latency percentiles, time to the first streamed frames and the server's RSS.
// Usage: bench_serve [--model M] [--clients 4] [--requests 10] [--seconds 10] [--workers 1] [--stream]
#include <CLI/CLI.hpp>
#include <httplib.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "audio/wav.h"
#include "common/error.h"
#include "serve/metrics.h"
#include "serve/server.h"

namespace {

std::string wav_bytes(double seconds) {
  const int rate = 16000;
  std::mt19937 rng(3);
  std::normal_distribution<float> nd(0.f, 0.03f);
  std::vector<float> x(size_t(seconds * rate));
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = double(i) / rate;
    x[i] = float(0.3 * std::sin(2 * M_PI * 150 * t) * (0.5 + 0.5 * std::sin(2 * M_PI * 3.1 * t))) + nd(rng);
  }
  char tmpl[] = "/tmp/bench_serve_XXXXXX.wav";
  const int fd = ::mkstemps(tmpl, 4);
  ::close(fd);
  ha2g::write_wav(tmpl, x, rate);
  std::FILE* f = std::fopen(tmpl, "rb");
  std::string s;
  char b[65536];
  size_t n;
  while ((n = std::fread(b, 1, sizeof b, f)) > 0) s.append(b, n);
  std::fclose(f);
  std::remove(tmpl);
  return s;
}

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(p / 100.0 * double(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  ha2g::serve::ServeOptions o;
  o.port = 0;
  o.log = false;
  int clients = 4, requests = 10;
  double seconds = 10;
  bool stream = false;
  CLI::App app{"`ha2g serve` in process: C clients x R requests of S seconds of speech over loopback HTTP;\n"
               "throughput, latency percentiles, time to the first streamed frames, the server's RSS."};
  app.add_option("--model", o.model_path, "model file (default: the default model)");
  app.add_option("--clients", clients, "clients at the same time")->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--requests", requests, "requests per client")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--seconds", seconds, "speech per request")->capture_default_str()->check(CLI::Range(0.1, 600.0));
  app.add_option("--workers", o.workers, "the server's --workers")->capture_default_str();
  app.add_option("--threads", o.threads, "the server's --threads (0 = all cores)")->capture_default_str();
  app.add_flag("--stream", stream, "NDJSON streaming requests (measures the first frames)");
  app.footer("\nExample:\n  build/bench/bench_serve --clients 4 --requests 10 --seconds 10 --stream");
  CLI11_PARSE(app, argc, argv);
  o.queue = size_t(std::max(16, clients * 2));
  try {
    ha2g::serve::GestureServer server(o);
    const int port = server.bind();
    std::thread t([&] { server.run(); });
    const std::string body = wav_bytes(seconds);
    std::mutex m;
    std::vector<double> latency, first;
    int failed = 0;
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::thread> cs;
    for (int c = 0; c < clients; ++c)
      cs.emplace_back([&, c] {
        httplib::Client cli("127.0.0.1", port);
        cli.set_read_timeout(600, 0);
        for (int r = 0; r < requests; ++r) {
          httplib::Request req;
          req.method = "POST";
          req.path = std::string("/v1/gestures?seed=") + std::to_string(c * 1000 + r) + (stream ? "&stream=1" : "");
          req.body = body;
          req.set_header("Content-Type", "audio/wav");
          const auto s = std::chrono::steady_clock::now();
          double first_s = -1;
          req.content_receiver = [&](const char* d, size_t n, uint64_t, uint64_t) {
            if (first_s < 0 && std::string(d, n).find("\"type\":\"frames\"") != std::string::npos)
              first_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - s).count();
            return true;
          };
          auto res = cli.send(req);
          const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - s).count();
          std::lock_guard<std::mutex> lk(m);
          if (!res || res->status != 200) {
            ++failed;
          } else {
            latency.push_back(dt);
            if (first_s >= 0) first.push_back(first_s);
          }
        }
      });
    for (auto& c : cs) c.join();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const int n = clients * requests;
    std::printf("bench_serve: %d clients x %d requests of %.1f s speech%s, %d worker(s): %.1f s wall, %.2f req/s, "
                "%.1f s of speech per s (%d failed)\n",
                clients, requests, seconds, stream ? " (streamed)" : "", o.workers, wall, n / wall,
                n * seconds / wall, failed);
    std::printf("latency: p50 %.3f s, p95 %.3f s, p99 %.3f s, max %.3f s\n", pct(latency, 50), pct(latency, 95),
                pct(latency, 99), pct(latency, 100));
    if (stream) std::printf("first frames: p50 %.3f s, p95 %.3f s\n", pct(first, 50), pct(first, 95));
    std::printf("server RSS: %.1f MB\n", double(ha2g::serve::resident_bytes()) / 1e6);
    server.shutdown();
    t.join();
    return failed ? 1 : 0;
  } catch (const ha2g::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
