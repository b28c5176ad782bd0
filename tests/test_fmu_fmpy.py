"""TubeKink.fmu through fmpy: simulate_fmu and FMU2Slave, against the library.

The library (tubefold.KinkLaw, method="table": the same tables the FMU carries) gives
the reference values; the FMU must match it within 1e-9 (relative, with an absolute
floor of 1e-9 times the largest value of the series, for zero crossings)."""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from support import FMU_DEFAULTS as DEFAULTS
from support import FMU_OUTPUTS as OUTPUTS
from support import FMU_RTOL as RTOL
from support import FMUInstance, assert_close, fmu_reference, fmu_value_references, kink_law
from tubefold import KinkLaw, Tube

VR = fmu_value_references()
VR_OUT = [VR[n] for n in OUTPUTS]


@pytest.fixture(scope="module")
def unzipped(tubekink_unzipped):
    md, _ = tubekink_unzipped
    assert {v.name: v.valueReference for v in md.modelVariables} == VR
    return tubekink_unzipped


def new_slave(unzipped, name="s", init=True, phi=None, **params):
    """An fmpy FMU2Slave of TubeKink.fmu with ``params`` and ``phi`` set (support.FMUInstance)."""
    return FMUInstance(unzipped, name, init=init, phi=phi, **params).s


def step_series(s, phis, h=1e-3):
    got = {n: [] for n in OUTPUTS}
    t = 0.0
    for phi in phis:
        s.setReal([VR["phi"]], [float(phi)])
        s.doStep(t, h)
        t += h
        for n, v in zip(OUTPUTS, s.getReal(VR_OUT)):
            got[n].append(v)
    return got


def domain_end(partition, R0=0.03, L=1.38):
    return kink_law(6900.0, R0, L, partition).phi_max


# ---------------------------------------------------------------------------- simulate_fmu
def test_simulate_ramp(tubekink_fmu):
    from fmpy import simulate_fmu

    signal = np.array([(0.0, -1.55), (1.0, 1.55)], dtype=[("time", float), ("phi", float)])
    res = simulate_fmu(str(tubekink_fmu), input=signal, output=["phi", *OUTPUTS], stop_time=1.0,
                       output_interval=1e-3)
    assert len(res) == 1001
    assert np.ptp(res["phi"]) > 3.0 and np.any(np.abs(res["phi"]) < 1e-3)
    assert_close(res, fmu_reference(res["phi"]))


@pytest.mark.parametrize("partition", [0, 1, 2])
def test_simulate_sinusoid(tubekink_fmu, partition):
    from fmpy import simulate_fmu

    params = dict(p=2.0e4, R0=0.05, L=0.9, partition=partition, phi_reg=0.02)
    amp = 0.97 * domain_end(partition, params["R0"], params["L"])
    t = np.linspace(0.0, 2.0, 4001)
    signal = np.array(list(zip(t, amp * np.sin(2 * math.pi * 1.5 * t))), dtype=[("time", float), ("phi", float)])
    res = simulate_fmu(str(tubekink_fmu), start_values=params, input=signal, output=["phi", *OUTPUTS],
                       stop_time=2.0, output_interval=2e-3)
    assert len(res) == 1001
    assert_close(res, fmu_reference(res["phi"], **params))


# ---------------------------------------------------------------------------- FMU2Slave
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_step_by_step(unzipped, partition):
    s = new_slave(unzipped, partition=partition)
    end = domain_end(partition)
    rng = np.random.default_rng(partition)
    special = [0.0, 1e-4, 1e-3, 0.5, 1.0, 1.0 + 1e-12, 1.2052621624180369, 1.3, end]
    phis = np.concatenate([special, -np.array(special), rng.uniform(-end, end, 300)])
    got = step_series(s, phis)
    assert_close(got, fmu_reference(phis, partition=partition))
    s.terminate()
    s.freeInstance()


def test_against_the_exact_law(unzipped):
    s = new_slave(unzipped, partition=0)
    phis = np.linspace(0.01, math.pi / 2, 157)
    got = step_series(s, phis)
    assert_close(got, fmu_reference(phis, method="exact"), names=("M", "Q", "delta", "M_star", "Q_star"))
    assert_close(got, fmu_reference(phis, method="exact"), names=("dM_dphi",), rtol=1e-8)
    s.terminate()
    s.freeInstance()


def test_paper_values(unzipped):
    s = new_slave(unzipped)
    s.setReal([VR["phi"]], [0.5])
    s.doStep(0.0, 1e-3)
    m_star, q_star = s.getReal([VR["M_star"], VR["Q_star"]])
    assert m_star == pytest.approx(1.305145579886, rel=1e-10)
    assert q_star == pytest.approx(0.05304380078767, rel=1e-10)
    s.terminate()
    s.freeInstance()


def test_outputs_right_after_initialization(unzipped):
    params = dict(p=1.2e4, R0=0.04, L=1.0, partition=2, phi_reg=5e-3)
    s = new_slave(unzipped, phi=-0.7, **params)
    got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))  # no doStep yet
    assert_close(got, fmu_reference([-0.7], **params))
    s.terminate()
    s.freeInstance()


def test_initial_unknowns_in_initialization_mode(unzipped):
    s = new_slave(unzipped, init=False, phi=0.9, partition=1, L=2.0)
    got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
    assert_close(got, fmu_reference([0.9], partition=1, L=2.0))
    s.setReal([VR["p"]], [1.0e4])  # a parameter changed again in initialization mode
    got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
    assert_close(got, fmu_reference([0.9], partition=1, L=2.0, p=1.0e4))
    s.exitInitializationMode()
    s.terminate()
    s.freeInstance()


def test_defaults_are_the_paper_experiment(unzipped):
    s = new_slave(unzipped)
    assert s.getReal([VR["p"], VR["R0"], VR["L"], VR["phi_reg"], VR["phi"]]) == [6900.0, 0.03, 1.38, 1e-3, 0.0]
    assert s.getInteger([VR["partition"]]) == [0]
    s.terminate()
    s.freeInstance()


def test_symmetry_and_regularization(unzipped):
    phi_reg = 0.05
    s = new_slave(unzipped, phi_reg=phi_reg)
    mw = 6900.0 * math.pi * 0.03 ** 3 / 2

    def outputs(phi):
        s.setReal([VR["phi"]], [phi])
        s.doStep(0.0, 1e-3)
        return dict(zip(OUTPUTS, s.getReal(VR_OUT)))

    for phi in (0.01, 0.049, 0.3, 1.1, 1.5):
        a, b = outputs(phi), outputs(-phi)
        assert b["M"] == -a["M"] and b["M_star"] == -a["M_star"]
        for n in ("Q", "delta", "Q_star", "dM_dphi"):
            assert b[n] == a[n], n
    m_reg = kink_law(6900.0, 0.03, 1.38, 0).moment_factor(phi_reg)
    for phi in (0.0, 0.001, 0.02, 0.0499):
        o = outputs(phi)
        assert o["M"] == pytest.approx(mw * m_reg * phi / phi_reg, rel=1e-12, abs=1e-300)
        assert o["dM_dphi"] == pytest.approx(mw * m_reg / phi_reg, rel=1e-12)
    zero = outputs(0.0)
    assert zero["M"] == 0.0 and zero["Q"] == 0.0 and zero["delta"] == 0.0
    below, above = outputs(phi_reg * (1 - 1e-12)), outputs(phi_reg)
    assert below["M"] == pytest.approx(above["M"], rel=1e-9)  # continuous at phi_reg
    s.terminate()
    s.freeInstance()


def test_direct_feedthrough_without_do_step(unzipped):
    """Outputs follow phi as soon as it is set (they depend on phi directly)."""
    s = new_slave(unzipped)
    for phi in (0.2, 0.8):
        s.setReal([VR["phi"]], [phi])
        assert s.getReal([VR["M"]])[0] == pytest.approx(fmu_reference([phi])["M"][0], rel=RTOL)
    s.terminate()
    s.freeInstance()


def test_variable_communication_steps(unzipped):
    from fmpy.fmi2 import fmi2LastSuccessfulTime

    s = new_slave(unzipped, partition=2)
    rng = np.random.default_rng(5)
    t = 0.0
    phis, got = [], {n: [] for n in OUTPUTS}
    for h in rng.uniform(1e-5, 0.2, 200):
        phi = 1.5 * math.sin(3.0 * t)
        s.setReal([VR["phi"]], [phi])
        s.doStep(t, float(h))
        t += float(h)
        assert s.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(t, rel=1e-15)
        phis.append(phi)
        for n, v in zip(OUTPUTS, s.getReal(VR_OUT)):
            got[n].append(v)
    assert_close(got, fmu_reference(phis, partition=2))
    s.terminate()
    s.freeInstance()


def test_two_instances_with_different_parameters(unzipped):
    pa = dict(DEFAULTS)
    pb = dict(p=3.0e4, R0=0.05, L=0.6, partition=1, phi_reg=1e-2)
    a, b = new_slave(unzipped, "a", **pa), new_slave(unzipped, "b", **pb)
    phis = np.linspace(-1.2, 1.2, 121)
    got_a, got_b = {n: [] for n in OUTPUTS}, {n: [] for n in OUTPUTS}
    for k, phi in enumerate(phis):  # interleaved calls
        a.setReal([0], [phi])
        b.setReal([0], [-phi])
        b.doStep(k * 1e-3, 1e-3)
        a.doStep(k * 1e-3, 1e-3)
        for n, va, vb in zip(OUTPUTS, a.getReal(VR_OUT), b.getReal(VR_OUT)):
            got_a[n].append(va)
            got_b[n].append(vb)
    assert_close(got_a, fmu_reference(phis, **pa))
    assert_close(got_b, fmu_reference(-phis, **pb))
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_100_instantiate_free_cycles(unzipped):
    """Instances come and go; each one computes with its own parameters (the time it
    takes is measured by benchmarks/fmu_step_cost.py)."""
    for k in range(100):
        params = dict(p=5000.0 + 100 * k, partition=k % 3)
        s = new_slave(unzipped, f"cycle{k}", **params)
        phi = 0.9 * math.sin(k)
        s.setReal([0], [phi])
        s.doStep(0.0, 1e-3)
        got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
        assert_close(got, fmu_reference([phi], **{**DEFAULTS, **params}))
        s.terminate()
        s.freeInstance()


def test_get_set_fmu_state(unzipped):
    s = new_slave(unzipped, partition=2)
    s.setReal([0], [0.3])
    s.doStep(0.0, 0.1)
    at_03 = s.getReal(VR_OUT)
    state = s.getFMUstate()
    s.setReal([0], [1.2])
    s.doStep(0.1, 0.1)
    assert s.getReal(VR_OUT) != at_03
    s.setFMUstate(state)
    assert s.getReal([0]) == [0.3]
    assert s.getReal(VR_OUT) == at_03
    s.doStep(0.1, 0.1)
    serialized = s.serializeFMUstate(state)
    md, _ = unzipped
    assert serialized.startswith(b"TubeKinkFMUstate" + md.guid.encode())  # guard.c's header
    s.freeFMUstate(state)
    other = new_slave(unzipped, "other", partition=2)
    restored = other.deSerializeFMUstate(serialized)
    other.setFMUstate(restored)
    other.freeFMUstate(restored)
    assert other.getReal(VR_OUT) == at_03
    other.doStep(0.0, 0.1)
    for x in (s, other):
        x.terminate()
        x.freeInstance()


def test_state_restores_a_pending_rejection(unzipped):
    from fmpy.fmi1 import FMICallException

    s = new_slave(unzipped)
    s.setReal([0], [0.4])
    good = s.getFMUstate()
    s.setReal([0], [math.nan])
    bad = s.getFMUstate()
    with pytest.raises(FMICallException):
        s.doStep(0.0, 0.1)
    s.setFMUstate(good)
    s.doStep(0.0, 0.1)
    s.setFMUstate(bad)
    with pytest.raises(FMICallException):
        s.doStep(0.1, 0.1)
    s.freeFMUstate(good)
    s.freeFMUstate(bad)
    s.terminate()
    s.freeInstance()


def test_edges_of_the_domain_against_the_exact_law(unzipped):
    """The shortest tube the kink fits in (L = 2 pi R0): d delta/dphi -> 0 at pi/2 and Q*
    has a pole there; the FMU's Q stays finite and right up to it.  And delta keeps its
    relative accuracy at tiny angles."""
    R0 = 0.03
    L = 2.0 * math.pi * R0
    exact = KinkLaw(Tube(radius=R0, length=L, pressure=6900.0), "wrinkled")
    s = new_slave(unzipped, R0=R0, L=L, partition=2)
    try:
        for phi in (1.2, math.pi / 2 - 1e-6, math.pi / 2 - 1e-8, np.nextafter(math.pi / 2, 0.0)):
            got = step_series(s, [phi])
            assert math.isfinite(got["Q"][0]) and got["Q"][0] > 0
            assert got["Q"][0] == pytest.approx(exact.force(phi), rel=1e-9)
    finally:
        s.terminate()
        s.freeInstance()
    s = new_slave(unzipped)
    try:
        law = KinkLaw(Tube(radius=0.03, length=1.38, pressure=6900.0), "minimum-energy")
        for phi in (1e-7, 1e-5):  # in the phi_reg ramp, delta is the law's own
            got = step_series(s, [phi])
            assert got["delta"][0] == pytest.approx(law.end_displacement(phi), rel=1e-12)
    finally:
        s.terminate()
        s.freeInstance()


@pytest.mark.parametrize("partition", [0, 1, 2])
def test_outputs_are_the_joint_law_of_the_fmus_tables(unzipped, partition):
    """The slave is tubefold.joint.JointLaw on the tables it carries: bit for bit."""
    from tubefold.fmu_src.models.TubeKink.variables import PARTITIONS
    from tubefold.joint import JointLaw
    from tubefold.kink.geometry import straight_domain_end

    params = dict(p=1.5e4, R0=0.04, L=1.1, phi_reg=2e-3)
    name = PARTITIONS[partition]
    table = Path(unzipped[1]) / "resources" / "_tubekink_rt" / "tables" / f"{name}.npz"
    law = JointLaw.from_file(table, pressure=params["p"], radius=params["R0"], length=params["L"],
                             phi_reg=params["phi_reg"],
                             phi_max=straight_domain_end(params["L"] / params["R0"]) if name == "straight" else None)
    rng = np.random.default_rng(10 + partition)
    phis = [*law.breakpoints, 0.0, law.phi_max, -law.phi_max, *rng.uniform(-law.phi_max, law.phi_max, 200)]
    s = new_slave(unzipped, partition=partition, **params)
    got = step_series(s, phis)
    s.terminate()
    s.freeInstance()
    want = law.evaluate(np.array(phis))
    for n, field in zip(OUTPUTS, ("moment", "end_force", "delta", "moment_factor", "force_factor", "stiffness")):
        np.testing.assert_array_equal(got[n], getattr(want, field), err_msg=n)


# ---------------------------------------------------------------------------- unusual paths
PATH_HOST = textwrap.dedent("""
    import sys
    from tubefold.deploy.fmu import FMU
    fmu, folder = sys.argv[1], sys.argv[2]
    class Printed(list):
        def append(self, message):
            print("log", *message, flush=True)
    try:
        s = FMU(fmu, unzipdir=folder).slave("path", messages=Printed(), logging=True)
    except Exception as exc:
        print("refused", exc)
        sys.exit(0)
    s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    s.setReal([0], [0.5]); s.doStep(0.0, 1e-3)
    print("M", repr(s.getReal([1])[0]))
    s.terminate(); s.freeInstance()
""")


@pytest.mark.parametrize("folder", ["with blank", "hash#mark", "percent%sign", "percent%41", "ünïcødé-φ",
                                    "semi;colon&and=eq", "q?mark"])
def test_unusual_unpack_paths_work(tubekink_fmu, tmp_path, folder):
    """guard.c decodes the resource URI in full (pythonfmu's wrapper decodes only %20 and
    crashes in fmi2Instantiate on a folder it cannot find).  In a subprocess: a crash
    there must not take the test process down."""
    res = subprocess.run([sys.executable, "-c", PATH_HOST, str(tubekink_fmu), str(tmp_path / folder / "x")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "M " in res.stdout, res.stdout + res.stderr
    m = float(res.stdout.split("M ")[1].split()[0])
    assert m == pytest.approx(fmu_reference([0.5])["M"][0], rel=RTOL)


def test_a_folder_named_with_percent20_is_refused_with_a_message(tubekink_fmu, tmp_path):
    """A folder whose name holds "%20" reaches pythonfmu's wrapper changed whatever is
    done (it replaces "%20" by a blank): guard.c refuses it in fmi2Instantiate with a
    message, the host goes on."""
    res = subprocess.run([sys.executable, "-c", PATH_HOST, str(tubekink_fmu), str(tmp_path / "a%20b" / "x")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "refused" in res.stdout, res.stdout
    log = [line.replace("%%", "%") for line in res.stdout.splitlines() if line.startswith("log 3 ")]
    assert len(log) == 1 and "a%20b" in log[0] and '"%20"' in log[0], res.stdout
