"""The chain of a problem at joint values a script gives: tool poses, the parameter Jacobian, the
linearised error vectors and inverse kinematics, vectorised over arrays of poses.

Joint values, lengths and angles are in the problem's display units (``problem.units``), as in
its file. One pose (a 1-D array of ``dof`` values) gives one result; a 2-D array of poses (one
row per pose) gives one result per row, stacked along the first axis. Results are numpy arrays
when numpy is installed, nested lists otherwise.
"""

from __future__ import annotations

from typing import Any, List, NamedTuple, Optional, Sequence, Tuple, Union

from . import _native
from ._arrays import np
from ._errors import whole as _whole
from ._problem import Problem, as_problem, PathLike
from ._types import ArrayLike, Dist, Measure
from ._types import measure_args as _measure_args

__all__ = ["fk", "jacobian", "errors", "ik", "worst_pose", "Jacobian", "IkResult", "WorstPose", "AXES"]

#: The rows of a Jacobian and the entries of an error vector: tool position, then orientation.
AXES: Tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")


def _tolist(values: Any) -> Any:
    return values.tolist() if hasattr(values, "tolist") else values


def _poses(p: Problem, q: ArrayLike) -> Tuple[List[float], int, bool]:
    """``q`` as flat joint values, the number of poses, and whether one pose was given."""
    dof = p._native.dof
    if dof is None:
        # The library names the problem and the missing chain.
        return [], 0, True
    rows = _tolist(q)
    if isinstance(rows, (int, float)) or not isinstance(rows, Sequence):
        raise TypeError(f"q: expected joint values (a sequence or an array), found {type(q).__name__}")
    single = len(rows) == 0 or not isinstance(rows[0], (list, tuple))
    if single:
        rows = [rows]
    flat: List[float] = []
    for i, row in enumerate(rows):
        row = _tolist(row)
        if not isinstance(row, (list, tuple)) or len(row) != dof:
            found = len(row) if isinstance(row, (list, tuple)) else type(row).__name__
            raise ValueError(f"q: pose {i + 1}: expected {dof} joint values, found {found}")
        flat.extend(float(v) for v in row)
    return flat, len(rows), single


def _shaped(flat: List[float], count: int, shape: Tuple[int, ...], single: bool) -> Any:
    """``flat`` as ``count`` blocks of ``shape`` (one block without the leading axis)."""
    if np is not None:
        array = np.asarray(flat, dtype=float).reshape((count,) + shape)
        return array[0] if single else array
    size = 1
    for n in shape:
        size *= n

    def nest(values: List[float], dims: Tuple[int, ...]) -> Any:
        if len(dims) == 1:
            return list(values)
        step = len(values) // dims[0]
        return [nest(values[i * step : (i + 1) * step], dims[1:]) for i in range(dims[0])]

    blocks = [nest(flat[i * size : (i + 1) * size], shape) for i in range(count)]
    return blocks[0] if single else blocks


def fk(
    problem: Union[Problem, PathLike],
    q: ArrayLike,
    deviation: Optional[ArrayLike] = None,
) -> Any:
    """The tool pose at joint values ``q``: a 4 × 4 homogeneous matrix (translation in the
    display length unit), or one per pose of a 2-D ``q`` (shape ``(n, 4, 4)``).

    ``deviation`` (one value per source, in source order and each in its display unit, as in
    ``problem.sources``) gives the pose of that as-built robot, exactly rather than linearised:
    ``fk(p, q, d) - fk(p, q)`` is, to first order, ``jacobian(p, q).values @ d``.
    Joint limits are not enforced. Raises :class:`InputError` for a linear (stack-up) problem.
    """
    p = as_problem(problem)
    flat, count, single = _poses(p, q)
    dev = None if deviation is None else [float(v) for v in _tolist(deviation)]
    return _shaped(_native.fk(p._native, flat, dev), max(count, 1), (4, 4), single)


class Jacobian(NamedTuple):
    """The parameter Jacobian at one pose or many."""

    #: Shape ``(6, S)`` for one pose, ``(n, 6, S)`` for many: rows :data:`AXES` (display length,
    #: then display angle, per display unit of the column's source), columns ``sources``.
    values: Any
    #: The source names, one per column.
    sources: List[str]
    #: The unit of each source (its column's denominator).
    units: List[str]


def jacobian(problem: Union[Problem, PathLike], q: ArrayLike) -> Jacobian:
    """The 6 × S parameter Jacobian at joint values ``q`` (or at each row of a 2-D ``q``): how
    far each source's error moves the tool, rows ``x, y, z`` (display length per unit of the
    source) and ``rx, ry, rz`` (display angle per unit of the source), in the base frame, the
    columns in the order of ``problem.sources``.

    >>> J = tolalloc.jacobian(problem, [0, 0, 0, 0, 0, 0])  # doctest: +SKIP
    >>> J.values.shape, J.sources[:2]  # doctest: +SKIP
    ((6, 31), ['alpha0', 'a0'])
    """
    p = as_problem(problem)
    flat, count, single = _poses(p, q)
    sources = p.sources
    values = _native.jacobian(p._native, flat)
    return Jacobian(
        _shaped(values, max(count, 1), (6, len(sources)), single),
        [s["name"] for s in sources],
        [s["unit"] for s in sources],
    )


def errors(
    problem: Union[Problem, PathLike],
    q: ArrayLike,
    measure: Optional[Measure] = None,
    dist: Optional[Dist] = None,
    k: Optional[float] = None,
) -> Any:
    """The linearised tool error at joint values ``q`` under the problem's tolerances, per axis
    (:data:`AXES`; display length, then display angle): shape ``(6,)``, or ``(n, 6)`` for a 2-D
    ``q``. Per axis as ``measure`` combines the sources (default: the problem's):

    * ``"paper"``: the signed error with every source at +t together (all at −t: its negative);
    * ``"worst-case"``: the bound ``Σ |J| t`` with independent signs;
    * ``"rss"``: the standard deviation ``√(Σ J² σ²)``, σ from ``dist`` and ``k``.

    The norm of the first three entries is the position figure of that linear measure, as
    :func:`analyze` reports it per pose.
    """
    p = as_problem(problem)
    flat, count, single = _poses(p, q)
    values = _native.errors(p._native, flat, _measure_args(measure, dist, k))
    return _shaped(values, max(count, 1), (6,), single)


class IkResult(NamedTuple):
    """The inverse kinematics of one tool target."""

    #: The distinct joint solutions within the joint limits, shape ``(m, dof)`` (display units).
    solutions: Any
    #: The closest approach found (a solution when there is one).
    closest: Any
    #: Distance of ``closest``'s tool point from the target (display length).
    position_residual: float
    #: Orientation error of ``closest`` (display angle; 0 for a position target).
    orientation_residual: float
    #: Starts tried.
    starts: int

    @property
    def reachable(self) -> bool:
        """Whether some solution was found."""
        return len(self.solutions) > 0


def ik(
    problem: Union[Problem, PathLike],
    target: ArrayLike,
    starts: int = 32,
    seed: int = 0,
) -> Union[IkResult, List[IkResult]]:
    """Every joint solution, within the joint limits, that puts the tool at ``target``: a 4 × 4
    tool pose (position and orientation; translation in the display length unit) or a point
    ``[x, y, z]`` (position only, the orientation free); an array of them (``(n, 4, 4)`` or
    ``(n, 3)``) gives a list of results. Damped least squares from ``starts`` space-filling
    starts (seeded by ``seed``), as the workspace search uses it; a target no start reaches has
    no solutions and its closest approach.
    """
    starts = _whole("starts", starts, 1)
    seed = _whole("seed", seed, 0)
    if seed >= 2**32:
        raise ValueError(f"seed: expected a whole number below 2^32, found {seed}")
    p = as_problem(problem)
    data = _tolist(target)
    if not isinstance(data, (list, tuple)) or not data:
        raise TypeError("target: expected a 4 x 4 pose, a point [x, y, z] or an array of them")
    depth, probe = 0, data
    while isinstance(probe, (list, tuple)) and probe:
        depth, probe = depth + 1, probe[0]
    single = depth == 1 or (depth == 2 and len(data) == 4 and len(data[0]) == 4)
    targets = [data] if single else list(data)
    points: List[float] = []
    rotations: List[float] = []
    poses = None
    for i, t in enumerate(targets):
        t = _tolist(t)
        is_pose = len(t) == 4 and all(isinstance(r, (list, tuple)) and len(r) == 4 for r in t)
        is_point = len(t) == 3 and all(isinstance(v, (int, float)) for v in t)
        if poses is None:
            poses = is_pose
        if (poses and not is_pose) or (not poses and not is_point):
            raise ValueError(
                f"target {i + 1}: expected {'a 4 x 4 pose' if poses else 'a point [x, y, z]'}, "
                "like the first target"
            )
        if is_pose:
            points.extend(float(t[r][3]) for r in range(3))
            rotations.extend(float(t[r][c]) for r in range(3) for c in range(3))
        else:
            points.extend(float(v) for v in t)
    found = _native.ik(p._native, points, rotations if poses else None, starts, seed)
    results = [
        IkResult(
            _shaped([v for s in sol for v in s], len(sol), (p._native.dof or 0,), False)
            if sol
            else ([] if np is None else np.zeros((0, p._native.dof or 0))),
            _shaped(closest[0], 1, (len(closest[0]),), True),
            closest[1],
            closest[2],
            n,
        )
        for sol, closest, n in found
    ]
    return results[0] if single else results


class WorstPose(NamedTuple):
    """The worst pose of a problem's tolerances over its joint limits."""

    #: The measure there (display length; display angle for ``"orientation"``).
    value: float
    #: Its joint values (display units).
    q: Any
    #: The next distinct local maxima, best first, as ``(value, q)``.
    others: List[Tuple[float, Any]]
    #: Space-filling starts evaluated.
    starts: int
    #: Local ascents run.
    local_searches: int


def worst_pose(
    problem: Union[Problem, PathLike],
    target: str = "position",
    measure: Optional[Measure] = None,
    dist: Optional[Dist] = None,
    k: Optional[float] = None,
    seeds: Optional[ArrayLike] = None,
    starts: int = 1000,
    local_searches: int = 16,
    seed: int = 0,
) -> WorstPose:
    """The pose, within the joint limits, where the problem's tolerances do the most harm:
    ``target`` is ``"position"``, ``"orientation"`` or ``"repeatability"``, under ``measure``
    (default: the problem's). Space-filling starts (``starts``, seeded by ``seed``) and the
    poses ``seeds`` (one per row, display units; your own candidates) are scored, the best
    ``local_searches`` and every seed refined by gradient ascent; the search of
    ``analyze(..., workspace=True)`` without a ``[workspace]`` section, over the full joint box.
    """
    starts = _whole("starts", starts, 1)
    local_searches = _whole("local_searches", local_searches, 0)
    seed = _whole("seed", seed, 0)
    if seed >= 2**32:
        raise ValueError(f"seed: expected a whole number below 2^32, found {seed}")
    p = as_problem(problem)
    flat: List[float] = []
    if seeds is not None:
        flat, _, _ = _poses(p, seeds)
    value, q, others, n, refined = _native.worst_pose(
        p._native,
        target,
        _measure_args(measure, dist, k),
        flat,
        starts,
        local_searches,
        seed,
    )

    def joints(values: List[float]) -> Any:
        return _shaped(values, 1, (len(values),), True)

    return WorstPose(value, joints(q), [(v, joints(x)) for v, x in others], n, refined)
