#!/usr/bin/env bash
# Reproduces the shipped demo model models/ha2g_default.safetensors: synthetic espeak-ng corpus →
# dataset → `ha2g train` with configs/default_model.yml → float16 copy of the best checkpoint.
# Usage: scripts/train_default_model.sh [WORK_DIR]   (after scripts/setup.sh; ~15 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/tmp/ha2g_default_model}
minutes=${HA2G_SYNTH_MINUTES:-8}
rm -rf "$work"
mkdir -p "$work"
build/ha2g dataset synth --out "$work/synth" --minutes "$minutes" --speakers 3 --seed 7
OPENBLAS_NUM_THREADS=1 build/ha2g train --config configs/default_model.yml --data "$work/synth/dataset" --out "$work/run" --seed 7 --epochs 5 --threads 1 \
  ${HA2G_TRAIN_ARGS:-}
mkdir -p models
build/ha2g model convert "$work/run/best.safetensors" --float16 --no-discriminator --out models/ha2g_default.safetensors
ls -la models/ha2g_default.safetensors
