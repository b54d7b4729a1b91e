"""Exception types shared by all of forcetopo.

The CLI maps :class:`InputError` (and its subclasses) to a one-line ``Error: ...`` message and
exit code 2, and any other :class:`ForcetopoError` to exit code 1.

Messages of the library name the parameter to change as Python spells it, ``name=`` (e.g.
``centers=``, ``g2_clip=1``); a command whose flags are those parameters (``--centers``,
``--g2-clip``) shows them in its own spelling with :func:`flag_message`.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterable, Iterator

__all__ = [
    "ForcetopoError",
    "InputError",
    "InputTypeError",
    "FormatError",
    "FormatVersionError",
    "SimulationError",
    "flag_message",
    "flags_in_messages",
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


#: ``name=`` where ``name`` is a Python identifier not inside a word, a path or a flag.
_PARAMETER = re.compile(r"(?<![\w./-])([A-Za-z_][A-Za-z0-9_]*)=")


def flag_message(text: str, names: Iterable[str]) -> str:
    """``text`` with each parameter ``name=`` of ``names`` written as its command-line flag.

    ``name=`` becomes ``--name-with-dashes`` and ``name=VALUE`` becomes
    ``--name-with-dashes VALUE``; other ``x=`` (parameters the command has no flag for) are
    left as they are.

    Parameters
    ----------
    text : str
        A library message.
    names : iterable of str
        The parameters the command has flags for (e.g. the ``argparse`` destinations).

    Examples
    --------
    >>> flag_message("widen radius_range=, or use g2_clip=1", {"radius_range", "g2_clip"})
    'widen --radius-range, or use --g2-clip 1'
    """
    names = set(names)

    def flag(match: re.Match) -> str:
        name = match.group(1)
        if name not in names:
            return match.group(0)
        following = text[match.end():match.end() + 1]
        spaced = " " if following and not following.isspace() and following not in ",;.)" \
            else ""
        return "--" + name.replace("_", "-") + spaced

    return _PARAMETER.sub(flag, text)


@contextlib.contextmanager
def flags_in_messages(names: Iterable[str]) -> Iterator[None]:
    """Re-raise an :class:`InputError` from the body with its message in flags
    (:func:`flag_message`), as the same type, for commands whose flags are ``names``."""
    names = set(names)
    try:
        yield
    except InputError as exc:
        text = flag_message(str(exc), names)
        if text == str(exc):
            raise
        raise type(exc)(text) from None
