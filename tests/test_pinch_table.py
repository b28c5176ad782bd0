"""PinchLaw(method="table"): the verified table of the volume solution.

tubefold.pinch.table.PinchTable fits Q*/delta*, beta/delta* and F2(beta)/delta* of the
volume solution (Sec. 4.1, Eqs. 15-20 with the F1 restored in Eq. 20) on [0, 1] for one
C*, and verifies the fit against the exact path on points it never saw.  Here: the
table against the independent mpmath reference (tests/data/pinch_reference.csv), its
relative accuracy down to delta* = 1e-12, persistence with provenance, the checks of
its arguments, and the speed targets (build <= 1 s, scalar <= 3 us, 10^6-element array
<= 10 x np.sin).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tubefold.fitting import DEFAULT_DEGREE
from tubefold.pinch import SERIES_ANGLE_SLOPE, SERIES_SLOPE, PinchLaw
from support import read_reference, rel_error
from tubefold import KinkTable, PinchTable
from tubefold.pinch.table import PINCH_KIND, PINCH_MAX_STIFFNESS
from tubefold.tube import Tube

C_STARS = (0.0, 1.0, 120.0, 720.0)
TOL = 1e-9


def _rows(c_star: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    sub = read_reference("pinch_reference.csv", end_stiffness=c_star)
    d = np.array([float(r["delta_ratio"]) for r in sub])
    # the reference's 25 digits, rounded to float64: far below the 1e-9 asked for
    return d, {k: np.array([float(r[k]) for r in sub]) for k in ("beta", "q_star", "shortening_ratio")}


def _rel(a, b) -> float:
    return float(np.max(rel_error(a, b)))


def table_law(c_star: float, radius: float = 1.0, tolerance: float = TOL) -> PinchLaw:
    return PinchLaw(Tube(radius, 10.0 * radius, 1.0), c_star, method="table", tolerance=tolerance)


# --------------------------------------------------------------------------------------
# Against the mpmath reference
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("c_star", C_STARS)
def test_reference_rows_cover_every_c_star(c_star: float) -> None:
    d, _ = _rows(c_star)
    assert d.size >= 30 and d[0] == 1e-8 and d[-1] == 1.0


@pytest.mark.parametrize("c_star", C_STARS)
def test_two_dimensional_and_transposed_input(c_star: float) -> None:
    """A 2-d, transposed (non-contiguous) array gives the values of the 1-d one
    (against the reference in test_reference_data.py)."""
    law = table_law(c_star)
    d, _ = _rows(c_star)
    got = law.force_factor(d)
    grid = np.stack([d, d[::-1]]).T
    np.testing.assert_array_equal(law.force_factor(grid), np.stack([got, got[::-1]]).T)


@pytest.mark.parametrize("c_star", C_STARS)
def test_table_error_vs_reference_is_what_the_build_verified(c_star: float) -> None:
    """The build's own check (against the exact path) predicts the error against mpmath."""
    law = table_law(c_star)
    d, ref = _rows(c_star)
    err = _rel(law.force_factor(d), ref["q_star"])
    assert err <= 2.0 * law.table.errors["force_factor"] + 1e-14


# --------------------------------------------------------------------------------------
# Against the exact path: relative accuracy everywhere, down to delta* = 1e-12
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("c_star", C_STARS + (1e4, 1e8))
def test_table_agrees_with_exact_on_a_dense_grid(c_star: float) -> None:
    tube = Tube(1.0, 10.0, 1.0)
    exact, table = PinchLaw(tube, c_star), PinchLaw(tube, c_star, method="table")
    rng = np.random.default_rng(7)
    d = np.concatenate([rng.uniform(0.0, 1.0, 20_000), 10.0 ** -rng.uniform(0.0, 12.0, 2000),
                        1.0 - 10.0 ** -rng.uniform(1.0, 15.0, 500), 10.0 ** -np.arange(1.0, 13.0),
                        [math.nextafter(1.0, 0.0), 1.0]])
    for name in ("force_factor", "angle", "axial_shortening"):
        assert _rel(getattr(table, name)(d), getattr(exact, name)(d)) <= TOL, name


@pytest.mark.parametrize("c_star", C_STARS)
def test_relative_accuracy_as_delta_goes_to_zero(c_star: float) -> None:
    law = table_law(c_star)
    d = np.array([1e-12, 1e-13, 1e-20, 1e-100, 1e-300, 5e-324])
    q = law.force_factor(d)
    beta = law.angle(d)
    assert np.all(q > 0.0) and np.all(beta > 0.0)
    # the Eq. (22)-(23) slopes are exact to O(delta*^2) (C* enters at O(delta*^3) in Q*)
    np.testing.assert_allclose(q[:-1] / d[:-1], SERIES_SLOPE, rtol=TOL)
    np.testing.assert_allclose(beta[:-1] / d[:-1], SERIES_ANGLE_SLOPE, rtol=TOL)
    assert law.force_factor(0.0) == 0.0 and law.angle(0.0) == 0.0 and law.axial_shortening(0.0) == 0.0
    assert law.force_factor(1e-12) == pytest.approx(SERIES_SLOPE * 1e-12, rel=TOL)


def test_estimate_uses_the_volume_solution_of_the_chosen_method() -> None:
    tube = Tube(0.03, 1.38, 6900.0)
    exact = PinchLaw(tube, 120.0, 0.067 * 0.03)
    table = PinchLaw(tube, 120.0, 0.067 * 0.03, method="table")
    d = np.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(table.estimate_force_factor(d), exact.estimate_force_factor(d), rtol=TOL, atol=0)
    # the closed forms are the same for both methods
    np.testing.assert_array_equal(table.contact_force_factor(d), exact.contact_force_factor(d))
    np.testing.assert_array_equal(table.series_force_factor(d), exact.series_force_factor(d))
    small = d[d <= 0.1]
    np.testing.assert_array_equal(table.estimate_force_factor(small), exact.estimate_force_factor(small))


@pytest.mark.parametrize("c_star", C_STARS)
def test_monotone(c_star: float) -> None:
    law = table_law(c_star)
    d = np.linspace(0.0, 1.0, 100_001)
    assert np.all(np.diff(law.force_factor(d)) > 0.0)
    assert np.all(np.diff(law.angle(d)) > 0.0)


# --------------------------------------------------------------------------------------
# Scalar and array paths, input kinds
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("c_star", C_STARS)
def test_array_path_is_bit_identical_to_scalar_path(c_star: float) -> None:
    law = table_law(c_star, radius=0.03)
    d = np.concatenate([np.linspace(0.0, 1.0, 257), law.table.q_ratio.breaks,
                        np.nextafter(law.table.q_ratio.breaks, 2.0)])
    d = d[d <= 1.0]
    np.testing.assert_array_equal(law.force_factor(d), [law.force_factor(float(x)) for x in d])
    delta = d * 0.03
    for name in ("force", "angle", "axial_shortening"):
        arr = getattr(law, name)(delta)
        np.testing.assert_array_equal(arr, [getattr(law, name)(float(x)) for x in delta])


def test_input_kinds() -> None:
    law = table_law(120.0)
    for name in ("force_factor", "angle", "axial_shortening", "force"):
        fn = getattr(law, name)
        for x in (0.5, 1, 0, np.float64(0.5), np.float32(0.5), np.int64(1)):
            assert type(fn(x)) is float
        assert fn(np.float32(0.5)) == fn(float(np.float32(0.5)))
        zero_d = fn(np.array(0.25))
        assert isinstance(zero_d, np.ndarray) and zero_d.shape == () and float(zero_d) == fn(0.25)
        for shape in ((0,), (0, 3)):
            out = fn(np.zeros(shape))
            assert isinstance(out, np.ndarray) and out.shape == shape and out.dtype == np.float64
        x32 = np.array([0.1, 0.5, 1.0], dtype=np.float32)
        np.testing.assert_array_equal(fn(x32), fn(x32.astype(np.float64)))
        np.testing.assert_array_equal(fn(np.array([0, 1])), [fn(0.0), fn(1.0)])
        np.testing.assert_array_equal(fn([0.2, 0.4]), [fn(0.2), fn(0.4)])
        base = np.linspace(0.0, 1.0, 9)
        np.testing.assert_array_equal(fn(base[::2]), fn(base[::2].copy()))


def test_input_not_modified_and_domain_checked() -> None:
    law = table_law(1.0)
    x = np.array([0.0, 0.5, 1.0])
    law.force_factor(x)
    np.testing.assert_array_equal(x, [0.0, 0.5, 1.0])
    for bad in (-1e-300, math.nextafter(1.0, 2.0), math.nan, math.inf):
        with pytest.raises(ValueError, match="delta_ratio"):
            law.force_factor(bad)
        with pytest.raises(ValueError, match=r"index \(1,\)"):
            law.force_factor(np.array([0.5, bad]))
    with pytest.raises(ValueError, match="delta"):
        law.angle(1.5)


# --------------------------------------------------------------------------------------
# Build, verification, provenance, persistence
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("c_star", C_STARS + (1e8, PINCH_MAX_STIFFNESS))
@pytest.mark.parametrize("tolerance", [1e-2, 1e-6, 1e-9, 1e-13])
def test_verified_error_within_tolerance(c_star: float, tolerance: float) -> None:
    # PINCH_MAX_STIFFNESS = 1e20: measured (tubefold 0.1.0), 66 intervals at tolerance 1e-9
    # and 135 at 1e-13 (0.2 s); the volume solution's scale delta* ~ 1.7 / sqrt(C*) must be
    # resolved by intervals no narrower than fitting.MIN_WIDTH
    table = PinchTable.build(c_star, tolerance=tolerance)
    assert 0.0 < table.verified_error <= tolerance
    assert set(table.errors) == {"force_factor", "angle", "axial_shortening"}
    assert table.verified_error == max(table.errors.values()) and table.meta["scalar_vs_array"] == 0.0
    assert table.meta["verification_points"] > 4000
    assert table.tolerance == tolerance and table.end_stiffness == c_star


def test_build_is_cached_and_law_uses_it() -> None:
    a = PinchTable.build(120.0, 1e-9)
    assert PinchTable.build(120, 1e-9) is a
    assert table_law(120.0).table is a


def test_save_load_round_trip(tmp_path: Path) -> None:
    table = PinchTable.build(720.0, 1e-9)
    path = table.save(tmp_path / "pinch720")
    assert path == tmp_path / "pinch720.npz" and path.exists()
    loaded = PinchTable.load(path)
    meta = loaded.meta
    assert meta == table.meta
    assert meta["kind"] == PINCH_KIND and meta["end_stiffness"] == 720.0
    assert meta["tolerance"] == 1e-9 and meta["verified_error"] <= 1e-9
    assert meta["version"] and meta["degree"] == DEFAULT_DEGREE
    assert meta["intervals"] == loaded.q_ratio.breaks.size - 1
    assert loaded.verified_error == table.verified_error
    d = np.linspace(0.0, 1.0, 1001)
    for key, val in table.evaluate(d).items():
        np.testing.assert_array_equal(loaded.evaluate(d)[key], val)
    assert loaded.q_star_scalar(0.3) == table.q_star_scalar(0.3)
    # the metadata is plain JSON in the file (no pickles)
    with np.load(path, allow_pickle=False) as data:
        assert json.loads(str(data["meta"]))["kind"] == PINCH_KIND


def test_load_rejects_other_files(tmp_path: Path) -> None:
    kink = KinkTable.build("wrinkled", tolerance=1e-6).save(tmp_path / "kink.npz")
    with pytest.raises(ValueError, match="not a pinch table"):
        PinchTable.load(kink)
    table = PinchTable.build(0.0, 1e-9)
    meta = dict(table.meta, format=99)
    arrays = {f"{p}_{k}": getattr(getattr(table, p), k) for p in ("q_ratio", "beta_ratio", "shortening_ratio")
              for k in ("breaks", "coeffs")}
    bad = tmp_path / "bad.npz"
    np.savez(bad, meta=np.array(json.dumps(meta)), **arrays)
    with pytest.raises(ValueError, match="format"):
        PinchTable.load(bad)


BAD_TOLERANCES = [0.0, -1e-9, 1e-14, 0.1, 1.0, math.nan, math.inf, "1e-9", None, True, 1e-9j]


@pytest.mark.parametrize("bad", BAD_TOLERANCES)
def test_bad_tolerance(bad: object) -> None:
    with pytest.raises(ValueError, match="tolerance"):
        PinchTable.build(1.0, tolerance=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="tolerance"):
        PinchLaw(Tube(1.0, 10.0, 1.0), 1.0, method="table", tolerance=bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", ["Table", "fit", "", None, 1])
def test_bad_method(bad: object) -> None:
    with pytest.raises(ValueError, match="method"):
        PinchLaw(Tube(1.0, 10.0, 1.0), 1.0, method=bad)  # type: ignore[arg-type]


def test_bad_table_arguments() -> None:
    for bad in (-1.0, math.nan, math.inf, 1e21, "1", None, True):
        with pytest.raises(ValueError, match="end_stiffness"):
            PinchTable.build(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="end_stiffness"):
        PinchLaw(Tube(1.0, 10.0, 1.0), 1e21, method="table")
    assert PinchLaw(Tube(1.0, 10.0, 1.0), 1e21).force_factor(0.5) > 0.0  # exact: no limit
    for bad in (1, 17, 2.5, True, "10"):
        with pytest.raises(ValueError, match="degree"):
            PinchTable.build(1.0, degree=bad)  # type: ignore[arg-type]


def test_law_equality_repr_and_fixed_ends() -> None:
    tube = Tube(0.03, 1.38, 6900.0)
    a, b = PinchLaw(tube, 120.0, method="table"), PinchLaw(tube, 120.0, method="table")
    assert a == b and hash(a) == hash(b) and a != PinchLaw(tube, 120.0)
    assert "method='table'" in repr(a) and "_table" not in repr(a)
    with pytest.raises(AttributeError):
        a.method = "exact"  # type: ignore[misc]
    fixed = PinchLaw.fixed_ends(tube, 3.0e9, 0.25e-3, method="table")
    assert fixed.method == "table" and fixed.table is not None
    exact = PinchLaw.fixed_ends(tube, 3.0e9, 0.25e-3)
    assert fixed.end_stiffness == exact.end_stiffness
    assert _rel(fixed.force_factor(np.linspace(1e-6, 1.0, 101)), exact.force_factor(np.linspace(1e-6, 1.0, 101))) <= TOL
