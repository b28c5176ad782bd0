"""The pressurized tube: SI parameters and the load scales.

Inside tubefold every length is divided by the radius R0 (R0 = 1); this module
holds the conversions between that dimensionless world and SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .validation import check_positive

__all__ = ["Tube"]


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
