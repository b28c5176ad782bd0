"""What the FMU step-cost benchmarks share: the swept angles, the timed call loops, FMUs
loaded through the project's loader (tubefold.deploy.fmu.FMU), the plain C hosts and
the tables' statistics.  The loops call the fmpy instances directly (bound methods, no
wrapper in the loop): the loader only instantiates.
"""
from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tubefold.deploy.fmu import FMU  # noqa: E402

OUTPUTS = ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi", "V", "dV_dphi")  # the kink model's (TubeKink.fmu)
STEP = 1e-3  # communication step [s]; the FMUs do not integrate, it only advances time


def arguments(doc: str, steps: int, rounds: int, host_calls: Optional[str] = None) -> argparse.ArgumentParser:
    """The parser of a step-cost benchmark (description: the first paragraph of ``doc``):
    --steps, --rounds and, if ``host_calls`` names what a C host round repeats,
    --host-steps."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=steps, help="calls per round through fmpy")
    ap.add_argument("--rounds", type=int, default=rounds)
    if host_calls:
        ap.add_argument("--host-steps", type=int, default=500_000, help=f"{host_calls} per round in the C host")
    return ap


def sweep(n: int) -> list[float]:
    """n angles in (0, 1.5] rad, no two consecutive ones equal (no cache hits)."""
    return [1.5 * (0.5 + 0.5 * math.sin(0.37 * k)) + 1e-6 * (k % 7) for k in range(n)]


def pressures(n: int) -> list[float]:
    """n gauge pressures in [3450, 10350] Pa around the paper's 6900 Pa, no two consecutive
    ones equal (as a gas model would drive ``p``)."""
    return [6900.0 * (1.0 + 0.5 * math.sin(0.23 * k)) for k in range(n)]


def _float_access(instance):
    if hasattr(instance, "setFloat64"):  # FMI 3.0
        return instance.setFloat64, instance.getFloat64
    return instance.setReal, instance.getReal


def _rows(values: Sequence) -> list[list[float]]:
    """Each call's input values as a list (a bare number: one input)."""
    return [list(v) if isinstance(v, (tuple, list)) else [v] for v in values]


def cs_steps(slave, vr_in, vr_out: list[int], values: Sequence) -> float:
    """Seconds per co-simulation step: set the inputs ``vr_in`` (a value reference or a
    list) to the call's row of ``values`` (one set call), doStep, get ``vr_out`` (FMI 2.0:
    fmi2SetReal, fmi2DoStep, fmi2GetReal; FMI 3.0: the Float64 ones and fmi3DoStep)."""
    set_value, get_value = _float_access(slave)
    do_step = slave.doStep
    vin = list(vr_in) if isinstance(vr_in, (tuple, list)) else [vr_in]
    rows = _rows(values)
    t = 0.0
    t0 = time.perf_counter()
    for row in rows:
        set_value(vin, row)
        do_step(t, STEP)
        get_value(vr_out)
        t += STEP
    return (time.perf_counter() - t0) / len(rows)


def me_evaluations(model, vr_in, vr_out: list[int], values: Sequence) -> float:
    """Seconds per model-exchange evaluation in continuous-time mode: set the inputs +
    get vr_out (as cs_steps, without the step)."""
    set_value, get_value = _float_access(model)
    vin = list(vr_in) if isinstance(vr_in, (tuple, list)) else [vr_in]
    rows = _rows(values)
    t0 = time.perf_counter()
    for row in rows:
        set_value(vin, row)
        get_value(vr_out)
    return (time.perf_counter() - t0) / len(rows)


class Loaded:
    """One FMU extracted into ``unzipdir`` by the loader, with a co-simulation instance
    past initialization (``slave``) and, if it has model exchange and ``model`` is true,
    a model-exchange instance in continuous-time mode (``model``, else None)."""

    def __init__(self, path: Path, unzipdir: Path, model: bool = True):
        self.fmu = fmu = FMU(path, unzipdir=unzipdir)
        self.md, self.vr, self.dir = fmu.model_description, fmu.vr, Path(fmu.directory)
        self.ident = fmu.cs_identifier
        self.slave = fmu.slave(self.ident + "_cs")
        fmu.initialize(self.slave)
        self.model = None
        if model and fmu.me_identifier is not None:
            self.model = m = fmu.model(self.ident + "_me")
            fmu.initialize(m)
            if fmu.fmi_version == 3:
                m.updateDiscreteStates()
            else:
                while m.newDiscreteStates()[0]:
                    pass
            m.enterContinuousTimeMode()

    def library(self, platform: str, extension: str = ".so") -> Path:
        """The FMU's binary for ``platform`` (a folder name under binaries/)."""
        return self.dir / "binaries" / platform / (self.ident + extension)

    def close(self) -> None:
        for inst in (self.slave, self.model):
            if inst is not None:
                FMU.release(inst)


def compile_host(source: Path, exe: Path, extra_flags: Sequence[str] = ()) -> Path:
    """A C host (tests/native_host/) compiled with gcc -O2 against fmpy's FMI headers."""
    from tubefold.fmu_src.native.build import fmi_include_dir

    subprocess.run(["gcc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", *extra_flags, f"-I{fmi_include_dir()}",
                    str(source), "-o", str(exe), "-ldl", "-lm"], check=True)
    return exe


def host_cell(exe: Path, library: Path, guid: str, mode: str, calls: int, rounds: int, nout: int,
              env: Optional[dict] = None) -> str:
    """"fastest round / median" ns per call of a C host run (``exe library guid mode calls
    rounds nout``; it prints a ``ns_per_step`` line), or "n/a" if it cannot run."""
    cmd = [str(exe), str(library), guid, mode, str(calls), str(rounds), str(nout)]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    except subprocess.TimeoutExpired:
        return "n/a"
    for line in res.stdout.splitlines():
        if line.startswith("ns_per_step"):
            _, lo, med = line.split()
            return f"{float(lo):.1f} / {float(med):.1f}"
    return "n/a"


def ratio_cell(reference: Sequence[float], measured: Sequence[float]) -> tuple[float, float, str]:
    """Medians of both [us] and "median ratio / ratio of the fastest rounds"."""
    a, b = statistics.median(reference) * 1e6, statistics.median(measured) * 1e6
    return a, b, f"{b / a:.3f} / {min(measured) / min(reference):.3f}"


def version(dist: str) -> str:
    """The installed version of ``dist`` ("?" if unknown)."""
    try:
        from importlib.metadata import version as _v

        return _v(dist)
    except Exception:  # pragma: no cover
        return "?"
