"""One case of a design study: a z-fold deployment with given parameters, run and
reduced to one row of numbers.  The only module of the sweep that touches the
deployment API (the model, the master, the FMU loader); :mod:`tubefold.deploy.spec`,
:mod:`tubefold.deploy.sweep` and :mod:`tubefold.deploy.store` know cases and rows only.

Parameters of a case (:data:`PARAMETERS`): the fields of the scene
(:data:`tubefold.deploy.scene.FIELDS`, SI units, angles in rad), flat, ``perturbation``
among them, the per-fold offsets d_j [rad] of the start angle: fold j starts at
``+-(phi0 + d_j)`` with the z-fold's alternating signs (a shorter list perturbs the
first folds; an empty one none).  :func:`check_parameter` checks one value as the
scene does; :func:`identity` is what a case id hashes
(:func:`tubefold.deploy.scene.case_identity`: the first schema's twelve fields always,
a later field only where it differs from its default, so that the stored studies keep
their ids).

A row (:data:`COLUMNS`): the case id and index, every parameter, the run settings,
``status`` ("ok" or "failed") and ``error``, and the measured quantities:

* ``deploy_time`` [s]: the instant the last fold first reaches phi = 0;
  ``fold_deploy_times`` [s]: that instant for each fold;
* ``settle_time`` [s]: the first instant the chain is settled (damped runs; null when
  the run stopped at the deployment; a run asked to settle that has not by ``t_max``
  is "failed" with its other numbers kept);
* ``peak_root_moment`` [N m]: the largest moment the root fold (fold 1, between the
  clamped segment and the next) carries, ``max_t |M(phi_1) + c dpsi_1/dt|``, law plus
  damper, over the communication points;
* ``peak_base_force`` [N], ``peak_base_moment`` [N m]: the largest |F| and |M| of the
  clamp's reaction (:meth:`Deployment.base`);
* ``collapse_time`` [s], ``collapse_ratio``: the first instant the base moment exceeds
  Comer-Levy's 2 M_w(p(t)) (null: never) and the largest ratio |M_base| / 2 M_w;
* ``crossing_time`` [s], ``crossing_segments``: the first crossing of two segments that
  are not neighbours (capsules of radius R0) and the pair (null: none);
* ``gas_mass_start``, ``gas_mass_supplied``, ``gas_mass_end`` [kg], ``pressure_peak``
  [Pa, gauge] (null without a gas model);
* ``tip_speed`` [m/s]: the speed of the free end at the deployment time;
* ``max_fold_rate`` [rad/s]: ``max_t,j |dpsi_j/dt|``, psi_j = 2 phi_j the relative
  rotation of fold j's two segments;
* ``stop_impacts``: impacts on the stops |phi| = pi/2; ``fold_stop_impacts``: of each
  fold (the communication points where |psi_j| = pi: the master ends a step at each
  impact; null if these do not add up to ``stop_impacts``);
* ``energy_error``: the energy book's balance at the end, ``|T + D + L + dU_g - W_p -
  W_ramp| / W_p`` (:meth:`Deployment.energy`);
* ``steps`` (communication steps), ``wall_s`` (wall time of the case, law set-up
  included), ``worker`` ("host:pid" of the process that ran it).

FMU laws: the FMU is opened (read and extracted) once per process and kept
(:func:`open_fmu`); a Dask worker does it when it joins, see
:class:`tubefold.deploy.sweep.FMUPlugin`.
"""
from __future__ import annotations

import atexit
import json
import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from ..kink.law import PARTITIONS
from .engines.planar import run
from .fmu import FMU
from .scene import CONTACTS, EVENTS, FIELDS, GROUNDS, HINGES, INTEGRATORS, STOPS, SceneError, ZFold, case_identity

__all__ = [
    "PARAMETERS",
    "LAWS",
    "ENGINES",
    "COLUMNS",
    "RunSettings",
    "Case",
    "MEASURED",
    "PARTITION_NAMES",
    "build_model",
    "run_case",
    "run_cases",
    "failed_row",
    "opened_fmus",
    "open_fmu",
    "check_parameter",
    "identity",
    "UNITS",
]

#: The varied and fixed parameters of a case: name -> (kind, default); kind "int",
#: "float", "str", "floats" (a list of numbers), "pairs" (a list of [t, value]) or
#: "optional-float" (a number or null); the scene's fields (tubefold.deploy.scene.FIELDS).
PARAMETERS: dict[str, tuple[str, Any]] = {f.name: (f.kind, f.default) for f in FIELDS}
#: The choices of each "str" parameter.
CHOICES: dict[str, tuple] = {"partition": tuple(PARTITIONS), "gas_model": ("constant", "single", "segments"),
                             "species": ("nitrogen", "air"), "thermal": ("isothermal", "adiabatic"),
                             "supply": ("mass-flow", "orifice"), "integrator": INTEGRATORS, "contact": CONTACTS,
                             "hinge": HINGES, "ground": GROUNDS, "stops": STOPS, "events": EVENTS}
_COLUMN_KIND = {"int": "int", "float": "float", "str": "str", "floats": "floats", "pairs": "str",
                "optional-float": "float"}


def check_parameter(name: str, value: Any) -> Any:
    """``value`` of the parameter ``name`` in its canonical type, checked as the scene
    checks it alone (ValueError naming it otherwise; the checks that join fields, such
    as a segment too short for the kink, are the case's own)."""
    f = next((f for f in FIELDS if f.name == name), None)
    if f is None:
        raise SceneError(f"{name}: unknown parameter (known: {', '.join(PARAMETERS)})")
    v = f.check(name, value)
    return [list(x) for x in v] if f.kind == "pairs" else list(v) if f.kind == "floats" else v


def identity(params: dict) -> dict:
    """What a case id hashes of ``params`` (:func:`tubefold.deploy.scene.case_identity`)."""
    return case_identity(params)


#: The engines a study may run its cases in.
ENGINES = ("planar", "mujoco")
#: Partitions a case may name.
PARTITION_NAMES = tuple(PARTITIONS)
#: Joint laws: the library's table, or one of the two FMUs (one instance per fold).
LAWS = ("library", "TubeKink.fmu", "TubeKinkNative.fmu")

#: The columns of a row, in order: (name, kind), kind "str", "int", "float", "floats" or "ints";
#: null marks what does not apply (error of a case that ran, settle_time of a run that
#: stopped at the deployment, until and t_max left to the master) or was not measured.
COLUMNS: list[tuple[str, str]] = [
    ("case_id", "str"), ("index", "int"),
    *[(name, _COLUMN_KIND[kind]) for name, (kind, _) in PARAMETERS.items()],
    ("law", "str"), ("engine", "str"), ("step", "float"), ("until", "str"), ("t_max", "float"),
    ("status", "str"), ("error", "str"),
    ("deploy_time", "float"), ("settle_time", "float"), ("fold_deploy_times", "floats"),
    ("peak_root_moment", "float"), ("peak_base_force", "float"), ("peak_base_moment", "float"),
    ("collapse_time", "float"), ("collapse_ratio", "float"), ("crossing_time", "float"),
    ("crossing_segments", "ints"), ("gas_mass_start", "float"), ("gas_mass_supplied", "float"),
    ("gas_mass_end", "float"), ("pressure_peak", "float"), ("tip_speed", "float"), ("max_fold_rate", "float"),
    ("stop_impacts", "int"), ("fold_stop_impacts", "ints"), ("energy_error", "float"), ("steps", "int"),
    ("wall_s", "float"), ("worker", "str"),
]
#: The unit of each parameter and measured column: SI, "1" for a dimensionless number or
#: a count, "" for a name (the parameters' from tubefold.deploy.scene.FIELDS).
UNITS: dict[str, str] = {
    **{f.name: (f.unit or ("" if f.kind == "str" else "1")) for f in FIELDS},
    "deploy_time": "s", "settle_time": "s", "fold_deploy_times": "s", "peak_root_moment": "N m",
    "peak_base_force": "N", "peak_base_moment": "N m", "collapse_time": "s", "collapse_ratio": "1",
    "crossing_time": "s", "crossing_segments": "1", "gas_mass_start": "kg", "gas_mass_supplied": "kg",
    "gas_mass_end": "kg", "pressure_peak": "Pa", "tip_speed": "m/s", "max_fold_rate": "rad/s",
    "stop_impacts": "1", "fold_stop_impacts": "1", "energy_error": "1", "steps": "1",
}
#: The measured columns, null in a row of a case that failed before its run finished.
MEASURED = [name for name, _ in COLUMNS[COLUMNS.index(("deploy_time", "float")):COLUMNS.index(("wall_s", "float"))]]


@dataclass(frozen=True)
class RunSettings:
    """How every case of a study runs: ``law`` (one of :data:`LAWS`), the communication
    step ``step`` [s], ``until`` ("deployed", "settled" or None: settled when damped),
    ``t_max`` [s] (None: the master's default), and for the FMU laws the FMU's path
    ``fmu`` and the SHA-256 ``fmu_digest`` of its bytes (its key in :func:`open_fmu`)."""

    law: str = "library"
    step: float = 1e-4
    until: Optional[str] = None
    t_max: Optional[float] = None
    fmu: Optional[str] = None
    fmu_digest: Optional[str] = None
    engine: str = "planar"

    def identity(self) -> dict:
        """The settings that enter a case's id (the FMU's path does not; the engine where
        it is not the planar one, so that the planar studies keep their ids)."""
        out = {"law": self.law, "step": self.step, "until": self.until, "t_max": self.t_max}
        if self.engine != "planar":
            out["engine"] = self.engine
        return out


@dataclass(frozen=True)
class Case:
    """One case: its id (derived from the parameters and settings, see
    :func:`tubefold.deploy.spec.case_id`), its position ``index`` in the study and its
    parameters (every name of :data:`PARAMETERS`)."""

    case_id: str
    index: int
    params: dict


# ------------------------------------------------------------------------ the FMU laws
_FMUS: dict[str, FMU] = {}


def open_fmu(path: str | Path, digest: str, unzipdir: Optional[str | Path] = None) -> FMU:
    """The FMU with SHA-256 ``digest``, read and extracted once per process (from
    ``path`` the first time, into ``unzipdir`` or a temporary directory) and kept open
    until the process exits."""
    fmu = _FMUS.get(digest)
    if fmu is None:
        fmu = _FMUS[digest] = FMU(path, unzipdir=unzipdir)
    return fmu


def opened_fmus() -> tuple[str, ...]:
    """The digests of the FMUs this process has opened (and keeps open)."""
    return tuple(_FMUS)


@atexit.register
def _close_fmus() -> None:
    for fmu in _FMUS.values():
        fmu.close()
    _FMUS.clear()


def _law(settings: RunSettings):
    """The law choice of :func:`tubefold.deploy.engines.planar.run` for the settings."""
    if settings.law == "library":
        return "library"
    if settings.fmu is None or settings.fmu_digest is None:
        raise ValueError(f"law {settings.law!r} needs the FMU's path and digest in the run settings")
    return open_fmu(settings.fmu, settings.fmu_digest)


def _mujoco_run(zfold: ZFold, settings: RunSettings, kw: dict):
    """The case in MuJoCo (:func:`tubefold.deploy.engines.mujoco.deploy`): "library" in a
    Python callback, TubeKinkNative.fmu in the plugin (the spec's file where this process
    sees it, else the worker's own build)."""
    from .engines import mujoco as engine

    if settings.law == "library":
        return engine.deploy(zfold, settings.step, law="callback", **kw)
    fmu = settings.fmu if settings.fmu is not None and Path(settings.fmu).is_file() else None
    return engine.deploy(zfold, settings.step, law="plugin", fmu=fmu, **kw)


# --------------------------------------------------------------------------- the case
def _measure(zfold: ZFold, dep) -> dict:
    """The row's measured quantities from a finished deployment."""
    root = np.abs(dep.moments[:, 0] + zfold.damping_coefficient * dep.dpsi[:, 0])
    at_stop = np.sum(np.abs(dep.psi) >= math.pi * (1.0 - 1e-12), axis=0)  # psi = 2 phi = +-pi
    peaks, collapse, crossing = dep.base_peaks(), dep.collapse(), dep.crossing()
    gas = dep.summary()["gas"] if dep.gas is not None else {}
    return {
        "deploy_time": float(dep.deploy_time),
        "settle_time": float(dep.settle_time) if dep.settled else None,
        "fold_deploy_times": [float(x) for x in dep.zero_times],
        "peak_root_moment": float(np.max(root)),
        "peak_base_force": peaks["force"],
        "peak_base_moment": peaks["moment"],
        "collapse_time": collapse["first_time"],
        "collapse_ratio": collapse["max_ratio"],
        "crossing_time": None if crossing is None else crossing["time"],
        "crossing_segments": None if crossing is None else crossing["segments"],
        "gas_mass_start": gas.get("mass_start"),
        "gas_mass_supplied": gas.get("mass_supplied"),
        "gas_mass_end": gas.get("mass_end"),
        "pressure_peak": gas.get("pressure_peak"),
        "tip_speed": dep.tip_speed(),
        "max_fold_rate": float(np.max(np.abs(dep.dpsi))),
        "stop_impacts": int(dep.impacts),
        "fold_stop_impacts": [int(k) for k in at_stop] if int(np.sum(at_stop)) == dep.impacts else None,
        "energy_error": float(dep.energy()["rel_error"]),
        "steps": int(dep.steps),
    }


def build_model(params: dict) -> ZFold:
    """The model of a case's parameters (every name of :data:`PARAMETERS`, or some of
    them: the others take their defaults); ValueError, naming the parameter, for values
    the model refuses.  The spec checks every case with it before anything runs."""
    kw = dict(params)
    if "perturbation" in kw:
        kw["perturbation"] = tuple(kw["perturbation"])
    return ZFold(**kw)


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _row(case: Case, settings: RunSettings) -> dict:
    """A row with the case's parameters and settings, status "ok" and nothing measured."""
    row: dict = {"case_id": case.case_id, "index": case.index, **case.params,
                 **settings.identity(), "engine": settings.engine, "status": "ok", "error": None,
                 **dict.fromkeys(MEASURED), "wall_s": None, "worker": None}
    for f in FIELDS:
        if f.name in row and f.kind == "floats":
            row[f.name] = [float(x) for x in row[f.name]]
        elif f.name in row and f.kind == "pairs":
            row[f.name] = json.dumps([[float(a), float(b)] for a, b in row[f.name]])
    return row


def failed_row(case: Case, settings: RunSettings, error: str) -> dict:
    """The row of a case that did not run to its end (``error``: why), nothing measured."""
    return {**_row(case, settings), "status": "failed", "error": error}


def run_case(case: Case, settings: RunSettings) -> dict:
    """Run one case and return its row (every name of :data:`COLUMNS`).  Any exception
    of the case (a tube too short for the law, a run that does not deploy by t_max, an
    FMU that refuses a step) makes a row with status "failed" and the error, never an
    exception here."""
    row = _row(case, settings)
    t0 = time.perf_counter()
    try:
        zfold = build_model(case.params)
        kw = {"until": settings.until}
        if settings.t_max is not None:
            kw["t_max"] = settings.t_max
        if settings.engine == "mujoco":
            dep = _mujoco_run(zfold, settings, kw)
        else:
            dep = run(zfold, _law(settings), settings.step, **kw)
        row.update(_measure(zfold, dep))
        if dep.until == "settled" and not dep.settled:
            row["status"] = "failed"
            row["error"] = f"not settled by t = {float(dep.t[-1])!r} s (deployed at {dep.deploy_time!r} s)"
    except Exception as exc:  # the case failed: a row with its error
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - t0
    row["worker"] = _worker_name()
    return row


def run_cases(cases: Sequence[Case], settings: RunSettings) -> list[dict]:
    """:func:`run_case` for each case in turn (one task of a sweep)."""
    return [run_case(c, settings) for c in cases]

