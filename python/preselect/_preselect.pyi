"""Type stubs of the extension module (preselect._preselect); preselect re-exports it."""

from os import PathLike
from typing import Any, Literal, Optional, Protocol, Sequence, TypedDict, Union, final

import numpy as np
import numpy.typing as npt

__all__ = ["Scenario", "Dataset", "Network", "Solver", "generate", "train", "run", "__version__"]

__version__: str

_Backend = Literal["auto", "gpu", "cpu"]
_Method = Literal["br", "lm", "scg"]
_ArrayLike2 = Union[npt.NDArray[np.float64], Sequence[Sequence[float]]]
_StrPath = Union[str, "PathLike[str]"]

class _Progress(Protocol):
    """What ``progress=`` takes besides True/False: called on the calling thread."""

    def start(self, what: str, unit: str, total: int) -> None: ...
    def advance(self, done: int, message: str) -> None: ...
    def finish(self) -> None: ...
    def note(self, line: str) -> None: ...

_ProgressArg = Union[bool, None, _Progress]

class _Area(TypedDict):
    x: tuple[float, float]
    y: tuple[float, float]
    tile: float

@final
class Scenario:
    """A manipulator, its working area, obstacles and path, with the method's settings."""

    @staticmethod
    def builtin(name: str) -> Scenario:
        """A built-in scenario by name; ValueError for an unknown one."""
    @staticmethod
    def builtin_names() -> list[str]:
        """The names ``Scenario.builtin`` takes."""
    @staticmethod
    def from_toml(source: Union[str, PathLike[str]]) -> Scenario:
        """From a TOML file (a path) or TOML text; ValueError with the CLI's message."""
    def to_toml(self) -> str:
        """TOML with every default made explicit."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def links(self) -> list[float]:
        """Link lengths, base to end point."""
    @property
    def n_links(self) -> int: ...
    @property
    def limits(self) -> npt.NDArray[np.float64]:
        """Joint limits in radians, one per joint."""
    @property
    def area(self) -> _Area: ...
    @property
    def obstacles(self) -> list[npt.NDArray[np.float64]]:
        """Each obstacle's vertices, counter-clockwise, (k, 2)."""
    @property
    def path(self) -> npt.NDArray[np.float64]:
        """The path's polyline, (P, 2)."""
    @property
    def seed(self) -> int:
        """The sampling seed."""

@final
class Dataset:
    """A preselected training set; ``to_csv`` writes the CLI's dataset.csv bytes."""

    @property
    def xy(self) -> npt.NDArray[np.float64]:
        """End points, (N, 2)."""
    @property
    def angles(self) -> npt.NDArray[np.float64]:
        """Joint angles in radians, (N, n)."""
    @property
    def tile(self) -> npt.NDArray[np.int64]:
        """Each row's tile (column, row), (N, 2)."""
    @property
    def fitness(self) -> npt.NDArray[np.float64]:
        """Each row's fitness, (N,)."""
    @property
    def summary(self) -> Optional[dict[str, Any]]:
        """The generation's summary (summary.json's fields); None when read from a file."""
    @property
    def n_links(self) -> int: ...
    def __len__(self) -> int: ...
    def to_csv(self, path: _StrPath) -> None:
        """Writes dataset.csv whole (a FIFO or a device in place); ValueError for a folder."""
    @staticmethod
    def from_csv(path: _StrPath) -> Dataset:
        """Reads a dataset.csv the CLI or ``to_csv`` wrote."""

@final
class Network:
    """A trained 2-H-n MLP: end point in, one angle per joint (radians) out."""

    def predict(
        self, xy: _ArrayLike2, scenario: Optional[Scenario] = None
    ) -> npt.NDArray[np.float64]:
        """(N, 2) end points to (N, n) angles; with ``scenario``, held to its joint limits."""
    def save(self, path: _StrPath) -> None:
        """Writes the CLI's network JSON."""
    @staticmethod
    def load(path: _StrPath) -> Network:
        """Reads a network JSON the CLI or ``save`` wrote."""
    @property
    def hidden(self) -> int: ...
    @property
    def outputs(self) -> int: ...
    @property
    def training(self) -> dict[str, Any]:
        """The JSON file's ``training`` record."""

class _Solution(TypedDict):
    angles: npt.NDArray[np.float64]
    network: npt.NDArray[np.float64]
    error: npt.NDArray[np.float64]
    status: npt.NDArray[np.str_]
    method: npt.NDArray[np.str_]
    iterations: npt.NDArray[np.int64]
    violations: list[list[str]]

class _Seam(TypedDict):
    segment: int
    point: int
    points: int
    target: tuple[float, float]
    step_deg: float
    reason: Literal["fast", "family change", "no previous pose"]

class _PathSolution(_Solution):
    xy: npt.NDArray[np.float64]
    segment: npt.NDArray[np.int64]
    step_deg: npt.NDArray[np.float64]
    seams: list[_Seam]

@final
class Solver:
    """Inverse kinematics from a trained network: exact, feasible poses with a status."""

    def __new__(
        cls,
        network: Network,
        scenario: Scenario,
        dataset: Optional[Dataset] = None,
        seed: int = 1,
        restarts: int = 20,
    ) -> Solver: ...
    @staticmethod
    def from_run(dir: _StrPath, seed: int = 1, restarts: int = 20) -> Solver:
        """The solver of a folder ``preselect run`` (or ``preselect.run``) wrote."""
    @property
    def scenario(self) -> Scenario: ...
    def solve(self, xy: _ArrayLike2) -> _Solution:
        """Solves each target, in parallel."""
    def solve_path(self, points: _ArrayLike2, step: float = 0.5) -> _PathSolution:
        """Walks the polyline in steps of at most ``step``, reporting every seam."""

def generate(
    scenario: Scenario,
    backend: _Backend = "auto",
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    progress: _ProgressArg = None,
) -> Dataset:
    """The training set of ``scenario``, as ``preselect generate`` makes it."""

def train(
    dataset: Dataset,
    method: _Method = "br",
    hidden: int = 19,
    seed: int = 1,
    position_weight: Optional[float] = None,
    scenario: Optional[Scenario] = None,
    epochs: int = 1000,
    clearance_weight: Optional[float] = None,
    validation: bool = False,
    progress: _ProgressArg = None,
) -> Network:
    """One training run, as ``preselect train`` does."""

def run(
    scenario: Scenario,
    out: _StrPath,
    backend: _Backend = "auto",
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    methods: Optional[Sequence[_Method]] = None,
    runs: int = 3,
    area_targets: int = 2000,
    progress: _ProgressArg = None,
) -> dict[str, Any]:
    """What ``preselect run --out OUT`` does (methods: default br and lm); returns
    summary.json as a dict."""
