"""Problems: read from files or TOML text, or built from Python data.

Python data is written out as the TOML of the problem file format (``problems/README.md``) and
parsed by the same code as a file, so every rule and every message is the file format's.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from . import _native
from ._errors import FileError, InputError
from ._types import ArrayLike, Convention

__all__ = ["Problem", "PathLike", "Tolerances"]

#: A file name.
PathLike = Union[str, "os.PathLike[str]"]

#: Tolerances to apply: the dict returned by :func:`tolalloc.allocate` (or any dict with a
#: ``"tolerances"`` list), the list itself, or the path of such a JSON file.
Tolerances = Union[Mapping[str, Any], Sequence[Mapping[str, Any]], PathLike]

#: Column names of a DH row given as a list.
DH_COLUMNS = ("alpha", "a", "d", "theta", "joint")


class Problem:
    """A validated problem: a robot (DH chain, poses, tolerances) or a linear stack-up.

    Make one with :meth:`from_path`, :meth:`from_toml`, :meth:`from_dict` or :meth:`from_dh`.
    A problem is immutable; :meth:`with_tolerances` returns a new one.
    """

    __slots__ = ("_native", "_toml", "_name", "_applied")

    def __init__(
        self,
        native: _native.Problem,
        toml: Optional[str] = None,
        name: str = "<string>",
        applied: Tuple[Tuple[str, str, bool], ...] = (),
    ) -> None:
        """Wraps a native problem; use the ``from_*`` constructors instead."""
        self._native = native
        self._toml = toml
        self._name = name
        # The changes made since the text was parsed, in order: what a copy in another process
        # needs to rebuild the same problem. Each is a tolerance document (its JSON text, its
        # name, force) or a pose set ("poses", the joint values as a JSON list, False); a
        # tolerance document's text is a JSON object, never the word "poses".
        self._applied = applied

    # --- copies and pickling -------------------------------------------------------------------

    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickles as the TOML text, its file name and the tolerance documents applied since, so
        a problem crosses into ``multiprocessing``, joblib or Dask workers; the copy is parsed
        and checked again there (a problem that refers to other files, such as a URDF, needs
        them at the same path)."""
        if self._toml is None:
            raise TypeError(f"cannot pickle the problem {self.name!r}: its text is not known")
        return (_restore, (self._toml, self._name, self.path, self._applied))

    def __copy__(self) -> "Problem":
        return self  # immutable

    def __deepcopy__(self, memo: Dict[int, Any]) -> "Problem":
        return self  # immutable

    # --- constructors -------------------------------------------------------------------------

    @classmethod
    def from_path(cls, path: PathLike) -> "Problem":
        """Reads and validates a problem file.

        >>> p = Problem.from_path("problems/puma560.toml")  # doctest: +SKIP
        >>> p.name  # doctest: +SKIP
        'PUMA 560'

        Raises :class:`InputError` for an invalid file (the message names line and key) and
        :class:`FileError` for one that cannot be read.
        """
        name = os.fspath(path)
        native = _native.Problem.from_path(name)
        # The native reader has checked the file is UTF-8 text; kept for `toml` and pickling.
        with open(name, encoding="utf-8") as f:
            text = f.read()
        return cls(native, toml=text, name=name)

    @classmethod
    def from_toml(cls, text: str, name: str = "<string>") -> "Problem":
        """Reads and validates a problem from TOML text in the file format.

        ``name`` stands for the file name in messages and, without a ``name`` key, names the
        problem. A URDF chain's ``urdf = "..."`` path is taken relative to ``name``'s folder
        (the current directory for a bare name), as it is relative to the file for
        :meth:`from_path`.
        """
        return cls(_native.Problem.from_toml(text, name), toml=text, name=name)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], name: str = "<dict>") -> "Problem":
        """Builds a problem from Python data laid out like the file format.

        ``data`` holds the file's top-level keys as nested dicts and lists: ``"chain"``,
        ``"tolerances"``, ``"poses"``, ``"units"``, ``"analysis"``, ``"allocation"``, ... .
        Quantities are strings with units (``"0.1 mm"``, ``"-90 deg"``) or bare numbers in the
        default units. Keys whose value is ``None`` are left out. ``data["chain"]["links"]``
        may list DH rows ``[alpha, a, d, theta]`` (or ``[alpha, a, d, theta, joint]``) instead
        of dicts.

        The data is written as TOML (kept in :attr:`toml`) and parsed like a file, so an
        :class:`InputError` names the key (``chain.links[1].alpha``) and the line of that TOML.
        """
        document = _with_link_rows_as_tables(data, name)
        text = _native.to_toml(document)
        try:
            return cls(_native.Problem.from_toml(text, name), toml=text, name=name)
        except InputError as e:
            e.toml = text
            raise

    @classmethod
    def from_dh(
        cls,
        dh: ArrayLike,
        tolerances: Mapping[str, Any],
        *,
        convention: Convention,
        joints: Optional[Union[str, Sequence[str]]] = None,
        limits: Optional[Union[ArrayLike, Sequence[Optional[Sequence[Any]]]]] = None,
        poses: Optional[Union[ArrayLike, Mapping[str, Any]]] = None,
        base: Optional[Mapping[str, Any]] = None,
        tool: Optional[Mapping[str, Any]] = None,
        units: Optional[Mapping[str, str]] = None,
        name: Optional[str] = None,
        description: Optional[str] = None,
        source: Optional[str] = None,
        analysis: Optional[Mapping[str, Any]] = None,
        allocation: Optional[Mapping[str, Any]] = None,
    ) -> "Problem":
        """Builds a robot problem from a DH table.

        ``dh`` has one row per joint, base to flange: a dict with named columns
        (``{"alpha": "-90 deg", "a": "431.8 mm", "d": 0, "theta": 0}``, optionally ``"joint"``:
        ``"revolute"`` or ``"prismatic"``), or a list in the order ``[alpha, a, d, theta]``
        (optionally a fifth entry, the joint kind) — that order for both conventions, not the
        ``[theta, d, a, alpha]`` of many standard-DH tables; named columns avoid the trap, since
        units cannot tell one angle from another. ``convention`` is required, as in the file
        format: ``"modified"`` (Craig) or ``"standard"``.

        ``tolerances`` is the ``[tolerances]`` table (``{"length": "0.127 mm", "angle":
        "0.005 deg", "joint_resolution": "0.005 deg", "parameters": {"a2": "0.05 mm"}}``).
        ``joints`` gives the joint kinds (``"RRPRRR"`` or a list of names) and ``limits`` a
        ``[min, max]`` (or ``None``) per joint. ``poses`` is a list of joint vectors or the
        ``[poses]`` table as a dict (``{"named": {...}, "random": {"count": 100}}``). The other
        arguments are the file format's keys of the same names.
        """
        rows = dh.tolist() if hasattr(dh, "tolist") else dh
        if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
            raise TypeError(f"dh: expected a sequence of DH rows, found {type(dh).__name__}")
        links: List[Any] = [_link(row, i, "<dict>") for i, row in enumerate(rows)]
        if joints is not None:
            kinds = [_joint_kind(j) for j in joints]
            if len(kinds) != len(links):
                raise _input_error(
                    "<dict>", "joints", f"{len(kinds)} joint kinds for {len(links)} DH rows"
                )
            for link, kind in zip(links, kinds):
                link["joint"] = kind
        if limits is not None:
            ranges: Any = limits
            if hasattr(ranges, "tolist"):
                ranges = ranges.tolist()
            if len(ranges) != len(links):
                raise _input_error(
                    "<dict>", "limits", f"{len(ranges)} entries for {len(links)} DH rows"
                )
            for link, lim in zip(links, ranges):
                if lim is not None:
                    link["limits"] = list(lim)
        pose_table: Optional[Mapping[str, Any]]
        if poses is None or isinstance(poses, Mapping):
            pose_table = poses
        else:
            pose_table = {"list": poses.tolist() if hasattr(poses, "tolist") else poses}
        data: Dict[str, Any] = {
            "name": name,
            "description": description,
            "source": source,
            "units": units,
            "chain": {"convention": convention, "base": base, "tool": tool, "links": links},
            "tolerances": tolerances,
            "poses": pose_table,
            "analysis": analysis,
            "allocation": allocation,
        }
        return cls.from_dict(data)

    # --- derived problems ---------------------------------------------------------------------

    def with_tolerances(self, tolerances: Tolerances, force: bool = False) -> "Problem":
        """The same problem with the tolerances of an allocation.

        ``tolerances`` is the dict returned by :func:`tolalloc.allocate` (any dict with a
        ``"tolerances"`` list of ``{"name", "value", "unit"}``), that list, or the path of the
        JSON written by ``tolalloc allocate --format json``. Sources not named keep their
        tolerance; ``"value": None`` makes a source exact. Like ``--tolerances`` on the command
        line: an allocation whose ``status`` is not ``"solved"``, or whose ``problem`` is another
        problem's name, raises :class:`InputError` unless ``force`` (like ``--force``).
        """
        text, name = _tolerances_json(tolerances)
        return Problem(
            self._native.with_tolerances(text, name, force),
            toml=self._toml,
            name=self._name,
            applied=self._applied + ((text, name, force),),
        )

    def with_poses(self, poses: ArrayLike) -> "Problem":
        """The same problem judged at other poses: a 2-D array (one row of joint values per
        pose, in the display units, as a ``[poses] list``), named ``pose 1``, ``pose 2``, ...
        Every pose must be within the joint limits (:class:`InputError` naming the pose and
        joint otherwise, with ``key == "poses"``).

        >>> grid = np.column_stack([...])  # doctest: +SKIP
        >>> tolalloc.analyze(problem.with_poses(grid))  # doctest: +SKIP
        """
        rows = poses.tolist() if hasattr(poses, "tolist") else poses
        if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
            raise TypeError(f"poses: expected rows of joint values, found {type(poses).__name__}")
        dof = self._native.dof
        flat: List[float] = []
        for i, row in enumerate(rows):
            row = row.tolist() if hasattr(row, "tolist") else row
            if not isinstance(row, Sequence) or isinstance(row, (str, bytes)) or len(row) != dof:
                found = len(row) if isinstance(row, Sequence) else type(row).__name__
                raise _input_error("<poses>", "poses", f"pose {i + 1}: expected {dof} joint values, found {found}")
            flat.extend(float(v) for v in row)
        return Problem(
            self._native.with_poses(flat),
            toml=self._toml,
            name=self._name,
            applied=self._applied + (("poses", json.dumps(flat), False),),
        )

    # --- what it holds ------------------------------------------------------------------------

    @property
    def name(self) -> str:
        """Short name: the ``name`` key, else the file's stem."""
        return self._native.name

    @property
    def description(self) -> Optional[str]:
        """Free text."""
        return self._native.description

    @property
    def source(self) -> Optional[str]:
        """Where the numbers come from."""
        return self._native.source

    @property
    def path(self) -> Optional[str]:
        """The file it was read from, if any."""
        return self._native.path

    @property
    def kind(self) -> str:
        """``"chain"`` (a robot) or ``"linear"`` (a stack-up)."""
        return self._native.kind

    @property
    def units(self) -> Dict[str, str]:
        """Display units, ``{"length": "mm", "angle": "deg"}``: the units of every result."""
        return self._native.units

    @property
    def sources(self) -> List[Dict[str, Any]]:
        """The error sources in order: dicts of ``name``, ``group``, ``dimension``,
        ``tolerance`` (display units; ``None`` when exact) and ``unit``."""
        return self._native.sources

    @property
    def tolerances(self) -> Dict[str, Optional[float]]:
        """Tolerance of every source by name, in display units (``None`` when exact)."""
        return {s["name"]: s["tolerance"] for s in self._native.sources}

    @property
    def poses(self) -> List[Tuple[str, List[float]]]:
        """The pose set as ``(name, joint values in display units)``; for a linear problem
        its case names with empty lists."""
        return self._native.poses

    @property
    def has_allocation(self) -> bool:
        """Whether the problem has an ``[allocation]`` section."""
        return self._native.has_allocation

    @property
    def toml(self) -> Optional[str]:
        """The TOML text parsed: the file's text for :meth:`from_path`, the text given to
        :meth:`from_toml`, the generated text for :meth:`from_dict` and :meth:`from_dh`."""
        return self._toml

    def __repr__(self) -> str:
        return repr(self._native)


def _restore(
    text: str, name: str, path: Optional[str], applied: Tuple[Tuple[str, str, bool], ...]
) -> Problem:
    """The problem a pickle holds (see :meth:`Problem.__reduce__`)."""
    if path is not None:
        native = _native.Problem.from_toml_at(text, path)
    else:
        native = _native.Problem.from_toml(text, name)
    for doc, doc_name, force in applied:
        if doc == "poses":
            native = native.with_poses(json.loads(doc_name))
        else:
            native = native.with_tolerances(doc, doc_name, force)
    return Problem(native, toml=text, name=name, applied=applied)


def as_problem(problem: Union[Problem, PathLike]) -> Problem:
    """A :class:`Problem`, reading it first if a path is given."""
    if isinstance(problem, Problem):
        return problem
    if isinstance(problem, (str, os.PathLike)):
        return Problem.from_path(problem)
    raise TypeError(f"expected a tolalloc.Problem or a path, found {type(problem).__name__}")


def _input_error(file: str, key: str, reason: str) -> InputError:
    e = InputError(f"{file}: {key}: {reason}")
    e.file, e.key, e.reason = file, key, reason
    return e


def _link(row: Union[Sequence[Any], Mapping[str, Any]], i: int, file: str) -> Any:
    """One DH row as the table of a ``[[chain.links]]`` entry."""
    if hasattr(row, "tolist") and not isinstance(row, Mapping):  # a numpy row
        row = row.tolist()
    if isinstance(row, Mapping):
        return dict(row)
    if isinstance(row, (str, bytes)) or not isinstance(row, Sequence):
        # Anything else is left to the file format's checks, which name the key.
        return row
    if len(row) not in (4, 5):
        raise _input_error(
            file,
            f"chain.links[{i}]",
            f"a DH row is [alpha, a, d, theta] or [alpha, a, d, theta, joint] in that order for "
            f"both conventions (or a dict with named columns), found {len(row)} values",
        )
    return dict(zip(DH_COLUMNS, row))


def _joint_kind(j: str) -> str:
    kinds = {"R": "revolute", "P": "prismatic", "revolute": "revolute", "prismatic": "prismatic"}
    if j not in kinds:
        raise ValueError(f"unknown joint kind {j!r}; expected 'R', 'P', 'revolute' or 'prismatic'")
    return kinds[j]


def _with_link_rows_as_tables(data: Mapping[str, Any], file: str) -> Mapping[str, Any]:
    """``data`` with the DH rows of ``chain.links`` written as tables (a shallow copy)."""
    if not isinstance(data, Mapping):
        raise TypeError(f"a problem must be a dict of its top-level keys, found {type(data).__name__}")
    chain = data.get("chain")
    if not isinstance(chain, Mapping):
        return data
    links = chain.get("links")
    if isinstance(links, (str, bytes)) or not isinstance(links, Sequence):
        return data
    chain = dict(chain)
    chain["links"] = [_link(row, i, file) for i, row in enumerate(links)]
    data = dict(data)
    data["chain"] = chain
    return data


def _tolerances_json(tolerances: Tolerances) -> Tuple[str, str]:
    """The JSON text of a tolerance document and the name it goes by in messages."""
    if isinstance(tolerances, (str, os.PathLike)):
        path = os.fspath(tolerances)
        try:
            with open(path, encoding="utf-8") as f:
                return f.read(), path
        except OSError as e:
            err = FileError(f"cannot access {path}: {e.strerror or e}")
            err.filename = path
            raise err from e
    if isinstance(tolerances, Mapping):
        document: Any = tolerances
    elif isinstance(tolerances, Sequence):
        document = {"tolerances": list(tolerances)}
    else:
        raise TypeError(
            "tolerances must be an allocation dict, a list of tolerance entries or a path, "
            f"found {type(tolerances).__name__}"
        )
    # Only the list matters; the rest of an allocation document may hold numpy arrays.
    if isinstance(document, Mapping) and "tolerances" in document:
        document = {"tolerances": document["tolerances"]}
    return json.dumps(document, default=_plain), "<tolerances>"


def _plain(value: Any) -> Any:
    """numpy scalars and arrays for ``json.dumps``."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"cannot write a value of type {type(value).__name__} as JSON")
