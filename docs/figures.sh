#!/usr/bin/env bash
# Regenerates README's pictures in docs/img/ from a fresh `run` on the default
# scenario: results.png and arm.png as `run` draws them, viewer.png as headless Chromium
# shows viewer.html (Debian's `chromium`; PRESELECT_BROWSER names another).
# Usage: bash docs/figures.sh   (from anywhere; writes only docs/img/ and outputs/)
set -euo pipefail
cd "$(dirname "$0")/.."
out=outputs/obstacle-refined
cargo run --release --locked -- run --out "$out"
cp "$out/results.png" "$out/arm.png" docs/img/
browser=${PRESELECT_BROWSER:-$(command -v chromium || command -v chromium-browser || true)}
if [ -z "$browser" ]; then
    echo "docs/figures.sh: no chromium on PATH for viewer.png; set PRESELECT_BROWSER" >&2
    exit 1
fi
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --hide-scrollbars --user-data-dir="$profile" --window-size=1200,700 \
    --screenshot="$PWD/docs/img/viewer.png" "file://$PWD/$out/viewer.html" 2>/dev/null
# The Panda's voxels smoothed with repair, and the rows at its path points (tests/spatial.rs).
PRESELECT_VIEWS_PNG="$PWD/docs/img/panda-views.png" cargo test --release --locked --test spatial \
    smoothing_grows_through_voxel_faces_with_every_joint_within_delta -- --exact --quiet
echo "docs/img/: results.png, arm.png, viewer.png from $out; panda-views.png from tests/spatial.rs"
