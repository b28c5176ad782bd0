"""The gas supplies of a control volume (docs/theory.md §12).

* :class:`MassFlowSupply` — a prescribed mass flow: a constant, or a table of
  (t, mdot) points, linear between them and held before the first and after the last
  (as numpy.interp); its times are breakpoints a master should step to.
* :class:`OrificeSupply` — a regulated supply at (p_s, T_s) through an orifice of
  effective area C_d A, isentropic (tubefold.gas.orifice), subsonic or choked; the
  regulator's check valve passes no gas back, so mdot = 0 wherever p_abs >= p_s.

Both give ``mass_flow(t, p_abs)`` [kg/s] at time t [s] against the volume's absolute
pressure p_abs [Pa], and carry the inflow's stagnation temperature T_s [K]: the gas
enters with the specific enthalpy c_p T_s.
"""
from __future__ import annotations

import bisect
import math
import numbers
from typing import Sequence, Union

from ..validation import check_nonnegative, check_positive, check_real
from .orifice import FlowFunction
from .properties import NITROGEN, GasProperties

__all__ = ["MassFlowSupply", "OrificeSupply", "Supply"]


class MassFlowSupply:
    """A prescribed mass flow at the stagnation temperature ``temperature`` [K].

    ``rate``: a constant mass flow [kg/s] >= 0, or a table ``((t0, mdot0), (t1, mdot1),
    ...)`` of times [s] (finite, strictly increasing) and mass flows [kg/s] >= 0, linear
    between points and held before the first and after the last.  The flow does not
    depend on the volume's pressure.
    """

    def __init__(self, rate: Union[float, Sequence[Sequence[float]]], temperature: float) -> None:
        self.temperature = check_positive("supply temperature T_s [K]", temperature)
        if isinstance(rate, numbers.Real) and not isinstance(rate, bool):
            pts = [(0.0, check_nonnegative("mass flow rate [kg/s]", rate))]
        else:
            pts = self._table(rate)
        self._t = [t for t, _ in pts]
        self._r = [r for _, r in pts]
        # the mass supplied from the first time to each time of the table (trapezoids)
        self._cum = [0.0]
        for i in range(1, len(pts)):
            self._cum.append(self._cum[-1] + 0.5 * (self._r[i - 1] + self._r[i]) * (self._t[i] - self._t[i - 1]))
        self._constant = pts[0][1] if len(pts) == 1 else None

    @staticmethod
    def _table(rate) -> list[tuple[float, float]]:
        try:
            if isinstance(rate, (str, bytes)):
                raise TypeError
            rows = list(rate)
        except TypeError:
            raise ValueError(f"mass flow rate must be a number >= 0 [kg/s] or a table of (t, mdot) points, "
                             f"got {rate!r}") from None
        if not rows:
            raise ValueError("mass flow table must have at least one (t, mdot) point, got an empty table")
        pts = []
        for i, row in enumerate(rows):
            try:
                t, r = row
            except (TypeError, ValueError):
                raise ValueError(f"mass flow table point {i} must be a pair (t [s], mdot [kg/s]), got {row!r}") \
                    from None
            t = check_real(f"mass flow table time t[{i}] [s]", t)
            r = check_nonnegative(f"mass flow table rate mdot[{i}] [kg/s]", r)
            if pts and not t > pts[-1][0]:
                raise ValueError(f"mass flow table times must increase strictly: t[{i}] = {t!r} s "
                                 f"follows t[{i - 1}] = {pts[-1][0]!r} s")
            pts.append((t, r))
        return pts

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """The table's times [s], where the flow's slope jumps (empty for a constant)."""
        return () if self._constant is not None else tuple(self._t)

    def mass_flow(self, t: float, p_abs: float = 0.0) -> float:
        """mdot [kg/s] at time t [s]; ``p_abs`` is not used (a prescribed flow)."""
        if self._constant is not None:
            return self._constant
        ts, rs = self._t, self._r
        if t <= ts[0]:
            return rs[0]
        i = bisect.bisect_right(ts, t)
        if i == len(ts):
            return rs[-1]
        s = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
        return rs[i - 1] + s * (rs[i] - rs[i - 1])

    def _antiderivative(self, t: float) -> float:
        """int_{t_first}^{t} mdot dt' [kg] (negative before the first time)."""
        ts = self._t
        if t <= ts[0]:
            return self._r[0] * (t - ts[0])
        i = bisect.bisect_right(ts, t)
        if i == len(ts):
            return self._cum[-1] + self._r[-1] * (t - ts[-1])
        return self._cum[i - 1] + 0.5 * (self._r[i - 1] + self.mass_flow(t)) * (t - ts[i - 1])

    def supplied_mass(self, t0: float, t1: float) -> float:
        """int_{t0}^{t1} mdot dt [kg], exact for the piecewise linear table."""
        if self._constant is not None:
            return self._constant * (t1 - t0)
        return self._antiderivative(t1) - self._antiderivative(t0)

    def __repr__(self) -> str:
        rate = self._constant if self._constant is not None else list(zip(self._t, self._r))
        return f"MassFlowSupply(rate={rate!r}, temperature={self.temperature!r})"


class OrificeSupply:
    """A regulated supply: stagnation pressure ``pressure`` = p_s [Pa, absolute] and
    temperature ``temperature`` = T_s [K] upstream of an orifice of area ``area`` = A
    [m^2] and discharge coefficient ``discharge`` = C_d in (0, 1], passing ``gas``.

    Isentropic flow (docs/theory.md §12): choked while p_abs <= p_c = r_c p_s (the mass
    flow does not depend on p_abs), subsonic above; 0 for p_abs >= p_s (the regulator's
    check valve takes no gas back).
    """

    def __init__(self, pressure: float, temperature: float, area: float, discharge: float = 1.0,
                 gas: GasProperties = NITROGEN) -> None:
        if not isinstance(gas, GasProperties):
            raise ValueError(f"gas must be a tubefold.gas.GasProperties, got {gas!r}")
        self.pressure = check_positive("supply pressure p_s [Pa]", pressure)
        self.temperature = check_positive("supply temperature T_s [K]", temperature)
        self.area = check_positive("orifice area A [m^2]", area)
        cd = check_positive("discharge coefficient C_d", discharge)
        if cd > 1.0:
            raise ValueError(f"discharge coefficient C_d must be in (0, 1], got {discharge!r}")
        self.discharge = cd
        self.gas = gas
        self.flow = FlowFunction(gas.gamma)
        #: C_d A p_s sqrt(gamma / (R T_s)) [kg/s]: mdot = this * psi
        self.scale = cd * self.area * self.pressure * math.sqrt(gas.gamma / (gas.R * self.temperature))
        self._choked = self.scale * math.sqrt(self.flow.choked_squared)
        self._p_c = self.flow.critical_ratio * self.pressure

    @property
    def critical_pressure(self) -> float:
        """p_c = r_c p_s [Pa]: the flow is choked for p_abs <= p_c, subsonic above."""
        return self.flow.critical_ratio * self.pressure

    @property
    def choked_mass_flow(self) -> float:
        """The choked mass flow C_d A p_s sqrt(gamma/(R T_s)) (2/(gamma+1))^((gamma+1)/(2(gamma-1))) [kg/s]."""
        return self.scale * math.sqrt(self.flow.choked_squared)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """No times: the orifice's changes of regime are events in p_abs (choke_indicator,
        valve_indicator)."""
        return ()

    def mass_flow(self, t: float, p_abs: float) -> float:
        """mdot [kg/s] >= 0 into a volume at the absolute pressure p_abs [Pa] >= 0 (t is not
        used: the regulator holds p_s)."""
        ps = self.pressure
        if p_abs >= ps:
            return 0.0
        if p_abs < self._p_c:  # choked (the same value as the branch below gives there)
            return self._choked
        return self.scale * math.sqrt(self.flow.squared(ps, p_abs))

    def choke_indicator(self, p_abs: float) -> float:
        """p_abs - p_c [Pa]: < 0 while choked, > 0 while subsonic; its root is the change of
        regime (a master locates it as an event; the flow is C^1 there)."""
        return p_abs - self.critical_pressure

    def valve_indicator(self, p_abs: float) -> float:
        """p_s - p_abs [Pa]: > 0 while gas flows in, <= 0 while the check valve is shut."""
        return self.pressure - p_abs

    def __repr__(self) -> str:
        return (f"OrificeSupply(pressure={self.pressure!r}, temperature={self.temperature!r}, "
                f"area={self.area!r}, discharge={self.discharge!r}, gas={self.gas.name!r})")


Supply = Union[MassFlowSupply, OrificeSupply]
