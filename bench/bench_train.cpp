// Benchmark: HA2G training iterations per second (full published TED-Expressive config, batch 96 by default)
// on random inputs, before (epoch 0) and after the GAN warm-up (D step + GAN term).
// Usage: bench_train [--batch N] [--iters N] [--threads N] [--device cpu|cuda] [--hidden N] [--layers N]
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <CLI/CLI.hpp>

#include "common/error.h"
#include "common/runtime.h"
#include "model/config.h"
#include "model/ha2g_model.h"
#include "train/train_step.h"

using namespace ha2g;

int main(int argc, char** argv) {
  int64_t batch = 96, iters = 3, hidden = 300, layers = 4;
  int threads = 0;
  std::string device = "cpu";
  CLI::App app{
      "HA2G training iterations per second (the published TED-Expressive config, batch 96 by default, random\n"
      "inputs), before and after the GAN warm-up. The default size needs about 10 GB of memory."};
  app.add_option("--batch", batch, "batch size")->capture_default_str()->check(CLI::Range(1, 4096));
  app.add_option("--iters", iters, "timed iterations per phase")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--threads", threads, "CPU threads (0 = all cores)")->capture_default_str();
  app.add_option("--device", device, "cpu | cuda | cuda:N")->capture_default_str();
  app.add_option("--hidden", hidden, "GRU hidden size")->capture_default_str()->check(CLI::Range(1, 4096));
  app.add_option("--layers", layers, "GRU layers")->capture_default_str()->check(CLI::Range(1, 16));
  app.footer("\nExample (small and quick):\n  build/bench/bench_train --batch 8 --hidden 64 --layers 2 --iters 2");
  CLI11_PARSE(app, argc, argv);
  try {
    use_all_cores(threads);
    reuse_freed_memory();  // as ha2g train
    torch::Device dev = parse_device(device);
    torch::manual_seed(0);
    ModelConfig cfg;  // published TED-Expressive defaults
    cfg.hidden_size = hidden;
    cfg.n_layers = layers;
    cfg.n_words = 2000;
    cfg.n_speakers = 100;
    resolve_config(cfg);  // pose_dim 0 = the dataset's (126)
    HA2GModel model(cfg);
    model->to(dev);
    model->train();
    auto opt = train::make_optimizers(model, cfg);
    train::StepInputs in;
    in.spec = (torch::rand({batch, 128, 70}) * -80).to(dev);
    in.text = torch::randint(0, cfg.n_words, {batch, 34}, torch::kInt64).to(dev);
    in.target = (torch::randn({batch, 34, cfg.pose_dim}) * 0.1).to(dev);
    in.vid = torch::randint(1, cfg.n_speakers, {batch}, torch::kInt64).to(dev);
    std::printf("bench_train: device %s, %d threads, batch %lld, hidden %lld, layers %lld\n", device.c_str(),
                torch::get_num_threads(), (long long)batch, (long long)hidden, (long long)layers);
    for (int64_t epoch : {int64_t(0), cfg.loss_warmup + 1}) {
      train::StepOptions so;
      so.epoch = epoch;
      train::train_step(model, opt, in, so);  // warm-up (allocations, lazy init)
      if (dev.is_cuda()) torch::cuda::synchronize();
      auto t0 = std::chrono::steady_clock::now();
      for (int64_t i = 0; i < iters; ++i) train::train_step(model, opt, in, so);
      if (dev.is_cuda()) torch::cuda::synchronize();
      double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / double(iters);
      std::printf("  %-28s %8.3f s/iteration  %8.4f iterations/s  %8.1f samples/s\n",
                  epoch > cfg.loss_warmup ? "after warm-up (D step + GAN)" : "warm-up epochs (no D step)", s, 1.0 / s,
                  double(batch) / s);
    }
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    std::printf("bench_train: peak RSS %.0f MB\n", double(u.ru_maxrss) / 1024.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
