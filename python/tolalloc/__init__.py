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
from typing import Any, Dict, Literal, Optional, Union

from . import _native
from ._arrays import numpy_available, with_columns
from ._errors import (
    CheckFailedError,
    FileError,
    InfeasibleError,
    InputError,
    SolverError,
    TolallocError,
)
from ._problem import PathLike, Problem, Tolerances, as_problem

__version__: str = _native.__version__

#: The accuracy measures (see ``tolalloc analyze --help``).
Measure = Literal["paper", "worst-case", "rss"]
#: Distributions of the source errors for the ``"rss"`` measure.
Dist = Literal["uniform", "normal"]

__all__ = [
    "Problem",
    "analyze",
    "numpy_available",
    "Measure",
    "Dist",
    "TolallocError",
    "InputError",
    "FileError",
    "InfeasibleError",
    "SolverError",
    "CheckFailedError",
    "__version__",
]


def _prepare(problem: Union[Problem, PathLike], tolerances: Optional[Tolerances]) -> Problem:
    p = as_problem(problem)
    return p if tolerances is None else p.with_tolerances(tolerances)


def analyze(
    problem: Union[Problem, PathLike],
    measure: Optional[Measure] = None,
    dist: Optional[Dist] = None,
    k: Optional[float] = None,
    tolerances: Optional[Tolerances] = None,
) -> Dict[str, Any]:
    """Repeatability, accuracy, worst pose and degree of influence of a problem.

    Arguments are those of ``tolalloc analyze``: ``measure`` is ``"paper"``, ``"worst-case"`` or
    ``"rss"`` (default: the problem's ``[analysis] measure``); ``dist`` is ``"uniform"`` or
    ``"normal"`` and ``k`` the coverage factor of the normal distribution (``k`` alone implies
    normal), both for ``"rss"``; ``tolerances`` replaces the problem's tolerances with those of
    an allocation (see :meth:`Problem.with_tolerances`). ``problem`` may also be a path.

    Returns the JSON document of ``tolalloc analyze --format json`` (keys ``repeatability``,
    ``accuracy``, ``static_accuracy``, ``worst_pose``, ``poses``, ``degree_of_influence``,
    ``ranking``, ...), plus ``per_pose``: the ``poses`` list as columns (``name``,
    ``repeatability_position``, ``accuracy_position``, ``accuracy_position_nonlinear``,
    ``accuracy_orientation``, ...), numpy arrays if numpy is installed (``None`` as NaN), lists
    otherwise.

    Raises :class:`InputError` for bad tolerances and :class:`ValueError` for an unknown
    ``measure`` or ``dist``.
    """
    p = _prepare(problem, tolerances)
    document: Dict[str, Any] = json.loads(_native.analyze(p._native, measure, dist, k))
    return with_columns(document, "poses", "per_pose")
