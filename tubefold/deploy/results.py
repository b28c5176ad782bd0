"""The result of a z-fold deployment (:class:`Deployment`: the histories at every
communication point, the energy balance) and the folds' potential (:func:`fold_potential`).

Energy: the kinetic energy equals the pressure's work ``p sum_j 2 (V_half(|phi_j|) -
V_half(|phi0|))`` (:meth:`Deployment.energy`); the law's own work (with the ramp)
differs from it only while a fold is inside the ramp, by at most ``2 M_w phi_reg`` a
fold.  With damping, kinetic energy + the dampers' work (``Deployment.damping_work``)
equals it; against the law's own work the balance closes to the integrator's error,
second order in the step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from ..kink.law import KinkLaw
from .model import ZFold

__all__ = ["Deployment", "fold_potential"]


@dataclass
class Deployment:
    """The result of :func:`deploy`: histories at every communication point."""

    zfold: ZFold
    law_name: str
    step: float
    events: bool
    t: np.ndarray
    psi: np.ndarray  # (points, folds)
    dpsi: np.ndarray
    moments: np.ndarray  # M of each fold at each point (the approach side at events)
    kinetic: np.ndarray
    dissipated: np.ndarray  # energy lost in the stops' impacts so far (0 for restitution 1)
    damping_work: np.ndarray  # energy dissipated by the joints' dampers so far (0 undamped)
    deploy_time: float
    settle_time: float  # first instant the chain is settled (nan: undamped, or not by t_max)
    settle_tol: float
    until: str  # "deployed" or "settled": where the run stopped
    zero_times: np.ndarray  # first instant each fold reached phi = 0
    steps: int
    event_steps: int
    impacts: int
    fmu_calls: int
    wall_s: float
    _volume_law: Optional[KinkLaw] = field(default=None, repr=False)

    @property
    def phi(self) -> np.ndarray:
        return 0.5 * self.psi

    @property
    def final_phi(self) -> np.ndarray:
        return 0.5 * self.psi[-1]

    def _volumes(self) -> KinkLaw:
        if self._volume_law is None:
            self._volume_law = KinkLaw(self.zfold.fold_tube, self.zfold.partition, method="table")
        return self._volume_law

    def pressure_work(self, phi: Optional[np.ndarray] = None) -> np.ndarray:
        """p sum_folds 2 (V_half(|phi|) - V_half(|phi0|)) [J] at each point (or at ``phi``)."""
        law = self._volumes()
        phi = self.phi if phi is None else np.atleast_2d(phi)
        x = np.minimum(np.abs(phi), law.phi_max)
        v0 = law.volume(np.abs(self.zfold.initial_phi()))
        return self.zfold.pressure * 2.0 * np.sum(law.volume(x) - v0, axis=-1)

    def law_work(self, phi: Optional[np.ndarray] = None) -> np.ndarray:
        """The work of the regularized joint law (the ramp below phi_reg) [J]."""
        z = self.zfold
        law = self._volumes()
        phi = self.phi if phi is None else np.atleast_2d(phi)
        x = np.minimum(np.abs(phi), law.phi_max)
        r = z.phi_reg
        m_reg = law.moment(r)
        xv = np.maximum(x, r)
        # potential P with P' = M: -p V_half above phi_reg, the ramp's parabola below
        pot = -z.pressure * law.volume(xv) - np.where(x < r, m_reg * (r * r - x * x) / (2.0 * r), 0.0)
        pot0 = -z.pressure * law.volume(np.abs(z.initial_phi()))
        return 2.0 * np.sum(pot0 - pot, axis=-1)

    @property
    def settled(self) -> bool:
        """Whether the run reached the settled state (damped runs only)."""
        return bool(np.isfinite(self.settle_time))

    def mechanical_energy(self) -> np.ndarray:
        """T + sum_j V(phi_j) [J] at each point: the kinetic energy plus the folds'
        potential above straight (:func:`fold_potential`), what is left to dissipate."""
        return self.kinetic + np.sum(fold_potential(self.zfold, self._volumes(), self.phi), axis=-1)

    @property
    def band_energy(self) -> float:
        """V(settle_tol) [J]: settled once :meth:`mechanical_energy` is below it."""
        return float(fold_potential(self.zfold, self._volumes(), self.settle_tol))

    def energy(self) -> dict:
        """Kinetic energy plus the energy lost in the stops (0 for restitution 1) plus the
        work dissipated by the joints' dampers (0 undamped), against the pressure's work
        at the end, and against the regularized law's work."""
        T = float(self.kinetic[-1] + self.dissipated[-1] + self.damping_work[-1])
        Wp = float(self.pressure_work()[-1])
        Wl = float(self.law_work()[-1])
        W_run = self.law_work()
        return {
            "kinetic_J": float(self.kinetic[-1]),
            "dissipated_J": float(self.dissipated[-1]),
            "damping_J": float(self.damping_work[-1]),
            "pressure_work_J": Wp,
            "law_work_J": Wl,
            "rel_error": abs(T - Wp) / Wp,
            "rel_error_law": abs(T - Wl) / Wl,
            "max_rel_error_law": float(np.max(np.abs(self.kinetic + self.dissipated + self.damping_work - W_run))
                                       / Wl),
        }

    def summary(self) -> dict:
        """The main numbers; ``settle_time_s`` is None when undamped (or not settled)."""
        return {
            "deploy_time_s": float(self.deploy_time),
            "energy_rel_error": float(self.energy()["rel_error"]),
            "final_phi": [float(x) for x in self.final_phi],
            "steps": int(self.steps),
            "fmu_calls": int(self.fmu_calls),
            "wall_s": float(self.wall_s),
            "settle_time_s": float(self.settle_time) if self.settled else None,
        }

    def at(self, times: Sequence[float]) -> np.ndarray:
        """psi at the communication points nearest to ``times``."""
        idx = np.clip(np.searchsorted(self.t, times), 0, self.t.size - 1)
        return self.psi[idx]


def fold_potential(zfold: ZFold, law: KinkLaw, phi) -> np.ndarray:
    """V(phi) = 2 int_0^|phi| M dphi' [J], the regularized law's potential of one fold
    (both halves) above the straight fold, for each phi (``law``: the fold's KinkLaw).
    Above phi_reg it is the ramp's m_reg phi_reg / 2 plus p (V_half(phi_reg) - V_half(|phi|))."""
    x = np.minimum(np.abs(np.asarray(phi, dtype=float)), law.phi_max)
    r = zfold.phi_reg
    m_reg = law.moment(r)
    xv = np.maximum(x, r)
    above = 0.5 * m_reg * r + zfold.pressure * (law.volume(r) - law.volume(xv))
    return 2.0 * np.where(x < r, 0.5 * m_reg * x * x / r, above)

