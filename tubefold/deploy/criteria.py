"""When a z-fold deployment stops, and what it is watched for (``docs/theory.md §13``).

*Deployed* (:class:`Deployed`): each fold deploys at the first instant its phi reaches
0; the deployment time is the instant the last fold does (undamped, a fold that has
deployed swings on through the straight position).

*Settled* (:class:`Settled`, damped runs, which go on after the deployment until then):
the chain has come to rest at its static equilibrium phi_eq (straight without gravity;
under gravity the solution of the static moment balance, :func:`static_equilibrium`),
to the band ``settle_tol`` (default 0.01 rad): every fold has deployed, every
``|phi_j - phi_eq_j| <= settle_tol`` and the mechanical energy left above the
equilibrium, ``T + sum_j V(phi_j) + U_g - E_eq`` with V the regularized law's potential
of a fold (:func:`~tubefold.deploy.loads.fold_potential`) and U_g gravity's, is at most
the band's energy: ``V(settle_tol)`` without gravity (so that no fold can leave the
band again: the damped chain only loses energy), under gravity the least energy it
takes to move one fold from phi_eq to the band's edge.  The settling time is the first
communication point where it holds; the run stops there.

Watched, from the recorded histories: the *crossings* of segments (:func:`crossings`)
and the *collapse bound* at the clamp (:func:`collapse`).
"""
from __future__ import annotations

import math
from typing import Callable, Optional, Sequence

import numpy as np

from ..classic import COLLAPSE_MOMENT_FACTOR
from .joints import fold_laws
from .loads import fold_potential
from .mechanics import Chain
from .scene import ZFold

__all__ = ["Deployed", "Settled", "static_equilibrium", "crossings", "collapse", "SETTLE_TOL", "SETTLE_T_MAX",
           "NoEquilibrium"]

#: Settled (damped runs): every |phi - phi_eq| within this [rad].
SETTLE_TOL = 0.01
#: The simulated time a damped run may take to settle, in units of ZFold.time_scale().
SETTLE_T_MAX = 60.0


class NoEquilibrium(RuntimeError):
    """The chain has no static equilibrium near straight under its gravity."""


class Deployed:
    """Each fold's first instant at phi = 0 (``zero_times`` [s], nan until then)."""

    def __init__(self, folds: int) -> None:
        self.zero_times = [math.nan] * folds
        self.undeployed = folds

    def update(self, t: float, folds: Sequence[int]) -> None:
        """The ``folds`` crossed phi = 0 at ``t`` [s]."""
        for j in folds:
            if math.isnan(self.zero_times[j]):
                self.zero_times[j] = t
                self.undeployed -= 1

    @property
    def done(self) -> bool:
        return self.undeployed == 0

    @property
    def deploy_time(self) -> float:
        """The instant the last fold reached phi = 0 [s] (nan if not all have)."""
        return max(self.zero_times) if self.done else math.nan


def static_equilibrium(zfold: ZFold, chain: Chain, pressure: Optional[Sequence[float]] = None,
                       tol: float = 1e-13, iterations: int = 50) -> np.ndarray:
    """phi_eq [rad]: the folds' angles where the law's moments balance gravity's, the
    static moment balance ``-M_j(phi_j) + sum_{a>=j} k_a (e_a x g) = 0`` of each fold
    (docs/theory.md §13), by Newton's method from straight (the law's ramp makes it a
    smooth minimum there); ``pressure``: the folds' gauge pressures [Pa] (default the
    scene's).  NoEquilibrium if there is none near straight (gravity's moment at a fold
    beyond what the fold holds, about 2 M_w)."""
    law = fold_laws(zfold)
    n = chain.dof
    p = np.full(n, zfold.pressure) if pressure is None else np.asarray(pressure, dtype=float)
    gx, gy = zfold.gravity
    k = np.asarray(chain.k)
    psi = np.zeros(n)
    for _ in range(iterations):
        phi = 0.5 * psi
        if np.any(np.abs(phi) >= law.phi_reg):
            break
        th = np.cumsum(psi)
        q = k * (gy * np.cos(th) - gx * np.sin(th))  # gravity's k_a (e_a x g)
        dq = k * (-gy * np.sin(th) - gx * np.cos(th))
        G = np.cumsum(q[::-1])[::-1]  # sum over a >= j
        M = np.array([law.moment(float(x), float(pj)) for x, pj in zip(phi, p)])
        S = np.array([law.stiffness(float(x), float(pj)) for x, pj in zip(phi, p)])
        F = -M + G
        tail = np.cumsum(dq[::-1])[::-1]
        Jac = tail[np.maximum.outer(np.arange(n), np.arange(n))]
        Jac[np.diag_indices(n)] -= 0.5 * S
        step = np.linalg.solve(Jac, -F)
        psi = psi + step
        if np.max(np.abs(step)) <= tol * max(1.0, float(np.max(np.abs(psi)))):
            phi = 0.5 * psi
            if np.all(np.abs(phi) < law.phi_reg):
                return phi
            break
    raise NoEquilibrium(f"no static equilibrium near straight under gravity {zfold.gravity!r} m/s^2: gravity's "
                        "moment at a fold exceeds what the fold holds (about 2 M_w)")


class Settled:
    """The settled test of a damped run (module docstring) and the progress fraction.

    Without gravity the energy test uses the folds' potential on a grid of ``GRID``
    steps over the band [0, tol] as a lower bound first (V grows with |phi|), and the
    exact sum only for a state it does not reject (the same decision)."""

    GRID = 64

    def __init__(self, zfold: ZFold, chain: Chain, tol: float) -> None:
        self.zfold, self.chain, self.tol = zfold, chain, tol
        self.gravity = zfold.has_gravity
        self.e_band = float(fold_potential(zfold, tol))
        self.e_start = float(np.sum(fold_potential(zfold, zfold.initial_phi())))
        self._v_grid = fold_potential(zfold, np.linspace(0.0, tol, self.GRID + 1)).tolist()
        self._per_rad = self.GRID / tol
        self._eq_key = None
        self.phi_eq = np.zeros(zfold.folds)
        self.e_eq = 0.0

    def _equilibrium(self, p: Optional[list]) -> None:
        """phi_eq, E_eq and the band's energy at the pressures p (kept while every p stays
        within 1e-3 of the one they were found at: phi_eq, of order phi_reg M_g / M_w,
        moves by 1e-3 of itself, far below the band, and the band's energy by 1e-3 of
        itself)."""
        key = ("scene",) if p is None else tuple(p)
        old = self._eq_key
        if key == old or (p is not None and old is not None and old != ("scene",) and len(old) == len(key)
                          and all(abs(a - b) <= 1e-3 * abs(b) for a, b in zip(key, old))):
            return
        z, tol = self.zfold, self.tol
        self.phi_eq = static_equilibrium(z, self.chain, p)
        self.e_eq = self._potential(self.phi_eq, p)
        rises = []
        for j in range(z.folds):
            for s in (-1.0, 1.0):
                phi = self.phi_eq.copy()
                phi[j] += s * tol
                rises.append(self._potential(phi, p) - self.e_eq)
        self.e_band = min(rises)
        self._eq_key = key

    def _potential(self, phi: np.ndarray, p: Optional[list]) -> float:
        """sum_j V(phi_j) + U_g [J]."""
        v = float(np.sum(fold_potential(self.zfold, phi, p)))
        return v + float(self.chain.gravity_potential(2.0 * np.asarray(phi), self.zfold.gravity))

    def energy(self, T: float, psi, p: Optional[list] = None) -> float:
        """The mechanical energy left above the equilibrium [J] (T [J], psi the folds'
        relative angles [rad], p their pressures [Pa] (None: the scene's))."""
        if not self.gravity:
            return T + float(np.sum(fold_potential(self.zfold, 0.5 * np.asarray(psi), p)))
        self._equilibrium(p)
        return T + self._potential(0.5 * np.asarray(psi), p) - self.e_eq

    def settled(self, psi: list, kinetic: Callable[[], float], p: Optional[list] = None) -> bool:
        """The relative angles psi [rad] and ``kinetic()`` the kinetic energy T [J]
        (called only when the band holds), p the folds' pressures (None: constant at
        the scene's): every |phi - phi_eq| <= tol and the energy left <= the band's."""
        tol = self.tol
        if self.gravity:
            reach = tol + self.zfold.phi_reg  # |phi_eq| < phi_reg: a band edge no equilibrium passes
            for x in psi:
                if abs(0.5 * x) > reach:
                    return False
            try:
                self._equilibrium(p)
            except NoEquilibrium:
                return False
            for x, e in zip(psi, self.phi_eq.tolist()):
                if abs(0.5 * x - e) > tol:
                    return False
            T = kinetic()
            return T <= self.e_band and self.energy(T, psi, p) <= self.e_band
        for x in psi:
            if abs(0.5 * x) > tol:
                return False
        T = kinetic()
        if p is not None:
            e_band = float(fold_potential(self.zfold, tol, min(p)))
            return T <= e_band and self.energy(T, psi, p) <= e_band
        if T > self.e_band:
            return False
        grid, per_rad = self._v_grid, self._per_rad
        lower = T
        for x in psi:
            lower += grid[int(abs(0.5 * x) * per_rad)]  # <= V(phi) (to the rounding of the index)
        if lower > self.e_band * (1.0 + 1e-12):
            return False
        return self.energy(T, psi) <= self.e_band

    def fall(self, T: float, psi, p: Optional[list] = None) -> float:
        """How far the energy has fallen from the start to the band, in [0, 1] (log scale)."""
        try:
            e_now = self.energy(T, psi, p)
        except NoEquilibrium:
            return 0.0
        band = max(self.e_band, 1e-300)
        f = math.log(self.e_start / max(e_now, band)) / math.log(max(self.e_start, 2 * band) / band)
        return min(max(f, 0.0), 1.0)


# ------------------------------------------------------------------- watched afterwards
def _segment_distance(a0, a1, b0, b1) -> np.ndarray:
    """Distance between the 2D segments a0-a1 and b0-b1 (arrays (..., 2)), row-wise:
    0 where they cross, else the least of the four endpoint-to-segment distances."""
    def point_segment(p, s0, s1):
        d = s1 - s0
        dd = np.maximum(np.sum(d * d, axis=-1), 1e-300)
        u = np.clip(np.sum((p - s0) * d, axis=-1) / dd, 0.0, 1.0)
        return np.linalg.norm(s0 + u[..., None] * d - p, axis=-1)

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    da, db = a1 - a0, b1 - b0
    o1, o2 = cross(da, b0 - a0), cross(da, b1 - a0)
    o3, o4 = cross(db, a0 - b0), cross(db, a1 - b0)
    hit = (o1 * o2 < 0.0) & (o3 * o4 < 0.0)
    dist = np.minimum.reduce([point_segment(a0, b0, b1), point_segment(a1, b0, b1),
                              point_segment(b0, a0, a1), point_segment(b1, a0, a1)])
    return np.where(hit, 0.0, dist)


def crossings(chain: Chain, t: np.ndarray, psi: np.ndarray, radius: float) -> Optional[dict]:
    """The first crossing of two segments that are not neighbours, the segments as
    capsules of radius R0 = ``radius`` [m] about their axes (docs/theory.md §13): the
    first recorded instant a pair whose capsules had been apart (axes at least 2 R0
    from each other: the packed stack at the start, where every segment lies on its
    neighbours, counts once it has opened) comes within 2 R0; None if none does.
    ``{"time": t [s], "segments": [i, k] (1-based, segment 1 clamped), "distance": the
    axes' distance then [m]}``."""
    P = chain.points(psi)  # (records, n + 1, 2)
    n = P.shape[1] - 1
    best = None
    for i in range(n):
        for k in range(i + 2, n):
            d = _segment_distance(P[:, i], P[:, i + 1], P[:, k], P[:, k + 1])
            close = d < 2.0 * radius
            apart = np.flatnonzero(~close)
            if apart.size == 0:
                continue
            later = np.flatnonzero(close[apart[0]:]) + apart[0]
            if later.size and (best is None or later[0] < best[0]):
                best = (int(later[0]), i, k, float(d[later[0]]))
    if best is None:
        return None
    r, i, k, d = best
    return {"time": float(t[r]), "segments": [i + 1, k + 1], "distance": d}


def collapse(t: np.ndarray, base_moment: np.ndarray, wrinkling: np.ndarray) -> dict:
    """The base moment against Comer-Levy's bound 2 M_w(p(t)) for the straight tube at
    the clamp (``classic.COLLAPSE_MOMENT_FACTOR`` M_w; docs/theory.md §13, §11), at every
    record: ``first_time`` [s] the first instant |M_base| > 2 M_w (None if never; where
    p <= 0, M_w = 0 and any moment exceeds it), ``max_ratio`` the largest |M_base| /
    (2 M_w) where p > 0 (None if p is never > 0)."""
    bound = COLLAPSE_MOMENT_FACTOR * wrinkling
    M = np.abs(base_moment)
    over = np.flatnonzero(M > bound)
    pos = bound > 0.0
    ratio = float(np.max(M[pos] / bound[pos])) if np.any(pos) else None
    return {"first_time": float(t[over[0]]) if over.size else None, "max_ratio": ratio}
