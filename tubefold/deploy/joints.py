"""Where a fold law comes from: the joints of a z-fold as a master sees them, one
adapter protocol (:class:`FoldJoints`) for the library's law and for TubeKink.fmu and
TubeKinkNative.fmu in co-simulation and model exchange, FMI 2.0 and FMI 3.0.

The kink law is set-valued at phi = 0 (M jumps from 0 to 2 M_w).  Every adapter uses
the regularization of TubeKink.fmu (``docs/theory.md §9``): for ``|phi| < phi_reg`` M
is the chord ``M(phi_reg) phi / phi_reg``.

Every call takes the folds' gauge pressures p [Pa] (one per fold: the gas model's p(t);
``docs/theory.md §13``).  An FMU whose ``p`` is an input takes it at every step; one
whose ``p`` is a parameter (the FMUs of the first family) is initialized at the scene's
pressure and refuses a run in which p changes, naming the FMU.

* :class:`LibraryJoints`: :class:`tubefold.joint.JointLaw` called directly;
* :class:`FMUJoints`: one co-simulation instance per fold (FMU2Slave / FMU3Slave);
* :class:`MEJoints`: one model-exchange instance of TubeKinkNative.fmu per fold
  (FMU2Model / FMU3Model), its breakpoints learned from its event indicators and its
  branch switched in event mode where an indicator changes sign.
"""
from __future__ import annotations

import ctypes
from typing import Optional, Sequence

import numpy as np

from ..joint import JointLaw
from ..kink.law import PARTITIONS
from .fmu import FMU
from .scene import ZFold

__all__ = ["FoldJoints", "LibraryJoints", "FMUJoints", "MEJoints", "fold_law", "fold_laws"]

Floats = list


class FoldJoints:
    """The laws of all folds of a z-fold (the adapter protocol).

    ``start(phi, p)`` gives M [N m] of each fold at t = 0; ``advance(t, h, phi, p)`` moves
    the laws from t to t + h and gives M at the folds' angles ``phi`` [rad] and gauge
    pressures ``p`` [Pa] at t + h; ``reread(phi, p)`` gives M at other angles at the same
    communication point (an event).  phi, p: lists of floats (or arrays), one per fold;
    M: a list (or array) of floats.  ``breakpoints``: the sorted signed phi [rad] where a
    law or its slope jumps (the master ends a step there).  ``calls`` counts the FMI
    calls (0 for the library).  A context manager: ``close()`` frees what it holds.
    """

    name = "law"
    calls = 0

    def __init__(self, zfold: ZFold, breakpoints: Sequence[float]) -> None:
        self.zfold = zfold
        self.folds = zfold.folds
        self.breakpoints = tuple(sorted(breakpoints))

    def start(self, phi, p) -> Floats:
        raise NotImplementedError

    def advance(self, t: float, h: float, phi, p) -> Floats:
        raise NotImplementedError

    def reread(self, phi, p) -> Floats:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _floats(x) -> list:
    """An array, a list of Python floats (as the master passes) or another sequence as
    a list of Python floats."""
    if type(x) is list:
        return x
    return x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]


def fold_law(zfold: ZFold) -> JointLaw:
    """The library's joint law of one fold of ``zfold`` (its tube L = L_seg at the scene's
    pressure, partition, phi_reg; domain as ``KinkLaw(method="table")``)."""
    return JointLaw.from_tube(zfold.fold_tube, zfold.partition, zfold.phi_reg)


_LAWS: dict = {}


def fold_laws(zfold: ZFold) -> JointLaw:
    """:func:`fold_law`, built once per process for each tube, partition and phi_reg
    (the law is immutable; the master, the volumes and the records share it)."""
    key = (zfold.radius, zfold.segment_length, zfold.pressure, zfold.partition, zfold.phi_reg)
    law = _LAWS.get(key)
    if law is None:
        if len(_LAWS) > 64:
            _LAWS.clear()
        law = _LAWS[key] = fold_law(zfold)
    return law


class LibraryJoints(FoldJoints):
    """The library's joint law (:class:`tubefold.joint.JointLaw`, its table and the ramp
    below phi_reg) called directly; the breakpoints are the law's.

    :meth:`volumes` gives the folds' gas volumes and their rates with their moments at the
    law's own pressure p_0 in one interval search each (``JointLaw.moment_volume``); an
    :meth:`advance` at the same angles that follows it takes M = (p / p_0) M(p_0) from
    those (M is linear in p > 0, none at p <= 0), so a gas-coupled step costs one table
    search per fold."""

    name = "library"

    def __init__(self, zfold: ZFold) -> None:
        self.law = fold_laws(zfold)
        super().__init__(zfold, self.law.breakpoints)
        self._moment = self.law.moment
        self._mv = self.law.moment_volume
        self._seen = None  # the angles of the last volumes() call
        self._unit: list = []
        self._default = None  # a pressure list found to hold the law's own pressure everywhere
        self._per_pa = 1.0 / self.law.pressure

    def _is_default(self, p) -> bool:
        """Whether every p is the law's own pressure (the fast call without it)."""
        if p is self._default:
            return True
        if all(q == self.law.pressure for q in p):
            self._default = p
            return True
        return False

    def start(self, phi, p) -> Floats:
        m = self._moment
        if self._is_default(p):
            return [m(x) for x in _floats(phi)]
        return [m(x, q) for x, q in zip(_floats(phi), p)]

    def volumes(self, phi) -> tuple[tuple, tuple]:
        """(V [m^3], dV/dphi [m^3/rad]) of each fold at ``phi`` (both halves)."""
        mv = self._mv
        unit, vol, rate = [], [], []
        for x in (phi if type(phi) is list else _floats(phi)):
            m, v, dv = mv(x)
            unit.append(m)
            vol.append(v)
            rate.append(dv)
        self._seen, self._unit = phi, unit
        return vol, rate

    def advance(self, t, h, phi, p) -> Floats:
        if phi is self._seen:
            self._seen = None
            r, q = self._per_pa, p[0]
            if p.count(q) == len(p):  # one pressure for every fold (one control volume)
                f = q * r if q > 0.0 else 0.0
                return [f * m for m in self._unit]
            return [q * r * m if q > 0.0 else 0.0 for q, m in zip(p, self._unit)]
        m = self._moment
        if p is self._default or self._is_default(p):
            return [m(x) for x in phi] if type(phi) is list else [m(x) for x in _floats(phi)]
        return [m(x, q) for x, q in zip(_floats(phi), p)]

    reread = start


class _FMUFolds(FoldJoints):
    """What both FMU adapters share: one instance per fold of ``fmu`` in ``instances``,
    the FMI version's calls, the pressure (an input, or a parameter fixed at the
    scene's), reading again at the last communication point, closing."""

    def _open(self, fmu: FMU, owns_fmu: bool) -> None:
        self.fmu = fmu
        self._owns_fmu = owns_fmu
        self._label = f"{fmu.path.name} (FMI {fmu.fmi_version}.0)"
        self.calls = 0
        self.instances: list = []
        self._closed = False
        self._t = 0.0
        self._fmi3 = fmu.fmi_version == 3
        variable = next((v for v in fmu.model_description.modelVariables if v.name == "p"), None)
        if variable is None:
            raise ValueError(f"{self._label} has no variable p (the gauge pressure)")
        self.pressure_input = variable.causality == "input"
        self._p_fixed = None

    def _set(self, inst, vrs, values) -> None:
        (inst.setFloat64 if self._fmi3 else inst.setReal)(vrs, values)

    def _get(self, inst, vrs) -> list:
        return (inst.getFloat64 if self._fmi3 else inst.getReal)(vrs)

    def _initialize(self, instance, zfold: ZFold, phi: float) -> None:
        """The parameters of ``zfold``'s fold tube and the start angle, then out of
        initialization."""
        self.fmu.initialize(instance, {"p": zfold.pressure, "R0": zfold.radius, "L": zfold.segment_length,
                                       "phi_reg": zfold.phi_reg, "phi": phi},
                            {"partition": PARTITIONS.index(zfold.partition)})
        self._p_fixed = zfold.pressure

    def _pressures(self, p, t: float) -> Optional[list]:
        """The pressures to set at this call (None: p is the FMU's fixed parameter)."""
        p = _floats(p)
        if self.pressure_input:
            return p
        fixed = self._p_fixed
        for j, q in enumerate(p):
            if q != fixed:
                raise RuntimeError(
                    f"{self._label} has p as a fixed parameter ({fixed!r} Pa), but fold {j + 1} needs p = {q!r} Pa "
                    f"at t = {t!r} s: a run with a changing pressure needs an FMU that takes p as an input")
        return None

    def reread(self, phi, p):
        return self._reads(phi, p, self._t)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                for s in self.instances:
                    FMU.release(s)
            finally:
                if self._owns_fmu:
                    self.fmu.close()


class FMUJoints(_FMUFolds):
    """One co-simulation instance (FMU2Slave or FMU3Slave) of TubeKink.fmu or
    TubeKinkNative.fmu per fold.

    Parameters set before initialization: R0, L = L_seg, partition, phi_reg, and p (the
    scene's, as a start value where p is an input); phi (the start angle) too.  Per
    communication step from t to t + h and fold: set phi(t + h) (and p(t + h) where p is
    an input), doStep(t, h), get (phi, M).  A phi or p the FMU refuses is an error
    status at the set or a discarded doStep, which fmpy raises and this adapter reports
    naming the fold, the time and the value; the phi read back with M guards the extra
    reads at an event, which have no doStep.  ``owns_fmu``: close ``fmu`` with the joints.

    An FMU with the outputs V and dV_dphi (``gives_volumes``) gives the folds' gas
    volumes too (:meth:`volumes`: set phi, get V and dV/dphi, before the step), which
    the gas of a deployment then sums (:class:`~tubefold.deploy.loads.FoldVolumes`).
    """

    name = "FMU"

    def __init__(self, zfold: ZFold, fmu: FMU, owns_fmu: bool = False) -> None:
        self._open(fmu, owns_fmu)
        super().__init__(zfold, fold_laws(zfold).breakpoints)
        self._vr_phi, self._vr_out = fmu.vrs("phi"), fmu.vrs("phi", "M")
        self._vr_in = fmu.vrs("phi", "p") if self.pressure_input else self._vr_phi
        self.gives_volumes = "V" in fmu.vr and "dV_dphi" in fmu.vr
        self._vr_volume = fmu.vrs("V", "dV_dphi") if self.gives_volumes else None
        phi0 = zfold.initial_phi()
        try:
            for j in range(self.folds):
                s = fmu.slave(f"fold{j + 1}_{fmu.instances + 1}")
                self.instances.append(s)
                self._initialize(s, zfold, float(phi0[j]))
        except Exception:
            self.close()
            raise

    def _put(self, s, x: float, q) -> None:
        self._set(s, self._vr_in, [x] if q is None else [x, q])

    def volumes(self, phi) -> tuple[list, list]:
        """(V [m^3], dV/dphi [m^3/rad]) of each fold at ``phi`` from its FMU's outputs
        (phi set, no step: V depends on phi alone)."""
        vol, rate = [], []
        for s, x in zip(self.instances, _floats(phi)):
            self._set(s, self._vr_phi, [x])
            v, dv = self._get(s, self._vr_volume)
            vol.append(v)
            rate.append(dv)
        self.calls += 2 * self.folds
        return vol, rate

    def _read(self, j: int, s, phi: float, t: float) -> float:
        got_phi, m = self._get(s, self._vr_out)
        if got_phi != phi:
            raise RuntimeError(f"{self._label} of fold {j + 1} rejected phi = {phi!r} rad at t = {t!r} s "
                               f"(it kept {got_phi!r})")
        return m

    def _reads(self, phi, p, t: float) -> list:
        ps = self._pressures(p, t)
        out = []
        for j, (s, x) in enumerate(zip(self.instances, _floats(phi))):
            self._put(s, x, None if ps is None else ps[j])
            out.append(self._read(j, s, x, t))
        self.calls += 2 * self.folds
        return out

    def start(self, phi, p):
        return self._reads(phi, p, 0.0)

    def advance(self, t, h, phi, p):
        from fmpy.fmi1 import FMICallException  # fmpy defines it there (fmi2 and fmi3 raise it too)

        ps = self._pressures(p, t + h)
        out = []
        for j, (s, x) in enumerate(zip(self.instances, _floats(phi))):
            self._put(s, x, None if ps is None else ps[j])
            try:
                s.doStep(t, h)
            except FMICallException as exc:
                raise RuntimeError(f"{self._label} of fold {j + 1} refused the step at t = {t!r} s "
                                   f"(phi = {x!r} rad): {exc}") from exc
            out.append(self._read(j, s, x, t + h))
        self.calls += 3 * self.folds
        self._t = t + h
        return out


class MEJoints(_FMUFolds):
    """One model-exchange instance (FMU2Model or FMU3Model) of TubeKinkNative.fmu per fold.

    The FMU has no continuous states; its outputs depend on the inputs and on the
    active branch of the law, a discrete state that changes only in event mode.  Its
    event indicators are affine in phi and vanish at the law's breakpoints (z = phi - b
    or -phi - b).  The adapter

    * learns the breakpoints from them at initialization: each indicator read at
      phi = 0 and at ``PROBE`` [rad] gives its slope and its root, refined by one Newton
      step at the root (indicators that do not change are unused); so the master, which
      locates where a fold's position polynomial over the step reaches a breakpoint,
      ends its steps where an indicator changes sign;
    * per step: setTime(t + h), set phi (and p), get M in continuous-time mode (the
      active branch), then the event indicators: where one has changed sign,
      enterEventMode, new discrete states (FMI 2.0) or update discrete states (FMI 3.0)
      until none are needed, enterContinuousTimeMode, and M read again on the branch
      entered; then completedIntegratorStep.

    So M is the law at phi on the branch phi is in, as in co-simulation.  ``switches``
    counts the branch switches.  ``owns_fmu``: close ``fmu`` with the joints.
    """

    name = "FMU (model exchange)"
    #: The second angle [rad] at which the indicators are read to learn their slopes.
    PROBE = 0.5

    def __init__(self, zfold: ZFold, fmu: FMU, owns_fmu: bool = False) -> None:
        try:
            self._open(fmu, owns_fmu)
        except Exception:
            if owns_fmu:
                fmu.close()
            raise
        nz = int(fmu.model_description.numberOfEventIndicators or 0)
        if fmu.me_identifier is None or nz == 0:
            if owns_fmu:
                fmu.close()
            raise ValueError(f"{self._label} has no model-exchange interface with event indicators")
        self._vr_phi, self._vr_m = fmu.vrs("phi"), fmu.vrs("M")
        self._vr_in = fmu.vrs("phi", "p") if self.pressure_input else self._vr_phi
        self.switches = 0  # branch switches in event mode
        self._z = np.empty(nz)
        self._zp = self._z.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._nz = nz
        self._signs: list[list[bool]] = []
        phi0 = zfold.initial_phi()
        try:
            for j in range(zfold.folds):
                m = fmu.model(f"fold{j + 1}_{fmu.instances + 1}")
                self.instances.append(m)
                self._initialize(m, zfold, float(phi0[j]))  # now in event mode
                if j == 0:
                    breakpoints = self._learn_breakpoints(m)
                self._set(m, self._vr_phi, [float(phi0[j])])
                self._discrete_states(m)
                m.enterContinuousTimeMode()
                self._signs.append(self._indicator_signs(m))
        except Exception:
            self.close()
            raise
        super().__init__(zfold, breakpoints)

    def _indicators(self, m) -> np.ndarray:
        m.getEventIndicators(self._zp, self._nz)
        return self._z

    def _indicator_signs(self, m) -> list[bool]:
        return (self._indicators(m) > 0.0).tolist()

    def _learn_breakpoints(self, m) -> tuple[float, ...]:
        """The roots of the event indicators (affine in phi), read in event mode."""
        def at(x):
            self._set(m, self._vr_phi, [x])
            return self._indicators(m).copy()

        z0, z1 = at(0.0), at(self.PROBE)
        roots = []
        for i in range(self._nz):
            slope = (z1[i] - z0[i]) / self.PROBE
            if slope == 0.0:
                continue  # an unused indicator
            r = -z0[i] / slope
            r -= at(r)[i] / slope  # one Newton step at the root
            roots.append(float(r))
        return tuple(sorted(roots))

    def _discrete_states(self, m) -> None:
        update = m.updateDiscreteStates if self._fmi3 else m.newDiscreteStates
        while update()[0]:
            pass

    def _moment(self, j: int, m, x: float, q, t: float) -> float:
        from fmpy.fmi1 import FMICallException

        try:
            self._set(m, self._vr_in, [x] if q is None else [x, q])
            value = self._get(m, self._vr_m)[0]
            signs = self._indicator_signs(m)
            self.calls += 3
            if signs != self._signs[j]:  # a breakpoint passed: the branch beyond it
                m.enterEventMode()
                self._discrete_states(m)
                m.enterContinuousTimeMode()
                value = self._get(m, self._vr_m)[0]
                self._signs[j] = signs
                self.switches += 1
                self.calls += 4
        except FMICallException as exc:
            raise RuntimeError(f"{self._label} (model exchange) of fold {j + 1} refused phi = {x!r} rad "
                               f"at t = {t!r} s: {exc}") from exc
        return value

    def _reads(self, phi, p, t: float) -> list:
        ps = self._pressures(p, t)
        return [self._moment(j, m, x, None if ps is None else ps[j], t)
                for j, (m, x) in enumerate(zip(self.instances, _floats(phi)))]

    def start(self, phi, p):
        return self._reads(phi, p, 0.0)

    def advance(self, t, h, phi, p):
        self._t = t + h
        for m in self.instances:
            m.setTime(self._t)
        out = self._reads(phi, p, self._t)
        for m in self.instances:
            m.completedIntegratorStep()
        self.calls += 2 * self.folds
        return out
