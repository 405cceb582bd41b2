"""Tolerance analysis and allocation for the DH parameters of robot arms.

Python bindings of the Rust crate ``tolalloc`` (the method of Shiakolas, Conrad & Yih): the same
library as the ``tolalloc`` command line, returning the documents it prints with
``--format json`` as dicts and lists.

>>> import tolalloc
>>> problem = tolalloc.Problem.from_path("problems/puma560.toml")  # doctest: +SKIP
>>> report = tolalloc.analyze(problem, measure="paper")  # doctest: +SKIP
>>> round(report["repeatability"]["position"], 4)  # doctest: +SKIP
0.1034

Lengths and angles in results are in the problem's display units, named in ``report["units"]``.
Errors are :class:`TolallocError` subclasses carrying the command line's message.
"""

from __future__ import annotations

import json
from typing import Any, Callable, Dict, Literal, Mapping, Optional, Union, cast

from . import _errors, _native
from ._arrays import numpy_available, with_columns
from ._errors import (
    CheckFailedError,
    FileError,
    InfeasibleError,
    InputError,
    SolverError,
    TolallocError,
)
from ._errors import whole as _whole
from ._problem import PathLike, Problem, Tolerances, as_problem
from . import _types
from ._types import measure_args as _measure_args
from ._types import (
    AllocationDocument,
    AnalysisDocument,
    ArrayLike,
    Convention,
    Dist,
    Length,
    Measure,
    ParetoDocument,
    ParetoPoint,
    Statistics,
    ToleranceEntry,
    Units,
    VerifyDocument,
)

__version__: str = _native.__version__

#: A progress callback: called with the robots simulated so far and the number asked for.
Progress = Callable[[int, int], Any]

__all__ = [
    "Problem",
    "analyze",
    "allocate",
    "pareto",
    "verify",
    "calibration_poses",
    "exit_code",
    "raise_for_status",
    "numpy_available",
    "fk",
    "jacobian",
    "errors",
    "ik",
    "worst_pose",
    "Jacobian",
    "IkResult",
    "WorstPose",
    "AXES",
    "Progress",
    "__version__",
]
__all__ += _types.__all__ + _errors.__all__


def _prepare(
    problem: Union[Problem, PathLike], tolerances: Optional[Tolerances], force: bool
) -> Problem:
    p = as_problem(problem)
    return p if tolerances is None else p.with_tolerances(tolerances, force=force)


def analyze(
    problem: Union[Problem, PathLike],
    measure: Optional[Measure] = None,
    dist: Optional[Dist] = None,
    k: Optional[float] = None,
    tolerances: Optional[Tolerances] = None,
    force: bool = False,
    workspace: bool = False,
) -> AnalysisDocument:
    """Repeatability, accuracy, worst pose and degree of influence of a problem.

    Arguments are those of ``tolalloc analyze``: ``measure`` is ``"paper"``, ``"worst-case"`` or
    ``"rss"`` (default: the problem's ``[analysis] measure``); ``dist`` is ``"uniform"`` or
    ``"normal"`` and ``k`` the coverage factor of the normal distribution (``k`` alone implies
    normal), both for ``"rss"``; ``tolerances`` replaces the problem's tolerances with those of
    an allocation (see :meth:`Problem.with_tolerances`; ``force`` accepts an allocation that is
    not solved or was made for another problem). ``problem`` may also be a path.

    Returns the JSON document of ``tolalloc analyze --format json`` (keys ``repeatability``,
    ``accuracy``, ``static_accuracy``, ``worst_pose``, ``poses``, ``degree_of_influence``,
    ``ranking``, ...), plus ``per_pose``: the ``poses`` list as columns (``name``,
    ``repeatability_position``, ``accuracy_position``, ``accuracy_position_nonlinear``,
    ``accuracy_orientation``, ...), numpy arrays if numpy is installed (``None`` as NaN; a column
    of ``None`` only stays a list), lists otherwise.

    With ``workspace=True`` (``tolalloc analyze --workspace``) the document also holds
    ``workspace``: the accuracy over the problem's ``[workspace]`` region, per target
    (``position``, ``orientation``, ``repeatability``) the worst pose found (``worst``: ``value``,
    joint values ``q``), the next local maxima (``others``), the search's ``starts`` and
    ``local_searches``, the statement from uniform poses (``coverage``: ``samples``, ``above``,
    ``fraction_bound``, ``rule_of_three``), and the certified bound if the file asks for one.

    Raises :class:`InputError` for bad tolerances or a problem without ``[workspace]`` (with
    ``workspace=True``) and :class:`ValueError` for an unknown ``measure`` or ``dist``.
    """
    p = _prepare(problem, tolerances, force)
    document: Dict[str, Any] = json.loads(
        _native.analyze(p._native, _measure_args(measure, dist, k), workspace)
    )
    return cast(AnalysisDocument, with_columns(document, "poses", "per_pose"))


def _threads(threads: Optional[int]) -> Optional[int]:
    return None if threads is None else _whole("threads", threads, 1)


def allocate(
    problem: Union[Problem, PathLike],
    measure: Optional[Measure] = None,
    dist: Optional[Dist] = None,
    k: Optional[float] = None,
    target: Optional[Length] = None,
    tolerances: Optional[Tolerances] = None,
    force: bool = False,
    verify: Optional[int] = None,
    seed: int = 1,
    pose_set_only: bool = False,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> AllocationDocument:
    """The cheapest tolerances that meet the accuracy targets of the ``[allocation]`` section.

    ``measure`` is the measure the targets are stated in (default: the section's), ``dist`` and
    ``k`` the distribution of ``"rss"`` as for :func:`analyze`, ``target`` a position target
    replacing the section's (``"0.4 mm"`` or a number in the display length unit);
    ``tolerances`` replaces the given tolerances (of fixed sources) first. With ``verify=N``
    the allocated tolerances are also simulated on N robots (seed ``seed``, the problem's
    distribution) and the Monte Carlo report (as :func:`verify` returns it, without
    ``per_pose``) is under ``"monte_carlo"``, like ``tolalloc allocate --verify N``;
    ``threads`` and ``progress`` as for :func:`verify`, and Ctrl-C stops the Monte Carlo.

    Returns the JSON document of ``tolalloc allocate --format json``: ``status``
    (``"solved"``, ``"unverified"``, ``"infeasible"``, ``"solver-failure"``),
    ``total_cost``, ``tolerances`` (every source: ``name``, ``value``, ``unit``, ``free``,
    ``cost``, ``at_bound``, ...), ``achieved``, ``binding``, ``marginal_cost``,
    ``infeasibility``, ``solver`` and ``check``. The dict can be passed back as
    ``tolerances=`` to :func:`analyze` and :func:`verify`.

    A problem with a ``[workspace]`` region is allocated over the region (the exchange method:
    allocate, search the region for poses above target, add them, allocate again), unless
    ``pose_set_only``; the document's ``workspace`` then holds the rounds (``rounds``:
    ``poses``, ``cost``, ``worst_ratio``, ``added``), the cost over the pose set alone
    (``pose_set_cost``, ``cost_increase``), ``converged`` and the region's ``survey`` (as
    ``analyze(..., workspace=True)`` gives it). A region with poses still above target after
    the last round makes the status ``"unverified"``.

    Outcomes are data, as in the library: an infeasible target or a solver that gives up is the
    document's ``status`` (with ``infeasibility`` saying which pose and what the bounds allow),
    and a failed check is ``check["passed"] == False``; none of them raises. Where the command
    line would exit 1, 3 or 4, :func:`raise_for_status` raises instead. Raises
    :class:`InputError` for a problem without an ``[allocation]`` section and other bad input,
    :class:`SolverError` when the solver rejects the program.
    """
    if verify is not None:
        verify = _whole("verify", verify, 1)
    seed = _whole("seed", seed, 0)
    p = _prepare(problem, tolerances, force)
    document: Dict[str, Any] = json.loads(
        _native.allocate(
            p._native,
            _measure_args(measure, dist, k),
            target,
            verify,
            seed,
            pose_set_only,
            _threads(threads),
            progress,
        )
    )
    return cast(AllocationDocument, document)


def exit_code(allocation: Mapping[str, Any]) -> int:
    """The command line's exit code for an allocation document: 0 allocated and checked, 1
    unverified (the certificate or the check failed, or a workspace region still has poses above
    target), 3 infeasible, 4 solver failure."""
    status = allocation.get("status")
    if status in ("solved", "unverified"):
        check = allocation.get("check")
        return 0 if status == "solved" and check and check.get("passed") else 1
    return 3 if status == "infeasible" else 4


def raise_for_status(allocation: Mapping[str, Any]) -> Mapping[str, Any]:
    """Returns an allocation document whose tolerances are allocated and checked; raises
    :class:`InfeasibleError`, :class:`SolverError` or :class:`CheckFailedError` (with the exit
    code of the command line) otherwise.

    >>> alloc = tolalloc.raise_for_status(tolalloc.allocate(problem))  # doctest: +SKIP
    """
    code = exit_code(allocation)
    if code == 0:
        return allocation
    units = allocation.get("units", {})
    if code == 3:
        why = allocation.get("infeasibility") or {}
        kind = why.get("kind", "position")
        unit = units.get("angle" if kind == "orientation" else "length", "")
        raise InfeasibleError(
            f"infeasible: the {kind} target {why.get('target')} {unit} cannot be met at pose "
            f"{why.get('pose')}; the bounds allow {why.get('best')} {unit} at best"
        )
    if code == 4:
        detail = allocation.get("status_detail") or "no answer"
        raise SolverError(f"solver failed: {detail}")
    check = allocation.get("check") or {}
    region = allocation.get("workspace") or {}
    if region and not region.get("converged"):
        rounds = len(region.get("rounds", []))
        raise CheckFailedError(
            f"unverified: the workspace region still has poses above target after {rounds} round(s)"
        )
    if check.get("passed"):
        raise CheckFailedError("unverified: the optimality certificate did not pass")
    failures = "; ".join(str(f) for f in check.get("failures", [])) or "no check"
    raise CheckFailedError(f"check failed: {failures}")


def pareto(
    problem: Union[Problem, PathLike],
    start: Length,
    stop: Length,
    steps: int = 10,
    measure: Optional[Measure] = None,
    dist: Optional[Dist] = None,
    k: Optional[float] = None,
    tolerances: Optional[Tolerances] = None,
    force: bool = False,
    pose_set_only: bool = False,
) -> ParetoDocument:
    """The cost of accuracy: allocations at ``steps`` position targets from ``start`` to
    ``stop`` (both included; lengths as for ``target`` of :func:`allocate`), each over the
    problem's ``[workspace]`` region when it has one, unless ``pose_set_only``.

    Returns the JSON document of ``tolalloc pareto --format json`` (``problem``, ``measure``,
    ``units``, ``points``: ``target``, ``total_cost``, ``marginal_cost``, ``status`` and the
    ``tolerances`` allocated (as in :func:`allocate`'s document; ``None`` without a solution)
    per target), plus ``per_point``: the points as columns (``target``, ``total_cost``, ... as numpy arrays
    when numpy is installed; a target without a solution has NaN cost). Infeasible targets are
    points with that status, not errors.
    """
    steps = _whole("steps", steps, 1)
    p = _prepare(problem, tolerances, force)
    document: Dict[str, Any] = json.loads(
        _native.pareto(
            p._native, start, stop, steps, _measure_args(measure, dist, k), pose_set_only
        )
    )
    return cast(ParetoDocument, with_columns(document, "points", "per_point"))


def verify(
    problem: Union[Problem, PathLike],
    samples: int = 100_000,
    seed: int = 1,
    dist: Optional[Dist] = None,
    k: Optional[float] = None,
    tolerances: Optional[Tolerances] = None,
    force: bool = False,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> VerifyDocument:
    """Monte Carlo of the nonlinear kinematics: ``samples`` as-built robots, every toleranced
    source drawn independently (uniform on ±t, or normal with t = k σ), each evaluated at every
    pose. The same ``seed`` gives the same report on any machine and thread count. ``dist`` and
    ``k`` as for :func:`analyze` (default: the problem's distribution, else uniform).

    ``tolerances`` replaces the problem's tolerances first; pass the dict returned by
    :func:`allocate` to verify an allocation. The targets of the ``[allocation]`` section, if
    any, give the ``within_target`` fractions.

    Returns the JSON document of ``tolalloc verify --format json``, in the display units named in
    its ``units``. Keys ``samples``, ``seed``, ``distribution``, ``evaluations``,
    ``position`` and ``orientation`` (``max``, ``p99_73``, ``p99``, ``p95``, ``mean``, ``rms``,
    ...), ``within_target``, ``linear`` (the linear model's worst-case and RSS predictions),
    ``poses`` and ``histogram``; plus ``per_pose``, the ``poses`` list as columns
    (``position_max``, ``position_p99``, ``linear_position_worst_case``, ...).

    For a problem with a ``[calibration]`` each robot is calibrated first (simulated): the
    document is that of the calibrated Monte Carlo (``position``, ``orientation``,
    ``linear_position``, ... as percentiles, ``calibration_poses``, ``iterations``), and
    ``monte_carlo`` holds the document above for the same robots, its ``linear`` the calibrated
    model's residual and noise.

    The run uses every core unless ``threads`` says how many (the report is the same for any
    number). ``progress(done, total)``, if given, is called about every 20 ms from the calling
    thread with the robots simulated so far, and once more at the end. Ctrl-C (or Jupyter's
    interrupt) stops the run within a few chunks and raises ``KeyboardInterrupt``, as does an
    exception raised by ``progress`` (that exception).

    Raises :class:`InputError` for a linear (stack-up) problem or zero samples, and
    :class:`ValueError` for an unknown ``dist`` or a ``k`` that is not positive.
    """
    samples = _whole("samples", samples, 1)
    seed = _whole("seed", seed, 0)
    p = _prepare(problem, tolerances, force)
    document: Dict[str, Any] = json.loads(
        _native.verify(p._native, samples, seed, dist, k, _threads(threads), progress)
    )
    if isinstance(document.get("monte_carlo"), dict):
        with_columns(document["monte_carlo"], "poses", "per_pose")
    return cast(VerifyDocument, with_columns(document, "poses", "per_pose"))


from ._kinematics import (  # noqa: E402
    AXES,
    IkResult,
    Jacobian,
    WorstPose,
    errors,
    fk,
    ik,
    jacobian,
    worst_pose,
)


def calibration_poses(
    problem: Union[Problem, PathLike],
    count: int,
    candidates: Optional[int] = None,
    seed: int = 1,
    criterion: Literal["d-optimal", "min-singular"] = "d-optimal",
) -> Dict[str, Any]:
    """Chooses ``count`` calibration poses that identify the problem's calibrated sources best
    (``tolalloc calibration-poses``): greedy exchange over the candidates (``candidates`` random
    poses within the joint limits, seeded by ``seed``, or the problem's pose set), maximising
    D-optimality or the smallest singular value (``criterion``).

    Returns the JSON document of ``tolalloc calibration-poses --format json``: ``chosen`` (joint
    values in the display units of ``units``), ``observability`` (``log_det``,
    ``smallest_singular_value``, ``condition_number``), the same for ``random`` subsets of the
    same size and for the file's ``current`` calibration poses, and ``toml``, the chosen poses
    as a ``[calibration.poses]`` snippet.

    Raises :class:`InputError` for a problem without ``[calibration]`` or a ``count`` of zero or
    more than the candidates.
    """
    count = _whole("count", count, 1)
    seed = _whole("seed", seed, 0)
    if candidates is not None:
        candidates = _whole("candidates", candidates, 1)
    p = as_problem(problem)
    result: Dict[str, Any] = json.loads(
        _native.calibration_poses(p._native, count, candidates, seed, criterion)
    )
    return result
