"""Geometry of the kinked half tube: cases (a), (b), (c) of Fig. 8.

Dimensionless (R0 = 1).  Everything here is for ONE HALF of the tube (one side of
the plane of symmetry of the kink), as in ``docs/theory.md §1``.

Case (a), phi <= 1, and case (c), phi > 1 with a wrinkled partition:
    r_b = 2, beta = phi                                   (Sec. 3.2, Fig. 8a/c)
Case (b), phi > 1 with a straight partition:
    sin(beta) / beta = sin(phi)                           Eq. (47)
    r_b = 2 sin(phi) / (sin(phi) - sin(phi - beta))       Eq. (48)
The section at the plane of symmetry, the narrowest of the kink (the gas's way through a
fold; docs/theory.md §12):
    A = pi (1 - phi^2)  (|phi| < 1),   0  (|phi| >= 1)    Eq. (5) with H = 2 - 2 |phi|

This module is self-contained on purpose (it imports only math and numpy): the FMU
build copies it into the FMU's resources, where tubefold is not installed.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "HALF_PI",
    "HALF_PI_LO",
    "SERIES_X_MINUS_SIN",
    "SERIES_SIN_MINUS_X_COS",
    "SERIES_SWITCH",
    "NEWTON_STEPS",
    "KINK_CONTACT_ANGLE",
    "straight_beta",
    "straight_geometry",
    "straight_kink_length",
    "straight_domain_end",
    "min_slenderness",
    "shift",
    "cos_complement",
    "symmetry_section_area",
    "fold_flow_area",
]

#: pi/2 split in two floats, so that pi/2 - phi is exact for phi near pi/2.
HALF_PI = math.pi / 2.0
HALF_PI_LO = 6.123233995736766e-17  # pi/2 - float(pi/2)

#: The kink angle at which the partition reaches the bottom generator (Sec. 3.2):
#: the partition has length r_b * phi = 2 phi and the tube diameter is 2.
KINK_CONTACT_ANGLE = 1.0

# Taylor coefficients for small x (|x| <= 0.6: the neglected term is below 1 ulp):
# x - sin x = sum_{k>=1} (-1)^(k+1) x^(2k+1) / (2k+1)!
SERIES_X_MINUS_SIN = [(-1.0) ** (k + 1) / math.factorial(2 * k + 1) for k in range(1, 11)]
# sin x - x cos x = sum_{k>=1} (-1)^(k+1) 2k x^(2k+1) / (2k+1)!
SERIES_SIN_MINUS_X_COS = [(-1.0) ** (k + 1) * 2 * k / math.factorial(2 * k + 1) for k in range(1, 11)]
SERIES_SWITCH = 0.6


def _as_array(phi) -> np.ndarray:
    """phi as a float or complex ndarray (complex for complex-step differentiation)."""
    phi = np.asarray(phi)
    return phi if np.iscomplexobj(phi) else phi.astype(float, copy=False)


def _odd_series(x: np.ndarray, coeffs: list[float]) -> np.ndarray:
    """sum_k coeffs[k] x^(2k+3), by Horner in x^2."""
    x2 = x * x
    acc = np.full_like(x, coeffs[-1])
    for c in reversed(coeffs[:-1]):
        acc = acc * x2 + c
    return acc * x2 * x


def _x_minus_sin(x: np.ndarray) -> np.ndarray:
    """x - sin(x) without cancellation for small x."""
    return np.where(np.abs(x) < SERIES_SWITCH, _odd_series(x, SERIES_X_MINUS_SIN), x - np.sin(x))


def _sin_minus_x_cos(x: np.ndarray) -> np.ndarray:
    """sin(x) - x cos(x) without cancellation for small x."""
    return np.where(np.abs(x) < SERIES_SWITCH, _odd_series(x, SERIES_SIN_MINUS_X_COS), np.sin(x) - x * np.cos(x))


def cos_complement(phi: np.ndarray) -> np.ndarray:
    """pi/2 - phi, exact to rounding also for phi close to pi/2."""
    return (HALF_PI - phi) + HALF_PI_LO


def _x_minus_sin_scalar(x: float) -> float:
    if abs(x) >= SERIES_SWITCH:
        return x - math.sin(x)
    x2 = x * x
    acc = SERIES_X_MINUS_SIN[-1]
    for c in reversed(SERIES_X_MINUS_SIN[:-1]):
        acc = acc * x2 + c
    return acc * x2 * x


def _sin_minus_x_cos_scalar(x: float) -> float:
    if abs(x) >= SERIES_SWITCH:
        return math.sin(x) - x * math.cos(x)
    x2 = x * x
    acc = SERIES_SIN_MINUS_X_COS[-1]
    for c in reversed(SERIES_SIN_MINUS_X_COS[:-1]):
        acc = acc * x2 + c
    return acc * x2 * x


NEWTON_STEPS = 4  # from sqrt(6)*target the error is <3 %; 3 steps reach 1 ulp (mpmath check)


def straight_beta(phi: np.ndarray) -> np.ndarray:
    """beta of the straight partition, the root in (0, 1] of Eq. (47).

    Domain: 1 <= phi < pi/2 (phi = 1 gives beta = 1; beta -> 0 as phi -> pi/2).
    The equation is solved as 1 - sin(beta)/beta = 1 - sin(phi), both sides written
    without cancellation ((beta - sin beta)/beta and 2 sin^2((pi/2 - phi)/2)), by
    Newton's method on the square roots of both sides, which are nearly linear in beta.
    A one-element real input takes a pure-Python path (same steps, math module).
    """
    phi = _as_array(phi)
    if phi.size == 1 and not np.iscomplexobj(phi):
        return np.full(phi.shape, _straight_beta_scalar(float(phi.reshape(-1)[0])))
    c = cos_complement(phi)
    target = np.sqrt(2.0) * np.sin(0.5 * c)  # sqrt(1 - sin(phi))
    beta = np.sqrt(6.0) * target  # small-beta limit: sqrt(beta^2 / 6) = target
    for _ in range(NEWTON_STEPS):
        g = np.sqrt(_x_minus_sin(beta) / beta)  # sqrt(1 - sin(beta)/beta)
        dq = _sin_minus_x_cos(beta) / (beta * beta)  # d/d beta of g^2
        beta = beta - (g - target) * 2.0 * g / dq
    return beta


def _straight_beta_scalar(phi: float) -> float:
    """straight_beta for one float (the scalar path of the exact law)."""
    target = math.sqrt(2.0) * math.sin(0.5 * ((HALF_PI - phi) + HALF_PI_LO))
    beta = math.sqrt(6.0) * target
    for _ in range(NEWTON_STEPS):
        g = math.sqrt(_x_minus_sin_scalar(beta) / beta)
        dq = _sin_minus_x_cos_scalar(beta) / (beta * beta)
        beta = beta - (g - target) * 2.0 * g / dq
    return beta


def straight_geometry(phi: np.ndarray):
    """Case (b) geometry and its phi-derivatives.

    Returns ``(beta, r_b, dbeta, dr_b)`` for 1 <= phi < pi/2: beta from Eq. (47),
    r_b from Eq. (48), and their derivatives with respect to phi (implicit
    differentiation of Eq. (47), logarithmic differentiation of Eq. (48)).
    A one-element real input takes the pure-Python path (same formulas, math module).
    """
    phi = _as_array(phi)
    if phi.size == 1 and not np.iscomplexobj(phi):
        x = float(phi.reshape(-1)[0])
        parts = _geometry_from_beta(x, _straight_beta_scalar(x), math.sin, math.cos,
                                    _sin_minus_x_cos_scalar)
        return tuple(np.full(phi.shape, v) for v in parts)
    return _geometry_from_beta(phi, straight_beta(phi), np.sin, np.cos, _sin_minus_x_cos)


def _geometry_from_beta(phi, beta, sin, cos, sin_minus_x_cos):
    """r_b and the derivatives of the case-(b) geometry, for numpy arrays (np.sin, ...)
    or floats (math.sin, ...)."""
    half = 0.5 * beta
    # Cosines of angles near pi/2 are taken as sines of their complements (c = pi/2 - phi
    # is exact): cos(phi) = sin(c), cos(phi - beta/2) = sin(c + beta/2); as phi -> pi/2
    # both vanish and cos would lose their relative accuracy.
    c = cos_complement(phi)
    cos_phi = sin(c)
    cos_mid = sin(c + half)
    sin_mid = cos(c + half)
    sin_half = sin(half)
    sin_phi = sin(phi)
    # Eq. (48) with sin(phi) - sin(phi - beta) = 2 cos(phi - beta/2) sin(beta/2).
    r_b = sin_phi / (cos_mid * sin_half)
    # d/dphi of Eq. (47): (d/d beta)(sin b / b) beta' = cos(phi).
    dbeta = -cos_phi * beta * beta / sin_minus_x_cos(beta)
    # ln r_b = ln sin(phi) - ln cos(phi - beta/2) - ln sin(beta/2)
    dlog = (
        cos_phi / sin_phi
        + sin_mid / cos_mid * (1.0 - 0.5 * dbeta)
        - 0.5 * dbeta * cos(half) / sin_half
    )
    return beta, r_b, dbeta, r_b * dlog


def straight_kink_length(phi: float) -> float:
    """r_b * beta, the arc length of the bottom generator in the kink region, case (b)."""
    beta, r_b, _, _ = straight_geometry(np.asarray(phi, dtype=float))
    return float(r_b * beta)


def straight_domain_end(slenderness: float) -> float:
    """Largest kink angle of the straight partition for L/R0 = ``slenderness``.

    The kink region must fit in the half tube: r_b beta <= L/(2 R0).  In case (a)
    (phi <= 1) the kink length is 2 phi; in case (b) it grows without bound as
    phi -> pi/2.  Returns the phi where the kink length equals L/(2 R0) (bisection
    on phi, to 1 ulp), or raises ValueError when not even phi = 0+ fits.
    """
    half = 0.5 * float(slenderness)
    if not half > 0.0:
        raise ValueError(f"slenderness L/R0 must be positive, got {slenderness!r}")
    if half <= 2.0 * KINK_CONTACT_ANGLE:
        return half / 2.0  # case (a): 2 phi = L / 2
    lo, hi = KINK_CONTACT_ANGLE, HALF_PI
    while True:
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            return lo
        if straight_kink_length(mid) <= half:
            lo = mid
        else:
            hi = mid


def min_slenderness(partition: str, phi_max: float, crossover: float | None = None) -> float:
    """Shortest L/R0 whose half tube holds the kink region for every angle up to ``phi_max``.

    The kink length (arc of the bottom generator in the kink region) is 2 phi in
    cases (a) and (c) and r_b beta in case (b); it must not exceed L/(2 R0).
    ``partition`` is "straight", "wrinkled" or "minimum-energy"; the last uses case (b)
    only between 1 and the crossover angle, which the caller passes as ``crossover``
    (``tubefold.kink.law.crossover_angle()``; tables store it in their metadata).
    """
    need = 4.0 * phi_max
    if partition == "wrinkled" or phi_max <= KINK_CONTACT_ANGLE:
        return need
    if partition == "straight":
        last_b = phi_max
    elif partition == "minimum-energy":
        if crossover is None:
            raise ValueError("min_slenderness: the minimum-energy partition needs the crossover angle")
        last_b = min(phi_max, crossover)
    else:
        raise ValueError(f"partition must be straight, wrinkled or minimum-energy, got {partition!r}")
    return max(need, 2.0 * straight_kink_length(last_b))


def shift(phi: np.ndarray, r_b: np.ndarray, beta: np.ndarray, dr_b: np.ndarray, dbeta: np.ndarray,
          sin=np.sin, cos=np.cos):
    """The part of the end displacement that does not scale with L, and its slope.

    Eq. (49): delta = (L/2)(1 - cos phi) + h(phi) with
    h = 2 sin(phi) + r_b [beta cos(phi) - (sin(phi) - sin(phi - beta))]
    (R0 = 1).  Returns ``(h, dh/dphi)``.  Cases (a) and (c) pass r_b = 2, beta = phi,
    dr_b = 0, dbeta = 1, which gives h = 2 phi cos(phi), i.e. Eq. (1).  Cosines near
    pi/2 are sines of the exact complement (see straight_geometry).  Floats work with
    sin=math.sin, cos=math.cos (the scalar path).
    """
    half = 0.5 * beta
    c = cos_complement(phi)
    cos_phi = sin(c)
    sin_half = sin(half)
    cos_mid = sin(c + half)  # cos(phi - beta/2)
    bracket = beta * cos_phi - 2.0 * cos_mid * sin_half
    dbracket = (
        dbeta * cos_phi
        - beta * sin(phi)
        + 2.0 * cos(c + half) * (1.0 - 0.5 * dbeta) * sin_half
        - cos_mid * cos(half) * dbeta
    )
    h = 2.0 * sin(phi) + r_b * bracket
    dh = 2.0 * cos_phi + dr_b * bracket + r_b * dbracket
    return h, dh


def symmetry_section_area(phi):
    """A / R0^2 of the tube's section at the kink's plane of symmetry (docs/theory.md §12).

    There (w = 0) H = |P - S| = 2 - 2 |phi| in case (a), so Eq. (5) gives
    A = pi H (1 - H/4) = pi (1 - phi^2); for |phi| >= 1 (cases (b) and (c)) the partition
    touches the bottom generator there and A = 0.  Even in phi; ``phi`` a float (float
    result) or an array, |phi| <= pi/2 (not checked here)."""
    if type(phi) is float:
        x = abs(phi)
        return math.pi * (1.0 - x) * (1.0 + x) if x < KINK_CONTACT_ANGLE else 0.0
    x = np.abs(np.asarray(phi, dtype=float))
    return np.where(x < KINK_CONTACT_ANGLE, math.pi * (1.0 - x) * (1.0 + x), 0.0)


def fold_flow_area(phi, radius: float, leak_fraction: float = 0.0):
    """The flow area [m^2] of a fold at kink angle phi [rad], |phi| <= pi/2, for a tube of
    radius R0 = ``radius`` [m] > 0: R0^2 max(symmetry_section_area(phi), pi leak_fraction).

    ``leak_fraction`` in [0, 1]: the area left open where the paper's section closes
    (|phi| >= 1, the partition on the bottom generator; in the wrinkles the wall does not
    seal), as a fraction of pi R0^2 (docs/theory.md §12); 0: closed."""
    r = float(radius)
    f = float(leak_fraction)
    if not (0.0 < r < math.inf):
        raise ValueError(f"radius R0 [m] must be finite and > 0, got {radius!r}")
    if not 0.0 <= f <= 1.0:
        raise ValueError(f"leak_fraction must be in [0, 1], got {leak_fraction!r}")
    if type(phi) is float:
        if not abs(phi) <= HALF_PI:
            raise ValueError(f"kink angle phi must be in [-pi/2, pi/2] rad, got {phi!r}")
        return r * r * max(symmetry_section_area(phi), math.pi * f)
    x = np.asarray(phi, dtype=float)
    bad = ~(np.abs(x) <= HALF_PI)
    if bad.any():
        raise ValueError(f"kink angle phi must be in [-pi/2, pi/2] rad, got {x[bad].flat[0]!r}")
    return r * r * np.maximum(symmetry_section_area(x), math.pi * f)
