"""The process that used TubeKink.fmu exits cleanly, in a Python host and in a native one.

pythonfmu 0.7.0's wrapper resets its static std::shared_ptr<PyState> from a library
destructor after the C++ static destructors have freed it (valgrind: an invalid read in
finalizePythonInterpreter at exit; some runs of a host abort with heap corruption).
guard.c (binaries/linux64/TubeKink.so) releases that state from an atexit handler first
(fmu_src/README.md, "Native hosts").  Every host runs in a subprocess."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import numpy as np
import pytest

from support import FMU_OUTPUTS, native_joint_law, native_outputs

SCRIPT = textwrap.dedent("""
    import math, sys
    import numpy as np
    from fmpy import simulate_fmu
    t = np.linspace(0.0, 0.2, 201)
    u = np.zeros(t.size, dtype=[("time", float), ("phi", float), ("p", float)])
    u["time"], u["phi"], u["p"] = t, 1.5 * np.sin(2 * math.pi * t), 6900.0 * (1.0 + t)
    for _ in range(3):
        res = simulate_fmu(sys.argv[1], input=u, output=["M"], output_interval=1e-3, stop_time=0.2)
    print("ok", res.size)
""")

def _find_checker() -> Path:
    """$FMUCHECK, else shared/tools/fmucheck/fmuCheck.linux64 next to the checkout or above it
    (../shared of the project's worktrees)."""
    if os.environ.get("FMUCHECK"):
        return Path(os.environ["FMUCHECK"])
    for parent in Path(__file__).resolve().parents[1:]:
        path = parent / "shared" / "tools" / "fmucheck" / "fmuCheck.linux64"
        if path.is_file():
            return path
    return Path("../shared/tools/fmucheck/fmuCheck.linux64")


CHECKER = _find_checker()
INVALID_AT_EXIT = "finalizePythonInterpreter"


def _run(fmu, *prefix, timeout=120):
    return subprocess.run([*prefix, sys.executable, "-c", SCRIPT, str(fmu)], capture_output=True,
                          text=True, timeout=timeout)


def _libpython() -> Path:
    lib = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not lib.is_file():
        pytest.skip(f"this Python ({sys.executable}) has no shared libpython to preload in a native host")
    return lib


#: the checker's input: phi across the break points both ways, p from a slack tube to 20 kPa
CHECKER_INPUT = ("time,phi,p\n0,0,-500\n0.3,1.1,3000\n0.4,0.95,6900\n0.6,1.4,12000\n0.7,1.1,20000\n"
                 "0.8,1.3,6900\n1.2,-1.3,100\n1.4,-0.5,-10\n1.5,0.6,6900\n")


def _checker(fmu: Path, tmp: Path, *prefix: str, preload: bool = True, timeout: float = 300):
    """The FMU Compliance Checker (a native host) on ``fmu`` with CHECKER_INPUT:
    libpython preloaded and PYTHONPATH set to this Python's packages (numpy), as
    fmu_src/README.md says."""
    if not CHECKER.is_file():
        pytest.skip(f"the FMU Compliance Checker is not here ({CHECKER}: ../shared is absent)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p.endswith("site-packages")))
    if preload:
        env["LD_PRELOAD"] = str(_libpython())
    out, inp = tmp / "out.csv", tmp / "in.csv"
    inp.write_text(CHECKER_INPUT)
    return subprocess.run([*prefix, str(CHECKER), "-k", "cs", "-h", "1e-3", "-s", "1.5", "-l", "3", "-i", str(inp),
                           "-o", str(out), "-t", str(tmp), str(fmu)], capture_output=True, text=True, env=env,
                          timeout=timeout)


def test_python_host_exits_cleanly(tubekink_fmu):
    for _ in range(4):
        proc = _run(tubekink_fmu)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert proc.stdout.startswith("ok 201")


def test_native_host_runs_with_libpython_preloaded(tubekink_fmu, tmp_path):
    proc = _checker(tubekink_fmu, tmp_path)
    text = proc.stdout + proc.stderr  # the checker reports on stderr
    assert proc.returncode == 0, text[-2000:]
    assert "0 Warning(s)" in text and "0 Error(s)" in text, text[-2000:]
    out = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True)
    assert out.size > 400 and set(FMU_OUTPUTS) <= set(out.dtype.names)
    # the inputs as the checker interpolates them (linearly) and sets them, at the start of
    # the step (h = 1 ms) that ends at a row's time; the library's law there
    table = np.genfromtxt(CHECKER_INPUT.splitlines(), delimiter=",", names=True)
    t = np.maximum(out["time"] - 1e-3, 0.0)
    phi, p = np.interp(t, table["time"], table["phi"]), np.interp(t, table["time"], table["p"])
    assert np.all(out["M"][p <= 0] == 0.0) and (p <= 0).sum() > 10
    law = native_joint_law(0)
    want = np.array([native_outputs(law, x, y) for x, y in zip(phi, p)])
    for k, name in enumerate(FMU_OUTPUTS):
        np.testing.assert_allclose(out[name], want[:, k], rtol=1e-9, atol=1e-9 * np.abs(want[:, k]).max(),
                                   err_msg=name)


def test_native_host_without_libpython_gets_a_message(tubekink_fmu, tmp_path):
    """Without libpython preloaded, guard.c cannot load pythonfmu's wrapper: fmi2Instantiate
    fails with a message saying so, and the host goes on (no crash)."""
    proc = _checker(tubekink_fmu, tmp_path, preload=False)
    text = proc.stdout + proc.stderr
    assert proc.returncode in (0, 1), text[-2000:]  # the checker reports the failure, it does not crash
    assert "TubeKink_pythonfmu.so" in text and "preload libpython" in text, text[-2000:]


@pytest.mark.slow
def test_native_host_exits_cleanly_soak(tubekink_fmu, tmp_path):
    """30 runs of the Compliance Checker (before guard.c: about 3 in 10 aborted at exit)."""
    failures = []
    for k in range(30):
        (tmp_path / str(k)).mkdir()
        proc = _checker(tubekink_fmu, tmp_path / str(k))
        if proc.returncode != 0 or "0 Error(s)" not in proc.stderr:
            failures.append(proc.stdout[-500:] + proc.stderr[-500:])
    assert not failures, failures[0]


@pytest.mark.slow
def test_no_invalid_access_at_exit_under_valgrind(tubekink_fmu):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    proc = _run(tubekink_fmu, "env", "PYTHONMALLOC=malloc", "valgrind", "--tool=memcheck",
                "--num-callers=8", timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert INVALID_AT_EXIT not in proc.stderr


@pytest.mark.slow
def test_native_host_no_invalid_access_at_exit_under_valgrind(tubekink_fmu, tmp_path):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    os.environ.setdefault("PYTHONMALLOC", "malloc")
    proc = _checker(tubekink_fmu, tmp_path, "valgrind", "--tool=memcheck", "--num-callers=8", timeout=1800)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert INVALID_AT_EXIT not in proc.stderr, proc.stderr[-3000:]


@pytest.mark.slow
def test_python_host_exits_cleanly_soak(tubekink_fmu):
    failures = [p.stderr[-500:] for p in (_run(tubekink_fmu) for _ in range(30)) if p.returncode != 0]
    assert not failures, failures[0]
