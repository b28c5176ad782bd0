"""The runner of a MuJoCo deployment (:class:`Runner`, ``docs/theory.md §14``): MuJoCo's
steps from the folded start, and between them what MuJoCo does not do.

Two paths, with the same outcome:

* **careful**: one ``mj_step`` per turn, and after it

  - *the stops* (``stops = "impact"``): a step after which a fold is past |psi| = pi
    is taken again, cut at the instant the fold reaches its stop (the first root of the
    cubic Hermite interpolant of psi over the full step), and the fold's relative rate is
    reversed by a Newton impact with the z-fold's restitution and MuJoCo's mass matrix,
    as the planar master does; MuJoCo's joint limits are off.  A fold that strikes its
    stop at every step (a restitution below 1 that has let it come to rest on it) is
    handed to its joint limit until it leaves;
  - *the law's breakpoints* (``events = "located"``): a step that crosses one is cut
    there in the same way, and the fold put just beyond it;
  - *the gas's events*: a step that would stride over a time of the supply's table ends
    there; one in which an orifice supply's choke indicator changes sign is cut at its
    root (the Illinois method on the gas's trial step, the folds' angles from the same
    interpolant), as the planar master does;
  - *contact substeps*: while contacts are on and the tube moves, MuJoCo's step is cut
    into :data:`CONTACT_SUBSTEPS`, and a step in which one begins is taken again finer;
  - *the book*: each step's record;

* **quiet**: where no fold can come near a breakpoint or a stop and no contact can
  begin for the next K steps, and no gas drives the folds, the K steps are taken in one
  ``mujoco.rollout`` (MuJoCo's steps in C, their states and sensors recorded), and
  checked after: the first step that ends outside its fold's bracket, or that the
  contacts' clearance no longer covers, and those after it are given back (the data set
  to the state before it) for the careful path, which cuts a crossing step from the
  rollout's end of it.  K comes from the folds' angles, rates and accelerations
  (:func:`quiet_time`) and the contacts' clearance; the steps kept are the careful
  path's, to the bit, and so is the record (the energy book's quadratures take every
  step).

The book: MuJoCo's kinetic and potential energy, the law's work from the plugin's state
(the callback's by the trapezoidal rule here), the work of the constraints and the
dampers from the ``power`` sensor, the impacts' loss; the base reaction (the
``base_force`` and ``base_torque`` sensors); the contacts (each pair's sensor).
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from ...criteria import Deployed, Settled
from ...joints import fold_law
from ...loads import FoldVolumes, fold_potential, pressure_source
from ...mechanics import Chain
from ...scene import HALF_PI, ZFold
from ...stepper import sign_change
from .mjcf import LIMIT_TOLERANCE, segment_pairs

__all__ = ["Runner", "hermite_root", "quiet_time", "NUDGE", "CONTACT_SUBSTEPS", "QUIET_MIN", "QUIET_MAX"]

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
#: The quiet path: at least QUIET_MIN steps foreseen (fewer: the careful path), at most
#: QUIET_MAX in one rollout ...
QUIET_MIN, QUIET_MAX = 4, 256
#: ... a forecast of fewer makes the next ones wait as many careful steps as there were
#: such forecasts in a row, up to QUIET_WAIT ...
QUIET_WAIT = 4
#: ... foreseen with each fold's acceleration bounded by this factor over its present one ...
QUIET_SAFETY = 2.0
#: ... and a contact's clearance covered by this factor over the points' speed bound.
CLEARANCE_SAFETY = 2.0


def hermite_root(p0: float, p1: float, m0: float, m1: float) -> float:
    """The first root in (0, 1] of the cubic Hermite interpolant with values p0, p1 and
    slopes m0, m1 (per unit of the interval), p0 and p1 of opposite signs or p1 = 0
    (0.0 if p0 = 0): the interpolant's extrema split [0, 1] into pieces on which it is
    monotone; in the first piece whose end has left p0's side, Newton's method from the
    chord's root, kept inside the bracket by bisection, to the last bits."""
    if p0 == 0.0:
        return 0.0
    c2 = 3.0 * (p1 - p0) - 2.0 * m0 - m1
    c3 = 2.0 * (p0 - p1) + m0 + m1

    def f(s: float) -> float:
        return ((c3 * s + c2) * s + m0) * s + p0

    # the extrema in (0, 1): the roots of f' = m0 + 2 c2 s + 3 c3 s^2
    ends = []
    if c3 != 0.0:
        disc = c2 * c2 - 3.0 * c3 * m0
        if disc > 0.0:
            q = -(c2 + math.copysign(math.sqrt(disc), c2))
            ends = [x for x in ((q / (3.0 * c3)), (m0 / q if q != 0.0 else math.nan)) if 0.0 < x < 1.0]
    elif c2 != 0.0 and 0.0 < -m0 / (2.0 * c2) < 1.0:
        ends = [-m0 / (2.0 * c2)]
    positive = p0 > 0.0
    lo, f_lo = 0.0, p0
    hi, f_hi = 1.0, p1
    for x in sorted(ends):
        fx = f(x)
        if fx == 0.0 or (fx > 0.0) != positive:
            hi, f_hi = x, fx
            break
        lo, f_lo = x, fx
    if f_hi == 0.0:
        return hi
    s = lo + (hi - lo) * f_lo / (f_lo - f_hi)
    for _ in range(200):
        fs = f(s)
        if fs == 0.0:
            return s
        if (fs > 0.0) == positive:
            lo = s
        else:
            hi = s
        d = (3.0 * c3 * s + 2.0 * c2) * s + m0
        x = s - fs / d if d != 0.0 else lo - 1.0
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        if x == s or hi - lo <= 4e-16:
            break
        s = x
    return s


def _hermite(q0: list, q1: list, v0: list, v1: list, h: float, s: float) -> list:
    """The cubic Hermite interpolant of q over a step h [s] at its fraction s."""
    s2, s3 = s * s, s * s * s
    a, b, c, d = 2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s) * h, -2 * s3 + 3 * s2, (s3 - s2) * h
    return [a * x0 + b * u0 + c * x1 + d * u1 for x0, x1, u0, u1 in zip(q0, q1, v0, v1)]


def quiet_time(q: list, v: list, a: list, lower: list, upper: list, safety: float = QUIET_SAFETY,
               enough: float = 0.0) -> float:
    """The time [s] before which no fold (angle q, rate v, acceleration a) reaches its
    bracket (lower, upper), if each fold's acceleration stays within ``safety |a|``:
    the least positive root of ``w t + safety |a| t^2 / 2 = gap`` over the folds and
    both ends (w the rate toward the end); as soon as one is below ``enough``, that one.
    A forecast, not a bound: the quiet path checks its steps after."""
    best = math.inf
    sqrt = math.sqrt
    for x, u, acc, lo, hi in zip(q, v, a, lower, upper):
        A = safety * abs(acc)
        for gap, w in ((hi - x, u), (x - lo, -u)):
            if gap == math.inf:
                continue
            if A > 0.0:
                disc = sqrt(w * w + 2.0 * A * gap) if gap > 0.0 else abs(w)
                t = 2.0 * gap / (w + disc) if w > 0.0 else (disc - w) / A
            elif w > 0.0:
                t = gap / w
            else:
                continue
            if t < best:
                best = t
                if t < enough:
                    return t
    return best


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

    def moments(self, psi: np.ndarray) -> np.ndarray:
        """:meth:`moment` of every fold at the rows of relative angles psi (k, folds), at
        the folds' pressures (the same numbers as :meth:`moment`, a row at a time)."""
        phi = 0.5 * psi
        beyond = np.abs(phi) - HALF_PI
        if np.any(beyond > LIMIT_TOLERANCE):
            bad = float(phi[beyond > LIMIT_TOLERANCE][0])
            raise ValueError(f"phi = {bad!r} rad is beyond the stop pi/2 by more than {LIMIT_TOLERANCE} rad")
        phi = np.clip(phi, -HALF_PI, HALF_PI)
        return np.stack([self.law(phi[:, j], p) for j, p in enumerate(self.pressure)], axis=1)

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

        if stage == mujoco.mjtStage.mjSTAGE_ACC:  # as the plugin tubefold.power (plugin/power.c)
            d.sensordata[self.adr] = float(np.dot(d.qfrc_constraint, d.qvel))
            d.sensordata[self.adr + 1] = float(np.dot(d.qfrc_damper, d.qvel))
            mujoco.mj_energyVel(m, d)
            d.sensordata[self.adr + 2] = float(d.energy[1])

    def __enter__(self):
        import mujoco

        mujoco.set_mjcb_passive(self.passive)
        mujoco.set_mjcb_sensor(self.sensor)
        return self

    def __exit__(self, *exc) -> None:
        import mujoco

        mujoco.set_mjcb_passive(None)
        mujoco.set_mjcb_sensor(None)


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

    def add_rows(self, t: np.ndarray, sensordata: np.ndarray) -> None:
        """:meth:`add` of each row (the times t, the rows of sensordata) in turn."""
        if not self.names or t.size == 0:
            return
        if self.on is None:
            self.add(float(t[0]), sensordata[0])
            t, sensordata = t[1:], sensordata[1:]
            if t.size == 0:
                return
        found = sensordata[:, self.adr] > 0.0
        if not found.any() and not self.on.any():
            return
        before = np.vstack([self.on[None, :], found[:-1]])
        new = found & ~before
        self.episodes += new.sum(axis=0)
        fresh = new.any(axis=0) & np.isnan(self.first)
        self.first[fresh] = t[np.argmax(new[:, fresh], axis=0)]
        depth = np.where(found, sensordata[:, self.adr + 1], np.inf)
        self.least = np.minimum(self.least, depth.min(axis=0))
        self.on = found[-1]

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

    def rows_inside(self, psi: np.ndarray) -> int:
        """How many leading rows of psi (k, folds) have every fold strictly inside its bracket."""
        ok = ((psi > np.asarray(self.lower)) & (psi < np.asarray(self.upper))).all(axis=1)
        return psi.shape[0] if ok.all() else int(np.argmin(ok))


class _Clearance:
    """The contacts' clearance: the distance less the margin of each pair that may touch
    (the contact sensors' pairs), and how long the tube's motion keeps them apart.  The
    base is welded and every fold a hinge, so only the folds between two segments move
    one against the other: a point of segment b moves against segment a (a < b) at most
    at ``sum_{a <= j < b} |dpsi_j| ((b - j) L + 2 R0)`` (its distance from fold j's hinge,
    which lies up to R0 off the axis), and against the ground at the same sum over every
    fold before it; times CLEARANCE_SAFETY."""

    def __init__(self, model, zfold: ZFold) -> None:
        import mujoco

        n, nf, L, R = zfold.segments, zfold.folds, zfold.segment_length, zfold.radius
        gid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"segment{k}") for k in range(1, n + 1)]

        def lever(a: int, b: int) -> list:  # the folds (1-based j joins segments j, j+1) moving b against a
            return [((b - j) * L + 2.0 * R) * CLEARANCE_SAFETY if a <= j < b else 0.0 for j in range(1, nf + 1)]

        pairs = [(gid[a - 1], gid[b - 1], lever(a, b)) for a, b in segment_pairs(n)]
        if zfold.ground == "plane":
            ground = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "ground")
            pairs += [(ground, gid[k - 1], lever(1, k)) for k in range(2, n + 1)]
        self.pairs = [(a, b, float(model.geom_margin[a] + model.geom_margin[b])) for a, b, _ in pairs]
        self.levers = np.array([w for _, _, w in pairs]).T  # (folds, pairs)
        self.far = 10.0 * n * L

    def gaps(self, model, data) -> np.ndarray:
        """Each pair's distance less its margin [m] at the data's positions (its
        kinematics computed here)."""
        import mujoco

        mujoco.mj_kinematics(model, data)
        dist, far = mujoco.mj_geomDistance, self.far
        return np.array([dist(model, data, a, b, far, None) - margin for a, b, margin in self.pairs])

    def forecast(self, gaps: np.ndarray, h: float, v: list) -> float:
        """The steps of h [s] the gaps cover at the folds' present rates v."""
        rates = np.abs(np.asarray(v)) @ self.levers * h
        with np.errstate(divide="ignore"):
            return float(np.min(gaps / rates))

    def rows(self, gaps: np.ndarray, h: float, v0: np.ndarray, V: np.ndarray) -> int:
        """How many leading steps of h [s] the gaps cover: the folds' rates v0 at the
        first's start and V (steps, folds) at the steps' ends; a step closes a pair at
        most at the larger of its ends' bounds."""
        rates = np.abs(np.vstack([v0[None, :], V])) @ self.levers
        closing = np.cumsum(np.maximum(rates[:-1], rates[1:]), axis=0) * h
        ok = (closing < gaps).all(axis=1)
        return ok.size if ok.all() else int(np.argmin(ok))


class _Column:
    """A history's rows in order: one at a time (``rows``, the careful path) or a block at
    a time (:meth:`block`, the quiet path)."""

    __slots__ = ("rows", "blocks")

    def __init__(self) -> None:
        self.rows: list = []
        self.blocks: list = []

    def _flush(self) -> None:
        if self.rows:
            self.blocks.append(np.array(self.rows, dtype=float))
            self.rows.clear()

    def block(self, values) -> None:
        """Rows as an array, or a function that gives them (called at the end)."""
        self._flush()
        self.blocks.append(values)

    def array(self) -> np.ndarray:
        self._flush()
        blocks = [b() if callable(b) else b for b in self.blocks]
        return np.concatenate(blocks) if len(blocks) > 1 else blocks[0]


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


def _kinetic(model, data) -> float:
    """MuJoCo's kinetic energy at the data's state [J]."""
    import mujoco

    mujoco.mj_fwdPosition(model, data)
    mujoco.mj_fwdVelocity(model, data)
    mujoco.mj_energyVel(model, data)
    return float(data.energy[1])


class Runner:
    """A deployment of ``zfold`` in MuJoCo's ``model`` and ``data`` (the keyframe's
    start): :meth:`run` steps it until ``until`` ("deployed", "settled") or ``t_max``;
    the records are then its attributes (:meth:`histories`).  ``law``: "plugin" or
    "callback"; ``located``: the law's breakpoints cut the steps; ``planar``: the model
    is the planar master's chain (its settled test applies); ``quiet``: the quiet path
    where it can run (module docstring)."""

    def __init__(self, zfold: ZFold, model, data, *, law: str, h: float, until: str, t_max: float,
                 settle_tol: float, located: bool, planar: bool, quiet: bool = True,
                 progress: Optional[Callable[[float, float], None]] = None, progress_every: int = 2000) -> None:
        import mujoco

        self.zfold, self.model, self.data = zfold, model, data
        nf = self.nf = zfold.folds
        self.h, self.until, self.t_max, self.tol = h, until, t_max, settle_tol
        self.progress, self.progress_every = progress, progress_every
        self.impacts_on = zfold.stops == "impact"
        if self.impacts_on:
            model.jnt_limited[:nf] = 0
        self.levels = _Levels(fold_law(zfold).breakpoints if located else (), self.impacts_on, data.qpos[:nf].tolist())
        self.gas = zfold.has_gas
        self.volumes = FoldVolumes(zfold, None)
        self.pressure = pressure_source(zfold, self.volumes)
        phi0 = (0.5 * data.qpos[:nf]).tolist()
        self.p_now = self.pressure.start(self.volumes.of(phi0)[0] if self.gas else None, phi0)
        self.p_prev, self.h_prev = list(self.p_now), None
        self.gas_time = self.pressure.next_time(0.0)  # the supply table's next time
        self.choke = self.pressure.indicator(self.pressure.state) if self.gas else None
        self.gas_events = 0

        self.settling = Settled(zfold, Chain.of(zfold), settle_tol) if until == "settled" and planar else None
        self.band = float(fold_potential(zfold, settle_tol))
        self.e_scale = float(np.sum(fold_potential(zfold, zfold.initial_phi())))  # the law's energy of the fold
        self.window = zfold.time_scale()

        def sens(name: str) -> int:
            return int(model.sensor_adr[model.sensor(name).id])

        a_pot, a_pow, a_force, a_torque, a_tip = (sens(n) for n in ("potential", "power", "base_force",
                                                                    "base_torque", "tip_velocity"))
        self.a_kin = a_pow + 2  # the power sensor's kinetic energy
        self.contact, ground = zfold.contact != "none", zfold.ground == "plane"
        names = [f"contact_{a}_{b}" for a, b in segment_pairs(zfold.segments)] if self.contact else []
        if self.contact and ground:
            names += [f"ground_{k}" for k in range(2, zfold.segments + 1)]
        self.has_ground_force = self.contact and ground
        self.contacts = _Contacts(model, names)
        self.plugin = law == "plugin"
        work_adr, moment_adr, pressure_adr = [], [], []
        if self.plugin:
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, f"fold{j + 1}") for j in range(nf)]
            work_adr = [int(model.plugin_stateadr[i]) + 1 for i in ids]
            moment_adr = [a + 2 for a in work_adr]  # the plugin's state: p, work, angle, moment
            pressure_adr = [a - 1 for a in work_adr]
        self.work_adr, self.moment_adr, self.pressure_adr = work_adr, moment_adr, pressure_adr

        def fold_slice(adr: list) -> Optional[slice]:  # the plugin's states lie 4 apart, fold after fold
            return slice(adr[0], adr[-1] + 1, 4) if adr and adr == list(range(adr[0], adr[-1] + 1, 4)) else None

        self.work_s, self.moment_s = fold_slice(work_adr), fold_slice(moment_adr)
        if self.plugin and (self.work_s is None or self.moment_s is None):  # pragma: no cover - the MJCF's order
            raise RuntimeError("the fold plugins' states are not in the folds' order")

        self.start_sign = np.sign(data.qpos[:nf]).tolist()
        self.deployed = Deployed(nf)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state = np.empty(mujoco.mj_stateSize(model, self.spec))
        # the sensors recorded each step, in the order of the rows' columns (see histories)
        a_ground = sens("ground_force") if self.has_ground_force else None
        ground_cols = list(range(a_ground, a_ground + 3)) if a_ground is not None else []
        self.picked = np.array([self.a_kin, a_pot, a_pow, a_pow + 1, *range(a_force, a_force + 3),
                                *range(a_torque, a_torque + 3), *range(a_tip, a_tip + 3), *ground_cols], dtype=int)
        # the histories: t, psi, dpsi at each step's start; the sensors there; (law work there,
        # impact loss); M and p at each step's end (and the start: one row more until the last record)
        self.cols = {k: _Column() for k in ("t", "q", "v", "e", "w", "m", "p")}
        c = self.cols  # the careful path's rows (the lists stay the columns' own)
        self.t_rows, self.q_rows, self.v_rows, self.e_rows, self.w_rows = (c[k].rows for k in "tqvew")
        self.gas_rows: list = [self.pressure.row(self.pressure.state)] if self.gas else []
        self.cols["p"].rows.append(list(self.p_now))
        self.impacts, self.impact_loss, self.event_steps, self.steps = 0, 0.0, 0, 0
        self.quiet_steps = 0
        self.recent: list[list[int]] = [[] for _ in range(nf)]  # the steps of each fold's recent impacts
        self.resting = [False] * nf
        self.law_work_cb = 0.0  # the callback's law work (the plugin keeps its own)
        self.settle_time, self.calm_since = math.nan, math.nan
        self.fine = False  # in contact: MuJoCo's step divided into CONTACT_SUBSTEPS
        self.ncon = 0  # the contacts after the last step
        self.callback = _Callback(zfold, model, self.levels) if not self.plugin else None
        self.quiet = _Quiet(self, model) if quiet else None

    # ------------------------------------------------------------------ the run
    def run(self) -> None:
        """Step until the run stops (RuntimeError: not deployed by t_max), then record
        the last state."""
        import mujoco

        model, data = self.model, self.data
        cb = self.callback
        try:
            if cb:
                cb.__enter__()
                self.cols["m"].rows.append([cb.moment(0.5 * x, p) for x, p in zip(data.qpos[:self.nf].tolist(),
                                                                                  self.p_now)])
                cb.pressure = list(self.p_now)
            else:
                for a, x in zip(self.pressure_adr, self.p_now):
                    data.plugin_state[a] = x
                mujoco.mj_forward(model, data)  # the plugin's M at the start
                self.cols["m"].rows.append(data.plugin_state[self.moment_s].tolist())
            quiet, careful = self.quiet, self.careful
            while True:
                done = quiet.turn() if quiet is not None and quiet.possible() else None
                if done is None:
                    done = careful()
                if done:
                    break
            model.opt.timestep = self.h
            mujoco.mj_forward(model, data)  # the last state's sensors
            self._record(data.time, data.qpos[:self.nf].tolist(), data.qvel[:self.nf].tolist(), self._law_work())
        finally:
            if cb:
                cb.__exit__()

    def _law_work(self) -> float:
        return sum(self.data.plugin_state[self.work_s].tolist()) if self.plugin else self.law_work_cb

    def _record(self, t: float, q: list, v: list, w_law: float) -> None:
        sd = self.data.sensordata
        self.t_rows.append(t)
        self.q_rows.append(q)
        self.v_rows.append(v)
        self.e_rows.append(sd[self.picked].tolist())
        self.w_rows.append((w_law, self.impact_loss))
        if self.contacts.names:
            self.contacts.add(t, sd)

    # ------------------------------------------------------------------ the careful path
    def careful(self) -> bool:
        """One MuJoCo step, cut at its first event, and the book; whether the run stops."""
        import mujoco

        model, data = self.model, self.data
        plugin, cb, ps_v = self.plugin, self.callback, data.plugin_state
        qpos_v, qvel_v, opt = data.qpos, data.qvel, model.opt
        h = self.h
        hs = h / CONTACT_SUBSTEPS if self.fine else h
        t0 = data.time
        if self.gas_time - t0 < hs:  # a time of the supply's table: the step ends there
            hs = self.gas_time - t0
        if opt.timestep != hs:
            opt.timestep = hs
        ncon0 = self.ncon
        q0 = qpos_v.tolist()
        v0 = qvel_v.tolist()
        w_law = sum(ps_v[self.work_s].tolist()) if plugin else self.law_work_cb
        gas = self.gas
        if gas:  # the pressure over the step: the gas's, extrapolated to the step's middle
            k = 0.5 * hs / self.h_prev if self.h_prev else 0.0
            p_hold = [a + k * (a - b) for a, b in zip(self.p_now, self.p_prev)]
            if plugin:
                for a, x in zip(self.pressure_adr, p_hold):
                    ps_v[a] = x
            else:
                cb.pressure = p_hold
        state, spec = self.state, self.spec
        mujoco.mj_getState(model, data, state, spec)
        mujoco.mj_step(model, data)
        if self.contact and not self.fine and data.ncon > ncon0:  # a contact began within the step: again, finer
            mujoco.mj_setState(model, data, state, spec)
            _moved(data)
            self.fine = True
            return False
        return self.finish(t0, q0, v0, w_law, hs)

    def finish(self, t0: float, q0: list, v0: list, w_law: float, hs: float) -> bool:
        """The careful path after MuJoCo's step hs [s] from (t0, q0, v0) (the law's work
        w_law there; ``self.state`` the state there, the data at the step's end):
        the record, the step cut at its first event, the gas, the tests; whether the run
        stops."""
        import mujoco

        model, data, nf, levels = self.model, self.data, self.nf, self.levels
        plugin, cb, ps_v = self.plugin, self.callback, data.plugin_state
        qpos_v, qvel_v, opt = data.qpos, data.qvel, model.opt
        state, spec, gas = self.state, self.spec, self.gas
        self._record(t0, q0, v0, w_law)  # the sensors of the step's start (mj_step's mj_forward)
        self.steps += 1
        q1 = qpos_v.tolist()
        hits = [] if levels.inside(q1) else [(j, k) for j in range(nf) if not self.resting[j]
                                             for k in (levels.crossing(j, q1[j]),) if k is not None]
        pr, gas_done = self.pressure, False
        if gas and self.choke is not None:  # the choke's sign over the step (or over its part before a hit)
            v1 = qvel_v.tolist()
            s_hit = min((hermite_root(q0[i] - levels.levels[r], q1[i] - levels.levels[r], hs * v0[i],
                                      hs * v1[i]) for i, r in hits), default=1.0)
            mark = pr.mark()
            q_s = q1 if not hits else _hermite(q0, q1, v0, v1, hs, s_hit)
            phi_s = [0.5 * x for x in q_s]
            p_full = pr.advance(t0, s_hit * hs, self.volumes.of(phi_s)[0], phi_s)
            z0, z1 = self.choke, pr.indicator(pr.state)
            if z0 != 0.0 and (z0 < 0.0) != (z1 < 0.0):  # the supply's regime changes before the step's end
                pr.reset(mark)
                s = self._choke_root(t0, hs, q0, q1, v0, v1, s_hit)
                mujoco.mj_setState(model, data, state, spec)
                _moved(data)
                opt.timestep = s * hs
                try:
                    mujoco.mj_step(model, data)
                finally:
                    opt.timestep = hs
                self.gas_events += 1
                q1 = qpos_v.tolist()
                hits = [] if levels.inside(q1) else [(j, k) for j in range(nf) if not self.resting[j]
                                                     for k in (levels.crossing(j, q1[j]),) if k is not None]
                if hits:  # the hit and the root coincide: the hit at this end
                    j, k = hits[0]
                    self._at_level(j, k, q1[j] > levels.levels[k])
                    q1 = qpos_v[:nf].tolist()
                hits = []
            elif not hits:
                self.p_prev, self.p_now, self.h_prev = self.p_now, p_full, hs
                self.choke = z1
                gas_done = True
            else:
                pr.reset(mark)
        q_end = q1
        if hits:  # the step again, cut where the first crossing happens
            v1 = qvel_v[:nf].tolist()
            s, j, k = min((hermite_root(q0[i] - levels.levels[r], q1[i] - levels.levels[r], hs * v0[i],
                                        hs * v1[i]), i, r) for i, r in hits)
            level, upward = levels.levels[k], q1[j] > levels.levels[k]
            mujoco.mj_setState(model, data, state, spec)
            _moved(data)
            opt.timestep = max(s, 1e-9) * hs
            try:
                mujoco.mj_step(model, data)
            finally:
                opt.timestep = hs
            self.event_steps += 1
            if plugin:
                m_end = ps_v[self.moment_s].tolist()
            self._at_level(j, k, upward)
            q1 = qpos_v[:nf].tolist()
            q_end = q1[:]
            if not levels.stop[k]:
                q_end[j] = level - (NUDGE if upward else -NUDGE)  # the approach side, for the work
        elif plugin:
            m_end = ps_v[self.moment_s].tolist()
        if not plugin:  # the law's work over the step, by the trapezoidal rule
            moment = cb.moment
            m0 = [moment(0.5 * x, p) for x, p in zip(q0, cb.pressure)]
            m_end = [moment(0.5 * x, p) for x, p in zip(q_end, cb.pressure)]
            self.law_work_cb -= sum(0.5 * (a + b) * (x - y) for a, b, x, y in zip(m0, m_end, q_end, q0))
        self.cols["m"].rows.append(m_end)  # M at the step's end, the approach side at an event (the planar record)
        resting = self.resting
        if True in resting:
            for i in range(nf):
                if resting[i] and abs(q1[i]) < math.pi - 0.01:
                    resting[i] = False
                    model.jnt_limited[i] = 0
                    self.recent[i] = []
        t1 = data.time
        if gas:
            if not gas_done:  # the gas over the step, the folds' volumes from the angles at its ends
                phi1 = [0.5 * x for x in q1]
                p1 = pr.advance(t0, t1 - t0, self.volumes.of(phi1)[0], phi1)
                self.p_prev, self.p_now, self.h_prev = self.p_now, p1, t1 - t0
                if self.choke is not None:
                    self.choke = pr.indicator(pr.state)
            if t1 >= self.gas_time * (1.0 - 1e-12):  # the step has ended at the table's time
                self.gas_time = pr.next_time(t1)
                self.gas_events += 1
            self.gas_rows.append(pr.row(pr.state))
        self.cols["p"].rows.append(self.p_now)  # (a new list at each of the gas's steps, never changed)
        # finer while contacts are on and the tube moves (at rest on them: the full step)
        if self.contact:
            self.ncon = data.ncon
            self.fine = data.ncon > 0 and float(data.sensordata[self.a_kin]) > CONTACT_REST * self.e_scale
        deployed = self.deployed
        if not deployed.done:
            dt = t1 - t0
            start_sign = self.start_sign
            for i in range(nf):
                if math.isnan(deployed.zero_times[i]) and (q1[i] == 0.0 or math.copysign(1.0, q1[i]) != start_sign[i]):
                    root = hermite_root(q0[i], q1[i], dt * v0[i], dt * float(qvel_v[i]))
                    deployed.update(t0 + dt * root, [i])
        if deployed.done and self.until == "deployed":
            return True
        if self.until == "settled" and self._settled(t0, t1, q1, lambda: _kinetic(model, data),
                                                     float(data.sensordata[self.a_kin]), deployed.done):
            return True
        if t1 > self.t_max and self._past(t1, q1):
            return True
        if self.progress is not None and self.steps % self.progress_every == 0:
            self.progress(min(t1 / self.t_max, 1.0), t1)
        return False

    def _at_level(self, j: int, k: int, upward: bool) -> None:
        """Fold j has reached the level k (the cut step's end): an impact at a stop, else
        the fold put just beyond the breakpoint, on the branch there."""
        data, levels = self.data, self.levels
        level = levels.levels[k]
        if levels.stop[k]:
            data.qpos[j] = level
            self.impact_loss += _impact(self.model, data, j, self.zfold.stop_restitution)
            self.impacts += 1
            self.recent[j] = [i for i in self.recent[j] if self.steps - i < CHATTER_STEPS] + [self.steps]
            if len(self.recent[j]) >= CHATTER_IMPACTS:  # at rest on its stop: MuJoCo's limit holds it
                self.resting[j] = True
                self.model.jnt_limited[j] = 1
        else:  # just beyond the breakpoint: the next step starts on the branch there
            data.qpos[j] = level + (NUDGE if upward else -NUDGE)
            levels.passed(j, k, upward)
        _moved(data)

    def _choke_root(self, t0: float, hs: float, q0: list, q1: list, v0: list, v1: list, s_hi: float) -> float:
        """The fraction of the step hs just past the root of the choke indicator in (0,
        s_hi] (the Illinois method on the gas's trial steps, the folds' angles the cubic
        Hermite interpolant of the step taken)."""
        pr, vol = self.pressure, self.volumes

        def at(s: float) -> float:
            phi = [0.5 * x for x in _hermite(q0, q1, v0, v1, hs, s)]
            return pr.indicator(pr.trial(t0, s * hs, vol.of(phi)[0], phi))

        return max(sign_change(at, s_hi, self.choke, at(s_hi)), 1e-9)

    def _settled(self, t0: float, t1: float, q1: list, kinetic: Callable[[], float], kinetic0: float,
                 deployed: bool) -> bool:
        """The settled test after a step t0 -> t1 that ended at q1 (kinetic(): the
        kinetic energy there; kinetic0: at t0; deployed: every fold by then); sets
        settle_time."""
        if self.settling is not None:
            if deployed and self.settling.settled(q1, kinetic, self.p_now if self.gas else None):
                self.settle_time = t1
                return True
            return False
        # at rest: the kinetic energy (at t0) below the band's for a time scale
        if kinetic0 > self.band:
            self.calm_since = math.nan
        elif math.isnan(self.calm_since):
            self.calm_since = t0
        elif t0 - self.calm_since >= self.window:
            self.settle_time = self.calm_since
            return True
        return False

    def _past(self, t1: float, q1: list) -> bool:
        """Past t_max: RuntimeError if it should have deployed by then; else the run stops."""
        if t1 <= self.t_max:
            return False
        if not self.deployed.done and self.until == "deployed":
            late = [i + 1 for i, x in enumerate(self.deployed.zero_times) if math.isnan(x)]
            raise RuntimeError(f"MuJoCo: not deployed by t = {self.t_max!r} s: folds {late} have not reached "
                               f"phi = 0 (phi = {[0.5 * x for x in q1]})")
        return True

    # ------------------------------------------------------------------ the records
    def histories(self) -> dict:
        """The records as arrays: t, q, v (each step's start and the last state), e (the
        picked sensors there), w (law work there, impact loss), m and p (the start and
        each step's end), gas (the gas's rows, None without)."""
        out = {k: c.array() for k, c in self.cols.items()}
        out["gas"] = ({k: np.array([r[k] for r in self.gas_rows]) for k in self.gas_rows[0]} if self.gas else None)
        return out


class _Quiet:
    """The quiet path of a :class:`Runner` (the module docstring): the forecast of how
    many steps nothing can happen in (:meth:`possible`, :meth:`turn`), the rollout that
    takes them, and the record of those kept."""

    def __init__(self, run: Runner, model) -> None:
        import mujoco
        from mujoco import rollout

        self.run, self.model = run, model
        self.rollout = rollout.Rollout(nthread=0)
        spec = run.spec
        n = mujoco.mj_stateSize(model, spec)

        def offset(bit) -> int:  # where a part of the state starts in MuJoCo's state vector
            return mujoco.mj_stateSize(model, spec & (int(bit) - 1))

        S = mujoco.mjtState
        nf = run.nf
        self.q = slice(offset(S.mjSTATE_QPOS), offset(S.mjSTATE_QPOS) + nf)
        self.v = slice(offset(S.mjSTATE_QVEL), offset(S.mjSTATE_QVEL) + nf)
        plug = offset(S.mjSTATE_PLUGIN)
        self.work = np.array(run.work_adr, dtype=int) + plug
        self.moment = np.array(run.moment_adr, dtype=int) + plug
        self.states = np.empty((1, QUIET_MAX, n))
        self.sensors = np.empty((1, QUIET_MAX, model.nsensordata))
        self.start = np.empty((1, n))
        self.warm = np.empty((1, model.nv))
        self.clearance = _Clearance(model, run.zfold) if run.contact else None
        self.wait = self.backoff = 0  # careful steps before the clearance is measured again, and their number
        self.cap = 32  # the most steps of the next rollout: halves after one that gave back most, else doubles

    def possible(self) -> bool:
        """Whether the quiet path may run now: no gas, no substeps, no fold at rest on its stop."""
        run = self.run
        return not run.gas and not run.fine and run.ncon == 0 and not any(run.resting)

    def horizon(self) -> tuple[int, Optional[np.ndarray]]:
        """(the steps foreseen quiet, the contacts' clearances [m] now, None without).
        After a forecast of too few, the next ones wait a few careful steps (one more
        after each such forecast in a row, at most QUIET_WAIT)."""
        if self.wait:
            self.wait -= 1
            return 0, None
        run, data = self.run, self.run.data
        nf, h = run.nf, run.h
        enough = QUIET_MIN * h
        q, v = data.qpos[:nf].tolist(), data.qvel[:nf].tolist()
        a = data.qacc[:nf].tolist()
        T = quiet_time(q, v, a, run.levels.lower, run.levels.upper, enough=enough)
        if T >= enough and run.until == "deployed" and run.deployed.undeployed == 1:
            i = next(k for k, x in enumerate(run.deployed.zero_times) if math.isnan(x))
            up = q[i] > 0.0  # no further than the last fold's deployment can come
            reach = quiet_time([q[i]], [v[i]], [a[i]], [0.0 if up else -math.inf], [math.inf if up else 0.0])
            T = min(T, reach + 2.0 * h)
        K = min(self.cap, int(T / h) if T < math.inf else QUIET_MAX)
        gaps = None
        if self.clearance is not None and K >= QUIET_MIN:
            gaps = self.clearance.gaps(self.model, data)
            K = min(K, int(min(self.clearance.forecast(gaps, h, v), QUIET_MAX)))
        if K < QUIET_MIN:
            self.backoff = min(self.backoff + 1, QUIET_WAIT)
            self.wait = self.backoff
        else:
            self.backoff = 0
        return K, gaps

    def turn(self) -> Optional[bool]:
        """Quiet steps: None if too few are foreseen (the careful path takes the next),
        else whether the run stops."""
        import mujoco

        run, model, data = self.run, self.model, self.run.data
        K, gaps = self.horizon()
        if K < QUIET_MIN:
            return None
        h, nf, spec = run.h, run.nf, run.spec
        if model.opt.timestep != h:
            model.opt.timestep = h
        start, warm = self.start, self.warm
        mujoco.mj_getState(model, data, start[0], spec)
        warm[0] = data.qacc_warmstart
        _moved(data)
        states, sensors = self.states[:, :K], self.sensors[:, :K]
        self.rollout.rollout([model], [data], start, None, skip_checks=True, nstep=K, initial_warmstart=warm,
                             state=states, sensordata=sensors)
        S, D = states[0], sensors[0]
        t1 = S[:, 0]
        Q = S[:, self.q]
        t_start = float(start[0, 0])
        # the steps kept: each within its folds' brackets ...
        n_in = run.levels.rows_inside(Q)
        # ... in MuJoCo's time (a warning stops a rollout, its last rows repeat the state) ...
        n_ok = K
        if not float(t1[-1]) - t_start > (K - 0.5) * h:
            n_ok = int(np.argmin(np.diff(np.concatenate([[t_start], t1])) > 0.5 * h))
        if self.clearance is not None:  # ... within the contacts' clearance, no contact sensed
            n_ok = min(n_ok, self.clearance.rows(gaps, h, start[0, self.v], S[:, self.v]))
            touched = (D[:, run.contacts.adr] > 0.0).any(axis=1)
            if touched.any():
                n_ok = min(n_ok, int(np.argmax(touched)))
        n = min(n_in, n_ok)
        # the deployments among them, and where the run stops: the careful path's tests, step by step
        deployed, until = run.deployed, run.until
        found = []  # (step, time, fold) of the deployments
        if n and not deployed.done:
            start_sign = run.start_sign
            for i in range(nf):
                if math.isnan(deployed.zero_times[i]):
                    col = Q[:n, i]
                    cross = np.signbit(col) != (start_sign[i] < 0)
                    cross |= col == 0.0
                    r = int(np.argmax(cross))
                    if cross[r]:
                        before = S[r - 1] if r else start[0]
                        t0 = float(before[0])
                        dt = float(t1[r]) - t0
                        root = hermite_root(float(before[self.q][i]), float(col[r]), dt * float(before[self.v][i]),
                                            dt * float(S[r, self.v][i]))
                        found.append((r, t0 + dt * root, i))
        # the step at which every fold has deployed (-1: before these)
        all_row = -1 if deployed.done else (max(r for r, _, _ in found) if len(found) == deployed.undeployed
                                            else None)
        stop, done = n, False
        if until == "deployed" and all_row is not None:
            stop, done = all_row + 1, True
        if stop and float(t1[stop - 1]) > run.t_max:
            past = int(np.argmax(t1[:stop] > run.t_max)) + 1
            if past < stop:
                stop, done = past, False
        if until == "settled" and stop:
            r = self._settled(stop, all_row, S, D)
            if r is not None:
                stop, done = r + 1, True
        for r, t, i in sorted(found):
            if r < stop:
                deployed.update(t, [i])
        # the step that crosses a level (MuJoCo's step as the careful path would take it) goes on there
        again = n_in < n_ok and stop == n and not done
        waste = K - stop - (1 if again else 0)
        self.cap = max(QUIET_MIN, self.cap // 2) if waste > K // 2 else min(QUIET_MAX, 2 * self.cap)
        if stop == 0 and not again:  # nothing kept: back to the start, the careful path next
            mujoco.mj_setState(model, data, start[0], spec)
            _moved(data)
            return None
        if stop:
            self._keep(stop, S, D)
        run.steps += stop
        run.quiet_steps += stop
        run.ncon = 0 if self.clearance is not None else data.ncon
        if again:
            before = S[stop - 1] if stop else start[0]
            run.state[:] = before
            w_law = sum(before[self.work].tolist()) if run.plugin else run.law_work_cb
            mujoco.mj_setState(model, data, S[stop], spec)
            data.sensordata[:] = D[stop]  # the sensors of the step's start, as mj_step leaves them
            return run.finish(float(before[0]), before[self.q].tolist(), before[self.v].tolist(), w_law, h)
        if stop < K:  # the data at the last step kept
            mujoco.mj_setState(model, data, S[stop - 1], spec)
            _moved(data)
        t_end = float(t1[stop - 1])
        if done or run._past(t_end, Q[stop - 1].tolist()):
            return True
        every = run.progress_every
        if run.progress is not None and (run.steps - stop) // every != run.steps // every:
            run.progress(min(t_end / run.t_max, 1.0), t_end)
        return False

    def _settled(self, n: int, all_row: Optional[int], S: np.ndarray, D: np.ndarray) -> Optional[int]:
        """The first of the n steps (states S, sensors D) after which the run has
        settled (the careful path's test, :meth:`Runner._settled`, step by step), or None;
        all_row: the step by which every fold has deployed (None: not by the n-th)."""
        run = self.run
        K = S.shape[0]
        Q = S[:n, self.q]
        kin = D[:n, run.a_kin]  # the kinetic energy at each step's start
        if run.settling is not None:  # only where every fold lies within the band can it have settled
            if all_row is None:
                return None
            reach = run.tol + (run.zfold.phi_reg if run.settling.gravity else 0.0)
            rows = np.nonzero(np.all(np.abs(0.5 * Q) <= reach, axis=1))[0]
            t1 = S[:n, 0]
            for r in rows[rows >= all_row].tolist():
                t0 = float(S[r - 1, 0]) if r else float(self.start[0, 0])
                end = (lambda r=r: float(D[r + 1, run.a_kin])) if r + 1 < K else (lambda: _kinetic(self.model,
                                                                                                run.data))
                if run._settled(t0, float(t1[r]), Q[r].tolist(), end, float(kin[r]), True):
                    return r
            return None
        # at rest: the kinetic energy at the steps' starts below the band's for a time scale
        t0 = np.concatenate([self.start[0, :1], S[:n - 1, 0]])
        above = kin > run.band
        last = np.maximum.accumulate(np.where(above, np.arange(n), -1))  # the last step above, up to each
        carry = run.calm_since
        first = np.where(last >= 0, np.minimum(last + 1, n - 1), 0)  # each step's calm run's first step
        since = t0[first]
        if not math.isnan(carry):
            since = np.where(last < 0, carry, since)
        # the test holds at a calm step after its run's first (or carried) one, a time scale on
        later = (np.arange(n) > first) | ((last < 0) & (not math.isnan(carry)))
        hit = ~above & later & (t0 - since >= run.window)
        if hit.any():
            r = int(np.argmax(hit))
            run.settle_time = float(since[r])
            return r
        run.calm_since = math.nan if above[-1] else float(since[-1] if not (last[-1] < 0 and math.isnan(carry))
                                                           else t0[0])
        return None

    def _keep(self, n: int, S: np.ndarray, D: np.ndarray) -> None:
        """The record of the first n steps of the rollout (states S, sensors D), the
        histories' columns taken from them at the end."""
        run = self.run
        c = run.cols
        S = np.concatenate([self.start, S[:n]])  # the steps' starts and the last one's end
        D = D[:n].copy()
        q, v, picked = self.q, self.v, run.picked
        c["t"].block(lambda: S[:-1, 0])
        c["q"].block(lambda: S[:-1, q])
        c["v"].block(lambda: S[:-1, v])
        c["e"].block(lambda: D[:, picked])
        loss = run.impact_loss
        if run.plugin:
            work = self.work
            c["w"].block(lambda: np.column_stack([S[:-1][:, work].sum(axis=1), np.full(n, loss)]))
            moment = self.moment
            c["m"].block(lambda: S[1:][:, moment])
        else:  # the law's work by the trapezoidal rule, step after step as the careful path
            Q = S[:, q]
            m_all = run.callback.moments(Q)
            step_work = (0.5 * (m_all[:-1] + m_all[1:]) * (Q[1:] - Q[:-1])).sum(axis=1).tolist()
            w_law = np.empty(n)
            lw = run.law_work_cb
            for r, x in enumerate(step_work):
                w_law[r] = lw
                lw -= x
            run.law_work_cb = lw
            c["w"].block(np.column_stack([w_law, np.full(n, loss)]))
            c["m"].block(m_all[1:])
        p = np.asarray(run.p_now, dtype=float)
        c["p"].block(lambda: np.tile(p, (n, 1)))
        if run.contacts.names:
            run.contacts.add_rows(S[:-1, 0], D)
