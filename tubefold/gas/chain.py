"""The gas per segment: one control volume per segment of the z-fold, joined through
each fold by an orifice (docs/theory.md §12).

Segment j (j = 0 .. n-1 here, 0 the clamped one at the base) holds m_j, U_j in V_j(t).
Orifice 0 is the supply, into segment 0; orifice k >= 1 is fold k, between segments k-1
and k, of flow area A_k(t) (the caller's, from the kink geometry:
tubefold.kink.geometry.fold_flow_area).  w_k [kg/s] is the mass flow through orifice k
towards the tip (negative: towards the base), isentropic from the upstream side (the
higher pressure) to the downstream one (tubefold.gas.orifice), and e_k = c_p T_up w_k
the enthalpy it carries (e_0 = c_p T_s w_0):

    dm_j/dt = w_j - w_{j+1}                                 (w_n = 0)
    adiabatic:   dU_j/dt = e_j - e_{j+1} - p_j dV_j/dt
    isothermal:  T_j = T0

The step (:meth:`ControlVolumeChain.advance`) is the two-stage, L-stable, stiffly
accurate SDIRK method of order 2 (gamma_s = 1 - 1/sqrt 2), written in the orifices' flows:
each stage solves for the flows by Newton's method on w|w| = G (the signed square of the
orifice law, smooth where the pressures are equal), and the segments follow from the
flows, so that what leaves one segment enters the next exactly.  Wide open folds make
the network stiff (time constants V_j / (C_d A_k c_sound) and shorter near equal
pressures, where dmdot/dp is unbounded); the implicit stages take them at any step.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional, Sequence

from ..validation import check_positive
from .orifice import FlowFunction, signed_flow_squared
from .volume import ControlVolume, check_step, check_volume, MATCH_TOLERANCE

__all__ = ["ChainState", "ControlVolumeChain", "chain_volumes", "SDIRK_GAMMA", "NEWTON_TOLERANCE",
           "NEWTON_ITERATIONS", "MAX_HALVINGS"]

#: The diagonal coefficient of the SDIRK method, 1 - 1/sqrt(2) (L-stable, order 2).
SDIRK_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
#: Newton stops when the last correction moves no segment's mass (energy) by more than
#: this fraction of the mass (energy) of the segments its orifice joins.
NEWTON_TOLERANCE = 1e-13
#: Newton's iterations per stage before the step is refused.
NEWTON_ITERATIONS = 40
#: How many times a step that fails is halved before it is refused.
MAX_HALVINGS = 16
_new_tuple = tuple.__new__


class _StageFailure(Exception):
    """An implicit stage that Newton's method cannot solve (or whose solution empties a
    segment) at the time t: the step is halved."""

    def __init__(self, t: float, why: str) -> None:
        super().__init__(why)
        self.t, self.why = t, why


class ChainState(NamedTuple):
    """The gas of every segment at time t, with the books since the start (SI units).
    Tuples run from the base (segment 1, the clamped one) to the tip."""

    #: time [s]
    t: float
    #: gas mass of each segment [kg]
    m: tuple
    #: temperature of each segment [K]
    T: tuple
    #: volume of each segment [m^3]
    V: tuple
    #: absolute pressure of each segment [Pa]
    p_abs: tuple
    #: gauge pressure of each segment, p_abs - p_ambient [Pa]
    p: tuple
    #: internal energy of each segment [J]
    U: tuple
    #: flow area of each fold at t [m^2] (n - 1)
    areas: tuple
    #: the supply's mass flow into segment 1 at t [kg/s]
    mdot: float
    #: mass flow through each fold at t, towards the tip [kg/s] (n - 1)
    flows: tuple
    #: mass passed through each fold since the start, towards the tip [kg] (n - 1)
    passed: tuple
    #: mass supplied since the start [kg]
    mass_supplied: float
    #: enthalpy supplied since the start [J]
    enthalpy_supplied: float
    #: work of the gas on the volumes since the start, sum_j int p_abs,j dV_j [J]
    work: float

    @property
    def mass(self) -> float:
        """The gas mass of all segments [kg]."""
        return math.fsum(self.m)

    @property
    def internal_energy(self) -> float:
        """The internal energy of all segments [J]."""
        return math.fsum(self.U)

    @property
    def fold_pressures(self) -> tuple:
        """The gauge pressure each fold's law takes [Pa], the mean of its two segments'
        (docs/theory.md §12): (p_j + p_{j+1}) / 2 (n - 1)."""
        p = self.p
        return tuple(0.5 * (p[j] + p[j + 1]) for j in range(len(p) - 1))


def chain_volumes(fold_volumes: Sequence[float], end_volume: float) -> tuple:
    """The segments' volumes [m^3] from the folds' (docs/theory.md §12).

    ``fold_volumes``: V_j of each fold [m^3], both halves of its tube (JointLaw.volume),
    one half in each of the two segments it joins; ``end_volume`` [m^3] >= 0: the straight
    half segment at each end (pi R0^2 L_seg / 2).  Segment 1 holds end + V_1/2, segment j
    V_{j-1}/2 + V_j/2, the last V_{n-1}/2 + end."""
    halves = [0.5 * check_volume(f"fold {j + 1}'s volume", v) for j, v in enumerate(fold_volumes)]
    end = float(end_volume)
    if not (0.0 <= end < math.inf):
        raise ValueError(f"end volume [m^3] must be finite and >= 0, got {end_volume!r}")
    if not halves:
        raise ValueError("chain_volumes needs at least one fold volume")
    return tuple([end + halves[0]] + [halves[j - 1] + halves[j] for j in range(1, len(halves))]
                 + [halves[-1] + end])


def _converged(size: float, prev: float) -> bool:
    """Whether Newton's iteration has converged, from the size of its last correction
    (the largest change it made to a segment's mass or energy, relative to the segments
    its orifice joins; inf for a damped step) and of the one before: the correction is
    below NEWTON_TOLERANCE, or the contraction theta = size / prev < 1 bounds the error
    left, theta / (1 - theta) size, below it (Hairer & Wanner's estimate for simplified
    iterations; for Newton it is pessimistic)."""
    if size <= NEWTON_TOLERANCE:
        return True
    return size < prev < math.inf and size * size <= NEWTON_TOLERANCE * (prev - size)


def _slope(w: float, G: float) -> float:
    """d(w|w|)/dw = 2|w| in Newton's matrix, but at least sqrt|G|: where an iterate has
    far less flow than the orifice law gives (w = 0 between two choked outflows, whose
    rows then depend on one pressure only) the exact matrix can be singular.  Near the
    root |w| = sqrt|G| and the slope is exact (quadratic convergence kept)."""
    a = 2.0 * abs(w)
    b = math.sqrt(abs(G))
    return a if a >= b else b


def _tridiagonal(sub: list, diag: list, sup: list, rhs: list) -> list:
    """Solve the tridiagonal system (Thomas algorithm; sub[0], sup[-1] unused)."""
    n = len(diag)
    c = [0.0] * n
    d = [0.0] * n
    den = diag[0]
    c[0] = sup[0] / den if n > 1 else 0.0
    d[0] = rhs[0] / den
    for i in range(1, n):
        den = diag[i] - sub[i] * c[i - 1]
        if i < n - 1:
            c[i] = sup[i] / den
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / den
    x = d
    for i in range(n - 2, -1, -1):
        x[i] = d[i] - c[i] * x[i + 1]
    return x


def _block_tridiagonal(sub: list, diag: list, sup: list, rhs: list) -> list:
    """Solve the block tridiagonal system of 2x2 blocks (a, b, c, d) = [[a, b], [c, d]]
    and 2-vectors (x, y); sub[0] and sup[-1] unused."""
    n = len(diag)
    cs = [None] * n  # D'_i^-1 U_i
    ds = [None] * n  # D'_i^-1 r'_i
    prev_c = (0.0, 0.0, 0.0, 0.0)
    prev_d = (0.0, 0.0)
    for i in range(n):
        a, b, c, d = diag[i]
        r0, r1 = rhs[i]
        if i:
            la, lb, lc, ld = sub[i]
            pa, pb, pc, pd = prev_c
            a, b, c, d = a - (la * pa + lb * pc), b - (la * pb + lb * pd), c - (lc * pa + ld * pc), d - (lc * pb + ld * pd)
            q0, q1 = prev_d
            r0, r1 = r0 - (la * q0 + lb * q1), r1 - (lc * q0 + ld * q1)
        det = a * d - b * c
        ia, ib, ic, id_ = d / det, -b / det, -c / det, a / det
        if i < n - 1:
            ua, ub, uc, ud = sup[i]
            prev_c = (ia * ua + ib * uc, ia * ub + ib * ud, ic * ua + id_ * uc, ic * ub + id_ * ud)
            cs[i] = prev_c
        prev_d = (ia * r0 + ib * r1, ic * r0 + id_ * r1)
        ds[i] = prev_d
    x = [None] * n
    x[n - 1] = ds[n - 1]
    for i in range(n - 2, -1, -1):
        pa, pb, pc, pd = cs[i]
        x0, x1 = x[i + 1]
        q0, q1 = ds[i]
        x[i] = (q0 - (pa * x0 + pb * x1), q1 - (pc * x0 + pd * x1))
    return x


class ControlVolumeChain:
    """The gas of ``volume`` (a ControlVolume: gas, thermal model, supply, ambient,
    temperature and residual gas) divided into ``segments`` >= 1 control volumes in a row,
    joined by orifices of discharge coefficient ``discharge`` in (0, 1] through the folds.

    The supply feeds the first segment (the clamped one at the base).  The residual gas
    starts at one pressure and temperature everywhere: a start pressure is every
    segment's; a start mass is shared in proportion to the start volumes.
    """

    def __init__(self, volume: ControlVolume, segments: int, discharge: float = 1.0) -> None:
        if not isinstance(volume, ControlVolume):
            raise ValueError(f"volume must be a tubefold.gas.ControlVolume, got {volume!r}")
        if isinstance(segments, bool) or not isinstance(segments, int) or segments < 1:
            raise ValueError(f"segments must be an integer >= 1, got {segments!r}")
        cd = check_positive("fold discharge coefficient C_d", discharge)
        if cd > 1.0:
            raise ValueError(f"fold discharge coefficient C_d must be in (0, 1], got {discharge!r}")
        self.volume = volume
        self.segments = segments
        self.discharge = cd
        gas = volume.gas
        self.adiabatic = volume.adiabatic
        self.prescribed = volume.prescribed
        self._flow = FlowFunction(gas.gamma)
        self._R, self._gm1, self._cv, self._cp = gas.R, gas.gamma - 1.0, gas.cv, gas.cp
        supply = volume.supply
        self._Ts = supply.temperature
        self._cpTs = gas.cp * supply.temperature
        # (C_d A)^2 gamma / R per m^4 of area: the folds' k2 is this times A^2
        self._k2_unit = cd * cd * gas.gamma / gas.R
        if not self.prescribed:
            self._ps = supply.pressure
            self._k2s = (supply.discharge * supply.area) ** 2 * gas.gamma / gas.R  # the supply's k2

    def __repr__(self) -> str:
        return f"ControlVolumeChain({self.volume!r}, segments={self.segments!r}, discharge={self.discharge!r})"

    # ------------------------------------------------------------------ inputs
    def _volumes(self, name: str, values) -> list:
        vs = [check_volume(f"{name} of segment {j + 1}", v) for j, v in enumerate(values)]
        if len(vs) != self.segments:
            raise ValueError(f"{name} must give {self.segments} segment volumes, got {len(vs)}")
        return vs

    def _areas(self, name: str, values) -> list:
        out = []
        for k, a in enumerate(values):
            x = float(a) if isinstance(a, (int, float)) and not isinstance(a, bool) else math.nan
            if not (0.0 <= x < math.inf):
                raise ValueError(f"{name}: fold {k + 1}'s flow area [m^2] must be finite and >= 0, got {a!r}")
            out.append(x)
        if len(out) != self.segments - 1:
            raise ValueError(f"{name} must give {self.segments - 1} fold flow areas, got {len(out)}")
        return out

    # ------------------------------------------------------------------ the ODE
    def _fold_flows(self, p: list, T: list, areas: list) -> list:
        """The folds' mass flows [kg/s] towards the tip (explicit, from the orifice law)."""
        out = []
        for k in range(1, self.segments):
            A = areas[k - 1]
            if A == 0.0:
                out.append(0.0)
                continue
            G = signed_flow_squared(self._flow, self._k2_unit * A * A, p[k - 1], T[k - 1], p[k], T[k])[0]
            out.append(math.copysign(math.sqrt(abs(G)), G))
        return out

    def rates(self, t: float, m: Sequence[float], T: Sequence[float], V: Sequence[float],
              dV_dt: Sequence[float], areas: Sequence[float]) -> tuple[tuple, tuple]:
        """(dm_j/dt [kg/s], dT_j/dt [K/s]) of every segment: the ODE at time t [s] for the
        segments' masses m [kg] > 0, temperatures T [K] > 0, volumes V [m^3] > 0, volume
        rates dV_dt [m^3/s] and the folds' flow areas [m^2] >= 0 (docs/theory.md §12)."""
        t, _ = check_step(t, 1.0)
        n = self.segments
        m = [check_positive(f"mass of segment {j + 1} [kg]", x) for j, x in enumerate(m)]
        T = [check_positive(f"temperature of segment {j + 1} [K]", x) for j, x in enumerate(T)]
        V = self._volumes("V", V)
        dV = [float(x) for x in dV_dt]
        if len(m) != n or len(T) != n or len(dV) != n or not all(math.isfinite(x) for x in dV):
            raise ValueError(f"m, T and dV_dt must give {n} finite values each")
        areas = self._areas("areas", areas)
        R, cv = self._R, self._cv
        p = [m[j] * R * T[j] / V[j] for j in range(n)]
        w = [self.volume.supply.mass_flow(t, p[0])] + self._fold_flows(p, T, areas) + [0.0]
        dm = tuple(w[j] - w[j + 1] for j in range(n))
        if not self.adiabatic:
            return dm, (0.0,) * n
        cp = self._cp
        e = [self._cpTs * w[0]] + [cp * (T[k - 1] if w[k] >= 0.0 else T[k]) * w[k] for k in range(1, n)] + [0.0]
        dT = tuple((e[j] - e[j + 1] - p[j] * dV[j] - cv * T[j] * dm[j]) / (cv * m[j]) for j in range(n))
        return dm, dT

    # ------------------------------------------------------------------ start
    def start(self, volumes: Sequence[float], areas: Sequence[float], t: float = 0.0,
              pressures: Optional[Sequence[float]] = None) -> ChainState:
        """The gas at the start time t [s] in the segments' volumes [m^3] > 0, with the folds'
        flow areas [m^2] >= 0 at t; empty books.  ``pressures``: each segment's start
        pressure [Pa, absolute] > 0, instead of the volume's residual gas (all at T0)."""
        t, _ = check_step(t, 1.0)
        V = self._volumes("volumes", volumes)
        areas = self._areas("areas", areas)
        cv = self.volume
        T0 = cv.temperature
        if pressures is not None:
            ps = [check_positive(f"start pressure of segment {j + 1} [Pa]", x) for j, x in enumerate(pressures)]
            if len(ps) != self.segments:
                raise ValueError(f"pressures must give {self.segments} start pressures, got {len(ps)}")
            m = [ps[j] * V[j] / (self._R * T0) for j in range(self.segments)]
        elif cv.start_mass is not None:
            total = math.fsum(V)
            m = [cv.start_mass * v / total for v in V]
        else:
            m = [cv.start_pressure * v / (self._R * T0) for v in V]
        U = [x * self._cv * T0 for x in m]
        p = [self._gm1 * u / v for u, v in zip(U, V)]
        T = [T0] * self.segments
        flows = self._fold_flows(p, T, areas)
        return self._state(t, m, U, V, areas, cv.supply.mass_flow(t, p[0]), flows,
                           [0.0] * (self.segments - 1), 0.0, 0.0, 0.0)

    def _state(self, t, m, U, V, areas, mdot, flows, passed, ms, hs, work) -> ChainState:
        n = self.segments
        if self.adiabatic:
            T = tuple(U[j] / (self._cv * m[j]) for j in range(n))
        else:
            T = (self.volume.temperature,) * n
        p_abs = tuple(self._gm1 * U[j] / V[j] for j in range(n))
        amb = self.volume.ambient_pressure
        return _new_tuple(ChainState, (t, tuple(m), T, tuple(V), p_abs, tuple(x - amb for x in p_abs), tuple(U),
                                       tuple(areas), mdot, tuple(flows), tuple(passed), ms, hs, work))

    # ------------------------------------------------------------------ the step
    def advance(self, state: ChainState, t: float, h: float, v0: Sequence[float], v1: Sequence[float],
                areas: Sequence[float]) -> ChainState:
        """One second-order step from ``state`` at t [s] over h [s] > 0: the segments'
        volumes linear in time from v0 (the state's) to v1 [m^3] > 0, the folds' flow areas
        linear from the state's to ``areas`` [m^2] >= 0.  The gas at t + h.

        SDIRK2 in the orifices' flows (docs/theory.md §12); the mass that leaves a segment
        through a fold enters its neighbour exactly, the supplied mass enters segment 1,
        and the books close to round-off.  Where a stage cannot be solved (Newton's method
        does not converge in NEWTON_ITERATIONS, or its solution would empty a segment: a
        step far longer than the network's time scales) the step is taken as two half
        steps, recursively, at most MAX_HALVINGS times.  ValueError for bad input, for t
        or v0 that are not the state's, and where even the substeps fail.
        """
        if not isinstance(state, ChainState):
            raise ValueError(f"state must be a ChainState (from start() or advance()), got {state!r}")
        t, h = check_step(t, h)
        V0 = self._volumes("v0", v0)
        V1 = self._volumes("v1", v1)
        A1 = self._areas("areas", areas)
        tol = MATCH_TOLERANCE
        if abs(t - state.t) > tol * max(1.0, abs(t)):
            raise ValueError(f"the step starts at t = {t!r} s but the state is at t = {state.t!r} s")
        for j in range(self.segments):
            if abs(V0[j] - state.V[j]) > tol * V0[j]:
                raise ValueError(f"the step starts from segment {j + 1}'s volume {V0[j]!r} m^3 but the "
                                 f"state's is {state.V[j]!r} m^3")
        try:
            return self._step(state, state.t + h, V1, A1, 0)
        except _StageFailure as fail:
            raise ValueError(f"the gas network's implicit stage at t = {fail.t!r} s {fail.why}, also in "
                             f"{2 ** MAX_HALVINGS} substeps of the step from t = {state.t!r} s over h = {h!r} s: "
                             f"take a smaller step") from None

    def _step(self, state: ChainState, t_end: float, V1: list, A1: list, depth: int) -> ChainState:
        """The SDIRK2 step to t_end; where a stage fails, two half steps (the volumes and
        areas at the midpoint on their straight lines), down to h / 2^MAX_HALVINGS."""
        try:
            return self._sdirk(state, t_end, V1, A1)
        except _StageFailure:
            if depth == MAX_HALVINGS:
                raise
        t_mid = state.t + 0.5 * (t_end - state.t)
        V_mid = [0.5 * (a + b) for a, b in zip(state.V, V1)]
        A_mid = [0.5 * (a + b) for a, b in zip(state.areas, A1)]
        mid = self._step(state, t_mid, V_mid, A_mid, depth + 1)
        return self._step(mid, t_end, V1, A1, depth + 1)

    def _sdirk(self, state: ChainState, tB: float, V1: list, A1: list) -> ChainState:
        """One SDIRK2 step from ``state`` to tB (docs/theory.md §12)."""
        n = self.segments
        g = SDIRK_GAMMA
        t0 = state.t
        h = tB - t0
        tA = t0 + g * h
        V0 = state.V
        VA = [V0[j] + g * (V1[j] - V0[j]) for j in range(n)]
        A0 = state.areas
        AA = [A0[k] + g * (A1[k] - A0[k]) for k in range(n - 1)]
        dv = [V1[j] - V0[j] for j in range(n)]
        c = g * h
        supply = self.volume.supply
        # stage A at t0 + g h: Y_A = y0 + g h f(Y_A)
        fixed_A = supply.mass_flow(tA) if self.prescribed else None
        wA, eA, mA, UA = self._stage(state.m, state.U, [state.mdot] + list(state.flows), None, c, VA, dv, h,
                                     AA, fixed_A, state, tA, state.m, state.U)
        # stage B at t0 + h: Y_B = y0 + (1 - g) h f(Y_A) + g h f(Y_B)
        b = (1.0 - g) * h
        mb = [state.m[j] + b * (wA[j] - (wA[j + 1] if j + 1 < n else 0.0)) for j in range(n)]
        pA = [self._gm1 * UA[j] / VA[j] for j in range(n)]
        if self.adiabatic:
            Ub = [state.U[j] + b * (eA[j] - (eA[j + 1] if j + 1 < n else 0.0)) - (1.0 - g) * pA[j] * dv[j]
                  for j in range(n)]
        else:
            Ub = None
        if self.prescribed:  # the stage rates that make the step's supplied mass exact
            fixed_B = (supply.supplied_mass(t0, tB) - b * wA[0]) / c
        else:
            fixed_B = None
        # the guess: the flows extrapolated along the line through t0 and tA
        x = (1.0 - g) / g
        w0 = [state.mdot] + list(state.flows)
        wG = [wA[k] + x * (wA[k] - w0[k]) for k in range(n)]
        eG = None
        if eA is not None:
            e0 = self._enthalpy_flows(state, w0)
            eG = [eA[k] + x * (eA[k] - e0[k]) for k in range(n)]
        wB, eB, mB, UB = self._stage(mb, Ub, wG, eG, c, V1, dv, h, A1, fixed_B, state, tB, mA, UA)
        pB = [self._gm1 * UB[j] / V1[j] for j in range(n)]
        dM = b * wA[0] + c * wB[0]
        work = math.fsum(((1.0 - g) * pA[j] + g * pB[j]) * dv[j] for j in range(n))
        passed = [state.passed[k - 1] + b * wA[k] + c * wB[k] for k in range(1, n)]
        return self._state(tB, mB, UB, V1, A1, supply.mass_flow(tB, pB[0]), wB[1:], passed,
                           state.mass_supplied + dM, state.enthalpy_supplied + self._cpTs * dM, state.work + work)

    def _stage(self, mb, Ub, w_guess, e_guess, c, V, dv, h, areas, fixed, state, ts, fallback_m, fallback_U):
        """Solve one implicit stage for the orifices' flows: returns (w, e, m, U) with
        m_j = mb_j + c (w_j - w_{j+1}) and (adiabatic)
        U_j (1 + c beta_j) = Ub_j + c (e_j - e_{j+1}), beta_j = (gamma - 1) (dV_j/dt) / V_j."""
        if self.adiabatic:
            return self._stage_adiabatic(mb, Ub, w_guess, e_guess, c, V, dv, h, areas, fixed, state, ts, fallback_m,
                                         fallback_U)
        return self._stage_isothermal(mb, w_guess, c, V, areas, fixed, state, ts, fallback_m)

    def _enthalpy_flows(self, state: ChainState, w: list) -> list:
        """e_k = c_p T_up w_k of the flows w at the state's temperatures (e_0: the supply's)."""
        T, cp = state.T, self._cp
        return [self._cpTs * w[0]] + [cp * (T[k - 1] if w[k] >= 0.0 else T[k]) * w[k] for k in range(1, len(w))]

    @staticmethod
    def _fail(state, ts, why: str):
        raise _StageFailure(ts, why)

    def _stage_isothermal(self, mb, w_guess, c, V, areas, fixed, state, ts, fallback_m):
        n = self.segments
        T0 = self.volume.temperature
        kap = [self._R * T0 / V[j] for j in range(n)]
        flow = self._flow
        k2 = [0.0] + [self._k2_unit * a * a for a in areas]
        w = list(w_guess)
        if fixed is not None:
            w[0] = fixed
        m = self._masses(mb, w, c)
        if min(m) <= 0.0:  # a guess that empties a segment: the flows that give the fallback's masses
            w = self._flows_to(mb, fallback_m, c, fixed)
            m = self._masses(mb, w, c)
            if min(m) <= 0.0:
                self._fail(state, ts, "empties a segment")
        sub = [0.0] * n
        diag = [0.0] * n
        sup = [0.0] * n
        res = [0.0] * n
        prev = math.inf
        for _ in range(NEWTON_ITERATIONS):
            p = [m[j] * kap[j] for j in range(n)]
            # orifice 0: the supply into segment 0
            w0 = w[0]
            if fixed is not None:
                res[0], diag[0], sup[0] = w0 - fixed, 1.0, 0.0
            else:
                G, Gb = self._supply_squared(p[0])
                r_open = w0 * abs(w0) - G
                if r_open < w0:  # the valve's complementarity: min(w, w|w| - G) = 0
                    res[0], diag[0], sup[0] = r_open, _slope(w0, G) - c * Gb * kap[0], c * Gb * kap[0]
                else:  # shut: w = 0
                    res[0], diag[0], sup[0] = w0, 1.0, 0.0
            for k in range(1, n):
                wk = w[k]
                if k2[k] == 0.0:
                    res[k], sub[k], diag[k], sup[k] = wk, 0.0, 1.0, 0.0
                    continue
                G, Ga, Gb, _ = signed_flow_squared(flow, k2[k], p[k - 1], T0, p[k], T0)
                res[k] = wk * abs(wk) - G
                sub[k] = -c * Ga * kap[k - 1]
                diag[k] = _slope(wk, G) + c * (Ga * kap[k - 1] - Gb * kap[k])
                sup[k] = c * Gb * kap[k] if k < n - 1 else 0.0
            dw = _tridiagonal(sub, diag, sup, [-r for r in res])

            def trial(lam):
                w_new = [w[k] + lam * dw[k] for k in range(n)]
                m_new = self._masses(mb, w_new, c)
                return (w_new, m_new) if min(m_new) > 0.0 else None

            lam, (w_new, m_new) = self._damped(trial, state, ts)
            size = math.inf
            if lam == 1.0:
                size = abs(c * dw[0]) / m_new[0]
                for k in range(1, n):
                    size = max(size, abs(c * dw[k]) / (m_new[k - 1] + m_new[k]))
            w, m = w_new, m_new
            if _converged(size, prev):
                return w, None, m, [x * self._cv * T0 for x in m]
            prev = size
        self._fail(state, ts, f"did not converge in {NEWTON_ITERATIONS} Newton iterations")

    def _supply_squared(self, p: float) -> tuple[float, float]:
        """(G_s, dG_s/dp) of the supply orifice into a segment at p [Pa]: G_s =
        K^2 p_s^2 psi^2(p/p_s) / T_s, with psi^2's formula continued past r = 1, where it is
        negative (the flow the check valve stops; docs/theory.md §12)."""
        ps = self._ps
        psi2, slope = self._flow.squared_slope(ps, p)
        s = self._k2s / self._Ts
        return s * ps * ps * psi2, s * ps * slope

    def _damped(self, trial, state, ts) -> tuple:
        """(lam, trial(lam)) for the first lam = 1, 1/2, 1/4, ... at which Newton's
        correction, scaled by lam, leaves every segment some mass and energy (``trial``
        returns None where it does not)."""
        lam = 1.0
        while True:
            out = trial(lam)
            if out is not None:
                return lam, out
            lam *= 0.5
            if lam < 1e-12:
                self._fail(state, ts, "empties a segment")

    @staticmethod
    def _flows_to(base, target, c, first) -> list:
        """Flows w with base_j + c (w_j - w_{j+1}) = target_j for j < n - 1 (w_0 = ``first``,
        or the one that makes segment 0's target too; the last segment takes the rest)."""
        n = len(base)
        w = [0.0] * n
        # w_0: given, or the one that makes the total match the targets' total
        w[0] = (math.fsum(target) - math.fsum(base)) / c if first is None else first
        for j in range(n - 1):
            w[j + 1] = w[j] - (target[j] - base[j]) / c
        return w

    @staticmethod
    def _masses(mb, w, c) -> list:
        n = len(mb)
        return [mb[j] + c * (w[j] - (w[j + 1] if j + 1 < n else 0.0)) for j in range(n)]

    def _energies(self, Ub, e, c, d) -> list:
        n = len(Ub)
        return [(Ub[j] + c * (e[j] - (e[j + 1] if j + 1 < n else 0.0))) / d[j] for j in range(n)]

    def _stage_adiabatic(self, mb, Ub, w_guess, e_guess, c, V, dv, h, areas, fixed, state, ts, fallback_m,
                         fallback_U):
        n = self.segments
        gm1, cv, cp, cpTs = self._gm1, self._cv, self._cp, self._cpTs
        flow = self._flow
        k2 = [0.0] + [self._k2_unit * a * a for a in areas]
        # U_j (1 + c beta_j) = Ub_j + c (e_j - e_{j+1}):  the work p_j dV_j/dt = beta_j U_j
        d = [1.0 + c * gm1 * dv[j] / (h * V[j]) for j in range(n)]
        if min(d) <= 0.0:
            self._fail(state, ts, "compresses a segment too fast for one step")
        cd = [c / x for x in d]
        gv = [gm1 / x for x in V]  # dp_j/dU_j
        w = list(w_guess)
        e = self._enthalpy_flows(state, w) if e_guess is None else list(e_guess)
        if fixed is not None:
            w[0], e[0] = fixed, cpTs * fixed
        m = self._masses(mb, w, c)
        U = self._energies(Ub, e, c, d)
        if min(m) <= 0.0 or min(U) <= 0.0:  # as in _stage_isothermal
            w = self._flows_to(mb, fallback_m, c, fixed)
            e = self._flows_to(Ub, [fallback_U[j] * d[j] for j in range(n)], c,
                               None if fixed is None else cpTs * fixed)
            m = self._masses(mb, w, c)
            U = self._energies(Ub, e, c, d)
            if min(m) <= 0.0 or min(U) <= 0.0:
                self._fail(state, ts, "empties a segment")
        zero = (0.0, 0.0, 0.0, 0.0)
        shut = (1.0, 0.0, -cpTs, 1.0)
        sub = [zero] * n
        diag = [zero] * n
        sup = [zero] * n
        rhs = [(0.0, 0.0)] * n
        p = [0.0] * n
        T = [0.0] * n
        prev = math.inf
        for _ in range(NEWTON_ITERATIONS):
            for j in range(n):
                p[j] = U[j] * gv[j]
                T[j] = U[j] / (cv * m[j])
            # orifice 0, the supply: rho_w = w|w| - G_s(p_0) (or w - fixed, or w: valve shut),
            # rho_e = e - c_p T_s w; the right-hand sides are -rho
            w0 = w[0]
            re0 = cpTs * w0 - e[0]
            if fixed is not None:
                rhs[0], diag[0], sup[0] = (fixed - w0, re0), shut, zero
            else:
                G, Gp = self._supply_squared(p[0])
                r_open = w0 * abs(w0) - G
                if r_open < w0:  # the valve's complementarity: min(w, w|w| - G) = 0
                    x = c * Gp * gv[0] / d[0]  # c dG/dU_0 / d_0
                    slope = 2.0 * abs(w0)
                    floor = math.sqrt(abs(G))
                    rhs[0] = (-r_open, re0)
                    diag[0] = (slope if slope >= floor else floor, -x, -cpTs, 1.0)
                    sup[0] = (0.0, x, 0.0, 0.0)
                else:  # shut: w = 0
                    rhs[0], diag[0], sup[0] = (-w0, re0), shut, zero
            for k in range(1, n):
                a = k - 1
                wk = w[k]
                if k2[k] == 0.0:
                    rhs[k] = (-wk, -e[k])
                    sub[k], diag[k], sup[k] = zero, (1.0, 0.0, 0.0, 1.0), zero
                    continue
                Ta, Tb = T[a], T[k]
                G, Gpa, Gpb, up_a = signed_flow_squared(flow, k2[k], p[a], Ta, p[k], Tb)
                # rho_w = w|w| - G: G's upstream side is the higher pressure's;
                # d rho_w/dm_up = G/m_up (through T_up), d rho_w/dU_up = G/U_up - dG/dp dp/dU
                if up_a:
                    rwma, rwua, rwmb, rwub = -G / m[a], G / U[a] - Gpa * gv[a], 0.0, -Gpb * gv[k]
                else:
                    rwma, rwua, rwmb, rwub = 0.0, -Gpa * gv[a], -G / m[k], G / U[k] - Gpb * gv[k]
                # rho_e = e - c_p T_u w, the enthalpy from the side the flow w comes from
                if wk >= 0.0:
                    Tu = Ta
                    rema, reua, remb, reub = cp * wk * Ta / m[a], -cp * wk / (cv * m[a]), 0.0, 0.0
                else:
                    Tu = Tb
                    rema, reua, remb, reub = 0.0, 0.0, cp * wk * Tb / m[k], -cp * wk / (cv * m[k])
                rhs[k] = (G - wk * abs(wk), cp * Tu * wk - e[k])
                ca, cb = cd[a], cd[k]
                slope = 2.0 * abs(wk)
                floor = math.sqrt(abs(G))
                sub[k] = (rwma * c, rwua * ca, rema * c, reua * ca)
                diag[k] = ((slope if slope >= floor else floor) + c * (rwmb - rwma), rwub * cb - rwua * ca,
                           -cp * Tu + c * (remb - rema), 1.0 + reub * cb - reua * ca)
                if k < n - 1:
                    sup[k] = (-rwmb * c, -rwub * cb, -remb * c, -reub * cb)
            dz = _block_tridiagonal(sub, diag, sup, rhs)

            def trial(lam):
                w_new = [w[k] + lam * dz[k][0] for k in range(n)]
                e_new = [e[k] + lam * dz[k][1] for k in range(n)]
                m_new = self._masses(mb, w_new, c)
                U_new = self._energies(Ub, e_new, c, d)
                return (w_new, e_new, m_new, U_new) if min(m_new) > 0.0 and min(U_new) > 0.0 else None

            lam, (w_new, e_new, m_new, U_new) = self._damped(trial, state, ts)
            size = math.inf
            if lam == 1.0:
                dw0, de0 = dz[0]
                size = max(abs(c * dw0) / m_new[0], abs(c * de0) / U_new[0])
                for k in range(1, n):
                    dwk, dek = dz[k]
                    x = max(abs(c * dwk) / (m_new[k - 1] + m_new[k]), abs(c * dek) / (U_new[k - 1] + U_new[k]))
                    if x > size:
                        size = x
            w, e, m, U = w_new, e_new, m_new, U_new
            if _converged(size, prev):
                return w, e, m, U
            prev = size
        self._fail(state, ts, f"did not converge in {NEWTON_ITERATIONS} Newton iterations")
