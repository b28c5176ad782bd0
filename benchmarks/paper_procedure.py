"""The paper's own procedure for the kink law, as a baseline for the benchmarks.

Fay & Steele (2000), Sec. 3 and 5: "Using from 50 to 500 points in a numerical
integration procedure produces essentially the same results."  This module does what
that sentence describes, and nothing cleverer, so that benchmarks/run_time_vs_error.py
can put the library's exact path and tables next to it.  It is written here, not in
tubefold, and imports nothing from tubefold.

Dimensionless (R0 = 1, lam = L/R0), one half of the tube, as in
docs/theory.md §2-§3:

* parameter t (the paper's theta) from 0 to beta;
* bottom generator S(t) = r_b (cos(phi-beta) - cos(phi-t), sin(phi-t) - sin(phi-beta)),
  Eqs. (45)-(46);
* top generator / partition P(t) = (x0 - r_b t, 0), x0 = r_b (cos(phi-beta) - cos phi)
  + 2 cos phi; in case (c) P(t) = (max(2 (1 - t), 0), 0);
* cases: (a) phi <= 1: r_b = 2, beta = phi; (b) straight partition, phi > 1:
  sin(beta)/beta = sin(phi) (Eq. 47), r_b from Eq. (48); (c) wrinkled partition,
  phi > 1: r_b = 2, beta = phi;
* H = |P - S|, A(H) = pi (1 - (1 - H/2)^2) (Eq. 5), C = (P + S)/2, n the unit
  in-plane normal to P - S, integrand |C'(t) . n(t)| A(H(t)) (zero where H = 0);
* V_half - pi L/2 = -pi r_b beta + int_0^beta |C' . n| A dt   (Eq. 10).  The constant
  pi L/2 is left out: dV/dphi does not see it (keeping it would add ~1e-16 * 72 / h
  of rounding to the difference quotient, 7e-11 at h = 1e-4: harmless either way).

Numerics, the paper's way:

* the integral by the plain N-point trapezoid rule on [0, beta] (N points, N - 1
  equal panels), in every case -- in particular NOT split at t = 1 in case (c), where
  the integrand has a kink, and with no grading towards t = 1 where H nearly
  vanishes for phi close to 1;
* dV/dphi by a central finite difference (V(phi + h) - V(phi - h)) / (2 h), with
  h = 1e-4 by default (DEFAULT_STEP).  Why 1e-4: the truncation error of the central
  difference, h^2 V'''/6, is ~1e-9 relative there, far below the quadrature error of
  N <= 5000 points (1e-5 .. 1e-8), while the rounding error of the quotient,
  ~1e-16 |V| / h, is ~1e-12.  Much smaller steps expose the trapezoid error's
  non-smooth dependence on phi (case (c): the kink at t = 1 moves through the grid)
  and the rounding; much larger ones the truncation error.  Near phi = 0 the step is
  min(h, phi), so that the stencil stays in phi >= 0 (a forward difference at
  phi = 0 itself).  Both V(phi +- h) use the formula of the case that phi itself
  belongs to (each case's formula is continued a little across phi = 1 and the
  crossover, as the mpmath reference does), so the stencil never mixes cases; it does
  not make a difference quotient across phi = 1 one-sided, though (the case-(a)
  formula above 1 and the case-(b) formula below 1 are continuations only);
* M* = -(2/pi) dV/dphi (Eq. 51 / M_w), Q* = M* / (2 delta') (Eq. 50 as corrected),
  with delta' the derivative of Eq. (49) taken analytically (beta' by implicit
  differentiation of Eq. (47), r_b' by differentiating Eq. (48)); delta' is not
  where the error comes from.

Vectorised over phi with numpy; the (angles x N) grid is processed in chunks of at
most CHUNK_ELEMENTS elements (10^6 angles x 5000 points would be 40 GB per array).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["DEFAULT_STEP", "CHUNK_ELEMENTS", "straight_beta", "half_volume", "volume_slope",
           "delta_slope", "kink_law", "own_crossover", "cases_of"]

#: central-difference step in phi [rad]
DEFAULT_STEP = 1e-4
#: largest (angles x points) block processed at once (each temporary is 8x this in
#: bytes; 2^16 measured fastest of 2^14 .. 2^20 on the benchmark machine)
CHUNK_ELEMENTS = 1 << 16


def _one_minus_sin(phi: np.ndarray) -> np.ndarray:
    """1 - sin(phi) = 2 sin^2((pi/2 - phi)/2), without cancellation near pi/2."""
    return 2.0 * np.sin(0.5 * (0.5 * math.pi - phi)) ** 2


def straight_beta(phi: np.ndarray) -> np.ndarray:
    """Root beta of sin(beta)/beta = sin(phi), Eq. (47), by Newton's method on
    F(b) = sin(b) - b sin(phi) from the small-beta estimate b^2 = 6 (1 - sin phi).
    Also continues a little below phi = 1 (beta slightly above 1)."""
    phi = np.asarray(phi, dtype=float)
    s = np.sin(phi)
    b = np.sqrt(6.0 * _one_minus_sin(phi))
    for _ in range(12):
        b = b - (np.sin(b) - b * s) / (np.cos(b) - s)
    return b


def _geometry(phi: np.ndarray, case: str):
    """(beta, r_b, x0) of the case (docs/theory.md §2)."""
    if case in ("a", "c"):
        return phi, np.full_like(phi, 2.0), np.full_like(phi, 2.0)
    beta = straight_beta(phi)
    s = np.sin(phi)
    r_b = 2.0 * s / (s - np.sin(phi - beta))  # Eq. (48)
    x0 = r_b * (np.cos(phi - beta) - np.cos(phi)) + 2.0 * np.cos(phi)  # = r_b beta
    return beta, r_b, x0


def _integrand(t: np.ndarray, phi: np.ndarray, case: str, beta, r_b, x0, side=None) -> np.ndarray:
    """|C'(t) . n(t)| A(H(t)) on a grid t of shape (m, n), one row per angle.

    ``side`` (case (c) only): None decides P' by t < 1 pointwise (the paper's way);
    "before"/"after" force the branch t <= 1 / t >= 1, for the split diagnostic."""
    rb = r_b[:, None]
    a = phi[:, None] - t  # phi - t
    g = (phi - beta)[:, None]
    sa, ca = np.sin(a), np.cos(a)
    sx = rb * (np.cos(g) - ca)  # Eq. (45)
    sy = rb * (sa - np.sin(g))  # Eq. (46)
    dsx = -rb * sa  # d/dt of Eq. (45)
    dsy = -rb * ca  # d/dt of Eq. (46)
    if case == "c":
        before = t < 1.0 if side is None else np.full(t.shape, side == "before")
        px = np.where(before, np.maximum(2.0 * (1.0 - t), 0.0), 0.0)
        dpx = np.where(before, -2.0, 0.0)
    else:
        px = x0[:, None] - rb * t
        dpx = -rb
    dx = px - sx  # P - S = (dx, dy)
    dy = -sy
    h = np.sqrt(dx * dx + dy * dy)  # H
    cx = 0.5 * (dpx + dsx)  # C' = (P' + S')/2
    cy = 0.5 * dsy
    # |C' . n| with n = (-dy, dx)/H; A(H) = pi (1 - (1 - H/2)^2), Eq. (5)
    with np.errstate(invalid="ignore", divide="ignore"):
        cn = np.abs(cy * dx - cx * dy) / h
    area = math.pi * (1.0 - (1.0 - 0.5 * h) ** 2)
    return np.where(h > 0.0, cn * area, 0.0)  # zero where H = 0 (docs/theory.md §3)


def _trapezoid(phi: np.ndarray, case: str, n: int, lo, hi, geom, side=None) -> np.ndarray:
    """n-point trapezoid rule of the integrand on [lo, hi] (arrays, one per angle)."""
    u = np.linspace(0.0, 1.0, n)
    t = lo[:, None] + (hi - lo)[:, None] * u
    f = _integrand(t, phi, case, *geom, side=side)
    return (hi - lo) / (n - 1) * (f.sum(axis=1) - 0.5 * (f[:, 0] + f[:, -1]))


def _half_volume_block(phi: np.ndarray, case: str, n: int, split_c: bool = False) -> np.ndarray:
    """V_half - pi L/2 at the 1-d angles phi, trapezoid with n points on [0, beta]."""
    geom = _geometry(phi, case)
    beta, r_b, _ = geom
    zero = np.zeros_like(phi)
    if split_c and case == "c":  # diagnostic only, not the paper: n points on each side of t = 1
        one = np.minimum(beta, 1.0)
        integral = (_trapezoid(phi, case, n, zero, one, geom, "before")
                    + _trapezoid(phi, case, n, one, beta, geom, "after"))
    else:
        integral = _trapezoid(phi, case, n, zero, beta, geom)
    return integral - math.pi * r_b * beta  # Eq. (10): straight part pi (L/2 - r_b beta)


def half_volume(phi, case: str, n: int = 50, split_c: bool = False) -> np.ndarray:
    """V_half(phi) - pi L/2 for one case of Fig. 8 (any array of angles), chunked.

    ``split_c=True`` is a diagnostic, NOT the paper's procedure: in case (c) it
    integrates [0, 1] and [1, beta] separately (n points each), so that the jump of
    the integrand at t = 1 (P' jumps from (-2, 0) to 0) falls on a node."""
    phi = np.asarray(phi, dtype=float)
    flat = phi.reshape(-1)
    out = np.empty_like(flat)
    step = max(1, CHUNK_ELEMENTS // n)
    for i in range(0, flat.size, step):
        out[i:i + step] = _half_volume_block(flat[i:i + step], case, n, split_c)
    return out.reshape(phi.shape)


def volume_slope(phi, case: str, n: int = 50, h: float = DEFAULT_STEP,
                 split_c: bool = False) -> np.ndarray:
    """dV_half/dphi by the central difference of half_volume (step min(h, phi);
    forward difference at phi = 0)."""
    phi = np.asarray(phi, dtype=float)
    step = np.where(phi > 0.0, np.minimum(h, phi), h)
    lo = np.where(phi > 0.0, phi - step, phi)
    hi = phi + step
    v = half_volume(np.concatenate([hi.reshape(-1), lo.reshape(-1)]), case, n, split_c)
    m = phi.size
    return ((v[:m] - v[m:]) / (hi.reshape(-1) - lo.reshape(-1))).reshape(phi.shape)


def delta_slope(phi, case: str, lam: float) -> np.ndarray:
    """d delta/dphi / R0 from Eq. (49), differentiated analytically:
    delta = (lam/2)(1 - cos phi) + 2 sin phi + r_b B, B = -sin phi + sin(phi - beta) + beta cos phi."""
    phi = np.asarray(phi, dtype=float)
    s, c = np.sin(phi), np.cos(phi)
    if case in ("a", "c"):  # r_b = 2, beta = phi: Eq. (1)
        return 0.5 * lam * s + 2.0 * (c - phi * s)
    beta = straight_beta(phi)
    g = phi - beta
    db = c * beta * beta / (beta * np.cos(beta) - np.sin(beta))  # implicit d/dphi of Eq. (47)
    den = s - np.sin(g)
    r_b = 2.0 * s / den  # Eq. (48)
    dr_b = 2.0 * (c * den - s * (c - np.cos(g) * (1.0 - db))) / (den * den)
    bracket = -s + np.sin(g) + beta * c
    dbracket = -c + np.cos(g) * (1.0 - db) + db * c - beta * s
    return 0.5 * lam * s + 2.0 * c + dr_b * bracket + r_b * dbracket


def own_crossover(n: int = 50, h: float = DEFAULT_STEP) -> float:
    """The crossover angle as the procedure itself finds it: the root in (1, pi/2) of
    V_b - V_c (both by the n-point trapezoid rule), by bisection."""
    grid = np.linspace(1.0 + 1e-3, 0.5 * math.pi - 1e-2, 60)
    diff = half_volume(grid, "b", n) - half_volume(grid, "c", n)
    k = int(np.argmax(diff <= 0.0))
    lo, hi = float(grid[k - 1]), float(grid[k])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        d = float(half_volume(np.array([mid]), "b", n)[0] - half_volume(np.array([mid]), "c", n)[0])
        lo, hi = (mid, hi) if d > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def cases_of(phi: np.ndarray, partition: str, crossover: float | None) -> dict[str, np.ndarray]:
    """Masks of the angles each case handles: (a) phi <= 1; beyond, (b) for straight,
    (c) for wrinkled, and for minimum-energy (b) up to the crossover, (c) beyond."""
    a = phi <= 1.0
    if partition == "straight":
        return {"a": a, "b": ~a}
    if partition == "wrinkled":
        return {"a": a, "c": ~a}
    if partition != "minimum-energy":
        raise ValueError(f"unknown partition {partition!r}")
    b = ~a & (phi <= crossover)
    return {"a": a, "b": b, "c": ~a & ~b}


def kink_law(phi, partition: str = "minimum-energy", lam: float = 46.0, n: int = 50,
             h: float = DEFAULT_STEP, crossover: float | None = None, split_c: bool = False):
    """(M*, Q*) at the angles phi by the paper's procedure.

    ``crossover``: the b/c switch angle of the minimum-energy partition; default: the
    procedure's own estimate (own_crossover(n)).  The benchmark passes the exact value,
    so that its error measures the quadrature and the difference quotient only.
    ``split_c``: see half_volume (a diagnostic, not the paper's procedure).
    """
    phi = np.asarray(phi, dtype=float)
    flat = phi.reshape(-1)
    if partition == "minimum-energy" and crossover is None:
        crossover = own_crossover(n, h)
    m = np.empty_like(flat)
    q = np.empty_like(flat)
    for case, mask in cases_of(flat, partition, crossover).items():
        if mask.any():
            x = flat[mask]
            mm = -2.0 / math.pi * volume_slope(x, case, n, h, split_c)  # Eq. (51) / M_w
            m[mask] = mm
            q[mask] = mm / (2.0 * delta_slope(x, case, lam))  # Eq. (50), corrected
    return m.reshape(phi.shape), q.reshape(phi.shape)


if __name__ == "__main__":  # a quick look: the paper's "50 to 500 points"
    for n_pts in (50, 500):
        m0, q0 = kink_law(np.array([0.5, 1.2, 1.5]), "wrinkled", 46.0, n_pts)
        print(n_pts, m0, q0)
