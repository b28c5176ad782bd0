"""TubeKink.fmu through fmpy: simulate_fmu and FMU2Slave, against the library.

The reference is the library's joint law, tubefold.joint.JointLaw (JointLaw.from_tube:
the same tables the FMU carries): every output equals it bit for bit, at every phi and
every gauge pressure p, whichever outputs are read together.  An independent check is
tubefold.KinkLaw (method="table", and the exact law), within 1e-9 (relative, with an
absolute floor of 1e-9 times the largest value of the series, for zero crossings)."""
from __future__ import annotations

import ctypes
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
from support import (FMI2_DISCARD, FMI2_ERROR, FMUInstance, assert_close, fmu_reference, fmu_value_references,
                     kink_law, native_joint_law, native_outputs)
from tubefold import KinkLaw, Tube

VR = fmu_value_references()
VR_OUT = [VR[n] for n in OUTPUTS]
P_MAX = 1.0e12
#: gauge pressures [Pa]: the default, others, tiny, a slack tube (0, negative), the largest
PRESSURES = (6900.0, 2.5e4, 1.0, 1e-300, 0.0, -0.0, -300.0, P_MAX)


@pytest.fixture(scope="module")
def unzipped(tubekink_unzipped):
    md, _ = tubekink_unzipped
    assert {v.name: v.valueReference for v in md.modelVariables} == VR
    return tubekink_unzipped


def new_slave(unzipped, name="s", init=True, phi=None, **params):
    """An fmpy FMU2Slave of TubeKink.fmu with ``params`` and ``phi`` set (support.FMUInstance)."""
    return FMUInstance(unzipped, name, init=init, phi=phi, **params).s


def step_series(s, phis, h=1e-3, ps=None, names=OUTPUTS):
    """Per step: set phi (and p, from ``ps``), doStep, read ``names``."""
    got = {n: [] for n in names}
    vr_out = [VR[n] for n in names]
    t = 0.0
    for k, phi in enumerate(phis):
        if ps is None:
            s.setReal([VR["phi"]], [float(phi)])
        else:
            s.setReal([VR["phi"], VR["p"]], [float(phi), float(ps[k])])
        s.doStep(t, h)
        t += h
        for n, v in zip(names, s.getReal(vr_out)):
            got[n].append(v)
    return got


def law_of(params: dict):
    """JointLaw.from_tube of the FMU's parameters (support.native_joint_law)."""
    q = {**DEFAULTS, **params}
    return native_joint_law(q["partition"], q["p"], q["R0"], q["L"], q["phi_reg"])


def assert_the_joint_law(got: dict, law, phis, ps=None, names=OUTPUTS):
    """got[n][k] == JointLaw.evaluate(phis[k], ps[k]) bit for bit (sign of zero too)."""
    for k, phi in enumerate(phis):
        want = dict(zip(OUTPUTS, native_outputs(law, float(phi), None if ps is None else float(ps[k]))))
        for n in names:
            g, w = got[n][k], want[n]
            assert g == w and math.copysign(1.0, g) == math.copysign(1.0, w), (n, phi, ps and ps[k], g, w)


def domain_end(partition, R0=0.03, L=1.38):
    return kink_law(6900.0, R0, L, partition).phi_max


# ---------------------------------------------------------------------------- simulate_fmu
def test_simulate_ramp(tubekink_fmu):
    from fmpy import simulate_fmu

    signal = np.array([(0.0, -1.55), (1.0, 1.55)], dtype=[("time", float), ("phi", float)])
    res = simulate_fmu(str(tubekink_fmu), input=signal, output=["phi", "p", *OUTPUTS], stop_time=1.0,
                       output_interval=1e-3)
    assert len(res) == 1001
    assert np.ptp(res["phi"]) > 3.0 and np.any(np.abs(res["phi"]) < 1e-3)
    assert np.all(res["p"] == 6900.0)  # never set: the start value
    assert_close(res, fmu_reference(res["phi"]))
    assert_the_joint_law(res, law_of({}), res["phi"])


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


def test_simulate_with_the_pressure_as_an_input(tubekink_fmu):
    """p from a signal, as a gas model would give it: inflation from a slack tube (p < 0)
    to 30 kPa, the fold opening meanwhile; every output is the joint law at (phi, p)."""
    from fmpy import simulate_fmu

    t = np.linspace(0.0, 1.0, 201)
    p = -2.0e3 + 3.2e4 * (1.0 - np.exp(-3.0 * t)) + 1.5e3 * np.sin(20.0 * t)
    phi = 1.5 * np.cos(1.2 * t)
    signal = np.array(list(zip(t, phi, p)), dtype=[("time", float), ("phi", float), ("p", float)])
    res = simulate_fmu(str(tubekink_fmu), input=signal, output=["phi", "p", *OUTPUTS], stop_time=1.0,
                       output_interval=1e-3)
    assert len(res) == 1001 and res["p"].min() < 0.0 < 2.5e4 < res["p"].max()
    slack = res["p"] <= 0.0
    assert slack.any() and np.all(res["M"][slack] == 0.0) and np.all(res["Q"][slack] == 0.0)
    assert_the_joint_law(res, law_of({}), res["phi"], res["p"])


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
    assert_the_joint_law(got, law_of(dict(partition=partition)), phis)
    s.terminate()
    s.freeInstance()


def test_against_the_exact_law(unzipped):
    s = new_slave(unzipped, partition=0)
    phis = np.linspace(0.01, math.pi / 2, 157)
    got = step_series(s, phis)
    exact = fmu_reference(phis, method="exact")
    assert_close(got, exact, names=("M", "Q", "delta", "M_star", "Q_star", "V", "dV_dphi"))
    assert_close(got, exact, names=("dM_dphi",), rtol=1e-8)
    assert_close(got, exact, names=("V",), rtol=1e-12)  # dominated by the straight tube, pi R0^2 L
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
    assert_the_joint_law({k: [v] for k, v in got.items()}, law_of(params), [-0.7], [1.2e4])
    s.terminate()
    s.freeInstance()


def test_initial_unknowns_in_initialization_mode(unzipped):
    s = new_slave(unzipped, init=False, phi=0.9, partition=1, L=2.0)
    got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
    assert_close(got, fmu_reference([0.9], partition=1, L=2.0))
    s.setReal([VR["R0"]], [0.02])  # a parameter changed again in initialization mode
    got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
    assert_close(got, fmu_reference([0.9], partition=1, L=2.0, R0=0.02))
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
        for n in ("M", "M_star", "dV_dphi"):
            assert b[n] == -a[n], n
        for n in ("Q", "delta", "Q_star", "dM_dphi", "V"):
            assert b[n] == a[n], n
    m_reg = kink_law(6900.0, 0.03, 1.38, 0).moment_factor(phi_reg)
    for phi in (0.0, 0.001, 0.02, 0.0499):
        o = outputs(phi)
        assert o["M"] == pytest.approx(mw * m_reg * phi / phi_reg, rel=1e-12, abs=1e-300)
        assert o["dM_dphi"] == pytest.approx(mw * m_reg / phi_reg, rel=1e-12)
    zero = outputs(0.0)
    assert zero["M"] == 0.0 and zero["Q"] == 0.0 and zero["delta"] == 0.0
    assert zero["V"] == pytest.approx(math.pi * 0.03 ** 2 * 1.38, rel=1e-15)  # the straight tube
    below, above = outputs(phi_reg * (1 - 1e-12)), outputs(phi_reg)
    assert below["M"] == pytest.approx(above["M"], rel=1e-9)  # continuous at phi_reg
    s.terminate()
    s.freeInstance()


def test_direct_feedthrough_without_do_step(unzipped):
    """Outputs follow the inputs as soon as they are set (they depend on them directly)."""
    s = new_slave(unzipped)
    for phi, p in ((0.2, 6900.0), (0.8, 6900.0), (0.8, 1.3e4)):
        s.setReal([VR["phi"], VR["p"]], [phi, p])
        assert s.getReal([VR["M"]])[0] == pytest.approx(fmu_reference([phi], p=p)["M"][0], rel=RTOL)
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


# ---------------------------------------------------------------------------- the pressure input
def test_a_host_that_never_sets_p_sees_the_default_tube(unzipped):
    """p starts at 6900 Pa: the outputs are those of the paper's tube, and equal those
    with p = 6900 set explicitly."""
    phis = np.linspace(-1.5, 1.5, 61)
    never = step_series(new_slave(unzipped, "never"), phis)
    told = step_series(new_slave(unzipped, "told", p=6900.0), phis)
    assert never == told
    assert_the_joint_law(never, law_of({}), phis, [6900.0] * len(phis))


@pytest.mark.parametrize("partition", [0, 1, 2])
def test_p_set_between_steps_gives_the_joint_law_bit_for_bit(unzipped, partition):
    """p changes every step (with phi, or alone), over every pressure the law takes; each
    read (all outputs, M alone, M with the volume, the factors) is JointLaw's at (phi, p)."""
    s = new_slave(unzipped, partition=partition)
    law = law_of(dict(partition=partition))
    rng = np.random.default_rng(20 + partition)
    end = law.phi_max
    phis = [*law.breakpoints, 0.0, -0.0, end, -end, *rng.uniform(-end, end, 60)]
    ps = [PRESSURES[k % len(PRESSURES)] for k in range(len(phis))]
    reads = [OUTPUTS, ("M",), ("M", "V", "dV_dphi"), ("M", "M_star"), ("V",), ("dV_dphi", "M"), ("Q",),
             ("delta", "V"), ("M_star", "V", "M"), ("phi", "p", "M")]
    t = 0.0
    for k, (phi, p) in enumerate(zip(phis, ps)):
        if k % 3 == 2:  # p alone: the outputs follow it with phi unchanged
            s.setReal([VR["p"]], [p])
            phi = phis[k - 1]
        else:
            s.setReal([VR["phi"], VR["p"]], [phi, p])
        s.doStep(t, 1e-3)
        t += 1e-3
        want = dict(zip(OUTPUTS, native_outputs(law, float(phi), p)), phi=phi, p=p)
        for names in (reads[k % len(reads)], reads[(k + 3) % len(reads)]):  # a second read: from the cache
            got = dict(zip(names, s.getReal([VR[n] for n in names])))
            for n in names:
                assert got[n] == want[n] and math.copysign(1, got[n]) == math.copysign(1, want[n]), (n, phi, p)
    s.terminate()
    s.freeInstance()


def test_moment_force_and_stiffness_scale_with_p_exactly(unzipped):
    """M, Q and dM_dphi are proportional to p (to the bit for powers of two); M*, Q*,
    delta, V and dV_dphi do not depend on it."""
    s = new_slave(unzipped)
    base_p = 6900.0
    scaled = ("M", "Q", "dM_dphi")
    for phi in (0.0005, 0.3, 1.0, 1.1, 1.4, -0.8):
        s.setReal([VR["phi"], VR["p"]], [phi, base_p])
        base = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
        for factor in (2.0 ** -30, 0.5, 4.0, 2.0 ** 27, 3.7, 1e-3):
            s.setReal([VR["p"]], [base_p * factor])
            got = dict(zip(OUTPUTS, s.getReal(VR_OUT)))
            for n in OUTPUTS:
                if n not in scaled:
                    assert got[n] == base[n], (n, phi, factor)
                elif math.log2(factor).is_integer():
                    assert got[n] == base[n] * factor, (n, phi, factor)
                else:
                    assert got[n] == pytest.approx(base[n] * factor, rel=4e-16), (n, phi, factor)
    s.terminate()
    s.freeInstance()


@pytest.mark.parametrize("p", [0.0, -0.0, -1.0, -1e5, -1e300])
def test_a_slack_tube_has_no_moment(unzipped, p):
    """p <= 0: the tube is not held round; M = Q = dM_dphi = 0, the geometry (delta, V,
    dV_dphi) and the factors M*, Q* are the law's."""
    s = new_slave(unzipped, p=p)
    held = new_slave(unzipped, "held")
    phis = np.linspace(-1.5, 1.5, 31)
    got, ref = step_series(s, phis), step_series(held, phis)
    for n in ("M", "Q", "dM_dphi"):
        assert all(v == 0.0 for v in got[n]), n
    for n in ("delta", "M_star", "Q_star", "V", "dV_dphi"):
        assert got[n] == ref[n], n
    for x in (s, held):
        x.terminate()
        x.freeInstance()


def test_moment_is_the_pressure_work_on_the_volume(unzipped):
    """M = -p dV_half/dphi = -(p/2) dV_dphi above the regularization ramp (the law's own
    virtual work, Eq. 51), and dV_dphi is the slope of V (central differences)."""
    s = new_slave(unzipped, p=1.7e4)
    law = kink_law(1.7e4, 0.03, 1.38, 0)
    for phi in np.concatenate([np.linspace(0.002, 1.57, 80), -np.linspace(0.002, 1.57, 20)]):
        s.setReal([VR["phi"]], [phi])
        m, dv, v = s.getReal([VR["M"], VR["dV_dphi"], VR["V"]])
        assert m == pytest.approx(-0.5 * 1.7e4 * dv, rel=4e-16, abs=0.0), phi
        assert v == pytest.approx(2.0 * law.volume(abs(phi)), rel=1e-12), phi
    h = 1e-6
    for phi in (0.3, 0.9, 1.1, 1.4):  # away from the break points
        s.setReal([VR["phi"]], [phi + h])
        vp = s.getReal([VR["V"]])[0]
        s.setReal([VR["phi"]], [phi - h])
        vm = s.getReal([VR["V"]])[0]
        s.setReal([VR["phi"]], [phi])
        assert (vp - vm) / (2 * h) == pytest.approx(s.getReal([VR["dV_dphi"]])[0], rel=1e-6), phi
    s.terminate()
    s.freeInstance()


def test_p_above_its_max_discards_the_step_at_the_largest(unzipped):
    """Above 1e12 Pa: the outputs are those at 1e12 Pa, every read and the step return
    fmi2Discard (the instance is then StepFailed, as TubeKinkNative.fmu's)."""
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Terminated

    f = FMUInstance(unzipped, "pmax")
    f.s.setReal([VR["phi"], VR["p"]], [0.7, P_MAX])
    at_max = f.s.getReal(VR_OUT)
    f.s.setReal([VR["p"]], [2.0e12])
    with pytest.raises(FMICallException) as e:
        f.s.getReal(VR_OUT)
    assert e.value.status == FMI2_DISCARD
    with pytest.raises(FMICallException) as e:
        f.s.doStep(0.0, 1e-3)
    assert e.value.status == FMI2_DISCARD
    assert f.s.getBooleanStatus(fmi2Terminated) is True
    assert any("p = 2000000000000.0 Pa is above its range" in m for _, m in f.messages)
    out = (f.s.dll.fmi2GetReal, f.s.component)
    values = (ctypes.c_double * len(VR_OUT))()
    assert out[0](out[1], (ctypes.c_uint * len(VR_OUT))(*VR_OUT), len(VR_OUT), values) == FMI2_DISCARD
    assert list(values) == at_max
    f.s.freeInstance()


def test_non_finite_p_is_refused(unzipped):
    """NaN or +-inf: fmi2Error from fmi2SetReal with a message, p unchanged (and the
    instance in FMI 2.0's error state until fmi2Reset)."""
    from fmpy.fmi1 import FMICallException

    for bad in (math.nan, math.inf, -math.inf):
        f = FMUInstance(unzipped, "pnan")
        f.s.setReal([VR["p"]], [1.0e4])
        with pytest.raises(FMICallException) as e:
            f.s.setReal([VR["p"]], [bad])
        assert e.value.status == FMI2_ERROR
        assert f.one_error(f"p = {bad!r} Pa rejected: not a finite number")
        assert f.s.getReal([VR["p"]]) == [1.0e4]
        f.s.reset()
        f.start({"p": 2.0e4})
        assert f.step(0.4)["M"] == pytest.approx(fmu_reference([0.4], p=2.0e4)["M"][0], rel=RTOL)
        f.close()


# ---------------------------------------------------------------------------- FMU states
def test_get_set_fmu_state(unzipped):
    from fmpy.fmi2 import fmi2LastSuccessfulTime

    s = new_slave(unzipped, partition=2)
    s.setReal([0, VR["p"]], [0.3, 1.1e4])
    s.doStep(0.0, 0.1)
    at_03 = s.getReal(VR_OUT)
    state = s.getFMUstate()
    s.setReal([0, VR["p"]], [1.2, 3.0e4])
    s.doStep(0.1, 0.1)
    assert s.getReal(VR_OUT) != at_03
    s.setFMUstate(state)
    assert s.getReal([0, VR["p"]]) == [0.3, 1.1e4]
    assert s.getReal(VR_OUT) == at_03
    assert s.getRealStatus(fmi2LastSuccessfulTime) == 0.1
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
    assert other.getRealStatus(fmi2LastSuccessfulTime) == 0.1
    other.doStep(0.1, 0.1)
    for x in (s, other):
        x.terminate()
        x.freeInstance()


def test_get_fmu_state_updates_a_state_in_place(unzipped):
    s = new_slave(unzipped)
    s.setReal([0], [0.3])
    state = s.getFMUstate()
    s.setReal([0], [0.9])
    at_09 = s.getReal(VR_OUT)
    pointer = state.value
    assert s.fmi2GetFMUstate(s.component, ctypes.byref(state)) == 0  # *state != NULL: that state, updated
    assert state.value == pointer
    s.setReal([0], [0.1])
    s.setFMUstate(state)
    assert s.getReal(VR_OUT) == at_09
    s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()


def test_states_carry_fmi2s_error_state(unzipped):
    """A state saved before an fmi2Error takes the instance out of the error state; one
    saved in it puts the instance back there."""
    from fmpy.fmi1 import FMICallException

    s = new_slave(unzipped)
    s.setReal([0], [0.4])
    good = s.getFMUstate()
    with pytest.raises(FMICallException):
        s.setReal([0], [math.nan])
    bad = s.getFMUstate()  # allowed in the error state
    with pytest.raises(FMICallException):
        s.doStep(0.0, 0.1)
    s.setFMUstate(good)
    s.doStep(0.0, 0.1)
    assert s.getReal([0]) == [0.4]
    s.setFMUstate(bad)
    with pytest.raises(FMICallException) as e:
        s.doStep(0.1, 0.1)
    assert e.value.status == FMI2_ERROR
    s.setFMUstate(good)
    for st in (good, bad):
        s.freeFMUstate(st)
    s.terminate()
    s.freeInstance()


# ---------------------------------------------------------------------------- the law's edges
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
    """The slave is tubefold.joint.JointLaw on the tables it carries: bit for bit, at
    pressures from slack to the largest."""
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
    ps = [PRESSURES[k % len(PRESSURES)] for k in range(len(phis))]
    s = new_slave(unzipped, partition=partition, **params)
    got = step_series(s, phis, ps=ps)
    s.terminate()
    s.freeInstance()
    assert_the_joint_law(got, law, phis, ps)
    assert_the_joint_law(got, law_of(dict(partition=partition, **params)), phis, ps)  # and from_tube's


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
