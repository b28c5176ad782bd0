"""Deploy a z-fold in MuJoCo: :func:`deploy` steps the model of :mod:`.mjcf` from the
folded start until every fold has deployed (or, damped, until the tube has settled),
and returns a :class:`MujocoDeployment` (``docs/theory.md §14``).

One MuJoCo step per loop turn (``mj_step``: the fold laws inside it, in the plugin or
the callback), and between steps what MuJoCo does not do:

* **the stops** (``stops = "impact"``): a step after which a fold is past
  |psi| = pi is taken again, cut at the instant the fold reaches its stop (the root of
  the cubic Hermite interpolant of psi over the full step), and the fold's relative
  rate is reversed by a Newton impact with the z-fold's restitution and MuJoCo's mass
  matrix, as the planar master does; MuJoCo's joint limits are off.  A fold that
  strikes its stop at every step (a restitution below 1 that has let it come to rest
  on it) is handed to its joint limit until it leaves;
* **the events of the folds**: the instant each fold first reaches psi = 0 (its
  deployment), the root of the same interpolant;
* **the book**: the energy (MuJoCo's kinetic and potential energy, the law's work
  from the plugin's state, the work of the constraints and the dampers from the
  ``power`` sensor, the impacts' loss), the base reaction (the ``base_force`` and
  ``base_torque`` sensors: the clamp's constraint on the tube), the contacts (each
  pair's sensor: when it first touched, how often, how deep).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ...criteria import SETTLE_T_MAX, SETTLE_TOL, Deployed, Settled
from ...joints import fold_law
from ...loads import FoldVolumes, fold_potential, pressure_source
from ...mechanics import Chain
from ...scene import HALF_PI, ZFold
from .mjcf import INTERFACES, LIMIT_TOLERANCE, hinge_at_edge, model_xml, segment_pairs

__all__ = ["deploy", "build_model", "MujocoDeployment", "MujocoError", "hermite_root", "default_fmu", "LAWS"]

#: Where the fold law is evaluated: the C plugin hosting the FMU, or the library's law in
#: a Python passive-force callback (the fallback, and the comparison).
LAWS = ("plugin", "callback")
#: The nudge [rad of psi] that puts a fold just beyond a breakpoint of its law after a cut step.
NUDGE = 2e-12
#: While contacts are on (within their margin) and the tube moves, MuJoCo's step is cut
#: into this many (a step in which one begins is taken again): the contacts' forces, and
#: their work, are resolved over their short duration ...
CONTACT_SUBSTEPS = 10
#: ... "moves": its kinetic energy above this fraction of the folds' start energy.
CONTACT_REST = 1e-9
#: A fold that strikes its stop this many times within CHATTER_STEPS steps rests on it.
CHATTER_IMPACTS, CHATTER_STEPS = 3, 10


class MujocoError(RuntimeError):
    """MuJoCo stopped the run (mju_error: the plugin's message names the fold and the FMU)."""


def hermite_root(p0: float, p1: float, m0: float, m1: float) -> float:
    """The root in [0, 1] of the cubic Hermite interpolant with values p0, p1 and slopes
    m0, m1 (per unit of the interval), p0 and p1 of opposite signs or p1 = 0, by
    bisection to the last bit."""
    def f(s):
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (p0 > 0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def default_fmu() -> Path:
    """TubeKinkNative.fmu of this tubefold (this machine's binary), built once into the
    user's cache (the plugin's default law)."""
    import hashlib

    import tubefold

    from .... import fmu_src
    from ....fmu_src.build import build_fmu
    from .build import cache_dir

    h = hashlib.sha256()
    root = Path(fmu_src.__file__).resolve().parent
    for f in sorted([*(root / "native").glob("*.[ch]"), *(root / "models" / "TubeKink").glob("*.[chp]*")]):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    folder = cache_dir() / f"TubeKinkNative-{tubefold.__version__}-{h.hexdigest()[:16]}"
    path = folder / "TubeKinkNative.fmu"
    if not path.is_file():
        build_fmu(folder, "TubeKink", kind="native", platforms=["x86_64-linux"])
    return path


def build_model(zfold: ZFold, timestep: float, *, law: str = "plugin", fmu: Optional[str | Path] = None,
                interface: str = "auto", events: str = "steps"):
    """(MjModel, MJCF text) of ``zfold`` (:func:`.mjcf.model_xml`): the plugin loaded
    first (``law == "plugin"``; ``fmu`` default :func:`default_fmu`)."""
    import mujoco

    if law not in LAWS:
        raise ValueError(f"law must be one of {', '.join(LAWS)}; got {law!r}")
    scaling = False
    if law == "plugin":
        from .build import load_plugin

        try:
            load_plugin()
        except RuntimeError as exc:  # no compiler, no zlib header
            raise RuntimeError(f"{exc}\n(without the plugin the library's law runs in a Python callback: "
                               "law = \"library\" in the run, or --law library)") from None
        fmu = fmu or default_fmu()
        scaling = zfold.has_gas and not fmu_has_input(fmu, "p")
    xml = model_xml(zfold, timestep, law=law, fmu=fmu, interface=interface, events=events,
                    pressure_scaling=scaling)
    return mujoco.MjModel.from_xml_string(xml), xml


def fmu_has_input(fmu: str | Path, name: str) -> bool:
    """Whether the FMU (an .fmu or an unpacked directory) declares a Real input ``name``."""
    import xml.etree.ElementTree as ET
    import zipfile

    path = Path(fmu)
    try:
        if path.is_dir():
            text = (path / "modelDescription.xml").read_bytes()
        else:
            with zipfile.ZipFile(path) as z:
                text = z.read("modelDescription.xml")
    except (OSError, KeyError, zipfile.BadZipFile):
        return False  # the plugin says what is wrong with it
    root = ET.fromstring(text)
    return any(v.get("name") == name and v.get("causality") == "input" and v.find("Real") is not None
               for v in root.iter("ScalarVariable"))


class _Callback:
    """The library's law in MuJoCo's Python callbacks (``law == "callback"``):
    the passive force ``-M(q/2)`` per fold (the joint dampers are MuJoCo's), and the
    ``power`` user sensor.  Installs and removes them (process-wide callbacks)."""

    def __init__(self, zfold: ZFold, model, levels: "_Levels") -> None:
        self.law = fold_law(zfold).moment
        self.nf = zfold.folds
        self.adr = int(model.sensor_adr[model.sensor("power").id])
        self.levels = levels
        self.pressure = [zfold.pressure] * zfold.folds  # each fold's [Pa], set by the runner with a gas

    def moment(self, phi: float, p: Optional[float] = None) -> float:
        """M [N m] at phi and the gauge pressure p [Pa] (None: the scene's), held at the
        stop |phi| = pi/2 within LIMIT_TOLERANCE beyond it (as the plugin's limit_tolerance)."""
        if abs(phi) > HALF_PI:
            if abs(phi) - HALF_PI > LIMIT_TOLERANCE:
                raise ValueError(f"phi = {phi!r} rad is beyond the stop pi/2 by more than {LIMIT_TOLERANCE} rad")
            phi = math.copysign(HALF_PI, phi)
        return self.law(phi, p)

    def passive(self, m, d) -> None:
        """-M(q/2) on each fold, q held inside the fold's levels (the law's branch of the
        step's start, as the plugin's events="steps": within a cut step the law is the
        smooth one of the side it started on)."""
        f, moment, lv, p = d.qfrc_passive, self.moment, self.levels, self.pressure
        levels, index, stop = lv.levels, lv.index, lv.stop
        for j, q in enumerate(d.qpos[:self.nf].tolist()):
            k = index[j]
            if q >= levels[k + 1] and not stop[k + 1]:
                q = levels[k + 1] - NUDGE
            elif q <= levels[k] and not stop[k]:
                q = levels[k] + NUDGE
            f[j] -= moment(0.5 * q, p[j])

    def sensor(self, m, d, stage) -> None:
        import mujoco

        if stage == mujoco.mjtStage.mjSTAGE_ACC:
            d.sensordata[self.adr] = float(np.dot(d.qfrc_constraint, d.qvel))
            d.sensordata[self.adr + 1] = float(np.dot(d.qfrc_damper, d.qvel))

    def __enter__(self):
        import mujoco

        mujoco.set_mjcb_passive(self.passive)
        mujoco.set_mjcb_sensor(self.sensor)
        return self

    def __exit__(self, *exc) -> None:
        import mujoco

        mujoco.set_mjcb_passive(None)
        mujoco.set_mjcb_sensor(None)


@dataclass
class MujocoDeployment:
    """The result of :func:`deploy`: times, the books, and the histories at every step.

    Histories (one row per MuJoCo step's start, and the last state): ``t`` [s], ``psi``
    and ``dpsi`` (folds), ``moments`` (each fold law's M [N m] at the point, the
    approach side at an event, as the planar record), ``tip_velocity`` (the free end's,
    world frame [m/s]), ``kinetic`` and ``potential`` (MuJoCo's energies [J]: gravity's
    is the potential), ``law_work`` (the folds' laws' work on the tube since the start
    [J], the plugin's state), ``constraint_work``, ``damping_work`` (the work of the
    constraints, i.e. contacts and limits, and of the dampers, <= 0 [J]),
    ``impact_loss`` (kinetic energy lost in the stops' impacts [J]), ``base_force``,
    ``base_torque`` (the clamp's reaction on the tube at the base's root, world frame
    [N], [N m]), ``ground_force`` (the ground's net force on the tube [N], zeros
    without a ground)."""

    zfold: ZFold
    step: float
    law_name: str
    t: np.ndarray
    psi: np.ndarray
    dpsi: np.ndarray
    moments: np.ndarray
    tip_velocity: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    law_work: np.ndarray
    constraint_work: np.ndarray
    damping_work: np.ndarray
    impact_loss: np.ndarray
    base_force: np.ndarray
    base_torque: np.ndarray
    ground_force: np.ndarray
    pressure: np.ndarray  # each fold's gauge pressure [Pa] at each record
    gas: Optional[dict]  # the gas's recorded quantities (tubefold.deploy.recorder.GAS_COLUMNS), None without
    deploy_time: float
    zero_times: np.ndarray
    settle_time: float
    settle_tol: float
    until: str
    steps: int
    event_steps: int
    impacts: int
    contacts: dict  # sensor name -> {"first_time_s", "episodes", "max_penetration_m"}
    wall_s: float
    xml: str = field(repr=False, default="")

    @property
    def phi(self) -> np.ndarray:
        return 0.5 * self.psi

    @property
    def final_phi(self) -> np.ndarray:
        return 0.5 * self.psi[-1]

    @property
    def settled(self) -> bool:
        return bool(np.isfinite(self.settle_time))

    def balance(self) -> np.ndarray:
        """The book's residual at each point [J]: kinetic and potential energy now minus
        at the start, minus the work of the laws, the constraints and the dampers, plus
        the impacts' loss; 0 but for the integrator's and the quadratures' errors."""
        e = self.kinetic + self.potential
        return e - e[0] - self.law_work - self.constraint_work - self.damping_work + self.impact_loss

    def energy(self) -> dict:
        """The energy book at the end [J] (every piece, the contacts' and limits' loss
        among them) and its residual relative to the laws' work, at the end
        (``rel_error``) and the largest over the run (``max_rel_error``)."""
        res = self.balance()
        scale = float(np.max(np.abs(self.law_work))) or 1.0
        return {
            "kinetic_J": float(self.kinetic[-1]),
            "gravity_J": float(self.potential[-1] - self.potential[0]),
            "law_work_J": float(self.law_work[-1]),
            "contact_J": 0.0 - float(self.constraint_work[-1]),
            "damping_J": 0.0 - float(self.damping_work[-1]),
            "dissipated_J": float(self.impact_loss[-1]),
            "residual_J": float(res[-1]),
            "rel_error": abs(float(res[-1])) / (abs(float(self.law_work[-1])) or 1.0),
            "max_rel_error": float(np.max(np.abs(res))) / scale,
        }

    def base_peaks(self) -> dict:
        """The largest |F| [N], |F_x|, |F_y| and |M| [N m] (the torque's z: about the
        hinges' normal) of the base reaction, as the planar engine reports them, and the
        largest |torque| in 3D."""
        F, T = self.base_force, self.base_torque
        return {"force": float(np.max(np.linalg.norm(F, axis=1))), "force_x": float(np.max(np.abs(F[:, 0]))),
                "force_y": float(np.max(np.abs(F[:, 1]))), "moment": float(np.max(np.abs(T[:, 2]))),
                "torque": float(np.max(np.linalg.norm(T, axis=1)))}

    def collapse(self) -> dict:
        """The base moment (the torque about z) against 2 M_w (:func:`tubefold.deploy.
        criteria.collapse`, as the planar engine reports it)."""
        from ...criteria import collapse

        mw = np.maximum(self.pressure[:, 0], 0.0) * (0.5 * math.pi * self.zfold.radius ** 3)
        return collapse(self.t, self.base_torque[:, 2], mw)

    def tip_speed(self, time: Optional[float] = None) -> float:
        """|velocity of the free end| [m/s] at the record nearest ``time`` (default the deployment)."""
        k = min(int(np.searchsorted(self.t, self.deploy_time if time is None else time)), self.t.size - 1)
        return float(np.linalg.norm(self.tip_velocity[k]))

    def histories(self) -> list[tuple[str, str, np.ndarray]]:
        """Every history as (name, unit, values per record), as the planar engine's
        (:meth:`tubefold.deploy.recorder.Deployment.histories`) where they are the same."""
        cols = [("t", "s", self.t)]
        for j in range(self.zfold.folds):
            cols += [(f"phi_{j + 1}", "rad", self.phi[:, j]), (f"dphi_{j + 1}", "rad/s", 0.5 * self.dpsi[:, j]),
                     (f"M_{j + 1}", "N m", self.moments[:, j]), (f"p_{j + 1}", "Pa", self.pressure[:, j])]
        F, T, G = self.base_force, self.base_torque, self.ground_force
        cols += [(f"base_F{a}", "N", F[:, i]) for i, a in enumerate("xyz")]
        cols += [(f"base_M{a}", "N m", T[:, i]) for i, a in enumerate("xyz")]
        cols += [(f"ground_F{a}", "N", G[:, i]) for i, a in enumerate("xyz")]
        cols += [("kinetic", "J", self.kinetic), ("gravity_energy", "J", self.potential - self.potential[0]),
                 ("law_work", "J", self.law_work), ("contact_work", "J", self.constraint_work),
                 ("damping_work", "J", self.damping_work), ("impact_loss", "J", self.impact_loss),
                 ("balance", "J", self.balance())]
        if self.gas is not None:
            from ...recorder import GAS_COLUMNS

            cols += [(f"gas_{k}", GAS_COLUMNS[k], v) for k, v in self.gas.items()]
        return cols

    def write_histories(self, path: str | Path, fmt: str = "parquet") -> Path:
        """Write :meth:`histories` to ``path`` (:func:`tubefold.deploy.recorder.write_columns`)."""
        from ...recorder import write_columns

        return write_columns(self.histories(), path, fmt)

    def crossing(self) -> Optional[dict]:
        """The first contact of two segments that are not neighbours after they had been
        apart (with contact on: they touch, and MuJoCo keeps them apart), as the planar
        engine's first crossing: {"time", "segments"}; None if none."""
        best = None
        for name, c in self.contacts.items():
            if name.startswith("contact_") and c["first_time_s"] is not None:
                if best is None or c["first_time_s"] < best[0]:
                    a, b = (int(x) for x in name.split("_")[1:])
                    best = (c["first_time_s"], [a, b])
        return None if best is None else {"time": best[0], "segments": best[1]}

    def contact_summary(self) -> dict:
        """The contacts: how many pairs came within the margin, how many episodes, the
        first time of each pair, the margin [m], the largest depth a contact reached into
        it (``margin - least distance``, <= margin: the capsules never overlapped) and the
        largest penetration of the capsules themselves (0 unless a contact went through)."""
        touched = {k: v for k, v in self.contacts.items() if v["episodes"] or v["least_distance_m"] is not None}
        z = self.zfold
        margin = z.contact_margin if z.contact_margin is not None else 0.1 * z.radius
        least = min((v["least_distance_m"] for v in touched.values() if v["least_distance_m"] is not None),
                    default=None)
        return {"pairs": sum(1 for v in touched.values() if v["episodes"]),
                "episodes": int(sum(v["episodes"] for v in touched.values())),
                "first_time": min((v["first_time_s"] for v in touched.values() if v["first_time_s"] is not None),
                                  default=None),
                "margin": margin, "max_depth": None if least is None else margin - least,
                "max_penetration": max((v["max_penetration_m"] for v in touched.values()), default=0.0),
                "by_pair": touched}

    def summary(self) -> dict:
        """The main numbers: the planar engine's keys (``tubefold.deploy.recorder.
        Deployment.summary``: deploy_time, settle_time, fold_times, energy_error,
        max_energy_error, energy, base_peaks, collapse, first_crossing, tip_speed, final_phi,
        until, steps, event_steps, impacts, wall_s, law, step) and the contacts' (``contacts``)."""
        e = self.energy()
        return {
            "engine": "mujoco",
            "deploy_time": float(self.deploy_time) if math.isfinite(self.deploy_time) else None,
            "settle_time": float(self.settle_time) if self.settled else None,
            "fold_times": [float(x) if math.isfinite(x) else None for x in self.zero_times],
            "energy_error": e["rel_error"],
            "max_energy_error": e["max_rel_error"],
            "energy": e,
            "base_peaks": self.base_peaks(),
            "collapse": self.collapse(),
            "first_crossing": self.crossing(),
            "tip_speed": self.tip_speed(),
            "contacts": self.contact_summary(),
            "final_phi": [float(x) for x in self.final_phi],
            "until": self.until,
            "steps": int(self.steps),
            "event_steps": int(self.event_steps),
            "impacts": int(self.impacts),
            "fmu_calls": None,  # inside MuJoCo's step: the plugin does not count them
            "wall_s": float(self.wall_s),
            "law": self.law_name,
            "step": float(self.step),
            **({"gas": self.gas_summary()} if self.gas is not None else {}),
        }

    def gas_summary(self) -> dict:
        """The gas's numbers, as the planar engine's summary has them."""
        from ...loads import straight_volume

        g = self.gas
        p = g["p_abs"] - self.zfold.ambient_pressure
        return {"mass_start": float(g["mass"][0]), "mass_supplied": float(g["supplied_mass"][-1]),
                "mass_end": float(g["mass"][-1]), "pressure_start": float(p[0]), "pressure_peak": float(np.max(p)),
                "pressure_end": float(p[-1]), "volume_start": float(g["volume"][0]),
                "volume_end": float(g["volume"][-1]), "straight_volume": straight_volume(self.zfold)}


class _Contacts:
    """Each contact sensor's record: the first time it matched (a contact within the
    margin) after not matching (a pair in contact at the start counts once it has
    parted), the episodes (matched after not matched), the least distance of the
    capsules' surfaces (< 0: they overlap, the contact went through its skin)."""

    def __init__(self, model, names: list[str]) -> None:
        self.names = names
        self.adr = np.array([int(model.sensor_adr[model.sensor(n).id]) for n in names], dtype=int)
        k = len(names)
        self.first = np.full(k, np.nan)
        self.episodes = np.zeros(k, dtype=int)
        self.least = np.full(k, np.inf)
        self.on: Optional[np.ndarray] = None

    def add(self, t: float, sensordata: np.ndarray) -> None:
        if not self.names:
            return
        found = sensordata[self.adr] > 0.0
        if self.on is None:  # the start: a pair already in contact is not a new episode
            self.on = found
            return
        if found.any() or self.on.any():
            new = found & ~self.on
            if new.any():
                self.episodes += new
                self.first[new & np.isnan(self.first)] = t
            self.least = np.minimum(self.least, np.where(found, sensordata[self.adr + 1], np.inf))
            self.on = found

    def result(self) -> dict:
        return {n: {"first_time_s": float(self.first[i]) if self.episodes[i] else None,
                    "episodes": int(self.episodes[i]),
                    "least_distance_m": float(self.least[i]) if math.isfinite(self.least[i]) else None,
                    "max_penetration_m": max(0.0, -float(self.least[i])) if math.isfinite(self.least[i]) else 0.0}
                for i, n in enumerate(self.names)}


class _Levels:
    """The event levels of psi, sorted: the law's breakpoints (2 b: the law or its slope
    jumps there; none unless located) and, with located impacts, the stops +-pi; and for
    each fold the pair of levels it lies between (a step that leaves it has crossed one)."""

    def __init__(self, breakpoints, stops: bool, psi0: list) -> None:
        levels = sorted({2.0 * b for b in breakpoints})
        self.levels = [-math.pi if stops else -math.inf] + levels + [math.pi if stops else math.inf]
        self.stop = [stops] + [False] * len(levels) + [stops]
        self.index = [self._find(x) for x in psi0]
        self.lower = [self.levels[k] for k in self.index]  # each fold's bracket, for the fast test
        self.upper = [self.levels[k + 1] for k in self.index]

    def _find(self, x: float) -> int:
        k = 0
        while k + 2 < len(self.levels) and x > self.levels[k + 1]:
            k += 1
        return k

    def crossing(self, j: int, x: float) -> Optional[int]:
        """The level fold j has crossed to reach x (its index), or None."""
        k = self.index[j]
        if x > self.levels[k + 1]:
            return k + 1
        if x < self.levels[k]:
            return k
        return None

    def passed(self, j: int, level: int, upward: bool) -> None:
        """Fold j is now beyond the law's ``level``."""
        k = self.index[j] = level if upward else level - 1
        self.lower[j], self.upper[j] = self.levels[k], self.levels[k + 1]

    def inside(self, x: list) -> bool:
        """Whether every fold is strictly inside its bracket (no level crossed)."""
        for q, a, b in zip(x, self.lower, self.upper):
            if not a < q < b:
                return False
        return True


def _impact(model, data, j: int, restitution: float) -> float:
    """Fold j's Newton impact at its stop: its relative rate reversed (times the
    restitution) by an impulse on that joint, through MuJoCo's mass matrix at the
    current configuration; the kinetic energy lost [J]."""
    import mujoco

    nv = model.nv
    mujoco.mj_fwdPosition(model, data)
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(model, data, M)
    v = data.qvel.copy()
    unit = np.zeros(nv)
    unit[j] = 1.0
    col = np.linalg.solve(M, unit)
    v1 = v - (1.0 + restitution) * v[j] / col[j] * col
    data.qvel[:] = v1
    return 0.5 * float(v @ M @ v - v1 @ M @ v1)


def _moved(data) -> None:
    """After the state was set or changed between steps (a rewind, a nudge, an impact):
    MuJoCo's flags of what it computed lazily (the energies, the post-constraint forces
    of the force sensors, the subtree velocities) are cleared, so that the next step's
    sensors are of the new state (MuJoCo 4.1's mj_setState leaves them)."""
    data.flg_energypos = 0
    data.flg_energyvel = 0
    data.flg_rnepost = 0
    data.flg_subtreevel = 0


def _check_until(until: Optional[str], damped: bool) -> str:
    if until is None:
        return "settled" if damped else "deployed"
    if until not in ("deployed", "settled"):
        raise ValueError(f"until must be 'deployed' or 'settled', got {until!r}")
    if until == "settled" and not damped:
        raise ValueError("until='settled' needs damping > 0: the undamped tube never settles")
    return until


def _planar(zfold: ZFold) -> bool:
    """Whether the MuJoCo model is the planar master's chain (its settled test applies):
    hinges on the axis, parallel, nothing normal to the plane, no ground."""
    return (not hinge_at_edge(zfold) and not any(zfold.fold_tilts) and zfold.gravity_normal == 0.0
            and zfold.ground == "none")


def deploy(zfold: ZFold, step: float = 1e-4, *, law: str = "plugin", fmu: Optional[str | Path] = None,
           interface: str = "auto", until: Optional[str] = None, t_max: Optional[float] = None,
           settle_tol: float = SETTLE_TOL, progress: Optional[Callable[[float, float], None]] = None,
           progress_every: int = 2000) -> MujocoDeployment:
    """Deploy the scene ``zfold`` in MuJoCo from the folded start until every fold has
    reached phi = 0 (``until="deployed"``, the default undamped) or the tube has settled
    (``"settled"``, the default damped: deployed, and then, for the planar master's
    chain, at its static equilibrium as the planar engine tests it; otherwise with the
    kinetic energy below the band's energy ``V(settle_tol)`` for a whole
    ``time_scale()``).  MuJoCo's step: the scene's ``timestep``, else ``step`` [s].
    ``law``: "plugin" (``fmu``, default TubeKinkNative.fmu, through ``interface``) or
    "callback" (the library's law in Python).  ``t_max`` [s]: a run not deployed by then
    raises RuntimeError; one deployed but not settled stops there (default 20 time
    scales to deploy, 60 to settle).  A MuJoCo error (the plugin's: a bad FMU, a status,
    a NaN) propagates as ``mujoco.FatalError``."""
    import mujoco

    h = zfold.timestep if zfold.timestep is not None else step
    if isinstance(h, bool) or not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0.0):
        raise ValueError(f"step (MuJoCo's timestep) must be a finite number > 0 s, got {step!r}")
    h = float(h)
    damped = zfold.damping_coefficient > 0.0
    until = _check_until(until, damped)
    tol = float(settle_tol)
    if not (math.isfinite(tol) and 0.0 < tol < zfold.phi0):
        raise ValueError(f"settle_tol = {settle_tol!r} rad must be > 0 and below phi0 = {zfold.phi0!r}")
    located = zfold.events == "located"
    model, xml = build_model(zfold, h, law=law, fmu=fmu, interface=interface,
                             events="steps" if located else "stages")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    nf = zfold.folds
    t_max = t_max if t_max is not None else (SETTLE_T_MAX if until == "settled" else 20.0) * zfold.time_scale()
    impacts_on = zfold.stops == "impact"
    if impacts_on:
        model.jnt_limited[:nf] = 0
    levels = _Levels(fold_law(zfold).breakpoints if located else (), impacts_on, data.qpos[:nf].tolist())
    e_rest = zfold.stop_restitution
    gas = zfold.has_gas
    volumes = FoldVolumes(zfold, None)
    pressure = pressure_source(zfold, volumes)
    p_now = pressure.start(volumes.of((0.5 * data.qpos[:nf]).tolist())[0] if gas else None,
                           (0.5 * data.qpos[:nf]).tolist())
    p_prev, h_prev = list(p_now), None
    rows_p, rows_gas = [list(p_now)], []
    if gas:
        rows_gas.append(pressure.row(pressure.state))

    planar = _planar(zfold)
    settling = Settled(zfold, Chain.of(zfold), tol) if until == "settled" and planar else None
    band = float(fold_potential(zfold, tol))
    e_scale = float(np.sum(fold_potential(zfold, zfold.initial_phi())))  # the law's energy of the fold
    window = zfold.time_scale()

    def sens(name: str) -> int:
        return int(model.sensor_adr[model.sensor(name).id])

    a_kin, a_pot, a_pow, a_force, a_torque, a_tip = (sens(n) for n in ("kinetic", "potential", "power",
                                                                      "base_force", "base_torque", "tip_velocity"))
    contact, ground = zfold.contact != "none", zfold.ground == "plane"
    names = [f"contact_{a}_{b}" for a, b in segment_pairs(zfold.segments)] if contact else []
    if contact and ground:
        names += [f"ground_{k}" for k in range(2, zfold.segments + 1)]
    a_ground = sens("ground_force") if contact and ground else None
    contacts = _Contacts(model, names)
    plugin = law == "plugin"
    work_adr, moment_adr, pressure_adr = [], [], []
    if plugin:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, f"fold{j + 1}") for j in range(nf)]
        work_adr = [int(model.plugin_stateadr[i]) + 1 for i in ids]
        moment_adr = [a + 2 for a in work_adr]  # the plugin's state: p, work, angle, moment
        pressure_adr = [a - 1 for a in work_adr]

    start_sign = np.sign(data.qpos[:nf]).tolist()
    deployed = Deployed(nf)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    rows_t, rows_q, rows_v, rows_m, rows_e, rows_w = [], [], [], [], [], []
    impacts, impact_loss, event_steps = 0, 0.0, 0
    recent: list[list[int]] = [[] for _ in range(nf)]  # the steps of each fold's recent impacts
    resting = [False] * nf
    law_work_cb = 0.0  # the callback's law work (the plugin keeps its own)
    settle_time, calm_since = math.nan, math.nan
    steps = 0

    # the sensors recorded each step, in the order of the rows' columns (see the end)
    ground_cols = list(range(a_ground, a_ground + 3)) if a_ground is not None else []
    picked = np.array([a_kin, a_pot, a_pow, a_pow + 1, *range(a_force, a_force + 3),
                       *range(a_torque, a_torque + 3), *range(a_tip, a_tip + 3), *ground_cols], dtype=int)
    sd_v, ps_v = data.sensordata, data.plugin_state  # views of MuJoCo's buffers (they do not move)

    def fold_slice(adr: list) -> slice:  # the plugin's states lie 4 apart, fold after fold
        return slice(adr[0], adr[-1] + 1, 4) if adr and adr == list(range(adr[0], adr[-1] + 1, 4)) else None

    work_s, moment_s = fold_slice(work_adr), fold_slice(moment_adr)
    if plugin and (work_s is None or moment_s is None):  # pragma: no cover - the MJCF's instances are in order
        raise RuntimeError("the fold plugins' states are not in the folds' order")

    def record(t: float, q: list, v: list, w_law: float, sd) -> None:
        rows_t.append(t)
        rows_q.append(q)
        rows_v.append(v)
        rows_e.append(sd[picked].tolist())
        rows_w.append((w_law, impact_loss))
        if contacts.names:
            contacts.add(t, sd)

    callback = _Callback(zfold, model, levels) if not plugin else None
    wall0 = time.perf_counter()
    fatal = mujoco.FatalError
    try:
        if callback:
            callback.__enter__()
            moment = callback.moment
            rows_m.append([moment(0.5 * x, p) for x, p in zip(data.qpos[:nf].tolist(), p_now)])
            callback.pressure = list(p_now)
        else:
            for a, x in zip(pressure_adr, p_now):
                data.plugin_state[a] = x
            mujoco.mj_forward(model, data)  # the plugin's M at the start
            rows_m.append(ps_v[moment_s].tolist())
        fine = False  # in contact: MuJoCo's step divided into CONTACT_SUBSTEPS
        qpos_v, qvel_v, opt = data.qpos, data.qvel, model.opt
        while True:
            hs = h / CONTACT_SUBSTEPS if fine else h
            if opt.timestep != hs:
                opt.timestep = hs
            t0 = data.time
            ncon0 = data.ncon
            q0 = qpos_v.tolist()
            v0 = qvel_v.tolist()
            w_law = float(ps_v[work_s].sum()) if plugin else law_work_cb
            if gas:  # the pressure over the step: the gas's, extrapolated to the step's middle
                k = 0.5 * hs / h_prev if h_prev else 0.0
                p_hold = [a + k * (a - b) for a, b in zip(p_now, p_prev)]
                if plugin:
                    for a, x in zip(pressure_adr, p_hold):
                        data.plugin_state[a] = x
                else:
                    callback.pressure = p_hold
            mujoco.mj_getState(model, data, state, spec)
            mujoco.mj_step(model, data)
            if contact and not fine and data.ncon > ncon0:  # a contact began within the step: again, finer
                mujoco.mj_setState(model, data, state, spec)
                _moved(data)
                fine = True
                continue
            record(t0, q0, v0, w_law, data.sensordata)  # the sensors of the step's start (mj_step's mj_forward)
            steps += 1
            q1 = qpos_v.tolist()
            hits = [] if levels.inside(q1) else [(j, k) for j in range(nf) if not resting[j]
                                                 for k in (levels.crossing(j, q1[j]),) if k is not None]
            if hits:  # the step again, cut where the first crossing happens
                v1 = data.qvel[:nf].tolist()
                s, j, k = min((hermite_root(q0[i] - levels.levels[r], q1[i] - levels.levels[r], hs * v0[i],
                                            hs * v1[i]), i, r) for i, r in hits)
                level, upward = levels.levels[k], q1[j] > levels.levels[k]
                mujoco.mj_setState(model, data, state, spec)
                _moved(data)
                model.opt.timestep = max(s, 1e-9) * hs
                try:
                    mujoco.mj_step(model, data)
                finally:
                    model.opt.timestep = hs
                event_steps += 1
                if plugin:
                    m_end = ps_v[moment_s].tolist()
                if levels.stop[k]:
                    data.qpos[j] = level
                    impact_loss += _impact(model, data, j, e_rest)
                    impacts += 1
                    recent[j] = [i for i in recent[j] if steps - i < CHATTER_STEPS] + [steps]
                    if len(recent[j]) >= CHATTER_IMPACTS:  # at rest on its stop: MuJoCo's limit holds it
                        resting[j] = True
                        model.jnt_limited[j] = 1
                else:  # just beyond the breakpoint: the next step starts on the branch there
                    data.qpos[j] = level + (NUDGE if upward else -NUDGE)
                    levels.passed(j, k, upward)
                _moved(data)
                q1 = data.qpos[:nf].tolist()
                q_end = q1[:]
                if not levels.stop[k]:
                    q_end[j] = level - (NUDGE if upward else -NUDGE)  # the approach side, for the work
            else:
                q_end = q1
                if plugin:
                    m_end = ps_v[moment_s].tolist()
            if not plugin:  # the law's work over the step, by the trapezoidal rule
                m0 = [moment(0.5 * x, p) for x, p in zip(q0, callback.pressure)]
                m_end = [moment(0.5 * x, p) for x, p in zip(q_end, callback.pressure)]
                law_work_cb -= sum(0.5 * (a + b) * (x - y) for a, b, x, y in zip(m0, m_end, q_end, q0))
            rows_m.append(m_end)  # M at the step's end, the approach side at an event (as the planar record)
            for i in range(nf):
                if resting[i] and abs(q1[i]) < math.pi - 0.01:
                    resting[i] = False
                    model.jnt_limited[i] = 0
                    recent[i] = []
            if gas:  # the gas over the step, the folds' volumes from the angles at its ends
                phi1 = [0.5 * x for x in q1]
                p_prev, p_now, h_prev = p_now, pressure.advance(t0, data.time - t0, volumes.of(phi1)[0], phi1), \
                    data.time - t0
                rows_gas.append(pressure.row(pressure.state))
            rows_p.append(list(p_now))
            # finer while contacts are on and the tube moves (at rest on them: the full step)
            fine = contact and data.ncon > 0 and float(data.sensordata[a_kin]) > CONTACT_REST * e_scale
            t1 = data.time
            if not deployed.done:
                dt = t1 - t0
                for i in range(nf):
                    if math.isnan(deployed.zero_times[i]) and (q1[i] == 0.0
                                                               or math.copysign(1.0, q1[i]) != start_sign[i]):
                        root = hermite_root(q0[i], q1[i], dt * v0[i], dt * float(data.qvel[i]))
                        deployed.update(t0 + dt * root, [i])
            if deployed.done and until == "deployed":
                break
            if until == "settled":
                if settling is not None:
                    if deployed.done and settling.settled(q1, lambda: _kinetic(model, data), p_now if gas else None):
                        settle_time = t1
                        break
                else:  # at rest: the kinetic energy (at t0) below the band's for a time scale
                    if float(data.sensordata[a_kin]) > band:
                        calm_since = math.nan
                    elif math.isnan(calm_since):
                        calm_since = t0
                    elif t0 - calm_since >= window:
                        settle_time = calm_since
                        break
            if t1 > t_max:
                if not deployed.done and until == "deployed":
                    late = [i + 1 for i, x in enumerate(deployed.zero_times) if math.isnan(x)]
                    raise RuntimeError(f"MuJoCo: not deployed by t = {t_max!r} s: folds {late} have not reached "
                                       f"phi = 0 (phi = {[0.5 * x for x in q1]})")
                break
            if progress is not None and steps % progress_every == 0:
                progress(min(t1 / t_max, 1.0), t1)
        model.opt.timestep = h
        mujoco.mj_forward(model, data)  # the last state's sensors
        w_law = float(ps_v[work_s].sum()) if plugin else law_work_cb
        record(data.time, data.qpos[:nf].tolist(), data.qvel[:nf].tolist(), w_law, data.sensordata)
    except fatal as exc:
        raise MujocoError(f"at t = {data.time!r} s: {exc}") from None
    finally:
        if callback:
            callback.__exit__()
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, data.time)
    t = np.array(rows_t)
    e = np.array(rows_e)
    w = np.array(rows_w)
    ground_f = e[:, 13:16] if a_ground is not None else np.zeros((t.size, 3))
    dt = np.diff(t)

    def work(power: np.ndarray) -> np.ndarray:  # the trapezoidal rule over the steps' starts
        return np.concatenate([[0.0], np.cumsum(0.5 * dt * (power[1:] + power[:-1]))])

    label = (f"{Path(fmu or default_fmu()).name} in the MuJoCo plugin ({interface})" if plugin
             else "the library law in a MuJoCo callback")
    return MujocoDeployment(
        zfold=zfold, step=h, law_name=label, t=t, psi=np.array(rows_q), dpsi=np.array(rows_v),
        moments=np.array(rows_m), tip_velocity=e[:, 10:13], kinetic=e[:, 0],
        potential=e[:, 1], law_work=w[:, 0], constraint_work=work(e[:, 2]), damping_work=work(e[:, 3]),
        impact_loss=w[:, 1], base_force=e[:, 4:7], base_torque=e[:, 7:10], ground_force=ground_f,
        pressure=np.array(rows_p), gas=({k: np.array([r[k] for r in rows_gas]) for k in rows_gas[0]} if gas else None),
        deploy_time=deployed.deploy_time, zero_times=np.array(deployed.zero_times), settle_time=settle_time,
        settle_tol=tol, until=until, steps=steps, event_steps=event_steps, impacts=impacts,
        contacts=contacts.result(), wall_s=wall, xml=xml)


def _kinetic(model, data) -> float:
    """MuJoCo's kinetic energy at the data's state [J]."""
    import mujoco

    mujoco.mj_fwdPosition(model, data)
    mujoco.mj_fwdVelocity(model, data)
    mujoco.mj_energyVel(model, data)
    return float(data.energy[1])
