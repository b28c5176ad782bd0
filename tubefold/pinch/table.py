"""PinchTable: a verified piecewise-polynomial table of the pinch law's volume solution
(docs/theory.md §7, §8).

For one end stiffness C*, the three smooth ratios Q*/delta*, beta/delta* and
(Delta/R0)/delta*^2 on 0 <= delta* <= 1, one regime, fitted (tubefold.fitting) to the
exact solve (tubefold.pinch.solve) and verified against it on points the fit never
saw.  It serves ``PinchLaw(..., method="table")``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..fitting import DEFAULT_DEGREE, SAFETY, adaptive_fit, check_degree, check_tolerance, local_variable, \
    rows_at, unseen_points
from ..piecewise import TABLE_FORMAT, PiecewisePolynomial, load_polynomials, save_polynomials
from .solve import N_TERMS, SERIES_ANGLE_SLOPE, SERIES_SLOPE, shortening_factor, solve_array

__all__ = ["PinchTable", "PINCH_MAX_STIFFNESS", "PINCH_KIND", "MIN_TOLERANCE"]

#: Largest C* a pinch table is built for.  The volume solution passes from
#: beta ~ sqrt(6/5) delta* (Eq. 22) to beta ~ (18 delta* / (5 C*))^(1/3) near
#: delta* ~ 1.7 / sqrt(C*); the fit must resolve that scale, and intervals are not
#: split below 1e-13 (tubefold.fitting.MIN_WIDTH); up to this C* the table still meets
#: 1e-13 (tests/test_pinch_table.py); beyond, use method="exact" (it has no limit).
PINCH_MAX_STIFFNESS = 1e20
#: The ``kind`` of a pinch table file.
PINCH_KIND = "tubefold pinch law (volume solution, dimensionless, R0 = 1)"
#: Smallest tolerance a pinch table is built to.
MIN_TOLERANCE = 1e-13
#: Look-up of the interval by a uniform grid of 2^m cells (array path) when the break
#: points are multiples of 2^-m (they are: adaptive_fit bisects [0, 1]) and m <= this.
_LUT_MAX_BITS = 16


def _pinch_exact(d: np.ndarray, c_star: float) -> dict[str, np.ndarray]:
    """The exact volume solution (tubefold.pinch.solve) as the three smooth ratios the
    table fits: q = Q*/delta*, b = beta/delta*, s = (Delta/R0)/delta*^2 = F2(beta)/delta*,
    with their limits (Eqs. 22-23) at delta* = 0.  Also the raw Q*, beta, Delta/R0."""
    beta, q = solve_array(d, c_star)
    f2 = shortening_factor(beta)
    pos = d > 0.0
    safe = np.where(pos, d, 1.0)
    slope = SERIES_ANGLE_SLOPE
    return {
        "q": np.where(pos, q / safe, SERIES_SLOPE),  # Q* -> (4/3) sqrt(6/5) delta*, Eq. (23)
        "b": np.where(pos, beta / safe, slope),  # beta -> sqrt(6/5) delta*, Eq. (22)
        "s": np.where(pos, f2 / safe, slope / 3.0),  # F2 -> beta / 3
        "q_star": q, "beta": beta, "shortening": d * f2,
    }


def _dyadic_lookup(breaks: np.ndarray):
    """(n, lut) such that the interval of x in [0, 1] is lut[ceil(x n)], or None.

    Needs breaks on [0, 1] that are all multiples of 1/n, n = 2^m <= 2^_LUT_MAX_BITS.
    Then x n is exact, and k = ceil(x n) puts x in the cell ((k-1)/n, k/n], which lies
    inside one interval (x_j, x_{j+1}]: the same closed-on-the-right convention as
    PiecewisePolynomial (bit-identical to its bisection, and to the scalar path)."""
    if breaks[0] != 0.0 or breaks[-1] != 1.0:
        return None
    m = int(math.ceil(-math.log2(float(np.min(np.diff(breaks))))))
    if m > _LUT_MAX_BITS:
        return None
    n = 1 << m
    scaled = breaks * n
    if not np.array_equal(scaled, np.round(scaled)):
        return None
    k = np.arange(n + 1, dtype=float)
    lut = np.searchsorted(breaks, (k - 0.5) / n, side="left") - 1
    lut[0] = 0
    return float(n), np.clip(lut, 0, breaks.size - 2).astype(np.intp)


@dataclass
class PinchTable:
    """A verified piecewise-polynomial table of the pinch law's volume solution for one
    end stiffness C* (Sec. 4.1, Eqs. 15-20 read as in tubefold.pinch), on 0 <= delta* <= 1.

    The fitted functions are smooth and finite at delta* = 0, so that the results keep
    their relative accuracy as delta* -> 0 (Q* ~ 1.46 delta*, beta ~ 1.10 delta*):

        q_ratio(d)          = Q*/delta*                 -> (4/3) sqrt(6/5)  (Eq. 23)
        beta_ratio(d)       = beta/delta*               -> sqrt(6/5)        (Eq. 22)
        shortening_ratio(d) = (Delta/R0)/delta*^2 = F2(beta)/delta* -> sqrt(6/5)/3 (Eq. 14)

    all on the same break points (one interval search for all three).

    Attributes
    ----------
    end_stiffness : float  C*
    tolerance : float      relative error the table was built to
    verified_error : float largest relative error of Q*, beta and Delta found on the
                           verification grid (<= tolerance)
    errors : dict          the verified errors per quantity ("force_factor", "angle",
                           "axial_shortening")
    meta : dict            provenance (also what ``save`` writes)
    """

    q_ratio: PiecewisePolynomial
    beta_ratio: PiecewisePolynomial
    shortening_ratio: PiecewisePolynomial
    meta: dict

    def __post_init__(self) -> None:
        b = self.q_ratio.breaks
        if not (np.array_equal(b, self.beta_ratio.breaks) and np.array_equal(b, self.shortening_ratio.breaks)):
            raise ValueError("PinchTable: the three fits must share their break points")
        if self.q_ratio.domain != (0.0, 1.0):
            raise ValueError(f"PinchTable: domain must be [0, 1], got {self.q_ratio.domain}")
        self._lookup = _dyadic_lookup(b)
        # the same expressions as PiecewisePolynomial, so that the array path is
        # bit-identical to the scalar path (PiecewisePolynomial.scalar)
        self._mid = 0.5 * (b[1:] + b[:-1])
        self._inv_half = 2.0 / (b[1:] - b[:-1])
        self._fits = {"q": self.q_ratio, "b": self.beta_ratio, "s": self.shortening_ratio}

    end_stiffness = property(lambda self: self.meta["end_stiffness"])
    tolerance = property(lambda self: self.meta["tolerance"])
    verified_error = property(lambda self: self.meta["verified_error"])
    errors = property(lambda self: self.meta["errors"])
    degree = property(lambda self: self.meta["degree"])
    intervals = property(lambda self: self.meta["intervals"])

    @classmethod
    def build(cls, end_stiffness: float = 0.0, tolerance: float = 1e-9,
              degree: int = DEFAULT_DEGREE) -> "PinchTable":
        """Fit and verify a table for C* = ``end_stiffness`` (0 <= C* <=
        PINCH_MAX_STIFFNESS) to relative ``tolerance`` (in [1e-13, 1e-2]).
        Raises ValueError for bad arguments and RuntimeError if the verified error
        exceeds the tolerance.  Tables are cached per arguments."""
        if isinstance(end_stiffness, (bool, np.bool_)) or not isinstance(
                end_stiffness, (int, float, np.integer, np.floating)):
            raise ValueError(f"end_stiffness must be a real number >= 0, got {end_stiffness!r}")
        c_star = float(end_stiffness)
        if not (0.0 <= c_star <= PINCH_MAX_STIFFNESS):
            raise ValueError(f"end_stiffness must be in [0, {PINCH_MAX_STIFFNESS!r}] for a pinch "
                             f"table (use method='exact' beyond), got {end_stiffness!r}")
        tol = check_tolerance(tolerance, MIN_TOLERANCE)
        return _build_pinch_cached(c_star, tol, check_degree(degree))

    @staticmethod
    def clear_cache() -> None:
        """Forget the tables `build` has made (a test or benchmark of the build needs that)."""
        _build_pinch_cached.cache_clear()

    # -- evaluation -----------------------------------------------------------------
    def _locate(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval indices and local variables of the 1-d array d (in [0, 1])."""
        if self._lookup is None:
            return self.q_ratio.locate(d)
        n, lut = self._lookup
        k = d * n
        np.ceil(k, out=k)
        j = lut.take(k.astype(np.intp), mode="clip")
        t = d - self._mid.take(j, mode="clip")
        t *= self._inv_half.take(j, mode="clip")
        return j, t

    def _horner(self, name: str, j: np.ndarray, t: np.ndarray) -> np.ndarray:
        return self._fits[name].at(j, t)

    def evaluate(self, d: np.ndarray, needs=frozenset({"q_star", "beta", "shortening"})) -> dict[str, np.ndarray]:
        """Any of Q* ("q_star"), beta ("beta") and Delta/R0 ("shortening") at the
        1-d float64 array d of delta* values (in [0, 1], unchecked)."""
        j, t = self._locate(d)
        out = {}
        if "q_star" in needs:
            out["q_star"] = d * self._horner("q", j, t)
        if "beta" in needs:
            out["beta"] = d * self._horner("b", j, t)
        if "shortening" in needs:
            out["shortening"] = d * (d * self._horner("s", j, t))
        return out

    def q_star(self, d: np.ndarray) -> np.ndarray:
        """Q* at the 1-d float64 array d (in [0, 1], unchecked)."""
        return d * self._horner("q", *self._locate(d))

    def beta(self, d: np.ndarray) -> np.ndarray:
        """beta [rad] at the 1-d float64 array d (in [0, 1], unchecked)."""
        return d * self._horner("b", *self._locate(d))

    def shortening(self, d: np.ndarray) -> np.ndarray:
        """Delta/R0 (Eq. 14) at the 1-d float64 array d (in [0, 1], unchecked)."""
        return d * (d * self._horner("s", *self._locate(d)))

    def q_star_scalar(self, d: float) -> float:
        """Q* at one float d in [0, 1] (pure Python, no numpy call)."""
        return d * self.q_ratio.scalar(d)

    def beta_scalar(self, d: float) -> float:
        """beta at one float d in [0, 1] (pure Python)."""
        return d * self.beta_ratio.scalar(d)

    def shortening_scalar(self, d: float) -> float:
        """Delta/R0 at one float d in [0, 1] (pure Python)."""
        return d * (d * self.shortening_ratio.scalar(d))

    # -- persistence ----------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the table and its provenance to an .npz file (no pickles)."""
        return save_polynomials(path, self.meta, {"q_ratio": self.q_ratio, "beta_ratio": self.beta_ratio,
                                                  "shortening_ratio": self.shortening_ratio})

    @classmethod
    def load(cls, path: str | Path) -> "PinchTable":
        """Read a table written by `save` (checks the format version and the kind)."""
        meta, polys = load_polynomials(path, ("q_ratio", "beta_ratio", "shortening_ratio"), PINCH_KIND, "pinch")
        return cls(polys["q_ratio"], polys["beta_ratio"], polys["shortening_ratio"], meta)


_PINCH_FITTED = ("q", "b", "s")
_PINCH_QUANTITIES = {"q": ("force_factor", "q_star"), "b": ("angle", "beta"),
                     "s": ("axial_shortening", "shortening")}


def _fit_pinch(c_star: float, degree: int, target: float) -> dict[str, PiecewisePolynomial]:
    """Q*/delta*, beta/delta* and F2/delta* on [0, 1], fitted by values on shared break
    points; an interval is accepted when all three meet ``target`` (relative) at the
    check nodes."""
    def accept(x, exact, coeffs, lo, hi, at_nodes):
        t, _ = local_variable(x, lo, hi)
        err = np.zeros(x.shape[0])
        for name in _PINCH_FITTED:
            rel = np.abs(rows_at(coeffs[name], t) / exact[name] - 1.0)
            err = np.maximum(err, np.max(rel, axis=1))
        return err <= target

    breaks, coeffs, _ = adaptive_fit(lambda x, regime: _pinch_exact(x, c_star),
                                     [(0.0, 1.0, "volume")], _PINCH_FITTED, accept, degree)
    return {name: PiecewisePolynomial(breaks, coeffs[name]) for name in _PINCH_FITTED}


def _pinch_verification_grid(breaks: np.ndarray) -> np.ndarray:
    """delta* values the fit never saw (plus the end points 0 and 1, whose values the
    fit interpolates but which matter most: the limit at 0 and full pinch at 1).

    * inside every interval, at local t that are neither Chebyshev extreme points nor
      check nodes of adaptive_fit (the same offsets as the kink table's);
    * a uniform grid i/3987: the denominator is odd, so no point is a dyadic rational
      (the break points and interval midpoints are), except 0 and 1;
    * delta* = 10^-k and 1 - 10^-k, k = 1..12 (relative accuracy as delta* -> 0)."""
    pts = unseen_points(breaks)
    k = np.arange(1.0, 13.0)
    return np.unique(np.concatenate([pts.reshape(-1), np.linspace(0.0, 1.0, 3988),
                                     10.0 ** -k, 1.0 - 10.0 ** -k]))


def _verify_pinch(table: PinchTable, c_star: float) -> dict[str, float]:
    """Largest relative errors of the table's Q*, beta and Delta/R0 against the exact
    path on the verification grid (at delta* = 0 the ratios against their limits)."""
    d = _pinch_verification_grid(table.q_ratio.breaks)
    ex = _pinch_exact(d, c_star)
    tab = table.evaluate(d)
    pos = d > 0.0
    worst: dict[str, float] = {}
    for name, (quantity, key) in _PINCH_QUANTITIES.items():
        rel = np.abs(tab[key][pos] / ex[key][pos] - 1.0)
        at_zero = abs(getattr(table, {"q": "q_ratio", "b": "beta_ratio", "s": "shortening_ratio"}[name])
                      .scalar(0.0) / float(ex[name][~pos][0]) - 1.0)
        worst[quantity] = max(float(np.max(rel)), at_zero)
    # the scalar path (pure Python) does the same arithmetic as the array path, so the
    # two agree to the bit; checked on a sample, and counted into the verified error
    step = max(1, d.size // 64)
    probe = d[::step]
    scal = np.array([table.q_star_scalar(float(x)) for x in probe])
    arr = tab["q_star"][::step]
    worst["scalar_vs_array"] = float(np.max(np.abs(scal - arr) / np.where(probe > 0, np.abs(arr), 1.0)))
    worst["points"] = int(d.size)
    return worst


@functools.lru_cache(maxsize=64)
def _build_pinch_cached(c_star: float, tol: float, degree: int) -> PinchTable:
    fits = _fit_pinch(c_star, degree, SAFETY * tol)
    breaks = fits["q"].breaks
    meta = {
        "format": TABLE_FORMAT,
        "kind": PINCH_KIND,
        "end_stiffness": c_star,
        "delta_min": 0.0,
        "delta_max": 1.0,
        "tolerance": tol,
        "degree": degree,
        "intervals": int(breaks.size - 1),
        "fitted": {"q_ratio": "Q*/delta* (Eq. 20 corrected)", "beta_ratio": "beta/delta* (Eq. 19)",
                   "shortening_ratio": "(Delta/R0)/delta*^2 = F2(beta)/delta* (Eq. 14)"},
        "exact_path": f"tubefold.pinch.solve.solve_array (series of F1, F2 with {N_TERMS} terms)",
        "fit": "tubefold.fitting.adaptive_fit, piecewise Chebyshev interpolation, bisection of [0, 1]",
        "version": __version__,
        "numpy": np.__version__,
    }
    table = PinchTable(fits["q"], fits["b"], fits["s"], meta)
    errors = _verify_pinch(table, c_star)
    meta["verification_points"] = errors.pop("points")
    meta["scalar_vs_array"] = errors.pop("scalar_vs_array")  # 0.0: bit-identical
    meta["errors"] = errors
    meta["verified_error"] = max(max(errors.values()), meta["scalar_vs_array"])
    if meta["verified_error"] > tol:
        raise RuntimeError(f"pinch table for C* = {c_star!r}: verified error {meta['verified_error']:.3g} "
                           f"exceeds the tolerance {tol:.3g}")
    return table
