// End-to-end tests of the ha2g executable: help, version, error lines and exit codes, and that the
// README's commands are the ones CI runs.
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
