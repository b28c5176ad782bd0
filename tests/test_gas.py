"""tubefold.gas: one control volume, its supplies and the orifice law, against the mpmath
reference tests/reference/gas.py (the textbook relations, closed forms and mp.odefun
trajectories) and against exact facts of the scheme (mass and energy books).  Each test
says what it checks."""
from __future__ import annotations

import math
from fractions import Fraction

import pytest
from mpmath import mp, mpf

from tubefold import JointLaw, Tube
from tubefold.gas import (AIR, NITROGEN, ControlVolume, FlowFunction, GasProperties, GasState, MassFlowSupply,
                          OrificeSupply, orifice_mass_flow)

try:
    from reference import gas as ref
except ImportError:  # pragma: no cover
    from tests.reference import gas as ref

N2 = ref.Gas(NITROGEN.R, NITROGEN.gamma)
PS, TS, AREA, CD = 7000.0, 300.0, 2e-5, 0.8
V0 = 3e-3


def _orifice(**kw) -> OrificeSupply:
    args = dict(pressure=PS, temperature=TS, area=AREA, discharge=CD)
    args.update(kw)
    return OrificeSupply(**args)


def _ref_orifice() -> ref.Orifice:
    return ref.Orifice(PS, TS, AREA * CD, N2)


def _run(cv: ControlVolume, volume, t_end: float, steps: int) -> list[GasState]:
    """advance() over [0, t_end] in equal steps, the volume from the function ``volume``."""
    h = t_end / steps
    s = cv.start(volume(0.0))
    out = [s]
    for k in range(steps):
        t1 = (k + 1) * h if k + 1 < steps else t_end
        s = cv.advance(s, s.t, t1 - s.t, s.V, volume(t1))
        out.append(s)
    return out


def _rel(a, b) -> float:
    return abs(float(a) / float(b) - 1.0)


def _order(errors: list[float]) -> list[float]:
    return [math.log2(a / b) for a, b in zip(errors, errors[1:])]


# ------------------------------------------------------------------ properties and orifice
def test_named_gases():
    """Nitrogen and air have the textbook R and gamma; c_v, c_p follow R/(gamma-1)."""
    assert (NITROGEN.R, NITROGEN.gamma, AIR.R, AIR.gamma) == (296.8, 1.4, 287.05, 1.4)
    assert abs(NITROGEN.R - 8.314462618 / 0.0280134) < 0.01  # R_u / M(N2)
    assert math.isclose(NITROGEN.cp - NITROGEN.cv, NITROGEN.R, rel_tol=1e-15)
    assert math.isclose(NITROGEN.cp / NITROGEN.cv, 1.4, rel_tol=1e-15)
    assert math.isclose(NITROGEN.density(6900.0, 293.0), 6900.0 / (296.8 * 293.0), rel_tol=1e-15)


def test_mass_flow_is_the_textbook_value_on_both_branches():
    """mdot through the orifice equals the reference's textbook formula, choked and
    subsonic, to 1e-14, including close to r = 1 where the subsonic form cancels."""
    sup = _orifice()
    for r in (0.0, 0.1, 0.5, 0.528, 0.53, 0.6, 0.9, 0.99, 1 - 1e-6, 1 - 1e-9):
        p = r * PS
        want = ref.mass_flow(PS, TS, p, AREA * CD, N2)
        assert _rel(sup.mass_flow(0.0, p), want) <= 1e-14, r
        assert _rel(orifice_mass_flow(PS, TS, p, AREA * CD, NITROGEN.R, NITROGEN.gamma), want) <= 1e-14, r


def test_choked_flow_equals_the_textbook_choked_value():
    """Below the critical pressure the mass flow is C_d A p_s sqrt(g/(R T_s))
    (2/(g+1))^((g+1)/(2(g-1))), independent of the back pressure; p_c = r_c p_s."""
    sup = _orifice()
    with mp.workdps(30):
        g = N2.gamma
        want = mpf(CD * AREA) * PS * mp.sqrt(g / (N2.R * TS)) * (2 / (g + 1)) ** ((g + 1) / (2 * (g - 1)))
        pc = ref.critical_ratio(g) * PS
    assert _rel(sup.choked_mass_flow, want) <= 1e-15
    assert _rel(sup.critical_pressure, pc) <= 1e-15
    for p in (0.0, 1.0, 0.3 * PS, 0.999 * sup.critical_pressure, sup.critical_pressure):
        assert _rel(sup.mass_flow(0.0, p), want) <= 1e-15


def test_choked_and_subsonic_meet_with_equal_value_and_slope():
    """At p_c the two branches meet: the subsonic value tends to the choked one, and the
    subsonic difference quotient tends to 0 like the step (slope continuous, 0 on both
    sides), while the second difference does not vanish (the curvature jumps)."""
    sup = _orifice()
    pc, q = sup.critical_pressure, sup.choked_mass_flow
    quot = []
    for d in (1e-2, 5e-3, 2.5e-3):
        dp = d * pc
        assert sup.mass_flow(0.0, pc - dp) == q  # choked side: flat
        quot.append((q - sup.mass_flow(0.0, pc + dp)) / dp)  # > 0: the flow falls above p_c
    assert all(x > 0.0 for x in quot)
    assert [a / b for a, b in zip(quot, quot[1:])] == pytest.approx([2.0, 2.0], rel=0.02)  # O(dp): slope 0
    assert _rel(sup.mass_flow(0.0, pc * (1 + 1e-9)), q) < 1e-15  # value continuous
    assert quot[-1] / (2.5e-3 * pc) > 1e-3 * q / pc ** 2  # curvature on the subsonic side


def test_choke_indicator_root_is_the_critical_pressure():
    """The event indicator changes sign at p_c, negative while choked: its root found by
    bisection is the reference's r_c p_s, and there the flow leaves the choked value."""
    sup = _orifice()
    lo, hi = 0.0, PS
    assert sup.choke_indicator(lo) < 0.0 < sup.choke_indicator(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if sup.choke_indicator(mid) < 0.0 else (lo, mid)
    assert _rel(hi, ref.critical_ratio(N2.gamma) * PS) <= 2e-16
    assert sup.mass_flow(0.0, lo) == sup.choked_mass_flow
    assert sup.mass_flow(0.0, hi * (1 + 1e-4)) < sup.choked_mass_flow


def test_check_valve_passes_no_gas_back():
    """At and above the supply pressure the orifice passes nothing (the regulator's check
    valve); just below it, a little; the valve indicator's sign says which."""
    sup = _orifice()
    for p in (PS, PS * (1 + 1e-12), 2 * PS, 1e9):
        assert sup.mass_flow(0.0, p) == 0.0
        assert sup.valve_indicator(p) <= 0.0
    assert sup.mass_flow(0.0, PS * (1 - 1e-12)) > 0.0 < sup.valve_indicator(PS * (1 - 1e-12))


def test_flow_function_slope_is_the_derivative():
    """FlowFunction.squared_slope's d psi^2/dr is the derivative of the reference's psi^2
    (mpmath differentiation), 0 on the choked branch and -2/gamma at r = 1."""
    f = FlowFunction(1.4)
    for r in (0.2, 0.6, 0.8, 0.99):
        _, slope = f.squared_slope(1.0, r)
        with mp.workdps(30):
            want = mp.diff(lambda x: ref.flow_function(x, N2.gamma) ** 2, mpf(r)) if r > 0.53 else 0
        assert abs(slope - float(want)) <= 1e-13 * (1 + abs(float(want))), r
    assert f.squared_slope(1.0, math.nextafter(1.0, 0.0))[1] == pytest.approx(-2 / 1.4, rel=1e-12)


# ------------------------------------------------------------------ the mass flow table
def test_table_is_linear_between_points_and_held_outside():
    """A (t, mdot) table interpolates linearly, holds its first and last values outside,
    and its breakpoints are its times; its supplied mass is the exact integral (checked
    in rational arithmetic)."""
    pts = ((0.0, 0.0), (0.1, 2e-3), (0.25, 2e-3), (0.3, 5e-4))
    sup = MassFlowSupply(pts, 300.0)
    assert sup.breakpoints == (0.0, 0.1, 0.25, 0.3)
    assert sup.mass_flow(-1.0) == 0.0 and sup.mass_flow(9.0) == 5e-4
    assert sup.mass_flow(0.05) == pytest.approx(1e-3, rel=1e-15)
    assert sup.mass_flow(0.275) == pytest.approx(1.25e-3, rel=1e-15)
    frac = [(Fraction(t), Fraction(r)) for t, r in pts]

    def exact(a, b):  # int_a^b of the piecewise linear table, in Fractions
        knots = sorted({Fraction(a), Fraction(b)} | {t for t, _ in frac if a < t < b})

        def rate(t):
            if t <= frac[0][0]:
                return frac[0][1]
            for (t0, r0), (t1, r1) in zip(frac, frac[1:]):
                if t <= t1:
                    return r0 + (r1 - r0) * (t - t0) / (t1 - t0)
            return frac[-1][1]
        return sum((rate(x) + rate(y)) / 2 * (y - x) for x, y in zip(knots, knots[1:]))

    for a, b in ((0.0, 0.3), (0.03, 0.27), (-0.1, 0.05), (0.2, 0.8), (0.12, 0.12)):
        assert abs(sup.supplied_mass(a, b) - float(exact(a, b))) <= 1e-18, (a, b)
    assert MassFlowSupply(1e-3, 300.0).breakpoints == ()


# ------------------------------------------------------------------ isothermal, V fixed
@pytest.mark.parametrize("steps", [7, 100])
def test_isothermal_constant_flow_is_a_straight_line(steps):
    """Isothermal, fixed V, constant mass flow: p = p0 + mdot R T t / V at every step, to
    round-off (the trapezoidal rule is exact for it)."""
    cv = ControlVolume(NITROGEN, "isothermal", MassFlowSupply(3e-4, TS), temperature=290.0, start_pressure=500.0)
    for s in _run(cv, lambda t: V0, 0.2, steps):
        assert _rel(s.p_abs, 500.0 + 3e-4 * NITROGEN.R * 290.0 * s.t / V0) <= 4e-15


def test_isothermal_choked_phase_is_a_straight_line():
    """Isothermal, fixed V, orifice: while choked the mass flow is constant and p grows
    linearly in time, to round-off; then it follows the subsonic closed form (below)."""
    sup = _orifice()
    cv = ControlVolume(NITROGEN, "isothermal", sup, temperature=290.0, start_pressure=100.0)
    slope = sup.choked_mass_flow * NITROGEN.R * 290.0 / V0
    states = _run(cv, lambda t: V0, 0.05, 50)
    assert states[-1].p_abs < sup.critical_pressure  # the whole run is choked
    for s in states:
        assert _rel(s.p_abs, 100.0 + slope * s.t) <= 4e-15


@pytest.mark.parametrize("thermal, T0", [("isothermal", 290.0), ("adiabatic", 290.0)])
def test_fixed_volume_fill_follows_the_closed_form(thermal, T0):
    """Fixed V, orifice from the choked phase through the subsonic one to p_s: p(t)
    follows the closed form of docs/theory.md §12 (the reference's) at order 2 in h, with
    the change of regime located as an event (the step ends at the choke indicator's
    root, by the closed form's time), and holds at p_s once the valve shuts."""
    sup = _orifice()
    cv = ControlVolume(NITROGEN, thermal, sup, temperature=T0, start_pressure=1000.0)
    t_end = 1.2  # the valve shuts at t = 1.068 s (isothermal), 0.737 s (adiabatic)
    times = [mpf(t_end) * k / 12 for k in range(1, 13)]
    want = [ref.fixed_volume_fill(t, 1000.0, V0, _ref_orifice(), N2, thermal, T0) for t in times]
    errors = []
    for n in (400, 800, 1600):
        h = t_end / n
        s = cv.start(V0)
        worst = 0.0
        k = 0
        while k < len(times):
            target = float(times[k])
            hh = min(h, target - s.t)
            # end the step where the choke indicator changes sign (p is linear while choked)
            rate = s.mdot * _rt(cv) / V0
            if sup.choke_indicator(s.p_abs) < 0.0 <= sup.choke_indicator(s.p_abs + hh * rate):
                hh = max((sup.critical_pressure - s.p_abs) / rate, 1e-15)
            s = cv.advance(s, s.t, hh, V0, V0)
            if abs(s.t - target) <= 1e-12:
                worst = max(worst, _rel(s.p_abs, want[k]))
                k += 1
        errors.append(worst)
    assert errors[0] < 2e-5  # h = 3 ms
    assert min(_order(errors)) > 1.8, errors
    assert s.mdot == 0.0 and s.p_abs / PS - 1.0 <= _overshoot_bound(cv, h, V0)  # the valve has shut


def _overshoot_bound(cv: ControlVolume, h: float, V: float) -> float:
    """(h c)^2 / 16 (docs/theory.md §12), c = C_d A R T_eff sqrt(2/(R T_s)) / V, with a 5 %
    margin for psi^2 = (2/gamma)(1 - r) (1 + O(1 - r)) near the valve's closing."""
    sup = cv.supply
    c = sup.discharge * sup.area * _rt(cv) * math.sqrt(2.0 / (cv.gas.R * sup.temperature)) / V
    return 1.05 * (h * c) ** 2 / 16.0


def _rt(cv: ControlVolume) -> float:
    """dp/dmdot * V at a fixed volume: R T0 (isothermal) or gamma R T_s (adiabatic)."""
    g = cv.gas
    return g.gamma * g.R * cv.supply.temperature if cv.adiabatic else g.R * cv.temperature


def test_adiabatic_choked_fill_temperature_from_near_vacuum():
    """Adiabatic, fixed V, choked, from a residual of 1e-5 Pa: p = p0 + gamma R T_s mdot t/V
    exactly, m = m0 + mdot t, so T = p V / (m R) -> gamma T_s (the first gas in an empty
    tank); the step integrates U, so the tiny start mass makes nothing stiff: T follows
    to 1e-12 at a step that is 1e5 times the start mass's filling time."""
    sup = _orifice()
    cv = ControlVolume(NITROGEN, "adiabatic", sup, temperature=200.0, start_pressure=1e-5)
    m0 = cv.start_mass_in(V0)
    q = sup.choked_mass_flow
    assert 1e-3 / (m0 / q) > 1e5  # h / (m0 / mdot)
    for s in _run(cv, lambda t: V0, 0.02, 20):
        p = 1e-5 + 1.4 * NITROGEN.R * TS * q * s.t / V0
        T = p * V0 / ((m0 + q * s.t) * NITROGEN.R)
        assert _rel(s.p_abs, p) <= 1e-13 and _rel(s.T, T) <= 1e-12
    assert s.T == pytest.approx(1.4 * TS, rel=1e-5)


def test_valve_overshoot_is_bounded():
    """A large orifice fills a fixed volume to p_s: the explicit step may pass p_s by at
    most (h c)^2/16 in p/p_s - 1 (docs/theory.md §12), then the valve holds the pressure;
    the bound shrinks as h^2."""
    sup = _orifice(area=5e-3, discharge=1.0)
    cv = ControlVolume(NITROGEN, "isothermal", sup, temperature=TS, start_pressure=6000.0)
    for h in (1e-3, 3e-4, 1e-4):
        states = _run(cv, lambda t: V0, 0.05, round(0.05 / h))
        over = max(s.p_abs for s in states) / PS - 1.0
        assert over <= _overshoot_bound(cv, h, V0), h
        assert states[-1].p_abs == states[-2].p_abs  # shut: nothing flows


# ------------------------------------------------------------------ moving volume vs odefun
def _volume(t):
    return V0 * (1.0 + 4.0 * t + 0.1 * math.sin(25.0 * t))


def _volume_mp(t):
    return V0 * (1 + 4 * t + mpf("0.1") * mp.sin(25 * t))


def _dvolume_mp(t):
    return V0 * (4 + mpf("2.5") * mp.cos(25 * t))


CASES = {
    # (thermal, supply, reference supply, start pressure, T0, t_end, what the scheme gets exactly):
    # each stays in one regime of the orifice (mp.odefun needs an analytic right-hand side)
    "adiabatic-orifice-subsonic": ("adiabatic", lambda: _orifice(), lambda: _ref_orifice(), 5500.0, 280.0, 0.05, ()),
    # choked: the mass flow is constant, so m and H are exact
    "adiabatic-orifice-choked": ("adiabatic", lambda: _orifice(), lambda: _ref_orifice(), 300.0, 280.0, 0.05,
                                 ("m", "H")),
    "isothermal-orifice-subsonic": ("isothermal", lambda: _orifice(), lambda: _ref_orifice(), 5500.0, 280.0, 0.05,
                                    ()),
    "adiabatic-table": ("adiabatic", lambda: MassFlowSupply(((0.0, 1e-4), (0.05, 6e-4)), TS),
                        lambda: ref.Prescribed(1e-4, 1e-2, TS), 2000.0, 280.0, 0.05, ("m", "H")),
    # isothermal with a prescribed mass: p = m R T / V exact too (V is given at the steps' ends)
    "isothermal-table": ("isothermal", lambda: MassFlowSupply(((0.0, 1e-4), (0.05, 6e-4)), TS),
                         lambda: ref.Prescribed(1e-4, 1e-2, TS), 2000.0, 280.0, 0.05, ("m", "H", "p")),
}


@pytest.fixture(scope="module")
def trajectories():
    """The reference trajectories of CASES at t_end (mp.odefun; a few seconds each)."""
    out = {}
    for name, (thermal, _, rsup, p0, T0, t_end, _) in CASES.items():
        m0 = mpf(p0) * V0 / (N2.R * mpf(T0))
        out[name] = ref.volume_trajectory(N2, thermal, rsup(), _volume_mp, _dvolume_mp, m0, T0)(t_end)
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_moving_volume_converges_at_order_2(name, trajectories):
    """A moving volume V(t) = V0 (1 + 4t + 0.1 sin 25t), given to advance() at the steps'
    ends: m, p, the supplied enthalpy and int p dV converge to the mp.odefun reference at
    order 2 as h halves; what the scheme integrates exactly (the prescribed or choked
    mass) agrees to round-off."""
    thermal, sup, _, p0, T0, t_end, exact = CASES[name]
    cv = ControlVolume(NITROGEN, thermal, sup(), temperature=T0, start_pressure=p0)
    m, U, H, W, p = trajectories[name]
    errs = {"m": [], "p": [], "H": [], "W": []}
    for n in (40, 80, 160):
        states = _run(cv, _volume, t_end, n)
        s = states[-1]
        errs["m"].append(_rel(s.m, m))
        errs["p"].append(_rel(s.p_abs, p))
        errs["H"].append(_rel(s.enthalpy_supplied, H))
        errs["W"].append(_rel(s.work, W))
    if isinstance(cv.supply, OrificeSupply):  # the run stayed in the regime it started in
        assert len({cv.supply.choke_indicator(x.p_abs) < 0.0 for x in states}) == 1
        assert max(x.p_abs for x in states) < PS
    for key, e in errs.items():
        if key in exact:
            assert max(e) <= 1e-14, (key, e)
            continue
        assert e[0] < 1e-4, (key, e)
        assert min(_order(e)) > 1.85, (key, e)
        assert max(_order(e)) < 2.2, (key, e)


@pytest.mark.parametrize("name", ["adiabatic-orifice-subsonic", "adiabatic-table"])
def test_energy_balance_closes(name, trajectories):
    """Adiabatic: supplied enthalpy = change of internal energy + int p_abs dV, to
    round-off at every step, with V fixed and V moving; and each term converges to the
    reference's own (independent) integrals."""
    thermal, sup, _, p0, T0, t_end, _ = CASES[name]
    cv = ControlVolume(NITROGEN, thermal, sup(), temperature=T0, start_pressure=p0)
    for volume in (lambda t: V0, _volume):
        states = _run(cv, volume, t_end, 60)
        U0 = states[0].U
        for s in states:
            assert abs(s.enthalpy_supplied - (s.U - U0) - s.work) <= 1e-14 * (s.enthalpy_supplied + U0)
    m, U, H, W, p = trajectories[name]
    s = states[-1]
    assert _rel(s.U, U) < 1e-4 and _rel(s.work, W) < 1e-4


@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
@pytest.mark.parametrize("supply", ["orifice", "table"])
def test_mass_is_start_plus_supplied(thermal, supply):
    """The gas mass is the start mass plus the supplied mass to round-off, at every step of
    uneven steps with a moving volume, both supplies, both thermal models."""
    sup = _orifice() if supply == "orifice" else MassFlowSupply(((0.0, 0.0), (0.01, 1e-3), (0.03, 2e-4)), TS)
    cv = ControlVolume(NITROGEN, thermal, sup, temperature=280.0, start_mass=1e-6)
    s = cv.start(_volume(0.0))
    m0 = s.m
    t = 0.0
    for k in range(400):
        h = 1e-4 * (1.0 + 0.7 * math.sin(k))
        s = cv.advance(s, t, h, s.V, _volume(t + h))
        t = s.t
        assert abs(s.m - (m0 + s.mass_supplied)) <= 1e-14 * s.m  # a few ulps after 400 steps
    assert s.mass_supplied > 10 * m0


# ------------------------------------------------------------------ the ODE, ambient, the law
@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
def test_rates_are_the_references(thermal):
    """rates(t, m, T, V, dV/dt) equals the reference's (dm/dt, dT/dt), written from
    d(m c_v T)/dt = mdot c_p T_s - p dV/dt, at choked, subsonic and shut states; and
    energy_rates(t, m, U, V, dV/dt) is the same ODE in (m, U)."""
    cv = ControlVolume(NITROGEN, thermal, _orifice(), start_pressure=100.0)
    for m, T, V, dv in ((1e-5, 250.0, 3e-3, 0.02), (2e-4, 320.0, 3e-3, -0.01), (3e-4, 300.0, 3.5e-3, 0.0),
                        (4e-4, 300.0, 3e-3, 0.1)):
        got = cv.rates(0.0, m, T, V, dv)
        want = ref.rates(N2, thermal, _ref_orifice(), 0, m, T, V, dv)
        assert abs(got[0] - float(want[0])) <= 1e-15 * abs(float(want[0])) + 1e-300
        assert abs(got[1] - float(want[1])) <= 1e-13 * (abs(float(want[1])) + 1e-9)
        # the (m, U) form: dU/dt = c_v (T dm/dt + m dT/dt) of the reference's rates
        U = m * NITROGEN.cv * (T if thermal == "adiabatic" else cv.temperature)
        dm, dU = cv.energy_rates(0.0, m, U, V, dv)
        with mp.workdps(30):
            T_used = T if thermal == "adiabatic" else cv.temperature
            want = ref.rates(N2, thermal, _ref_orifice(), 0, m, T_used, V, dv)
            want_dU = N2.cv * (T_used * want[0] + m * want[1])
        assert abs(dm - float(want[0])) <= 1e-15 * abs(float(want[0]))
        assert abs(dU - float(want_dU)) <= 1e-13 * (abs(float(want_dU)) + 1e-9)


def test_gauge_pressure_and_the_slack_tube():
    """On the ground the law takes p = p_abs - 101325 Pa: a tube that starts with air at
    the ambient pressure is slack (p = 0, no fold moment); once gas raises p_abs above it
    the fold's moment is the law's at that gauge pressure.  In space p = p_abs."""
    law = JointLaw.from_tube(Tube(radius=0.03, length=0.23, pressure=6900.0), "minimum-energy")
    sup = MassFlowSupply(1e-3, TS, )
    ground = ControlVolume(AIR, "isothermal", sup, ambient_pressure=101325.0, temperature=TS,
                           start_pressure=101325.0)
    s = ground.start(V0)
    assert s.p == 0.0 and law.moment(0.7, s.p) == 0.0
    s = ground.advance(s, 0.0, 1e-3, V0, V0)
    assert s.p == pytest.approx(s.p_abs - 101325.0, abs=1e-9) and s.p > 0.0
    assert law.moment(0.7, s.p) == pytest.approx(law.moment(0.7, 6900.0) * s.p / 6900.0, rel=1e-12)
    space = ControlVolume(AIR, "isothermal", sup, start_pressure=50.0).start(V0)
    assert space.p == space.p_abs == 50.0


def test_isothermal_temperature_and_start_mass():
    """Isothermal: T stays T0 whatever the volume does; a start mass gives the start
    pressure m R T0 / V, a start pressure the mass p V / (R T0)."""
    cv = ControlVolume(NITROGEN, "isothermal", _orifice(), temperature=250.0, start_mass=1e-5)
    s = cv.start(V0)
    assert _rel(s.p_abs, 1e-5 * NITROGEN.R * 250.0 / V0) < 1e-15
    for s in _run(cv, _volume, 0.02, 30):
        assert s.T == 250.0
    cp = ControlVolume(NITROGEN, "adiabatic", _orifice(), temperature=250.0, start_pressure=800.0)
    assert _rel(cp.start(V0).m, 800.0 * V0 / (NITROGEN.R * 250.0)) < 1e-15


# ------------------------------------------------------------------ refusals
GOOD = dict(gas=NITROGEN, thermal="adiabatic", supply=None, ambient_pressure=0.0, temperature=290.0,
            start_pressure=100.0)


@pytest.mark.parametrize("make, words", [
    (lambda: GasProperties("", 296.8, 1.4), ["gas name", "''"]),
    (lambda: GasProperties("x", -1.0, 1.4), ["gas constant R", "-1.0"]),
    (lambda: GasProperties("x", 296.8, 1.0), ["gamma", "1.0"]),
    (lambda: GasProperties("x", 296.8, 1.7), ["gamma", "1.7"]),
    (lambda: MassFlowSupply(-1e-3, 300.0), ["mass flow rate", "-0.001"]),
    (lambda: MassFlowSupply(1e-3, 0.0), ["supply temperature T_s", "0.0"]),
    (lambda: MassFlowSupply(((0.0, 1.0), (0.0, 2.0)), 300.0), ["increase strictly", "t[1] = 0.0"]),
    (lambda: MassFlowSupply(((0.0, 1.0), (1.0, -2.0)), 300.0), ["mdot[1]", "-2.0"]),
    (lambda: MassFlowSupply(((0.0, 1.0), (float("nan"), 2.0)), 300.0), ["time t[1]", "nan"]),
    (lambda: MassFlowSupply([], 300.0), ["at least one", "empty"]),
    (lambda: MassFlowSupply(((0.0,),), 300.0), ["point 0", "(0.0,)"]),
    (lambda: MassFlowSupply("fast", 300.0), ["(t, mdot) points", "'fast'"]),
    (lambda: OrificeSupply(0.0, 300.0, 1e-5), ["supply pressure p_s", "0.0"]),
    (lambda: OrificeSupply(7000.0, -3.0, 1e-5), ["supply temperature T_s", "-3.0"]),
    (lambda: OrificeSupply(7000.0, 300.0, float("inf")), ["orifice area A", "inf"]),
    (lambda: OrificeSupply(7000.0, 300.0, 1e-5, 1.2), ["discharge coefficient C_d", "1.2"]),
    (lambda: OrificeSupply(7000.0, 300.0, 1e-5, 0.0), ["discharge coefficient C_d", "0.0"]),
    (lambda: OrificeSupply(7000.0, 300.0, 1e-5, gas="N2"), ["gas", "'N2'"]),
])
def test_bad_supplies_and_gases_are_refused(make, words):
    """Each bad parameter is refused with a message that names it and its value."""
    with pytest.raises(ValueError) as e:
        make()
    for w in words:
        assert w in str(e.value), (w, str(e.value))


@pytest.mark.parametrize("change, words", [
    (dict(gas="nitrogen"), ["gas", "'nitrogen'"]),
    (dict(thermal="polytropic"), ["thermal model", "'polytropic'"]),
    (dict(supply=3.0), ["supply", "3.0"]),
    (dict(gas=AIR), ["supply passes nitrogen", "holds air"]),
    (dict(ambient_pressure=-1.0), ["ambient pressure", "-1.0"]),
    (dict(temperature=0.0), ["temperature T0", "0.0"]),
    (dict(start_pressure=0.0), ["start pressure", "0.0"]),
    (dict(start_pressure=None), ["exactly one", "start_mass=None"]),
    (dict(start_mass=1e-5), ["exactly one", "start_mass=1e-05"]),
    (dict(start_pressure=None, start_mass=-1e-5), ["start mass", "-1e-05"]),
])
def test_bad_control_volumes_are_refused(change, words):
    """Each bad ControlVolume parameter is refused, naming the field and the value."""
    args = dict(GOOD, supply=_orifice())
    args.update(change)
    with pytest.raises(ValueError) as e:
        ControlVolume(**args)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_bad_steps_are_refused():
    """advance() refuses a bad step, volume, state, or a t or v0 that is not the state's,
    naming the argument and its value; start() a bad volume; rates() a bad state; and a
    step that would leave the gas no internal energy is refused, not returned."""
    cv = ControlVolume(**dict(GOOD, supply=_orifice()))
    s = cv.start(V0)
    cases = [
        (lambda: cv.advance(s, 0.0, 0.0, V0, V0), ["step h", "0.0"]),
        (lambda: cv.advance(s, 0.0, float("nan"), V0, V0), ["step h", "nan"]),
        (lambda: cv.advance(s, 0.0, 1e-3, V0, -1.0), ["v1", "-1.0"]),
        (lambda: cv.advance(s, 0.0, 1e-3, V0, "big"), ["v1", "'big'"]),
        (lambda: cv.advance(s, 0.5, 1e-3, V0, V0), ["t = 0.5", "t = 0.0"]),
        (lambda: cv.advance(s, 0.0, 1e-3, 2 * V0, V0), ["v0 = 0.006", "0.003"]),
        (lambda: cv.advance((0.0,) * 11, 0.0, 1e-3, V0, V0), ["state must be a GasState", "(0.0"]),
        (lambda: cv.start(0.0), ["start volume V", "0.0"]),
        (lambda: cv.rates(0.0, 0.0, 300.0, V0, 0.0), ["mass m", "0.0"]),
        (lambda: cv.rates(0.0, 1e-5, 300.0, V0, float("inf")), ["dV/dt", "inf"]),
        (lambda: cv.advance(s, 0.0, 1e-3, V0, 400 * V0), ["expands the volume", "smaller step"]),
    ]
    for make, words in cases:
        with pytest.raises(ValueError) as e:
            make()
        for w in words:
            assert w in str(e.value), (w, str(e.value))
