"""A notebook-style tour of preselect from Python: generate a preselected training set,
train a network on it, solve a path exactly, and plot the arm along it.

    pip install ./python            # from the repository root
    python examples/python/path_tour.py [--scenario NAME] [--out FIGURE.png] [--no-plot]

Each block below is one notebook cell. The plot needs matplotlib; without it (or with
--no-plot) the script prints its numbers only.
"""

import argparse
import time

import numpy as np

import preselect

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--scenario", default="obstacle-refined", help="a built-in name or a TOML file")
parser.add_argument("--out", default="path_tour.png", help="where the figure goes")
parser.add_argument("--no-plot", action="store_true", help="numbers only, no figure")
args = parser.parse_args()

# %% The scenario: a built-in, or your own TOML file.
if args.scenario in preselect.Scenario.builtin_names():
    scenario = preselect.Scenario.builtin(args.scenario)
else:
    scenario = preselect.Scenario.from_toml(args.scenario)
print(scenario)

# %% The training set: millions of random poses, the feasible and fittest kept per tile.
t = time.perf_counter()
data = preselect.generate(scenario, progress=True)
summary = data.summary or {}  # a generated dataset always has one; one read from a file, None
print(f"{len(data)} rows in {time.perf_counter() - t:.1f} s, coverage {summary['coverage_pct']:.1f} %")

# %% A 2-19-n network, Bayesian regularization, with the end-point and clearance terms.
t = time.perf_counter()
net = preselect.train(data, method="br", scenario=scenario, progress=True)
print(f"{net} in {time.perf_counter() - t:.1f} s")

# %% The network alone on the path, then the solver: exact and feasible, point by point.
angles = net.predict(scenario.path, scenario=scenario)
links = np.asarray(scenario.links)
phi = np.cumsum(angles, axis=1)
reached = np.column_stack([(links * np.cos(phi)).sum(1), (links * np.sin(phi)).sum(1)])
miss = np.linalg.norm(reached - scenario.path, axis=1)
print(f"network alone: largest miss {miss.max():.3f} ({100 * miss.max() / sum(scenario.links):.2f} % of the reach)")

solver = preselect.Solver(net, scenario, data)
walk = solver.solve_path(scenario.path, step=0.5)
exact = (walk["status"] == "exact").mean()
print(
    f"solver: {len(walk['xy'])} points, {100 * exact:.1f} % exact, largest error {walk['error'].max():.1e}, "
    f"largest joint step {walk['step_deg'].max():.2f} deg, {len(walk['seams'])} seams"
)
for seam in walk["seams"]:
    print(f"  seam on segment {seam['segment']} at {seam['target']}: {seam['reason']}, {seam['step_deg']:.1f} deg")

# %% The arm along the path (every 10th pose), the obstacles and the path.
if not args.no_plot:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure")
    else:
        fig, ax = plt.subplots(figsize=(8, 5))
        for ob in scenario.obstacles:
            ax.fill(ob[:, 0], ob[:, 1], color="0.8")
        for pose in walk["angles"][::10]:
            p = np.cumsum(pose)
            x = np.concatenate([[0], np.cumsum(links * np.cos(p))])
            y = np.concatenate([[0], np.cumsum(links * np.sin(p))])
            ax.plot(x, y, color="tab:blue", lw=0.8, alpha=0.6)
        ax.plot(scenario.path[:, 0], scenario.path[:, 1], "k--", lw=1)
        ax.set_aspect("equal")
        ax.set_title(f"{scenario.name}: the solver's poses along the path")
        fig.savefig(args.out, dpi=120)
        print(f"wrote {args.out}")
