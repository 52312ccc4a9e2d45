"""Scenario: built-ins, TOML in and out, properties, and the CLI's validation messages."""

import subprocess

import numpy as np
import pytest

import preselect


def test_every_builtin_loads_with_its_properties():
    names = preselect.Scenario.builtin_names()
    assert {"obstacle-refined", "wrap", "ten-link"} <= set(names)
    for name in names:
        s = preselect.Scenario.builtin(name)
        assert s.name == name
        assert s.n_links == len(s.links) == len(s.limits)
        assert s.limits.dtype == np.float64 and (s.limits > 0).all()
        assert s.path.ndim == 2 and s.path.shape[1] == 2
        a = s.area
        assert a["x"][0] < a["x"][1] and a["y"][0] < a["y"][1] and a["tile"] > 0
        for ob in s.obstacles:
            assert ob.shape[1] == 2 and len(ob) >= 3
        assert name in repr(s)


def test_obstacle_refined_is_the_papers():
    s = preselect.Scenario.builtin("obstacle-refined")
    assert s.links == [25.0] * 7
    assert np.allclose(s.limits, np.radians(120.0))
    assert s.area == {"x": (-90.0, 90.0), "y": (20.0, 120.0), "tile": 5.0}
    assert len(s.obstacles) == 1
    assert np.array_equal(np.sort(s.obstacles[0][:, 0]), [10.0, 10.0, 50.0, 50.0])


def test_toml_round_trip_through_text_and_file(tmp_path, own):
    text = own.to_toml()
    again = preselect.Scenario.from_toml(text)
    assert again.to_toml() == text
    f = tmp_path / "own.toml"
    f.write_text(text)
    for source in (f, str(f)):
        s = preselect.Scenario.from_toml(source)
        assert s.to_toml() == text
        assert np.array_equal(s.path, own.path)


def test_unknown_builtin_names_the_choices():
    with pytest.raises(ValueError, match="obstacle-refined"):
        preselect.Scenario.builtin("no-such-arm")


def test_a_bad_scenario_raises_the_clis_message(tmp_path, cli, own):
    bad = own.to_toml().replace("tile = 10.0", "tile = -3.0")
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    with pytest.raises(ValueError) as e:
        preselect.Scenario.from_toml(f)
    message = str(e.value)
    assert "area.tile" in message and "-3" in message
    shown = subprocess.run([str(cli), "scenario", "show", str(f)], capture_output=True, text=True)
    assert shown.returncode == 2
    assert message in shown.stderr


def test_not_a_file_nor_toml():
    with pytest.raises(ValueError, match="neither an existing file nor TOML"):
        preselect.Scenario.from_toml("no/such/file.toml")
    with pytest.raises(ValueError, match="source"):
        preselect.Scenario.from_toml(42)
