"""One case of a design study: a z-fold deployment with given parameters, run and
reduced to one row of numbers.  The only module of the sweep that touches the
deployment API (the model, the master, the FMU loader); :mod:`tubefold.deploy.spec`,
:mod:`tubefold.deploy.sweep` and :mod:`tubefold.deploy.store` know cases and rows only.

Parameters of a case (:data:`PARAMETERS`): the fields of :class:`ZFold` (SI units,
angles in rad), ``perturbation`` among them, the per-fold offsets d_j [rad] of the start
angle: fold j starts at ``+-(phi0 + d_j)`` with the z-fold's alternating signs (a
shorter list perturbs the first folds; an empty one none).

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
* ``tip_speed`` [m/s]: the speed of the free end at the deployment time;
* ``max_fold_rate`` [rad/s]: ``max_t,j |dpsi_j/dt|``, psi_j = 2 phi_j the relative
  rotation of fold j's two segments;
* ``stop_impacts``: impacts on the stops |phi| = pi/2; ``fold_stop_impacts``: of each
  fold (the communication points where |psi_j| = pi: the master ends a step at each
  impact; null if these do not add up to ``stop_impacts``);
* ``energy_error``: ``|T + D - W_p| / W_p`` at the end (kinetic energy plus the work
  dissipated against the pressure's work), :meth:`Deployment.energy`;
* ``steps`` (communication steps), ``wall_s`` (wall time of the case, law set-up
  included), ``worker`` ("host:pid" of the process that ran it).

FMU laws: the FMU is opened (read and extracted) once per process and kept
(:func:`open_fmu`); a Dask worker does it when it joins, see
:class:`tubefold.deploy.sweep.FMUPlugin`.
"""
from __future__ import annotations

import atexit
import dataclasses
import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from ..kink.law import PARTITIONS
from .fmu import FMU
from .master import run
from .model import ZFold

__all__ = [
    "PARAMETERS",
    "LAWS",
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
]

#: The varied and fixed parameters of a case: name -> (kind, default); kind "int",
#: "float", "str" (one of :data:`PARTITIONS`) or "floats" (the perturbation list).
PARAMETERS: dict[str, tuple[str, Any]] = {
    f.name: ("int" if f.name == "segments" else "str" if f.name == "partition"
             else "floats" if f.name == "perturbation" else "float", f.default)
    for f in dataclasses.fields(ZFold)}
#: Partitions a case may name.
PARTITION_NAMES = tuple(PARTITIONS)
#: Joint laws: the library's table, or one of the two FMUs (one instance per fold).
LAWS = ("library", "TubeKink.fmu", "TubeKinkNative.fmu")

#: The columns of a row, in order: (name, kind), kind "str", "int", "float", "floats" or "ints";
#: null marks what does not apply (error of a case that ran, settle_time of a run that
#: stopped at the deployment, until and t_max left to the master) or was not measured.
COLUMNS: list[tuple[str, str]] = [
    ("case_id", "str"), ("index", "int"),
    *[(name, kind) for name, (kind, _) in PARAMETERS.items()],
    ("law", "str"), ("step", "float"), ("until", "str"), ("t_max", "float"),
    ("status", "str"), ("error", "str"),
    ("deploy_time", "float"), ("settle_time", "float"), ("fold_deploy_times", "floats"),
    ("peak_root_moment", "float"), ("tip_speed", "float"), ("max_fold_rate", "float"),
    ("stop_impacts", "int"), ("fold_stop_impacts", "ints"), ("energy_error", "float"), ("steps", "int"),
    ("wall_s", "float"), ("worker", "str"),
]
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

    def identity(self) -> dict:
        """The settings that enter a case's id (the FMU's path does not)."""
        return {"law": self.law, "step": self.step, "until": self.until, "t_max": self.t_max}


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
    """The law choice of :func:`tubefold.deploy.master.run` for the settings."""
    if settings.law == "library":
        return "library"
    if settings.fmu is None or settings.fmu_digest is None:
        raise ValueError(f"law {settings.law!r} needs the FMU's path and digest in the run settings")
    return open_fmu(settings.fmu, settings.fmu_digest)


# --------------------------------------------------------------------------- the case
def _tip_speed(zfold: ZFold, psi: np.ndarray, dpsi: np.ndarray) -> float:
    """|d/dt of the free end| [m/s]: the end is sum_k L_seg (cos theta_k, sin theta_k)
    over the segments (theta_0 = 0: the clamped one, theta_k = psi_1 + ... + psi_k), so
    its velocity is L_seg sum_k dtheta_k/dt (-sin theta_k, cos theta_k)."""
    theta = np.cumsum(psi)
    w = np.cumsum(dpsi)
    return zfold.segment_length * float(abs(np.sum(w * np.exp(1j * theta))))


def _measure(zfold: ZFold, dep) -> dict:
    """The row's measured quantities from a finished deployment."""
    k = min(int(np.searchsorted(dep.t, dep.deploy_time)), dep.t.size - 1)
    root = np.abs(dep.moments[:, 0] + zfold.damping_coefficient * dep.dpsi[:, 0])
    at_stop = np.sum(np.abs(dep.psi) >= math.pi * (1.0 - 1e-12), axis=0)  # psi = 2 phi = +-pi
    return {
        "deploy_time": float(dep.deploy_time),
        "settle_time": float(dep.settle_time) if dep.settled else None,
        "fold_deploy_times": [float(x) for x in dep.zero_times],
        "peak_root_moment": float(np.max(root)),
        "tip_speed": _tip_speed(zfold, dep.psi[k], dep.dpsi[k]),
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
                 **settings.identity(), "status": "ok", "error": None, **dict.fromkeys(MEASURED),
                 "wall_s": None, "worker": None}
    row["perturbation"] = [float(x) for x in case.params["perturbation"]]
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

