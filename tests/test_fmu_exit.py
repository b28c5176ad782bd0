"""The process that used TubeKink.fmu exits cleanly.

pythonfmu 0.7.0's wrapper resets a freed static shared_ptr at process exit; the slave
works around it (fmu_src/python/slave.py).  Without the guard about
one run in ten of a Python host aborted at exit with heap corruption."""
from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""
    import math, sys
    import numpy as np
    from fmpy import simulate_fmu
    t = np.linspace(0.0, 0.2, 201)
    u = np.zeros(t.size, dtype=[("time", float), ("phi", float)])
    u["time"], u["phi"] = t, 1.5 * np.sin(2 * math.pi * t)
    for _ in range(3):
        res = simulate_fmu(sys.argv[1], input=u, output=["M"], output_interval=1e-3, stop_time=0.2)
    print("ok", res.size)
""")


def _run(fmu, *prefix, timeout=120):
    return subprocess.run([*prefix, sys.executable, "-c", SCRIPT, str(fmu)], capture_output=True,
                          text=True, timeout=timeout)


def test_host_exits_cleanly(tubekink_fmu):
    for _ in range(4):
        proc = _run(tubekink_fmu)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert proc.stdout.startswith("ok 201")


@pytest.mark.slow
def test_no_invalid_access_at_exit_under_valgrind(tubekink_fmu):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    proc = _run(tubekink_fmu, "env", "PYTHONMALLOC=malloc", "valgrind", "--tool=memcheck",
                "--num-callers=8", timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "finalizePythonInterpreter" not in proc.stderr


@pytest.mark.slow
def test_host_exits_cleanly_soak(tubekink_fmu):
    failures = [p.stderr[-500:] for p in (_run(tubekink_fmu) for _ in range(30)) if p.returncode != 0]
    assert not failures, failures[0]
