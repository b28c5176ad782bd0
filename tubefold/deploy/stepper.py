"""One communication step of the z-fold master and its event location
(``docs/theory.md §10``, §13).

A step of size h from t (a "velocity Verlet" step for a configuration-dependent mass
matrix), state: the relative angles psi and their rates:

1. positions ``psi1 = psi + h dpsi + h^2/2 ddpsi`` (explicit: no law needed);
2. with a gas, the folds' volumes at ``phi1 = psi1/2`` and the gas advanced over the
   step with the volume linear in time, which gives the pressures p(t + h);
3. the law of each fold at phi1 and p(t + h) (for an FMU: set phi and p, doStep, get
   M): the angle at the end of the step is known before the step;
4. velocities by the trapezoidal rule, ``dpsi1 = dpsi + h/2 (ddpsi + ddpsi1)``, solved
   by fixed-point iteration for the velocity-dependent (centripetal) terms; no further
   law calls.  The dampers' moment ``-c dpsi1``, linear in dpsi1, is taken implicitly in
   this solve, so that stiff damping of the light outer folds costs no stability;
   gravity's forces depend on the configuration only.

Second order, one law evaluation per fold and step.  The law has jumps and kinks (its
``breakpoints``); a fixed step that strides over them is only first order.  So the
step is shortened to end where a fold reaches one of them (an event; the crossing
instant is the root of the step's position polynomial, exact), the law is read there
once just on the side the fold came from (to finish the step) and once just on the
side it goes to (to start the next one), both at the same communication point
(phi +- :data:`EVENT_NUDGE`).  phi = 0 (it defines the deployment time) and the stops
at |phi| = pi/2 are events too; at a stop the fold's relative rate is reversed by a
Newton impact with the scene's restitution.  ``events=False`` gives the plain
fixed-step master (the stops and phi = 0 still located) for comparison.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from .joints import FoldJoints
from .loads import FoldVolumes
from .mechanics import Chain, ChainKernel
from .scene import HALF_PI

__all__ = ["Stepper", "Events", "Bracket", "first_crossing", "sign_change", "EVENT_NUDGE"]

#: One-sided evaluation of the law at an event: phi = breakpoint +- this [rad].
EVENT_NUDGE = 1e-12
_NONE: tuple = ()


def first_crossing(c0: float, c1: float, c2: float, side: float, s_min: float = 1e-12):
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


def sign_change(f: Callable[[float], float], s_hi: float, f_lo: float, f_hi: float,
                tol: float = 1e-12) -> float:
    """The point just past the root of f in (0, s_hi], where f(0) = f_lo and f(s_hi) =
    f_hi have opposite signs: the upper end of the bracket, narrowed by the Illinois
    method (regula falsi with the stale end's value halved) to width ``tol`` or for 100
    iterations, so that f there is 0 or has f_hi's sign."""
    lo, hi, side = 0.0, s_hi, 0
    for _ in range(100):
        if hi - lo <= tol:
            break
        s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        fs = f(s)
        if (fs < 0.0) == (f_lo < 0.0):
            lo, f_lo = s, fs
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = s, fs
            if side == 1:
                f_lo *= 0.5
            side = 1
    return hi


class Events:
    """The event levels of phi (the stops, the law's breakpoints, 0), which are located,
    and on which side of each level every fold is."""

    def __init__(self, joints: FoldJoints, events: bool, phi0: np.ndarray) -> None:
        law_levels = sorted({0.0, *joints.breakpoints})
        self.levels = np.array([-HALF_PI, *law_levels, HALF_PI])
        self.level_list = self.levels.tolist()
        kind = ["stop"] + ["law"] * len(law_levels) + ["stop"]
        self.zero_row = 1 + law_levels.index(0.0)
        kind[self.zero_row] = "zero"
        self.is_stop = [k == "stop" for k in kind]
        self.located = [events or k != "law" for k in kind]
        if np.any(phi0[None, :] == self.levels[:, None]):
            raise ValueError("phi0 is at a breakpoint of the law; move it")
        #: side[j][r]: +1 if fold j is above level r, -1 below
        self.side = [[1.0 if p > lev else -1.0 for lev in self.level_list] for p in phi0.tolist()]

    def first(self, phi: np.ndarray, dphi: np.ndarray, ddphi: np.ndarray, h: float, folds, slack: float):
        """The fraction s of the step h at which the first located crossing happens and
        the (level, fold) pairs that cross there (s = 1 and [] if none); the levels that
        are not located are passed over (their side flips).  Only the ``folds`` given
        and the levels within ``slack`` of each one's range over the step
        (:meth:`Bracket.near`) are tested: no other can be crossed."""
        levels, side, located = self.level_list, self.side, self.located
        half_hh = 0.5 * h * h
        found = []
        for j, lo, hi in folds:
            p, c1, c2 = float(phi[j]), h * float(dphi[j]), half_hh * float(ddphi[j])
            sides = side[j]
            for r, lev in enumerate(levels):
                if not lo - slack <= lev <= hi + slack:
                    continue
                c0, sd = p - lev, sides[r]
                g1 = sd * (c0 + c1 + c2)
                vertex = c2 != 0.0 and 0.0 < -c1 / (2.0 * c2) < 1.0 and sd * (c0 - c1 * c1 / (4.0 * c2)) < 0.0
                if g1 < 0.0 or vertex:
                    x = first_crossing(c0, c1, c2, sd)
                    if x is not None:
                        found.append((r, j, x))
        found.sort()  # level by level, then fold by fold
        for r, j, x in found:
            if not located[r]:
                side[j][r] = -side[j][r]
        found = [(x, r, j) for r, j, x in found if located[r]]
        if not found:
            return 1.0, []
        s_first = min(f[0] for f in found)
        return s_first, [(r, j) for x, r, j in found if x <= s_first * (1.0 + 1e-9) + 1e-15]

    def sides_of(self, hits, phi1: list):
        """phi at the end of an event step: on the side each hit fold came from
        (``approach``, to finish the step) and on the side it goes to (``depart``: the
        other side of a law level, back inside at a stop)."""
        approach, depart = phi1.copy(), phi1.copy()
        for r, j in hits:
            s, level = self.side[j][r], self.level_list[r]
            approach[j] = level + s * EVENT_NUDGE
            depart[j] = level + (s if self.is_stop[r] else -s) * EVENT_NUDGE
        return approach, depart


class Bracket:
    """The fast test that a step crosses no level: each fold's nearest levels below and
    above (from the sides of :class:`Events`); a step whose position polynomial stays
    more than ``margin`` inside them crosses none.  The polynomial over the step lies
    within ``[min(phi, phi1) - e, max(phi, phi1) + e]``, ``e = |c2| / 4`` its largest
    distance from its chord (c2 = h^2/2 ddphi; the largest over the folds is used).
    The folds that come closer, and only the levels near their range, go to the exact
    test (:meth:`Events.first`): no other fold or level can be crossed, so the outcome
    is the exact test's on all of them."""

    margin = 1e-9  # [rad], far above the rounding of the exact test's coefficients

    def __init__(self, ev: Events) -> None:
        self.ev = ev
        self.refresh()

    def refresh(self) -> None:
        """The brackets from the events' sides (after a side changed)."""
        levels = self.ev.level_list
        above = [sides.count(1.0) for sides in self.ev.side]  # the levels below each fold
        self.lower = [levels[k - 1] for k in above]
        self.upper = [levels[k] for k in above]

    def near(self, phi: list, phi1: list, a: list, h: float):
        """The folds that may come within ``margin`` of their brackets over the step (a:
        the relative accelerations, ddphi = a / 2), as (fold, min, max of phi and phi1),
        and the slack e + margin around that range; ([], slack) if none."""
        slack = 0.0625 * h * h * max(map(abs, a)) + self.margin  # |c2| / 4 = h^2 |a| / 16
        for p0, p1, low, up in zip(phi, phi1, self.lower, self.upper):
            if p0 - low <= slack or p1 - low <= slack or up - p0 <= slack or up - p1 <= slack:
                break
        else:
            return [], slack
        near = []
        for j, (p0, p1, low, up) in enumerate(zip(phi, phi1, self.lower, self.upper)):
            lo, hi = (p0, p1) if p0 <= p1 else (p1, p0)
            if lo - low <= slack or up - hi <= slack:
                near.append((j, lo, hi))
        return near, slack


def _positions(psi: list, v: list, a: list, hh: float, psi1: list, phi1: list) -> None:
    """psi1 = psi + hh v + hh^2/2 a and phi1 = psi1 / 2 at the end of a step hh [s]."""
    half_hh2 = 0.5 * hh * hh
    for i in range(len(psi)):
        x = psi[i] + v[i] * hh + a[i] * half_hh2
        psi1[i] = x
        phi1[i] = 0.5 * x


class Stepper:
    """The master's steps: the state (``t`` [s], ``psi`` [rad], ``v`` [rad/s], ``a``
    [rad/s^2] of the folds' relative rotation, lists), the laws ``joints`` at the
    pressures of ``pressure`` (:mod:`tubefold.deploy.loads`), the chain's ``kernel``.

    :meth:`step` advances one step (shortened to the first event); after it:
    ``M`` the folds' law moments used for the step's end (the approach side at an
    event) [N m], ``M_next`` those the next step starts from (the depart side), ``p``
    the folds' gauge pressures [Pa], ``volumes`` the folds' gas volumes (with a gas),
    ``hits`` the (level row, fold) pairs of the event it ended at ([] if none),
    ``approach``/``depart`` the angles of its two sides, ``v_before`` the rates before
    an impact (None if none), ``zero_hits`` the folds that crossed phi = 0.
    """

    def __init__(self, chain: Chain, joints: FoldJoints, pressure, volumes: FoldVolumes, phi0: np.ndarray,
                 *, step: float, c_damp: float, gravity=(0.0, 0.0), restitution: float = 1.0,
                 events: bool = True, iterations: int = 4) -> None:
        nf = chain.dof
        self.h, self.iterations, self.restitution = step, iterations, restitution
        self.joints, self.pressure, self.fold_volumes = joints, pressure, volumes
        self.ev = Events(joints, events, phi0)
        self.bracket = Bracket(self.ev)
        self.kernel = ChainKernel(chain, c_damp, gravity)
        psi0 = (2.0 * np.asarray(phi0, dtype=float)).tolist()
        start_phi = [0.5 * x for x in psi0]
        self.volumes = volumes.of(start_phi) if pressure.needs_volumes else None
        self.p = pressure.start(self.volumes[0] if self.volumes else None, start_phi)
        self._next_time = pressure.next_time(0.0)
        self._indicator = pressure.indicator(pressure.state) if pressure.needs_volumes else None
        self.gas_events = 0
        self.M = self.M_next = joints.start([0.5 * x for x in psi0], self.p)
        self.kernel.configure(psi0)
        a0 = [0.0] * nf
        self.kernel.start([0.0] * nf, a0)
        self.kernel.accelerations(self.M, [0.0] * nf, a0)
        self.t, self.psi, self.v, self.a = 0.0, psi0, [0.0] * nf, a0
        self.phi = [0.5 * x for x in psi0]
        self._psi1, self._phi1, self._v1, self._a1 = [0.0] * nf, [0.0] * nf, [0.0] * nf, [0.0] * nf
        self.hits: list = []
        self.approach = self.depart = None
        self.v_before: Optional[list] = None
        self.zero_hits: list = []
        self.steps = self.event_steps = self.impacts = 0

    def _choke(self, t: float, hh: float):
        """The step shortened to end where the orifice supply's choke indicator changes
        sign within it (an event: the flow's regime changes there): the root by the
        Illinois method on the step's fraction, the step ending just past it.  Returns
        the step, its hits (none: the root comes before them), its approach and depart
        angles (the shorter step's end)."""
        pr, fv = self.pressure, self.fold_volumes
        psi, v, a = self.psi, self.v, self.a
        psi1, phi1 = self._psi1, self._phi1

        def at(s: float) -> float:
            _positions(psi, v, a, s * hh, psi1, phi1)
            return pr.indicator(pr.trial(t, s * hh, fv.of(phi1)[0], phi1))

        hi = sign_change(at, 1.0, self._indicator, at(1.0))
        self.gas_events += 1
        hh *= hi
        _positions(psi, v, a, hh, psi1, phi1)
        return hh, [], phi1, phi1

    def step(self) -> None:
        """One step from the current point (module docstring)."""
        h, ev, kernel = self.h, self.ev, self.kernel
        psi, v, a, phi = self.psi, self.v, self.a, self.phi
        psi1, phi1, v1, a1 = self._psi1, self._phi1, self._v1, self._a1
        t = self.t
        if self._next_time - t < h:  # a time event of the supply
            h = self._next_time - t
        hh = h
        _positions(psi, v, a, hh, psi1, phi1)  # the end of a full step
        hits = []
        near, slack = self.bracket.near(phi, phi1, a, hh)
        if near:
            s, hits = ev.first(phi, [0.5 * x for x in v], [0.5 * x for x in a], h, near, slack)
            if hits:
                hh = s * h
                _positions(psi, v, a, hh, psi1, phi1)
            else:
                phi1 = [min(max(x, -HALF_PI), HALF_PI) for x in phi1]  # rounding only: the stops are located
            self.bracket.refresh()
        if hits:
            approach, depart = ev.sides_of(hits, phi1)
        else:
            approach = depart = phi1
        if self.volumes is not None:
            pr = self.pressure
            mark = pr.mark() if self._indicator is not None else None
            self.volumes = self.fold_volumes.of(approach)
            p1 = pr.advance(t, hh, self.volumes[0], approach)
            if self._indicator is not None:
                z1 = pr.indicator(pr.state)
                z0 = self._indicator
                if z0 != 0.0 and (z0 < 0.0) != (z1 < 0.0):  # the supply's regime changes in the step
                    pr.reset(mark)
                    hh, hits, approach, depart = self._choke(t, hh)
                    phi1 = approach  # the end of the shorter step
                    self.volumes = self.fold_volumes.of(approach)
                    p1 = pr.advance(t, hh, self.volumes[0], approach)
                    z1 = pr.indicator(pr.state)
                self._indicator = z1
            if t + hh >= self._next_time * (1.0 - 1e-12):
                self._next_time = pr.next_time(t + hh)
        else:
            p1 = self.p  # constant
        M1 = self.joints.advance(t, hh, approach, p1)
        kernel.configure(psi1)
        kernel.velocities(M1, hh, self.iterations, v1)
        t += hh
        M_dep = M1
        self.v_before = None
        zero_hits = _NONE
        if hits:
            zero_hits = []
            self.event_steps += 1
            for r, j in hits:
                if ev.is_stop[r]:
                    if self.v_before is None:
                        self.v_before = v1.copy()
                    kernel.impact(j, self.restitution, v1)
                    self.impacts += 1
                else:
                    ev.side[j][r] = -ev.side[j][r]
                    if r == ev.zero_row:
                        zero_hits.append(j)
            self.bracket.refresh()
            M_dep = self.joints.reread(depart, p1)
        kernel.accelerations(M_dep, v1, a1)
        self.psi, self._psi1 = psi1, psi
        self.phi, self._phi1 = phi1, phi
        self.v, self._v1 = v1, v
        self.a, self._a1 = a1, a
        self.t, self.p, self.M, self.M_next = t, p1, M1, M_dep
        self.hits, self.approach, self.depart, self.zero_hits = hits, approach, depart, zero_hits
        self.steps += 1
