"""The mpmath gas reference checked against itself: its closed forms against its own ODE
solutions (mp.odefun), and the textbook orifice law's continuity at the critical ratio.
Nothing from tubefold is imported."""
from __future__ import annotations

import pytest
from mpmath import mp, mpf

try:
    from reference import gas as ref
except ImportError:  # pragma: no cover - run from the repository root
    from tests.reference import gas as ref

N2 = ref.Gas(296.8, 1.4)


def test_both_branches_meet_at_the_critical_ratio_with_zero_slope():
    """At r_c the subsonic formula equals the choked constant, and its slope is 0 there
    (so psi is C^1); its second derivative is not 0 (the jump a master may locate)."""
    with mp.workdps(40):
        g = N2.gamma
        rc = ref.critical_ratio(g)
        sub = lambda r: mp.sqrt(2 / (g - 1) * (r ** (2 / g) - r ** ((g + 1) / g)))  # noqa: E731
        assert abs(sub(rc) - ref.flow_function(rc, g)) < mpf(10) ** -18  # the reference works at DPS = 20
        assert abs(mp.diff(sub, rc)) < mpf(10) ** -30
        assert abs(mp.diff(sub, rc, 2)) > mpf("0.1")


@pytest.mark.parametrize("thermal, T0", [("isothermal", 293.15), ("adiabatic", 250.0)])
def test_fixed_volume_closed_form_is_the_odes_solution(thermal, T0):
    """dp/dt = (R T_eff/V) mdot(p) at a fixed volume: the elementary closed form of the
    subsonic fill (docs/theory.md §12) equals mp.odefun's solution of the ODE itself, and
    a constant mass flow gives a straight line."""
    V = 3e-3
    supply = ref.Orifice(7000.0, 300.0, 1.6e-5, N2)
    p0 = 4500.0  # subsonic from the start: r = 0.64 > r_c = 0.528
    m0 = mpf(p0) * V / (N2.R * mpf(T0))
    traj = ref.volume_trajectory(N2, thermal, supply, lambda t: mpf(V), lambda t: mpf(0), m0, T0)
    for t in ("0.01", "0.05", "0.2"):
        want = ref.fixed_volume_fill(mpf(t), p0, V, supply, N2, thermal, T0)
        assert abs(traj(mpf(t))[4] / want - 1) < mpf(10) ** -17, t
    flat = ref.Prescribed(2e-4, 0.0, 300.0)
    traj = ref.volume_trajectory(N2, thermal, flat, lambda t: mpf(V), lambda t: mpf(0), m0, T0)
    want = ref.fixed_volume_fill(mpf("0.1"), p0, V, flat, N2, thermal, T0)
    assert abs(traj(mpf("0.1"))[4] / want - 1) < mpf(10) ** -18


def test_closed_form_reaches_the_supply_pressure_and_stays():
    """The subsonic fill reaches p_s in a finite time (sqrt(1 - s) falls linearly to 0)
    and the check valve holds it there; before that p < p_s and increasing."""
    supply = ref.Orifice(7000.0, 300.0, 1.6e-5, N2)
    ps = [ref.fixed_volume_fill(mpf(t) / 10, 4500.0, 3e-3, supply, N2, "isothermal", 293.15) for t in range(0, 40)]
    assert all(a <= b for a, b in zip(ps, ps[1:]))
    assert ps[-1] == supply.ps
    assert ps[5] < supply.ps
