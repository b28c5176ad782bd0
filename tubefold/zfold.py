"""Deployment of a z-folded pressurized tube: a planar chain of rigid segments whose
folds are joints with the kink law of Fay & Steele (2000) (``docs/theory-notes.md``,
"Joint law for a multibody model").

The model
---------
* ``n >= 3`` straight rigid segments of equal length ``L_seg``, radius ``R0``, joined
  by ``n - 1`` folds; segment 1 is clamped to a base (angle 0, its root at the
  origin); no gravity (space); an optional point mass at the free end.
* Segment inertia: a thin-walled cylindrical shell of wall areal density ``rho_A``
  [kg/m^2], open ends, no gas: ``m = 2 pi R0 L_seg rho_A``,
  ``J = m (L_seg^2 / 12 + R0^2 / 2)`` about its centre, for rotation in the plane (this
  is the thin-shell value about a diameter, exact for a thin wall).  The default
  ``rho_A = 0.30 kg/m^2`` is the paper's wall, "urethane covered fabric of thickness
  0.25 mm" (Sec. 2), at an assumed density of about 1200 kg/m^3 (polyurethane
  1.1-1.25 g/cm^3, nylon 1.14 g/cm^3); the paper gives no mass.  The gas is left out:
  in space its density is p / (R_gas T) = 0.08 kg/m^3 at 6900 Pa and 293 K, 0.4 % of the
  wall's mass per length for R0 = 30 mm.
* Fold j (between segments j and j+1) is a pin joint on the tube axis at the
  segments' junction.  Its relative rotation is ``psi_j = theta_{j+1} - theta_j =
  2 phi_j``, ``phi_j`` the kink angle of one half (the FMU's signed input), and its
  moment on the pair is ``tau_j = -M(phi_j)``, M odd and positive for phi > 0
  (restoring).  The factor: the pressure does the work ``-p d(2 V_half)`` when the fold
  moves (two halves per fold), and ``-p 2 dV_half = 2 M dphi = M dpsi`` with
  M = -p dV_half/dphi (Eq. 51): the moment conjugate to psi is M itself, not M/2.
  The kinematic offset of the kink (the term h(phi) of Eq. 49, of order R0) is left out
  of the positions; it does no work in the energy balance, which involves only phi.
* Tube length given to the law: ``L = L_seg``.  The fold between segments j and j+1
  owns the half of segment j and the half of segment j+1 next to it, so that each
  half of the paper's kinked tube (length L/2) is half a segment and the pieces of the
  tube that belong to different folds do not overlap.  M does not depend on L (only Q
  and delta do), but the kink region must fit in each half: ``L_seg / R0 >=`` the
  law's ``required_slenderness`` (``2 pi`` for the wrinkled and minimum-energy
  partitions up to pi/2), which is checked.  (L = 2 L_seg would let the kink regions of
  the two folds of a middle segment overlap while the law's own check still passed.)
* Start: every fold at ``|phi| = phi0`` (default pi/2 - 0.02, nearly flat), with
  alternating signs (a z-fold), at rest, and the pressure applied at t = 0.
* Contact: a fold cannot close beyond flat, ``|phi| = pi/2`` (the two segments lie on
  each other) is a stop.  Without it the reactions of the chain push inner folds past
  flat within the first tens of milliseconds (the law's domain ends there, and the FMU
  rejects such a phi).  At the stop the fold's relative rate is reversed by a Newton
  impact with restitution ``stop_restitution`` (default 1: elastic, no energy lost;
  with e < 1 the energy lost is recorded and enters the energy balance, and a fold
  pressed onto its stop may chatter).  Other contacts of the stack (between segments
  that are not neighbours, the tube's thickness) are not modelled: the segments are
  lines.
* Damping (optional, ``damping = zeta``, default 0: undamped): a viscous damper at every
  fold, the moment ``-c dpsi_j/dt`` on the pair, the same c at every fold (the folds are
  the same kink of the same wall: what would damp them, the wall's hysteresis as it
  wrinkles and unwrinkles, the gas pushed through the kink, belongs to the fold, not to
  what hangs beyond it; the model lumps it into one linear coefficient).  c is given
  as a damping ratio, ``c = 2 zeta sqrt(k J_1)``, with ``k = M_w / (pi/2)``
  (:attr:`ZFold.joint_stiffness`) the secant stiffness of a joint that carries 2 M_w
  over the fold's whole travel psi = pi -> 0 (k pi = 2 M_w; the law's M* tends to 2 as
  phi -> 0+ and stays between 0.8 and 3.4 on the way), and ``J_1`` the straight
  chain's inertia about the first fold (:attr:`ZFold.fold_inertia`), the largest a fold
  swings: zeta is the damping ratio of that slowest motion, the whole tube rocking
  about its root, which is what is left last.  A fold farther out swings less inertia
  and sees a larger ratio (the last one ``zeta sqrt(J_1 / J_last)``, 11 zeta for the
  6-segment tube), so its opening is close to quasi-static already for zeta of order
  0.5.  At fixed zeta, c scales as sqrt(M_w) ~ sqrt(p), so the damped deployment keeps
  the exact p^(-1/2) scaling of its times.  Near straight the law acts like a constant
  moment of about 2 M_w towards phi = 0 (a V-shaped potential), and viscous damping
  makes such a rocking die out exponentially, at a rate of order c / J_1.

The joint law at phi = 0
------------------------
The kink law is set-valued at phi = 0 (M jumps from 0 to 2 M_w).  The model uses the
regularization of TubeKink.fmu: for ``|phi| < phi_reg`` M is the chord
``M(phi_reg) phi / phi_reg`` (fmu_src/README.md), the same in the FMU-backed and the
library-backed law.  The result does not depend on ``phi_reg``: see
:func:`regularization_study` (the deployment time changes by far less than 0.5 % when
phi_reg is halved or doubled).

*Deployed*: each fold deploys at the first instant its phi reaches 0; the deployment
time is the instant the last fold does (the chain is undamped, so a fold that has
deployed swings on through the straight position; no instant has all folds straight
at once in general).

*Settled* (damped runs, which go on after the deployment until then): every fold has
deployed, every ``|phi_j| <= settle_tol`` (default 0.01 rad) and the mechanical energy
left, ``T + sum_j V(phi_j)`` with V the regularized law's potential of a fold above
straight (:func:`fold_potential`), is at most ``V(settle_tol)``, the potential of one
fold at the edge of that band.  The energy condition is what makes "every |phi_dot|
small" precise: the damped chain only loses energy (and an elastic stop keeps it), so
from that instant on no fold can leave the band again, and every rate is bounded by
``1/2 dpsi' M(psi) dpsi <= V(settle_tol)``.  The settling time ``settle_time`` is the
first communication point where it holds; the run stops there.  It is a threshold on an
energy that falls in steps, one per half-swing of the root fold (about 0.1 s at the end
for zeta = 0.5), so it is coarser than the deployment time: it converges with the step
(9e-6 on halving h = 5e-5 s), but halving or doubling phi_reg, which moves a fold's
regularized energy near straight by about M(phi_reg) phi_reg (5 % of V(0.01 rad) for
phi_reg = 1e-3), moves it by about 1 % (the deployment time by 1e-4).

Integration (the co-simulation master)
--------------------------------------
State: relative angles psi and their rates.  One communication step of size h from t
(a "velocity Verlet" step for a configuration-dependent mass matrix):

1. positions ``psi1 = psi + h dpsi + h^2/2 ddpsi`` (explicit: no law needed);
2. the law, for each fold's FMU: ``fmi2SetReal(phi = psi1/2)``, ``fmi2DoStep(t, h)``,
   ``fmi2GetReal(phi, M)``: the angle at the end of the step is known before the step
   (positions are explicit), and M depends on phi only (the FMU declares it, and
   computes its outputs from the current phi when they are read); a phi that the FMU
   rejects makes the doStep fail, and the phi read back must be the one set;
3. velocities by the trapezoidal rule, ``dpsi1 = dpsi + h/2 (ddpsi + ddpsi1)``, solved
   by fixed-point iteration for the velocity-dependent (centripetal) terms; no further
   law calls.  The dampers' moment ``-c dpsi1``, linear in dpsi1, is taken implicitly in
   this solve (``(M_psi + h/2 c I) dpsi1 = M_psi (dpsi + h/2 ddpsi) + h/2 (-M1 - S' B
   w1^2)``), so that stiff damping of the light outer folds costs no stability; its
   work over the step is the same trapezoidal rule, ``h/2 c (|dpsi|^2 + |dpsi1|^2)``.

Second order, one law evaluation per fold and step.  The law has jumps (at phi = 1 and
at the crossover angle for the minimum-energy partition, at phi = 1 for the straight
one) and kinks (at +-phi_reg); a fixed step that strides over them is only first order.
So the master, which knows where these angles are (:func:`law_breakpoints`, from the
law documented in fmu_src/README.md), shortens the step to end where a fold reaches
one of them (an event; the crossing instant is the root of the step's position
polynomial, exact), reads the law there once just on the side it came from (to finish
the step) and once just on the side it goes to (to start the next one), both at the
same communication point (phi +- 1e-12 rad).  phi = 0 (it defines the deployment
time) and the stops are events too.  ``events=False`` gives the plain fixed-step
master (the stops and phi = 0 still located) for comparison: at the default step its
deployment time changes by about 0.3 % on halving the step, against 1e-4 with events,
and shows no clean order.

Energy: the kinetic energy equals the pressure's work ``p sum_j 2 (V_half(|phi_j|) -
V_half(|phi0|))`` (:meth:`Deployment.energy`); the law's own work (with the ramp)
differs from it only while a fold is inside the ramp, by at most ``2 M_w phi_reg`` a
fold.  With damping, kinetic energy + the dampers' work (``Deployment.damping_work``)
equals it; against the law's own work the balance closes to 1.5e-6 at h = 1e-4 for
zeta = 0.5 and falls as h^2 (9.2e-6, 1.5e-6, 3.7e-7 at 2e-4, 1e-4, 5e-5).
"""
from __future__ import annotations

import dataclasses
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from .kink.law import PARTITIONS, KinkLaw, crossover_angle
from .tube import Tube, check_positive

__all__ = [
    "ZFold",
    "PlanarChain",
    "JointLaw",
    "LibraryJointLaw",
    "FMUJointLaw",
    "TubeKinkFMU",
    "Deployment",
    "deploy",
    "run",
    "law_breakpoints",
    "fold_potential",
    "check_damping_ratio",
    "convergence_study",
    "regularization_study",
    "pressure_scaling",
    "compare_laws",
    "DEFAULT_AREAL_DENSITY",
]

HALF_PI = 0.5 * math.pi
#: Wall areal density [kg/m^2]: 0.25 mm urethane-coated fabric (the paper's tube,
#: Sec. 2) at about 1200 kg/m^3 (an assumption: the paper gives no mass).
DEFAULT_AREAL_DENSITY = 0.30
#: One-sided evaluation of the law at an event: phi = breakpoint +- this [rad].
EVENT_NUDGE = 1e-12
#: Settled (damped runs): every |phi| within this [rad], see :func:`deploy`.
SETTLE_TOL = 0.01
#: The simulated time a damped run may take to settle, in units of ZFold.time_scale().
SETTLE_T_MAX = 60.0


# ----------------------------------------------------------------------------- the tube
def check_damping_ratio(value: object) -> float:
    """``value`` as a float if it is a finite real number >= 0 (the joints' damping ratio
    zeta); ValueError naming ``damping`` otherwise (strings and booleans included)."""
    msg = f"damping (the joints' damping ratio zeta) must be a finite number >= 0, got {value!r}"
    if isinstance(value, (str, bytes, bool)):
        raise ValueError(msg)
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(msg) from None
    if not (math.isfinite(x) and x >= 0.0):
        raise ValueError(msg)
    return x


@dataclass(frozen=True)
class ZFold:
    """A z-folded tube: geometry, wall, pressure, joint law and start angle (SI units).

    The defaults are the paper's tube (R0 = 30 mm, 1.38 m long, p = 6900 Pa) folded
    into 6 segments of 0.23 m (L_seg / R0 = 7.67 >= 2 pi, so the kink fits).
    ``damping``: the damping ratio zeta of the folds' viscous dampers (0: none; see
    :attr:`damping_coefficient` and the module docstring).
    """

    segments: int = 6
    radius: float = 0.03
    segment_length: float = 0.23
    pressure: float = 6900.0
    areal_density: float = DEFAULT_AREAL_DENSITY
    tip_mass: float = 0.0
    partition: str = "minimum-energy"
    phi_reg: float = 1e-3
    phi0: float = HALF_PI - 0.02
    stop_restitution: float = 1.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.segments, (int, np.integer)) or isinstance(self.segments, bool) \
                or self.segments < 3:
            raise ValueError(f"segments must be an integer >= 3, got {self.segments!r}")
        for name in ("radius", "segment_length", "pressure", "areal_density", "phi_reg", "phi0"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        tip = float(self.tip_mass)
        if not (math.isfinite(tip) and tip >= 0.0):
            raise ValueError(f"tip_mass must be finite and >= 0, got {self.tip_mass!r}")
        object.__setattr__(self, "tip_mass", tip)
        e = float(self.stop_restitution)
        if not 0.0 <= e <= 1.0:
            raise ValueError(f"stop_restitution must be in [0, 1], got {self.stop_restitution!r}")
        object.__setattr__(self, "stop_restitution", e)
        object.__setattr__(self, "damping", check_damping_ratio(self.damping))
        if self.partition not in PARTITIONS:
            raise ValueError(f"partition must be one of {', '.join(PARTITIONS)}; got {self.partition!r}")
        if not self.phi_reg < self.phi0:
            raise ValueError(f"phi_reg = {self.phi_reg!r} must be below phi0 = {self.phi0!r}")
        law = KinkLaw(self.fold_tube, self.partition, method="exact")  # checks domain and fit
        if not self.phi0 < HALF_PI:
            raise ValueError(f"phi0 = {self.phi0!r} rad: start below pi/2 (pi/2 is the stop, folded flat)")
        if self.phi0 > law.phi_max:
            raise ValueError(
                f"phi0 = {self.phi0!r} rad is beyond the {self.partition} partition's domain "
                f"({law.phi_max!r} rad for L_seg/R0 = {self.fold_tube.slenderness!r})")
        need = KinkLaw.required_slenderness(self.partition, law.phi_max)
        if self.fold_tube.slenderness < need:  # pragma: no cover - KinkLaw raised already
            raise ValueError(f"segment too short for the kink: L_seg/R0 < {need!r}")

    def replace(self, **changes) -> "ZFold":
        return dataclasses.replace(self, **changes)

    @property
    def folds(self) -> int:
        return self.segments - 1

    @property
    def fold_tube(self) -> Tube:
        """The tube the kink law of each fold sees: L = L_seg (half a segment on each side)."""
        return Tube(radius=self.radius, length=self.segment_length, pressure=self.pressure)

    @property
    def segment_mass(self) -> float:
        """m = 2 pi R0 L_seg rho_A [kg]."""
        return 2.0 * math.pi * self.radius * self.segment_length * self.areal_density

    @property
    def segment_inertia(self) -> float:
        """J = m (L_seg^2/12 + R0^2/2) [kg m^2]: thin cylindrical shell about a diameter."""
        return self.segment_mass * (self.segment_length ** 2 / 12.0 + self.radius ** 2 / 2.0)

    @property
    def wrinkling_moment(self) -> float:
        return self.fold_tube.wrinkling_moment

    def initial_phi(self) -> np.ndarray:
        """phi of each fold at the start: +phi0, -phi0, +phi0, ... (a z-fold)."""
        return self.phi0 * np.array([1.0 if j % 2 == 0 else -1.0 for j in range(self.folds)])

    def chain(self) -> "PlanarChain":
        n = self.segments
        return PlanarChain([self.segment_length] * n, [self.segment_mass] * n,
                           [self.segment_inertia] * n, self.tip_mass)

    def time_scale(self) -> float:
        """sqrt(J_chain / M_w): the time scale of the deployment [s] (J_chain: the straight
        chain's inertia about the base, without the clamped segment)."""
        L, n = self.segment_length, self.segments
        m, J = self.segment_mass, self.segment_inertia
        inertia = sum(J + m * ((k + 0.5) * L) ** 2 for k in range(1, n)) + self.tip_mass * (n * L) ** 2
        return math.sqrt(inertia / self.wrinkling_moment)

    @property
    def fold_inertia(self) -> float:
        """J_1 [kg m^2]: the inertia of the straight chain beyond the first fold (segments
        2..n and the tip mass) about that fold, the largest inertia a fold swings."""
        L, n = self.segment_length, self.segments
        m, J = self.segment_mass, self.segment_inertia
        return sum(J + m * ((k - 0.5) * L) ** 2 for k in range(1, n)) + self.tip_mass * ((n - 1) * L) ** 2

    @property
    def joint_stiffness(self) -> float:
        """k = M_w / (pi/2) [N m/rad]: the reference stiffness of a fold for its damping
        ratio, the secant of a joint that carries 2 M_w (the law's M* -> 2 as phi -> 0+,
        M* between 0.8 and 3.4 along the way) over the fold's whole travel psi = pi -> 0."""
        return self.wrinkling_moment / HALF_PI

    @property
    def damping_coefficient(self) -> float:
        """c = 2 zeta sqrt(k J_1) [N m s/rad], the viscous coefficient of every fold (its
        moment -c dpsi/dt): zeta = ``damping`` is the damping ratio of the oscillator of
        stiffness k (:attr:`joint_stiffness`) and inertia J_1 (:attr:`fold_inertia`), the
        first fold swinging the straight chain, the chain's slowest motion.  0 when
        undamped."""
        if self.damping == 0.0:
            return 0.0
        return 2.0 * self.damping * math.sqrt(self.joint_stiffness * self.fold_inertia)


# --------------------------------------------------------------------------- mechanics
class PlanarChain:
    """A planar open chain of rigid segments, segment 0 clamped (angle 0, root at the
    origin), the others joined by pin joints; coordinates: the relative angles psi.

    Segment k: length L_k, mass m_k, inertia J_k about its centre (at mid-length);
    optional point mass at the free end.  Absolute angles theta_k = sum_{j<k} psi_j.
    """

    def __init__(self, lengths: Sequence[float], masses: Sequence[float], inertias: Sequence[float],
                 tip_mass: float = 0.0) -> None:
        L = np.asarray(lengths, dtype=float)
        m = np.asarray(masses, dtype=float)
        J = np.asarray(inertias, dtype=float)
        if not (L.ndim == 1 and L.size >= 2 and L.shape == m.shape == J.shape):
            raise ValueError("lengths, masses and inertias must be 1-d of the same size >= 2")
        self.lengths, self.masses, self.inertias, self.tip_mass = L, m, J, float(tip_mass)
        n = L.size
        self.dof = n - 1
        # c[k, a]: d(centre of segment k)/d(theta_a) has length c[k, a] (moving a = 1..n-1)
        c = np.zeros((n, n))
        for k in range(n):
            c[k, :k] = L[:k]
            c[k, k] = 0.5 * L[k]
        c = c[:, 1:]
        A = (c.T * m) @ c + self.tip_mass * np.outer(L[1:], L[1:])
        self._A = A  # M_theta[a, b] = A[a, b] cos(theta_a - theta_b) + J_a delta_ab
        self._J = J[1:]

    # positions and velocities of the moving segments' absolute angles
    @staticmethod
    def absolute(psi: np.ndarray) -> np.ndarray:
        return np.cumsum(psi)

    def mass_matrix_theta(self, psi: np.ndarray) -> np.ndarray:
        th = np.cumsum(psi)
        cs, sn = np.cos(th), np.sin(th)
        M = self._A * (np.outer(cs, cs) + np.outer(sn, sn))
        M[np.diag_indices_from(M)] += self._J
        return M

    def mass_matrix(self, psi: np.ndarray) -> np.ndarray:
        """Mass matrix in the relative angles psi: S^T M_theta S, S lower-triangular ones."""
        S = np.tril(np.ones((self.dof, self.dof)))
        return S.T @ self.mass_matrix_theta(psi) @ S

    def kinetic_energy(self, psi: np.ndarray, dpsi: np.ndarray) -> float:
        w = np.cumsum(dpsi)
        return 0.5 * float(w @ self.mass_matrix_theta(psi) @ w)

    def _terms(self, psi: np.ndarray):
        th = np.cumsum(psi)
        cs, sn = np.cos(th), np.sin(th)
        cosd = np.outer(cs, cs) + np.outer(sn, sn)  # cos(theta_a - theta_b)
        sind = np.outer(sn, cs) - np.outer(cs, sn)  # sin(theta_a - theta_b)
        M = self._A * cosd
        M[np.diag_indices_from(M)] += self._J
        return M, np.linalg.inv(M), self._A * sind

    @staticmethod
    def _generalized(tau: np.ndarray) -> np.ndarray:
        """Joint moments -> forces on the absolute angles: Q_a = tau_a - tau_{a+1}."""
        q = np.array(tau, dtype=float)
        q[:-1] -= tau[1:]
        return q

    @staticmethod
    def _relative(ddtheta: np.ndarray) -> np.ndarray:
        dd = np.array(ddtheta)
        dd[1:] -= ddtheta[:-1]
        return dd

    def accelerations(self, psi: np.ndarray, dpsi: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddpsi from M_theta ddtheta + (A sin(theta_a - theta_b)) dtheta_b^2 = Q_theta."""
        _, Minv, B = self._terms(psi)
        w = np.cumsum(dpsi)
        return self._relative(Minv @ (self._generalized(tau) - B @ (w * w)))

    def points(self, psi: np.ndarray) -> np.ndarray:
        """Root, joints and free end of every segment, (n + 1) x 2 [m]."""
        th = np.concatenate([[0.0], np.cumsum(psi)])
        steps = self.lengths[:, None] * np.column_stack([np.cos(th), np.sin(th)])
        return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


# -------------------------------------------------------------------------- joint laws
def law_breakpoints(partition: str, phi_reg: float) -> tuple[float, ...]:
    """The positive kink angles where the regularized joint law is not smooth: the ramp's
    ends (phi_reg) and the jumps of M* (phi = 1 for the straight and minimum-energy
    partitions, the crossover angle for the minimum-energy one; phi = 1 is kept for the
    wrinkled one too, where the geometry changes)."""
    pts = [phi_reg, 1.0]
    if partition == "minimum-energy":
        pts.append(crossover_angle())
    return tuple(sorted(pts))


class JointLaw:
    """The laws of all folds of a z-fold, as a co-simulation master sees them.

    ``start(phi)`` gives M at t = 0; ``advance(t, h, phi)`` moves the law from t to
    t + h and gives M at phi (the folds' angles at t + h); ``reread(phi)`` gives M at
    other angles at the same communication point.  ``calls`` counts the FMI calls.
    """

    name = "law"
    calls = 0

    def __init__(self, zfold: ZFold) -> None:
        self.zfold = zfold
        self.folds = zfold.folds
        self.breakpoints = law_breakpoints(zfold.partition, zfold.phi_reg)

    def start(self, phi: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def advance(self, t: float, h: float, phi: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def reread(self, phi: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LibraryJointLaw(JointLaw):
    """The joint law from ``KinkLaw(method="table")`` called directly, with the FMU's
    ramp for |phi| < phi_reg."""

    name = "library"

    def __init__(self, zfold: ZFold) -> None:
        super().__init__(zfold)
        self.law = KinkLaw(zfold.fold_tube, zfold.partition, method="table")
        self._phi_reg = zfold.phi_reg
        self._slope = self.law.moment(float(zfold.phi_reg)) / zfold.phi_reg

    def moment(self, phi: float) -> float:
        x = abs(phi)
        m = self._slope * x if x < self._phi_reg else self.law.moment(x)
        return -m if phi < 0.0 else m

    def _eval(self, phi):
        return np.array([self.moment(float(p)) for p in phi])

    def start(self, phi):
        return self._eval(phi)

    def advance(self, t, h, phi):
        return self._eval(phi)

    def reread(self, phi):
        return self._eval(phi)


class TubeKinkFMU:
    """TubeKink.fmu, read and extracted once; makes FMU-backed joint laws."""

    def __init__(self, path: str | Path) -> None:
        from fmpy import extract, read_model_description

        self.path = Path(path)
        self.model_description = read_model_description(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.model_description.modelVariables}
        self.model_identifier = self.model_description.coSimulation.modelIdentifier
        self.directory = extract(str(self.path))
        self._instances = 0

    def joint_law(self, zfold: ZFold) -> "FMUJointLaw":
        return FMUJointLaw(self, zfold)

    def close(self) -> None:
        if self.directory is not None:
            shutil.rmtree(self.directory, ignore_errors=True)
            self.directory = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class FMUJointLaw(JointLaw):
    """One fmpy ``FMU2Slave`` instance of TubeKink.fmu per fold.

    Parameters set before initialization: p, R0, L = L_seg, partition, phi_reg; phi
    (the start angle) too.  Per communication step from t to t + h and fold:
    fmi2SetReal(phi(t + h)), fmi2DoStep(t, h), fmi2GetReal(phi, M).  The FMU rejects a
    bad phi at fmi2SetReal by keeping the old one and discarding the next fmi2DoStep;
    the phi read back with M guards the extra reads at an event, which have no doStep.
    """

    name = "FMU"

    def __init__(self, fmu: TubeKinkFMU, zfold: ZFold) -> None:
        from fmpy.fmi2 import FMU2Slave

        super().__init__(zfold)
        if fmu.directory is None:
            raise RuntimeError("the TubeKinkFMU is closed")
        vr = fmu.vr
        self._vr_phi, self._vr_out = [vr["phi"]], [vr["phi"], vr["M"]]
        self.calls = 0
        self.slaves = []
        self._closed = False
        phi0 = zfold.initial_phi()
        try:
            for j in range(self.folds):
                fmu._instances += 1
                s = FMU2Slave(guid=fmu.model_description.guid, unzipDirectory=fmu.directory,
                              modelIdentifier=fmu.model_identifier,
                              instanceName=f"fold{j + 1}_{fmu._instances}")
                s.instantiate()
                self.slaves.append(s)
                s.setupExperiment(startTime=0.0)
                s.enterInitializationMode()
                s.setReal([vr["p"], vr["R0"], vr["L"], vr["phi_reg"], vr["phi"]],
                          [zfold.pressure, zfold.radius, zfold.segment_length, zfold.phi_reg, float(phi0[j])])
                s.setInteger([vr["partition"]], [PARTITIONS.index(zfold.partition)])
                s.exitInitializationMode()
        except Exception:
            self.close()
            raise

    def _read(self, j: int, s, phi: float, t: float) -> float:
        got_phi, m = s.getReal(self._vr_out)
        if got_phi != phi:
            raise RuntimeError(f"TubeKink.fmu of fold {j + 1} rejected phi = {phi!r} rad at t = {t!r} s "
                               f"(it kept {got_phi!r})")
        return m

    def _reads(self, phi, t: float) -> np.ndarray:
        out = np.empty(self.folds)
        for j, s in enumerate(self.slaves):
            x = float(phi[j])
            s.setReal(self._vr_phi, [x])
            out[j] = self._read(j, s, x, t)
        self.calls += 2 * self.folds
        return out

    def start(self, phi):
        return self._reads(phi, 0.0)

    def advance(self, t, h, phi):
        from fmpy.fmi1 import FMICallException  # fmpy defines it there (fmi2 raises it too)

        out = np.empty(self.folds)
        vphi = self._vr_phi
        for j, s in enumerate(self.slaves):
            x = float(phi[j])
            s.setReal(vphi, [x])
            try:
                s.doStep(t, h)
            except FMICallException as exc:
                raise RuntimeError(f"TubeKink.fmu of fold {j + 1} refused the step at t = {t!r} s "
                                   f"(phi = {x!r} rad): {exc}") from exc
            out[j] = self._read(j, s, x, t + h)
        self.calls += 3 * self.folds
        self._t = t + h
        return out

    def reread(self, phi):
        return self._reads(phi, getattr(self, "_t", 0.0))

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            for s in self.slaves:
                try:
                    s.terminate()
                finally:
                    s.freeInstance()


# ------------------------------------------------------------------------- integration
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


def deploy(zfold: ZFold, law: JointLaw, step: float, *, events: bool = True,
           t_max: Optional[float] = None, progress: Optional[Callable[[float, float], None]] = None,
           progress_every: int = 500, iterations: int = 4, until: Optional[str] = None,
           settle_tol: float = SETTLE_TOL) -> Deployment:
    """Deploy the z-fold from rest at ``zfold.initial_phi()`` until every fold has reached
    phi = 0 (``until="deployed"``, the default when undamped) or, with damping, until the
    chain has also settled (``until="settled"``, the default when damped); see the
    module docstring for the scheme and for "settled" (``settle_tol``: the band of phi).
    ``step`` is the communication step h [s].  ``events=False``: the law's breakpoints
    are not located (the stops at |phi| = pi/2 always are).  ``t_max`` [s]: a run that
    has not deployed by then raises RuntimeError; one that has deployed but not settled
    stops there with ``settle_time`` nan (default 20 ``time_scale()`` to deploy,
    ``SETTLE_T_MAX`` of them to settle).  ``progress(fraction, t)`` is called every
    ``progress_every`` steps."""
    h = check_positive("step", step)
    chain = zfold.chain()
    nf = zfold.folds
    c_damp = zfold.damping_coefficient
    if until is None:
        until = "settled" if c_damp > 0.0 else "deployed"
    if until not in ("deployed", "settled"):
        raise ValueError(f"until must be 'deployed' or 'settled', got {until!r}")
    if until == "settled" and c_damp == 0.0:
        raise ValueError("until='settled' needs damping > 0: the undamped chain never settles")
    tol = check_positive("settle_tol", settle_tol)
    if not tol < zfold.phi0:
        raise ValueError(f"settle_tol = {settle_tol!r} rad must be below phi0 = {zfold.phi0!r}")
    settling = until == "settled"
    if t_max is None:
        t_max = (SETTLE_T_MAX if settling else 20.0) * zfold.time_scale()
    if settling:  # the settled state: T + sum V(phi_j) <= V(settle_tol)
        pot_law = KinkLaw(zfold.fold_tube, zfold.partition, method="table")
        e_band = float(fold_potential(zfold, pot_law, tol))
        e_start = float(np.sum(fold_potential(zfold, pot_law, zfold.initial_phi())))
    # event levels of phi: the law's breakpoints (signed), 0, and the stops at +-pi/2
    law_levels = sorted({0.0, *law.breakpoints, *(-b for b in law.breakpoints)})
    levels = np.array([-HALF_PI, *law_levels, HALF_PI])
    kind = np.array(["stop"] + ["law"] * len(law_levels) + ["stop"], dtype=object)
    zero_row = 1 + law_levels.index(0.0)
    kind[zero_row] = "zero"
    located = np.array([events or k != "law" for k in kind])
    S = np.tril(np.ones((nf, nf)))
    e_rest = zfold.stop_restitution

    psi = 2.0 * zfold.initial_phi()
    v = np.zeros(nf)
    M = law.start(0.5 * psi)
    a = chain.accelerations(psi, v, -M)
    if np.any(0.5 * psi[None, :] == levels[:, None]):
        raise ValueError("phi0 is at a breakpoint of the law; move it")
    side = np.where(0.5 * psi[None, :] > levels[:, None], 1.0, -1.0)
    zero_times = np.full(nf, np.nan)
    impacts, dissipated, damped = 0, 0.0, 0.0
    settle_time = math.nan
    e_mech = math.inf

    ts, psis, vs, Ms, Ts, Ds, Cs = [0.0], [psi.copy()], [v.copy()], [M.copy()], [0.0], [0.0], [0.0]
    t, steps, event_steps = 0.0, 0, 0
    wall0 = time.perf_counter()
    while np.isnan(zero_times).any() or (settling and math.isnan(settle_time)):
        if t > t_max:
            if not np.isnan(zero_times).any():
                break  # deployed, not settled by t_max: settle_time stays nan
            raise RuntimeError(f"not deployed by t = {t_max!r} s: folds {np.flatnonzero(np.isnan(zero_times)) + 1} "
                               f"have not reached phi = 0 (phi = {0.5 * psi})")
        hh = h
        phi, dphi, ddphi = 0.5 * psi, 0.5 * v, 0.5 * a
        # crossings of the levels within the step: roots of the position polynomial
        c0 = phi[None, :] - levels[:, None]
        c1 = np.broadcast_to(h * dphi, c0.shape)
        c2 = np.broadcast_to(0.5 * h * h * ddphi, c0.shape)
        g1 = side * (c0 + c1 + c2)
        with np.errstate(divide="ignore", invalid="ignore"):
            se = np.where(c2 != 0.0, -c1 / (2.0 * c2), -1.0)
            gmin = side * (c0 - c1 * c1 / (4.0 * c2))
        cand = (g1 < 0.0) | ((se > 0.0) & (se < 1.0) & (gmin < 0.0))
        hits = []
        if cand.any():
            found = []
            for r, j in zip(*np.nonzero(cand)):
                s = _first_crossing(c0[r, j], c1[r, j], c2[r, j], side[r, j])
                if s is not None:
                    found.append((s, r, j))
            for s, r, j in [f for f in found if not located[f[1]]]:  # not located: pass over
                side[r, j] = -side[r, j]
            found = [f for f in found if located[f[1]]]
            if found:
                s_first = min(f[0] for f in found)
                hits = [(r, j) for s, r, j in found if s <= s_first * (1.0 + 1e-9) + 1e-15]
                hh = s_first * h
        psi1 = psi + hh * v + 0.5 * hh * hh * a
        phi1 = 0.5 * psi1
        if hits:
            approach, depart = phi1.copy(), phi1.copy()
            for r, j in hits:
                approach[j] = levels[r] + side[r, j] * EVENT_NUDGE
                # law levels: the other side; stops: back inside
                depart[j] = levels[r] + (side[r, j] if kind[r] == "stop" else -side[r, j]) * EVENT_NUDGE
            M1 = law.advance(t, hh, approach)
        else:
            np.clip(phi1, -HALF_PI, HALF_PI, out=phi1)  # rounding only: the stops are located
            M1 = law.advance(t, hh, phi1)
        # trapezoidal velocities, fixed point for the centripetal terms
        Mth, Minv, B = chain._terms(psi1)
        Q = chain._generalized(-M1)
        v1 = v + hh * a
        if c_damp == 0.0:
            for _ in range(iterations):
                w = np.cumsum(v1)
                v1_new = v + 0.5 * hh * (a + chain._relative(Minv @ (Q - B @ (w * w))))
                done = np.max(np.abs(v1_new - v1)) <= 1e-15 * (1.0 + np.max(np.abs(v1_new)))
                v1 = v1_new
                if done:
                    break
        else:
            # the dampers' moment -c v1 at the end of the step, implicit (it is linear in
            # v1): (I + h/2 c Mpsi^-1) v1 = v + h/2 (a + Mpsi^-1 (-M1 - S' B w^2)), where
            # Mpsi^-1 tau = relative(Minv generalized(tau)); so v1 = (Mpsi + h/2 c I)^-1 Mpsi (...)
            Mpsi = S.T @ Mth @ S
            Kinv = np.linalg.solve(Mpsi + (0.5 * hh * c_damp) * np.eye(nf), Mpsi)
            for _ in range(iterations):
                w = np.cumsum(v1)
                v1_new = Kinv @ (v + 0.5 * hh * (a + chain._relative(Minv @ (Q - B @ (w * w)))))
                done = np.max(np.abs(v1_new - v1)) <= 1e-15 * (1.0 + np.max(np.abs(v1_new)))
                v1 = v1_new
                if done:
                    break
            # the dampers' work over the step, by the same trapezoidal rule: h/2 c (|v|^2 + |v1|^2)
            damped += 0.5 * hh * c_damp * (float(v @ v) + float(v1 @ v1))
        t += hh
        if hits:
            event_steps += 1
            for r, j in hits:
                if kind[r] == "stop":  # Newton impact at the stop, restitution e
                    Mpsi = S.T @ Mth @ S
                    col = np.linalg.solve(Mpsi, np.eye(nf)[j])
                    lam = -(1.0 + e_rest) * v1[j] / col[j]
                    w = np.cumsum(v1)
                    T_before = 0.5 * float(w @ Mth @ w)
                    v1 = v1 + lam * col
                    w = np.cumsum(v1)
                    dissipated += T_before - 0.5 * float(w @ Mth @ w)
                    impacts += 1
                else:
                    side[r, j] = -side[r, j]
                    if r == zero_row and np.isnan(zero_times[j]):
                        zero_times[j] = t
            M_dep = law.reread(depart)
        else:
            M_dep = M1
        w = np.cumsum(v1)
        tau_dep = -M_dep if c_damp == 0.0 else -M_dep - c_damp * v1
        a1 = chain._relative(Minv @ (chain._generalized(tau_dep) - B @ (w * w)))
        psi, v, a = psi1, v1, a1
        steps += 1
        T1 = 0.5 * float(w @ Mth @ w)
        ts.append(t)
        psis.append(psi.copy())
        vs.append(v.copy())
        Ms.append(M1.copy())
        Ts.append(T1)
        Ds.append(dissipated)
        Cs.append(damped)
        deployed = not np.isnan(zero_times).any()
        if settling and deployed and math.isnan(settle_time) and T1 <= e_band and np.all(np.abs(psi) <= 2.0 * tol):
            e_mech = T1 + float(np.sum(fold_potential(zfold, pot_law, 0.5 * psi)))
            if e_mech <= e_band:
                settle_time = t
        if progress is not None and steps % progress_every == 0:
            frac = np.where(np.isnan(zero_times), 1.0 - np.minimum(np.abs(0.5 * psi) / zfold.phi0, 1.0), 1.0)
            frac = float(np.mean(frac))
            if settling:  # half for deploying, half for the energy's fall to the band's
                e_now = T1 + float(np.sum(fold_potential(zfold, pot_law, 0.5 * psi)))
                fall = math.log(e_start / max(e_now, e_band)) / math.log(e_start / e_band) if deployed else 0.0
                frac = 0.5 * frac + 0.5 * min(max(fall, 0.0), 1.0)
            progress(frac, t)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0, t)
    return Deployment(zfold=zfold, law_name=law.name, step=h, events=events, t=np.array(ts),
                      psi=np.array(psis), dpsi=np.array(vs), moments=np.array(Ms), kinetic=np.array(Ts),
                      dissipated=np.array(Ds), damping_work=np.array(Cs), deploy_time=float(np.max(zero_times)),
                      settle_time=settle_time, settle_tol=tol, until=until, zero_times=zero_times,
                      steps=steps, event_steps=event_steps, impacts=impacts, fmu_calls=int(law.calls),
                      wall_s=wall)


# -------------------------------------------------------------------------- the checks
LawFactory = Callable[[ZFold], JointLaw]


def run(zfold: ZFold, make_law: LawFactory, step: float, **kw) -> Deployment:
    """deploy() with a fresh law from ``make_law(zfold)``, closed afterwards."""
    with make_law(zfold) as law:
        return deploy(zfold, law, step, **kw)


def convergence_study(zfold: ZFold, make_law: LawFactory, step: float, levels: int = 3,
                      base: Optional[Deployment] = None, progress_for=None, **kw) -> dict:
    """Deployment time at steps h, h/2, h/4, ...: the relative change on each halving and
    the observed order log2(|T_h - T_h/2| / |T_h/2 - T_h/4|).  ``base``: the run at h,
    if made already; ``progress_for(h)``: a progress callback for the run at h."""
    steps = [step / 2 ** k for k in range(levels)]
    times = []
    for k, hk in enumerate(steps):
        if k == 0 and base is not None and base.step == hk:
            times.append(base.deploy_time)
            continue
        extra = {"progress": progress_for(hk)} if progress_for is not None else {}
        times.append(run(zfold, make_law, hk, **kw, **extra).deploy_time)
    changes = [abs(times[k + 1] - times[k]) / times[k + 1] for k in range(levels - 1)]
    orders = []
    for k in range(levels - 2):
        d1, d2 = abs(times[k] - times[k + 1]), abs(times[k + 1] - times[k + 2])
        orders.append(math.log2(d1 / d2) if d1 > 0 and d2 > 0 else float("nan"))
    return {"steps": steps, "deploy_times": times, "rel_changes": changes, "orders": orders}


def regularization_study(zfold: ZFold, make_law: LawFactory, step: float, factors=(0.5, 1.0, 2.0),
                         base: Optional[Deployment] = None, **kw) -> dict:
    """Deployment time for phi_reg times each factor; the largest relative deviation from
    the one at factor 1 (``base``: that run, if made already)."""
    times = {}
    for f in factors:
        if f == 1.0 and base is not None:
            times[f] = base.deploy_time
        else:
            times[f] = run(zfold.replace(phi_reg=zfold.phi_reg * f), make_law, step, **kw).deploy_time
    ref = times[1.0] if 1.0 in times else run(zfold, make_law, step, **kw).deploy_time
    return {"phi_reg": [zfold.phi_reg * f for f in factors], "deploy_times": [times[f] for f in factors],
            "max_rel_change": max(abs(T - ref) / ref for T in times.values())}


def pressure_scaling(zfold: ZFold, make_law: LawFactory, step: float, factor: float = 2.0,
                     base: Optional[Deployment] = None, **kw) -> dict:
    """M scales with p and the masses do not, so the deployment time scales as p^(-1/2):
    T(factor p) = T(p) / sqrt(factor).  The same communication step is used at both."""
    T1 = base.deploy_time if base is not None else run(zfold, make_law, step, **kw).deploy_time
    T2 = run(zfold.replace(pressure=zfold.pressure * factor), make_law, step, **kw).deploy_time
    ratio = T2 / T1
    expected = factor ** -0.5
    return {"pressures": [zfold.pressure, zfold.pressure * factor], "deploy_times": [T1, T2],
            "ratio": ratio, "expected": expected, "rel_deviation": abs(ratio - expected) / expected,
            "exponent": math.log(ratio) / math.log(factor)}


def compare_laws(a: Deployment, b: Deployment) -> dict:
    """Deployment time and angle histories of two runs of the same problem."""
    out = {"deploy_time_rel_diff": abs(a.deploy_time - b.deploy_time) / a.deploy_time}
    if a.t.shape == b.t.shape:
        out["max_time_diff_s"] = float(np.max(np.abs(a.t - b.t)))
        out["max_phi_diff_rad"] = float(np.max(np.abs(a.phi - b.phi)))
        out["max_moment_rel_diff"] = float(np.max(np.abs(a.moments - b.moments))
                                           / np.max(np.abs(a.moments)))
    else:
        out["max_time_diff_s"] = out["max_phi_diff_rad"] = out["max_moment_rel_diff"] = float("inf")
    return out
