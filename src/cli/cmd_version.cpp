// `ha2g version`: the same report as `ha2g --version` (ha2g, LibTorch, BLAS, CPU features, media libraries).
#include <cstdio>

#include "app/build_info.h"
#include "cli/command.h"

namespace ha2g::cli {
namespace {

Command version_cmd("version",
                    {"", "the version, LibTorch, the BLAS in use, the CPU features used, the media libraries",
                     "ha2g version"},
                    "Print what this build runs on (the same as ha2g --version): attach it to bug reports.",
                    [](CLI::App&) {
                      return []() {
                        std::printf("%s\n", build_info().c_str());
                        return 0;
                      };
                    });

}  // namespace
}  // namespace ha2g::cli
