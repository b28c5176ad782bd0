"""Numerical stress tests of KinkLaw and PinchLaw.

Edges of every domain, both evaluation methods, every partition, extreme tubes and
pressures, and every kind of input.  Each result must be finite, come without a
warning (pytest runs with filterwarnings=error), and be RIGHT: against the mpmath
reference tables (tests/data/kink_reference.csv, pinch_reference.csv) where they have
a row, against an independent mpmath evaluation (tests/reference/) at a few extreme
points, and otherwise against what must hold:

* continuity: a quantity at phi and at nextafter(phi) agrees to 1e-12 away from the
  regime boundaries (phi = 1, the crossover angle), and the one-sided values at the
  boundaries agree with their neighbours on the same side;
* limits: M*(phi -> 0) = 2 - 2 phi + O(phi^2), Q*(0) = 1/2 (docs/theory.md §4); for the
  pinch Q* ~ (4/3) sqrt(6/5) delta*, beta ~ sqrt(6/5) delta* (Eqs. 22-23);
* the table agrees with the exact path to its tolerance at every stress point;
* SI scaling is exact to rounding, and the dimensionless results do not depend on
  p and R0 at fixed L/R0.

Output conventions checked here (as documented in KinkLaw and PinchLaw): a Python or
numpy scalar gives a Python float; anything else (lists, 0-d, n-d and empty arrays)
gives a float64 ndarray of the input's shape (a 0-d array gives a 0-d ndarray).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
from mpmath import mp, mpf

from support import read_reference, rel_error
from tubefold import KinkLaw, Tube, crossover_angle
from tubefold.kink import geometry
from tubefold.pinch import SERIES_ANGLE_SLOPE, SERIES_SLOPE, PinchLaw

try:
    from reference import kink as kref
except ImportError:  # tests/ is a package
    from tests.reference import kink as kref

PARTITIONS = ("straight", "wrinkled", "minimum-energy")
METHODS = ("exact", "table")
TOL = 1e-9  # the tables' default tolerance
RTOL_REF = 1e-10  # exact path vs the mpmath tables (tests/test_kink_accuracy.py)
CONT = 1e-12  # continuity between neighbouring floats
HALF_PI = math.pi / 2.0
PHI_X = crossover_angle()
KINK_QUANTITIES = ("moment_factor", "force_factor", "end_displacement", "volume", "stiffness",
                   "moment", "force")
DIMENSIONLESS = ("moment_factor", "force_factor", "end_displacement", "volume")  # R0 = 1
PINCH_C = (0.0, 1.0, 120.0, 720.0)


def up(x: float, n: int = 1) -> float:
    for _ in range(n):
        x = math.nextafter(x, math.inf)
    return x


def down(x: float, n: int = 1) -> float:
    for _ in range(n):
        x = math.nextafter(x, -math.inf)
    return x


rel = rel_error


KINK_REF = {(r["partition"], float(r["lam"]), float(r["phi"])): r for r in read_reference("kink_reference.csv")}
PINCH_REF = {(float(r["end_stiffness"]), float(r["delta_ratio"])): r
             for r in read_reference("pinch_reference.csv")}
KINK_COLUMNS = {"m_star": "moment_factor", "q_star": "force_factor", "delta": "end_displacement",
                "half_volume": "volume"}


@lru_cache(maxsize=None)
def kink(partition: str, lam: float = 46.0, method: str = "exact", phi_max: float | None = None) -> KinkLaw:
    return KinkLaw(Tube(1.0, lam, 1.0), partition, method=method, phi_max=phi_max)


@lru_cache(maxsize=None)
def pinch(c_star: float, method: str = "exact") -> PinchLaw:
    return PinchLaw(Tube(1.0, 10.0, 1.0), c_star, method=method)


def all_quantities(law: KinkLaw, phi) -> dict[str, np.ndarray]:
    return {q: getattr(law, q)(phi) for q in KINK_QUANTITIES}


def check_kink_points(law: KinkLaw, phi: np.ndarray, lam: float) -> dict[str, np.ndarray]:
    """Every quantity at the angles ``phi``: finite, the physical signs, scalar path ==
    array path, the reference rows where they exist, and (table) the exact path to
    the tolerance.  Returns the array results."""
    out = all_quantities(law, phi)
    for q, v in out.items():
        assert v.shape == phi.shape and v.dtype == np.float64, q
        assert np.all(np.isfinite(v)), (q, phi[~np.isfinite(v)])
    assert np.all(out["moment_factor"] > 0.0) and np.all(out["force_factor"] > 0.0)
    assert np.all(out["end_displacement"] >= 0.0) and np.all(out["volume"] > 0.0)
    for q in ("moment_factor", "force_factor", "end_displacement", "stiffness"):
        scalar = np.array([getattr(law, q)(float(x)) for x in phi])
        np.testing.assert_allclose(scalar, out[q], rtol=1e-15, atol=0, err_msg=q)
    tol = RTOL_REF if law.method == "exact" else TOL
    for i, x in enumerate(phi):
        row = KINK_REF.get((law.partition, lam, float(x)))
        if row is not None:
            for column, q in KINK_COLUMNS.items():
                assert rel(out[q][i], float(row[column])) <= tol, (q, float(x))
    if law.method == "table":
        exact = KinkLaw(law.tube, law.partition, phi_max=law.phi_max)
        ex = all_quantities(exact, phi)
        for q in ("moment_factor", "force_factor", "end_displacement", "volume", "moment", "force"):
            assert np.max(rel(out[q], ex[q]), initial=0.0) <= TOL, q
        # the stiffness is checked as the table's own verification does
        dm = np.abs(out["stiffness"] - ex["stiffness"]) / np.maximum(np.abs(ex["stiffness"]), 1.0)
        assert np.max(dm, initial=0.0) <= TOL
    return out


# ======================================================================================
# KinkLaw: the edges of the angle domain
# ======================================================================================

SMALL = np.array([0.0, 5e-324, 1e-300, 1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("partition", PARTITIONS)
@pytest.mark.parametrize("lam", [46.0, 1e5])
def test_near_zero(partition: str, method: str, lam: float) -> None:
    law = kink(partition, lam, method)
    out = check_kink_points(law, SMALL, lam)
    m = out["moment_factor"]
    # M*(phi) = 2 - 2 phi + O(phi^2): the collapse moment and its slope (docs/theory.md §4)
    extra = 1e-15 if method == "exact" else 2 * TOL
    assert np.all(np.abs(m - (2.0 - 2.0 * SMALL)) <= 2.0 * SMALL**2 + extra)
    q0 = law.force_factor(0.0)
    assert abs(q0 - 0.5) <= (1e-15 if method == "exact" else TOL)  # Q*(0) = 1/2
    assert law.end_displacement(0.0) == 0.0
    assert law.volume(0.0) == pytest.approx(math.pi * lam / 2.0, rel=1e-15)  # the straight tube
    # continuity at the smallest angles: neighbours agree
    x = SMALL[SMALL > 0.0]
    nxt = np.nextafter(x, np.inf)
    for q in ("moment_factor", "force_factor", "volume"):
        assert np.max(rel(getattr(law, q)(nxt), getattr(law, q)(x))) <= CONT, q


ONE_BELOW = [1.0 - 10.0**-k for k in (6, 7, 8, 9, 10, 11, 12)] + [down(1.0, 2), down(1.0), 1.0]
ONE_ABOVE = [up(1.0), up(1.0, 2)] + [1.0 + 10.0**-k for k in (12, 11, 10, 9, 8, 7, 6)]


def one_sided(partition: str, method: str, below_pts, above_pts, quantities):
    """The law at angles approaching a regime boundary from below and from above (L/R0 =
    46); the boundary belongs to the lower regime and agrees with its neighbours below,
    the next float above agrees with its neighbours above."""
    law = kink(partition, 46.0, method)
    below = check_kink_points(law, np.array(below_pts), 46.0)
    above = check_kink_points(law, np.array(above_pts), 46.0)
    for q in quantities:
        assert np.max(rel(below[q][-3:], below[q][-1])) <= CONT, q
        assert np.max(rel(above[q][:2], above[q][0])) <= CONT, q
    return below, above


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("partition", PARTITIONS)
def test_near_one(partition: str, method: str) -> None:
    quantities = ("moment_factor", "force_factor", "end_displacement", "volume")
    below, above = one_sided(partition, method, ONE_BELOW, ONE_ABOVE, quantities)
    for q in quantities:
        # the same side further out (|phi - 1| <= 1e-12), to the slope's reach
        assert rel(below[q][6], below[q][-1]) <= 1e-10 and rel(above[q][2], above[q][0]) <= 1e-10, q
    m1, m1p = below["moment_factor"][-1], above["moment_factor"][0]
    assert m1 == pytest.approx(1.607243197345737, rel=1e-12)  # case (a) at 1 (reference table)
    if partition == "wrinkled":
        assert rel(m1p, m1) <= 1e-12  # (c) continues (a) smoothly (docs/theory.md §5)
    else:  # (b): the drop from ~1.607 to ~0.83 (docs/theory.md §5)
        assert m1p == pytest.approx(0.8276064113250141, rel=1e-12)
    # volume and end displacement are continuous across phi = 1 in every partition
    assert rel(above["volume"][0], below["volume"][-1]) <= CONT
    assert rel(above["end_displacement"][0], below["end_displacement"][-1]) <= CONT


# the reference table's rows around its crossover (which is 15 ulp above ours, see
# test_crossover_is_where_the_volumes_meet) come first and last
_X_ROWS = sorted({k[2] for k in KINK_REF if abs(k[2] - PHI_X) < 2e-4})
X_BELOW = [x for x in _X_ROWS if x < PHI_X] + [PHI_X - 1e-4, PHI_X - 1e-9, PHI_X - 1e-12, down(PHI_X, 2),
                                               down(PHI_X), PHI_X]
X_ABOVE = [up(PHI_X), up(PHI_X, 2), PHI_X + 1e-12, PHI_X + 1e-9, PHI_X + 1e-4] + [x for x in _X_ROWS
                                                                                 if x > PHI_X]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("partition", PARTITIONS)
def test_around_the_crossover(partition: str, method: str) -> None:
    below, above = one_sided(partition, method, X_BELOW, X_ABOVE, ("moment_factor", "force_factor", "volume"))
    if partition == "minimum-energy":
        straight, wrinkled = kink("straight", 46.0, method), kink("wrinkled", 46.0, method)
        # phi_x itself belongs to (b), the next float to (c)
        assert rel(below["moment_factor"][-1], straight.moment_factor(PHI_X)) <= CONT
        assert rel(above["moment_factor"][0], wrinkled.moment_factor(up(PHI_X))) <= CONT
        # the potential energy -pV is continuous where the partition switches ...
        assert rel(above["volume"][0], below["volume"][-1]) <= CONT
        # ... and the moment jumps (b keeps a steeper volume loss)
        assert below["moment_factor"][-1] > 1.2 * above["moment_factor"][0]
    else:  # nothing happens at phi_x in the pure partitions
        assert rel(above["moment_factor"][0], below["moment_factor"][-1]) <= CONT


def test_crossover_is_where_the_volumes_meet() -> None:
    """crossover_angle() = 1.2052621624180369 is 15 ulp (2.7e-15 relative) below the
    mpmath value 1.2052621624180402 (tests/data/kink_constants.csv); in between, the
    two partitions' volumes agree to rounding, so which one "keeps more" is decided
    by rounding there: the jump of M* is placed to 3e-15 rad."""
    (row,) = read_reference("kink_constants.csv", name="crossover_angle")
    ref = float(row["value"])
    assert rel(PHI_X, ref) <= 5e-15
    straight, wrinkled = kink("straight"), kink("wrinkled")
    for x in (PHI_X, ref, up(PHI_X), (PHI_X + ref) / 2.0):
        assert rel(straight.volume(x), wrinkled.volume(x)) <= 1e-15
    below, above = PHI_X - 1e-6, PHI_X + 1e-6
    assert straight.volume(below) > wrinkled.volume(below) and straight.volume(above) < wrinkled.volume(above)


HALF_PI_POINTS = [HALF_PI - 1e-4, HALF_PI - 1e-6, HALF_PI - 1e-8, HALF_PI - 1e-12, down(HALF_PI, 2),
                  down(HALF_PI), HALF_PI]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("partition", ["wrinkled", "minimum-energy"])
@pytest.mark.parametrize("lam", [46.0, 1e5])
def test_near_half_pi(partition: str, method: str, lam: float) -> None:
    law = kink(partition, lam, method)
    assert law.phi_max == HALF_PI
    out = check_kink_points(law, np.array(HALF_PI_POINTS), lam)
    for q in ("moment_factor", "force_factor", "end_displacement", "volume", "stiffness"):
        assert np.max(rel(out[q][-3:], out[q][-1])) <= CONT, q
    assert out["moment_factor"][-1] == pytest.approx(2.804568511456017, rel=TOL)  # z-fold, (c)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("lam", [46.0, 1e3, 1e5])
def test_end_of_the_straight_domain(method: str, lam: float) -> None:
    law = kink("straight", lam, method)
    end = law.phi_max
    assert end == geometry.straight_domain_end(lam)
    pts = np.array(sorted({end - 10.0**-k for k in range(1, 13)} | {down(end, 2), down(end), end}))
    out = check_kink_points(law, pts, lam)
    # M* and its slope grow towards the end (r_b -> infinity as phi -> pi/2)
    assert np.all(np.diff(out["moment_factor"]) > 0.0) and np.all(out["stiffness"][-8:] > 0.0)
    # neighbours agree: to 1e-12 plus what the slope explains (at L/R0 = 1e5,
    # d ln M*/dphi = 1.5e5 at the end, i.e. 3e-11 per ulp of phi)
    log_slope = np.abs(out["stiffness"] / out["moment"])
    for q in ("moment_factor", "force_factor", "end_displacement", "volume"):
        allowed = CONT + 4.0 * log_slope[-1] * (pts[-1] - pts[-3])
        assert np.max(rel(out[q][-3:], out[q][-1])) <= allowed, q
    if lam == 1e5:
        assert HALF_PI - end < 5e-5
        r_b = float(geometry.straight_geometry(np.array([end]))[1][0])
        assert r_b > 1e8
        # the end is the last float at which the kink region r_b beta fits in L/(2 R0)
        assert geometry.straight_kink_length(end) <= lam / 2.0 < geometry.straight_kink_length(up(end))


def _mp_kink(phi: float, partition: str, lam: float) -> dict[str, float]:
    with mp.workdps(kref.DPS):
        v = kref.kink_values(mpf(phi), partition, mpf(lam))
        return {c: float(v[c]) for c in KINK_COLUMNS}


@pytest.mark.parametrize("method", METHODS)
def test_end_of_the_straight_domain_against_mpmath(method: str) -> None:
    """L/R0 = 1e5, phi_max = straight_domain_end(1e5) = pi/2 - 2.1e-5, r_b ~ 1.3e9:
    the exact path against an independent mpmath evaluation (tests/reference/kink.py,
    0.2 s a point)."""
    law = kink("straight", 1e5, method)
    tol = 1e-13 if method == "exact" else TOL  # measured: 3.4e-15
    for phi in (law.phi_max, down(law.phi_max)):
        want = _mp_kink(phi, "straight", 1e5)
        for column, q in KINK_COLUMNS.items():
            assert rel(getattr(law, q)(phi), want[column]) <= tol, (q, phi)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("partition", PARTITIONS)
def test_continuity_away_from_boundaries(partition: str, method: str) -> None:
    law = kink(partition, 46.0, method)
    phi = np.linspace(1e-3, law.phi_max, 241)
    phi = phi[(np.abs(phi - 1.0) > 1e-6) & (np.abs(phi - PHI_X) > 1e-6)]
    nxt = np.nextafter(phi, -np.inf)  # the neighbour below (phi_max is in the set)
    for q in ("moment_factor", "force_factor", "end_displacement", "volume", "stiffness"):
        assert np.max(rel(getattr(law, q)(nxt), getattr(law, q)(phi))) <= CONT, q
    if method == "table":
        # at the table's break points: M*, delta, V are continuous (M* is the
        # integral of the fitted slope, h = phi g of a fit through the shared end
        # points); h', hence Q*, only to the tolerance
        b = law.table.moment.breaks
        b = b[(b > 0.0) & (b < law.phi_max) & (b != 1.0) & (b != PHI_X)]
        for q, tol in (("moment_factor", CONT), ("end_displacement", CONT), ("volume", CONT),
                       ("force_factor", TOL)):
            assert np.max(rel(getattr(law, q)(np.nextafter(b, np.inf)), getattr(law, q)(b)), initial=0.0) <= tol, q


# ======================================================================================
# KinkLaw: slenderness from the shortest tube the kink fits in up to L/R0 = 1e5
# ======================================================================================


@pytest.mark.parametrize("partition,phi_max", [("wrinkled", None), ("minimum-energy", None),
                                               ("straight", 1.3), ("wrinkled", 0.7), ("minimum-energy", 1.4)])
def test_shortest_tube(partition: str, phi_max: float | None) -> None:
    top = HALF_PI if phi_max is None else phi_max
    need = KinkLaw.required_slenderness(partition, top)
    assert need == geometry.min_slenderness(partition, top, PHI_X)
    pts = np.array([0.0, 0.5, 1.0, up(1.0), PHI_X, up(PHI_X), 1.3, top - 1e-6, top - 1e-10, down(top), top])
    pts = np.unique(pts[pts <= top])
    for method in METHODS:
        law = kink(partition, need, method, phi_max)
        assert law.phi_max == top
        # finite, positive, and (table) equal to the exact path to the tolerance
        check_kink_points(law, pts, need)
    with pytest.raises(ValueError, match=r"L/R0 = .*needs L/R0 >="):
        KinkLaw(Tube(1.0, down(need), 1.0), partition, phi_max=phi_max)
    with pytest.raises(ValueError, match=r"L/R0"):
        KinkLaw(Tube(1.0, down(need), 1.0), partition, method="table", phi_max=phi_max)


@pytest.mark.parametrize("method", METHODS)
def test_shortest_tube_pole_of_the_force_against_mpmath(method: str) -> None:
    """At L/R0 = 2 pi (the shortest tube for the wrinkled kink up to pi/2) the kink
    region reaches the tube end at pi/2: d delta/dphi -> 0 and Q* has a pole.  Q* must
    stay right (not inf, not negative, no warning) up to the last float.  This found
    a defect (fixed in KinkLaw._slope): the plain sum (L/2R0) sin phi + h' cancelled
    (exact path: 14 % error at nextafter(pi/2, 0), division by zero at pi/2; table: a
    negative Q*)."""
    lam = 4.0 * HALF_PI
    law = KinkLaw(Tube(1.0, lam, 1.0), "wrinkled", method=method)
    tol = 1e-13 if method == "exact" else 1e-12  # measured: 4e-16 and 3e-15
    for phi in (HALF_PI - 1e-8, down(HALF_PI), HALF_PI):
        with mp.workdps(kref.DPS):
            p, lm = mpf(phi), mpf(lam)
            slope = lm / 2 * mp.sin(p) + 2 * (mp.cos(p) - p * mp.sin(p))  # Eq. (1) / (49), case (c)
            want = float(kref.moment_factor(p, "wrinkled", lm) / (2 * slope))
        got = law.force_factor(phi)
        assert got > 0.0 and math.isfinite(got) and rel(got, want) <= tol, phi
    assert law.force_factor(HALF_PI) > 1e16


STRAIGHT_SHORT = [1e-3, 1.0, 4.0, up(4.0), 4.0 + 1e-9, 4.0001, 4.1, 5.0, 7.0, 4.0 * HALF_PI]


@pytest.mark.parametrize("lam", STRAIGHT_SHORT)
def test_short_straight_tubes(lam: float) -> None:
    """The straight partition's default domain [0, straight_domain_end(L/R0)] for short
    tubes: inside case (a) for L/R0 <= 4, just past phi = 1 for L/R0 slightly above 4.
    Defect found and fixed (tubefold.kink.table.table_extent): method="table" raised
    RuntimeError for 4 < L/R0 < ~4.1 (a case-(b) regime too narrow to fit)."""
    exact = KinkLaw(Tube(1.0, lam, 1.0), "straight")
    table = KinkLaw(Tube(1.0, lam, 1.0), "straight", method="table")
    assert table.phi_max == exact.phi_max == geometry.straight_domain_end(lam)
    end = exact.phi_max
    phi = np.unique(np.concatenate([np.linspace(0.0, end, 101), [down(end), end],
                                    [x for x in (1.0, up(1.0)) if x <= end]]))
    check_kink_points(table, phi, lam)
    ex = check_kink_points(exact, phi, lam)
    assert np.all(np.diff(ex["end_displacement"]) >= 0.0)


@pytest.mark.parametrize("partition", PARTITIONS)
def test_long_tube(partition: str) -> None:
    lam = 1e5
    for method in METHODS:
        law = kink(partition, lam, method)
        phi = np.linspace(0.0, law.phi_max, 201)
        out = check_kink_points(law, phi, lam)
        assert np.all(np.diff(out["end_displacement"]) > 0.0)
        assert np.all(np.diff(out["volume"]) < 0.0)  # the volume only decreases (M > 0)


# ======================================================================================
# KinkLaw: SI scaling
# ======================================================================================

PRESSURES = (1.0, 1e3, 6900.0, 1e7)
RADII = (1e-3, 0.03, 10.0)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("partition", PARTITIONS)
def test_si_scaling_is_exact(partition: str, method: str) -> None:
    lam = 46.0
    base = kink(partition, lam, method)
    phi = np.array([0.0, 1e-12, 0.3, 1.0, up(1.0), 1.2, PHI_X, up(PHI_X), 1.5, base.phi_max])
    dimless = {q: getattr(base, q)(phi) for q in DIMENSIONLESS}  # R0 = 1, p = 1
    dimless["stiffness"] = base.stiffness(phi) / (math.pi / 2.0)  # dM*/dphi (M_w = pi/2 here)
    for p in PRESSURES:
        for r0 in RADII:
            tube = Tube(r0, lam * r0, p)
            assert tube.slenderness == lam
            law = KinkLaw(tube, partition, method=method)
            m_w = p * math.pi * r0**3 / 2.0
            f_w = p * math.pi * r0**2
            m = law.moment_factor(phi)
            np.testing.assert_array_equal(m, dimless["moment_factor"])  # independent of p, R0
            np.testing.assert_array_equal(law.force_factor(phi), dimless["force_factor"])
            np.testing.assert_allclose(law.moment(phi), m * m_w, rtol=1e-15, atol=0)
            np.testing.assert_allclose(law.force(phi), dimless["force_factor"] * f_w, rtol=2e-15, atol=0)
            np.testing.assert_allclose(law.stiffness(phi), dimless["stiffness"] * m_w, rtol=1e-15, atol=0)
            np.testing.assert_allclose(law.end_displacement(phi), dimless["end_displacement"] * r0,
                                       rtol=1e-15, atol=0)
            np.testing.assert_allclose(law.volume(phi), dimless["volume"] * r0**3, rtol=1e-15, atol=0)
            for x in (0.3, 1.2):
                assert rel(law.moment(x), law.moment_factor(x) * m_w) <= 1e-15


# ======================================================================================
# Input kinds (KinkLaw and PinchLaw)
# ======================================================================================


def _kink_fns(method: str, partition: str):
    law = kink(partition, 46.0, method)
    return [getattr(law, q) for q in KINK_QUANTITIES], (0.0, 1.0, law.phi_max)


def _pinch_fns(method: str, partition: None = None):
    law = PinchLaw(Tube(1.0, 10.0, 1.0), 120.0, 0.067, method=method)  # R0 = 1: delta = delta*
    names = ("force_factor", "force", "angle", "axial_shortening", "contact_force_factor",
             "series_force_factor", "estimate_force_factor")
    return [getattr(law, n) for n in names], (0.0, 0.5, 1.0)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("which", [("kink", p) for p in PARTITIONS] + [("pinch", None)], ids=str)
def test_input_kinds(which: tuple, method: str) -> None:
    fns, (lo, mid, hi) = (_kink_fns if which[0] == "kink" else _pinch_fns)(method, which[1])
    grid = np.linspace(lo, hi, 12)
    for fn in fns:
        name = getattr(fn, "__name__", "")
        ref = fn(grid)
        assert isinstance(ref, np.ndarray) and ref.dtype == np.float64 and np.all(np.isfinite(ref)), name
        # Python ints, numpy scalars -> float
        for x in (0, 1, np.int64(1), np.int32(0), np.float32(mid), np.float64(mid), mid):
            out = fn(x)
            assert type(out) is float and math.isfinite(out), (name, x)
            assert out == fn(float(x)), (name, x)
        # float32 arrays: float64 results, equal to float64 input of the same values
        g32 = grid.astype(np.float32)
        g32 = g32[g32.astype(np.float64) <= hi]  # float32(pi/2) > pi/2
        out32 = fn(g32)
        assert out32.dtype == np.float64
        np.testing.assert_array_equal(out32, fn(g32.astype(np.float64)), err_msg=name)
        # integer arrays
        np.testing.assert_array_equal(fn(np.array([0, 1])), fn(np.array([0.0, 1.0])), err_msg=name)
        # non-contiguous views and a transposed 2-d array: same values, same shape
        view = grid[::2]
        assert not view.flags.c_contiguous
        np.testing.assert_array_equal(fn(view), ref[::2], err_msg=name)
        two = grid.reshape(3, 4).T
        out2 = fn(two)
        assert out2.shape == (4, 3)
        np.testing.assert_array_equal(out2, ref.reshape(3, 4).T, err_msg=name)
        # 0-d arrays -> 0-d float64 ndarray, the value of the scalar call
        zero_d = fn(np.array(mid))
        assert isinstance(zero_d, np.ndarray) and zero_d.shape == () and zero_d.dtype == np.float64, name
        assert float(zero_d) == fn(mid)
        assert fn(np.array(1)).shape == ()
        # empty arrays keep their shape
        for shape in ((0,), (0, 3)):
            empty = fn(np.zeros(shape))
            assert isinstance(empty, np.ndarray) and empty.shape == shape and empty.dtype == np.float64, name
        # lists and tuples
        np.testing.assert_array_equal(fn(list(grid[:3])), ref[:3], err_msg=name)
        np.testing.assert_array_equal(fn(tuple(grid[:3])), ref[:3], err_msg=name)
        # the input is not modified
        copy = grid.copy()
        fn(grid)
        np.testing.assert_array_equal(grid, copy)


@pytest.mark.parametrize("method", METHODS)
def test_kink_evaluate_input_kinds(method: str) -> None:
    law = kink("straight", 46.0, method)
    names = ("moment", "force", "end_displacement", "volume", "stiffness")
    for x, shape in ((np.zeros((0, 3)), (0, 3)), (np.array(0.5), ()), (np.linspace(0, 1.5, 6)[::2], (3,))):
        out = law.evaluate(x, names)
        for n in names:
            assert isinstance(out[n], np.ndarray) and out[n].shape == shape
            np.testing.assert_array_equal(out[n], getattr(law, n)(x))
    out = law.evaluate(0.5, names)
    assert all(type(v) is float for v in out.values())


# ======================================================================================
# PinchLaw
# ======================================================================================

D_SMALL = np.array([0.0, 5e-324, 1e-300, 1e-100, 1e-12, 1e-10, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4])
D_ONE = np.array([1.0 - 10.0**-k for k in (6, 7, 8, 9, 10, 11, 12)] + [down(1.0, 2), down(1.0), 1.0])


def check_pinch_points(law: PinchLaw, d: np.ndarray) -> dict[str, np.ndarray]:
    """Q*, beta, Delta at delta* = d (R0 = 1): finite, >= 0, scalar == array, the
    reference rows, and (table) the exact path to the tolerance."""
    out = {q: getattr(law, q)(d) for q in ("force_factor", "angle", "axial_shortening", "force")}
    for q, v in out.items():
        assert v.shape == d.shape and v.dtype == np.float64 and np.all(np.isfinite(v)), q
        assert np.all(v >= 0.0) and np.all(v[d > 0.0] > 0.0) if q != "axial_shortening" else np.all(v >= 0.0), q
        scalar = np.array([getattr(law, q)(float(x)) for x in d])
        np.testing.assert_allclose(scalar, v, rtol=1e-15, atol=0, err_msg=q)
    tol = 1e-14 if law.method == "exact" else TOL
    for i, x in enumerate(d):
        row = PINCH_REF.get((law.end_stiffness, float(x)))
        if row is not None:
            assert rel(out["force_factor"][i], float(row["q_star"])) <= tol
            assert rel(out["angle"][i], float(row["beta"])) <= tol
            assert rel(out["axial_shortening"][i], float(row["shortening_ratio"])) <= tol
    if law.method == "table":
        exact = pinch(law.end_stiffness)
        pos = d > 0.0
        for q in out:
            ex = getattr(exact, q)(d)
            assert np.max(rel(out[q][pos], ex[pos]), initial=0.0) <= TOL, q
            np.testing.assert_array_equal(out[q][~pos], ex[~pos])
    return out


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("c_star", PINCH_C + (1e8,))
def test_pinch_near_zero(c_star: float, method: str) -> None:
    law = pinch(c_star, method)
    out = check_pinch_points(law, D_SMALL)
    assert out["force_factor"][0] == 0.0 and out["angle"][0] == 0.0 and out["axial_shortening"][0] == 0.0
    tiny = (D_SMALL >= 1e-300) & (D_SMALL <= 1e-12)  # normal numbers: Q* keeps full precision
    slack = 1e-14 if method == "exact" else TOL
    # Eqs. (22)-(23): beta/delta* -> sqrt(6/5), Q*/delta* -> (4/3) sqrt(6/5); the
    # corrections are O(delta*^2) (C* enters Q* at O(delta*^3) and beta at O(C* delta*^2))
    assert np.max(rel(out["force_factor"][tiny] / D_SMALL[tiny], SERIES_SLOPE)) <= slack
    assert np.max(rel(out["angle"][tiny] / D_SMALL[tiny], SERIES_ANGLE_SLOPE)) <= slack
    x = D_SMALL[D_SMALL >= 1e-300]  # (subnormal neighbours differ by their whole size)
    for q in ("force_factor", "angle"):
        assert np.max(rel(getattr(law, q)(np.nextafter(x, np.inf)), getattr(law, q)(x))) <= CONT, q


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("c_star", PINCH_C + (1e8,))
def test_pinch_near_one(c_star: float, method: str) -> None:
    law = pinch(c_star, method)
    out = check_pinch_points(law, D_ONE)
    for q in ("force_factor", "angle", "axial_shortening"):
        # nondecreasing up to full pinch (to rounding: the last points are 1 ulp apart)
        assert np.all(np.diff(out[q]) >= -4e-16 * out[q][1:]), q
        assert np.max(rel(out[q][-3:], out[q][-1])) <= CONT, q
        assert rel(out[q][-4], out[q][-1]) <= 1e-11, q  # 1 - 1e-12
    assert out["angle"][-1] <= 1.2018178 + 1e-7  # beta(1) is largest for C* = 0


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("c_star", PINCH_C)
def test_pinch_continuity_and_monotonicity(c_star: float, method: str) -> None:
    law = pinch(c_star, method)
    d = np.linspace(1e-6, 1.0, 2001)
    q = law.force_factor(d)
    assert np.all(np.diff(q) > 0.0) and np.all(np.diff(law.angle(d)) > 0.0)
    nxt = np.nextafter(d[:-1], np.inf)
    assert np.max(rel(law.force_factor(nxt), q[:-1])) <= CONT
    check_pinch_points(law, d[::40])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("c_star", [0.0, 720.0])
def test_pinch_si_scaling_is_exact(c_star: float, method: str) -> None:
    base = pinch(c_star, method)
    d = np.array([0.0, 1e-12, 1e-4, 0.2, 0.5, down(1.0), 1.0])
    q, beta, short = base.force_factor(d), base.angle(d), base.axial_shortening(d)
    for p in (1.0, 1e3, 6900.0, 1e7):
        for r0 in RADII:
            law = PinchLaw(Tube(r0, 46.0 * r0, p), c_star, 0.067 * r0, method=method)
            np.testing.assert_array_equal(law.force_factor(d), q)  # independent of p and R0
            np.testing.assert_allclose(law.force(d * r0), q * (p * math.pi * r0**2), rtol=1e-15, atol=0)
            np.testing.assert_allclose(law.angle(d * r0), beta, rtol=1e-15, atol=0)
            np.testing.assert_allclose(law.axial_shortening(d * r0) / r0, short, rtol=2e-15, atol=0)
            for x in (0.2, 1.0):
                assert law.force(x * r0) == law.force_factor(x) * law.tube.pressure_force or \
                    rel(law.force(x * r0), law.force_factor(x) * p * math.pi * r0**2) <= 1e-15


@pytest.mark.parametrize("method", METHODS)
def test_pinch_extreme_end_stiffness(method: str) -> None:
    """C* up to the table's limit (1e20): finite, positive, and the table right."""
    for c in (1e4, 1e12, 1e20):
        law = PinchLaw(Tube(1.0, 10.0, 1.0), c, method=method)
        d = np.concatenate([D_SMALL, np.linspace(0.0, 1.0, 51)[1:], D_ONE])
        if method == "table":
            check_pinch_points(law, d)
        else:
            assert np.all(np.isfinite(law.force_factor(d))) and np.all(law.force_factor(d[d > 0]) > 0)
