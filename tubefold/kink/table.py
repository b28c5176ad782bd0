"""KinkTable: a verified piecewise-polynomial table of the dimensionless kink law
(docs/theory.md §8).

The law of one partition is fitted (tubefold.fitting) to its exact solution
(tubefold.kink.exact) regime by regime: [0, 1] (case a), (1, phi_x] and
(phi_x, phi_max] (cases b and c, as the partition says), so that the jumps at phi = 1
and at the crossover fall on break points and every piece is smooth.

What the table holds (R0 = 1):
    M*(phi)                 the antiderivative of a fit of dM*/dphi, restarted at
                            each regime from the exact M*; dM*/dphi is its derivative
    g(phi) = h(phi)/phi     fitted; h = phi g, h' = (phi g)' (Eq. 49:
                            delta/R0 = (L/2R0)(1 - cos phi) + h), so delta' is the
                            exact derivative of delta and h keeps relative accuracy
                            as phi -> 0
    V_half - pi L/2 = -(pi/2) int_0^phi M* dphi   (Eq. 51 integrated), so the
                            pressure's work p dV is exactly the joint's M dphi.
None of it depends on p, R0 or L: one table serves every tube.  Q* depends on L
through delta' = (L/2R0) sin(phi) + h'; its error is largest for the shortest tube
the partition admits, and the verification uses twice that length.  The straight
partition's domain depends on L (it ends where the kink region fills the half tube), so
its one table (every straight law's, the FMUs' too) reaches
straight_domain_end(STRAIGHT_TABLE_SLENDERNESS), and h' and Q* are checked angle by
angle for twice the shortest tube that reaches the angle.

Verification: after the fit, the table is compared with the exact law on points the
fit never saw (inside every interval, a uniform grid, and points approaching 0, 1
and the crossover from both sides).  The largest relative errors of M* and Q* are
stored as ``verified_error`` and must not exceed the tolerance; the build raises
otherwise.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..fitting import (DEFAULT_DEGREE, SAFETY, adaptive_fit, check_degree, check_tolerance,
                       local_variable, rows_at, unseen_points, approach_points)
from ..piecewise import TABLE_FORMAT, PiecewisePolynomial, PiecewiseSet, load_polynomials, save_polynomials
from . import geometry, volume
from .exact import check_partition, crossover_angle, fitted_parts, regimes

__all__ = ["KinkTable", "KIND", "MIN_TOLERANCE", "MIN_LAST_REGIME", "STRAIGHT_TABLE_SLENDERNESS", "table_extent"]

#: The ``kind`` of a kink table file.
KIND = "tubefold kink law (dimensionless, R0 = 1)"
#: Smallest tolerance a kink table is built to: the fit must meet 0.25 tol against the
#: exact law, whose own error is ~1e-14 (1e-12 does not build near phi = 0).
MIN_TOLERANCE = 1e-11
#: Narrowest last regime of a table [rad]; see table_extent.
MIN_LAST_REGIME = 0.1
#: The straight partition's one table ends where the kink region fills the half tube of
#: this L/R0 (its moment grows without bound as phi -> pi/2): every straight law of a tube
#: up to that slenderness evaluates the same table (KinkLaw, JointLaw.from_tube and both
#: FMUs alike); a more slender tube gets a table of its own domain.
STRAIGHT_TABLE_SLENDERNESS = 1.0e4
#: The parts a table evaluates: m = M*, dm = dM*/dphi, h and dh of Eq. (49), and
#: v = V_half - pi L/2 (all R0 = 1); the keys of tubefold.kink.exact.dimensionless_law.
PARTS = ("m", "dm", "h", "dh", "v")
_FUSED = {"m": 0, "dm": 1, "h": 2, "dh": 3}  # positions in the fused set (h: g, times phi)


def table_extent(partition: str, phi_max: float) -> float:
    """Upper end of the table that serves a law on [0, phi_max]: phi_max, unless the
    last regime of the table, (1, phi_max] or (crossover, phi_max], would be narrower
    than MIN_LAST_REGIME; then the table reaches MIN_LAST_REGIME beyond its start.

    The table gets h' by differentiating its fit of h/phi, which amplifies the rounding
    of the fitted values by ~degree^2 / (interval width); on a narrow regime bisection
    only makes that worse (tests/test_stress.py has the cases that failed).
    """
    if partition == "straight":
        return max(phi_max, geometry.straight_domain_end(STRAIGHT_TABLE_SLENDERNESS))
    starts = [geometry.KINK_CONTACT_ANGLE]
    if partition == "minimum-energy":
        starts.append(crossover_angle())
    for lo in starts:
        if lo < phi_max < lo + MIN_LAST_REGIME:
            return lo + MIN_LAST_REGIME  # < 1.31 < pi/2, inside every partition's domain
    return phi_max


@dataclass
class KinkTable:
    """A verified piecewise-polynomial table of the dimensionless kink law.

    Attributes
    ----------
    moment : PiecewisePolynomial   M*(phi)
    ratio : PiecewisePolynomial    g(phi) = h(phi)/phi, on the same break points
    meta : dict            provenance (also what ``save`` writes)
    partition : str
    phi_max : float        upper end of the table [rad] (the lower end is 0)
    tolerance : float      relative error the table was built to
    verified_error : float largest relative error of M* and Q* found on the
                           verification grid (<= tolerance)
    errors : dict          the verified errors per quantity ("moment_factor",
                           "force_factor", "end_displacement", "stiffness")
    """

    moment: PiecewisePolynomial
    ratio: PiecewisePolynomial
    meta: dict
    _fused: PiecewiseSet = field(init=False, repr=False)
    _m_dh: PiecewiseSet = field(init=False, repr=False)
    _volume: PiecewisePolynomial = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # M*, dM*/dphi, g and h' = (phi g)': one interval search for all of them
        shift_slope = self.ratio.times_x().derivative()
        self._fused = PiecewiseSet((self.moment, self.moment.derivative(), self.ratio, shift_slope))
        self._m_dh = PiecewiseSet((self.moment, shift_slope))  # M* and Q*: two polynomials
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
        """Fit and verify a table for ``partition`` on [0, phi_max], to relative
        ``tolerance`` in [MIN_TOLERANCE, 1e-2].

        ``phi_max`` defaults to pi/2 (wrinkled, minimum-energy); the straight
        partition needs an explicit phi_max < pi/2 (its moment grows without bound
        as phi -> pi/2; `tubefold.kink.geometry.straight_domain_end` gives the end
        of its domain for a given L/R0).  Tables are cached per arguments.
        """
        check_partition(partition)
        tol = check_tolerance(tolerance, MIN_TOLERANCE)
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
        return _build_cached(partition, tol, phi_max, check_degree(degree))

    @staticmethod
    def clear_cache() -> None:
        """Forget the tables `build` has made (a benchmark of the build time needs that)."""
        _build_cached.cache_clear()

    # -- evaluation -----------------------------------------------------------------
    def evaluate(self, phi: np.ndarray, needs=frozenset({"m", "h", "dh"})) -> dict[str, np.ndarray]:
        """The parts ``needs`` (of PARTS) of the dimensionless law at the angles ``phi``
        (a 1-d array in [0, phi_max], unchecked)."""
        out = {}
        fused = [k for k in needs if k in _FUSED]
        if fused:
            members = self._fused.members
            j, t = members[0].locate(phi)
            for k in fused:
                out[k] = members[_FUSED[k]].at(j, t)
            if "h" in out:
                out["h"] = phi * out["h"]
        if "v" in needs:
            out["v"] = self._volume(phi)
        return out

    def scalar(self, phi: float, needs=frozenset({"m", "dm", "h", "dh"})) -> dict[str, float]:
        """The same for one float (pure Python, no numpy call)."""
        if needs == _M_ONLY:
            return {"m": self.moment.scalar(phi)}
        if needs == _V_ONLY:
            return {"v": self._volume.scalar(phi)}
        if needs <= _M_DH:
            m, dh = self._m_dh.scalar(phi)
            return {"m": m, "dh": dh}
        m, dm, g, dh = self._fused.scalar(phi)
        out = {"m": m, "dm": dm, "h": phi * g, "dh": dh}
        if "v" in needs:
            out["v"] = self._volume.scalar(phi)
        return out

    # -- persistence ----------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the table and its provenance to an .npz file (no pickles)."""
        return save_polynomials(path, self.meta, {"moment": self.moment, "ratio": self.ratio})

    @classmethod
    def load(cls, path: str | Path) -> "KinkTable":
        """Read a table written by `save` (checks the format version and the kind)."""
        meta, polys = load_polynomials(path, ("moment", "ratio"), KIND)
        return cls(polys["moment"], polys["ratio"], meta)


_M_ONLY, _V_ONLY, _M_DH = frozenset({"m"}), frozenset({"v"}), frozenset({"m", "dh"})


def _fit_moment(regimes_, degree: int, target: float) -> tuple[PiecewisePolynomial, list]:
    """M*(phi) as the antiderivative of a piecewise fit of dM*/dphi.

    Fitting the slope and integrating keeps dM*/dphi accurate where the intervals
    must be short: near phi = 1, dM*/dphi behaves like |1 - phi| log|1 - phi|, and the
    derivative of a fit of M* itself would amplify rounding by k^2 / width there.
    Each regime starts from the exact M* at its lower end.
    """
    def accept(x, exact, coeffs, lo, hi, at_nodes):
        t, half = local_variable(x, lo, hi)
        c = coeffs["dm"]
        dm = rows_at(c, t)
        k = c.shape[1] - 1
        integ = np.concatenate([c / np.arange(k + 1, 0, -1), np.zeros((c.shape[0], 1))], axis=1)
        m = at_nodes["m"][:, :1] + half * (rows_at(integ, t) - rows_at(integ, np.full_like(t[:, :1], -1.0)))
        err = np.maximum(np.abs(dm - exact["dm"]) / np.maximum(np.abs(exact["dm"]), 1.0),
                         np.abs(m - exact["m"]) / np.abs(exact["m"]))
        return np.max(err, axis=1) <= target

    breaks, coeffs, regimes_of = adaptive_fit(lambda x, case: fitted_parts(x, case, stiffness=True),
                                              regimes_, ("dm",), accept, degree)
    slope = PiecewisePolynomial(breaks, coeffs["dm"])
    restarts = {}
    for j, case in enumerate(regimes_of):
        if j == 0 or case != regimes_of[j - 1]:
            restarts[j] = float(fitted_parts(np.array([breaks[j]]), case)["m"][0])
    return slope.antiderivative(1.0, restarts), regimes_of


def _fit_ratio(intervals, degree: int, target: float, lam_v) -> PiecewisePolynomial:
    """g(phi) = h(phi)/phi, fitted by values; h = phi g is checked relative to delta
    and h' = g + phi g' relative to delta' = (lam_v/2) sin(phi) + h' (it sets Q*);
    ``lam_v(phi)``: the slenderness of the check."""
    def accept(x, exact, coeffs, lo, hi, at_nodes):
        t, half = local_variable(x, lo, hi)
        c = coeffs["g"]
        g = rows_at(c, t)
        dg = rows_at(c[:, :-1] * np.arange(c.shape[1] - 1, 0, -1), t) / half
        lam = lam_v(x)
        slope = 0.5 * lam * np.sin(x) + exact["dh"]
        # h = phi g relative to delta/R0 = (lam_v/2)(1 - cos phi) + h (g itself
        # vanishes at pi/2 in case (c)); h' relative to delta'
        delta = lam * np.sin(0.5 * x) ** 2 + x * exact["g"]
        err = np.maximum(x * np.abs(g - exact["g"]) / np.where(x > 0.0, np.abs(delta), 1.0),
                         np.abs(g + x * dg - exact["dh"]) / np.abs(slope))
        return np.max(err, axis=1) <= target

    breaks, coeffs, _ = adaptive_fit(lambda x, case: fitted_parts(x, case), intervals, ("g",), accept, degree)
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
    check = (lambda x: np.full(np.shape(x), lam_v)) if partition != "straight" else _straight_check
    target = SAFETY * tol
    regimes_ = regimes(partition, phi_max)
    moment, regimes_of = _fit_moment(regimes_, degree, target)
    # g is smooth in each regime: fitted on its own (wider) intervals, then re-expanded
    # exactly onto the union of both sets of break points, so that M* and h' share the
    # interval search and no derivative is taken of a fit on a needlessly narrow interval
    ratio = _fit_ratio(regimes_, degree, target, check)
    union = np.union1d(moment.breaks, ratio.breaks)
    moment, ratio = moment.refined(union), ratio.refined(union)
    regimes_of = [next(c for lo, hi, c in regimes_ if lo <= 0.5 * (a + b) <= hi)
                  for a, b in zip(union[:-1], union[1:])]
    meta = {
        "format": TABLE_FORMAT,
        "kind": KIND,
        "partition": partition,
        "phi_min": 0.0,
        "phi_max": phi_max,
        "tolerance": tol,
        "degree": degree,
        "intervals": {"moment": int(moment.breaks.size - 1), "ratio": int(ratio.breaks.size - 1)},
        "crossover": phi_x,
        "min_slenderness": lam_min,
        # straight: twice the shortest tube reaching each angle (from 4 phi up to lam_v)
        "verified_at_slenderness": lam_v,
        "quadrature_nodes": volume.DEFAULT_NODES,
        "version": __version__,
        "numpy": np.__version__,
        "regimes": [list(r) for r in regimes_],
    }
    table = KinkTable(moment, ratio, meta)
    errors = _verify(table, moment.breaks, regimes_of, phi_max, check)
    meta["verification_points"] = errors.pop("points")
    meta["errors"] = errors
    meta["verified_error"] = max(errors["moment_factor"], errors["force_factor"])
    if meta["verified_error"] > tol:
        raise RuntimeError(f"kink table for {partition}: verified error {meta['verified_error']:.3g} "
                           f"exceeds the tolerance {tol:.3g}")
    return table


def _regime_spans(breaks, regimes_):
    spans = []
    for j, case in enumerate(regimes_):
        if spans and spans[-1][2] == case:
            spans[-1][1] = breaks[j + 1]
        else:
            spans.append([breaks[j], breaks[j + 1], case])
    return [tuple(s) for s in spans]


def _verification_grid(breaks: np.ndarray, regimes_: list, phi_max: float) -> dict[str, np.ndarray]:
    """Angles the fit never saw, grouped by case."""
    pts = unseen_points(breaks)
    cases = np.repeat(np.array(regimes_), pts.shape[1])
    grid = {c: [pts.reshape(-1)[cases == c]] for c in set(regimes_)}
    uniform = np.linspace(0.0, phi_max, 4001)
    for lo_r, hi_r, case in _regime_spans(breaks, regimes_):
        sel = uniform[(uniform > lo_r) & (uniform <= hi_r)] if lo_r > 0 else uniform[uniform <= hi_r]
        grid[case] += [sel, approach_points(lo_r, hi_r)]
    return {c: np.unique(np.concatenate(v)) for c, v in grid.items()}


def _straight_check(x) -> np.ndarray:
    """The slenderness the straight partition's table is checked for at each angle:
    twice the shortest tube whose domain reaches it (4 phi, or 2 r_b beta in case b)."""
    x = np.asarray(x, dtype=float)
    need = np.vectorize(lambda a: geometry.min_slenderness("straight", a) if a > 0.0 else 0.0, otypes=[float])
    return 2.0 * need(x)


def _verify(table: KinkTable, breaks, regimes_, phi_max: float, lam_v) -> dict[str, float]:
    """Largest relative errors of the table against the exact law, on fresh angles
    (``lam_v(phi)``: the slenderness of the Q* and delta checks)."""
    worst = dict.fromkeys(("moment_factor", "force_factor", "end_displacement", "stiffness"), 0.0)
    count = 0
    for case, x in _verification_grid(breaks, regimes_, phi_max).items():
        lam = lam_v(x)
        ex = fitted_parts(x, case, stiffness=True)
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
