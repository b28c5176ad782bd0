"""Isentropic flow of an ideal gas through an orifice (docs/theory.md §12).

From stagnation conditions (p_up, T_up) to a back pressure p_down <= p_up, through an
effective area C_d A, with r = p_down / p_up:

    mdot = C_d A p_up sqrt(gamma / (R T_up)) psi(r)
    psi^2(r) = 2/(gamma - 1) (r^(2/gamma) - r^((gamma+1)/gamma))     r >  r_c  (subsonic)
    psi^2    = (2/(gamma + 1))^((gamma+1)/(gamma-1))                  r <= r_c  (choked)
    r_c      = (2/(gamma + 1))^(gamma/(gamma-1))                      critical ratio

Both branches meet at r_c with equal value, and d psi^2/dr = 0 there on both sides; the
second derivative jumps.  psi^2 is evaluated as
-2/(gamma-1) exp((2/gamma) L) expm1(((gamma-1)/gamma) L) with L = log1p(-(p_up - p_down)/p_up),
so that it keeps its relative accuracy as r -> 1 (psi^2 ~ (2/gamma)(1 - r)).

Between two volumes a and b (flow in both directions, the lower pressure downstream) the
network solver works with the signed square of the mass flow (``signed_flow_squared``),

    G = + K^2 p_a^2 psi^2(p_b/p_a) / T_a    (p_a >= p_b),   K^2 = (C_d A)^2 gamma / R
    G = - K^2 p_b^2 psi^2(p_a/p_b) / T_b    (p_a <  p_b),   mdot(a -> b) = sign(G) sqrt|G|

which is smooth through p_a = p_b (G ~ 2 K^2 p (p_a - p_b) / (gamma T)), where mdot itself
has an infinite slope.

Plain floats, the standard library only: a C implementation mirrors it line by line.
"""
from __future__ import annotations

import math

__all__ = ["FlowFunction", "orifice_mass_flow", "signed_flow_squared"]


class FlowFunction:
    """The compressible flow function psi of one gamma, with its constants precomputed.

    ``gamma`` must lie in (1, 5/3] (checked by tubefold.gas.GasProperties; here it is
    taken as given).
    """

    __slots__ = ("gamma", "critical_ratio", "choked_squared", "_a", "_b", "_k", "_c")

    def __init__(self, gamma: float) -> None:
        g = float(gamma)
        self.gamma = g
        #: r_c = (2/(gamma+1))^(gamma/(gamma-1)): psi is choked for r <= r_c
        self.critical_ratio = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
        #: psi^2 of the choked branch, (2/(gamma+1))^((gamma+1)/(gamma-1))
        self.choked_squared = (2.0 / (g + 1.0)) ** ((g + 1.0) / (g - 1.0))
        self._a = 2.0 / g
        self._b = (g - 1.0) / g
        self._k = 2.0 / (g - 1.0)
        self._c = (g + 1.0) / g

    def squared(self, p_up: float, p_down: float) -> float:
        """psi^2 [-] for 0 <= p_down <= p_up, p_up > 0 (absolute pressures, any one unit)."""
        x = (p_up - p_down) / p_up  # 1 - r, without rounding r first
        if 1.0 - x <= self.critical_ratio:
            return self.choked_squared
        L = math.log1p(-x)
        return -self._k * math.exp(self._a * L) * math.expm1(self._b * L)

    def squared_slope(self, p_up: float, p_down: float) -> tuple[float, float]:
        """(psi^2, d psi^2/dr) for 0 <= p_down <= p_up, p_up > 0; the slope is 0 on the
        choked branch and -2/gamma at r = 1."""
        x = (p_up - p_down) / p_up
        r = 1.0 - x
        if r <= self.critical_ratio:
            return self.choked_squared, 0.0
        L = math.log1p(-x)
        q = math.exp(L / self.gamma)  # r^(1/gamma)
        psi2 = -self._k * q * q * math.expm1(self._b * L)
        # d/dr [r^(2/g) - r^((g+1)/g)] = (2/g) r^(2/g - 1) - ((g+1)/g) r^(1/g)
        return psi2, self._k * q * (self._a * q / r - self._c)


def orifice_mass_flow(p_up: float, t_up: float, p_down: float, cd_area: float, R: float,
                      gamma: float) -> float:
    """The isentropic mass flow [kg/s] from stagnation (p_up [Pa], t_up [K]) to the back
    pressure p_down [Pa] through the effective area cd_area = C_d A [m^2], for a gas of
    R [J/(kg K)] and gamma; 0 where p_down >= p_up (no flow against the pressure).

    The textbook form, subsonic or choked (docs/theory.md §12); absolute pressures,
    p_up > 0, p_down >= 0, t_up > 0."""
    if p_down >= p_up:
        return 0.0
    psi2 = FlowFunction(gamma).squared(p_up, p_down)
    return cd_area * p_up * math.sqrt(gamma * psi2 / (R * t_up))


def signed_flow_squared(flow: FlowFunction, k2: float, p_a: float, t_a: float, p_b: float,
                        t_b: float) -> tuple[float, float, float, bool]:
    """(G, dG/dp_a, dG/dp_b, a_upstream) for the flow from volume a to volume b.

    G = sign * mdot^2 [kg^2/s^2] (docs/theory.md §12), k2 = (C_d A)^2 gamma / R
    [m^4 kg K/J]; p_a, p_b [Pa] > 0 absolute, t_a, t_b [K] > 0.  The
    upstream side is a where p_a >= p_b.  dG/dT_upstream = -G / T_upstream (not returned).
    """
    if p_a >= p_b:
        psi2, slope = flow.squared_slope(p_a, p_b)
        s = k2 / t_a
        return s * p_a * p_a * psi2, s * (2.0 * p_a * psi2 - p_b * slope), s * p_a * slope, True
    psi2, slope = flow.squared_slope(p_b, p_a)
    s = k2 / t_b
    return -s * p_b * p_b * psi2, -s * p_b * slope, -s * (2.0 * p_b * psi2 - p_a * slope), False
