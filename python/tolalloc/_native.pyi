"""Type stubs of the native module built from the Rust crate (``src/python.rs``)."""

from typing import Any, Callable, Dict, List, Optional, Tuple, Union

from ._types import MeasureArgs

__version__: str

class Problem:
    """A validated problem (the library's ``Problem``); immutable."""

    @staticmethod
    def from_path(path: str) -> Problem: ...
    @staticmethod
    def from_toml(text: str, name: str = "<string>") -> Problem: ...
    @staticmethod
    def from_toml_at(text: str, path: str) -> Problem: ...
    def with_tolerances(
        self, json_text: str, name: str = "<tolerances>", force: bool = False
    ) -> Problem: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> Optional[str]: ...
    @property
    def source(self) -> Optional[str]: ...
    @property
    def path(self) -> Optional[str]: ...
    @property
    def kind(self) -> str: ...
    @property
    def units(self) -> Dict[str, str]: ...
    @property
    def sources(self) -> List[Dict[str, Any]]: ...
    @property
    def poses(self) -> List[Tuple[str, List[float]]]: ...
    @property
    def has_allocation(self) -> bool: ...
    @property
    def dof(self) -> Optional[int]: ...
    def with_poses(self, q: List[float]) -> Problem: ...

def analyze(
    problem: Problem,
    measure_args: MeasureArgs,
    workspace: bool = False,
) -> str:
    """The JSON text of ``tolalloc analyze --format json`` (with ``--workspace``)."""

def allocate(
    problem: Problem,
    measure_args: MeasureArgs,
    target: Optional[Union[str, float]] = None,
    verify: Optional[int] = None,
    seed: int = 1,
    pose_set_only: bool = False,
    threads: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> str:
    """The JSON text of ``tolalloc allocate --format json`` (with ``--verify``)."""

def pareto(
    problem: Problem,
    start: Union[str, float],
    stop: Union[str, float],
    steps: int,
    measure_args: MeasureArgs,
    pose_set_only: bool = False,
) -> str:
    """The JSON text of ``tolalloc pareto --format json``."""

def verify(
    problem: Problem,
    samples: int = 100000,
    seed: int = 1,
    dist: Optional[str] = None,
    k: Optional[float] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> str:
    """The JSON text of ``tolalloc verify --format json``."""

def fk(problem: Problem, q: List[float], deviation: Optional[List[float]] = None) -> List[float]:
    """Tool frames, 16 values (a 4 x 4 matrix row by row) per pose."""

def jacobian(problem: Problem, q: List[float]) -> List[float]:
    """Parameter Jacobians, 6 x S values (row by row) per pose."""

def errors(
    problem: Problem,
    q: List[float],
    measure_args: MeasureArgs,
) -> List[float]:
    """Linearised error vectors, 6 values per pose."""

def ik(
    problem: Problem,
    points: List[float],
    rotations: Optional[List[float]] = None,
    starts: int = 32,
    seed: int = 0,
) -> List[Tuple[List[List[float]], Tuple[List[float], float, float], int]]:
    """Per target: the solutions, the closest approach (q, residuals) and the starts tried."""

def to_toml(data: Any) -> str:
    """Python data written as a TOML document (``None`` values of dict keys left out)."""

def worst_pose(
    problem: Problem,
    target: str,
    measure_args: MeasureArgs,
    seeds: List[float] = ...,
    starts: int = 1000,
    local_searches: int = 16,
    seed: int = 0,
) -> Tuple[float, List[float], List[Tuple[float, List[float]]], int, int]:
    """The worst value, its joint values, the other maxima, starts and local searches."""

def calibration_poses(
    problem: Problem,
    count: int,
    candidates: Optional[int] = None,
    seed: int = 1,
    criterion: str = "d-optimal",
) -> str: ...
