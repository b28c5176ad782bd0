"""One control volume of ideal gas, uniform mass m and temperature T, fed by a supply,
with a volume V(t) that the structure moves (docs/theory.md §12).

    p_abs = m R T / V = (gamma - 1) U / V,   U = m c_v T,   p = p_abs - p_ambient (gauge)
    dm/dt = mdot(t, p_abs)
    isothermal:  T = T0
    adiabatic:   dU/dt = mdot c_p T_s - p_abs dV/dt      (no heat through the wall)

The step (:meth:`ControlVolume.advance`) is the explicit trapezoidal rule (Heun) in
(m, U), with V linear in time over the step; the supplied mass, the supplied enthalpy
and the work int p_abs dV are booked with the same quadrature, so that the gas mass is
the start mass plus the supplied mass, and (adiabatic) the internal energy is the start
energy plus the supplied enthalpy minus the work, to round-off.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

from ..validation import check_nonnegative, check_positive, check_real
from .properties import GasProperties
from .supply import MassFlowSupply, OrificeSupply, Supply

__all__ = ["GasState", "ControlVolume", "THERMAL_MODELS", "check_step", "check_volume"]

#: The thermal models: T fixed, or no heat transfer through the wall.
THERMAL_MODELS = ("isothermal", "adiabatic")
_INF = math.inf
_new_tuple = tuple.__new__  # a GasState without the keyword parsing of NamedTuple.__new__
#: How far a step's t and v0 may differ from the state's (relative) before it is refused.
MATCH_TOLERANCE = 1e-9


class GasState(NamedTuple):
    """The gas at time t, with the books since the start (SI units)."""

    #: time [s]
    t: float
    #: gas mass [kg]
    m: float
    #: temperature [K]
    T: float
    #: volume [m^3]
    V: float
    #: absolute pressure m R T / V [Pa]
    p_abs: float
    #: gauge pressure p_abs - p_ambient [Pa], what the kink law takes (<= 0: slack, no moment)
    p: float
    #: the supply's mass flow at (t, p_abs) [kg/s]
    mdot: float
    #: internal energy U = m c_v T [J]
    U: float
    #: mass supplied since the start [kg]
    mass_supplied: float
    #: enthalpy supplied since the start, c_p T_s * mass [J]
    enthalpy_supplied: float
    #: work of the gas on the volume since the start, int p_abs dV [J]
    work: float


def check_step(t: float, h: float) -> tuple[float, float]:
    """(t, h) as floats: t [s] finite, h [s] finite and > 0; ValueError naming them."""
    return check_real("time t [s]", t), check_positive("step h [s]", h)


def check_volume(name: str, value: object) -> float:
    """A volume [m^3] as a float, finite and > 0; ValueError naming ``name`` otherwise."""
    return check_positive(f"{name} [m^3]", value)


def _matches(a: float, b: float) -> bool:
    return abs(a - b) <= MATCH_TOLERANCE * max(1.0, abs(a), abs(b))


class ControlVolume:
    """A control volume of ``gas`` fed by ``supply``.

    Parameters
    ----------
    gas : GasProperties
        The gas (the supply's, for an OrificeSupply).
    thermal : str
        "isothermal" (T = ``temperature`` always: the wall holds it) or "adiabatic" (no
        heat through the wall).
    supply : MassFlowSupply or OrificeSupply
        The inflow.
    ambient_pressure : float
        p_ambient [Pa] >= 0 outside the tube: 0 in space, 101325 on the ground.  The kink
        law takes the gauge pressure p = p_abs - p_ambient; p <= 0 means the tube is slack
        and carries no fold moment.
    temperature : float
        T0 [K] > 0: the gas temperature at the start (and always, isothermal).
    start_pressure, start_mass : float
        The residual gas, exactly one of them: its absolute pressure [Pa] > 0 at the start
        volume and T0, or its mass [kg] > 0.  A uniform temperature needs some gas:
        a tube pumped down to near vacuum is a small start pressure (any > 0 works; the
        step integrates U, not T, so a tiny residual does not make it stiff).
    """

    def __init__(self, gas: GasProperties, thermal: str, supply: Supply, ambient_pressure: float = 0.0,
                 temperature: float = 293.15, start_pressure: Optional[float] = None,
                 start_mass: Optional[float] = None) -> None:
        if not isinstance(gas, GasProperties):
            raise ValueError(f"gas must be a tubefold.gas.GasProperties, got {gas!r}")
        if thermal not in THERMAL_MODELS:
            raise ValueError(f"thermal model must be one of {', '.join(THERMAL_MODELS)}, got {thermal!r}")
        if not isinstance(supply, (MassFlowSupply, OrificeSupply)):
            raise ValueError(f"supply must be a MassFlowSupply or an OrificeSupply, got {supply!r}")
        if isinstance(supply, OrificeSupply) and supply.gas != gas:
            raise ValueError(f"the supply passes {supply.gas.name} (R = {supply.gas.R!r}, gamma = "
                             f"{supply.gas.gamma!r}) but the volume holds {gas.name} (R = {gas.R!r}, "
                             f"gamma = {gas.gamma!r}): one gas only")
        self.gas = gas
        self.thermal = thermal
        self.supply = supply
        self.ambient_pressure = check_nonnegative("ambient pressure p_ambient [Pa]", ambient_pressure)
        self.temperature = check_positive("gas temperature T0 [K]", temperature)
        if (start_pressure is None) == (start_mass is None):
            raise ValueError("give the residual gas as exactly one of start_pressure [Pa, absolute] and "
                             f"start_mass [kg]; got start_pressure={start_pressure!r}, start_mass={start_mass!r}")
        self.start_pressure = None if start_pressure is None else \
            check_positive("start pressure p_abs [Pa]", start_pressure)
        self.start_mass = None if start_mass is None else check_positive("start mass m [kg]", start_mass)
        self.adiabatic = thermal == "adiabatic"
        self.prescribed = isinstance(supply, MassFlowSupply)
        R, g = gas.R, gas.gamma
        self._R, self._gm1, self._cv = R, g - 1.0, gas.cv
        self._cpTs = gas.cp * supply.temperature  # specific enthalpy of the inflow [J/kg]

    def __repr__(self) -> str:
        start = f"start_pressure={self.start_pressure!r}" if self.start_mass is None \
            else f"start_mass={self.start_mass!r}"
        return (f"ControlVolume(gas={self.gas.name!r}, thermal={self.thermal!r}, supply={self.supply!r}, "
                f"ambient_pressure={self.ambient_pressure!r}, temperature={self.temperature!r}, {start})")

    def start_mass_in(self, volume: float) -> float:
        """The residual gas's mass [kg] in the start volume [m^3] > 0."""
        v = check_volume("start volume V", volume)
        if self.start_mass is not None:
            return self.start_mass
        return self.start_pressure * v / (self._R * self.temperature)

    def start(self, volume: float, t: float = 0.0) -> GasState:
        """The gas at the start time t [s] in the volume [m^3] > 0, with empty books."""
        t = check_real("start time t [s]", t)
        m = self.start_mass_in(volume)
        v = float(volume)
        T = self.temperature
        U = m * self._cv * T
        p_abs = self._gm1 * U / v if self.start_pressure is None else self.start_pressure
        return _new_tuple(GasState, (t, m, T, v, p_abs, p_abs - self.ambient_pressure,
                                     self.supply.mass_flow(t, p_abs), U, 0.0, 0.0, 0.0))

    def advance(self, state: GasState, t: float, h: float, v0: float, v1: float) -> GasState:
        """One second-order step from ``state`` at t [s] over h [s] > 0, the volume linear in
        time from v0 (the state's) to v1 [m^3] > 0: the gas at t + h.

        The explicit trapezoidal rule in (m, U) (docs/theory.md §12):

            s0 = mdot(t, p0)                        (the state's mdot)
            prescribed: dM = int_t^{t+h} mdot dt    (exact)
            m* = m0 + (dM or h s0)
            U* = U0 + c_p T_s (m* - m0) - p0 (v1 - v0)        (adiabatic)
            p* = (gamma - 1) U* / v1   or   m* R T0 / v1      (isothermal)
            orifice:    dM = h/2 (s0 + mdot(t + h, p*))
            m1 = m0 + dM,  H = c_p T_s dM
            adiabatic:  W = (p0 + p*)/2 (v1 - v0),  U1 = U0 + H - W
            isothermal: U1 = m1 c_v T0,  W = (p0 + p1)/2 (v1 - v0)

        t and v0 must be the state's (to 1e-9 relative); ValueError otherwise, for a bad
        h or volume, and where the step would leave no internal energy (an expansion too
        large for one step).
        """
        try:
            ok = 0.0 < h < _INF and 0.0 < v1 < _INF and type(state) is GasState \
                and (t == state.t or _matches(t, state.t)) and (v0 == state.V or _matches(v0, state.V))
        except TypeError:
            ok = False
        if not ok:
            self._refuse(state, t, h, v0, v1)
        m0, U0, p0, s0 = state.m, state.U, state.p_abs, state.mdot
        supply = self.supply
        t1 = state.t + h
        dv = v1 - state.V
        cpTs = self._cpTs
        if self.prescribed:
            dM = supply.supplied_mass(state.t, t1)
            m_pred = m0 + dM
        else:
            m_pred = m0 + h * s0
        if self.adiabatic:
            U_pred = U0 + cpTs * (m_pred - m0) - p0 * dv
            p_pred = self._gm1 * U_pred / v1
        else:
            p_pred = m_pred * self._R * self.temperature / v1
        if not self.prescribed:
            dM = 0.5 * h * (s0 + supply.mass_flow(t1, p_pred))
        m1 = m0 + dM
        H = cpTs * dM
        if self.adiabatic:
            W = 0.5 * (p0 + p_pred) * dv
            U1 = U0 + H - W
            if not U1 > 0.0:
                raise ValueError(f"the step h = {h!r} s from t = {t!r} s expands the volume from {state.V!r} "
                                 f"to {v1!r} m^3, more than the gas's internal energy allows in one step "
                                 f"(U would be {U1!r} J): take a smaller step")
            T1 = U1 / (m1 * self._cv)
            p1 = self._gm1 * U1 / v1
        else:
            T1 = self.temperature
            U1 = m1 * self._cv * T1
            p1 = m1 * self._R * T1 / v1
            W = 0.5 * (p0 + p1) * dv
        return _new_tuple(GasState, (t1, m1, T1, float(v1), p1, p1 - self.ambient_pressure,
                                     supply.mass_flow(t1, p1), U1, state.mass_supplied + dM,
                                     state.enthalpy_supplied + H, state.work + W))

    def _refuse(self, state, t, h, v0, v1) -> None:
        """Raise the ValueError that names the first bad argument of advance()."""
        if not isinstance(state, GasState):
            raise ValueError(f"state must be a GasState (from start() or advance()), got {state!r}")
        t, h = check_step(t, h)
        v0 = check_volume("volume v0 at the step's start", v0)
        check_volume("volume v1 at the step's end", v1)
        if not _matches(t, state.t):
            raise ValueError(f"the step starts at t = {t!r} s but the state is at t = {state.t!r} s")
        if not _matches(v0, state.V):
            raise ValueError(f"the step starts from the volume v0 = {v0!r} m^3 but the state's volume is "
                             f"{state.V!r} m^3")
        raise AssertionError("unreachable")  # pragma: no cover

    def rates(self, t: float, m: float, T: float, V: float, dV_dt: float) -> tuple[float, float]:
        """(dm/dt [kg/s], dT/dt [K/s]): the ODE at time t [s], mass m [kg] > 0, temperature
        T [K] > 0, volume V [m^3] > 0 and its rate dV_dt [m^3/s] (docs/theory.md §12):

            p_abs = m R T / V,   dm/dt = mdot(t, p_abs)
            isothermal: dT/dt = 0
            adiabatic:  dT/dt = mdot (gamma T_s - T) / m - (gamma - 1) T (dV/dt) / V
        """
        t = check_real("time t [s]", t)
        m = check_positive("mass m [kg]", m)
        T = check_positive("temperature T [K]", T)
        V = check_volume("volume V", V)
        dV_dt = check_real("volume rate dV/dt [m^3/s]", dV_dt)
        mdot = self.supply.mass_flow(t, m * self._R * T / V)
        if not self.adiabatic:
            return mdot, 0.0
        g = self.gas.gamma
        return mdot, mdot * (g * self.supply.temperature - T) / m - (g - 1.0) * T * dV_dt / V

    def energy_rates(self, t: float, m: float, U: float, V: float, dV_dt: float) -> tuple[float, float]:
        """(dm/dt [kg/s], dU/dt [W]): the ODE in the step's variables, at time t [s], mass
        m [kg] >= 0, internal energy U [J] >= 0 (adiabatic; isothermal: U = m c_v T0 is
        implied and ``U`` is not used), volume V [m^3] > 0 and its rate dV_dt [m^3/s]
        (docs/theory.md §12).  No division by m: a model-exchange FMU integrates these.

            p_abs = (gamma - 1) U / V  (adiabatic),  m R T0 / V  (isothermal)
            dm/dt = mdot(t, p_abs)
            dU/dt = mdot c_p T_s - p_abs dV/dt  (adiabatic),  c_v T0 dm/dt  (isothermal)
        """
        t = check_real("time t [s]", t)
        m = check_nonnegative("mass m [kg]", m)
        U = check_nonnegative("internal energy U [J]", U)
        V = check_volume("volume V", V)
        dV_dt = check_real("volume rate dV/dt [m^3/s]", dV_dt)
        if self.adiabatic:
            p = self._gm1 * U / V
            mdot = self.supply.mass_flow(t, p)
            return mdot, mdot * self._cpTs - p * dV_dt
        mdot = self.supply.mass_flow(t, m * self._R * self.temperature / V)
        return mdot, mdot * self._cv * self.temperature
