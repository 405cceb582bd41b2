"""Types of the package's arguments and of the documents it returns.

The documents are the JSON the command line prints with ``--format json``, parsed; the
``TypedDict`` classes name their main keys for type checkers and editors (``total=False``: a key
that a document leaves out, or that a later version adds, is not an error). See the module docs
of ``src/report/`` for every key.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Union

try:  # Literal, Protocol and TypedDict are in typing from Python 3.8
    from typing import Literal, Protocol, TypedDict
except ImportError:  # pragma: no cover
    from typing_extensions import Literal, Protocol, TypedDict  # type: ignore[assignment]

__all__ = [
    "ArrayLike",
    "Measure",
    "Dist",
    "Convention",
    "Length",
    "Units",
    "AnalysisDocument",
    "AllocationDocument",
    "ToleranceEntry",
    "ParetoDocument",
    "ParetoPoint",
    "VerifyDocument",
    "Statistics",
]

#: The accuracy measures (see ``tolalloc analyze --help``).
Measure = Literal["paper", "worst-case", "rss"]
#: Distributions of the source errors for the ``"rss"`` measure and the Monte Carlo.
Dist = Literal["uniform", "normal"]


class MeasureArgs(TypedDict):
    """The measure and distribution of a call as the native module takes them; each ``None``
    takes the problem file's."""

    measure: Optional[Measure]
    dist: Optional[Dist]
    k: Optional[float]


def measure_args(
    measure: Optional[Measure], dist: Optional[Dist], k: Optional[float]
) -> MeasureArgs:
    """The ``measure``, ``dist`` and ``k`` arguments of a call, for the native module."""
    return {"measure": measure, "dist": dist, "k": k}


#: DH conventions: ``"modified"`` (Craig) or ``"standard"``.
Convention = Literal["modified", "standard"]
#: A length: a quantity string (``"0.4 mm"``) or a number in the problem's display length unit.
Length = Union[str, float]


class SupportsArray(Protocol):
    """Anything numpy can turn into an array (numpy arrays among them)."""

    def __array__(self, *args: Any, **kwargs: Any) -> Any: ...


#: Numbers, nested sequences of numbers, or arrays (numpy or anything with ``__array__``).
ArrayLike = Union[Sequence[Any], SupportsArray]


class Units(TypedDict):
    """The display units of every length and angle in a document."""

    length: str
    angle: str


class ToleranceEntry(TypedDict, total=False):
    """One source of an allocation: its tolerance (``None`` when exact) and how it was chosen."""

    name: str
    group: str
    value: Optional[float]
    unit: str
    free: bool
    cost: Optional[float]
    at_bound: bool
    at_lower: bool
    at_upper: bool
    no_influence: bool
    bounds: Optional[List[float]]


class _Document(TypedDict, total=False):
    """What every document of a problem holds: its name, the measure and the display units."""

    problem: str
    measure: str
    units: Units


class AnalysisDocument(_Document, total=False):
    """What :func:`tolalloc.analyze` returns."""

    file: str
    distribution: Any
    repeatability: Dict[str, Any]
    accuracy: Dict[str, Any]
    static_accuracy: Dict[str, Any]
    worst_pose: Dict[str, Any]
    pose_count: int
    poses: List[Dict[str, Any]]
    worst_poses: Any
    degree_of_influence_pose: Any
    degree_of_influence: Any
    ranking: List[Any]
    exact: List[Any]
    no_influence: List[Any]
    dependent: List[Any]
    identifiability: Optional[Dict[str, Any]]
    workspace: Optional[Dict[str, Any]]
    per_pose: Dict[str, Any]
    calibration: Optional[Dict[str, Any]]


class AllocationDocument(_Document, total=False):
    """What :func:`tolalloc.allocate` returns."""

    status: str
    status_detail: Optional[str]
    targets: Dict[str, Optional[float]]
    total_cost: Optional[float]
    tolerances: List[ToleranceEntry]
    achieved: Optional[Dict[str, Any]]
    binding: Any
    marginal_cost: Any
    marginal_cost_orientation: Any
    marginal_cost_repeatability: Any
    no_influence: List[Any]
    infeasibility: Optional[Dict[str, Any]]
    solver: Dict[str, Any]
    check: Optional[Dict[str, Any]]
    workspace: Optional[Dict[str, Any]]
    monte_carlo: Optional[Dict[str, Any]]
    calibration: Optional[Dict[str, Any]]


class ParetoPoint(TypedDict, total=False):
    """One target of a Pareto sweep, with the tolerances allocated there."""

    target: float
    total_cost: Optional[float]
    marginal_cost: Optional[float]
    status: str
    status_detail: Optional[str]
    tolerances: Optional[List[ToleranceEntry]]


class ParetoDocument(_Document, total=False):
    """What :func:`tolalloc.pareto` returns."""

    unit: str
    points: List[ParetoPoint]
    per_point: Dict[str, Any]


class Statistics(TypedDict, total=False):
    """The distribution of one error over the simulated robots."""

    max: float
    p99_73: float
    p99: float
    p95: float
    mean: float
    rms: float


class VerifyDocument(TypedDict, total=False):
    """What :func:`tolalloc.verify` returns."""

    samples: int
    seed: int
    distribution: Any
    units: Units
    evaluations: int
    position: Statistics
    orientation: Statistics
    target_position: Optional[float]
    target_orientation: Optional[float]
    within_target: Optional[float]
    linear: Dict[str, Any]
    poses: List[Dict[str, Any]]
    histogram: Dict[str, Any]
    per_pose: Dict[str, Any]
