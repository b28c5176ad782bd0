"""tubefold.piecewise.PiecewiseSet: the fused evaluation gives each member's own value,
bit for bit, for sets of every size (two, four and five lanes; zero-padded degrees)."""
from __future__ import annotations

import numpy as np
import pytest

from tubefold.piecewise import PiecewisePolynomial, PiecewiseSet


def members(n: int, seed: int) -> list[PiecewisePolynomial]:
    rng = np.random.default_rng(seed)
    breaks = np.cumsum(rng.uniform(0.05, 0.4, 9))
    breaks -= breaks[0]
    # different degrees: the set pads them with leading zeros
    return [PiecewisePolynomial(breaks, rng.normal(size=(breaks.size - 1, 4 + (3 * k) % 7))) for k in range(n)]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 7, 9])
def test_scalar_and_array_values_are_the_members_own(n):
    polys = members(n, n)
    fused = PiecewiseSet(polys)
    b = polys[0].breaks
    rng = np.random.default_rng(100 + n)
    xs = [*b, *np.nextafter(b[1:], -np.inf), *np.nextafter(b[:-1], np.inf), *rng.uniform(b[0], b[-1], 300)]
    for x in xs:
        got = fused.scalar(float(x))
        assert len(got) == n
        assert got == tuple(p.scalar(float(x)) for p in polys), x
    arr = np.array(xs)
    for got, p in zip(fused(arr), polys):
        np.testing.assert_array_equal(got, p(arr))


def test_members_must_share_their_break_points():
    a, b = members(2, 0)
    with pytest.raises(ValueError, match="break points"):
        PiecewiseSet((a, PiecewisePolynomial(b.breaks * 2.0, b.coeffs)))
    with pytest.raises(ValueError, match="one or more"):
        PiecewiseSet(())
