"""Tests of tubefold.pinch: the symmetric blade pinch of Fay & Steele (2000), Sec. 4."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from mpmath import mp, mpf

from support import read_reference, rel_error
from tubefold.pinch import solve
from tubefold.pinch import (
    ESTIMATE_WINDOW,
    HERTZ_CONSTANT,
    SERIES_ANGLE_SLOPE,
    SERIES_SLOPE,
    PinchLaw,
    fixed_end_stiffness,
)
from tubefold.tube import Tube

try:  # tests/ on sys.path (pytest's default rootdir-relative import)
    from reference import pinch as ref
except ImportError:  # pragma: no cover - repository root on sys.path instead
    from tests.reference import pinch as ref

C_STARS = (0.0, 1.0, 120.0, 720.0)

# The experiment (Sec. 2): R0 = 30 mm, L = 1.380 m, t = 0.25 mm, B/R0 = 0.067 (Eq. 44).
R0_EXP, L_EXP, T_EXP, B_RATIO_EXP = 0.030, 1.380, 0.25e-3, 0.067


TABLE = read_reference("pinch_reference.csv")


def _rows(c_star: float) -> list[dict[str, str]]:
    return read_reference("pinch_reference.csv", end_stiffness=c_star)


@pytest.fixture
def tube() -> Tube:
    return Tube(radius=R0_EXP, length=L_EXP, pressure=6900.0)


def law_for(c_star: float, blade_ratio: float = 0.0, radius: float = 1.0) -> PinchLaw:
    return PinchLaw(Tube(radius, 10.0 * radius, 1.0), c_star, blade_ratio * radius)


# --------------------------------------------------------------------------------------
# Reference values
# --------------------------------------------------------------------------------------


def test_table_covers_the_required_grid() -> None:
    for c in C_STARS:
        d = sorted(float(r["delta_ratio"]) for r in _rows(c))
        assert len(d) >= 30
        assert d[0] == 1e-8 and d[-1] == 1.0
        assert all(0.0 < x <= 1.0 for x in d)


# rows chosen to span small/large delta* and every C*; recomputed in < 10 s
FAST_ROWS = [(0.0, 1e-8), (0.0, 1.0), (1.0, 0.2), (120.0, 0.03), (720.0, 1.0), (720.0, 0.5)]


@pytest.mark.parametrize(("c_star", "delta_ratio"), FAST_ROWS)
def test_table_rows_recomputed_with_mpmath(c_star: float, delta_ratio: float) -> None:
    """The CSV cannot go stale: recompute a few rows with the reference."""
    (row,) = [r for r in _rows(c_star) if float(r["delta_ratio"]) == delta_ratio]
    point = ref.pinch_point(delta_ratio, c_star)
    for key in ("beta", "q_star", "shortening_ratio"):
        assert rel_error(point[key], row[key]) < 1e-23
    assert rel_error(law_for(c_star).force_factor(delta_ratio), point["q_star"]) <= 1e-10


@pytest.mark.slow
def test_full_table_recomputed_with_mpmath() -> None:
    assert len(TABLE) >= 120
    for row in TABLE:
        point = ref.pinch_point(float(row["delta_ratio"]), float(row["end_stiffness"]))
        for key in ("beta", "q_star", "shortening_ratio"):
            assert rel_error(point[key], row[key]) < 1e-23, (row, key)


@settings(max_examples=8, deadline=None)
@given(
    c_star=st.sampled_from(C_STARS) | st.floats(0.0, 1e4),
    delta_ratio=st.floats(1e-8, 1.0),
)
def test_random_points_against_mpmath(c_star: float, delta_ratio: float) -> None:
    assert rel_error(law_for(c_star).force_factor(delta_ratio), ref.q_star(delta_ratio, c_star)) <= 1e-10


def test_reference_itself_solves_eq19() -> None:
    """The reference's root makes Eq. (19) vanish and F2' matches a numerical derivative."""
    with mp.workdps(ref.DPS):
        beta = ref.solve_beta(0.4, 120.0)
        assert abs(ref.stationarity(beta, mpf(0.4), mpf(120))) < mpf(10) ** (-40)
        b = mpf("0.7")
        assert abs(mp.diff(ref.f2, b) - ref.f2_prime(b)) < mpf(10) ** (-40)
        assert abs(mp.diff(ref.f1, b) - ref.f1_prime(b)) < mpf(10) ** (-35)


@pytest.mark.parametrize(
    "beta", [1e-8, 1e-4, 0.05, 0.3, 0.8, 1.2018, 1.4, 1.5, math.nextafter(1.5, 2.0), 2.0, 3.0]
)
def test_shape_functions_against_mpmath(beta: float) -> None:
    """F1, F2 and first derivatives: series below the switch, closed forms above."""
    sf = solve.shape_functions(beta)
    tol = 1e-15 if beta <= solve.BETA_SWITCH else 3e-15
    with mp.workdps(ref.DPS):
        b = mpf(beta)
        assert rel_error(float(sf["F1"]), ref.f1(b)) <= tol
        assert rel_error(float(sf["F2"]), ref.f2(b)) <= tol
        assert rel_error(float(sf["F1p"]), ref.f1_prime(b)) <= tol
        assert rel_error(float(sf["F2p"]), ref.f2_prime(b)) <= tol
        assert rel_error(float(sf["F1pp"]), mp.diff(ref.f1_prime, b)) <= 1e-13
        assert rel_error(float(sf["F2pp"]), mp.diff(ref.f2_prime, b)) <= 1e-13


def test_scaled_series_limits() -> None:
    """beta F1 -> 2/5, beta^2 F1' -> -2/5, beta^3 F1'' -> 4/5, F2/beta, F2' -> 1/3, F2''/beta -> 1/15."""
    got = solve.scaled_series(0.0)
    for g, e in zip(got, (0.4, -0.4, 0.8, 1 / 3, 1 / 3, 1 / 15)):
        assert g == pytest.approx(e, rel=1e-16)


def test_series_and_closed_forms_agree_at_switch() -> None:
    b = np.array([solve.BETA_SWITCH])
    ser = solve.scaled_series(b * b)
    clo = solve.scaled_closed(b)
    for s, c in zip(ser, clo):
        assert abs(float(s[0]) / float(c[0]) - 1) < 1e-14


def test_closed_forms_cancel_for_small_beta() -> None:
    """Why the series are needed: the closed form of F1 is useless at small beta."""
    b = np.array([1e-3])
    closed_f1 = solve.scaled_closed(b)[0][0] / b[0]
    series_f1 = float(solve.shape_functions(b)["F1"][0])
    assert abs(closed_f1 / series_f1 - 1) > 1e-6


# --------------------------------------------------------------------------------------
# Limits, constants, the angle at delta* = 1
# --------------------------------------------------------------------------------------


def test_series_limit_slope() -> None:
    assert SERIES_SLOPE == pytest.approx(4.0 / 3.0 * math.sqrt(6.0 / 5.0), rel=1e-15)
    assert round(SERIES_SLOPE, 4) == 1.4606
    law = law_for(0.0)
    assert law.force_factor(1e-8) / 1e-8 == pytest.approx(SERIES_SLOPE, rel=1e-14)
    for d in (1e-6, 1e-4, 1e-3, 1e-2, 3e-2):
        # Q*/delta* = 1.4606 - 0.338 delta*^2 + ... (from the reference table's trend)
        assert abs(law.force_factor(d) / d - SERIES_SLOPE) <= 0.35 * d * d + 1e-15
    for d in (1e-8, 1e-6):
        assert law.angle(d) / d == pytest.approx(SERIES_ANGLE_SLOPE, rel=1e-10)  # Eq. (22)


@pytest.mark.parametrize("c_star", C_STARS)
def test_series_limit_holds_for_every_end_stiffness(c_star: float) -> None:
    """The C* term of Eq. (20) is O(delta*^3): the slope at 0 does not depend on C*."""
    law = law_for(c_star)
    assert law.force_factor(1e-8) / 1e-8 == pytest.approx(SERIES_SLOPE, rel=1e-12)


def test_series_force_factor_eq23() -> None:
    law = law_for(5.0)
    assert law.series_force_factor(0.5) == SERIES_SLOPE * 0.5
    assert law.series_force_factor(1.0) == pytest.approx(1.46, abs=1e-3)
    np.testing.assert_array_equal(law.series_force_factor(np.array([0.0, 0.25])), [0.0, SERIES_SLOPE * 0.25])


def test_hertz_constant() -> None:
    assert HERTZ_CONSTANT == pytest.approx(math.pi**2 / (4.0 * math.sqrt(2.0)), rel=1e-15)
    assert HERTZ_CONSTANT == pytest.approx((math.pi / 2) ** 2 / math.sqrt(2.0), rel=1e-15)  # Eq. 42
    assert round(HERTZ_CONSTANT, 4) == 1.7447
    law = law_for(0.0)
    for d in (1e-6, 0.1, 0.5, 1.0):
        assert law.contact_force_factor(d) == pytest.approx(HERTZ_CONSTANT * d * d, rel=1e-15)


def test_contact_force_with_blade_width_eq43() -> None:
    law = PinchLaw(Tube(R0_EXP, L_EXP, 5000.0), blade_width=B_RATIO_EXP * R0_EXP)
    assert law.blade_width_ratio == pytest.approx(B_RATIO_EXP, rel=1e-15)
    d = np.array([0.0, 0.05, 0.2, 1.0])
    np.testing.assert_allclose(
        law.contact_force_factor(d), B_RATIO_EXP * d + HERTZ_CONSTANT * d**2, rtol=1e-15, atol=0
    )
    assert law.contact_force_factor(0.2) == pytest.approx(0.0831886419963888, rel=1e-12)


BETA_AT_ONE = {  # mpmath, tests/data/pinch_reference.csv
    0.0: 1.2018177813114873,
    1.0: 1.0068187910577542,
    120.0: 0.3035210698420752,
    720.0: 0.16977388987096213,
}


@pytest.mark.parametrize("c_star", C_STARS)
def test_angle_at_full_pinch(c_star: float) -> None:
    law = law_for(c_star, radius=0.05)
    assert law.angle(0.05) == pytest.approx(BETA_AT_ONE[c_star], rel=1e-15)
    (row,) = [r for r in _rows(c_star) if float(r["delta_ratio"]) == 1.0]
    assert rel_error(law.angle(0.05), row["beta"]) < 1e-15


def test_angle_at_full_pinch_bounded_for_all_end_stiffness() -> None:
    """beta(delta* = 1) falls with C*, so the solve never leaves beta <= 1.2018."""
    betas = [law_for(c).angle(1.0) for c in [0.0, 1e-6, 0.1, 1.0, 10.0, 1e3, 1e6, 1e12]]
    assert all(b2 < b1 for b1, b2 in zip(betas, betas[1:]))
    assert betas[0] < solve.BETA_CAP <= solve.BETA_SWITCH


def test_zero_displacement_is_exactly_zero() -> None:
    for c in C_STARS:
        law = law_for(c, 0.067)
        for f in (law.force_factor, law.contact_force_factor, law.series_force_factor,
                  law.estimate_force_factor, law.force, law.angle, law.axial_shortening):
            assert f(0.0) == 0.0
            assert f(0) == 0.0
            np.testing.assert_array_equal(f(np.zeros(3)), np.zeros(3))


def test_eq19_residual_at_solution() -> None:
    """At the returned beta the quadratic Eq. (19)/delta* vanishes (to rounding)."""
    for c in C_STARS:
        law = law_for(c)
        d = np.linspace(0.01, 1.0, 50)
        sf = solve.shape_functions(law.angle(d))
        terms = np.abs([d**2 * sf["F1p"], c * d * sf["F2"] * sf["F2p"], sf["F2p"]])
        residual = d**2 * sf["F1p"] + c * d * sf["F2"] * sf["F2p"] + sf["F2p"]
        assert np.all(np.abs(residual) <= 1e-14 * terms.max(axis=0))


def test_quadratic_has_one_positive_root() -> None:
    """F1' < 0 < F2' on the physical range: the product of the roots of Eq. (19)/delta* is < 0."""
    sf = solve.shape_functions(np.linspace(1e-6, 1.25, 2000))
    assert np.all(sf["F1p"] < 0.0) and np.all(sf["F2p"] > 0.0)


# --------------------------------------------------------------------------------------
# Monotonicity
# --------------------------------------------------------------------------------------

DENSE = np.unique(np.concatenate([[0.0], np.logspace(-8, 0, 4000), np.linspace(0.0, 1.0, 20001)]))


@pytest.mark.parametrize("c_star", C_STARS)
def test_force_factor_monotone(c_star: float) -> None:
    q = law_for(c_star).force_factor(DENSE)
    assert np.all(np.diff(q) > 0.0)
    beta = law_for(c_star).angle(DENSE)
    assert np.all(np.diff(beta) > 0.0)


@pytest.mark.parametrize("c_star", C_STARS)
def test_force_factor_increases_with_end_stiffness(c_star: float) -> None:
    d = DENSE[1:]
    stiffer, softer = law_for(c_star + 1.0).force_factor(d), law_for(c_star).force_factor(d)
    # the C* term is O(delta*^3): at tiny delta* it is below rounding (a few ulp of noise)
    assert np.all(stiffer >= softer * (1.0 - 1e-15))
    assert np.all(stiffer[d >= 1e-3] > softer[d >= 1e-3])


@pytest.mark.parametrize("c_star", C_STARS)
@pytest.mark.parametrize("blade_ratio", [0.0, B_RATIO_EXP, 0.5, 0.9])
def test_contact_and_estimate_monotone(c_star: float, blade_ratio: float) -> None:
    law = law_for(c_star, blade_ratio)
    assert np.all(np.diff(law.contact_force_factor(DENSE)) > 0.0)
    assert np.all(np.diff(law.estimate_force_factor(DENSE)) > 0.0)


# --------------------------------------------------------------------------------------
# The estimate
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("c_star", C_STARS)
def test_estimate_follows_contact_then_volume(c_star: float) -> None:
    law = law_for(c_star, B_RATIO_EXP)
    lo, hi = ESTIMATE_WINDOW
    assert lo < 0.2 < hi and (lo + hi) / 2 == pytest.approx(0.2)
    small = DENSE[DENSE <= lo]
    large = DENSE[DENSE >= hi]
    np.testing.assert_array_equal(law.estimate_force_factor(small), law.contact_force_factor(small))
    np.testing.assert_array_equal(law.estimate_force_factor(large), law.force_factor(large))
    for d in (0.05, lo, 0.2, 0.25, hi, 0.7):  # scalar path = array path
        assert law.estimate_force_factor(d) == pytest.approx(
            float(law.estimate_force_factor(np.array([d]))[0]), rel=1e-15
        )


@pytest.mark.parametrize("c_star", C_STARS)
def test_estimate_continuous_and_smooth(c_star: float) -> None:
    law = law_for(c_star, B_RATIO_EXP)
    for edge in ESTIMATE_WINDOW:
        h = 1e-6
        left, mid, right = law.estimate_force_factor(np.array([edge - h, edge, edge + h]))
        assert abs(right - left) < 1e-4  # continuous (slopes are < 10)
        slope_l, slope_r = (mid - left) / h, (right - mid) / h
        assert slope_r == pytest.approx(slope_l, rel=1e-4, abs=1e-5)  # C^1
    x = np.linspace(0.0, 1.0, 100001)
    q = law.estimate_force_factor(x)
    assert np.max(np.abs(np.diff(q))) < 1e-3  # no jumps anywhere
    # inside the window it lies between the two solutions
    w = (x > 0.1) & (x < 0.3)
    qc, qv = law.contact_force_factor(x[w]), law.force_factor(x[w])
    assert np.all((q[w] >= np.minimum(qc, qv) - 1e-15) & (q[w] <= np.maximum(qc, qv) + 1e-15))


def test_curves_do_not_cross_at_observed_transition() -> None:
    """Why the estimate is a blend and not min(): at delta* = 0.2 the volume solution is
    3.5 times the contact one (C* = 0, experiment's blade)."""
    law = law_for(0.0, B_RATIO_EXP)
    assert law.force_factor(0.2) / law.contact_force_factor(0.2) > 3.0
    x = np.linspace(0.01, 1.0, 10000)
    crossing = x[np.argmax(law.contact_force_factor(x) > law.force_factor(x))]
    assert 0.6 < crossing < 0.8


# --------------------------------------------------------------------------------------
# Fixed ends, Eq. (21)
# --------------------------------------------------------------------------------------


def test_fixed_end_stiffness_formula() -> None:
    assert fixed_end_stiffness(2.0e9, 1e-3, 1.0e4, 2.0) == pytest.approx(8 * 2.0e9 * 1e-3 / (1.0e4 * 2.0), rel=1e-15)
    assert fixed_end_stiffness(1, 1, 8, 1) == 1.0


FIG4_PRESSURES = (4905.0, 6900.0, 8800.0, 11000.0)  # Pa, the experiment's pressures (Fig. 4)


def test_fixed_end_stiffness_for_experiment() -> None:
    """The paper: 'for which the pressures used have a value from 120 to 720'.

    E is not given in the paper. C* p = 8 E t / L is constant, so 120..720 is a 6:1
    pressure range; with E = 1 GPa (E t = 250 kN/m) the experiment's pressures
    (4905-11000 Pa, the only ones quoted) fall inside that range.
    """
    e = 1.0e9
    expected = {p: 8.0 * e * T_EXP / (p * L_EXP) for p in FIG4_PRESSURES}
    for p, c in expected.items():
        tube = Tube(R0_EXP, L_EXP, p)
        assert fixed_end_stiffness(e, T_EXP, p, L_EXP) == pytest.approx(c, rel=1e-15)
        law = PinchLaw.fixed_ends(tube, e, T_EXP, blade_width=B_RATIO_EXP * R0_EXP)
        assert law.end_stiffness == pytest.approx(c, rel=1e-15)
        assert law.blade_width == pytest.approx(B_RATIO_EXP * R0_EXP)
        assert 120.0 <= c <= 720.0
    assert expected[4905.0] == pytest.approx(295.47, abs=0.01)
    assert expected[11000.0] == pytest.approx(131.75, abs=0.01)
    # the quoted range corresponds to pressures p720 .. 6 p720
    p720 = 8.0 * e * T_EXP / (720.0 * L_EXP)
    assert fixed_end_stiffness(e, T_EXP, p720, L_EXP) == pytest.approx(720.0, rel=1e-14)
    assert fixed_end_stiffness(e, T_EXP, 6.0 * p720, L_EXP) == pytest.approx(120.0, rel=1e-14)


def test_fixed_ends_force_much_larger() -> None:
    """'a large increase in the end force for the larger indentation magnitudes'."""
    tube = Tube(R0_EXP, L_EXP, 6900.0)
    free = PinchLaw(tube)
    fixed = PinchLaw.fixed_ends(tube, 1.0e9, T_EXP)
    assert fixed.force(0.8 * R0_EXP) > 3.0 * free.force(0.8 * R0_EXP)


@pytest.mark.parametrize("arg", ["modulus", "thickness", "pressure", "length"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "x", None])
def test_fixed_end_stiffness_bad_input(arg: str, bad: object) -> None:
    kwargs = {"modulus": 1e9, "thickness": 1e-3, "pressure": 1e4, "length": 1.0}
    kwargs[arg] = bad
    with pytest.raises(ValueError, match=arg):
        fixed_end_stiffness(**kwargs)  # type: ignore[arg-type]


def test_fixed_ends_bad_input(tube: Tube) -> None:
    with pytest.raises(ValueError, match="modulus"):
        PinchLaw.fixed_ends(tube, -1.0, T_EXP)
    with pytest.raises(ValueError, match="thickness"):
        PinchLaw.fixed_ends(tube, 1e9, 0.0)
    with pytest.raises(ValueError, match="blade_width"):
        PinchLaw.fixed_ends(tube, 1e9, T_EXP, blade_width=-1e-3)
    with pytest.raises(ValueError, match="tube"):
        PinchLaw.fixed_ends("tube", 1e9, T_EXP)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------
# SI scaling
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("pressure", [1.0, 4905.0, 6900.0, 8800.0, 11000.0, 2.5e5])
@pytest.mark.parametrize("c_star", [0.0, 120.0])
def test_force_is_factor_times_pressure_force(pressure: float, c_star: float) -> None:
    tube = Tube(R0_EXP, L_EXP, pressure)
    law = PinchLaw(tube, c_star)
    d = np.array([0.0, 1e-5, 0.003, 0.012, 0.029, R0_EXP])
    q = law.force(d)
    np.testing.assert_array_equal(q, law.force_factor(d / R0_EXP) * tube.pressure_force)
    for x in d:
        assert law.force(float(x)) == law.force_factor(float(x) / R0_EXP) * tube.pressure_force
    assert tube.pressure_force == pressure * math.pi * R0_EXP**2


def test_factors_independent_of_dimensions() -> None:
    d = np.linspace(0.0, 1.0, 11)
    a = PinchLaw(Tube(0.03, 1.38, 5000.0), 120.0).force_factor(d)
    b = PinchLaw(Tube(2.0, 7.0, 1.0e5), 120.0).force_factor(d)
    np.testing.assert_array_equal(a, b)
    la, lb = PinchLaw(Tube(0.03, 1.38, 5000.0), 1.0), PinchLaw(Tube(2.0, 7.0, 1.0e5), 1.0)
    np.testing.assert_allclose(la.angle(d * 0.03), lb.angle(d * 2.0), rtol=1e-15, atol=0)
    np.testing.assert_allclose(la.axial_shortening(d * 0.03) / 0.03, lb.axial_shortening(d * 2.0) / 2.0,
                               rtol=1e-14, atol=0)


def test_axial_shortening_eq14() -> None:
    """Delta = r_t (beta - sin beta), r_t = delta / (1 - cos beta), Eqs. (13)-(14)."""
    law = PinchLaw(Tube(0.03, 1.38, 5000.0), 1.0)
    for delta in (0.003, 0.015, 0.03):
        beta = law.angle(delta)
        r_t = delta / (1.0 - math.cos(beta))
        assert law.axial_shortening(delta) == pytest.approx(r_t * (beta - math.sin(beta)), rel=1e-13)


# --------------------------------------------------------------------------------------
# Shapes and dtypes
# --------------------------------------------------------------------------------------

RATIO_METHODS = ("force_factor", "contact_force_factor", "series_force_factor", "estimate_force_factor")
LENGTH_METHODS = ("force", "angle", "axial_shortening")


def _call(law: PinchLaw, name: str, x: object) -> object:
    return getattr(law, name)(x)


@pytest.mark.parametrize("name", RATIO_METHODS + LENGTH_METHODS)
def test_scalar_in_float_out(name: str) -> None:
    law = PinchLaw(Tube(1.0, 10.0, 1.0), 1.0, 0.067)  # R0 = 1: ratio = length
    for x in (0.5, 1, 0, np.float64(0.5), np.float32(0.5), np.int64(1), np.int32(0)):
        out = _call(law, name, x)
        assert type(out) is float
    assert _call(law, name, np.float32(0.5)) == _call(law, name, float(np.float32(0.5)))


@pytest.mark.parametrize("name", RATIO_METHODS + LENGTH_METHODS)
def test_array_in_array_out(name: str) -> None:
    law = PinchLaw(Tube(1.0, 10.0, 1.0), 1.0, 0.067)
    cases = [
        np.array(0.25),
        np.array([], dtype=float),
        np.zeros((0, 3)),
        np.array([[0.0, 0.1, 0.2], [0.5, 0.9, 1.0]]),
        np.array([0, 1]),
        np.array([0.25, 0.75], dtype=np.float32),
        [0.1, 0.2],
        (0.3,),
    ]
    for x in cases:
        out = _call(law, name, x)
        assert isinstance(out, np.ndarray)
        assert out.dtype == np.float64
        assert out.shape == np.shape(x)
    grid = np.array([[0.0, 0.1, 0.2], [0.5, 0.9, 1.0]])
    out = _call(law, name, grid)
    expect = [[_call(law, name, float(v)) for v in row] for row in grid]
    np.testing.assert_allclose(out, expect, rtol=1e-15, atol=0)  # ulp-level
    zero_d = _call(law, name, np.array(0.25))
    assert zero_d.ndim == 0 and float(zero_d) == _call(law, name, 0.25)  # type: ignore[union-attr]


def test_input_array_not_modified() -> None:
    law = law_for(1.0)
    x = np.array([0.0, 0.5, 1.0])
    x_copy = x.copy()
    law.force_factor(x)
    law.estimate_force_factor(x)
    np.testing.assert_array_equal(x, x_copy)


# --------------------------------------------------------------------------------------
# Bad inputs
# --------------------------------------------------------------------------------------

BAD_RATIOS = [-1e-300, -0.1, math.nextafter(1.0, 2.0), 1.5, math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("name", RATIO_METHODS)
@pytest.mark.parametrize("bad", BAD_RATIOS)
def test_ratio_out_of_domain(name: str, bad: float) -> None:
    law = law_for(1.0)
    with pytest.raises(ValueError, match=r"delta_ratio.*\[0, 1\.0\]") as exc:
        _call(law, name, bad)
    assert repr(bad) in str(exc.value)
    with pytest.raises(ValueError, match=r"delta_ratio.*\[0, 1\.0\].*index \(1,\)"):
        _call(law, name, np.array([0.5, bad, 0.2]))
    with pytest.raises(ValueError, match="delta_ratio"):
        _call(law, name, np.array(bad))


@pytest.mark.parametrize("name", LENGTH_METHODS)
@pytest.mark.parametrize("bad", [-1e-9, 0.0300001, 1.0, math.nan, math.inf])
def test_length_out_of_domain(name: str, bad: float) -> None:
    law = PinchLaw(Tube(0.03, 1.38, 5000.0))
    with pytest.raises(ValueError, match=r"delta.*\[0, 0\.03\] m") as exc:
        _call(law, name, bad)
    assert repr(bad) in str(exc.value)
    with pytest.raises(ValueError, match=r"index \(0, 1\)"):
        _call(law, name, np.array([[0.01, bad]]))


@pytest.mark.parametrize("name", RATIO_METHODS + LENGTH_METHODS)
@pytest.mark.parametrize("bad", ["0.5", None, True, False, 0.5 + 0j, [0.1, "a"], np.array([True]), object()])
def test_non_numeric_input(name: str, bad: object) -> None:
    law = law_for(1.0)
    with pytest.raises(ValueError, match="delta"):
        _call(law, name, bad)


@pytest.mark.parametrize("bad", [-1.0, -1e-300, math.nan, math.inf, "1", None, True, 1j])
def test_bad_end_stiffness(bad: object) -> None:
    with pytest.raises(ValueError, match="end_stiffness") as exc:
        PinchLaw(Tube(0.03, 1.38, 5000.0), end_stiffness=bad)  # type: ignore[arg-type]
    assert ">= 0" in str(exc.value)


@pytest.mark.parametrize("bad", [-1e-3, math.nan, -math.inf, math.inf, "w", None, False])
def test_bad_blade_width(bad: object) -> None:
    with pytest.raises(ValueError, match="blade_width"):
        PinchLaw(Tube(0.03, 1.38, 5000.0), blade_width=bad)  # type: ignore[arg-type]


def test_bad_tube() -> None:
    with pytest.raises(ValueError, match="tube"):
        PinchLaw(0.03)  # type: ignore[arg-type]


def test_constructor_normalises_and_is_frozen() -> None:
    law = PinchLaw(Tube(0.03, 1.38, 5000.0), end_stiffness=np.int64(3), blade_width=0)
    assert type(law.end_stiffness) is float and law.end_stiffness == 3.0
    assert type(law.blade_width) is float and law.blade_width == 0.0
    with pytest.raises(AttributeError):
        law.end_stiffness = 2.0  # type: ignore[misc]


# --------------------------------------------------------------------------------------
# Property tests
# --------------------------------------------------------------------------------------

C_STAR_ANY = st.floats(0.0, 1e8) | st.sampled_from(C_STARS)


@settings(max_examples=300, deadline=None)
@given(c_star=C_STAR_ANY, d=st.floats(0.0, 1.0), blade=st.floats(0.0, 1.0))
def test_finite_on_domain(c_star: float, d: float, blade: float) -> None:
    law = law_for(c_star, blade)
    for name in RATIO_METHODS:
        q = _call(law, name, d)
        assert isinstance(q, float) and math.isfinite(q) and q >= 0.0
    beta = law.angle(d)
    assert 0.0 <= beta <= BETA_AT_ONE[0.0] + 1e-15
    if d > 0.0:
        assert law.force_factor(d) > 0.0 and beta > 0.0


@settings(max_examples=200, deadline=None)
@given(
    c_star=C_STAR_ANY,
    d=st.one_of(
        st.floats(max_value=0.0, exclude_max=True),
        st.floats(min_value=1.0, exclude_min=True),
        st.just(math.nan),
    ),
)
def test_value_error_outside_domain(c_star: float, d: float) -> None:
    law = law_for(c_star)
    for name in RATIO_METHODS:
        with pytest.raises(ValueError, match="delta_ratio"):
            _call(law, name, d)


@settings(max_examples=100, deadline=None)
@given(
    c_star=C_STAR_ANY,
    x=hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=6),
                 elements=st.floats(0.0, 1.0)),
)
def test_array_path_equals_scalar_path(c_star: float, x: np.ndarray) -> None:
    law = law_for(c_star)
    q = law.force_factor(x)
    assert q.shape == x.shape and np.all(np.isfinite(q))
    expect = np.array([law.force_factor(float(v)) for v in x.ravel()]).reshape(x.shape)
    np.testing.assert_allclose(q, expect, rtol=1e-15, atol=0)  # ulp-level


@settings(max_examples=200, deadline=None)
@given(c_star=C_STAR_ANY, a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0))
def test_monotone_pairs(c_star: float, a: float, b: float) -> None:
    lo, hi = min(a, b), max(a, b)
    law = law_for(c_star)
    if lo < hi:
        assert law.force_factor(lo) <= law.force_factor(hi)
        assert law.angle(lo) <= law.angle(hi)


def test_extreme_values_stay_finite() -> None:
    """Subnormal displacements and huge end stiffness: no overflow, no warnings."""
    for c in (0.0, 1.0, 1e12, 1e300):
        law = law_for(c)
        x = np.array([5e-324, 1e-300, 1e-100, 1e-20, 1.0])
        q = law.force_factor(x)
        assert np.all(np.isfinite(q)) and np.all(q > 0.0)
        assert all(math.isfinite(law.force_factor(float(v))) for v in x)
    assert law_for(0.0).force_factor(1e-300) == pytest.approx(SERIES_SLOPE * 1e-300, rel=1e-14)
