#!/usr/bin/env bash
# Builds ha2g (scripts/setup.sh) and runs the whole test suite with CTest; then builds the parsers' libFuzzer
# targets with clang (ASan + UBSan) and runs each for a bounded number of iterations (HA2G_FUZZ_RUNS) under
# the realistic memory/time limits, plus every regression file (scripts/fuzz_long.sh does long runs).
# HA2G_SANITIZE_TESTS=1 also runs the parser tests under AddressSanitizer + UBSan with GCC (build-asan/,
# -DHA2G_SANITIZE=ON: only test_parsers and the parsers it links; ~6 more minutes on 2 cores, so CI skips it).
# Tests that need ../shared (parity fixtures, real speech) skip with a message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
# The GCC replay drivers of the fuzz targets are built into the main build only when the clang libFuzzer
# build below will not run (it builds, fuzzes and replays the same targets with ASan + UBSan).
libfuzzer=0
if command -v clang++ >/dev/null 2>&1 && [ "${HA2G_SKIP_LIBFUZZER:-0}" != 1 ]; then libfuzzer=1; fi
fuzz_drivers=ON
if [ "$libfuzzer" = 1 ]; then fuzz_drivers=OFF; fi
HA2G_CMAKE_ARGS="-DHA2G_BUILD_FUZZ=$fuzz_drivers ${HA2G_CMAKE_ARGS:-}" bash scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j"$jobs" --timeout 900
if [ "${HA2G_SANITIZE_TESTS:-0}" = 1 ]; then
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Release -DHA2G_SANITIZE=ON -DHA2G_BUILD_BENCH=OFF >/dev/null
  # LibTorch is not instrumented and keeps allocations to exit: no leak check (also for test discovery).
  export ASAN_OPTIONS=detect_leaks=0
  cmake --build build-asan -j"$jobs" --target test_parsers
  ctest --test-dir build-asan --output-on-failure -j"$jobs" --timeout 900
  unset ASAN_OPTIONS
fi
if [ "$libfuzzer" = 1 ]; then
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
    -DHA2G_BUILD_TESTS=OFF -DHA2G_BUILD_BENCH=OFF -DHA2G_BUILD_FUZZ=ON >/dev/null
  cmake --build build-fuzz -j"$jobs" --target fuzzers
  ctest --test-dir build-fuzz --output-on-failure -j"$jobs" --timeout 600
fi
