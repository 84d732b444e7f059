"""Checks of user input, written once: is this an integer, a real number, in range?

``bool`` is a subclass of ``int`` in Python, so ``isinstance(True, int)`` holds; every check
here refuses booleans, and accepts numpy's integer and floating scalars. Public entry points
(constructors, ``Settings``, domain options, command arguments) validate with these; the
per-step hot paths behind them trust what was validated and check nothing again.

Examples
--------
>>> is_int(3), is_int(True), is_int(3.0), is_int(np.int64(3))
(True, False, False, True)
>>> is_real(0.5), is_real(False), is_real(float("nan")), is_real(np.float32(2))
(True, False, True, True)
>>> check_int("runs", 0, minimum=1)
Traceback (most recent call last):
...
fest.errors.InvalidSettingsError: runs must be an integer >= 1, got 0
>>> check_real("gamma", 1.5, low=0.0, high=1.0)
Traceback (most recent call last):
...
fest.errors.InvalidSettingsError: gamma must be a number in [0, 1], got 1.5
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from fest.errors import InvalidSettingsError

__all__ = ["check_int", "check_real", "is_int", "is_real"]


def is_int(value: object) -> bool:
    """True for an integer (Python or numpy), False for a bool or anything else."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def is_real(value: object) -> bool:
    """True for a real number (Python or numpy, NaN included), False for a bool or anything else."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def check_int(name: str, value: object, minimum: int | None = None, maximum: int | None = None,
              error: type[Exception] = InvalidSettingsError) -> int:
    """``value`` as an ``int`` if it is an integer in ``[minimum, maximum]``, else ``error``.

    Parameters
    ----------
    name : str
        How the message names the value.
    value : object
    minimum, maximum : int, optional
        Inclusive bounds; None for no bound.
    error : exception class
        Raised with a message naming the value and what was expected.

    Returns
    -------
    int
    """
    if not is_int(value) or (minimum is not None and value < minimum) \
            or (maximum is not None and value > maximum):
        if minimum is not None and maximum is not None:
            wanted = f"an integer in [{minimum}, {maximum}]"
        elif minimum is not None:
            wanted = f"an integer >= {minimum}"
        elif maximum is not None:
            wanted = f"an integer <= {maximum}"
        else:
            wanted = "an integer"
        raise error(f"{name} must be {wanted}, got {value!r}")
    return int(value)  # type: ignore[arg-type]


def check_real(name: str, value: object, low: float = -math.inf, high: float = math.inf,
               error: type[Exception] = InvalidSettingsError) -> float:
    """``value`` as a ``float`` if it is a real number in ``[low, high]`` (not NaN), else ``error``.

    Parameters
    ----------
    name : str
        How the message names the value.
    value : object
    low, high : float
        Inclusive bounds (infinite by default).
    error : exception class
        Raised with a message naming the value and what was expected.

    Returns
    -------
    float
    """
    if not is_real(value) or math.isnan(value) or not low <= value <= high:  # type: ignore[arg-type]
        bounds = "" if (low, high) == (-math.inf, math.inf) else f" in [{low:g}, {high:g}]"
        raise error(f"{name} must be a number{bounds}, got {value!r}")
    return float(value)  # type: ignore[arg-type]
