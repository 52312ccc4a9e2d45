#!/usr/bin/env bash
# `preselect run` at defaults on each scenario given (a built-in name or a TOML file) with
# its start moved to the path's first point; one Markdown row per scenario on stdout:
# start tile, chain, breaks, path crosses a seam, best BR and LM max %, dense violations,
# why generation stopped, wall time. BIN (default target/release/preselect) runs; ROOT
# (default /tmp/first-point) holds the scenarios and run folders.
set -uo pipefail
bin=${BIN:-$(dirname "$0")/../target/release/preselect}
root=${ROOT:-/tmp/first-point}
mkdir -p "$root"
for s in "$@"; do
  n=$(basename "$s" .toml)
  "$bin" scenario show "$s" > "$root/$n.orig.toml"
  python3 - "$root/$n.orig.toml" "$root/$n.toml" <<'PY'
import re, sys, tomllib
text = open(sys.argv[1]).read()
x, y = tomllib.loads(text)["path"][0]
text = re.sub(r"^start = .*$", f"start = [{float(x)}, {float(y)}]", text, flags=re.M)
open(sys.argv[2], "w").write(text)
PY
  start=$(date +%s.%N)
  "$bin" run -q -s "$root/$n.toml" --backend cpu -o "$root/$n" > "$root/$n.out" 2> "$root/$n.err"
  rc=$?
  end=$(date +%s.%N)
  python3 - "$root/$n" "$n" "$rc" "$start" "$end" <<'PY'
import json, re, sys
d, n, rc, start, end = sys.argv[1:]
out = open(d + ".out").read()
s = json.load(open(d + "/summary.json"))
br = re.search(r"best br: .*?path error max ([0-9.]+) %", out)
lm = re.search(r"best lm: .*?path error max ([0-9.]+) %", out)
dense = re.search(r"dense path: (\d+) poses, (\d+) with a violation", out)
chain = s["start"]["chain"]
print(f"| {n} | {s['start']['tile_col']},{s['start']['tile_row']} "
      f"| {'yes' if chain else 'no'} | {len(chain['breaks']) if chain else '-'} "
      f"| {s['start'].get('seeded_from_chain', '-')} | {s['path_crosses_seam']} "
      f"| {br.group(1)} | {lm.group(1)} | {dense.group(2)} of {dense.group(1)} "
      f"| {s.get('stop', {}).get('reason', '-')} | {float(end) - float(start):.0f} s | rc {rc} |")
PY
done
