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

__all__ = ["FoldVolumes", "ConstantPressure", "GasPressure", "SegmentGasPressure", "pressure_source", "straight_volume", "fold_potential",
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

    def __init__(self, zfold: ZFold, joints: Optional[FoldJoints]) -> None:
        self.law = fold_laws(zfold)
        self._mv = self.law.moment_volume
        if isinstance(joints, LibraryJoints):
            self.of = joints.volumes  # the joints' own interval search
        #: the tube outside the folds' tubes: half of segment 1 and half of segment n [m^3]
        self.rest = straight_volume(zfold) - zfold.folds * math.pi * zfold.radius ** 2 * zfold.segment_length

    def of(self, phi: list) -> tuple[list, list]:
        mv = self._mv
        vol, rate = [], []
        for x in phi:
            _, v, dv = mv(x)
            vol.append(v)
            rate.append(dv)
        return vol, rate

    def total(self, volumes: Sequence[float]) -> float:
        """V = the rest of the straight tube + sum_j V_j [m^3]."""
        return self.rest + sum(volumes)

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
    """The gas of :mod:`tubefold.gas` in one control volume (``gas_model = "single"``;
    docs/theory.md §12, §13): ``start(V_j, phi)`` and ``advance(t, h, V_j, phi)`` (the
    folds' volumes and angles at the step's end) give the folds' gauge pressures [Pa];
    the volume is taken linear in time over the step (the gas's second-order step).
    ``state``: the gas's last state; :meth:`row` the recorded quantities of a state;
    :meth:`next_time` the supply table's next time (an event); :meth:`indicator` the
    choke indicator of an orifice supply (its sign change is an event), None otherwise;
    :meth:`mark`, :meth:`reset`, :meth:`trial` to take a step again, shorter."""

    needs_volumes = True
    model = "single"

    def __init__(self, zfold: ZFold, volumes: FoldVolumes) -> None:
        from .. import gas

        self.volume = control_volume(zfold)
        self.supply = self.volume.supply
        self._rest = volumes.rest
        self._n = zfold.folds
        self._times = tuple(self.supply.breakpoints)
        self._p_c = self.supply.critical_pressure if isinstance(self.supply, gas.OrificeSupply) else None
        self._cv = self.volume.gas.cv
        self.state = None
        self._v = None

    def start(self, volumes: Sequence[float], phi: list) -> list:
        self._v = self._rest + sum(volumes)
        self.state = self.volume.start(self._v)
        return [self.state.p] * self._n

    def advance(self, t: float, h: float, volumes: Sequence[float], phi: list) -> list:
        v1 = self._rest + sum(volumes)
        self.state = st = self.volume.advance(self.state, t, h, self._v, v1)
        self._v = v1
        return [st.p] * self._n

    def trial(self, t: float, h: float, volumes: Sequence[float], phi: list):
        """The state :meth:`advance` would reach, without taking it."""
        return self.volume.advance(self.state, t, h, self._v, self._rest + sum(volumes))

    def mark(self) -> tuple:
        """The gas's state and volume now (to :meth:`reset` to)."""
        return self.state, self._v

    def reset(self, mark: tuple) -> None:
        """Back to a :meth:`mark`."""
        self.state, self._v = mark

    def supply_pressure(self, state) -> float:
        """The absolute pressure the supply feeds [Pa]."""
        return state.p_abs

    def indicator(self, state) -> Optional[float]:
        """p_abs - p_c where the supply is an orifice (< 0 choked: the supply's
        choke_indicator), else None."""
        return None if self._p_c is None else self.supply_pressure(state) - self._p_c

    def next_time(self, t: float) -> float:
        """The supply table's first time after t [s] (inf if none)."""
        for x in self._times:
            if x > t * (1.0 + 1e-12) + 1e-15:
                return x
        return math.inf

    def row(self, st) -> dict:
        """The recorded quantities of the gas's state ``st``
        (:data:`tubefold.deploy.recorder.GAS_COLUMNS`)."""
        return {"p_abs": st.p_abs, "mass": st.m, "temperature": st.T, "volume": st.V, "internal_energy": st.U,
                "mdot": st.mdot, "supplied_mass": st.mass_supplied, "supplied_enthalpy": st.enthalpy_supplied,
                "work": st.work}


class SegmentGasPressure(GasPressure):
    """The gas with one control volume per segment (``gas_model = "segments"``), joined
    through the folds by orifices whose flow area is the kink's section
    (``kink.geometry.fold_flow_area``, at least ``fold_leak_fraction`` pi R0^2): each
    segment's volume is half of each fold's tube beside it (and the straight half
    segment at either end), and each fold takes the mean of its two segments' gauge
    pressures (docs/theory.md §13)."""

    model = "segments"

    def __init__(self, zfold: ZFold, volumes: FoldVolumes) -> None:
        from .. import gas

        super().__init__(zfold, volumes)
        self.chain = gas.ControlVolumeChain(self.volume, zfold.segments, zfold.fold_discharge_coefficient)
        self._end = 0.5 * math.pi * zfold.radius ** 2 * zfold.segment_length
        self._radius, self._leak = zfold.radius, zfold.fold_leak_fraction

    def _segments(self, volumes: Sequence[float], phi: list):
        from ..gas import chain_volumes
        from ..kink.geometry import fold_flow_area

        return chain_volumes(volumes, self._end), [fold_flow_area(x, self._radius, self._leak) for x in phi]

    def start(self, volumes: Sequence[float], phi: list) -> list:
        self._v, areas = self._segments(volumes, phi)
        self.state = self.chain.start(self._v, areas)
        return list(self.state.fold_pressures)

    def advance(self, t: float, h: float, volumes: Sequence[float], phi: list) -> list:
        v1, areas = self._segments(volumes, phi)
        self.state = self.chain.advance(self.state, t, h, self._v, v1, areas)
        self._v = v1
        return list(self.state.fold_pressures)

    def trial(self, t: float, h: float, volumes: Sequence[float], phi: list):
        v1, areas = self._segments(volumes, phi)
        return self.chain.advance(self.state, t, h, self._v, v1, areas)

    def supply_pressure(self, state) -> float:
        return state.p_abs[0]

    def row(self, st) -> dict:
        m, U = st.mass, st.internal_energy
        return {"p_abs": st.p_abs[0], "mass": m, "temperature": U / (self._cv * m), "volume": math.fsum(st.V),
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
    return (SegmentGasPressure if zfold.gas_model == "segments" else GasPressure)(zfold, volumes)
