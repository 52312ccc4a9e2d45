#!/usr/bin/env bash
# The spatial kernel against its numpy reference, in one run: for each spatial scenario
# given (default: panda iiwa7), `preselect bench` (every vector width, 2 s, 3 repeats) and
# `bench/spatial_numpy.py` (5 s, one thread) take turns three times; prints each median and
# the ratio of the widest kernel's raw rate to numpy's. BIN (default
# target/release/preselect) and PY (default python3, with numpy) run them.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${BIN:-$here/../target/release/preselect}
py=${PY:-python3}
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(panda iiwa7)
for name in "${names[@]}"; do
  toml=$name
  [ -f "$toml" ] || toml=$here/../scenarios/$name.toml
  ours=() theirs=()
  for _ in 1 2 3; do
    ours+=("$("$bin" bench -s "$name" --seconds 2 --repeats 1 | awk 'NR == 3 {print $2}')")
    theirs+=("$("$py" "$here/spatial_numpy.py" "$toml" --seconds 5 --json \
      | "$py" -c 'import json, sys; print(json.loads(sys.stdin.read().splitlines()[-1])["samples_per_second"])')")
  done
  "$py" - "$name" "${ours[@]}" "${theirs[@]}" <<'PY'
import statistics, sys
name, v = sys.argv[1], [float(x) for x in sys.argv[2:]]
ours, numpy = statistics.median(v[:3]), statistics.median(v[3:])
print(f"{name}: preselect {ours / 1e6:.1f} M samples/s, numpy {numpy / 1e6:.2f} M samples/s, ratio {ours / numpy:.1f}x")
PY
done
