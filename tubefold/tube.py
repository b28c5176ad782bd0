"""The pressurized tube: SI parameters, their validation, and the load scales.

Inside tubefold every length is divided by the radius R0 (R0 = 1); this module
holds the conversions between that dimensionless world and SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Tube", "check_positive", "real_input"]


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


@dataclass(frozen=True)
class Tube:
    """An inflated, inextensional cylindrical tube.

    Parameters
    ----------
    radius : float
        Tube radius R0 [m], finite and > 0.
    length : float
        Total tube length L [m], finite and > 0.
    pressure : float
        Internal (gauge) pressure p [Pa], finite and > 0.
    """

    radius: float
    length: float
    pressure: float

    def __post_init__(self) -> None:
        for name in ("radius", "length", "pressure"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))

    @property
    def slenderness(self) -> float:
        """L / R0, the only geometric parameter of the dimensionless kink law."""
        return self.length / self.radius

    @property
    def wrinkling_moment(self) -> float:
        """M_w = p pi R0^3 / 2 [N m], the moment at which wrinkles first appear (Sec. 1).

        The kink moment factor is M* = M / M_w (Eq. 2)."""
        return self.pressure * math.pi * self.radius**3 / 2.0

    @property
    def pressure_force(self) -> float:
        """p pi R0^2 [N], the pressure force on the cross-section; Q* = Q / (p pi R0^2) (Fig. 4)."""
        return self.pressure * math.pi * self.radius**2

    @property
    def volume_scale(self) -> float:
        """R0^3 [m^3]: dimensionless volume times this is the volume in m^3."""
        return self.radius**3
