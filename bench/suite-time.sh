#!/usr/bin/env bash
# Wall time of each test binary of `cargo test --release`, tests already built.
set -uo pipefail
cd "$(dirname "$0")/.."
export PRESELECT_REQUIRE_GPU=1 PRESELECT_REQUIRE_BROWSER=1 NODEVICE_SELECT=1
start=$(date +%s.%N)
cargo test --release --locked 2>&1 | while IFS= read -r line; do
  printf '%s %s\n' "$(date +%s.%N)" "$line"
done > "${1:-/tmp/suite.log}"
end=$(date +%s.%N)
awk -v s="$start" -v e="$end" '
  / Running / { if (name) printf "%8.1f s  %s\n", $1 - t, name; name = $3; t = $1 }
  / Doc-tests / { if (name) printf "%8.1f s  %s\n", $1 - t, name; name = "doc " $3; t = $1 }
  /test result:/ { last = $1; res[name] = $0 }
  END { if (name) printf "%8.1f s  %s\n", last - t, name; printf "%8.1f s  total wall\n", e - s }' "${1:-/tmp/suite.log}"
grep -E "test result:" "${1:-/tmp/suite.log}" | awk '{p+=$5; f+=$7} END {print p " passed, " f " failed"}'
