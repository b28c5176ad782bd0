"""Deploy a z-fold in MuJoCo: :func:`deploy` steps the model of :mod:`.mjcf` from the
folded start until every fold has deployed (or, damped, until the tube has settled),
and returns a :class:`MujocoDeployment` (``docs/theory.md §14``).  The steps, and what
the runner does between them that MuJoCo does not (the stops, the law's breakpoints, the
gas's events, contact substeps, the book), are :mod:`.runner`'s: quiet stretches in one
rollout, the steps near an event one at a time.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ...criteria import SETTLE_T_MAX, SETTLE_TOL, collapse
from ...recorder import Results, fold_columns, gas_columns
from ...scene import ZFold
from .mjcf import hinge_at_edge, model_xml
from .runner import Runner, hermite_root

__all__ = ["deploy", "build_model", "MujocoDeployment", "MujocoError", "hermite_root", "default_fmu", "LAWS"]

#: Where the fold law is evaluated: the C plugin hosting the FMU, or the library's law in
#: a Python passive-force callback (the fallback, and the comparison).
LAWS = ("plugin", "callback")


class MujocoError(RuntimeError):
    """MuJoCo stopped the run (mju_error: the plugin's message names the fold and the FMU)."""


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


@dataclass
class MujocoDeployment(Results):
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
    quiet_steps: int  # of the steps, those taken on the quiet path (in rollouts)
    gas_events: int  # steps cut at the supply table's times and the choke's sign changes
    contacts: dict  # sensor name -> {"first_time_s", "episodes", "max_penetration_m"}
    wall_s: float
    xml: str = field(repr=False, default="")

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
        return collapse(self.t, self.base_torque[:, 2], self.wrinkling_moment())

    def tip_speed(self, time: Optional[float] = None) -> float:
        """|velocity of the free end| [m/s] at the record nearest ``time`` (default the deployment)."""
        return float(np.linalg.norm(self.tip_velocity[self.record_at(time)]))

    def histories(self) -> list[tuple[str, str, np.ndarray]]:
        """Every history as (name, unit, values per record), as the planar engine's
        (:meth:`tubefold.deploy.recorder.Deployment.histories`) where they are the same."""
        cols = fold_columns(self.t, self.phi, self.dpsi, self.moments, self.pressure)
        F, T, G = self.base_force, self.base_torque, self.ground_force
        cols += [(f"base_F{a}", "N", F[:, i]) for i, a in enumerate("xyz")]
        cols += [(f"base_M{a}", "N m", T[:, i]) for i, a in enumerate("xyz")]
        cols += [(f"ground_F{a}", "N", G[:, i]) for i, a in enumerate("xyz")]
        cols += [("kinetic", "J", self.kinetic), ("gravity_energy", "J", self.potential - self.potential[0]),
                 ("law_work", "J", self.law_work), ("contact_work", "J", self.constraint_work),
                 ("damping_work", "J", self.damping_work), ("impact_loss", "J", self.impact_loss),
                 ("balance", "J", self.balance())]
        return cols + gas_columns(self.gas)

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
        until, steps, event_steps, impacts, wall_s, law, step), the contacts' (``contacts``),
        the steps taken in rollouts (``quiet_steps``) and, with a gas, its events' cuts."""
        e = self.energy()
        return {"engine": "mujoco", **self.summary_core(e, e, None),
                "contacts": self.contact_summary(), "quiet_steps": int(self.quiet_steps),
                **({"gas_events": int(self.gas_events), "gas": self.gas_summary()} if self.gas is not None else {})}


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
           progress_every: int = 2000, quiet: bool = True) -> MujocoDeployment:
    """Deploy the scene ``zfold`` in MuJoCo from the folded start until every fold has
    reached phi = 0 (``until="deployed"``, the default undamped) or the tube has settled
    (``"settled"``, the default damped: deployed, and then, for the planar master's
    chain, at its static equilibrium as the planar engine tests it; otherwise with the
    kinetic energy below the band's energy ``V(settle_tol)`` for a whole
    ``time_scale()``).  MuJoCo's step: the scene's ``timestep``, else ``step`` [s].
    ``law``: "plugin" (``fmu``, default TubeKinkNative.fmu, through ``interface``) or
    "callback" (the library's law in Python).  ``t_max`` [s]: a run not deployed by then
    raises RuntimeError; one deployed but not settled stops there (default 20 time
    scales to deploy, 60 to settle).  ``quiet``: the steps where no event and no contact
    can come in one rollout (the same steps; False: every step on the careful path, for
    comparison).  A MuJoCo error (the plugin's: a bad FMU, a status, a NaN) is raised as
    :class:`MujocoError`."""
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
    t_max = t_max if t_max is not None else (SETTLE_T_MAX if until == "settled" else 20.0) * zfold.time_scale()
    runner = Runner(zfold, model, data, law=law, h=h, until=until, t_max=t_max, settle_tol=tol, located=located,
                    planar=_planar(zfold), quiet=quiet, progress=progress, progress_every=progress_every)
    wall0 = time.perf_counter()
    try:
        runner.run()
    except mujoco.FatalError as exc:
        raise MujocoError(f"at t = {data.time!r} s: {exc}") from None
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, data.time)
    rec = runner.histories()
    t, e, w = rec["t"], rec["e"], rec["w"]
    ground_f = e[:, 13:16] if runner.has_ground_force else np.zeros((t.size, 3))
    dt = np.diff(t)

    def work(power: np.ndarray) -> np.ndarray:  # the trapezoidal rule over the steps' starts
        return np.concatenate([[0.0], np.cumsum(0.5 * dt * (power[1:] + power[:-1]))])

    label = (f"{Path(fmu or default_fmu()).name} in the MuJoCo plugin ({interface})" if law == "plugin"
             else "the library law in a MuJoCo callback")
    deployed = runner.deployed
    return MujocoDeployment(
        zfold=zfold, step=h, law_name=label, t=t, psi=rec["q"], dpsi=rec["v"],
        moments=rec["m"], tip_velocity=e[:, 10:13], kinetic=e[:, 0],
        potential=e[:, 1], law_work=w[:, 0], constraint_work=work(e[:, 2]), damping_work=work(e[:, 3]),
        impact_loss=w[:, 1], base_force=e[:, 4:7], base_torque=e[:, 7:10], ground_force=ground_f,
        pressure=rec["p"], gas=rec["gas"], deploy_time=deployed.deploy_time, zero_times=np.array(deployed.zero_times),
        settle_time=runner.settle_time, settle_tol=tol, until=until, steps=runner.steps,
        event_steps=runner.event_steps, impacts=runner.impacts, quiet_steps=runner.quiet_steps,
        gas_events=runner.gas_events, contacts=runner.contacts.result(), wall_s=wall, xml=xml)
