"""The co-simulation master of the z-fold: :func:`deploy` advances the chain of
:class:`~tubefold.deploy.model.ZFold` with the fold laws of a
:class:`~tubefold.deploy.joints.FoldJoints` from rest until every fold has deployed (or,
damped, until the chain has settled); :func:`run` does it for one case from a law choice.

*Deployed*: each fold deploys at the first instant its phi reaches 0; the deployment
time is the instant the last fold does (undamped, a fold that has deployed swings on
through the straight position; no instant has all folds straight at once in general).

*Settled* (damped runs, which go on after the deployment until then): every fold has
deployed, every ``|phi_j| <= settle_tol`` (default 0.01 rad) and the mechanical energy
left, ``T + sum_j V(phi_j)`` with V the regularized law's potential of a fold above
straight (:func:`~tubefold.deploy.results.fold_potential`), is at most ``V(settle_tol)``,
the potential of one fold at the edge of that band.  The energy condition is what makes
"every |phi_dot| small" precise: the damped chain only loses energy (and an elastic stop
keeps it), so from that instant on no fold can leave the band again.  The settling time
is the first communication point where it holds; the run stops there.  It is a threshold
on an energy that falls in steps, one per half-swing of the root fold, so it is coarser
than the deployment time and moves with phi_reg by up to a half-swing.

One communication step of size h from t (a "velocity Verlet" step for a
configuration-dependent mass matrix), state: the relative angles psi and their rates:

1. positions ``psi1 = psi + h dpsi + h^2/2 ddpsi`` (explicit: no law needed);
2. the law of each fold at ``phi = psi1/2`` (for an FMU: fmi2SetReal(phi),
   fmi2DoStep(t, h), fmi2GetReal(phi, M)): the angle at the end of the step is known
   before the step, and M depends on phi only;
3. velocities by the trapezoidal rule, ``dpsi1 = dpsi + h/2 (ddpsi + ddpsi1)``, solved
   by fixed-point iteration for the velocity-dependent (centripetal) terms; no further
   law calls.  The dampers' moment ``-c dpsi1``, linear in dpsi1, is taken implicitly in
   this solve (``(M_psi + h/2 c I) dpsi1 = M_psi (dpsi + h/2 ddpsi) + h/2 (-M1 - S' B
   w1^2)``), so that stiff damping of the light outer folds costs no stability; its
   work over the step is the same trapezoidal rule, ``h/2 c (|dpsi|^2 + |dpsi1|^2)``.

Second order, one law evaluation per fold and step.  The law has jumps and kinks (its
``breakpoints``); a fixed step that strides over them is only first order.  So the
master shortens the step to end where a fold reaches one of them (an event; the
crossing instant is the root of the step's position polynomial, exact), reads the law
there once just on the side it came from (to finish the step) and once just on the side
it goes to (to start the next one), both at the same communication point
(phi +- ``EVENT_NUDGE``).  phi = 0 (it defines the deployment time) and the stops at
|phi| = pi/2 are events too; at a stop the fold's relative rate is reversed by a Newton
impact with the restitution ``ZFold.stop_restitution``.  ``events=False`` gives the
plain fixed-step master (the stops and phi = 0 still located) for comparison.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable, Optional, Union

import numpy as np

from ..kink.law import KinkLaw
from ..validation import check_positive
from .fmu import FMU
from .joints import FMUJoints, FoldJoints, LibraryJoints
from .model import HALF_PI, ZFold
from .results import Deployment, fold_potential

__all__ = ["deploy", "run", "joints_for", "LawChoice", "EVENT_NUDGE", "SETTLE_TOL", "SETTLE_T_MAX"]

#: One-sided evaluation of the law at an event: phi = breakpoint +- this [rad].
EVENT_NUDGE = 1e-12
#: Settled (damped runs): every |phi| within this [rad].
SETTLE_TOL = 0.01
#: The simulated time a damped run may take to settle, in units of ZFold.time_scale().
SETTLE_T_MAX = 60.0
#: Relative tolerance of the fixed-point iteration for the velocities.
_FIXED_POINT_TOL = 1e-15


def _first_crossing(c0: float, c1: float, c2: float, side: float, s_min: float = 1e-12):
    """Smallest s in (s_min, 1] where f(s) = c0 + c1 s + c2 s^2 passes from the side
    ``side`` (+1 or -1) of 0 to the other; None if it does not."""
    roots = []
    if c2 == 0.0:
        if c1 != 0.0:
            roots.append(-c0 / c1)
    else:
        disc = c1 * c1 - 4.0 * c2 * c0
        if disc < 0.0:
            return None
        sq = math.sqrt(disc)
        q = -0.5 * (c1 + math.copysign(sq, c1))
        if q != 0.0:
            roots += [q / c2, c0 / q]
        else:
            roots.append(0.0)
    best = None
    for r in roots:
        if s_min < r <= 1.0 and side * (c1 + 2.0 * c2 * r) < 0.0:
            if best is None or r < best:
                best = r
    return best


class _Events:
    """The event levels of phi (the stops, the law's breakpoints, 0), which are located,
    and on which side of each level every fold is."""

    def __init__(self, joints: FoldJoints, events: bool, phi0: np.ndarray) -> None:
        law_levels = sorted({0.0, *joints.breakpoints})
        self.levels = np.array([-HALF_PI, *law_levels, HALF_PI])
        kind = ["stop"] + ["law"] * len(law_levels) + ["stop"]
        self.zero_row = 1 + law_levels.index(0.0)
        kind[self.zero_row] = "zero"
        self.is_stop = np.array([k == "stop" for k in kind])
        self.located = np.array([events or k != "law" for k in kind])
        if np.any(phi0[None, :] == self.levels[:, None]):
            raise ValueError("phi0 is at a breakpoint of the law; move it")
        self.side = np.where(phi0[None, :] > self.levels[:, None], 1.0, -1.0)

    def first(self, phi: np.ndarray, dphi: np.ndarray, ddphi: np.ndarray, h: float):
        """The fraction s of the step h at which the first located crossing happens and
        the (level, fold) pairs that cross there (s = 1 and [] if none); the levels that
        are not located are passed over (their side flips)."""
        side = self.side
        c0 = phi[None, :] - self.levels[:, None]
        c1 = np.broadcast_to(h * dphi, c0.shape)
        c2 = np.broadcast_to(0.5 * h * h * ddphi, c0.shape)
        g1 = side * (c0 + c1 + c2)
        with np.errstate(divide="ignore", invalid="ignore"):
            se = np.where(c2 != 0.0, -c1 / (2.0 * c2), -1.0)
            gmin = side * (c0 - c1 * c1 / (4.0 * c2))
        cand = (g1 < 0.0) | ((se > 0.0) & (se < 1.0) & (gmin < 0.0))
        if not cand.any():
            return 1.0, []
        found = []
        for r, j in zip(*np.nonzero(cand)):
            s = _first_crossing(c0[r, j], c1[r, j], c2[r, j], side[r, j])
            if s is not None:
                found.append((s, r, j))
        for s, r, j in found:
            if not self.located[r]:
                side[r, j] = -side[r, j]
        found = [f for f in found if self.located[f[1]]]
        if not found:
            return 1.0, []
        s_first = min(f[0] for f in found)
        return s_first, [(r, j) for s, r, j in found if s <= s_first * (1.0 + 1e-9) + 1e-15]

    def sides_of(self, hits, phi1: np.ndarray):
        """phi at the end of an event step: on the side each hit fold came from
        (``approach``, to finish the step) and on the side it goes to (``depart``: the
        other side of a law level, back inside at a stop)."""
        approach, depart = phi1.copy(), phi1.copy()
        for r, j in hits:
            s = self.side[r, j]
            approach[j] = self.levels[r] + s * EVENT_NUDGE
            depart[j] = self.levels[r] + (s if self.is_stop[r] else -s) * EVENT_NUDGE
        return approach, depart


def _velocities(chain, S, v, a, hh, Mth, Minv, B, Q, c_damp: float, iterations: int):
    """dpsi1 by the trapezoidal rule, fixed point for the centripetal terms; the dampers'
    moment -c dpsi1 implicit: (I + h/2 c Mpsi^-1) v1 = v + h/2 (a + Mpsi^-1 (-M1 - S' B w^2))."""
    v1 = v + hh * a
    K = None
    if c_damp != 0.0:
        Mpsi = S.T @ Mth @ S
        K = np.linalg.solve(Mpsi + (0.5 * hh * c_damp) * np.eye(S.shape[0]), Mpsi)
    for _ in range(iterations):
        w = np.cumsum(v1)
        v1_new = v + 0.5 * hh * (a + chain.relative(Minv @ (Q - B @ (w * w))))
        if K is not None:
            v1_new = K @ v1_new
        done = np.max(np.abs(v1_new - v1)) <= _FIXED_POINT_TOL * (1.0 + np.max(np.abs(v1_new)))
        v1 = v1_new
        if done:
            break
    return v1


def _impact(S, Mth, v1: np.ndarray, j: int, restitution: float):
    """Newton impact of fold j at its stop: its relative rate reversed (times the
    restitution) by an impulse on that fold; the rates after and the energy lost."""
    Mpsi = S.T @ Mth @ S
    col = np.linalg.solve(Mpsi, np.eye(S.shape[0])[j])
    lam = -(1.0 + restitution) * v1[j] / col[j]
    w = np.cumsum(v1)
    T_before = 0.5 * float(w @ Mth @ w)
    v1 = v1 + lam * col
    w = np.cumsum(v1)
    return v1, T_before - 0.5 * float(w @ Mth @ w)


class _Record:
    """The histories at every communication point."""

    def __init__(self, psi, v, M) -> None:
        self.t, self.psi, self.v, self.M = [0.0], [psi.copy()], [v.copy()], [M.copy()]
        self.T, self.lost, self.damped = [0.0], [0.0], [0.0]

    def add(self, t, psi, v, M, T, lost, damped) -> None:
        self.t.append(t)
        self.psi.append(psi.copy())
        self.v.append(v.copy())
        self.M.append(M.copy())
        self.T.append(T)
        self.lost.append(lost)
        self.damped.append(damped)


class _Settling:
    """The settled test of a damped run and the progress fraction."""

    def __init__(self, zfold: ZFold, tol: float) -> None:
        self.zfold = zfold
        self.tol = tol
        self.law = KinkLaw(zfold.fold_tube, zfold.partition, method="table")
        self.e_band = float(fold_potential(zfold, self.law, tol))
        self.e_start = float(np.sum(fold_potential(zfold, self.law, zfold.initial_phi())))

    def energy(self, T: float, psi: np.ndarray) -> float:
        return T + float(np.sum(fold_potential(self.zfold, self.law, 0.5 * psi)))

    def settled(self, T: float, psi: np.ndarray) -> bool:
        return T <= self.e_band and bool(np.all(np.abs(psi) <= 2.0 * self.tol)) \
            and self.energy(T, psi) <= self.e_band

    def fall(self, T: float, psi: np.ndarray) -> float:
        """How far the energy has fallen from the start to the band, in [0, 1] (log scale)."""
        e_now = self.energy(T, psi)
        f = math.log(self.e_start / max(e_now, self.e_band)) / math.log(self.e_start / self.e_band)
        return min(max(f, 0.0), 1.0)


def _check_until(until: Optional[str], c_damp: float) -> str:
    if until is None:
        return "settled" if c_damp > 0.0 else "deployed"
    if until not in ("deployed", "settled"):
        raise ValueError(f"until must be 'deployed' or 'settled', got {until!r}")
    if until == "settled" and c_damp == 0.0:
        raise ValueError("until='settled' needs damping > 0: the undamped chain never settles")
    return until


def deploy(zfold: ZFold, law: FoldJoints, step: float, *, events: bool = True,
           t_max: Optional[float] = None, progress: Optional[Callable[[float, float], None]] = None,
           progress_every: int = 500, iterations: int = 4, until: Optional[str] = None,
           settle_tol: float = SETTLE_TOL) -> Deployment:
    """Deploy the z-fold from rest at ``zfold.initial_phi()`` until every fold has reached
    phi = 0 (``until="deployed"``, the default when undamped) or, with damping, until the
    chain has also settled (``until="settled"``, the default when damped; ``settle_tol``
    [rad]: the band of phi).  ``law``: the folds' laws; ``step``: the communication step
    h [s].  ``events=False``: the law's breakpoints are not located (the stops and
    phi = 0 always are).  ``t_max`` [s]: a run that has not deployed by then raises
    RuntimeError; one that has deployed but not settled stops there with ``settle_time``
    nan (default 20 ``time_scale()`` to deploy, ``SETTLE_T_MAX`` of them to settle).
    ``progress(fraction, t)`` is called every ``progress_every`` steps."""
    h = check_positive("step", step)
    chain = zfold.chain()
    nf = zfold.folds
    c_damp = zfold.damping_coefficient
    until = _check_until(until, c_damp)
    tol = check_positive("settle_tol", settle_tol)
    if not tol < zfold.phi0:
        raise ValueError(f"settle_tol = {settle_tol!r} rad must be below phi0 = {zfold.phi0!r}")
    settling = _Settling(zfold, tol) if until == "settled" else None
    if t_max is None:
        t_max = (SETTLE_T_MAX if settling else 20.0) * zfold.time_scale()
    S = np.tril(np.ones((nf, nf)))
    e_rest = zfold.stop_restitution

    psi = 2.0 * zfold.initial_phi()
    v = np.zeros(nf)
    M = law.start(0.5 * psi)
    a = chain.accelerations(psi, v, -M)
    ev = _Events(law, events, 0.5 * psi)
    zero_times = np.full(nf, np.nan)
    impacts, dissipated, damped = 0, 0.0, 0.0
    settle_time = math.nan
    rec = _Record(psi, v, M)
    t, steps, event_steps = 0.0, 0, 0
    wall0 = time.perf_counter()
    while np.isnan(zero_times).any() or (settling and math.isnan(settle_time)):
        if t > t_max:
            if not np.isnan(zero_times).any():
                break  # deployed, not settled by t_max: settle_time stays nan
            raise RuntimeError(f"not deployed by t = {t_max!r} s: folds {np.flatnonzero(np.isnan(zero_times)) + 1} "
                               f"have not reached phi = 0 (phi = {0.5 * psi})")
        s, hits = ev.first(0.5 * psi, 0.5 * v, 0.5 * a, h)
        hh = s * h if hits else h
        psi1 = psi + hh * v + 0.5 * hh * hh * a
        phi1 = 0.5 * psi1
        if hits:
            approach, depart = ev.sides_of(hits, phi1)
            M1 = law.advance(t, hh, approach)
        else:
            np.clip(phi1, -HALF_PI, HALF_PI, out=phi1)  # rounding only: the stops are located
            M1 = law.advance(t, hh, phi1)
        Mth, Minv, B = chain.terms(psi1)
        Q = chain.generalized(-M1)
        v1 = _velocities(chain, S, v, a, hh, Mth, Minv, B, Q, c_damp, iterations)
        if c_damp != 0.0:  # the dampers' work over the step, by the same trapezoidal rule
            damped += 0.5 * hh * c_damp * (float(v @ v) + float(v1 @ v1))
        t += hh
        M_dep = M1
        if hits:
            event_steps += 1
            for r, j in hits:
                if ev.is_stop[r]:
                    v1, lost = _impact(S, Mth, v1, j, e_rest)
                    dissipated += lost
                    impacts += 1
                else:
                    ev.side[r, j] = -ev.side[r, j]
                    if r == ev.zero_row and np.isnan(zero_times[j]):
                        zero_times[j] = t
            M_dep = law.reread(depart)
        w = np.cumsum(v1)
        tau_dep = -M_dep if c_damp == 0.0 else -M_dep - c_damp * v1
        a1 = chain.relative(Minv @ (chain.generalized(tau_dep) - B @ (w * w)))
        psi, v, a = psi1, v1, a1
        steps += 1
        T1 = 0.5 * float(w @ Mth @ w)
        rec.add(t, psi, v, M1, T1, dissipated, damped)
        deployed = not np.isnan(zero_times).any()
        if settling and deployed and math.isnan(settle_time) and settling.settled(T1, psi):
            settle_time = t
        if progress is not None and steps % progress_every == 0:
            frac = np.where(np.isnan(zero_times), 1.0 - np.minimum(np.abs(0.5 * psi) / zfold.phi0, 1.0), 1.0)
            frac = float(np.mean(frac))
            if settling:  # half for deploying, half for the energy's fall to the band's
                frac = 0.5 * frac + 0.5 * (settling.fall(T1, psi) if deployed else 0.0)
            progress(frac, t)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, t)
    return Deployment(zfold=zfold, law_name=law.name, step=h, events=events, t=np.array(rec.t),
                      psi=np.array(rec.psi), dpsi=np.array(rec.v), moments=np.array(rec.M),
                      kinetic=np.array(rec.T), dissipated=np.array(rec.lost), damping_work=np.array(rec.damped),
                      deploy_time=float(np.max(zero_times)), settle_time=settle_time, settle_tol=tol,
                      until=until, zero_times=zero_times, steps=steps, event_steps=event_steps,
                      impacts=impacts, fmu_calls=int(law.calls), wall_s=wall)


#: A law choice for :func:`run`: "library", an open :class:`FMU`, the path of an .fmu,
#: or a factory ``ZFold -> FoldJoints``.
LawChoice = Union[str, Path, FMU, Callable[[ZFold], FoldJoints]]


def joints_for(zfold: ZFold, law: LawChoice) -> FoldJoints:
    """The fold joints of ``zfold`` for a law choice (see :data:`LawChoice`).  A path
    opens the FMU for these joints only (closed with them); pass an :class:`FMU` to
    extract it once for many runs."""
    if isinstance(law, FMU):
        return FMUJoints(zfold, law)
    if isinstance(law, str) and law == "library":
        return LibraryJoints(zfold)
    if isinstance(law, (str, Path)):
        if Path(law).suffix != ".fmu":
            raise ValueError(f"law must be 'library', an .fmu path, an FMU or a factory; got {law!r}")
        return FMUJoints(zfold, FMU(law), owns_fmu=True)
    if callable(law):
        return law(zfold)
    raise ValueError(f"law must be 'library', an .fmu path, an FMU or a factory; got {law!r}")


def run(zfold: ZFold, law: LawChoice = "library", step: float = 1e-4, *, until: Optional[str] = None,
        **kw) -> Deployment:
    """One deployment case: ``zfold`` with the law ``law`` ("library": the library's
    table; an :class:`FMU` or .fmu path: one co-simulation instance per fold; or a
    factory ``ZFold -> FoldJoints``), communication step ``step`` [s], run until
    ``until`` ("deployed" or "settled"; default: settled when damped); the other keywords
    go to :func:`deploy`.  The joints are closed afterwards."""
    with joints_for(zfold, law) as joints:
        return deploy(zfold, joints, step, until=until, **kw)
