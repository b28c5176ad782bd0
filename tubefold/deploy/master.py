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
from .joints import FMUJoints, FoldJoints, LibraryJoints, MEJoints
from .model import HALF_PI, ZFold
from .results import Deployment, fold_potential

__all__ = ["deploy", "run", "joints_for", "LawChoice", "INTERFACES", "EVENT_NUDGE", "SETTLE_TOL", "SETTLE_T_MAX"]

#: One-sided evaluation of the law at an event: phi = breakpoint +- this [rad].
EVENT_NUDGE = 1e-12
#: Settled (damped runs): every |phi| within this [rad].
SETTLE_TOL = 0.01
#: The simulated time a damped run may take to settle, in units of ZFold.time_scale().
SETTLE_T_MAX = 60.0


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

    def first(self, phi: np.ndarray, dphi: np.ndarray, ddphi: np.ndarray, h: float, folds, slack: float):
        """The fraction s of the step h at which the first located crossing happens and
        the (level, fold) pairs that cross there (s = 1 and [] if none); the levels that
        are not located are passed over (their side flips).  Only the ``folds`` given
        and the levels within ``slack`` of each one's range over the step
        (:meth:`_Bracket.near`) are tested: no other can be crossed."""
        levels, side, located = self.levels.tolist(), self.side, self.located
        half_hh = 0.5 * h * h
        found = []
        for j, lo, hi in folds:
            p, c1, c2 = float(phi[j]), h * float(dphi[j]), half_hh * float(ddphi[j])
            sides = side[:, j].tolist()
            for r, lev in enumerate(levels):
                if not lo - slack <= lev <= hi + slack:
                    continue
                c0, sd = p - lev, sides[r]
                g1 = sd * (c0 + c1 + c2)
                vertex = c2 != 0.0 and 0.0 < -c1 / (2.0 * c2) < 1.0 and sd * (c0 - c1 * c1 / (4.0 * c2)) < 0.0
                if g1 < 0.0 or vertex:
                    x = _first_crossing(c0, c1, c2, sd)
                    if x is not None:
                        found.append((r, j, x))
        found.sort()  # level by level, then fold by fold
        for r, j, x in found:
            if not located[r]:
                side[r, j] = -side[r, j]
        found = [(x, r, j) for r, j, x in found if located[r]]
        if not found:
            return 1.0, []
        s_first = min(f[0] for f in found)
        return s_first, [(r, j) for x, r, j in found if x <= s_first * (1.0 + 1e-9) + 1e-15]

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


class _Bracket:
    """The fast test that a step crosses no level: each fold's nearest levels below and
    above (from the sides of :class:`_Events`); a step whose position polynomial stays
    more than ``margin`` inside them crosses none.  The polynomial over the step lies
    within ``[min(phi, phi1) - e, max(phi, phi1) + e]``, ``e = |c2| / 4`` its largest
    distance from its chord (c2 = h^2/2 ddphi; the largest over the folds is used).
    The folds that come closer, and only the levels near their range, go to the exact
    test (:meth:`_Events.first`): no other fold or level can be crossed, so the outcome
    is the exact test's on all of them."""

    margin = 1e-9  # [rad], far above the rounding of the exact test's coefficients

    def __init__(self, ev: _Events, n: int) -> None:
        self.ev = ev
        self.lower, self.upper = np.empty(n), np.empty(n)
        self._lo, self._hi, self._d, self._e = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        self.refresh()

    def refresh(self) -> None:
        """The brackets from the events' sides (after a side changed)."""
        k = np.count_nonzero(self.ev.side > 0.0, axis=0)
        np.take(self.ev.levels, k - 1, out=self.lower)
        np.take(self.ev.levels, k, out=self.upper)

    def near(self, phi: np.ndarray, phi1: np.ndarray, a: np.ndarray, h: float):
        """The folds that may come within ``margin`` of their brackets over the step (a:
        the relative accelerations, ddphi = a / 2), as (fold, min, max of phi and phi1),
        and the slack e + margin around that range; ([], slack) if none."""
        lo, hi, d = self._lo, self._hi, self._d
        np.minimum(phi, phi1, out=lo)
        np.maximum(phi, phi1, out=hi)
        np.subtract(lo, self.lower, out=d)
        np.subtract(self.upper, hi, out=self._e)
        np.minimum(d, self._e, out=d)
        np.abs(a, out=self._e)
        slack = 0.0625 * h * h * max(self._e.tolist()) + self.margin  # |c2| / 4 = h^2 |a| / 16
        dist = d.tolist()
        if min(dist) > slack:
            return [], slack
        lo_l, hi_l = lo.tolist(), hi.tolist()
        return [(j, lo_l[j], hi_l[j]) for j, x in enumerate(dist) if x <= slack], slack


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
    """The histories at every communication point, in arrays grown by doubling."""

    def __init__(self, psi, v, M, capacity: int = 4096) -> None:
        n = psi.size
        self.size = 0
        self.t = np.empty(capacity)
        self.psi, self.v, self.M = np.empty((capacity, n)), np.empty((capacity, n)), np.empty((capacity, n))
        self.lost, self.damped = np.empty(capacity), np.empty(capacity)
        self.add(0.0, psi, v, M, 0.0, 0.0)

    def add(self, t, psi, v, M, lost, damped) -> None:
        i = self.size
        if i == self.t.size:
            for name in ("t", "psi", "v", "M", "lost", "damped"):
                old = getattr(self, name)
                grown = np.empty((2 * old.shape[0],) + old.shape[1:])
                grown[:i] = old
                setattr(self, name, grown)
        self.t[i] = t
        self.psi[i] = psi
        self.v[i] = v
        self.M[i] = M
        self.lost[i] = lost
        self.damped[i] = damped
        self.size = i + 1

    def arrays(self) -> dict:
        n = self.size
        return {name: getattr(self, name)[:n].copy() for name in ("t", "psi", "v", "M", "lost", "damped")}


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


class _Stepper:
    """The velocity and acceleration solve of one step, in the absolute angles' rates
    omega = cumsum(dpsi) and accelerations alpha, in preallocated arrays.

    Trapezoidal rule ``omega1 = omega + h/2 (alpha + alpha1)`` with ``M alpha1 = Q1 -
    B omega1^2 - c D omega1`` (D = S^-T S^-1: the dampers' moment -c dpsi on the
    absolute angles), so ``(M + h/2 c D) omega1 = M (omega + h/2 alpha) + h/2 (Q1 - B
    omega1^2)``: omega1 = c0 - (h/2) K B omega1^2 with K = (M + h/2 c D)^-1 (M^-1
    undamped), by ``iterations`` fixed-point iterations from omega + h alpha (each one
    gains a factor of about h |K B omega|, 1e-3 .. 1e-2 at h = 1e-4 s for the default
    tube: four leave about 1e-11 of omega1).
    """

    def __init__(self, chain, c_damp: float, iterations: int) -> None:
        self.terms = chain.terms_workspace()
        n = self.terms.n
        self.n, self.c, self.iterations = n, c_damp, iterations
        S = np.tril(np.ones((n, n)))
        Si = np.linalg.inv(S)
        self.D = Si.T @ Si  # tridiagonal
        self.c0, self.w1, self.sq, self.tmp = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        self.Ch, self.K = np.empty((n, n)), np.empty((n, n))

    def velocities(self, w: np.ndarray, alpha: np.ndarray, hh: float) -> np.ndarray:
        """omega1 (the stepper's buffer) for the terms at the step's end."""
        T = self.terms
        c0, w1, sq, tmp, Ch = self.c0, self.w1, self.sq, self.tmp, self.Ch
        half = 0.5 * hh
        if self.c == 0.0:
            np.add(alpha, T.y, out=c0)
            np.multiply(c0, half, out=c0)
            np.add(c0, w, out=c0)
            np.multiply(T.C, half, out=Ch)
        else:
            K = self.K
            np.multiply(self.D, half * self.c, out=K)
            np.add(K, T.M, out=K)
            K[:] = np.linalg.inv(K)
            np.multiply(alpha, half, out=tmp)
            np.add(tmp, w, out=tmp)
            T.M.dot(tmp, out=sq)
            np.multiply(T.Q, half, out=tmp)
            np.add(sq, tmp, out=sq)
            K.dot(sq, out=c0)
            K.dot(T.B, out=Ch)
            np.multiply(Ch, half, out=Ch)
        np.multiply(alpha, hh, out=w1)
        np.add(w1, w, out=w1)
        for _ in range(self.iterations):
            np.multiply(w1, w1, out=sq)
            Ch.dot(sq, out=tmp)
            np.subtract(c0, tmp, out=w1)
        return w1

    def accelerations(self, w1: np.ndarray, v1: np.ndarray, M_dep: np.ndarray, same_moments: bool,
                      out: np.ndarray) -> np.ndarray:
        """alpha1 = M^-1 (generalized(-M_dep - c v1) - B omega1^2) into ``out``
        (``same_moments``: M_dep is the step's M1, whose M^-1 Q is at hand)."""
        T = self.terms
        if self.c != 0.0:
            np.multiply(v1, self.c, out=self.tmp)
            np.add(self.tmp, M_dep, out=self.tmp)
            T.set_fold_moments(self.tmp)
            T.Minv.dot(T.Q, out=T.y)
        elif not same_moments:
            T.set_fold_moments(M_dep)
            T.Minv.dot(T.Q, out=T.y)
        np.multiply(w1, w1, out=self.sq)
        T.C.dot(self.sq, out=out)
        np.subtract(T.y, out, out=out)
        return out


def _relative(x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Absolute angles' rates or accelerations -> the relative ones, into ``out``."""
    out[0] = x[0]
    np.subtract(x[1:], x[:-1], out=out[1:])
    return out


def _kinetic(chain, psi: np.ndarray, dpsi: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """T = 1/2 omega' M_theta(psi) omega [J] at every recorded point (in chunks)."""
    A, J = chain.coupling, chain.inertias[1:]
    out = np.empty(psi.shape[0])
    for i in range(0, psi.shape[0], chunk):
        th = np.cumsum(psi[i:i + chunk], axis=1)
        w = np.cumsum(dpsi[i:i + chunk], axis=1)
        cs, sn = np.cos(th), np.sin(th)
        wc, ws = w * cs, w * sn
        out[i:i + chunk] = 0.5 * (np.einsum("ka,ab,kb->k", wc, A, wc) + np.einsum("ka,ab,kb->k", ws, A, ws)
                                  + (w * w) @ J)
    return out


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
    ``iterations``: the fixed-point iterations for the velocities each step.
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
    bracket = _Bracket(ev, nf)
    stepper = _Stepper(chain, c_damp, iterations)
    terms = stepper.terms
    w, alpha = np.cumsum(v), np.cumsum(a)
    alpha1 = np.empty(nf)
    psi1, phi, phi1 = np.empty(nf), 0.5 * psi, np.empty(nf)
    v1, a1, tmp = np.empty(nf), np.empty(nf), np.empty(nf)
    zero_times = np.full(nf, np.nan)
    undeployed = nf
    impacts, dissipated, damped = 0, 0.0, 0.0
    settle_time = math.nan
    rec = _Record(psi, v, M)
    t, steps, event_steps = 0.0, 0, 0
    wall0 = time.perf_counter()
    while undeployed or (settling and math.isnan(settle_time)):
        if t > t_max:
            if not undeployed:
                break  # deployed, not settled by t_max: settle_time stays nan
            raise RuntimeError(f"not deployed by t = {t_max!r} s: folds {np.flatnonzero(np.isnan(zero_times)) + 1} "
                               f"have not reached phi = 0 (phi = {0.5 * psi})")
        # positions at the end of a full step, psi + h v + h^2/2 a
        hh = h
        np.multiply(v, hh, out=psi1)
        np.multiply(a, 0.5 * hh * hh, out=tmp)
        np.add(psi, psi1, out=psi1)
        np.add(psi1, tmp, out=psi1)
        np.multiply(psi1, 0.5, out=phi1)
        hits = []
        near, slack = bracket.near(phi, phi1, a, hh)
        if near:
            s, hits = ev.first(phi, 0.5 * v, 0.5 * a, h, near, slack)
            if hits:
                hh = s * h
                np.multiply(v, hh, out=psi1)
                np.multiply(a, 0.5 * hh * hh, out=tmp)
                np.add(psi, psi1, out=psi1)
                np.add(psi1, tmp, out=psi1)
                np.multiply(psi1, 0.5, out=phi1)
            else:
                np.clip(phi1, -HALF_PI, HALF_PI, out=phi1)  # rounding only: the stops are located
            bracket.refresh()
        if hits:
            approach, depart = ev.sides_of(hits, phi1)
            M1 = law.advance(t, hh, approach)
        else:
            M1 = law.advance(t, hh, phi1)
        terms.update(psi1)
        terms.set_fold_moments(M1)
        terms.solve()
        w1 = stepper.velocities(w, alpha, hh)
        _relative(w1, v1)
        if c_damp != 0.0:  # the dampers' work over the step, by the same trapezoidal rule
            damped += 0.5 * hh * c_damp * (float(np.dot(v, v)) + float(np.dot(v1, v1)))
        t += hh
        M_dep = M1
        if hits:
            event_steps += 1
            impacted = False
            for r, j in hits:
                if ev.is_stop[r]:
                    v_new, lost = _impact(S, terms.M, v1, j, e_rest)
                    v1[:] = v_new
                    dissipated += lost
                    impacts += 1
                    impacted = True
                else:
                    ev.side[r, j] = -ev.side[r, j]
                    if r == ev.zero_row and np.isnan(zero_times[j]):
                        zero_times[j] = t
                        undeployed -= 1
            if impacted:
                np.cumsum(v1, out=w1)
            bracket.refresh()
            M_dep = law.reread(depart)
        stepper.accelerations(w1, v1, M_dep, not hits, alpha1)
        _relative(alpha1, a1)
        psi, psi1 = psi1, psi
        phi, phi1 = phi1, phi
        v, v1 = v1, v
        a, a1 = a1, a
        w[:] = w1  # w1 is the stepper's buffer
        alpha, alpha1 = alpha1, alpha
        steps += 1
        rec.add(t, psi, v, M1, dissipated, damped)
        if settling and not undeployed and math.isnan(settle_time):
            T1 = 0.5 * float(np.dot(w, terms.M @ w))
            if settling.settled(T1, psi):
                settle_time = t
        if progress is not None and steps % progress_every == 0:
            frac = np.where(np.isnan(zero_times), 1.0 - np.minimum(np.abs(0.5 * psi) / zfold.phi0, 1.0), 1.0)
            frac = float(np.mean(frac))
            if settling:  # half for deploying, half for the energy's fall to the band's
                T1 = 0.5 * float(np.dot(w, terms.M @ w))
                frac = 0.5 * frac + 0.5 * (settling.fall(T1, psi) if not undeployed else 0.0)
            progress(frac, t)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, t)
    hist = rec.arrays()
    return Deployment(zfold=zfold, law_name=law.name, step=h, events=events, t=hist["t"],
                      psi=hist["psi"], dpsi=hist["v"], moments=hist["M"],
                      kinetic=_kinetic(chain, hist["psi"], hist["v"]), dissipated=hist["lost"],
                      damping_work=hist["damped"], deploy_time=float(np.max(zero_times)), settle_time=settle_time,
                      settle_tol=tol, until=until, zero_times=zero_times, steps=steps, event_steps=event_steps,
                      impacts=impacts, fmu_calls=int(law.calls), wall_s=wall)


#: A law choice for :func:`run`: "library", an open :class:`FMU`, the path of an .fmu,
#: or a factory ``ZFold -> FoldJoints``.
LawChoice = Union[str, Path, FMU, Callable[[ZFold], FoldJoints]]
#: The FMI interfaces an FMU law may be driven through.
INTERFACES = ("co-simulation", "model-exchange")


def joints_for(zfold: ZFold, law: LawChoice, interface: str = "co-simulation") -> FoldJoints:
    """The fold joints of ``zfold`` for a law choice (see :data:`LawChoice`); an FMU is
    driven through ``interface`` ("co-simulation": :class:`FMUJoints`, "model-exchange":
    :class:`MEJoints`).  A path opens the FMU for these joints only (closed with them);
    pass an :class:`FMU` to extract it once for many runs."""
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
    "settled"; default: settled when damped); the other keywords go to :func:`deploy`.
    The joints are closed afterwards."""
    with joints_for(zfold, law, interface) as joints:
        return deploy(zfold, joints, step, until=until, **kw)
