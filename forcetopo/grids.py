"""Threshold grids and ranges written as text: ``"0:4:0.02"``, ``"0,0.5,1"``, ``"45:80"``.

One parser for every command (``--thresholds`` of ``analyze`` and ``ensemble``,
``--radius-range``, ...). It imports no NumPy, so command-line parsers can use it before
anything heavy is loaded; it returns tuples of floats (``numpy.asarray`` them).

The rules, the same everywhere:

- ``START:STOP:STEP`` is the grid ``START + k * STEP`` for ``k = 0, 1, ...`` up to ``STOP``
  (included when it falls on the grid, within a relative ``1e-9`` of a step). Each value is
  computed exactly in decimal from the numbers as written and rounded once to the nearest
  float64, so ``0:3:0.05`` gives exactly ``0.15`` (not ``0.15000000000000002``), and the grid
  equals ``numpy.round(START + STEP * numpy.arange(count), 10)`` wherever that rounding is
  exact. ``STEP > 0`` and ``STOP >= START`` are required; at most :data:`MAX_VALUES` values.
- ``T1,T2,...`` is a list: each value is the float written, the list is sorted and repeats
  are dropped (thresholds index curves and table rows, which run in increasing order).
- NaN and infinities are refused in both forms, with a one-line
  :class:`~forcetopo.errors.InputError` naming the parameter and the fix.
- ``MIN:MAX`` (:func:`parse_range`) is two finite numbers with ``MIN <= MAX``.
- A scale, a radius or a resolution (:func:`parse_positive`) is one finite number ``> 0``.
"""

from __future__ import annotations

import math
from fractions import Fraction

__all__ = ["MAX_VALUES", "parse_grid", "parse_range", "parse_positive"]

#: Most values a ``START:STOP:STEP`` grid may hold.
MAX_VALUES = 100_000


def _error(message: str):
    from .errors import InputError

    return InputError(message)


def _number(text: str, name: str, spec: str, hint: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _error(f"{name} {spec!r} is not valid; {hint}") from None
    if not math.isfinite(value):
        raise _error(f"{name} {spec!r}: values must be finite (no nan or inf); {hint}")
    return value


def parse_grid(spec: str, *, name: str = "thresholds",
               example: str = "0:4:0.02") -> tuple[float, ...]:
    """Parse a grid ``START:STOP:STEP`` or a list ``T1,T2,...`` (the module's rules).

    Parameters
    ----------
    spec : str
        The text, e.g. ``"0:4:0.02"`` or ``"0.5,1,1.5"``.
    name : str, optional
        What the values are, as the caller knows it (``"thresholds"`` in Python, the flag
        ``"--thresholds"`` on the command line); error messages start with it.
    example : str, optional
        A valid grid, quoted in error messages.

    Returns
    -------
    tuple of float
        Strictly increasing finite values, at least one.

    Raises
    ------
    InputError
        Malformed text, a non-finite value, ``STEP <= 0``, ``STOP < START`` or more than
        :data:`MAX_VALUES` values.

    Examples
    --------
    >>> parse_grid("0:0.2:0.05")
    (0.0, 0.05, 0.1, 0.15, 0.2)
    >>> parse_grid("1, 0.5,1")
    (0.5, 1.0)
    """
    text = str(spec).strip()
    hint = f"use START:STOP:STEP (e.g. {example}) or a comma list (e.g. 0.5,1,1.5)"
    if ":" not in text:
        return tuple(sorted({_number(v, name, spec, hint) for v in text.split(",")}))
    parts = [_number(v, name, spec, hint) for v in text.split(":")]
    if len(parts) != 3:
        raise _error(f"{name} {spec!r}: expected 3 numbers START:STOP:STEP; {hint}")
    start, stop, step = parts
    if not (step > 0 and stop >= start):
        raise _error(f"{name} {spec!r}: need STEP > 0 and STOP >= START; {hint}")
    # exact decimal arithmetic: the shortest repr of each float is the number as written
    first, stride, last = (Fraction(repr(v)) for v in (start, step, stop))
    count = math.floor((last - first) / stride + Fraction(1, 10**9)) + 1
    if count > MAX_VALUES:
        raise _error(f"{name} {spec!r} gives {count:,} values (at most {MAX_VALUES:,}); "
                     "use a coarser STEP")
    scale = math.lcm(first.denominator, stride.denominator)
    a = first.numerator * (scale // first.denominator)
    b = stride.numerator * (scale // stride.denominator)
    return tuple((a + k * b) / scale for k in range(count))  # int / int rounds once


def parse_range(spec: str, *, name: str = "range", unit: str = "",
                example: str = "45:80", positive: bool = False) -> tuple[float, float]:
    """Parse ``MIN:MAX`` into two finite floats with ``MIN <= MAX``.

    Parameters
    ----------
    spec : str
        The text, e.g. ``"45:80"``.
    name : str, optional
        The parameter's name (a flag on the command line); error messages start with it.
    unit : str, optional
        Unit named in error messages, e.g. ``"pixels"``.
    example : str, optional
        A valid range, quoted in error messages.
    positive : bool, optional
        Also require ``MIN > 0``.

    Returns
    -------
    (float, float)

    Raises
    ------
    InputError
        Not two numbers separated by ``:``, a non-finite value, ``MIN > MAX``, or
        ``MIN <= 0`` with ``positive``.

    Examples
    --------
    >>> parse_range("45:80", positive=True)
    (45.0, 80.0)
    """
    units = f" in {unit}" if unit else ""
    hint = f"use MIN:MAX{units}, e.g. {example}"
    parts = str(spec).split(":")
    if len(parts) != 2:
        raise _error(f"{name} {spec!r} is not valid; {hint}")
    lo, hi = (_number(v, name, spec, hint) for v in parts)
    if not (lo <= hi and (lo > 0 or not positive)):
        need = "0 < MIN <= MAX" if positive else "MIN <= MAX"
        raise _error(f"{name} {spec!r}: need {need}" + (f" [{unit}]" if unit else ""))
    return lo, hi


def parse_positive(spec: str, *, not_a_number: str, not_positive: str) -> float:
    """Parse one finite number ``> 0`` (a scale, a radius, a resolution).

    Parameters
    ----------
    spec : str
        The text, e.g. ``"0.5"`` [the caller's unit].
    not_a_number : str
        The one-line message (naming the parameter and the fix) when ``spec`` is no number.
    not_positive : str
        The message when it is a number but NaN, infinite or ``<= 0``.

    Returns
    -------
    float

    Raises
    ------
    InputError
        With ``not_a_number`` or ``not_positive``.

    Examples
    --------
    >>> parse_positive("0.5", not_a_number="give R", not_positive="give R > 0")
    0.5
    """
    try:
        value = float(spec)
    except ValueError:
        raise _error(not_a_number) from None
    if not (math.isfinite(value) and value > 0):
        raise _error(not_positive)
    return value
