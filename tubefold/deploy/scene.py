"""The scene of a z-fold deployment: what is deployed, by what, from where.

:class:`ZFold` holds the scene's fields in six documented groups (SI units, angles in
rad); every field has a default, the paper's tube folded into 6 segments, pressurized
by a step to 6900 Pa at t = 0, in space:

* ``geometry``: ``segments`` (n >= 3, the first clamped), ``radius`` R0 [m],
  ``segment_length`` L_seg [m];
* ``wall``: ``areal_density`` rho_A [kg/m^2] of the wall, ``tip_mass`` [kg] at the free end;
* ``gas``: ``pressure`` [Pa] the gauge pressure (of the constant model; with a gas
  model, the regulator's setting of an orifice supply by default), ``gas_model``
  ("constant": a step to ``pressure`` at t = 0; "single": one control volume fed by a
  supply; "segments": one control volume per segment, joined through the folds),
  ``species`` ("nitrogen" or "air"), ``thermal`` ("isothermal" or "adiabatic"),
  ``ambient_pressure`` [Pa] (0: space), ``gas_temperature`` T0 [K], the residual gas
  ``start_pressure`` [Pa abs] (default: the ambient, 1 Pa in space) or ``start_mass``
  [kg], the
  ``supply`` ("mass-flow": ``supply_rate`` [kg/s], or ``supply_table`` [(t [s], mdot
  [kg/s]), ...] linear between points; "orifice": ``supply_pressure`` [Pa abs]
  (default: ambient + ``pressure``), ``orifice_area`` [m^2], ``discharge_coefficient``),
  ``supply_temperature`` [K] (default: T0), and for the per-segment model the folds'
  ``fold_discharge_coefficient`` and ``fold_leak_fraction`` (the area a closed fold
  leaks, a fraction of pi R0^2);
* ``law``: ``partition`` of the kink law, ``phi_reg`` [rad] its ramp at phi = 0;
* ``loads``: ``damping`` zeta (the folds' viscous dampers), ``stop_restitution`` of the
  stops at |phi| = pi/2, ``gravity`` (g_x, g_y) [m/s^2] in the chain's plane (x along
  the clamped segment);
* ``start``: ``phi0`` [rad] (every fold at +-phi0, alternating), ``perturbation``
  (per-fold offsets [rad]);
* ``mujoco``: what the MuJoCo engine adds (the planar engine ignores it;
  ``docs/theory.md §14``): ``integrator`` and ``timestep`` [s] (default: the run's
  step), ``contact`` ("segments": the segments with each other and with the ground,
  neighbours excluded; "none"), ``hinge`` ("axis", "edge" or "auto") where the folds'
  hinges sit, ``fold_tilts`` [rad] (each fold's hinge axis turned about its segment out
  of the chain's normal), ``gravity_normal`` [m/s^2] (gravity's component normal to the
  chain's plane), ``ground`` ("none" or "plane": a plane across gravity,
  ``ground_distance`` [m] below the base's axis, default R0 + the margin), ``friction``,
  ``contact_time`` [s] and ``contact_margin`` [m] of the contacts, ``stops`` ("impact":
  located Newton impacts; "limit": MuJoCo's joint limits, ``stop_duration`` [s] their
  contact time) and ``events`` ("located": MuJoCo's step cut at the law's breakpoints;
  "stages": as the plugin sees them).

A field's name is unique over the groups, so a scene is given either flat (``ZFold(
segments=3, damping=0.5)``, a sweep spec's ``[fixed]`` table) or by group (TOML tables
``[geometry]``, ``[gas]``, ...; :func:`load_scene`).  Everything is checked when the
scene is made; a bad value raises :class:`SceneError` (a ValueError) naming the field
and the value.

A case's identity (:func:`case_identity`): the twelve fields of the first schema
(:data:`FIRST_FIELDS`, always, as the stored studies hashed them) and every later field
only where it differs from its default, so that a field added with a default keeps
every stored study's case ids.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional

import numpy as np

from ..kink.law import PARTITIONS, KinkLaw
from ..tube import Tube

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["ZFold", "SceneError", "Field", "FIELDS", "GROUPS", "FIRST_FIELDS", "GAS_MODELS", "SUPPLIES",
           "THERMAL_MODELS", "SPECIES", "INTEGRATORS", "CONTACTS", "HINGES", "GROUNDS", "STOPS", "EVENTS",
           "DEFAULT_AREAL_DENSITY", "HALF_PI", "load_scene", "read_scene", "scene_from_dict",
           "case_identity", "check_damping_ratio"]

HALF_PI = 0.5 * math.pi
#: Wall areal density [kg/m^2]: 0.25 mm urethane-coated fabric (the paper's tube,
#: Sec. 2) at about 1200 kg/m^3 (an assumption: the paper gives no mass).
DEFAULT_AREAL_DENSITY = 0.30
GAS_MODELS = ("constant", "single", "segments")
SUPPLIES = ("mass-flow", "orifice")
THERMAL_MODELS = ("isothermal", "adiabatic")
SPECIES = ("nitrogen", "air")
GROUPS = ("geometry", "wall", "gas", "law", "loads", "start", "mujoco")
#: The MuJoCo group's choices.
INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
CONTACTS = ("segments", "none")
HINGES = ("auto", "axis", "edge")
GROUNDS = ("none", "plane")
STOPS = ("impact", "limit")
EVENTS = ("located", "stages")


class SceneError(ValueError):
    """A scene that cannot be built: the message names the field and the value."""


# ------------------------------------------------------------------------ the checks
def _real(name: str, x: object) -> float:
    if isinstance(x, (bool, str, bytes)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise SceneError(f"{name} must be a number, got {x!r}")
    v = float(x)
    if not math.isfinite(v):
        raise SceneError(f"{name} must be finite, got {x!r}")
    return v


def _positive(name: str, x: object) -> float:
    v = _real(name, x)
    if not v > 0.0:
        raise SceneError(f"{name} must be > 0, got {x!r}")
    return v


def _nonnegative(name: str, x: object) -> float:
    v = _real(name, x)
    if not v >= 0.0:
        raise SceneError(f"{name} must be >= 0, got {x!r}")
    return v


def _optional(check: Callable[[str, object], float]) -> Callable[[str, object], Optional[float]]:
    def inner(name: str, x: object) -> Optional[float]:
        return None if x is None else check(name, x)
    return inner


def _segments(name: str, x: object) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 3:
        raise SceneError(f"{name} must be an integer >= 3 (the first segment is clamped), got {x!r}")
    return int(x)


def _unit_interval(name: str, x: object) -> float:
    v = _real(name, x)
    if not 0.0 <= v <= 1.0:
        raise SceneError(f"{name} must be in [0, 1], got {x!r}")
    return v


def _choice(options: tuple) -> Callable[[str, object], str]:
    def inner(name: str, x: object) -> str:
        if x not in options:
            raise SceneError(f"{name} must be one of {', '.join(options)}; got {x!r}")
        return str(x)
    return inner


def _floats(name: str, x: object) -> tuple:
    if isinstance(x, (str, bytes)) or not isinstance(x, Iterable):
        raise SceneError(f"{name} must be a list of numbers, got {x!r}")
    return tuple(_real(f"{name}[{k}]", v) for k, v in enumerate(x))


def _vector2(name: str, x: object) -> tuple:
    v = _floats(name, x)
    if len(v) != 2:
        raise SceneError(f"{name} must be two numbers (x, y) [m/s^2], got {x!r}")
    return v


def _rate_table(name: str, x: object) -> tuple:
    if isinstance(x, (str, bytes)) or not isinstance(x, Iterable):
        raise SceneError(f"{name} must be a list of [t, mdot] pairs, got {x!r}")
    rows = []
    for k, row in enumerate(x):
        pair = _floats(f"{name}[{k}]", row)
        if len(pair) != 2:
            raise SceneError(f"{name}[{k}] must be a pair [t [s], mdot [kg/s]], got {row!r}")
        if pair[1] < 0.0:
            raise SceneError(f"{name}[{k}]: the mass flow must be >= 0 kg/s, got {pair[1]!r}")
        if rows and not pair[0] > rows[-1][0]:
            raise SceneError(f"{name}[{k}]: the times must increase, got {pair[0]!r} after {rows[-1][0]!r}")
        rows.append(pair)
    if rows and rows[0][0] < 0.0:
        raise SceneError(f"{name}[0]: the first time must be >= 0 s, got {rows[0][0]!r}")
    return tuple(rows)


@dataclass(frozen=True)
class Field:
    """One field of the scene: its ``name`` (unique over the groups), ``group``,
    ``kind`` ("int", "float", "str", "floats", "pairs", "optional-float"), ``default``,
    ``unit`` and ``doc``; ``check(name, value)`` returns the value in its canonical type
    or raises SceneError."""

    name: str
    group: str
    kind: str
    default: Any
    unit: str
    doc: str
    check: Callable[[str, object], Any]


def _f(name, group, kind, default, unit, doc, check) -> Field:
    return Field(name, group, kind, default, unit, doc, check)


#: Every field of the scene, by group, in order.
FIELDS: tuple[Field, ...] = (
    _f("segments", "geometry", "int", 6, "", "number of segments n >= 3, the first clamped", _segments),
    _f("radius", "geometry", "float", 0.03, "m", "tube radius R0", _positive),
    _f("segment_length", "geometry", "float", 0.23, "m", "segment length L_seg", _positive),
    _f("areal_density", "wall", "float", DEFAULT_AREAL_DENSITY, "kg/m^2", "wall mass per area rho_A", _positive),
    _f("tip_mass", "wall", "float", 0.0, "kg", "point mass at the free end", _nonnegative),
    _f("pressure", "gas", "float", 6900.0, "Pa", "gauge pressure: the constant model's, and the orifice "
       "supply's regulator setting by default", _positive),
    _f("gas_model", "gas", "str", "constant", "", "constant (a step to `pressure` at t = 0), single (one "
       "control volume) or segments (one per segment)", _choice(GAS_MODELS)),
    _f("species", "gas", "str", "nitrogen", "", "the gas: nitrogen or air", _choice(SPECIES)),
    _f("thermal", "gas", "str", "isothermal", "", "isothermal or adiabatic", _choice(THERMAL_MODELS)),
    _f("ambient_pressure", "gas", "float", 0.0, "Pa", "ambient pressure (0: space, 101325: the ground)",
       _nonnegative),
    _f("gas_temperature", "gas", "float", 293.15, "K", "the gas's start temperature T0", _positive),
    _f("start_pressure", "gas", "optional-float", None, "Pa", "the residual gas's absolute pressure at the "
       "start volume (default: the ambient, 1 Pa in space)", _optional(_positive)),
    _f("start_mass", "gas", "optional-float", None, "kg", "the residual gas's mass (instead of "
       "start_pressure)", _optional(_positive)),
    _f("supply", "gas", "str", "mass-flow", "", "mass-flow or orifice", _choice(SUPPLIES)),
    _f("supply_rate", "gas", "float", 2e-3, "kg/s", "the constant mass flow of a mass-flow supply "
       "(unless supply_table is given)", _nonnegative),
    _f("supply_table", "gas", "pairs", (), "s, kg/s", "the mass flow as a table [[t, mdot], ...], linear "
       "between points, held after the last", _rate_table),
    _f("supply_pressure", "gas", "optional-float", None, "Pa", "the orifice supply's absolute pressure "
       "(default: ambient + pressure)", _optional(_positive)),
    _f("supply_temperature", "gas", "optional-float", None, "K", "the supply's temperature (default: "
       "gas_temperature)", _optional(_positive)),
    _f("orifice_area", "gas", "float", 2e-5, "m^2", "the orifice supply's throat area", _positive),
    _f("discharge_coefficient", "gas", "float", 0.8, "", "the orifice supply's discharge coefficient Cd, "
       "in (0, 1]", _unit_interval),
    _f("fold_discharge_coefficient", "gas", "float", 0.8, "", "per-segment model: the discharge "
       "coefficient of the flow through a fold's kinked section, in (0, 1]", _unit_interval),
    _f("fold_leak_fraction", "gas", "float", 0.01, "", "per-segment model: the flow area a fold keeps where "
       "the paper's section closes (|phi| >= 1), as a fraction of pi R0^2, in [0, 1] (an assumption)",
       _unit_interval),
    _f("partition", "law", "str", "minimum-energy", "", "partition of the kink law", _choice(tuple(PARTITIONS))),
    _f("phi_reg", "law", "float", 1e-3, "rad", "half width of the law's ramp at phi = 0", _positive),
    _f("damping", "loads", "float", 0.0, "", "damping ratio zeta of the folds' viscous dampers", _nonnegative),
    _f("stop_restitution", "loads", "float", 1.0, "", "restitution of the stops at |phi| = pi/2",
       _unit_interval),
    _f("gravity", "loads", "floats", (0.0, 0.0), "m/s^2", "gravity (g_x, g_y) in the chain's plane, x along "
       "the clamped segment", _vector2),
    _f("phi0", "start", "float", HALF_PI - 0.02, "rad", "start angle |phi| of every fold (alternating signs)",
       _positive),
    _f("perturbation", "start", "floats", (), "rad", "offsets d_j of the folds' start angles, +-(phi0 + d_j)",
       _floats),
    _f("integrator", "mujoco", "str", "RK4", "", "MuJoCo's integrator", _choice(INTEGRATORS)),
    _f("timestep", "mujoco", "optional-float", None, "s", "MuJoCo's step (default: the run's step)",
       _optional(_positive)),
    _f("contact", "mujoco", "str", "segments", "", "segments: contact of the segments with each other (not "
       "neighbours) and with the ground; none", _choice(CONTACTS)),
    _f("hinge", "mujoco", "str", "auto", "", "a fold's hinge on the tube's axis, or on the edge it closes on "
       "(the stack's layers 2 R0 apart); auto: edge with contact", _choice(HINGES)),
    _f("fold_tilts", "mujoco", "floats", (), "rad", "each fold's hinge axis turned about its segment's axis out "
       "of the chain's normal (fewer than the folds: the rest 0)", _floats),
    _f("gravity_normal", "mujoco", "float", 0.0, "m/s^2", "gravity's component normal to the chain's plane (z)",
       _real),
    _f("ground", "mujoco", "str", "none", "", "none, or plane: a plane across gravity (normal z without "
       "gravity)", _choice(GROUNDS)),
    _f("ground_distance", "mujoco", "optional-float", None, "m", "the ground's distance below the base's axis "
       "(default R0 + contact_margin: the tube lies on it)", _optional(_nonnegative)),
    _f("friction", "mujoco", "float", 1.0, "", "Coulomb friction of every contact", _nonnegative),
    _f("contact_time", "mujoco", "float", 2.5e-4, "s", "the contacts' time constant (critically damped; MuJoCo "
       "takes at least 2 timesteps)",
       _positive),
    _f("contact_margin", "mujoco", "optional-float", None, "m", "the contacts' skin: their force acts within "
       "this distance of the capsules and the ground (default R0 / 10)", _optional(_nonnegative)),
    _f("stops", "mujoco", "str", "impact", "", "impact: the stops as located Newton impacts; limit: MuJoCo's "
       "joint limits", _choice(STOPS)),
    _f("stop_duration", "mujoco", "optional-float", None, "s", "a joint limit's contact half-period (default "
       "2 pi timestep)", _optional(_positive)),
    _f("events", "mujoco", "str", "located", "", "located: MuJoCo's step cut at the law's breakpoints; stages: "
       "the law's jumps where MuJoCo's stages meet them", _choice(EVENTS)),
)
_BY_NAME = {f.name: f for f in FIELDS}
#: The fields of the first schema: a case id hashes these always (stored studies did).
FIRST_FIELDS = ("segments", "radius", "segment_length", "pressure", "areal_density", "tip_mass", "partition",
                "phi_reg", "phi0", "stop_restitution", "damping", "perturbation")


def _json_value(f: Field, v):
    """A value as the sweep's rows and ids hold it (tuples as lists)."""
    if f.kind == "floats":
        return [float(x) for x in v]
    if f.kind == "pairs":
        return [[float(a), float(b)] for a, b in v]
    return v


def case_identity(params: Mapping[str, Any]) -> dict:
    """What a case id hashes: the :data:`FIRST_FIELDS` (all of them, as the first
    schema's studies did) and every other field of ``params`` only where it differs
    from its default (values as the rows hold them: lists, not tuples)."""
    out = {}
    for name, value in params.items():
        f = _BY_NAME.get(name)
        if f is None:
            raise SceneError(f"{name}: unknown field (known: {', '.join(_BY_NAME)})")
        v = _json_value(f, f.check(name, value))
        if name in FIRST_FIELDS or v != _json_value(f, f.default):
            out[name] = v
    return out


def check_damping_ratio(value: object) -> float:
    """``value`` as a float if it is a finite real number >= 0 (the joints' damping ratio
    zeta); ValueError naming ``damping`` otherwise (strings and booleans included)."""
    msg = f"damping (the joints' damping ratio zeta) must be a finite number >= 0, got {value!r}"
    try:
        return _nonnegative("damping", value)
    except SceneError:
        raise SceneError(msg) from None


# ------------------------------------------------------------------------- the scene
class ZFold:
    """A z-folded tube and what deploys it: the fields of :data:`FIELDS` (module
    docstring), given flat as keywords or grouped (``ZFold(gas={"gas_model": "single"},
    loads={"gravity": [0, -9.81]})``); each is an attribute (``z.segments``), and
    ``z.group("gas")`` gives a group as a dict.  Immutable, comparable, hashable."""

    __slots__ = ("_values",)

    def __init__(self, **given: Any) -> None:
        values = {}
        for key, v in given.items():
            if key in GROUPS:
                if not isinstance(v, Mapping):
                    raise SceneError(f"{key}: must be a table of fields, got {v!r}")
                for name, x in v.items():
                    f = _BY_NAME.get(name)
                    if f is None or f.group != key:
                        known = ", ".join(g.name for g in FIELDS if g.group == key)
                        raise SceneError(f"{key}.{name}: unknown field of [{key}] (known: {known})")
                    if name in values:
                        raise SceneError(f"{key}.{name}: given twice")
                    values[name] = x
            elif key in _BY_NAME:
                if key in values:
                    raise SceneError(f"{key}: given twice")
                values[key] = v
            else:
                raise SceneError(f"{key}: unknown field (known: {', '.join(_BY_NAME)})")
        checked = {}
        for f in FIELDS:
            checked[f.name] = f.check(f.name, values[f.name]) if f.name in values else f.default
        object.__setattr__(self, "_values", checked)
        self._validate()

    # ---------------------------------------------------------------- access
    def __getattr__(self, name: str) -> Any:
        try:
            return object.__getattribute__(self, "_values")[name]
        except KeyError:
            raise AttributeError(f"ZFold has no field or attribute {name!r}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("ZFold is immutable: use replace()")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ZFold) and self._values == other._values

    def __hash__(self) -> int:
        return hash(tuple(self._values.items()))

    def __repr__(self) -> str:
        changed = ", ".join(f"{k}={v!r}" for k, v in self.changes().items())
        return f"ZFold({changed})"

    def __reduce__(self):
        return (_rebuild, (self.changes(),))

    def values(self) -> dict:
        """Every field's value, flat (tuples for lists)."""
        return dict(self._values)

    def changes(self) -> dict:
        """The fields that differ from their defaults."""
        return {f.name: v for f in FIELDS if (v := self._values[f.name]) != f.default}

    def group(self, name: str) -> dict:
        """The fields of one group of :data:`GROUPS` as a dict."""
        if name not in GROUPS:
            raise SceneError(f"group must be one of {', '.join(GROUPS)}; got {name!r}")
        return {f.name: self._values[f.name] for f in FIELDS if f.group == name}

    def replace(self, **changes: Any) -> "ZFold":
        """A copy with ``changes`` (flat fields), checked as the constructor does."""
        for key in changes:
            if key not in _BY_NAME:
                raise SceneError(f"{key}: unknown field (known: {', '.join(_BY_NAME)})")
        return ZFold(**{**self.changes(), **changes})

    # ---------------------------------------------------------------- checks
    def _validate(self) -> None:
        if self.start_pressure is not None and self.start_mass is not None:
            raise SceneError("start_pressure and start_mass: give one of them (the residual gas), not both")
        if self.supply_pressure is not None and self.supply_pressure <= self.ambient_pressure:
            raise SceneError(f"supply_pressure = {self.supply_pressure!r} Pa must be above the ambient pressure "
                             f"{self.ambient_pressure!r} Pa")
        for name in ("discharge_coefficient", "fold_discharge_coefficient"):
            if self._values[name] == 0.0:
                raise SceneError(f"{name} must be in (0, 1], got 0.0")
        try:
            law = KinkLaw(self.fold_tube, self.partition, method="exact")  # checks the domain and the fit
        except ValueError as exc:
            raise SceneError(f"{exc} (segment_length = {self.segment_length!r} m, radius = {self.radius!r} m, "
                             f"partition = {self.partition!r})") from None
        if not self.phi_reg < law.phi_max:
            raise SceneError(f"phi_reg = {self.phi_reg!r} rad must be below the law's domain end "
                             f"{law.phi_max!r} rad")
        self._check_start("phi0", self.phi0, law.phi_max)
        d = self.perturbation
        if len(d) > self.folds:
            raise SceneError(f"perturbation has {len(d)} offsets for {self.folds} folds")
        for j, dj in enumerate(d):
            self._check_start(f"fold {j + 1}'s start angle phi0 + perturbation", self.phi0 + dj, law.phi_max)
        if len(self.fold_tilts) > self.folds:
            raise SceneError(f"fold_tilts has {len(self.fold_tilts)} angles for {self.folds} folds")

    def _check_start(self, what: str, phi: float, phi_max: float) -> None:
        """A start angle [rad] must lie above phi_reg, below pi/2 (the stop) and in the
        partition's domain."""
        if not self.phi_reg < phi:
            raise SceneError(f"{what} = {phi!r} rad must be above phi_reg = {self.phi_reg!r}")
        if not phi < HALF_PI:
            raise SceneError(f"{what} = {phi!r} rad: start below pi/2 (pi/2 is the stop, folded flat)")
        if phi > phi_max:
            raise SceneError(f"{what} = {phi!r} rad is beyond the {self.partition} partition's domain "
                             f"({phi_max!r} rad for L_seg/R0 = {self.fold_tube.slenderness!r})")

    # ---------------------------------------------------------------- derived
    @property
    def folds(self) -> int:
        """The number of folds, segments - 1."""
        return self.segments - 1

    @property
    def fold_tube(self) -> Tube:
        """The tube the kink law of each fold sees: L = L_seg (half a segment on each
        side, docs/theory.md §10), at the scene's ``pressure``."""
        return Tube(radius=self.radius, length=self.segment_length, pressure=self.pressure)

    @property
    def segment_mass(self) -> float:
        """m = 2 pi R0 L_seg rho_A [kg]: the thin wall, no gas (docs/theory.md §10)."""
        return 2.0 * math.pi * self.radius * self.segment_length * self.areal_density

    @property
    def segment_inertia(self) -> float:
        """J = m (L_seg^2/12 + R0^2/2) [kg m^2]: thin cylindrical shell about a diameter."""
        return self.segment_mass * (self.segment_length ** 2 / 12.0 + self.radius ** 2 / 2.0)

    @property
    def wrinkling_moment(self) -> float:
        """M_w [N m] of the fold tube at ``pressure``."""
        return self.fold_tube.wrinkling_moment

    @property
    def has_gas(self) -> bool:
        """Whether a gas model drives the pressure (not the constant step)."""
        return self.gas_model != "constant"

    @property
    def has_gravity(self) -> bool:
        """Whether gravity acts."""
        return self.gravity != (0.0, 0.0)

    def initial_phi(self) -> np.ndarray:
        """phi of each fold at the start: +(phi0 + d_1), -(phi0 + d_2), ... (a z-fold)."""
        d = list(self.perturbation) + [0.0] * (self.folds - len(self.perturbation))
        return np.array([(self.phi0 + d[j]) * (1.0 if j % 2 == 0 else -1.0) for j in range(self.folds)])

    def time_scale(self) -> float:
        """sqrt(J_chain / M_w): the time scale of the deployment [s] (J_chain: the straight
        chain's inertia about the base, without the clamped segment)."""
        L, n = self.segment_length, self.segments
        m, J = self.segment_mass, self.segment_inertia
        inertia = sum(J + m * ((k + 0.5) * L) ** 2 for k in range(1, n)) + self.tip_mass * (n * L) ** 2
        return math.sqrt(inertia / self.wrinkling_moment)

    @property
    def fold_inertia(self) -> float:
        """J_1 [kg m^2]: the inertia of the straight chain beyond the first fold about it."""
        L, n = self.segment_length, self.segments
        m, J = self.segment_mass, self.segment_inertia
        return sum(J + m * ((k - 0.5) * L) ** 2 for k in range(1, n)) + self.tip_mass * ((n - 1) * L) ** 2

    @property
    def joint_stiffness(self) -> float:
        """k = M_w / (pi/2) [N m/rad]: a fold's reference stiffness for its damping ratio
        (docs/theory.md §10)."""
        return self.wrinkling_moment / HALF_PI

    @property
    def damping_coefficient(self) -> float:
        """c = 2 zeta sqrt(k J_1) [N m s/rad], every fold's viscous coefficient (its moment
        -c dpsi/dt; docs/theory.md §10); 0 when undamped.  It is fixed by ``pressure``
        (the design pressure), also when a gas model drives p(t)."""
        if self.damping == 0.0:
            return 0.0
        return 2.0 * self.damping * math.sqrt(self.joint_stiffness * self.fold_inertia)


def _rebuild(changes: dict) -> ZFold:
    return ZFold(**changes)


# ----------------------------------------------------------------------- from TOML
def scene_from_dict(table: Mapping[str, Any]) -> ZFold:
    """The scene of a parsed table: group tables (``{"gas": {...}}``) and/or flat fields."""
    if not isinstance(table, Mapping):
        raise SceneError(f"a scene must be a table, got {table!r}")
    return ZFold(**dict(table))


def load_scene(path: str | Path) -> ZFold:
    """The scene of the TOML file ``path`` (tables ``[geometry]``, ``[wall]``, ``[gas]``,
    ``[law]``, ``[loads]``, ``[start]``, or flat fields; every field optional)."""
    scene, run = read_scene(path)
    if run:
        raise SceneError(f"scene {str(path)!r}: a [run] table is for `tubefold deploy` (read_scene)")
    return scene


def read_scene(path: str | Path) -> tuple[ZFold, dict]:
    """The scene of the TOML file ``path`` and its ``[run]`` table (how to run it: for
    `tubefold deploy`, which checks it; empty if none)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"scene {str(p)!r}: cannot read: {exc.strerror}") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"scene {str(p)!r}: not valid TOML: {exc}") from None
    run = table.pop("run", {})
    if not isinstance(run, dict):
        raise SceneError(f"run: must be a table, got {run!r}")
    return scene_from_dict(table), run
