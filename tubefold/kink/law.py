"""KinkLaw: moment, end force and end displacement of a kinked pressurized tube.

Sec. 5 of Fay & Steele (2000), read as in ``docs/theory-notes.md``.  For one half of
the tube (R0 = 1 inside, SI at the edges):

    M = -p dV_half/dphi                              Eq. (51)
    Q = -p (dV_half/dphi) / (d delta/dphi) = M / delta'   Eq. (50), corrected
    delta = (L/2)(1 - cos phi) + h(phi)              Eq. (49)

so that M* = M/M_w = -(2/pi) dV/dphi and Q* = Q/(p pi R0^2) = M* R0 / (2 delta').
``partition`` chooses the model of the fold beyond phi = 1 (Fig. 8): "straight" (b),
"wrinkled" (c), or "minimum-energy": at each phi the one that keeps the larger volume,
i.e. the lower potential energy -pV of Eq. (3); that is (b) up to the crossover angle
and (c) beyond it.
"""
from __future__ import annotations

import functools
import math
from typing import Union

import numpy as np

from ..tube import Tube
from ..validation import real_input
from . import geometry, volume

__all__ = ["KinkLaw", "PARTITIONS", "crossover_angle", "ArrayLike"]

ArrayLike = Union[float, np.ndarray]

#: The partition models of the fold beyond phi = 1 (Fig. 8b, 8c, and their minimum).
PARTITIONS = ("minimum-energy", "straight", "wrinkled")
METHODS = ("exact", "table")

_CS_STEP = 1e-30  # complex-step size for the stiffness d2V/dphi2
_CHUNK = 2048  # angles per pass of the exact path

#: Narrowest last regime of a table (rad); see _table_extent.
_TABLE_MIN_REGIME = 0.1


def crossover_angle() -> float:
    """The kink angle [rad] where the straight (b) and wrinkled (c) partitions keep the
    same volume; below it (b) keeps more, above it (c).  Independent of p, R0 and L."""
    return volume.crossover_angle(volume.DEFAULT_NODES)


def _case_of(phi: float, partition: str) -> str:
    """The case of Fig. 8 that handles one angle: (a) for phi <= 1; beyond, (b) for
    the straight partition, (c) for the wrinkled one, and for the minimum-energy
    partition (b) on (1, phi_x] and (c) beyond the crossover angle phi_x."""
    if phi <= geometry.KINK_CONTACT_ANGLE:
        return "a"
    if partition == "straight" or (partition == "minimum-energy" and phi <= crossover_angle()):
        return "b"
    return "c"


def _cases(phi: np.ndarray, partition: str) -> dict[str, np.ndarray]:
    """Masks of the angles that each case handles (see _case_of)."""
    a = phi <= geometry.KINK_CONTACT_ANGLE
    if partition == "straight":
        return {"a": a, "b": ~a}
    if partition == "wrinkled":
        return {"a": a, "c": ~a}
    b = ~a & (phi <= crossover_angle())
    return {"a": a, "b": b, "c": ~a & ~b}


def _table_extent(partition: str, phi_max: float) -> float:
    """Upper end of the table that serves a law on [0, phi_max]: phi_max, unless the
    last regime of the table, (1, phi_max] or (crossover, phi_max], would be narrower
    than _TABLE_MIN_REGIME; then the table reaches _TABLE_MIN_REGIME beyond its start
    (the law still refuses angles above its own phi_max).

    Why: the table gets h' by differentiating its fit of h/phi, which amplifies the
    rounding of the fitted values by ~degree^2 / (interval width); on a narrow regime
    bisection only makes that worse.  Measured (tubefold 0.1.0, tolerance 1e-9): the
    straight partition's default phi_max = straight_domain_end(L/R0) is just above 1
    for 4 < L/R0 < ~4.1, and KinkTable.build then failed (RuntimeError: more than
    2000 intervals at L/R0 = 4.0001 or 4 + 1e-9; "verified error 1.34" at
    nextafter(4, 5)); regimes of width 1e-3 failed for the wrinkled partition,
    width 1e-2 and more passed for all three partitions.
    """
    starts = [geometry.KINK_CONTACT_ANGLE]
    if partition == "minimum-energy":
        starts.append(crossover_angle())
    for lo in starts:
        if lo < phi_max < lo + _TABLE_MIN_REGIME:
            return lo + _TABLE_MIN_REGIME  # < 1.31 < pi/2, inside every partition's domain
    return phi_max


def _case_law(x: np.ndarray, case: str, nodes: int, want_volume: bool, want_stiffness: bool):
    """The dimensionless law of one case at angles x: (m, h, dh, v or None, dm or None)."""
    geom = geometry.straight_geometry(x) if case == "b" else None
    v = dm = None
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
        # the (angles x nodes) temporaries stay in cache: measured for 10^4 angles,
        # 29 ms in one pass, 16 ms in passes of 2048 (and 7x per angle at 10^6)
        parts = [dimensionless_law(phi[i:i + _CHUNK], partition, nodes, want_volume, want_stiffness)
                 for i in range(0, phi.size, _CHUNK)]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    if phi.size == 1:  # the scalar path: no masks
        parts = _case_law(phi, _case_of(float(phi[0]), partition), nodes, want_volume, want_stiffness)
        return {k: p for k, p in zip(keys, parts) if p is not None}
    out = {k: np.empty_like(phi) for k in keys[:3]}
    if want_volume:
        out["v"] = np.empty_like(phi)
    if want_stiffness:
        out["dm"] = np.empty_like(phi)
    for case, mask in _cases(phi, partition).items():
        if mask.any():
            parts = _case_law(phi[mask], case, nodes, want_volume, want_stiffness)
            for k, p in zip(keys, parts):
                if p is not None:
                    out[k][mask] = p
    return out


class KinkLaw:
    """The moment-angle and force-angle law of a kinked pressurized tube (Sec. 5).

    Parameters
    ----------
    tube : Tube
        Radius, length and pressure in SI units.
    partition : {"minimum-energy", "straight", "wrinkled"}
        Model of the fold beyond phi = 1 (Fig. 8b, 8c, or the one with the lower
        potential energy at each angle).
    method : {"exact", "table"}
        "exact" integrates the volume (Gauss-Legendre, exact derivative) at each
        call; "table" evaluates a precomputed, verified piecewise fit of the same law.
    tolerance : float
        For ``method="table"``: the relative error the fit must meet (verified).
    phi_max : float, optional
        Largest angle [rad] asked for.  Default: pi/2 for "wrinkled" and
        "minimum-energy"; for "straight", the angle where the kink region fills the
        half tube (r_b beta = L/2), which is below pi/2.

    All methods take phi [rad], a scalar or an array, in [0, phi_max], and return a
    float for a scalar (Python or numpy) and a float64 ndarray of the same shape for
    an array (lists, 0-d arrays -> 0-d ndarray, empty arrays).  At
    phi = 0 they return the one-sided limits (M* = 2, Q* = 1/2).  At phi = 1 and at
    the crossover angle they return the value of the lower regime (the limit from
    below).
    """

    def __init__(self, tube: Tube, partition: str = "minimum-energy", method: str = "exact",
                 tolerance: float = 1e-9, phi_max: float | None = None,
                 nodes: int = volume.DEFAULT_NODES) -> None:
        if not isinstance(tube, Tube):
            raise TypeError(f"tube must be a tubefold.Tube, got {type(tube).__name__}")
        if partition not in PARTITIONS:
            raise ValueError(f"partition must be one of {', '.join(PARTITIONS)}; got {partition!r}")
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
        if not (isinstance(nodes, (int, np.integer)) and 2 <= nodes <= 512):
            raise ValueError(f"nodes must be an integer in [2, 512], got {nodes!r}")
        self.tube = tube
        self.partition = partition
        self.method = method
        self.nodes = int(nodes)
        lam = tube.slenderness
        if partition == "straight":
            limit = geometry.straight_domain_end(lam)
            where = "the kink region r_b*beta fills the half tube L/2"
        else:
            limit = geometry.HALF_PI
            where = "pi/2"
        if phi_max is None:
            phi_max = limit
        else:
            phi_max = float(phi_max)
            if not (0.0 < phi_max <= limit):
                hint = ""
                if partition == "straight" and limit < phi_max < geometry.HALF_PI:
                    # the usual cause: the tube is too short for this phi_max; say so
                    # in the terms of the other slenderness error
                    need = self.required_slenderness(partition, phi_max)
                    hint = (f"; the tube is too short for it: L/R0 = {lam!r}, but phi_max = "
                            f"{phi_max!r} rad needs L/R0 >= {need!r} (L >= {need * tube.radius!r} m)")
                raise ValueError(
                    f"phi_max must be in (0, {limit!r}] rad for the {partition} partition "
                    f"(the upper end is where {where}), got {phi_max!r}{hint}")
        need = self.required_slenderness(partition, phi_max)
        if lam < need:
            raise ValueError(
                f"tube too short for the kink region: L/R0 = {lam!r}, but the {partition} "
                f"partition up to phi = {phi_max!r} rad needs L/R0 >= {need!r} "
                f"(L >= {need * tube.radius!r} m)")
        self.phi_max = phi_max
        self._table = None
        if method == "table":
            from ..tables import KinkTable  # deferred: the exact path needs no table code

            self._table = KinkTable.build(partition, tolerance=tolerance,
                                          phi_max=_table_extent(partition, phi_max))
        self.tolerance = float(tolerance)
        # d delta/dphi from the closed form in cases (a), (c) (see _slope): always on the
        # exact path.  On the table path only where it matters: a case-(c) regime (where
        # d delta/dphi -> 0 at pi/2 in the shortest tube) in a tube shorter than the
        # table's verification slenderness (2x the shortest).  Elsewhere the fitted h'
        # keeps Q* within the tolerance (the condition number of the plain sum is < 5)
        # and the table path stays as fast as before.
        has_c = (partition == "wrinkled" and phi_max > geometry.KINK_CONTACT_ANGLE) or (
            partition == "minimum-energy" and phi_max > crossover_angle())
        self._closed_slope = self._table is None or (
            has_c and lam < self._table.meta["verified_at_slenderness"])

    @property
    def table(self):
        """The verified KinkTable that ``method="table"`` evaluates (None for "exact")."""
        return self._table

    @staticmethod
    def required_slenderness(partition: str, phi_max: float) -> float:
        """Shortest L/R0 in which the kink region up to ``phi_max`` fits in the half tube:
        the kink length (2 phi in cases (a), (c); r_b beta in case (b)) <= L/(2 R0)."""
        return geometry.min_slenderness(partition, phi_max, crossover_angle())

    def __repr__(self) -> str:
        return (f"KinkLaw({self.tube!r}, partition={self.partition!r}, method={self.method!r}, "
                f"phi_max={self.phi_max!r})")

    # -- input handling -------------------------------------------------------------
    def _angles(self, phi) -> tuple[np.ndarray, bool]:
        return real_input("phi", phi, 0.0, self.phi_max, "rad", f" for the {self.partition} partition")

    @staticmethod
    def _shape(values: np.ndarray, arr: np.ndarray, scalar: bool) -> ArrayLike:
        return float(values[0]) if scalar else values.reshape(arr.shape)


    def _law(self, phi, needs: frozenset):
        arr, scalar = self._angles(phi)
        flat = np.ascontiguousarray(arr.reshape(-1))
        if self._table is not None:
            law = self._table.evaluate(flat, needs)
        else:
            law = dimensionless_law(flat, self.partition, self.nodes, "v" in needs, "dm" in needs)
        return law, flat, arr, scalar

    def _finish(self, name: str, law, phi, sin):
        """One quantity from the dimensionless law (arrays with np.sin, floats with math.sin)."""
        tube = self.tube
        if name == "moment_factor":
            return law["m"]
        if name == "moment":
            return law["m"] * tube.wrinkling_moment  # Eq. (51)
        if name == "stiffness":
            return law["dm"] * tube.wrinkling_moment
        if name == "end_displacement":
            # Eq. (49); (L/2R0)(1 - cos phi) as (L/R0) sin^2(phi/2), exact at small phi
            half = sin(0.5 * phi)
            return (tube.slenderness * half * half + law["h"]) * tube.radius
        if name == "volume":
            return (law["v"] + 0.5 * math.pi * tube.slenderness) * tube.volume_scale
        slope = self._slope(law, phi, sin)
        if name == "force_factor":
            return law["m"] / (2.0 * slope)  # Eq. (50) corrected, / (p pi R0^2)
        return law["m"] * tube.wrinkling_moment / (tube.radius * slope)  # "force", Eq. (50)

    def _slope(self, law, phi, sin):
        """d delta/dphi / R0 = (L/2R0) sin(phi) + h'  (derivative of Eq. 49).

        In cases (a) and (c), h' = 2 (cos phi - phi sin phi) (Eq. 1), and the sum is
        evaluated as  sin(phi) (L/2R0 - 2 phi) + 2 cos(phi):  both terms are >= 0
        (L/R0 >= 4 phi_max), so nothing cancels.  The plain sum cancels where
        d delta/dphi -> 0, which happens at phi -> pi/2 in the shortest tube the
        kink fits in (L/R0 = 2 pi for phi_max = pi/2: the kink region then reaches
        the tube end, and Q* has a pole).  Measured against mpmath at L/R0 = 4*(pi/2)
        (tests/test_stress.py): the plain sum gave Q* with relative error 3e-9 at
        pi/2 - 1e-8, 14 % at nextafter(pi/2, 0), and a division by zero (inf and a
        RuntimeWarning) at pi/2; the table's fitted h' (verified only for L/R0 >= 2x
        the shortest) gave a negative Q* there.  Case (b) keeps the plain sum: its
        d delta/dphi stays close to (L/2R0) sin(phi) up to the end of its domain.
        """
        lam = self.tube.slenderness
        if not self._closed_slope:
            return 0.5 * lam * sin(phi) + law["dh"]  # the table, verified for this L/R0
        if sin is math.sin:  # one Python float (the table's scalar path)
            if _case_of(phi, self.partition) == "b":
                return 0.5 * lam * math.sin(phi) + law["dh"]
            return math.sin(phi) * (0.5 * lam - 2.0 * phi) + 2.0 * math.cos(phi)
        s = np.sin(phi)
        closed = s * (0.5 * lam - 2.0 * phi) + 2.0 * np.cos(phi)
        in_b = _cases(phi, self.partition).get("b")
        return closed if in_b is None else np.where(in_b, 0.5 * lam * s + law["dh"], closed)

    def _one(self, phi, name: str) -> ArrayLike:
        table = self._table
        needs = _NEEDS[name]
        if table is not None and type(phi) is float and 0.0 <= phi <= self.phi_max:
            # the table's scalar path: pure Python, no numpy call
            return self._finish(name, table.scalar(phi, needs), phi, math.sin)
        law, flat, arr, scalar = self._law(phi, needs)
        return self._shape(self._finish(name, law, flat, np.sin), arr, scalar)

    def evaluate(self, phi: ArrayLike, quantities=("moment", "force")) -> dict[str, ArrayLike]:
        """Several quantities from one evaluation of the law, as a dict by name.

        ``quantities``: any of "moment", "force", "end_displacement", "volume",
        "stiffness", "moment_factor", "force_factor" (the method names).
        """
        unknown = [q for q in quantities if q not in _QUANTITIES]
        if unknown:
            raise ValueError(f"unknown quantities {unknown}; choose from {', '.join(_QUANTITIES)}")
        needs = _needs_of(quantities)
        table = self._table
        if table is not None and type(phi) is float and 0.0 <= phi <= self.phi_max:
            law = table.scalar(phi, needs)  # the table's pure-Python scalar path
            return {q: self._finish(q, law, phi, math.sin) for q in quantities}
        law, flat, arr, scalar = self._law(phi, needs)
        return {q: self._shape(self._finish(q, law, flat, np.sin), arr, scalar) for q in quantities}

    # -- dimensionless ----------------------------------------------------------------
    def moment_factor(self, phi: ArrayLike) -> ArrayLike:
        """M* = M / M_w = 2M/(p pi R0^3), M_w = p pi R0^3/2 (Eq. 2's normalisation of Eq. 51)."""
        return self._one(phi, "moment_factor")

    def force_factor(self, phi: ArrayLike) -> ArrayLike:
        """Q* = Q / (p pi R0^2) = M* R0 / (2 d delta/dphi) (Eq. 50, corrected)."""
        return self._one(phi, "force_factor")

    # -- SI -------------------------------------------------------------------------
    def moment(self, phi: ArrayLike) -> ArrayLike:
        """Moment at the kink M = -p dV_half/dphi [N m] (Eq. 51)."""
        return self._one(phi, "moment")

    def force(self, phi: ArrayLike) -> ArrayLike:
        """End force Q = -p (dV_half/dphi) / (d delta/dphi) [N] (Eq. 50, corrected)."""
        return self._one(phi, "force")

    def end_displacement(self, phi: ArrayLike) -> ArrayLike:
        """Axial displacement of one end delta [m] (Eq. 49)."""
        return self._one(phi, "end_displacement")

    def volume(self, phi: ArrayLike) -> ArrayLike:
        """Enclosed volume of one half of the tube V_half [m^3] (Eq. 10)."""
        return self._one(phi, "volume")

    def stiffness(self, phi: ArrayLike) -> ArrayLike:
        """dM/dphi [N m / rad], the tangent stiffness of the joint law (one-sided at
        phi = 1 and at the crossover, like the law itself)."""
        return self._one(phi, "stiffness")


#: What each quantity needs of the dimensionless law: m = M*, dm = dM*/dphi, and
#: h, dh (Eq. 49), v (the volume); the table evaluates only those.
_NEEDS = {
    "moment": frozenset({"m"}),
    "moment_factor": frozenset({"m"}),
    "force": frozenset({"m", "dh"}),
    "force_factor": frozenset({"m", "dh"}),
    "end_displacement": frozenset({"h"}),
    "volume": frozenset({"v"}),
    "stiffness": frozenset({"dm"}),
}
_QUANTITIES = tuple(_NEEDS)


@functools.lru_cache(maxsize=64)
def _needs_of(quantities: tuple) -> frozenset:
    return frozenset().union(*(_NEEDS[q] for q in quantities))
