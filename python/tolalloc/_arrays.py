"""Per-pose data as columns: numpy arrays when numpy is installed, plain lists otherwise."""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional, Sequence

try:
    import numpy as np
except ImportError:  # numpy is optional
    np = None  # type: ignore[assignment]


def numpy_available() -> bool:
    """Whether per-pose columns come back as numpy arrays."""
    return np is not None


def _flatten(row: Mapping[str, Any], prefix: str, out: Dict[str, Any]) -> None:
    for key, value in row.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            _flatten(value, f"{name}_", out)
        else:
            out[name] = value


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def columns(rows: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    """The rows of a per-pose list as columns, nested keys joined by ``_``.

    ``[{"name": "zero", "accuracy": {"position": 0.9}}]`` becomes ``{"name": ["zero"],
    "accuracy_position": array([0.9])}``. Numeric columns (``None`` read as NaN) and columns of
    equal-length numeric lists become float arrays when numpy is installed; everything else (and
    a column that is all ``None``) stays a list.
    """
    flat: List[Dict[str, Any]] = []
    for row in rows:
        out: Dict[str, Any] = {}
        _flatten(row, "", out)
        flat.append(out)
    keys: List[str] = []
    for row in flat:
        keys.extend(k for k in row if k not in keys)
    table: Dict[str, Any] = {}
    for key in keys:
        values = [row.get(key) for row in flat]
        table[key] = _array(values)
    return table


def _array(values: List[Any]) -> Any:
    if np is None or all(v is None for v in values):
        return values
    if all(v is None or _is_number(v) for v in values):
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    if all(isinstance(v, list) and all(_is_number(x) for x in v) for v in values):
        lengths = {len(v) for v in values}
        if len(lengths) == 1:
            return np.array(values, dtype=float)
    return values


def with_columns(document: Dict[str, Any], rows_key: str, columns_key: str) -> Dict[str, Any]:
    """Adds ``document[columns_key]``, the columns of the list ``document[rows_key]``."""
    rows: Optional[Sequence[Mapping[str, Any]]] = document.get(rows_key)
    if isinstance(rows, list):
        document[columns_key] = columns(rows)
    return document
