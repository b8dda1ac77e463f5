// Hostile and broken inputs end to end (issue #14): the `ha2g` commands on crafted files (one-line error,
// no crash or hang), model files and checkpoint configs sized before a model is built, manifest paths
// outside the clips folder, `ha2g dataset verify`, and crash-safe training — `ha2g train` killed with
// SIGKILL at random moments ten times, resumed each time from its last good state.
#include <torch/torch.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <thread>

#include "bounded.h"
#include "builders.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "convert/import.h"
#include "data/build.h"
#include "data/synth.h"
#include "io/safetensors.h"
#include "model/config.h"
#include "modelfile/model_file.h"
#include "small_dataset.h"
#include "testing.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

extern char** environ;

using namespace ha2g;
namespace fs = std::filesystem;
using test::run_bounded;
using test::starts_with;

namespace {

std::string exe() { return test::binary_dir() + "/ha2g"; }

void write(const std::string& path, const std::string& bytes) {
  std::ofstream o(path, std::ios::binary | std::ios::trunc);
  o.write(bytes.data(), std::streamsize(bytes.size()));
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A synthetic corpus and its dataset, shared by the tests below (built once).
class HostileData : public ::testing::Test {
 protected:
  static inline std::string root, clips, dataset, setup_error;
  static void SetUpTestSuite() {
    root = test::temp_dir("hostile");
    try {
      data::SynthOptions so;
      so.minutes = 1.0;
      so.speakers = 2;
      so.seed = 11;
      so.clip_seconds = 7;
      so.progress = false;
      clips = root + "/clips";
      data::synth_corpus(clips, so);
      data::BuildOptions bo;
      bo.progress = false;
      dataset = root + "/dataset";
      data::build_dataset(clips, dataset, bo);
    } catch (const std::exception& e) {
      setup_error = e.what();
    }
  }
  static void TearDownTestSuite() { fs::remove_all(root); }
  void SetUp() override { ASSERT_TRUE(setup_error.empty()) << "synthetic corpus: " << setup_error; }
};

}  // namespace

// ---- finding 3: models sized from the file's config before they are built --------------------------------

// A 300-byte-config model file whose metadata claims 5e7 words × 4096: HA2GModel used to be built from it
// (terabytes) before any tensor was compared.
TEST(HostileModelFile, HugeVocabularyConfigIsRefusedUnbuilt) {
  const std::string d = test::temp_dir("huge_model");
  ModelConfig c;
  c.n_words = 50000000;
  c.wordembed_dim = 4096;
  c.n_speakers = 3;
  std::map<std::string, std::string> meta{{"format", kModelFileFormat}, {"version", "1"},
                                          {"config", config_to_json(c).dump()}, {"words", "[]"}, {"speakers", "[]"}};
  save_safetensors(d + "/m.safetensors", {{"g1.out.0.weight", torch::zeros({2, 2})}}, meta);
  std::string r = run_bounded([&] { (void)load_model_file(d + "/m.safetensors"); }, uint64_t(1) << 30, 60);
  EXPECT_TRUE(starts_with(r, "error: ")) << r;
  EXPECT_NE(r.find("the config describes a model"), std::string::npos) << r;
  // The metadata alone is still readable (ha2g model info).
  ModelConfig back;
  (void)read_model_file_info(d + "/m.safetensors", &back);
  EXPECT_EQ(back.n_words, 50000000);
  fs::remove_all(d);
}

// ---- finding 10: float args of a checkpoint that do not fit an integer field ----------------------------

// {"n_layers": 1e300}: int64_t(1e300) is undefined behaviour (in practice INT64_MIN, then an error).
// Now the key is reported as not mapped and the default kept.
TEST(HostileImport, OutOfRangeFloatArgsAreNotCast) {
  convert::PublishedCheckpoint ck;
  ck.source = "crafted.bin";
  ck.args = {{"n_layers", 1e300}, {"hidden_size", 16}, {"epochs", 7.0}};
  ck.pose_dim = 126;
  // Tensors enough for the model the args describe (the size check compares the two).
  for (int k = 1; k <= 6; ++k) ck.state_dicts["gen_dict_" + std::to_string(k)] = {{"x", torch::zeros({1 << 20})}};
  std::vector<std::string> unmapped;
  ModelConfig cfg;
  try {
    cfg = convert::config_from_published(ck, {}, &unmapped);
  } catch (const Error& e) {
    FAIL() << e.what();
  }
  EXPECT_EQ(cfg.n_layers, ModelConfig{}.n_layers);
  EXPECT_EQ(cfg.epochs, 7);
  EXPECT_NE(std::find(unmapped.begin(), unmapped.end(), "n_layers (type)"), unmapped.end());
}

// ---- the CLI on crafted files: one line, non-zero exit, no crash, no hang ---------------------------------

TEST(HostileCli, ImportInfoOnAnArgsBombFailsFast) {
  const std::string d = test::temp_dir("cli_bomb");
  craft::Pickle bomb;
  craft::doubling_tuple(bomb, 40);
  const std::string extra = bomb.b.substr(2) + craft::Pickle().str("bomb").b.substr(2) + craft::Pickle().get(40).b.substr(2);
  write(d + "/c.bin", craft::published_checkpoint(6, extra));
  std::string out;
  const int rc = test::run("timeout 30 " + exe() + " import " + d + "/c.bin --info", &out);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_NE(out.find("bytes of JSON"), std::string::npos) << out;
  fs::remove_all(d);
}

// `mean_pose: &a [0.0, *a]` made `ha2g train` die of a stack overflow (SIGSEGV).
TEST(HostileCli, TrainWithASelfAliasConfigFailsCleanly) {
  const std::string d = test::temp_dir("cli_alias");
  write(d + "/c.yml", "mean_pose: &a [0.0, *a]\n");
  std::string out;
  const int rc = test::run("timeout 30 " + exe() + " train --config " + d + "/c.yml --data " + d + "/none --out " + d + "/out", &out);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_NE(out.find("aliases"), std::string::npos) << out;
  fs::remove_all(d);
}

TEST(HostileCli, DatasetVerifyPassesACleanDatasetAndFailsADamagedOne) {
  const std::string d = test::temp_dir("cli_verify");
  craft::write_small_dataset(d + "/ds", 2);
  std::string out;
  EXPECT_EQ(test::run(exe() + " dataset verify -q " + d + "/ds", &out), 0) << out;
  EXPECT_NE(out.find("6 records"), std::string::npos) << out;
  EXPECT_NE(out.find(": OK"), std::string::npos) << out;
  const std::string b = slurp(d + "/ds/data.mdb");
  write(d + "/ds/data.mdb", b.substr(0, b.size() - 4096));
  EXPECT_EQ(test::run(exe() + " dataset verify -q " + d + "/ds", &out), 1) << out;
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_NE(out.find("truncated"), std::string::npos) << out;
  fs::remove_all(d);
}

// ---- finding 10: manifest paths leading out of the clips folder ---------------------------------------------

TEST_F(HostileData, ManifestPathsOutsideTheClipsFolderAreReportedOrRefused) {
  const std::string c2 = root + "/clips_outside";
  fs::remove_all(c2);
  fs::create_directories(c2);
  fs::create_directories(root + "/elsewhere");
  auto specs = data::read_manifest(clips);
  for (auto& s : specs) {
    for (std::string* f : {&s.audio, &s.keypoints, &s.words_file})
      if (!f->empty()) fs::copy_file(clips + "/" + *f, c2 + "/" + *f, fs::copy_options::overwrite_existing);
  }
  // The first clip's audio lives outside the folder now.
  fs::rename(c2 + "/" + specs[0].audio, root + "/elsewhere/" + specs[0].audio);
  specs[0].audio = "../elsewhere/" + specs[0].audio;
  data::write_manifest(c2, specs);
  data::BuildOptions bo;
  bo.progress = false;
  auto report = data::build_dataset(c2, root + "/ds_outside", bo);
  ASSERT_TRUE(report.contains("clips_outside_root")) << report.dump();
  EXPECT_EQ(report["clips_outside_root"]["count"].get<int64_t>(), 1);
  EXPECT_NE(report["clips_outside_root"]["paths"][0].get<std::string>().find("../elsewhere/"), std::string::npos);
  bo.clips_root_only = true;
  try {
    data::build_dataset(c2, root + "/ds_refused", bo);
    ADD_FAILURE() << "--clips-root-only accepted a path outside the folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the clips folder"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(root + "/ds_refused"));
}

// ---- crash-safe training --------------------------------------------------------------------------------

namespace {

struct Proc {
  pid_t pid = -1;
};

// Starts `ha2g` with `args`, stdout+stderr to `log`.
Proc spawn_ha2g(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> a{exe()};
  a.insert(a.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  Proc p;
  if (posix_spawn(&p.pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) p.pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return p;
}

// The highest N of the "epoch N: ..." lines (printed after epoch N's state was saved); -1 when none.
int64_t last_logged_epoch(const std::string& log) {
  std::regex re("(^|\n)epoch ([0-9]+): train loss");
  int64_t last = -1;
  const std::string s = slurp(log);
  for (auto it = std::sregex_iterator(s.begin(), s.end(), re); it != std::sregex_iterator(); ++it)
    last = std::max<int64_t>(last, std::stoll((*it)[2].str()));
  return last;
}

// The epoch a resumed run started at ("train: resuming DIR at epoch E").
int64_t resumed_at(const std::string& log) {
  std::smatch m;
  const std::string s = slurp(log);
  return std::regex_search(s, m, std::regex("resuming .* at epoch ([0-9]+)")) ? std::stoll(m[1].str()) : -1;
}

// Every non-temporary file of a run folder is whole: safetensors parse (their digests match), and the
// metrics lines parse except possibly a torn last one.
void expect_no_corrupt_file(const std::string& out, const std::string& when) {
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    if (is_temp_name(name)) continue;
    if (e.path().extension() == ".safetensors") {
      EXPECT_NO_THROW(load_safetensors(e.path().string())) << when << ": " << name << " is damaged";
    } else if (name == "metrics.jsonl") {
      std::istringstream in(slurp(e.path().string()));
      std::vector<std::string> lines;
      for (std::string l; std::getline(in, l);)
        if (!l.empty()) lines.push_back(l);
      for (size_t i = 0; i + 1 < lines.size(); ++i)
        EXPECT_NO_THROW((void)nlohmann::json::parse(lines[i])) << when << ": metrics line " << i;
    }
  }
}

}  // namespace

// kill -9 at ten random moments (startup, validation, an iteration, while a checkpoint is written): every
// time no file is damaged and the resumed run starts at the epoch after the last one it reported saved,
// so at most the epoch in progress is lost; the run then completes as one. The moments are drawn from the
// run's own pace (startup + one epoch, measured as it goes), so the test means the same on a quiet and on
// a loaded machine.
TEST_F(HostileData, TrainingSurvivesKillNineAtRandomMoments) {
  const std::string out = root + "/killed";
  fs::remove_all(out);
  const int64_t epochs = 8;
  const std::vector<std::string> base{"train", "--config", test::source_dir() + "/configs/tiny.yml", "--set", "batch_size=2",
                                      "--data", dataset, "--out", out, "--epochs", std::to_string(epochs),
                                      "--limit-train", "2", "--limit-val", "2", "--workers", "0", "--seed", "1",
                                      "--threads", "1", "--no-progress"};
  std::mt19937 rng(20240514);
  std::uniform_real_distribution<double> frac(0.05, 1.0);
  double cycle = 4.0;  // seconds from start to the first saved epoch; re-measured from every run
  int64_t saved = 0;   // epochs known to be saved (from the killed runs' logs)
  int kills = 0, runs = 0;
  for (; kills < 10 && runs < 40; ++runs) {
    std::vector<std::string> args = base;
    bool any = false;  // a run folder with anything but temporaries in it is resumed
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(out, ec))
      any = any || !is_temp_name(e.path().filename().string());
    if (any) args.push_back("--resume");
    fs::create_directories(out);
    const std::string log = out + ".log" + std::to_string(runs);
    const auto t0 = std::chrono::steady_clock::now();
    Proc p = spawn_ha2g(args, log);
    ASSERT_GT(p.pid, 0);
    const double delay = frac(rng) * cycle;
    int st = 0;
    pid_t done = 0;
    double seen_epoch = -1;
    for (double t = 0; t < delay && done == 0;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      done = ::waitpid(p.pid, &st, WNOHANG);
      t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (seen_epoch < 0 && last_logged_epoch(log) >= 0) seen_epoch = t;
    }
    if (done == 0) {
      ::kill(p.pid, SIGKILL);
      ::waitpid(p.pid, &st, 0);
      ++kills;
    } else {
      ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(log);
    }
    if (seen_epoch > 0) cycle = seen_epoch;
    else cycle *= 1.3;  // not even one epoch yet: allow more time next run
    if (any) {
      const int64_t at = resumed_at(log);
      if (at >= 0) EXPECT_GE(at, saved) << "run " << runs << " lost a saved epoch:\n" << slurp(log);
    }
    saved = std::max(saved, last_logged_epoch(log) + 1);
    std::printf("kill test: run %d %s after %.2f s (cycle %.2f s), %lld epoch(s) saved\n", runs,
                done ? "finished" : "killed", delay, cycle, (long long)saved);
    expect_no_corrupt_file(out, "after run " + std::to_string(runs));
    if (done != 0) break;  // finished before the kill: nothing left to interrupt
  }
  EXPECT_EQ(kills, 10);
  // Let it finish.
  const std::string log = out + ".final";
  std::vector<std::string> args = base;
  args.push_back("--resume");
  Proc p = spawn_ha2g(args, log);
  int st = 0;
  ::waitpid(p.pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(log);
  EXPECT_GE(resumed_at(log), saved) << slurp(log);
  expect_no_corrupt_file(out, "at the end");
  TensorFile last = load_safetensors(out + "/last.safetensors");
  EXPECT_EQ(last.meta("next_epoch"), std::to_string(epochs));
  // One metrics line per epoch, in order, then the final validation; no temporaries left behind.
  std::istringstream in(slurp(out + "/metrics.jsonl"));
  std::vector<nlohmann::json> m;
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) m.push_back(nlohmann::json::parse(l));
  ASSERT_EQ(m.size(), size_t(epochs + 1));
  for (int64_t e = 0; e < epochs; ++e) EXPECT_EQ(m[size_t(e)]["epoch"].get<int64_t>(), e);
  for (const auto& e : fs::directory_iterator(out)) EXPECT_FALSE(is_temp_name(e.path().filename().string())) << e.path();
  EXPECT_NO_THROW(load_model_file(out + "/best.safetensors"));
  std::printf("kill test: %d kills over %d runs; %lld epochs saved before the final run\n", kills, runs, (long long)saved);
}

// A damaged newest state (a flipped byte the digest catches) falls back to the previous one.
TEST_F(HostileData, ResumeFallsBackToThePreviousGoodState) {
  const std::string out = root + "/fallback";
  fs::remove_all(out);
  train::TrainOptions o;
  o.config = load_model_config(test::source_dir() + "/configs/tiny.yml");
  apply_config_override(o.config, "batch_size=2");
  o.data_dir = dataset;
  o.out_dir = out;
  o.epochs = 2;
  o.seed = 1;
  o.limit_train = 2;
  o.limit_val = 2;
  o.workers = 0;
  o.progress = false;
  o.quiet = true;
  train::run_training(o);
  ASSERT_TRUE(fs::exists(out + "/last.prev.safetensors"));
  EXPECT_EQ(load_safetensors(out + "/last.prev.safetensors").meta("next_epoch"), "1");
  std::string b = slurp(out + "/last.safetensors");
  b[b.size() - 100] ^= 0x10;
  write(out + "/last.safetensors", b);
  EXPECT_THROW(load_safetensors(out + "/last.safetensors"), Error);
  o.resume = true;
  o.epochs = 3;
  auto s = train::run_training(o);
  EXPECT_EQ(s.first_epoch, 1);  // from last.prev: one epoch repeated, nothing lost beyond it
  EXPECT_EQ(load_safetensors(out + "/last.safetensors").meta("next_epoch"), "3");
  // Both damaged: an error that names both, not a start from scratch.
  for (const char* f : {"/last.safetensors", "/last.prev.safetensors"}) {
    std::string x = slurp(out + f);
    x[x.size() - 100] ^= 0x10;
    write(out + f, x);
  }
  try {
    train::run_training(o);
    ADD_FAILURE() << "resumed from damaged states";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no usable training state"), std::string::npos) << e.what();
  }
}
