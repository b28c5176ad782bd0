"""The joints of a z-fold as a co-simulation master sees them: the law of every fold,
moved from one communication point to the next.

The kink law is set-valued at phi = 0 (M jumps from 0 to 2 M_w).  Both adapters use the
regularization of TubeKink.fmu (``docs/theory.md §9``): for ``|phi| < phi_reg`` M is the
chord ``M(phi_reg) phi / phi_reg``.  The deployment does not depend on ``phi_reg``
(:func:`tubefold.deploy.studies.regularization_study`).

* :class:`LibraryJoints`: the library's law (:class:`tubefold.joint.JointLaw`) called directly;
* :class:`FMUJoints`: one co-simulation instance of TubeKink.fmu (or TubeKinkNative.fmu)
  per fold, through fmpy (:class:`tubefold.deploy.fmu.FMU`).
"""
from __future__ import annotations

import numpy as np

from ..joint import JointLaw
from ..kink.law import PARTITIONS
from .fmu import FMU
from .model import ZFold

__all__ = ["FoldJoints", "LibraryJoints", "FMUJoints", "fold_law"]


class FoldJoints:
    """The laws of all folds of a z-fold.

    ``start(phi)`` gives M [N m] of each fold at t = 0; ``advance(t, h, phi)`` moves the
    laws from t to t + h and gives M at ``phi`` (the folds' angles at t + h [rad]);
    ``reread(phi)`` gives M at other angles at the same communication point.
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

    def _eval(self, phi):
        m = self._moment
        return np.array([m(p) for p in phi.tolist()])

    def start(self, phi):
        return self._eval(phi)

    def advance(self, t, h, phi):
        return self._eval(phi)

    def reread(self, phi):
        return self._eval(phi)


class FMUJoints(FoldJoints):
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
        super().__init__(zfold, fold_law(zfold).breakpoints)
        self.fmu = fmu
        self._owns_fmu = owns_fmu
        self._label = fmu.path.name
        self._vr_phi, self._vr_out = fmu.vrs("phi"), fmu.vrs("phi", "M")
        self.calls = 0
        self.slaves = []
        self._closed = False
        self._t = 0.0
        phi0 = zfold.initial_phi()
        try:
            for j in range(self.folds):
                s = fmu.slave(f"fold{j + 1}_{fmu.instances + 1}")
                self.slaves.append(s)
                fmu.initialize(s, {"p": zfold.pressure, "R0": zfold.radius, "L": zfold.segment_length,
                                   "phi_reg": zfold.phi_reg, "phi": float(phi0[j])},
                               {"partition": PARTITIONS.index(zfold.partition)})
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
                raise RuntimeError(f"{self._label} of fold {j + 1} refused the step at t = {t!r} s "
                                   f"(phi = {x!r} rad): {exc}") from exc
            out[j] = self._read(j, s, x, t + h)
        self.calls += 3 * self.folds
        self._t = t + h
        return out

    def reread(self, phi):
        return self._reads(phi, self._t)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                for s in self.slaves:
                    FMU.release(s)
            finally:
                if self._owns_fmu:
                    self.fmu.close()
