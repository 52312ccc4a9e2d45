"""The hardening catalogue, third round (issue 33), its Python items: threads capped as the
CLI caps them, NaN and inf refused, the solver's counts and magnitudes bounded, a dataset of
another grid refused. Each test failed before its fix."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import preselect
from conftest import OWN


def cores():
    """The cores this process may run on (the library's count is at most this)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


@pytest.fixture(scope="module")
def net_file(tmp_path_factory):
    """An untrained 2-1-5 network for `own`: enough for refusals made before any work."""
    training = {
        "method": "br", "run": 1, "seed": 1, "epochs": 0, "final_performance": 0.0,
        "stop_reason": "untrained", "seconds": 0.0, "rows": 0,
    }
    net = {
        "inputs": 2, "hidden": 1, "outputs": 5,
        "w1": [[0.1, 0.2]], "b1": [0.0], "w2": [[0.1]] * 5, "b2": [0.0] * 5,
        "input_scaling": {"min": [-70.0, 30.0], "max": [50.0, 110.0]},
        "output_scaling": {"min": [-1.0] * 5, "max": [1.0] * 5},
        "training": training,
    }
    f = tmp_path_factory.mktemp("net") / "net.json"
    f.write_text(json.dumps(net))
    return f


@pytest.fixture(scope="module")
def net(net_file):
    return preselect.Network.load(net_file)


def test_generate_refuses_threads_beyond_the_cap(own):
    """33.6: threads=9 on 2 cores was accepted (the CLI refuses it), threads=100000 ran on."""
    for threads in (4 * cores() + 1, 100000):
        with pytest.raises(ValueError, match=rf"^threads={threads}: at most \d+ \(4 per core on this machine's \d+\); 0 uses one per core$"):
            preselect.generate(own, backend="cpu", threads=threads)


def test_run_refuses_threads_before_any_work(own, tmp_path):
    """33.6: `run` checks threads first, before the output folder (here one it would refuse)."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("not preselect's")
    with pytest.raises(ValueError, match=r"^threads=100000: at most \d+ \(4 per core"):
        preselect.run(own, out, backend="cpu", threads=100000)
    assert (out / "notes.txt").read_text() == "not preselect's"


def test_run_refuses_area_targets_beyond_the_cap(own, tmp_path):
    """33.5: area_targets are drawn after the training, all at once: refused before work."""
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=r"^area_targets=10000001: at most 10000000"):
        preselect.run(own, out, backend="cpu", area_targets=10_000_001)
    assert not out.exists()


def test_nan_and_inf_are_refused_naming_the_row(net, own):
    """33.12: predict turned NaN into finite angles, solve called NaN targets unreachable,
    solve_path took a NaN point; the CLI refuses all three, and now Python does."""
    with pytest.raises(ValueError, match=re.escape("xy: row 1 is not finite: (nan, 1.0)")):
        net.predict(np.array([[0.0, 50.0], [np.nan, 1.0]]))
    with pytest.raises(ValueError, match=re.escape("xy: row 0 is not finite: (inf, 0.0)")):
        net.predict([[np.inf, 0.0]], scenario=own)
    solver = preselect.Solver(net, own)
    with pytest.raises(ValueError, match=re.escape("xy: row 2 is not finite: (1.0, nan)")):
        solver.solve([[0.0, 50.0], [0.0, 60.0], [1.0, np.nan]])
    with pytest.raises(ValueError, match=re.escape("points: row 1 is not finite: (-inf, 50.0)")):
        solver.solve_path([[0.0, 50.0], [-np.inf, 50.0]])
    # Finite input is answered as before.
    assert net.predict([[0.0, 50.0]]).shape == (1, 5)


def test_targets_beyond_the_largest_coordinate_are_refused(net, own):
    """33.5: the CLI refuses a target beyond 1e6 in magnitude; so does `solve`."""
    solver = preselect.Solver(net, own)
    with pytest.raises(ValueError, match=re.escape("xy: row 1 is beyond the largest coordinate magnitude 1e6: (1e300, 0.0)")):
        solver.solve([[0.0, 50.0], [1e300, 0.0]])
    assert solver.solve([[2e5, 0.0]])["status"][0] == "unreachable"


CHILD = """
import resource, sys
import preselect
limit = 3 << 30
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
solver = preselect.Solver(preselect.Network.load(sys.argv[1]), preselect.Scenario.from_toml(sys.argv[2]))
for points, step in [([[0.0, 50.0], [0.0, 70.0]], 1e-9), ([[0.0, 50.0], [0.0, 70.0]], 1e-300),
                     ([[1e300, 0.0], [0.0, 70.0]], 0.5)]:
    try:
        solver.solve_path(points, step=step)
        print("solved")
    except ValueError as e:
        print("ValueError:", e)
"""


def test_a_path_of_too_many_points_is_refused_at_once(net_file):
    """33.5: step=1e-9 (or a point at 1e300) allocated until the interpreter died; now a
    ValueError before any work. In a child with 3 GiB of address space, so that the old
    behaviour ends at once."""
    env = dict(os.environ, RAYON_NUM_THREADS="2")
    r = subprocess.run([sys.executable, "-c", CHILD, str(net_file), OWN], capture_output=True,
                       text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.splitlines()
    assert len(lines) == 3, r.stdout
    for line, step in zip(lines, ["1e-9", "1e-300"]):
        assert line.startswith(f"ValueError: step={step}: the path (length 20) would be walked in "), line
        assert line.endswith("points, more than the largest count of 10000000 points; use a larger step or a shorter path"), line
    assert lines[2] == "ValueError: points: row 0 is beyond the largest coordinate magnitude 1e6: (1e300, 0.0)"


def test_dataset_rows_outside_the_grid_are_refused(net, own, tmp_path):
    """33.13: the solver dropped rows whose tile lies outside the grid; now it names the line."""
    header = "tile_col,tile_row,x,y,beta_1,beta_2,beta_3,beta_4,beta_5,fitness"
    inside = tmp_path / "in.csv"
    inside.write_text(f"{header}\n0,0,-65,35,0,0,0,0,0,1\n11,7,45,105,0,0,0,0,0,1\n")
    preselect.Solver(net, own, preselect.Dataset.from_csv(inside))
    outside = tmp_path / "out.csv"
    outside.write_text(f"{header}\n0,0,-65,35,0,0,0,0,0,1\n12,0,45,35,0,0,0,0,0,1\n")
    data = preselect.Dataset.from_csv(outside)
    with pytest.raises(ValueError, match=re.escape("out.csv: line 3: tile (12, 0) lies outside the 12 x 8 grid of scenario `own-square`")):
        preselect.Solver(net, own, data)
