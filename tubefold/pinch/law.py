"""PinchLaw: symmetric pinching of a pressurized tube between two flat blades
(Fay & Steele 2000, Sec. 4; docs/theory.md §7).

Two blades press on opposite generators of the tube, each moving a distance delta
towards the axis (0 <= delta <= R0; the blades meet on the axis at delta = R0). The
load factor is Q* = Q / (p pi R0^2), Q the total force on each blade.  Three solutions:

* the large-displacement *volume* solution of Sec. 4.1, Eqs. (15)-(20) with Eq. (20)
  corrected (docs/theory.md §6): exact (tubefold.pinch.solve) or from a verified table
  (tubefold.pinch.table);
* the small-displacement Hertzian *contact* solution of Sec. 4.2, Eq. (43);
* the first term of the series of the volume solution, Eq. (23).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Union

import numpy as np
import numpy.typing as npt

from ..fitting import check_tolerance
from ..tube import Tube
from ..validation import check_nonnegative, check_positive
from .solve import SERIES_SLOPE, shortening_factor, solve_array, solve_scalar
from .table import MIN_TOLERANCE, PinchTable

__all__ = [
    "PinchLaw",
    "fixed_end_stiffness",
    "HERTZ_CONSTANT",
    "ESTIMATE_WINDOW",
    "METHODS",
]

ArrayLike = npt.ArrayLike
FloatOrArray = Union[float, np.ndarray]

#: pi^2 / (4 sqrt 2) = 1.7447..., the Hertzian contact constant of Eq. (42).
HERTZ_CONSTANT: float = math.pi**2 / (4.0 * math.sqrt(2.0))
#: delta* window over which :meth:`PinchLaw.estimate_force_factor` blends the contact
#: solution into the volume solution (centred on the observed transition delta/R0 = 0.2).
ESTIMATE_WINDOW: tuple[float, float] = (0.1, 0.3)
#: How the volume solution is evaluated: "exact" solves Eq. (19) at each call,
#: "table" evaluates a verified piecewise-polynomial fit (tubefold.pinch.table.PinchTable).
METHODS = ("exact", "table")


# --------------------------------------------------------------------------------------
# Input handling
# --------------------------------------------------------------------------------------


def _as_domain(value: object, name: str, upper: float, unit: str) -> tuple[float | np.ndarray, bool]:
    """Validate ``0 <= value <= upper``; return (float or float64 array, is_scalar).

    Python and numpy scalars give a float; anything else (lists, 0-d and n-d arrays)
    a float64 ndarray. bool, complex, non-numeric, NaN, inf and out-of-range values
    raise ValueError naming ``name``, the value and the range.
    """
    rng = f"[0, {upper!r}]" + (f" {unit}" if unit else "")
    if isinstance(value, (float, int, np.floating, np.integer)) and not isinstance(
        value, (bool, np.bool_)
    ):
        x = float(value)
        if not (0.0 <= x <= upper):  # also rejects NaN; inf is > upper
            raise ValueError(f"{name} must be in {rng}, got {value!r}")
        return x, True
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001 - ragged lists etc.
        raise ValueError(f"{name} must be a real number or array in {rng}, got {value!r}") from None
    if arr.dtype.kind not in "iuf":
        raise ValueError(
            f"{name} must be a real number or array in {rng}, got {value!r} (dtype {arr.dtype})"
        )
    x = arr.astype(np.float64, copy=False)
    ok = (x >= 0.0) & (x <= upper)
    if not ok.all():
        idx = np.unravel_index(int(np.flatnonzero(~ok)[0]), x.shape) if x.ndim else ()
        where = f" at index {tuple(int(i) for i in idx)}" if x.ndim else ""
        raise ValueError(f"{name} must be in {rng}, got {arr[idx]!r}{where}")
    return x, False


def _finish(value: float | np.ndarray, scalar: bool) -> float | np.ndarray:
    """Python float for scalar input, float64 ndarray (0-d included) for array input."""
    return float(value) if scalar else np.asarray(value, dtype=np.float64)


def _on_flat(fn, d: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Apply a table's 1-d evaluation to an array of any shape (0-d and empty included)."""
    return fn(d.reshape(-1)).reshape(d.shape)


def _ratio_from_length(value: object, radius: float) -> tuple[float | np.ndarray, bool]:
    """delta [m] -> delta* = delta / R0, validating 0 <= delta <= R0."""
    x, scalar = _as_domain(value, "delta", radius, "m (0 to the tube radius)")
    # delta <= R0 implies delta/R0 <= 1 in IEEE arithmetic (division is correctly rounded)
    return x / radius, scalar


# --------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------


def fixed_end_stiffness(modulus: float, thickness: float, pressure: float, length: float) -> float:
    """Dimensionless end stiffness C* for a tube whose ends are held fixed, Eq. (21).

    C* = 8 E t / (p L): the axial elastic stiffness of the tube wall acting as the end
    stiffness C of Eq. (18).

    Parameters
    ----------
    modulus : float
        Young's modulus E of the wall [Pa], finite and > 0.
    thickness : float
        Wall thickness t [m], finite and > 0.
    pressure : float
        Internal pressure p [Pa], finite and > 0.
    length : float
        Tube length L [m], finite and > 0.

    Returns
    -------
    float
        C* (dimensionless). The paper quotes 120 to 720 for its pinch experiment.
    """
    e = check_positive("modulus", modulus)
    t = check_positive("thickness", thickness)
    p = check_positive("pressure", pressure)
    length_ = check_positive("length", length)
    return 8.0 * e * t / (p * length_)  # Eq. (21)


@dataclass(frozen=True)
class PinchLaw:
    """Force-displacement law of a tube pinched symmetrically by two flat blades (Sec. 4).

    Parameters
    ----------
    tube : Tube
        The pressurized tube (R0, L, p in SI).
    end_stiffness : float, default 0.0
        Dimensionless end stiffness C* = C / (p pi R0), Eq. (18); finite and >= 0.
        0 is a tube whose ends slide freely, :meth:`fixed_ends` gives Eq. (21).
    blade_width : float, default 0.0
        Blade width B [m], finite and >= 0; enters only the contact solution, Eq. (43).
        The experiment had B / R0 = 0.067 (Eq. 44).
    method : {"exact", "table"}, default "exact"
        How the volume solution (``force_factor``, ``force``, ``angle``,
        ``axial_shortening``, and the volume part of ``estimate_force_factor``) is
        evaluated: "exact" solves Eq. (19) by Newton's method at each call; "table"
        evaluates a precomputed piecewise-polynomial fit of the same solution for this
        C* (:class:`tubefold.pinch.table.PinchTable`, built once per C* and tolerance and
        cached, verified to ``tolerance`` on points the fit never saw). The contact
        and series solutions are closed forms either way. "table" needs
        C* <= 1e20 (``tubefold.pinch.table.PINCH_MAX_STIFFNESS``).
    tolerance : float, default 1e-9
        For ``method="table"``: the relative error of Q*, beta and Delta that the fit
        must meet (verified); a real number in [1e-13, 1e-2] (checked for either method).

    Notes
    -----
    ``delta`` is the displacement of each blade [m], 0 <= delta <= R0 (the blades meet
    on the axis at delta = R0); the ``*_factor`` methods take delta* = delta / R0 in
    [0, 1]. All methods accept a scalar (-> float) or an array (-> float64 ndarray of the
    same shape; a 0-d array gives a 0-d ndarray). Values outside the domain, NaN and inf
    raise ValueError.
    """

    tube: Tube
    end_stiffness: float = 0.0
    blade_width: float = 0.0
    method: str = "exact"
    tolerance: float = 1e-9
    _table: object = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.tube, Tube):
            raise ValueError(f"tube must be a tubefold.Tube, got {self.tube!r}")
        object.__setattr__(
            self, "end_stiffness", check_nonnegative("end_stiffness", self.end_stiffness)
        )
        object.__setattr__(self, "blade_width", check_nonnegative("blade_width", self.blade_width))
        if not isinstance(self.method, str) or self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}; got {self.method!r}")
        object.__setattr__(self, "tolerance", check_tolerance(self.tolerance, MIN_TOLERANCE))
        if self.method == "table":
            object.__setattr__(self, "_table", PinchTable.build(self.end_stiffness, self.tolerance))

    @classmethod
    def fixed_ends(
        cls,
        tube: Tube,
        modulus: float,
        thickness: float,
        blade_width: float = 0.0,
        method: str = "exact",
        tolerance: float = 1e-9,
    ) -> "PinchLaw":
        """The law for a tube with fixed ends: C* = 8 E t / (p L), Eq. (21).

        Parameters
        ----------
        tube : Tube
            The tube; its pressure and length enter Eq. (21).
        modulus : float
            Young's modulus E of the wall [Pa], > 0.
        thickness : float
            Wall thickness t [m], > 0.
        blade_width : float, default 0.0
            Blade width B [m], >= 0.
        method, tolerance
            As for the constructor.
        """
        if not isinstance(tube, Tube):
            raise ValueError(f"tube must be a tubefold.Tube, got {tube!r}")
        c_star = fixed_end_stiffness(modulus, thickness, tube.pressure, tube.length)
        return cls(tube, c_star, blade_width, method, tolerance)

    @property
    def table(self):
        """The verified PinchTable that ``method="table"`` evaluates (None for "exact")."""
        return self._table

    @property
    def blade_width_ratio(self) -> float:
        """B / R0 (dimensionless), the coefficient of the linear term of Eq. (43)."""
        return self.blade_width / self.tube.radius

    # ---- core: the exact solve, or the table (method="table") ----

    def _volume_solution(self, d, scalar: bool, part: str):
        """``part`` ("beta" or "q_star") of the volume solution at validated delta*
        (float if ``scalar``), from the table (method="table") or the exact solve."""
        table = self._table
        if table is not None:
            if scalar:
                return getattr(table, part + "_scalar")(d)
            return _on_flat(getattr(table, part), d)
        solve = solve_scalar if scalar else solve_array
        return solve(d, self.end_stiffness)[0 if part == "beta" else 1]  # (beta, Q*)

    def _q_star(self, d: float | np.ndarray, scalar: bool) -> float | np.ndarray:
        """Q* of the volume solution at validated delta* (float if ``scalar``)."""
        return self._volume_solution(d, scalar, "q_star")

    def _beta(self, d: float | np.ndarray, scalar: bool) -> float | np.ndarray:
        """beta of the volume solution at validated delta*."""
        return self._volume_solution(d, scalar, "beta")

    def _shortening(self, d: float | np.ndarray, scalar: bool) -> float | np.ndarray:
        """Delta / R0 = delta* F2(beta) (Eqs. 13-14) at validated delta*, from the table."""
        table = self._table
        if scalar:
            return table.shortening_scalar(d)  # type: ignore[attr-defined]
        return _on_flat(table.shortening, d)  # type: ignore[attr-defined]

    # ---- volume solution, Sec. 4.1 ----

    def force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Load factor Q* = Q / (p pi R0^2) of the large-displacement volume solution.

        Eqs. (15)-(20): beta from the stationarity condition Eq. (19), then
        Q* = 3 delta*^2 F1 + F2 + C* delta* F2^2 (Eq. 20 with the F1 restored).

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].

        Returns
        -------
        float or ndarray
            Q* (dimensionless), >= 0 and increasing in delta*; Q* -> 1.4606 delta*
            as delta* -> 0 (Eq. 23).
        """
        if self._table is not None and type(delta_ratio) is float and 0.0 <= delta_ratio <= 1.0:
            return self._table.q_star_scalar(delta_ratio)  # type: ignore[attr-defined]  # fast path
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        return self._q_star(d, scalar)

    def force(self, delta: ArrayLike) -> FloatOrArray:
        """Total force Q on each blade [N] of the volume solution: Q* p pi R0^2.

        Parameters
        ----------
        delta : float or array_like
            Displacement of each blade [m], in [0, R0].
        """
        d, scalar = _ratio_from_length(delta, self.tube.radius)
        return _finish(self._q_star(d, scalar) * self.tube.pressure_force, scalar)

    def angle(self, delta: ArrayLike) -> FloatOrArray:
        """Angle beta [rad] subtended by the deformed region of constant radius r_t (Fig. 7).

        The root of Eq. (19) on the physical branch; beta ~ sqrt(6/5) delta/R0 for small
        delta (Eq. 22); at delta = R0 it is 1.2018 for C* = 0 and smaller for C* > 0.

        Parameters
        ----------
        delta : float or array_like
            Displacement of each blade [m], in [0, R0].
        """
        d, scalar = _ratio_from_length(delta, self.tube.radius)
        return self._beta(d, scalar)

    def axial_shortening(self, delta: ArrayLike) -> FloatOrArray:
        """Axial displacement Delta [m] of the tube end, Eq. (14).

        Delta = r_t (beta - sin beta) with r_t = delta / (1 - cos beta) (Eq. 13), i.e.
        Delta = delta F2(beta). Like everything in Sec. 4 it is for one side of the blade:
        the two sides together shorten the tube by 2 Delta.

        Parameters
        ----------
        delta : float or array_like
            Displacement of each blade [m], in [0, R0].
        """
        d, scalar = _ratio_from_length(delta, self.tube.radius)
        if self._table is not None:
            return _finish(self.tube.radius * self._shortening(d, scalar), scalar)
        beta = self._beta(d, scalar)
        # Delta = R0 delta* F2(beta), Eq. (14)
        return _finish(self.tube.radius * d * shortening_factor(beta), scalar)

    # ---- contact and series solutions ----

    def contact_force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Q* of the small-displacement Hertzian contact solution with a blade of width B.

        Eq. (43): Q* = (B/R0) delta* + pi^2/(4 sqrt 2) delta*^2 (Eq. 42 for B = 0).
        Valid for small delta*; the paper's experiments follow it up to delta* ~ 0.2.

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].
        """
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        return _finish(d * (self.blade_width_ratio + HERTZ_CONSTANT * d), scalar)  # Eq. (43)

    def series_force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Q* ~ (4/3) sqrt(6/5) delta* = 1.4606 delta*, Eq. (23).

        The first term of the small-delta* series of the volume solution (independent
        of C*, whose contribution is O(delta*^3)).

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].
        """
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        return _finish(SERIES_SLOPE * d, scalar)  # Eq. (23)

    def estimate_force_factor(self, delta_ratio: ArrayLike) -> FloatOrArray:
        """Best estimate of Q*: the contact solution for small delta*, the volume solution
        for large delta*, blended smoothly in between.

        Rule::

            w(x)  = 6 x^5 - 15 x^4 + 10 x^3,  x = clip((delta* - 0.1) / 0.2, 0, 1)
            Q*_est = Q*_contact + w (Q*_volume - Q*_contact)

        so Q*_est is exactly Eq. (43) for delta* <= 0.1, exactly Eqs. (19)-(20) for
        delta* >= 0.3, and twice continuously differentiable everywhere
        (window: :data:`ESTIMATE_WINDOW`).

        Why this rule:

        * For small delta* the Hertzian solution (43) is the relevant one: it resolves
          the local contact that the volume approximation misses, and the volume
          solution overestimates the force there (Sec. 4.1, end; Sec. 6).
        * For large delta* the volume solution agrees with the experiments (Sec. 4.1).
        * The paper reports that the measurements pass from (43) to the volume solution
          at delta/R0 = 0.2 (Sec. 4.2, end). The curves do not meet there (for C* = 0,
          Q* = 0.083 versus 0.289 with B/R0 = 0.067), so taking the smaller of the two
          would put the transition where they cross, at delta* = 0.70 for C* = 0
          (0.77 for C* = 1, no crossing at all for C* >= 120), contradicting the
          observation. A blend over a window centred on 0.2 puts the
          transition where it was observed. The window half-width 0.1 is a modelling
          choice, not a result of the paper.
        * The blend is monotone whenever Q*_volume >= Q*_contact over the window (its
          slope is (1-w) Q*_c' + w Q*_v' + w' (Q*_v - Q*_c)); this holds for every
          C* >= 0 as long as B/R0 <= 0.9, far above the experiment's 0.067.

        Parameters
        ----------
        delta_ratio : float or array_like
            delta* = delta / R0, in [0, 1].

        Returns
        -------
        float or ndarray
            Q* (dimensionless).
        """
        d, scalar = _as_domain(delta_ratio, "delta_ratio", 1.0, "")
        lo, hi = ESTIMATE_WINDOW
        contact = d * (self.blade_width_ratio + HERTZ_CONSTANT * d)  # Eq. (43)
        if scalar:
            if d <= lo:  # type: ignore[operator]
                return float(contact)
            volume = self._q_star(d, True)
            if d >= hi:  # type: ignore[operator]
                return float(volume)
            x = (d - lo) / (hi - lo)  # type: ignore[operator]
            w = x * x * x * (x * (6.0 * x - 15.0) + 10.0)  # smootherstep, C^2
            return float(contact + w * (volume - contact))
        x = np.clip((d - lo) / (hi - lo), 0.0, 1.0)
        w = x * x * x * (x * (6.0 * x - 15.0) + 10.0)
        volume = self._q_star(d, False)
        blend = np.where(d <= lo, contact, contact + w * (volume - contact))
        return _finish(np.where(d >= hi, volume, blend), False)
