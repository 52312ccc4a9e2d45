"""The Python package's overhead, measured against the Rust side in one run:

- Network.predict on 10^6 targets against `cargo bench --bench solve`'s network_alone_1M
  (the same network: the run folder the bench reads, PRESELECT_BENCH_RUN);
- preselect.generate against `preselect generate` (the CLI, files written) on one scenario,
  alternating, the same seed and backend.

    python bench/python.py [--scenario obstacle-refined] [--repeats 5] [--skip-cargo]

Prints medians and the two ratios the package promises (predict >= 0.9x, generate <= 1.05x).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import preselect

REPO = Path(__file__).resolve().parents[1]


def median_seconds(f, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def rust_network_throughput(run_dir: Path) -> float:
    """network_alone_1M's median throughput, elements per second."""
    env = dict(os.environ, PRESELECT_BENCH_RUN=str(run_dir))
    out = subprocess.run(
        ["cargo", "bench", "--bench", "solve", "--", "network_alone_1M"],
        cwd=REPO, env=env, capture_output=True, text=True, check=True,
    ).stdout
    m = re.search(r"thrpt:\s*\[\S+ \S+ (\S+) (\S+)", out)
    if not m:
        raise SystemExit(f"no throughput in the bench's output:\n{out}")
    scale = {"elem/s": 1.0, "Kelem/s": 1e3, "Melem/s": 1e6, "Gelem/s": 1e9}[m.group(2)]
    return float(m.group(1)) * scale


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="obstacle-refined")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-cargo", action="store_true", help="leave out the cargo bench")
    a = ap.parse_args()
    cli = REPO / "target" / "release" / "preselect"
    if not cli.exists():
        subprocess.run(["cargo", "build", "--release", "--bin", "preselect"], cwd=REPO, check=True)
    s = preselect.Scenario.builtin(a.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # generate: Python and the CLI alternate, so that both see the same machine.
        py, sh = [], []
        for _ in range(a.repeats):
            t = time.perf_counter()
            preselect.generate(s, backend="cpu")
            py.append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run([str(cli), "generate", "-s", a.scenario, "--backend", "cpu",
                            "--out", str(tmp / "gen"), "-q"], check=True, capture_output=True)
            sh.append(time.perf_counter() - t)
        g_py, g_cli = statistics.median(py), statistics.median(sh)
        print(f"generate `{a.scenario}` (cpu): Python {g_py:.2f} s, CLI {g_cli:.2f} s, "
              f"ratio {g_py / g_cli:.3f} (target <= 1.05), medians of {a.repeats}")
        # predict: the network of a run the bench reads too.
        run_dir = tmp / "run"
        preselect.run(s, run_dir, backend="cpu", methods=["br"], runs=1, area_targets=0)
        net = preselect.Network.load(run_dir / "best-br.json")
        rng = np.random.default_rng(1)
        a_ = s.area
        xy = np.column_stack([rng.uniform(*a_["x"], 10**6), rng.uniform(*a_["y"], 10**6)])
        net.predict(xy)
        p = median_seconds(lambda: net.predict(xy, scenario=s), max(a.repeats, 10))
        print(f"Network.predict on 10^6 targets (held to the limits): {1e-6 / p * 1e6:.2f} M/s "
              f"({p * 1e3:.0f} ms)")
        if not a.skip_cargo:
            r = rust_network_throughput(run_dir)
            print(f"cargo bench network_alone_1M: {r / 1e6:.2f} M/s; Python/Rust {1e6 / p / r:.2f} "
                  "(target >= 0.9)")


if __name__ == "__main__":
    main()
