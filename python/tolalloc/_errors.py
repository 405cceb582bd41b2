"""The exceptions of tolalloc.

Each carries the message the command line prints (without its ``error:`` prefix) and the exit
code the command line would exit with (:attr:`TolallocError.exit_code`).
"""

from typing import Any, Optional

__all__ = [
    "TolallocError",
    "InputError",
    "FileError",
    "InfeasibleError",
    "SolverError",
    "CheckFailedError",
]


class TolallocError(Exception):
    """Base class of every error raised by tolalloc."""

    #: The exit code of the command line for this error.
    exit_code: int = 1


class InputError(TolallocError, ValueError):
    """A problem, a problem's data or a tolerance document that is not valid.

    ``str(e)`` reads ``file:line:column: key: message``, as on the command line; the parts are
    also attributes (``None`` where unknown). For a problem built from Python data, ``file`` is
    ``"<dict>"`` and ``line`` refers to the generated TOML, kept in :attr:`toml`.
    """

    exit_code: int = 2
    #: The file name as given (``"<string>"``, ``"<dict>"`` for text and data).
    file: Optional[str] = None
    #: 1-based line, if known.
    line: Optional[int] = None
    #: 1-based column, if known.
    column: Optional[int] = None
    #: The key path (``chain.links[2].alpha``, indices 0-based), if known.
    key: Optional[str] = None
    #: What was expected and what was found.
    reason: Optional[str] = None
    #: The TOML text that was parsed, for problems built from Python data.
    toml: Optional[str] = None


class FileError(TolallocError, OSError):
    """A file that could not be read (missing, unreadable); ``filename`` names it."""

    exit_code: int = 2

    def __str__(self) -> str:
        # OSError's own form ("[Errno ...] ...") would hide the command line's message.
        return str(self.args[0]) if self.args else ""


class InfeasibleError(TolallocError):
    """The targets cannot be met within the bounds.

    An infeasible allocation is a result, returned with its ``status`` by
    :func:`tolalloc.allocate`; :func:`tolalloc.raise_for_status` turns it into this exception.
    """

    exit_code: int = 3


class SolverError(TolallocError):
    """The solver rejected the program (raised by :func:`tolalloc.allocate`), or stopped without
    an answer (an allocation's ``"solver-failure"`` status, raised by
    :func:`tolalloc.raise_for_status`)."""

    exit_code: int = 4


class CheckFailedError(TolallocError):
    """The check of an allocation did not pass (raised by :func:`tolalloc.raise_for_status`)."""

    exit_code: int = 1


#: The command line's exit code for an argument it cannot use.
_EXIT_USAGE = 64


def whole(name: str, value: Any, least: int) -> int:
    """``value`` as a whole number of at least ``least``, or an :class:`InputError` whose
    ``key`` is the argument ``name`` (a ``ValueError``; ``TypeError`` for a non-integer)."""
    if isinstance(value, bool) or not isinstance(value, int):
        if hasattr(value, "__index__") and not isinstance(value, bool):
            value = value.__index__()  # numpy integers
        else:
            raise TypeError(f"{name}: expected a whole number, found {type(value).__name__}")
    if not least <= value < 2**64:
        e = InputError(f"{name}: expected a whole number from {least} to 2^64 - 1, found {value}")
        e.key, e.reason, e.exit_code = name, f"expected a whole number from {least}", _EXIT_USAGE
        raise e
    return int(value)
