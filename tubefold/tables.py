"""Verified tables of the joint law: fit once, check, save, ship.

`KinkTable` holds the dimensionless kink law of one partition as piecewise
polynomials in phi (tubefold.piecewise), fitted by adaptive Chebyshev interpolation
to the exact path (tubefold.kink.law) regime by regime: [0, 1] (case a), (1, phi_x]
and (phi_x, phi_max] (cases b and c, as the partition says), so that the jumps at
phi = 1 and at the crossover fall on break points and every piece is smooth.

What the table holds (R0 = 1):
    M*(phi)                 fitted; dM*/dphi is the derivative of the same fit
    g(phi) = h(phi)/phi     fitted; h = phi g, h' = g + phi g' (Eq. 49:
                            delta/R0 = (L/2R0)(1 - cos phi) + h), so delta' is the
                            exact derivative of delta and h keeps relative accuracy
                            as phi -> 0
    V_half - pi L/2 = -(pi/2) int_0^phi M* dphi   (Eq. 51 integrated), so the
                            pressure's work p dV is exactly the joint's M dphi.
None of it depends on p, R0 or L: one table serves every tube.  Q* depends on L
through delta' = (L/2R0) sin(phi) + h'; its error is largest for the shortest tube
the partition admits, and the verification uses that one.

Verification: after the fit, the table is compared with the exact path on a grid the
fit never saw (a uniform grid, points inside every interval away from the fitting
and check nodes, and points approaching 0, 1 and the crossover from both sides).
The largest relative errors of M* and Q* are stored as ``verified_error`` and must not
exceed the tolerance; the build raises otherwise.

`PinchTable` does the same for the volume solution of the blade pinch (Sec. 4.1,
tubefold.pinch) at one end stiffness C*: Q*/delta*, beta/delta* and
(Delta/R0)/delta*^2 on 0 <= delta* <= 1, one regime, fitted with the same
`adaptive_fit` and verified against the exact solve on points the fit never saw.
It serves ``PinchLaw(..., method="table")``.
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .kink import geometry, volume
from .kink.law import PARTITIONS, _case_law, crossover_angle
from .piecewise import TABLE_FORMAT, PiecewisePolynomial, PiecewiseSet, Shift, load_table

__all__ = ["KinkTable", "PinchTable", "adaptive_fit", "DEFAULT_DEGREE", "PINCH_MAX_STIFFNESS"]

#: Polynomial degree per interval.  Measured for the minimum-energy table at
#: tolerance 1e-9 (intervals, coefficients of M*): degree 6: 29, 232; 8: 17, 170;
#: 10: 12, 144; 12: 11, 154; 14: 11, 176.  Degree 10 needs the fewest coefficients.
DEFAULT_DEGREE = 10
_SAFETY = 0.25  # the fit must meet SAFETY * tolerance at its check nodes
_MIN_WIDTH = 1e-13  # intervals are not split below this width
_MAX_INTERVALS = 2000


def _cheb_points(k: int) -> np.ndarray:
    """Chebyshev extreme points cos(pi j / k), j = 0..k, ascending, in [-1, 1]."""
    return np.cos(np.pi * np.arange(k, -1, -1) / k)


def _check_points(k: int) -> np.ndarray:
    """Points half-way (in angle) between the Chebyshev extreme points, and points
    close to both ends (where a regime boundary may hide a weak singularity: near
    phi = 1, d2M/dphi2 grows like log|1 - phi|)."""
    near = 1.0 - 10.0 ** -np.arange(3.0, 13.0, 3.0)
    return np.sort(np.concatenate([np.cos(np.pi * (np.arange(k, 0, -1) - 0.5) / k), near, -near]))


def _monomial_coeffs(values: np.ndarray, k: int) -> np.ndarray:
    """Coefficients (highest power first, local t in [-1, 1]) of the degree-k
    polynomial interpolating ``values`` (shape (..., k+1)) at _cheb_points(k)."""
    cheb = np.polynomial.chebyshev.chebfit(_cheb_points(k), values.T, k)  # (k+1, ...)
    mono = np.polynomial.chebyshev.cheb2poly(cheb) if cheb.ndim == 1 else \
        np.stack([np.polynomial.chebyshev.cheb2poly(cheb[:, i]) for i in range(cheb.shape[1])])
    return np.atleast_2d(mono)[..., ::-1]


def _horner(coeffs: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Row-wise Horner: coeffs (m, k+1) highest power first, t (m, n) -> (m, n)."""
    acc = coeffs[:, :1] + 0.0 * t
    for j in range(1, coeffs.shape[-1]):
        acc = acc * t + coeffs[:, j:j + 1]
    return acc


def adaptive_fit(evaluate, intervals, names, accept, degree: int = DEFAULT_DEGREE):
    """Fit piecewise polynomials of ``degree`` to the functions ``names`` by bisection.

    ``intervals``: list of (lo, hi, regime); ``evaluate(x, regime)`` returns a dict
    of arrays, at least one for every name (exact values at the 1-d array x);
    ``accept(x, exact, fitted_coeffs, lo, hi, at_nodes)`` returns True where an
    interval's fit is good enough (called with the check nodes x and the exact values
    there, shapes (m, n_check), for all pending intervals of one regime at once;
    ``at_nodes`` has the exact values at the fitting nodes, the first being lo).  Returns (breaks, {name: coeffs}, regimes of the
    intervals), in order.
    """
    k = degree
    tc, tk = _cheb_points(k), _check_points(k)
    done = []
    pending = list(intervals)
    while pending:
        if len(done) + len(pending) > _MAX_INTERVALS:
            raise RuntimeError(f"adaptive_fit: more than {_MAX_INTERVALS} intervals needed; "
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
            coeffs = {n: _monomial_coeffs(exact[n][:, : k + 1], k) for n in names}
            ok = accept(xk, {n: v[:, k + 1:] for n, v in exact.items()}, coeffs, lo, hi,
                        {n: v[:, : k + 1] for n, v in exact.items()})
            for i, (a, b) in enumerate(group):
                if ok[i] or b - a < _MIN_WIDTH:
                    done.append((a, b, regime, {n: coeffs[n][i] for n in names}))
                else:
                    m = 0.5 * (a + b)
                    next_pending += [(a, m, regime), (m, b, regime)]
        pending = next_pending
    done.sort(key=lambda d: d[0])
    breaks = np.array([d[0] for d in done] + [done[-1][1]])
    return breaks, {n: np.array([d[3][n] for d in done]) for n in names}, [d[2] for d in done]


def _regimes(partition: str, phi_max: float) -> list[tuple[float, float, str]]:
    """The smooth pieces of the law: (lo, hi, case of Fig. 8)."""
    one = geometry.KINK_CONTACT_ANGLE
    if phi_max <= one:
        return [(0.0, phi_max, "a")]
    if partition == "straight":
        return [(0.0, one, "a"), (one, phi_max, "b")]
    if partition == "wrinkled":
        return [(0.0, one, "a"), (one, phi_max, "c")]
    phi_x = crossover_angle()
    if phi_max <= phi_x:
        return [(0.0, one, "a"), (one, phi_max, "b")]
    return [(0.0, one, "a"), (one, phi_x, "b"), (phi_x, phi_max, "c")]


def _exact(x: np.ndarray, case: str, stiffness: bool = False) -> dict[str, np.ndarray]:
    """Exact dimensionless law of one case: m, g = h/phi, dh (and dm)."""
    m, h, dh, _, dm = _case_law(x, case, volume.DEFAULT_NODES, False, stiffness)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(x > 0.0, h / np.where(x > 0.0, x, 1.0), dh)
    out = {"m": m, "g": g, "dh": dh}
    if stiffness:
        out["dm"] = dm
    return out


@dataclass
class KinkTable:
    """A verified piecewise-polynomial table of the dimensionless kink law.

    Attributes
    ----------
    partition : str
    phi_max : float        upper end of the table [rad] (the lower end is 0)
    tolerance : float      relative error the table was built to
    verified_error : float largest relative error of M* and Q* found on the
                           verification grid (<= tolerance)
    errors : dict          the verified errors per quantity ("moment_factor",
                           "force_factor", "end_displacement", "stiffness")
    meta : dict            provenance (also what ``save`` writes)
    """

    moment: PiecewisePolynomial
    ratio: PiecewisePolynomial
    meta: dict
    _slope: PiecewisePolynomial = field(init=False, repr=False)
    _volume: PiecewisePolynomial = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._slope = self.moment.derivative()
        self._shift = Shift(self.ratio)
        self._shift_slope = self.ratio.times_x().derivative()
        # M* and Q* in one pass share the interval search when the break points agree
        self._shared = np.array_equal(self.moment.breaks, self.ratio.breaks)
        self._m_dh = PiecewiseSet((self.moment, self._shift_slope)) if self._shared else None
        self._part_map = None
        self._volume = self.moment.antiderivative(-0.5 * math.pi)

    partition = property(lambda self: self.meta["partition"])
    phi_max = property(lambda self: self.meta["phi_max"])
    tolerance = property(lambda self: self.meta["tolerance"])
    verified_error = property(lambda self: self.meta["verified_error"])
    errors = property(lambda self: self.meta["errors"])
    crossover = property(lambda self: self.meta["crossover"])

    @classmethod
    def build(cls, partition: str = "minimum-energy", tolerance: float = 1e-9,
              phi_max: float | None = None, degree: int = DEFAULT_DEGREE) -> "KinkTable":
        """Fit and verify a table for ``partition`` on [0, phi_max].

        ``phi_max`` defaults to pi/2 (wrinkled, minimum-energy); the straight
        partition needs an explicit phi_max < pi/2 (its moment grows without bound
        as phi -> pi/2; `tubefold.kink.geometry.straight_domain_end` gives the end
        of its domain for a given L/R0).  Tables are cached per arguments.
        """
        if partition not in PARTITIONS:
            raise ValueError(f"partition must be one of {', '.join(PARTITIONS)}; got {partition!r}")
        tol = float(tolerance)
        # The fit must meet 0.25 tol against the exact path, whose own error is ~1e-14:
        # measured, 1e-11 builds for every partition, 1e-12 not (near phi = 0).
        if not (1e-11 <= tol <= 1e-2):
            raise ValueError(f"tolerance must be in [1e-11, 1e-2], got {tolerance!r}")
        if phi_max is None:
            if partition == "straight":
                raise ValueError("the straight partition's table needs phi_max < pi/2 "
                                 "(e.g. tubefold.kink.geometry.straight_domain_end(L/R0))")
            phi_max = geometry.HALF_PI
        phi_max = float(phi_max)
        top = geometry.HALF_PI if partition != "straight" else np.nextafter(geometry.HALF_PI, 0.0)
        if not (0.0 < phi_max <= top):
            raise ValueError(f"phi_max must be in (0, {top!r}] rad for the {partition} partition, "
                             f"got {phi_max!r}")
        if not (isinstance(degree, (int, np.integer)) and 2 <= degree <= 16):
            raise ValueError(f"degree must be an integer in [2, 16], got {degree!r}")
        return _build_cached(partition, tol, phi_max, int(degree))

    # -- evaluation -----------------------------------------------------------------
    def _parts(self):
        if self._part_map is None:
            self._part_map = {"m": self.moment, "dm": self._slope, "h": self._shift,
                              "dh": self._shift_slope, "v": self._volume}
        return self._part_map

    def evaluate(self, phi: np.ndarray, needs=frozenset({"m", "h", "dh"})) -> dict[str, np.ndarray]:
        """The parts ``needs`` of the dimensionless law at the angles ``phi`` (in
        [0, phi_max], unchecked): m = M*, dm = dM*/dphi, h and dh of Eq. (49), v =
        V_half - pi L/2 (all R0 = 1), the keys of tubefold.kink.law.dimensionless_law."""
        parts = self._parts()
        if self._shared and "m" in needs and "dh" in needs:
            j, t = self.moment.locate(phi)
            out = {"m": self.moment.at(j, t), "dh": self._shift_slope.at(j, t)}
            out.update((k, parts[k](phi)) for k in needs if k not in out)
            return out
        return {k: parts[k](phi) for k in needs}

    def scalar(self, phi: float, needs=frozenset({"m", "dm", "h", "dh"})) -> dict[str, float]:
        """The same for one float (pure Python, no numpy call)."""
        parts = self._parts()
        if self._shared and "m" in needs and "dh" in needs:
            m, dh = self._m_dh.scalar(phi)
            out = {"m": m, "dh": dh}
            for k in needs:
                if k not in out:
                    out[k] = parts[k].scalar(phi)
            return out
        return {k: parts[k].scalar(phi) for k in needs}



    # -- persistence ----------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the table and its provenance to an .npz file (no pickles)."""
        path = Path(path)
        arrays = {**self.moment.to_arrays("moment"), **self.ratio.to_arrays("ratio")}
        np.savez(path, meta=np.array(json.dumps(self.meta)), **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> "KinkTable":
        """Read a table written by `save` (checks the format version)."""
        data = load_table(path)
        return cls(data["moment"], data["shift"].g, data["meta"])


def _verification_grid(breaks: np.ndarray, regimes_: list, phi_max: float) -> dict[str, np.ndarray]:
    """Angles the fit never saw, grouped by case."""
    inner = np.array([-0.913, -0.571, -0.207, 0.111, 0.463, 0.789, 0.977])  # not Chebyshev nodes
    lo, hi = breaks[:-1], breaks[1:]
    pts = (0.5 * (lo + hi))[:, None] + (0.5 * (hi - lo))[:, None] * inner
    cases = np.repeat(np.array(regimes_), inner.size)
    grid = {c: [pts.reshape(-1)[cases == c]] for c in set(regimes_)}
    uniform = np.linspace(0.0, phi_max, 4001)
    edges = 10.0 ** -np.arange(1, 13)
    for lo_r, hi_r, case in _regime_spans(breaks, regimes_):
        sel = uniform[(uniform > lo_r) & (uniform <= hi_r)] if lo_r > 0 else uniform[uniform <= hi_r]
        near = np.concatenate([lo_r + edges * (hi_r - lo_r), hi_r - edges * (hi_r - lo_r), [hi_r]])
        grid[case] += [sel, near[(near > lo_r) & (near <= hi_r)]]
    return {c: np.unique(np.concatenate(v)) for c, v in grid.items()}


def _regime_spans(breaks, regimes_):
    spans = []
    for j, case in enumerate(regimes_):
        if spans and spans[-1][2] == case:
            spans[-1][1] = breaks[j + 1]
        else:
            spans.append([breaks[j], breaks[j + 1], case])
    return [tuple(s) for s in spans]


def _local(x: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Local variable t in [-1, 1] of each row's interval, and the half widths."""
    half = 0.5 * (hi - lo)
    return (x - (0.5 * (lo + hi))[:, None]) / half[:, None], half[:, None]


def _fit_moment(regimes_, degree: int, target: float) -> tuple[PiecewisePolynomial, list]:
    """M*(phi) as the antiderivative of a piecewise fit of dM*/dphi.

    Fitting the slope and integrating keeps dM*/dphi accurate where the intervals
    must be short: near phi = 1, dM*/dphi behaves like |1 - phi| log|1 - phi|, and the
    derivative of a fit of M* itself would amplify rounding by k^2 / width there.
    Each regime starts from the exact M* at its lower end.
    """
    def accept(x, exact, coeffs, lo, hi, at_nodes):
        t, half = _local(x, lo, hi)
        c = coeffs["dm"]
        dm = _horner(c, t)
        k = c.shape[1] - 1
        integ = np.concatenate([c / np.arange(k + 1, 0, -1), np.zeros((c.shape[0], 1))], axis=1)
        m = at_nodes["m"][:, :1] + half * (_horner(integ, t) - _horner(integ, np.full_like(t[:, :1], -1.0)))
        err = np.maximum(np.abs(dm - exact["dm"]) / np.maximum(np.abs(exact["dm"]), 1.0),
                         np.abs(m - exact["m"]) / np.abs(exact["m"]))
        return np.max(err, axis=1) <= target

    breaks, coeffs, regimes_of = adaptive_fit(lambda x, case: _exact(x, case, stiffness=True),
                                              regimes_, ("dm",), accept, degree)
    slope = PiecewisePolynomial(breaks, coeffs["dm"])
    restarts = {}
    for j, case in enumerate(regimes_of):
        if j == 0 or case != regimes_of[j - 1]:
            restarts[j] = float(_exact(np.array([breaks[j]]), case)["m"][0])
    return slope.antiderivative(1.0, restarts), regimes_of


def _fit_ratio(intervals, degree: int, target: float, lam_v: float) -> PiecewisePolynomial:
    """g(phi) = h(phi)/phi, fitted by values; h = phi g is checked relative to delta
    and h' = g + phi g' relative to delta' = (lam_v/2) sin(phi) + h' (it sets Q*)."""
    def accept(x, exact, coeffs, lo, hi, at_nodes):
        t, half = _local(x, lo, hi)
        c = coeffs["g"]
        g = _horner(c, t)
        dg = _horner(c[:, :-1] * np.arange(c.shape[1] - 1, 0, -1), t) / half
        slope = 0.5 * lam_v * np.sin(x) + exact["dh"]
        # h = phi g relative to delta/R0 = (lam_v/2)(1 - cos phi) + h (g itself
        # vanishes at pi/2 in case (c)); h' relative to delta'
        delta = lam_v * np.sin(0.5 * x) ** 2 + x * exact["g"]
        err = np.maximum(x * np.abs(g - exact["g"]) / np.where(x > 0.0, np.abs(delta), 1.0),
                         np.abs(g + x * dg - exact["dh"]) / np.abs(slope))
        return np.max(err, axis=1) <= target

    breaks, coeffs, _ = adaptive_fit(lambda x, case: _exact(x, case), intervals, ("g",), accept, degree)
    return PiecewisePolynomial(breaks, coeffs["g"])


@functools.lru_cache(maxsize=32)
def _build_cached(partition: str, tol: float, phi_max: float, degree: int) -> KinkTable:
    phi_x = crossover_angle()
    lam_min = geometry.min_slenderness(partition, phi_max, phi_x)
    # Q* is verified for L/R0 >= lam_v.  Its relative error is that of
    # delta' = (L/2R0) sin(phi) + h', which only shrinks as L grows; at the shortest
    # tube the kink fits in, delta' vanishes at phi_max (the kink region reaches the
    # tube end) and Q* is unbounded there, so the check uses twice that length.
    lam_v = 2.0 * lam_min
    target = _SAFETY * tol
    regimes_ = _regimes(partition, phi_max)
    moment, regimes_of = _fit_moment(regimes_, degree, target)
    # g is smooth in each regime: fitted on its own (wider) intervals, then re-expanded
    # exactly onto the union of both sets of break points, so that M* and h' share the
    # interval search and no derivative is taken of a fit on a needlessly narrow interval
    ratio = _fit_ratio(regimes_, degree, target, lam_v)
    union = np.union1d(moment.breaks, ratio.breaks)
    moment, ratio = moment.refined(union), ratio.refined(union)
    regimes_of = [next(c for lo, hi, c in regimes_ if lo <= 0.5 * (a + b) <= hi)
                  for a, b in zip(union[:-1], union[1:])]
    meta = {
        "format": TABLE_FORMAT,
        "kind": "tubefold kink law (dimensionless, R0 = 1)",
        "partition": partition,
        "phi_min": 0.0,
        "phi_max": phi_max,
        "tolerance": tol,
        "degree": degree,
        "intervals": {"moment": int(moment.breaks.size - 1), "ratio": int(ratio.breaks.size - 1)},
        "crossover": phi_x,
        "min_slenderness": lam_min,
        "verified_at_slenderness": lam_v,
        "quadrature_nodes": volume.DEFAULT_NODES,
        "version": __version__,
        "numpy": np.__version__,
        "regimes": [list(r) for r in regimes_],
    }
    table = KinkTable(moment, ratio, meta)
    errors = _verify(table, moment.breaks, regimes_of, phi_max, lam_v)
    meta["verification_points"] = errors.pop("points")
    meta["errors"] = errors
    meta["verified_error"] = max(errors["moment_factor"], errors["force_factor"])
    if meta["verified_error"] > tol:
        raise RuntimeError(f"kink table for {partition}: verified error {meta['verified_error']:.3g} "
                           f"exceeds the tolerance {tol:.3g}")
    return table


def _verify(table: KinkTable, breaks, regimes_, phi_max: float, lam: float) -> dict[str, float]:
    """Largest relative errors of the table against the exact path, on fresh angles."""
    worst = dict.fromkeys(("moment_factor", "force_factor", "end_displacement", "stiffness"), 0.0)
    count = 0
    for case, x in _verification_grid(breaks, regimes_, phi_max).items():
        ex = _exact(x, case, stiffness=True)
        # The table's own lookup puts a break point into the lower regime, as the law
        # does; evaluating each regime's points on that regime's pieces:
        tab = table.evaluate(x, frozenset({"m", "dm", "h", "dh"}))
        h_ex = x * ex["g"]
        d_ex = lam * np.sin(0.5 * x) ** 2 + h_ex
        d_tab = lam * np.sin(0.5 * x) ** 2 + tab["h"]
        q_ex = ex["m"] / (0.5 * lam * np.sin(x) + ex["dh"])
        q_tab = tab["m"] / (0.5 * lam * np.sin(x) + tab["dh"])
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = {
                "moment_factor": np.abs(tab["m"] / ex["m"] - 1.0),
                "force_factor": np.abs(q_tab / q_ex - 1.0),
                "end_displacement": np.where(x > 0, np.abs(d_tab - d_ex) / np.where(x > 0, d_ex, 1.0), 0.0),
                "stiffness": np.abs(tab["dm"] - ex["dm"]) / np.maximum(np.abs(ex["dm"]), 1.0),
            }
        for name, r in rel.items():
            worst[name] = max(worst[name], float(np.max(r)))
        count += x.size
    worst["points"] = count
    return worst


# ======================================================================================
# The pinch law (Sec. 4.1): a verified table of the volume solution
# ======================================================================================

#: Largest C* a pinch table is built for.  The volume solution passes from
#: beta ~ sqrt(6/5) delta* (Eq. 22) to beta ~ (18 delta* / (5 C*))^(1/3) near
#: delta* ~ 1.7 / sqrt(C*); the fit must resolve that scale, and intervals are not
#: split below _MIN_WIDTH = 1e-13.  Measured: C* = 1e20 needs 66 intervals at tolerance
#: 1e-9 and 135 at 1e-13 (0.2 s)
#: and meets 1e-13; beyond, use method="exact" (the exact path has no limit).
PINCH_MAX_STIFFNESS = 1e20
PINCH_KIND = "tubefold pinch law (volume solution, dimensionless, R0 = 1)"
#: Look-up of the interval by a uniform grid of 2^m cells (array path) when the break
#: points are multiples of 2^-m (they are: adaptive_fit bisects [0, 1]) and m <= this.
_LUT_MAX_BITS = 16


def _pinch_exact(d: np.ndarray, c_star: float) -> dict[str, np.ndarray]:
    """The exact volume solution (tubefold.pinch) as the three smooth ratios the table
    fits: q = Q*/delta*, b = beta/delta*, s = (Delta/R0)/delta*^2 = F2(beta)/delta*,
    with their limits (Eqs. 22-23) at delta* = 0.  Also the raw Q*, beta, Delta/R0."""
    from . import pinch  # deferred: pinch imports this module lazily for method="table"

    beta, q = pinch._solve_array(d, c_star)
    f2 = beta * pinch._scaled_series(beta * beta)[3]  # F2(beta), as PinchLaw.axial_shortening
    pos = d > 0.0
    safe = np.where(pos, d, 1.0)
    slope = pinch.SERIES_ANGLE_SLOPE
    return {
        "q": np.where(pos, q / safe, pinch.SERIES_SLOPE),  # Q* -> (4/3) sqrt(6/5) delta*, Eq. (23)
        "b": np.where(pos, beta / safe, slope),  # beta -> sqrt(6/5) delta*, Eq. (22)
        "s": np.where(pos, f2 / safe, slope / 3.0),  # F2 -> beta / 3
        "q_star": q, "beta": beta, "shortening": d * f2,
    }


def _check_tolerance(tolerance: object) -> float:
    """``tolerance`` as a float in [1e-13, 1e-2], or ValueError."""
    if isinstance(tolerance, (bool, np.bool_)) or not isinstance(tolerance, (int, float, np.integer, np.floating)):
        raise ValueError(f"tolerance must be a real number in [1e-13, 1e-2], got {tolerance!r}")
    tol = float(tolerance)
    if not (1e-13 <= tol <= 1e-2):  # also rejects NaN
        raise ValueError(f"tolerance must be in [1e-13, 1e-2], got {tolerance!r}")
    return tol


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
        self._cols = {name: [np.ascontiguousarray(p.coeffs[:, i]) for i in range(p.coeffs.shape[1])]
                      for name, p in (("q", self.q_ratio), ("b", self.beta_ratio), ("s", self.shortening_ratio))}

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
        tol = _check_tolerance(tolerance)
        if isinstance(degree, (bool, np.bool_)) or not (
                isinstance(degree, (int, np.integer)) and 2 <= degree <= 16):
            raise ValueError(f"degree must be an integer in [2, 16], got {degree!r}")
        return _build_pinch_cached(c_star, tol, int(degree))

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
        # np.take with out= and the default mode="raise" buffers its output (numpy
        # docs); mode="clip" does not: j is in range, so the result is the same.
        cols = self._cols[name]
        acc = cols[0].take(j, mode="clip")
        buf = np.empty_like(acc)
        for col in cols[1:]:
            acc *= t
            acc += col.take(j, out=buf, mode="clip")
        return acc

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
        path = Path(path)
        arrays = {**self.q_ratio.to_arrays("q_ratio"), **self.beta_ratio.to_arrays("beta_ratio"),
                  **self.shortening_ratio.to_arrays("shortening_ratio")}
        np.savez(path, meta=np.array(json.dumps(self.meta)), **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> "PinchTable":
        """Read a table written by `save` (checks the format version and the kind)."""
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if meta.get("format") != TABLE_FORMAT:
                raise ValueError(f"{path}: table format {meta.get('format')!r}, expected {TABLE_FORMAT}")
            if meta.get("kind") != PINCH_KIND:
                raise ValueError(f"{path}: not a pinch table (kind {meta.get('kind')!r})")
            parts = [PiecewisePolynomial.from_arrays(data, p) for p in ("q_ratio", "beta_ratio", "shortening_ratio")]
        return cls(*parts, meta)


_PINCH_FITTED = ("q", "b", "s")
_PINCH_QUANTITIES = {"q": ("force_factor", "q_star"), "b": ("angle", "beta"),
                     "s": ("axial_shortening", "shortening")}


def _fit_pinch(c_star: float, degree: int, target: float) -> dict[str, PiecewisePolynomial]:
    """Q*/delta*, beta/delta* and F2/delta* on [0, 1], fitted by values on shared break
    points; an interval is accepted when all three meet ``target`` (relative) at the
    check nodes."""
    def accept(x, exact, coeffs, lo, hi, at_nodes):
        t, _ = _local(x, lo, hi)
        err = np.zeros(x.shape[0])
        for name in _PINCH_FITTED:
            rel = np.abs(_horner(coeffs[name], t) / exact[name] - 1.0)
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
    inner = np.array([-0.913, -0.571, -0.207, 0.111, 0.463, 0.789, 0.977])
    lo, hi = breaks[:-1], breaks[1:]
    pts = (0.5 * (lo + hi))[:, None] + (0.5 * (hi - lo))[:, None] * inner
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
    from .pinch import _N_TERMS  # provenance of the exact path (deferred import, see _pinch_exact)

    fits = _fit_pinch(c_star, degree, _SAFETY * tol)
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
        "exact_path": f"tubefold.pinch._solve_array (series of F1, F2 with {_N_TERMS} terms)",
        "fit": "tubefold.tables.adaptive_fit, piecewise Chebyshev interpolation, bisection of [0, 1]",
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
