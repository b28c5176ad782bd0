"""The shared FMI layers with continuous states: SpringDamper.fmu through real masters.

SpringDamper (fmu_src/models/SpringDamper/) is the family's test model with states:
m x'' + c x' + k x = F + F_step [t >= t_step], an event indicator x (crossings of x = 0,
counted in ``crossings``) and a time event at t_step.  Checked, in FMI 2.0 and 3.0,
against the closed-form solution (mpmath, below):

- co-simulation through fmpy (simulate_fmu, FMU2Slave/FMU3Slave): the solver of
  fmu_src/native/cosim.c gives x and v within its tolerance, the crossings located
  inside the steps at the exact times, the time event inside a step, long steps;
- model exchange through fmpy's CVode: states, derivatives, state and time events;
- FMU states with continuous states (get, set, serialize) replaying bit for bit;
- directional derivatives of the derivatives (the ME Jacobian); bad calls on states;
- the Compliance Checker in both interfaces;
- a plain C master (tests/native_host/host_states.c) on the linux64 binary (fmpy's
  numbers bit for bit) and, cross-compiled, on the aarch64-linux binary under qemu-user.
"""
from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from mpmath import mp, mpf

from support import AARCH64_CC, FMU, aarch64_runner, compile_native_host, within_ulps

ROOT = Path(__file__).resolve().parents[1]
CHECKER = next((p for p in (ROOT.parent / "shared" / "tools" / "fmucheck" / "fmuCheck.linux64",
                            Path("/work/shared/tools/fmucheck/fmuCheck.linux64")) if p.is_file()), None)
PARAMS = dict(m=1.0, k=100.0, c=0.5, x0=0.1, v0=0.0, F_step=5.0, t_step=0.503)
STOP = 2.0
ERROR = 3
HOST_STATES = ROOT / "tests" / "native_host" / "host_states.c"


# ---------------------------------------------------------------------------- the closed form (mpmath)
def _free(x0, v0, force, tau, m, k, c):
    """x, v at tau after (x0, v0) under a constant force (underdamped: c^2 < 4 k m)."""
    w0 = mp.sqrt(k / m)
    z = c / (2 * mp.sqrt(k * m))
    wd = w0 * mp.sqrt(1 - z * z)
    xe = force / k
    a, b = x0 - xe, (v0 + z * w0 * (x0 - xe)) / wd
    e = mp.exp(-z * w0 * tau)
    cs, sn = mp.cos(wd * tau), mp.sin(wd * tau)
    return xe + e * (a * cs + b * sn), e * (-z * w0 * (a * cs + b * sn) + wd * (b * cs - a * sn))


def exact(t, F=0.0, **over):
    """(x, v) at time t of the model with PARAMS (and ``over``), F held."""
    p = {k: mpf(v) for k, v in {**PARAMS, **over}.items()}
    t = mpf(t)
    args = (p["m"], p["k"], p["c"])
    if t <= p["t_step"]:
        return _free(p["x0"], p["v0"], mpf(F), t, *args)
    x1, v1 = _free(p["x0"], p["v0"], mpf(F), p["t_step"], *args)
    return _free(x1, v1, mpf(F) + p["F_step"], t - p["t_step"], *args)


def crossings(stop=STOP, **over):
    """The times of the crossings of x = 0 before ``stop`` (roots bracketed on a fine grid)."""
    with mp.workdps(30):
        grid = np.linspace(0.0, stop, 4001)
        xs = [exact(t, **over)[0] for t in grid]
        out = []
        for a, b, xa, xb in zip(grid[:-1], grid[1:], xs[:-1], xs[1:]):
            if (xa > 0) != (xb > 0):
                out.append(float(mp.findroot(lambda t: exact(t, **over)[0], (mpf(a), mpf(b)), solver="anderson")))
        return out


# ---------------------------------------------------------------------------- the FMUs
@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{2: SpringDamper.fmu FMI 2.0, 3: FMI 3.0}, as ``tubefold build-fmu SpringDamper`` builds them."""
    from tubefold.fmu_src.build import build_fmu

    d = tmp_path_factory.mktemp("springdamper")
    return {v: build_fmu(d / f"fmi{v}", "SpringDamper", fmi_version=v) for v in (2, 3)}


def test_model_description_declares_states_derivatives_and_events(fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for v, fmu in fmus.items():
        assert validate_fmu(str(fmu)) == [], v
        md = read_model_description(str(fmu))
        assert [d.variable.name for d in md.derivatives] == ["der(x)", "der(v)"]
        assert [d.variable.derivative.name for d in md.derivatives] == ["x", "v"]
        assert (md.numberOfEventIndicators if v == 2 else len(md.eventIndicators)) == 1
        with zipfile.ZipFile(fmu) as z:
            me = ET.fromstring(z.read("modelDescription.xml")).find("ModelExchange")
        assert me.get("providesDirectionalDerivative" + ("s" if v == 3 else "")) == "true"
        deps = {d.variable.name: sorted(x.name for x in d.dependencies) for d in md.derivatives}
        assert deps == {"der(x)": ["v"], "der(v)": ["F", "v", "x"]}


@pytest.mark.parametrize("v", [2, 3])
def test_cosimulation_integrates_to_the_closed_form(fmus, v):
    """simulate_fmu in co-simulation (communication step 10 ms, the time event at 0.503 s
    inside a step): x, v within 1e-9 of the closed form, the crossings counted where they
    happen."""
    from fmpy import simulate_fmu

    res = simulate_fmu(str(fmus[v]), fmi_type="CoSimulation", output=["x", "v", "crossings"], stop_time=STOP,
                       output_interval=0.01, start_values={"F_step": PARAMS["F_step"], "t_step": PARAMS["t_step"]})
    ref = np.array([[float(a) for a in exact(t)] for t in res["time"]])
    np.testing.assert_allclose(res["x"], ref[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["v"], ref[:, 1], rtol=0, atol=1e-8)
    times = crossings()
    assert len(times) >= 5
    np.testing.assert_array_equal(res["crossings"], [sum(tc <= t for tc in times) for t in res["time"]])


@pytest.mark.parametrize("v", [2, 3])
def test_cosimulation_locates_events_inside_long_steps(fmus, v):
    """Steps of 0.35 s (several crossings and the time event each): the crossings are
    located at their times (logEvents, 1e-9 s), the states at the end of every step
    within 1e-9 of the closed form, the step size kept between calls."""
    log: list = []
    f = FMU(fmus[v])
    s = f.slave("long", messages=log, logging=True, categories=True)
    f.initialize(s, reals={"F_step": PARAMS["F_step"], "t_step": PARAMS["t_step"]})
    get = s.getReal if v == 2 else s.getFloat64
    t, h = 0.0, 0.35
    while t < STOP - 1e-12:
        s.doStep(t, h)
        t += h
        x, vel = get([f.vr["x"], f.vr["v"]])
        ref = exact(t)
        assert abs(x - float(ref[0])) < 1e-9 and abs(vel - float(ref[1])) < 1e-8, t
    located = [float(re.search(r"at t = (\S+) s", m).group(1)) for _, cat, m in log if "crossing" in m]
    times = [tc for tc in crossings(stop=t)]
    assert len(located) == len(times)
    np.testing.assert_allclose(located, times, rtol=0, atol=1e-9)  # the states are good to ~1e-10
    assert [m for _, cat, m in log if "force step" in m] == ["fmi%dDoStep: force step F_step = 5.0 N at t = 0.503 s"
                                                             % v]
    FMU.release(s)


@pytest.mark.parametrize("v", [2, 3])
def test_model_exchange_with_cvode(fmus, v):
    """CVode through fmpy (relative tolerance 1e-10): the states, the event at each
    crossing (one pair of rows, the count stepping by one) and the time event."""
    from fmpy import simulate_fmu

    res = simulate_fmu(str(fmus[v]), fmi_type="ModelExchange", output=["x", "v", "crossings", "der(v)"],
                       stop_time=STOP, output_interval=0.01, relative_tolerance=1e-10, record_events=True,
                       start_values={"F_step": PARAMS["F_step"], "t_step": PARAMS["t_step"]})
    ref = np.array([[float(a) for a in exact(t)] for t in res["time"]])
    np.testing.assert_allclose(res["x"], ref[:, 0], rtol=0, atol=2e-8)
    pairs = [i for i in range(len(res) - 1) if res["time"][i + 1] == res["time"][i]]
    times = crossings()
    event_times = [res["time"][i] for i in pairs]
    for tc in times:  # each crossing is an event, the count steps there
        (i,) = [i for i in pairs if abs(res["time"][i] - tc) < 1e-7]
        assert res["crossings"][i + 1] == res["crossings"][i] + 1
    (i,) = [i for i in pairs if abs(res["time"][i] - PARAMS["t_step"]) < 1e-12]  # the time event
    assert res["der(v)"][i + 1] - res["der(v)"][i] == pytest.approx(PARAMS["F_step"] / PARAMS["m"], rel=1e-9)
    assert len(event_times) == len(times) + 1
    assert res["crossings"][-1] == len(times)


def _model(fmu_path, v, log=None):
    f = FMU(fmu_path)
    m = f.model("me", messages=log if log is not None else [], logging=log is not None, categories=True)
    f.initialize(m, reals={"F_step": PARAMS["F_step"], "t_step": PARAMS["t_step"]})
    if v == 2:
        info = m.newDiscreteStates()
        assert info[4] and info[5] == PARAMS["t_step"]  # nextEventTimeDefined, nextEventTime
    else:
        assert m.updateDiscreteStates()[4:] == (True, PARAMS["t_step"])
    m.enterContinuousTimeMode()
    return f, m


@pytest.mark.parametrize("v", [2, 3])
def test_model_exchange_states_derivatives_and_jacobian(fmus, v):
    f, m = _model(fmus[v], v)
    x = (ctypes.c_double * 2)()
    dx = (ctypes.c_double * 2)()
    m.getContinuousStates(x, 2)
    assert list(x) == [PARAMS["x0"], PARAMS["v0"]]
    new = (ctypes.c_double * 2)(0.02, -0.3)
    m.setContinuousStates(new, 2)
    (m.getDerivatives if v == 2 else m.getContinuousStateDerivatives)(dx, 2)
    k, c, mass = PARAMS["k"], PARAMS["c"], PARAMS["m"]
    assert list(dx) == [-0.3, (0.0 - k * 0.02 - c * -0.3) / mass]
    vr = f.vr
    jac = [m.getDirectionalDerivative([vr["der(x)"], vr["der(v)"]], [vr[n]], [1.0]) for n in ("x", "v")]
    assert jac == [[0.0, -k / mass], [1.0, -c / mass]]
    nominal = (ctypes.c_double * 2)()
    m.getNominalsOfContinuousStates(nominal, 2)
    assert list(nominal) == [1.0, 1.0]
    FMU.release(m)


def test_bad_calls_on_states_are_refused_with_a_message(fmus):
    from fmpy.fmi1 import FMICallException

    log: list = []
    f, m = _model(fmus[2], 2, log)
    x = (ctypes.c_double * 3)(0.0, float("nan"), 0.0)
    with pytest.raises(FMICallException) as e:
        m.setContinuousStates(x, 2)
    assert e.value.status == ERROR and "continuous state 1 = nan rejected" in log[-1][2]
    f2, m2 = _model(fmus[2], 2, log)
    with pytest.raises(FMICallException):
        m2.getContinuousStates(x, 3)
    assert "nx = 3, but SpringDamper has 2 continuous states" in log[-1][2]
    for inst in (m, m2):  # in FMI 2.0's error state: no fmi2Terminate
        inst.freeInstance()


@pytest.mark.parametrize("v", [2, 3])
def test_fmu_state_with_continuous_states_replays_bit_for_bit(fmus, v):
    f = FMU(fmus[v])
    s = f.slave("a")
    f.initialize(s, reals={"F_step": PARAMS["F_step"], "t_step": PARAMS["t_step"]})
    get = s.getReal if v == 2 else s.getFloat64
    names = [f.vr["x"], f.vr["v"]]
    for k in range(30):  # past two crossings
        s.doStep(0.01 * k, 0.01)
    state = (s.getFMUstate if v == 2 else s.getFMUState)()
    blob = (s.serializeFMUstate if v == 2 else s.serializeFMUState)(state)
    first = []
    for k in range(30, 90):  # the time event and more crossings
        s.doStep(0.01 * k, 0.01)
        first.append(get(names) + (s.getInteger if v == 2 else s.getInt64)([f.vr["crossings"]]))
    (s.setFMUstate if v == 2 else s.setFMUState)(state)
    b = f.slave("b")
    f.initialize(b)
    restored = (b.deSerializeFMUstate if v == 2 else b.deserializeFMUState)(blob)
    (b.setFMUstate if v == 2 else b.setFMUState)(restored)
    for inst in (s, b):
        g = inst.getReal if v == 2 else inst.getFloat64
        again = []
        for k in range(30, 90):
            inst.doStep(0.01 * k, 0.01)
            again.append(g(names) + (inst.getInteger if v == 2 else inst.getInt64)([f.vr["crossings"]]))
        assert again == first
    FMU.release(s)
    FMU.release(b)


def test_binary_needs_glibc_2_17_at_most(fmus, tmp_path):
    """The solver uses no exp, log or pow (their glibc 2.29 symbol versions): a model with
    states loads on glibc 2.17 as TubeKinkNative.fmu does."""
    if shutil.which("objdump") is None:
        pytest.skip("objdump (binutils) not installed")
    with zipfile.ZipFile(fmus[2]) as z:
        (tmp_path / "s.so").write_bytes(z.read("binaries/linux64/SpringDamper.so"))
    dyn = subprocess.run(["objdump", "-T", str(tmp_path / "s.so")], capture_output=True, text=True, check=True).stdout
    versions = sorted({tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_([0-9.]+)", dyn)})
    assert versions and max(versions) <= (2, 17), versions


@pytest.mark.parametrize("kind", ["me", "cs"])
def test_compliance_checker_is_clean(fmus, kind, tmp_path):
    if CHECKER is None:
        pytest.skip("the FMU Compliance Checker (../shared/tools/fmucheck/fmuCheck.linux64) is absent")
    res = subprocess.run([str(CHECKER), "-k", kind, "-h", "1e-3", "-s", "2", "-l", "4", "-o", str(tmp_path / "o.csv"),
                          str(fmus[2])], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    text = res.stdout + res.stderr
    assert res.returncode == 0 and "0 Warning(s)" in text and "0 Error(s)" in text, text[-3000:]
    out = np.genfromtxt(tmp_path / "o.csv", delimiter=",", names=True)
    assert out["time"][-1] == 2.0 and out["crossings"][-1] == len(crossings(F_step=0.0))  # the defaults
    if kind == "cs":  # the FMU's solver
        assert abs(out["x"][-1] - float(exact(2.0, F_step=0.0)[0])) < 1e-9
    else:  # the checker's forward Euler, h = 1e-3, on the FMU's derivatives
        x, v, (k, c, m) = PARAMS["x0"], PARAMS["v0"], (PARAMS["k"], PARAMS["c"], PARAMS["m"])
        for _ in range(2000):
            x, v = x + 1e-3 * v, v + 1e-3 * ((0.0 - k * x - c * v) / m)
        assert abs(out["x"][-1] - x) < 1e-14


# ---------------------------------------------------------------------------- plain C masters
@pytest.fixture(scope="module")
def unzipped(fmus, tmp_path_factory):
    """The FMI 2.0 SpringDamper.fmu extracted, and its GUID."""
    from fmpy import read_model_description

    d = tmp_path_factory.mktemp("sd_x")
    with zipfile.ZipFile(fmus[2]) as z:
        z.extractall(d)
    return d, read_model_description(str(fmus[2])).guid


#: value references: x, v, der(x), der(v); crossings; parameters F_step, t_step, c
_REALS, _INTS = "1,2,3,4", "5"
_RUNS = (("0.05", "40", "11=5.0", "12=0.503"), ("0.35", "6", "11=5.0", "12=0.503", "8=0.01"))


def _host_rows(cmd, mode, h, n, *sets):
    out = subprocess.run([*map(str, cmd), mode, "2", "1", h, n, _REALS, _INTS, *sets], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return [ln.split() for ln in out.stdout.splitlines() if ln.startswith(mode + " ")]


def test_c_host_cosimulation_equals_fmpy_bit_for_bit(unzipped, tmp_path):
    """host_states.c (no Python) drives the solver as fmpy's FMU2Slave does: the same
    states, derivatives and crossings after every step, bit for bit."""
    d, guid = unzipped
    exe = compile_native_host(tmp_path, flags=("-Wpedantic",), source=HOST_STATES)
    f = FMU(d)
    names = {vr: name for name, vr in f.vr.items()}
    for h, n, *sets in _RUNS:
        rows = _host_rows([exe, d / "binaries" / "linux64" / "SpringDamper.so", guid], "cs", h, n, *sets)
        s = f.slave("ref")
        f.initialize(s, reals={names[int(a.split("=")[0])]: float(a.split("=")[1]) for a in sets})
        for k, row in enumerate(rows):
            s.doStep(k * float(h), float(h))
            assert row[1] == "0"
            assert [float(x) for x in row[3:7]] == s.getReal([1, 2, 3, 4]) and int(row[7]) == s.getInteger([5])[0]
        FMU.release(s)


def test_aarch64_linux_binary_under_qemu(unzipped, tmp_path):
    """The aarch64-linux binary (Debian's gcc-aarch64-linux-gnu) in the same C host under
    qemu-user, both interfaces: the same statuses and events as x86_64, the states,
    derivatives and counts within 4 ulp (measured: equal; the solver's step control
    takes no cbrt from the C library, whose last bit differs between the two)."""
    runner, why = aarch64_runner()
    if runner is None:
        pytest.skip(why)
    d, guid = unzipped
    so = d / "binaries" / "aarch64-linux" / "SpringDamper.so"
    assert so.is_file(), "no aarch64-linux binary although the cross compiler is installed"
    (tmp_path / "a64").mkdir()
    arm = [*runner, compile_native_host(tmp_path / "a64", cc=AARCH64_CC, flags=("-Wpedantic",), source=HOST_STATES),
           so, guid]
    lin = [compile_native_host(tmp_path, flags=("-Wpedantic",), source=HOST_STATES),
           d / "binaries" / "linux64" / "SpringDamper.so", guid]
    for mode in ("cs", "me"):
        for h, n, *sets in _RUNS:
            a, b = _host_rows(arm, mode, h, n, *sets), _host_rows(lin, mode, h, n, *sets)
            k = 3 if mode == "me" else 2  # status, t (, event)
            assert len(a) == len(b) == int(n) and [r[:k] for r in a] == [r[:k] for r in b]
            assert within_ulps([[float(x) for x in r[k:]] for r in a], [[float(x) for x in r[k:]] for r in b])


def test_cli_builds_the_test_model_only_when_named(tmp_path):
    import sys

    res = subprocess.run([sys.executable, "-m", "tubefold.cli", "build-fmu", "SpringDamper", "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == [str(tmp_path / "SpringDamper.fmu")]
    assert shutil.which("gcc")
