#!/usr/bin/env bash
# Builds ha2g (scripts/setup.sh) and runs the whole test suite with CTest.
# Tests that need ../shared (parity fixtures, real speech) skip with a message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j"$jobs" --timeout 900
