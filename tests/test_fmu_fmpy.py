"""TubeKink.fmu through fmpy: simulate_fmu and FMU2Slave, against the library.

The library (tubefold.KinkLaw, method="table": the same tables the FMU carries) gives
the reference values; the FMU must match it within 1e-9 (relative, with an absolute
floor of 1e-9 times the largest value of the series, for zero crossings)."""
from __future__ import annotations

import math
import statistics
import time

import numpy as np
import pytest

from tubefold import KinkLaw, Tube

OUTPUTS = ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi")
VR = {"phi": 0, "M": 1, "Q": 2, "delta": 3, "M_star": 4, "Q_star": 5, "dM_dphi": 6,
      "p": 7, "R0": 8, "L": 9, "partition": 10, "phi_reg": 11}
VR_OUT = [VR[n] for n in OUTPUTS]
PARTITIONS = ("minimum-energy", "straight", "wrinkled")
DEFAULTS = dict(p=6900.0, R0=0.03, L=1.38, partition=0, phi_reg=1e-3)
RTOL = 1e-9

_LAWS: dict = {}


def law_for(p, R0, L, partition, method="table"):
    key = (p, R0, L, partition, method)
    if key not in _LAWS:
        _LAWS[key] = KinkLaw(Tube(radius=R0, length=L, pressure=p), PARTITIONS[partition], method=method)
    return _LAWS[key]


def reference(phi, p=6900.0, R0=0.03, L=1.38, partition=0, phi_reg=1e-3, method="table"):
    """The FMU's outputs from the library: the law at |phi|, the ramp below phi_reg,
    the symmetries (M, M* odd; the rest even)."""
    law = law_for(p, R0, L, partition, method)
    phi = np.asarray(phi, dtype=float)
    x = np.abs(phi)
    mw = p * math.pi * R0 ** 3 / 2.0
    m_law = law.moment_factor(x)
    m_reg = law.moment_factor(phi_reg)
    ramp = x < phi_reg
    ms = np.where(ramp, m_reg * x / phi_reg, m_law)
    dms = np.where(ramp, m_reg / phi_reg, law.stiffness(x) / mw)
    scale = ms / m_law  # 1 off the ramp
    return {
        "M": np.sign(phi) * mw * ms,
        "M_star": np.sign(phi) * ms,
        "Q": law.force(x) * scale,
        "Q_star": law.force_factor(x) * scale,
        "delta": law.end_displacement(x),
        "dM_dphi": mw * dms,
    }


def assert_close(got, ref, names=OUTPUTS, rtol=RTOL):
    for n in names:
        g, r = np.asarray(got[n], dtype=float), np.asarray(ref[n], dtype=float)
        assert np.all(np.isfinite(g)), n
        np.testing.assert_allclose(g, r, rtol=rtol, atol=rtol * float(np.max(np.abs(r))), err_msg=n)


@pytest.fixture(scope="module")
def unzipped(tubekink_fmu, tmp_path_factory):
    from fmpy import extract, read_model_description

    md = read_model_description(str(tubekink_fmu))
    assert {v.name: v.valueReference for v in md.modelVariables} == VR
    return md, extract(str(tubekink_fmu), unzipdir=str(tmp_path_factory.mktemp("tubekink")))


def new_slave(unzipped, name="s", init=True, phi=None, **params):
    from fmpy.fmi2 import FMU2Slave

    md, d = unzipped
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="TubeKink", instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    reals = {k: v for k, v in params.items() if k != "partition"}
    if reals:
        s.setReal([VR[k] for k in reals], list(reals.values()))
    if "partition" in params:
        s.setInteger([VR["partition"]], [params["partition"]])
    if phi is not None:
        s.setReal([VR["phi"]], [phi])
    if init:
        s.exitInitializationMode()
    return s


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
    return law_for(6900.0, R0, L, partition).phi_max


# ---------------------------------------------------------------------------- simulate_fmu
def test_simulate_ramp(tubekink_fmu):
    from fmpy import simulate_fmu

    signal = np.array([(0.0, -1.55), (1.0, 1.55)], dtype=[("time", float), ("phi", float)])
    res = simulate_fmu(str(tubekink_fmu), input=signal, output=["phi", *OUTPUTS], stop_time=1.0,
                       output_interval=1e-3)
    assert len(res) == 1001
    assert np.ptp(res["phi"]) > 3.0 and np.any(np.abs(res["phi"]) < 1e-3)
    assert_close(res, reference(res["phi"]))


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
    assert_close(res, reference(res["phi"], **params))


# ---------------------------------------------------------------------------- FMU2Slave
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_step_by_step(unzipped, partition):
    s = new_slave(unzipped, partition=partition)
    end = domain_end(partition)
    rng = np.random.default_rng(partition)
    special = [0.0, 1e-4, 1e-3, 0.5, 1.0, 1.0 + 1e-12, 1.2052621624180369, 1.3, end]
    phis = np.concatenate([special, -np.array(special), rng.uniform(-end, end, 300)])
    got = step_series(s, phis)
    assert_close(got, reference(phis, partition=partition))
    s.terminate()
    s.freeInstance()


def test_against_the_exact_law(unzipped):
    s = new_slave(unzipped, partition=0)
    phis = np.linspace(0.01, math.pi / 2, 157)
    got = step_series(s, phis)
    assert_close(got, reference(phis, method="exact"), names=("M", "Q", "delta", "M_star", "Q_star"))
    assert_close(got, reference(phis, method="exact"), names=("dM_dphi",), rtol=1e-8)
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
    assert_close(got, reference([-0.7], **params))
    s.terminate()
    s.freeInstance()


def test_initial_unknowns_in_initialization_mode(unzipped):
    s = new_slave(unzipped, init=False, phi=0.9, partition=1, L=2.0)
    got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
    assert_close(got, reference([0.9], partition=1, L=2.0))
    s.setReal([VR["p"]], [1.0e4])  # a parameter changed again in initialization mode
    got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
    assert_close(got, reference([0.9], partition=1, L=2.0, p=1.0e4))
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
    m_reg = law_for(6900.0, 0.03, 1.38, 0).moment_factor(phi_reg)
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
        assert s.getReal([VR["M"]])[0] == pytest.approx(reference([phi])["M"][0], rel=RTOL)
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
    assert_close(got, reference(phis, partition=2))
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
    assert_close(got_a, reference(phis, **pa))
    assert_close(got_b, reference(-phis, **pb))
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_100_instantiate_free_cycles(unzipped):
    times = []
    for k in range(100):
        params = dict(p=5000.0 + 100 * k, partition=k % 3)
        t0 = time.perf_counter()
        s = new_slave(unzipped, f"cycle{k}", **params)
        times.append(time.perf_counter() - t0)
        phi = 0.9 * math.sin(k)
        s.setReal([0], [phi])
        s.doStep(0.0, 1e-3)
        got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
        assert_close(got, reference([phi], **{**DEFAULTS, **params}))
        s.terminate()
        s.freeInstance()
    assert statistics.median(times) < 0.05  # the target; measured about 0.3 ms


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
    assert isinstance(serialized, bytes) and len(serialized) > 0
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
