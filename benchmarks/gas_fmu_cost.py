"""Per-call cost of TubeGas.fmu, FMI 2.0 and 3.0, side by side with the trivial native FMU
with the same number of states (TubeGasTrivial): a co-simulation step and a
model-exchange evaluation, through fmpy.

    .venv/bin/python benchmarks/gas_fmu_cost.py [--steps 10000] [--rounds 15] [--host-steps 500000]

* Co-simulation step: set V + doStep + get the outputs (p only; all seven Real outputs).
  TubeGas takes the library's step (ControlVolume.advance: two orifice flows); the
  trivial FMU its own Euler step of linear derivatives.
* Model-exchange evaluation, what an integrator does per right-hand side: setTime, set
  the three states, set V and dV_dt, get the three derivatives (and, in the second
  scene, the two event indicators).

TubeGasTrivial (fmu_src/models/TubeGasTrivial/) has TubeGas's variables, its three
states and two indicators, every value linear in the states and inputs, and its own
co-simulation step, behind the same FMI layers and built by the same builder: the
ratios measure the gas model alone.  The gas is the costliest case: adiabatic, the
orifice subsonic all along (p_s = 100 kPa, the tube between 0.6 and 0.95 p_s: log1p, two
expm1 and a sqrt per flow), no two consecutive calls at the same values.  All FMUs are loaded at once and measured in alternating rounds; the table
gives the medians and the ratio of the medians / of the fastest rounds.  The same calls
in the plain C host tests/native_host/gas_host.c (FMI 2.0, compiled here, no Python in
the process) show what the model itself costs, in ns per call.

Target: at most 1.2 x the trivial native FMU, per CS step and per ME evaluation.
"""
from __future__ import annotations

import ctypes
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import ROOT, Loaded, arguments, compile_host, host_cell, ratio_cell, version  # noqa: E402

HOST = ROOT / "tests" / "native_host" / "gas_host.c"

#: the gas: nitrogen, adiabatic, an orifice at 100 kPa, the tube at 0.6 p_s at the start
GAS = {"p_s": 1.0e5, "p_start": 6.0e4, "A": 1.0e-6, "Cd": 0.8}
INTEGERS = {"thermal": 1, "supply": 1}
STEP = 1e-5  # communication step [s]: 3 s of gas over 15 rounds, subsonic all along
OUTPUTS = ("p", "p_abs", "T", "m", "mdot", "U", "W")


def build(tmp: Path) -> dict:
    """{(label, FMI version): Loaded}: TubeGasTrivial and TubeGas, FMI 2.0 and 3.0, each
    with a co-simulation and a model-exchange instance of the gas above."""
    from tubefold.fmu_src.build import build_fmu

    loaded = {}
    for v in (2, 3):
        for label, name in (("trivial", "TubeGasTrivial"), ("TubeGas", "TubeGas")):
            fmu = build_fmu(tmp / f"fmi{v}", name, kind="native", fmi_version=v, platforms=["x86_64-linux"])
            loaded[(label, v)] = _Gas(fmu, tmp / f"{name}{v}")
    return loaded


class _Gas(Loaded):
    """A Loaded FMU whose instances start from the benchmark's gas."""

    def __init__(self, path: Path, unzipdir: Path):
        from tubefold.deploy.fmu import FMU

        self.fmu = fmu = FMU(path, unzipdir=unzipdir)
        self.md, self.vr, self.dir = fmu.model_description, fmu.vr, Path(fmu.directory)
        self.ident = fmu.cs_identifier
        self.slave = fmu.slave(self.ident + "_cs")
        fmu.initialize(self.slave, GAS, INTEGERS)
        self.model = m = fmu.model(self.ident + "_me")
        fmu.initialize(m, GAS, INTEGERS)
        update = m.updateDiscreteStates if fmu.fmi_version == 3 else m.newDiscreteStates
        while update()[0]:
            pass
        m.enterContinuousTimeMode()


def volumes(n: int) -> list[float]:
    """The co-simulation's volumes at the steps' ends [m^3]: 3.9 L with a ripple (no two
    consecutive steps alike)."""
    return [0.0039 * (1.0 + 1e-3 * math.sin(0.37 * k)) for k in range(1, n + 1)]


def states(n: int) -> list[tuple[float, float, float, float, float]]:
    """(m, U, W, V, dV/dt) of model-exchange evaluations: the tube between 0.6 and 0.95
    p_s (subsonic), T from 250 to 350 K, V and dV/dt swept."""
    R, gamma = 296.8, 1.4
    out = []
    for k in range(n):
        s = 0.5 + 0.5 * math.sin(0.37 * k)
        p = GAS["p_s"] * (0.6 + 0.35 * s)
        T = 250.0 + 100.0 * (0.5 + 0.5 * math.cos(0.23 * k))
        V = 0.0039 * (1.0 + 0.2 * s)
        m = p * V / (R * T)
        out.append((m, m * R / (gamma - 1.0) * T, 1.0 + s, V, 0.01 * math.sin(0.11 * k)))
    return out


def _access(instance):
    if hasattr(instance, "setFloat64"):  # FMI 3.0
        return instance.setFloat64, instance.getFloat64
    return instance.setReal, instance.getReal


def cs_steps(slave, vr_v: int, vr_out: list[int], vs: list[float], t0: float) -> tuple[float, float]:
    """(seconds per step, the time reached): set V + doStep + get vr_out."""
    set_value, get_value = _access(slave)
    do_step, vin, t = slave.doStep, [vr_v], t0
    start = time.perf_counter()
    for v in vs:
        set_value(vin, [v])
        do_step(t, STEP)
        get_value(vr_out)
        t += STEP
    return (time.perf_counter() - start) / len(vs), t


def me_evaluations(model, vr_in: list[int], points, indicators: bool) -> float:
    """Seconds per right-hand side: setTime + setContinuousStates + set V, dV_dt +
    getDerivatives (+ getEventIndicators)."""
    set_value, _ = _access(model)
    x, dx, z = (ctypes.c_double * 3)(), (ctypes.c_double * 3)(), (ctypes.c_double * 2)()
    set_time, set_states = model.setTime, model.setContinuousStates
    get_dx = model.getContinuousStateDerivatives if hasattr(model, "getContinuousStateDerivatives") \
        else model.getDerivatives
    get_z = model.getEventIndicators
    t, start = 0.0, time.perf_counter()
    for m, U, W, V, dV in points:
        set_time(t)
        x[0], x[1], x[2] = m, U, W
        set_states(x, 3)
        set_value(vr_in, [V, dV])
        get_dx(dx, 3)
        if indicators:
            get_z(z, 2)
        t += 1e-6
    return (time.perf_counter() - start) / len(points)


def main(argv=None) -> int:
    ap = arguments(__doc__, steps=10000, rounds=15, host_calls="calls")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="gas_bench_") as tmpd:
        fmus = build(Path(tmpd))
        vs, points = volumes(args.steps), states(args.steps)
        scenes = {("CS step", "p only"): ("p",), ("CS step", "all outputs"): OUTPUTS,
                  ("ME evaluation", "derivatives"): False, ("ME evaluation", "derivatives + indicators"): True}
        cost = {(scene, key): [] for scene in scenes for key in fmus}
        clock = {key: 0.0 for key in fmus}
        for _ in range(args.rounds):
            for scene, what in scenes.items():
                for key, ld in fmus.items():
                    if scene[0] == "CS step":
                        dt, clock[key] = cs_steps(ld.slave, ld.vr["V"], [ld.vr[n] for n in what], vs, clock[key])
                    else:
                        dt = me_evaluations(ld.model, [ld.vr["V"], ld.vr["dV_dt"]], points, what)
                    cost[(scene, key)].append(dt)
        regime = _regimes(fmus)
        print(f"per-call cost through fmpy, median of {args.rounds} rounds x {args.steps} calls, "
              f"Python {sys.version.split()[0]}, fmpy {version('fmpy')}; the gas's regime at the end: {regime}\n")
        print("| FMI | call | scene | trivial native, 3 states [us] | TubeGas [us] | ratio (median / fastest rounds) |")
        print("|---|---|---|---:|---:|---:|")
        for v in (2, 3):
            for scene in scenes:
                a, b, ratio = ratio_cell(cost[(scene, ("trivial", v))], cost[(scene, ("TubeGas", v))])
                print(f"| {v}.0 | {scene[0]} | {scene[1]} | {a:.2f} | {b:.2f} | {ratio} |")
        worst = max(statistics.median(cost[(s, ("TubeGas", v))]) / statistics.median(cost[(s, ("trivial", v))])
                    for s in scenes for v in (2, 3))
        print(f"\nlargest median ratio: {worst:.3f} (target 1.2)")
        print(f"\nper-call cost in the plain C host (tests/native_host/gas_host.c, gcc -O2, FMI 2.0), "
              f"{args.rounds} rounds x {args.host_steps} calls, ns per call (fastest round / median)\n")
        print("| call | trivial native, 3 states | TubeGas |")
        print("|---|---:|---:|")
        exe = compile_host(HOST, Path(tmpd) / "gas_host")
        for call, mode in (("CS step (set V, doStep, get p)", "bench"),
                           ("ME evaluation (derivatives + indicators)", "benchme")):
            cells = [host_cell(exe, fmus[(label, 2)].library("linux64"), fmus[(label, 2)].md.guid, mode,
                               args.host_steps, args.rounds, 1, env={"PATH": "/usr/bin:/bin"})
                     for label in ("trivial", "TubeGas")]
            print(f"| {call} | " + " | ".join(cells) + " |")
        for ld in fmus.values():
            ld.close()
    return 0


def _regimes(fmus) -> str:
    """The co-simulated gas's regime (choked, subsonic, shut) after the runs, per FMI version."""
    names = ("prescribed", "choked", "subsonic", "shut")
    out = []
    for v in (2, 3):
        s = fmus[("TubeGas", v)].slave
        code = (s.getInt64 if v == 3 else s.getInteger)([fmus[("TubeGas", v)].vr["regime"]])[0]
        out.append(f"FMI {v}.0 {names[code]}")
    return ", ".join(out)


if __name__ == "__main__":
    sys.exit(main())
