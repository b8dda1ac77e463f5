// Subcommand registry of the `ha2g` CLI: each cmd_*.cpp registers itself with a static Command object.
#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace ha2g::cli {

// `setup` adds the subcommand's options to `app` and returns the function that runs it (exit code).
using Setup = std::function<std::function<int()>(CLI::App& app)>;

struct Command {
  Command(const char* name, const char* help, Setup setup);
};

struct CommandEntry {
  std::string name, help;
  Setup setup;
};
std::vector<CommandEntry>& commands();

}  // namespace ha2g::cli
