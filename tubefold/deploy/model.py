"""The z-fold's model: the tube's parameters (:class:`ZFold`) and the planar chain of
rigid segments its folds join (:class:`PlanarChain`); the joint convention is
``docs/theory.md §10``.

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
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..kink.law import PARTITIONS, KinkLaw
from ..tube import Tube
from ..validation import check_positive

__all__ = ["ZFold", "PlanarChain", "check_damping_ratio", "DEFAULT_AREAL_DENSITY", "HALF_PI"]

HALF_PI = 0.5 * math.pi
#: Wall areal density [kg/m^2]: 0.25 mm urethane-coated fabric (the paper's tube,
#: Sec. 2) at about 1200 kg/m^3 (an assumption: the paper gives no mass).
DEFAULT_AREAL_DENSITY = 0.30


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
    :attr:`damping_coefficient` and the module docstring).  ``perturbation``: offsets
    ``(d_1, d_2, ...)`` [rad] of the folds' start angles, fold j starting at
    ``+-(phi0 + d_j)`` (fewer offsets than folds leave the last folds at phi0); every
    start angle is checked as phi0 is.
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
    perturbation: tuple = ()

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
        law = KinkLaw(self.fold_tube, self.partition, method="exact")  # checks domain and fit
        self._check_start("phi0", self.phi0, law.phi_max)
        d = tuple(float(x) for x in self.perturbation)
        if len(d) > self.folds:
            raise ValueError(f"perturbation has {len(d)} offsets for {self.folds} folds")
        if not all(math.isfinite(x) for x in d):
            raise ValueError(f"perturbation must be finite, got {self.perturbation!r}")
        object.__setattr__(self, "perturbation", d)
        for j, dj in enumerate(d):
            self._check_start(f"fold {j + 1}'s start angle phi0 + perturbation", self.phi0 + dj, law.phi_max)
        need = KinkLaw.required_slenderness(self.partition, law.phi_max)
        if self.fold_tube.slenderness < need:  # pragma: no cover - KinkLaw raised already
            raise ValueError(f"segment too short for the kink: L_seg/R0 < {need!r}")

    def _check_start(self, what: str, phi: float, phi_max: float) -> None:
        """A start angle [rad] must lie above phi_reg, below pi/2 (the stop) and in the
        partition's domain."""
        if not self.phi_reg < phi:
            raise ValueError(f"{what} = {phi!r} rad must be above phi_reg = {self.phi_reg!r}")
        if not phi < HALF_PI:
            raise ValueError(f"{what} = {phi!r} rad: start below pi/2 (pi/2 is the stop, folded flat)")
        if phi > phi_max:
            raise ValueError(
                f"{what} = {phi!r} rad is beyond the {self.partition} partition's domain "
                f"({phi_max!r} rad for L_seg/R0 = {self.fold_tube.slenderness!r})")

    def replace(self, **changes) -> "ZFold":
        """A copy with ``changes`` (checked as the constructor does)."""
        return dataclasses.replace(self, **changes)

    @property
    def folds(self) -> int:
        """The number of folds, segments - 1."""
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
        """M_w [N m] of the fold tube."""
        return self.fold_tube.wrinkling_moment

    def initial_phi(self) -> np.ndarray:
        """phi of each fold at the start: +(phi0 + d_1), -(phi0 + d_2), ... (a z-fold;
        d_j the perturbation, 0 where none is given)."""
        d = list(self.perturbation) + [0.0] * (self.folds - len(self.perturbation))
        return np.array([(self.phi0 + d[j]) * (1.0 if j % 2 == 0 else -1.0) for j in range(self.folds)])

    def chain(self) -> "PlanarChain":
        """The planar chain of the segments (segment 1 clamped)."""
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
        #: A[a, b]: M_theta[a, b] = A[a, b] cos(theta_a - theta_b) + J_a delta_ab [kg m^2]
        self.coupling = A
        self._A = A
        self._J = J[1:]

    def coupling_generators(self) -> tuple[list[float], list[float]]:
        """(l, k) with ``A[a, b] = l_a k_b`` for a < b (A: :attr:`coupling`): the
        moving segments a < b couple through the segments from b on, ``A[a, b] = sum_k
        m_k c[k, a] c[k, b] = L_a L_b mu_b`` with ``mu_b = m_b / 2 + sum_{k>b} m_k +
        m_tip`` (c[k, a] = L_a for a < k, L_k / 2 for a = k); so l = L [m], k = L mu
        [kg m]."""
        L, m = self.lengths[1:], self.masses[1:]
        beyond = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]]) + self.tip_mass
        return L.tolist(), (L * (0.5 * m + beyond)).tolist()

    @staticmethod
    def absolute(psi: np.ndarray) -> np.ndarray:
        """The moving segments' absolute angles theta (or rates) from the relative ones."""
        return np.cumsum(psi)

    def mass_matrix_theta(self, psi: np.ndarray) -> np.ndarray:
        """M_theta[a, b] = A[a, b] cos(theta_a - theta_b) + J_a delta_ab [kg m^2]."""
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
        """T = 1/2 dtheta' M_theta dtheta [J]."""
        w = np.cumsum(dpsi)
        return 0.5 * float(w @ self.mass_matrix_theta(psi) @ w)

    def terms(self, psi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M_theta, M_theta^-1, B) at ``psi``: the mass matrix in the absolute angles, its
        inverse and the centripetal matrix B[a, b] = A[a, b] sin(theta_a - theta_b), so that
        M_theta ddtheta + B dtheta^2 = Q_theta."""
        th = np.cumsum(psi)
        cs, sn = np.cos(th), np.sin(th)
        cosd = np.outer(cs, cs) + np.outer(sn, sn)  # cos(theta_a - theta_b)
        sind = np.outer(sn, cs) - np.outer(cs, sn)  # sin(theta_a - theta_b)
        M = self._A * cosd
        M[np.diag_indices_from(M)] += self._J
        return M, np.linalg.inv(M), self._A * sind

    @staticmethod
    def generalized(tau: np.ndarray) -> np.ndarray:
        """Joint moments -> forces on the absolute angles: Q_a = tau_a - tau_{a+1}."""
        q = np.array(tau, dtype=float)
        q[:-1] -= tau[1:]
        return q

    @staticmethod
    def relative(ddtheta: np.ndarray) -> np.ndarray:
        """Absolute angles' rates (or accelerations) -> the relative ones: d_a - d_{a-1}."""
        dd = np.array(ddtheta)
        dd[1:] -= ddtheta[:-1]
        return dd

    def accelerations(self, psi: np.ndarray, dpsi: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddpsi from M_theta ddtheta + (A sin(theta_a - theta_b)) dtheta_b^2 = Q_theta."""
        _, Minv, B = self.terms(psi)
        w = np.cumsum(dpsi)
        return self.relative(Minv @ (self.generalized(tau) - B @ (w * w)))

    def points(self, psi: np.ndarray) -> np.ndarray:
        """Root, joints and free end of every segment, (n + 1) x 2 [m]."""
        th = np.concatenate([[0.0], np.cumsum(psi)])
        steps = self.lengths[:, None] * np.column_stack([np.cos(th), np.sin(th)])
        return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
