"""TubeKinkNative.fmu in plain C hosts: the state machine, Windows under Wine, the FMU
Compliance Checker, rebuilds from sources/, sanitizers and valgrind.

The C host tests/native_host/host.c runs every bad-input and wrong-state case on a fresh
instance and prints each status (``cases``); the table below is what FMI 2.0 and the
README promise.  The same host, cross-compiled with mingw-w64, runs the win64 DLL
under Wine: the same statuses, the same outputs (to 1 ulp: mingw's libm).  Tests that
need a missing tool skip with the reason.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from support import AARCH64_CC, aarch64_runner, compile_native_host, native_guid, run_native_host, within_ulps

ROOT = Path(__file__).resolve().parents[1]
CHECKER = next((p for p in (ROOT.parent / "shared" / "tools" / "fmucheck" / "fmuCheck.linux64",
                            Path("/work/shared/tools/fmucheck/fmuCheck.linux64")) if p.is_file()), None)
MINGW = "x86_64-w64-mingw32-gcc"
OK, DISCARD, ERROR = 0, 2, 3

#: case -> status (tests/native_host/host.c, ``cases``)
STATUS = {
    # parameters: the setter refuses what is outside min/max; what fits alone but not
    # together, fmi2ExitInitializationMode refuses
    # (p is an input: any finite value is taken; p <= 0 is a slack tube, above 1e12 Pa the
    # step is discarded)
    "L_0.1_at_exit": ERROR, "p_negative": OK, "p_zero": OK, "p_nan": ERROR, "R0_inf": ERROR,
    "R0_zero": ERROR, "L_zero": ERROR, "phi_reg_zero": ERROR, "phi_reg_half_pi": ERROR,
    "phi_reg_below_pi_2": OK, "p_at_min": OK, "p_at_max": OK, "p_above_max": OK,
    "phi_nan": ERROR, "phi_inf": ERROR, "partition_7": ERROR, "partition_-1": ERROR, "partition_1": OK,
    "straight_short_tube_exit": OK, "straight_phi_reg_beyond_domain_at_exit": ERROR,
    "error_state_refuses_a_setter": ERROR, "error_state_reset": OK, "straight_phi_reg_fixed_then_exit": OK,
    # wrong state, wrong variable, wrong interface (each on a fresh instance)
    "exit_without_enter": ERROR, "dostep_before_init": ERROR, "get_outputs_instantiated": ERROR,
    "status_in_instantiated": ERROR, "enter_init_twice": ERROR, "setup_after_init": ERROR,
    "set_fixed_R0_after_init": ERROR, "set_input_p_after_init": OK, "dostep_p_negative": OK,
    "dostep_p_above_max": DISCARD, "set_fixed_partition_after_init": ERROR, "set_output_M": ERROR,
    "set_unknown_vr_99": ERROR, "set_real_on_integer_vr": ERROR, "get_integer_on_real_vr": ERROR,
    "get_unknown_vr_99": ERROR, "set_boolean": ERROR, "dostep_zero": ERROR, "dostep_negative": ERROR,
    "dostep_nan": ERROR, "dostep_inf": ERROR, "me_function_in_cs": ERROR, "cs_get_event_indicators": ERROR,
    "cs_get_nominals": ERROR, "cs_get_continuous_states": ERROR, "cs_new_discrete_states": ERROR,
    "set_fmu_state_garbage": ERROR,
    # FMI 2.0's error state: after an fmi2Error only what its state tables allow there
    "dostep_ok": OK, "error_then": ERROR, "error_state_dostep": ERROR, "error_state_set_phi": ERROR,
    "error_state_terminate": ERROR, "error_state_status": ERROR, "error_state_get_outputs": OK,
    "error_state_derivative": OK, "error_state_logging": OK, "error_state_set_fmu_state": OK,
    "dostep_after_set_fmu_state": OK,
    # co-simulation steps outside the domain, terminate, reset
    "set_phi_beyond_pi_2_ok": OK, "dostep_phi_outside_domain": DISCARD, "get_outputs_step_failed": DISCARD,
    "set_fmu_state": OK, "dostep_in_step_failed": ERROR, "set_phi_in_step_failed": ERROR, "terminate": OK,
    "get_outputs_terminated": OK, "terminate_twice": ERROR, "dostep_after_terminate": ERROR, "reset": OK,
    "set_p_after_reset": OK, "enter_init_after_reset": OK, "exit_init_after_reset": OK,
    # model exchange
    "me_set_fixed_R0_in_event_mode": ERROR, "me_set_p_in_continuous": OK, "me_get_real_status": ERROR,
    "me_dostep": ERROR,
    "me_completed_step_in_event_mode": ERROR, "me_continuous_before_new_discrete_states": OK,
    "me_new_discrete_states": OK, "me_enter_continuous": OK, "me_new_discrete_states_in_continuous": ERROR,
    "me_set_integer_in_continuous": ERROR, "me_event_indicators_wrong_count": ERROR,
    "me_continuous_states_wrong_count": ERROR, "me_set_phi_in_continuous": OK, "me_event_indicators": OK,
    "me_nominals": OK, "me_phi_outside_straight_domain_ok": OK, "me_get_outputs_outside_domain": DISCARD,
    "me_derivative_outside_domain": DISCARD, "me_get_outputs_back_in_domain": OK, "me_terminate": OK,
    "me_reset": OK,
    "instantiate_wrong_guid": ERROR, "instantiate_bad_type": ERROR,
}
#: fmi2LastSuccessfulTime and fmi2Terminated along the way
VALUES = {"last_successful_time_after_discard": 0.001, "terminated_after_discard": 1.0,
          "last_successful_time_after_set_fmu_state": 0.0, "last_successful_time_after_reset": 0.0}


def parse_cases(lines):
    """(statuses, values, messages per case) from the host's ``cases`` output."""
    statuses, values, messages, pending = {}, {}, {}, []
    for line in lines:
        kind, _, rest = line.partition(" ")
        if kind == "log":
            pending.append(rest)
        elif kind == "case":
            name, status = rest.split()
            statuses[name], messages[name], pending = int(status), pending, []
        elif kind == "value":
            name, value = rest.split()
            values[name] = float(value)
    return statuses, values, messages


@pytest.fixture(scope="module")
def linux_host(native_dir, tmp_path_factory):
    exe = compile_native_host(tmp_path_factory.mktemp("host"))
    return [exe, native_dir / "binaries" / "linux64" / "TubeKinkNative.so", native_guid(native_dir)]


@pytest.fixture(scope="module")
def wine_host(native_dir, tmp_path_factory):
    if shutil.which(MINGW) is None:
        pytest.skip(f"{MINGW} (Debian: gcc-mingw-w64-x86-64) not installed")
    wine = shutil.which("wine64") or shutil.which("wine")
    if wine is None:
        pytest.skip("wine (Debian: wine64) not installed")
    dll = native_dir / "binaries" / "win64" / "TubeKinkNative.dll"
    assert dll.is_file(), "the FMU has no win64 binary although mingw-w64 is installed"
    exe = compile_native_host(tmp_path_factory.mktemp("winhost"), cc=MINGW)
    env = {**os.environ, "WINEPREFIX": str(tmp_path_factory.mktemp("wineprefix")), "WINEDEBUG": "-all",
           "WINEDLLOVERRIDES": "mscoree,mshtml="}  # no Mono or Gecko install prompt in a fresh prefix
    return [wine, exe, dll, native_guid(native_dir)], env


def test_state_machine_and_bad_inputs_table(linux_host):
    statuses, values, messages = parse_cases(run_native_host(linux_host, "cases"))
    assert statuses == STATUS
    assert values == VALUES
    for name, status in statuses.items():
        if status == ERROR:  # every error names its reason
            assert messages[name] and messages[name][-1].startswith("3 logStatusError "), name
        if status == OK:
            assert not [m for m in messages[name] if m.startswith(("2 ", "3 "))], (name, messages[name])
    wrong_state = ["exit_without_enter", "status_in_instantiated", "dostep_before_init", "enter_init_twice",
                   "dostep_after_terminate", "set_fixed_R0_after_init", "me_new_discrete_states_in_continuous",
                   "dostep_in_step_failed"]
    for name in wrong_state:
        assert "illegal call sequence" in messages[name][-1], (name, messages[name])
    for name in ("error_state_refuses_a_setter", "error_state_dostep", "error_state_set_phi", "error_state_terminate",
                 "error_state_status"):
        assert messages[name] == [messages[name][0]] and "illegal call sequence: not allowed in Error" in \
            messages[name][0], (name, messages[name])
    for name in ("cs_get_event_indicators", "cs_get_nominals", "cs_get_continuous_states", "cs_new_discrete_states",
                 "me_function_in_cs"):
        assert "a model-exchange function, and this instance is for co-simulation" in messages[name][0], name
    for name in ("me_get_real_status", "me_dostep"):
        assert "a co-simulation function, and this instance is for model exchange" in messages[name][0], name
    assert "L = 0.1 m rejected: the tube is too short" in messages["L_0.1_at_exit"][0]
    assert "phi = 1.6 rad is outside the domain" in messages["dostep_phi_outside_domain"][0]
    assert "p = 2000000000000.0 Pa is above its range, p <= 1000000000000.0 Pa" in messages["dostep_p_above_max"][0]


def test_wine_win64_same_statuses_and_outputs(linux_host, wine_host):
    wine_cmd, env = wine_host
    lin = parse_cases(run_native_host(linux_host, "cases"))
    win = parse_cases([ln.rstrip("\r") for ln in run_native_host(wine_cmd, "cases", env=env)])
    assert win[0] == lin[0] == STATUS and win[1] == lin[1]
    assert win[2] == lin[2]  # the same messages, numbers and all
    phis = [repr(x) for x in np.linspace(-1.57, 1.57, 157)]
    for partition in (0, 1, 2):
        args = ("sweep", partition, 6900.0, 0.03, 1.38, 1e-3, *phis)
        a = [ln for ln in run_native_host(linux_host, *args) if ln.startswith("out ")]
        b = [ln.rstrip("\r") for ln in run_native_host(wine_cmd, *args, env=env) if ln.startswith("out ")]
        assert [ln.split()[:3] for ln in a] == [ln.split()[:3] for ln in b]  # statuses and phi
        x = np.array([[float(v) for v in ln.split()[3:]] for ln in a if ln.split()[1] == "0"])
        y = np.array([[float(v) for v in ln.split()[3:]] for ln in b if ln.split()[1] == "0"])
        assert x.shape == y.shape and x.shape[0] > 100
        assert np.all(np.abs(x - y) <= 1e-14 * np.maximum(1.0, np.abs(x))), partition
        me = ("me", partition, *phis[::4])
        a = [ln for ln in run_native_host(linux_host, *me) if ln.startswith("me ")]
        b = [ln.rstrip("\r") for ln in run_native_host(wine_cmd, *me, env=env) if ln.startswith("me ")]
        assert [ln.split()[:4] for ln in a] == [ln.split()[:4] for ln in b]  # statuses, phi, events


@pytest.mark.parametrize("mode", ["bench", "benchme"])
def test_host_benchmark_modes_run(linux_host, mode):
    """The C host's benchmark modes (benchmarks/native_step_cost.py: phi and p set in one
    call, swept) run and report a time per call."""
    lines = [ln.split() for ln in run_native_host(linux_host, mode, 500, 3, 8) if ln.startswith("ns_per_step")]
    assert len(lines) == 1 and 0 < float(lines[0][1]) <= float(lines[0][2])


@pytest.fixture(scope="module")
def aarch64_host(native_dir, tmp_path_factory):
    """The C host cross-compiled for aarch64-linux, run under qemu-user on the FMU's
    aarch64-linux binary."""
    runner, why = aarch64_runner()
    if runner is None:
        pytest.skip(why)
    so = native_dir / "binaries" / "aarch64-linux" / "TubeKinkNative.so"
    assert so.is_file(), "the FMU has no aarch64-linux binary although the cross compiler is installed"
    exe = compile_native_host(tmp_path_factory.mktemp("a64host"), cc=AARCH64_CC)
    return [*runner, exe, so, native_guid(native_dir)]


def _numbers(lines, kind, n_key):
    """(keys, numbers) of the host's ``kind`` lines: the first n_key words, the rest as floats."""
    rows = [ln.split() for ln in lines if ln.startswith(kind + " ")]
    return [r[:n_key] for r in rows], np.array([[float(v) for v in r[n_key:]] for r in rows])


def test_aarch64_linux_same_statuses_and_outputs_within_4_ulp(linux_host, aarch64_host):
    """The aarch64-linux binary (Debian's cross compiler) in the same C host under
    qemu-user: every case's status, value and message as on x86_64; the co-simulation
    sweeps' outputs and derivatives within 4 ulp of x86_64's, with the same statuses;
    model exchange: the same statuses and events, outputs and indicators within 4 ulp."""
    lin, arm = parse_cases(run_native_host(linux_host, "cases")), parse_cases(run_native_host(aarch64_host, "cases"))
    assert arm[0] == lin[0] == STATUS and arm[1] == lin[1] and arm[2] == lin[2]
    assert run_native_host(aarch64_host, "cases")[-1] == "libpython: absent"
    phis = [repr(x) for x in np.linspace(-1.57, 1.57, 157)] + ["1e-3", "1.0", "1.2052621624180369", "0.0"]
    for partition in (0, 1, 2):
        for p in ("6900.0", "0.0", "2.5e4"):
            args = ("sweep", partition, p, 0.03, 1.38, 1e-3, *phis)
            (ka, xa), (kb, xb) = (_numbers(run_native_host(h, *args), "out", 3) for h in (linux_host, aarch64_host))
            assert ka == kb and len(ka) == len(phis)  # statuses and phi
            assert within_ulps(xa, xb), (partition, p, float(np.max(np.abs(xa - xb))))
        me = ("me", partition, *phis[::3])
        (ka, xa), (kb, xb) = (_numbers(run_native_host(h, *me), "me", 4) for h in (linux_host, aarch64_host))
        assert ka == kb  # statuses, phi, events
        assert within_ulps(xa, xb), partition


def _checker(fmu: Path, kind: str, tmp: Path) -> str:
    if CHECKER is None:
        pytest.skip("the FMU Compliance Checker (../shared/tools/fmucheck/fmuCheck.linux64) is absent")
    csv = tmp / "in.csv"  # crosses +-1 and +-the crossover, both ways
    csv.write_text("time,phi\n0,0\n0.3,1.1\n0.4,0.95\n0.6,1.4\n0.7,1.1\n0.8,1.3\n1.2,-1.3\n1.4,-0.5\n1.5,0.6\n")
    res = subprocess.run([str(CHECKER), "-k", kind, "-h", "1e-3", "-s", "1.5", "-l", "4", "-i", str(csv),
                          "-o", str(tmp / f"out_{kind}.csv"), str(fmu)], capture_output=True, text=True,
                         timeout=300, cwd=tmp)
    text = res.stdout + res.stderr
    assert res.returncode == 0, text[-3000:]
    assert "0 Warning(s)" in text and "0 Error(s)" in text, text[-3000:]
    return text


@pytest.mark.parametrize("kind", ["me", "cs"])
def test_compliance_checker_is_clean(native_fmu, kind, tmp_path):
    _checker(native_fmu, kind, tmp_path)
    out = np.genfromtxt(tmp_path / f"out_{kind}.csv", delimiter=",", names=True)
    assert out.size > 400 and np.all(np.isfinite(out["M"]))


def _without_binaries(fmu: Path, dest: Path) -> Path:
    with zipfile.ZipFile(fmu) as a, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as b:
        for name in a.namelist():
            if not name.startswith("binaries/"):
                b.writestr(name, a.read(name))
    return dest


def _needed(so: Path) -> list[str]:
    if shutil.which("objdump") is None:
        pytest.skip("objdump (binutils) not installed")
    out = subprocess.run(["objdump", "-p", str(so)], capture_output=True, text=True, check=True).stdout
    return [ln.split()[1] for ln in out.splitlines() if "NEEDED" in ln]


def _rebuilt(native_fmu: Path, tmp: Path, **options) -> Path:
    """The FMU's sources/ alone (no binaries), built by fmpy.build.build_platform_binary
    with ``options``: the extracted folder."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed (fmpy.build.build_platform_binary needs it)")
    from fmpy.build import build_platform_binary

    d = tmp / "src"
    with zipfile.ZipFile(_without_binaries(native_fmu, tmp / "src.fmu")) as z:
        z.extractall(d)
    (tmp / "build").mkdir()
    build_platform_binary(d, build_dir=tmp / "build", **options)
    return d


def test_sources_rebuild_with_fmpys_defaults(native_fmu, native_dir, tmp_path):
    """sources/ alone builds with fmpy.build.build_platform_binary and nothing else (no
    libm: fmpy's CMake project ignores the buildDescription's libraries), and the rebuilt
    binary, in fmpy, gives the shipped one's outputs bit for bit."""
    d = _rebuilt(native_fmu, tmp_path)
    assert "libm.so.6" not in _needed(d / "binaries" / "linux64" / "TubeKinkNative.so")
    _assert_same_outputs(native_dir, d)


def _assert_same_outputs(shipped_fmu, rebuilt_fmu) -> None:
    """Two builds of TubeKinkNative.fmu (FMU files or folders) in fmpy: the same outputs
    bit for bit over a sweep of every partition, at two pressures."""
    from support import FMU, NATIVE_OUTPUTS

    shipped, rebuilt = FMU(shipped_fmu), FMU(rebuilt_fmu)
    vr = [shipped.vr[n] for n in NATIVE_OUTPUTS]
    for partition in (0, 1, 2):
        a, b = shipped.slave("shipped"), rebuilt.slave("rebuilt")
        for f, s in ((shipped, a), (rebuilt, b)):
            f.initialize(s, integers={"partition": partition})
        for k, phi in enumerate(np.linspace(-1.52, 1.52, 301)):
            for s in (a, b):
                s.setReal([shipped.vr["phi"], shipped.vr["p"]], [float(phi), 6900.0 * (1 + k % 3)])
                s.doStep(1e-3 * k, 1e-3)
            assert a.getReal(vr) == b.getReal(vr), (partition, phi)
        for s in (a, b):
            FMU.release(s)


def test_the_documented_one_command_source_build(native_fmu, tmp_path):
    """README (Platforms: Apple Silicon): ``python -m fmpy.cli compile TubeKinkNative.fmu``
    adds this machine's binary to the FMU in place from sources/ (here: the FMU without
    its binaries); the result gives the shipped outputs bit for bit."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed (fmpy compile needs it)")
    fmu = _without_binaries(native_fmu, tmp_path / "TubeKinkNative.fmu")
    res = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", str(fmu)], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    with zipfile.ZipFile(fmu) as z:
        assert [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")] == \
            ["binaries/linux64/TubeKinkNative.so"]
    _assert_same_outputs(native_fmu, fmu)


def test_sources_rebuild_with_fmpy_and_pass_the_checker(native_fmu, tmp_path):
    """sources/ alone builds the FMU with fmpy's CMake project, told to link libm (see
    README: the Compliance Checker, statically linked, has no libm for the binary to use);
    the rebuilt FMU passes the checker."""
    d = _rebuilt(native_fmu, tmp_path, all_warnings=True, cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    so = d / "binaries" / "linux64" / "TubeKinkNative.so"
    assert "libm.so.6" in _needed(so)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(d.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(d).as_posix())
    for kind in ("me", "cs"):
        _checker(rebuilt, kind, tmp_path)


def test_sources_rebuild_with_fmutool_and_pass_the_checker(native_fmu, tmp_path):
    fmutool = shutil.which("fmutool") or str(Path(os.sys.executable).with_name("fmutool"))
    if not Path(fmutool).exists():
        pytest.skip("fmutool (pip: fmu-manipulation-toolbox) not installed")
    src = _without_binaries(native_fmu, tmp_path / "src.fmu")
    out = tmp_path / "fmutool.fmu"
    res = subprocess.run([fmutool, "-input", str(src), "-compile-sources", "-link-libraries", "m",
                          "-output", str(out)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and out.is_file(), res.stdout + res.stderr
    d = tmp_path / "x"
    with zipfile.ZipFile(out) as z:
        z.extractall(d)
    assert "libm.so.6" in _needed(d / "binaries" / "linux64" / "TubeKinkNative.so")
    for kind in ("me", "cs"):
        _checker(out, kind, tmp_path)


def _sanitized(native_dir: Path, tmp: Path, flags: list[str]) -> tuple[list, dict]:
    from tubefold.fmu_src.native.build import fmi_include_dir

    src = native_dir / "sources"
    lib = tmp / "TubeKinkNative.so"
    cmd = ["gcc", "-g", "-O1", "-fno-omit-frame-pointer", *flags, "-std=c99", "-fPIC", "-shared", f"-I{src}",
           f"-I{fmi_include_dir()}", *map(str, sorted(src.glob("*.c"))), "-o", str(lib), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0 and "sanitize" in res.stderr:
        pytest.skip(f"the compiler has no {flags}: {res.stderr[:200]}")
    assert res.returncode == 0, res.stderr
    exe = compile_native_host(tmp, flags=tuple(flags) + ("-g",))
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
           "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"}
    return [exe, lib, native_guid(native_dir)], env


HOST_RUNS = [("cases",), ("sweep", 1, 6900.0, 0.03, 1.38, 1e-3, 0.3, 1.0, 1.0000001, 1.55, -2.0, 0.5, -1.5),
             ("me", 0, 0.01, 0.0015, 0.001, -0.001, -0.0015, -1.0, -1.005, -1.3, -1.2052621624180369, 1.6, 0.3)]


def test_asan_ubsan_clean_on_every_path(native_dir, tmp_path):
    cmd, env = _sanitized(native_dir, tmp_path, ["-fsanitize=address,undefined"])
    for args in HOST_RUNS:
        res = subprocess.run([*map(str, cmd), *map(str, args)], capture_output=True, text=True, env=env,
                             timeout=300)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr, res.stderr[-3000:]


@pytest.mark.slow
def test_valgrind_clean_on_every_path(linux_host):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    for args in HOST_RUNS:
        res = subprocess.run(["valgrind", "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect,possible",
                              *map(str, linux_host), *map(str, args)], capture_output=True, text=True,
                             timeout=900)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "ERROR SUMMARY: 0 errors" in res.stderr, res.stderr[-3000:]
