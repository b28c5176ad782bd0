"""Per-call cost of TubeKinkNative.fmu, FMI 2.0 and 3.0, side by side with the trivial
native FMU of the same family: a co-simulation step and a model-exchange evaluation.

    .venv/bin/python benchmarks/native_step_cost.py [--steps 10000] [--rounds 15] [--host-steps 500000]

* Co-simulation step: set the inputs phi and p (one call) + doStep + get the outputs
  (fmi2SetReal, fmi2DoStep, fmi2GetReal; FMI 3.0: the Float64 functions and fmi3DoStep).
* Model-exchange evaluation in continuous-time mode: set phi and p + get the outputs.

p is an input, as a gas model (tubefold.deploy's master, TubeGas.fmu) drives it: it
sweeps [3450, 10350] Pa with phi, no two consecutive calls alike.

The trivial FMU is TubeKinkTrivial (fmu_src/models/TubeKinkTrivial/): TubeKink's
variables, outputs = constants x phi, behind the same FMI layers and built by the same
builder, so that the ratios measure the model (the law and its tables) alone.  Two
hosts:

* fmpy (FMU2Slave/FMU2Model, FMU3Slave/FMU3Model, in this process): all FMUs loaded at
  once, measured in alternating rounds; the tables give the median over the rounds
  and, for the ratio, also the ratio of the fastest rounds (the least disturbed by other
  load).  Scenes: reading M only, and reading every output.  phi sweeps the domain
  (0, 1.5], so no two consecutive calls see the same angle, and in model exchange the
  FMU stays on its branch's continuation or follows phi (no event handling is timed).
* plain C hosts (tests/native_host/host.c and host_fmi3.c, compiled here, no Python in
  the process): the same calls and sweeps, ns per call, fastest round and median.

Target: through fmpy at most 1.1 x the trivial native FMU, per CS step and per ME
evaluation.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import (ROOT, Loaded, arguments, compile_host, cs_steps, host_cell, me_evaluations,  # noqa: E402
                    pressures, ratio_cell, sweep, version)

HOSTS = {2: ROOT / "tests" / "native_host" / "host.c", 3: ROOT / "tests" / "native_host" / "host_fmi3.c"}
PLATFORM = {2: "linux64", 3: "x86_64-linux"}


def build(tmp: Path) -> dict:
    """{(label, FMI version): Loaded FMU}: TubeKinkTrivial and TubeKinkNative, FMI 2.0 and 3.0."""
    from tubefold.fmu_src.build import build_fmu

    loaded = {}
    for v in (2, 3):
        for label, name in (("trivial", "TubeKinkTrivial"), ("TubeKinkNative", "TubeKink")):
            fmu = build_fmu(tmp / f"fmi{v}", name, kind="native", fmi_version=v, platforms=["x86_64-linux"])
            loaded[(label, v)] = Loaded(fmu, tmp / f"{name}{v}")
    return loaded


def main(argv=None) -> int:
    ap = arguments(__doc__, steps=10000, rounds=15, host_calls="calls")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="native_bench_") as tmpd:
        tmp = Path(tmpd)
        fmus = build(tmp)
        outputs = [v.name for v in fmus[("TubeKinkNative", 2)].md.modelVariables if v.causality == "output"]
        rows = list(zip(sweep(args.steps), pressures(args.steps)))
        scenes = {"M only": ("M",), "all outputs": tuple(outputs)}
        calls = {"CS step": lambda ld, vr_out: cs_steps(ld.slave, [ld.vr["phi"], ld.vr["p"]], vr_out, rows),
                 "ME evaluation": lambda ld, vr_out: me_evaluations(ld.model, [ld.vr["phi"], ld.vr["p"]], vr_out,
                                                                    rows)}
        cost = {(call, scene, key): [] for call in calls for scene in scenes for key in fmus}
        for _ in range(args.rounds):
            for call, run in calls.items():
                for scene, names in scenes.items():
                    for key, ld in fmus.items():
                        cost[(call, scene, key)].append(run(ld, [ld.vr[x] for x in names]))

        print(f"per-call cost through fmpy (inputs phi and p), median of {args.rounds} rounds x {args.steps} "
              f"calls, Python {sys.version.split()[0]}, fmpy {version('fmpy')}\n")
        print("| FMI | call | scene | trivial native [us] | TubeKinkNative [us] | ratio (median / fastest rounds) |")
        print("|---|---|---|---:|---:|---:|")
        for v in (2, 3):
            for call in calls:
                for scene in scenes:
                    a, b, ratio = ratio_cell(*(cost[(call, scene, (label, v))] for label in ("trivial",
                                                                                           "TubeKinkNative")))
                    print(f"| {v}.0 | {call} | {scene} | {a:.2f} | {b:.2f} | {ratio} |")

        print(f"\nper-call cost in plain C hosts (tests/native_host/host.c, host_fmi3.c, gcc -O2), "
              f"{args.rounds} rounds x {args.host_steps} calls, ns per call (fastest round / median)\n")
        print("| FMI | call | scene | trivial native | TubeKinkNative |")
        print("|---|---|---|---:|---:|")
        for v in (2, 3):
            exe = compile_host(HOSTS[v], tmp / f"host{v}", ["-D_POSIX_C_SOURCE=200809L"] if v == 3 else [])
            modes = (("CS step", "bench"), ("ME evaluation", "benchme"))
            for call, mode in modes:
                for scene, nout in (("M only", 1), ("all outputs", len(outputs))):
                    cells = [host_cell(exe, fmus[(label, v)].library(PLATFORM[v]), fmus[(label, v)].md.guid, mode,
                                       args.host_steps, args.rounds, nout, env={"PATH": "/usr/bin:/bin"})
                             for label in ("trivial", "TubeKinkNative")]
                    print(f"| {v}.0 | {call} | {scene} | " + " | ".join(cells) + " |")
        for ld in fmus.values():
            ld.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
