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
from .kernel import ChainKernel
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
        (:meth:`_Bracket.near`) are tested: no other can be crossed."""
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
                    x = _first_crossing(c0, c1, c2, sd)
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

    def __init__(self, ev: _Events) -> None:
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


def _impact(Mth: np.ndarray, v1: np.ndarray, j: int, restitution: float):
    """Newton impact of fold j at its stop: its relative rate reversed (times the
    restitution) by an impulse on that fold; the rates after and the energy lost
    (Mth: the mass matrix in the absolute angles)."""
    S = np.tril(np.ones(Mth.shape))
    Mpsi = S.T @ Mth @ S
    col = np.linalg.solve(Mpsi, np.eye(S.shape[0])[j])
    lam = -(1.0 + restitution) * v1[j] / col[j]
    w = np.cumsum(v1)
    T_before = 0.5 * float(w @ Mth @ w)
    v1 = v1 + lam * col
    w = np.cumsum(v1)
    return v1, T_before - 0.5 * float(w @ Mth @ w)


class _Record:
    """The histories at every communication point, in lists (arrays at the end)."""

    def __init__(self, psi: list, v: list, M: list) -> None:
        self.t, self.lost, self.damped = [], [], []
        self.psi, self.v, self.M = [], [], []
        self.add(0.0, psi, v, M, 0.0, 0.0)

    def add(self, t: float, psi: list, v: list, M, lost: float, damped: float) -> None:
        self.t.append(t)
        self.psi.extend(psi)
        self.v.extend(v)
        self.M.extend(M)
        self.lost.append(lost)
        self.damped.append(damped)

    def arrays(self) -> dict:
        k = len(self.t)
        out = {name: np.array(getattr(self, name), dtype=float) for name in ("t", "lost", "damped")}
        out.update({name: np.array(getattr(self, name), dtype=float).reshape(k, -1) for name in ("psi", "v", "M")})
        return out


class _Settling:
    """The settled test of a damped run and the progress fraction.

    The energy test needs the folds' potential V, an array evaluation of the law's
    volume; V grows with |phi| (V' = 2 |M|), so its values on a grid of ``GRID`` steps
    over the band [0, tol] bound it from below, and a state whose T plus that bound
    exceeds the band's energy is not settled without the exact sum (the same decision:
    only those not rejected are tested exactly)."""

    GRID = 64

    def __init__(self, zfold: ZFold, tol: float) -> None:
        self.zfold = zfold
        self.tol = tol
        self.law = KinkLaw(zfold.fold_tube, zfold.partition, method="table")
        self.e_band = float(fold_potential(zfold, self.law, tol))
        self.e_start = float(np.sum(fold_potential(zfold, self.law, zfold.initial_phi())))
        self._v_grid = fold_potential(zfold, self.law, np.linspace(0.0, tol, self.GRID + 1)).tolist()
        self._per_rad = self.GRID / tol

    def energy(self, T: float, psi) -> float:
        """T + sum_j V(phi_j) [J] (T [J], psi the folds' relative angles [rad])."""
        return T + float(np.sum(fold_potential(self.zfold, self.law, 0.5 * np.asarray(psi))))

    def settled(self, psi: list, kinetic: Callable[[], float]) -> bool:
        """The relative angles psi [rad] and ``kinetic()`` the kinetic energy T [J] (called
        only when the band holds): every |phi| <= tol and T + sum V <= V(tol)."""
        tol, grid, per_rad = self.tol, self._v_grid, self._per_rad
        for x in psi:
            if abs(0.5 * x) > tol:
                return False
        T = kinetic()
        if T > self.e_band:
            return False
        lower = T
        for x in psi:
            lower += grid[int(abs(0.5 * x) * per_rad)]  # <= V(phi) (to the rounding of the index)
        if lower > self.e_band * (1.0 + 1e-12):
            return False
        return self.energy(T, psi) <= self.e_band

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


def _positions(psi: list, v: list, a: list, hh: float, psi1: list, phi1: list) -> None:
    """psi1 = psi + hh v + hh^2/2 a and phi1 = psi1 / 2 at the end of a step hh [s]."""
    half_hh2 = 0.5 * hh * hh
    for i in range(len(psi)):
        x = psi[i] + v[i] * hh + a[i] * half_hh2
        psi1[i] = x
        phi1[i] = 0.5 * x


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


def _progress(zfold: ZFold, settling: Optional[_Settling], zero_times: list, psi: list, T: float,
              undeployed: int) -> float:
    """The fraction of the run done: the folds' approach to phi = 0 (deployed ones count 1);
    damped, half for that and half for the energy's fall to the band (T: kinetic energy [J])."""
    folds = [1.0 if not math.isnan(tz) else 1.0 - min(abs(0.5 * x) / zfold.phi0, 1.0)
             for tz, x in zip(zero_times, psi)]
    frac = sum(folds) / len(folds)
    if settling:
        frac = 0.5 * frac + 0.5 * (settling.fall(T, psi) if not undeployed else 0.0)
    return frac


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
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be an integer >= 1, got {iterations!r}")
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
    e_rest = zfold.stop_restitution

    psi0 = 2.0 * zfold.initial_phi()
    M = np.asarray(law.start(0.5 * psi0), dtype=float)
    a0 = chain.accelerations(psi0, np.zeros(nf), -M)
    ev = _Events(law, events, 0.5 * psi0)
    bracket = _Bracket(ev)
    kernel = ChainKernel(chain, c_damp)
    psi, v, a = psi0.tolist(), [0.0] * nf, a0.tolist()
    kernel.start(v, a)
    psi1, phi, phi1 = [0.0] * nf, [0.5 * x for x in psi], [0.0] * nf
    v1, a1 = [0.0] * nf, [0.0] * nf
    zero_times = [math.nan] * nf
    undeployed = nf
    impacts, dissipated, damped = 0, 0.0, 0.0
    vv = vv1 = 0.0  # |dpsi|^2 at the step's start and end
    settle_time = math.nan
    rec = _Record(psi, v, M.tolist())
    t, steps, event_steps = 0.0, 0, 0
    wall0 = time.perf_counter()
    while undeployed or (settling and math.isnan(settle_time)):
        if t > t_max:
            if not undeployed:
                break  # deployed, not settled by t_max: settle_time stays nan
            raise RuntimeError(f"not deployed by t = {t_max!r} s: folds {np.flatnonzero(np.isnan(zero_times)) + 1} "
                               f"have not reached phi = 0 (phi = {np.multiply(psi, 0.5)})")
        hh = h
        _positions(psi, v, a, hh, psi1, phi1)  # the end of a full step
        hits = []
        near, slack = bracket.near(phi, phi1, a, hh)
        if near:
            s, hits = ev.first(phi, [0.5 * x for x in v], [0.5 * x for x in a], h, near, slack)
            if hits:
                hh = s * h
                _positions(psi, v, a, hh, psi1, phi1)
            else:
                phi1 = [min(max(x, -HALF_PI), HALF_PI) for x in phi1]  # rounding only: the stops are located
            bracket.refresh()
        if hits:
            approach, depart = ev.sides_of(hits, phi1)
            M1 = law.advance(t, hh, approach)
        else:
            M1 = law.advance(t, hh, phi1)
        kernel.configure(psi1)
        kernel.velocities(M1, hh, iterations, v1)
        if c_damp != 0.0:  # the dampers' work over the step, by the same trapezoidal rule
            vv1 = sum([x * x for x in v1])
            damped += 0.5 * hh * c_damp * (vv + vv1)
        t += hh
        M_dep = M1
        if hits:
            event_steps += 1
            impacted = False
            for r, j in hits:
                if ev.is_stop[r]:
                    v_new, lost = _impact(chain.mass_matrix_theta(np.array(psi1)), np.array(v1), j, e_rest)
                    v1[:] = v_new.tolist()
                    vv1 = sum([x * x for x in v1])
                    dissipated += lost
                    impacts += 1
                    impacted = True
                else:
                    ev.side[j][r] = -ev.side[j][r]
                    if r == ev.zero_row and math.isnan(zero_times[j]):
                        zero_times[j] = t
                        undeployed -= 1
            if impacted:
                kernel.set_rates(v1)
            bracket.refresh()
            M_dep = law.reread(depart)
        kernel.accelerations(M_dep, v1, a1)
        psi, psi1 = psi1, psi
        phi, phi1 = phi1, phi
        v, v1 = v1, v
        a, a1 = a1, a
        vv = vv1
        steps += 1
        rec.add(t, psi, v, M1, dissipated, damped)
        if settling and not undeployed and math.isnan(settle_time):
            if settling.settled(psi, kernel.kinetic_energy):
                settle_time = t
        if progress is not None and steps % progress_every == 0:
            progress(_progress(zfold, settling, zero_times, psi, kernel.kinetic_energy(), undeployed), t)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, t)
    hist = rec.arrays()
    return Deployment(zfold=zfold, law_name=law.name, step=h, events=events, t=hist["t"],
                      psi=hist["psi"], dpsi=hist["v"], moments=hist["M"],
                      kinetic=_kinetic(chain, hist["psi"], hist["v"]), dissipated=hist["lost"],
                      damping_work=hist["damped"], deploy_time=float(np.max(zero_times)), settle_time=settle_time,
                      settle_tol=tol, until=until, zero_times=np.array(zero_times), steps=steps, event_steps=event_steps,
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
