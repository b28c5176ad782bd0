"""TubeKink: the kink joint law of a pressurized tube (Fay & Steele 2000) as an FMI 2.0
co-simulation slave for pythonfmu.

Inside the FMU this module is ``resources/_tubekink_rt/slave.py``.  The package also
holds copies of tubefold's ``joint`` (the law: :class:`JointLaw`), ``piecewise``,
``validation`` and ``kink/geometry`` modules, the model's variable table (``variables.py``,
written by the build from fmu_src/models/TubeKink/variables.py: names, value references,
defaults, bounds) and one precomputed table per partition (``tables/<partition>.npz``).
The FMU's entry script ``tubekink_slave.py`` only imports :class:`TubeKink` from here.

At run time this imports math, os, pythonfmu, the runtime copies and numpy; never
tubefold, scipy or matplotlib.  Nothing is integrated: the law is a table lookup, and
this module only maps FMI calls onto :class:`JointLaw` (docs/theory.md §9): every output
is JointLaw's at the inputs (phi, p), bit for bit.

Statuses.  pythonfmu 0.7.0 turns any Python exception into fmi2Fatal *and frees the
Python object* (any later call on the instance touches freed memory), and returns fmi2OK
from every other call.  So nothing here raises: a call's status is the worst status this
module logs during it, which the FMU's C layer (guard.c) reads from the log and returns
(fmu_src/README.md, "Statuses").  A value this module refuses is logged with fmi2Error and
not stored (the previous value stays); inputs outside the domain are taken, and every
output read and step at them is logged with fmi2Discard (the outputs are those at the
nearest end of the domain).  Without the C layer (the win64 binary is pythonfmu's wrapper
alone) fmi2DoStep returns fmi2Discard while a refused value is pending, until a good
value of the same variable is set.
"""
from __future__ import annotations

import os

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

# Imported with this module, not on first use: the package is found through the first
# instance's resources folder, which a host may delete (fmpy's simulate_fmu does) while
# the process goes on loading the FMU from other copies.
from . import geometry, variables
from .joint import KINK_TABLE_KIND, KINK_TABLE_POLYNOMIALS, JointLaw, JointValues
from .piecewise import load_polynomials

__all__ = ["TubeKink"]

PARTITIONS = variables.PARTITIONS
HALF_PI = variables.HALF_PI
#: the value reference guard.c reads the end of the domain through (not a variable)
DOMAIN_VR = variables.DOMAIN_VR
_VARS = {v.value_reference: v for v in variables.VARIABLES}
_VR = {v.name: vr for vr, v in _VARS.items()}
VR_PHI, VR_P, VR_PARTITION = _VR["phi"], _VR["p"], _VR["partition"]
P_MAX = _VARS[VR_P].max
_N = 1 + max(_VARS)
_REAL_PARAMETERS = {vr: v for vr, v in _VARS.items() if v.causality == "parameter" and v.type == "Real"}
_OUTPUT_VRS = frozenset(vr for vr, v in _VARS.items() if v.causality == "output")
_REALS = frozenset(vr for vr, v in _VARS.items() if v.type == "Real")

# The outputs as bits of a mask, and what each evaluation of JointLaw gives (the cheapest
# one that covers the outputs read is used): moment_factor -> M, M_star;
# moment_volume -> M, V, dV_dphi; evaluate -> all.
_BIT = {vr: 1 << k for k, vr in enumerate(sorted(_OUTPUT_VRS))}
_ALL = sum(_BIT.values())
_MASK_M = _BIT[_VR["M"]] | _BIT[_VR["M_star"]]
_MASK_MV = _BIT[_VR["M"]] | _BIT[_VR["V"]] | _BIT[_VR["dV_dphi"]]
VR_M, VR_MSTAR, VR_V, VR_DV = _VR["M"], _VR["M_star"], _VR["V"], _VR["dV_dphi"]
# JointLaw.evaluate gives (M, dM_dphi, Q, delta, M*, Q*, V, dV_dphi) (JointValues); the
# slave stores them as two runs of value references, M..dM_dphi and V, dV_dphi
_RUN = slice(VR_M, VR_M + 6)
if (tuple(_VR[n] for n in ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi")) != tuple(range(VR_M, VR_M + 6))
        or VR_DV != VR_V + 1 or _OUTPUT_VRS != frozenset((*range(VR_M, VR_M + 6), VR_V, VR_DV))
        or JointValues._fields != ("moment", "stiffness", "end_force", "delta", "moment_factor", "force_factor",
                                   "volume", "volume_rate")):
    raise ImportError("the variable table's outputs are not JointLaw's in the order the slave stores them: "
                      f"{[_VARS[vr].name for vr in sorted(_OUTPUT_VRS)]}")

_INSTANTIATED, _INITIALIZATION, _STEP = 0, 1, 2
#: the log category of each status (the modelDescription's; made once: see TubeKink._log)
_CATEGORY = {status: f"logStatus{status.name.capitalize()}" for status in Fmi2Status}
_CATEGORY[Fmi2Status.ok] = "logAll"

# Per process, shared by all instances (read-only once made): the tables by path, and the
# laws by (path, R0, L, phi_reg); the pressure is an argument of every evaluation.
_TABLES: dict = {}
_LAWS: dict = {}
# The outputs each list of value references a host reads needs (a mask; None: the list
# holds something that is not a Real variable), per process, for the lists seen.
_PLANS: dict = {}
_MAX_PLANS = 256


def _plan(vrs) -> int | None:
    key = tuple(vrs)
    if not _REALS.issuperset(key):
        return None
    mask = 0
    for vr in key:
        mask |= _BIT.get(vr, 0)
    if len(_PLANS) < _MAX_PLANS:
        _PLANS[key] = mask
    return mask


def _dedupe_sys_path(entry) -> None:
    """pythonfmu 0.7.0 puts the resources folder in front of sys.path at every
    fmi2Instantiate; keep its first occurrence only (sys.path grew by one entry per
    instance, and every later import scanned them all)."""
    import sys

    if entry is None or sys.path.count(entry) < 2:
        return
    first = sys.path.index(entry)
    sys.path[first + 1:] = [p for p in sys.path[first + 1:] if p != entry]


def _law(resources: str, partition: str, R0: float, L: float, phi_reg: float) -> JointLaw:
    """The joint law of this tube on the FMU's table of ``partition``, cached per process.
    Raises ValueError (from JointLaw or the straight domain) for a tube the law refuses."""
    path = os.path.join(resources, __name__.rpartition(".")[0], "tables", partition + ".npz")
    key = (path, R0, L, phi_reg)
    law = _LAWS.get(key)
    if law is None:
        table = _TABLES.get(path)
        if table is None:
            table = _TABLES[path] = load_polynomials(path, KINK_TABLE_POLYNOMIALS, KINK_TABLE_KIND)
        meta, polys = table
        # the straight partition's domain ends where the kink region fills the half tube
        phi_max = geometry.straight_domain_end(L / R0) if partition == "straight" else None
        # the pressure is passed to every evaluation: the law's default is not used
        law = _LAWS[key] = JointLaw(polys["moment"], polys["ratio"], meta, pressure=_VARS[VR_P].start,
                                    radius=R0, length=L, phi_reg=phi_reg, phi_max=phi_max)
    return law


class TubeKink(Fmi2Slave):
    """Kink joint law M(phi, p), Q, delta, V of an inflated tube (Fay & Steele 2000)."""

    author = "tubefold developers"
    description = (
        "Kink joint law of a pressurized inextensional tube (Fay & Steele 2000): "
        "moment M, axial force Q, end displacement delta and gas volume V as functions of the kink angle phi "
        "and the gauge pressure p"
    )
    version = "0.1.0"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # the resources folder: a plain path (guard.c decodes the resource URI)
        self._resources = os.path.dirname(os.path.dirname(os.path.abspath(__file__))) \
            if self.resources is None else str(self.resources)
        _dedupe_sys_path(self.resources)
        #: the Real values by value reference: inputs and parameters as set, outputs as last computed
        self._v = [0.0] * _N
        for vr, v in _VARS.items():
            if v.causality != "output":
                if v.type == "Real":
                    self._v[vr] = float(v.start)
                else:
                    self.partition = int(v.start)
        self._mode = _INSTANTIATED
        self._rejected: dict = {}  # variable -> message, while a refused value is pending (no guard.c)
        self._dirty = True  # parameters changed since the last _configure()
        self._law = None  # the JointLaw of the parameters, once configured and valid
        self._config_error = None  # why the parameters do not make a law
        self._fresh = 0  # mask of the outputs in _v that hold the law at the inputs
        self._outside = None  # the inputs are outside the domain: the message, else None
        self._mw_p = self._mw = float("nan")  # M_w at the pressure _mw_p (M alone)

        for vr, v in sorted(_VARS.items()):  # registration order = value reference order
            if v.type == "Real":
                var = Real(v.name, causality=Fmi2Causality[v.causality], variability=Fmi2Variability[v.variability],
                           getter=self._getter(vr), **self._start(v))
            else:
                var = Integer(v.name, causality=Fmi2Causality[v.causality],
                              variability=Fmi2Variability[v.variability], getter=lambda: self.partition,
                              **self._start(v))
            self.register_variable(var)

    @staticmethod
    def _start(v) -> dict:
        return {"initial": Fmi2Initial[v.initial]} if v.causality == "output" else {"start": v.start}

    def _getter(self, vr: int):
        return lambda: self.get_real([vr])[0]

    # ------------------------------------------------------------------ logging
    def _log(self, message: str, status) -> None:
        """Log through pythonfmu.  The FMI logger takes the message as a printf format
        (pythonfmu passes no arguments), so '%' is doubled.  pythonfmu 0.7.0's wrapper
        keeps a reference to the text and the category of every message it forwards
        (never released): the categories are the constant strings of _CATEGORY, and a
        message said again (the inputs outside the domain, at every read) is the same
        str object (str.replace returns it as it is where it has no '%'), so only new
        texts cost memory."""
        Fmi2Slave.log(self, message.replace("%", "%%"), status, _CATEGORY[status])

    def _error(self, name: str, message: str) -> bool:
        """Refuse a value: one fmi2Error message; pending until a good value of ``name``."""
        self._rejected[name] = message
        self._log(message, Fmi2Status.error)
        return False

    def _misuse(self, message: str) -> bool:
        """A call the FMU cannot serve (unknown value reference, setting an output or a
        fixed parameter in step mode): fmi2Error, the value ignored."""
        self._log(message, Fmi2Status.error)
        return False

    def _internal_error(self, where: str, exc: BaseException) -> None:
        self._rejected["internal"] = f"internal error in {where}: {exc!r}"
        try:
            self._log(f"{type(self).__name__}: internal error in {where}: {exc!r}", Fmi2Status.error)
        except Exception:  # pragma: no cover
            pass

    # ------------------------------------------------------------------ fmi2Set*
    def set_real(self, vrs, values):
        try:
            v = self._v
            for vr, x in zip(vrs, values):
                if vr == VR_PHI or vr == VR_P:  # the inputs: any finite value
                    if x - x == 0.0:  # False for NaN and +-inf
                        if x != v[vr]:
                            self._fresh = 0
                        v[vr] = x  # as set, -0.0 too (the outputs are the same)
                        if self._rejected:
                            self._rejected.pop(_VARS[vr].name, None)
                        continue
                    var = _VARS[vr]
                    return self._error(var.name, f"{var.name} = {x!r} {var.unit} rejected: not a finite number "
                                                 f"({var.name} unchanged)")
                if not self._set_parameter(vr, x):
                    return None  # as TubeKinkNative.fmu: the values after a refused one are not set
        except Exception as exc:  # never let an exception reach pythonfmu's wrapper
            self._internal_error("fmi2SetReal", exc)

    def _set_parameter(self, vr: int, x: float) -> bool:
        var = _REAL_PARAMETERS.get(vr)
        if var is None:
            return self._misuse(self._not_settable(vr, "Real"))
        name, unit = var.name, var.unit
        if self._mode == _STEP:
            return self._misuse(f"illegal call sequence: {name} is a fixed parameter; it cannot change after "
                                "initialization")
        if not var.min <= x <= var.max:  # False for NaN
            why = "not a finite number" if x - x != 0.0 else f"outside its range [{var.min!r}, {var.max!r}] {unit}"
            return self._error(name, f"{name} = {x!r} {unit} rejected: {why} ({name} unchanged)")
        self._v[vr] = x
        self._rejected.pop(name, None)
        self._invalidate()
        return True

    @staticmethod
    def _not_settable(vr: int, type_name: str) -> str:
        var = _VARS.get(vr)
        if var is None:
            return f"no variable with valueReference {vr!r}"
        if var.causality == "output":
            return f"{var.name} is an output; it cannot be set"
        return f"{var.name} (valueReference {vr!r}) is not a{'n' if type_name[0] in 'AEIOU' else ''} " \
               f"{type_name} variable"

    def set_integer(self, vrs, values):
        try:
            for vr, x in zip(vrs, values):
                if vr != VR_PARTITION:
                    return self._misuse(self._not_settable(vr, "Integer"))
                if self._mode == _STEP:
                    return self._misuse("illegal call sequence: partition is a fixed parameter; it cannot change "
                                        "after initialization")
                if not 0 <= x < len(PARTITIONS):
                    codes = ", ".join(f"{k} ({name})" for k, name in enumerate(PARTITIONS))
                    return self._error("partition", f"partition = {x!r} rejected: it must be one of {codes} "
                                                    f"(partition unchanged)")
                self.partition = int(x)
                self._rejected.pop("partition", None)
                self._invalidate()
        except Exception as exc:
            self._internal_error("fmi2SetInteger", exc)

    def set_boolean(self, vrs, values):
        if len(vrs):
            self._misuse(f"no Boolean variable with valueReference {vrs[0]!r} (TubeKink has none)")

    def set_string(self, vrs, values):
        if len(vrs):
            self._misuse(f"no String variable with valueReference {vrs[0]!r} (TubeKink has none)")

    # ------------------------------------------------------------------ fmi2Get*
    # Outputs are computed when read, from the current inputs, and kept until an input
    # or a parameter changes (_fresh: which of them hold the law at the inputs).
    def get_real(self, vrs):
        try:
            need = _PLANS.get(tuple(vrs))
            if need is None:
                need = _plan(vrs)
                if need is None:
                    return self._get_real_checked(vrs)
            if need & ~self._fresh:
                self._refresh(need)
            elif need and self._outside:
                self._log(self._outside, Fmi2Status.discard)
            v = self._v
            return [v[vr] for vr in vrs]
        except Exception as exc:
            self._internal_error("fmi2GetReal", exc)
            return [0.0] * len(vrs)

    def _get_real_checked(self, vrs):
        """A list that holds something other than Real variables: the domain end for
        guard.c, or an error."""
        if tuple(vrs) == (VR_PHI, VR_P, DOMAIN_VR):
            law = None if self._dirty else self._law
            return [self._v[VR_PHI], self._v[VR_P], law.phi_max if law is not None else 0.0]
        bad = next(vr for vr in vrs if vr not in _REALS)
        var = _VARS.get(bad)
        self._log(f"no variable with valueReference {bad!r}" if var is None else
                  f"{var.name} (valueReference {bad!r}) is not a Real variable", Fmi2Status.error)
        return [0.0] * len(vrs)

    def get_integer(self, vrs):
        for vr in vrs:
            if vr != VR_PARTITION:
                var = _VARS.get(vr)
                self._log(f"no variable with valueReference {vr!r}" if var is None else
                          f"{var.name} (valueReference {vr!r}) is not an Integer variable", Fmi2Status.error)
                return [0] * len(vrs)
        return [self.partition] * len(vrs)

    def get_boolean(self, vrs):
        if len(vrs):
            self._log(f"no Boolean variable with valueReference {vrs[0]!r} (TubeKink has none)", Fmi2Status.error)
        return [False] * len(vrs)

    def get_string(self, vrs):
        if len(vrs):
            self._log(f"no String variable with valueReference {vrs[0]!r} (TubeKink has none)", Fmi2Status.error)
        return [""] * len(vrs)

    def _invalidate(self) -> None:
        """A parameter changed: configure again before the next output."""
        self._dirty = True
        self._fresh = 0

    def _refresh(self, need: int) -> None:
        """Evaluate the law at the inputs for the outputs of mask ``need``."""
        if self._dirty:
            self._configure()  # logs why, if the parameters make no law
        elif self._law is None:  # fmi2Error at every read, as at initialization
            self._log(self._config_error, Fmi2Status.error)
        law, v = self._law, self._v
        if law is None:
            for vr in _OUTPUT_VRS:
                v[vr] = 0.0
            return
        phi, p = v[VR_PHI], v[VR_P]
        limit = law.phi_max
        if -limit <= phi <= limit and p <= P_MAX:
            self._outside = None
        else:
            phi, p = self._domain(law)
        if need & ~_MASK_M == 0:  # M, M_star: M* only
            if p != self._mw_p:
                self._mw_p, self._mw = p, law.wrinkling_moment_at(p)
            ms = law.moment_factor(phi)
            v[VR_MSTAR] = ms
            v[VR_M] = self._mw * ms
            self._fresh |= _MASK_M
        elif need & ~_MASK_MV == 0:  # M, V, dV_dphi: one interval search for two polynomials
            v[VR_M], v[VR_V], v[VR_DV] = law.moment_volume(phi, p)
            self._fresh |= _MASK_MV
        else:
            M, dM, Q, delta, ms, qs, v[VR_V], v[VR_DV] = law.evaluate(phi, p)
            v[_RUN] = M, Q, delta, ms, qs, dM
            self._fresh = _ALL

    def _domain(self, law: JointLaw) -> tuple[float, float]:
        """The inputs to evaluate at: (phi, p), or the nearest end of the domain, with an
        fmi2Discard message (kept in _outside: every read there logs it)."""
        phi, p = self._v[VR_PHI], self._v[VR_P]
        limit = law.phi_max
        if -limit <= phi <= limit and p <= P_MAX:
            self._outside = None
            return phi, p
        why = []  # outside: rare, so the message is made here
        if not -limit <= phi <= limit:
            end = limit if phi > 0.0 else -limit
            why.append(f"phi = {phi!r} rad is outside the domain |phi| <= {limit!r} rad of the "
                       f"{PARTITIONS[self.partition]} partition for L/R0 = {self._v[_VR['L']] / self._v[_VR['R0']]!r}; "
                       f"the outputs are those at phi = {end!r} rad")
            phi = end
        if not p <= P_MAX:
            why.append(f"p = {p!r} Pa is above its range, p <= {P_MAX!r} Pa; the outputs are those at "
                       f"p = {P_MAX!r} Pa")
            p = P_MAX
        self._outside = "; ".join(why)
        self._log(self._outside, Fmi2Status.discard)
        return phi, p

    # ------------------------------------------------------------------ configuration
    def _configure(self) -> None:
        """Make the law of the parameters (loading the chosen partition's table, only
        that one, once per process) and check them together.  Runs when an output is
        first read or at fmi2ExitInitializationMode, and again only if a parameter
        changed."""
        self._dirty = False
        self._law = None
        self._fresh = 0
        self._mw_p = float("nan")
        self._rejected.pop("configuration", None)
        name = PARTITIONS[self.partition]
        R0, L, phi_reg = (self._v[_VR[n]] for n in ("R0", "L", "phi_reg"))
        try:
            self._law = _law(self._resources, name, R0, L, phi_reg)
            self._config_error = None
        except ValueError as exc:  # the tube or phi_reg does not suit the law
            self._config_error = (f"parameters rejected (R0 = {R0!r} m, L = {L!r} m, partition = "
                                  f"{self.partition!r} ({name}), phi_reg = {phi_reg!r} rad): {exc}")
        except Exception as exc:  # a damaged FMU (table missing or unreadable), not a user error
            self._config_error = f"TubeKink cannot load its table for partition = {self.partition!r}: {exc!r}"
        if self._law is None:
            self._error("configuration", self._config_error)

    # ------------------------------------------------------------------ life cycle
    def enter_initialization_mode(self):
        self._mode = _INITIALIZATION

    def exit_initialization_mode(self):
        try:
            if self._dirty:
                self._configure()
            elif self._law is None:
                self._error("configuration", self._config_error)
            self._mode = _STEP
        except Exception as exc:
            self._internal_error("fmi2ExitInitializationMode", exc)

    def do_step(self, current_time, step_size):
        """guard.c calls this only for a step it cannot take itself (inputs outside the
        domain); pythonfmu's wrapper alone (win64) for every step."""
        try:
            if self._mode != _STEP:
                return self._misuse("illegal call sequence: fmi2DoStep before fmi2ExitInitializationMode")
            if not step_size > 0.0:
                return self._misuse(f"communicationStepSize = {step_size!r} s: the step must be > 0")
            if self._rejected:
                return False
            if self._dirty:
                self._configure()
            if self._law is None:
                return False
            self._domain(self._law)
            return self._outside is None
        except Exception as exc:
            self._internal_error("fmi2DoStep", exc)
            return False

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        return {"values": {_VARS[vr].name: self._v[vr] for vr in _VARS if vr not in _OUTPUT_VRS
                           and _VARS[vr].type == "Real"},
                "partition": self.partition, "mode": self._mode, "rejected": dict(self._rejected)}

    def _set_fmu_state(self, state):
        try:
            values = {name: float(x) for name, x in dict(state["values"]).items()}
            if set(values) != {_VARS[vr].name for vr in _VARS if vr not in _OUTPUT_VRS and _VARS[vr].type == "Real"}:
                raise KeyError("values")
            partition, mode, rejected = int(state["partition"]), int(state["mode"]), dict(state["rejected"])
        except Exception as exc:  # guard.c lets only this FMU's own serialized states through
            self._log(f"not a TubeKink state ({exc!r}); the instance is unchanged", Fmi2Status.error)
            return
        params = (partition, *(values[_VARS[vr].name] for vr in _REAL_PARAMETERS))
        if params != (self.partition, *(self._v[vr] for vr in _REAL_PARAMETERS)):
            self.partition = partition
            for vr in _REAL_PARAMETERS:
                self._v[vr] = values[_VARS[vr].name]
            self._dirty = True
        self._v[VR_PHI], self._v[VR_P] = values["phi"], values["p"]
        self._mode, self._fresh = mode, 0  # a changed law is made at the next output or step
        self._rejected = rejected

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        import json

        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception:  # refused when set (_set_fmu_state): raising here would be fmi2Fatal
            return None
