"""Argument checks: one rule for what an integer, a boolean, a choice, a number and a frame are.

Every layer validates its arguments with these functions, so the rules and the messages are the
same everywhere (the environment, the robot, the cameras, the noise, the learners, the sweeps):

* an *integer* is any integral type (``int``, numpy integers) but a bool;
* a *boolean* is ``bool`` or ``numpy.bool_``, never an integer;
* a *choice* is one of a tuple of strings;
* a *number* is any real type (``int``, ``float``, numpy integers and floats) but a bool, and
  finite unless said otherwise;
* a *vector* (:func:`vector3`) is a finite ``(3,)`` array, and a *rotation* (:func:`rotation`) a
  finite ``(3, 3)`` array with orthonormal rows (to :data:`ORTHONORMAL_TOLERANCE`) and
  determinant +1: a proper rotation, no reflection.

The first four return the value as a plain Python ``int``, ``bool``, ``str`` or ``float``, and
raise ``TypeError`` for a value of the wrong type and ``ValueError`` for one out of range, both
naming the argument; the array checks return a read-only float64 copy and raise ``ValueError``.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np

__all__ = [
    "ORTHONORMAL_TOLERANCE",
    "boolean",
    "choice",
    "integer",
    "is_integer",
    "is_number",
    "number",
    "rotation",
    "vector3",
]

ORTHONORMAL_TOLERANCE = 1e-9
"""The largest entry of ``|R R^T - I|`` a rotation may have: rounding, not a shear."""

_Choice = TypeVar("_Choice", bound=str)


def is_integer(value: Any) -> bool:
    """Return whether ``value`` is an integer by the rule above (integral, not a bool)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def is_number(value: Any) -> bool:
    """Return whether ``value`` is a real number by the rule above (finite or not, not a bool)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def integer(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as an ``int`` in ``[low, high]`` (a bound of None is open).

    Raises TypeError unless ``value`` is an integer, ValueError if it is out of range.
    """
    if not is_integer(value):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be {_interval(low, high)}, got {value!r}")
    return int(value)


def boolean(name: str, value: Any) -> bool:
    """Return ``value`` as a ``bool``; TypeError unless it is ``bool`` or ``numpy.bool_``."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(
            f"{name} must be a bool (True or False), got {type(value).__name__} {value!r}"
        )
    return bool(value)


def choice(name: str, value: Any, choices: tuple[_Choice, ...]) -> _Choice:
    """Return ``value`` if it is one of ``choices``; ValueError listing them otherwise."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def number(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    finite: bool = True,
) -> float:
    """Return ``value`` as a ``float`` in ``[low, high]`` (``(low, high]`` with ``low_open``).

    Raises TypeError unless ``value`` is a real number, ValueError if it is NaN, infinite (unless
    ``finite=False``; NaN is always refused) or out of range.
    """
    if not is_number(value):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    result = float(value)
    if math.isnan(result) or (finite and math.isinf(result)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    below = low is not None and (result <= low if low_open else result < low)
    if below or (high is not None and result > high):
        raise ValueError(f"{name} must be {_interval(low, high, low_open)}, got {value!r}")
    return result


def _interval(low: float | None, high: float | None, low_open: bool = False) -> str:
    if high is None:
        return f"> {low}" if low_open else f">= {low}"
    if low is None:
        return f"<= {high}"
    return f"in {'(' if low_open else '['}{low}, {high}]"


def vector3(name: str, value: Any) -> np.ndarray:
    """Return ``value`` as a read-only float64 ``(3,)`` array; ValueError unless it is a finite
    numeric array of that shape."""
    array = _float_array(name, value, (3,))
    array.flags.writeable = False
    return array


def rotation(name: str, value: Any) -> np.ndarray:
    """Return ``value`` as a read-only float64 ``(3, 3)`` proper rotation; ValueError unless it is
    a finite numeric array of that shape with orthonormal rows and determinant +1."""
    array = _float_array(name, value, (3, 3))
    # On the nine floats, not with numpy's matmul and det: a check at every camera of every
    # reset, where numpy's calls on a 3 x 3 cost more than the arithmetic.
    rows = array.tolist()
    for i in range(3):
        for j in range(i, 3):
            dot = rows[i][0] * rows[j][0] + rows[i][1] * rows[j][1] + rows[i][2] * rows[j][2]
            if abs(dot - (1.0 if i == j else 0.0)) > ORTHONORMAL_TOLERANCE:
                raise ValueError(f"{name} must be orthonormal (R R^T = I), got {value!r}")
    (a, b, c), (d, e, f), (g, h, k) = rows
    if a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g) < 0:
        raise ValueError(f"{name} must be a proper rotation (det +1), not a reflection")
    array.flags.writeable = False
    return array


def _float_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a numeric array of shape {shape}") from error
    if array.shape != shape or not np.isfinite(array).all():
        raise ValueError(f"{name} must be a finite array of shape {shape}, got {value!r}")
    return array
