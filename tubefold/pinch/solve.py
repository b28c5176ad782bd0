"""The volume solution of the blade pinch, solved exactly (Fay & Steele 2000, Sec. 4.1).

Two blades press on opposite generators of the tube, each moving a distance delta
towards the axis (0 <= delta <= R0; the blades meet on the axis at delta = R0). The
load factor is Q* = Q / (p pi R0^2), Q the total force on each blade.

Three solutions are implemented (this module: the first; tubefold.pinch.law: all three):

* the large-displacement *volume* solution of Sec. 4.1, Eqs. (15)-(20), read with the
  correction of docs/theory.md §6 and §7: Eq. (20) is
  ``Q* = 3 delta*^2 F1 + F2 + C* delta* F2^2`` (the F1 is missing in the paper);
* the small-displacement Hertzian *contact* solution of Sec. 4.2, Eq. (43);
* the first term of the series of the volume solution, Eq. (23).

Numerics (everything dimensionless, R0 = 1, scaled to SI at the edges)
----------------------------------------------------------------------
For small beta the closed forms of F1, F2 and their derivatives cancel catastrophically
(I(beta) = O(beta^5) is a difference of O(beta) terms). They are therefore evaluated
from power series in u = beta^2 whose coefficients are generated exactly (rational
arithmetic, :mod:`fractions`) at import, for 0 <= beta <= ``BETA_SWITCH``; above the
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
from fractions import Fraction

import numpy as np
import numpy.typing as npt

__all__ = ["solve_scalar", "solve_array", "scaled_series", "scaled_closed", "shape_functions",
           "shortening_factor", "SERIES_SLOPE", "SERIES_ANGLE_SLOPE", "BETA_SWITCH", "BETA_CAP", "N_TERMS"]

ArrayLike = npt.ArrayLike

#: beta / delta* as delta* -> 0, Eq. (22): sqrt(6/5) = 1.0954...
SERIES_ANGLE_SLOPE: float = math.sqrt(6.0 / 5.0)
#: Q* / delta* as delta* -> 0, Eq. (23): (4/3) sqrt(6/5) = 1.4606...
SERIES_SLOPE: float = 4.0 / 3.0 * math.sqrt(6.0 / 5.0)


# --------------------------------------------------------------------------------------
# Power series of F1 and F2 (exact rational coefficients, generated at import)
# --------------------------------------------------------------------------------------

#: Series (u = beta^2) are used for beta <= BETA_SWITCH, closed forms above. The
#: switch lies above every angle of the physical domain (<= 1.2018), so the closed
#: forms (which still lose ~1 digit at 1.5, more in F1'') are never on the solve path.
BETA_SWITCH = 1.5
#: Number of series terms: F1 and F2 have poles at beta = 2 pi, so the terms fall like
#: (beta / 2 pi)^(2n) <= 0.057^n; at the switch the 20-term truncation of every scaled
#: quantity (including the n^2-weighted second derivatives) is below 1e-16 relative
#: (a 32-term series gives bit-identical values; mpmath check in tests/test_pinch.py).
N_TERMS = 20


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
    s1, s2 = _series_coefficients(N_TERMS + 1)
    rows = []
    for k in range(N_TERMS):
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


def scaled_series(u):  # type: ignore[no-untyped-def]
    """(a1, a1p, a1pp, a2, a2p, a2pp) at u = beta^2 by Horner's rule.

    Generic: ``u`` may be a Python float or a float64 ndarray. Valid for beta <= BETA_SWITCH.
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


def scaled_closed(beta: np.ndarray) -> tuple[np.ndarray, ...]:
    """The six scaled quantities from the closed forms, for BETA_SWITCH <= beta < 2 pi.

    With D = 1 - cos b = 2 sin^2(b/2) and k = cot(b/2) = sin b / D:
      F2   = (b - sin b) / D                               Eq. (17)
      F2'  = 1 - k F2                                       (d/db of Eq. 17)
      F2'' = -k F2' + F2 / D                                (d k / db = -1/D)
      I    = 2 sin b - b - sin b cos b - sin^3 b / 3        (docs/theory.md §7)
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


def shape_functions(beta: ArrayLike) -> dict[str, np.ndarray]:
    """F1, F2 (Eqs. 16-17) and their first and second derivatives for 0 < beta < 2 pi.

    Series for beta <= BETA_SWITCH, closed forms above. Returns a dict of float64 arrays
    with keys F1, F1p, F1pp, F2, F2p, F2pp. A helper for tests and figures (not on the
    hot path; beta = 0 gives F1 = inf).
    """
    b = np.asarray(beta, dtype=np.float64)
    small = b <= BETA_SWITCH
    bs = np.where(small, b, 0.0)
    bl = np.where(small, 2.0, b)
    ser = scaled_series(bs * bs)
    clo = scaled_closed(bl)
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
BETA_CAP = 1.25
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
    return min(b, BETA_CAP)


def _newton_step(beta, d, c_star: float, hypot, sqrt, log):  # type: ignore[no-untyped-def]
    """The Newton step in s = ln beta on phi(s) = ln(beta rho(beta) / d), for floats
    (math functions) or arrays (numpy functions), the same operations either way."""
    u = beta * beta
    _, a1p, a1pp, a2, a2p, a2pp = scaled_series(u)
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
    return phi / (1.0 + brho / rho)


def _force_factor(d, beta, c_star: float):  # type: ignore[no-untyped-def]
    """Q* at the solved beta: Eq. (20) corrected, Q* = 3 d^2 F1 + F2 + C* d F2^2,
    with F1 = a1/beta, F2 = beta a2."""
    a1, _, _, a2, _, _ = scaled_series(beta * beta)
    return d * (3.0 * (d / beta) * a1 + c_star * (beta * a2) ** 2) + beta * a2


def solve_scalar(d: float, c_star: float) -> tuple[float, float]:
    """(beta, Q*) of the volume solution at delta* = d (0 <= d <= 1), pure Python."""
    if d == 0.0:
        return 0.0, 0.0  # limits: beta ~ sqrt(6/5) d, Q* ~ 1.46 d (Eqs. 22-23)
    hypot, log, exp, sqrt = math.hypot, math.log, math.exp, math.sqrt
    beta = _initial_beta_scalar(d, c_star)
    for _it in range(_MAX_ITER):
        step = _newton_step(beta, d, c_star, hypot, sqrt, log)
        step = min(max(step, -_MAX_STEP), _MAX_STEP)
        beta = min(beta * exp(-step), BETA_CAP)
        if abs(step) < _STEP_TOL:
            break
    else:  # pragma: no cover - not reached on the domain (tested)
        raise RuntimeError(f"pinch angle iteration did not converge for delta_ratio={d!r}")
    return beta, _force_factor(d, beta, c_star)


def solve_array(d: np.ndarray, c_star: float) -> tuple[np.ndarray, np.ndarray]:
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
    b = np.minimum(b, BETA_CAP)
    for _it in range(_MAX_ITER):
        step = np.clip(_newton_step(b, dp, c_star, np.hypot, np.sqrt, np.log), -_MAX_STEP, _MAX_STEP)
        b = np.minimum(b * np.exp(-step), BETA_CAP)
        if float(np.max(np.abs(step))) < _STEP_TOL:
            break
    else:  # pragma: no cover - not reached on the domain (tested)
        raise RuntimeError("pinch angle iteration did not converge")
    beta[pos] = b
    q[pos] = _force_factor(dp, b, c_star)
    return beta, q


def shortening_factor(beta):  # type: ignore[no-untyped-def]
    """F2(beta) (Eq. 17) from its series, for a float or an array 0 <= beta <= BETA_SWITCH:
    the axial shortening is Delta = delta F2(beta) (Eqs. 13-14)."""
    return beta * scaled_series(beta * beta)[3]
