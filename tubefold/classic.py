"""The simpler models and conversions of the paper: Lukasiewicz-Glockner (1984),
the experimental conversions of Sec. 2.2, and the Stein-Hedgepeth bounds.

All functions are dimensionless (R0 = 1 inside; ``slenderness`` is L/R0) and take a
scalar or an array kink angle ``phi`` [rad]; they return a float for a scalar and an
ndarray of the same shape for an array.
"""
from __future__ import annotations

from typing import Union

import numpy as np

from .validation import check_positive, real_input

__all__ = [
    "lukasiewicz_glockner_force_factor",
    "lukasiewicz_glockner_moment_factor",
    "end_displacement_factor",
    "moment_factor_from_force",
    "WRINKLING_MOMENT_FACTOR",
    "COLLAPSE_MOMENT_FACTOR",
]

ArrayLike = Union[float, np.ndarray]

#: M* = 1: the straight tube under pure moment first wrinkles (Stein & Hedgepeth 1961).
WRINKLING_MOMENT_FACTOR = 1.0
#: M* = 2: the wrinkles go round the whole circumference, total collapse (Fig. 6).
COLLAPSE_MOMENT_FACTOR = 2.0


def _phi(phi) -> tuple[np.ndarray, bool]:
    return real_input("phi", phi, 0.0, np.pi / 2, "rad")


def _out(x: np.ndarray, scalar: bool) -> ArrayLike:
    return float(x) if scalar else x


def lukasiewicz_glockner_force_factor(phi: ArrayLike, slenderness: float) -> ArrayLike:
    """Q* of Lukasiewicz & Glockner (1984), Eq. (53):
    Q* = [ (L/2R0) sin(phi) + 2 (cos(phi) - phi sin(phi)) ]^-1.

    From Pi = p pi R0^3 phi - Q delta (Eq. 52) with delta from Eq. (1); meant for
    phi <= 1.  ``slenderness`` = L/R0 > 0.
    """
    lam = check_positive("slenderness", slenderness)
    arr, scalar = _phi(phi)
    q = 1.0 / (0.5 * lam * np.sin(arr) + 2.0 * (np.cos(arr) - arr * np.sin(arr)))  # Eq. (53)
    return _out(q, scalar)


def lukasiewicz_glockner_moment_factor(phi: ArrayLike) -> ArrayLike:
    """M* of Lukasiewicz & Glockner under pure moment, Eqs. (54)-(55): M* = 2 at every phi."""
    arr, scalar = _phi(phi)
    return _out(np.full(arr.shape, COLLAPSE_MOMENT_FACTOR), scalar)  # Eq. (55)


def end_displacement_factor(phi: ArrayLike, slenderness: float) -> ArrayLike:
    """delta* = 2 delta / L = 1 - cos(phi) + 4 (R0/L) phi cos(phi), Eq. (1).

    The experiment's conversion from the measured angle to the end displacement
    (exact for phi <= 1 in the present theory: Eq. (49) with r_b = 2, beta = phi).
    """
    lam = check_positive("slenderness", slenderness)
    arr, scalar = _phi(phi)
    # 1 - cos(phi) = 2 sin^2(phi/2), without cancellation for small phi
    return _out(2.0 * np.sin(0.5 * arr) ** 2 + 4.0 / lam * arr * np.cos(arr), scalar)  # Eq. (1)


def moment_factor_from_force(force_factor: ArrayLike, phi: ArrayLike, slenderness: float) -> ArrayLike:
    """M* = Q* [ (L/R0) sin(phi) - 4 phi sin(phi) + 2 cos(phi) ], Eq. (2).

    The experiment's effective moment at the kink from the measured end force.
    """
    lam = check_positive("slenderness", slenderness)
    arr, scalar = _phi(phi)
    q = np.asarray(force_factor, dtype=float)
    if not np.all(np.isfinite(q)):
        raise ValueError(f"force_factor must be finite, got {force_factor!r}")
    m = q * (lam * np.sin(arr) - 4.0 * arr * np.sin(arr) + 2.0 * np.cos(arr))  # Eq. (2)
    return _out(m, scalar and np.ndim(force_factor) == 0)
