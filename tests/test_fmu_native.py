"""TubeKinkNative.fmu: the build, the co-simulation interface, derivatives, FMU states.

Built once per session (``native_fmu`` in conftest.py, as ``tubefold build-fmu
TubeKinkNative``).  Checked here: fmpy validate; contents (linux64 and win64 binaries,
sources/ with buildDescription.xml); the modelDescription written from
the model's variable table with both interfaces and a content GUID; config.h and
model_variables.c generated from the same table; glibc symbol versions; co-simulation
outputs against the library's joint law (tubefold.joint.JointLaw) through fmpy, a plain
C host and libcosimpy; bad parameters raising in fmpy.simulate_fmu with the reason;
directional derivatives against finite differences; FMU states.  Model exchange:
test_fmu_native_me.py; the state machine, Wine and the checkers: test_fmu_native_hosts.py.
"""
from __future__ import annotations

import math
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from support import (FMU, NATIVE_OUTPUTS, NATIVE_VR, compile_native_host, native_guid, native_joint_law,
                     native_outputs, run_native_host)

ROOT = Path(__file__).resolve().parents[1]

VR = NATIVE_VR
VR_OUT = [VR[n] for n in NATIVE_OUTPUTS]
#: gauge pressures [Pa]: the default, others, a slack tube (0, negative), the largest
PRESSURES = (6900.0, 2.5e4, 1.0, 0.0, -300.0, 1.0e12)
TUBES = {
    "paper": {},
    "other": dict(p=2.5e4, R0=0.05, L=0.8, phi_reg=5e-3),
    "short": dict(L=0.2),  # L/R0 = 6.7: just fits the kink (minimum-energy, wrinkled); straight ends earlier
}


class Slave:
    """A co-simulation instance through fmpy's FMU2Slave; ``messages`` collects
    (status, category, text); ``call`` returns (status, result, messages)."""

    def __init__(self, unzipped: Path, name: str = "x", logging: bool = False):
        self.messages: list = []
        self.s = FMU(unzipped).slave(name, messages=self.messages, logging=logging, categories=True)

    def call(self, fn, *args):
        from fmpy.fmi1 import FMICallException

        try:
            result, status = fn(*args), 0
        except FMICallException as exc:
            result, status = None, exc.status
        msgs = self.messages[:]
        self.messages.clear()
        return status, result, msgs

    def start(self, params=None, phi=None):
        s = self.s
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for k, v in (params or {}).items():
            (s.setInteger if k == "partition" else s.setReal)([VR[k]], [v])
        if phi is not None:
            s.setReal([VR["phi"]], [phi])
        s.exitInitializationMode()
        self.t = 0.0
        return self

    def outputs_at(self, phi):
        self.s.setReal([VR["phi"]], [phi])
        self.s.doStep(self.t, 1e-3)
        self.t += 1e-3
        return self.s.getReal(VR_OUT)

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


law_outputs = native_outputs


def sweep(law, n=1201):
    end = law.phi_max
    special = [0.0, 5e-4, law.phi_reg, 2e-3, 0.5, 1.0, 1.0 + 1e-12, 1.2052621624180369, 1.3, end]
    special = [x for x in special if x <= end]
    return np.concatenate([special, -np.array(special), np.linspace(-end, end, n)])


# ---------------------------------------------------------------------------- the build
def test_fmpy_validate_is_clean(native_fmu):
    from fmpy.validation import validate_fmu

    assert native_fmu.name == "TubeKinkNative.fmu"
    assert validate_fmu(str(native_fmu)) == []


def test_contents_binaries_and_sources(native_fmu):
    from fmpy.model_description import read_build_description

    from tubefold.fmu_src.models.TubeKink import SPEC
    from tubefold.fmu_src.native.build import LAYER_HEADERS, layer_sources, platform

    C_SOURCES = layer_sources(2) + SPEC.c_files + ("token.c",)
    HEADERS = LAYER_HEADERS + SPEC.headers
    with zipfile.ZipFile(native_fmu) as z:
        names = set(z.namelist())
    sources = {f"sources/{n}" for n in C_SOURCES + HEADERS} | {"sources/buildDescription.xml"}
    assert {"modelDescription.xml", "binaries/linux64/TubeKinkNative.so"} | sources <= names
    assert ("binaries/win64/TubeKinkNative.dll" in names) == (platform("x86_64-windows").cc() is not None)
    assert "documentation/licenses/LICENSE.txt" in names
    assert not any(n.startswith("resources/") or n.endswith(".py") for n in names)
    assert not any(Path(n).name.startswith("fmi2") and n.endswith(".h") for n in names)  # the importer brings them
    (bc,) = read_build_description(str(native_fmu), validate=True)
    assert bc.modelIdentifier == "TubeKinkNative"
    assert sorted(bc.sourceFileSets[0].sourceFiles) == sorted(C_SOURCES)


def test_model_description_has_both_interfaces_from_the_table(native_dir):
    from tubefold.fmu_src.model_description import model_description
    from tubefold.fmu_src.models.TubeKink import SPEC
    from tubefold.fmu_src.models.TubeKink.variables import VARIABLES

    md = ET.parse(native_dir / "modelDescription.xml").getroot()
    me, cs = md.find("ModelExchange"), md.find("CoSimulation")
    assert me.get("modelIdentifier") == cs.get("modelIdentifier") == "TubeKinkNative"
    assert md.get("numberOfEventIndicators") == "6"
    assert me.get("completedIntegratorStepNotNeeded") == "false"
    assert me.get("providesDirectionalDerivative") == cs.get("providesDirectionalDerivative") == "true"
    assert cs.get("canHandleVariableCommunicationStepSize") == "true" and me.get("needsExecutionTool") == "false"
    assert md.get("generationDateAndTime") is None
    svs = md.find("ModelVariables")
    assert [(sv.get("name"), int(sv.get("valueReference"))) for sv in svs] == [
        (v.name, v.value_reference) for v in VARIABLES]
    ref = ET.fromstring(model_description(SPEC, "TubeKinkNative", guid=md.get("guid")))
    for tag in ("UnitDefinitions", "ModelVariables", "ModelStructure", "DefaultExperiment"):
        assert ET.tostring(md.find(tag)) == ET.tostring(ref.find(tag)), tag
    for v, sv in zip(VARIABLES, svs):  # the declared bounds are the table's
        t = sv[0]
        assert (t.get("min"), t.get("max")) == (None if v.min is None else repr(v.min) if v.type == "Real"
                                                else str(v.min),
                                                None if v.max is None else repr(v.max) if v.type == "Real"
                                                else str(v.max)), v.name


def test_guid_names_the_content(native_fmu, native_dir, tmp_path):
    """Two builds of the same sources, in other folders: the same GUID, the same bytes
    (the win64 DLL included: no PE time stamp, a fixed image base)."""
    from tubefold.fmu_src.build import build_fmu

    again = build_fmu(tmp_path / "again", "TubeKink")
    with zipfile.ZipFile(again) as z:
        xml = z.read("modelDescription.xml")
    assert xml == (native_dir / "modelDescription.xml").read_bytes()
    assert again.read_bytes() == native_fmu.read_bytes()
    assert re.fullmatch(r"\{[0-9a-f-]{36}\}", native_guid(native_dir))
    with zipfile.ZipFile(native_fmu) as z:
        assert native_guid(native_dir).encode() in z.read("sources/token.c")


def test_config_h_and_variable_table_are_generated_from_the_table():
    from tubefold.fmu_src.native.generate import config_header, stale_config, variables_source
    from tubefold.fmu_src.registry import MODELS

    for spec in MODELS.values():
        assert stale_config(spec) == [], spec.name
        assert (spec.directory / "config.h").read_text(encoding="utf-8") == config_header(spec)
        assert (spec.directory / "model_variables.c").read_text(encoding="utf-8") == variables_source(spec)


def test_linux_binary_needs_glibc_2_17_at_most_and_no_python(native_dir):
    so = native_dir / "binaries" / "linux64" / "TubeKinkNative.so"
    if shutil.which("objdump") is None:
        pytest.skip("objdump (binutils) not installed")
    dyn = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True, check=True).stdout
    versions = sorted({tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_([0-9.]+)", dyn)})
    assert versions and max(versions) <= (2, 17), versions
    needed = subprocess.run(["objdump", "-p", str(so)], capture_output=True, text=True, check=True).stdout
    libs = re.findall(r"NEEDED\s+(\S+)", needed)
    assert "libm.so.6" in libs and not any("python" in n for n in libs), libs
    exported = {line.split()[-1] for line in dyn.splitlines() if " .text" in line}
    assert "fmi2DoStep" in exported and "fmi2NewDiscreteStates" in exported
    assert not [s for s in exported if s.startswith(("tk_", "model_"))]


def test_sources_compile_warning_free_and_pedantic(native_dir, tmp_path):
    from tubefold.fmu_src.native.build import fmi_include_dir

    src = native_dir / "sources"
    for opt in ("-O0", "-O3"):
        cmd = ["gcc", opt, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
               "-Werror", "-fPIC", "-shared", f"-I{src}", f"-I{fmi_include_dir()}",
               *map(str, sorted(src.glob("*.c"))), "-o", str(tmp_path / f"t{opt}.so"), "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        assert res.returncode == 0 and not res.stderr, res.stderr


# ---------------------------------------------------------------------------- co-simulation outputs
@pytest.mark.parametrize("tube", sorted(TUBES))
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_cs_outputs_equal_the_joint_law(native_dir, partition, tube):
    """Every output, at every angle of a sweep (the break points and their neighbours
    included) and every gauge pressure, is JointLaw.from_tube's bit for bit."""
    params = {**TUBES[tube], "partition": partition}
    law = native_joint_law(partition, **{k: v for k, v in TUBES[tube].items() if k != "p"})
    f = Slave(native_dir).start(params)
    t = 0.0
    for p in (TUBES[tube].get("p", 6900.0),) + PRESSURES:
        f.s.setReal([VR["p"]], [p])
        for x in sweep(law, n=301):
            f.s.setReal([VR["phi"]], [float(x)])
            f.s.doStep(t, 1e-3)
            t += 1e-3
            assert f.s.getReal(VR_OUT) == law_outputs(law, x, p), (partition, tube, p, x)
    assert f.messages == []
    f.close()


@pytest.mark.parametrize("partition", [0, 1, 2])
def test_c_host_sweep_no_python_in_the_process(native_dir, tmp_path, partition):
    law = native_joint_law(partition)
    phis = sweep(law, n=101)
    exe = compile_native_host(tmp_path)
    lib = native_dir / "binaries" / "linux64" / "TubeKinkNative.so"
    lines = run_native_host([exe, lib, native_guid(native_dir)], "sweep", partition, 6900.0, 0.03, 1.38, 1e-3,
                            *map(repr, phis.tolist()), env={"PATH": "/usr/bin:/bin"})
    assert lines[-1] == "libpython: absent"
    rows = np.array([[float(v) for v in ln.split()[1:]] for ln in lines if ln.startswith("out ")])
    n = len(NATIVE_OUTPUTS)
    assert rows.shape == (phis.size, 2 + 2 * n) and np.all(rows[:, 0] == 0) and np.array_equal(rows[:, 1], phis)
    expected = np.array([law_outputs(law, x) for x in phis])
    np.testing.assert_array_equal(rows[:, 2:2 + n], expected)  # %.17g reads back exactly
    np.testing.assert_array_equal(rows[:, 2 + n], rows[:, 7])  # dM/dphi = the dM_dphi output
    off = phis != 0.0  # at 0 the derivatives of the even outputs (delta, Q, Q*, V) are 0 (README)
    np.testing.assert_array_equal(rows[off, 2 + n + 6], rows[off, 9])  # dV/dphi = the dV_dphi output
    assert np.all(rows[~off, 2 + n + 6] == 0.0)


def test_simulate_fmu_cs_follows_the_law(native_fmu):
    from fmpy import simulate_fmu

    t = np.linspace(0.0, 1.0, 501)
    signal = np.array(list(zip(t, 1.5 * np.sin(7.0 * t))), dtype=[("time", float), ("phi", float)])
    res = simulate_fmu(str(native_fmu), fmi_type="CoSimulation", input=signal, output=["phi", *NATIVE_OUTPUTS],
                       stop_time=1.0, output_interval=2e-3, start_values=dict(partition=2, p=1.0e4))
    law = native_joint_law(2, p=1.0e4)
    ref = np.array([law_outputs(law, x) for x in res["phi"]])
    for k, name in enumerate(NATIVE_OUTPUTS):
        np.testing.assert_array_equal(res[name], ref[:, k], err_msg=name)


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
@pytest.mark.parametrize("bad, reason", [
    ({"L": 0.1}, "L = 0.1 m rejected: the tube is too short for the kink of the minimum-energy partition"),
    ({"R0": 0.0}, "R0 = 0.0 m rejected: outside its range [1e-09, 1000.0] m"),
    ({"partition": 7}, "partition = 7 rejected: outside its range [0, 2]"),
    ({"phi_reg": 0.0}, "phi_reg = 0.0 rad rejected: outside its range"),
    ({"partition": 1, "phi_reg": 1.55}, "phi_reg = 1.55 rad rejected: it must be below the end of the domain"),
])
def test_simulate_fmu_raises_for_bad_parameters_with_the_reason(native_fmu, fmi_type, bad, reason):
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    messages = []

    def logger(env, instance, status, category, message):
        messages.append(message.decode())

    with pytest.raises(FMICallException, match="failed with status 3"):
        simulate_fmu(str(native_fmu), fmi_type=fmi_type, start_values=bad, logger=logger)
    assert any(reason in m for m in messages), messages


def test_simulate_fmu_cs_stops_where_phi_leaves_the_domain(native_fmu):
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    bad = np.array([(0.0, 0.0), (0.5, 1.0), (0.5, 3.0), (1.0, 3.0)], dtype=[("time", float), ("phi", float)])
    messages = []
    with pytest.raises(FMICallException, match="failed with status 2"):  # the outputs there, or the step
        simulate_fmu(str(native_fmu), fmi_type="CoSimulation", input=bad, output=["M"], stop_time=1.0,
                     logger=lambda *a: messages.append(a[-1].decode()))
    assert any("phi = 3.0 rad is outside the domain |phi| <= 1.5707963267948966 rad" in m for m in messages)


# ---------------------------------------------------------------------------- messages
def test_messages_reach_the_logger_without_logging_and_obey_categories(native_dir):
    f = Slave(native_dir, logging=False)
    f.s.setupExperiment(startTime=0.0)
    f.s.enterInitializationMode()
    status, _, msgs = f.call(f.s.setReal, [VR["R0"]], [-2.5])
    assert status == 3 and msgs == [(3, "logStatusError", "fmi2SetReal: R0 = -2.5 m rejected: outside its range "
                                     "[1e-09, 1000.0] m (R0 unchanged)")]
    f.s.setDebugLogging(False, ["logStatusDiscard"])
    status, _, msgs = f.call(f.s.setReal, [VR["R0"]], [math.nan])
    assert status == 3 and msgs == []
    f.s.setDebugLogging(False, [])  # no filter: errors reach the logger again
    status, _, msgs = f.call(f.s.setDebugLogging, True, ["logNothing"])
    assert status == 3 and "unknown log category" in msgs[0][2]
    f.s.freeInstance()


def test_numbers_in_messages_are_python_reprs(native_dir):
    """The C formats numbers as Python's repr (shortest round trip), over the whole range."""
    rng = np.random.default_rng(7)
    f = Slave(native_dir)
    f.s.setupExperiment(startTime=0.0)
    f.s.enterInitializationMode()
    values = np.concatenate([rng.choice([-1.0, 1.0], 300) * 10.0 ** rng.uniform(-323.5, 308.2, 300),
                             [5e-324, -2.2250738585072014e-308, 1e-4, 1e-5, 0.1 + 0.2, -0.0, 1e16, 1e15,
                              123456789012345678.0, 2.0 ** 53, 1.7976931348623157e308]])
    for x in values.tolist():
        if 1e-9 <= x <= 1e3:
            continue
        status, _, msgs = f.call(f.s.setReal, [VR["R0"]], [x])
        assert status == 3 and msgs[0][2] == (f"fmi2SetReal: R0 = {x!r} m rejected: outside its range "
                                              "[1e-09, 1000.0] m (R0 unchanged)"), msgs
        f.s.reset()  # out of FMI 2.0's error state
        f.s.setupExperiment(startTime=0.0)
        f.s.enterInitializationMode()
    f.s.freeInstance()


def test_straight_domain_end_equals_tubefolds(native_dir):
    """The straight partition's domain, computed in C, is tubefold's to the last bit."""
    from tubefold.fmu_src.models.TubeKink.tables import STRAIGHT_TABLE_SLENDERNESS
    from tubefold.kink.geometry import straight_domain_end

    table_end = straight_domain_end(STRAIGHT_TABLE_SLENDERNESS)
    for lam in [0.5, 1.0, 3.9, 4.0, 4.000000001, 5.0, 2 * math.pi, 46.0, 123.4, 9999.0, 1e4, 2e4, 1e6]:
        f = Slave(native_dir).start({"partition": 1, "R0": 0.03, "L": lam * 0.03})
        limit = min(table_end, straight_domain_end(0.03 * lam / 0.03), math.pi / 2)
        f.s.setReal([VR["phi"]], [1.5707963267948966])
        status, _, msgs = f.call(f.s.doStep, 0.0, 1e-3)
        if limit < math.pi / 2:
            assert status == 2 and f"|phi| <= {limit!r} rad" in msgs[0][2], (lam, limit, msgs)
        f.s.freeInstance()


# ---------------------------------------------------------------------------- directional derivatives
def _fd(native_dir, params, phi, known, h):
    def outputs(p, x):
        f = Slave(native_dir).start(p)
        out = f.outputs_at(x)
        f.close()
        return np.array(out)

    if known == "phi":
        return (outputs(params, phi + h) - outputs(params, phi - h)) / (2 * h)
    up, down = dict(params), dict(params)
    up[known] = params[known] * (1 + h)
    down[known] = params[known] * (1 - h)
    return (outputs(up, phi) - outputs(down, phi)) / (2 * h * params[known])


@pytest.mark.parametrize("partition", [0, 1, 2])
def test_directional_derivative_wrt_phi(native_dir, partition):
    f = Slave(native_dir).start({"partition": partition})
    for phi in (-1.4, -0.7, 0.0005, 0.3, 0.95, 1.1, 1.3):
        f.outputs_at(phi)
        d = np.array(f.s.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0]))
        assert d[0] == f.s.getReal([VR["dM_dphi"]])[0]  # the law's own stiffness
        fd = _fd(native_dir, {"partition": partition}, phi, "phi", 1e-6)
        np.testing.assert_allclose(d, fd, rtol=2e-6, atol=1e-6 * np.abs(fd).max(), err_msg=str(phi))
    f.close()


@pytest.mark.parametrize("known", ["p", "R0", "L", "phi_reg"])
def test_directional_derivative_wrt_parameters(native_dir, known):
    params = {"p": 6900.0, "R0": 0.03, "L": 1.38, "phi_reg": 1e-3, "partition": 0}
    for phi in (0.0004, 0.6, 1.3):
        f = Slave(native_dir).start(params)
        f.outputs_at(phi)
        d = np.array(f.s.getDirectionalDerivative(VR_OUT, [VR[known]], [1.0]))
        f.close()
        fd = _fd(native_dir, params, phi, known, 1e-6)
        np.testing.assert_allclose(d, fd, rtol=1e-5, atol=1e-7 * max(1.0, np.abs(fd).max()), err_msg=str(phi))


def test_directional_derivative_misuse(native_dir):
    f = Slave(native_dir).start()
    status, _, msgs = f.call(f.s.getDirectionalDerivative, [VR["p"]], [VR["phi"]], [1.0])
    assert status == 3 and "valueReference 7 is not an output" in msgs[0][2]
    status, _, msgs = f.call(f.s.getDirectionalDerivative, [VR["M"]], [VR["partition"]], [1.0])
    assert status == 3 and "valueReference 10 is neither an input nor a Real parameter" in msgs[0][2]
    f.s.freeInstance()  # in FMI 2.0's error state: no fmi2Terminate


# ---------------------------------------------------------------------------- FMU states
def test_fmu_state_round_trip_and_serialization(native_dir):
    a = Slave(native_dir).start({"partition": 2})
    s = a.s
    at_03 = a.outputs_at(0.3)
    state = s.getFMUstate()
    assert a.outputs_at(1.2) != at_03
    assert s.getRealStatus(2) == pytest.approx(2e-3)  # fmi2LastSuccessfulTime
    s.setFMUstate(state)
    assert s.getReal([VR["phi"]]) == [0.3] and s.getReal(VR_OUT) == at_03
    assert s.getRealStatus(2) == pytest.approx(1e-3)
    blob = s.serializeFMUstate(state)
    s.freeFMUstate(state)
    b = Slave(native_dir, "other").start()
    restored = b.s.deSerializeFMUstate(blob)
    b.s.setFMUstate(restored)
    b.s.freeFMUstate(restored)
    assert b.s.getReal(VR_OUT) == at_03 and b.s.getInteger([VR["partition"]]) == [2]
    b.s.doStep(1e-3, 1e-3)
    for bad in (b"", blob[:-1], b"x" * len(blob), blob[:8] + b"\xff" * (len(blob) - 8)):
        status, _, msgs = b.call(lambda x: b.s.setFMUstate(b.s.deSerializeFMUstate(x)), bad)
        assert status == 3 and "not an FMU state" in msgs[0][2], msgs
    assert b.s.getReal(VR_OUT) == at_03  # unchanged
    a.close()
    b.s.freeInstance()  # in FMI 2.0's error state: no fmi2Terminate


#: fields of the FMI 2.0 layer's state header: (offset, struct format)
_HEADER = {"type": (8, "<i"), "state": (12, "<i"), "step_discarded": (16, "<i"), "time": (24, "<d"),
           "last_successful_time": (40, "<d")}


@pytest.mark.parametrize("field, value", [("state", 0), ("state", 0x40 << 2), ("state", 1 << 2), ("state", 3),
                                          ("type", 0), ("step_discarded", 2), ("time", math.nan),
                                          ("last_successful_time", math.inf)])
def test_fmu_state_with_a_bad_header_is_refused(native_dir, field, value):
    """fmi2SetFMUstate refuses a state of the other interface, with a mode that is none
    or several or the other interface's (Event Mode in co-simulation), times not finite
    or flags not 0 or 1; the instance keeps its values."""
    import struct

    f = Slave(native_dir).start({"partition": 2})
    at = f.outputs_at(0.4)
    blob = bytearray(f.s.serializeFMUstate(f.s.getFMUstate()))
    struct.pack_into(_HEADER[field][1], blob, _HEADER[field][0], value)
    state = f.s.deSerializeFMUstate(bytes(blob))  # only the size and the tag are checked here
    status, _, msgs = f.call(f.s.setFMUstate, state)
    assert status == 3 and "not an FMU state of this TubeKinkNative co-simulation instance" in msgs[0][2], msgs
    assert f.s.getReal(VR_OUT) == at
    f.s.freeInstance()


def test_error_state_after_fmi2_error(native_dir):
    """After an fmi2Error the instance is in FMI 2.0's error state: fmi2DoStep and the
    setters are refused, the getters, fmi2SetFMUstate and fmi2Reset are not."""
    f = Slave(native_dir).start()
    at = f.outputs_at(0.2)
    state = f.s.getFMUstate()
    status, _, msgs = f.call(f.s.setReal, [VR["R0"]], [0.04])  # a fixed parameter after initialization
    assert status == 3 and "fixed parameter" in msgs[0][2]
    for call, args in ((f.s.doStep, (1e-3, 1e-3)), (f.s.setReal, ([VR["phi"]], [0.3])), (f.s.terminate, ()),
                       (f.s.getRealStatus, (2,))):
        status, _, msgs = f.call(call, *args)
        assert status == 3 and msgs == [(3, "logStatusError", f"fmi2{call.__name__[0].upper()}"
                                         f"{call.__name__[1:]}: illegal call sequence: not allowed in Error")], msgs
    assert f.s.getReal(VR_OUT) == at  # getters: the values as they stand
    f.s.setFMUstate(state)  # back to the saved state
    f.s.doStep(1e-3, 1e-3)
    f.s.setReal([VR["phi"]], [0.5])
    assert f.call(f.s.setReal, [VR["phi"]], [float("nan")])[0] == 3
    f.s.reset()  # or to the start
    f.start({"partition": 1})
    f.outputs_at(0.3)
    f.s.freeFMUstate(state)
    f.close()


def test_libcosim_runs_the_native_fmu(native_fmu, native_dir):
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
    law = native_joint_law(1)
    for k, phi in enumerate(np.linspace(-1.5, 1.5, 61)):  # p an input too, as a gas model drives it
        p = (6900.0, 2.1e4, 0.0, 350.5)[k % 4]
        man.slave_real_values(i, [vr["phi"], vr["p"]], [float(phi), p])
        assert ex.step(1)
        assert obs.last_real_values(i, VR_OUT) == law_outputs(law, phi, p), (phi, p)


# ---------------------------------------------------------------------------- the pressure input, the volume
def test_pressure_is_a_continuous_input_that_scales_the_loads(native_dir):
    """p (start 6900 Pa) is a continuous input: M, Q and dM_dphi scale with it exactly
    (JointLaw's M_w = p pi/2 R0^3), p <= 0 gives no moment, stiffness or end force, the
    factors, delta, the volume and the event indicators do not depend on it."""
    import ctypes

    from fmpy import read_model_description

    md = read_model_description(str(native_dir))
    p_var = next(v for v in md.modelVariables if v.name == "p")
    assert (p_var.causality, p_var.variability, p_var.start) == ("input", "continuous", "6900.0")
    law = native_joint_law(0)
    f = Slave(native_dir).start()
    base = f.outputs_at(0.7)
    assert base == law_outputs(law, 0.7, 6900.0)
    for p in (13800.0, 1e-3, 0.0, -0.0, -1e5):
        f.s.setReal([VR["p"]], [p])
        f.s.doStep(f.t, 1e-3)
        out = dict(zip(NATIVE_OUTPUTS, f.s.getReal(VR_OUT)))
        for name in ("M_star", "Q_star", "delta", "V", "dV_dphi"):
            assert out[name] == dict(zip(NATIVE_OUTPUTS, base))[name], (p, name)
        if p > 0:
            assert out["M"] == p * (math.pi / 2 * (0.03 * 0.03 * 0.03)) * out["M_star"]
        else:
            assert out["M"] == out["Q"] == out["dM_dphi"] == 0.0, p
    f.close()
    m = FMU(native_dir).model("me")
    FMU(native_dir).initialize(m)
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    z = [(ctypes.c_double * 6)() for _ in range(2)]
    m.setReal([VR["phi"]], [1.1])
    m.getEventIndicators(z[0], 6)
    m.setReal([VR["p"]], [-50.0])  # an input in continuous-time mode
    m.getEventIndicators(z[1], 6)
    assert list(z[0]) == list(z[1])
    assert m.getReal([VR["M"], VR["dM_dphi"]]) == [0.0, 0.0]
    m.terminate()
    m.freeInstance()


def test_pressure_not_finite_is_refused_and_above_its_max_discarded(native_dir):
    f = Slave(native_dir).start()
    f.outputs_at(0.3)
    for bad in (math.nan, math.inf, -math.inf):
        g = Slave(native_dir).start()
        status, _, msgs = g.call(g.s.setReal, [VR["p"]], [bad])
        assert status == 3 and f"p = {bad!r} Pa rejected: not a finite number (p unchanged)" in msgs[0][2], msgs
        g.s.freeInstance()
    f.s.setReal([VR["p"]], [2e12])
    status, _, msgs = f.call(f.s.doStep, f.t, 1e-3)
    assert status == 2 and "p = 2000000000000.0 Pa is above its range, p <= 1000000000000.0 Pa" in msgs[0][2]
    f.s.freeInstance()


def test_directional_derivatives_with_respect_to_p(native_dir):
    """d outputs / d p (co-simulation and model exchange): M, Q, dM_dphi are linear in p,
    so their derivatives are the outputs per pascal; the rest do not depend on p."""
    law = native_joint_law(2)
    for kind in ("cs", "me"):
        f = FMU(native_dir)
        inst = f.slave("d") if kind == "cs" else f.model("d")
        f.initialize(inst, integers={"partition": 2})
        if kind == "me":
            inst.newDiscreteStates()
            inst.enterContinuousTimeMode()
        for phi, p in ((0.4, 6900.0), (-1.2, 3e4), (1.4, 0.0), (0.0005, 100.0)):
            inst.setReal([VR["phi"], VR["p"]], [phi, p])
            d = dict(zip(NATIVE_OUTPUTS, inst.getDirectionalDerivative(VR_OUT, [VR["p"]], [1.0])))
            per_pa = dict(zip(NATIVE_OUTPUTS, law_outputs(law, phi, 1.0)))
            for name in ("M", "Q", "dM_dphi"):
                assert d[name] == pytest.approx(per_pa[name] if p > 0 else 0.0, rel=1e-15, abs=0.0), (kind, phi, name)
            for name in ("delta", "M_star", "Q_star", "V", "dV_dphi"):
                assert d[name] == 0.0, (kind, name)
        FMU.release(inst)


@pytest.mark.parametrize("partition", [0, 1, 2])
def test_volume_and_its_rate(native_dir, partition):
    """V (both halves of the tube of length L) and dV_dphi: the library's kink volume to
    the table's tolerance, even and odd in phi, dV_dphi the derivative of V (central
    differences), and M = -(p/2) dV_dphi above the ramp (to rounding)."""
    from tubefold import KinkLaw, Tube

    exact = KinkLaw(Tube(radius=0.03, length=1.38, pressure=6900.0), ("minimum-energy", "straight",
                                                                      "wrinkled")[partition])
    f = Slave(native_dir).start({"partition": partition})
    for phi in (0.05, 0.4, 0.99, 1.05, 1.2, 1.45):
        plus = dict(zip(NATIVE_OUTPUTS, f.outputs_at(phi)))
        minus = dict(zip(NATIVE_OUTPUTS, f.outputs_at(-phi)))
        assert plus["V"] == minus["V"] and plus["dV_dphi"] == -minus["dV_dphi"]
        assert plus["V"] == pytest.approx(2.0 * exact.volume(phi), rel=1e-9)
        assert plus["M"] == pytest.approx(-0.5 * 6900.0 * plus["dV_dphi"], rel=1e-14)
        h = 1e-6
        fd = (dict(zip(NATIVE_OUTPUTS, f.outputs_at(phi + h)))["V"]
              - dict(zip(NATIVE_OUTPUTS, f.outputs_at(phi - h)))["V"]) / (2 * h)
        assert plus["dV_dphi"] == pytest.approx(fd, rel=1e-7)
    f.close()


@pytest.mark.parametrize("lam", [4.5, 7.0, 46.0, 2000.0])
def test_straight_partition_equals_the_library_for_every_tube(native_dir, lam):
    """The straight partition's one table (every straight law up to L/R0 = 1e4 evaluates
    it) gives the FMU JointLaw.from_tube's numbers for short tubes too, Q* just above
    phi = 1 within 1e-10 of the exact law (the table is checked at twice the shortest
    tube that reaches each angle), and delta at the end of the domain exactly L/2 (the
    kink fills the half tube there), never more."""
    from tubefold import KinkLaw, Tube

    R0 = 0.03
    law = native_joint_law(1, R0=R0, L=lam * R0)
    exact = KinkLaw(Tube(radius=R0, length=lam * R0, pressure=6900.0), "straight")
    one = KinkLaw(Tube(radius=R0, length=lam * R0, pressure=6900.0), "straight", method="table").table
    assert one is KinkLaw(Tube(radius=0.05, length=2.5, pressure=1.0), "straight", method="table").table
    f = Slave(native_dir).start({"partition": 1, "R0": R0, "L": lam * R0})
    for phi in [1.0 + 10.0 ** -k for k in range(2, 12)] + [law.phi_max]:
        if phi > law.phi_max:
            continue
        out = dict(zip(NATIVE_OUTPUTS, f.outputs_at(phi)))
        assert list(out.values()) == law_outputs(law, phi)
        assert out["Q_star"] == pytest.approx(exact.force_factor(phi), rel=1e-10), phi
    end = dict(zip(NATIVE_OUTPUTS, f.outputs_at(law.phi_max)))
    assert end["delta"] <= lam * R0 / 2.0 and end["delta"] == pytest.approx(lam * R0 / 2.0, rel=1e-12)
    f.close()
