// Entry point of the `ha2g` CLI: builds the subcommands, parses, runs, and turns errors into one line.
#include <cstdio>
#include <map>

#include "cli/command.h"
#include "common/error.h"
#include "ha2g/version.h"
#include "train/distributed.h"

namespace ha2g::cli {

std::vector<CommandEntry>& commands() {
  static std::vector<CommandEntry> list;
  return list;
}

Command::Command(const char* name, const char* help, Setup setup) { commands().push_back({name, help, std::move(setup)}); }

}  // namespace ha2g::cli

namespace {
// The one error line; a data-parallel worker also leaves it for its launcher (TORCHELASTIC_ERROR_FILE).
int report(const std::string& what) {
  std::fprintf(stderr, "error: %s\n", what.c_str());
  ha2g::train::dist::record_error(what.substr(0, what.find('\n')));
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace ha2g::cli;
  CLI::App app{
      "ha2g " HA2G_VERSION " — HA2G co-speech gesture generation (Liu et al., CVPR 2022) on LibTorch.\n"
      "Speech in, 3D upper-body gestures with fingers out (43 keypoints, 15 fps) as MP4, BVH, JSON and NPY;\n"
      "plus training, evaluation (FGD, BC, Diversity), dataset building and import of published checkpoints.\n"
      "Run 'ha2g <command> --help' for the options of a command."};
  app.set_version_flag("--version", std::string("ha2g ") + HA2G_VERSION);
  app.require_subcommand(1);
  std::map<std::string, std::function<int()>> runners;
  std::vector<std::pair<CLI::App*, std::string>> subs;
  for (auto& c : commands()) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    runners[c.name] = c.setup(*sub);
    subs.push_back({sub, c.name});
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "error: %s\n", e.what());
    std::fprintf(stderr, "Run with --help for usage.\n");
    return 2;
  }
  for (auto& [sub, name] : subs) {
    if (!sub->parsed()) continue;
    try {
      return runners[name]();
    } catch (const ha2g::Error& e) {
      return report(e.what());
    } catch (const c10::Error& e) {
      return report(e.what_without_backtrace());
    } catch (const std::exception& e) {
      return report(e.what());
    }
  }
  return 0;
}
