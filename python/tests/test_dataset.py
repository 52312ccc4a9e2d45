"""generate and Dataset: the CLI's bytes, arrays of the right shapes, an interrupted call."""

import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import preselect


def test_generate_writes_the_clis_dataset_byte_for_byte(tmp_path, cli, own):
    toml = tmp_path / "own.toml"
    toml.write_text(own.to_toml())
    out = tmp_path / "cli"
    subprocess.run(
        [str(cli), "generate", "-s", str(toml), "--seed", "11", "--backend", "cpu", "--out", str(out), "-q"],
        check=True,
        capture_output=True,
    )
    data = preselect.generate(own, backend="cpu", seed=11)
    data.to_csv(tmp_path / "py.csv")
    assert (tmp_path / "py.csv").read_bytes() == (out / "dataset.csv").read_bytes()
    assert data.summary["seed"] == 11
    assert data.summary["rows"] == len(data)


def test_the_same_rows_on_any_number_of_threads(own):
    a = preselect.generate(own, backend="cpu", threads=1)
    b = preselect.generate(own, backend="cpu", threads=2)
    assert np.array_equal(a.angles, b.angles) and np.array_equal(a.xy, b.xy)


def test_arrays_agree_with_the_rows_and_the_scenario(tmp_path, obstacle, obstacle_data):
    d = obstacle_data
    n = len(d)
    assert d.xy.shape == (n, 2) and d.xy.dtype == np.float64
    assert d.angles.shape == (n, obstacle.n_links) and d.angles.dtype == np.float64
    assert d.tile.shape == (n, 2) and d.tile.dtype == np.int64
    assert d.fitness.shape == (n,)
    # Every row lies in its own tile, within the joint limits, and reaches its end point.
    a = obstacle.area
    col = np.floor((d.xy[:, 0] - a["x"][0]) / a["tile"]).astype(int)
    row = np.floor((d.xy[:, 1] - a["y"][0]) / a["tile"]).astype(int)
    assert np.array_equal(np.column_stack([col, row]), d.tile)
    assert (np.abs(d.angles) <= obstacle.limits + 1e-6).all()
    from conftest import fk

    # The sampler computes in f32: its end points agree to f32's precision.
    assert np.abs(fk(obstacle.links, d.angles) - d.xy).max() < 1e-3
    d.to_csv(tmp_path / "d.csv")
    back = preselect.Dataset.from_csv(tmp_path / "d.csv")
    assert np.array_equal(back.angles, d.angles) and back.summary is None
    back.to_csv(tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_bytes() == (tmp_path / "d.csv").read_bytes()


def test_bad_arguments_raise_value_errors(own, tmp_path):
    with pytest.raises(ValueError, match="backend"):
        preselect.generate(own, backend="tpu")
    with pytest.raises(FileNotFoundError):
        preselect.Dataset.from_csv(tmp_path / "missing.csv")
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="bad.csv"):
        preselect.Dataset.from_csv(tmp_path / "bad.csv")


def test_ctrl_c_stops_generate_within_a_second():
    s = preselect.Scenario.builtin("obstacle-refined")
    sent = []

    def interrupt():
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.5, interrupt)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        preselect.generate(s, backend="cpu")
    stopped = time.monotonic()
    timer.join()
    assert sent and stopped - sent[0] < 1.0, stopped - sent[0]


def test_progress_reports_to_an_object_and_as_lines(own, capfd):
    class Record:
        def __init__(self):
            self.calls = []

        def start(self, what, unit, total):
            self.calls.append(("start", what, unit, total))

        def advance(self, done, message):
            self.calls.append(("advance", done))

        def finish(self):
            self.calls.append(("finish",))

        def note(self, line):
            self.calls.append(("note", line))

    r = Record()
    preselect.generate(own, backend="cpu", progress=r)
    kinds = [c[0] for c in r.calls]
    assert kinds.count("start") >= 1 and kinds.count("finish") >= 1 and "advance" in kinds
    first = next(c for c in r.calls if c[0] == "start")
    # The sampling stage's length is the scenario's budget (sampling.budget in conftest).
    assert first[1:] == ("sampling", "samples", 20_000_000)
    capfd.readouterr()
    preselect.generate(own, backend="cpu", progress=True)
    err = capfd.readouterr().err
    try:
        import tqdm  # noqa: F401
    except ImportError:
        assert "sampling: 0/20000000 samples" in err and "sampling: done" in err
    else:
        assert "sampling" in err
    preselect.generate(own, backend="cpu", progress=False)
    assert capfd.readouterr().err == ""


def test_generate_releases_the_gil(own):
    """A Python thread keeps running while generate works (it would stop dead if the GIL
    were held): it counts at least a few thousand steps during the call."""
    counts = {"during": 0}
    running = threading.Event()
    done = threading.Event()

    def count():
        running.set()
        while not done.is_set():
            counts["during"] += 1
            time.sleep(0)

    t = threading.Thread(target=count)
    t.start()
    running.wait()
    before = counts["during"]
    preselect.generate(own, backend="cpu")
    during = counts["during"] - before
    done.set()
    t.join()
    assert during > 1000, during
