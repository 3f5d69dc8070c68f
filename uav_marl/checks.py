"""The one range check of the package: a parameter's value against its allowed range.

Every constructor and entry point checks its arguments with :func:`check_range`, so a bad
value fails where it enters, with a message naming the parameter (as the user spelled it:
``l_wave`` for the env, ``algo.lr`` for a config key) and its allowed range, never a silent
clamp or a traceback from inside torch. It imports nothing but the standard library, so the
env and the modules use it without pulling in the learning code.
"""

from __future__ import annotations

import math

_BRACKETS = {False: ("[", "]"), True: ("(", ")")}


def check_range(
    name: str,
    value,
    low: float | None = None,
    high: float | None = None,
    *,
    integer: bool = False,
    low_open: bool = False,
    high_open: bool = False,
):
    """``value`` if it is a finite number (an ``int`` with ``integer``) within ``low``..``high``
    (``None``: unbounded; ``low_open`` / ``high_open`` exclude the bound), else a ``ValueError``
    naming ``name`` and the range. Booleans are not numbers here (``True`` is no 1).

    Returns ``value`` (a ``float`` unless ``integer``), so checks read as assignments:
    ``self.l_wave = check_range("l_wave", l_wave, 0, low_open=True)``.
    """
    if integer:
        ok_type = isinstance(value, int) and not isinstance(value, bool)
        kind = "an integer "
    else:
        ok_type = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok_type = ok_type and math.isfinite(value)
        kind = "" if ok_type else "a finite number "
    in_range = ok_type and not (
        (low is not None and (value < low or (low_open and value == low)))
        or (high is not None and (value > high or (high_open and value == high)))
    )
    if not in_range:
        allowed = describe_range(low, high, low_open, high_open)
        raise ValueError(f"{name} must be {kind}{allowed}".rstrip() + f", got {value!r}")
    return value if integer else float(value)


def describe_range(
    low: float | None, high: float | None, low_open: bool = False, high_open: bool = False
) -> str:
    """``'>= 1'``, ``'> 0'``, ``'in (0, 1]'``, or ``''`` without bounds."""
    if low is not None and high is not None:
        return f"in {_BRACKETS[low_open][0]}{low}, {high}{_BRACKETS[high_open][1]}"
    if low is not None:
        return f"{'>' if low_open else '>='} {low}"
    if high is not None:
        return f"{'<' if high_open else '<='} {high}"
    return ""
