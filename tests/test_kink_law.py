"""KinkLaw behaviour: limits, the drop at phi = 1, the crossover, Lukasiewicz-Glockner,
bad input, shapes and dtypes, properties, the table path.  Values against the mpmath
reference are in test_kink_accuracy.py."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tubefold import (
    PARTITIONS,
    KinkLaw,
    Tube,
    crossover_angle,
    end_displacement_factor,
    lukasiewicz_glockner_force_factor,
    lukasiewicz_glockner_moment_factor,
    moment_factor_from_force,
)
from tubefold.kink import geometry
from tubefold import KinkTable
from tubefold.fitting import DEFAULT_DEGREE

UNIT = Tube(radius=1.0, length=46.0, pressure=1.0)  # the experiment's L/R0, dimensionless
EXPERIMENT = Tube(radius=0.03, length=1.38, pressure=6900.0)


@pytest.fixture(scope="module", params=PARTITIONS)
def law(request):
    return KinkLaw(UNIT, request.param)


# -- limits ---------------------------------------------------------------------------
def test_collapse_moment_limit_and_slope(law):
    """M* -> 2 (Stein-Hedgepeth collapse moment 2 M_w) with slope -2 as phi -> 0+."""
    assert law.moment_factor(0.0) == pytest.approx(2.0, abs=1e-14)
    for phi in (1e-8, 1e-6, 1e-4):
        slope = (law.moment_factor(phi) - 2.0) / phi
        assert slope == pytest.approx(-2.0, abs=3.0 * phi)
    assert law.stiffness(0.0) / UNIT.wrinkling_moment == pytest.approx(-2.0, rel=1e-12)


def test_force_limit(law):
    """Q* -> 1/2 as phi -> 0+ (d delta/dphi -> 2 R0), as for Lukasiewicz-Glockner."""
    assert law.force_factor(0.0) == pytest.approx(0.5, rel=1e-14)
    assert law.force_factor(1e-9) == pytest.approx(0.5, rel=1e-7)


def test_paper_values_at_half_radian(law):
    # the 12-digit values quoted when the project started (the mpmath reference agrees to 5e-12 and 7e-14)
    assert law.moment_factor(0.5) == pytest.approx(1.305145579886, abs=1e-11)
    assert law.force_factor(0.5) == pytest.approx(0.05304380078767, abs=1e-13)


def test_case_a_displacement_is_eq_1(law):
    phi = np.linspace(0.0, 1.0, 11)
    assert np.allclose(2 * law.end_displacement(phi) / UNIT.length,
                       end_displacement_factor(phi, UNIT.slenderness), rtol=1e-14, atol=0)


# -- the drop at phi = 1 and the crossover -------------------------------------------
def test_straight_partition_drop_at_contact():
    law = KinkLaw(UNIT, "straight")
    below, above = law.moment_factor(1.0), law.moment_factor(1.0 + 1e-12)
    assert below == pytest.approx(1.607, abs=1e-3)
    assert above == pytest.approx(0.83, abs=5e-3)
    assert law.force_factor(1.0) > 1.9 * law.force_factor(1.0 + 1e-12)


def test_wrinkled_partition_continuous_at_contact():
    law = KinkLaw(UNIT, "wrinkled")
    assert law.moment_factor(1.0 + 1e-12) == pytest.approx(law.moment_factor(1.0), rel=1e-11)


def test_volume_continuous_at_contact():
    volumes = [KinkLaw(UNIT, p).volume(x) for p in PARTITIONS for x in (1.0, 1.0 + 1e-12)]
    assert max(volumes) - min(volumes) <= 1e-10 * max(volumes)


def test_crossover_of_the_partitions():
    straight, wrinkled, best = (KinkLaw(UNIT, p) for p in PARTITIONS[1:] + PARTITIONS[:1])
    x = crossover_angle()
    assert 1.2 < x < 1.21
    assert straight.volume(x) == pytest.approx(wrinkled.volume(x), rel=1e-14)
    for phi in np.linspace(1.0 + 1e-3, best.phi_max, 40):
        if abs(phi - x) < 1e-9:
            continue
        vb, vc = (straight.volume(phi) if phi <= straight.phi_max else -math.inf), wrinkled.volume(phi)
        # minimum potential energy -pV: the larger volume wins
        assert (vb > vc) == (phi < x)
        assert best.volume(phi) == max(vb, vc)
    # one-sided at the crossover: (b) up to and at it, (c) beyond
    assert best.moment_factor(x) == straight.moment_factor(x)
    assert best.moment_factor(np.nextafter(x, 2.0)) == wrinkled.moment_factor(np.nextafter(x, 2.0))


def test_zfold_moment_at_right_angle():
    """A z-folded tube lying flat has phi = pi/2 at each fold: M* about 2.80 (wrinkled)."""
    assert KinkLaw(UNIT, "wrinkled").moment_factor(math.pi / 2) == pytest.approx(2.8046, abs=1e-4)


def test_lukasiewicz_glockner_lies_above():
    """Eq. (53) lies above the present theory for phi <= 1 (the paper: about 25 %)."""
    law = KinkLaw(UNIT, "wrinkled")
    phi = np.linspace(0.01, 1.0, 100)
    ratio = lukasiewicz_glockner_force_factor(phi, UNIT.slenderness) / law.force_factor(phi)
    assert np.all(ratio > 1.0)
    assert 1.15 < float(np.interp(0.25, phi, ratio)) < 1.35
    assert lukasiewicz_glockner_force_factor(0.0, 46.0) == pytest.approx(0.5)
    assert lukasiewicz_glockner_moment_factor(0.3) == 2.0  # Eq. (55)


def test_eq_2_against_eq_51():
    """Eq. (2), the experiment's moment from the end force, against M* of Eq. (51).

    With r_b = 2, beta = phi, M* = 2 Q* delta' = Q* (L/R0 sin phi + 4 cos phi -
    4 phi sin phi), so Eq. (2) falls short by exactly 2 Q* cos phi: large at small phi,
    "little difference" (Sec. 5) at the larger angles."""
    law = KinkLaw(UNIT, "wrinkled")
    phi = np.linspace(0.1, 1.5, 15)
    q, m = law.force_factor(phi), law.moment_factor(phi)
    m2 = moment_factor_from_force(q, phi, UNIT.slenderness)
    a = phi <= 1.0
    assert np.allclose(m[a] - m2[a], 2.0 * q[a] * np.cos(phi[a]), rtol=1e-12)
    assert np.allclose(m2[phi >= 0.6], m[phi >= 0.6], rtol=0.06)


# -- SI units ----------------------------------------------------------------------------
@pytest.mark.parametrize("partition", PARTITIONS)
def test_si_scaling(partition):
    law = KinkLaw(EXPERIMENT, partition)
    phi = np.array([0.1, 0.7, 1.1, 1.3])
    mw = EXPERIMENT.pressure * math.pi * EXPERIMENT.radius**3 / 2
    assert EXPERIMENT.wrinkling_moment == pytest.approx(mw, rel=1e-15)
    assert np.allclose(law.moment(phi), law.moment_factor(phi) * mw, rtol=1e-15)
    assert np.allclose(law.force(phi), law.force_factor(phi) * EXPERIMENT.pressure_force, rtol=1e-14)
    # energy: M = -p dV/dphi (Eq. 51) by a central difference of the volume
    h = 1e-6
    dv = (law.volume(phi + h) - law.volume(phi - h)) / (2 * h)
    assert np.allclose(law.moment(phi), -EXPERIMENT.pressure * dv, rtol=1e-6)
    # Q = M / (d delta/dphi) (Eq. 50 corrected)
    dd = (law.end_displacement(phi + h) - law.end_displacement(phi - h)) / (2 * h)
    assert np.allclose(law.force(phi), law.moment(phi) / dd, rtol=1e-7)


@pytest.mark.parametrize("partition", PARTITIONS)
def test_stiffness_is_the_slope_of_the_moment(partition):
    law = KinkLaw(EXPERIMENT, partition)
    phi = np.array([0.05, 0.5, 0.9, 1.05, 1.15, 1.3, 1.45])
    h = 1e-5
    fd = (law.moment(phi + h) - law.moment(phi - h)) / (2 * h)
    assert np.allclose(law.stiffness(phi), fd, rtol=1e-7)


# -- input handling ----------------------------------------------------------------------
@pytest.mark.parametrize("name", ["radius", "length", "pressure"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, "abc", None, True])
def test_tube_rejects_bad_values(name, value):
    kwargs = dict(radius=0.03, length=1.38, pressure=6900.0)
    kwargs[name] = value
    with pytest.raises(ValueError, match=name):
        Tube(**kwargs)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1e-12, 1.6, 10.0])
def test_rejects_angles_outside_the_domain(law, bad):
    with pytest.raises(ValueError, match=r"phi must be in \[0, 1\.5") as info:
        law.moment(bad)
    assert repr(bad) in str(info.value) or str(bad) in str(info.value)
    with pytest.raises(ValueError, match="at index 2"):
        law.force(np.array([0.1, 0.2, bad]))


@pytest.mark.parametrize("bad", ["half a radian", "0.5", True, np.bool_(False), 0.5j, None,
                                 [0.1, "x"], np.array([0.1, 0.2], dtype=object)])
def test_rejects_non_numbers(law, bad):
    """Strings, booleans, complex numbers and objects are refused, not converted."""
    with pytest.raises(ValueError, match="phi must be a real number"):
        law.moment(bad)


def test_straight_partition_domain_ends_where_the_kink_fills_the_tube():
    law = KinkLaw(UNIT, "straight")
    end = geometry.straight_domain_end(UNIT.slenderness)
    assert law.phi_max == end and 1.52 < end < 1.53
    assert geometry.straight_kink_length(end) == pytest.approx(UNIT.slenderness / 2, rel=1e-12)
    law.moment(end)
    with pytest.raises(ValueError, match="straight partition"):
        law.moment(np.nextafter(end, 2.0))


def test_bad_construction():
    with pytest.raises(ValueError, match="partition must be one of"):
        KinkLaw(UNIT, "folded")
    with pytest.raises(ValueError, match="method must be one of"):
        KinkLaw(UNIT, method="fast")
    with pytest.raises(TypeError, match="tube must be a tubefold.Tube"):
        KinkLaw(0.03)
    with pytest.raises(ValueError, match="phi_max must be in"):
        KinkLaw(UNIT, "wrinkled", phi_max=2.0)
    with pytest.raises(ValueError, match="nodes must be an integer"):
        KinkLaw(UNIT, nodes=1)


@pytest.mark.parametrize("partition", PARTITIONS)
def test_tube_too_short(partition):
    need = KinkLaw.required_slenderness(partition, math.pi / 2 if partition != "straight" else 1.2)
    short = Tube(radius=1.0, length=0.99 * need, pressure=1.0)
    if partition == "straight":  # the domain shrinks instead; an explicit phi_max too far fails
        with pytest.raises(ValueError, match="phi_max must be in"):
            KinkLaw(short, partition, phi_max=1.2)
    else:
        with pytest.raises(ValueError, match="tube too short for the kink region"):
            KinkLaw(short, partition)
    KinkLaw(Tube(radius=1.0, length=need, pressure=1.0), partition,
            phi_max=None if partition != "straight" else 1.2)


# -- shapes and dtypes -------------------------------------------------------------------
@pytest.mark.parametrize("method", ["exact", "table"])
def test_shapes_and_dtypes(method):
    law = KinkLaw(UNIT, method=method)
    assert type(law.moment(0.5)) is float
    assert type(law.moment(1)) is float  # int input
    assert type(law.moment(np.float32(0.5))) is float
    for shape in [(0,), (5,), (2, 3), (0, 4)]:
        x = np.full(shape, 0.4)
        for name in ("moment", "force", "end_displacement", "volume", "stiffness",
                     "moment_factor", "force_factor"):
            y = getattr(law, name)(x)
            assert isinstance(y, np.ndarray) and y.shape == shape and y.dtype == np.float64
    zero_d = law.moment(np.array(0.5))
    assert isinstance(zero_d, np.ndarray) and zero_d.shape == ()
    x = np.linspace(0.0, 1.5, 12).reshape(3, 4)
    assert np.array_equal(law.moment(x.T), law.moment(x).T)  # non-contiguous input
    assert np.array_equal(law.moment(x.astype(np.float32)), law.moment(x.astype(np.float32).astype(float)))
    assert np.array_equal(law.moment([0.1, 0.2]), law.moment(np.array([0.1, 0.2])))


def test_evaluate_gives_the_methods_values(law):
    phi = np.array([0.2, 1.0, 1.3])
    values = law.evaluate(phi, ("moment", "force", "volume", "stiffness"))
    for name, v in values.items():
        assert np.array_equal(v, getattr(law, name)(phi))
    with pytest.raises(ValueError, match="unknown quantities"):
        law.evaluate(0.3, ("torque",))


# -- properties --------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.sampled_from(PARTITIONS), st.floats(0.0, math.pi / 2))
def test_outputs_finite_on_the_domain(partition, phi):
    law = KinkLaw(UNIT, partition)
    phi = min(phi, law.phi_max)
    values = law.evaluate(phi, ("moment", "force", "end_displacement", "volume", "stiffness"))
    assert all(math.isfinite(v) for v in values.values())
    assert values["moment"] > 0 and values["force"] > 0 and values["end_displacement"] >= 0


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(PARTITIONS),
       st.one_of(st.floats(max_value=-1e-300), st.floats(min_value=1.5708), st.just(math.nan)))
def test_value_error_outside_the_domain(partition, phi):
    with pytest.raises(ValueError, match="phi must be in"):
        KinkLaw(UNIT, partition).moment(phi)


# -- the table path ----------------------------------------------------------------------
@pytest.mark.parametrize("partition", PARTITIONS)
def test_table_matches_exact(partition):
    exact = KinkLaw(EXPERIMENT, partition)
    table = KinkLaw(EXPERIMENT, partition, method="table", tolerance=1e-9)
    assert table.table.verified_error <= 1e-9
    phi = np.concatenate([np.linspace(0.0, exact.phi_max, 777), [1.0, 1.0 + 1e-12],
                          [crossover_angle(), np.nextafter(crossover_angle(), 2)]])
    phi = phi[phi <= exact.phi_max]
    for name in ("moment_factor", "force_factor", "end_displacement", "volume"):
        a, b = getattr(exact, name)(phi), getattr(table, name)(phi)
        assert np.allclose(b, a, rtol=1e-9, atol=1e-300), name
    for p in (0.3, 1.0, 1.2):  # the scalar path gives the same numbers as the array path
        assert table.moment(p) == pytest.approx(float(table.moment(np.array([p]))[0]), rel=1e-15)
        assert table.force(p) == pytest.approx(float(table.force(np.array([p]))[0]), rel=1e-15)


def test_table_save_load_provenance(tmp_path):
    table = KinkTable.build("wrinkled", tolerance=1e-9)
    path = table.save(tmp_path / "wrinkled.npz")
    again = KinkTable.load(path)
    meta = again.meta
    assert meta["partition"] == "wrinkled" and meta["tolerance"] == 1e-9
    assert meta["phi_max"] == math.pi / 2 and meta["version"]
    assert 0 < meta["verified_error"] <= 1e-9
    phi = np.linspace(0, math.pi / 2, 101)
    for k in ("m", "h", "dh", "dm", "v"):
        assert np.array_equal(again.evaluate(phi, {k})[k], table.evaluate(phi, {k})[k])


def test_default_degree_needs_the_fewest_coefficients():
    """fitting.DEFAULT_DEGREE = 10: of the degrees around it, the one whose minimum-energy
    table at tolerance 1e-9 holds the fewest coefficients of M*.  Measured (tubefold
    0.1.0; intervals, coefficients): degree 6: 29, 232; 8: 17, 170; 10: 12, 144;
    12: 11, 154; 14: 11, 176."""
    sizes = {d: KinkTable.build("minimum-energy", 1e-9, degree=d).moment.coeffs.size for d in (8, 10, 12)}
    assert DEFAULT_DEGREE == 10 and min(sizes, key=sizes.get) == DEFAULT_DEGREE, sizes


def test_table_rejects_bad_arguments():
    with pytest.raises(ValueError, match="tolerance must be in"):
        KinkTable.build("wrinkled", tolerance=0.5)
    with pytest.raises(ValueError, match="needs phi_max"):
        KinkTable.build("straight")
    with pytest.raises(ValueError, match="partition must be one of"):
        KinkTable.build("zigzag")
