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
* :class:`FMUGasPressure`: the same control volume from TubeGas.fmu in co-simulation
  (``pressure_source(..., gas=FMU)``), whose step is the library's.
* :class:`FoldVolumes`: the volumes V_j and rates dV_j/dphi of the folds, from the
  library law's table (the law the gas sees, whichever law gives the moments), or from
  the folds' FMUs where they give V (TubeKinkNative.fmu: V summed from the folds).
* The dampers' coefficient and gravity are numbers of the scene
  (:attr:`~tubefold.deploy.scene.ZFold.damping_coefficient`, ``ZFold.gravity``); the
  chain's kernel applies them (:class:`~tubefold.deploy.mechanics.ChainKernel`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..kink.law import KinkLaw
from .fmu import FMU
from .joints import FoldJoints, LibraryJoints, fold_laws
from .scene import ZFold

__all__ = ["FoldVolumes", "ConstantPressure", "GasPressure", "SegmentGasPressure", "pressure_source", "straight_volume", "fold_potential",
           "kink_law", "FMUGasPressure", "fmu_gas_parameters"]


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
    through the joints' own search when they are the library's, from the joints' FMUs
    when they give V), and the tube's ``total(V_j)`` [m^3]."""

    def __init__(self, zfold: ZFold, joints: Optional[FoldJoints]) -> None:
        self.law = fold_laws(zfold)
        self._mv = self.law.moment_volume
        if isinstance(joints, LibraryJoints) or getattr(joints, "gives_volumes", False):
            self.of = joints.volumes  # the joints' own interval search, or their FMUs' V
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


class FMUGasPressure(GasPressure):
    """The gas of one control volume (``gas_model = "single"``) from TubeGas.fmu (FMI 2.0
    or 3.0), one co-simulation instance: the scene's gas, supply (a constant or a table
    of at most 16 points, or the orifice), ambient and residual gas as the FMU's
    parameters; per step V(t + h) (the folds' volumes summed) set, doStep(t, h), the
    pressure read.  The FMU's step is the library's (ControlVolume.advance, the volume
    linear from the last communication point to the one set), so the deployment is the
    library's.  :meth:`mark`, :meth:`reset` and :meth:`trial` go through the FMU's
    state (fmi2GetFMUstate / fmi2SetFMUstate; two buffers, reused); the choke
    indicator is p_abs - p_c of the scene's supply.  ``fmu``: an open
    :class:`~tubefold.deploy.fmu.FMU`; ``owns_fmu``: close it with :meth:`close`."""

    name = "TubeGas FMU"
    #: The FMU's outputs read at each communication point.
    OUTPUTS = ("p", "p_abs", "T", "m", "mdot", "U", "W")

    def __init__(self, zfold: ZFold, volumes: FoldVolumes, fmu, owns_fmu: bool = False) -> None:
        super().__init__(zfold, volumes)
        self.fmu, self._owns_fmu = fmu, owns_fmu
        self._label = f"{fmu.path.name} (FMI {fmu.fmi_version}.0)"
        self.instance = None
        try:
            self._fmi3 = fmu.fmi_version == 3
            self._vr_V, self._vr_out = fmu.vrs("V")[0], fmu.vrs(*self.OUTPUTS)
            self._reals, self._integers = fmu_gas_parameters(self.volume)
            self.instance = fmu.slave(f"gas_{fmu.instances + 1}")
        except Exception:
            self.close()
            raise
        self.calls = 0
        self._t = 0.0
        self._m0 = None
        self._cpTs = self.volume.gas.cp * self.supply.temperature
        self._buffers = {}

    def _read(self, t: float, v: float):
        from ..gas import GasState

        p, p_abs, T, m, mdot, U, W = (self.instance.getFloat64 if self._fmi3 else self.instance.getReal)(self._vr_out)
        self.calls += 1
        dm = m - self._m0
        return GasState(t, m, T, v, p_abs, p, mdot, U, dm, self._cpTs * dm, W)

    def start(self, volumes: Sequence[float], phi: list) -> list:
        v = self._rest + sum(volumes)
        self.fmu.initialize(self.instance, {**self._reals, "V": v}, self._integers)
        self._m0 = (self.instance.getFloat64 if self._fmi3 else self.instance.getReal)(self.fmu.vrs("m"))[0]
        self.state = self._read(0.0, v)
        self.calls += 2
        return [self.state.p] * self._n

    def _step(self, t: float, h: float, volumes: Sequence[float]):
        from fmpy.fmi1 import FMICallException  # fmpy defines it there (fmi2 and fmi3 raise it too)

        v1 = self._rest + sum(volumes)
        inst = self.instance
        (inst.setFloat64 if self._fmi3 else inst.setReal)([self._vr_V], [v1])
        try:
            inst.doStep(t, h, False)
        except FMICallException as exc:
            raise RuntimeError(f"{self._label} refused the gas step at t = {t!r} s (h = {h!r} s, V = {v1!r} m^3): "
                               f"{exc}") from exc
        self.calls += 2
        return self._read(t + h, v1)

    def advance(self, t: float, h: float, volumes: Sequence[float], phi: list) -> list:
        self.state = st = self._step(t, h, volumes)
        return [st.p] * self._n

    def _save(self, key: str):
        """The FMU's state into the buffer ``key`` (made at the first use, reused)."""
        import ctypes

        inst = self.instance
        buf = self._buffers.get(key)
        if buf is None:
            buf = self._buffers[key] = ctypes.c_void_p()
        (inst.fmi3GetFMUState if self._fmi3 else inst.fmi2GetFMUstate)(inst.component, ctypes.byref(buf))
        self.calls += 1
        return buf

    def _restore(self, buf) -> None:
        inst = self.instance
        (inst.fmi3SetFMUState if self._fmi3 else inst.fmi2SetFMUstate)(inst.component, buf)
        self.calls += 1

    def trial(self, t: float, h: float, volumes: Sequence[float], phi: list):
        buf = self._save("trial")
        try:
            return self._step(t, h, volumes)
        finally:
            self._restore(buf)

    def mark(self) -> tuple:
        return self.state, self._save("mark")

    def reset(self, mark: tuple) -> None:
        self.state, buf = mark
        self._restore(buf)

    def close(self) -> None:
        """Free the FMU's instance and its saved states (and the FMU if owned)."""
        import ctypes

        inst, self.instance = self.instance, None
        try:
            if inst is not None:
                for buf in self._buffers.values():
                    (inst.fmi3FreeFMUState if self._fmi3 else inst.fmi2FreeFMUstate)(inst.component, ctypes.byref(buf))
                self._buffers = {}
                FMU.release(inst)
        finally:
            if self._owns_fmu:
                self._owns_fmu = False
                self.fmu.close()


def fmu_gas_parameters(volume) -> tuple[dict, dict]:
    """(reals, integers) of TubeGas.fmu for a :class:`tubefold.gas.ControlVolume`: the
    gas, the thermal model, the ambient and the residual gas, the supply (a prescribed
    flow as a table of at most 16 points: its breakpoints, or one point for a
    constant).  ValueError for a table of more points."""
    from .. import gas
    from ..fmu_src.models.TubeGas.variables import SUPPLIES, TABLE_POINTS, THERMAL_MODELS

    supply = volume.supply
    reals = {"R": volume.gas.R, "gamma": volume.gas.gamma, "T0": volume.temperature,
             "p_ambient": volume.ambient_pressure, "T_s": supply.temperature,
             "m_start": volume.start_mass or 0.0, "p_start": volume.start_pressure or 1.0}
    integers = {"thermal": THERMAL_MODELS.index(volume.thermal)}
    if isinstance(supply, gas.MassFlowSupply):
        times = supply.breakpoints or (0.0,)
        if len(times) > TABLE_POINTS:
            raise ValueError(f"TubeGas.fmu takes a mass-flow table of at most {TABLE_POINTS} points; the supply "
                             f"has {len(times)}")
        for i, t in enumerate(times, 1):
            reals[f"t_table[{i}]"], reals[f"mdot_table[{i}]"] = t, supply.mass_flow(t)
        integers.update(supply=SUPPLIES.index("mass-flow"), n_table=len(times))
    else:
        reals.update(p_s=supply.pressure, A=supply.area, Cd=supply.discharge)
        integers["supply"] = SUPPLIES.index("orifice")
    return reals, integers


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


def pressure_source(zfold: ZFold, volumes: FoldVolumes, gas=None):
    """The pressure of the scene's ``gas_model``; ``gas``: None for the library's, or
    TubeGas.fmu (an open :class:`~tubefold.deploy.fmu.FMU`, or its path, opened and
    closed with the source) for the one control volume (``gas_model = "single"``)."""
    if gas is not None:
        if zfold.gas_model != "single":
            raise ValueError(f"a gas FMU is one control volume: it needs gas_model = 'single', not "
                             f"{zfold.gas_model!r}")
        if isinstance(gas, FMU):
            return FMUGasPressure(zfold, volumes, gas)
        if isinstance(gas, (str, Path)) and Path(gas).suffix == ".fmu":
            return FMUGasPressure(zfold, volumes, FMU(gas), owns_fmu=True)
        raise ValueError(f"gas must be None (the library's), an FMU or an .fmu path; got {gas!r}")
    if zfold.gas_model == "constant":
        return ConstantPressure(zfold)
    return (SegmentGasPressure if zfold.gas_model == "segments" else GasPressure)(zfold, volumes)
