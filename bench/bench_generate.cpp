// Benchmark: real-time factor of long-audio generation with the full-size model (hidden 300, 4 layers,
// random weights) on 60 s of audio at batch 1, the time to the first chunk's frames, and the peak RSS.
// Usage:
//   bench_generate [--seconds 60] [--words 1000] [--threads 0] [--backend auto|stock|fast] [--device cpu]
//                  [--kernels best|avx512|avx2|portable]
// Targets (issue #11): >= 25x real time, >= 8x the published code in the same run, < 300 MB peak RSS,
// first frames in < 1 s.
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include <CLI/CLI.hpp>

#include "common/runtime.h"
#include "infer/generate.h"
#include "model/gru_kernels.h"
#include "model/ha2g_model.h"

using namespace ha2g;

namespace {
double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;  // KiB on Linux
}
}  // namespace

int main(int argc, char** argv) {
  double seconds = 60;
  int64_t n_words = 1000;
  int threads = 0;
  std::string backend = "auto", device = "cpu", kern = "best";
  CLI::App app{
      "Real-time factor of long-audio generation with the full-size TED-Expressive HA2G (hidden 300, 4 layers,\n"
      "random weights) at batch 1, and the peak RSS. The published Python code gets 2.34x real time."};
  app.add_option("--seconds", seconds, "seconds of synthetic speech")->capture_default_str()->check(CLI::Range(1.0, 36000.0));
  app.add_option("--words", n_words, "vocabulary size of the random model")->capture_default_str();
  app.add_option("--threads", threads, "CPU threads (0 = all cores)")->capture_default_str();
  app.add_option("--backend", backend, "GRU path: auto | stock | fast")->capture_default_str()
      ->check(CLI::IsMember({"auto", "stock", "fast"}));
  app.add_option("--device", device, "cpu | cuda | cuda:N")->capture_default_str();
  app.add_option("--kernels", kern, "fast-GRU kernels: best | avx512 | avx2 | portable")->capture_default_str();
  app.footer("\nExample:\n  build/bench/bench_generate --seconds 60 --threads 2");
  CLI11_PARSE(app, argc, argv);
  try {
    use_all_cores(threads);
    reuse_freed_memory();  // as ha2g generate
    if (kern != "best") {
      const kernels::Isa isa = kern == "avx512" ? kernels::Isa::Avx512
                               : kern == "avx2" ? kernels::Isa::Avx2
                                                : kernels::Isa::Portable;
      if ((kern != "avx512" && kern != "avx2" && kern != "portable") || !kernels::set_gru_kernels(isa)) {
        std::fprintf(stderr, "error: --kernels %s: not available on this CPU (best|avx512|avx2|portable)\n", kern.c_str());
        return 2;
      }
    }
    ModelConfig cfg;  // published TED-Expressive sizes: hidden 300, 4 layers
    cfg.n_words = n_words;
    cfg.n_speakers = 1370;
    resolve_config(cfg);  // pose_dim 0 = the dataset's (126)
    torch::manual_seed(0);
    HA2GModel model(cfg);
    model->eval();
    model->set_gru_backend(backend == "stock" ? GruBackend::Stock : backend == "fast" ? GruBackend::Fast : GruBackend::Auto);
    const torch::Device dev = parse_device(device);
    model->to(dev);

    std::mt19937 rng(1);
    std::normal_distribution<float> nd(0.f, 0.05f);
    std::vector<float> x(size_t(seconds * 16000));
    for (size_t i = 0; i < x.size(); ++i) {
      double t = double(i) / 16000;
      x[i] = float(0.3 * std::sin(2 * M_PI * 180 * t) * (0.5 + 0.5 * std::sin(2 * M_PI * 3 * t))) + nd(rng);
    }
    GenerateOptions o;
    o.speaker = 1;
    // Warm-up (allocator, kernels), then the timed run.
    generate_from_audio(model, std::vector<float>(x.begin(), x.begin() + 16000 * 5), o);
    // The timed run: what generate_from_audio does for input of at least one chunk (the log-mel of the
    // whole input, then the chunks), spelled out to time the first chunk's frames.
    auto t0 = std::chrono::steady_clock::now();
    double first_s = 0;
    MelOptions gm;
    gm.n_mels = int(cfg.n_mels);
    gm.float16_output = true;
    const torch::Tensor gspec = log_mel_db_blockwise(x.data(), int64_t(x.size()), gm);
    GenerateResult r = generate_from_spectrogram(model, gspec, int64_t(x.size()), 16000, o, [&](const ChunkTrace& c) {
      if (c.index == 0) first_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    });
    if (dev.is_cuda()) torch::cuda::synchronize();
    double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // Breakdown: the front-end alone.
    auto t1 = std::chrono::steady_clock::now();
    MelOptions mo;
    mo.float16_output = true;
    log_mel_db_blockwise(x.data(), int64_t(x.size()), mo);
    double mel_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    std::printf("bench_generate: log-mel of %.0f s: %.2f s; network and chunking: %.2f s\n", seconds, mel_s,
                el - mel_s);
    {
      // Per-chunk split: audio encoder vs the 6-level cascade (5 calls each).
      torch::InferenceMode g;
      auto spec = torch::randn({1, cfg.n_mels, 70}).to(dev);
      auto vid = torch::ones({1}, torch::kInt64).to(dev);
      auto ta = std::chrono::steady_clock::now();
      AudioFeatures f;
      for (int i = 0; i < 5; ++i) f = model->encode_audio(spec, vid);
      double enc = std::chrono::duration<double>(std::chrono::steady_clock::now() - ta).count() / 5;
      CascadeInput in;
      in.audio = model->level_audio(f);
      in.text = torch::zeros({1, 34}, torch::kInt64).to(dev);
      in.vid = vid;
      in.seed = torch::zeros({1, 4, cfg.pose_dim}).to(dev);
      auto tc = std::chrono::steady_clock::now();
      for (int i = 0; i < 5; ++i) run_cascade(model, in, cfg.quirks);
      double cas = std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count() / 5;
      std::printf("bench_generate: per chunk: audio encoder %.1f ms, cascade %.1f ms\n", enc * 1e3, cas * 1e3);
    }
    std::printf(
        "bench_generate: %.0f s audio, %lld chunks, %lld frames, hidden %lld x %lld layers, %d threads, backend %s, "
        "device %s, kernels %s: %.2f s -> %.1fx real time; first frames after %.2f s; peak RSS %.0f MB\n",
        seconds, (long long)r.plan.n_chunks, (long long)r.normalized.size(0), (long long)cfg.hidden_size,
        (long long)cfg.n_layers, torch::get_num_threads(), backend.c_str(), device.c_str(), kernels::gru_kernels().name,
        el, seconds / el, first_s,
        peak_rss_mb());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
