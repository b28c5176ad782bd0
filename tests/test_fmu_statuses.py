"""TubeKink.fmu answers as TubeKinkNative.fmu does: the same status, case by case.

Each case runs the same raw FMI 2.0 co-simulation calls on a fresh instance of each FMU
(fmpy loads them; the calls go to the binaries' functions directly, so every status is
seen, none raised) and compares the statuses: bad values, wrong states, FMI 2.0's error
state, steps outside the domain, the status functions.  The one status TubeKink.fmu
cannot give is the directional derivative's (pythonfmu offers none: fmi2Error).  Both
instances log with loggingOn = false: every fmi2Discard and fmi2Error must still reach
the logger, naming its reason.
"""
from __future__ import annotations

import ctypes
import math
import re
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_uint, c_void_p
from pathlib import Path

import pytest

from support import FMU, FMU_OUTPUTS, fmu_value_references

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
VR = fmu_value_references()
OUTS = [VR[n] for n in FMU_OUTPUTS]
PHI, P, R0, L, PARTITION, PHI_REG = (VR[n] for n in ("phi", "p", "R0", "L", "partition", "phi_reg"))
LAST_SUCCESSFUL_TIME, TERMINATED, DO_STEP_STATUS = 2, 3, 0  # fmi2StatusKind
#: where TubeKink.fmu cannot answer as the native FMU: case -> (native, TubeKink)
DIFFERENT = {"error_state_derivative": (OK, ERROR), "derivative": (OK, ERROR)}


class Raw:
    """An instance of one FMU driven by raw FMI calls, each returning its status."""

    def __init__(self, fmu: FMU, messages: list, name: str = "raw"):
        self.s = fmu.slave(name, messages=messages, logging=False)
        self.dll, self.c = self.s.dll, self.s.component
        self.messages = messages

    def __call__(self, fn: str, *args) -> int:
        f = getattr(self.dll, "fmi2" + fn)
        f.restype = c_int
        return f(self.c, *args)

    def set_real(self, vr: int, value: float) -> int:
        return self("SetReal", byref(c_uint(vr)), ctypes.c_size_t(1), byref(c_double(value)))

    def set_integer(self, vr: int, value: int) -> int:
        return self("SetInteger", byref(c_uint(vr)), ctypes.c_size_t(1), byref(c_int(value)))

    def get_real(self, vrs) -> int:
        n = len(vrs)
        return self("GetReal", (c_uint * n)(*vrs), ctypes.c_size_t(n), (c_double * n)())

    def get_integer(self, vr: int) -> int:
        return self("GetInteger", byref(c_uint(vr)), ctypes.c_size_t(1), byref(c_int()))

    def setup(self) -> int:
        return self("SetupExperiment", c_int(0), c_double(0.0), c_double(0.0), c_int(0), c_double(0.0))

    def enter(self) -> int:
        return self("EnterInitializationMode")

    def exit(self) -> int:
        return self("ExitInitializationMode")

    def step(self, t: float = 0.0, h: float = 1e-3) -> int:
        return self("DoStep", c_double(t), c_double(h), c_int(1))

    def real_status(self, kind: int = LAST_SUCCESSFUL_TIME) -> tuple[int, float]:
        v = c_double(math.nan)
        return self("GetRealStatus", c_int(kind), byref(v)), v.value

    def boolean_status(self, kind: int = TERMINATED) -> tuple[int, int]:
        v = c_int(-1)
        return self("GetBooleanStatus", c_int(kind), byref(v)), v.value

    def get_state(self) -> c_void_p:
        st = c_void_p()
        assert self("GetFMUstate", byref(st)) == OK
        return st

    def set_state(self, st) -> int:
        return self("SetFMUstate", st)

    def free_state(self, st) -> int:
        return self("FreeFMUstate", byref(st))

    def derivative(self) -> int:
        one, out = c_double(1.0), (c_double * 1)()
        return self("GetDirectionalDerivative", (c_uint * 1)(OUTS[0]), ctypes.c_size_t(1), byref(c_uint(PHI)),
                    ctypes.c_size_t(1), byref(one), out)

    def free(self) -> None:
        self.dll.fmi2FreeInstance(self.c)


def init_mode(fmu, messages):
    r = Raw(fmu, messages)
    assert r.setup() == OK and r.enter() == OK
    return r


def started(fmu, messages, phi=0.3):
    r = init_mode(fmu, messages)
    assert r.set_real(PHI, phi) == OK and r.exit() == OK
    return r


BAD_REAL = {"L_0.1_at_exit": (L, 0.1), "p_negative": (P, -1.0), "p_zero": (P, 0.0), "p_nan": (P, math.nan),
            "R0_inf": (R0, math.inf), "R0_zero": (R0, 0.0), "L_zero": (L, 0.0), "phi_reg_zero": (PHI_REG, 0.0),
            "phi_reg_half_pi": (PHI_REG, math.pi / 2), "phi_reg_below_pi_2": (PHI_REG, math.nextafter(math.pi / 2, 0)),
            "p_at_max": (P, 1e12), "p_above_max": (P, math.nextafter(1e12, math.inf)), "phi_nan": (PHI, math.nan),
            "phi_inf": (PHI, -math.inf), "L_nan": (L, math.nan), "R0_above_max": (R0, 1001.0)}


def run_cases(fmu: FMU) -> tuple[dict, dict, dict]:
    """(status per case, values per name, messages per case) of one FMU."""
    statuses, values, messages = {}, {}, {}

    def report(name, status, log):
        statuses[name] = status
        messages[name] = list(log)
        log.clear()

    log: list = []
    for name, (vr, value) in BAD_REAL.items():
        r = init_mode(fmu, log)
        s = r.set_real(vr, value)
        report(name, s if s != OK else r.exit(), log)  # what the setter takes must fit together
        r.free()
    for name, value in (("partition_7", 7), ("partition_-1", -1)):
        r = init_mode(fmu, log)
        report(name, r.set_integer(PARTITION, value), log)
        r.free()
    r = init_mode(fmu, log)
    report("partition_1", r.set_integer(PARTITION, 1), log)
    r.set_real(L, 0.1)  # straight: L/R0 = 3.3, the domain ends at 0.83 > phi_reg: fits
    report("straight_short_tube_exit", r.exit(), log)
    r.free()
    r = init_mode(fmu, log)
    r.set_integer(PARTITION, 1)
    r.set_real(PHI_REG, 1.55)  # beyond the straight domain's end for L/R0 = 46, 1.524
    report("straight_phi_reg_beyond_domain_at_exit", r.exit(), log)
    report("error_state_refuses_a_setter", r.set_real(PHI_REG, 1.5), log)
    report("error_state_reset", r("Reset"), log)
    ok = r.enter() == OK and r.set_integer(PARTITION, 1) == OK and r.set_real(PHI_REG, 1.5) == OK
    report("straight_phi_reg_fixed_then_exit", r.exit() if ok else ERROR, log)
    r.free()

    alone = {
        "exit_without_enter": (Raw, lambda r: r.exit()),
        "dostep_before_init": (Raw, lambda r: r.step()),
        "get_outputs_instantiated": (Raw, lambda r: r.get_real(OUTS)),
        "status_in_instantiated": (Raw, lambda r: r.real_status()[0]),
        "setup_twice": (Raw, lambda r: r.setup() if r.setup() == OK else ERROR),
        "setup_nan_start": (Raw, lambda r: r("SetupExperiment", c_int(0), c_double(0.0), c_double(math.nan), c_int(0),
                                             c_double(0.0))),
        "setup_bad_tolerance": (Raw, lambda r: r("SetupExperiment", c_int(1), c_double(-1e-6), c_double(0.0),
                                                 c_int(0), c_double(0.0))),
        "setup_tolerance": (Raw, lambda r: r("SetupExperiment", c_int(1), c_double(1e-6), c_double(0.0), c_int(1),
                                             c_double(2.0))),
        "enter_init_twice": (started, lambda r: r.enter()),
        "setup_after_init": (started, lambda r: r.setup()),
        "set_fixed_R0_after_init": (started, lambda r: r.set_real(R0, 0.04)),
        "set_input_p_after_init": (started, lambda r: r.set_real(P, 7000.0)),
        "dostep_p_negative": (started, lambda r: r.step() if r.set_real(P, -500.0) == OK else ERROR),
        "dostep_p_above_max": (started, lambda r: r.step() if r.set_real(P, 2e12) == OK else ERROR),
        "get_outputs_p_above_max": (started, lambda r: r.get_real(OUTS) if r.set_real(P, 2e12) == OK else ERROR),
        "get_phi_p_above_max": (started, lambda r: r.get_real([PHI, P]) if r.set_real(P, 2e12) == OK else ERROR),
        "set_fixed_partition_after_init": (started, lambda r: r.set_integer(PARTITION, 1)),
        "set_output_M": (started, lambda r: r.set_real(VR["M"], 1.0)),
        "set_output_V": (started, lambda r: r.set_real(VR["V"], 1.0)),
        "set_unknown_vr_99": (started, lambda r: r.set_real(99, 1.0)),
        "set_real_on_integer_vr": (started, lambda r: r.set_real(PARTITION, 1.0)),
        "set_integer_on_real_vr": (init_mode, lambda r: r.set_integer(PHI, 1)),
        "get_integer_on_real_vr": (started, lambda r: r.get_integer(PHI)),
        "get_real_on_integer_vr": (started, lambda r: r.get_real([PARTITION])),
        "get_unknown_vr_99": (started, lambda r: r.get_real([99])),
        "get_unknown_vr_huge": (started, lambda r: r.get_real([0x7FFFFF00])),
        "set_boolean": (started, lambda r: r("SetBoolean", byref(c_uint(PHI)), ctypes.c_size_t(1), byref(c_int(1)))),
        "get_string": (started, lambda r: r("GetString", byref(c_uint(PHI)), ctypes.c_size_t(1),
                                            byref(c_char_p()))),
        "dostep_zero": (started, lambda r: r.step(0.0, 0.0)),
        "dostep_negative": (started, lambda r: r.step(0.0, -0.001)),
        "dostep_nan": (started, lambda r: r.step(0.0, math.nan)),
        "dostep_inf": (started, lambda r: r.step(0.0, math.inf)),
        "dostep_at_nan_time": (started, lambda r: r.step(math.nan, 0.001)),
        "dostep_ok": (started, lambda r: r.step()),
        "derivative": (started, lambda r: r.derivative()),
        "set_real_input_derivatives": (started, lambda r: r("SetRealInputDerivatives", byref(c_uint(PHI)),
                                                            ctypes.c_size_t(1), byref(c_int(1)), byref(c_double(1.0)))),
        "get_real_output_derivatives": (started, lambda r: r("GetRealOutputDerivatives", byref(c_uint(OUTS[0])),
                                                             ctypes.c_size_t(1), byref(c_int(1)), byref(c_double()))),
        "cancel_step": (started, lambda r: r("CancelStep")),
        "get_status": (started, lambda r: r("GetStatus", c_int(DO_STEP_STATUS), byref(c_int()))),
        "get_integer_status": (started, lambda r: r("GetIntegerStatus", c_int(DO_STEP_STATUS), byref(c_int()))),
        "get_string_status": (started, lambda r: r("GetStringStatus", c_int(DO_STEP_STATUS), byref(c_char_p()))),
        "get_real_status_other_kind": (started, lambda r: r.real_status(DO_STEP_STATUS)[0]),
        "get_boolean_status_terminated": (started, lambda r: r.boolean_status()[0]),
        "get_real_status_null": (started, lambda r: r("GetRealStatus", c_int(LAST_SUCCESSFUL_TIME),
                                                      POINTER(c_double)())),
        "logging_unknown_category": (started, lambda r: r("SetDebugLogging", c_int(1), ctypes.c_size_t(1),
                                                          byref(c_char_p(b"noSuchCategory")))),
        "logging_off": (started, lambda r: r("SetDebugLogging", c_int(0), ctypes.c_size_t(0), None)),
        "set_fmu_state_garbage": (started, lambda r: r("DeSerializeFMUstate", c_char_p(b"garbage"),
                                                       ctypes.c_size_t(7), byref(c_void_p()))),
        "set_fmu_state_null": (started, lambda r: r.set_state(None)),
        "free_fmu_state_null": (started, lambda r: r("FreeFMUstate", byref(c_void_p()))),
        "get_real_null_arrays": (started, lambda r: r("GetReal", None, ctypes.c_size_t(1), None)),
        "set_real_null_arrays": (started, lambda r: r("SetReal", None, ctypes.c_size_t(1), None)),
        "get_real_nothing": (started, lambda r: r("GetReal", None, ctypes.c_size_t(0), None)),
    }
    for name, (make, call) in alone.items():
        r = make(fmu, log)
        report(name, call(r), log)
        r.free()

    # FMI 2.0's error state: after fmi2Error only the getters, the FMU state functions,
    # fmi2SetDebugLogging, fmi2Reset and fmi2FreeInstance
    r = started(fmu, log)
    st = r.get_state()  # at the start: last successful time 0
    report("error_then", r.set_real(R0, 0.04), log)
    report("error_state_dostep", r.step(0.001), log)
    report("error_state_set_phi", r.set_real(PHI, 0.4), log)
    report("error_state_terminate", r("Terminate"), log)
    report("error_state_status", r.real_status()[0], log)
    report("error_state_get_outputs", r.get_real(OUTS), log)
    report("error_state_derivative", r.derivative(), log)
    report("error_state_logging", r("SetDebugLogging", c_int(1), ctypes.c_size_t(0), None), log)
    st2 = c_void_p()
    report("error_state_get_fmu_state", r("GetFMUstate", byref(st2)), log)
    report("error_state_set_fmu_state", r.set_state(st), log)
    report("dostep_after_set_fmu_state", r.step(0.0), log)
    report("set_fmu_state_saved_in_error", r.set_state(st2), log)
    report("error_state_again_dostep", r.step(0.001), log)
    r.free_state(st2)
    r.set_state(st)
    # a step outside the domain: StepFailed
    report("set_phi_beyond_pi_2_ok", r.set_real(PHI, 1.6), log)
    report("dostep_phi_outside_domain", r.step(0.001), log)
    values["last_successful_time_after_discard"] = r.real_status()[1]
    values["terminated_after_discard"] = r.boolean_status()[1]
    report("get_outputs_step_failed", r.get_real(OUTS), log)
    report("get_outputs_step_failed_again", r.get_real(OUTS[:1]), log)
    report("get_phi_step_failed", r.get_real([PHI]), log)
    report("set_fmu_state", r.set_state(st), log)
    values["last_successful_time_after_set_fmu_state"] = r.real_status()[1]
    values["terminated_after_set_fmu_state"] = r.boolean_status()[1]
    report("dostep_in_step_failed",
           r.step(0.001) if r.set_real(PHI, 1.6) == OK and r.step(0.0) == DISCARD else OK, log)
    r.free_state(st)
    r.free()
    r = started(fmu, log)
    ok = r.set_real(PHI, 1.6) == OK and r.step(0.0) == DISCARD
    report("set_phi_in_step_failed", r.set_real(PHI, 0.3) if ok else OK, log)
    r.free()
    r = started(fmu, log)
    ok = r.set_real(PHI, 1.6) == OK and r.step(0.0) == DISCARD
    log.clear()
    report("terminate_in_step_failed", r("Terminate") if ok else ERROR, log)
    r.free()
    r = started(fmu, log)
    r.step(0.0)
    report("terminate", r("Terminate"), log)
    report("get_outputs_terminated", r.get_real(OUTS), log)
    report("status_terminated", r.real_status()[0], log)
    report("dostep_after_terminate", r.step(0.002), log)
    report("terminate_in_error", r("Terminate"), log)
    report("reset", r("Reset"), log)
    values["last_successful_time_after_reset"] = (r.setup(), r.enter(), r.exit(), r.real_status()[1])[-1]
    report("set_p_after_reset", r.set_real(P, 7000.0), log)
    r.free()
    return statuses, values, messages


@pytest.fixture(scope="module")
def both(tubekink_fmu, native_fmu, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("statuses")
    return {name: run_cases(FMU(path, unzipdir=tmp / name))
            for name, path in (("native", native_fmu), ("python", tubekink_fmu))}


def test_the_same_status_as_the_native_fmu_case_by_case(both):
    native, python = both["native"][0], both["python"][0]
    assert set(native) == set(python)
    differ = {k: (native[k], python[k]) for k in native if native[k] != python[k]}
    assert differ == DIFFERENT
    root = Path(__file__).resolve().parents[1]
    for doc in ("README.md", "fmu_src/README.md"):  # they say how many cases
        text = (root / doc).read_text(encoding="utf-8")
        assert re.findall(r"(\d+) cases (?:run )?on both FMUs", text) == [str(len(python))], doc


def test_the_statuses_the_readme_promises(both):
    statuses = both["python"][0]
    errors = [k for k in BAD_REAL if k not in ("p_negative", "p_zero", "p_at_max", "p_above_max",
                                                "phi_reg_below_pi_2")]
    for name in errors + ["partition_7", "partition_-1", "straight_phi_reg_beyond_domain_at_exit",
                          "set_fixed_R0_after_init", "set_fixed_partition_after_init", "set_output_M",
                          "set_unknown_vr_99", "get_unknown_vr_huge", "dostep_zero", "dostep_nan", "derivative",
                          "error_state_dostep", "error_state_set_phi", "dostep_in_step_failed", "dostep_after_terminate",
                          "exit_without_enter", "dostep_before_init", "get_real_null_arrays", "set_fmu_state_null"]:
        assert statuses[name] == ERROR, name
    for name in ("p_negative", "p_zero", "p_above_max", "set_input_p_after_init", "dostep_p_negative",
                 "get_phi_p_above_max", "set_phi_beyond_pi_2_ok", "error_state_get_outputs",
                 "error_state_set_fmu_state", "dostep_after_set_fmu_state", "set_fmu_state", "reset",
                 "get_phi_step_failed", "free_fmu_state_null", "terminate_in_step_failed", "get_real_nothing", "get_boolean_status_terminated"):
        assert statuses[name] == OK, name
    for name in ("dostep_p_above_max", "get_outputs_p_above_max", "dostep_phi_outside_domain",
                 "get_outputs_step_failed", "get_outputs_step_failed_again", "get_status"):
        assert statuses[name] == DISCARD, name


def test_the_layer_values_along_the_way(both):
    native, python = both["native"][1], both["python"][1]
    assert python == native == {"last_successful_time_after_discard": 0.001, "terminated_after_discard": 1,
                                "last_successful_time_after_set_fmu_state": 0.0,
                                "terminated_after_set_fmu_state": 0, "last_successful_time_after_reset": 0.0}


def test_every_error_and_discard_reaches_the_logger_with_its_reason(both):
    statuses, _, messages = both["python"]
    for name, status in statuses.items():
        worst = [st for st, _ in messages[name]]
        if status in (DISCARD, ERROR):
            assert status in worst, (name, messages[name])  # logged although loggingOn = false
            assert all(len(text) > 20 for _, text in messages[name]), (name, messages[name])
        else:
            assert not [m for m in messages[name] if m[0] >= DISCARD], (name, messages[name])
    said = {name: " | ".join(text for _, text in messages[name]) for name in statuses}
    assert "fmi2SetReal: phi = nan rad rejected: not a finite number" in said["phi_nan"]
    assert "fmi2SetReal: p = nan Pa rejected: not a finite number (p unchanged)" in said["p_nan"]
    assert "R0 = 1001.0 m rejected: outside its range [1e-09, 1000.0] m" in said["R0_above_max"]
    assert "fmi2ExitInitializationMode: " in said["L_0.1_at_exit"] and "too short" in said["L_0.1_at_exit"]
    assert "illegal call sequence: R0 is a fixed parameter" in said["set_fixed_R0_after_init"]
    assert "illegal call sequence: not allowed in Error" in said["error_state_dostep"]
    assert "illegal call sequence: not allowed in StepFailed" in said["dostep_in_step_failed"]
    assert "illegal call sequence: not allowed in Instantiated" in said["dostep_before_init"]
    assert "fmi2DoStep: phi = 1.6 rad is outside the domain |phi| <= 1.5707963267948966 rad" in \
        said["dostep_phi_outside_domain"]
    assert "p = 2000000000000.0 Pa is above its range, p <= 1000000000000.0 Pa" in said["dostep_p_above_max"]
    assert "M is an output; it cannot be set" in said["set_output_M"]
    assert "no variable with valueReference 99" in said["set_unknown_vr_99"]
    assert "communicationStepSize = 0.0 s at currentCommunicationPoint = 0.0 s" in said["dostep_zero"]
    assert "illegal call sequence: not allowed in Terminated" in said["dostep_after_terminate"]
    assert "no variable with valueReference 2147483392" in said["get_unknown_vr_huge"]
    assert "fmi2GetDirectionalDerivative: not supported" in said["derivative"]
    assert 'unknown log category "noSuchCategory"' in said["logging_unknown_category"]
