"""Input checks shared by every public function of tubefold.

Self-contained (math and numpy only): TubeKink.fmu ships a copy of this module with
`tubefold.joint` and `tubefold.piecewise`.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["check_positive", "check_nonnegative", "check_real", "real_input"]


def check_positive(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` and ``value``
    unless it is a finite real number greater than zero."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite positive number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return x


def real_input(name: str, value, lo: float, hi: float, unit: str, context: str = ""):
    """``value`` (a real scalar or array-like) as a float64 ndarray, and whether it was a
    scalar; ValueError naming ``name`` and the first bad value (and its index) unless
    every element is a real number in [lo, hi].  Strings, booleans and complex numbers
    are refused, not converted."""
    scalar = not isinstance(value, np.ndarray) and np.ndim(value) == 0
    kind = np.asarray(value).dtype.kind if not isinstance(value, (str, bytes)) else "U"
    if kind not in "iuf":
        raise ValueError(f"{name} must be a real number or an array of real numbers [{unit}], "
                         f"got {value!r}")
    arr = np.asarray(value, dtype=float)
    flat = arr.reshape(-1)
    inside = (flat >= lo) & (flat <= hi)  # False for NaN as well
    if not inside.all():
        i = int(np.argmax(~inside))
        index = tuple(int(k) for k in np.unravel_index(i, arr.shape))
        where = "" if scalar or arr.ndim == 0 else f" (at index {index[0] if len(index) == 1 else index})"
        raise ValueError(f"{name} must be in [{lo:.17g}, {hi!r}] {unit}{context}, got {float(flat[i])!r}{where}")
    return arr, scalar


def check_nonnegative(name: str, value: object) -> float:
    """``value`` as a float, or ValueError unless it is a finite real number >= 0
    (bool, strings and other non-real objects are rejected)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite real number >= 0, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or x < 0.0:
        raise ValueError(f"{name} must be a finite real number >= 0, got {value!r}")
    return x


def check_real(name: str, value: object) -> float:
    """``value`` as a float, or ValueError naming ``name`` and ``value`` unless it is a
    finite real number (bool, strings and other non-real objects are rejected)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return x
