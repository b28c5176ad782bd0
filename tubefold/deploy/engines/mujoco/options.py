"""The MuJoCo engine's fields (a scene's ``[mujoco]`` group): what MuJoCo adds to the
z-fold, with their defaults and checks (``docs/theory.md §14``).

:class:`MujocoOptions` holds them; :meth:`MujocoOptions.from_mapping` reads them from a
TOML table (unknown keys and bad values raise ValueError naming the key).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional

from ....validation import check_nonnegative, check_positive

__all__ = ["MujocoOptions", "INTEGRATORS", "HINGES", "INTERFACES", "STOPS", "LAWS"]

#: MuJoCo's integrators, by their MJCF names.
INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
#: Where a fold's hinge sits: on the tube's axis (as the planar master), or on the edge
#: of the tube the fold closes on, so that a folded stack has its layers 2 R0 apart.
HINGES = ("auto", "axis", "edge")
#: How the plugin drives the FMU: model exchange where offered, or the one named.
INTERFACES = ("auto", "model-exchange", "co-simulation")
#: A fold's stop: a Newton impact located between MuJoCo's steps, or MuJoCo's joint limit.
STOPS = ("impact", "limit")
#: Where the fold law is evaluated: the C plugin hosting the FMU, or the library's law in
#: a Python passive-force callback (the fallback, and the comparison).
LAWS = ("plugin", "callback")


def _vector(name: str, value: object) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}") from None
    if len(v) != 3 or not all(math.isfinite(x) for x in v) or isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return v  # type: ignore[return-value]


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return value


def _choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")
    return value  # type: ignore[return-value]


@dataclass(frozen=True)
class MujocoOptions:
    """The MuJoCo engine's fields (SI units).

    * ``timestep`` [s] and ``integrator`` (:data:`INTEGRATORS`): MuJoCo's fixed step.
    * ``contact``: contact between segments that are not neighbours, and with the
      ground (neighbours never touch but at their fold's stop, a joint limit).
    * ``hinge`` (:data:`HINGES`): "axis" puts a fold's hinge on the tube's axis (the
      planar master's kinematics), "edge" on the edge the fold closes on, R0 off the
      axis, so that the folded stack's layers lie 2 R0 apart (capsules of radius R0
      that touch); "auto": "edge" with contact, "axis" without.
    * ``fold_axes``: each fold's hinge axis in its parent segment's frame (the segment
      along x), perpendicular to the segment; fewer than the folds leave the rest at
      (0, 0, 1), the planar z-fold.
    * ``gravity`` [m/s^2]: the gravity vector (the base segment lies along +x).
    * ``ground``: a plane with normal ``ground_normal`` at ``ground_distance`` [m] from
      the base's root (default R0: the tube touches it); ``friction``: the Coulomb
      coefficient of every contact.
    * ``contact_time`` [s]: the contacts' time constant (MuJoCo's solref, critically
      damped); ``contact_margin`` [m]: where contacts start (default R0 / 10).
    * ``stops`` (:data:`STOPS`): a fold's stop (psi = +-pi, the segments flat on each
      other) as the planar master has it, a Newton impact with the z-fold's
      ``stop_restitution`` at the located instant (the step is cut there; MuJoCo's
      limits are off), or ("limit") MuJoCo's joint limit, a stiff spring-damper.
    * ``stop_duration`` [s]: the joint limit's contact half-period (its stiffness; its
      damping gives the restitution); default ``2 pi timestep``.  The MJCF always has
      the limit, so that the model stands on its own in MuJoCo's viewer.
    * ``law`` (:data:`LAWS`): the plugin, or the library's law in a Python callback.
    * ``interface`` (:data:`INTERFACES`) and ``fmu``: the FMU the plugin hosts (default:
      TubeKinkNative.fmu, built once into the user's cache).
    """

    timestep: float = 1e-5
    integrator: str = "RK4"
    contact: bool = True
    hinge: str = "auto"
    fold_axes: tuple = ()
    gravity: tuple = (0.0, 0.0, 0.0)
    ground: bool = False
    ground_normal: tuple = (0.0, 0.0, 1.0)
    ground_distance: Optional[float] = None
    friction: float = 1.0
    contact_time: float = 1e-3
    contact_margin: Optional[float] = None
    stops: str = "impact"
    stop_duration: Optional[float] = None
    law: str = "plugin"
    interface: str = "auto"
    fmu: Optional[str] = None

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("timestep", check_positive("timestep", self.timestep))
        _choice("integrator", self.integrator, INTEGRATORS)
        _flag("contact", self.contact)
        _flag("ground", self.ground)
        _choice("hinge", self.hinge, HINGES)
        _choice("interface", self.interface, INTERFACES)
        _choice("stops", self.stops, STOPS)
        _choice("law", self.law, LAWS)
        axes = []
        for j, axis in enumerate(self.fold_axes):
            v = _vector(f"fold_axes[{j}]", axis)
            norm = math.sqrt(sum(x * x for x in v))
            if norm == 0.0:
                raise ValueError(f"fold_axes[{j}] = {axis!r} is the zero vector")
            v = tuple(x / norm for x in v)
            if abs(v[0]) > 1e-9:
                raise ValueError(f"fold_axes[{j}] = {axis!r} is not perpendicular to the segment (x): a fold is a "
                                 "kink across the tube")
            axes.append((0.0, v[1], v[2]))
        set_("fold_axes", tuple(axes))
        set_("gravity", _vector("gravity", self.gravity))
        normal = _vector("ground_normal", self.ground_normal)
        n = math.sqrt(sum(x * x for x in normal))
        if n == 0.0:
            raise ValueError("ground_normal is the zero vector")
        set_("ground_normal", tuple(x / n for x in normal))
        if self.ground_distance is not None:
            set_("ground_distance", check_nonnegative("ground_distance", self.ground_distance))
        set_("friction", check_nonnegative("friction", self.friction))
        set_("contact_time", check_positive("contact_time", self.contact_time))
        if self.contact_margin is not None:
            set_("contact_margin", check_nonnegative("contact_margin", self.contact_margin))
        if self.stop_duration is not None:
            set_("stop_duration", check_positive("stop_duration", self.stop_duration))
        if self.fmu is not None:
            if not isinstance(self.fmu, (str, Path)):
                raise ValueError(f"fmu must be a path, got {self.fmu!r}")
            set_("fmu", str(self.fmu))

    @classmethod
    def from_mapping(cls, table: Mapping[str, object]) -> "MujocoOptions":
        """The options of a TOML table; ValueError for an unknown key or a bad value."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ValueError(f"[mujoco]: unknown field{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} "
                             f"(known: {', '.join(sorted(known))})")
        values = dict(table)
        if "fold_axes" in values:
            values["fold_axes"] = tuple(tuple(a) for a in values["fold_axes"])  # type: ignore[union-attr]
        return cls(**values)  # type: ignore[arg-type]

    def replace(self, **changes) -> "MujocoOptions":
        """A copy with ``changes`` (checked as the constructor does)."""
        return dataclasses.replace(self, **changes)

    def hinge_at_edge(self) -> bool:
        """Whether the hinges sit on the tube's edge (``hinge``, "auto" resolved)."""
        return self.hinge == "edge" or (self.hinge == "auto" and self.contact)

    def fold_axis(self, j: int) -> tuple[float, float, float]:
        """The unit hinge axis of fold j (0-based) in its parent segment's frame."""
        return self.fold_axes[j] if j < len(self.fold_axes) else (0.0, 0.0, 1.0)

    def stop_time(self) -> float:
        """The stop's contact half-period [s] (``stop_duration``, default 2 pi timestep)."""
        return self.stop_duration if self.stop_duration is not None else 2.0 * math.pi * self.timestep
