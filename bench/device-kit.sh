#!/usr/bin/env bash
# Builds the kit that bench/device.sh runs on a GPU machine that has no Rust toolchain, no
# registry and no network, into bench/kit/ (gitignored, so carried by name):
#   preselect, gpu, shaders   the release CLI and the two GPU test binaries, built with the
#                             Cargo profile `device` (release code, thin LTO, stripped)
#   PACKAGE.deb, libs.txt     Debian's packages (this machine's release) of the Vulkan
#                             loader and of the libraries NVIDIA's Vulkan driver links
#                             (libglvnd, libX11 and its own), which a bare CUDA container
#                             may lack; libs.txt: package, library, version. bench/device.sh
#                             unpacks only those the machine lacks, into a temporary folder.
# Prints each file's size and the total; fails over 60 MiB (the device tool carries 64 MiB
# with the working tree). Usage: bench/device-kit.sh
set -euo pipefail
cd "$(dirname "$0")/.."
kit=bench/kit
limit_mib=60

if [ "$(uname -m)" != x86_64 ]; then
    echo "bench/device-kit.sh: the GPU machines are x86-64; this is $(uname -m)" >&2
    exit 1
fi

# package, and the library by which bench/device.sh tells whether the machine has it.
libs="libvulkan1 libvulkan.so.1
libglvnd0 libGLdispatch.so.0
libx11-6 libX11.so.6
libxext6 libXext.so.6
libxcb1 libxcb.so.1
libxau6 libXau.so.6
libxdmcp6 libXdmcp.so.6
libbsd0 libbsd.so.0
libmd0 libmd.so.0"

start=$(date +%s)
rm -rf "$kit"
mkdir -p "$kit"

# Portable like every build of this project (.cargo/config.toml: x86-64-v3, the sampler's
# kernel chosen at run time), whatever CPU builds the kit; a RUSTFLAGS with target-cpu
# would tie the kit to this machine's CPU, so it is refused.
case "${RUSTFLAGS:-}${CARGO_ENCODED_RUSTFLAGS:-}" in
*target-cpu*)
    echo "bench/device-kit.sh: unset RUSTFLAGS' target-cpu: the kit must run on the GPU machine's CPU" >&2
    exit 1
    ;;
esac

# One build for the three: the CLI as the tests build it (dev-dependencies' features
# unified), and the test binaries (target/device/deps/NAME-HASH), both named in cargo's
# JSON messages.
nice cargo test --profile device --locked --no-run --test gpu --test shaders \
    --message-format=json-render-diagnostics >"$kit/.cargo.json"
while read -r exe; do
    name=$(basename "$exe")
    cp "$exe" "$kit/${name%-*}"
done < <(grep -E '"kind":\["(bin|test)"\]' "$kit/.cargo.json" |
    sed -n 's/.*"executable":"\([^"]*\)".*/\1/p')
rm "$kit/.cargo.json"
for f in preselect gpu shaders; do
    if [ ! -x "$kit/$f" ]; then
        echo "bench/device-kit.sh: cargo built no $f" >&2
        exit 1
    fi
done
built=$(date +%s)

# apt-get download needs package lists; a fresh machine has none.
packages=$(cut -d' ' -f1 <<<"$libs" | tr '\n' ' ')
download() {
    # shellcheck disable=SC2086 # one word per package
    (cd "$kit" && apt-get download -q -o APT::Sandbox::User=root $packages)
}
download || { apt-get update -qq && download; }
# Plain names (PACKAGE.deb), and each one's version beside its library in libs.txt.
while read -r pkg soname; do
    mv "$kit/${pkg}"_*.deb "$kit/$pkg.deb"
    echo "$pkg $soname $(dpkg-deb -f "$kit/$pkg.deb" Version)"
done <<<"$libs" >"$kit/libs.txt"

echo "bench/device-kit.sh: built in $((built - start)) s, kit in $(($(date +%s) - start)) s:"
find "$kit" -type f -printf '%f\t%s\n' | sort | awk -F'\t' '{ printf "  %-40s %7.2f MiB\n", $1, $2 / 1048576 }'
bytes=$(du -cb "$kit" | tail -1 | cut -f1)
mib=$(awk -v b="$bytes" 'BEGIN { printf "%.1f", b / 1048576 }')
echo "bench/device-kit.sh: $kit holds $mib MiB (limit $limit_mib MiB)"
if [ "$bytes" -gt $((limit_mib << 20)) ]; then
    echo "bench/device-kit.sh: the kit is over $limit_mib MiB" >&2
    exit 1
fi
