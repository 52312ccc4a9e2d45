#!/usr/bin/env bash
# On a Linux machine with a GPU, from the kit that bench/device-kit.sh built (bench/kit/; no
# Rust toolchain, registry or network needed): make Vulkan reachable, name the adapter, run
# the GPU/CPU parity tests on it and `preselect bench --backend gpu` (GPU and CPU on all
# cores in the same bench) on obstacle-refined and free.
#
# Vulkan: a library the machine lacks (the loader libvulkan.so.1, or what NVIDIA's driver
# links: bench/kit/libs.txt) is unpacked from the kit's .deb into a temporary folder on
# LD_LIBRARY_PATH. Drivers are tried in turn until one gives a hardware adapter: the
# machine's ICD files as the loader finds them, NVIDIA's under /usr/local/nvidia, then an
# ICD file written here for NVIDIA's libEGL_nvidia.so.0 or libGLX_nvidia.so.0; failing
# all, the first that gave any adapter (lavapipe, where it is installed).
#
# Every log and table lands in $OUT (else bench/out/): summary.txt, setup.log, tests.log,
# bench.log and bench.txt. A step that fails is reported and the rest still run; the exit
# code is 1 if any failed. The whole run keeps to DEVICE_BUDGET_S seconds (default 480).
# For tests of this script: DEVICE_UNPACK=all unpacks every library of the kit even where
# the machine has it; DEVICE_ICD_LIB=PATH writes the ICD file for that driver library
# instead of NVIDIA's.
#
# Usage: bench/device.sh (it works in the repository root: the tests read shaders/ there)
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1
kit=bench/kit
out=${OUT:-bench/out}
mkdir -p "$out" || exit 1
budget=${DEVICE_BUDGET_S:-480}
start=$(date +%s)
deadline=$((start + budget))
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

summary=$out/summary.txt
setup=$out/setup.log
tests=$out/tests.log
: >"$summary"
: >"$setup"
: >"$tests"
: >"$out/bench.log"
: >"$out/bench.txt"
failed=0

note() { echo "$*" | tee -a "$summary"; }

# step NAME SECONDS LOG STDOUT COMMAND...: COMMAND under a time limit (no more than the
# budget has left), stderr to LOG and stdout to STDOUT; reports ok or FAIL.
step() {
    local name=$1 secs=$2 log=$3 stdout=$4 left rc t0 why
    shift 4
    left=$((deadline - $(date +%s)))
    if [ "$left" -lt 10 ]; then
        note "FAIL $name: skipped, the ${budget} s budget is spent"
        failed=1
        return 1
    fi
    [ "$secs" -le "$left" ] || secs=$left
    echo "== $name: $* (limit $secs s)" >>"$log"
    [ "$stdout" = "$log" ] || echo "== $name" >>"$stdout"
    t0=$(date +%s)
    timeout -k 10 "$secs" "$@" >>"$stdout" 2>>"$log"
    rc=$?
    if [ "$rc" -eq 0 ]; then
        note "ok   $name ($(($(date +%s) - t0)) s)"
    else
        why="exit $rc"
        [ "$rc" -ne 124 ] && [ "$rc" -ne 137 ] || why="timed out after $secs s"
        note "FAIL $name: $why ($(($(date +%s) - t0)) s; see $log)"
        failed=1
    fi
    return "$rc"
}

for f in preselect gpu shaders libs.txt; do
    if [ ! -e "$kit/$f" ]; then
        note "FAIL: $kit/$f missing: build the kit with bench/device-kit.sh and carry $kit"
        exit 1
    fi
done
# Copies, so that the carried files need no executable bit.
bin=$work/bin
mkdir -p "$bin"
cp "$kit/preselect" "$kit/gpu" "$kit/shaders" "$bin/" && chmod +x "$bin"/*

note "bench/device.sh on $(hostname), $(nproc) cores, $(date -u +%FT%TZ); logs in $out"
{
    echo "== machine"
    uname -a
    grep -E '^(PRETTY_NAME)=' /etc/os-release
    echo "== environment"
    env | grep -E '^(LD_LIBRARY_PATH|VK_|WGPU_|NVIDIA_|XDG_)' | sort
} >>"$setup" 2>&1
if command -v nvidia-smi >/dev/null; then
    step nvidia-smi 30 "$setup" "$setup" nvidia-smi
    note "gpu: $(timeout 30 nvidia-smi --query-gpu=name,driver_version,memory.total \
        --format=csv,noheader 2>&1 | paste -sd ';')"
    has_gpu=1
else
    note "gpu: no nvidia-smi"
    has_gpu=0
fi

# Libraries: the machine's where ldconfig or LD_LIBRARY_PATH has them, else the kit's.
known() {
    local d path=${LD_LIBRARY_PATH:-}
    # (awk reads to the end: under pipefail, grep -q would fail the pipe with SIGPIPE.)
    ldconfig -p 2>/dev/null | awk -v n="$1" '$1 == n { f = 1 } END { exit !f }' && return 0
    for d in ${path//:/ }; do
        [ -e "$d/$1" ] && return 0
    done
    return 1
}
root=$work/root
unpacked=
echo "== libraries" >>"$setup"
while read -r pkg soname version; do
    [ -n "$pkg" ] || continue
    if [ "${DEVICE_UNPACK:-}" != all ] && known "$soname"; then
        echo "$soname: the machine's" >>"$setup"
        continue
    fi
    if [ ! -e "$kit/$pkg.deb" ]; then
        note "FAIL: the machine lacks $soname and the kit has no $pkg.deb"
        failed=1
    elif dpkg-deb -x "$kit/$pkg.deb" "$root" >>"$setup" 2>&1; then
        echo "$soname: the kit's ($pkg $version)" >>"$setup"
        unpacked+=" $pkg"
    else
        note "FAIL: dpkg-deb -x $kit/$pkg.deb"
        failed=1
    fi
done <"$kit/libs.txt"
if [ -n "$unpacked" ]; then
    for d in "$root/lib/x86_64-linux-gnu" "$root/usr/lib/x86_64-linux-gnu"; do
        [ -d "$d" ] && LD_LIBRARY_PATH=$d${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
    done
    export LD_LIBRARY_PATH
    note "libraries: unpacked from the kit:$unpacked"
else
    note "libraries: all the machine's"
fi

# Drivers (ICD files): where the loader looks by default, and where NVIDIA's containers
# keep theirs.
echo "== ICD files" >>"$setup"
for f in /etc/xdg/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json \
    /usr/local/share/vulkan/icd.d/*.json /usr/share/vulkan/icd.d/*.json \
    /usr/local/nvidia/share/vulkan/icd.d/*.json /usr/local/nvidia/etc/vulkan/icd.d/*.json; do
    [ -e "$f" ] && { echo "-- $f"; cat "$f"; echo; } >>"$setup" 2>&1
done
# Where a driver library is: ldconfig's, else one of NVIDIA's folders.
find_lib() {
    local p d path=${LD_LIBRARY_PATH:-}
    p=$(ldconfig -p 2>/dev/null | awk -v n="$1" '$1 == n { print $NF; exit }')
    [ -n "$p" ] && { echo "$p"; return; }
    for d in ${path//:/ } /usr/local/nvidia/lib64 /usr/local/nvidia/lib \
        /usr/lib/x86_64-linux-gnu /usr/lib64; do
        [ -e "$d/$1" ] && { echo "$d/$1"; return; }
    done
}
# An ICD file for a driver library, in $work/icd; prints its path.
write_icd() {
    local name
    name=$(basename "$1" | tr -c 'A-Za-z0-9_\n' _)
    mkdir -p "$work/icd"
    printf '{\n  "file_format_version": "1.0.0",\n  "ICD": {\n    "library_path": "%s",\n    "api_version": "1.3.0"\n  }\n}\n' \
        "$1" >"$work/icd/$name.json"
    { echo "-- written: $work/icd/$name.json"; cat "$work/icd/$name.json"; } >>"$setup"
    echo "$work/icd/$name.json"
}
# Candidates: "" is the loader's own search (or the VK_DRIVER_FILES given).
candidates=("")
if [ -n "${DEVICE_ICD_LIB:-}" ]; then
    candidates=("$(write_icd "$DEVICE_ICD_LIB")")
elif [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]; then
    for f in /usr/local/nvidia/share/vulkan/icd.d/*.json /usr/local/nvidia/etc/vulkan/icd.d/*.json; do
        [ -e "$f" ] && candidates+=("$f")
    done
    for l in libEGL_nvidia.so.0 libGLX_nvidia.so.0; do
        p=$(find_lib "$l")
        if [ -n "$p" ]; then
            echo "$l: $p" >>"$setup"
            candidates+=("$(write_icd "$p")")
            # Its own libraries (libnvidia-*) sit beside it.
            d=$(dirname "$p")
            known "$(basename "$p")" || LD_LIBRARY_PATH=$d${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
        fi
    done
    export LD_LIBRARY_PATH
fi

# The adapter each candidate gives: a short bench on the free scenario logs it
# ("bench: gpu: NAME (vulkan, TYPE, DRIVER[, software])"), with the loader's account of
# the drivers it tried.
export NODEVICE_SELECT=1
chosen=none
adapter=
for c in "${candidates[@]}"; do
    label=${c:-"the loader's search${VK_DRIVER_FILES:+ (VK_DRIVER_FILES=$VK_DRIVER_FILES)}"}
    mark=$(wc -l <"$setup")
    if [ -n "$c" ]; then
        step "adapter via $label" 60 "$setup" "$setup" env VK_DRIVER_FILES="$c" \
            VK_ICD_FILENAMES="$c" VK_LOADER_DEBUG=error,warn,driver "$bin/preselect" bench \
            --backend gpu --scenario free --no-generate --seconds 0.2 --repeats 1
    else
        step "adapter via $label" 60 "$setup" "$setup" env VK_LOADER_DEBUG=error,warn,driver \
            "$bin/preselect" bench --backend gpu --scenario free --no-generate \
            --seconds 0.2 --repeats 1
    fi
    got=$(tail -n +"$((mark + 1))" "$setup" | sed -n 's/^bench: gpu: //p' | head -1)
    [ -n "$got" ] || continue
    if [ "$chosen" = none ]; then
        chosen=$c
        adapter=$got
    fi
    case $got in
    *", software)") ;;
    *)
        chosen=$c
        adapter=$got
        break
        ;;
    esac
done
if [ "$chosen" = none ]; then
    note "FAIL adapter: none found (the loader's messages are in $setup)"
    failed=1
else
    if [ -n "$chosen" ]; then
        export VK_DRIVER_FILES=$chosen VK_ICD_FILENAMES=$chosen
    fi
    note "adapter: $adapter${chosen:+ (VK_DRIVER_FILES=$chosen)}"
    case $adapter in
    *", software)")
        if [ "$has_gpu" = 1 ]; then
            note "FAIL adapter: software only, though nvidia-smi sees a GPU"
            failed=1
        fi
        ;;
    esac
fi
{
    echo "== environment for the steps below"
    env | grep -E '^(LD_LIBRARY_PATH|VK_|NODEVICE)' | sort
} >>"$setup"

# Parity on this adapter: stream bits, verdicts and tiles on 1e7 samples, positions and
# fitness, candidates, and the obstacle-refined dataset against the CPU. Fails rather than
# skips without an adapter.
step "shader tests" 60 "$tests" "$tests" "$bin/shaders"
step "gpu parity tests" 300 "$tests" "$tests" env PRESELECT_REQUIRE_GPU=1 "$bin/gpu" \
    --test-threads=1 --nocapture
grep -E "^== |gpu tests on|samples,|candidates|obstacle-refined:|SKIP|panicked|test result" \
    "$tests" | sed 's/^/  /' | tee -a "$summary"

# The benchmark: raw samples/s of the GPU and the CPU (all cores), taking turns, and the
# whole generate on each.
for s in obstacle-refined free; do
    step "bench $s" 150 "$out/bench.log" "$out/bench.txt" "$bin/preselect" bench \
        --backend gpu --scenario "$s" --seconds 2 --repeats 5
done

note "bench/device.sh: $(($(date +%s) - start)) s; $([ "$failed" = 0 ] && echo 'every step ok' || echo 'some steps FAILED')"
echo
cat "$out/bench.txt"
exit "$failed"
