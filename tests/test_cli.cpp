// End-to-end tests of the ha2g executable: help, version, error lines and exit codes, and that the
// README's commands are the ones CI runs.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "testing.h"

using ha2g::test::binary_dir;
using ha2g::test::run;
using ha2g::test::source_dir;

namespace {
std::string exe() { return binary_dir() + "/ha2g"; }
std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

TEST(Cli, HelpAndVersion) {
  std::string out;
  EXPECT_EQ(run(exe() + " --help", &out), 0);
  EXPECT_NE(out.find("parity"), std::string::npos);
  EXPECT_EQ(run(exe() + " --version", &out), 0);
  EXPECT_NE(out.find("ha2g "), std::string::npos);
  EXPECT_EQ(run(exe() + " parity --help", &out), 0);
  EXPECT_NE(out.find("--strict"), std::string::npos);
}

TEST(Cli, ErrorsAreOneLineWithNonZeroExit) {
  std::string out;
  EXPECT_NE(run(exe() + " parity /nonexistent/fixture.safetensors", &out), 0);
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
  EXPECT_NE(out.find("/nonexistent/fixture.safetensors"), std::string::npos);
  EXPECT_NE(run(exe() + " no-such-command", &out), 0);
  EXPECT_NE(out.find("error:"), std::string::npos);
  // A hostile fixture file: reported as a failure line, not a crash.
  std::string d = ha2g::test::temp_dir("cli");
  { std::ofstream(d + "/bad.safetensors") << "\xff\xff\xff\xff\xff\xff\xff\x7f{}"; }
  int rc = run(exe() + " parity " + d + "/bad.safetensors", &out);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("FAIL"), std::string::npos) << out;
}

// The README starts with exactly two commands in a ```sh block: setup+main job, then the test suite,
// and .ci/run runs that same test command.
TEST(Readme, CiRunsTheReadmeTestCommand) {
  std::string readme = slurp(source_dir() + "/README.md");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(readme, m, std::regex("```sh\n([^`]*)```"))) << "README has no ```sh block";
  std::vector<std::string> cmds;
  std::istringstream lines(m[1].str());
  for (std::string l; std::getline(lines, l);)
    if (!l.empty()) cmds.push_back(l);
  ASSERT_EQ(cmds.size(), 2u) << "the quick start must be exactly two commands";
  std::string ci = slurp(source_dir() + "/.ci/run");
  EXPECT_NE(ci.find(cmds[1]), std::string::npos) << ".ci/run must run the README's test command: " << cmds[1];
  EXPECT_NE(cmds[0].find("scripts/setup.sh"), std::string::npos);
}

namespace {
// The registered commands, from the table `ha2g` prints ("  ha2g <name> ..." lines).
std::vector<std::string> registered_commands() {
  std::string out;
  run(exe(), &out);
  std::vector<std::string> names;
  std::istringstream lines(out);
  for (std::string l; std::getline(lines, l);)
    if (l.rfind("  ha2g ", 0) == 0) names.push_back(l.substr(7, l.find(' ', 7) - 7));
  return names;
}
}  // namespace

// `ha2g` alone prints the command table (not "A subcommand is required"); every command's --help has an
// example line that starts with `ha2g <command>`.
TEST(Cli, CommandTableAndExamplesFromTheRegistry) {
  std::string out;
  EXPECT_EQ(run(exe(), &out), 0) << out;
  EXPECT_NE(out.find("Commands:"), std::string::npos) << out;
  const std::vector<std::string> names = registered_commands();
  for (const char* must : {"generate", "say", "render", "import", "dataset", "train", "train-ae", "evaluate",
                           "evaluate-motion", "parity", "model", "version", "transcribe", "serve"})
    EXPECT_NE(std::find(names.begin(), names.end(), must), names.end()) << must;
  std::string help;
  EXPECT_EQ(run(exe() + " --help", &help), 0);
  EXPECT_NE(help.find("Commands:"), std::string::npos) << help;
  for (const auto& n : names) {
    SCOPED_TRACE(n);
    EXPECT_EQ(run(exe() + " " + n + " --help", &out), 0) << out;
    const size_t e = out.find("Example:\n  ha2g " + n);
    EXPECT_NE(e, std::string::npos) << out;
  }
}

TEST(Cli, VersionReportsTheBuild) {
  std::string out, out2;
  EXPECT_EQ(run(exe() + " --version", &out), 0);
  EXPECT_EQ(run(exe() + " version", &out2), 0);
  EXPECT_EQ(out, out2);
  for (const char* k : {"ha2g ", "LibTorch 1.", "BLAS: ", "CPU: ", "LibTorch kernels: ", "FFmpeg ", "libsndfile"})
    EXPECT_NE(out.find(k), std::string::npos) << k << " in\n" << out;
}

// README's command table is the registry's (regenerate it with `build/ha2g --commands-markdown`).
TEST(Readme, CommandTableIsTheRegistry) {
  std::string table;
  ASSERT_EQ(run(exe() + " --commands-markdown", &table), 0);
  std::string readme = slurp(source_dir() + "/README.md");
  EXPECT_NE(readme.find(table), std::string::npos)
      << "README's command table differs from the registry; paste the output of `build/ha2g --commands-markdown`:\n"
      << table;
}

// Any `ha2g <word>` a source file tells the user to run names a registered command (cmd_evaluate.cpp
// once pointed to `ha2g build-dataset`, which never existed).
TEST(Cli, SourcesOnlyMentionCommandsThatExist) {
  const std::vector<std::string> names = registered_commands();
  ASSERT_FALSE(names.empty());
  const std::regex mention("ha2g ([a-z][a-z-]+)");
  int checked = 0;
  for (const char* sub : {"src", "docs", "bench", "scripts"}) {
    for (auto& e : std::filesystem::recursive_directory_iterator(source_dir() + "/" + sub)) {
      const std::string ext = e.path().extension().string();
      if (!e.is_regular_file() || (ext != ".cpp" && ext != ".h" && ext != ".md" && ext != ".sh")) continue;
      const std::string text = slurp(e.path().string());
      for (std::sregex_iterator it(text.begin(), text.end(), mention), end; it != end; ++it) {
        const std::string word = (*it)[1];
        if (std::find(names.begin(), names.end(), word) != names.end()) {
          ++checked;
          continue;
        }
        // "ha2g and ..." in prose, file names like ha2g_default: only command-like uses count.
        const size_t at = size_t(it->position());
        const bool command_like = at > 0 && (text[at - 1] == '`' || text[at - 1] == '(' || text[at - 1] == '"' ||
                                             text[at - 1] == '\'' || (at >= 6 && text.compare(at - 6, 6, "build/") == 0));
        EXPECT_FALSE(command_like) << e.path() << ": `ha2g " << word << "` is not a command";
      }
    }
  }
  EXPECT_GT(checked, 10);
}

// Every benchmark explains itself and refuses what it does not know (bench_train --help once started a
// 10 GB benchmark).
TEST(Bench, EveryBenchmarkHonoursHelpAndRefusesUnknownFlags) {
  const std::string dir = binary_dir() + "/bench";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "benchmarks not built";
  int n = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("bench_", 0) != 0 || !e.is_regular_file() || (e.status().permissions() & std::filesystem::perms::owner_exec) == std::filesystem::perms::none)
      continue;
    SCOPED_TRACE(name);
    ++n;
    std::string out;
    EXPECT_EQ(run("timeout 30 " + e.path().string() + " --help", &out), 0) << out;
    EXPECT_NE(out.find("Example"), std::string::npos) << out;
    EXPECT_NE(run("timeout 30 " + e.path().string() + " --no-such-flag", &out), 0) << out;
    EXPECT_EQ(out.find("bench_train: device"), std::string::npos) << "started running: " << out;
  }
  EXPECT_GE(n, 3);
}
