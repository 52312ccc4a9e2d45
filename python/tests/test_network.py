"""train and Network: the CLI's eval to 1e-12, its JSON both ways, shapes checked."""

import csv
import subprocess

import numpy as np
import pytest

import preselect


def eval_angles(cli, net_file, scenario_file, out):
    subprocess.run(
        [str(cli), "eval", "--net", str(net_file), "--scenario", str(scenario_file), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    with open(out / "eval.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    betas = sorted((k for k in rows[0] if k.startswith("beta")), key=lambda k: int(k.split("_")[-1]))
    return np.array([[float(r[k]) for k in betas] for r in rows])


def test_predict_equals_the_clis_eval(tmp_path, cli, obstacle, obstacle_net, own):
    net_file = tmp_path / "net.json"
    obstacle_net.save(net_file)
    toml = tmp_path / "s.toml"
    toml.write_text(obstacle.to_toml())
    expected = eval_angles(cli, net_file, toml, tmp_path)
    got = obstacle_net.predict(obstacle.path, scenario=obstacle)
    assert got.shape == expected.shape == (len(obstacle.path), obstacle.n_links)
    assert np.abs(got - expected).max() <= 1e-12
    raw = obstacle_net.predict(obstacle.path)
    assert np.array_equal(np.clip(raw, -obstacle.limits, obstacle.limits), got)


def test_save_and_load_give_the_same_network(tmp_path, obstacle_net):
    f = tmp_path / "n.json"
    obstacle_net.save(f)
    back = preselect.Network.load(f)
    xy = np.random.default_rng(3).uniform([-90, 0], [90, 100], size=(500, 2))
    assert np.array_equal(back.predict(xy), obstacle_net.predict(xy))
    assert back.training == obstacle_net.training
    assert back.training["method"] == "br" and back.hidden == 19 and back.outputs == 7


def test_predict_in_batches_equals_one_by_one(obstacle_net):
    xy = np.random.default_rng(4).uniform([-90, 0], [90, 100], size=(10_001, 2))
    whole = obstacle_net.predict(xy)
    ones = np.vstack([obstacle_net.predict(xy[i : i + 1]) for i in range(0, len(xy), 997)])
    assert np.array_equal(whole[::997], ones)
    # A strided view and a list give the same answers as the contiguous array.
    wide = np.zeros((len(xy), 4))
    wide[:, ::2] = xy
    assert np.array_equal(obstacle_net.predict(wide[:, ::2]), whole)
    assert np.array_equal(obstacle_net.predict(xy[:5].tolist()), whole[:5])


@pytest.mark.parametrize(
    "value, says",
    [
        (np.zeros((4, 3)), r"xy: expected a float64 array of shape \(N, 2\), got shape \[4, 3\]"),
        (np.zeros(2), r"xy: expected a float64 array of shape \(N, 2\), got shape \[2\]"),
        (np.zeros((4, 2), dtype=np.float32), r"xy: expected a float64 array .* got a float32 array of shape \[4, 2\]"),
        (np.zeros((4, 2), dtype=np.int64), r"got a int64 array"),
        ("not numbers", r"xy: expected a float64 array of shape \(N, 2\)"),
    ],
)
def test_bad_shapes_and_dtypes_name_the_argument(obstacle_net, value, says):
    with pytest.raises(ValueError, match=says):
        obstacle_net.predict(value)


def test_train_checks_its_arguments(obstacle_data, obstacle, own):
    with pytest.raises(ValueError, match="method"):
        preselect.train(obstacle_data, method="adam")
    with pytest.raises(ValueError, match="scenario"):
        preselect.train(obstacle_data, position_weight=5.0)
    with pytest.raises(ValueError, match="validation"):
        preselect.train(obstacle_data, method="br", validation=True)
    net = preselect.train(obstacle_data, method="lm", epochs=5, seed=3)
    assert net.training["epochs"] <= 5 and net.training["seed"] == 3
    with pytest.raises(ValueError, match="links"):
        net.predict(own.path, scenario=own)


def test_training_with_the_scenario_reaches_the_path(obstacle, obstacle_net):
    from conftest import fk

    angles = obstacle_net.predict(obstacle.path, scenario=obstacle)
    reached = fk(obstacle.links, angles)
    error = np.linalg.norm(reached - obstacle.path, axis=1)
    assert error.max() < 0.05 * sum(obstacle.links)
