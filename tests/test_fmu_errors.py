"""TubeKink.fmu: bad input gets a status and a reason, never a crash or a NaN.

What a user of fmpy sees (fmu_src/README.md, "Statuses"): the call that brings a bad
value fails with fmi2Error (fmpy raises FMICallException) and logs one message naming
the variable and the value; the value is not stored; the instance is in FMI 2.0's error
state until fmi2Reset (or fmi2SetFMUstate of a state saved before).  Inputs outside the
domain are taken; the step and the outputs read there return fmi2Discard with the
reason, the outputs being those at the nearest end of the domain.  test_fmu_statuses.py
compares every status with TubeKinkNative.fmu's, case by case.
"""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from support import FMI2_DISCARD, FMI2_ERROR, FMU_OUTPUTS, FMUInstance, assert_close, fmu_reference
from support import fmu_value_references

VR = fmu_value_references()


def Logged(unzipped, name="err", init_params=None, phi=None, init=True):
    """An instance with logging on and ``init_params`` set (support.FMUInstance)."""
    return FMUInstance(unzipped, name, init=init, phi=phi, **(init_params or {}))


@pytest.fixture(scope="module")
def unzipped(tubekink_unzipped):
    return tubekink_unzipped


def fails(call, status=FMI2_ERROR):
    """``call()`` raises fmpy's FMICallException with ``status``."""
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == status, e.value


def in_error_state(f):
    """The instance is in FMI 2.0's error state: a step and a setter are refused, the
    getters still answer (finite values)."""
    fails(lambda: f.s.doStep(0.0, 1e-3))
    fails(lambda: f.s.setReal([VR["phi"]], [0.1]))
    assert all(m.startswith(("fmi2DoStep: illegal call sequence: not allowed in Error",
                             "fmi2SetReal: illegal call sequence: not allowed in Error")) for _, m in f.messages)
    f.messages.clear()


def works_after_reset(f, params=None, phi=0.6):
    """fmi2Reset makes the instance new: a good start and step give the law."""
    f.s.reset()
    f.start(params or {})
    got = f.step(phi)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([phi], **(params or {})))
    assert f.messages == []


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=repr)
def test_non_finite_phi_is_an_error(unzipped, bad):
    f = Logged(unzipped)
    f.step(0.4)
    before = f.outputs()
    f.messages.clear()
    fails(lambda: f.s.setReal([VR["phi"]], [bad]))
    f.one_error("fmi2SetReal", "phi", repr(bad), "not a finite number", "phi unchanged")
    assert f.s.getReal([VR["phi"]]) == [0.4]  # not stored
    assert f.outputs() == before  # the getters answer in the error state
    in_error_state(f)
    works_after_reset(f, phi=-0.8)
    f.close()


@pytest.mark.parametrize("phi", [math.nextafter(math.pi / 2, 4.0), -1.6, 10.0, 1e308])
def test_phi_beyond_the_domain_discards_the_step(unzipped, phi):
    """phi is taken (fmi2OK); the step is discarded (StepFailed, fmi2Terminated) and the
    outputs, those at the nearest end of the domain, come with fmi2Discard."""
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    f = Logged(unzipped)
    f.step(0.4, t=0.0)
    good = f.s.getFMUstate()
    f.s.setReal([VR["phi"]], [phi])
    assert f.messages == [] and f.s.getReal([VR["phi"]]) == [phi]
    fails(lambda: f.s.doStep(1e-3, 1e-3), FMI2_DISCARD)
    assert [st for st, _ in f.messages] == [FMI2_DISCARD]
    assert f"phi = {phi!r} rad is outside the domain |phi| <= 1.5707963267948966 rad" in f.messages[0][1]
    assert f.s.getBooleanStatus(fmi2Terminated) is True
    assert f.s.getRealStatus(fmi2LastSuccessfulTime) == 1e-3
    f.messages.clear()
    fails(lambda: f.s.getReal(f.out), FMI2_DISCARD)
    f.s.setFMUstate(good)  # the master goes back and steps again
    assert f.s.getBooleanStatus(fmi2Terminated) is False
    got = f.step(-0.8, t=1e-3)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([-0.8]))
    f.s.freeFMUstate(good)
    f.close()


def test_outputs_beyond_the_domain_are_those_at_its_end(unzipped):
    import ctypes

    f = Logged(unzipped, init_params={"partition": 1})  # straight, L/R0 = 46: the domain ends at 1.5242 rad
    end = f.step(1.5241772311405197)
    f.s.setReal([VR["phi"]], [1.53])
    values = (ctypes.c_double * len(f.out))()
    status = f.s.dll.fmi2GetReal(f.s.component, (ctypes.c_uint * len(f.out))(*f.out), len(f.out), values)
    assert status == FMI2_DISCARD and list(values) == list(end.values())
    msg = f.messages[-1][1]
    assert "phi = 1.53 rad is outside the domain" in msg and "straight" in msg and "L/R0 = 46.0" in msg
    assert "the outputs are those at phi = 1.5241772311405197 rad" in msg
    f.s.freeInstance()


def test_phi_outside_the_domain_at_initialization(unzipped):
    f = Logged(unzipped, init_params={"partition": 1}, phi=1.55)  # fine for pi/2, not for straight L/R0=46
    assert f.messages == []  # taken; the domain is the step's business
    fails(lambda: f.s.doStep(0.0, 1e-3), FMI2_DISCARD)
    assert "phi = 1.55 rad" in f.messages[-1][1] and "straight" in f.messages[-1][1]
    f.close()


@pytest.mark.parametrize("name", ["R0", "L", "phi_reg"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, -math.inf], ids=repr)
def test_bad_parameter_is_an_error(unzipped, name, bad):
    f = Logged(unzipped, init=False)
    default = f.s.getReal([VR[name]])[0]
    fails(lambda: f.s.setReal([VR[name]], [bad]))
    why = "not a finite number" if not math.isfinite(bad) else "outside its range"
    f.one_error(f"fmi2SetReal: {name} = {bad!r}", why, f"({name} unchanged)")
    assert f.s.getReal([VR[name]]) == [default]
    fails(lambda: f.s.exitInitializationMode())  # the error state: only getters, reset, states
    f.one_error("illegal call sequence: not allowed in Error")
    works_after_reset(f, {name: default * 1.5})
    f.close()


@pytest.mark.parametrize("p", [0.0, -1.0, 1e-300, 1e12])
def test_any_finite_pressure_is_taken(unzipped, p):
    f = Logged(unzipped, init_params={"p": p})
    got = f.step(0.6)
    assert f.messages == [] and f.s.getReal([VR["p"]]) == [p]
    assert got["M"] == (0.0 if p <= 0.0 else pytest.approx(fmu_reference([0.6], p=p)["M"][0], rel=1e-9))
    f.close()


def test_a_good_value_after_an_error_needs_a_reset(unzipped):
    f = Logged(unzipped, init=False)
    fails(lambda: f.s.setReal([VR["R0"]], [-5.0]))
    f.one_error("R0 = -5.0")
    fails(lambda: f.s.setReal([VR["R0"]], [0.05]))
    f.one_error("illegal call sequence: not allowed in Error")
    works_after_reset(f, {"R0": 0.05})
    f.close()


@pytest.mark.parametrize("partition", [0, 2])
def test_tube_too_short_for_the_kink(unzipped, partition):
    f = Logged(unzipped, init_params={"partition": partition, "L": 0.1}, init=False)  # L/R0 = 3.3 < 2 pi
    fails(lambda: f.s.exitInitializationMode())
    f.one_error("fmi2ExitInitializationMode", "L = 0.1", "too short", "6.28")
    fails(lambda: f.s.getReal(f.out))  # no law to read: every read says why
    f.one_error("too short")
    in_error_state(f)
    works_after_reset(f, {"partition": partition, "L": 0.2}, phi=1.5)
    f.close()


def test_fmpy_simulate_fmu_raises_on_parameters_that_do_not_fit(tubekink_fmu):
    """As with TubeKinkNative.fmu: simulate_fmu raises, with the reason in the log."""
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as e:
        simulate_fmu(str(tubekink_fmu), start_values={"L": 0.1}, stop_time=0.01, output_interval=1e-3)
    assert e.value.status == FMI2_ERROR and "fmi2ExitInitializationMode" in str(e.value)


def test_short_tube_shrinks_the_straight_domain(unzipped):
    f = Logged(unzipped, init_params={"partition": 1, "L": 0.1})  # domain L/(4 R0) = 0.833
    assert f.messages == []
    got = f.step(0.8)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([0.8], partition=1, L=0.1))
    f.s.setReal([VR["phi"]], [0.9])
    fails(lambda: f.s.doStep(1e-3, 1e-3), FMI2_DISCARD)
    assert "phi = 0.9 rad" in f.messages[-1][1] and "0.833" in f.messages[-1][1]
    f.close()


def test_straight_tube_too_short_for_phi_reg(unzipped):
    f = Logged(unzipped, init_params={"partition": 1, "L": 1e-4}, init=False)  # domain 8.3e-4 rad < phi_reg
    fails(lambda: f.s.exitInitializationMode())
    f.one_error("phi_reg = 0.001", "L = 0.0001", "straight", "below the end of the domain")
    f.s.freeInstance()


@pytest.mark.parametrize("bad", [3, -1, 99, 2**31 - 1])
def test_unknown_partition(unzipped, bad):
    f = Logged(unzipped, init=False)
    fails(lambda: f.s.setInteger([VR["partition"]], [bad]))
    f.one_error(f"partition = {bad}", "partition unchanged")
    assert f.s.getInteger([VR["partition"]]) == [0]
    f.s.freeInstance()


def test_phi_reg_beyond_the_domain(unzipped):
    f = Logged(unzipped, init=False)
    fails(lambda: f.s.setReal([VR["phi_reg"]], [1.6]))
    f.one_error("phi_reg = 1.6")
    f.s.freeInstance()


def test_fixed_parameter_in_step_mode_is_an_error(unzipped):
    f = Logged(unzipped)
    fails(lambda: f.s.setReal([VR["R0"]], [0.05]))
    f.one_error("R0", "illegal call sequence", "fixed parameter")
    assert f.s.getReal([VR["R0"]]) == [0.03]
    f.s.reset()
    f.start({})
    fails(lambda: f.s.setInteger([VR["partition"]], [2]))
    f.one_error("partition", "illegal call sequence", "fixed parameter")
    assert f.s.getInteger([VR["partition"]]) == [0]
    f.s.freeInstance()


@pytest.mark.parametrize("call, words", [
    (lambda s: s.setReal([99], [1.0]), ("fmi2SetReal", "no variable with valueReference 99")),
    (lambda s: s.setReal([VR["M"]], [1.0]), ("M is an output",)),
    (lambda s: s.setReal([VR["dV_dphi"]], [1.0]), ("dV_dphi is an output",)),
    (lambda s: s.getReal([99]), ("fmi2GetReal", "99")),
    (lambda s: s.getInteger([5]), ("fmi2GetInteger", "Q_star (valueReference 5) is not an Integer variable")),
    (lambda s: s.setBoolean([0], [True]), ("fmi2SetBoolean", "has none")),
    (lambda s: s.getString([0]), ("fmi2GetString", "has none")),
    (lambda s: s.doStep(0.0, -1.0), ("communicationStepSize = -1.0 s",)),
    (lambda s: s.doStep(0.0, 0.0), ("communicationStepSize = 0.0 s",)),
    (lambda s: s.enterInitializationMode(), ("illegal call sequence: not allowed in StepComplete",)),
])
def test_host_misuse_is_an_error_with_its_reason(unzipped, call, words):
    f = Logged(unzipped)
    fails(lambda: call(f.s))
    f.one_error(*words)
    in_error_state(f)
    works_after_reset(f)
    f.close()


def test_do_step_before_initialization(unzipped):
    f = Logged(unzipped, init=False)
    fails(lambda: f.s.doStep(0.0, 1e-3))
    f.one_error("fmi2DoStep", "illegal call sequence: not allowed in InitializationMode")
    f.s.freeInstance()


def test_simulate_fmu_stops_on_phi_beyond_the_domain(tubekink_fmu, native_fmu):
    """fmpy's simulate_fmu stops at the discarded step and raises at the outputs read
    there (fmi2Discard), as with TubeKinkNative.fmu."""
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    signal = np.array([(0.0, 0.0), (0.5, 1.0), (0.5, 3.0), (1.0, 3.0)], dtype=[("time", float), ("phi", float)])
    for fmu in (tubekink_fmu, native_fmu):
        with pytest.raises(FMICallException) as e:
            simulate_fmu(str(fmu), fmi_type="CoSimulation", input=signal, output=["phi", "M"], stop_time=1.0,
                         output_interval=1e-2, start_values={"p": 6900.0})
        assert e.value.status == FMI2_DISCARD and "fmi2GetReal" in str(e.value), fmu.name


# ---------------------------------------------------------------------------- FMU states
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
    """fmi2Error, no state made; a good state saved before takes the instance back."""
    f = Logged(unzipped)
    f.step(0.4)
    good = f.s.getFMUstate()
    data = _damaged(_serialized(f), kind, unzipped[0])
    f.messages.clear()
    fails(lambda: f.s.deSerializeFMUstate(data))
    f.one_error(*words)
    f.s.setFMUstate(good)
    got = f.step(0.6)
    assert_close({k: [v] for k, v in got.items()}, fmu_reference([0.6]))
    f.s.freeFMUstate(good)
    f.close()


def test_a_header_of_impossible_fields_is_an_error(unzipped):
    """The layer's fields of a serialized state (mode, flags, times, inputs) are checked:
    bytes with a valid CRC but a mode that is none or several, or a NaN time, are refused."""
    import struct
    import zlib

    f = Logged(unzipped)
    f.step(0.4)
    data = _serialized(f)
    guid_len = len(unzipped[0].guid)
    layer = 16 + guid_len + 8  # magic, GUID, payload length
    for offset, field in ((0, struct.pack("<i", 0)), (0, struct.pack("<i", 6)), (4, struct.pack("<i", 2)),
                          (8, struct.pack("<d", math.nan)), (40, struct.pack("<d", math.inf))):
        bad = bytearray(data)
        bad[layer + offset:layer + offset + len(field)] = field
        bad[-4:] = struct.pack("<I", zlib.crc32(bytes(bad[:-4])))
        fails(lambda: f.s.deSerializeFMUstate(bytes(bad)))
        f.one_error("fmi2DeSerializeFMUstate", "header")
    f.s.freeInstance()


def test_set_fmu_state_null_or_freed_is_an_error(unzipped):
    f = Logged(unzipped)
    f.step(0.4)
    good = f.s.getFMUstate()
    f.messages.clear()
    fails(lambda: f.s.setFMUstate(None))  # ctypes passes NULL
    f.one_error("fmi2SetFMUstate", "NULL")
    import ctypes

    state = f.s.getFMUstate()
    freed = ctypes.c_void_p(state.value)
    f.s.freeFMUstate(state)  # and the host's copy is NULL now (FMI 2.0)
    assert state.value is None
    fails(lambda: f.s.setFMUstate(freed))
    f.one_error("fmi2SetFMUstate", "not an FMU state")
    f.s.setFMUstate(good)
    f.step(0.5)
    f.s.freeFMUstate(good)
    f.close()


def test_a_good_state_survives_serialization_after_errors(unzipped):
    f = Logged(unzipped, init_params={"partition": 2})
    at = f.step(1.3)
    data = _serialized(f)
    f.messages.clear()
    fails(lambda: f.s.deSerializeFMUstate(data[:-1]))
    f.one_error("length")
    state = f.s.deSerializeFMUstate(data)
    f.s.setFMUstate(state)
    f.s.freeFMUstate(state)
    assert f.outputs() == list(at.values())
    f.step(1.2, t=1e-3)
    f.close()


def test_terminated_after_a_discard_and_clear_after_a_restored_state(unzipped):
    """fmi2Terminated (fmi2GetBooleanStatus) is true after a discarded step; a state
    saved before restores it with the rest, as in TubeKinkNative.fmu."""
    from fmpy.fmi2 import fmi2Terminated

    f = Logged(unzipped)
    f.step(0.4)
    assert f.s.getBooleanStatus(fmi2Terminated) is False
    good = f.s.getFMUstate()
    f.s.setReal([VR["p"]], [5e12])
    fails(lambda: f.s.doStep(1e-3, 1e-3), FMI2_DISCARD)
    assert f.s.getBooleanStatus(fmi2Terminated) is True
    f.s.setFMUstate(good)
    assert f.s.getBooleanStatus(fmi2Terminated) is False
    f.step(0.5, t=1e-3)
    f.s.freeFMUstate(good)
    f.close()


NULL_HOST = textwrap.dedent("""
    import sys
    from tubefold.deploy.fmu import FMU
    s = FMU(sys.argv[1], unzipdir=sys.argv[2]).slave("null")
    def start():
        s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    start()
    lib, c = s.dll, s.component
    for name in ("fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2SetInteger", "fmi2GetBoolean",
                 "fmi2SetBoolean", "fmi2GetString", "fmi2SetString"):
        print(name, getattr(lib, name)(c, None, 1, None))
        lib.fmi2Reset(c); start()
    print("fmi2GetRealStatus", lib.fmi2GetRealStatus(c, 2, None))
    lib.fmi2Reset(c); start()
    print("fmi2GetBooleanStatus", lib.fmi2GetBooleanStatus(c, 3, None))
    lib.fmi2Reset(c); start()
    print("fmi2DoStep on NULL", lib.fmi2DoStep(None, 0.0, 1e-3, 0))
    s.setReal([0], [0.5]); s.doStep(0.0, 1e-3)
    print("M", s.getReal([1])[0])
    s.terminate(); s.freeInstance()
""")


def test_null_arrays_and_instances_are_errors_not_crashes(tubekink_fmu, tmp_path):
    """Raw FMI calls with NULL arrays or a NULL instance (pythonfmu's wrapper would
    dereference them): fmi2Error, and the instance goes on after fmi2Reset.  In a
    subprocess host."""
    res = subprocess.run([sys.executable, "-c", NULL_HOST, str(tubekink_fmu), str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    lines = dict(line.rsplit(" ", 1) for line in res.stdout.splitlines() if not line.startswith("["))  # not fmpy's log
    assert float(lines.pop("M")) == pytest.approx(fmu_reference([0.5])["M"][0], rel=1e-9)
    assert len(lines) == 11 and set(lines.values()) == {str(FMI2_ERROR)}, lines


def test_outputs_stay_finite_through_every_error(unzipped):
    """After every refusal above, what the getters return is finite."""
    f = Logged(unzipped)
    for call in (lambda: f.s.setReal([VR["phi"]], [math.nan]), lambda: f.s.setReal([VR["R0"]], [math.inf]),
                 lambda: f.s.setReal([VR["p"]], [-math.inf])):
        f.s.reset()
        f.start({})
        f.step(1.1)
        fails(call)
        assert all(np.isfinite(f.s.getReal([VR[n] for n in FMU_OUTPUTS])))
    f.s.freeInstance()
