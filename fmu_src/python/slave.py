"""TubeKink: the kink joint law of a pressurized tube (Fay & Steele 2000) as an FMI 2.0
co-simulation slave for pythonfmu.

Inside the FMU this module is ``resources/_tubekink_rt/slave.py``; the package also
holds copies of tubefold's self-contained ``piecewise`` and ``kink/geometry`` modules
and one precomputed table per partition (``tables/<partition>.npz``).  The FMU's entry
script ``tubekink_slave.py`` only imports :class:`TubeKink` from here (pythonfmu
compiles and runs the entry script at every fmi2Instantiate, so it is kept tiny).

At run time this imports math, os, pythonfmu, the runtime copies and numpy;
never tubefold, scipy or matplotlib.  Nothing is integrated: the law is a table lookup.

The law (R0 = 1 inside the tables; lam = L/R0, M_w = p pi R0^3 / 2), for x = |phi|:

    M*      = table M*(x)                      (x >= phi_reg)
            = M*(phi_reg) x / phi_reg          (x <  phi_reg: regularization ramp)
    M       = sign(phi) M_w M*
    dM_dphi = M_w dM*/dphi(x)   (ramp: M_w M*(phi_reg) / phi_reg)
    delta   = R0 ((lam/2)(1 - cos x) + h(x))                     Eq. (49)
    Q       = M_w M*(x) / (R0 ((lam/2) sin x + h'(x)))            Eq. (50), corrected
    Q*      = Q / (p pi R0^2) = M*(x) / (2 ((lam/2) sin x + h'(x)))

M and M* are odd in phi; delta, Q, Q* and dM_dphi are even.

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
from . import geometry, piecewise

__all__ = ["TubeKink", "PARTITIONS"]

#: Integer codes of the ``partition`` parameter; the table of each is tables/<name>.npz.
PARTITIONS = ("minimum-energy", "straight", "wrinkled")
HALF_PI = math.pi / 2.0
_NAN = float("nan")

# Value references, in registration order (model_description.VARIABLES has the same order).
VR_PHI, VR_M, VR_Q, VR_DELTA, VR_MSTAR, VR_QSTAR, VR_DMDPHI, VR_P, VR_R0, VR_L, VR_PARTITION, VR_PHIREG = range(12)
_REAL_PARAMETERS = {VR_P: "p", VR_R0: "R0", VR_L: "L", VR_PHIREG: "phi_reg"}
_UNITS = {"p": "Pa", "R0": "m", "L": "m", "phi_reg": "rad"}
_FULL_OUTPUTS = frozenset((VR_Q, VR_DELTA, VR_QSTAR, VR_DMDPHI))  # read -> evaluate all outputs

_INSTANTIATED, _INITIALIZATION, _STEP = 0, 1, 2

# Per process, shared by all instances (read-only once made): tables and the evaluators
# made from them, by path; the domain, by (resources, partition, L, R0).
_TABLES: dict = {}
_DOMAINS: dict = {}


def _resources_dir(resources) -> str:
    """The FMU's resources folder: a plain path (guard.c decodes the resource URI)."""
    if resources is None:
        return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return str(resources)


def _dedupe_sys_path(entry) -> None:
    """pythonfmu 0.7.0 puts the resources folder in front of sys.path at every
    fmi2Instantiate; keep its first occurrence only (sys.path grew by one entry per
    instance, and every later import scanned them all)."""
    import sys

    if entry is None or sys.path.count(entry) < 2:
        return
    first = sys.path.index(entry)
    sys.path[first + 1:] = [p for p in sys.path[first + 1:] if p != entry]


def _table(resources: str, partition: str):
    """(table dict of piecewise.load_table, (M* evaluator, full evaluator)), cached."""
    path = os.path.join(resources, __name__.rpartition(".")[0] or "_tubekink_rt", "tables", partition + ".npz")
    entry = _TABLES.get(path)
    if entry is None:
        table = piecewise.load_table(path)
        entry = _TABLES[path] = (table, _evaluators(table))
    return entry


# ---------------------------------------------------------------------------- evaluators
# The table gives M*(x), dM*/dx, h(x) and h'(x) through .scalar(x), each with its own
# interval search and Horner loop (h = x g(x) for a fitted g; the others piecewise
# polynomials).  The FMU evaluates the same polynomials, operation for operation (same
# local variable t, same Horner order), with one interval search per set of break
# points and Horner's rule unrolled: about 2 times faster for all four, bitwise equal
# (checked when the table is loaded; the table's own methods are used if the check
# fails or the table has another layout).

def _generic_evaluators(table):
    m, dm, h, dh = (table[k].scalar for k in ("moment", "moment_slope", "shift", "shift_slope"))

    def full(x):
        return m(x), dm(x), h(x), dh(x)

    return m, full


def _rows(polys):
    """(break points, rows (mid, 1/half, coefficients of each polynomial ...), degrees)."""
    import numpy as np

    breaks = np.asarray(polys[0].breaks, dtype=float)
    mid = (0.5 * (breaks[1:] + breaks[:-1])).tolist()
    inv_half = (2.0 / (breaks[1:] - breaks[:-1])).tolist()
    coeffs = [np.asarray(q.coeffs, dtype=float) for q in polys]
    rows = [tuple([mid[j], inv_half[j]] + [c for cs in coeffs for c in cs[j].tolist()]) for j in range(len(mid))]
    return breaks.tolist(), rows, [cs.shape[1] - 1 for cs in coeffs]


def _as_polynomial(entry):
    """(piecewise polynomial, factor): the entry is p(x) (factor "") or x p(x) ("x * ")."""
    if hasattr(entry, "breaks") and hasattr(entry, "coeffs"):
        return entry, ""
    g = getattr(entry, "g", None)
    if g is not None and hasattr(g, "breaks") and hasattr(g, "coeffs") and len(getattr(entry, "__slots__", ())) == 1:
        return g, "x * "  # tubefold.piecewise.Shift: h = x g(x)
    raise TypeError(f"unknown table entry {type(entry).__name__}")


def _horner_lines(prefix: str, group: str, degrees, out_names) -> list[str]:
    """Source lines: find x's interval j in break points B<group>, unpack row R<group>[j],
    evaluate each polynomial of the row by Horner's rule, unrolled, into out_names."""
    lines = [
        f"    j = bisect_left(B{group}, x) - 1",
        "    if j < 0:",
        "        j = 0",
        f"    elif j > N{group}:",
        f"        j = N{group}",
    ]
    names, exprs = [], []
    for i, k in enumerate(degrees):
        cs = [f"{prefix}{i}_{j}" for j in range(k + 1)]
        names += cs
        e = cs[0]
        for c in cs[1:]:
            e = f"({e}) * t + {c}"
        exprs.append(e)
    lines.append(f"    mid, inv_half, {', '.join(names)} = R{group}[j]")
    lines.append("    t = (x - mid) * inv_half")
    lines += [f"    {name} = {e}" for name, e in zip(out_names, exprs)]
    return lines


def _fast_evaluators(table):
    """M*(x) and (M*, dM*/dphi, h, h')(x) with one interval search per set of break
    points and Horner's rule unrolled, generated for this table's degrees."""
    import bisect

    import numpy as np

    keys = ("moment", "moment_slope", "shift", "shift_slope")
    entries = [_as_polynomial(table[k]) for k in keys]
    polys, index = [], []  # distinct polynomials; entry -> position in polys
    for poly, _ in entries:
        for i, q in enumerate(polys):
            if q is poly:
                index.append(i)
                break
        else:
            index.append(len(polys))
            polys.append(poly)
    groups = []  # [(breaks array, [poly positions])]
    for i, q in enumerate(polys):
        b = np.asarray(q.breaks, dtype=float)
        for gb, members in groups:
            if gb.shape == b.shape and np.array_equal(gb, b):
                members.append(i)
                break
        else:
            groups.append((b, [i]))
    scope = {"bisect_left": bisect.bisect_left}
    args = ["bisect_left=bisect_left"]
    body = []
    for n, (_, members) in enumerate(groups):
        b, rows, degrees = _rows([polys[i] for i in members])
        scope.update({f"B{n}": b, f"R{n}": rows, f"N{n}": len(rows) - 1})
        args += [f"B{n}=B{n}", f"R{n}=R{n}", f"N{n}=N{n}"]
        body += _horner_lines(f"c{n}_", str(n), degrees, [f"p{i}" for i in members])
    values = [f"{factor}p{index[k]}" for k, (_, factor) in enumerate(entries)]
    m_group = next(n for n, (_, members) in enumerate(groups) if index[0] in members)
    _, rows, degrees = _rows([polys[index[0]]])
    scope.update(BM=scope[f"B{m_group}"], RM=rows, NM=len(rows) - 1)
    src = ["def m_star(x, bisect_left=bisect_left, BM=BM, RM=RM, NM=NM):"]
    src += _horner_lines("a", "M", degrees, ["m"])
    src.append(f"    return {entries[0][1]}m")
    src.append(f"def full(x, {', '.join(args)}):")
    src += body
    src.append(f"    return {', '.join(values)}")
    exec(compile("\n".join(src) + "\n", "<tubekink table evaluators>", "exec"), scope)
    return scope["m_star"], scope["full"]


def _evaluators(table):
    """The fast evaluators if they reproduce the table's own methods, else those."""
    generic = _generic_evaluators(table)
    try:
        fast = _fast_evaluators(table)
        lo, hi = table["moment"].breaks[0], table["moment"].breaks[-1]
        xs = [lo + (hi - lo) * (i / 64.0) ** 1.5 for i in range(65)] + list(table["moment"].breaks)
        for x in xs:
            x = float(x)
            if fast[0](x) != generic[0](x):
                return generic
            for u, v in zip(fast[1](x), generic[1](x)):
                if abs(u - v) > 1e-14 * max(1.0, abs(v)):
                    return generic
        return fast
    except Exception:
        return generic


# ---------------------------------------------------------------------------- the slave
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
        self._resources = _resources_dir(self.resources)
        _dedupe_sys_path(self.resources)
        # input and parameters; defaults: the experiment of the paper (Sec. 4)
        self.phi = 0.0
        self.p = 6900.0
        self.R0 = 0.03
        self.L = 1.38
        self.partition = 0
        self.phi_reg = 1.0e-3  # rad; README.md, "Regularization at phi = 0"
        # state of the instance
        self._mode = _INSTANTIATED
        self._rejected: dict = {}  # variable -> message, while a bad value is pending
        self._dirty = True  # parameters changed since the last _configure()
        self._ok = False  # configuration valid: table loaded, domain known
        self._limit = HALF_PI  # largest |phi| that fmi2SetReal accepts now
        self._reset_cache()

        c, v = Fmi2Causality, Fmi2Variability
        reg = self.register_variable
        reg(Real("phi", causality=c.input, variability=v.continuous, start=0.0, getter=self._get_phi,
                 setter=self._set_phi))
        for name, getter in (("M", self._get_M), ("Q", self._get_Q), ("delta", self._get_delta),
                             ("M_star", self._get_Mstar), ("Q_star", self._get_Qstar),
                             ("dM_dphi", self._get_dM)):
            reg(Real(name, causality=c.output, variability=v.continuous, initial=Fmi2Initial.calculated,
                     getter=getter))
        for name in ("p", "R0", "L"):
            reg(Real(name, causality=c.parameter, variability=v.fixed, start=getattr(self, name),
                     getter=self._param_getter(name)))
        reg(Integer("partition", causality=c.parameter, variability=v.fixed, start=self.partition,
                    getter=self._param_getter("partition")))
        reg(Real("phi_reg", causality=c.parameter, variability=v.fixed, start=self.phi_reg,
                 getter=self._param_getter("phi_reg")))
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
        if self._ok and not self._dirty:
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

    def _set_parameter(self, name: str, v: float) -> None:
        unit = _UNITS[name]
        if self._mode == _STEP:
            self._misuse(f"{name} = {v!r} {unit} rejected: {name} is a fixed parameter, it cannot "
                         f"change after initialization ({name} stays {getattr(self, name)!r})")
        elif not (math.isfinite(v) and v > 0.0):
            self._error(name, f"{name} = {v!r} {unit} rejected: it must be a finite number > 0 "
                              f"({name} stays {getattr(self, name)!r})")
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
                elif v not in (0, 1, 2):
                    self._error("partition", f"partition = {v!r} rejected: it must be 0 (minimum-energy), "
                                             f"1 (straight) or 2 (wrinkled) (partition stays "
                                             f"{self.partition!r})")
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
        getters = self._real_getters
        try:
            if len(vrs) > 1 and self.phi != self._k_f and not _FULL_OUTPUTS.isdisjoint(vrs):
                self._eval_full(self.phi)  # many outputs read: one evaluation for all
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
    # cache keys are the phi they hold; NaN = stale).  Reading M or M_star evaluates one
    # polynomial; reading any of Q, Q_star, delta, dM_dphi evaluates all six outputs at
    # once.  A scene that reads only M pays for M only.
    def _invalidate(self) -> None:
        """A parameter changed: configure again before the next output."""
        self._dirty = True
        self._limit = HALF_PI
        self._reset_cache()

    def _reset_cache(self) -> None:
        self._k_m = self._k_f = _NAN
        self._ms = self._M = self._dM = self._delta = self._Q = self._Qs = 0.0

    def _get_M(self) -> float:
        phi = self.phi
        if phi == self._k_m:
            return self._M
        if self._dirty:
            self._configure()
        self._k_m = phi
        if not self._ok:
            self._ms = self._M = 0.0
            return 0.0
        if phi < 0.0:
            ms = self._reg_slope * phi if -phi < self.phi_reg else -self._m_star(-phi)
        else:
            ms = self._reg_slope * phi if phi < self.phi_reg else self._m_star(phi)
        self._ms = ms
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
        if not self._ok:
            self._ms = self._M = self._dM = self._delta = self._Q = self._Qs = 0.0
            return
        x = -phi if phi < 0.0 else phi
        ms, dms, h, dh = self._full(x)
        if x < self.phi_reg:
            ms = self._reg_slope * x
            dms = self._reg_slope
        half_lam, Mw = self._half_lam, self._Mw
        # (d delta/d phi) / R0 = (lam/2) sin x + h' (Eq. 49).  In cases (a) and (c),
        # h' = 2 (cos x - x sin x) and the sum is sin x (lam/2 - 2x) + 2 cos x: both terms
        # >= 0, no cancellation where d delta/dphi -> 0 (shortest tube, x -> pi/2).
        if x <= 1.0 or x > self._closed_above:
            slope = math.sin(x) * (half_lam - 2.0 * x) + 2.0 * math.cos(x)
        else:
            slope = half_lam * math.sin(x) + dh
        self._dM = Mw * dms
        s_half = math.sin(0.5 * x)  # (lam/2)(1 - cos x) = lam sin^2(x/2): exact at small x
        self._delta = self.R0 * (2.0 * half_lam * s_half * s_half + h)
        if slope > 0.0:
            self._Q = ms * Mw / (self.R0 * slope)
            self._Qs = ms / (2.0 * slope)
        else:  # only where the kink region fills the tube exactly (shortest L, phi = pi/2)
            self._Q = self._Qs = math.inf
        if phi < 0.0:
            ms = -ms
        self._ms = ms
        self._M = Mw * ms

    def _get_dM(self) -> float:
        if self.phi != self._k_f:
            self._eval_full(self.phi)
        return self._dM

    def _get_delta(self) -> float:
        if self.phi != self._k_f:
            self._eval_full(self.phi)
        return self._delta

    def _get_Q(self) -> float:
        if self.phi != self._k_f:
            self._eval_full(self.phi)
        return self._Q

    def _get_Qstar(self) -> float:
        if self.phi != self._k_f:
            self._eval_full(self.phi)
        return self._Qs

    # ------------------------------------------------------------------ configuration
    def _configure(self) -> None:
        """Load the chosen partition's table (only that one), find the domain, check the
        parameters together.  Runs when an output is first read or at
        fmi2ExitInitializationMode, and again only if a parameter changed."""
        self._dirty = False
        self._ok = False
        self._limit = HALF_PI
        self._reset_cache()
        self._rejected.pop("configuration", None)
        try:
            name = PARTITIONS[self.partition]
            table, (m_star, full) = _table(self._resources, name)
            lam = self.L / self.R0
            limit, problem = self._domain(name, table["meta"], lam)
            if problem is None and not self.phi_reg < limit:
                problem = f"phi_reg = {self.phi_reg!r} rad rejected: it must be below the end of the domain, " \
                          f"{limit!r} rad, of the {name} partition"
                if name == "straight":
                    problem += f" for L/R0 = {lam!r} (L = {self.L!r} m: the tube is too short for the kink)"
            if problem is not None:
                self._error("configuration", problem)
                return
            self._m_star, self._full = m_star, full
            self._Mw = self.p * math.pi * self.R0 ** 3 / 2.0
            self._half_lam = 0.5 * lam
            # beyond this angle (and below phi = 1) the law is case (a) or (c), r_b = 2,
            # beta = phi: d delta/dphi has the cancellation-free closed form (_eval_full)
            self._closed_above = {"straight": math.inf, "wrinkled": 1.0}.get(name, table["meta"]["crossover"])
            self._reg_slope = m_star(self.phi_reg) / self.phi_reg
            self._limit = limit
            self._ok = True
        except Exception as exc:  # a damaged FMU (table missing or unreadable), not a user error
            self._error("configuration", f"TubeKink cannot load its table for partition = "
                                         f"{self.partition!r}: {exc!r}")

    def _domain(self, name: str, meta: dict, lam: float):
        """(largest |phi|, problem or None), as tubefold.KinkLaw decides it: the straight
        partition's domain ends where the kink region fills the half tube; the other two
        reach pi/2 and need L/R0 >= min_slenderness (the kink region must fit)."""
        key = (self._resources, name, self.L, self.R0)
        result = _DOMAINS.get(key)
        if result is not None:
            return result
        table_max = min(float(meta["phi_max"]), HALF_PI)
        if name == "straight":
            try:
                result = (min(table_max, geometry.straight_domain_end(lam)), None)
            except ValueError as exc:
                result = (HALF_PI, f"L = {self.L!r} m rejected: the tube is too short for the kink "
                                   f"(L/R0 = {lam!r}): {exc}")
        else:
            need = geometry.min_slenderness(name, table_max, meta.get("crossover"))
            if lam < need:
                result = (HALF_PI, f"L = {self.L!r} m rejected: the tube is too short for the kink of the "
                                   f"{name} partition up to phi = {table_max!r} rad: L/R0 = {lam!r} < "
                                   f"{need!r}, i.e. L < {need * self.R0!r} m for R0 = {self.R0!r} m")
            else:
                result = (table_max, None)
        _DOMAINS[key] = result
        return result

    # ------------------------------------------------------------------ life cycle
    def enter_initialization_mode(self):
        self._mode = _INITIALIZATION

    def exit_initialization_mode(self):
        try:
            if self._dirty:
                self._configure()
            self._mode = _STEP
            if self._ok and not (-self._limit <= self.phi <= self._limit):
                bad, self.phi = self.phi, 0.0
                self._reset_cache()
                self._error("phi", f"phi = {bad!r} rad rejected at initialization: |phi| exceeds "
                                   f"{self._limit!r} rad, {self._domain_text()} (phi set to 0.0)")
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
        except Exception as exc:
            self._error("FMUstate", f"fmi2SetFMUstate: not a TubeKink state ({exc!r}); state unchanged")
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
        except Exception:
            return None
