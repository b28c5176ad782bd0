"""The exact dimensionless kink law: partitions, the crossover, the law of each case.

R0 = 1, one half of the tube (docs/theory.md §1).  For each angle, the case of Fig. 8
that holds (docs/theory.md §2, §5): (a) for phi <= 1; beyond it (b) for the straight
partition, (c) for the wrinkled one, and for the minimum-energy partition the one that
keeps the larger volume (the lower potential energy -pV of Eq. (3)): (b) up to the
crossover angle and (c) beyond it.  The loads of each case (docs/theory.md §4):

    M*    = -(2/pi) dV_half/dphi                       Eq. (51) / M_w
    delta = (L/2)(1 - cos phi) + h(phi)                Eq. (49)

with h and h' from the geometry (tubefold.kink.geometry) and V_half, dV_half/dphi from
the volume integral (tubefold.kink.volume).
"""
from __future__ import annotations

import math

import numpy as np

from . import geometry, volume

__all__ = ["PARTITIONS", "check_partition", "crossover_angle", "case_of", "cases", "case_law", "dimensionless_law",
           "regimes", "fitted_parts", "required_slenderness"]

#: The partition models of the fold beyond phi = 1 (Fig. 8b, 8c, and their minimum).
PARTITIONS = ("minimum-energy", "straight", "wrinkled")

_CS_STEP = 1e-30  # complex-step size for the stiffness d2V/dphi2
#: Angles per pass of the array path: the (angles x nodes) temporaries stay in cache.
_CHUNK = 2048


def check_partition(partition: object) -> str:
    """``partition`` if it is one of PARTITIONS, else ValueError."""
    if partition not in PARTITIONS:
        raise ValueError(f"partition must be one of {', '.join(PARTITIONS)}; got {partition!r}")
    return partition  # type: ignore[return-value]


def crossover_angle() -> float:
    """The kink angle [rad] where the straight (b) and wrinkled (c) partitions keep the
    same volume; below it (b) keeps more, above it (c).  Independent of p, R0 and L."""
    return volume.crossover_angle(volume.DEFAULT_NODES)


def required_slenderness(partition: str, phi_max: float) -> float:
    """Shortest L/R0 in which the kink region up to ``phi_max`` fits in the half tube:
    the kink length (2 phi in cases (a), (c); r_b beta in case (b)) <= L/(2 R0)."""
    return geometry.min_slenderness(partition, phi_max, crossover_angle())


def case_of(phi: float, partition: str) -> str:
    """The case of Fig. 8 ("a", "b" or "c") that handles one angle."""
    if phi <= geometry.KINK_CONTACT_ANGLE:
        return "a"
    if partition == "straight" or (partition == "minimum-energy" and phi <= crossover_angle()):
        return "b"
    return "c"


def cases(phi: np.ndarray, partition: str) -> dict[str, np.ndarray]:
    """Masks of the angles that each case handles (see case_of)."""
    a = phi <= geometry.KINK_CONTACT_ANGLE
    if partition == "straight":
        return {"a": a, "b": ~a}
    if partition == "wrinkled":
        return {"a": a, "c": ~a}
    b = ~a & (phi <= crossover_angle())
    return {"a": a, "b": b, "c": ~a & ~b}


def regimes(partition: str, phi_max: float) -> list[tuple[float, float, str]]:
    """The smooth pieces of the law on [0, phi_max]: (lo, hi, case of Fig. 8)."""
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


def case_law(x: np.ndarray, case: str, nodes: int = volume.DEFAULT_NODES, want_volume: bool = False,
             want_stiffness: bool = False):
    """The dimensionless law of one case at angles x (1-d float array):
    (m, h, dh, v or None, dm or None), the keys of `dimensionless_law`."""
    geom = geometry.straight_geometry(x) if case == "b" else None
    dm = None
    v, dv = volume.half_volume(x, case, nodes, geom, with_volume=want_volume)
    if want_stiffness and case == "b":
        # complex step: Im dV(phi + i s)/s = d2V/dphi2 to rounding (s = 1e-30); the
        # plain Gauss rule of case (b) has no phi-dependent node grading to spoil it
        dvz = volume.half_volume(x + 1j * _CS_STEP, case, nodes, with_volume=False)[1]
        dm = -2.0 / math.pi * dvz.imag / _CS_STEP
    elif want_stiffness:
        dm = -2.0 / math.pi * volume.second_derivative_ac(x, case)
    m = -2.0 / math.pi * dv  # Eq. (51) divided by M_w = p pi R0^3 / 2
    if geom is not None and x.size == 1:  # the scalar path, in floats
        h, dh = geometry.shift(float(x[0]), *(float(g[0]) for g in (geom[1], geom[0], geom[3], geom[2])),
                               sin=math.sin, cos=math.cos)
        h, dh = np.full(x.shape, h), np.full(x.shape, dh)
    elif geom is not None:
        beta, r_b, dbeta, dr_b = geom
        h, dh = geometry.shift(x, r_b, beta, dr_b, dbeta)  # Eq. (49)
    else:  # r_b = 2, beta = phi: h = 2 phi cos(phi), Eq. (1)
        h = 2.0 * x * np.cos(x)
        dh = 2.0 * (np.cos(x) - x * np.sin(x))
    return m, h, dh, (v if want_volume else None), dm


def dimensionless_law(phi: np.ndarray, partition: str, nodes: int = volume.DEFAULT_NODES,
                      want_volume: bool = False, want_stiffness: bool = False) -> dict[str, np.ndarray]:
    """The dimensionless kink law at angles ``phi`` (1-d float array, in the domain).

    Returns a dict with ``m`` (M*), ``h`` and ``dh`` (Eq. (49): delta/R0 =
    (L/2R0)(1 - cos phi) + h), and on request ``v`` (V_half/R0^3 - pi L/(2 R0)) and
    ``dm`` (dM*/dphi, by complex-step differentiation of the exact dV/dphi).
    """
    keys = ("m", "h", "dh", "v", "dm")
    if phi.size > _CHUNK:
        parts = [dimensionless_law(phi[i:i + _CHUNK], partition, nodes, want_volume, want_stiffness)
                 for i in range(0, phi.size, _CHUNK)]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    if phi.size == 1:  # the scalar path: no masks
        parts = case_law(phi, case_of(float(phi[0]), partition), nodes, want_volume, want_stiffness)
        return {k: p for k, p in zip(keys, parts) if p is not None}
    out = {k: np.empty_like(phi) for k in keys[:3]}
    if want_volume:
        out["v"] = np.empty_like(phi)
    if want_stiffness:
        out["dm"] = np.empty_like(phi)
    for case, mask in cases(phi, partition).items():
        if mask.any():
            parts = case_law(phi[mask], case, nodes, want_volume, want_stiffness)
            for k, p in zip(keys, parts):
                if p is not None:
                    out[k][mask] = p
    return out


def fitted_parts(x: np.ndarray, case: str, stiffness: bool = False) -> dict[str, np.ndarray]:
    """What a kink table fits, exactly, for one case: m = M*, g = h/phi (-> h'(0) at
    phi = 0), dh = h' (and dm = dM*/dphi)."""
    m, h, dh, _, dm = case_law(x, case, volume.DEFAULT_NODES, False, stiffness)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(x > 0.0, h / np.where(x > 0.0, x, 1.0), dh)
    out = {"m": m, "g": g, "dh": dh}
    if stiffness:
        out["dm"] = dm
    return out
