"""preselect: neural inverse kinematics of redundant planar manipulators, trained on
Monte-Carlo data preselected by feasibility and fitness functions.

A thin Python face over the Rust library (the same code as the ``preselect`` command):

>>> import preselect
>>> s = preselect.Scenario.builtin("obstacle-refined")
>>> data = preselect.generate(s)                      # the CLI's dataset.csv, in memory
>>> net = preselect.train(data, method="br", scenario=s)
>>> angles = net.predict(s.path)                      # (P, 7) radians
>>> answer = preselect.Solver(net, s, data).solve(s.path)
>>> answer["status"][0], answer["error"].max() < 1e-9
('exact', True)

Arrays are float64 numpy arrays; long calls release the GIL and stop on Ctrl-C with
KeyboardInterrupt.
"""

from ._preselect import (
    Dataset,
    Network,
    Scenario,
    Solver,
    __version__,
    generate,
    run,
    train,
)

__all__ = [
    "Dataset",
    "Network",
    "Scenario",
    "Solver",
    "__version__",
    "generate",
    "run",
    "train",
]
