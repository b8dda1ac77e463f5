// What this build runs on, for `ha2g --version`, bug reports and benchmark logs: ha2g, LibTorch (and
// CUDA), the BLAS actually loaded, the CPU and the instruction sets in use, the media libraries.
#pragma once
#include <string>

namespace ha2g {

// Several lines, the first "ha2g <version>".
std::string build_info();

}  // namespace ha2g
