// `ha2g parity`: checks this build against fixtures produced by the published implementation.
#include <cstdio>
#include <set>

#include "cli/command.h"
#include "common/runtime.h"
#include "parity/parity.h"

namespace ha2g::cli {
namespace {

Command cmd("parity",
    {"PATH... [--strict]",
     "checks this build against the fixtures of the published code",
     "ha2g parity ../shared/parity --strict"},
            "Check this build against parity fixtures (safetensors files or folders, searched recursively).\n"
            "Prints one line per output: fixture, output, max |difference|, tolerance, PASS/FAIL.\n"
            "Fixture kinds not supported print SKIP; with --strict a SKIP is a failure. Exit status 1 on any FAIL.",
            [](CLI::App& app) {
              auto paths = std::make_shared<std::vector<std::string>>();
              auto strict = std::make_shared<bool>(false);
              app.add_option("paths", *paths, "fixture files or folders (e.g. ../shared/parity)")->required();
              app.add_flag("--strict", *strict, "treat unsupported fixture kinds (SKIP) as failures");
              return [=]() {
                use_all_cores();
                auto lines = parity::run_all(*paths, true);
                int pass = 0, failn = 0, skip = 0;
                std::set<std::string> skipped;
                for (const auto& l : lines) {
                  if (l.note.rfind("SKIP", 0) == 0) {
                    ++skip;
                    skipped.insert(l.note.substr(5));
                  } else if (l.pass) {
                    ++pass;
                  } else {
                    ++failn;
                  }
                }
                std::printf("parity: %d passed, %d failed, %d skipped\n", pass, failn, skip);
                if (failn > 0 || (*strict && skip > 0)) return 1;
                return 0;
              };
            });

}  // namespace
}  // namespace ha2g::cli
