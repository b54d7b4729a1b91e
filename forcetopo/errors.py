"""Exception types shared by all of forcetopo.

The CLI maps :class:`InputError` (and its subclasses) to a one-line ``Error: ...`` message and
exit code 2, and any other :class:`ForcetopoError` to exit code 1.
"""

from __future__ import annotations

__all__ = [
    "ForcetopoError",
    "InputError",
    "InputTypeError",
    "FormatError",
    "FormatVersionError",
    "SimulationError",
]


class ForcetopoError(Exception):
    """Base class of every error forcetopo raises on purpose."""


class InputError(ForcetopoError, ValueError):
    """Bad user input: a parameter, option or input file. The message says what and how to fix."""


class InputTypeError(InputError, TypeError):
    """Input of the wrong kind (e.g. not an array of real numbers). Also an :class:`InputError`,
    so the CLI reports it in one line, and a :class:`TypeError`."""


class FormatError(InputError):
    """A file that is corrupt, empty, or not in a format forcetopo reads."""


class FormatVersionError(FormatError):
    """A forcetopo file written by a newer, unsupported major format version."""


class SimulationError(ForcetopoError):
    """A run that became numerically unstable (non-finite values, runaway energy, huge overlaps)."""
