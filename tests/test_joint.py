"""tubefold.joint.JointLaw: the signed, regularized law of one fold joint.

Its values against the mpmath reference are checked in test_reference_data.py; here
its symmetry, ramp, break points, constructors and input checks, against the exact
path KinkLaw(method="exact").
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from support import rel_error
from tubefold import JointLaw, KinkLaw, PARTITIONS, PinchTable, Tube, crossover_angle
from tubefold.kink.geometry import straight_domain_end

TOL = 1e-9  # the table's verified tolerance
REG = 1e-3


def _joint(partition: str, lam: float, phi_reg: float = REG) -> JointLaw:
    return JointLaw.from_tube(Tube(radius=1.0, length=lam, pressure=1.0), partition, phi_reg)


@pytest.mark.parametrize("partition", PARTITIONS)
def test_odd_and_even_against_the_exact_law(partition):
    tube = Tube(radius=0.03, length=1.38, pressure=6900.0)
    law = JointLaw.from_tube(tube, partition, REG)
    exact = KinkLaw(tube, partition, method="exact")
    rng = np.random.default_rng(11)
    phi = np.concatenate([rng.uniform(REG, law.phi_max, 200), [law.phi_max, 1.0]])
    want = exact.evaluate(phi, ("moment", "force", "end_displacement", "stiffness"))
    for sign in (1.0, -1.0):
        got = law.evaluate(sign * phi)
        assert np.max(rel_error(sign * got.moment, want["moment"])) <= TOL
        assert np.max(rel_error(got.end_force, want["force"])) <= TOL
        assert np.max(rel_error(got.delta, want["end_displacement"])) <= TOL
        # dM/dphi is the derivative of the fit: absolute to M_w, as the table verifies it
        assert np.max(np.abs(got.stiffness - want["stiffness"])) <= 1e-6 * law.wrinkling_moment
    scal = [law.moment(float(-p)) for p in phi]
    assert scal == [-law.moment(float(p)) for p in phi]  # exactly odd
    assert [law.end_force(float(-p)) for p in phi] == [law.end_force(float(p)) for p in phi]
    assert np.array_equal(law.moment(-phi), scal)  # the array path: the same arithmetic for M


@pytest.mark.parametrize("partition", PARTITIONS)
def test_ramp(partition):
    tube = Tube(radius=0.03, length=1.38, pressure=6900.0)
    reg = 2e-3
    law = JointLaw.from_tube(tube, partition, reg)
    m_reg = KinkLaw(tube, partition, method="exact").moment(reg)
    for phi in (0.0, 1e-9, 1e-5, 0.5 * reg, math.nextafter(reg, 0.0)):
        for sign in (1.0, -1.0):
            v = law.evaluate(sign * phi)
            if phi == 0.0:
                assert v.moment == 0.0
            else:
                assert rel_error(v.moment, sign * m_reg * phi / reg) <= TOL
            assert rel_error(v.stiffness, m_reg / reg) <= TOL
    assert rel_error(law.moment(reg), m_reg) <= TOL  # the table's value from phi_reg on
    assert law.moment(0.0) == 0.0 and law.end_force(0.0) == 0.0


def test_breakpoints():
    tube = Tube(radius=0.03, length=1.38, pressure=6900.0)
    x = crossover_angle()
    assert JointLaw.from_tube(tube, "minimum-energy", REG).breakpoints == (-x, -1.0, -REG, REG, 1.0, x)
    assert JointLaw.from_tube(tube, "wrinkled", REG).breakpoints == (-1.0, -REG, REG, 1.0)
    straight = JointLaw.from_tube(tube, "straight", REG)
    assert straight.breakpoints == (-1.0, -REG, REG, 1.0)
    assert straight.phi_max == straight_domain_end(tube.slenderness)
    short = JointLaw.from_tube(Tube(radius=1.0, length=3.0, pressure=1.0), "straight", REG)
    assert short.phi_max == 0.75 and short.breakpoints == (-REG, REG)  # phi = 1 lies outside


def test_from_file_equals_from_tube(tmp_path):
    tube = Tube(radius=0.03, length=1.38, pressure=6900.0)
    law = JointLaw.from_tube(tube, "minimum-energy", REG)
    path = KinkLaw(tube, "minimum-energy", method="table").table.save(tmp_path / "table.npz")
    again = JointLaw.from_file(path, pressure=6900.0, radius=0.03, length=1.38, phi_reg=REG)
    phi = np.linspace(-law.phi_max, law.phi_max, 301)
    assert again.phi_max == law.phi_max and again.breakpoints == law.breakpoints
    for a, b in zip(again.evaluate(phi), law.evaluate(phi)):
        assert np.array_equal(a, b)
    assert again.evaluate(0.3) == law.evaluate(0.3)


def test_scalars_and_arrays():
    law = _joint("minimum-energy", 46.0)
    assert type(law.moment(0.5)) is float and type(law.moment(np.float64(0.5))) is float
    assert type(law.moment(1)) is float
    assert law.moment(np.float32(0.5)) == law.moment(float(np.float32(0.5)))
    assert law.delta(np.zeros((2, 3))).shape == (2, 3)
    assert law.end_force(np.array(0.5)).shape == ()
    assert law.evaluate([0.1, -0.2]).moment.shape == (2,)


def test_bad_input():
    law = _joint("minimum-energy", 46.0)
    top = law.phi_max
    for bad in (math.nextafter(top, 2.0), -2.0, math.nan, math.inf):
        with pytest.raises(ValueError, match=r"phi must be in \[-1.57.*rad for the minimum-energy partition"):
            law.moment(bad)
        with pytest.raises(ValueError, match="phi must be in"):
            law.evaluate(bad)
    with pytest.raises(ValueError, match=r"phi must be in .* \(at index 1\)"):
        law.delta([0.1, 3.0])
    for bad in ("0.1", True, 1j):
        with pytest.raises(ValueError, match="phi must be a real number"):
            law.end_force(bad)
    tube = Tube(radius=1.0, length=46.0, pressure=1.0)
    for reg in (0.0, -1e-3, math.nan, 2.0):
        with pytest.raises(ValueError, match="phi_reg"):
            JointLaw.from_tube(tube, "wrinkled", reg)
    with pytest.raises(ValueError, match=r"length L = 5.0 m is too short .* L/R0 = 5.0 < 6.28"):
        table = KinkLaw(tube, "wrinkled", method="table").table
        JointLaw(table.moment, table.ratio, table.meta, pressure=1.0, radius=1.0, length=5.0)
    with pytest.raises(ValueError, match="straight partition's domain depends on L/R0"):
        table = KinkLaw(tube, "straight", method="table").table
        JointLaw(table.moment, table.ratio, table.meta, pressure=1.0, radius=1.0, length=46.0)
    for name, kw in (("pressure", {"pressure": math.nan}), ("radius", {"radius": -1.0}),
                     ("length", {"length": math.inf})):
        with pytest.raises(ValueError, match=name):
            table = KinkLaw(tube, "wrinkled", method="table").table
            JointLaw(table.moment, table.ratio, table.meta, **{"pressure": 1.0, "radius": 1.0,
                                                               "length": 46.0, **kw})


def test_reads_the_kink_tables_file_format(tmp_path):
    """joint.py cannot import tubefold.kink (TubeKink.fmu ships it alone): the file
    layout it reads is the one KinkTable writes."""
    from tubefold.joint import KINK_TABLE_KIND, KINK_TABLE_POLYNOMIALS
    from tubefold.kink import table

    assert KINK_TABLE_KIND == table.KIND
    saved = KinkLaw(Tube(1.0, 46.0, 1.0), "wrinkled", method="table").table.save(tmp_path / "t.npz")
    with np.load(saved) as data:
        assert sorted(data.files) == sorted(["meta"] + [f"{n}_{part}" for n in KINK_TABLE_POLYNOMIALS
                                                         for part in ("breaks", "coeffs")])
    other = PinchTable.build(1.0).save(tmp_path / "pinch.npz")
    with pytest.raises(ValueError, match="not a tubefold kink law"):
        JointLaw.from_file(other, pressure=1.0, radius=1.0, length=46.0)


def test_pressure_scales_the_loads_and_not_the_shape():
    """M, dM/dphi and Q are proportional to the gauge pressure passed per call (M_w =
    p pi R0^3 / 2, Eq. 2); M*, Q*, delta, V and dV/dphi do not depend on it; p <= 0
    leaves the tube slack: no moment, stiffness or end force."""
    tube = Tube(radius=0.03, length=0.23, pressure=6900.0)
    law = JointLaw.from_tube(tube, "minimum-energy", REG)
    phi = np.array([-1.3, -0.5, -5e-4, 0.0, 2e-4, 0.7, 1.1, 1.5])
    base = law.evaluate(phi)
    for p in (1.0, 3450.0, 6900.0, 2.5e5):
        got = law.evaluate(phi, p)
        for name in ("moment", "stiffness", "end_force"):
            np.testing.assert_allclose(getattr(got, name), getattr(base, name) * (p / 6900.0), rtol=4e-16, atol=0)
        for name in ("moment_factor", "force_factor", "delta", "volume", "volume_rate"):
            assert np.array_equal(getattr(got, name), getattr(base, name)), name
        for x in phi.tolist():
            assert law.moment(x, p) == got.moment[phi.tolist().index(x)]
            assert law.evaluate(x, p) == tuple(v[phi.tolist().index(x)] for v in got)
        # each side rounds three or four times (the law: R0 R0 R0, times pi/2, times p)
        assert rel_error(law.wrinkling_moment_at(p), p * math.pi * 0.03 ** 3 / 2) < 8e-16
    for p in (0.0, -0.0, -1.0, -1e5):
        slack = law.evaluate(phi, p)
        assert not np.any(slack.moment) and not np.any(slack.stiffness) and not np.any(slack.end_force)
        assert np.array_equal(slack.moment_factor, base.moment_factor)
        assert np.array_equal(slack.volume, base.volume)
        assert law.moment(0.5, p) == 0.0 and law.moment_volume(0.5, p)[0] == 0.0
        assert law.wrinkling_moment_at(p) == 0.0
    for bad in (math.nan, math.inf, -math.inf, "1", True, [1.0]):
        for call in (law.moment, law.evaluate, law.moment_volume, law.stiffness, law.end_force):
            with pytest.raises(ValueError, match=r"pressure p \[Pa\] must be a finite real number"):
                call(0.5, bad)


@pytest.mark.parametrize("partition", PARTITIONS)
def test_volume_is_the_laws_virtual_work(partition):
    """Above the ramp M = -p dV_half/dphi = -(p/2) dV/dphi (Eq. 51), to rounding; V is
    the exact kink volume of both halves (KinkLaw exact, Eq. 10) to the table's
    tolerance, and its rate is the derivative of V (a central difference of the table)."""
    lam = 46.0 if partition != "straight" else 7.67
    tube = Tube(radius=0.03, length=0.03 * lam, pressure=6900.0)
    kw = {"phi_max": straight_domain_end(lam)} if partition == "straight" else {}
    law = JointLaw.from_tube(tube, partition, REG, **kw)
    exact = KinkLaw(tube, partition, method="exact", **kw)
    phi = np.linspace(0.0, law.phi_max, 301)[1:]
    for sign in (1.0, -1.0):
        v = law.evaluate(sign * phi)
        assert rel_error(v.volume, 2.0 * exact.volume(phi)).max() <= TOL
        above = phi >= REG
        np.testing.assert_allclose(v.moment[above], -0.5 * 6900.0 * v.volume_rate[above], rtol=5e-16, atol=0)
        assert rel_error(v.volume_rate, -2.0 * sign * exact.moment(phi) / 6900.0).max() <= TOL
    x = np.linspace(0.05, 0.95, 19)
    h = 1e-6
    fd = (law.volume(x + h) - law.volume(x - h)) / (2 * h)
    np.testing.assert_allclose(law.volume_rate(x), fd, rtol=1e-6)
    m, vol, dv = law.moment_volume(0.4)
    full = law.evaluate(0.4)
    assert (m, vol, dv) == (full.moment, full.volume, full.volume_rate)
    m, vol, dv = law.moment_volume(np.array([-0.4, 0.4]))
    assert m.tolist() == [-full.moment, full.moment] and vol.tolist() == [full.volume] * 2
