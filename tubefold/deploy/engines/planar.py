"""The planar master of the z-fold: :func:`deploy` wires the scene's chain
(:mod:`~tubefold.deploy.mechanics`), its loads (:mod:`~tubefold.deploy.loads`), the
folds' laws (:mod:`~tubefold.deploy.joints`), the stepper
(:mod:`~tubefold.deploy.stepper`), the stop criteria (:mod:`~tubefold.deploy.criteria`)
and the recorder (:mod:`~tubefold.deploy.recorder`), and runs from rest until every fold
has deployed (or, damped, until the chain has settled); :func:`run` does it for one case
from a law choice.  ``docs/theory.md §10``, §13.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable, Optional, Union

import numpy as np

from ..criteria import SETTLE_T_MAX, SETTLE_TOL, Deployed, Settled
from ..fmu import FMU
from ..joints import FMUJoints, FoldJoints, LibraryJoints, MEJoints
from ..loads import FoldVolumes, pressure_source
from ..mechanics import Chain
from ..recorder import Deployment, Recorder
from ..scene import ZFold
from ..stepper import Stepper

__all__ = ["deploy", "run", "joints_for", "LawChoice", "INTERFACES"]


def _check_until(until: Optional[str], c_damp: float) -> str:
    if until is None:
        return "settled" if c_damp > 0.0 else "deployed"
    if until not in ("deployed", "settled"):
        raise ValueError(f"until must be 'deployed' or 'settled', got {until!r}")
    if until == "settled" and c_damp == 0.0:
        raise ValueError("until='settled' needs damping > 0: the undamped chain never settles")
    return until


def _progress(zfold: ZFold, settling: Optional[Settled], deployed: Deployed, psi: list, T: float,
              p: Optional[list]) -> float:
    """The fraction of the run done: the folds' approach to phi = 0 (deployed ones count 1);
    damped, half for that and half for the energy's fall to the band (T: kinetic energy [J])."""
    folds = [1.0 if not math.isnan(tz) else 1.0 - min(abs(0.5 * x) / zfold.phi0, 1.0)
             for tz, x in zip(deployed.zero_times, psi)]
    frac = sum(folds) / len(folds)
    if settling:
        frac = 0.5 * frac + 0.5 * (settling.fall(T, psi, p) if deployed.done else 0.0)
    return frac


def deploy(zfold: ZFold, law: FoldJoints, step: float, *, events: bool = True,
           t_max: Optional[float] = None, progress: Optional[Callable[[float, float], None]] = None,
           progress_every: int = 500, iterations: int = 4, until: Optional[str] = None,
           settle_tol: float = SETTLE_TOL, gas=None) -> Deployment:
    """Deploy the z-fold from rest at ``zfold.initial_phi()`` until every fold has reached
    phi = 0 (``until="deployed"``, the default when undamped) or, with damping, until the
    chain has also settled at its static equilibrium (``until="settled"``, the default
    when damped; ``settle_tol`` [rad]: the band of phi).  ``law``: the folds' laws;
    ``step``: the communication step h [s].  ``events=False``: the law's breakpoints are
    not located (the stops and phi = 0 always are).  ``t_max`` [s]: a run that has not
    deployed by then raises RuntimeError; one that has deployed but not settled stops
    there with ``settle_time`` nan (default 20 ``time_scale()`` to deploy, ``SETTLE_T_MAX``
    of them to settle).  ``iterations``: the fixed-point iterations for the velocities
    each step.  ``progress(fraction, t)`` is called every ``progress_every`` steps.
    ``gas``: the scene's gas from TubeGas.fmu (an :class:`FMU` or an .fmu path; the one
    control volume, ``gas_model = "single"``) instead of the library's."""
    try:
        h = float(step)
    except (TypeError, ValueError):
        h = math.nan
    if not (math.isfinite(h) and h > 0.0) or isinstance(step, bool):
        raise ValueError(f"step (the communication step) must be a finite number > 0 s, got {step!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be an integer >= 1, got {iterations!r}")
    chain = Chain.of(zfold)
    c_damp = zfold.damping_coefficient
    until = _check_until(until, c_damp)
    tol = float(settle_tol)
    if not (math.isfinite(tol) and 0.0 < tol < zfold.phi0):
        raise ValueError(f"settle_tol = {settle_tol!r} rad must be > 0 and below phi0 = {zfold.phi0!r}")
    settling = Settled(zfold, chain, tol) if until == "settled" else None
    if t_max is None:
        t_max = (SETTLE_T_MAX if settling else 20.0) * zfold.time_scale()
    volumes = FoldVolumes(zfold, law)
    pressure = pressure_source(zfold, volumes, gas)
    try:
        return _run(zfold, law, h, chain, c_damp, pressure, volumes, events, iterations, settling, until, tol,
                    t_max, progress, progress_every)
    finally:
        if hasattr(pressure, "close"):
            pressure.close()


def _run(zfold, law, h, chain, c_damp, pressure, volumes, events, iterations, settling, until, tol, t_max,
         progress, progress_every) -> Deployment:
    """The master's loop of :func:`deploy` (its arguments checked)."""
    gas = pressure.needs_volumes
    phi0 = zfold.initial_phi()
    stepper = Stepper(chain, law, pressure, volumes, phi0, step=h, c_damp=c_damp, gravity=zfold.gravity,
                      restitution=zfold.stop_restitution, events=events, iterations=iterations)
    deployed = Deployed(zfold.folds)
    rec = Recorder(stepper, gas)
    kinetic = stepper.kernel.kinetic_energy
    settle_time = math.nan
    wall0 = time.perf_counter()
    step, add = stepper.step, rec.add
    while deployed.undeployed or (settling and math.isnan(settle_time)):
        if stepper.t > t_max:
            if deployed.done:
                break  # deployed, not settled by t_max: settle_time stays nan
            late = [j + 1 for j, x in enumerate(deployed.zero_times) if math.isnan(x)]
            raise RuntimeError(f"not deployed by t = {t_max!r} s: folds {late} have not reached phi = 0 "
                               f"(phi = {np.multiply(stepper.psi, 0.5)})")
        step()
        if stepper.zero_hits:
            deployed.update(stepper.t, stepper.zero_hits)
        add(stepper)
        if settling and not deployed.undeployed and math.isnan(settle_time):
            if settling.settled(stepper.psi, kinetic, stepper.p if gas else None):
                settle_time = stepper.t
        if progress is not None and stepper.steps % progress_every == 0:
            progress(_progress(zfold, settling, deployed, stepper.psi, kinetic(), stepper.p if gas else None),
                     stepper.t)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, stepper.t)
    return Deployment(zfold=zfold, law_name=law.name, step=h, events=events, record=rec.arrays(),
                      event_rows=rec.events, deploy_time=deployed.deploy_time, settle_time=settle_time,
                      settle_tol=tol, until=until, zero_times=deployed.zero_times, steps=stepper.steps,
                      event_steps=stepper.event_steps, impacts=stepper.impacts, fmu_calls=int(law.calls),
                      wall_s=wall)


#: A law choice for :func:`run`: "library", an open :class:`FMU`, the path of an .fmu,
#: or a factory ``ZFold -> FoldJoints``.
LawChoice = Union[str, Path, FMU, Callable[[ZFold], FoldJoints]]
#: The FMI interfaces an FMU law may be driven through.
INTERFACES = ("co-simulation", "model-exchange")


def joints_for(zfold: ZFold, law: LawChoice, interface: str = "co-simulation") -> FoldJoints:
    """The fold joints of ``zfold`` for a law choice (see :data:`LawChoice`); an FMU (FMI
    2.0 or 3.0) is driven through ``interface`` ("co-simulation": :class:`FMUJoints`,
    "model-exchange": :class:`MEJoints`).  A path opens the FMU for these joints only
    (closed with them); pass an :class:`FMU` to extract it once for many runs."""
    if interface not in INTERFACES:
        raise ValueError(f"interface must be one of {', '.join(INTERFACES)}; got {interface!r}")
    kind = FMUJoints if interface == "co-simulation" else MEJoints
    if isinstance(law, FMU):
        return kind(zfold, law)
    if isinstance(law, str) and law == "library":
        return LibraryJoints(zfold)
    if isinstance(law, (str, Path)):
        if Path(law).suffix != ".fmu":
            raise ValueError(f"law must be 'library', an .fmu path, an FMU or a factory; got {law!r}")
        return kind(zfold, FMU(law), owns_fmu=True)
    if callable(law):
        return law(zfold)
    raise ValueError(f"law must be 'library', an .fmu path, an FMU or a factory; got {law!r}")


def run(zfold: ZFold, law: LawChoice = "library", step: float = 1e-4, *, until: Optional[str] = None,
        interface: str = "co-simulation", **kw) -> Deployment:
    """One deployment case: ``zfold`` with the law ``law`` ("library": the library's
    table; an :class:`FMU` or .fmu path: one instance per fold, driven through
    ``interface``, "co-simulation" or "model-exchange"; or a factory ``ZFold ->
    FoldJoints``), communication step ``step`` [s], run until ``until`` ("deployed" or
    "settled"; default: settled when damped); the other keywords go to :func:`deploy`
    (``gas``: TubeGas.fmu for the gas).  The joints are closed afterwards."""
    with joints_for(zfold, law, interface) as joints:
        return deploy(zfold, joints, step, until=until, **kw)
