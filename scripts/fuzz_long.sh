#!/usr/bin/env bash
# Long fuzzing runs: builds the libFuzzer targets with clang (build-fuzz/), then fuzzes each target for
# MINUTES with the same resource limits as CI (an out-of-memory or a slow input is a finding), one target at
# a time at low priority. Corpora: the target's generated seeds and build-fuzz/corpus-long/<target> (what
# earlier long runs kept) are read; afterwards build-fuzz/corpus-long/<target> becomes a set-cover merge of
# the old and new inputs (the fewest that keep all the coverage), so the next run starts from there. The
# corpus stays out of the repository (CI starts from the generated seeds). Findings (crash-*, oom-*,
# timeout-*, leak-*) are minimised into fuzz/findings/<target>/; turn each into a regression: fix it, then
# copy the minimised file into fuzz/regressions/<target>/ (replayed by CTest as <target>_regressions).
# Usage: scripts/fuzz_long.sh MINUTES [target...]     (default: every target)
#        HA2G_FUZZ_JOBS=2 runs two targets at once (the machine is shared: default 1);
#        HA2G_FUZZ_SKIP_BUILD=1 fuzzes the binaries already built.
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=${1:?usage: scripts/fuzz_long.sh MINUTES [target...]}
shift || true
jobs=${HA2G_FUZZ_JOBS:-1}
if [ "${HA2G_FUZZ_SKIP_BUILD:-0}" != 1 ]; then  # 1: use the binaries already in build-fuzz/
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
    -DHA2G_BUILD_TESTS=OFF -DHA2G_BUILD_BENCH=OFF -DHA2G_BUILD_FUZZ=ON >/dev/null
  cmake --build build-fuzz --target fuzzers -- -j2 -l3
fi
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  mapfile -t targets < <(sed -n 's/^ha2g_add_fuzz(\([a-z_0-9]*\).*/\1/p' fuzz/CMakeLists.txt)
fi
max_len() {  # the MAX_LEN the target is registered with (CMake), else 65536
  local m
  m=$(sed -n "s/^ha2g_add_fuzz($1 .*MAX_LEN \([0-9]*\).*/\1/p" fuzz/CMakeLists.txt)
  echo "${m:-65536}"
}
run_one() {
  local t=$1 bin=build-fuzz/fuzz/$1
  local seeds=build-fuzz/fuzz/corpus/$t long=build-fuzz/corpus-long/$t new=build-fuzz/corpus-new/$t found=fuzz/findings/$t
  rm -rf "$new"
  mkdir -p "$seeds" "$long" "$new" "$found"
  HA2G_FUZZ_WRITE_SEEDS=$seeds "$bin" -runs=0 >/dev/null 2>&1
  local log=build-fuzz/fuzz-long-$t.log stamp=build-fuzz/fuzz-long-$t.start
  touch "$stamp"  # findings of this run are the files newer than this (older ones may still lie there)
  echo "fuzz_long: $t for $minutes min (log $log)"
  set +e
  nice -n 10 "$bin" -max_total_time=$((minutes * 60)) -rss_limit_mb=2048 -timeout=10 -max_len="$(max_len "$t")" \
    -print_final_stats=1 -artifact_prefix="$found/" "$new" "$long" "$seeds" >"$log" 2>&1
  local rc=$?
  set -e
  # The kept corpus becomes an approximately smallest set of inputs with the coverage of old + new.
  local merged=build-fuzz/corpus-merge/$t
  rm -rf "$merged" && mkdir -p "$merged"
  if nice -n 10 "$bin" -set_cover_merge=1 -max_len="$(max_len "$t")" -rss_limit_mb=2048 -timeout=10 \
      "$merged" "$long" "$new" >/dev/null 2>&1; then
    rm -rf "$long" && mv "$merged" "$long"
  fi
  local execs
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  local n=0
  for f in "$found"/crash-* "$found"/oom-* "$found"/timeout-* "$found"/leak-*; do
    [ -e "$f" ] && [ "$f" -nt "$stamp" ] || continue
    case "$f" in *.min) continue ;; esac
    n=$((n + 1))
    nice -n 10 "$bin" -minimize_crash=1 -runs=20000 -rss_limit_mb=2048 -timeout=10 -exact_artifact_path="$f.min" "$f" >/dev/null 2>&1 || true
  done
  echo "fuzz_long: $t: ${execs:-?} executions, exit $rc, $n finding(s) in $found, corpus $(ls "$long" | wc -l) files"
}
running=0
for t in "${targets[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n
    running=$((running - 1))
  fi
done
wait
