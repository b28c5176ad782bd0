"""TubeKink.fmu in a second, independent master: libcosim (Open Simulation Platform)
through libcosimpy, two instances in one execution, phi and the pressure p set between
steps, results equal to fmpy's and to the library's JointLaw bit for bit."""
from __future__ import annotations

import math

import numpy as np
import pytest

from support import FMU_OUTPUTS as OUTPUTS
from support import (FMUInstance, assert_close, fmu_reference, fmu_value_references, native_joint_law,
                     native_outputs, unzip_fmu)

libcosimpy = pytest.importorskip("libcosimpy")

VR = fmu_value_references()
VR_OUT = [VR[n] for n in OUTPUTS]

STEP_NS = 1_000_000  # 1 ms
PARAMS = {
    "a": dict(p=6900.0, R0=0.03, L=1.38, partition=0, phi_reg=1e-3),
    "b": dict(p=2.5e4, R0=0.05, L=0.8, partition=1, phi_reg=5e-3),
}


def phi_series(n: int, amp: float, sign: float) -> np.ndarray:
    k = np.arange(n)
    return sign * amp * np.sin(0.05 * k) * (0.8 + 0.2 * np.cos(0.013 * k))  # |phi| <= amp


def p_series(n: int, p0: float) -> np.ndarray:
    """An inflation: slack (p < 0) at first, then up to about 1.3 p0."""
    k = np.arange(n)
    return p0 * (1.3 * (1.0 - np.exp(-k / 80.0)) - 0.1)


def new_execution(fmu, params: dict):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(STEP_NS)
    idx = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu.resolve()), instance_name=name))
           for name in params}
    assert sorted(idx.values()) == list(range(len(params))), libcosimpy._internal.get_last_error_message()
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx[next(iter(params))])}
    assert vr == VR
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    for name, values in params.items():
        for k, v in values.items():
            if k == "partition":
                ex.integer_initial_value(idx[name], vr[k], v)
            else:
                ex.real_initial_value(idx[name], vr[k], v)
    return ex, idx, obs, man


def test_two_instances_in_one_execution_equal_fmpy(tubekink_fmu, tmp_path):
    ex, idx, obs, man = new_execution(tubekink_fmu, PARAMS)
    n = 600
    phis = {"a": phi_series(n, 1.5, 1.0), "b": phi_series(n, 1.4, -1.0)}
    ps = {name: p_series(n, params["p"]) for name, params in PARAMS.items()}
    cosim = {name: {o: [] for o in OUTPUTS} for name in PARAMS}
    for k in range(n):
        for name in PARAMS:
            man.slave_real_values(idx[name], [VR["phi"], VR["p"]], [float(phis[name][k]), float(ps[name][k])])
        assert ex.step(1)
        for name in PARAMS:
            assert obs.last_real_values(idx[name], [VR["phi"], VR["p"]]) == [float(phis[name][k]),
                                                                             float(ps[name][k])]
            for o, v in zip(OUTPUTS, obs.last_real_values(idx[name], VR_OUT)):
                cosim[name][o].append(v)

    unzipped = unzip_fmu(tubekink_fmu, tmp_path / "fmpy")
    for name, params in PARAMS.items():
        s = FMUInstance(unzipped, "fmpy_" + name, **params).s
        fm = {o: [] for o in OUTPUTS}
        for k in range(n):
            s.setReal([VR["phi"], VR["p"]], [float(phis[name][k]), float(ps[name][k])])
            s.doStep(k * 1e-3, 1e-3)
            for o, v in zip(OUTPUTS, s.getReal(VR_OUT)):
                fm[o].append(v)
        s.terminate()
        s.freeInstance()
        for o in OUTPUTS:
            np.testing.assert_array_equal(cosim[name][o], fm[o], err_msg=f"{name}.{o}")  # bit for bit
        law = native_joint_law(params["partition"], params["p"], params["R0"], params["L"], params["phi_reg"])
        want = np.array([native_outputs(law, float(phi), float(p)) for phi, p in zip(phis[name], ps[name])])
        for j, o in enumerate(OUTPUTS):
            np.testing.assert_array_equal(cosim[name][o], want[:, j], err_msg=f"{name}.{o}")
        # and the independent reference (KinkLaw), scaled by p where the tube is held round
        held = ps[name] > 0
        ref = fmu_reference(phis[name][held], **params)
        for o in ("M", "Q", "dM_dphi"):
            ref[o] = ref[o] * ps[name][held] / params["p"]
        assert_close({o: np.asarray(v)[held] for o, v in cosim[name].items()}, ref)


def test_bad_input_fails_the_step(tubekink_fmu):
    """NaN: fmi2Error from fmi2SetReal, so libcosim fails the step (and the instance,
    in FMI 2.0's error state, takes no more steps)."""
    ex, idx, obs, man = new_execution(tubekink_fmu, {"a": PARAMS["a"]})
    man.slave_real_values(idx["a"], [VR["phi"]], [0.7])
    assert ex.step(1)
    m = obs.last_real_values(idx["a"], [VR["M"]])[0]
    assert m == pytest.approx(fmu_reference([0.7], **PARAMS["a"])["M"][0], rel=1e-9)
    man.slave_real_values(idx["a"], [VR["phi"]], [math.nan])
    assert not ex.step(1)
    assert not ex.step(1)
