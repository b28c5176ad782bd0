"""examples/native_fmu_demo.py as a user runs it: TubeKinkNative.fmu (FMI 2.0) by model
exchange through fmpy's CVode, its events and its outputs against the library law."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_native_demo_events_at_the_break_points(native_fmu, tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "native_fmu_demo.py"), "--fmu", str(native_fmu),
                          "--out", str(tmp_path), "--no-plots"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    # the input crosses phi_reg, 1 and the crossover going up, the crossover and 1 coming back:
    # on the break point, or one output point (1e-3 s at 0.725 rad/s) past it where the
    # root finder lands on it exactly
    diffs = [float(d) for d in re.findall(r"\|diff\| = (\S+)", out.stdout)]
    assert len(diffs) == 5 and max(diffs) <= 0.725e-3 * (1 + 1e-6), out.stdout
    dev = float(re.search(r"before an event\): (\S+)", out.stdout).group(1))
    assert dev == 0.0, out.stdout  # bit for bit
