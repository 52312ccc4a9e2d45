#!/usr/bin/env bash
# On a Linux machine with a GPU and cargo: build offline, check GPU/CPU parity on that GPU,
# and print the benchmark table (raw samples per second on GPU and CPU, and the whole
# generate of obstacle-refined on each). Usage: bench/gpu.sh [extra `preselect bench` args]
#
# It needs no network: dependencies come from ~/.cargo/registry and ./target as copied, or
# the build fails (saying so) instead of fetching. The GPU tests fail rather than skip
# (PRESELECT_REQUIRE_GPU=1), so a missing driver is an error, not a pass.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null; then
    echo "bench/gpu.sh: cargo not found (install a Rust toolchain >= 1.90)" >&2
    exit 1
fi
if command -v nvidia-smi >/dev/null; then
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader || true
fi
# wgpu reaches NVIDIA and AMD GPUs through Vulkan: the loader and the vendor's ICD.
if ! compgen -G "/usr/share/vulkan/icd.d/*.json" >/dev/null && ! compgen -G "/etc/vulkan/icd.d/*.json" >/dev/null; then
    echo "bench/gpu.sh: no Vulkan ICD found (install the GPU driver's Vulkan part and" \
         "libvulkan1); expect wgpu to find no hardware adapter" >&2
fi

export CARGO_NET_OFFLINE=true
if ! cargo build --release --offline --locked; then
    echo "bench/gpu.sh: the offline build failed: copy the project with its target/ and" \
         "~/.cargo/registry, or build once with network" >&2
    exit 1
fi

# Parity on this adapter: stream bits, verdicts and tiles on 1e7 samples, positions and
# fitness, candidates, and the obstacle-refined dataset against the CPU.
PRESELECT_REQUIRE_GPU=1 cargo test --release --offline --locked --test shaders --test gpu \
    -- --test-threads=1 --nocapture 2>&1 | grep -E "^test |gpu tests on|samples,|candidates,|obstacle-refined|SKIP|panicked|test result"

./target/release/preselect bench --backend gpu "$@"
