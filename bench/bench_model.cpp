// Benchmark: one 34-frame window through the full-size TED-Expressive HA2G (hidden 300, 4 layers, random
// weights) — audio encoder + 6-level cascade — at batch 1 and 96, stock vs fast GRU path; ms per window and
// peak RSS. Usage: bench_model [--words N] [--speakers N] [--reps N] [--threads N] [--device cpu|cuda]
//                    [--batches 1,96] [--gru stock,fast] [--warmup 0|1]
#include <sys/resource.h>
#include <CLI/CLI.hpp>
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/runtime.h"
#include "model/config.h"
#include "model/ha2g_model.h"

using namespace ha2g;

namespace {
double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

struct Timing {
  double audio_ms = 0, cascade_ms = 0;
};

Timing run(HA2GModel& m, int64_t B, int reps, int warmup, GruBackend backend, torch::Device dev) {
  m->set_gru_backend(backend);
  auto spec = (torch::rand({B, 128, 70}) * -80).to(dev);
  auto vid = torch::randint(1, m->config().n_speakers, {B}, torch::kInt64).to(dev);
  auto text = torch::randint(0, m->config().n_words, {B, 34}, torch::kInt64).to(dev);
  auto seed = torch::zeros({B, 34, m->config().pose_dim}, torch::TensorOptions().device(dev));
  auto sync = [&] {
    if (dev.is_cuda()) torch::cuda::synchronize();
  };
  Timing t;
  for (int r = -warmup; r < reps; ++r) {  // r < 0: warm-up
    torch::InferenceMode im;
    auto t0 = std::chrono::steady_clock::now();
    auto f = m->encode_audio(spec, vid);
    sync();
    auto t1 = std::chrono::steady_clock::now();
    CascadeInput in;
    in.audio = m->level_audio(f);
    in.text = text;
    in.vid = vid;
    in.seed = seed;
    auto c = run_cascade(m, in);
    sync();
    auto t2 = std::chrono::steady_clock::now();
    if (r >= 0) {
      t.audio_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
      t.cascade_ms += std::chrono::duration<double, std::milli>(t2 - t1).count();
    }
  }
  t.audio_ms /= reps;
  t.cascade_ms /= reps;
  return t;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    int64_t words = 20000, speakers = 1370;
    int reps = 5, threads = 0;
    std::string device = "cpu", batches = "1,96", grus = "stock,fast";
    int warmup = 1;
    CLI::App app{
        "One 34-frame window through the full-size TED-Expressive HA2G (random weights): audio encoder + 6-level\n"
        "cascade, at each batch size and GRU path; ms per window and peak RSS."};
    app.add_option("--words", words, "vocabulary size")->capture_default_str();
    app.add_option("--speakers", speakers, "speaker count")->capture_default_str();
    app.add_option("--reps", reps, "timed repetitions at batch 1 (a third of them at larger batches)")->capture_default_str();
    app.add_option("--threads", threads, "CPU threads (0 = all cores)")->capture_default_str();
    app.add_option("--device", device, "cpu | cuda | cuda:N")->capture_default_str();
    app.add_option("--batches", batches, "comma-separated batch sizes")->capture_default_str();
    app.add_option("--gru", grus, "comma-separated GRU paths: stock, fast")->capture_default_str();
    app.add_option("--warmup", warmup, "untimed warm-up runs")->capture_default_str();
    app.footer("\nExample:\n  build/bench/bench_model --batches 1 --gru fast --reps 3");
    CLI11_PARSE(app, argc, argv);
    use_all_cores(threads);
    torch::Device dev = parse_device(device);
    ModelConfig cfg;  // published TED-Expressive: hidden 300, 4 layers, 6 levels
    cfg.n_words = words;
    cfg.n_speakers = speakers;
    resolve_config(cfg);  // pose_dim 0 = the dataset's (126)
    torch::manual_seed(0);
    HA2GModel m(cfg);
    m->eval();
    m->to(dev);
    std::printf("bench_model: TED-Expressive HA2G, hidden %lld, %lld layers, %d levels, %lld words, device %s, %d threads\n",
                (long long)cfg.hidden_size, (long long)cfg.n_layers, m->n_levels(), (long long)words, device.c_str(),
                torch::get_num_threads());
    std::printf("%-6s %-6s %12s %14s %14s %14s %10s\n", "batch", "gru", "audio ms", "cascade ms", "total ms",
                "ms/window", "peakRSS MB");
    auto split = [](const std::string& s) {
      std::vector<std::string> v;
      size_t a = 0;
      while (a <= s.size()) {
        size_t b = s.find(',', a);
        if (b == std::string::npos) b = s.size();
        if (b > a) v.push_back(s.substr(a, b - a));
        a = b + 1;
      }
      return v;
    };
    for (const auto& bs : split(batches)) {
      const int64_t B = std::stoll(bs);
      require(B >= 1 && B <= 4096, "--batches", "batch sizes must be in [1, 4096]");
      const int r = B == 1 ? reps : std::max(1, reps / 3);
      for (const auto& name : split(grus)) {
        require(name == "stock" || name == "fast", "--gru", "stock or fast");
        const GruBackend be = name == "stock" ? GruBackend::Stock : GruBackend::Fast;
        auto t = run(m, B, r, warmup, be, dev);
        const double total = t.audio_ms + t.cascade_ms;
        std::printf("%-6lld %-6s %12.2f %14.2f %14.2f %14.3f %10.1f\n", (long long)B, name.c_str(), t.audio_ms, t.cascade_ms,
                    total, total / double(B), peak_rss_mb());
        std::fflush(stdout);
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
