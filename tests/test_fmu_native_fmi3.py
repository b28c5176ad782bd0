"""TubeKinkNative.fmu as an FMI 3.0 FMU: the FMI 3.0 layer over the same model.

Built once per module (``build_fmu(..., fmi_version=3)``, as ``tubefold build-fmu
TubeKinkNative --fmi-version 3``) next to the FMI 2.0 FMU.  Checked here, through real
masters: fmpy validate and the modelDescription (interfaces, flags, units, display
units, the partition enumeration, the same parameters as FMI 2.0, ModelStructure);
outputs and derivatives through fmpy's FMU3Slave and FMU3Model equal to the FMI 2.0
FMU's bit for bit; ``simulate_fmu`` in both interfaces with an input crossing the break
points, equal to the FMI 2.0 FMU's results; model-exchange events at the break points;
the FMI 3.0 state machine and the bad-input table with their statuses and messages;
FMU states; a plain C host (tests/native_host/host_fmi3.c) on Linux and on the
x86_64-windows DLL under Wine.
"""
from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from support import AARCH64_CC, FMU, aarch64_runner, compile_native_host, native_joint_law, run_native_host
from tubefold.fmu_src.models.TubeKink.variables import EVENT_INDICATORS, PARTITIONS, VARIABLES

ROOT = Path(__file__).resolve().parents[1]

OUTPUTS = ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi", "V", "dV_dphi")
VR = {v.name: v.value_reference for v in VARIABLES}
VR_OUT = [VR[n] for n in OUTPUTS]
VR_TIME = len(VARIABLES)
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
HOST_C = ROOT / "tests" / "native_host" / "host_fmi3.c"
#: tubes: the paper's, a short one (straight domain ends early), a slender one
TUBES = ((6900.0, 0.03, 1.38), (2.0e4, 0.05, 0.4), (500.0, 0.01, 3.0))


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def fmus(native_fmu, tmp_path_factory):
    """(FMI 3.0 FMU, FMI 2.0 FMU), built as the CLI does."""
    from tubefold.fmu_src.build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("native3") / "fmi3", "TubeKink", fmi_version=3), native_fmu


class Unzipped:
    """An extracted FMU and its modelDescription (``fmu``: the archive, extracted into
    ``directory``; or an extracted directory)."""

    def __init__(self, fmu: Path, directory: Path | None = None):
        self.loader = FMU(fmu, unzipdir=directory)
        self.md = self.loader.model_description
        self.dir = Path(self.loader.directory)

    def open(self, kind: str, *, partition: int = 0, tube=TUBES[0], phi_reg: float = 1e-3, init: bool = True,
             log: list | None = None):
        """An instance ("cs", "me"; FMI 2.0: "cs2", "me2") with these parameters; past
        initialization (ME: in continuous-time mode) if ``init``."""
        f = self.loader
        make = f.slave if kind.startswith("cs") else f.model
        if kind.endswith("2"):
            fmu = make("test")
            f.initialize(fmu, reals=dict(zip(("p", "R0", "L", "phi_reg"), (*tube, phi_reg))),
                         integers={"partition": partition})
            if kind == "me2":
                fmu.newDiscreteStates()
                fmu.enterContinuousTimeMode()
            return fmu
        fmu = make("test", messages=[] if log is None else log, logging=log is not None, categories=True)
        if not init:
            return fmu
        fmu.enterInitializationMode()
        fmu.setInt64([VR["partition"]], [partition])
        fmu.setFloat64([VR["p"], VR["R0"], VR["L"], VR["phi_reg"]], [*tube, phi_reg])
        fmu.exitInitializationMode()
        if kind == "me":
            fmu.updateDiscreteStates()
            fmu.enterContinuousTimeMode()
        return fmu


@pytest.fixture(scope="module")
def fmi3(fmus, tmp_path_factory) -> Unzipped:
    return Unzipped(fmus[0], tmp_path_factory.mktemp("fmi3_x"))


@pytest.fixture(scope="module")
def fmi2(fmus, tmp_path_factory) -> Unzipped:
    return Unzipped(fmus[1], tmp_path_factory.mktemp("fmi2_x"))


def status_of(call, *args) -> int:
    """The status of an fmpy call (fmpy raises for Discard and worse)."""
    from fmpy.fmi1 import FMICallException

    try:
        call(*args)
    except FMICallException as exc:
        return exc.status
    return OK


def sweep(tube, partition: int) -> np.ndarray:
    """Angles over the partition's domain, both signs, with the break points and their neighbours."""
    from tubefold.joint import JointLaw
    from tubefold.tube import Tube

    law = JointLaw.from_tube(Tube(tube[1], tube[2], tube[0]), PARTITIONS[partition])
    lim = law.phi_max
    phis = list(np.linspace(-lim, lim, 41)) + [0.0, 1e-4, -1e-4]
    for b in law.breakpoints:
        phis += [b, math.nextafter(b, 0.0), math.nextafter(b, 2.0 * b), b * (1 + 1e-9)]
    return np.array([p for p in phis if abs(p) <= lim])


# ---------------------------------------------------------------------------- the FMU itself
def test_validate_and_contents(fmus):
    from fmpy.model_description import read_build_description
    from fmpy.validation import validate_fmu

    fmu3, _ = fmus
    assert fmu3.name == "TubeKinkNative.fmu" and fmu3.parent.name == "fmi3"
    assert validate_fmu(str(fmu3)) == []
    out = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(fmu3)], capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    build = read_build_description(str(fmu3), validate=True)
    files = [f for c in build for s in c.sourceFileSets for f in s.sourceFiles]
    assert files[0] == "fmi3.c" and "model.c" in files and "fmi2.c" not in files
    with zipfile.ZipFile(fmu3) as z:
        names = set(z.namelist())
    assert "binaries/x86_64-linux/TubeKinkNative.so" in names
    assert {"sources/" + f for f in files} <= names
    if shutil.which("x86_64-w64-mingw32-gcc"):
        assert "binaries/x86_64-windows/TubeKinkNative.dll" in names


def test_model_description(fmus):
    fmu3, fmu2 = fmus
    with zipfile.ZipFile(fmu3) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert root.get("fmiVersion") == "3.0"
    me, cs = root.find("ModelExchange"), root.find("CoSimulation")
    for node in (me, cs):
        assert node.get("modelIdentifier") == "TubeKinkNative"
        for flag in ("canGetAndSetFMUState", "canSerializeFMUState", "providesDirectionalDerivatives",
                     "providesAdjointDerivatives"):
            assert node.get(flag) == "true", flag
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"
    assert cs.get("hasEventMode") == "false"
    assert "fmi2" not in ET.tostring(root, encoding="unicode")

    units = {u.get("name"): u for u in root.iter("Unit")}
    assert units["N.m"].find("BaseUnit").attrib == {"kg": "1", "m": "2", "s": "-2"}
    assert units["rad"].find("DisplayUnit").get("name") == "deg"
    assert float(units["rad"].find("DisplayUnit").get("factor")) == 180.0 / math.pi
    enum = root.find("TypeDefinitions/EnumerationType")
    assert [(i.get("name"), int(i.get("value"))) for i in enum] == [(p, k) for k, p in enumerate(PARTITIONS)]

    mv = {v.get("name"): v for v in root.find("ModelVariables")}
    assert mv["phi"].get("displayUnit") == "deg" and mv["phi"].get("unit") == "rad"
    assert mv["partition"].tag == "Enumeration" and mv["partition"].get("declaredType") == enum.get("name")
    assert mv["time"].get("causality") == "independent" and int(mv["time"].get("valueReference")) == VR_TIME
    for v in VARIABLES:  # the same table: value references, causality, unit, start, range
        node = mv[v.name]
        assert int(node.get("valueReference")) == v.value_reference
        assert (node.get("causality"), node.get("variability"), node.get("unit")) == (v.causality, v.variability,
                                                                                     v.unit)
        for key in ("start", "min", "max"):
            want = getattr(v, key) if key != "start" or v.initial != "calculated" else None
            got = node.get(key)
            assert (got is None and want is None) or float(got) == want, (v.name, key)

    from fmpy import read_model_description

    md2, md3 = read_model_description(str(fmu2)), read_model_description(str(fmu3))
    by2 = {v.name: v for v in md2.modelVariables}
    for v3 in md3.modelVariables:
        if v3.name in by2:
            v2 = by2[v3.name]
            assert (v3.valueReference, v3.causality, v3.variability, v3.start, v3.min, v3.max, v3.unit) == \
                   (v2.valueReference, v2.causality, v2.variability, v2.start, v2.min, v2.max, v2.unit), v3.name

    ms = root.find("ModelStructure")
    outs = [int(o.get("valueReference")) for o in ms.findall("Output")]
    assert outs == VR_OUT
    deps = {int(o.get("valueReference")): o.get("dependencies") for o in ms.findall("Output")}
    with_p = {VR[n] for n in ("M", "Q", "dM_dphi")}  # the loads depend on the input p too
    assert deps == {vr: f"{VR['phi']} {VR['p']}" if vr in with_p else str(VR["phi"]) for vr in VR_OUT}
    inits = {int(u.get("valueReference")): {int(d) for d in u.get("dependencies").split()}
             for u in ms.findall("InitialUnknown")}
    for v in VARIABLES:
        if v.causality == "output":
            assert inits[v.value_reference] == {VR[d] for d in v.depends_on}
    zs = [int(z.get("valueReference")) for z in ms.findall("EventIndicator")]
    assert zs == [VR_TIME + 1 + i for i in range(EVENT_INDICATORS)]
    assert all(mv_node.get("causality") == "local" for mv_node in root.find("ModelVariables")
               if int(mv_node.get("valueReference")) in zs)


# ---------------------------------------------------------------------------- the same numbers as FMI 2.0
@pytest.mark.parametrize("partition", range(len(PARTITIONS)))
@pytest.mark.parametrize("tube", TUBES[:2])
def test_cosimulation_equals_fmi2_bitwise(fmi3, fmi2, partition, tube):
    s3, s2 = fmi3.open("cs", partition=partition, tube=tube), fmi2.open("cs2", partition=partition, tube=tube)
    t = 0.0
    for phi in sweep(tube, partition):
        s3.setFloat64([VR["phi"]], [phi])
        s2.setReal([VR["phi"]], [phi])
        s3.doStep(t, 1e-3)
        s2.doStep(t, 1e-3)
        t += 1e-3
        assert s3.getFloat64(VR_OUT) == s2.getReal(VR_OUT), phi
        d3 = s3.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])
        assert d3 == s2.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0]), phi
        # adjoint: seed^T J with J the 6 x 1 column d out / d phi
        seed = [1.0, 10.0, 100.0]
        adj = s3.getAdjointDerivative(VR_OUT[:3], [VR["phi"]], seed, nSensitivity=1)
        assert adj[0] == pytest.approx(sum(s * d for s, d in zip(seed, d3[:3])), rel=1e-15, abs=0.0), phi
    for s in (s3, s2):
        s.terminate()
        s.freeInstance()


@pytest.mark.parametrize("partition", range(len(PARTITIONS)))
def test_model_exchange_equals_fmi2_bitwise(fmi3, fmi2, partition):
    """The same call sequence on FMU3Model and FMU2Model: continuous-time evaluations on the
    active branch (continued past the break points), events where an indicator changes
    sign, the same outputs, event indicators and derivatives."""
    m3, m2 = fmi3.open("me", partition=partition), fmi2.open("me2", partition=partition)
    z3_prev = None
    phis = np.concatenate([np.linspace(0.0, 1.5, 301), np.linspace(1.5, -1.5, 301)])
    for k, phi in enumerate(phis):
        t = 1e-3 * k
        m3.setTime(t)
        m2.setTime(t)
        m3.setFloat64([VR["phi"]], [phi])
        m2.setReal([VR["phi"]], [phi])
        z3 = (ctypes.c_double * EVENT_INDICATORS)()
        z2 = (ctypes.c_double * EVENT_INDICATORS)()
        m3.getEventIndicators(z3, EVENT_INDICATORS)
        m2.getEventIndicators(z2, EVENT_INDICATORS)
        assert list(z3) == list(z2)
        assert list(z3) == m3.getFloat64([VR_TIME + 1 + i for i in range(EVENT_INDICATORS)])
        assert m3.getFloat64([VR_TIME]) == [t]
        assert m3.getFloat64(VR_OUT) == m2.getReal(VR_OUT), phi
        assert (m3.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])
                == m2.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0]))
        if z3_prev is not None and any((a > 0) != (b > 0) for a, b in zip(z3, z3_prev)):
            enter3, _ = m3.completedIntegratorStep()
            enter2, _ = m2.completedIntegratorStep()
            assert enter3 == enter2
            m3.enterEventMode()
            m2.enterEventMode()
            m3.updateDiscreteStates()
            m2.newDiscreteStates()
            m3.enterContinuousTimeMode()
            m2.enterContinuousTimeMode()
            assert m3.getFloat64(VR_OUT) == m2.getReal(VR_OUT)
        z3_prev = list(z3)
    for m in (m3, m2):
        m.terminate()
        m.freeInstance()


STOP = 4.0


def _input(n: int = 801) -> np.ndarray:
    """phi(t) on [0, STOP]: up to 1.5 and back, oscillating across 1 and the crossover on
    the way, then the same on the negative side (inside the straight domain, 1.524)."""
    t = np.linspace(0.0, STOP, n)
    phi = 1.4 * np.sin(0.5 * np.pi * t) + 0.1 * np.sin(15.0 * t)
    return np.array(list(zip(t, phi)), dtype=[("time", float), ("phi", float)])


@pytest.mark.parametrize("kind, solver", [("CoSimulation", None), ("ModelExchange", "CVode"),
                                          ("ModelExchange", "Euler")])
@pytest.mark.parametrize("partition", range(len(PARTITIONS)))
def test_simulate_fmu_equals_fmi2(fmus, kind, solver, partition):
    """The same simulation of both FMUs: the same rows (events included) and outputs, bit
    for bit; so the FMI 3.0 FMU's events are where tests/test_fmu_native_me.py finds the
    FMI 2.0 FMU's."""
    from fmpy import simulate_fmu

    fmu3, fmu2 = fmus
    start = {"partition": partition}
    kw = dict(fmi_type=kind, input=_input(), output=["phi", *OUTPUTS], output_interval=1e-2, stop_time=STOP,
              start_values=start)
    if solver:
        kw.update(solver=solver, step_size=1e-3)
    r3, r2 = simulate_fmu(str(fmu3), **kw), simulate_fmu(str(fmu2), **kw)
    assert len(r3) == len(r2) > 400
    for name in ("time", "phi", *OUTPUTS):
        assert np.array_equal(r3[name], r2[name]), name
    assert np.ptp(r3["phi"]) > 2.5


@pytest.mark.parametrize("partition", range(len(PARTITIONS)))
def test_model_exchange_events_at_break_points(fmus, partition):
    """CVode through fmpy: one branch change per crossing of the input, at the break point
    (1e-9 rad) or, where the root finder lands on z = 0 exactly (FMI's z <= 0 side: an
    event that changes nothing), at the next output point; the outputs equal the
    library law bit for bit at every output point but the instants before an event."""
    from fmpy import simulate_fmu

    fmu3, _ = fmus
    inp = _input()
    changes: list = []

    def logger(env, status, category, message):
        if category == b"logEvents":
            changes.append(float(message.decode().rsplit("phi = ", 1)[1].split()[0]))

    res = simulate_fmu(str(fmu3), fmi_type="ModelExchange", solver="CVode", input=inp, output=["phi", *OUTPUTS],
                       output_interval=1e-2, stop_time=STOP, start_values={"partition": partition},
                       debug_logging=True, logger=logger)
    law = native_joint_law(partition)
    breaks = np.array(law.breakpoints)
    t, phi = res["time"], res["phi"]
    out = np.stack([res[n] for n in OUTPUTS], axis=1)
    pairs = np.nonzero(np.diff(t) == 0.0)[0]
    # the crossings of the (linearly interpolated) input
    fine = np.interp(np.linspace(0.0, STOP, 400001), inp["time"], inp["phi"])
    want = sum(int(np.count_nonzero(np.diff(np.sign(fine - b)) != 0)) for b in breaks)
    assert len(changes) == want > 0
    located = [at for at in changes if np.min(np.abs(breaks - at)) < 1e-9]
    assert len(located) >= want // 2, changes  # most are located by the root finder
    for i in pairs:
        ref = np.array([getattr(law.evaluate(float(phi[i])), a) for a in ATTRS])
        np.testing.assert_array_equal(out[i + 1], ref)  # after an event: the law at phi (also after one that
        # changes nothing: where the root lands on z = 0, or fmpy sees again a change the FMU has handled)
    rows = np.setdiff1d(np.arange(len(t)), pairs)
    vals = law.evaluate(phi[rows])
    for k, attr in enumerate(ATTRS):
        np.testing.assert_array_equal(out[rows, k], np.asarray(getattr(vals, attr)), err_msg=OUTPUTS[k])


#: JointValues' fields in the order of OUTPUTS
ATTRS = ("moment", "end_force", "delta", "moment_factor", "force_factor", "stiffness", "volume", "volume_rate")


# ---------------------------------------------------------------------------- state machine, bad input
def _cs_step(fmu, t=0.0, h=1e-3):
    return fmu.doStep(t, h)


def _raw_do_step(fmu):
    """fmi3DoStep on an instance (FMU3Model has no doStep method)."""
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    return fmu.fmi3DoStep(fmu.component, 0.0, 1e-3, True, *map(ctypes.byref, flags), ctypes.byref(last))


CASES = [
    # name, interface, setup before the call (instance -> None), the call, status, message part
    ("phi NaN (Step Mode)", "cs", None, lambda f: f.setFloat64([VR["phi"]], [math.nan]), ERROR,
     "phi = nan rad rejected: not a finite number"),
    ("phi -inf (Instantiated)", "cs0", None, lambda f: f.setFloat64([VR["phi"]], [-math.inf]), ERROR,
     "not a finite number"),
    ("phi beyond its declared max: doStep", "cs", lambda f: f.setFloat64([VR["phi"]], [1.6]), _cs_step, DISCARD,
     "phi = 1.6 rad is outside the domain"),
    ("p inf", "cs0", None, lambda f: f.setFloat64([VR["p"]], [math.inf]), ERROR, "p = inf Pa rejected"),
    ("R0 below min", "cs0", None, lambda f: f.setFloat64([VR["R0"]], [0.0]), ERROR, "R0 = 0.0 m rejected: outside"),
    ("R0 = min accepted", "cs0", None, lambda f: f.setFloat64([VR["R0"]], [1e-9]), OK, None),
    ("p <= 0 accepted (slack)", "cs", None, lambda f: f.setFloat64([VR["p"]], [-40.0]), OK, None),
    ("p, an input, in Continuous-Time Mode", "me", None, lambda f: f.setFloat64([VR["p"]], [7000.0]), OK, None),
    ("p above max: the step discards", "cs", lambda f: f.setFloat64([VR["p"]], [2e12]), _cs_step, DISCARD,
     "p = 2000000000000.0 Pa is above its range, p <= 1000000000000.0 Pa"),
    ("partition 7", "cs0", None, lambda f: f.setInt64([VR["partition"]], [7]), ERROR, "partition = 7 rejected"),
    ("partition as Float64", "cs0", None, lambda f: f.setFloat64([VR["partition"]], [1.0]), ERROR,
     "partition (valueReference 10) is not a Float64 variable"),
    ("phi as Int64", "cs0", None, lambda f: f.setInt64([VR["phi"]], [1]), ERROR, "phi (valueReference 0) is not an Int64 variable"),
    ("L too short for the partition", "cs0",
     lambda f: (f.enterInitializationMode(), f.setFloat64([VR["L"]], [0.1])),
     lambda f: f.exitInitializationMode(), ERROR, "L = 0.1 m rejected"),
    ("phi_reg beyond the straight domain", "cs0",
     lambda f: (f.enterInitializationMode(), f.setInt64([VR["partition"]], [1]),
                f.setFloat64([VR["phi_reg"]], [1.55])),
     lambda f: f.exitInitializationMode(), ERROR, "phi_reg"),
    ("fixed parameter in Step Mode", "cs", None, lambda f: f.setFloat64([VR["R0"]], [0.04]), ERROR,
     "illegal call sequence: R0 is a fixed parameter; it cannot change after initialization (in Step Mode)"),
    ("fixed parameter in Continuous-Time Mode", "me", None, lambda f: f.setFloat64([VR["L"]], [2.0]), ERROR,
     "it cannot change after initialization (in Continuous-Time Mode)"),
    ("set an output", "cs", None, lambda f: f.setFloat64([VR["M"]], [1.0]), ERROR, "M is an output"),
    ("set time", "me", None, lambda f: f.setFloat64([VR_TIME], [1.0]), ERROR, "time cannot be set"),
    ("unknown value reference", "cs", None, lambda f: f.getFloat64([999]), ERROR, "no variable with valueReference 999"),
    ("a type without variables", "cs", None, lambda f: f.getInt32([VR["partition"]]), ERROR,
     "no Int32 variable with valueReference 10"),
    ("step 0", "cs", None, lambda f: _cs_step(f, h=0.0), ERROR, "communicationStepSize = 0.0"),
    ("step negative", "cs", None, lambda f: _cs_step(f, h=-1e-3), ERROR, "must be finite and > 0"),
    ("step NaN", "cs", None, lambda f: _cs_step(f, h=math.nan), ERROR, "must be finite and > 0"),
    ("step inf", "cs", None, lambda f: _cs_step(f, h=math.inf), ERROR, "must be finite and > 0"),
    ("step past stopTime", "cs0",
     lambda f: (f.enterInitializationMode(stopTime=1e-3), f.exitInitializationMode()),
     lambda f: _cs_step(f, h=2e-3), ERROR, "passes stopTime"),
    ("doStep after terminate", "cs", lambda f: f.terminate(), _cs_step, ERROR,
     "fmi3DoStep: illegal call sequence: not allowed in Terminated"),
    ("doStep in Initialization Mode", "cs0", lambda f: f.enterInitializationMode(), _cs_step, ERROR,
     "illegal call sequence"),
    ("enterInitializationMode twice", "cs", None, lambda f: f.enterInitializationMode(), ERROR,
     "fmi3EnterInitializationMode: illegal call sequence: not allowed in Step Mode"),
    ("exitInitializationMode without enter", "cs0", None, lambda f: f.exitInitializationMode(), ERROR,
     "not allowed in Instantiated"),
    ("terminate in Instantiated", "cs0", None, lambda f: f.terminate(), ERROR, "illegal call sequence"),
    ("setFloat64 in Terminated", "cs", lambda f: f.terminate(), lambda f: f.setFloat64([VR["phi"]], [0.1]),
     ERROR, "not allowed in Terminated"),
    ("enterEventMode in co-simulation", "cs", None, lambda f: f.enterEventMode(), ERROR, "illegal call sequence"),
    ("event indicators in co-simulation", "cs", None,
     lambda f: f.fmi3GetEventIndicators(f.component, (ctypes.c_double * EVENT_INDICATORS)(), EVENT_INDICATORS),
     ERROR, "illegal call sequence"),
    ("doStep in model exchange", "me", None, lambda f: _raw_do_step(f), ERROR, "illegal call sequence"),
    ("updateDiscreteStates in Continuous-Time Mode", "me", None, lambda f: f.updateDiscreteStates(), ERROR,
     "not allowed in Continuous-Time Mode"),
    ("enterContinuousTimeMode in Initialization Mode", "me0", lambda f: f.enterInitializationMode(),
     lambda f: f.enterContinuousTimeMode(), ERROR, "illegal call sequence"),
    ("continuous states: there are none", "me", None,
     lambda f: f.getContinuousStates((ctypes.c_double * 1)(), 1), ERROR, "nContinuousStates = 1"),
    ("wrong number of event indicators", "me", None,
     lambda f: f.getEventIndicators((ctypes.c_double * 2)(), 2), ERROR, "nEventIndicators = 2"),
    ("outputs before initialization", "cs0", None, lambda f: f.getFloat64([VR["M"]]), ERROR,
     "not computed before fmi3EnterInitializationMode"),
    ("configuration mode", "cs0", None, lambda f: f.enterConfigurationMode(), ERROR, "no structural parameters"),
    ("unknown log category", "cs0", None, lambda f: f.setDebugLogging(True, ["logNothing"]), ERROR,
     "unknown log category"),
    ("derivative of a parameter", "cs", None, lambda f: f.getDirectionalDerivative([VR["p"]], [VR["phi"]], [1.0]),
     ERROR, None),
    ("derivative with a NaN seed", "cs", None,
     lambda f: f.getDirectionalDerivative([VR["M"]], [VR["phi"]], [math.nan]), ERROR, "seed[0] = nan"),
    ("adjoint with a short sensitivity", "cs", None,
     lambda f: f.getAdjointDerivative([VR["M"], VR["Q"]], [VR["phi"]], [1.0, 1.0], nSensitivity=2), ERROR,
     "nSensitivity = 2"),
    # phi inside [-pi/2, pi/2] but beyond the straight partition's domain: Discard, nothing changes
    ("phi outside the domain: doStep", "cs_straight", lambda f: f.setFloat64([VR["phi"]], [1.55]), _cs_step,
     DISCARD, "phi = 1.55 rad is outside the domain"),
    ("phi outside the domain: getter (ME)", "me_straight", lambda f: f.setFloat64([VR["phi"]], [-1.55]),
     lambda f: f.getFloat64([VR["M"]]), DISCARD, "outside the domain"),
    ("phi outside the domain: event indicators stay OK (ME)", "me_straight",
     lambda f: f.setFloat64([VR["phi"]], [1.55]),
     lambda f: f.getEventIndicators((ctypes.c_double * EVENT_INDICATORS)(), EVENT_INDICATORS), OK, None),
]


def _instance(fmi3, kind: str, log: list):
    init = not kind.endswith("0")
    base = kind.rstrip("0").replace("_straight", "")
    return fmi3.open(base, partition=1 if kind.endswith("_straight") else 0, init=init, log=log)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_state_machine_and_bad_input(fmi3, case):
    name, kind, setup, call, want, text = case
    log: list = []
    f = _instance(fmi3, kind, log)
    if setup:
        setup(f)
    assert status_of(call, f) == want, log
    if text:
        assert any(text in msg and status == want for status, _, msg in log), log
    if want == ERROR:  # FMI 3.0, section 2.3.1: the FMU is Terminated now
        assert status_of(f.enterInitializationMode) == ERROR
        assert "not allowed in Terminated" in log[-1][2]
        assert f.getFloat64([VR["phi"]]) is not None  # getters still work
        f.reset()  # and fmi3Reset brings it back
        f.enterInitializationMode()
        f.exitInitializationMode()
    elif want == DISCARD and kind.startswith("cs"):  # the FMU is where it was: the step can be retried
        f.setFloat64([VR["phi"], VR["p"]], [0.5, 6900.0])
        assert f.doStep(0.0, 1e-3)[3] == pytest.approx(1e-3)
    f.freeInstance()


def test_errors_reach_the_logger_without_logging_on(fmi3):
    log: list = []
    f = fmi3.loader.slave("quiet", messages=log, logging=False, categories=True)
    f.enterInitializationMode()
    f.setFloat64([VR["phi"]], [0.3])
    assert status_of(f.setFloat64, [VR["p"]], [math.nan]) == ERROR
    assert [m for s, _, m in log] == ["fmi3SetFloat64: p = nan Pa rejected: not a finite number (p unchanged)"]
    f.freeInstance()


def test_simulate_fmu_raises_for_a_bad_parameter(fmus):
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    log: list = []

    def logger(env, status, category, message):
        log.append(message.decode())

    for kind in ("CoSimulation", "ModelExchange"):
        log.clear()
        with pytest.raises(FMICallException, match="fmi3ExitInitializationMode"):
            simulate_fmu(str(fmus[0]), fmi_type=kind, start_values={"L": 0.1}, logger=logger)
        assert any("L = 0.1 m rejected" in m for m in log), log


def test_instantiate_refuses(fmi3):
    f = fmi3.loader
    for make, kw in ((f.slave, {"eventModeUsed": True}), (f.slave, {}), (f.model, {})):
        log: list = []
        guid = fmi3.md.guid if kw else "{not-this-build}"
        with pytest.raises(Exception, match="Failed to instantiate"):
            make("x", messages=log, logging=False, categories=True, guid=guid, **kw)
        assert log and log[0][0] == ERROR, log


def test_completed_integrator_step_asks_for_the_event(fmi3):
    m = fmi3.open("me", partition=1, init=False)
    m.enterInitializationMode()
    m.setInt64([VR["partition"]], [1])
    m.setFloat64([VR["phi"]], [0.9])
    m.exitInitializationMode()
    m.updateDiscreteStates()
    m.enterContinuousTimeMode()
    assert m.completedIntegratorStep() == (False, False)
    m.setFloat64([VR["phi"]], [0.95])
    assert m.completedIntegratorStep() == (False, False)
    m.setFloat64([VR["phi"]], [1.2])  # past phi = 1 beyond the branch's continuation
    assert m.completedIntegratorStep()[0] is True
    m.enterEventMode()
    m.updateDiscreteStates()
    m.enterContinuousTimeMode()
    assert m.completedIntegratorStep() == (False, False)
    m.freeInstance()


# ---------------------------------------------------------------------------- FMU states
@pytest.mark.parametrize("kind", ["cs", "me"])
def test_fmu_state_get_set_serialize(fmi3, kind):
    f = fmi3.open(kind, partition=0)
    g = fmi3.open(kind, partition=2, tube=TUBES[1])

    def advance(inst, phi, t):
        inst.setFloat64([VR["phi"]], [phi])
        if kind == "cs":
            inst.doStep(t, 1e-3)
        else:
            inst.setTime(t)

    advance(f, 0.7, 0.0)
    state = f.getFMUState()
    before = f.getFloat64(VR_OUT + [VR_TIME])
    blob = f.serializeFMUState(state)
    advance(f, 1.3, 1e-3)
    assert f.getFloat64(VR_OUT) != before[:6]
    f.setFMUState(state)
    assert f.getFloat64(VR_OUT + [VR_TIME]) == before
    # into another instance (other parameters): all of it comes along
    restored = g.deserializeFMUState(blob)
    g.setFMUState(restored)
    assert g.getFloat64(VR_OUT + [VR_TIME]) == before
    assert g.getInt64([VR["partition"]]) == [0]
    advance(g, 0.2, 1e-3)
    assert g.getFloat64([VR["phi"]]) == [0.2]
    g.freeFMUState(restored)
    f.freeFMUState(state)
    # bytes that are no state: refused with a message, the FMU terminated
    log: list = []
    h = fmi3.open(kind, log=log)
    assert status_of(h.deserializeFMUState, b"\0" * len(blob)) == ERROR
    assert "not an FMU state of this FMU" in log[-1][2]
    h.reset()
    assert status_of(h.deserializeFMUState, blob[:-1]) == ERROR
    for inst in (f, g, h):
        inst.freeInstance()


#: fields of the FMI 3.0 layer's state header: (offset, struct format)
_HEADER = {"state": (12, "<i"), "time": (16, "<d"), "start": (24, "<d"), "stop": (32, "<d"), "stop_defined": (48, "<i")}
MODES = {"instantiated": 1, "initialization": 2, "event": 4, "continuous-time": 8, "step": 16, "terminated": 32}


@pytest.mark.parametrize("kind, field, value", [
    ("cs", "state", 0), ("cs", "state", 0x40), ("cs", "state", MODES["event"]), ("cs", "state", 3),
    ("me", "state", MODES["step"]), ("me", "state", 0), ("cs", "time", math.nan), ("me", "time", math.inf),
    ("cs", "start", math.nan), ("cs", "stop_defined", 2), ("cs", "stop", 1.0),
])
def test_fmu_state_with_a_bad_header_is_refused(fmi3, kind, field, value):
    """fmi3SetFMUState (and fmi3DeserializeFMUState) refuse a state whose mode is none or
    several of the interface's, or another interface's, whose times are not finite, or
    whose flags are not 0 or 1; the message says so and the instance keeps its values."""
    import struct

    log: list = []
    f = fmi3.open(kind, log=log)
    f.setFloat64([VR["phi"]], [0.3])
    blob = bytearray(f.serializeFMUState(f.getFMUState()))
    good = bytes(blob)
    offset, fmt = _HEADER[field]
    struct.pack_into(fmt, blob, offset, value)
    assert status_of(f.deserializeFMUState, bytes(blob)) == ERROR
    assert "not an FMU state of this FMU's" in log[-1][2] and "interface" in log[-1][2], log[-1]
    g = fmi3.open(kind, log=log)
    state = g.deserializeFMUState(good)  # a good state, then its bytes changed in place
    ctypes.memmove(state, bytes(blob), len(blob))
    before = g.getFloat64(VR_OUT)
    assert status_of(g.setFMUState, state) == ERROR
    assert "not an FMU state of this FMU's" in log[-1][2]
    assert g.getFloat64(VR_OUT) == before  # nothing restored
    for inst in (f, g):
        inst.freeInstance()


def test_fmu_state_of_the_other_interface_is_refused(fmi3):
    cs, me = fmi3.open("cs"), fmi3.open("me", log=[])
    blob = cs.serializeFMUState(cs.getFMUState())
    assert status_of(me.deserializeFMUState, blob) == ERROR
    cs.freeInstance()
    me.freeInstance()


def test_fmu_state_restores_the_mode(fmi3):
    f = fmi3.open("cs")
    state = f.getFMUState()
    f.terminate()
    f.setFMUState(state)
    f.setFloat64([VR["phi"]], [0.4])
    f.doStep(0.0, 1e-3)  # Step Mode again
    f.freeFMUState(state)
    f.freeInstance()


# ---------------------------------------------------------------------------- derivatives
@pytest.mark.parametrize("partition", range(len(PARTITIONS)))
def test_derivatives_against_finite_differences(fmi3, partition):
    s = fmi3.open("cs", partition=partition)
    known = [VR["phi"], VR["p"], VR["R0"], VR["L"], VR["phi_reg"]]
    for phi in (0.3, -0.8, 1.1, 1.4):
        s.setFloat64([VR["phi"]], [phi])
        d = s.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])
        h = 1e-6
        s.setFloat64([VR["phi"]], [phi + h])
        up = s.getFloat64(VR_OUT)
        s.setFloat64([VR["phi"]], [phi - h])
        down = s.getFloat64(VR_OUT)
        s.setFloat64([VR["phi"]], [phi])
        for i, name in enumerate(OUTPUTS):
            fd = (up[i] - down[i]) / (2 * h)
            assert d[i] == pytest.approx(fd, rel=2e-6, abs=1e-9 * max(1.0, abs(fd))), (name, phi)
        # the Jacobian both ways: J seed and seed^T J agree
        jac = np.array([[s.getDirectionalDerivative([u], [k], [1.0])[0] for k in known] for u in VR_OUT])
        seed = np.arange(1.0, 6.0)
        assert s.getDirectionalDerivative(VR_OUT, known, list(seed)) == pytest.approx(jac @ seed, rel=1e-14)
        wseed = np.linspace(1.0, 2.0, len(VR_OUT))
        adj = s.getAdjointDerivative(VR_OUT, known, list(wseed), nSensitivity=len(known))
        assert adj == pytest.approx(wseed @ jac, rel=1e-14)
    s.freeInstance()


# ---------------------------------------------------------------------------- a plain C host, Linux and Wine
def _host_lines(out: str, prefix: str) -> list[str]:
    return [ln for ln in out.splitlines() if ln.split()[0] in prefix.split()]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """(Linux host, Windows host or None)."""
    from tubefold.fmu_src.native.build import platform

    d = tmp_path_factory.mktemp("host3")
    linux = compile_native_host(d, flags=("-Wpedantic", "-D_POSIX_C_SOURCE=200809L"), source=HOST_C)
    mingw = platform("x86_64-windows").cc()
    return linux, compile_native_host(d, cc=mingw, flags=("-Wpedantic",), source=HOST_C) if mingw else None


def _run_host(cmd: list, env=None) -> str:
    return "\n".join(run_native_host(cmd, env=env))


def _bits(word: str) -> float:
    return float(np.frombuffer(bytes.fromhex(word)[::-1], dtype="<f8")[0])


def _host_args(partition: int) -> list[str]:
    from tubefold.joint import JointLaw
    from tubefold.tube import Tube

    law = JointLaw.from_tube(Tube(0.03, 1.38, 6900.0), PARTITIONS[partition])
    phis = np.linspace(-law.phi_max, law.phi_max, 25).tolist() + list(law.breakpoints) + [1.56]
    return [str(partition), "6900", "0.03", "1.38", "0.001", *(repr(p) for p in phis)]


@pytest.mark.parametrize("partition", range(len(PARTITIONS)))
def test_c_host_linux(fmi3, fmi2, hosts, partition):
    """No Python in the process: the same outputs as fmpy's FMU3Slave, bit for bit."""
    linux, _ = hosts
    lib = fmi3.dir / "binaries" / "x86_64-linux" / "TubeKinkNative.so"
    out = _run_host([str(linux), str(lib), fmi3.md.guid, "cs", *_host_args(partition)])
    s = fmi3.open("cs", partition=partition)
    lines = _host_lines(out, "cs")
    assert len(lines) == len(_host_args(partition)) - 5
    t = 0.0
    for ln in lines:
        w = ln.split()
        phi = _bits(w[2])
        s.setFloat64([VR["phi"]], [phi])
        st = status_of(s.doStep, t, 1e-3)
        assert int(w[1]) == st, ln
        if st == OK:
            t += 1e-3
            n = len(VR_OUT)
            assert [_bits(x) for x in w[3:3 + n]] == s.getFloat64(VR_OUT)
            assert [_bits(x) for x in w[3 + n:3 + 2 * n]] == s.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])
    s.freeInstance()
    me = _run_host([str(linux), str(lib), fmi3.md.guid, "me", *_host_args(partition)])
    assert all(ln.split()[1] in ("0", "2") for ln in _host_lines(me, "me"))


def _wine(hosts):
    _, windows = hosts
    wine = shutil.which("wine") or shutil.which("wine64")
    if windows is None:
        pytest.skip("mingw-w64 (x86_64-w64-mingw32-gcc) is not installed: no x86_64-windows binary to run")
    if wine is None:
        pytest.skip("wine is not installed: the x86_64-windows binary cannot run here")
    return wine, windows


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory):
    return {**os.environ, "WINEPREFIX": str(tmp_path_factory.mktemp("wineprefix")), "WINEDEBUG": "-all"}


@pytest.mark.parametrize("mode", ["bench", "benchme"])
def test_c_host_benchmark_modes_run(fmi3, hosts, mode):
    """host_fmi3's benchmark modes (co-simulation, model exchange; phi and p set in one
    call) run and report a time per call."""
    lib = fmi3.dir / "binaries" / "x86_64-linux" / "TubeKinkNative.so"
    out = _run_host([str(hosts[0]), str(lib), fmi3.md.guid, mode, "500", "3", "8"])
    (line,) = [ln.split() for ln in out.splitlines() if ln.startswith("ns_per_step")]
    assert 0 < float(line[1]) <= float(line[2]) and "sink" not in out


def _same_within_4_ulp(other: str, lin: str) -> None:
    """Another platform's host output ``other`` against the Linux x86_64 one ``lin``: the
    same lines, statuses and events, outputs and derivatives within 4 ulp."""
    keys = "cs me init terminate bad"
    w, ln = _host_lines(other, keys), _host_lines(lin, keys)
    assert len(w) == len(ln) > 0
    for a, b in zip(w, ln):
        wa, wb = a.split(), b.split()
        if wa[0] in ("cs", "me"):
            n = 2 if wa[0] == "cs" else 3
            assert wa[:n] == wb[:n], (a, b)  # statuses (and events)
            x, y = np.array([_bits(v) for v in wa[n:]]), np.array([_bits(v) for v in wb[n:]])
            scale = np.maximum(np.abs(x), np.abs(y))
            if wa[0] == "cs":  # the adjoint 1 dM + 10 dQ + 100 d delta: ulps of its largest term
                n = len(VR_OUT)
                scale[-1] = max(abs(y[1 + n]), 10 * abs(y[2 + n]), 100 * abs(y[3 + n]))
            assert np.all(np.abs(x - y) <= 4 * np.spacing(scale)), (a, b)
        else:
            assert wa == wb


def _check_bad_statuses(lin: str) -> None:
    statuses = {ln.split()[1]: int(ln.split()[2]) for ln in _host_lines(lin, "bad")}
    assert statuses.pop("step_phi_outside_domain") == DISCARD
    assert statuses.pop("step_p_above_max") == DISCARD
    assert statuses.pop("me_get_phi_outside_domain") == DISCARD
    assert set(statuses.values()) == {ERROR}


@pytest.mark.parametrize("mode", ["cs", "me", "bad"])
def test_windows_dll_under_wine(fmi3, hosts, wine_env, mode):
    """The x86_64-windows DLL in the FMI 3.0 C host under Wine: the same statuses and
    events as the Linux binary, outputs and derivatives within 4 ulp (measured: 2; the C
    libraries' sin, cos and pow differ in the last bit)."""
    wine, windows = _wine(hosts)
    linux, _ = hosts
    dll = fmi3.dir / "binaries" / "x86_64-windows" / "TubeKinkNative.dll"
    so = fmi3.dir / "binaries" / "x86_64-linux" / "TubeKinkNative.so"
    args = [mode] + ([] if mode == "bad" else _host_args(0))
    win = _run_host([wine, str(windows), str(dll), fmi3.md.guid, *args], env=wine_env)
    lin = _run_host([str(linux), str(so), fmi3.md.guid, *args])
    _same_within_4_ulp(win, lin)
    if mode == "bad":
        _check_bad_statuses(lin)


@pytest.fixture(scope="module")
def aarch64_host(tmp_path_factory):
    """The FMI 3.0 C host cross-compiled for aarch64-linux (run under qemu-user)."""
    runner, why = aarch64_runner()
    if runner is None:
        pytest.skip(why)
    exe = compile_native_host(tmp_path_factory.mktemp("host3_a64"), cc=AARCH64_CC, flags=("-Wpedantic",
                              "-D_POSIX_C_SOURCE=200809L"), source=HOST_C)
    return [*runner, str(exe)]


@pytest.mark.parametrize("mode, partition", [(m, k) for m in ("cs", "me") for k in range(len(PARTITIONS))]
                         + [("bad", 0)])
def test_aarch64_linux_under_qemu(fmi3, hosts, aarch64_host, mode, partition):
    """The aarch64-linux binary (Debian's gcc-aarch64-linux-gnu) in the FMI 3.0 C host
    under qemu-user: the same statuses and events as x86_64, outputs and derivatives
    within 4 ulp (measured: equal)."""
    linux, _ = hosts
    a64 = fmi3.dir / "binaries" / "aarch64-linux" / "TubeKinkNative.so"
    assert a64.is_file(), "no aarch64-linux binary although the cross compiler is installed"
    so = fmi3.dir / "binaries" / "x86_64-linux" / "TubeKinkNative.so"
    args = [mode] + ([] if mode == "bad" else _host_args(partition))
    arm = _run_host([*aarch64_host, str(a64), fmi3.md.guid, *args])
    lin = _run_host([str(linux), str(so), fmi3.md.guid, *args])
    _same_within_4_ulp(arm, lin)
    if mode == "bad":
        _check_bad_statuses(arm)


def test_aarch64_rebuild_with_fmpys_cmake_project_is_bit_identical(fmi3, aarch64_host, tmp_path):
    """sources/ rebuilt for aarch64-linux by fmpy.build.build_platform_binary (its CMake
    project, gnu99: GCC would fuse a * b + c into fmadd there; strict_fp.h forbids it),
    cross-compiled: in the C host under qemu-user the same output as the shipped aarch64
    binary, byte for byte."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake (Debian: cmake) not installed: fmpy's source build needs it")
    from fmpy.build import build_platform_binary

    d = tmp_path / "fmu"
    shutil.copytree(fmi3.dir, d, ignore=shutil.ignore_patterns("binaries"))
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build", cmake_options={
        "CMAKE_SYSTEM_NAME:STRING": "Linux", "CMAKE_SYSTEM_PROCESSOR:STRING": "aarch64",
        "CMAKE_C_COMPILER:FILEPATH": shutil.which(AARCH64_CC)})
    rebuilt = next((d / "binaries").rglob("TubeKinkNative.so"))  # in fmpy's folder for this machine
    shipped = fmi3.dir / "binaries" / "aarch64-linux" / "TubeKinkNative.so"
    for mode in ("cs", "me"):
        for partition in range(len(PARTITIONS)):
            args = [fmi3.md.guid, mode, *_host_args(partition)]
            assert _run_host([*aarch64_host, str(rebuilt), *args]) == _run_host([*aarch64_host, str(shipped), *args])


# ---------------------------------------------------------------------------- the command line
def test_cli_builds_fmi3(tmp_path):
    """``build-fmu TubeKinkNative --fmi-version 3`` and the older ``--native --fmi-version
    3`` give the same FMU; the pythonfmu kind is refused in FMI 3.0 with the reason."""
    def cli(*args):
        return subprocess.run([sys.executable, "-m", "tubefold.cli", "build-fmu", *map(str, args)],
                              capture_output=True, text=True, cwd=ROOT)

    new = cli("TubeKinkNative", "--fmi-version", "3", "--out", tmp_path / "new")
    assert new.returncode == 0 and new.stderr == "", new.stdout + new.stderr
    assert new.stdout.split() == [str(tmp_path / "new" / "TubeKinkNative.fmu")]
    old = cli("--native", "--fmi-version", "3", "--out", tmp_path / "old")
    assert old.returncode == 0 and "--kind native" in old.stderr, old.stdout + old.stderr
    fmu = tmp_path / "new" / "TubeKinkNative.fmu"
    assert fmu.read_bytes() == (tmp_path / "old" / "TubeKinkNative.fmu").read_bytes()  # byte-reproducible
    with zipfile.ZipFile(fmu) as z:
        assert ET.fromstring(z.read("modelDescription.xml")).get("fmiVersion") == "3.0"
    bad = cli("TubeKink", "--kind", "python", "--fmi-version", "3", "--out", tmp_path)
    assert bad.returncode == 2 and "TubeKink.fmu (--kind python) is FMI 2.0 only" in bad.stderr, bad.stderr


# ---------------------------------------------------------------------------- rebuilt from sources/
def test_rebuild_from_sources(fmi3, tmp_path):
    """sources/ and its buildDescription rebuild the x86_64-linux binary with fmpy's CMake
    build and its defaults; the rebuilt FMU passes fmpy validate and gives the same
    outputs (2 ulp)."""
    from fmpy.build import build_platform_binary
    from fmpy.validation import validate_fmu

    if not shutil.which("cmake"):
        pytest.skip("cmake is not installed: fmpy cannot build from sources/")
    d = tmp_path / "rebuilt"
    shutil.copytree(fmi3.dir, d)
    shutil.rmtree(d / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build")
    assert (d / "binaries" / "x86_64-linux" / "TubeKinkNative.so").is_file()
    assert validate_fmu(str(d)) == []
    rebuilt = Unzipped(d)
    a, b = fmi3.open("cs", partition=0), rebuilt.open("cs", partition=0)
    for phi in (-1.4, -0.3, 0.0005, 0.7, 1.1, 1.3):
        for s in (a, b):
            s.setFloat64([VR["phi"]], [phi])
            s.doStep(0.0, 1e-3)
        x, y = np.array(a.getFloat64(VR_OUT)), np.array(b.getFloat64(VR_OUT))
        assert np.all(np.abs(x - y) <= 2 * np.spacing(np.abs(x))), phi
    a.freeInstance()
    b.freeInstance()


# ---------------------------------------------------------------------------- memory and undefined behaviour
HOST_RUNS = (("bad",), ("cs", "1", "6900", "0.03", "1.38", "0.001", "0.1", "1.0", "1.2", "1.55", "-1.5", "nan"),
             ("me", "0", "6900", "0.03", "1.38", "0.001", "0.1", "1.0", "1.2", "1.3", "-1.5", "0.0"))


def test_host_runs_clean_under_asan_ubsan(fmi3, tmp_path):
    """sources/ and the C host built with AddressSanitizer (leaks included) and UBSan:
    the state-machine cases, a co-simulation sweep (phi outside the domain and NaN
    included) and a model-exchange run report nothing."""
    from tubefold.fmu_src.native.build import fmi_include_dir

    san = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", "-O1", "-std=c99"]
    src = sorted(str(p) for p in (fmi3.dir / "sources").glob("*.c"))
    lib, exe = tmp_path / "lib.so", tmp_path / "host"
    res = subprocess.run(["gcc", *san, "-shared", "-fPIC", f"-I{fmi3.dir / 'sources'}", f"-I{fmi_include_dir()}",
                          *src, "-o", str(lib), "-lm"], capture_output=True, text=True)
    if res.returncode != 0 and "asan" in res.stderr:
        pytest.skip(f"gcc has no AddressSanitizer runtime here: {res.stderr.strip()[:200]}")
    assert res.returncode == 0, res.stderr
    subprocess.run(["gcc", *san, "-D_POSIX_C_SOURCE=200809L", f"-I{fmi_include_dir()}", str(HOST_C), "-o", str(exe),
                    "-ldl", "-lm"], check=True)
    for args in HOST_RUNS:
        run = subprocess.run([str(exe), str(lib), fmi3.md.guid, *args], capture_output=True, text=True, timeout=300)
        assert run.returncode == 0 and "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, \
            run.stderr[-3000:]


def test_host_runs_clean_under_valgrind(fmi3, hosts):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    linux, _ = hosts
    lib = fmi3.dir / "binaries" / "x86_64-linux" / "TubeKinkNative.so"
    for args in HOST_RUNS:
        run = subprocess.run(["valgrind", "-q", "--error-exitcode=9", "--leak-check=full", str(linux), str(lib),
                              fmi3.md.guid, *args], capture_output=True, text=True, timeout=600)
        assert run.returncode == 0 and not run.stderr.strip(), run.stderr[-3000:]
