"""TubeKink: the kink joint law of a pressurized tube (Fay & Steele 2000) as an FMI 2.0
co-simulation slave for pythonfmu.

Inside the FMU this module is ``resources/_tubekink_rt/slave.py``.  The package also
holds copies of tubefold's ``joint`` (the law: :class:`JointLaw`), ``piecewise``,
``validation`` and ``kink/geometry`` modules, the model's variable table (``variables.py``,
written by the build from fmu_src/models/TubeKink/variables.py: names, value references,
defaults, bounds) and one precomputed table
per partition (``tables/<partition>.npz``).  The FMU's entry script
``tubekink_slave.py`` only imports :class:`TubeKink` from here.

At run time this imports math, os, pythonfmu, the runtime copies and numpy; never
tubefold, scipy or matplotlib.  Nothing is integrated: the law is a table lookup, and
this module only maps FMI calls onto :class:`JointLaw` (docs/theory.md §9).

Error handling.  pythonfmu 0.7.0 turns any Python exception into fmi2Fatal *and frees
the Python object*, after which any further call on the instance touches freed memory;
and it returns fmi2OK from every fmi2Set*/fmi2ExitInitializationMode that does not
raise.  So nothing here raises.  A bad value is rejected at the call that brings it (one
log message, status fmi2Error, naming the variable and the value), the previous good
value is kept (outputs never become NaN), and fmi2DoStep returns fmi2Discard while a
rejection is pending.  Setting a good value again clears it.
"""
from __future__ import annotations

import math
import os

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

# Imported with this module, not on first use: the package is found through the first
# instance's resources folder, which a host may delete (fmpy's simulate_fmu does) while
# the process goes on loading the FMU from other copies.
from . import geometry, variables
from .joint import KINK_TABLE_KIND, KINK_TABLE_POLYNOMIALS, JointLaw
from .piecewise import load_polynomials

__all__ = ["TubeKink"]

PARTITIONS = variables.PARTITIONS
HALF_PI = variables.HALF_PI
_NAN = float("nan")
_VR = {v.name: v.value_reference for v in variables.VARIABLES}
VR_PHI, VR_PARTITION = _VR["phi"], _VR["partition"]
VR_M, VR_Q, VR_DELTA, VR_MSTAR, VR_QSTAR, VR_DMDPHI = (_VR[n] for n in ("M", "Q", "delta", "M_star", "Q_star",
                                                                      "dM_dphi"))
if (VR_PHI, VR_M, VR_Q, VR_DELTA, VR_MSTAR, VR_QSTAR, VR_DMDPHI) != tuple(range(7)):  # TubeKink._values
    raise ImportError("the variable table: phi, M, Q, delta, M_star, Q_star, dM_dphi must have the value "
                      "references 0 .. 6 (the slave indexes its outputs by them); pythonfmu's build fails here")
_REAL_PARAMETERS = {v.value_reference: v for v in variables.VARIABLES
                    if v.causality == "parameter" and v.type == "Real"}
#: reading one of these evaluates all outputs at once (JointLaw.evaluate)
_FULL_OUTPUTS = frozenset((VR_Q, VR_DELTA, VR_QSTAR, VR_DMDPHI))

_INSTANTIATED, _INITIALIZATION, _STEP = 0, 1, 2

# Per process, shared by all instances (read-only once made): the tables by path, and the
# laws by (path, p, R0, L, phi_reg).
_TABLES: dict = {}
_LAWS: dict = {}


def _dedupe_sys_path(entry) -> None:
    """pythonfmu 0.7.0 puts the resources folder in front of sys.path at every
    fmi2Instantiate; keep its first occurrence only (sys.path grew by one entry per
    instance, and every later import scanned them all)."""
    import sys

    if entry is None or sys.path.count(entry) < 2:
        return
    first = sys.path.index(entry)
    sys.path[first + 1:] = [p for p in sys.path[first + 1:] if p != entry]


def _law(resources: str, partition: str, p: float, R0: float, L: float, phi_reg: float) -> JointLaw:
    """The joint law of this tube on the FMU's table of ``partition``, cached per process.
    Raises ValueError (from JointLaw or the straight domain) for a tube the law refuses."""
    path = os.path.join(resources, __name__.rpartition(".")[0], "tables", partition + ".npz")
    key = (path, p, R0, L, phi_reg)
    law = _LAWS.get(key)
    if law is None:
        table = _TABLES.get(path)
        if table is None:
            table = _TABLES[path] = load_polynomials(path, KINK_TABLE_POLYNOMIALS, KINK_TABLE_KIND)
        meta, polys = table
        # the straight partition's domain ends where the kink region fills the half tube
        phi_max = geometry.straight_domain_end(L / R0) if partition == "straight" else None
        law = _LAWS[key] = JointLaw(polys["moment"], polys["ratio"], meta, pressure=p, radius=R0, length=L,
                                    phi_reg=phi_reg, phi_max=phi_max)
    return law


class TubeKink(Fmi2Slave):
    """Kink joint law M(phi), Q(phi), delta(phi) of an inflated tube (Fay & Steele 2000)."""

    author = "tubefold developers"
    description = (
        "Kink joint law of a pressurized inextensional tube (Fay & Steele 2000): "
        "moment M, axial force Q and end displacement delta as functions of the kink angle phi"
    )
    version = "0.1.0"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # the resources folder: a plain path (guard.c decodes the resource URI)
        self._resources = os.path.dirname(os.path.dirname(os.path.abspath(__file__))) \
            if self.resources is None else str(self.resources)
        _dedupe_sys_path(self.resources)
        for v in variables.VARIABLES:  # input and parameters at their defaults
            if v.causality != "output":
                setattr(self, v.name, v.start)
        self._mode = _INSTANTIATED
        self._rejected: dict = {}  # variable -> message, while a bad value is pending
        self._dirty = True  # parameters changed since the last _configure()
        self._law = None  # the JointLaw of the parameters, once configured and valid
        self._limit = HALF_PI  # largest |phi| that fmi2SetReal accepts now
        self._reset_cache()

        getters = {"phi": self._get_phi, "M": self._get_M, "Q": self._get_Q, "delta": self._get_delta,
                   "M_star": self._get_Mstar, "Q_star": self._get_Qstar, "dM_dphi": self._get_dM}
        for v in variables.VARIABLES:  # registration order = value reference order
            kind = Real if v.type == "Real" else Integer
            extra = {"initial": Fmi2Initial[v.initial]} if v.causality == "output" else {"start": v.start}
            self.register_variable(kind(v.name, causality=Fmi2Causality[v.causality],
                                        variability=Fmi2Variability[v.variability],
                                        getter=getters.get(v.name, self._param_getter(v.name)), **extra))
        # fmi2GetReal dispatch by value reference (None: not a Real)
        self._real_getters = [var.getter if isinstance(var, Real) else None for var in self.vars.values()]

    def _param_getter(self, name):
        return lambda: getattr(self, name)

    # ------------------------------------------------------------------ rejections
    def _log(self, message: str, status) -> None:
        """Log through pythonfmu.  The FMI logger takes the message as a printf format
        (pythonfmu passes no arguments), so '%' is escaped."""
        Fmi2Slave.log(self, message.replace("%", "%%"), status)

    def _error(self, name: str, message: str) -> None:
        """Reject: one log message (fmi2Error); fmi2DoStep discards while it is pending."""
        self._rejected[name] = message
        self._log(message, Fmi2Status.error)

    def _misuse(self, message: str) -> None:
        """A call the FMU cannot serve (unknown valueReference, setting an output or a
        fixed parameter in step mode): logged (fmi2Error), the value ignored, the law
        unchanged, so the steps go on."""
        self._log(message, Fmi2Status.error)

    def _internal_error(self, where: str, exc: BaseException) -> None:
        self._rejected["internal"] = f"internal error in {where}: {exc!r}"
        try:
            self._log(f"TubeKink: internal error in {where}: {exc!r}", Fmi2Status.error)
        except Exception:  # pragma: no cover
            pass

    def _domain_text(self) -> str:
        if self._law is not None and not self._dirty:
            return (f"the end of the domain of the {PARTITIONS[self.partition]} partition for "
                    f"L/R0 = {self.L / self.R0!r}")
        return "pi/2"

    # ------------------------------------------------------------------ fmi2Set*
    def _set_phi(self, v) -> None:
        v = float(v)
        if -self._limit <= v <= self._limit:  # False for NaN
            self.phi = v
            self._rejected.pop("phi", None)
        elif math.isnan(v) or math.isinf(v):
            self._error("phi", f"phi = {v!r} rad rejected: not a finite number (phi stays {self.phi!r})")
        else:
            self._error("phi", f"phi = {v!r} rad rejected: |phi| exceeds {self._limit!r} rad, "
                               f"{self._domain_text()} (phi stays {self.phi!r})")

    def _set_parameter(self, var, v: float) -> None:
        name, unit = var.name, var.unit
        if self._mode == _STEP:
            self._misuse(f"{name} = {v!r} {unit} rejected: {name} is a fixed parameter, it cannot "
                         f"change after initialization ({name} stays {getattr(self, name)!r})")
        elif not var.min <= v <= var.max:  # False for NaN
            self._error(name, f"{name} = {v!r} {unit} rejected: it must be a number in [{var.min!r}, "
                              f"{var.max!r}] {unit} ({name} stays {getattr(self, name)!r})")
        else:
            setattr(self, name, v)
            self._rejected.pop(name, None)
            self._invalidate()

    def set_real(self, vrs, values):
        try:
            for vr, v in zip(vrs, values):
                if vr == VR_PHI:
                    if -self._limit <= v <= self._limit:  # the hot path
                        self.phi = v
                        if self._rejected:
                            self._rejected.pop("phi", None)
                    else:
                        self._set_phi(v)
                elif vr in _REAL_PARAMETERS:
                    self._set_parameter(_REAL_PARAMETERS[vr], float(v))
                elif 0 <= vr < len(self._real_getters) and self._real_getters[vr] is not None:
                    name = self.vars[vr].name
                    self._misuse(f"{name} = {v!r} rejected: {name} is an output, it cannot be set")
                else:
                    self._misuse(f"fmi2SetReal: TubeKink has no Real variable with valueReference {vr!r} "
                                 f"(value {v!r} ignored)")
        except Exception as exc:  # never let an exception reach pythonfmu's wrapper
            self._internal_error("fmi2SetReal", exc)

    def set_integer(self, vrs, values):
        try:
            for vr, v in zip(vrs, values):
                if vr != VR_PARTITION:
                    self._misuse(f"fmi2SetInteger: TubeKink has no Integer variable with valueReference "
                                 f"{vr!r} (value {v!r} ignored)")
                elif self._mode == _STEP:
                    self._misuse(f"partition = {v!r} rejected: partition is a fixed parameter, it cannot "
                                 f"change after initialization (partition stays {self.partition!r})")
                elif not 0 <= v < len(PARTITIONS):
                    codes = ", ".join(f"{k} ({name})" for k, name in enumerate(PARTITIONS))
                    self._error("partition", f"partition = {v!r} rejected: it must be one of {codes} "
                                             f"(partition stays {self.partition!r})")
                else:
                    self.partition = int(v)
                    self._rejected.pop("partition", None)
                    self._invalidate()
        except Exception as exc:
            self._internal_error("fmi2SetInteger", exc)

    def set_boolean(self, vrs, values):
        self._misuse(f"fmi2SetBoolean: TubeKink has no Boolean variables (valueReferences {list(vrs)!r})")

    def set_string(self, vrs, values):
        self._misuse(f"fmi2SetString: TubeKink has no String variables (valueReferences {list(vrs)!r})")

    # ------------------------------------------------------------------ fmi2Get*
    def get_real(self, vrs):
        try:
            if len(vrs) > 1 and not _FULL_OUTPUTS.isdisjoint(vrs):  # one evaluation for all outputs
                if self.phi != self._k_f:
                    self._eval_full(self.phi)
                values = self._values
                if min(vrs) >= 0:
                    return [values[vr] for vr in vrs]  # IndexError for a parameter or a bad vr
                return self._get_real_checked(vrs)
            getters = self._real_getters
            return [getters[vr]() for vr in vrs]
        except Exception:
            return self._get_real_checked(vrs)

    def _get_real_checked(self, vrs):
        out = []
        for vr in vrs:
            try:
                if vr < 0:
                    raise IndexError(vr)
                out.append(float(self._real_getters[vr]()))
            except Exception as exc:
                self._log(f"fmi2GetReal: TubeKink has no Real variable with valueReference {vr!r} "
                         f"(returned 0.0): {exc!r}", Fmi2Status.error)
                out.append(0.0)
        return out

    def get_integer(self, vrs):
        out = []
        for vr in vrs:
            if vr == VR_PARTITION:
                out.append(self.partition)
            else:
                self._log(f"fmi2GetInteger: TubeKink has no Integer variable with valueReference {vr!r} "
                         f"(returned 0)", Fmi2Status.error)
                out.append(0)
        return out

    def get_boolean(self, vrs):
        self._log(f"fmi2GetBoolean: TubeKink has no Boolean variables (valueReferences {list(vrs)!r})",
                 Fmi2Status.error)
        return [False for _ in vrs]

    def get_string(self, vrs):
        self._log(f"fmi2GetString: TubeKink has no String variables (valueReferences {list(vrs)!r})",
                 Fmi2Status.error)
        return ["" for _ in vrs]

    def _get_phi(self) -> float:
        return self.phi

    # Outputs are computed when read, from the current phi, and cached per phi (the
    # cache keys are the phi they hold; NaN = stale).  Reading M or M_star evaluates
    # M* only (JointLaw.moment_factor); reading any of Q, Q_star, delta, dM_dphi
    # evaluates all outputs at once (JointLaw.evaluate).
    def _invalidate(self) -> None:
        """A parameter changed: configure again before the next output."""
        self._dirty = True
        self._limit = HALF_PI
        self._reset_cache()

    def _reset_cache(self) -> None:
        self._k_m = self._k_f = _NAN
        self._ms = self._M = 0.0
        #: phi and the outputs at phi = _k_f, indexed by value reference (phi, M, Q, delta, M*, Q*, dM/dphi)
        self._values = (0.0,) * 7

    def _get_M(self) -> float:
        phi = self.phi
        if phi == self._k_m:
            return self._M
        if self._dirty:
            self._configure()
        self._k_m = phi
        if self._law is None:
            self._ms = self._M = 0.0
            return 0.0
        ms = self._ms = self._moment_factor(phi)
        M = self._M = self._Mw * ms
        return M

    def _get_Mstar(self) -> float:
        if self.phi != self._k_m:
            self._get_M()
        return self._ms

    def _eval_full(self, phi: float) -> None:
        if self._dirty:
            self._configure()
        self._k_f = self._k_m = phi
        if self._law is None:
            self._ms = self._M = 0.0
            self._values = (phi,) + (0.0,) * 6
            return
        M, dM, Q, delta, ms, Qs, _, _ = self._evaluate(phi)
        self._M, self._ms = M, ms
        self._values = (phi, M, Q, delta, ms, Qs, dM)

    def _full_output(self, vr: int) -> float:
        if self.phi != self._k_f:
            self._eval_full(self.phi)
        return self._values[vr]

    def _get_dM(self) -> float:
        return self._full_output(VR_DMDPHI)

    def _get_delta(self) -> float:
        return self._full_output(VR_DELTA)

    def _get_Q(self) -> float:
        return self._full_output(VR_Q)

    def _get_Qstar(self) -> float:
        return self._full_output(VR_QSTAR)

    # ------------------------------------------------------------------ configuration
    def _configure(self) -> None:
        """Make the law of the parameters (loading the chosen partition's table, only
        that one, once per process), check them together and phi against the domain.
        Runs when an output is first read or at fmi2ExitInitializationMode, and again
        only if a parameter changed."""
        self._dirty = False
        self._law = None
        self._limit = HALF_PI
        self._reset_cache()
        self._rejected.pop("configuration", None)
        name = PARTITIONS[self.partition]
        try:
            law = _law(self._resources, name, self.p, self.R0, self.L, self.phi_reg)
        except ValueError as exc:  # the tube or phi_reg does not suit the law
            self._error("configuration", f"parameters rejected (p = {self.p!r} Pa, R0 = {self.R0!r} m, "
                                         f"L = {self.L!r} m, partition = {self.partition!r} ({name}), "
                                         f"phi_reg = {self.phi_reg!r} rad): {exc}")
            return
        except Exception as exc:  # a damaged FMU (table missing or unreadable), not a user error
            self._error("configuration", f"TubeKink cannot load its table for partition = "
                                         f"{self.partition!r}: {exc!r}")
            return
        self._law = law
        self._moment_factor, self._evaluate, self._Mw = law.moment_factor, law.evaluate, law.wrinkling_moment
        self._limit = law.phi_max
        if not -self._limit <= self.phi <= self._limit:  # set before the domain was known
            bad, self.phi = self.phi, 0.0
            self._error("phi", f"phi = {bad!r} rad rejected at initialization: |phi| exceeds "
                               f"{self._limit!r} rad, {self._domain_text()} (phi set to 0.0)")

    # ------------------------------------------------------------------ life cycle
    def enter_initialization_mode(self):
        self._mode = _INITIALIZATION

    def exit_initialization_mode(self):
        try:
            if self._dirty:
                self._configure()
            self._mode = _STEP
        except Exception as exc:
            self._internal_error("fmi2ExitInitializationMode", exc)

    def do_step(self, current_time, step_size):
        if self._rejected or self._mode != _STEP:
            if self._mode != _STEP:
                self._log("fmi2DoStep rejected: called before fmi2ExitInitializationMode", Fmi2Status.error)
            return False
        if not step_size >= 0.0:
            self._log(f"fmi2DoStep rejected: communicationStepSize = {step_size!r} s must be >= 0",
                     Fmi2Status.error)
            return False
        return True

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        return {"phi": self.phi, "p": self.p, "R0": self.R0, "L": self.L, "partition": self.partition,
                "phi_reg": self.phi_reg, "mode": self._mode, "rejected": dict(self._rejected)}

    def _set_fmu_state(self, state):
        try:
            params = (float(state["p"]), float(state["R0"]), float(state["L"]), int(state["partition"]),
                      float(state["phi_reg"]))
            phi, mode, rejected = float(state["phi"]), int(state["mode"]), dict(state["rejected"])
        except Exception as exc:  # guard.c lets only this FMU's own serialized states through
            self._log(f"fmi2SetFMUstate: not a TubeKink state ({exc!r}); the instance is unchanged",
                      Fmi2Status.error)
            return
        if params != (self.p, self.R0, self.L, self.partition, self.phi_reg):
            self.p, self.R0, self.L, self.partition, self.phi_reg = params
            self._dirty = True
        self.phi, self._mode, self._rejected = phi, mode, rejected
        self._reset_cache()
        if self._dirty:
            self._configure()
            self._rejected = rejected

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        import json

        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception:  # refused when set (_set_fmu_state): raising here would be fmi2Fatal
            return None
