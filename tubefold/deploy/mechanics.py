"""The mechanics of the z-fold's chain, in one form: :class:`Chain` (its geometry and
masses, the quantities of recorded histories: positions, kinetic energy, momentum, the
gravity potential, the base reaction, vectorized over the records) and
:class:`ChainKernel` (the terms of one step, in Python floats, O(n) for n folds).

The chain (``docs/theory.md §10``, §13): segment 0 clamped (angle 0, root at the origin),
segments 1..n-1 moving, joined by pin joints; coordinates the relative angles psi, the
absolute angles ``theta_a = psi_1 + ... + psi_a``.  Segment k has length L_k, mass m_k,
inertia J_k about its centre (at mid-length), and a point mass m_tip sits at the free
end.  In the absolute angles of the moving segments ``M ddtheta + B dtheta^2 = Q`` with
``M[a, b] = A[a, b] cos(theta_a - theta_b) + J_a delta_ab`` and ``B[a, b] = A[a, b]
sin(theta_a - theta_b)``, ``A[a, b] = sum_k m_k c_ka c_kb + m_tip L_a L_b`` (c_ka = L_a
for a < k, L_k / 2 for a = k).  A is of rank one on either side of the diagonal:
``A[a, b] = l_a k_b`` for a < b with ``l = L`` and ``k_b = L_b mu_b``, ``mu_b = m_b/2 +
sum_{k>b} m_k + m_tip`` the mass beyond the centre of segment b.  The same k gives the
chain's first moment of mass ``sum_a k_a e_a`` (e_a = (cos theta_a, sin theta_a)), and so
the gravity forces ``Q_a = k_a (e_a x g)`` and the momentum ``sum_a k_a dtheta_a e'_a``.

With ``cos(x - y) = cos x cos y + sin x sin y`` (and sin likewise), for i > j

    M[i, j] = p_i . q_j                       p_i = k_i (cos theta_i, sin theta_i)
    B[i, j] = ps_i qc_j - pc_i qs_j           q_j = l_j (cos theta_j, sin theta_j)

(p = (pc, ps), q = (qc, qs)); B is antisymmetric and M's diagonal ``A[a, a] + J_a`` does
not change.  So ``B x`` is four running sums (:meth:`ChainKernel._iterate`), and M,
and the matrix ``K = M + eps D`` of the damped velocity solve (D = S^-T S^-1, tridiagonal:
2 on the diagonal, 1 at its end, -1 beside it) are quasiseparable: for i > j,
``K[i, j] = p'_i . Phi(i, j) q'_j`` with the 3-vectors ``p'_i = (p_i, 1)``,
``q'_j = (q_j, -eps)``, ``Phi(j + 1, j) = I`` and ``Phi(i, j) = T = diag(1, 1, 0)`` for
i > j + 1.  Their LDL^T factorization has the same form (derived here; such
quasiseparable factorizations are the subject of Vandebril, Van Barel and Mastronardi,
*Matrix Computations and Semiseparable Matrices*, vol. 1):
``L[i, j] = p'_i . Phi(i, j) g_j`` with, from P_0 = 0,

    D_j     = K[j, j] - p'_j . P_j p'_j
    g_j     = (q'_j - T P_j p'_j) / D_j
    P_{j+1} = T P_j T + D_j g_j g_j^T

(from ``D_j = K[j, j] - sum_{k<j} D_k L[j, k]^2`` and ``L[i, j] D_j = K[i, j] -
sum_{k<j} L[i, k] D_k L[j, k]``, using ``Phi(i, k) = Phi(i, j) T Phi(j, k)`` for
i > j > k), and ``L z = f``, ``L^T x = z / D`` are one forward and one backward sweep
with running 3-vectors (``r_{i+1} = T r_i + g_i z_i``, ``s_{j-1} = T s_j + p'_j x_j``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, List, Sequence

import numpy as np

if TYPE_CHECKING:
    from .scene import ZFold

__all__ = ["Chain", "ChainKernel", "Factor"]

Floats = List[float]


def _relative(x: Floats, out: Floats) -> None:
    """Absolute angles' rates or accelerations -> the relative ones, into ``out``."""
    prev = 0.0
    for i, xi in enumerate(x):
        out[i] = xi - prev
        prev = xi


class Chain:
    """The planar chain of a z-fold: ``lengths`` [m], ``masses`` [kg], ``inertias``
    [kg m^2] of every segment (index 0 the clamped one), ``tip_mass`` [kg]; ``dof`` = the
    moving segments (= folds).  ``l``, ``k``: the coupling's generators (module
    docstring) [m], [kg m]; ``diag``: M's diagonal A[a, a] + J_a [kg m^2].

    The history methods take the relative angles ``psi`` [rad], their rates ``dpsi``
    [rad/s] and accelerations ``ddpsi`` [rad/s^2] as arrays whose last axis is the folds
    (one row per record, or a single state) and return one value (or vector) per row.
    """

    def __init__(self, lengths: Sequence[float], masses: Sequence[float], inertias: Sequence[float],
                 tip_mass: float = 0.0) -> None:
        L = np.asarray(lengths, dtype=float)
        m = np.asarray(masses, dtype=float)
        J = np.asarray(inertias, dtype=float)
        if not (L.ndim == 1 and L.size >= 2 and L.shape == m.shape == J.shape):
            raise ValueError("lengths, masses and inertias must be 1-d of the same size >= 2")
        self.lengths, self.masses, self.inertias, self.tip_mass = L, m, J, float(tip_mass)
        self.dof = L.size - 1
        Lm, mm = L[1:], m[1:]
        beyond = np.concatenate([np.cumsum(mm[::-1])[::-1][1:], [0.0]]) + self.tip_mass  # sum_{k>b} m_k + m_tip
        self._l = Lm
        self._k = Lm * (0.5 * mm + beyond)  # k_b = L_b mu_b [kg m]
        self.l, self.k = self._l.tolist(), self._k.tolist()
        self._diag = Lm * Lm * (0.25 * mm + beyond) + J[1:]  # A[a, a] + J_a
        self.diag = self._diag.tolist()
        #: total mass [kg] (the clamped segment and the tip mass included)
        self.mass = float(np.sum(m) + self.tip_mass)

    @classmethod
    def of(cls, zfold: "ZFold") -> "Chain":
        """The chain of a scene: n equal segments, thin-shell masses (docs/theory.md §10)."""
        n = zfold.segments
        return cls([zfold.segment_length] * n, [zfold.segment_mass] * n, [zfold.segment_inertia] * n,
                   zfold.tip_mass)

    # ------------------------------------------------------------- kinematics
    @staticmethod
    def angles(psi: np.ndarray) -> np.ndarray:
        """The moving segments' absolute angles theta (or rates) from the relative ones."""
        return np.cumsum(psi, axis=-1)

    def points(self, psi: np.ndarray) -> np.ndarray:
        """Root, joints and free end, shape (..., n + 1, 2) [m]."""
        psi = np.asarray(psi, dtype=float)
        th = np.concatenate([np.zeros(psi.shape[:-1] + (1,)), np.cumsum(psi, axis=-1)], axis=-1)
        steps = np.stack([self.lengths * np.cos(th), self.lengths * np.sin(th)], axis=-1)
        return np.concatenate([np.zeros(psi.shape[:-1] + (1, 2)), np.cumsum(steps, axis=-2)], axis=-2)

    def tip_velocity(self, psi: np.ndarray, dpsi: np.ndarray) -> np.ndarray:
        """Velocity of the free end (..., 2) [m/s]: sum_a L_a dtheta_a e'_a."""
        th, w = np.cumsum(psi, axis=-1), np.cumsum(dpsi, axis=-1)
        lw = self._l * w
        return np.stack([-np.sum(lw * np.sin(th), axis=-1), np.sum(lw * np.cos(th), axis=-1)], axis=-1)

    # ------------------------------------------------------------- mass
    def kinetic_energy(self, psi: np.ndarray, dpsi: np.ndarray) -> np.ndarray:
        """T = 1/2 dtheta' M dtheta [J] (the O(n) form: the diagonal plus, for i > j,
        M[i, j] = p_i . q_j)."""
        th, w = np.cumsum(psi, axis=-1), np.cumsum(dpsi, axis=-1)
        c, s = np.cos(th), np.sin(th)
        qx, qy = np.cumsum(self._l * w * c, axis=-1), np.cumsum(self._l * w * s, axis=-1)
        X = np.concatenate([np.zeros_like(qx[..., :1]), qx[..., :-1]], axis=-1)  # sum_{j<i} q_j w_j
        Y = np.concatenate([np.zeros_like(qy[..., :1]), qy[..., :-1]], axis=-1)
        return np.sum(w * (0.5 * self._diag * w + self._k * (c * X + s * Y)), axis=-1)

    def first_moment(self, psi: np.ndarray) -> np.ndarray:
        """sum of m x over the whole tube (..., 2) [kg m]: the clamped segment's
        m_0 L_0/2 e_x, the moving ones' (mass + m_tip) L_0 e_x + sum_a k_a e_a."""
        th = np.cumsum(psi, axis=-1)
        L0, m = self.lengths[0], self.masses
        moving = float(np.sum(m[1:]) + self.tip_mass)
        x = 0.5 * m[0] * L0 + moving * L0 + np.sum(self._k * np.cos(th), axis=-1)
        y = np.sum(self._k * np.sin(th), axis=-1)
        return np.stack([x, y], axis=-1)

    def gravity_potential(self, psi: np.ndarray, gravity: Sequence[float]) -> np.ndarray:
        """U = -g . sum m x [J] (zero at the root)."""
        S = self.first_moment(psi)
        return -(gravity[0] * S[..., 0] + gravity[1] * S[..., 1])

    def momentum(self, psi: np.ndarray, dpsi: np.ndarray) -> np.ndarray:
        """The tube's linear momentum (..., 2) [kg m/s]: sum_a k_a dtheta_a e'_a."""
        th, w = np.cumsum(psi, axis=-1), np.cumsum(dpsi, axis=-1)
        kw = self._k * w
        return np.stack([-np.sum(kw * np.sin(th), axis=-1), np.sum(kw * np.cos(th), axis=-1)], axis=-1)

    def base_reaction(self, psi: np.ndarray, dpsi: np.ndarray, ddpsi: np.ndarray, tau1: np.ndarray,
                      gravity: Sequence[float]) -> np.ndarray:
        """The clamp's force (F_x, F_y) [N] and moment M [N m] about the root on the tube,
        (..., 3) (docs/theory.md §13): ``F = dP/dt - m g`` with ``dP/dt = sum_a k_a
        (ddtheta_a e'_a - dtheta_a^2 e_a)``, and ``M = L_0 (dP/dt - m_moving g)_y - tau_1
        - m_0 L_0 g_y / 2``, the balance of the clamped segment (tau_1 [N m]: the first
        fold's moment on its pair, law plus damper)."""
        th = np.cumsum(psi, axis=-1)
        w, al = np.cumsum(dpsi, axis=-1), np.cumsum(ddpsi, axis=-1)
        c, s = np.cos(th), np.sin(th)
        k = self._k
        dPx = np.sum(k * (-al * s - w * w * c), axis=-1)
        dPy = np.sum(k * (al * c - w * w * s), axis=-1)
        gx, gy = gravity
        L0, m0 = self.lengths[0], self.masses[0]
        moving = float(np.sum(self.masses[1:]) + self.tip_mass)
        M = L0 * (dPy - moving * gy) - np.asarray(tau1, dtype=float) - 0.5 * m0 * L0 * gy
        return np.stack([dPx - self.mass * gx, dPy - self.mass * gy, M], axis=-1)


class Factor:
    """The LDL^T factors of M + eps D at one configuration (:meth:`ChainKernel.factor`):
    ``D`` the pivots [kg m^2], ``g0, g1, g2`` the generators of L."""

    def __init__(self, n: int) -> None:
        self.D, self.g0, self.g1, self.g2 = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n


class ChainKernel:
    """The terms of the steps of a :class:`Chain` ``chain`` with viscous dampers
    ``c_damp`` [N m s/rad] at every fold and ``gravity`` (g_x, g_y) [m/s^2], in
    preallocated lists; it holds the absolute rates ``w`` and accelerations ``alpha`` of
    the current point.

    A step: :meth:`configure` (the relative angles psi at its end [rad]),
    :meth:`velocities` (the trapezoidal rule for the rates at its end),
    :meth:`impact` (a fold at its stop), :meth:`accelerations` (the equations of motion
    there; the end becomes the current point).  :meth:`start` sets the first point,
    :meth:`kinetic_energy` gives T [J].  Rates [rad/s], accelerations [rad/s^2],
    moments [N m]; the relative ones (the folds', psi's) in and out.
    """

    def __init__(self, chain: Chain, c_damp: float, gravity: Sequence[float] = (0.0, 0.0)) -> None:
        n = chain.dof
        self.n, self.c = n, float(c_damp)
        self.gx, self.gy = float(gravity[0]), float(gravity[1])
        self.gravity = self.gx != 0.0 or self.gy != 0.0
        self.l, self.k = chain.l, chain.k
        self.diag = chain.diag  # M[a, a] [kg m^2]
        self.dtri = [2.0] * (n - 1) + [1.0]  # D[a, a]; D[a, a -+ 1] = -1
        self.pc, self.ps, self.qc, self.qs = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
        self.m_factor = Factor(n)
        self.k_factor = Factor(n) if self.c != 0.0 else self.m_factor
        self._kdiag = [0.0] * n
        self.base, self.rhs, self.sq = [0.0] * n, [0.0] * n, [0.0] * n
        self.z, self.bu = [0.0] * n, [0.0] * n
        self._up, self._down = list(range(n)), list(range(n - 1, -1, -1))
        self.w, self.alpha, self.Q, self._moments = [0.0] * n, [0.0] * n, [0.0] * n, None
        self.w1, self.alpha1, self.zeros = [0.0] * n, [0.0] * n, [0.0] * n
        self._f, self._col = [0.0] * n, [0.0] * n
        self.gq = [0.0] * n  # gravity's generalized force on each absolute angle [N m]

    def configure(self, psi: Floats) -> None:
        """The generators p, q at the relative angles ``psi``, gravity's generalized
        forces there, and M's factors."""
        l, k, pc, ps, qc, qs = self.l, self.k, self.pc, self.ps, self.qc, self.qs
        th = 0.0
        for i in range(self.n):
            th += psi[i]
            c, s = math.cos(th), math.sin(th)
            ki, li = k[i], l[i]
            pc[i] = ki * c
            ps[i] = ki * s
            qc[i] = li * c
            qs[i] = li * s
        if self.gravity:  # k_a (e_a x g) = -g_x ps_a + g_y pc_a
            gx, gy, gq = self.gx, self.gy, self.gq
            for i in range(self.n):
                gq[i] = gy * pc[i] - gx * ps[i]
        self.factor(self.diag, 0.0, self.m_factor)

    def factor(self, diag: Floats, eps: float, out: Factor) -> None:
        """LDL^T of M + eps D (``diag``: its diagonal) into ``out`` (module docstring)."""
        pc, ps, qc, qs = self.pc, self.ps, self.qc, self.qs
        D, g0, g1, g2 = out.D, out.g0, out.g1, out.g2
        e = -eps
        P00 = P01 = P11 = 0.0  # P_j's upper 2 x 2 block
        R0 = R1 = R2 = 0.0  # P_j's third row
        for j in range(self.n):
            a, b = pc[j], ps[j]
            u0 = P00 * a + P01 * b + R0  # P_j p'_j
            u1 = P01 * a + P11 * b + R1
            u2 = R0 * a + R1 * b + R2
            dj = diag[j] - (a * u0 + b * u1 + u2)
            x0 = (qc[j] - u0) / dj
            x1 = (qs[j] - u1) / dj
            x2 = e / dj
            D[j] = dj
            g0[j] = x0
            g1[j] = x1
            g2[j] = x2
            P00 += dj * x0 * x0
            P01 += dj * x0 * x1
            P11 += dj * x1 * x1
            t = dj * x2
            R0, R1, R2 = t * x0, t * x1, t * x2

    def _upper(self) -> None:
        """``bu = `` B's part above the diagonal times ``sq``: bu_i = sum_{j>i} B[i, j] sq_j
        = qs_i sum_{j>i} pc_j sq_j - qc_i sum_{j>i} ps_j sq_j (backwards)."""
        pc, ps, qc, qs, sq, bu = self.pc, self.ps, self.qc, self.qs, self.sq, self.bu
        su = sv = 0.0
        for j in self._down:
            bu[j] = qs[j] * su - qc[j] * sv
            su += pc[j] * sq[j]
            sv += ps[j] * sq[j]

    def _iterate(self, f: Floats, fac: Factor, base: Floats, out: Floats, scales: tuple) -> None:
        """For each ``scale`` of ``scales``: ``out = base + (M + eps D)^-1 (f - B sq)`` for
        the factors ``fac`` (``sq`` and its upper part ``bu`` given), then, unless
        ``scale`` is None, ``sq = scale out^2`` and its ``bu`` for the next one.  Two
        sweeps each: ``L z = f - B sq`` forwards (B's part below the diagonal by running
        sums folded into L's: R = r - (Y, -X), (X, Y) = sum_{j<i} q_j sq_j), then
        ``L^T x = z / D`` backwards, with the next ``bu`` (:meth:`_upper`)."""
        pc, ps, qc, qs = self.pc, self.ps, self.qc, self.qs
        D, g0, g1, g2 = fac.D, fac.g0, fac.g1, fac.g2
        sq, bu, z, down, up = self.sq, self.bu, self.z, self._down, self._up
        for scale in scales:
            R0 = R1 = r2 = 0.0
            for i in up:  # L z = f - B sq
                zi = f[i] - bu[i] - (pc[i] * R0 + ps[i] * R1 + r2)
                z[i] = zi
                q = sq[i]
                R0 += g0[i] * zi - qs[i] * q
                R1 += g1[i] * zi + qc[i] * q
                r2 = g2[i] * zi
            s0 = s1 = s2 = su = sv = 0.0
            for j in down:  # L^T x = z / D
                a, b = pc[j], ps[j]
                xj = z[j] / D[j] - (g0[j] * s0 + g1[j] * s1 + g2[j] * s2)
                s0 += a * xj
                s1 += b * xj
                s2 = xj
                y = base[j] + xj
                out[j] = y
                if scale is not None:  # the next sq and its bu
                    y *= scale * y
                    sq[j] = y
                    bu[j] = qs[j] * su - qc[j] * sv
                    su += a * y
                    sv += b * y

    def start(self, v: Floats, a: Floats) -> None:
        """The relative rates ``v`` and accelerations ``a`` at the first point."""
        th = al = 0.0
        for i in range(self.n):
            th += v[i]
            al += a[i]
            self.w[i], self.alpha[i] = th, al

    def _generalized(self, moments, dampers: Floats | None) -> None:
        """Q into ``self.Q`` [N m]: the folds' moments tau = ``moments`` (+ c ``dampers``,
        the relative rates, if given) acting as -tau on each pair, Q_a = -tau_a +
        tau_{a+1} on the absolute angles, and gravity's k_a (e_a x g) = -g_x ps_a + g_y pc_a."""
        Q, n, nxt = self.Q, self.n, 0.0
        if self.gravity:  # gravity's part from configure()
            gq = self.gq
            if dampers is None:
                for i in range(n - 1, -1, -1):
                    tau = moments[i]
                    Q[i] = -tau + nxt + gq[i]
                    nxt = tau
            else:
                c = self.c
                for i in range(n - 1, -1, -1):
                    tau = c * dampers[i] + moments[i]
                    Q[i] = -tau + nxt + gq[i]
                    nxt = tau
        elif dampers is None:
            for i in range(n - 1, -1, -1):
                tau = moments[i]
                Q[i] = -tau + nxt
                nxt = tau
        else:
            c = self.c
            for i in range(n - 1, -1, -1):
                tau = c * dampers[i] + moments[i]
                Q[i] = -tau + nxt
                nxt = tau

    def velocities(self, moments, hh: float, iterations: int, v_out: Floats) -> None:
        """The rates omega1 (``w1``) at the end of a step hh [s] from the current point,
        the folds' law moments ``moments`` [N m] there; their relative rates into ``v_out``.

        Trapezoidal rule ``omega1 = omega + hh/2 (alpha + alpha1)`` with ``M alpha1 = Q -
        B omega1^2 - c D omega1``: with base = omega + hh/2 alpha and eps = hh/2 c,
        ``omega1 = base + K (hh/2 Q - eps D base - B (hh/2 omega1^2))``,
        K = (M + eps D)^-1, by ``iterations`` fixed-point iterations from omega + hh
        alpha (each gains a factor of about hh |K B omega|).  Leaves omega1^2 for
        :meth:`accelerations`."""
        n, base, rhs, sq, bu, w1 = self.n, self.base, self.rhs, self.sq, self.bu, self.w1
        w, alpha, Q = self.w, self.alpha, self.Q
        pc, ps, qc, qs = self.pc, self.ps, self.qc, self.qs
        half = 0.5 * hh
        su = sv = 0.0
        for j in self._down:  # the start omega + hh alpha, its sq and bu (as _upper)
            base[j] = w[j] + half * alpha[j]
            x = w[j] + hh * alpha[j]
            w1[j] = x
            x *= half * x
            sq[j] = x
            bu[j] = qs[j] * su - qc[j] * sv
            su += pc[j] * x
            sv += ps[j] * x
        self._generalized(moments, None)
        self._moments = moments
        if self.c == 0.0:
            for i in range(n):
                rhs[i] = half * Q[i]
        else:
            eps = half * self.c
            kd, dt = self._kdiag, self.dtri
            prev = 0.0
            for i in range(n - 1):  # D base: 2 base_i - base_{i-1} - base_{i+1}, base_n - base_{n-1} last
                kd[i] = self.diag[i] + eps * dt[i]
                rhs[i] = half * Q[i] - eps * (dt[i] * base[i] - prev - base[i + 1])
                prev = base[i]
            kd[n - 1] = self.diag[n - 1] + eps * dt[n - 1]
            rhs[n - 1] = half * Q[n - 1] - eps * (dt[n - 1] * base[n - 1] - prev)
            self.factor(kd, eps, self.k_factor)
        self._iterate(rhs, self.k_factor, base, w1, (half,) * (iterations - 1) + (1.0,))
        _relative(w1, v_out)

    def set_rates(self, v1: Floats) -> None:
        """Replace the step's end rates by the relative rates ``v1`` [rad/s]."""
        w1, sq, x = self.w1, self.sq, 0.0
        for i in range(self.n):
            x += v1[i]
            w1[i] = x
            sq[i] = x * x
        self._upper()

    def solve(self, f: Floats, out: Floats) -> None:
        """``out = M^-1 f`` at the configured point (M's factors; two sweeps)."""
        pc, ps = self.pc, self.ps
        fac = self.m_factor
        D, g0, g1, g2, z = fac.D, fac.g0, fac.g1, fac.g2, self.z
        R0 = R1 = r2 = 0.0
        for i in self._up:
            zi = f[i] - (pc[i] * R0 + ps[i] * R1 + r2)
            z[i] = zi
            R0 += g0[i] * zi
            R1 += g1[i] * zi
            r2 = g2[i] * zi
        s0 = s1 = s2 = 0.0
        for j in self._down:
            xj = z[j] / D[j] - (g0[j] * s0 + g1[j] * s1 + g2[j] * s2)
            s0 += pc[j] * xj
            s1 += ps[j] * xj
            s2 = xj
            out[j] = xj

    def impact(self, j: int, restitution: float, v1: Floats) -> None:
        """Newton impact of fold j at its stop (docs/theory.md §10): the fold's relative
        rate in ``v1`` reversed, times ``restitution``, by an impulse lam on that fold,
        ``v1 += lam M_psi^-1 e_j`` with ``M_psi^-1 e_j = S^-1 M^-1 (e_j - e_{j-1})``
        (theta = S psi, M_psi = S' M S); the end rates follow (:meth:`set_rates`)."""
        f, col = self._f, self._col
        for i in range(self.n):
            f[i] = 0.0
        f[j] = 1.0
        if j > 0:
            f[j - 1] = -1.0
        self.solve(f, col)
        prev = 0.0
        for i in range(self.n):  # relative: col_i - col_{i-1}
            x = col[i]
            col[i] = x - prev
            prev = x
        lam = -(1.0 + restitution) * v1[j] / col[j]
        for i in range(self.n):
            v1[i] += lam * col[i]
        self.set_rates(v1)

    def accelerations(self, moments, v1: Floats, a_out: Floats) -> None:
        """alpha1 = M^-1 (Q - B omega1^2) at the step's end, Q from the folds' law moments
        ``moments`` [N m] (and the dampers' c ``v1``, the relative rates); the relative
        accelerations into ``a_out``.  The step's end becomes the current point."""
        if self.c != 0.0:
            self._generalized(moments, v1)
        elif moments is not self._moments:
            self._generalized(moments, None)
        self._iterate(self.Q, self.m_factor, self.zeros, self.alpha1, (None,))
        _relative(self.alpha1, a_out)
        self.w, self.w1 = self.w1, self.w
        self.alpha, self.alpha1 = self.alpha1, self.alpha

    def kinetic_energy(self) -> float:
        """T = 1/2 omega' M omega [J] at the current point."""
        pc, ps, qc, qs, diag, w = self.pc, self.ps, self.qc, self.qs, self.diag, self.w
        X = Y = acc = 0.0
        for i in range(self.n):
            wi = w[i]
            acc += wi * (0.5 * diag[i] * wi + pc[i] * X + ps[i] * Y)
            X += qc[i] * wi
            Y += qs[i] * wi
        return acc
