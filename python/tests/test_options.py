"""Every option the CLI refuses before work, refused by the Python package too: the same
rule from the library, named as Python spells the argument (never a command-line flag)."""

import re

import pytest

import preselect


def refused(call, says):
    """`call` raises ValueError whose message starts with `says` and names no CLI flag."""
    with pytest.raises(ValueError) as e:
        call()
    message = str(e.value)
    assert message.startswith(says), message
    assert not re.search(r"(^|\s)--[a-z]", message), f"a CLI flag in: {message}"
    return message


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"runs": 0}, "runs=0: must be at least 1"),
        ({"methods": []}, "methods: must name at least one method"),
        ({"methods": ["br", "lm", "br"]}, "methods=br,lm,br: names br twice; give each method once"),
        ({"area_targets": 10_000_001}, "area_targets=10000001: at most 10000000"),
        ({"threads": 100_000}, "threads=100000: at most"),
        ({"backend": "tpu"}, "backend: `tpu` is none of auto, gpu, cpu"),
    ],
)
def test_run_refuses_what_the_cli_refuses(obstacle, tmp_path, kwargs, says):
    refused(lambda: preselect.run(obstacle, tmp_path / "out", **kwargs), says)
    assert not (tmp_path / "out").exists(), "refused before any work"


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"hidden": 0}, "hidden=0: must be at least 1"),
        ({"epochs": 0}, "epochs=0: must be at least 1"),
        ({"method": "br", "validation": True}, "validation: does not apply to br"),
        ({"position_weight": 2000.0, "with_scenario": True}, "position_weight=2000: must be a number in [0, 1000]"),
        ({"clearance_weight": float("inf"), "with_scenario": True}, "clearance_weight=inf: must be a number in [0, 1000]"),
        (
            {"position_weight": 0.0, "clearance_weight": 5.0, "with_scenario": True},
            "clearance_weight=5: needs an end-point weight > 0",
        ),
        ({"position_weight": 5.0}, "position_weight=5: needs the arm's link lengths, which the dataset does not hold"),
        ({"clearance_weight": 5.0}, "clearance_weight=5: needs the scenario's obstacles and links"),
        ({"method": "adam"}, "method: `adam` is none of br, lm, scg"),
    ],
)
def test_train_refuses_what_the_cli_refuses(obstacle_data, obstacle, kwargs, says):
    if kwargs.pop("with_scenario", False):
        kwargs["scenario"] = obstacle
    refused(lambda: preselect.train(obstacle_data, **kwargs), says)


def test_generate_refuses_what_the_cli_refuses(obstacle):
    refused(lambda: preselect.generate(obstacle, threads=100_000), "threads=100000: at most")
    refused(lambda: preselect.generate(obstacle, backend="tpu"), "backend: `tpu`")
