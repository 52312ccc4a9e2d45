"""Solver: answers recomputed by an FK written here, paths, run folders, interruption."""

import os
import signal
import threading
import time

import numpy as np
import pytest

import preselect
from conftest import fk


def inside(polygon, p):
    """Even-odd rule: `p` inside the closed polygon."""
    x, y = p
    c = False
    for (x1, y1), (x2, y2) in zip(polygon, np.roll(polygon, -1, axis=0)):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            c = not c
    return c


def check_answers(scenario, xy, answer, steps=("network", "feasible-readjust", "tile-rows", "restart")):
    n = len(xy)
    assert answer["angles"].shape == (n, scenario.n_links)
    assert answer["status"].shape == answer["method"].shape == answer["error"].shape == (n,)
    exact = answer["status"] == "exact"
    reached = fk(scenario.links, answer["angles"])
    distance = np.linalg.norm(reached - xy, axis=1)
    assert (distance[exact] < 1e-9).all()
    assert np.allclose(distance[exact], answer["error"][exact], atol=1e-12)
    assert (np.abs(answer["angles"][exact]) <= scenario.limits + 1e-12).all()
    assert all(not answer["violations"][i] for i in np.flatnonzero(exact))
    assert set(answer["method"][exact]) <= set(steps)
    return exact


def test_solve_is_exact_over_the_area(obstacle, obstacle_net, obstacle_data):
    solver = preselect.Solver(obstacle_net, obstacle, obstacle_data)
    rng = np.random.default_rng(5)
    far = rng.uniform(-1, 1, size=(50, 2))
    far = 200 * far / np.linalg.norm(far, axis=1, keepdims=True)
    xy = np.vstack([rng.uniform([-90, 0], [90, 100], size=(600, 2)), far])
    answer = solver.solve(xy)
    exact = check_answers(obstacle, xy, answer)
    reach = np.linalg.norm(xy, axis=1) < sum(obstacle.links) - 1e-6
    ob = obstacle.obstacles[0]
    free = np.array([not inside(ob, p) for p in xy])
    covered = answer["status"] != "outside-covered-area"
    assert exact[reach & free & covered].mean() >= 0.99
    assert set(answer["status"][~reach]) == {"unreachable"}
    # Inside the obstacle no pose is feasible, yet each is reached exactly (random restarts
    # where the network's own pose stops short): exact but infeasible, every one.
    inside_obstacle = answer["status"][~free & reach & covered]
    assert len(inside_obstacle) > 0
    assert set(inside_obstacle) == {"exact-but-infeasible"}


def test_the_same_answers_in_any_batch(obstacle, obstacle_net, obstacle_data):
    solver = preselect.Solver(obstacle_net, obstacle, obstacle_data, seed=2)
    xy = np.random.default_rng(6).uniform([-80, 10], [80, 90], size=(200, 2))
    whole = solver.solve(xy)
    part = solver.solve(xy[::-1][:50])
    assert np.array_equal(whole["angles"][::-1][:50], part["angles"])


def test_solve_path_walks_without_silent_jumps(own):
    data = preselect.generate(own, backend="cpu")
    net = preselect.train(data, method="br", scenario=own)
    p = preselect.Solver(net, own, data).solve_path(own.path, step=0.5)
    exact = check_answers(own, p["xy"], p, steps=("warm-start", "network", "feasible-readjust", "tile-rows", "restart"))
    assert exact.all()
    assert p["segment"][0] == 1 and p["segment"][-1] == len(own.path) - 1
    steps = np.linalg.norm(np.diff(p["xy"], axis=0), axis=1)
    assert steps.max() <= 0.5 + 1e-9
    # Every step faster than the continuity bound lies in a reported seam.
    seamed = np.zeros(len(p["xy"]), bool)
    for s in p["seams"]:
        seamed[s["point"] : s["point"] + s["points"]] = True
    fast = p["step_deg"] > 4.0 * 0.5 + 1e-9
    assert not (fast & ~seamed).any()
    with pytest.raises(ValueError, match="step"):
        preselect.Solver(net, own, data).solve_path(own.path, step=0.0)
    with pytest.raises(ValueError, match=r"points: expected .* \(N, 2\)"):
        preselect.Solver(net, own, data).solve_path(np.zeros((3, 5)))


def test_run_writes_a_folder_the_solver_and_the_cli_read(tmp_path, obstacle, cli):
    out = tmp_path / "run"
    summary = preselect.run(obstacle, out, backend="cpu", methods=["br"], runs=1, area_targets=100)
    for f in ("report.md", "summary.json", "dataset.csv", "best-br.json", "viewer.html"):
        assert (out / f).is_file(), f
    assert summary["scenario"]["name"] == "obstacle"
    solver = preselect.Solver.from_run(out)
    xy = obstacle.path
    check_answers(obstacle, xy, solver.solve(xy))
    # The folder is one preselect may replace again, and a foreign one is refused.
    preselect.run(obstacle, out, backend="cpu", methods=["br"], runs=1, area_targets=0)
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep me")
    with pytest.raises(ValueError, match="mine"):
        preselect.run(obstacle, foreign, backend="cpu")
    assert (foreign / "thesis.tex").read_text() == "keep me"
    with pytest.raises(ValueError, match="twice"):
        preselect.run(obstacle, tmp_path / "x", methods=["br", "br"])


def test_ctrl_c_during_run_leaves_the_folder_as_it_was(tmp_path, obstacle):
    out = tmp_path / "run"
    sent = []

    def interrupt():
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    for delay in (0.3, 2.5):
        timer = threading.Timer(delay, interrupt)
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            preselect.run(obstacle, out, backend="cpu", methods=["br", "lm"], runs=3)
        stopped = time.monotonic()
        timer.join()
        assert stopped - sent[-1] < 1.0, (delay, stopped - sent[-1])
        assert not out.exists()
        # Only the lock file the CLI leaves too: no staging folder, nothing half-written.
        assert os.listdir(tmp_path) in ([], [".run.preselect-lock"]), os.listdir(tmp_path)
