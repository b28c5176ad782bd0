"""The flow area of a fold, tubefold.kink.geometry.symmetry_section_area and
fold_flow_area (docs/theory.md §12), against the kink's geometry as the mpmath reference
tests/reference/kink.py builds it from Eqs. (45)-(48) and the section of Eq. (5)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import mp, mpf

from tubefold.kink.geometry import fold_flow_area, symmetry_section_area

try:
    from reference import kink as ref
except ImportError:  # pragma: no cover
    from tests.reference import kink as ref


def _gap(phi, case, t):
    """H = |P(t) - S(t)| of the reference geometry (docs/theory.md §2)."""
    beta, rb, x0 = ref.geometry(phi, case)
    sx = rb * (mp.cos(phi - beta) - mp.cos(phi - t))  # Eq. (45)
    sy = rb * (mp.sin(phi - t) - mp.sin(phi - beta))  # Eq. (46)
    px = max(2 * (1 - t), 0) if case == "c" else x0 - rb * t
    return mp.sqrt((px - sx) ** 2 + sy ** 2), beta


def _area(H):
    """Eq. (5), R0 = 1: pi (1 - (1 - H/2)^2)."""
    return mp.pi * (1 - (1 - H / 2) ** 2)


@pytest.mark.parametrize("phi", [1e-6, 0.1, 0.5, 0.9, 0.999])
def test_area_at_the_plane_of_symmetry_is_eq5_of_the_kinks_gap(phi):
    """Case (a): at the plane of symmetry (t = beta, w = 0) the reference's gap between the
    partition and the bottom generator is H = 2 - 2 phi, and Eq. (5) of it is the area
    pi (1 - phi^2) the library returns, to 1e-15, in R0^2 and in SI."""
    with mp.workdps(30):
        H, beta = _gap(mpf(phi), "a", ref.geometry(mpf(phi), "a")[0])
        assert abs(H - (2 - 2 * mpf(phi))) < mpf(10) ** -25
        want = _area(H)
    assert abs(symmetry_section_area(phi) - float(want)) <= 1e-15 * float(want)
    assert fold_flow_area(phi, 0.03) == pytest.approx(0.03 ** 2 * float(want), rel=1e-15)


@pytest.mark.parametrize("phi", [0.05, 0.3, 0.7, 0.95])
def test_the_plane_of_symmetry_is_the_narrowest_section(phi):
    """Over the kink region (0 <= t <= beta) the gap H(t), and so the area of Eq. (5), is
    smallest at the plane of symmetry: the fold's orifice is that section."""
    with mp.workdps(20):
        beta = ref.geometry(mpf(phi), "a")[0]
        h_min = _gap(mpf(phi), "a", beta)[0]
        gaps = [_gap(mpf(phi), "a", beta * k / 200)[0] for k in range(200)]
    assert min(gaps) > h_min
    assert min(gaps) == gaps[-1]  # H decreases towards the plane of symmetry


@pytest.mark.parametrize("phi, case", [(1.0, "a"), (1.1, "b"), (1.4, "b"), (1.1, "c"), (1.5, "c")])
def test_the_section_closes_where_the_partition_touches(phi, case):
    """From phi = 1 on (cases (b) and (c), and case (a) at phi = 1) the partition meets the
    bottom generator at the plane of symmetry: H = 0 there and the paper's section is
    closed; the library gives 0, or the leak fraction of pi R0^2 it is given."""
    with mp.workdps(30):
        beta = ref.geometry(mpf(phi), case)[0]
        assert _gap(mpf(phi), case, beta)[0] < mpf(10) ** -20
    assert symmetry_section_area(phi) == 0.0
    assert fold_flow_area(phi, 0.03) == 0.0
    assert fold_flow_area(-phi, 0.03, leak_fraction=0.02) == pytest.approx(0.02 * math.pi * 0.03 ** 2, rel=1e-15)


def test_area_is_even_continuous_and_the_tube_at_zero():
    """The area is even in phi, pi R0^2 (the open tube) at phi = 0, continuous at phi = 1
    (it falls to 0 there), and the leak fraction is a floor: max(paper's, leak); arrays
    give the floats' values."""
    R0 = 0.03
    assert fold_flow_area(0.0, R0) == pytest.approx(math.pi * R0 ** 2, rel=1e-15)
    assert fold_flow_area(math.nextafter(1.0, 0.0), R0) < 1e-15
    half = np.linspace(0.0, math.pi / 2, 51)
    phis = np.concatenate([-half[::-1], half])
    arr = fold_flow_area(phis, R0, 0.05)
    assert np.array_equal(arr, [fold_flow_area(float(x), R0, 0.05) for x in phis])
    assert np.array_equal(arr, arr[::-1])
    assert arr.min() == pytest.approx(0.05 * math.pi * R0 ** 2, rel=1e-15)
    assert fold_flow_area(0.5, R0, 0.05) == pytest.approx(0.75 * math.pi * R0 ** 2, rel=1e-15)


@pytest.mark.parametrize("args, words", [
    ((0.5, 0.0), ["radius R0", "0.0"]),
    ((0.5, float("nan")), ["radius R0", "nan"]),
    ((0.5, 0.03, 1.5), ["leak_fraction", "1.5"]),
    ((0.5, 0.03, -0.1), ["leak_fraction", "-0.1"]),
    ((1.6, 0.03), ["phi", "1.6"]),
    ((np.array([0.1, -2.0]), 0.03), ["phi", "-2.0"]),
])
def test_bad_arguments_are_refused(args, words):
    """A radius <= 0, a leak fraction outside [0, 1] and |phi| > pi/2 are refused, naming
    the argument and the value."""
    with pytest.raises(ValueError) as e:
        fold_flow_area(*args)
    for w in words:
        assert w in str(e.value), (w, str(e.value))
