"""TubeKinkNative.fmu (issue 7): the kink law as a native FMI 2.0 co-simulation FMU.

Built once per session (``fmu_src.build_native.build_native_fmu``, as ``tubefold
build-fmu --native``).  Checked here: fmpy validate; the FMU's contents (binary,
sources/ with buildDescription.xml, compilable by fmpy's source build); the same
modelDescription as TubeKink.fmu but for the native flags; outputs equal to
TubeKink.fmu's (1e-12, measured: bitwise equal) over sweeps of phi for every partition;
a plain C host without libpython; the error behaviour, call by call and message by
message, against TubeKink.fmu; directional derivatives against finite differences and
the table's exact derivative; FMU states.
"""
from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

OUTPUTS = ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi")
VR = {"phi": 0, "M": 1, "Q": 2, "delta": 3, "M_star": 4, "Q_star": 5, "dM_dphi": 6,
      "p": 7, "R0": 8, "L": 9, "partition": 10, "phi_reg": 11}
VR_OUT = [VR[n] for n in OUTPUTS]
DEFAULTS = dict(p=6900.0, R0=0.03, L=1.38, partition=0, phi_reg=1e-3)
TOL = 1e-12
FMI2_OK, FMI2_DISCARD, FMI2_ERROR = 0, 2, 3
HOST_C = ROOT / "tests" / "native_host" / "host.c"


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory) -> Path:
    from fmu_src.build_native import build_native_fmu

    return build_native_fmu(tmp_path_factory.mktemp("native") / "dist")


def _unzip(fmu, tmp_path_factory, name):
    from fmpy import extract, read_model_description

    return read_model_description(str(fmu)), extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp(name)))


@pytest.fixture(scope="module")
def native(native_fmu, tmp_path_factory):
    return _unzip(native_fmu, tmp_path_factory, "native_x")


@pytest.fixture(scope="module")
def python_fmu(tubekink_fmu, tmp_path_factory):
    return _unzip(tubekink_fmu, tmp_path_factory, "python_x")


@pytest.fixture(scope="module")
def tables():
    from fmu_src.build_native import build_tables

    return build_tables()


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    """tests/native_host/host.c compiled with the machine's C compiler."""
    from fmu_src.build_native import fmi_include_dir

    exe = tmp_path_factory.mktemp("host") / "host"
    cmd = ["gcc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{fmi_include_dir()}", str(HOST_C),
           "-o", str(exe), "-ldl", "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0 and not res.stderr, res.stderr
    return exe


class Fmu:
    """An instance through fmpy's FMU2Slave, logging on; ``messages`` collects
    (status, category, text) and ``call`` returns (status, result, messages)."""

    def __init__(self, unzipped, name="x", logging=True):
        from fmpy import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

        md, d = unzipped
        self.messages: list = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, (category or b"").decode(), message.decode()))

        self._cb = cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                           instanceName=name)
        self.s.instantiate(callbacks=cb, loggingOn=logging)

    def call(self, fn, *args):
        from fmpy.fmi1 import FMICallException

        try:
            result, status = fn(*args), FMI2_OK
        except FMICallException as exc:
            result, status = None, exc.status
        msgs, self.messages = self.messages, []
        return status, result, msgs

    def start(self, params=None, phi=None, init=True):
        s = self.s
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for k, v in (params or {}).items():
            (s.setInteger if k == "partition" else s.setReal)([VR[k]], [v])
        if phi is not None:
            s.setReal([VR["phi"]], [phi])
        if init:
            s.exitInitializationMode()
        return self

    def outputs_at(self, phi, t=0.0):
        self.s.setReal([VR["phi"]], [phi])
        self.s.doStep(t, 1e-3)
        return self.s.getReal(VR_OUT)

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def straight_end(L=1.38, R0=0.03):
    from tubefold.kink.geometry import straight_domain_end

    return min(straight_domain_end(L / R0), straight_domain_end(1e4))


def sweep(partition, L=1.38, R0=0.03, n=1201):
    end = math.pi / 2 if partition != 1 else straight_end(L, R0)
    special = [0.0, 5e-4, 1e-3, 2e-3, 0.5, 1.0, 1.0 + 1e-12, 1.2052621624180369, 1.3, end]
    special = [x for x in special if x <= end]
    grid = np.linspace(-end, end, n)
    return np.concatenate([special, -np.array(special), grid])


# ---------------------------------------------------------------------------- the build
def test_fmpy_validate_is_clean(native_fmu):
    from fmpy.validation import validate_fmu

    assert native_fmu.name == "TubeKinkNative.fmu"
    assert validate_fmu(str(native_fmu)) == []
    fmpy_cli = Path(sys.executable).with_name("fmpy")
    if fmpy_cli.exists():
        res = subprocess.run([str(fmpy_cli), "validate", str(native_fmu)], capture_output=True, text=True)
        assert res.returncode == 0 and "No problems found" in res.stdout, res.stdout + res.stderr


def test_contents_binary_and_sources(native_fmu):
    from fmpy.model_description import read_build_description

    with zipfile.ZipFile(native_fmu) as z:
        names = set(z.namelist())
        tables_c = z.read("sources/tubekink_tables.c").decode()
    sources = {"sources/tubekink_fmi2.c", "sources/tubekink_law.c", "sources/tubekink_law.h",
               "sources/tubekink_tables.c", "sources/buildDescription.xml"}
    assert {"modelDescription.xml", "binaries/linux64/TubeKinkNative.so"} | sources <= names
    assert not any(n.startswith("resources/") or n.endswith(".py") for n in names)
    assert not any(Path(n).name.startswith("fmi2") for n in names)  # the FMI headers are the importer's
    (bc,) = read_build_description(str(native_fmu), validate=True)
    assert bc.modelIdentifier == "TubeKinkNative"
    assert sorted(bc.sourceFileSets[0].sourceFiles) == ["tubekink_fmi2.c", "tubekink_law.c", "tubekink_tables.c"]
    assert "Generated by fmu_src/native/generate.py" in tables_c and "static const double" in tables_c


def test_binary_needs_no_python(native):
    so = Path(native[1]) / "binaries" / "linux64" / "TubeKinkNative.so"
    res = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip("readelf not available")
    needed = [line.split("[")[1].rstrip("]") for line in res.stdout.splitlines() if "(NEEDED)" in line]
    assert needed and not any("python" in n for n in needed), needed
    syms = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True).stdout.split()
    exported = {s for s in syms if s.startswith(("fmi2", "tk_"))}
    assert "fmi2DoStep" in exported and not any(s.startswith("tk_") for s in exported)


def test_sources_compile_warning_free_and_pedantic(native, tmp_path):
    from fmu_src.build_native import fmi_include_dir

    src = Path(native[1]) / "sources"
    for opt in ("-O0", "-O3"):
        cmd = ["gcc", opt, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
               "-Wno-sign-conversion", "-Werror", "-fPIC", "-shared", f"-I{src}", f"-I{fmi_include_dir()}",
               *map(str, sorted(src.glob("*.c"))), "-o", str(tmp_path / f"t{opt}.so"), "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        assert res.returncode == 0 and not res.stderr, res.stderr


def test_model_description_is_tubekinks_plus_native_flags(native_fmu, tubekink_fmu):
    def read(p):
        with zipfile.ZipFile(p) as z:
            return ET.fromstring(z.read("modelDescription.xml"))

    a, b = read(native_fmu), read(tubekink_fmu)
    assert a.get("modelName") == "TubeKinkNative" and a.find("CoSimulation").get("modelIdentifier") == "TubeKinkNative"
    for tag in ("UnitDefinitions", "ModelVariables", "ModelStructure", "DefaultExperiment", "LogCategories"):
        assert ET.tostring(a.find(tag)) == ET.tostring(b.find(tag)), tag
    ca, cb = dict(a.find("CoSimulation").attrib), dict(b.find("CoSimulation").attrib)
    assert ca.pop("providesDirectionalDerivative") == "true" and cb.pop("providesDirectionalDerivative") == "false"
    assert ca.pop("modelIdentifier") == "TubeKinkNative" and cb.pop("modelIdentifier") == "TubeKink"
    assert ca == cb and ca["canGetAndSetFMUstate"] == "true" and ca["needsExecutionTool"] == "false"
    files = [f.get("name") for f in a.find("CoSimulation/SourceFiles")]
    assert files == ["tubekink_fmi2.c", "tubekink_law.c", "tubekink_tables.c"]


def test_fmpy_source_build_gives_the_same_fmu(native_fmu, native, tmp_path):
    """sources/ alone builds the FMU (fmpy's CMake project, all warnings on)."""
    from fmpy.build import build_platform_binary

    d = tmp_path / "src"
    with zipfile.ZipFile(native_fmu) as z:
        z.extractall(d)
    (d / "binaries" / "linux64" / "TubeKinkNative.so").unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build", all_warnings=True,
                          cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    built = Fmu((native[0], str(d)), "src").start({"partition": 2})
    ref = Fmu(native, "bin").start({"partition": 2})
    for phi in np.linspace(-1.57, 1.57, 101):
        assert built.outputs_at(phi) == ref.outputs_at(phi)
    built.close()
    ref.close()


# ---------------------------------------------------------------------------- same outputs as TubeKink.fmu
TUBES = {
    "paper": {},
    "other": dict(p=2.5e4, R0=0.05, L=0.8, phi_reg=5e-3),
    "short": dict(L=0.2),  # L/R0 = 6.7: just fits the kink (minimum-energy, wrinkled); straight ends earlier
}


@pytest.mark.parametrize("tube", sorted(TUBES))
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_outputs_equal_tubekink(native, python_fmu, partition, tube):
    params = {**TUBES[tube], "partition": partition}
    a, b = Fmu(native, "n").start(params), Fmu(python_fmu, "p").start(params)
    phis = sweep(partition, params.get("L", 1.38), params.get("R0", 0.03))
    got = np.array([a.outputs_at(float(x)) for x in phis])
    ref = np.array([b.outputs_at(float(x)) for x in phis])
    assert np.all(np.isfinite(got))
    diff = np.abs(got - ref)
    assert np.all(diff <= TOL * np.maximum(1.0, np.abs(ref))), (partition, tube, float(diff.max()))
    assert a.messages == b.messages == []
    a.close()
    b.close()


def test_outputs_in_initialization_mode_and_before(native, python_fmu):
    """Outputs can be read in any mode; the law is configured at the first read."""
    runs = []
    for unz in (native, python_fmu):
        f = Fmu(unz)
        before = f.s.getReal(VR_OUT)  # instantiated: defaults, phi = 0
        f.start({"partition": 1, "L": 2.0, "p": 1.0e4}, phi=0.9, init=False)
        during = f.s.getReal(VR_OUT)
        f.s.exitInitializationMode()
        runs.append((before, during, f.s.getReal(VR_OUT), f.messages))
        f.close()
    assert runs[0] == runs[1]


# ---------------------------------------------------------------------------- a process without libpython
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_c_host_without_libpython(native, python_fmu, host, partition):
    md, d = native
    phis = sweep(partition, n=101)
    params = [str(DEFAULTS[k]) for k in ("p", "R0", "L", "phi_reg")]
    cmd = [str(host), str(Path(d) / "binaries" / "linux64" / "TubeKinkNative.so"), md.guid,
           Path(d).as_uri(), "sweep", str(partition), *params, *map(repr, phis.tolist())]
    res = subprocess.run(cmd, capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stdout + res.stderr
    lines = res.stdout.splitlines()
    assert lines[-1] == "libpython: absent"
    rows = np.array([[float(v) for v in ln.split()[1:]] for ln in lines if ln.startswith("out ")])
    assert rows.shape == (phis.size, 13) and np.array_equal(rows[:, 0], phis)
    ref = Fmu(python_fmu).start({"partition": partition})
    expected = np.array([ref.outputs_at(float(x)) for x in phis])
    ref.close()
    assert np.all(np.abs(rows[:, 1:7] - expected) <= TOL * np.maximum(1.0, np.abs(expected)))
    inproc = Fmu(native).start({"partition": partition})
    for row in rows[::10]:
        inproc.outputs_at(row[0])
        assert inproc.s.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0]) == row[7:].tolist()
    inproc.close()
    assert "log 3 logStatusError phi = nan rad rejected: not a finite number" in res.stdout
    assert "bad doStep 2" in lines and "bad finite 1" in lines and "recovered doStep 0" in lines


def test_two_instances_and_simulate_fmu(native_fmu, tubekink_fmu):
    from fmpy import simulate_fmu

    t = np.linspace(0.0, 1.0, 501)
    signal = np.array(list(zip(t, 1.5 * np.sin(7.0 * t))), dtype=[("time", float), ("phi", float)])
    kw = dict(input=signal, output=["phi", *OUTPUTS], stop_time=1.0, output_interval=2e-3,
              start_values=dict(partition=2, p=1.0e4))
    a, b = simulate_fmu(str(native_fmu), **kw), simulate_fmu(str(tubekink_fmu), **kw)
    for n in ("phi", *OUTPUTS):
        np.testing.assert_allclose(a[n], b[n], rtol=TOL, atol=TOL, err_msg=n)
    bad = np.array([(0.0, 0.0), (0.5, 1.0), (0.5, 3.0), (1.0, 3.0)], dtype=[("time", float), ("phi", float)])
    kw.update(input=bad, start_values={})
    a, b = simulate_fmu(str(native_fmu), **kw), simulate_fmu(str(tubekink_fmu), **kw)
    assert a["time"][-1] == b["time"][-1] <= 0.51 and np.all(np.isfinite(a["M"]))  # stopped at the discard


# ---------------------------------------------------------------------------- error behaviour, as TubeKink.fmu
BAD_PHI = [math.nan, math.inf, -math.inf, math.nextafter(math.pi / 2, 4.0), -1.6, 10.0, 1e308, -2.0]


def _run(unzipped, script):
    """Run ``script`` (list of (op, *args)) on a fresh instance; the transcript:
    per op its status, result and log messages."""
    f = Fmu(unzipped)
    s = f.s
    states: dict = {}
    ops = {
        "start": lambda params=None, phi=None, init=True: f.start(params, phi, init) and None,
        "exit": s.exitInitializationMode,
        "set": lambda name, v: (s.setInteger if name == "partition" else s.setReal)(
            [VR.get(name, name)], [v]),
        "set_int": lambda vr, v: s.setInteger([vr], [v]),
        "get": lambda *names: s.getReal([VR.get(n, n) for n in names]),
        "get_int": lambda vr: s.getInteger([vr]),
        "out": lambda: s.getReal(VR_OUT),
        "step": lambda t=0.0, h=1e-3: s.doStep(t, h),
        "status": lambda: (s.getBooleanStatus(3), s.getRealStatus(2)),  # terminated, last successful time
        "reset": s.reset,
        "bool": lambda: (s.setBoolean([0, 3], [True, False]), s.getBoolean([1])),
        "string": lambda: (s.setString([2], ["a"]), s.getString([4, 5])),
        "save": lambda key: states.__setitem__(key, s.getFMUstate()),
        "restore": lambda key: s.setFMUstate(states[key]),
    }
    out = []
    for op, *args in script:
        status, result, msgs = f.call(ops[op], *args)
        # TubeKink.fmu appends the Python exception to this one message
        msgs = [(st, cat, m.split("(returned 0.0)")[0]) for st, cat, m in msgs]
        out.append((op, args, status, result, msgs))
    for st in states.values():
        s.freeFMUstate(st)
    f.close()
    return out


def _scenarios():
    sc = {}
    for bad in BAD_PHI:
        sc[f"phi {bad!r} in step mode"] = [("start",), ("set", "phi", 0.4), ("step",), ("out",), ("set", "phi", bad),
                                           ("get", "phi"), ("out",), ("step",), ("status",), ("step", 0.5),
                                           ("set", "phi", -0.8), ("step", 0.5), ("out",)]
    sc["phi beyond the straight domain"] = [("start", {"partition": 1}), ("set", "phi", 1.52), ("step",),
                                            ("set", "phi", 1.53), ("step",), ("set", "phi", 1.5), ("step",), ("out",)]
    sc["phi nan in initialization"] = [("start", None, math.nan), ("get", "phi"), ("step",), ("set", "phi", 0.3),
                                       ("step",)]
    sc["phi beyond the domain at initialization"] = [("start", {"partition": 1}, 1.55), ("get", "phi"), ("step",),
                                                     ("set", "phi", 1.0), ("step",), ("out",)]
    for name in ("p", "R0", "L", "phi_reg"):
        for bad in (0.0, -1.0, math.nan, math.inf, -math.inf, -0.0):
            good = 1.5 * DEFAULTS[name]
            sc[f"{name} = {bad!r}"] = [("start", None, None, False), ("set", name, bad), ("get", name), ("exit",),
                                       ("out",), ("step",), ("reset",), ("start", {name: good}),
                                       ("set", "phi", 0.6), ("step",), ("out",)]
    sc["bad then good parameter"] = [("start", None, None, False), ("set", "p", -5.0), ("set", "p", 5000.0),
                                     ("exit",), ("set", "phi", 0.6), ("step",), ("out",)]
    for partition in (0, 2):
        sc[f"tube too short, partition {partition}"] = [
            ("start", {"partition": partition, "L": 0.1}), ("out",), ("step",), ("set", "phi", 0.2), ("step",),
            ("reset",), ("start", {"partition": partition, "L": 0.2}), ("set", "phi", 1.5), ("step",), ("out",)]
    sc["short tube shrinks the straight domain"] = [("start", {"partition": 1, "L": 0.1}), ("set", "phi", 0.8),
                                                    ("step",), ("out",), ("set", "phi", 0.9), ("step",)]
    sc["straight tube too short for phi_reg"] = [("start", {"partition": 1, "L": 1e-4}), ("step",), ("out",)]
    sc["straight tube of L/R0 = 0"] = [("start", {"partition": 1, "L": 5e-324, "R0": 10.0}), ("step",)]
    for bad in (3, -1, 99, 2 ** 31 - 1, -2 ** 31):
        sc[f"partition = {bad}"] = [("start", None, None, False), ("set", "partition", bad), ("get_int", 10),
                                    ("exit",), ("step",), ("set", "phi", 0.1), ("step",)]
    sc["phi_reg beyond the domain"] = [("start", {"phi_reg": 1.6}), ("step",), ("out",)]
    sc["fixed parameters in step mode"] = [("start",), ("set", "p", 1.0e4), ("set", "partition", 2),
                                           ("set", "phi_reg", math.nan), ("get", "p"), ("get_int", 10),
                                           ("set", "phi", 0.5), ("step",), ("out",)]
    sc["host misuse"] = [("start",), ("set", 99, 1.0), ("set", "M", 1.0), ("set", "dM_dphi", math.nan),
                         ("set", 10, 2.0), ("get", 99), ("get", "phi", 10, "M"), ("get_int", 5), ("set_int", 3, 7),
                         ("bool",), ("string",), ("set", "phi", 0.2), ("step",), ("out",)]
    sc["doStep before initialization, bad steps"] = [("start", None, None, False), ("step",), ("exit",),
                                                     ("step", 0.0, -1.0), ("step", 0.0, math.nan), ("status",),
                                                     ("set", "phi", 0.1), ("step",)]
    sc["outputs configure the law before initialization"] = [
        ("set", "L", 0.1), ("out",), ("start", None, None, False), ("out",), ("exit",), ("step",),
        ("set", "L", 0.2), ("reset",), ("set", "partition", 1), ("out",), ("set", "phi", 1.55),
        ("set", "phi", 1.5), ("set", "R0", 0.05), ("set", "phi", 1.55), ("out",), ("exit",), ("out",)]
    sc["states keep pending rejections"] = [
        ("start",), ("set", "phi", 0.4), ("save", "good"), ("set", "phi", math.nan), ("save", "bad"), ("step",),
        ("restore", "good"), ("step",), ("out",), ("restore", "bad"), ("step",), ("get", "phi"),
        ("reset",), ("start", {"L": 0.1, "partition": 2}), ("save", "short"), ("reset",), ("start",),
        ("set", "phi", 1.2), ("out",), ("restore", "short"), ("out",), ("step",), ("restore", "good"),
        ("step",), ("out",)]
    return sc


SCENARIOS = _scenarios()


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_error_behaviour_equals_tubekink(native, python_fmu, name):
    got, ref = _run(native, SCENARIOS[name]), _run(python_fmu, SCENARIOS[name])
    for g, r in zip(got, ref):
        assert g == r, f"{name}: {g} != {r}"
    assert any(m for *_, m in got) or name.startswith("phi beyond"), "the scenario should log something"
    for op, args, status, result, msgs in got:  # never NaN, one message per rejected value
        if op == "out":
            assert all(math.isfinite(v) for v in result)
        assert len(msgs) <= 3


def test_messages_name_the_variable_and_the_value(native):
    f = Fmu(native).start()
    for value in (math.nan, 2.0, -3.25e-7 - 1.6, 1e16 + 2.0, -1234567.890625):
        f.s.setReal([VR["phi"]], [value])
        (status, category, msg), = f.messages
        assert (status, category) == (FMI2_ERROR, "logStatusError")
        assert msg.startswith(f"phi = {value!r} rad rejected: "), msg
        f.messages.clear()
    f.close()


def test_logging_off_and_categories(native):
    f = Fmu(native, logging=False).start()
    f.s.setReal([VR["phi"]], [math.nan])
    assert f.messages == []
    f.s.setDebugLogging(True, ["logStatusWarning"])
    f.s.setReal([VR["phi"]], [math.nan])
    assert f.messages == []
    f.s.setDebugLogging(True, ["logStatusError"])
    f.s.setReal([VR["p"]], [-1.0])  # fixed in step mode: logged
    assert [m[0] for m in f.messages] == [FMI2_ERROR]
    f.messages.clear()
    f.s.setDebugLogging(True, ["logAll"])
    f.s.setReal([VR["phi"]], [math.inf])
    assert [m[1] for m in f.messages] == ["logStatusError"]
    f.close()


# ---------------------------------------------------------------------------- directional derivatives
def _fd(unzipped, params, phi, known, h):
    """Central difference of the outputs in ``known`` (phi or a parameter)."""
    vals = []
    for sign in (1.0, -1.0):
        p = dict(params)
        x = phi
        if known == "phi":
            x = phi + sign * h
        else:
            p[known] = p.get(known, DEFAULTS[known]) + sign * h
        f = Fmu(unzipped).start(p)
        vals.append(np.array(f.outputs_at(x)))
        f.close()
    return (vals[0] - vals[1]) / (2.0 * h)


@pytest.mark.parametrize("partition", [0, 1, 2])
def test_directional_derivative_wrt_phi(native, tables, partition):
    f = Fmu(native).start({"partition": partition})
    table = tables[("minimum-energy", "straight", "wrinkled")[partition]]
    slope = table.moment.derivative()
    mw = 6900.0 * math.pi * 0.03 ** 3 / 2.0
    breaks = np.concatenate([table.moment.breaks, [1e-3]])
    phis = [x for x in np.linspace(-1.5, 1.5, 61) if np.min(np.abs(np.abs(x) - breaks)) > 1e-4 and x != 0.0]
    phis += [5e-4, -2e-4]  # on the ramp
    h = 1e-7
    for phi in phis:
        out = f.outputs_at(phi)
        dd = np.array(f.s.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0]))
        assert dd[0] == out[5]  # dM/dphi is the dM_dphi output
        if abs(phi) >= 1e-3:  # the exact derivative of the table's M*
            assert dd[0] == pytest.approx(mw * slope(np.array([abs(phi)]))[0], rel=1e-14)
        fd = (np.array(f.outputs_at(phi + h)) - np.array(f.outputs_at(phi - h))) / (2 * h)
        scale = np.maximum(np.abs(dd), 1e-3 * np.max(np.abs(dd)))
        assert np.all(np.abs(dd - fd) <= 2e-6 * scale + 1e-9), (phi, dd, fd)
        f.outputs_at(phi)
        assert f.s.getDirectionalDerivative(VR_OUT, [VR["phi"]], [2.5]) == pytest.approx(2.5 * dd, rel=1e-15)
    f.close()


@pytest.mark.parametrize("known", ["p", "R0", "L", "phi_reg"])
def test_directional_derivative_wrt_parameters(native, known):
    params = dict(p=1.0e4, R0=0.04, L=1.1, partition=0, phi_reg=2e-3)
    for phi in (-1.3, 0.7, 1.5, 1.5e-3):  # 1.5e-3: on the ramp
        f = Fmu(native).start(params)
        f.outputs_at(phi)
        dd = np.array(f.s.getDirectionalDerivative(VR_OUT, [VR[known]], [1.0]))
        both = f.s.getDirectionalDerivative(VR_OUT, [VR["phi"], VR[known]], [0.5, 2.0])
        dphi = f.s.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])
        f.close()
        assert np.allclose(both, 0.5 * np.array(dphi) + 2.0 * dd, rtol=1e-14, atol=0.0)
        fd = _fd(native, params, phi, known, 1e-6 * params[known])
        scale = np.maximum(np.abs(dd), 1e-6 * np.max(np.abs(dd)))
        assert np.all(np.abs(dd - fd) <= 1e-5 * scale + 1e-12), (known, phi, dd, fd)


def test_directional_derivative_misuse(native):
    f = Fmu(native).start()
    f.s.setReal([VR["phi"]], [0.3])
    status, _, msgs = f.call(f.s.getDirectionalDerivative, [VR["phi"]], [VR["phi"]], [1.0])
    assert status == FMI2_ERROR and "valueReference 0 is not an output" in msgs[0][2]
    status, _, msgs = f.call(f.s.getDirectionalDerivative, VR_OUT, [VR["partition"]], [1.0])
    assert status == FMI2_ERROR and "valueReference 10" in msgs[0][2]
    # in initialization mode (InitialUnknowns w.r.t. phi and the parameters)
    g = Fmu(native).start({"L": 2.0}, phi=0.5, init=False)
    dd = g.s.getDirectionalDerivative(VR_OUT, [VR["L"]], [1.0])
    assert dd[0] == 0.0 and dd[2] == pytest.approx(0.5 * (1 - math.cos(0.5)), rel=1e-15)
    g.close()
    f.close()


# ---------------------------------------------------------------------------- FMU state
def test_fmu_state_round_trip_and_serialization(native):
    a = Fmu(native).start({"partition": 2})
    s = a.s
    at_03 = a.outputs_at(0.3)
    state = s.getFMUstate()
    assert a.outputs_at(1.2) != at_03
    s.setFMUstate(state)
    assert s.getReal([VR["phi"]]) == [0.3] and s.getReal(VR_OUT) == at_03
    blob = s.serializeFMUstate(state)
    s.freeFMUstate(state)
    b = Fmu(native, "other").start()
    restored = b.s.deSerializeFMUstate(blob)
    b.s.setFMUstate(restored)
    b.s.freeFMUstate(restored)
    assert b.s.getReal(VR_OUT) == at_03 and b.s.getInteger([VR["partition"]]) == [2]
    b.s.doStep(0.0, 1e-3)
    for bad in (b"", blob[:-1], b"x" * len(blob), blob[:8] + b"\xff" * (len(blob) - 8)):
        status, _, msgs = b.call(b.s.deSerializeFMUstate, bad)
        assert status == FMI2_ERROR and "not a TubeKinkNative state" in msgs[0][2]
    assert b.s.getReal(VR_OUT) == at_03  # unchanged
    a.close()
    b.close()


# ---------------------------------------------------------------------------- details of the C
def test_numbers_in_messages_are_python_reprs(native):
    """The C formats numbers as Python's repr (shortest round trip), over the whole range."""
    rng = np.random.default_rng(7)
    f = Fmu(native).start(init=False)
    small = np.concatenate([rng.choice([-1.0, 1.0], 300) * 10.0 ** rng.uniform(-323.5, 0.19, 300),
                            [5e-324, -2.2250738585072014e-308, 1e-4, 1e-5, 0.1 + 0.2, -0.0, 1.0, 1.5]])
    for x in small.tolist():
        f.s.setReal([VR["phi"]], [x])
        f.s.setReal([VR["phi"]], [math.nan])
        (_, _, msg), = f.messages
        f.messages.clear()
        assert msg.endswith(f"(phi stays {x!r})"), (x, msg)
    large = np.concatenate([10.0 ** rng.uniform(-300, 308, 300), [1e16, 1e15, 123456789012345678.0, 6900.0,
                                                                   2.0 ** 53, 1.7976931348623157e308]])
    for x in large.tolist():
        bad = -x * rng.uniform(0.5, 2.0)
        f.s.setReal([VR["p"]], [x])
        f.s.setReal([VR["p"]], [bad])
        (_, _, msg), = f.messages
        f.messages.clear()
        assert msg == f"p = {bad!r} Pa rejected: it must be a finite number > 0 (p stays {x!r})", msg
    f.close()


def test_straight_domain_end_equals_tubefolds(native, tables):
    """The straight partition's domain, computed in C, is tubefold's to the last bit."""
    from tubefold.kink.geometry import straight_domain_end

    table_max = min(tables["straight"].meta["phi_max"], math.pi / 2)
    f = Fmu(native)
    for lam in [0.01, 1.0, 3.9, 4.0, 4.000000001, 5.0, 2 * math.pi, 46.0, 123.4, 9999.0, 1e4, 2e4, 1e6]:
        f.s.reset()
        f.start({"partition": 1, "R0": 0.03, "L": lam * 0.03, "phi_reg": 1e-3}, init=False)
        f.s.getReal([VR["M"]])  # configures the law
        f.s.setReal([VR["phi"]], [math.pi / 2])
        limit = min(table_max, straight_domain_end(0.03 * lam / 0.03))
        (_, _, msg), = f.messages
        f.messages.clear()
        assert f"|phi| exceeds {limit!r} rad" in msg, (lam, limit, msg)
    f.close()


def test_libcosim_runs_the_native_fmu(native_fmu, native):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(1_000_000)
    i = ex.add_local_slave(CosimLocalSlave(fmu_path=str(native_fmu.resolve()), instance_name="a"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(i)}
    assert vr == VR
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    ex.integer_initial_value(i, vr["partition"], 1)
    ref = Fmu(native).start({"partition": 1})
    for phi in np.linspace(-1.5, 1.5, 61):
        man.slave_real_values(i, [vr["phi"]], [float(phi)])
        assert ex.step(1)
        assert obs.last_real_values(i, VR_OUT) == ref.outputs_at(float(phi))
    ref.close()


def test_instantiate_checks_guid_and_type(native):
    import ctypes

    from fmpy.fmi2 import FMU2Slave

    md, d = native
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="TubeKinkNative", instanceName="g")
    inst = s.dll.fmi2Instantiate
    inst.restype = ctypes.c_void_p
    inst.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p,
                     ctypes.c_int, ctypes.c_int]
    guid = md.guid.encode()
    assert inst(b"me", 0, guid, b"", None, 0, 0) is None  # fmi2ModelExchange: not offered
    assert inst(b"cs", 1, b"{not-this-one}", b"", None, 0, 0) is None
    c = inst(b"cs", 1, guid, b"", None, 0, 0)
    assert c is not None
    s.dll.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    s.dll.fmi2FreeInstance(c)
