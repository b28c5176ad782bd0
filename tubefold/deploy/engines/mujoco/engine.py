"""Deploy a z-fold in MuJoCo: :func:`deploy` steps the model of :mod:`.mjcf` from the
folded start until every fold has deployed (or, damped, until the tube has settled),
and returns a :class:`MujocoDeployment` (``docs/theory.md §14``).

One MuJoCo step per loop turn (``mj_step``: the fold laws inside it, in the plugin or
the callback), and between steps what MuJoCo does not do:

* **the stops** (``options.stops == "impact"``): a step after which a fold is past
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

from ...joints import fold_law
from ...model import HALF_PI, ZFold
from ...results import fold_potential
from .mjcf import LIMIT_TOLERANCE, model_xml, segment_pairs
from .options import MujocoOptions

__all__ = ["deploy", "build_model", "MujocoDeployment", "hermite_root", "default_fmu", "SETTLE_TOL"]

#: Settled (damped runs): every |phi| within this [rad] (the planar master's band).
SETTLE_TOL = 0.01
#: The nudge [rad of psi] that puts a fold just beyond a breakpoint of its law after a cut step.
NUDGE = 2e-12
#: A fold that strikes its stop this many times within CHATTER_STEPS steps rests on it.
CHATTER_IMPACTS, CHATTER_STEPS = 3, 10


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
    """TubeKinkNative.fmu of this tubefold, built once into the user's cache (the
    plugin's default law)."""
    import hashlib

    import tubefold

    from ....fmu_src import build_native
    from .build import cache_dir

    h = hashlib.sha256()
    for name in sorted(build_native.HEADERS + build_native.C_SOURCES):
        if name != build_native.GENERATED:
            h.update(name.encode() + b"\0" + (build_native.NATIVE / name).read_bytes())
    folder = cache_dir() / f"TubeKinkNative-{tubefold.__version__}-{h.hexdigest()[:16]}"
    path = folder / build_native.FMU_NAME
    if not path.is_file():
        build_native.build_native_fmu(folder, win64=False)
    return path


def build_model(zfold: ZFold, options: MujocoOptions, fmu: Optional[str | Path] = None):
    """(MjModel, MJCF text) of ``zfold``: the plugin loaded first (``options.law ==
    "plugin"``; ``fmu`` default :func:`default_fmu`)."""
    import mujoco

    if options.law == "plugin":
        from .build import load_plugin

        load_plugin()
        fmu = fmu or options.fmu or default_fmu()
    xml = model_xml(zfold, options, fmu, events="steps")
    return mujoco.MjModel.from_xml_string(xml), xml


class _Callback:
    """The library's law in MuJoCo's Python callbacks (``options.law == "callback"``):
    the passive force ``-M(q/2)`` per fold (the joint dampers are MuJoCo's), and the
    ``power`` user sensor.  Installs and removes them (process-wide callbacks)."""

    def __init__(self, zfold: ZFold, model) -> None:
        self.law = fold_law(zfold).moment
        self.nf = zfold.folds
        self.adr = int(model.sensor_adr[model.sensor("power").id])

    def moment(self, phi: float) -> float:
        """M [N m] at phi, held at the stop |phi| = pi/2 within LIMIT_TOLERANCE beyond it (as
        the plugin's limit_tolerance)."""
        if abs(phi) > HALF_PI:
            if abs(phi) - HALF_PI > LIMIT_TOLERANCE:
                raise ValueError(f"phi = {phi!r} rad is beyond the stop pi/2 by more than {LIMIT_TOLERANCE} rad")
            phi = math.copysign(HALF_PI, phi)
        return self.law(phi)

    def passive(self, m, d) -> None:
        f, moment = d.qfrc_passive, self.moment
        for j, q in enumerate(d.qpos.tolist()):
            f[j] -= moment(0.5 * q)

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
    and ``dpsi`` (folds), ``kinetic`` and ``potential`` (MuJoCo's energies [J]),
    ``law_work`` (the folds' laws' work on the tube since the start [J]),
    ``constraint_work``, ``damping_work`` (the work of the constraints, i.e. contacts
    and limits, and of the dampers, <= 0 [J]), ``impact_loss`` (kinetic energy lost in
    the stops' impacts [J]), ``base_force``, ``base_torque`` (the clamp's reaction on
    the tube, world frame [N], [N m])."""

    zfold: ZFold
    options: MujocoOptions
    t: np.ndarray
    psi: np.ndarray
    dpsi: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    law_work: np.ndarray
    constraint_work: np.ndarray
    damping_work: np.ndarray
    impact_loss: np.ndarray
    base_force: np.ndarray
    base_torque: np.ndarray
    deploy_time: float
    zero_times: np.ndarray
    settle_time: float
    settle_tol: float
    until: str
    steps: int
    event_steps: int
    impacts: int
    contacts: dict  # pair name -> {"first_time_s", "episodes", "max_penetration_m"}
    wall_s: float
    xml: str = field(repr=False, default="")

    @property
    def settled(self) -> bool:
        return bool(np.isfinite(self.settle_time))

    def energy_balance(self) -> np.ndarray:
        """The book's residual at each point [J]: kinetic + potential energy now, minus
        at the start, minus the work of the laws, the constraints and the dampers, plus
        the impacts' loss; 0 but for the integrator's and the quadratures' errors."""
        e = self.kinetic + self.potential
        return e - e[0] - self.law_work - self.constraint_work - self.damping_work + self.impact_loss

    def energy(self) -> dict:
        """The energy book at the end [J], and its residual relative to the laws' work."""
        residual = self.energy_balance()
        scale = max(float(np.max(np.abs(self.law_work))), 1e-300)
        return {
            "kinetic_J": float(self.kinetic[-1]),
            "potential_J": float(self.potential[-1] - self.potential[0]),
            "law_work_J": float(self.law_work[-1]),
            "contact_J": float(-self.constraint_work[-1]),
            "damping_J": float(-self.damping_work[-1]),
            "impact_J": float(self.impact_loss[-1]),
            "rel_error": float(abs(residual[-1]) / scale),
            "max_rel_error": float(np.max(np.abs(residual)) / scale),
        }

    def summary(self) -> dict:
        """The main numbers, with the planar engine's keys, and the contacts' and the
        base reaction's."""
        e = self.energy()
        force = np.linalg.norm(self.base_force, axis=1)
        torque = np.linalg.norm(self.base_torque, axis=1)
        touched = {k: v for k, v in self.contacts.items() if v["episodes"]}
        return {
            "engine": "mujoco",
            "deploy_time_s": float(self.deploy_time),
            "fold_times_s": [float(x) for x in self.zero_times],
            "settle_time_s": float(self.settle_time) if self.settled else None,
            "energy_rel_error": e["max_rel_error"],
            "energy_J": e,
            "final_phi": [float(x) for x in 0.5 * self.psi[-1]],
            "steps": int(self.steps),
            "impacts": int(self.impacts),
            "base_force_peak_N": float(np.max(force)),
            "base_torque_peak_Nm": float(np.max(torque)),
            "base_force_final_N": [float(x) for x in self.base_force[-1]],
            "base_torque_final_Nm": [float(x) for x in self.base_torque[-1]],
            "contacts": {
                "pairs": len(touched),
                "episodes": int(sum(v["episodes"] for v in touched.values())),
                "first_contact_s": min((v["first_time_s"] for v in touched.values()), default=None),
                "max_penetration_m": max((v["max_penetration_m"] for v in touched.values()), default=0.0),
                "by_pair": touched,
            },
            "wall_s": float(self.wall_s),
        }


class _Contacts:
    """Each contact sensor's record: the first time it matched, the number of episodes
    (matched after not matched), the deepest penetration (-dist, >= 0)."""

    def __init__(self, model, names: list[str]) -> None:
        self.names = names
        self.adr = np.array([int(model.sensor_adr[model.sensor(n).id]) for n in names], dtype=int)
        k = len(names)
        self.first = np.full(k, np.nan)
        self.episodes = np.zeros(k, dtype=int)
        self.depth = np.zeros(k)
        self.on = np.zeros(k, dtype=bool)

    def add(self, t: float, sensordata: np.ndarray) -> None:
        if not self.names:
            return
        found = sensordata[self.adr] > 0.0
        if found.any() or self.on.any():
            new = found & ~self.on
            self.episodes += new
            self.first[new & np.isnan(self.first)] = t
            dist = np.where(found, sensordata[self.adr + 1], 0.0)
            self.depth = np.maximum(self.depth, -dist)
            self.on = found

    def result(self) -> dict:
        return {n: {"first_time_s": float(self.first[i]) if self.episodes[i] else None,
                    "episodes": int(self.episodes[i]), "max_penetration_m": float(self.depth[i])}
                for i, n in enumerate(self.names)}


class _Levels:
    """The event levels of psi, sorted: the law's breakpoints (2 b: the law or its slope
    jumps there) and, with located impacts, the stops +-pi; and for each fold the pair
    of levels it lies between (a step that leaves it has crossed one)."""

    def __init__(self, breakpoints, stops: bool, psi0: list) -> None:
        levels = sorted({2.0 * b for b in breakpoints})
        self.levels = [-math.inf if not stops else -math.pi] + levels + [math.inf if not stops else math.pi]
        self.stop = [stops] + [False] * len(levels) + [stops]
        self.index = [self._find(x) for x in psi0]

    def _find(self, x: float) -> int:
        k = 0
        while k + 2 < len(self.levels) and x > self.levels[k + 1]:
            k += 1
        return k

    def crossing(self, j: int, x: float):
        """The level fold j has crossed to reach x (its index, or None)."""
        k = self.index[j]
        if x > self.levels[k + 1]:
            return k + 1
        if x < self.levels[k]:
            return k
        return None

    def passed(self, j: int, level: int, upward: bool) -> None:
        """Fold j is now beyond ``level`` (a stop: back inside, the bracket stays)."""
        if not self.stop[level]:
            self.index[j] = level if upward else level - 1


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


def _check_until(until: Optional[str], damped: bool) -> str:
    if until is None:
        return "settled" if damped else "deployed"
    if until not in ("deployed", "settled"):
        raise ValueError(f"until must be 'deployed' or 'settled', got {until!r}")
    if until == "settled" and not damped:
        raise ValueError("until='settled' needs damping > 0: the undamped tube never settles")
    return until


def deploy(zfold: ZFold, options: MujocoOptions = MujocoOptions(), *, until: Optional[str] = None,
           t_max: Optional[float] = None, settle_tol: float = SETTLE_TOL, fmu: Optional[str | Path] = None,
           progress: Optional[Callable[[float, float], None]] = None, progress_every: int = 2000) -> MujocoDeployment:
    """Deploy ``zfold`` in MuJoCo with ``options`` from the folded start until every fold
    has reached phi = 0 (``until="deployed"``, the default undamped) or the tube has
    settled (``"settled"``, the default damped: deployed, and then, without gravity
    and ground, every |phi| <= ``settle_tol`` with too little energy to leave the band,
    as the planar master; otherwise the kinetic energy below that band's energy for a
    whole ``time_scale()``).  ``t_max`` [s]: a run not deployed by then raises
    RuntimeError; one deployed but not settled stops there (default 20 time scales to
    deploy, 60 to settle).  ``fmu``: the law's FMU (default: ``options.fmu``, else
    TubeKinkNative.fmu).  A MuJoCo error (the plugin's: a bad FMU, a status, a NaN)
    propagates as ``mujoco.FatalError``."""
    import mujoco

    damped = zfold.damping_coefficient > 0.0
    until = _check_until(until, damped)
    model, xml = build_model(zfold, options, fmu)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    nf = zfold.folds
    h = options.timestep
    t_max = t_max if t_max is not None else (60.0 if until == "settled" else 20.0) * zfold.time_scale()
    impacts_on = options.stops == "impact"
    if impacts_on:
        model.jnt_limited[:nf] = 0
    levels = _Levels(fold_law(zfold).breakpoints, impacts_on, data.qpos[:nf].tolist())
    e_rest = zfold.stop_restitution

    kink = _kink(zfold)
    band = float(fold_potential(zfold, kink, settle_tol))
    planar_settling = not options.ground and not any(options.gravity)
    window = zfold.time_scale()

    sens = lambda name: int(model.sensor_adr[model.sensor(name).id])  # noqa: E731
    a_kin, a_pot, a_pow = sens("kinetic"), sens("potential"), sens("power")
    a_force, a_torque = sens("base_force"), sens("base_torque")
    pair_names = [f"contact_{a}_{b}" for a, b in segment_pairs(zfold.segments)] if options.contact else []
    if options.contact and options.ground:
        pair_names += [f"ground_{k}" for k in range(2, zfold.segments + 1)]
    contacts = _Contacts(model, pair_names)
    plugin = options.law == "plugin"
    work_adr = []
    if plugin:
        import mujoco as mj

        ids = [mj.mj_name2id(model, mj.mjtObj.mjOBJ_PLUGIN, f"fold{j + 1}") for j in range(nf)]
        work_adr = [int(model.plugin_stateadr[i]) + 1 for i in ids]

    psi0 = data.qpos[:nf].copy()
    start_sign = np.sign(psi0).tolist()
    zero_times = [math.nan] * nf
    undeployed = nf
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    rows_t, rows_q, rows_v = [], [], []
    rows_e = []  # kinetic, potential, law work, constraint power, damper power, impact loss, force, torque
    impacts, impact_loss, event_steps = 0, 0.0, 0
    recent: list[list[int]] = [[] for _ in range(nf)]  # the steps of each fold's recent impacts
    resting = [False] * nf
    law_work_cb = 0.0  # the callback's law work (the plugin keeps its own)
    settle_time, calm_since = math.nan, math.nan
    steps = 0

    callback = _Callback(zfold, model) if not plugin else None
    wall0 = time.perf_counter()
    try:
        if callback:
            callback.__enter__()
            moment = callback.moment
        while True:
            t0 = data.time
            q0 = data.qpos[:nf].tolist()
            v0 = data.qvel[:nf].tolist()
            w_law = sum(float(data.plugin_state[a]) for a in work_adr) if plugin else law_work_cb
            mujoco.mj_getState(model, data, state, spec)
            mujoco.mj_step(model, data)
            sd = data.sensordata
            # the sensors are those of the step's start (mj_step's mj_forward)
            rows_t.append(t0)
            rows_q.append(q0)
            rows_v.append(v0)
            rows_e.append((float(sd[a_kin]), float(sd[a_pot]), w_law, float(sd[a_pow]), float(sd[a_pow + 1]),
                           impact_loss, *sd[a_force:a_force + 3].tolist(), *sd[a_torque:a_torque + 3].tolist()))
            contacts.add(t0, sd)
            steps += 1
            q1 = data.qpos[:nf].tolist()
            hits = [(j, k) for j in range(nf) if not resting[j]
                    for k in (levels.crossing(j, q1[j]),) if k is not None]
            if hits:  # the step again, cut where the first crossing happens
                v1 = data.qvel[:nf].tolist()
                first = min((hermite_root(q0[j] - levels.levels[k], q1[j] - levels.levels[k], h * v0[j], h * v1[j]), j, k)
                            for j, k in hits)
                s, j, k = first
                level, upward = levels.levels[k], q1[j] > levels.levels[k]
                mujoco.mj_setState(model, data, state, spec)
                model.opt.timestep = max(s, 1e-9) * h
                try:
                    mujoco.mj_step(model, data)
                finally:
                    model.opt.timestep = h
                event_steps += 1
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
                q1 = data.qpos[:nf].tolist()
            if not plugin:  # the law's work over the step, by the trapezoidal rule (the approach side at a cut)
                m0 = [moment(0.5 * x) for x in q0]
                end = list(q1)
                if hits and not levels.stop[k]:
                    end[j] = level - (NUDGE if upward else -NUDGE)
                m1 = [moment(0.5 * x) for x in end]
                law_work_cb -= sum(0.5 * (a + b) * (x - y) for a, b, x, y in zip(m0, m1, end, q0))
            for j in range(nf):
                if resting[j] and abs(q1[j]) < math.pi - 0.01:
                    resting[j] = False
                    model.jnt_limited[j] = 0
                    recent[j] = []
            t1 = data.time
            if undeployed:
                for j in range(nf):
                    if math.isnan(zero_times[j]) and (q1[j] == 0.0 or math.copysign(1.0, q1[j]) != start_sign[j]):
                        v1j = float(data.qvel[j])
                        dt = t1 - t0
                        zero_times[j] = t0 + dt * hermite_root(q0[j], q1[j], dt * v0[j], dt * v1j)
                        undeployed -= 1
            if not undeployed:
                if until == "deployed":
                    break
                kinetic = float(sd[a_kin])
                if planar_settling:
                    if all(abs(0.5 * x) <= settle_tol for x in q1) and kinetic <= band:
                        pot = float(np.sum(fold_potential(zfold, kink, 0.5 * np.asarray(q1))))
                        if kinetic + pot <= band:
                            settle_time = t1
                            break
                else:
                    if kinetic > band:
                        calm_since = math.nan
                    elif math.isnan(calm_since):
                        calm_since = t1
                    elif t1 - calm_since >= window:
                        settle_time = calm_since
                        break
            if t1 > t_max:
                if undeployed:
                    raise RuntimeError(f"MuJoCo: not deployed by t = {t_max!r} s: folds "
                                       f"{[j + 1 for j in range(nf) if math.isnan(zero_times[j])]} have not reached "
                                       f"phi = 0 (phi = {[0.5 * x for x in q1]})")
                break
            if progress is not None and steps % progress_every == 0:
                progress(min(t1 / t_max, 1.0), t1)
        # the last state's sensors
        mujoco.mj_forward(model, data)
        sd = data.sensordata
        q_end = data.qpos[:nf].tolist()
        w_law = sum(float(data.plugin_state[a]) for a in work_adr) if plugin else law_work_cb
        rows_t.append(data.time)
        rows_q.append(q_end)
        rows_v.append(data.qvel[:nf].tolist())
        rows_e.append((float(sd[a_kin]), float(sd[a_pot]), w_law, float(sd[a_pow]), float(sd[a_pow + 1]),
                       impact_loss, *sd[a_force:a_force + 3].tolist(), *sd[a_torque:a_torque + 3].tolist()))
        contacts.add(data.time, sd)
    finally:
        if callback:
            callback.__exit__()
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, data.time)
    t = np.array(rows_t)
    e = np.array(rows_e)
    dt = np.diff(t)

    def work(power: np.ndarray) -> np.ndarray:  # the trapezoidal rule at the steps' starts
        return np.concatenate([[0.0], np.cumsum(0.5 * dt * (power[1:] + power[:-1]))])

    return MujocoDeployment(
        zfold=zfold, options=options, t=t, psi=np.array(rows_q), dpsi=np.array(rows_v), kinetic=e[:, 0],
        potential=e[:, 1], law_work=e[:, 2], constraint_work=work(e[:, 3]), damping_work=work(e[:, 4]),
        impact_loss=e[:, 5], base_force=e[:, 6:9], base_torque=e[:, 9:12], deploy_time=float(np.max(zero_times)),
        zero_times=np.array(zero_times), settle_time=settle_time, settle_tol=settle_tol, until=until, steps=steps,
        event_steps=event_steps, impacts=impacts, contacts=contacts.result(), wall_s=wall, xml=xml)


def _kink(zfold: ZFold):
    """The fold's KinkLaw (its table), for the folds' potential."""
    from ....kink.law import KinkLaw

    return KinkLaw(zfold.fold_tube, zfold.partition, method="table")
