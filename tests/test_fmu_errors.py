"""TubeKink.fmu: bad input never crashes the host and never yields NaN.

pythonfmu 0.7.0 returns fmi2OK from fmi2SetReal/fmi2SetInteger/fmi2ExitInitialization
Mode unless the slave raises, and a raise becomes fmi2Fatal with the slave freed.  So the
contract tested here (fmu_src/README.md, "Errors"): the call that brings a bad value
logs one fmi2Error message naming the variable and the value, the previous good value
is kept (outputs finite), fmi2DoStep returns fmi2Discard while the rejection is pending,
and a good value makes the instance work again (for fixed parameters: in
initialization mode, or after fmi2Reset).
"""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from support import FMI2_ERROR, FMUInstance, assert_close, fmu_reference, fmu_value_references

VR = fmu_value_references()


def Logged(unzipped, name="err", init_params=None, phi=None, init=True):
    """An instance with logging on and ``init_params`` set (support.FMUInstance)."""
    return FMUInstance(unzipped, name, init=init, phi=phi, **(init_params or {}))


@pytest.fixture(scope="module")
def unzipped(tubekink_unzipped):
    return tubekink_unzipped


BAD_PHI = [math.nan, math.inf, -math.inf, math.nextafter(math.pi / 2, 4.0), -1.6, 10.0, 1e308]


@pytest.mark.parametrize("bad", BAD_PHI, ids=repr)
def test_bad_phi_in_step_mode(unzipped, bad):
    f = Logged(unzipped)
    f.step(0.4)
    before = f.outputs()
    f.messages.clear()
    f.s.setReal([VR["phi"]], [bad])  # no exception: fmi2OK
    f.one_error("phi", repr(bad))
    assert f.outputs() == before  # previous good phi kept
    assert f.s.getReal([VR["phi"]]) == [0.4]
    f.assert_discard()
    f.assert_discard()  # still pending, no new message
    assert f.messages == []
    got = f.step(-0.8)  # recovered
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([-0.8]))
    assert f.messages == []
    f.close()


def test_phi_beyond_the_straight_domain(unzipped):
    f = Logged(unzipped, init_params={"partition": 1})  # L/R0 = 46: domain ends at 1.5242 rad
    f.step(1.52)
    f.s.setReal([VR["phi"]], [1.53])
    msg = f.one_error("phi = 1.53", "straight", "1.524")
    assert "46" in msg
    f.assert_discard()
    f.step(1.5)
    f.close()


def test_bad_phi_in_initialization_mode(unzipped):
    f = Logged(unzipped, phi=math.nan)
    f.one_error("phi = nan")
    assert f.s.getReal([VR["phi"]]) == [0.0]
    f.assert_discard()
    f.step(0.3)
    f.close()


def test_phi_outside_the_domain_at_initialization(unzipped):
    f = Logged(unzipped, init_params={"partition": 1}, phi=1.55)  # fine for pi/2, not for straight L/R0=46
    f.one_error("phi = 1.55", "initialization", "straight")
    f.assert_discard()
    f.step(1.0)
    f.close()


@pytest.mark.parametrize("name", ["p", "R0", "L", "phi_reg"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, -math.inf], ids=repr)
def test_bad_parameter(unzipped, name, bad):
    f = Logged(unzipped, init=False)
    default = f.s.getReal([VR[name]])[0]
    f.s.setReal([VR[name]], [bad])
    f.one_error(f"{name} = {bad!r}")
    assert f.s.getReal([VR[name]]) == [default]
    f.s.exitInitializationMode()
    assert f.messages == []  # one message per bad value
    f.outputs()
    f.assert_discard()
    # fixed parameters cannot change in step mode; fmi2Reset makes the instance new
    f.s.reset()
    f.start({name: default * 1.5})
    got = f.step(0.6)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([0.6], **{name: default * 1.5}))
    f.close()


def test_bad_then_good_parameter_in_initialization_mode(unzipped):
    f = Logged(unzipped, init=False)
    f.s.setReal([VR["p"]], [-5.0])
    f.one_error("p = -5.0")
    f.s.setReal([VR["p"]], [5000.0])
    f.s.exitInitializationMode()
    got = f.step(0.6)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([0.6], p=5000.0))
    assert f.messages == []
    f.close()


@pytest.mark.parametrize("partition", [0, 2])
def test_tube_too_short_for_the_kink(unzipped, partition):
    f = Logged(unzipped, init_params={"partition": partition, "L": 0.1})  # L/R0 = 3.3 < 2 pi
    f.one_error("L = 0.1", "too short", "6.28")
    assert f.outputs() == [0.0] * 6
    f.assert_discard()
    f.s.setReal([VR["phi"]], [0.2])
    f.assert_discard()  # a parameter problem: phi does not clear it
    f.s.reset()
    f.start({"partition": partition, "L": 0.2})
    f.step(1.5)
    f.close()


def test_short_tube_shrinks_the_straight_domain(unzipped):
    f = Logged(unzipped, init_params={"partition": 1, "L": 0.1})  # domain L/(4 R0) = 0.833
    assert f.messages == []
    got = f.step(0.8)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([0.8], partition=1, L=0.1))
    f.s.setReal([VR["phi"]], [0.9])
    f.one_error("phi = 0.9", "0.833")
    f.assert_discard()
    f.close()


def test_straight_tube_too_short_for_phi_reg(unzipped):
    f = Logged(unzipped, init_params={"partition": 1, "L": 1e-4})  # domain 8.3e-4 rad < phi_reg
    f.one_error("phi_reg = 0.001", "L = 0.0001", "straight", "below the end of the domain")
    f.assert_discard()
    f.close()


@pytest.mark.parametrize("bad", [3, -1, 99, 2**31 - 1])
def test_unknown_partition(unzipped, bad):
    f = Logged(unzipped, init=False)
    f.s.setInteger([VR["partition"]], [bad])
    f.one_error(f"partition = {bad}")
    assert f.s.getInteger([VR["partition"]]) == [0]
    f.s.exitInitializationMode()
    f.assert_discard()
    f.close()


def test_phi_reg_beyond_the_domain(unzipped):
    f = Logged(unzipped, init_params={"phi_reg": 1.6})
    f.one_error("phi_reg = 1.6")
    f.assert_discard()
    f.close()


def test_fixed_parameter_in_step_mode_is_ignored(unzipped):
    f = Logged(unzipped)
    f.s.setReal([VR["p"]], [1.0e4])
    f.one_error("p = 10000.0", "fixed")
    f.s.setInteger([VR["partition"]], [2])
    f.one_error("partition = 2", "fixed")
    assert f.s.getReal([VR["p"]]) == [6900.0] and f.s.getInteger([VR["partition"]]) == [0]
    got = f.step(0.5)  # not blocked: the law is unchanged
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([0.5]))
    f.close()


def test_host_misuse_is_logged_not_fatal(unzipped):
    f = Logged(unzipped)
    f.s.setReal([99], [1.0])
    f.one_error("99")
    f.s.setReal([VR["M"]], [1.0])
    f.one_error("M = 1.0", "output")
    assert f.s.getReal([99]) == [0.0]
    f.one_error("99")
    assert f.s.getInteger([5]) == [0]
    f.one_error("5")
    f.step(0.2)
    f.close()


def test_do_step_before_initialization_and_negative_step(unzipped):
    from fmpy.fmi1 import FMICallException

    f = Logged(unzipped, init=False)
    f.assert_discard()
    f.one_error("fmi2DoStep", "fmi2ExitInitializationMode")
    f.s.exitInitializationMode()
    with pytest.raises(FMICallException):
        f.s.doStep(0.0, -1.0)
    f.one_error("communicationStepSize = -1.0")
    f.step(0.1)
    f.close()


def test_simulate_fmu_stops_cleanly_on_a_bad_input(tubekink_fmu):
    from fmpy import simulate_fmu

    signal = np.array([(0.0, 0.0), (0.5, 1.0), (0.5, 3.0), (1.0, 3.0)], dtype=[("time", float), ("phi", float)])
    res = simulate_fmu(str(tubekink_fmu), input=signal, output=["phi", "M"], stop_time=1.0, output_interval=1e-2)
    assert np.all(np.isfinite(res["M"]))
    assert res["time"][-1] <= 0.51  # stopped at the last good step (fmi2Terminated after the discard)


# ---------------------------------------------------------------------------- FMU states
def _call_error(f, call, *words):
    """``call()`` fails with fmi2Error and logs one message holding ``words``; the
    instance goes on working (a good step, outputs right)."""
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == FMI2_ERROR
    f.one_error(*words)
    got = f.step(0.6)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([0.6]))
    assert f.messages == []


def _serialized(f):
    state = f.s.getFMUstate()
    data = f.s.serializeFMUstate(state)
    f.s.freeFMUstate(state)
    return data


def _damaged(data: bytes, kind: str, md) -> bytes:
    if kind == "garbage":
        return b"not a state at all, just some bytes" * 3
    if kind == "empty":
        return b""
    if kind == "truncated":
        return data[:-5]
    if kind == "flipped":  # one byte of the payload
        k = len(data) // 2
        return data[:k] + bytes([data[k] ^ 0x01]) + data[k + 1:]
    if kind == "other build":  # the header names another GUID
        guid = md.guid.encode()
        return data.replace(guid, guid[:-2] + (b"0}" if guid[-2:-1] != b"0" else b"1}"), 1)
    raise ValueError(kind)


@pytest.mark.parametrize("kind, words", [
    ("garbage", ("fmi2DeSerializeFMUstate", "not a serialized TubeKink state")),
    ("empty", ("fmi2DeSerializeFMUstate", "not a serialized TubeKink state")),
    ("truncated", ("fmi2DeSerializeFMUstate", "length")),
    ("flipped", ("fmi2DeSerializeFMUstate", "CRC-32")),
    ("other build", ("fmi2DeSerializeFMUstate", "another build")),
])
def test_deserializing_bad_bytes_is_an_error(unzipped, kind, words):
    f = Logged(unzipped)
    f.step(0.4)
    data = _damaged(_serialized(f), kind, unzipped[0])
    f.messages.clear()
    _call_error(f, lambda: f.s.deSerializeFMUstate(data), *words)
    f.close()


def test_set_fmu_state_null_or_freed_is_an_error(unzipped):
    f = Logged(unzipped)
    f.step(0.4)
    f.messages.clear()
    _call_error(f, lambda: f.s.setFMUstate(None), "fmi2SetFMUstate", "NULL")  # ctypes passes NULL
    state = f.s.getFMUstate()
    f.s.freeFMUstate(state)
    _call_error(f, lambda: f.s.setFMUstate(state), "fmi2SetFMUstate", "not an FMU state")
    f.close()


def test_a_good_state_survives_serialization_after_errors(unzipped):
    f = Logged(unzipped, init_params={"partition": 2})
    at = f.step(1.3)
    data = _serialized(f)
    f.messages.clear()
    _call_error(f, lambda: f.s.deSerializeFMUstate(data[:-1]), "length")
    state = f.s.deSerializeFMUstate(data)
    f.s.setFMUstate(state)
    f.s.freeFMUstate(state)
    assert f.outputs() == list(at.values())
    f.close()


def test_terminated_clears_after_a_good_step(unzipped):
    """fmi2Terminated (fmi2GetBooleanStatus) is true after a discarded step and false
    again after a good one, as in TubeKinkNative.fmu."""
    from fmpy.fmi2 import fmi2Terminated

    f = Logged(unzipped)
    f.step(0.4)
    assert f.s.getBooleanStatus(fmi2Terminated) is False
    f.s.setReal([VR["phi"]], [math.nan])
    f.assert_discard()
    assert f.s.getBooleanStatus(fmi2Terminated) is True
    f.step(0.5, t=1e-3)
    assert f.s.getBooleanStatus(fmi2Terminated) is False
    f.close()


NULL_HOST = textwrap.dedent("""
    import sys
    from tubefold.deploy.fmu import FMU
    s = FMU(sys.argv[1], unzipdir=sys.argv[2]).slave("null")
    s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    lib, c = s.dll, s.component
    for name in ("fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2SetInteger", "fmi2GetBoolean",
                 "fmi2SetBoolean", "fmi2GetString", "fmi2SetString"):
        print(name, getattr(lib, name)(c, None, 1, None))
    print("fmi2GetRealStatus", lib.fmi2GetRealStatus(c, 2, None))
    print("fmi2GetBooleanStatus", lib.fmi2GetBooleanStatus(c, 3, None))
    print("fmi2DoStep on NULL", lib.fmi2DoStep(None, 0.0, 1e-3, 0))
    s.setReal([0], [0.5]); s.doStep(0.0, 1e-3)
    print("M", s.getReal([1])[0])
    s.terminate(); s.freeInstance()
""")


def test_null_arrays_and_instances_are_errors_not_crashes(tubekink_fmu, tmp_path):
    """Raw FMI calls with NULL arrays or a NULL instance (pythonfmu's wrapper would
    dereference them): fmi2Error, and the instance goes on.  In a subprocess host."""
    res = subprocess.run([sys.executable, "-c", NULL_HOST, str(tubekink_fmu), str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    lines = dict(line.rsplit(" ", 1) for line in res.stdout.splitlines() if not line.startswith("["))  # not fmpy's log
    assert float(lines.pop("M")) == pytest.approx(fmu_reference([0.5])["M"][0], rel=1e-9)
    assert len(lines) == 11 and set(lines.values()) == {str(FMI2_ERROR)}, lines
