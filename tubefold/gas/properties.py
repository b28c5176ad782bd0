"""Ideal-gas properties: the gas constant R and the ratio of specific heats gamma
(docs/theory.md §12).

    p_abs V = m R T,   c_v = R / (gamma - 1),   c_p = gamma R / (gamma - 1)

Imports only the standard library and tubefold.validation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..validation import check_positive

__all__ = ["GasProperties", "NITROGEN", "AIR", "MAX_GAMMA"]

#: The largest ratio of specific heats of an ideal gas (a monatomic gas: 5/3).
MAX_GAMMA = 5.0 / 3.0


@dataclass(frozen=True)
class GasProperties:
    """An ideal gas with constant specific heats.

    Parameters
    ----------
    name : str
        A label (non-empty), used in messages.
    R : float
        The specific gas constant R = R_u / M_molar [J/(kg K)], finite and > 0.
    gamma : float
        The ratio of specific heats c_p / c_v [-], in (1, 5/3].
    """

    name: str
    R: float
    gamma: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"gas name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "R", check_positive("gas constant R [J/(kg K)]", self.R))
        g = check_positive("gamma (c_p/c_v)", self.gamma)
        if not 1.0 < g <= MAX_GAMMA:
            raise ValueError(f"gamma (c_p/c_v) of an ideal gas must be in (1, 5/3], got {self.gamma!r}")
        object.__setattr__(self, "gamma", g)

    @property
    def cv(self) -> float:
        """c_v = R / (gamma - 1) [J/(kg K)], the specific heat at constant volume."""
        return self.R / (self.gamma - 1.0)

    @property
    def cp(self) -> float:
        """c_p = gamma R / (gamma - 1) [J/(kg K)], the specific heat at constant pressure."""
        return self.gamma * self.R / (self.gamma - 1.0)

    def density(self, pressure: float, temperature: float) -> float:
        """rho = p_abs / (R T) [kg/m^3] for an absolute pressure [Pa] >= 0 and T [K] > 0."""
        p = float(pressure)
        if not (0.0 <= p < math.inf):
            raise ValueError(f"pressure p_abs [Pa] must be finite and >= 0, got {pressure!r}")
        return p / (self.R * check_positive("temperature T [K]", temperature))


#: Nitrogen N2: R = 8.314462618 / 0.0280134 = 296.8 J/(kg K), gamma = 1.40.
NITROGEN = GasProperties("nitrogen", 296.8, 1.40)
#: Dry air: R = 287.05 J/(kg K), gamma = 1.40.
AIR = GasProperties("air", 287.05, 1.40)
