"""tubefold.gas.ControlVolumeChain: the gas per segment, joined through the folds by
orifices.  Checked against the mpmath reference (tests/reference/gas.py: mp.odefun
trajectories of the same network), against the single control volume it must become
when the folds are wide open, and against exact facts (conservation across the network,
the equilibrium pressure of a closed chain).  Each test says what it checks."""
from __future__ import annotations

import math

import pytest
from mpmath import mp, mpf

from tubefold.gas import (NITROGEN, ChainState, ControlVolume, ControlVolumeChain, MassFlowSupply, OrificeSupply,
                          chain_volumes)

try:
    from reference import gas as ref
except ImportError:  # pragma: no cover
    from tests.reference import gas as ref

N2 = ref.Gas(NITROGEN.R, NITROGEN.gamma)
PS, TS = 7000.0, 300.0
BASE = (1.0e-3, 1.2e-3, 0.9e-3)  # segment volumes at t = 0 [m^3]


def _vol(j: int, t: float) -> float:
    """Segment j's volume: growing, each with its own wobble."""
    return BASE[j % 3] * (1.0 + 2.0 * t + 0.05 * math.sin(30.0 * t + j))


def _vol_mp(j: int):
    return lambda t: BASE[j % 3] * (1 + 2 * t + mpf("0.05") * mp.sin(30 * t + j))


def _dvol_mp(j: int):
    return lambda t: BASE[j % 3] * (2 + mpf("1.5") * mp.cos(30 * t + j))


def _area(k: int, t: float) -> float:
    """Fold k's flow area: opening linearly in time (linear: the step's interpolation is exact)."""
    return 1.5e-5 * (1.0 + 0.5 * k) * (1.0 + 10.0 * t)


def _run(chain: ControlVolumeChain, t_end: float, steps: int, vol=_vol, area=_area, **start) -> list[ChainState]:
    n = chain.segments
    s = chain.start([vol(j, 0.0) for j in range(n)], [area(k, 0.0) for k in range(n - 1)], **start)
    out = [s]
    h = t_end / steps
    for i in range(steps):
        t1 = (i + 1) * h if i + 1 < steps else t_end
        s = chain.advance(s, s.t, t1 - s.t, s.V, [vol(j, t1) for j in range(n)], [area(k, t1) for k in range(n - 1)])
        out.append(s)
    return out


def _rel(a, b) -> float:
    return abs(float(a) / float(b) - 1.0)


def _order(e: list[float]) -> list[float]:
    return [math.log2(a / b) for a, b in zip(e, e[1:])]


def _orifice() -> OrificeSupply:
    return OrificeSupply(PS, TS, 2e-5, 0.8)


# ------------------------------------------------------------------ against the reference
START = (6000.0, 5000.0, 4400.0)  # flows towards the tip all along, subsonic everywhere


@pytest.fixture(scope="module", params=["isothermal", "adiabatic"])
def reference_run(request):
    """The reference trajectory of a 3-segment chain with moving volumes, opening folds and
    the orifice supply, at t_end (mp.odefun)."""
    thermal = request.param
    T0, t_end = 280.0, 0.02
    m0 = [mpf(p) * _vol(j, 0.0) / (N2.R * mpf(T0)) for j, p in enumerate(START)]
    traj = ref.chain_trajectory(N2, thermal, ref.Orifice(PS, TS, 2e-5 * 0.8, N2), [_vol_mp(j) for j in range(3)],
                                [_dvol_mp(j) for j in range(3)],
                                [lambda t, k=k: mpf(1.5e-5) * (1 + mpf(0.5) * k) * (1 + 10 * t) for k in range(2)],
                                m0, T0)
    return thermal, T0, t_end, traj(t_end)


def test_chain_converges_at_order_2(reference_run):
    """Each segment's mass and pressure, the supplied mass and the work sum_j int p_j dV_j
    converge to the reference network's at order 2 as h halves."""
    thermal, T0, t_end, (m, U, supplied, W) = reference_run
    chain = ControlVolumeChain(ControlVolume(NITROGEN, thermal, _orifice(), temperature=T0, start_pressure=1.0), 3)
    errs: dict[str, list[float]] = {}
    for n in (20, 40, 80):
        s = _run(chain, t_end, n, pressures=START)[-1]
        p_ref = [(N2.gamma - 1) * U[j] / mpf(s.V[j]) for j in range(3)]
        for j in range(3):
            errs.setdefault(f"m{j}", []).append(_rel(s.m[j], m[j]))
            errs.setdefault(f"p{j}", []).append(_rel(s.p_abs[j], p_ref[j]))
        errs.setdefault("supplied", []).append(_rel(s.mass_supplied, supplied))
        errs.setdefault("W", []).append(_rel(s.work, W))
    for key, e in errs.items():
        assert e[0] < 1e-3, (key, e)
        assert 1.85 < min(_order(e)) and max(_order(e)) < 2.3, (key, e)


@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
def test_one_segment_is_the_control_volume(thermal):
    """A chain of one segment has no folds: it is the single control volume, and both
    converge at order 2 to the same reference trajectory (the chain by SDIRK2, the volume
    by the trapezoidal rule)."""
    T0, t_end = 280.0, 0.04
    cv = ControlVolume(NITROGEN, thermal, _orifice(), temperature=T0, start_pressure=4500.0)
    chain = ControlVolumeChain(cv, 1)
    m0 = mpf(4500.0) * BASE[0] / (N2.R * mpf(T0))
    m, U, H, W, p = ref.volume_trajectory(N2, thermal, ref.Orifice(PS, TS, 2e-5 * 0.8, N2), _vol_mp(0), _dvol_mp(0),
                                          m0, T0)(t_end)
    errs = []
    for n in (20, 40, 80):
        s = _run(chain, t_end, n)[-1]
        errs.append(max(_rel(s.m[0], m), _rel(s.p_abs[0], p), _rel(s.work, W)))
    assert errs[0] < 1e-4 and min(_order(errs)) > 1.85, errs


# ------------------------------------------------------------------ conservation
@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
@pytest.mark.parametrize("supply", ["orifice", "table"])
def test_mass_is_conserved_across_the_network(thermal, supply):
    """Flows that turn back and forth (volumes wobbling out of phase, folds of 100x
    different sizes): at every step the network's mass is the start mass plus the
    supplied mass, and each segment's is its start mass plus what came in through its
    base-side orifice minus what left through its tip-side one, to round-off."""
    sup = _orifice() if supply == "orifice" else MassFlowSupply(((0.0, 2e-4), (0.02, 0.0), (0.03, 1e-3)), TS)
    chain = ControlVolumeChain(ControlVolume(NITROGEN, thermal, sup, temperature=290.0, start_pressure=1.0), 4)

    def vol(j, t):
        return BASE[j % 3] * (1.0 + 0.4 * math.sin(200.0 * t + 1.7 * j))

    def area(k, t):
        return (1e-5, 1e-3, 3e-4)[k] * (1.0 + 0.5 * math.sin(50.0 * t))

    states = _run(chain, 0.06, 300, vol=vol, area=area, pressures=(200.0, 3000.0, 5000.0, 800.0))
    s0 = states[0]
    signs = set()
    for s in states[1:]:
        assert abs(s.mass - s0.mass - s.mass_supplied) <= 1e-14 * s.mass
        inflow = (s.mass_supplied,) + s.passed
        outflow = s.passed + (0.0,)
        for j in range(4):
            assert abs(s.m[j] - (s0.m[j] + inflow[j] - outflow[j])) <= 1e-14 * s.mass, j
        signs |= {(k, w > 0.0) for k, w in enumerate(s.flows)}
    assert len(signs) == 6  # every fold's flow has run both ways


def test_energy_books_close_across_the_network():
    """Adiabatic: the network's internal energy is the start energy plus the supplied
    enthalpy minus sum_j int p_j dV_j, to round-off, with flows in both directions."""
    chain = ControlVolumeChain(ControlVolume(NITROGEN, "adiabatic", _orifice(), temperature=290.0,
                                             start_pressure=1.0), 3)

    def vol(j, t):
        return BASE[j] * (1.0 + 0.3 * math.sin(150.0 * t + 2.0 * j))

    states = _run(chain, 0.05, 250, vol=vol, pressures=(500.0, 6000.0, 3000.0))
    U0 = states[0].internal_energy
    for s in states[1:]:
        assert abs(s.internal_energy - (U0 + s.enthalpy_supplied - s.work)) <= 1e-13 * (U0 + s.enthalpy_supplied)
    assert len({round(x) for x in states[-1].T}) == 3  # the segments' temperatures differ


@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
def test_closed_chain_pressures_equalize(thermal):
    """No supply, fixed volumes, unequal start pressures: every segment tends to the one
    equilibrium pressure, sum m R T0 / sum V (isothermal) or (gamma - 1) sum U / sum V
    (adiabatic: the energy is conserved), to 1e-12, at steps far longer than the folds'
    time constants (the implicit stages are L-stable)."""
    chain = ControlVolumeChain(ControlVolume(NITROGEN, thermal, MassFlowSupply(0.0, TS), temperature=290.0,
                                             start_pressure=1.0), 5)
    V = [1e-3, 2e-3, 0.5e-3, 1e-3, 1.5e-3]
    s = chain.start(V, [2.8e-3] * 4, pressures=(7000.0, 10.0, 3000.0, 10.0, 500.0))
    total_m, total_U = s.mass, s.internal_energy
    want = (NITROGEN.R * 290.0 * total_m if thermal == "isothermal" else (NITROGEN.gamma - 1) * total_U) / sum(V)
    for _ in range(40):
        s = chain.advance(s, s.t, 2e-3, V, V, [2.8e-3] * 4)
    for p in s.p_abs:
        assert _rel(p, want) <= 1e-12
    assert _rel(s.mass, total_m) <= 1e-15 and _rel(s.internal_energy, total_U) <= 1e-15


@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
def test_wide_open_folds_tend_to_the_single_volume(thermal):
    """As the folds' flow areas grow, each segment's pressure tends to the single control
    volume's of the whole volume, as 1/A^2 (the pressure difference that drives a given
    flow through an orifice), down to the two schemes' O(h^2) difference."""
    cv = ControlVolume(NITROGEN, thermal, _orifice(), temperature=280.0, start_pressure=4500.0)
    chain = ControlVolumeChain(cv, 3)
    h, steps = 1e-4, 400
    single = cv.start(sum(_vol(j, 0.0) for j in range(3)))
    for i in range(steps):
        t1 = (i + 1) * h
        single = cv.advance(single, single.t, h, single.V, sum(_vol(j, t1) for j in range(3)))
    gaps = []
    for A in (1e-4, 1e-3, 1e-2, 1e-1):
        s = _run(chain, steps * h, steps, area=lambda k, t, A=A: A)[-1]
        gaps.append(max(_rel(p, single.p_abs) for p in s.p_abs))
    assert [a / b for a, b in zip(gaps, gaps[1:])][:2] == pytest.approx([100.0, 100.0], rel=0.1)
    assert gaps[-1] < 2e-7
    assert _rel(s.mass, single.m) < 2e-8 and _rel(s.work, single.work) < 2e-8


def test_gas_reaches_the_segments_in_order():
    """From the supply at the base through folds that leak (nearly closed), the pressure
    rises in segment 1 first, then 2, ...: the times each segment passes 1000 Pa increase
    along the chain."""
    chain = ControlVolumeChain(ControlVolume(NITROGEN, "adiabatic", _orifice(), temperature=290.0,
                                             start_pressure=10.0), 5)
    V = [1e-3] * 5
    s = chain.start(V, [3e-6] * 4)
    first = [None] * 5
    while s.t < 2.0 and first[-1] is None:
        s = chain.advance(s, s.t, 2e-3, V, V, [3e-6] * 4)
        for j, p in enumerate(s.p_abs):
            if first[j] is None and p > 1000.0:
                first[j] = s.t
    assert None not in first
    assert all(a < b for a, b in zip(first, first[1:])), first


# ------------------------------------------------------------------ the ODE and helpers
def test_rates_are_the_orifice_laws():
    """rates() gives each segment's dm/dt and dT/dt from the reference's orifice law, the
    upstream side the higher pressure (both directions here), the enthalpy c_p T_up."""
    chain = ControlVolumeChain(ControlVolume(NITROGEN, "adiabatic", _orifice(), start_pressure=1.0), 3, discharge=0.9)
    m, T, V, dV = (2e-5, 6e-5, 3e-5), (300.0, 250.0, 350.0), BASE, (0.01, -0.02, 0.0)
    areas = (1e-4, 2e-5)
    dm, dT = chain.rates(0.0, m, T, V, dV, areas)
    with mp.workdps(30):
        p = [mpf(m[j]) * N2.R * T[j] / V[j] for j in range(3)]
        w = [ref.mass_flow(PS, TS, p[0], 2e-5 * 0.8, N2)]
        e = [N2.cp * TS * w[0]]
        for k in (1, 2):
            a, b = k - 1, k
            up, down = (a, b) if p[a] >= p[b] else (b, a)
            q = ref.mass_flow(p[up], T[up], p[down], 0.9 * areas[k - 1], N2) * (1 if up == a else -1)
            w.append(q)
            e.append(N2.cp * T[up] * q)
        w.append(0)
        e.append(0)
        want_m = [w[j] - w[j + 1] for j in range(3)]
        want_T = [(e[j] - e[j + 1] - p[j] * dV[j] - N2.cv * T[j] * want_m[j]) / (N2.cv * m[j]) for j in range(3)]
    assert p[1] > p[0] and p[1] > p[2]  # segment 2 feeds both neighbours
    for j in range(3):
        assert abs(dm[j] - float(want_m[j])) <= 1e-14 * max(abs(float(x)) for x in want_m)
        assert abs(dT[j] - float(want_T[j])) <= 1e-12 * max(abs(float(x)) for x in want_T)
    assert chain.rates(0.0, m, T, V, dV, (0.0, 0.0))[0][2] == 0.0  # closed folds pass nothing


def test_chain_volumes_and_fold_pressures():
    """chain_volumes gives each segment half of each fold's volume beside it and the end
    pieces; their sum is the whole tube's.  A fold's law takes the mean gauge pressure of
    its two segments."""
    folds = [1e-4, 2e-4, 3e-4]
    V = chain_volumes(folds, 5e-5)
    assert V == (5e-5 + 0.5e-4, 0.5e-4 + 1e-4, 1e-4 + 1.5e-4, 1.5e-4 + 5e-5)
    assert math.isclose(sum(V), sum(folds) + 2 * 5e-5, rel_tol=1e-15)
    chain = ControlVolumeChain(ControlVolume(NITROGEN, "isothermal", _orifice(), ambient_pressure=1000.0,
                                             start_pressure=1.0), 4)
    s = chain.start(V, [0.0] * 3, pressures=(4000.0, 2000.0, 1000.0, 500.0))
    assert s.fold_pressures == pytest.approx((2000.0, 500.0, -250.0), rel=1e-12)


# ------------------------------------------------------------------ refusals
def test_bad_chains_and_steps_are_refused():
    """Each bad argument is refused with a message that names it and its value; a step
    that compresses a segment a millionfold is refused (after 65536 substeps), not returned."""
    cv = ControlVolume(NITROGEN, "adiabatic", _orifice(), start_pressure=100.0)
    chain = ControlVolumeChain(cv, 3)
    s = chain.start(BASE, [1e-5, 1e-5])
    cases = [
        (lambda: ControlVolumeChain("gas", 3), ["ControlVolume", "'gas'"]),
        (lambda: ControlVolumeChain(cv, 0), ["segments", "0"]),
        (lambda: ControlVolumeChain(cv, True), ["segments", "True"]),
        (lambda: ControlVolumeChain(cv, 2.0), ["segments", "2.0"]),
        (lambda: ControlVolumeChain(cv, 3, discharge=1.5), ["discharge coefficient", "1.5"]),
        (lambda: chain.start(BASE[:2], [1e-5, 1e-5]), ["3 segment volumes", "got 2"]),
        (lambda: chain.start(BASE, [1e-5, -1e-5]), ["fold 2's flow area", "-1e-05"]),
        (lambda: chain.start(BASE, [1e-5]), ["2 fold flow areas", "got 1"]),
        (lambda: chain.start((1e-3, 0.0, 1e-3), [1e-5, 1e-5]), ["segment 2", "0.0"]),
        (lambda: chain.start(BASE, [1e-5, 1e-5], pressures=(1.0, -2.0, 1.0)), ["segment 2", "-2.0"]),
        (lambda: chain.advance(s, 0.0, -1e-3, BASE, BASE, [1e-5, 1e-5]), ["step h", "-0.001"]),
        (lambda: chain.advance(s, 1.0, 1e-3, BASE, BASE, [1e-5, 1e-5]), ["t = 1.0", "t = 0.0"]),
        (lambda: chain.advance(s, 0.0, 1e-3, (2e-3, 1.2e-3, 0.9e-3), BASE, [1e-5, 1e-5]), ["segment 1", "0.002"]),
        (lambda: chain.advance(s, 0.0, 1e-3, BASE, BASE, [1e-5, float("nan")]), ["fold 2's flow area", "nan"]),
        (lambda: chain.advance("state", 0.0, 1e-3, BASE, BASE, [1e-5, 1e-5]), ["ChainState", "'state'"]),
        (lambda: chain.advance(s, 0.0, 1e-3, BASE, (1e-9, 1.2e-3, 0.9e-3), [1e-5, 1e-5]),
         ["compresses a segment", "65536 substeps", "from t = 0.0 s over h = 0.001 s", "smaller step"]),
        (lambda: chain_volumes([1e-4, -1e-4], 1e-5), ["fold 2's volume", "-0.0001"]),
        (lambda: chain_volumes([1e-4], -1.0), ["end volume", "-1.0"]),
        (lambda: chain.rates(0.0, (1e-5, 0.0, 1e-5), (300.0,) * 3, BASE, (0.0,) * 3, (0.0, 0.0)),
         ["mass of segment 2", "0.0"]),
    ]
    for make, words in cases:
        with pytest.raises(ValueError) as e:
            make()
        for w in words:
            assert w in str(e.value), (w, str(e.value))


# ------------------------------------------------------------------ robustness
def _random_networks(seed: int, count: int, steps: int) -> int:
    """Random chains far outside any deployment (1 to 6 segments, pressures 1 Pa to 300 kPa
    side by side, fold areas 0 or 1e-8 to 1 m^2 in volumes of 1e-5 to 1e-2 m^3, steps of
    1 us to 10 ms, volumes jumping by -20 % to +30 % a step): every step is taken, and the
    mass and energy books close.  Returns the steps taken."""
    import random

    rng = random.Random(seed)
    taken = 0
    for _ in range(count):
        n = rng.randint(1, 6)
        thermal = rng.choice(["isothermal", "adiabatic"])
        if rng.random() < 0.5:
            sup = OrificeSupply(10 ** rng.uniform(2, 6), rng.uniform(200, 400), 10 ** rng.uniform(-7, -2),
                                rng.uniform(0.3, 1))
        else:
            sup = MassFlowSupply(((0.0, 10 ** rng.uniform(-7, -2)), (0.01, 10 ** rng.uniform(-7, -2)), (0.02, 0.0)),
                                 rng.uniform(200, 400))
        cv = ControlVolume(NITROGEN, thermal, sup, temperature=rng.uniform(200, 400), start_pressure=1.0)
        chain = ControlVolumeChain(cv, n, discharge=rng.uniform(0.3, 1))
        s = chain.start([10 ** rng.uniform(-5, -2) for _ in range(n)],
                        [rng.choice([0.0, 10 ** rng.uniform(-8, 0)]) for _ in range(n - 1)],
                        pressures=[10 ** rng.uniform(0, 5.5) for _ in range(n)])
        m0, U0 = s.mass, s.internal_energy
        h = 10 ** rng.uniform(-6, -2)
        for _ in range(steps):
            s = chain.advance(s, s.t, h, s.V, [v * (1 + rng.uniform(-0.2, 0.3)) for v in s.V],
                              [a * rng.uniform(0.5, 1.5) for a in s.areas])
            assert abs(s.mass - m0 - s.mass_supplied) <= 1e-13 * s.mass
            if thermal == "adiabatic":
                assert abs(s.internal_energy - U0 - s.enthalpy_supplied + s.work) \
                    <= 1e-12 * (U0 + s.enthalpy_supplied + abs(s.work))
            taken += 1
    return taken


def test_random_networks_keep_their_books():
    """40 random networks of 10 steps each (see _random_networks)."""
    assert _random_networks(seed=7, count=40, steps=10) == 400


@pytest.mark.slow
def test_random_networks_soak():
    """1800 random networks of 30 steps each (see _random_networks)."""
    assert sum(_random_networks(seed, 300, 30) for seed in range(1, 7)) == 1800 * 30
