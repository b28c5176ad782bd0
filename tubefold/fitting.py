"""Adaptive piecewise fits and their verification, for any exact function (docs/theory.md §8).

`adaptive_fit` interpolates functions by piecewise polynomials of one degree at the
Chebyshev extreme points of each interval and bisects every interval whose fit a
caller's test rejects at check nodes between them.  The result is in the monomial basis
of each interval's local variable t in [-1, 1] (tubefold.piecewise); at the degrees
used (<= 16) the conversion from the Chebyshev basis costs less than 1e-13 relative.
The laws' tables (tubefold.kink.table, tubefold.pinch.table) fit their exact
solutions with it and verify the result on `unseen_points`.
"""
from __future__ import annotations

import math

import numpy as np

from .piecewise import horner

__all__ = ["adaptive_fit", "check_tolerance", "check_degree", "cheb_points", "check_points",
           "monomial_coeffs", "local_variable", "rows_at", "unseen_points", "approach_points",
           "DEFAULT_DEGREE", "SAFETY", "MAX_TOLERANCE", "MIN_WIDTH", "MAX_INTERVALS", "UNSEEN_OFFSETS"]

#: Polynomial degree per interval: the one that needs the fewest coefficients for the
#: minimum-energy kink table at tolerance 1e-9 (tests/test_kink_law.py has the study).
DEFAULT_DEGREE = 10
#: A fit must meet SAFETY * tolerance at its check nodes.
SAFETY = 0.25
#: Largest tolerance a table is built to.
MAX_TOLERANCE = 1e-2
MIN_WIDTH = 1e-13  # intervals are not split below this width
MAX_INTERVALS = 2000
#: Local offsets of the verification points inside each interval: neither Chebyshev
#: extreme points nor check nodes of adaptive_fit.
UNSEEN_OFFSETS = np.array([-0.913, -0.571, -0.207, 0.111, 0.463, 0.789, 0.977])


def check_tolerance(tolerance: object, smallest: float) -> float:
    """``tolerance`` as a float in [``smallest``, MAX_TOLERANCE] (the smallest relative
    error a table can be verified to is the table's own bound), else ValueError."""
    if isinstance(tolerance, (bool, np.bool_)) or not isinstance(tolerance, (int, float, np.integer, np.floating)):
        raise ValueError(f"tolerance must be a real number in [{smallest!r}, {MAX_TOLERANCE!r}], got {tolerance!r}")
    tol = float(tolerance)
    if not (smallest <= tol <= MAX_TOLERANCE):  # also rejects NaN
        raise ValueError(f"tolerance must be in [{smallest!r}, {MAX_TOLERANCE!r}], got {tolerance!r}")
    return tol


def check_degree(degree: object) -> int:
    """``degree`` as an int in [2, 16], else ValueError."""
    if isinstance(degree, (bool, np.bool_)) or not (isinstance(degree, (int, np.integer)) and 2 <= degree <= 16):
        raise ValueError(f"degree must be an integer in [2, 16], got {degree!r}")
    return int(degree)


def cheb_points(k: int) -> np.ndarray:
    """Chebyshev extreme points cos(pi j / k), j = 0..k, ascending, in [-1, 1]."""
    return np.cos(np.pi * np.arange(k, -1, -1) / k)


def check_points(k: int) -> np.ndarray:
    """Points half-way (in angle) between the Chebyshev extreme points, and points
    close to both ends (where a regime boundary may hide a weak singularity: near
    phi = 1, d2M/dphi2 grows like log|1 - phi|)."""
    near = 1.0 - 10.0 ** -np.arange(3.0, 13.0, 3.0)
    return np.sort(np.concatenate([np.cos(np.pi * (np.arange(k, 0, -1) - 0.5) / k), near, -near]))


def monomial_coeffs(values: np.ndarray, k: int) -> np.ndarray:
    """Coefficients (highest power first, local t in [-1, 1]) of the degree-k
    polynomial interpolating ``values`` (shape (..., k+1)) at cheb_points(k)."""
    cheb = np.polynomial.chebyshev.chebfit(cheb_points(k), values.T, k)  # (k+1, ...)
    mono = np.polynomial.chebyshev.cheb2poly(cheb) if cheb.ndim == 1 else \
        np.stack([np.polynomial.chebyshev.cheb2poly(cheb[:, i]) for i in range(cheb.shape[1])])
    return np.atleast_2d(mono)[..., ::-1]


def local_variable(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local variable t in [-1, 1] of the points x (one row per interval [lo, hi]), and
    the half widths (as a column)."""
    half = 0.5 * (hi - lo)
    return (x - (0.5 * (lo + hi))[:, None]) / half[:, None], half[:, None]


def rows_at(coeffs: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Each row's polynomial (coeffs (m, k+1), highest power first) at that row's t (m, n)."""
    return horner(coeffs.T[:, :, None], t)


def adaptive_fit(evaluate, intervals, names, accept, degree: int = DEFAULT_DEGREE):
    """Fit piecewise polynomials of ``degree`` to the functions ``names`` by bisection.

    ``intervals``: list of (lo, hi, regime); ``evaluate(x, regime)`` returns a dict
    of arrays, at least one for every name (exact values at the 1-d array x);
    ``accept(x, exact, fitted_coeffs, lo, hi, at_nodes)`` returns True where an
    interval's fit is good enough (called with the check nodes x and the exact values
    there, shapes (m, n_check), for all pending intervals of one regime at once;
    ``at_nodes`` has the exact values at the fitting nodes, the first being lo).
    Returns (breaks, {name: coeffs}, regimes of the intervals), in order.
    """
    k = degree
    tc, tk = cheb_points(k), check_points(k)
    done = []
    pending = list(intervals)
    while pending:
        if len(done) + len(pending) > MAX_INTERVALS:
            raise RuntimeError(f"adaptive_fit: more than {MAX_INTERVALS} intervals needed; "
                               f"still failing near {[(a, b) for a, b, _ in pending[:4]]}")
        next_pending = []
        for regime in dict.fromkeys(r for _, _, r in pending):
            group = [(lo, hi) for lo, hi, r in pending if r == regime]
            lo = np.array([g[0] for g in group])
            hi = np.array([g[1] for g in group])
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            xc = mid[:, None] + half[:, None] * tc
            xk = mid[:, None] + half[:, None] * tk
            xc[:, 0], xc[:, -1] = lo, hi  # the end points exactly
            both = np.concatenate([xc, xk], axis=1)
            exact = {n: v.reshape(both.shape) for n, v in evaluate(both.reshape(-1), regime).items()}
            coeffs = {n: monomial_coeffs(exact[n][:, : k + 1], k) for n in names}
            ok = accept(xk, {n: v[:, k + 1:] for n, v in exact.items()}, coeffs, lo, hi,
                        {n: v[:, : k + 1] for n, v in exact.items()})
            for i, (a, b) in enumerate(group):
                if ok[i] or b - a < MIN_WIDTH:
                    done.append((a, b, regime, {n: coeffs[n][i] for n in names}))
                else:
                    m = 0.5 * (a + b)
                    next_pending += [(a, m, regime), (m, b, regime)]
        pending = next_pending
    done.sort(key=lambda d: d[0])
    breaks = np.array([d[0] for d in done] + [done[-1][1]])
    return breaks, {n: np.array([d[3][n] for d in done]) for n in names}, [d[2] for d in done]


def unseen_points(breaks: np.ndarray) -> np.ndarray:
    """Points inside every interval that the fit never saw (UNSEEN_OFFSETS), shape
    (intervals, 7)."""
    lo, hi = breaks[:-1], breaks[1:]
    return (0.5 * (lo + hi))[:, None] + (0.5 * (hi - lo))[:, None] * UNSEEN_OFFSETS


def approach_points(lo: float, hi: float) -> np.ndarray:
    """Points approaching both ends of [lo, hi] (relative distances 10^-1 .. 10^-12),
    and hi itself: where a fit of a function with weak end singularities fails first."""
    edges = 10.0 ** -np.arange(1, 13)
    near = np.concatenate([lo + edges * (hi - lo), hi - edges * (hi - lo), [hi]])
    return near[(near > lo) & (near <= hi)]
