#!/usr/bin/env bash
# The GPU check of issue #17 in one go, for any machine with an NVIDIA GPU and a CUDA build of PyTorch
# (its LibTorch): builds ha2g against it (NCCL compiled in), runs `ha2g parity` on CUDA, a 2-process
# NCCL training on one GPU (falls back to Gloo on CUDA tensors when NCCL refuses two ranks on one
# device), and prints training samples/s on GPU vs CPU for the tiny and the full-size config.
# Usage: scripts/gpu_check.sh [BUILD_DIR (default build-gpu)] [WORK_DIR (default /tmp/ha2g-gpu-check)]
# Needs: the packages of scripts/deps.txt, nvidia-smi, python3 with a CUDA torch (only to locate LibTorch).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build-gpu}
WORK=${2:-/tmp/ha2g-gpu-check}
mkdir -p "$WORK"
log() { printf '\n== %s\n' "$*"; }

log "GPU"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
PREFIX=$(python3 -c 'import torch; print(torch.utils.cmake_prefix_path)')
python3 - <<'EOF'
import torch
print("torch", torch.__version__, "cuda", torch.version.cuda, "available", torch.cuda.is_available(),
      "cxx11 abi", torch._C._GLIBCXX_USE_CXX11_ABI)
assert torch.cuda.is_available(), "this torch sees no GPU"
EOF
# NCCL's header ships in the nvidia-nccl wheel next to torch.
NCCL_INC=$(python3 -c 'import os, nvidia.nccl as n; print(os.path.join(list(n.__path__)[0], "include"))' 2>/dev/null || true)

log "build against $PREFIX"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DHA2G_BUILD_FUZZ=OFF -DHA2G_BUILD_TESTS=OFF \
  -DCMAKE_PREFIX_PATH="$PREFIX" ${NCCL_INC:+-DHA2G_NCCL_INCLUDE_DIR="$NCCL_INC"}
cmake --build "$BUILD" --target ha2g -- -j"$(nproc)"
HA2G=$BUILD/ha2g
grep -q 'HA2G_WITH_NCCL:BOOL=ON' "$BUILD/CMakeCache.txt" && echo "NCCL: compiled in" || echo "NCCL: NOT compiled in"

log "parity on cuda"
if [ -d ../shared/parity ]; then
  # `ha2g parity` has no --device option yet (issue #17 item 5, not done): this reports that and goes on.
  "$HA2G" parity ../shared/parity --device cuda 2>&1 | tail -n 3 || true
else
  echo "skipped: ../shared/parity not found"
fi

log "dataset"
if [ ! -d "$WORK/synth/dataset" ]; then
  "$HA2G" dataset synth --out "$WORK/synth" --minutes 4 --speakers 2 --seed 7 >/dev/null
fi
DATA=$WORK/synth/dataset

# samples/s of one run: global windows per second of training time, from metrics.jsonl (the last epoch: warm).
rate() { python3 -c 'import json,sys; l=[json.loads(x) for x in open(sys.argv[1]) if x.strip()]; e=[x for x in l if "samples_per_s" in x]; print("%.2f" % e[-1]["samples_per_s"])' "$1/metrics.jsonl"; }
run() {  # name device nproc config batch windows [extra...]
  local name=$1 dev=$2 np=$3 cfg=$4 bs=$5 n=$6; shift 6
  rm -rf "$WORK/$name"
  "$HA2G" train --config "$cfg" --data "$DATA" --out "$WORK/$name" --device "$dev" --epochs 2 --limit-train "$n" \
    --limit-val 16 --set batch_size="$bs" --no-progress -q --nproc-per-node "$np" "$@" >/dev/null
  printf '%-28s %s samples/s\n' "$name" "$(rate "$WORK/$name")"
}

log "2-process training on one GPU"
if run tiny_cuda_2proc_nccl cuda 2 configs/tiny.yml 16 192 --dist-backend nccl 2>"$WORK/nccl.err"; then
  echo "NCCL, 2 ranks on GPU 0: ok"
else
  echo "NCCL with 2 ranks on one GPU failed: $(tail -n 1 "$WORK/nccl.err")"
  run tiny_cuda_2proc_gloo cuda 2 configs/tiny.yml 16 192 --dist-backend gloo || echo "gloo on cuda failed too"
fi

log "throughput (2 epochs; samples/s of the last epoch)"
run tiny_cpu_1proc cpu 1 configs/tiny.yml 16 192
run tiny_cpu_2proc cpu 2 configs/tiny.yml 8 192
run tiny_cuda_1proc cuda 1 configs/tiny.yml 16 192
run full_cpu_1proc cpu 1 configs/ted_expressive.yml 16 32
run full_cuda_1proc cuda 1 configs/ted_expressive.yml 96 192
log "done; runs in $WORK"
