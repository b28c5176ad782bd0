"""The volume of the kinked half tube and its exact phi-derivative.

Dimensionless (R0 = 1), one half of the tube.  Eq. (10) with the section area of
Eq. (5):

    V_half(phi) = pi (L/2 - l(phi)) + V_k(phi),   l = r_b beta (straight part),
    V_k(phi)    = int |C'(t) . n(t)| A(H(t)) dt   over the kink region,

where P(t) and S(t) are the points of the top and bottom generators at the same arc
length from the tube end (Eqs. (45)-(46)), C = (P + S)/2, H = |P - S|, n the in-plane
unit normal to P - S, and A(H) = pi (1 - (1 - H/2)^2) (Eq. 5).

Two identities make the integrand cheap and exact to differentiate.  With
D = S - P and E = P' + S' (the prime is d/dw),

    |C' . n| = |E x D| / (2 |D|)   and   A(H) = pi H (1 - H/4),

so  |C' . n| A(H) = (pi/2) |E x D| (1 - |D|/4):  no division by H, which vanishes at
the plane of symmetry in cases (b) and (c).

The integration variable is w = beta - t, the arc angle measured from the plane of
symmetry of the kink (w = 0 there, w = beta where the kink meets the straight part).
With it (R0 = 1):

* cases (a) and (c): S = (2 (1 - cos w), 2 sin w) and P = (eps + 2 w, 0) with
  eps = 2 - 2 phi; the integrand depends on phi only through eps, so
  dV_k/dphi = f(phi) - 2 int df/d eps dw  (Leibniz rule: the end point w = phi moves).
* case (c), 0 <= w <= phi - 1: the partition's tip is at the contact point, P = 0,
  and the integrand does not depend on phi at all: it is 4 pi sin^2(w/2)(1 - sin(w/2)).
  The integrand jumps at the split point w = phi - 1 (P' jumps from (2, 0) to 0), so
  the moving split point adds g(phi - 1) - f(phi - 1; eps) to the derivative.
* case (b): S = 2 r_b sin(w/2) (sin m, cos m) with m = phi - beta + w/2 and
  P = (r_b w, 0) (the partition ends at the plane of symmetry, x0 = r_b beta);
  the integrand depends on phi through r_b and gamma = phi - beta, and
  dV_k/dphi = f(beta) beta' + int (df/dr_b r_b' + df/dgamma gamma') dw.

Quadrature.  Gauss-Legendre.  In case (a) just below phi = 1, and in case (c) just
above it at the contact point w = phi - 1, H comes close to zero at an end of the
interval: |D|^2 has a pair of complex zeros at w0 = -eps/4 +- i |eps|/4 (to first order
in eps), a branch point of |D| at distance ~|eps|/3 from the end of the interval.  A
plain rule would lose digits there; the substitution w = a + b sinh(s), a = -eps/4,
b = |eps|/4 (the sinh transformation for nearly singular integrands, Johnston &
Elliott 2005) makes the integrand smooth in s for every eps.  Case (b) has no such
point: D vanishes linearly at w = 0, so |D| = w |D/w| is analytic there.

This module imports only numpy and math.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from . import geometry

__all__ = [
    "DEFAULT_NODES",
    "kink_volume_a",
    "kink_volume_b",
    "kink_volume_c",
    "half_volume",
    "crossover_angle",
]

#: Gauss-Legendre nodes per integral of the exact path: 32 leave at most 3e-14 relative
#: error in dV/dphi at every angle (24 nodes 3e-11, 16 nodes 2e-7), against a 160-node
#: rule in benchmarks/convergence.py (docs/theory.md §3).
DEFAULT_NODES = 32

_HALF_PI = math.pi / 2.0
_PI_2 = math.pi / 2.0
# Below this |eps| the plain rule is used: the branch point is then so close to the
# end of the interval that its effect on dV/dphi (of order eps^2) is below 1e-14
# relative, while the sinh map would need more nodes (its interval in s grows like
# log(1/eps)).  Measured: plain rule, |eps| = 1e-6: 1e-13; sinh map, 32 nodes: 3e-14.
_EPS_PLAIN = 1e-6


def _as_array(phi) -> np.ndarray:
    """phi as a float or complex ndarray (complex for complex-step differentiation)."""
    phi = np.asarray(phi)
    return phi if np.iscomplexobj(phi) else phi.astype(float, copy=False)


@functools.lru_cache(maxsize=None)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights mapped to [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def _nodes_linear(lo: np.ndarray, hi: np.ndarray, n: int):
    """Nodes (shape (..., n)) and weights for int_lo^hi on a plain Gauss rule."""
    x, wt = _gauss(n)
    span = (hi - lo)[..., None]
    return lo[..., None] + span * x, span * wt


def _nodes_sinh(lo: np.ndarray, hi: np.ndarray, eps: np.ndarray, n: int,
                plain_below: float = _EPS_PLAIN):
    """Nodes and weights for int_lo^hi after w = a + b sinh(s), a = -eps/4, b = |eps|/4.

    The map puts the branch point of |D| at s = asinh(+-i) distance from the real
    axis, far from the interval in s.  Where |eps| < plain_below the plain rule is used.
    """
    x, wt = _gauss(n)
    plain = np.abs(eps.real) < plain_below
    if plain.all():
        return _nodes_linear(lo, hi, n)
    safe_eps = np.where(plain, 1.0, eps)
    a = (-0.25 * safe_eps)[..., None]
    b = (0.25 * np.sign(safe_eps.real) * safe_eps)[..., None]  # |eps|/4, complex-step safe
    s_lo = np.arcsinh((lo[..., None] - a) / b)
    s_hi = np.arcsinh((hi[..., None] - a) / b)
    s = s_lo + (s_hi - s_lo) * x
    w_sinh = a + b * np.sinh(s)
    wt_sinh = (s_hi - s_lo) * wt * b * np.cosh(s)
    if not plain.any():
        return w_sinh, wt_sinh
    w_plain, wt_plain = _nodes_linear(lo, hi, n)
    p = plain[..., None]
    return np.where(p, w_plain, w_sinh), np.where(p, wt_plain, wt_sinh)


def _integrand_ac(w: np.ndarray, eps: np.ndarray):
    """Cases (a)/(c) before contact: f(w; eps) and df/d eps (R0 = 1).

    S = (2(1 - cos w), 2 sin w), S' = (2 sin w, 2 cos w)     Eqs. (45)-(46), r_b = 2
    P = (eps + 2w, 0),           P' = (2, 0)                 partition, notes case (a)
    D = S - P = (4 sin^2(w/2) - eps - 2w, 2 sin w)
    E x D = 4 sin w + 8 sin^2(w/2) + 2 (eps + 2w) cos w      (E = P' + S', simplified)
    f = (pi/2) |E x D| (1 - |D|/4)                           Eqs. (5), (10)
    """
    sin_w = np.sin(w)
    cos_w = np.cos(w)
    s = np.sin(0.5 * w)
    s2 = s * s
    dx = 4.0 * s2 - eps - 2.0 * w
    dy = 2.0 * sin_w
    cross = 4.0 * (sin_w + 2.0 * s2) + 2.0 * (eps + 2.0 * w) * cos_w
    h = np.sqrt(dx * dx + dy * dy)
    sign = np.sign(cross.real)
    one_m = 1.0 - 0.25 * h
    f = _PI_2 * sign * cross * one_m
    # d/d eps: d(E x D) = 2 cos w, d|D| = -D_x/|D|
    df = _PI_2 * sign * (2.0 * cos_w * one_m + 0.25 * cross * dx / h)
    return f, df


def _integrand_contact(w: np.ndarray) -> np.ndarray:
    """Case (c) beyond the contact point, P = 0: (pi/2)|S' x S|(1 - |S|/4).

    S' x S = 4 (1 - cos w) = 8 sin^2(w/2) and |S| = 4 sin(w/2).
    """
    s = np.sin(0.5 * w)
    return 4.0 * math.pi * s * s * (1.0 - s)


def _with_ends(w: np.ndarray, *ends: np.ndarray) -> np.ndarray:
    """The quadrature nodes with extra points appended on the last axis, so that the
    Leibniz end terms come out of the same integrand call as the quadrature."""
    return np.concatenate([w] + [e[..., None] for e in ends], axis=-1)


def _dot(wt: np.ndarray, f: np.ndarray) -> np.ndarray:
    """sum over the last axis of wt * f (f may carry extra points beyond wt's length)."""
    return np.einsum("...i,...i->...", wt, f[..., : wt.shape[-1]])


def kink_volume_a(phi: np.ndarray, nodes: int = DEFAULT_NODES):
    """Kink-region volume V_k of case (a) and dV_k/dphi; 0 <= phi (<= 1 physically).

    r_b = 2, beta = phi; the formula is analytic across phi = 1, so the one-sided
    limits at phi = 1 from below are the values at phi = 1.
    """
    phi = _as_array(phi)
    eps = 2.0 - 2.0 * phi
    w, wt = _nodes_sinh(np.zeros_like(phi), phi, eps, nodes)
    f, df = _integrand_ac(_with_ends(w, phi), eps[..., None])
    # Leibniz rule: the end w = phi moves (d/dphi = 1), and d eps/dphi = -2.
    return _dot(wt, f), f[..., -1] - 2.0 * _dot(wt, df)


def kink_volume_c(phi: np.ndarray, nodes: int = DEFAULT_NODES, with_volume: bool = True):
    """Kink-region volume V_k of case (c) (wrinkled partition) and dV_k/dphi; phi >= 1.

    The partition's tip stays at the contact point, P = (max(2(1 - t), 0), 0): the
    integrand has a kink at t = 1, i.e. w = phi - 1, where the interval is split.
    ``with_volume=False`` skips the contact piece, which only V_k needs (its
    integrand does not depend on phi); V_k is then returned as NaN.
    """
    phi = _as_array(phi)
    eps = 2.0 - 2.0 * phi
    eta = phi - 1.0
    w, wt = _nodes_sinh(eta, phi, eps, nodes)
    f, df = _integrand_ac(_with_ends(w, phi), eps[..., None])
    # The split point w = eta moves with phi (d eta/dphi = 1): the contact piece gains
    # g(eta), the other piece loses f(eta; eps).  P = 0 on both sides (eps + 2 eta = 0),
    # but P' jumps from (2, 0) to 0, so the integrands differ there:
    # f(eta; eps) = (pi/2)(4 sin eta + 8 sin^2(eta/2))(1 - sin(eta/2)) and
    # g(eta) = 4 pi sin^2(eta/2)(1 - sin(eta/2)), so g - f = -2 pi (1 - sin(eta/2)) sin eta.
    jump = -2.0 * math.pi * (1.0 - np.sin(0.5 * eta)) * np.sin(eta)
    dv = f[..., -1] + jump - 2.0 * _dot(wt, df)
    if not with_volume:
        return np.full_like(dv, np.nan), dv
    w0, wt0 = _nodes_linear(np.zeros_like(phi), eta, nodes)
    return _dot(wt, f) + _dot(wt0, _integrand_contact(w0)), dv


#: The second derivative (stiffness) integrates d2f/d eps2, whose near-singularity at
#: the end of the interval is stronger than that of f: it uses the sinh map down to
#: |eps| = _EPS_PLAIN_D2 with STIFFNESS_NODES nodes.
STIFFNESS_NODES = 40
_EPS_PLAIN_D2 = 1e-14
_CS = 1e-30  # complex step: Im f(x + i s)/s = f'(x) to rounding


def second_derivative_ac(phi: np.ndarray, case: str, nodes: int = STIFFNESS_NODES) -> np.ndarray:
    """d2 V_half / dphi2 for case (a) or (c), by the Leibniz rule applied twice.

    case (a):  V'' = f_w(phi) - 4 f_eps(phi) + 4 int_0^phi f_eps,eps dw
    case (c):  V'' = f_w(phi) - 4 f_eps(phi) + 2 f_eps(eta) + jump'(eta)
                     + 4 int_eta^phi f_eps,eps dw,   eta = phi - 1
    (f at fixed w and eps; d eps/dphi = -2; the straight part -2 pi phi adds nothing).
    The partial derivatives of the integrand come from complex steps in w and eps at
    fixed nodes: this is the quadrature of the exact second derivative, not the
    derivative of a quadrature whose nodes move with phi.
    """
    phi = _as_array(phi)
    eps = 2.0 - 2.0 * phi
    lo = np.zeros_like(phi) if case == "a" else phi - 1.0
    w, wt = _nodes_sinh(lo, phi, eps, nodes, plain_below=_EPS_PLAIN_D2)
    n = w.shape[-1]
    ws = _with_ends(w + 0j, phi + 1j * _CS)
    es = np.concatenate([np.broadcast_to((eps + 1j * _CS)[..., None], w.shape),
                         (eps + 0j)[..., None]], axis=-1)
    f, df = _integrand_ac(ws, es)
    f_ee = _dot(wt, df.imag[..., :n]) / _CS
    out = f.imag[..., n] / _CS - 4.0 * df.real[..., n] + 4.0 * f_ee
    if case == "c":
        eta = lo
        sh = np.sin(0.5 * eta)
        # f_eps at the split point w = eta (D = S there, |D| = 4 sin(eta/2), D_x/|D| = sin(eta/2))
        cross = 4.0 * (np.sin(eta) + 2.0 * sh * sh)
        f_eps_split = _PI_2 * (2.0 * np.cos(eta) * (1.0 - sh) + 0.25 * cross * sh)
        # jump(eta) = -2 pi (1 - sin(eta/2)) sin(eta), see kink_volume_c
        djump = -2.0 * math.pi * ((1.0 - sh) * np.cos(eta) - 0.5 * np.cos(0.5 * eta) * np.sin(eta))
        out = out + 2.0 * f_eps_split + djump
    return out


def _integrand_b(w: np.ndarray, gamma_c: np.ndarray, r_b: np.ndarray):
    """Case (b): f, df/dr_b, df/dgamma with gamma = phi - beta (R0 = 1), given as its
    complement gamma_c = pi/2 - gamma = (pi/2 - phi) + beta: near phi = pi/2, gamma is
    close to pi/2 and cos(gamma + ...) would lose its relative accuracy; with the
    complement, cos(gamma + x) = sin(gamma_c - x) and sin(gamma + x) = cos(gamma_c - x).

    S = 2 r_b sin(w/2) (sin(gamma + w/2), cos(gamma + w/2))   Eqs. (45)-(46)
    P = (r_b w, 0)                                            partition, x0 = r_b beta
    D = r_b Dh,  Dh = (2 sin(w/2) sin(gamma + w/2) - w, 2 sin(w/2) cos(gamma + w/2))
    E = P' + S' = r_b (1 + sin(gamma + w), cos(gamma + w))
    E x D / r_b^2 = 2 sin(w/2) (cos(gamma + w/2) + sin(w/2)) + w cos(gamma + w)
    f = (pi/2) r_b^2 |Eh x Dh| (1 - r_b |Dh| / 4)             Eqs. (5), (10)
    """
    s = np.sin(0.5 * w)
    sm = np.cos(gamma_c - 0.5 * w)  # sin(gamma + w/2)
    cm = np.sin(gamma_c - 0.5 * w)  # cos(gamma + w/2)
    two_s = 2.0 * s
    dx = two_s * sm - w
    dy = two_s * cm
    cross = two_s * (cm + s) + w * np.sin(gamma_c - w)  # ... + w cos(gamma + w)
    h = np.sqrt(dx * dx + dy * dy)
    sign = np.sign(cross.real)
    acr = sign * cross
    rh = r_b * h
    one_m = 1.0 - 0.25 * rh
    r2 = _PI_2 * r_b * r_b
    f = r2 * acr * one_m
    df_dr = _PI_2 * acr * r_b * (2.0 - 0.75 * rh)
    # d/d gamma: d(Eh x Dh) = -2 sin(w/2) sin(gamma + w/2) - w sin(gamma + w),
    # dDh = (Dh_y, -2 sin(w/2) sin(gamma + w/2)), so d|Dh| = -w Dh_y / |Dh|
    dcross = -two_s * sm - w * np.cos(gamma_c - w)  # ... - w sin(gamma + w)
    df_dg = r2 * sign * (dcross * one_m + 0.25 * cross * r_b * w * dy / h)
    return f, df_dr, df_dg


def kink_volume_b(phi: np.ndarray, nodes: int = DEFAULT_NODES, geom=None):
    """Kink-region volume V_k of case (b) (straight partition) and dV_k/dphi.

    Domain 1 <= phi < pi/2.  Returns ``(v, dv, l, dl)`` with the kink length
    l = r_b beta and dl/dphi, which the straight part pi (L/2 - l) needs.
    ``geom`` is ``geometry.straight_geometry(phi)`` if the caller has it already.
    """
    phi = _as_array(phi)
    beta, r_b, dbeta, dr_b = geometry.straight_geometry(phi) if geom is None else geom
    gamma_c = geometry.cos_complement(phi) + beta  # pi/2 - (phi - beta)
    w, wt = _nodes_linear(np.zeros_like(phi), beta, nodes)
    f, df_dr, df_dg = _integrand_b(_with_ends(w, beta), gamma_c[..., None], r_b[..., None])
    # Leibniz rule: the end w = beta moves (beta'), r_b and gamma = phi - beta change.
    dv = f[..., -1] * dbeta + _dot(wt, df_dr) * dr_b + _dot(wt, df_dg) * (1.0 - dbeta)
    return _dot(wt, f), dv, r_b * beta, dr_b * beta + r_b * dbeta


def half_volume(phi: np.ndarray, case: str, nodes: int = DEFAULT_NODES, geom=None,
                with_volume: bool = True):
    """pi (L/2 - l) + V_k without the L term: returns ``(V_half - pi L/2, dV_half/dphi)``.

    ``case`` is "a", "b" or "c" (Fig. 8).  The L term is a constant that the
    derivative does not see; the law adds it back for ``volume``.  ``geom``: the
    case-(b) geometry if the caller has it already.  ``with_volume=False`` lets case
    (c) skip work that only the volume needs (the volume is then NaN).
    """
    if case == "b":
        v, dv, length, dlength = kink_volume_b(phi, nodes, geom)
        return v - math.pi * length, dv - math.pi * dlength
    if case == "a":
        v, dv = kink_volume_a(phi, nodes)
    else:
        v, dv = kink_volume_c(phi, nodes, with_volume)
    phi = _as_array(phi)
    return v - 2.0 * math.pi * phi, dv - 2.0 * math.pi


@functools.lru_cache(maxsize=None)
def crossover_angle(nodes: int = DEFAULT_NODES) -> float:
    """The kink angle in (1, pi/2) beyond which the wrinkled partition (c) keeps more
    volume than the straight one (b): the root of V_b(phi) = V_c(phi).

    The difference does not depend on L (the L/2 terms cancel).  Newton's method with
    the exact derivatives, from a bracket found on a coarse grid.
    """
    def diff(x: float) -> tuple[float, float]:
        vb, dvb = half_volume(np.array(x), "b", nodes)
        vc, dvc = half_volume(np.array(x), "c", nodes)
        return float(vb - vc), float(dvb - dvc)

    grid = np.linspace(1.0 + 1e-6, _HALF_PI - 1e-3, 64)
    vals = [diff(float(x))[0] for x in grid]
    k = next(i for i in range(1, len(grid)) if vals[i - 1] > 0.0 >= vals[i])
    lo, hi = float(grid[k - 1]), float(grid[k])
    x = 0.5 * (lo + hi)
    for _ in range(50):
        g, dg = diff(x)
        if g > 0.0:
            lo = x
        else:
            hi = x
        step = g / dg
        x_new = x - step
        if not lo < x_new < hi:
            x_new = 0.5 * (lo + hi)
        if abs(x_new - x) <= 4e-16 * x:
            return x_new
        x = x_new
    return x
