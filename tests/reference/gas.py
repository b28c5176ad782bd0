"""High-precision mpmath reference for the gas of the tube (docs/theory.md §12).

Written from the textbook relations as docs/theory.md §12 states them, independently of
``tubefold.gas``: every quantity literally from its definition, in mpmath at ``DPS``
digits.  Slow and simple on purpose.

* the isentropic orifice: ``flow_function`` (psi, both branches as printed),
  ``critical_ratio``, ``mass_flow``;
* closed forms for a fixed volume: ``fixed_volume_fill`` (p(t) for a constant mass flow
  and for the orifice, choked phase linear in time, subsonic phase by the elementary
  integral of docs/theory.md §12, closed valve after);
* trajectories by ``mp.odefun`` (a Taylor series method; the right-hand side must be
  analytic along the way, so a test keeps each run inside one regime of the orifice, or
  splits it where the regime changes): ``volume_trajectory`` for one control volume,
  ``chain_trajectory`` for segments joined by orifices whose flows keep one direction.

States are integrated in (m, U) with U = m c_v T, together with the books (supplied mass
and enthalpy, work int p_abs dV); ``rates`` gives (dm/dt, dT/dt) as an engineer writes
them, for checks of the library's ODE.
"""
from __future__ import annotations

import functools

from mpmath import mp, mpf

__all__ = ["DPS", "critical_ratio", "flow_function", "mass_flow", "fixed_volume_fill", "volume_trajectory",
           "chain_trajectory", "rates", "Gas", "Orifice", "Prescribed"]

#: working precision (decimal digits) of every public function
DPS = 20


def _precise(f):
    """Run ``f`` at DPS digits or more (never less: mp.odefun evaluates the right-hand
    side at raised precision); inputs given as floats are taken exactly."""
    @functools.wraps(f)
    def run(*args, **kwargs):
        with mp.workdps(max(mp.dps, DPS)):
            return f(*args, **kwargs)
    return run


class Gas:
    """R [J/(kg K)] and gamma, as mpf; c_v = R/(gamma-1), c_p = gamma c_v."""

    @_precise
    def __init__(self, R, gamma):
        self.R, self.gamma = mpf(R), mpf(gamma)
        self.cv = self.R / (self.gamma - 1)
        self.cp = self.gamma * self.cv


@_precise
def critical_ratio(gamma):
    """r_c = (2/(gamma+1))^(gamma/(gamma-1))."""
    g = mpf(gamma)
    return (2 / (g + 1)) ** (g / (g - 1))


@_precise
def flow_function(r, gamma):
    """psi(r) for 0 <= r <= 1: sqrt(2/(g-1) (r^(2/g) - r^((g+1)/g))) above r_c, the choked
    (2/(g+1))^((g+1)/(2(g-1))) at and below it."""
    g, r = mpf(gamma), mpf(r)
    if r <= critical_ratio(g):
        return (2 / (g + 1)) ** ((g + 1) / (2 * (g - 1)))
    with mp.extraprec(64):  # the difference cancels as r -> 1 (64 bits: to 1 - r ~ 1e-19)
        return +mp.sqrt(2 / (g - 1) * (r ** (2 / g) - r ** ((g + 1) / g)))


@_precise
def mass_flow(p_up, t_up, p_down, cd_area, gas):
    """mdot = C_d A p_up sqrt(gamma/(R T_up)) psi(p_down/p_up) [kg/s]; 0 for p_down >= p_up."""
    p_up, p_down = mpf(p_up), mpf(p_down)
    if p_down >= p_up:
        return mpf(0)
    with mp.extraprec(64):  # r = p_down / p_up keeps the digits of 1 - r as r -> 1
        psi = flow_function(p_down / p_up, gas.gamma)
    return mpf(cd_area) * p_up * mp.sqrt(gas.gamma / (gas.R * mpf(t_up))) * psi


class Orifice:
    """A regulated supply (p_s, T_s) through the effective area C_d A."""

    @_precise
    def __init__(self, pressure, temperature, cd_area, gas):
        self.ps, self.Ts, self.cda, self.gas = mpf(pressure), mpf(temperature), mpf(cd_area), gas

    def __call__(self, t, p):
        return mass_flow(self.ps, self.Ts, p, self.cda, self.gas)


class Prescribed:
    """mdot(t) = a + b t [kg/s] at the stagnation temperature T_s."""

    @_precise
    def __init__(self, a, b, temperature):
        self.a, self.b, self.Ts = mpf(a), mpf(b), mpf(temperature)

    def __call__(self, t, p):
        return self.a + self.b * t


@_precise
def fixed_volume_fill(t, p0, V, supply, gas, thermal, T0=None):
    """p_abs(t) [Pa] of a fixed volume V from p0, in closed form (docs/theory.md §12).

    dp/dt = (R T_eff / V) mdot(p) with R T_eff = R T0 (isothermal) or gamma R T_s
    (adiabatic).  Prescribed constant flow (b = 0): linear.  Orifice: linear while choked
    (p <= r_c p_s), then with s = (p/p_s)^((g-1)/g) and kappa = C_d A R T_eff
    sqrt(g/(R T_s)) / V,  sqrt(1 - s) falls linearly, at the rate kappa sqrt((g-1)/2)/g,
    to 0 at the valve's closing; p = p_s after."""
    t, p0, V = mpf(t), mpf(p0), mpf(V)
    RT = gas.R * mpf(T0) if thermal == "isothermal" else gas.gamma * gas.R * supply.Ts
    if isinstance(supply, Prescribed):
        if supply.b != 0:
            raise ValueError("closed form for a constant mass flow only")
        return p0 + RT * supply.a * t / V
    g, ps = gas.gamma, supply.ps
    pc = critical_ratio(g) * ps
    if p0 < pc:
        rate = RT * supply(0, p0) / V  # the choked mass flow does not depend on p
        tc = (pc - p0) / rate
        if t <= tc:
            return p0 + rate * t
        t, p0 = t - tc, pc
    kappa = supply.cda * RT * mp.sqrt(g / (gas.R * supply.Ts)) / V
    s0 = (p0 / ps) ** ((g - 1) / g)
    root = mp.sqrt(1 - s0) - kappa * mp.sqrt((g - 1) / 2) / g * t
    if root <= 0:
        return ps
    return ps * (1 - root ** 2) ** (g / (g - 1))


def _pressure(gas, m, U, V, thermal, T0):
    return m * gas.R * mpf(T0) / V if thermal == "isothermal" else (gas.gamma - 1) * U / V


@_precise
def volume_trajectory(gas, thermal, supply, V, dV, m0, T0):
    """t -> (m, U, H, W, p_abs) of one control volume: dm/dt = mdot(t, p),
    dU/dt = c_p T_s mdot - p dV/dt (adiabatic; U = m c_v T0 isothermal), H the supplied
    enthalpy, W = int p dV.  V(t), dV(t) are mpmath functions of t; start at t = 0."""
    m0, T0 = mpf(m0), mpf(T0)
    cpTs = gas.cp * supply.Ts

    def F(t, y):
        m, U, H, W = y
        p = _pressure(gas, m, U, V(t), thermal, T0)
        md = supply(t, p)
        dU = cpTs * md - p * dV(t) if thermal == "adiabatic" else gas.cv * T0 * md
        return [md, dU, cpTs * md, p * dV(t)]

    f = mp.odefun(F, 0, [m0, m0 * gas.cv * T0, mpf(0), mpf(0)])

    @_precise
    def at(t):
        m, U, H, W = f(mpf(t))
        return m, U, H, W, _pressure(gas, m, U, V(mpf(t)), thermal, T0)

    return at


@_precise
def chain_trajectory(gas, thermal, supply, V, dV, areas, m0, T0, cd=1):
    """t -> (m list, U list, supplied mass, W) of segments joined by orifices of effective
    areas cd * areas[k](t) (mpmath functions), every fold's flow towards the tip (the test
    must keep p_j > p_{j+1}); V, dV: lists of functions of t.  Isentropic flow from the
    upstream stagnation state (p_j, T_j) with the enthalpy c_p T_j per unit mass."""
    n = len(m0)
    T0 = mpf(T0)
    cpTs = gas.cp * supply.Ts

    def F(t, y):
        m, U = y[:n], y[n:2 * n]
        Vt = [v(t) for v in V]
        p = [_pressure(gas, m[j], U[j], Vt[j], thermal, T0) for j in range(n)]
        T = [U[j] / (m[j] * gas.cv) for j in range(n)]
        w = [supply(t, p[0])]
        e = [cpTs * w[0]]
        for k in range(1, n):
            if p[k] >= p[k - 1]:
                raise ArithmeticError("chain_trajectory: a fold's flow turned back")
            Tu = T0 if thermal == "isothermal" else T[k - 1]
            w.append(mass_flow(p[k - 1], Tu, p[k], mpf(cd) * areas[k - 1](t), gas))
            e.append(gas.cp * Tu * w[k])
        w.append(mpf(0))
        e.append(mpf(0))
        dm = [w[j] - w[j + 1] for j in range(n)]
        if thermal == "adiabatic":
            dU = [e[j] - e[j + 1] - p[j] * dV[j](t) for j in range(n)]
        else:
            dU = [gas.cv * T0 * x for x in dm]
        return dm + dU + [w[0], sum(p[j] * dV[j](t) for j in range(n))]

    m0 = [mpf(x) for x in m0]
    f = mp.odefun(F, 0, m0 + [x * gas.cv * T0 for x in m0] + [mpf(0), mpf(0)])

    @_precise
    def at(t):
        y = f(mpf(t))
        return y[:n], y[n:2 * n], y[2 * n], y[2 * n + 1]

    return at


@_precise
def rates(gas, thermal, supply, t, m, T, V, dV_dt):
    """(dm/dt, dT/dt) with p = m R T / V: dm/dt = mdot; isothermal dT/dt = 0; adiabatic
    from d(m c_v T)/dt = mdot c_p T_s - p dV/dt."""
    m, T, V, dV_dt = mpf(m), mpf(T), mpf(V), mpf(dV_dt)
    p = m * gas.R * T / V
    md = supply(mpf(t), p)
    if thermal == "isothermal":
        return md, mpf(0)
    dU = md * gas.cp * supply.Ts - p * dV_dt
    return md, (dU - gas.cv * T * md) / (gas.cv * m)
