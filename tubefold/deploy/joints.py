"""The joints of a z-fold as a co-simulation master sees them: the law of every fold,
moved from one communication point to the next.

The kink law is set-valued at phi = 0 (M jumps from 0 to 2 M_w).  Both adapters use the
regularization of TubeKink.fmu (``docs/theory.md §9``): for ``|phi| < phi_reg`` M is the
chord ``M(phi_reg) phi / phi_reg``.  The deployment does not depend on ``phi_reg``
(:func:`tubefold.deploy.studies.regularization_study`).

* :class:`LibraryJoints`: the library's law (:class:`tubefold.joint.JointLaw`) called directly;
* :class:`FMUJoints`: one co-simulation instance of TubeKink.fmu (or TubeKinkNative.fmu)
  per fold, through fmpy (:class:`tubefold.deploy.fmu.FMU`);
* :class:`MEJoints`: one model-exchange instance of TubeKinkNative.fmu per fold, its
  breakpoints learned from the FMU's event indicators and its branch switched in event
  mode where an indicator changes sign.
"""
from __future__ import annotations

import ctypes

import numpy as np

from ..joint import JointLaw
from ..kink.law import PARTITIONS
from .fmu import FMU
from .model import ZFold

__all__ = ["FoldJoints", "LibraryJoints", "FMUJoints", "MEJoints", "fold_law"]


class FoldJoints:
    """The laws of all folds of a z-fold.

    ``start(phi)`` gives M [N m] of each fold at t = 0; ``advance(t, h, phi)`` moves the
    laws from t to t + h and gives M at ``phi`` (the folds' angles at t + h [rad]);
    ``reread(phi)`` gives M at other angles at the same communication point.  phi: an
    array or a list of floats; M: a list or an array of floats, one per fold.
    ``breakpoints``: the sorted signed phi [rad] where a law or its slope jumps (the
    master ends a step there).  ``calls`` counts the FMI calls (0 for the library).  A context
    manager: ``close()`` frees what it holds.
    """

    name = "law"
    calls = 0

    def __init__(self, zfold: ZFold, breakpoints: tuple[float, ...]) -> None:
        self.zfold = zfold
        self.folds = zfold.folds
        self.breakpoints = tuple(sorted(breakpoints))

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


def _floats(phi) -> list:
    """The angles ``phi`` (an array, a list of Python floats as the master passes, or
    another sequence) as a list of Python floats."""
    if type(phi) is list:
        return phi
    return phi.tolist() if isinstance(phi, np.ndarray) else [float(x) for x in phi]


def fold_law(zfold: ZFold) -> JointLaw:
    """The library's joint law of one fold of ``zfold`` (its tube L = L_seg, partition,
    phi_reg; domain as ``KinkLaw(method="table")``)."""
    return JointLaw.from_tube(zfold.fold_tube, zfold.partition, zfold.phi_reg)


class LibraryJoints(FoldJoints):
    """The library's joint law (:class:`tubefold.joint.JointLaw`, its table and the ramp
    below phi_reg) called directly, its moment only; the breakpoints are the law's."""

    name = "library"

    def __init__(self, zfold: ZFold) -> None:
        self.law = fold_law(zfold)
        super().__init__(zfold, self.law.breakpoints)
        self._moment = self.law.moment

    def start(self, phi) -> list:
        m = self._moment
        return [m(p) for p in (phi if type(phi) is list else _floats(phi))]

    def advance(self, t, h, phi) -> list:
        return self.start(phi)

    reread = start


class _FMUFolds(FoldJoints):
    """What both FMU adapters share: one instance per fold of ``fmu`` in ``instances``,
    its start values, reading again at the last communication point, closing."""

    def _open(self, fmu: FMU, owns_fmu: bool) -> None:
        self.fmu = fmu
        self._owns_fmu = owns_fmu
        self._label = fmu.path.name
        self.calls = 0
        self.instances: list = []
        self._closed = False
        self._t = 0.0

    def _initialize(self, instance, zfold: ZFold, phi: float) -> None:
        """The parameters of ``zfold``'s fold tube and the start angle, then out of initialization."""
        self.fmu.initialize(instance, {"p": zfold.pressure, "R0": zfold.radius, "L": zfold.segment_length,
                                       "phi_reg": zfold.phi_reg, "phi": phi},
                            {"partition": PARTITIONS.index(zfold.partition)})

    def reread(self, phi):
        return self._reads(phi, self._t)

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
    """One co-simulation instance (fmpy ``FMU2Slave``) of TubeKink.fmu per fold.

    Parameters set before initialization: p, R0, L = L_seg, partition, phi_reg; phi
    (the start angle) too.  Per communication step from t to t + h and fold:
    fmi2SetReal(phi(t + h)), fmi2DoStep(t, h), fmi2GetReal(phi, M).  The FMU rejects a
    bad phi at fmi2SetReal by keeping the old one and discarding the next fmi2DoStep;
    the phi read back with M guards the extra reads at an event, which have no doStep.
    ``owns_fmu``: close ``fmu`` with the joints.
    """

    name = "FMU"

    def __init__(self, zfold: ZFold, fmu: FMU, owns_fmu: bool = False) -> None:
        self._open(fmu, owns_fmu)
        super().__init__(zfold, fold_law(zfold).breakpoints)
        self._vr_phi, self._vr_out = fmu.vrs("phi"), fmu.vrs("phi", "M")
        phi0 = zfold.initial_phi()
        try:
            for j in range(self.folds):
                s = fmu.slave(f"fold{j + 1}_{fmu.instances + 1}")
                self.instances.append(s)
                self._initialize(s, zfold, float(phi0[j]))
        except Exception:
            self.close()
            raise

    def _read(self, j: int, s, phi: float, t: float) -> float:
        got_phi, m = s.getReal(self._vr_out)
        if got_phi != phi:
            raise RuntimeError(f"{self._label} of fold {j + 1} rejected phi = {phi!r} rad at t = {t!r} s "
                               f"(it kept {got_phi!r})")
        return m

    def _reads(self, phi, t: float) -> np.ndarray:
        out = np.empty(self.folds)
        for j, s in enumerate(self.instances):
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
        for j, s in enumerate(self.instances):
            x = float(phi[j])
            s.setReal(vphi, [x])
            try:
                s.doStep(t, h)
            except FMICallException as exc:
                raise RuntimeError(f"{self._label} of fold {j + 1} refused the step at t = {t!r} s "
                                   f"(phi = {x!r} rad): {exc}") from exc
            out[j] = self._read(j, s, x, t + h)
        self.calls += 3 * self.folds
        self._t = t + h
        return out


class MEJoints(_FMUFolds):
    """One model-exchange instance (fmpy ``FMU2Model``) of TubeKinkNative.fmu per fold.

    The FMU has no continuous states; its outputs depend on the input phi and on the
    active branch of the law, a discrete state that changes only in event mode.  Its
    event indicators are affine in phi and vanish at the law's breakpoints (z = phi - b
    or -phi - b).  The adapter

    * learns the breakpoints from them at initialization: each indicator read at
      phi = 0 and at ``PROBE`` [rad] gives its slope and its root, refined by one Newton
      step at the root (indicators that do not change are unused); so the master, which
      locates where a fold's position polynomial over the step reaches a breakpoint (its
      exact root), ends its steps where an indicator changes sign;
    * per step: fmi2SetTime(t + h), fmi2SetReal(phi), fmi2GetReal(M) in continuous-time
      mode (the active branch), then fmi2GetEventIndicators: where one has changed sign
      (at an event the master reads the law again just beyond the breakpoint, or the
      master passed over one with ``events=False``), fmi2EnterEventMode,
      fmi2NewDiscreteStates until no new ones are needed, fmi2EnterContinuousTimeMode,
      and M read again on the branch entered; then fmi2CompletedIntegratorStep.

    So M is the law at phi on the branch phi is in, as in co-simulation.  ``switches``
    counts the branch switches.  ``owns_fmu``: close ``fmu`` with the joints.
    """

    name = "FMU (model exchange)"
    #: The second angle [rad] at which the indicators are read to learn their slopes.
    PROBE = 0.5

    def __init__(self, zfold: ZFold, fmu: FMU, owns_fmu: bool = False) -> None:
        self._open(fmu, owns_fmu)
        nz = int(fmu.model_description.numberOfEventIndicators or 0)
        if fmu.me_identifier is None or nz == 0:
            if owns_fmu:
                fmu.close()
            raise ValueError(f"{self._label} has no model-exchange interface with event indicators")
        self._vr_phi, self._vr_m = fmu.vrs("phi"), fmu.vrs("M")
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
                m.setReal(self._vr_phi, [float(phi0[j])])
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
            m.setReal(self._vr_phi, [x])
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

    @staticmethod
    def _discrete_states(m) -> None:
        while m.newDiscreteStates()[0]:
            pass

    def _moment(self, j: int, m, x: float, t: float) -> float:
        from fmpy.fmi1 import FMICallException

        try:
            m.setReal(self._vr_phi, [x])
            value = m.getReal(self._vr_m)[0]
            signs = self._indicator_signs(m)
            self.calls += 3
            if signs != self._signs[j]:  # a breakpoint passed: the branch beyond it
                m.enterEventMode()
                self._discrete_states(m)
                m.enterContinuousTimeMode()
                value = m.getReal(self._vr_m)[0]
                self._signs[j] = signs
                self.switches += 1
                self.calls += 4
        except FMICallException as exc:
            raise RuntimeError(f"{self._label} (model exchange) of fold {j + 1} refused phi = {x!r} rad "
                               f"at t = {t!r} s: {exc}") from exc
        return value

    def _reads(self, phi, t: float) -> np.ndarray:
        return [self._moment(j, m, x, t) for j, (m, x) in enumerate(zip(self.instances, _floats(phi)))]

    def start(self, phi):
        return self._reads(phi, 0.0)

    def advance(self, t, h, phi):
        self._t = t + h
        for m in self.instances:
            m.setTime(self._t)
        out = self._reads(phi, self._t)
        for m in self.instances:
            m.completedIntegratorStep()
        self.calls += 2 * self.folds
        return out
