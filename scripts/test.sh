#!/usr/bin/env bash
# Builds ha2g (scripts/setup.sh) and runs the whole test suite with CTest, then builds the parsers'
# libFuzzer targets with clang and runs each for a bounded number of iterations (HA2G_FUZZ_RUNS).
# Tests that need ../shared (parity fixtures, real speech) skip with a message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
HA2G_CMAKE_ARGS="-DHA2G_BUILD_FUZZ=ON ${HA2G_CMAKE_ARGS:-}" bash scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j"$jobs" --timeout 900
if command -v clang++ >/dev/null 2>&1 && [ "${HA2G_SKIP_LIBFUZZER:-0}" != 1 ]; then
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
    -DHA2G_BUILD_TESTS=OFF -DHA2G_BUILD_BENCH=OFF -DHA2G_BUILD_FUZZ=ON >/dev/null
  cmake --build build-fuzz -j"$jobs" --target fuzzers
  ctest --test-dir build-fuzz --output-on-failure -j"$jobs" --timeout 600
fi
