"""Sanity tests of the mpmath kink reference itself (tests/reference/kink.py).

These check the reference against what docs/theory.md says comes out, against
closed forms, and against itself (a second derivative method, a second precision and
subdivision), so that the reference table can be trusted to test the fast code.
"""
from __future__ import annotations

import math

import pytest
from mpmath import mp, mpf

from support import rel_error

try:
    from reference import kink as ref
except ImportError:  # tests/ is a package
    from tests.reference import kink as ref

LAM = 46  # L/R0 of the experiment (L = 1.38 m, R0 = 30 mm)


@pytest.fixture(autouse=True)
def _mp_precision():
    with mp.workdps(ref.DPS):
        yield


rel = rel_error


# ------------------------------------------------------------ "What comes out"
@pytest.mark.parametrize("partition", ref.PARTITIONS)
def test_collapse_moment_and_slope_at_zero(partition):
    """M*(0+) = 2 (Stein-Hedgepeth 2 M_w) with slope -2, Q*(0+) = 1/2 (docs/theory.md §4)."""
    m8 = ref.moment_factor(mpf("1e-8"), partition, LAM)
    m6 = ref.moment_factor(mpf("1e-6"), partition, LAM)
    assert abs(m8 - 2) < 3e-8
    slope = (m6 - m8) / (mpf("1e-6") - mpf("1e-8"))
    assert abs(slope + 2) < 1e-5, slope
    assert abs(ref.force_factor(mpf("1e-8"), partition, LAM) - mpf(1) / 2) < 1e-6


@pytest.mark.parametrize("partition", ref.PARTITIONS)
def test_values_at_half_radian_from_the_notes(partition):
    """M*(0.5) = 1.305145579886, Q*(0.5) = 0.05304380078767 (L/R0 = 46), docs/theory.md §4.

    Checked to 12 significant digits, +- 1 unit in the 12th: the reference gives
    M* = 1.3051455798909..., Q* = 0.0530438007877366...  The 13th digits quoted in the
    notes are not consistent with each other: M*/(2 Q*) from the two quoted values is
    12.30252697304, while d delta/dphi of Eq. (1)/(49) at 0.5 is 12.30252697307
    (2.5e-12 relative), so the quoted values carry noise of order 1e-12."""
    m = ref.moment_factor(mpf(0.5), partition, LAM)
    q = ref.force_factor(mpf(0.5), partition, LAM)
    assert abs(m - mpf("1.305145579886")) < 1e-11, m
    assert abs(q - mpf("0.05304380078767")) < 1e-13, q


def test_straight_partition_drop_at_one():
    """Straight M* about 1.607 just below phi = 1, about 0.83 just above (docs/theory.md §5)."""
    below = ref.kink_values(mpf(1) - mpf("1e-6"), "straight", LAM)
    at = ref.kink_values(mpf(1), "straight", LAM)  # phi <= 1 is case (a)
    above = ref.kink_values(mpf(1) + mpf("1e-9"), "straight", LAM)
    assert (below["case"], at["case"], above["case"]) == ("a", "a", "b")
    assert abs(at["m_star"] - mpf("1.607")) < 1e-3
    assert abs(at["m_star"] - below["m_star"]) < 1e-5
    assert abs(above["m_star"] - mpf("0.83")) < 0.01
    # "the sudden drop in the end force", Sec. 5
    assert above["q_star"] < 0.55 * at["q_star"]


def test_wrinkled_partition_continues_smoothly_at_one():
    below = ref.moment_factor(mpf(1) - mpf("1e-6"), "wrinkled", LAM)
    above = ref.moment_factor(mpf(1) + mpf("1e-6"), "wrinkled", LAM)
    assert abs(above - below) < 1e-5


def test_wrinkled_moment_at_half_pi():
    """A z-folded tube lying flat: (c) reaches M* of about 2.80 at pi/2 (docs/theory.md §5)."""
    m = ref.moment_factor(mpf(math.pi / 2), "wrinkled", LAM)
    assert abs(m - mpf("2.80")) < 0.01


def test_volume_continuous_at_one():
    """The three cases coincide at phi = 1 (the partition just touches), so V_half is
    continuous there for every partition."""
    va = ref.half_volume(mpf(1), "a", LAM)
    assert rel(ref.half_volume(mpf(1), "b", LAM), va) < 1e-40
    assert rel(ref.half_volume(mpf(1), "c", LAM), va) < 1e-40
    for partition in ref.PARTITIONS:
        v_above = ref.half_volume(mpf(1) + mpf("1e-12"), partition, LAM)
        assert abs(v_above - va) < 1e-11


def test_crossover_angle():
    """V_b = V_c at phi near 1.205; (b) keeps more volume before, (c) after (notes)."""
    c = ref.crossover_angle()
    assert 1.2 < c < 1.21
    assert rel(ref.half_volume(c, "b", LAM), ref.half_volume(c, "c", LAM)) < 1e-40
    d = mpf("1e-4")
    assert ref.half_volume(c - d, "b", LAM) > ref.half_volume(c - d, "c", LAM)
    assert ref.half_volume(c + d, "b", LAM) < ref.half_volume(c + d, "c", LAM)
    # case_of compares the two volumes itself, without knowing the crossover
    assert ref.case_of(c - d, "minimum-energy") == "b"
    assert ref.case_of(c + d, "minimum-energy") == "c"
    assert ref.case_of(mpf(1), "minimum-energy") == "a"


# ---------------------------------------------------------------- closed forms
@pytest.mark.parametrize("phi", ["0.3", "0.9"])
def test_end_displacement_case_a_is_eq1(phi):
    """In case (a), Eq. (49) reduces to Eq. (1): delta = L/2 (1 - cos phi) + 2 R0 phi cos phi."""
    phi = mpf(phi)
    eq1 = mpf(LAM) / 2 * (1 - mp.cos(phi)) + 2 * phi * mp.cos(phi)
    assert rel(ref.end_displacement(phi, "a", LAM), eq1) < 1e-45
    d_eq1 = mpf(LAM) / 2 * mp.sin(phi) + 2 * mp.cos(phi) - 2 * phi * mp.sin(phi)
    assert rel(ref.end_displacement_derivative(phi, "a", LAM), d_eq1) < 1e-40


@pytest.mark.parametrize("phi", ["0.99", "1.1", "1.4", "1.5707"])
def test_case_b_geometry(phi):
    """Eqs. (47)-(48): the top generator starts on y = 0 and the straight partition ends
    at the origin, x0 = r_b beta (docs/theory.md §2); beta' matches a numerical derivative."""
    phi = mpf(phi)
    beta, rb, x0 = ref.geometry(phi, "b")
    assert abs(mp.sin(beta) / beta - mp.sin(phi)) < 1e-45  # Eq. (47)
    sy0 = rb * (mp.sin(phi) - mp.sin(phi - beta))  # Eq. (46) at t = 0
    assert abs(sy0 - 2 * mp.sin(phi)) < 1e-40 * rb  # top generator at S(0) + 2 (cos, -sin)
    assert rel(x0, rb * beta) < 1e-35
    num = mp.diff(lambda p: ref.geometry(p, "b")[0], phi)
    assert rel(ref.dbeta_dphi(phi, beta), num) < 1e-30


@pytest.mark.parametrize("lam", [7, 46, 1000])
def test_straight_domain_end(lam):
    e = ref.straight_domain_end(lam)
    beta, rb, _ = ref.geometry(e, "b")
    assert 1 < e < mp.pi / 2
    assert rel(rb * beta, mpf(lam) / 2) < 1e-30
    assert ref.straight_domain_end(3) == mpf(3) / 4  # case (a) limit 2 phi = lam/2


def test_moment_does_not_depend_on_length():
    """lam only enters V through the straight part pi lam/2, so M* is independent of it."""
    for partition, phi in (("straight", "1.3"), ("wrinkled", "0.7")):
        m1 = ref.moment_factor(mpf(phi), partition, 7)
        m2 = ref.moment_factor(mpf(phi), partition, 1000)
        assert rel(m1, m2) < 1e-40


def test_integrand_against_simplified_form():
    """|C'.n| A(H) = pi |C' x (P - S)| (1 - H/4), since A(H) = pi H (1 - H/4)."""
    for case, phi in (("a", "0.8"), ("b", "1.2"), ("c", "1.3")):
        phi = mpf(phi)
        beta, rb, x0 = ref.geometry(phi, case)
        for t in (beta / 7, beta / 2, beta * 6 / 7):
            P = lambda u: (max(2 * (1 - u), 0) if case == "c" else x0 - rb * u)  # noqa: E731
            S = lambda u: (rb * (mp.cos(phi - beta) - mp.cos(phi - u)),  # noqa: E731
                           rb * (mp.sin(phi - u) - mp.sin(phi - beta)))  # Eqs. (45)-(46)
            cpx = mp.diff(lambda u: (P(u) + S(u)[0]) / 2, t)  # C'(t), numerically
            cpy = mp.diff(lambda u: S(u)[1] / 2, t)
            dx, dy = P(t) - S(t)[0], -S(t)[1]
            H = mp.sqrt(dx**2 + dy**2)
            simple = mp.pi * abs(cpx * dy - cpy * dx) * (1 - H / 4)
            assert rel(ref.integrand(t, phi, beta, rb, x0, case), simple) < 1e-40


# ------------------------------------------------- the reference against itself
@pytest.mark.parametrize("case,phi", [("a", "0.5"), ("b", "1.3"), ("c", "1.3"), ("b", "1.5")])
def test_leibniz_derivative_against_finite_difference(case, phi):
    """dV/dphi by the Leibniz rule vs a central difference of V (h = 1e-15, dps 50):
    the difference has truncation error ~1e-30 and rounding error ~1e-35."""
    leib = ref.half_volume_derivative(mpf(phi), case, LAM)
    fd = ref.half_volume_derivative_fd(mpf(phi), case, LAM, h=mpf("1e-15"), dps=50)
    assert rel(leib, fd) < 1e-25


def _check_precision_and_subdivision(case, phi, monkeypatch):
    base_v = ref.half_volume(mpf(phi), case, LAM)
    base_d = ref.half_volume_derivative(mpf(phi), case, LAM)
    monkeypatch.setattr(ref, "DPS", 60)
    monkeypatch.setattr(ref, "GRADING_RATIO", 3)
    monkeypatch.setattr(ref, "MAXDEGREE", 12)
    with mp.workdps(60):
        v = ref.half_volume(mpf(phi), case, LAM)
        d = ref.half_volume_derivative(mpf(phi), case, LAM)
    assert rel(base_v, v) < 1e-40
    assert rel(base_d, d) < 1e-35


@pytest.mark.parametrize("case,phi", [("a", 1 - 1e-3), ("c", 1 + 1e-3), ("b", 1 + 1e-9)])
def test_precision_and_subdivision_independence(case, phi, monkeypatch):
    """Near phi = 1: the result must not change with working precision (50 -> 60
    digits), subdivision ratio (2 -> 3) or tanh-sinh degree (10 -> 12); observed
    agreement ~1e-50."""
    _check_precision_and_subdivision(case, phi, monkeypatch)


@pytest.mark.slow
@pytest.mark.parametrize("case,phi", [("a", 1 - 1e-12), ("a", 1 - 1e-6), ("a", 1.0),
                                      ("c", 1 + 1e-12), ("c", 1 + 1e-6), ("b", 1 + 1e-12),
                                      ("b", 1.52), ("c", math.pi / 2), ("a", 1e-8)])
def test_precision_and_subdivision_independence_slow(case, phi, monkeypatch):
    _check_precision_and_subdivision(case, phi, monkeypatch)


@pytest.mark.slow
@pytest.mark.parametrize("case,phi,h,dps", [("a", 1 - 1e-6, "1e-20", 70), ("c", 1 + 1e-6, "1e-20", 70),
                                            ("b", 1 + 1e-6, "1e-20", 70), ("a", 1 - 1e-12, "1e-26", 80),
                                            ("c", 1 + 1e-12, "1e-26", 80), ("b", 1 + 1e-12, "1e-26", 80)])
def test_leibniz_derivative_against_finite_difference_near_one(case, phi, h, dps):
    """Near phi = 1 the finite-difference step must be far below |1 - phi| (truncation
    ~ (h/|1-phi|)^2), so the check needs a tiny step and a high precision."""
    leib = ref.half_volume_derivative(mpf(phi), case, LAM)
    fd = ref.half_volume_derivative_fd(mpf(phi), case, LAM, h=mpf(h), dps=dps)
    assert rel(leib, fd) < 1e-25


@pytest.mark.slow
def test_left_derivative_at_one():
    """At phi = 1 exactly (case a) the Leibniz derivative is the left derivative:
    one-sided difference with h = 1e-30 at 90 digits."""
    leib = ref.half_volume_derivative(mpf(1), "a", LAM)
    with mp.workdps(90):
        h = mpf("1e-30")
        fd = (ref.half_volume_case(mpf(1), "a", LAM) - ref.half_volume_case(1 - h, "a", LAM)) / h
    assert rel(leib, fd) < 1e-25
