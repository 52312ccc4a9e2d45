"""Shared fixtures: the CLI binary of this repository (to compare bytes with), and small
scenarios that run in seconds."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

import preselect

REPO = Path(__file__).resolve().parents[2]

# Our own scenario, not one of the paper's: 5 unequal links, a floating square and a path
# that goes around three of its sides. Small tiles' count keeps it fast.
OWN = """
name = "own-square"
description = "5 links, a floating square, a path around three sides of it"
path = [[-40.0, 50.0], [-40.0, 85.0], [20.0, 85.0], [20.0, 50.0]]

[arm]
links = [30.0, 25.0, 25.0, 20.0, 15.0]
joint_limits_deg = 120.0

[area]
x = [-70.0, 50.0]
y = [30.0, 110.0]
tile = 10.0

[[obstacles]]
rect = { x = [-25.0, 5.0], y = [55.0, 75.0] }

[feasibility]
approach_from_above = false

[fitness]
clearance_sum = 1.0
clearance_min = 0.0
least_bending = 0.0

[sampling]
pool = 2000
budget = 20000000
seed = 7

[smoothing]
delta = 0.5
keep = 5
start = "auto"

[refinement]
rounds = 1
per_tile = 5000
"""


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `preselect` binary: $PRESELECT_CLI, else target/release/preselect, built if absent."""
    given = os.environ.get("PRESELECT_CLI")
    path = Path(given) if given else REPO / "target" / "release" / "preselect"
    if not path.exists():
        subprocess.run(["cargo", "build", "--release", "--bin", "preselect"], cwd=REPO, check=True)
    return path


@pytest.fixture(scope="session")
def own() -> preselect.Scenario:
    return preselect.Scenario.from_toml(OWN)


@pytest.fixture(scope="session")
def obstacle() -> preselect.Scenario:
    return preselect.Scenario.builtin("obstacle")


@pytest.fixture(scope="session")
def obstacle_data(obstacle) -> preselect.Dataset:
    return preselect.generate(obstacle, backend="cpu")


@pytest.fixture(scope="session")
def obstacle_net(obstacle_data, obstacle) -> preselect.Network:
    return preselect.train(obstacle_data, method="br", scenario=obstacle)


def fk(links, angles):
    """End points of poses (N, n): the planar chain's forward kinematics, written here."""
    import numpy as np

    phi = np.cumsum(angles, axis=1)
    links = np.asarray(links)
    return np.column_stack([(links * np.cos(phi)).sum(axis=1), (links * np.sin(phi)).sum(axis=1)])
