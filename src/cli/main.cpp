// Entry point of the `ha2g` CLI: builds the subcommands from the registry, parses, runs, and turns errors
// into one line. `ha2g` alone prints the command table; `ha2g --version` the build (app/build_info.h).
#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include "app/build_info.h"
#include "cli/command.h"
#include "common/error.h"
#include "ha2g/version.h"
#include "train/distributed.h"

namespace ha2g::cli {

std::vector<CommandEntry>& commands() {
  static std::vector<CommandEntry> list;
  return list;
}

Command::Command(const char* name, Usage usage, const char* help, Setup setup) {
  commands().push_back({name, help, usage, std::move(setup)});
}

std::string command_table(bool markdown) {
  std::string out;
  if (markdown) out = "| command | what it does |\n|---|---|\n";
  std::vector<const CommandEntry*> sorted;  // by name: independent of the link order of the cmd_*.cpp files
  for (const auto& c : commands()) sorted.push_back(&c);
  std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) { return a->name < b->name; });
  for (const CommandEntry* e : sorted) {
    const CommandEntry& c = *e;
    std::string line = "ha2g " + c.name;
    if (c.usage.synopsis && *c.usage.synopsis) line += std::string(" ") + c.usage.synopsis;
    if (markdown) {
      std::string cell;  // a literal | inside a table cell must be escaped
      for (char ch : line) cell += ch == '|' ? std::string("\\|") : std::string(1, ch);
      out += "| `" + cell + "` | " + c.usage.summary + " |\n";
    } else {
      out += "  " + line + "\n      " + c.usage.summary + "\n";
    }
  }
  return out;
}

}  // namespace ha2g::cli

namespace {
// The one error line; a data-parallel worker also leaves it for its launcher (TORCHELASTIC_ERROR_FILE).
int report(const std::string& what) {
  std::fprintf(stderr, "error: %s\n", what.c_str());
  ha2g::train::dist::record_error(what.substr(0, what.find('\n')));
  return 1;
}

const char* kAbout =
    "ha2g " HA2G_VERSION " — HA2G co-speech gesture generation (Liu et al., CVPR 2022) on LibTorch.\n"
    "Speech in (any audio or video file), 3D upper-body gestures with fingers out (43 keypoints, 15 fps) as\n"
    "MP4, BVH, JSON and NPY; plus training, evaluation (FGD, BC, Diversity), dataset building and import of\n"
    "published checkpoints.\n";

void print_table() {
  std::printf("%s\nUsage: ha2g <command> [options]\n\nCommands:\n%s\n", kAbout, ha2g::cli::command_table().c_str());
  std::printf("Run 'ha2g <command> --help' for a command's options and an example, 'ha2g --version' for the build.\n");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ha2g::cli;
  if (argc == 1) {
    print_table();
    return 0;
  }
  CLI::App app{kAbout};
  app.set_version_flag("--version", [] { return ha2g::build_info(); });
  // Regenerates README's command table (tests/test_cli.cpp checks README against it).
  bool markdown = false;
  app.add_flag("--commands-markdown", markdown, "print the command table as markdown (README) and exit")
      ->group("");
  app.require_subcommand(0, 1);
  std::map<std::string, std::function<int()>> runners;
  std::vector<std::pair<CLI::App*, std::string>> subs;
  for (auto& c : commands()) {
    CLI::App* sub = app.add_subcommand(c.name, c.usage.summary);
    sub->description(c.help);
    std::string ex = "\nExample:\n";
    std::istringstream lines(c.usage.example ? c.usage.example : "");
    for (std::string l; std::getline(lines, l);) ex += "  " + l + "\n";
    sub->footer(ex);
    runners[c.name] = c.setup(*sub);
    subs.push_back({sub, c.name});
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    if (app.get_subcommands().empty()) {  // `ha2g --help`: the command table, not CLI11's list
      print_table();
      return 0;
    }
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --version
    std::fprintf(stderr, "error: %s\n", e.what());
    std::fprintf(stderr, "Run with --help for usage.\n");
    return 2;
  }
  if (markdown) {
    std::printf("%s", command_table(true).c_str());
    return 0;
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
  print_table();  // options but no command
  return 2;
}
