"""High-precision mpmath reference for the symmetric blade pinch, Fay & Steele (2000), Sec. 4.1.

Independent of ``tubefold`` (nothing is imported from it) and deliberately literal
and slow: every quantity is evaluated from its definition at ``DPS`` decimal digits.

Dimensionless, R0 = 1 (delta* = delta / R0, Q* = Q / (p pi R0^2)).

* I(beta) = int_0^beta (1 - cos t)^2 cos t dt by tanh-sinh quadrature (``mp.quad``,
  over x = t / beta in [0, 1]);
  F1 = I / (1 - cos beta)^3, Eq. (16); F2 = (beta - sin beta) / (1 - cos beta), Eq. (17).
  At DPS = 50 the cancellations in 1 - cos and beta - sin cost at most 2 log10(1/beta)
  digits, i.e. <= 18 digits for beta >= 1e-9, leaving > 30.
* F1' = I' / D^3 - 3 I sin(beta) / D^4 with I'(beta) = (1 - cos beta)^2 cos beta (the
  integrand at the upper limit) and D = 1 - cos beta; F2' by the quotient rule,
  (D^2 - (beta - sin beta) sin beta) / D^2.
* Eq. (19), ``delta^3 F1' + delta F2' + C delta^2 F2 F2' = 0``, divided by delta, is
  solved for beta at the given delta* with ``mp.findroot`` (bracketing Anderson-Bjorck
  after a bracket search, then a secant polish).
* Q* = 3 delta*^2 F1 + F2 + C* delta* F2^2: Eq. (20) with the F1 that the paper's
  print drops (docs/theory.md §6).
"""
from __future__ import annotations

from mpmath import mp, mpf

__all__ = ["DPS", "integral_i", "f1", "f2", "f1_prime", "f2_prime", "stationarity",
           "solve_beta", "q_star", "pinch_point"]

DPS = 50


def integral_i(beta):
    """I(beta) = int_0^beta (1 - cos t)^2 cos t dt (numerator of Eq. 16), by quadrature."""
    beta = mpf(beta)
    # t = beta x: mp.quad on [0, beta] with tiny beta stops at an absolute error level
    # (only ~23 good digits at beta = 1e-8); on [0, 1] it is accurate to working precision.
    return beta * mp.quad(lambda x: (1 - mp.cos(beta * x)) ** 2 * mp.cos(beta * x), [0, 1])


def f1(beta):
    """F1(beta), Eq. (16)."""
    beta = mpf(beta)
    return integral_i(beta) / (1 - mp.cos(beta)) ** 3


def f2(beta):
    """F2(beta), Eq. (17)."""
    beta = mpf(beta)
    return (beta - mp.sin(beta)) / (1 - mp.cos(beta))


def f1_prime(beta, i_beta=None):
    """dF1/dbeta from Eq. (16): I'/D^3 - 3 I sin(beta)/D^4, I' = integrand at beta."""
    beta = mpf(beta)
    d = 1 - mp.cos(beta)
    i_val = integral_i(beta) if i_beta is None else i_beta
    return d**2 * mp.cos(beta) / d**3 - 3 * i_val * mp.sin(beta) / d**4


def f2_prime(beta):
    """dF2/dbeta from Eq. (17) by the quotient rule (d(beta - sin beta)/dbeta = D)."""
    beta = mpf(beta)
    d = 1 - mp.cos(beta)
    return (d * d - (beta - mp.sin(beta)) * mp.sin(beta)) / d**2


def stationarity(beta, delta, c_star):
    """Eq. (19) divided by delta*: delta^2 F1' + C* delta F2 F2' + F2'."""
    g = f2_prime(beta)
    return delta**2 * f1_prime(beta) + c_star * delta * f2(beta) * g + g


def solve_beta(delta, c_star):
    """beta at delta* (0 < delta* <= 1) on the physical branch of Eq. (19)."""
    with mp.workdps(DPS):
        delta, c_star = mpf(delta), mpf(c_star)
        h = lambda b: stationarity(b, delta, c_star)  # noqa: E731
        # Eq. (22) as a first guess; Eq. (19) is negative for small beta (F1' ~ -2/(5b^2))
        # and positive beyond the root on the branch that starts at beta = 0.
        guess = mp.sqrt(mpf(6) / 5) * delta
        hi = min(2 * guess, mpf("1.3"))
        while h(hi) <= 0:
            hi = min(2 * hi, mpf("1.3"))
            if hi == mpf("1.3") and h(hi) <= 0:
                raise ValueError(f"no root below 1.3 for delta={delta}, C*={c_star}")
        lo = hi / 2
        while h(lo) >= 0:
            lo /= 2
        beta = mp.findroot(h, (lo, hi), solver="anderson")
        beta = mp.findroot(h, beta)  # secant polish to full working precision
        if not lo <= beta <= hi:
            raise ArithmeticError("root left its bracket")
        return +beta


def q_star(delta, c_star):
    """Q* of the volume solution at delta* (Eq. 20 corrected); 0 at delta* = 0."""
    return pinch_point(delta, c_star)["q_star"]


def pinch_point(delta, c_star):
    """dict(beta, q_star, shortening_ratio = Delta/R0 = delta* F2 (Eqs. 13-14)) at delta*."""
    with mp.workdps(DPS):
        delta, c_star = mpf(delta), mpf(c_star)
        if delta == 0:
            return {"beta": mpf(0), "q_star": mpf(0), "shortening_ratio": mpf(0)}
        beta = solve_beta(delta, c_star)
        g1, g2 = f1(beta), f2(beta)
        q = 3 * delta**2 * g1 + g2 + c_star * delta * g2**2
        return {"beta": +beta, "q_star": +q, "shortening_ratio": delta * g2}
