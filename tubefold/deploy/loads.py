"""What acts on the z-fold's chain besides its inertia (``docs/theory.md §13``): the
fold laws at their pressure, the folds' dampers, gravity, and the gas that sets the
pressure.

* The pressure (:func:`pressure_source`): :class:`ConstantPressure`, the scene's
  gauge pressure from t = 0 on (a step at t = 0, the first schema's model), or
  :class:`GasPressure`, a control volume of :mod:`tubefold.gas` fed by a supply, whose
  volume is the tube's: ``V = V_straight - sum_j (V_fold_straight - V_j(phi_j))``, V_j
  the gas volume of fold j's tube (both halves, ``JointLaw.volume``).  With one control
  volume every fold sees its gauge pressure; with one per segment (``gas_model =
  "segments"``) fold j sees the mean of its two segments' pressures (each half of the
  fold takes M_half = -p dV_half/dphi at its own segment's pressure).
* :class:`FoldVolumes`: the volumes V_j and rates dV_j/dphi of the folds, from the
  library law's table (the law the gas sees, whichever law gives the moments).
* The dampers' coefficient and gravity are numbers of the scene
  (:attr:`~tubefold.deploy.scene.ZFold.damping_coefficient`, ``ZFold.gravity``); the
  chain's kernel applies them (:class:`~tubefold.deploy.mechanics.ChainKernel`).
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from ..kink.law import KinkLaw
from .joints import FoldJoints, LibraryJoints, fold_laws
from .scene import ZFold

__all__ = ["FoldVolumes", "ConstantPressure", "GasPressure", "pressure_source", "straight_volume", "fold_potential",
           "kink_law"]


_KINK: dict = {}


def kink_law(zfold: ZFold) -> KinkLaw:
    """The fold tube's KinkLaw on its table (built once per process for each tube)."""
    key = (zfold.radius, zfold.segment_length, zfold.pressure, zfold.partition)
    law = _KINK.get(key)
    if law is None:
        if len(_KINK) > 64:
            _KINK.clear()
        law = _KINK[key] = KinkLaw(zfold.fold_tube, zfold.partition, method="table")
    return law


def fold_potential(zfold: ZFold, phi, pressure=None) -> np.ndarray:
    """V(phi) = 2 int_0^|phi| M dphi' [J], the regularized law's potential of one fold
    (both halves) above the straight fold, for each phi [rad], at the gauge pressure
    ``pressure`` [Pa] (default the scene's; M is linear in p > 0, none at p <= 0).
    Above phi_reg it is the ramp's m_reg phi_reg / 2 plus p (V_half(phi_reg) -
    V_half(|phi|))."""
    law = kink_law(zfold)
    x = np.minimum(np.abs(np.asarray(phi, dtype=float)), law.phi_max)
    r = zfold.phi_reg
    m_reg = law.moment(r)
    xv = np.maximum(x, r)
    above = 0.5 * m_reg * r + zfold.pressure * (law.volume(r) - law.volume(xv))
    v = 2.0 * np.where(x < r, 0.5 * m_reg * x * x / r, above)
    if pressure is None:
        return v
    return v * (np.maximum(np.asarray(pressure, dtype=float), 0.0) / zfold.pressure)


#: The residual gas's default pressure in space [Pa abs]: a tube pumped down to near vacuum.
VACUUM = 1.0


def straight_volume(zfold: ZFold) -> float:
    """The straight tube's gas volume, pi R0^2 n L_seg [m^3]."""
    return math.pi * zfold.radius ** 2 * zfold.segments * zfold.segment_length


class FoldVolumes:
    """The folds' gas volumes: ``of(phi)`` -> (V_j [m^3], dV_j/dphi [m^3/rad]) lists,
    both halves of each fold (``JointLaw.moment_volume``, one interval search a fold;
    through the joints' own search when they are the library's), and the tube's
    ``total(V_j)`` [m^3]."""

    def __init__(self, zfold: ZFold, joints: FoldJoints) -> None:
        self.law = fold_laws(zfold)
        self._joints = joints if isinstance(joints, LibraryJoints) else None
        self._mv = self.law.moment_volume
        # the tube outside the folds' tubes: half of segment 1 and half of segment n
        self._rest = straight_volume(zfold) - zfold.folds * math.pi * zfold.radius ** 2 * zfold.segment_length

    def of(self, phi: list) -> tuple[list, list]:
        if self._joints is not None:
            return self._joints.volumes(phi)
        mv = self._mv
        vol, rate = [], []
        for x in phi:
            _, v, dv = mv(x, 1.0)
            vol.append(v)
            rate.append(dv)
        return vol, rate

    def total(self, volumes: Sequence[float]) -> float:
        """V = the rest of the straight tube + sum_j V_j [m^3]."""
        return self._rest + math.fsum(volumes)

    def arrays(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(V_j, dV_j/dphi) at every record (arrays of the shape of ``phi``)."""
        v = self.law.evaluate(np.clip(phi, -self.law.phi_max, self.law.phi_max))
        return v.volume, v.volume_rate


class ConstantPressure:
    """The scene's gauge pressure p at every fold from t = 0 on [Pa]."""

    needs_volumes = False
    model = "constant"

    def __init__(self, zfold: ZFold) -> None:
        self.p = [zfold.pressure] * zfold.folds
        self.state = None

    def start(self, volumes: Optional[list], phi: Optional[list] = None) -> list:
        return self.p

    def advance(self, t: float, h: float, volumes: Optional[list], phi: Optional[list] = None) -> list:
        return self.p

    def next_time(self, t: float) -> float:
        return math.inf


class GasPressure:
    """The gas of :mod:`tubefold.gas` (docs/theory.md §12, §13): ``start(V_j, phi)`` and
    ``advance(t, h, V_j, phi)`` (the folds' volumes and angles at the step's end) give
    the folds' gauge pressures [Pa]; the volumes (and the folds' flow areas) are taken
    linear in time over the step (the gas's second-order step).  One control volume
    (``gas_model = "single"``) or one per segment (``"segments"``, joined through the
    folds, each fold's flow area from the kink's section: ``kink.geometry.fold_flow_area``).
    ``state``: the gas's last state; :meth:`row` its recorded quantities;
    :meth:`next_time` the supply table's next time (an event); :meth:`indicator` the
    choke indicator of an orifice supply (its sign change is an event), None otherwise."""

    needs_volumes = True

    def __init__(self, zfold: ZFold, volumes: FoldVolumes) -> None:
        from .. import gas

        self.model = zfold.gas_model
        self.volume = control_volume(zfold)
        self.supply = self.volume.supply
        self._total = volumes.total
        self._n = zfold.folds
        self._ambient = zfold.ambient_pressure
        self._times = tuple(self.supply.breakpoints)
        self._orifice = isinstance(self.supply, gas.OrificeSupply)
        if self.model == "segments":
            self.chain = gas.ControlVolumeChain(self.volume, zfold.segments, zfold.fold_discharge_coefficient)
            self._end = 0.5 * math.pi * zfold.radius ** 2 * zfold.segment_length
            self._radius, self._leak = zfold.radius, zfold.fold_leak_fraction
        self.state = None
        self._v = None
        self._cv = self.volume.gas.cv

    def _segments(self, volumes: list, phi: list):
        from ..gas import chain_volumes
        from ..kink.geometry import fold_flow_area

        areas = [fold_flow_area(x, self._radius, self._leak) for x in phi]
        return chain_volumes(volumes, self._end), areas

    def start(self, volumes: list, phi: list) -> list:
        if self.model == "segments":
            self._v, areas = self._segments(volumes, phi)
            self.state = self.chain.start(self._v, areas)
            return list(self.state.fold_pressures)
        self._v = self._total(volumes)
        self.state = self.volume.start(self._v)
        return [self.state.p] * self._n

    def advance(self, t: float, h: float, volumes: list, phi: list) -> list:
        if self.model == "segments":
            v1, areas = self._segments(volumes, phi)
            self.state = self.chain.advance(self.state, t, h, self._v, v1, areas)
            self._v = v1
            return list(self.state.fold_pressures)
        v1 = self._total(volumes)
        self.state = self.volume.advance(self.state, t, h, self._v, v1)
        self._v = v1
        return [self.state.p] * self._n

    def trial(self, t: float, h: float, volumes: list, phi: list):
        """The state :meth:`advance` would reach, without taking it."""
        if self.model == "segments":
            v1, areas = self._segments(volumes, phi)
            return self.chain.advance(self.state, t, h, self._v, v1, areas)
        return self.volume.advance(self.state, t, h, self._v, self._total(volumes))

    def _supply_side(self, state) -> float:
        """The absolute pressure the supply feeds [Pa] (the first segment's)."""
        return state.p_abs[0] if self.model == "segments" else state.p_abs

    def indicator(self, state) -> Optional[float]:
        """p_abs - p_c where the supply is an orifice (< 0 choked), else None."""
        return self.supply.choke_indicator(self._supply_side(state)) if self._orifice else None

    def next_time(self, t: float) -> float:
        """The supply table's first time after t [s] (inf if none)."""
        for x in self._times:
            if x > t * (1.0 + 1e-12) + 1e-15:
                return x
        return math.inf

    def row(self) -> dict:
        """The gas's recorded quantities (:data:`tubefold.deploy.recorder.GAS_COLUMNS`)."""
        st = self.state
        if self.model == "segments":
            m, U, V = st.mass, st.internal_energy, math.fsum(st.V)
        else:
            m, U, V = st.m, st.U, st.V
        return {"p_abs": self._supply_side(st), "mass": m, "temperature": U / (self._cv * m), "volume": V,
                "internal_energy": U, "mdot": st.mdot, "supplied_mass": st.mass_supplied,
                "supplied_enthalpy": st.enthalpy_supplied, "work": st.work}


def supply_of(zfold: ZFold):
    """The scene's supply (:class:`tubefold.gas.MassFlowSupply` or ``OrificeSupply``)."""
    from .. import gas

    temperature = zfold.supply_temperature if zfold.supply_temperature is not None else zfold.gas_temperature
    if zfold.supply == "mass-flow":
        rate = zfold.supply_table if zfold.supply_table else zfold.supply_rate
        return gas.MassFlowSupply(rate, temperature=temperature)
    p_s = zfold.supply_pressure if zfold.supply_pressure is not None else zfold.ambient_pressure + zfold.pressure
    return gas.OrificeSupply(pressure=p_s, temperature=temperature, area=zfold.orifice_area,
                             discharge=zfold.discharge_coefficient, gas=species_of(zfold))


def species_of(zfold: ZFold):
    """The scene's gas (:data:`tubefold.gas.NITROGEN` or ``AIR``)."""
    from .. import gas

    return {"nitrogen": gas.NITROGEN, "air": gas.AIR}[zfold.species]


def control_volume(zfold: ZFold):
    """The scene's control volume (:class:`tubefold.gas.ControlVolume`)."""
    from .. import gas

    start = ({"start_mass": zfold.start_mass} if zfold.start_mass is not None else
             {"start_pressure": zfold.start_pressure if zfold.start_pressure is not None
              else (zfold.ambient_pressure or VACUUM)})
    return gas.ControlVolume(species_of(zfold), zfold.thermal, supply_of(zfold),
                             ambient_pressure=zfold.ambient_pressure, temperature=zfold.gas_temperature, **start)


def pressure_source(zfold: ZFold, volumes: FoldVolumes):
    """The pressure of the scene's ``gas_model``."""
    if zfold.gas_model == "constant":
        return ConstantPressure(zfold)
    return GasPressure(zfold, volumes)
