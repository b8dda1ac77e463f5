#!/usr/bin/env bash
# Runs the published HA2G benchmarks (../shared/reference) and ours back to back, in one run, and prints
# one table with the ratios: long-audio inference (full-size TED-Expressive model, random weights, batch 1)
# and a training iteration (full size, CPU, batch 8, after the GAN warm-up: the published benchmark runs
# epoch 20 > loss_warmup 10). The published code also runs a second time with OPENBLAS_NUM_THREADS=1, the
# thread setting ha2g makes for itself (common/runtime.cpp): how much of the gap is that setting alone.
# usage: bench/compare_published.sh [--seconds 60] [--threads 2] [--batch 8] [--iters 2] [--build build]
# The published rows are skipped with a message when /usr/bin/python3 lacks torch (apt-get install
# python3-torch python3-torchaudio python3-yaml python3-scipy; see ../shared/reference/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=60 threads=2 batch=8 iters=2 build=build
ref=${HA2G_REFERENCE:-../shared/reference}
py=${HA2G_PYTHON:-/usr/bin/python3}
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --batch) batch=$2; shift 2 ;;
    --iters) iters=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    -h|--help) sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "error: compare_published.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
for b in bench_generate bench_train; do
  [ -x "$build/bench/$b" ] || { echo "error: $build/bench/$b: not built (cmake --build $build --target $b)" >&2; exit 1; }
done
have_pub=1
if [ ! -f "$ref/bench_published_infer.py" ]; then
  echo "note: $ref not found: published rows skipped" >&2; have_pub=0
elif ! "$py" -c 'import torch, torchaudio, yaml' 2>/dev/null; then
  echo "note: $py lacks torch/torchaudio/yaml: published rows skipped (apt-get install python3-torch python3-torchaudio python3-yaml python3-scipy)" >&2
  have_pub=0
fi
log=$(mktemp -d)
trap 'rm -rf "$log"' EXIT
# field VALUE after KEY in a line: "... KEY VALUE ..."
num() { grep -o "$1 [0-9.]*" | head -1 | awk '{print $NF}'; }
echo "compare_published: $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), load $(cut -d' ' -f1-3 /proc/loadavg), $threads threads" >&2

pub_inf_wall=- pub_inf_rss=- pub_tr=- pub_tr_rss=- pub1_inf_wall=- pub1_tr=-
if [ $have_pub = 1 ]; then
  echo "running: published inference ($seconds s of audio) ..." >&2
  OMP_NUM_THREADS=$threads "$py" "$ref/bench_published_infer.py" "$seconds" "$threads" > "$log/pi" 2>&1 || { cat "$log/pi" >&2; exit 1; }
  pub_inf_wall=$(grep official "$log/pi" | num wall)
  pub_inf_rss=$(grep official "$log/pi" | grep -o 'peak RSS [0-9]*' | awk '{printf "%.0f", $3/1024}')
  echo "running: published inference with OPENBLAS_NUM_THREADS=1 ..." >&2
  OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=$threads "$py" "$ref/bench_published_infer.py" "$seconds" "$threads" > "$log/pi1" 2>&1 || { cat "$log/pi1" >&2; exit 1; }
  pub1_inf_wall=$(grep official "$log/pi1" | num wall)
fi
echo "running: ours, inference ..." >&2
"$build/bench/bench_generate" --seconds "$seconds" --threads "$threads" > "$log/oi" 2>&1 || { cat "$log/oi" >&2; exit 1; }
our_inf_wall=$(grep 'real time' "$log/oi" | grep -o ': [0-9.]* s ->' | awk '{print $2}')
our_inf_rss=$(grep 'real time' "$log/oi" | grep -o 'peak RSS [0-9]*' | awk '{print $3}')
our_first=$(grep -o 'first frames after [0-9.]*' "$log/oi" | awk '{print $NF}' || true)
if [ $have_pub = 1 ]; then
  echo "running: published training (batch $batch, $iters iterations) ..." >&2
  OMP_NUM_THREADS=$threads "$py" "$ref/bench_published_train.py" "$batch" "$iters" "$threads" > "$log/pt" 2>&1 || { cat "$log/pt" >&2; exit 1; }
  pub_tr=$(grep 'official train' "$log/pt" | grep -o '[0-9.]* s/iter' | awk '{print $1}')
  pub_tr_rss=$(grep 'official train' "$log/pt" | grep -o 'peak RSS [0-9]*' | awk '{printf "%.0f", $3/1024}')
  echo "running: published training with OPENBLAS_NUM_THREADS=1 ..." >&2
  OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=$threads "$py" "$ref/bench_published_train.py" "$batch" "$iters" "$threads" > "$log/pt1" 2>&1 || { cat "$log/pt1" >&2; exit 1; }
  pub1_tr=$(grep 'official train' "$log/pt1" | grep -o '[0-9.]* s/iter' | awk '{print $1}')
fi
echo "running: ours, training ..." >&2
"$build/bench/bench_train" --batch "$batch" --iters "$iters" --threads "$threads" > "$log/ot" 2>&1 || { cat "$log/ot" >&2; exit 1; }
our_tr=$(grep 'after warm-up' "$log/ot" | grep -o '[0-9.]* s/iteration' | awk '{print $1}')
our_tr_rss=$(grep -o 'peak RSS [0-9]*' "$log/ot" | tail -1 | awk '{print $3}')

ratio() { if [ "$1" = - ] || [ "$2" = - ]; then echo -; else awk -v a="$1" -v b="$2" 'BEGIN{printf "%.1fx", a/b}'; fi; }
rtf() { if [ "$1" = - ]; then echo -; else awk -v s="$seconds" -v w="$1" 'BEGIN{printf "%.1fx", s/w}'; fi; }
printf '\n| benchmark | published | ha2g | ha2g speed-up |\n|---|---|---|---|\n'
printf '| inference, %s s audio, batch 1, %s threads: wall | %s s | %s s | %s |\n' "$seconds" "$threads" "$pub_inf_wall" "$our_inf_wall" "$(ratio "$pub_inf_wall" "$our_inf_wall")"
printf '| inference: real-time factor | %s | %s | |\n' "$(rtf "$pub_inf_wall")" "$(rtf "$our_inf_wall")"
printf '| inference, published with OPENBLAS_NUM_THREADS=1: wall | %s s | %s s | %s |\n' "$pub1_inf_wall" "$our_inf_wall" "$(ratio "$pub1_inf_wall" "$our_inf_wall")"
printf '| inference: peak RSS | %s MB | %s MB | |\n' "$pub_inf_rss" "$our_inf_rss"
[ -n "$our_first" ] && printf '| inference: first frames out | | %s s | |\n' "$our_first"
printf '| training iteration, batch %s, full size, %s threads | %s s | %s s | %s |\n' "$batch" "$threads" "$pub_tr" "$our_tr" "$(ratio "$pub_tr" "$our_tr")"
printf '| training, published with OPENBLAS_NUM_THREADS=1 | %s s | %s s | %s |\n' "$pub1_tr" "$our_tr" "$(ratio "$pub1_tr" "$our_tr")"
printf '| training: peak RSS | %s MB | %s MB | |\n' "$pub_tr_rss" "$our_tr_rss"
