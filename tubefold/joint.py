"""The signed, regularized kink law of one fold joint (docs/theory.md §9).

`JointLaw` is the law every consumer of a fold joint uses: the z-fold model, the
pythonfmu slave TubeKink.fmu, the benchmarks and the reference of the native FMU's
tests.  It evaluates a verified kink table (tubefold.kink.table) of one partition for
one tube, with SI at the edges.  For x = |phi|, lam = L/R0, M_w = p pi R0^3 / 2:

    M*      = table M*(x)                     (x >  phi_reg)
            = M*(phi_reg) x / phi_reg         (x <= phi_reg: the regularization ramp)
    M       = sign(phi) M_w M*                                     Eq. (51)
    dM/dphi = M_w dM*/dx      (ramp: M_w M*(phi_reg) / phi_reg)
    delta   = R0 (lam sin^2(x/2) + h(x))      h = x g(x)           Eq. (49), at most L/2
    Q       = M_w M* / (R0 slope),  Q* = Q / (p pi R0^2) = M* / (2 slope)   Eq. (50), corrected
    slope   = (d delta/dphi) / R0 = (lam/2) sin x + h'(x)
    V       = 2 R0^3 (pi lam/2 + W(x)),  W = -(pi/2) int_0^x M*      Eq. (51) integrated
    dV/dphi = -pi R0^3 sign(phi) M*(x)   (the table's M*, no ramp)    Eq. (51)

The pressure p is the gauge pressure, an argument of every evaluation (default: the
one the law was built with).  M_w = p pi R0^3 / 2 follows it, so M, dM/dphi and Q scale
with p exactly, while M*, Q*, delta, V and dV/dphi do not depend on it.  Where p <= 0
the tube is not held round and the law does not hold: M = dM/dphi = Q = 0 (M* and Q*
stay the law's factors).  V is the volume of both halves (the fold's tube of length L);
above the ramp M = -p dV_half/dphi = -(p/2) dV/dphi, the law's own virtual work; inside
it the ramp's M differs from that, by the regularization (docs/theory.md §9).

In cases (a) and (c) (x <= 1, and beyond the crossover for the minimum-energy
partition, beyond 1 for the wrinkled one) h' = 2 (cos x - x sin x) (Eq. 1) and the
slope is evaluated as sin x (lam/2 - 2x) + 2 cos x: both terms are >= 0, so nothing
cancels where d delta/dphi -> 0 (the shortest tube, x -> pi/2; docs/theory.md §4).
M and M* are odd in phi; dM/dphi, Q, Q* and delta are even.

This module imports only numpy, the standard library and tubefold's self-contained
`piecewise` and `validation` modules (relative imports), so that TubeKink.fmu can ship
it with them as its run-time package.  `JointLaw.from_tube` imports the rest of
tubefold when it is called.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, NamedTuple, Union

import numpy as np

from .piecewise import PiecewisePolynomial, PiecewiseSet, load_polynomials
from .validation import check_positive, real_input

__all__ = ["JointLaw", "JointValues", "KINK_TABLE_KIND", "KINK_TABLE_POLYNOMIALS", "DEFAULT_PHI_REG",
           "check_pressure"]

ArrayLike = Union[float, np.ndarray]

#: The ``kind`` in the metadata of a kink table file (tubefold.kink.table.KinkTable.save).
KINK_TABLE_KIND = "tubefold kink law (dimensionless, R0 = 1)"
#: The fitted polynomials of a kink table file: M*(phi) and g(phi) = h(phi)/phi.
KINK_TABLE_POLYNOMIALS = ("moment", "ratio")
#: Default half width of the regularization ramp [rad] (docs/theory.md §9).
DEFAULT_PHI_REG = 1.0e-3
_HALF_PI = math.pi / 2.0
_new_tuple = tuple.__new__  # JointValues without its keyword-parsing __new__ (per FMU step)
_CONTACT = 1.0  # phi = 1: the kink's contact region starts (case a ends), Sec. 3


def check_pressure(value: object) -> float:
    """The gauge pressure ``value`` [Pa] as a float: any finite real number (p <= 0: the
    tube is slack and the law gives no moment); ValueError naming it otherwise."""
    if type(value) is float and -math.inf < value < math.inf:
        return value
    if isinstance(value, (bool, str, bytes)) or isinstance(value, np.ndarray) and value.ndim:
        raise ValueError(f"pressure p [Pa] must be a finite real number, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"pressure p [Pa] must be a finite real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"pressure p [Pa] must be a finite real number, got {value!r}")
    return x


class JointValues(NamedTuple):
    """All outputs of the joint law at one angle (or an array of angles)."""

    moment: ArrayLike  #: M [N m]
    stiffness: ArrayLike  #: dM/dphi [N m/rad]
    end_force: ArrayLike  #: Q [N]
    delta: ArrayLike  #: end displacement [m]
    moment_factor: ArrayLike  #: M* = M / M_w
    force_factor: ArrayLike  #: Q* = Q / (p pi R0^2)
    volume: ArrayLike  #: V [m^3], both halves of the fold's tube of length L
    volume_rate: ArrayLike  #: dV/dphi [m^3/rad], odd in phi


class JointLaw:
    """The signed, regularized kink law of one fold joint, phi in [-phi_max, phi_max] [rad].

    Parameters
    ----------
    moment, ratio : PiecewisePolynomial
        The kink table's fits of M*(phi) and g(phi) = h(phi)/phi on [0, table_max]
        (same break points).
    meta : mapping
        The table's metadata: ``partition``, ``phi_max`` (table_max), ``crossover``
        and ``min_slenderness`` are used.
    pressure : float
        The default gauge pressure p [Pa] of the evaluations, finite (p <= 0: no moment).
    radius, length : float
        R0 [m], L [m] of the tube, finite and > 0.
    phi_reg : float
        Half width of the ramp [rad], in (0, phi_max).
    phi_max : float, optional
        End of the domain [rad], capped at table_max.  The straight partition needs it
        (its domain ends where the kink region fills the half tube:
        ``tubefold.kink.geometry.straight_domain_end(L/R0)``); the caller answers for
        the kink fitting in the tube.  Default (other partitions): table_max, and the
        tube must satisfy L/R0 >= the table's ``min_slenderness``.

    Methods take phi as a Python float (the pure-Python fast path, returns a float),
    any other real scalar (float out) or an array (float64 array of the same shape out),
    and the gauge pressure ``pressure`` [Pa] as a real scalar (None: the default).
    Bad input raises ValueError naming the value and the allowed range.
    """

    def __init__(self, moment: PiecewisePolynomial, ratio: PiecewisePolynomial, meta: Mapping, *,
                 pressure: float, radius: float, length: float, phi_reg: float = DEFAULT_PHI_REG,
                 phi_max: float | None = None) -> None:
        self.pressure = check_pressure(pressure)
        self.radius = check_positive("radius R0 [m]", radius)
        self.length = check_positive("length L [m]", length)
        self.partition = partition = str(meta["partition"])
        self.meta = dict(meta)
        lam = self.length / self.radius
        table_max = min(float(meta["phi_max"]), _HALF_PI)
        if phi_max is not None:
            limit = float(check_positive("phi_max [rad]", phi_max))
            limit = min(limit, table_max)
        elif partition == "straight":
            raise ValueError("the straight partition's domain depends on L/R0: pass phi_max "
                             "(tubefold.kink.geometry.straight_domain_end(L/R0))")
        else:
            need = float(meta["min_slenderness"])
            if lam < need:
                raise ValueError(
                    f"length L = {self.length!r} m is too short for the kink of the {partition} partition "
                    f"up to phi = {table_max!r} rad: L/R0 = {lam!r} < {need!r}, i.e. L < "
                    f"{need * self.radius!r} m for R0 = {self.radius!r} m")
            limit = table_max
        reg = check_positive("phi_reg [rad]", phi_reg)
        if not reg < limit:
            raise ValueError(f"phi_reg must be in (0, {limit!r}) rad, below the end of the domain of the "
                             f"{partition} partition for L/R0 = {lam!r}, got {phi_reg!r}")
        self.phi_max = limit
        self.phi_reg = reg
        self._m = moment
        volume = moment.antiderivative(-_HALF_PI)  # W = V_half - pi lam/2 (R0 = 1), Eq. (51) integrated
        self._all = PiecewiseSet((moment, moment.derivative(), ratio, ratio.times_x().derivative(), volume))
        self._mv = PiecewiseSet((moment, volume))
        self._volume = volume
        #: M_w per pascal, pi R0^3 / 2 [m^3]: M_w = p * this (Eq. 2)
        r3 = self.radius * self.radius * self.radius  # two products, as the native FMU has it (no pow)
        self._mw_unit = _HALF_PI * r3
        self._v_unit = 2.0 * r3  # volume of both halves per dimensionless half volume [m^3]
        self._dv_unit = -_HALF_PI * self._v_unit  # dV/dphi per M*: -pi R0^3 [m^3/rad]
        self._v_straight = _HALF_PI * lam  # the straight half tube, pi lam / 2 (R0 = 1)
        self._Mw = self._mw_of(self.pressure)
        self._half_lam = 0.5 * lam
        self._half_length = 0.5 * self.length  # delta <= L/2: the end cannot come nearer than the fold
        # beyond this angle (and up to phi = 1) the law is case (a) or (c), r_b = 2,
        # beta = phi: the slope has the cancellation-free closed form
        self._closed_above = {"straight": math.inf, "wrinkled": _CONTACT}.get(partition, float(meta["crossover"]))
        self._reg_slope = moment.scalar(reg) / reg
        jumps = [reg, _CONTACT] + ([float(meta["crossover"])] if partition == "minimum-energy" else [])
        pos = sorted(p for p in jumps if p < limit)
        self._breakpoints = tuple([-p for p in reversed(pos)] + pos)

    # -------------------------------------------------------------- constructors
    @classmethod
    def from_file(cls, path: str | Path, *, pressure: float, radius: float, length: float,
                  phi_reg: float = DEFAULT_PHI_REG, phi_max: float | None = None) -> "JointLaw":
        """The law from a kink table file (``KinkTable.save``); the other arguments as
        for the constructor."""
        meta, polys = load_polynomials(path, KINK_TABLE_POLYNOMIALS, KINK_TABLE_KIND)
        return cls(polys["moment"], polys["ratio"], meta, pressure=pressure, radius=radius,
                   length=length, phi_reg=phi_reg, phi_max=phi_max)

    @classmethod
    def from_tube(cls, tube, partition: str = "minimum-energy", phi_reg: float = DEFAULT_PHI_REG, *,
                  tolerance: float = 1e-9, phi_max: float | None = None) -> "JointLaw":
        """The law of ``tube`` (a tubefold.Tube) for ``partition`` on the table of
        ``KinkLaw(tube, partition, method="table", tolerance=tolerance, phi_max=phi_max)``,
        on that law's domain."""
        from .kink.law import KinkLaw  # the library only: the FMU's copy never calls this

        law = KinkLaw(tube, partition, method="table", tolerance=tolerance, phi_max=phi_max)
        table = law.table
        return cls(table.moment, table.ratio, table.meta, pressure=tube.pressure, radius=tube.radius,
                   length=tube.length, phi_reg=phi_reg, phi_max=law.phi_max)

    def __repr__(self) -> str:
        return (f"JointLaw(partition={self.partition!r}, pressure={self.pressure!r}, radius={self.radius!r}, "
                f"length={self.length!r}, phi_reg={self.phi_reg!r}, phi_max={self.phi_max!r})")

    # -------------------------------------------------------------- properties
    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Sorted signed angles [rad] inside the domain where the law or its slope jumps:
        +-phi_reg (the ramp's ends), +-1 (case (a) ends) and, for the minimum-energy
        partition, +-the crossover angle."""
        return self._breakpoints

    @property
    def wrinkling_moment(self) -> float:
        """M_w = p pi R0^3 / 2 [N m] (Eq. 2) at the default pressure (0 where p <= 0)."""
        return self._Mw

    def wrinkling_moment_at(self, pressure: float) -> float:
        """M_w [N m] at the gauge pressure ``pressure`` [Pa] (0 where p <= 0)."""
        return self._mw_of(check_pressure(pressure))

    def _mw_of(self, p: float) -> float:
        """M_w at a checked gauge pressure p: p pi R0^3 / 2, or 0 where p <= 0 (slack)."""
        return p * self._mw_unit if p > 0.0 else 0.0

    def _mw(self, pressure) -> float:
        if pressure is None:
            return self._Mw
        if type(pressure) is float and 0.0 < pressure < math.inf:
            return pressure * self._mw_unit
        return self._mw_of(check_pressure(pressure))

    # -------------------------------------------------------------- the law
    def moment(self, phi: ArrayLike, pressure: float | None = None) -> ArrayLike:
        """M [N m], odd in phi (Eq. 51, with the ramp), at the gauge pressure [Pa]."""
        Mw = self._Mw if pressure is None else self._mw(pressure)
        if type(phi) is float and -self.phi_max <= phi <= self.phi_max:
            x = -phi if phi < 0.0 else phi
            m = Mw * (self._reg_slope * x if x <= self.phi_reg else self._m.scalar(x))
            return -m if phi < 0.0 else m
        arr, scalar = self._angles(phi)
        return self.moment(float(arr), pressure) if scalar else Mw * self._signed_moment_factor(arr)

    def moment_volume(self, phi: ArrayLike, pressure: float | None = None) -> tuple:
        """(M [N m], V [m^3], dV/dphi [m^3/rad]) at once, one interval search: what a
        master coupling the law to a gas needs per fold and step."""
        Mw = self._Mw if pressure is None else self._mw(pressure)
        if type(phi) is float and -self.phi_max <= phi <= self.phi_max:
            x = -phi if phi < 0.0 else phi
            ms, w = self._mv.scalar(x)
            dv = self._dv_unit * ms  # Eq. (51): dV/dphi = -(2/p) M above the ramp
            m = Mw * (self._reg_slope * x if x <= self.phi_reg else ms)
            v = self._v_unit * (self._v_straight + w)
            if phi < 0.0:
                return -m, v, -dv
            return m, v, dv
        arr, scalar = self._angles(phi)
        if scalar:
            return self.moment_volume(float(arr), pressure)
        v = self._vector(arr, Mw)
        return v.moment, v.volume, v.volume_rate

    def volume(self, phi: ArrayLike) -> ArrayLike:
        """V [m^3]: the gas volume of the fold's tube of length L, both halves, even in phi
        (Eq. 10 through Eq. 51 integrated; no ramp)."""
        return self.evaluate(phi).volume

    def volume_rate(self, phi: ArrayLike) -> ArrayLike:
        """dV/dphi [m^3/rad], odd in phi: -pi R0^3 M*(|phi|) sign(phi) (Eq. 51; no ramp)."""
        return self.evaluate(phi).volume_rate

    def moment_factor(self, phi: ArrayLike) -> ArrayLike:
        """M* = M / M_w, odd in phi."""
        if type(phi) is float and -self.phi_max <= phi <= self.phi_max:
            x = -phi if phi < 0.0 else phi
            ms = self._reg_slope * x if x <= self.phi_reg else self._m.scalar(x)
            return -ms if phi < 0.0 else ms
        arr, scalar = self._angles(phi)
        return self.moment_factor(float(arr)) if scalar else self._signed_moment_factor(arr)

    def stiffness(self, phi: ArrayLike, pressure: float | None = None) -> ArrayLike:
        """dM/dphi [N m/rad], even in phi (one-sided at the jumps, like the law)."""
        return self.evaluate(phi, pressure).stiffness

    def end_force(self, phi: ArrayLike, pressure: float | None = None) -> ArrayLike:
        """Q [N], even in phi (Eq. 50, corrected; +inf where d delta/dphi = 0 and p > 0)."""
        return self.evaluate(phi, pressure).end_force

    def force_factor(self, phi: ArrayLike) -> ArrayLike:
        """Q* = Q / (p pi R0^2), even in phi."""
        return self.evaluate(phi).force_factor

    def delta(self, phi: ArrayLike) -> ArrayLike:
        """End displacement delta [m], even in phi (Eq. 49)."""
        return self.evaluate(phi).delta

    def evaluate(self, phi: ArrayLike, pressure: float | None = None) -> JointValues:
        """All outputs at once at the gauge pressure [Pa]: one interval search for M*,
        dM*/dphi, h, h' and the volume."""
        Mw = self._Mw if pressure is None else self._mw(pressure)
        if type(phi) is float and -self.phi_max <= phi <= self.phi_max:
            return self._scalar(phi, Mw)
        arr, scalar = self._angles(phi)
        if scalar:
            return self._scalar(float(arr), Mw)
        return self._vector(arr, Mw)

    # -------------------------------------------------------------- evaluation
    def _scalar(self, phi: float, Mw: float) -> JointValues:
        x = -phi if phi < 0.0 else phi
        ms, dms, g, dh, w = self._all.scalar(x)
        dv = self._dv_unit * ms  # Eq. (51), the table's M* (no ramp)
        v = self._v_unit * (self._v_straight + w)
        if x <= self.phi_reg:
            ms = self._reg_slope * x
            dms = self._reg_slope
        half_lam, R0 = self._half_lam, self.radius
        if x <= _CONTACT or x > self._closed_above:
            slope = math.sin(x) * (half_lam - 2.0 * x) + 2.0 * math.cos(x)
        else:
            slope = half_lam * math.sin(x) + dh
        s_half = math.sin(0.5 * x)  # (lam/2)(1 - cos x) = lam sin^2(x/2): exact at small x
        delta = R0 * (2.0 * half_lam * s_half * s_half + x * g)
        if delta > self._half_length:  # the fit's rounding at the straight domain's end (exactly L/2 there)
            delta = self._half_length
        if slope > 0.0:
            q, qs = ms * Mw / (R0 * slope), ms / (2.0 * slope)
        else:  # only where the kink region fills the tube exactly (shortest L, phi = pi/2)
            qs = math.inf
            q = math.inf if Mw > 0.0 else 0.0
        if phi < 0.0:
            ms, dv = -ms, -dv
        return _new_tuple(JointValues, (Mw * ms, Mw * dms, q, delta, ms, qs, v, dv))

    def _angles(self, phi) -> tuple[np.ndarray, bool]:
        return real_input("phi", phi, -self.phi_max, self.phi_max, "rad", f" for the {self.partition} partition")

    def _signed_moment_factor(self, arr: np.ndarray) -> np.ndarray:
        x = np.abs(arr).reshape(-1)
        ms = np.where(x <= self.phi_reg, self._reg_slope * x, self._m(x)).reshape(arr.shape)
        return np.where(arr < 0.0, -ms, ms)

    def _vector(self, arr: np.ndarray, Mw: float) -> JointValues:
        x = np.abs(arr)
        ms, dms, g, dh, w = (v.reshape(arr.shape) for v in self._all(x.reshape(-1)))
        dv = self._dv_unit * ms
        vol = self._v_unit * (self._v_straight + w)
        ramp = x <= self.phi_reg
        ms = np.where(ramp, self._reg_slope * x, ms)
        dms = np.where(ramp, self._reg_slope, dms)
        half_lam, R0 = self._half_lam, self.radius
        sx = np.sin(x)
        closed = (x <= _CONTACT) | (x > self._closed_above)
        slope = np.where(closed, sx * (half_lam - 2.0 * x) + 2.0 * np.cos(x), half_lam * sx + dh)
        s_half = np.sin(0.5 * x)
        delta = np.minimum(R0 * (2.0 * half_lam * s_half * s_half + x * g), self._half_length)
        pos = slope > 0.0
        safe = np.where(pos, slope, 1.0)
        q = np.where(pos, ms * Mw / (R0 * safe), math.inf if Mw > 0.0 else 0.0)
        qs = np.where(pos, ms / (2.0 * safe), math.inf)
        neg = arr < 0.0
        ms = np.where(neg, -ms, ms)
        dv = np.where(neg, -dv, dv)
        return JointValues(Mw * ms, Mw * dms, q, delta, ms, qs, vol, dv)
