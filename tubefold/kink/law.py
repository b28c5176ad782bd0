"""KinkLaw: moment, end force and end displacement of a kinked pressurized tube.

Sec. 5 of Fay & Steele (2000), read as in ``docs/theory.md §4``.  For one half of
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
from .exact import PARTITIONS, case_of, cases, check_partition, crossover_angle, dimensionless_law, \
    required_slenderness
from .table import KinkTable, table_extent

__all__ = ["KinkLaw", "PARTITIONS", "METHODS", "crossover_angle", "ArrayLike"]

ArrayLike = Union[float, np.ndarray]

#: How the law is evaluated: integrating the volume at each call, or a verified table.
METHODS = ("exact", "table")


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
        check_partition(partition)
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
            self._table = KinkTable.build(partition, tolerance=tolerance,
                                          phi_max=table_extent(partition, phi_max))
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
        return required_slenderness(partition, phi_max)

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
        (L/R0 >= 4 phi_max), so nothing cancels where d delta/dphi -> 0, at phi -> pi/2
        in the shortest tube the kink fits in (L/R0 = 2 pi for phi_max = pi/2: the kink
        region then reaches the tube end, and Q* has a pole; docs/theory.md §4).  The
        plain sum loses all digits there (tests/test_stress.py).  Case (b) keeps the
        plain sum: its d delta/dphi stays close to (L/2R0) sin(phi) up to the end of
        its domain.
        """
        lam = self.tube.slenderness
        if not self._closed_slope:
            return 0.5 * lam * sin(phi) + law["dh"]  # the table, verified for this L/R0
        if sin is math.sin:  # one Python float (the table's scalar path)
            if case_of(phi, self.partition) == "b":
                return 0.5 * lam * math.sin(phi) + law["dh"]
            return math.sin(phi) * (0.5 * lam - 2.0 * phi) + 2.0 * math.cos(phi)
        s = np.sin(phi)
        closed = s * (0.5 * lam - 2.0 * phi) + 2.0 * np.cos(phi)
        in_b = cases(phi, self.partition).get("b")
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
