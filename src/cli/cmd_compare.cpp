// `ha2g compare`: HA2G and the baselines evaluated on the same windows with the same seed and FGD network;
// the results table and the seed's Fig. 1 (BC against the threshold, one curve per method + ground truth).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>

#include "cli/any_model.h"
#include "cli/command.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/runtime.h"
#include "data/loader.h"
#include "data/store.h"
#include "eval/compare.h"
#include "render/plot.h"

namespace ha2g::cli {
namespace {

struct CompareArgs {
  std::vector<std::string> models;
  std::string data, ae, split = "val", out = "compare", device = "cpu";
  uint64_t seed = 0;
  int64_t batch_size = 0, limit = 0;
  bool keep_last = false, no_ground_truth = false, quiet = false;
  int workers = 2, threads = 0;
};

int run_compare(const CompareArgs& a) {
  require(!a.models.empty(), "--models", "no model given");
  use_all_cores(a.threads);
  reuse_freed_memory();
  const torch::Device dev = parse_device(a.device);
  FeatureNet ae = load_feature_net_file(a.ae, dev);
  auto ds = data::Dataset::open(a.data);

  std::vector<eval::CompareRow> rows;
  std::set<std::string> labels;
  eval::EvalOptions o0;
  std::unique_ptr<ModelConfig> first_cfg;
  for (const auto& spec : a.models) {
    // "LABEL=FILE" names the method; a plain FILE is named after its kind.
    const std::string path = model_spec_path(spec);
    AnyModel m = load_any_model(path, dev);
    const std::string label = model_spec_label(spec, m.config().model, labels);
    if (!first_cfg) first_cfg = std::make_unique<ModelConfig>(m.config());
    // The same windows, seed and batches for every method; each with its own quirks (what it was trained with).
    eval::EvalOptions o;
    o.split = a.split;
    o.batch_size = a.batch_size > 0 ? a.batch_size : first_cfg->eval_batch_size;
    o.drop_last = !a.keep_last;
    o.limit = a.limit;
    o.seed = a.seed;
    o.quirks = m.config().quirks;
    o.bc_sweep = true;
    o.workers = a.workers;
    o.progress = !a.quiet;
    o.device = dev;
    if (rows.empty()) o0 = o;
    if (!a.quiet) std::fprintf(stderr, "compare: %s (%s)\n", label.c_str(), path.c_str());
    rows.push_back({label, path, m.evaluate(ae, ds, o)});
  }
  if (!a.no_ground_truth) {
    // The dataset's own windows through the same protocol: the ground truth's BC curve and Diversity.
    if (!a.quiet) std::fprintf(stderr, "compare: ground truth\n");
    eval::EvalOptions o = o0;
    o.quirks = first_cfg->quirks;
    rows.push_back({"Ground truth", "",
                    eval::evaluate(
                        *first_cfg, [&](const data::Batch& b, torch::Generator&) { return b.poses.to(dev); }, ae, ds,
                        {}, o)});
  }

  ensure_dir(a.out);
  auto at = [&](const char* name) { return (std::filesystem::path(a.out) / name).string(); };
  const std::string md = at("compare.md"), csv = at("compare.csv"), js = at("compare.json"),
                    fcsv = at("bc_threshold.csv"), fpng = at("bc_threshold.png");
  const std::string table = eval::compare_markdown(rows);
  write_bytes_atomic(md, table);
  eval::write_compare_csv(csv, rows);
  write_file_atomic(js, [&](std::ostream& os) { os << eval::compare_json(rows).dump(2) << "\n"; });
  eval::write_bc_curves_csv(fcsv, rows);
  write_line_plot_png(fpng, eval::bc_curves_plot(rows, "BC vs. motion-beat threshold (" + a.split + ")"));
  std::printf("%s", table.c_str());
  for (const auto& p : {md, csv, js, fcsv, fpng}) std::printf("wrote %s\n", p.c_str());
  return 0;
}

Command compare_cmd(
    "compare",
    {"--models A,B,... --data DIR --ae AE [--split val|test] [--out DIR]",
     "HA2G and the baselines on the same windows: the results table (md/csv/json) and the BC-vs-threshold figure",
     "ha2g compare --models ha2g=run1/best.safetensors,s2g=s2g/best.safetensors --data synth --ae ae.safetensors --out cmp"},
    "Evaluate several models (HA2G and the baselines, any mix) on the same windows with the same seed and FGD\n"
    "network, as `ha2g evaluate` does each: writes <out>/compare.md, compare.csv, compare.json (the results table:\n"
    "FGD, BC both variants, Diversity both pairings, L1) and <out>/bc_threshold.csv / .png (the paper's Fig. 1:\n"
    "BC against the threshold 0.01..0.30, one curve per method and the ground truth's).",
    [](CLI::App& app) {
      auto a = std::make_shared<CompareArgs>();
      app.add_option("--models", a->models, "model files, comma-separated; LABEL=FILE names a method")
          ->required()
          ->delimiter(',');
      app.add_option("--data", a->data, "built dataset folder")->required();
      app.add_option("--ae", a->ae, "FGD feature network file (ha2g train-ae or ha2g import; MotionAE or EmbeddingNet, kind read from the file)")->required();
      app.add_option("--split", a->split, "val | test | train")->default_val("val")
          ->check(CLI::IsMember({"val", "test", "train"}));
      app.add_option("--seed", a->seed, "random seed (the same for every method)")->default_val(0);
      app.add_option("--out", a->out, "output folder")->default_val("compare");
      app.add_option("--batch-size", a->batch_size, "evaluation batch size (default: the first model's config)");
      app.add_flag("--keep-last", a->keep_last, "also evaluate the last partial batch (published: dropped)");
      app.add_option("--limit", a->limit, "only the first N windows (0 = all)")->default_val(0);
      app.add_flag("--no-ground-truth", a->no_ground_truth, "leave out the ground truth's row and curve");
      app.add_option("--device", a->device, "cpu | cuda | cuda:N")->default_val("cpu");
      app.add_option("--workers", a->workers, "data loader threads")->default_val(2);
      app.add_option("--threads", a->threads, "CPU threads (0 = all cores)")->default_val(0);
      app.add_flag("-q,--quiet", a->quiet, "no progress bars");
      return [a]() { return run_compare(*a); };
    });

}  // namespace
}  // namespace ha2g::cli
