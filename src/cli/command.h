// Subcommand registry of the `ha2g` CLI: each cmd_*.cpp registers itself with a static Command object.
// The registry is the one source of the command table (`ha2g` alone, README) and of every --help.
#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace ha2g::cli {

// `setup` adds the subcommand's options to `app` and returns the function that runs it (exit code).
using Setup = std::function<std::function<int()>(CLI::App& app)>;

// How a command is shown in the command table and its --help.
struct Usage {
  const char* synopsis;  // what follows `ha2g <name>` in the table, e.g. "--audio FILE [--out DIR]"
  const char* summary;   // one line: what it does
  const char* example;   // a line that runs it (lines separated by '\n')
};

struct Command {
  Command(const char* name, Usage usage, const char* help, Setup setup);
};

struct CommandEntry {
  std::string name, help;
  Usage usage;
  Setup setup;
};
std::vector<CommandEntry>& commands();

// The command table: "  ha2g <name> <synopsis>\n      <summary>" for every command, or (markdown) the
// README's "| `ha2g <name> <synopsis>` | <summary> |" rows.
std::string command_table(bool markdown = false);

}  // namespace ha2g::cli
