"""Symmetric pinching of a pressurized tube between two flat blades (Fay & Steele 2000, Sec. 4).

Two blades press on opposite generators of the tube, each moving a distance delta
towards the axis (0 <= delta <= R0; the blades meet on the axis at delta = R0). The
load factor is Q* = Q / (p pi R0^2), Q the total force on each blade.

Three solutions are implemented:

* the large-displacement *volume* solution of Sec. 4.1, Eqs. (15)-(20), read with the
  correction of the project's theory notes (shared/docs/theory-notes.md): Eq. (20) is
  ``Q* = 3 delta*^2 F1 + F2 + C* delta* F2^2`` (the F1 is missing in the paper);
* the small-displacement Hertzian *contact* solution of Sec. 4.2, Eq. (43);
* the first term of the series of the volume solution, Eq. (23).

Numerics (everything dimensionless, R0 = 1, scaled to SI at the edges)
----------------------------------------------------------------------
For small beta the closed forms of F1, F2 and their derivatives cancel catastrophically
(I(beta) = O(beta^5) is a difference of O(beta) terms). They are therefore evaluated
from power series in u = beta^2 whose coefficients are generated exactly (rational
arithmetic, :mod:`fractions`) at import, for 0 <= beta <= ``_BETA_SWITCH``; above the
switch the closed forms are used (they are needed only outside the physical range:
on 0 <= delta* <= 1 the angle never exceeds 1.2018, reached for C* = 0 at delta* = 1).

To avoid overflow as beta -> 0 the series are carried as bounded, "scaled" quantities

    a1 = beta F1,    a1p = beta^2 F1',   a1pp = beta^3 F1'',
    a2 = F2 / beta,  a2p = F2',          a2pp = F2'' / beta,

which tend to 2/5, -2/5, 4/5, 1/3, 1/3, 1/15 as beta -> 0.

Eq. (19) divided by delta* is the quadratic  F1' d^2 + C* F2 F2' d + F2' = 0  in d = delta*.
With F1' < 0 < F2' the product of its roots is negative, so there is exactly one positive
root for every beta; multiplied out with the scaled quantities it is

    rho(beta) = delta*/beta = (bh + sqrt(bh^2 + 4 A c)) / (2 A),
    A = -a1p > 0,  c = a2p > 0,  bh = C* beta^2 a2 a2p >= 0,

a form without cancellation (the other textbook form 2c/(sqrt(.) - bh) cancels for
large C*). Given delta*, beta is found by Newton's method on
phi(s) = ln(beta rho(beta) / delta*), s = ln beta (delta* ~ beta^k, k between 1 and 3,
so phi is nearly linear in s), started from the leading-order (small-beta) solution,
with analytic derivatives (F1'' and F2'' by the same series) and multiplicative updates
beta <- beta exp(-step) so that beta keeps full relative precision. Vectorized in numpy
for arrays; a pure-Python ``math`` path for scalars (numpy's per-call overhead would
dominate a scalar evaluation).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Union

import numpy as np
import numpy.typing as npt

from .tube import Tube
from .validation import check_positive

__all__ = [
    "PinchLaw",
    "fixed_end_stiffness",
    "HERTZ_CONSTANT",
    "SERIES_SLOPE",
    "SERIES_ANGLE_SLOPE",
    "ESTIMATE_WINDOW",
    "METHODS",
]

ArrayLike = npt.ArrayLike
FloatOrArray = Union[float, np.ndarray]

#: pi^2 / (4 sqrt 2) = 1.7447..., the Hertzian contact constant of Eq. (42).
HERTZ_CONSTANT: float = math.pi**2 / (4.0 * math.sqrt(2.0))
#: beta / delta* as delta* -> 0, Eq. (22): sqrt(6/5) = 1.0954...
SERIES_ANGLE_SLOPE: float = math.sqrt(6.0 / 5.0)
#: Q* / delta* as delta* -> 0, Eq. (23): (4/3) sqrt(6/5) = 1.4606...
SERIES_SLOPE: float = 4.0 / 3.0 * math.sqrt(6.0 / 5.0)
#: delta* window over which :meth:`PinchLaw.estimate_force_factor` blends the contact
#: solution into the volume solution (centred on the observed transition delta/R0 = 0.2).
ESTIMATE_WINDOW: tuple[float, float] = (0.1, 0.3)
#: How the volume solution is evaluated: "exact" solves Eq. (19) at each call,
#: "table" evaluates a verified piecewise-polynomial fit (tubefold.tables.PinchTable).
METHODS = ("exact", "table")


# --------------------------------------------------------------------------------------
# Power series of F1 and F2 (exact rational coefficients, generated at import)
# --------------------------------------------------------------------------------------

#: Series (u = beta^2) are used for beta <= _BETA_SWITCH, closed forms above. The
#: switch lies above every angle of the physical domain (<= 1.2018), so the closed
#: forms (which still lose ~1 digit at 1.5, more in F1'') are never on the solve path.
_BETA_SWITCH = 1.5
#: Number of series terms: F1 and F2 have poles at beta = 2 pi, so the terms fall like
#: (beta / 2 pi)^(2n) <= 0.057^n; at the switch the 20-term truncation of every scaled
#: quantity (including the n^2-weighted second derivatives) is below 1e-16 relative
#: (a 32-term series gives bit-identical values; mpmath check in tests/test_pinch.py).
_N_TERMS = 20


def _series_coefficients(n_terms: int) -> tuple[list[Fraction], list[Fraction]]:
    """Exact Taylor coefficients of beta F1(beta) and F2(beta)/beta in u = beta^2.

    From the definitions, Eqs. (16)-(17):
      beta - sin beta = beta^3 P(u),       P_n = (-1)^n / (2n+3)!
      1 - cos beta    = beta^2 R(u),       R_n = (-1)^n / (2n+2)!
      I(beta) = int_0^beta (1-cos t)^2 cos t dt = 7/4 sin b - b - sin(2b)/2 + sin(3b)/12
              = beta^5 J(u),  J_m = (-1)^m / (2m+5)! (7/4 - 4^(m+2) + 3^(2m+5)/12)
    (the closed form 2 sin b - b - sin b cos b - sin^3 b / 3 rewritten with
    sin b cos b = sin 2b / 2 and sin^3 b = (3 sin b - sin 3b)/4; the b and b^3 terms
    vanish). Then beta F1 = J / R^3 and F2 / beta = P / R.
    """
    n = n_terms
    P = [Fraction((-1) ** k, math.factorial(2 * k + 3)) for k in range(n)]
    R = [Fraction((-1) ** k, math.factorial(2 * k + 2)) for k in range(n)]
    J = [
        Fraction((-1) ** m, math.factorial(2 * m + 5))
        * (Fraction(7, 4) - 4 ** (m + 2) + Fraction(3 ** (2 * m + 5), 12))
        for m in range(n)
    ]

    def mul(a: list[Fraction], b: list[Fraction]) -> list[Fraction]:
        return [sum((a[k] * b[i - k] for k in range(i + 1)), Fraction(0)) for i in range(n)]

    def div(a: list[Fraction], b: list[Fraction]) -> list[Fraction]:
        q: list[Fraction] = []
        for i in range(n):
            q.append((a[i] - sum((q[k] * b[i - k] for k in range(i)), Fraction(0))) / b[0])
        return q

    return div(J, mul(R, mul(R, R))), div(P, R)


def _build_horner_table() -> tuple[tuple[float, float, float, float, float, float], ...]:
    """Coefficient rows (highest power first) for the six scaled series, see the module doc.

    With s1_n, s2_n the coefficients of beta F1 and F2/beta in u:
      a1   = sum s1_n u^n                 a2   = sum s2_n u^n
      a1p  = sum (2n-1) s1_n u^n          a2p  = sum (2n+1) s2_n u^n
      a1pp = sum (2n-1)(2n-2) s1_n u^n    a2pp = sum (2n+2)(2n+3) s2_(n+1) u^n
    (term-by-term differentiation of beta^(2n-1) and beta^(2n+1)).
    """
    s1, s2 = _series_coefficients(_N_TERMS + 1)
    rows = []
    for k in range(_N_TERMS):
        rows.append(
            (
                float(s1[k]),
                float((2 * k - 1) * s1[k]),
                float((2 * k - 1) * (2 * k - 2) * s1[k]),
                float(s2[k]),
                float((2 * k + 1) * s2[k]),
                float((2 * k + 2) * (2 * k + 3) * s2[k + 1]),
            )
        )
    return tuple(reversed(rows))


_HORNER = _build_horner_table()
_HORNER_TAIL = _HORNER[1:]
_HORNER_TOP = _HORNER[0]


def _scaled_series(u):  # type: ignore[no-untyped-def]
    """(a1, a1p, a1pp, a2, a2p, a2pp) at u = beta^2 by Horner's rule.

    Generic: ``u`` may be a Python float or a float64 ndarray. Valid for beta <= _BETA_SWITCH.
    """
    p1, p2, p3, p4, p5, p6 = _HORNER_TOP
    for c1, c2, c3, c4, c5, c6 in _HORNER_TAIL:
        p1 = p1 * u + c1
        p2 = p2 * u + c2
        p3 = p3 * u + c3
        p4 = p4 * u + c4
        p5 = p5 * u + c5
        p6 = p6 * u + c6
    return p1, p2, p3, p4, p5, p6


def _scaled_closed(beta: np.ndarray) -> tuple[np.ndarray, ...]:
    """The six scaled quantities from the closed forms, for _BETA_SWITCH <= beta < 2 pi.

    With D = 1 - cos b = 2 sin^2(b/2) and k = cot(b/2) = sin b / D:
      F2   = (b - sin b) / D                               Eq. (17)
      F2'  = 1 - k F2                                       (d/db of Eq. 17)
      F2'' = -k F2' + F2 / D                                (d k / db = -1/D)
      I    = 2 sin b - b - sin b cos b - sin^3 b / 3        (theory notes, Sec. 4)
      F1   = I / D^3                                        Eq. (16)
      F1'  = cos b / D - 3 k F1                             (I' = D^2 cos b)
      F1'' = -sin b / D^2 - 3 k F1' + 3 F1 / D
    """
    b = beta
    sb, cb = np.sin(b), np.cos(b)
    sh = np.sin(0.5 * b)
    d = 2.0 * sh * sh
    k = sb / d
    f2 = (b - sb) / d
    f2p = 1.0 - k * f2
    f2pp = -k * f2p + f2 / d
    i_beta = 2.0 * sb - b - sb * cb - sb**3 / 3.0
    f1 = i_beta / d**3
    f1p = cb / d - 3.0 * k * f1
    f1pp = -sb / (d * d) - 3.0 * k * f1p + 3.0 * f1 / d
    return b * f1, b * b * f1p, b**3 * f1pp, f2 / b, f2p, f2pp / b


def _shape_functions(beta: ArrayLike) -> dict[str, np.ndarray]:
    """F1, F2 (Eqs. 16-17) and their first and second derivatives for 0 < beta < 2 pi.

    Series for beta <= _BETA_SWITCH, closed forms above. Returns a dict of float64 arrays
    with keys F1, F1p, F1pp, F2, F2p, F2pp. A helper for tests and figures (not on the
    hot path; beta = 0 gives F1 = inf).
    """
    b = np.asarray(beta, dtype=np.float64)
    small = b <= _BETA_SWITCH
    bs = np.where(small, b, 0.0)
    bl = np.where(small, 2.0, b)
    ser = _scaled_series(bs * bs)
    clo = _scaled_closed(bl)
    a1, a1p, a1pp, a2, a2p, a2pp = (np.where(small, s, c) for s, c in zip(ser, clo))
    with np.errstate(divide="ignore"):
        inv = np.where(b > 0.0, 1.0 / np.where(b > 0.0, b, 1.0), np.inf)
    return {
        "F1": a1 * inv,
        "F1p": a1p * inv * inv,
        "F1pp": a1pp * inv * inv * inv,
        "F2": a2 * b,
        "F2p": a2p,
        "F2pp": a2pp * b,
    }


# --------------------------------------------------------------------------------------
# The beta solve and Q* of the volume solution
# --------------------------------------------------------------------------------------

#: Upper clamp of the Newton iterate. For every C* >= 0 the root on 0 <= delta* <= 1 is
#: at most beta(delta* = 1, C* = 0) = 1.2018 (for fixed beta, delta* grows with C*, and
#: delta*(beta) increases up to beta ~ 2.6 for C* = 0), so the iteration stays on the
#: physical branch and inside the series range.
_BETA_CAP = 1.25
_STEP_TOL = 1e-12  # |d ln beta| of the last step; quadratic convergence => ~1 ulp after it
_MAX_STEP = 3.0  # limit on |d ln beta| per step (safeguard; never active near the root)
_MAX_ITER = 60


def _initial_beta_scalar(d: float, c_star: float) -> float:
    """Leading-order beta for given delta*: the smaller of the two asymptotes of
    (2/5) d^2 = beta^2/3 + C* d beta^3 / 9 (Eq. 19 with F1 ~ 2/(5b), F2 ~ b/3), i.e.
    beta = sqrt(6/5) d (Eq. 22) and beta = (18 d / (5 C*))^(1/3)."""
    b = SERIES_ANGLE_SLOPE * d
    if c_star > 0.0:
        # d^(1/3) taken apart from the constant so that subnormal d does not underflow to 0
        b = min(b, d ** (1.0 / 3.0) * (18.0 / (5.0 * c_star)) ** (1.0 / 3.0))
    return min(b, _BETA_CAP)


def _solve_scalar(d: float, c_star: float) -> tuple[float, float]:
    """(beta, Q*) of the volume solution at delta* = d (0 <= d <= 1), pure Python."""
    if d == 0.0:
        return 0.0, 0.0  # limits: beta ~ sqrt(6/5) d, Q* ~ 1.46 d (Eqs. 22-23)
    hypot, log, exp, sqrt = math.hypot, math.log, math.exp, math.sqrt
    beta = _initial_beta_scalar(d, c_star)
    for _it in range(_MAX_ITER):
        u = beta * beta
        _, a1p, a1pp, a2, a2p, a2pp = _scaled_series(u)
        # Eq. (19) / delta*, scaled: A rho^2 - bh rho - c = 0
        big_a = -a1p
        c = a2p
        bh = c_star * u * a2 * a2p
        root = hypot(bh, 2.0 * sqrt(big_a * c))
        rho = (bh + root) / (2.0 * big_a)
        phi = log(beta * rho / d)
        # beta * d/dbeta of A, c, bh, root, rho (chain rule on the scaled series)
        ba = -(2.0 * a1p + a1pp)
        bc = u * a2pp
        bbh = c_star * u * (a2 * a2p + a2p * a2p + u * a2 * a2pp)
        broot = (bh / root) * bbh + 2.0 * (ba * c + big_a * bc) / root
        brho = (bbh + broot) / (2.0 * big_a) - rho * ba / big_a
        step = phi / (1.0 + brho / rho)
        step = min(max(step, -_MAX_STEP), _MAX_STEP)
        beta = min(beta * exp(-step), _BETA_CAP)
        if abs(step) < _STEP_TOL:
            break
    else:  # pragma: no cover - not reached on the domain (tested)
        raise RuntimeError(f"pinch angle iteration did not converge for delta_ratio={d!r}")
    a1, _, _, a2, _, _ = _scaled_series(beta * beta)
    # Eq. (20) corrected: Q* = 3 d^2 F1 + F2 + C* d F2^2, with F1 = a1/beta, F2 = beta a2
    q = d * (3.0 * (d / beta) * a1 + c_star * (beta * a2) ** 2) + beta * a2
    return beta, q


def _solve_array(d: np.ndarray, c_star: float) -> tuple[np.ndarray, np.ndarray]:
    """(beta, Q*) arrays of the volume solution for a validated float64 array 0 <= d <= 1."""
    beta = np.zeros_like(d)
    q = np.zeros_like(d)
    pos = d > 0.0  # delta* = 0: beta = Q* = 0 (limits)
    if not pos.any():
        return beta, q
    dp = d[pos]
    b = SERIES_ANGLE_SLOPE * dp
    if c_star > 0.0:
        b = np.minimum(b, np.cbrt(dp) * (18.0 / (5.0 * c_star)) ** (1.0 / 3.0))
    b = np.minimum(b, _BETA_CAP)
    for _it in range(_MAX_ITER):
        u = b * b
        _, a1p, a1pp, a2, a2p, a2pp = _scaled_series(u)
        big_a = -a1p
        c = a2p
        bh = c_star * u * a2 * a2p
        root = np.hypot(bh, 2.0 * np.sqrt(big_a * c))
        rho = (bh + root) / (2.0 * big_a)
        phi = np.log(b * rho / dp)
        ba = -(2.0 * a1p + a1pp)
        bc = u * a2pp
        bbh = c_star * u * (a2 * a2p + a2p * a2p + u * a2 * a2pp)
        broot = (bh / root) * bbh + 2.0 * (ba * c + big_a * bc) / root
        brho = (bbh + broot) / (2.0 * big_a) - rho * ba / big_a
        step = np.clip(phi / (1.0 + brho / rho), -_MAX_STEP, _MAX_STEP)
        b = np.minimum(b * np.exp(-step), _BETA_CAP)
        if float(np.max(np.abs(step))) < _STEP_TOL:
            break
    else:  # pragma: no cover - not reached on the domain (tested)
        raise RuntimeError("pinch angle iteration did not converge")
    a1, _, _, a2, _, _ = _scaled_series(b * b)
    beta[pos] = b
    q[pos] = dp * (3.0 * (dp / b) * a1 + c_star * (b * a2) ** 2) + b * a2  # Eq. (20) corr.
    return beta, q


# --------------------------------------------------------------------------------------
# Input handling
# --------------------------------------------------------------------------------------


def _check_nonnegative(name: str, value: object) -> float:
    """``value`` as a float, or ValueError unless it is a finite real number >= 0
    (bool, strings and other non-real objects are rejected)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite real number >= 0, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or x < 0.0:
        raise ValueError(f"{name} must be a finite real number >= 0, got {value!r}")
    return x


def _as_domain(value: object, name: str, upper: float, unit: str) -> tuple[float | np.ndarray, bool]:
    """Validate ``0 <= value <= upper``; return (float or float64 array, is_scalar).

    Python and numpy scalars give a float; anything else (lists, 0-d and n-d arrays)
    a float64 ndarray. bool, complex, non-numeric, NaN, inf and out-of-range values
    raise ValueError naming ``name``, the value and the range.
    """
    rng = f"[0, {upper!r}]" + (f" {unit}" if unit else "")
    if isinstance(value, (float, int, np.floating, np.integer)) and not isinstance(
        value, (bool, np.bool_)
    ):
        x = float(value)
        if not (0.0 <= x <= upper):  # also rejects NaN; inf is > upper
            raise ValueError(f"{name} must be in {rng}, got {value!r}")
        return x, True
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001 - ragged lists etc.
        raise ValueError(f"{name} must be a real number or array in {rng}, got {value!r}") from None
    if arr.dtype.kind not in "iuf":
        raise ValueError(
            f"{name} must be a real number or array in {rng}, got {value!r} (dtype {arr.dtype})"
        )
    x = arr.astype(np.float64, copy=False)
    ok = (x >= 0.0) & (x <= upper)
    if not ok.all():
        idx = np.unravel_index(int(np.flatnonzero(~ok)[0]), x.shape) if x.ndim else ()
        where = f" at index {tuple(int(i) for i in idx)}" if x.ndim else ""
        raise ValueError(f"{name} must be in {rng}, got {arr[idx]!r}{where}")
    return x, False


def _finish(value: float | np.ndarray, scalar: bool) -> float | np.ndarray:
    """Python float for scalar input, float64 ndarray (0-d included) for array input."""
    return float(value) if scalar else np.asarray(value, dtype=np.float64)


def _on_flat(fn, d: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Apply a table's 1-d evaluation to an array of any shape (0-d and empty included)."""
    return fn(d.reshape(-1)).reshape(d.shape)


def _ratio_from_length(value: object, radius: float) -> tuple[float | np.ndarray, bool]:
    """delta [m] -> delta* = delta / R0, validating 0 <= delta <= R0."""
    x, scalar = _as_domain(value, "delta", radius, "m (0 to the tube radius)")
    # delta <= R0 implies delta/R0 <= 1 in IEEE arithmetic (division is correctly rounded)
    return x / radius, scalar


# --------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------


def fixed_end_stiffness(modulus: float, thickness: float, pressure: float, length: float) -> float:
    """Dimensionless end stiffness C* for a tube whose ends are held fixed, Eq. (21).

    C* = 8 E t / (p L): the axial elastic stiffness of the tube wall acting as the end
    stiffness C of Eq. (18).

    Parameters
    ----------
    modulus : float
        Young's modulus E of the wall [Pa], finite and > 0.
    thickness : float
        Wall thickness t [m], finite and > 0.
    pressure : float
        Internal pressure p [Pa], finite and > 0.
    length : float
        Tube length L [m], finite and > 0.

    Returns
    -------
    float
        C* (dimensionless). The paper quotes 120 to 720 for its pinch experiment.
    """
    e = check_positive("modulus", modulus)
    t = check_positive("thickness", thickness)
    p = check_positive("pressure", pressure)
    length_ = check_positive("length", length)
    return 8.0 * e * t / (p * length_)  # Eq. (21)


@dataclass(frozen=True)
class PinchLaw:
    """Force-displacement law of a tube pinched symmetrically by two flat blades (Sec. 4).

    Parameters
    ----------
    tube : Tube
        The pressurized tube (R0, L, p in SI).
    end_stiffness : float, default 0.0
        Dimensionless end stiffness C* = C / (p pi R0), Eq. (18); finite and >= 0.
        0 is a tube whose ends slide freely, :meth:`fixed_ends` gives Eq. (21).
    blade_width : float, default 0.0
        Blade width B [m], finite and >= 0; enters only the contact solution, Eq. (43).
        The experiment had B / R0 = 0.067 (Eq. 44).
    method : {"exact", "table"}, default "exact"
        How the volume solution (``force_factor``, ``force``, ``angle``,
        ``axial_shortening``, and the volume part of ``estimate_force_factor``) is
        evaluated: "exact" solves Eq. (19) by Newton's method at each call; "table"
        evaluates a precomputed piecewise-polynomial fit of the same solution for this
        C* (:class:`tubefold.tables.PinchTable`, built once per C* and tolerance and
        cached, verified to ``tolerance`` on points the fit never saw). The contact
        and series solutions are closed forms either way. "table" needs
        C* <= 1e20 (``tubefold.tables.PINCH_MAX_STIFFNESS``).
    tolerance : float, default 1e-9
        For ``method="table"``: the relative error of Q*, beta and Delta that the fit
        must meet (verified); a real number in [1e-13, 1e-2] (checked for either method).

    Notes
    -----
    ``delta`` is the displacement of each blade [m], 0 <= delta <= R0 (the blades meet
    on the axis at delta = R0); the ``*_factor`` methods take delta* = delta / R0 in
    [0, 1]. All methods accept a scalar (-> float) or an array (-> float64 ndarray of the
    same shape; a 0-d array gives a 0-d ndarray). Values outside the domain, NaN and inf
    raise ValueError.
    """

    tube: Tube
    end_stiffness: float = 0.0
    blade_width: float = 0.0
    method: str = "exact"
    tolerance: float = 1e-9
    _table: object = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.tube, Tube):
            raise ValueError(f"tube must be a tubefold.Tube, got {self.tube!r}")
        object.__setattr__(
            self, "end_stiffness", _check_nonnegative("end_stiffness", self.end_stiffness)
        )
        object.__setattr__(self, "blade_width", _check_nonnegative("blade_width", self.blade_width))
        if not isinstance(self.method, str) or self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}; got {self.method!r}")
        from tubefold import tables  # deferred: tubefold.tables imports this module

        object.__setattr__(self, "tolerance", tables._check_tolerance(self.tolerance))
        if self.method == "table":
            object.__setattr__(
                self, "_table", tables.PinchTable.build(self.end_stiffness, self.tolerance)
            )

    @classmethod
    def fixed_ends(
        cls,
        tube: Tube,
        modulus: float,
        thickness: float,
        blade_width: float = 0.0,
        method: str = "exact",
        tolerance: float = 1e-9,
    ) -> "PinchLaw":
        """The law for a tube with fixed ends: C* = 8 E t / (p L), Eq. (21).

        Parameters
        ----------
        tube : Tube
            The tube; its pressure and length enter Eq. (21).
        modulus : float
            Young's modulus E of the wall [Pa], > 0.
        thickness : float
            Wall thickness t [m], > 0.
        blade_width : float, default 0.0
            Blade width B [m], >= 0.
        method, tolerance
            As for the constructor.
        """
        if not isinstance(tube, Tube):
            raise ValueError(f"tube must be a tubefold.Tube, got {tube!r}")
        c_star = fixed_end_stiffness(modulus, thickness, tube.pressure, tube.length)
        return cls(tube, c_star, blade_width, method, tolerance)

    @property
    def blade_width_ratio(self) -> float:
        """B / R0 (dimensionless), the coefficient of the linear term of Eq. (43)."""
        return self.blade_width / self.tube.radius

    # ---- core: the exact solve, or the table (method="table") ----

    def _volume_solution(self, d, scalar: bool, part: str):
        """``part`` ("beta" or "q_star") of the volume solution at validated delta*
        (float if ``scalar``), from the table (method="table") or the exact solve."""
        table = self._table
        if table is not None:
            if scalar:
                return getattr(table, part + "_scalar")(d)
            return _on_flat(getattr(table, part), d)
        solve = _solve_scalar if scalar else _solve_array
        return solve(d, self.end_stiffness)[0 if part == "beta" else 1]  # (beta, Q*)

    def _q_star(self, d: float | np.ndarray, scalar: bool) -> float | np.ndarray:
        """Q* of the volume solution at validated delta* (float if ``scalar``)."""
        return self._volume_solution(d, scalar, "q_star")

    def _beta(self, d: float | np.ndarray, scalar: bool) -> float | np.ndarray:
        """beta of the volume solution at validated delta*."""
        return self._volume_solution(d, scalar, "beta")

    def _shortening(self, d: float | np.ndarray, scalar: bool) -> float | np.ndarray:
        """Delta / R0 = delta* F2(beta) (Eqs. 13-14) at validated delta*, from the table."""
        table = self._table
        if scalar:
            return table.shortening_scalar(d)  # type: ignore[attr-defined]
        return _on_flat(table.shortening, d)  # type: ignore[attr-defined]

    # ---- volume solution, Sec. 4.1 ----

    def force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Load factor Q* = Q / (p pi R0^2) of the large-displacement volume solution.

        Eqs. (15)-(20): beta from the stationarity condition Eq. (19), then
        Q* = 3 delta*^2 F1 + F2 + C* delta* F2^2 (Eq. 20 with the F1 restored).

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].

        Returns
        -------
        float or ndarray
            Q* (dimensionless), >= 0 and increasing in delta*; Q* -> 1.4606 delta*
            as delta* -> 0 (Eq. 23).
        """
        if self._table is not None and type(delta_ratio) is float and 0.0 <= delta_ratio <= 1.0:
            return self._table.q_star_scalar(delta_ratio)  # type: ignore[attr-defined]  # fast path
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        return self._q_star(d, scalar)

    def force(self, delta: ArrayLike) -> FloatOrArray:
        """Total force Q on each blade [N] of the volume solution: Q* p pi R0^2.

        Parameters
        ----------
        delta : float or array_like
            Displacement of each blade [m], in [0, R0].
        """
        d, scalar = _ratio_from_length(delta, self.tube.radius)
        return _finish(self._q_star(d, scalar) * self.tube.pressure_force, scalar)

    def angle(self, delta: ArrayLike) -> FloatOrArray:
        """Angle beta [rad] subtended by the deformed region of constant radius r_t (Fig. 7).

        The root of Eq. (19) on the physical branch; beta ~ sqrt(6/5) delta/R0 for small
        delta (Eq. 22); at delta = R0 it is 1.2018 for C* = 0 and smaller for C* > 0.

        Parameters
        ----------
        delta : float or array_like
            Displacement of each blade [m], in [0, R0].
        """
        d, scalar = _ratio_from_length(delta, self.tube.radius)
        return self._beta(d, scalar)

    def axial_shortening(self, delta: ArrayLike) -> FloatOrArray:
        """Axial displacement Delta [m] of the tube end, Eq. (14).

        Delta = r_t (beta - sin beta) with r_t = delta / (1 - cos beta) (Eq. 13), i.e.
        Delta = delta F2(beta). Like everything in Sec. 4 it is for one side of the blade:
        the two sides together shorten the tube by 2 Delta.

        Parameters
        ----------
        delta : float or array_like
            Displacement of each blade [m], in [0, R0].
        """
        d, scalar = _ratio_from_length(delta, self.tube.radius)
        if self._table is not None:
            return _finish(self.tube.radius * self._shortening(d, scalar), scalar)
        beta = self._beta(d, scalar)
        a2 = _scaled_series(beta * beta)[3]  # type: ignore[operator]  # F2 / beta
        # Delta = R0 delta* F2 with F2 = beta a2
        return _finish(self.tube.radius * d * (beta * a2), scalar)

    # ---- contact and series solutions ----

    def contact_force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Q* of the small-displacement Hertzian contact solution with a blade of width B.

        Eq. (43): Q* = (B/R0) delta* + pi^2/(4 sqrt 2) delta*^2 (Eq. 42 for B = 0).
        Valid for small delta*; the paper's experiments follow it up to delta* ~ 0.2.

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].
        """
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        return _finish(d * (self.blade_width_ratio + HERTZ_CONSTANT * d), scalar)  # Eq. (43)

    def series_force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Q* ~ (4/3) sqrt(6/5) delta* = 1.4606 delta*, Eq. (23).

        The first term of the small-delta* series of the volume solution (independent
        of C*, whose contribution is O(delta*^3)).

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].
        """
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        return _finish(SERIES_SLOPE * d, scalar)  # Eq. (23)

    def estimate_force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Best estimate of Q*: the contact solution for small delta*, the volume solution
        for large delta*, blended smoothly in between.

        Rule::

            w(x)  = 6 x^5 - 15 x^4 + 10 x^3,  x = clip((delta* - 0.1) / 0.2, 0, 1)
            Q*_est = Q*_contact + w (Q*_volume - Q*_contact)

        so Q*_est is exactly Eq. (43) for delta* <= 0.1, exactly Eqs. (19)-(20) for
        delta* >= 0.3, and twice continuously differentiable everywhere
        (window: :data:`ESTIMATE_WINDOW`).

        Why this rule:

        * For small delta* the Hertzian solution (43) is the relevant one: it resolves
          the local contact that the volume approximation misses, and the volume
          solution overestimates the force there (Sec. 4.1, end; Sec. 6).
        * For large delta* the volume solution agrees with the experiments (Sec. 4.1).
        * The paper reports that the measurements pass from (43) to the volume solution
          at delta/R0 = 0.2 (Sec. 4.2, end). The curves do not meet there (for C* = 0,
          Q* = 0.083 versus 0.289 with B/R0 = 0.067), so taking the smaller of the two
          would put the transition where they cross, at delta* = 0.70 for C* = 0
          (0.77 for C* = 1, no crossing at all for C* >= 120), contradicting the
          observation. A blend over a window centred on 0.2 puts the
          transition where it was observed. The window half-width 0.1 is a modelling
          choice, not a result of the paper.
        * The blend is monotone whenever Q*_volume >= Q*_contact over the window (its
          slope is (1-w) Q*_c' + w Q*_v' + w' (Q*_v - Q*_c)); this holds for every
          C* >= 0 as long as B/R0 <= 0.9, far above the experiment's 0.067.

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].

        Returns
        -------
        float or ndarray
            Q* (dimensionless).
        """
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        lo, hi = ESTIMATE_WINDOW
        contact = d * (self.blade_width_ratio + HERTZ_CONSTANT * d)  # Eq. (43)
        if scalar:
            if d <= lo:  # type: ignore[operator]
                return float(contact)
            volume = self._q_star(d, True)
            if d >= hi:  # type: ignore[operator]
                return float(volume)
            x = (d - lo) / (hi - lo)  # type: ignore[operator]
            w = x * x * x * (x * (6.0 * x - 15.0) + 10.0)  # smootherstep, C^2
            return float(contact + w * (volume - contact))
        x = np.clip((d - lo) / (hi - lo), 0.0, 1.0)
        w = x * x * x * (x * (6.0 * x - 15.0) + 10.0)
        volume = self._q_star(d, False)
        blend = np.where(d <= lo, contact, contact + w * (volume - contact))
        return _finish(np.where(d >= hi, volume, blend), False)
