"""Per-call cost of the FMI 3.0 TubeKinkNative.fmu, side by side with a trivial FMI 3.0 FMU.

    .venv/bin/python benchmarks/native_step_cost_fmi3.py [--steps 10000] [--rounds 15]
        [--fmu dist/fmi3/TubeKinkNative.fmu] [--fmi2 dist/TubeKinkNative.fmu]

Through fmpy (one process, all FMUs loaded at once, measured in alternating rounds):

* co-simulation step: fmi3SetFloat64(phi) + fmi3DoStep + fmi3GetFloat64(outputs)
  (fmpy.fmi3.FMU3Slave), reading M only and all six outputs;
* model-exchange evaluation in continuous-time mode: fmi3SetFloat64(phi) +
  fmi3GetFloat64(M) (fmpy.fmi3.FMU3Model).

The trivial FMU (built here, the same compiler and flags) has the same modelDescription
(variables, value references, event indicators; its own model identifier and token) and
outputs = constants x phi: it sets the floor fmpy and FMI 3.0 put under any FMU.  The
FMI 2.0 TubeKinkNative.fmu runs in the same rounds (fmpy.fmi2.FMU2Slave, fmi2SetReal +
fmi2DoStep + fmi2GetReal) for the comparison of the two layers.  phi sweeps the domain,
so no two consecutive calls see the same angle.  The tables give the median over the
rounds and, for the ratios, also the ratio of the fastest rounds (the least disturbed by
other load).  Then the same co-simulation steps in a plain C host
(tests/native_host/host_fmi3.c, no Python in the process), ns per step.

Target (issue 12): per step through fmpy at most 1.2 x the trivial FMI 3.0 FMU.
Without --fmu / --fmi2 the FMUs are built first.
"""
from __future__ import annotations

import re
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import (OUTPUTS, ROOT, Loaded, arguments, compile_host, cs_steps, host_cell, me_evaluations,  # noqa: E402
                    ratio_cell, sweep, version)

HOST_C = ROOT / "tests" / "native_host" / "host_fmi3.c"
TRIVIAL_ID = "TubeKinkTrivial3"

#: The functions the trivial FMU implements; every other fmi3 function returns fmi3Error.
TRIVIAL_C = r"""
/* A trivial FMI 3.0 FMU with TubeKink's variables: outputs = constants x phi. */
#include <stdlib.h>
#include "fmi3Functions.h"

typedef struct { double v[13]; fmi3Int64 partition; } T;
static const double K[7] = {0.0, 0.29, 0.9, 0.1, 2.0, 0.5, -0.5};

static fmi3Instance create(void)
{
    T *c = (T *)calloc(1, sizeof *c);
    if (c) { c->v[7] = 6900.0; c->v[8] = 0.03; c->v[9] = 1.38; c->v[11] = 1e-3; }
    return c;
}
FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }
FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(fmi3String n, fmi3String t, fmi3String r, fmi3Boolean v,
    fmi3Boolean l, fmi3Boolean e, fmi3Boolean a, const fmi3ValueReference q[], size_t nq, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback u) { return create(); }
FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String n, fmi3String t, fmi3String r, fmi3Boolean v,
    fmi3Boolean l, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) { return create(); }
FMI3_Export void fmi3FreeInstance(fmi3Instance c) { free(c); }
FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                      const fmi3Float64 x[], size_t nx)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (vr[i] < 13) ((T *)c)->v[vr[i]] = x[i];
    return fmi3OK;
}
FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 x[],
                                      size_t nx)
{
    const T *t = (const T *)c;
    size_t i;
    for (i = 0; i < n; i++)
        x[i] = vr[i] >= 1 && vr[i] <= 6 ? K[vr[i]] * t->v[0] : vr[i] < 13 ? t->v[vr[i]] : 0.0;
    return fmi3OK;
}
FMI3_Export fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int64 x[],
                                    size_t nx)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (vr[i] == 10) ((T *)c)->partition = x[i];
    return fmi3OK;
}
FMI3_Export fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int64 x[],
                                    size_t nx)
{
    size_t i;
    for (i = 0; i < n; i++)
        x[i] = vr[i] == 10 ? ((T *)c)->partition : 0;
    return fmi3OK;
}
FMI3_Export fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean b, fmi3Boolean *e,
                                  fmi3Boolean *s, fmi3Boolean *r, fmi3Float64 *last)
{
    *e = *s = *r = fmi3False;
    *last = t + h;
    return fmi3OK;
}
FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *d,
                                                fmi3Boolean *e, fmi3Boolean *f, fmi3Float64 *g)
{
    *a = *b = *d = *e = *f = fmi3False;
    *g = 0.0;
    return fmi3OK;
}
FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean a, fmi3Float64 b, fmi3Float64 d,
                                                   fmi3Boolean e, fmi3Float64 f) { return fmi3OK; }
FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[])
{ return fmi3OK; }
FMI3_Export fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { return fmi3OK; }
FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { return fmi3OK; }
FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return fmi3OK; }
FMI3_Export fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
FMI3_Export fmi3Status fmi3Reset(fmi3Instance c) { return fmi3OK; }
"""
_TYPEDEF = re.compile(r"typedef\s+([\w ]+?\*?)\s*(fmi3\w+)TYPE\s*\(([^;]*?)\)\s*;", re.S)


def trivial_source(include_dir: Path) -> str:
    """TRIVIAL_C and, for every other function the FMI 3.0 header declares, one returning
    fmi3Error (fmpy binds every fmi3 function when it loads an FMU)."""
    done = set(re.findall(r"(fmi3\w+)\(", TRIVIAL_C))
    stubs = []
    for ret, name, params in _TYPEDEF.findall((include_dir / "fmi3FunctionTypes.h").read_text()):
        if name in done:
            continue
        body = "return NULL;" if ret.strip() == "fmi3Instance" else "" if ret.strip() == "void" else "return fmi3Error;"
        stubs.append(f"FMI3_Export {ret.strip()} {name}({' '.join(params.split())}) {{ {body} }}")
    return TRIVIAL_C + "\n".join(stubs) + "\n"


def build_trivial(dest: Path) -> Path:
    """TubeKinkTrivial3.fmu: trivial_source(), compiled as TubeKinkNative is, with its modelDescription."""
    from fmu_src.build_native import compile_shared_library, fmi_include_dir, pack_fmu
    from fmu_src.build_native_fmi3 import PLATFORM, event_indicators
    from fmu_src.model_description_fmi3 import model_description

    stage = dest / "stage"
    (stage / "sources").mkdir(parents=True)
    src = stage / "sources" / "trivial.c"
    src.write_text(trivial_source(fmi_include_dir()))
    compile_shared_library([src], stage / "binaries" / PLATFORM / (TRIVIAL_ID + ".so"),
                           extra_flags=["-Wno-unused-parameter"])
    (stage / "modelDescription.xml").write_bytes(model_description(
        TRIVIAL_ID, event_indicators=event_indicators(), description="Trivial FMU with TubeKink's variables "
        "(benchmark reference)", token_content=[src.read_bytes()]))
    return pack_fmu(stage, dest / (TRIVIAL_ID + ".fmu"))


def main(argv=None) -> int:
    ap = arguments(__doc__, steps=10000, rounds=15, host_calls="steps")
    ap.add_argument("--fmu", type=Path, help="the FMI 3.0 TubeKinkNative.fmu (default: build one)")
    ap.add_argument("--fmi2", type=Path, help="the FMI 2.0 TubeKinkNative.fmu (default: build one)")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="native_bench3_") as tmpd:
        tmp = Path(tmpd)
        from fmu_src.build_native import build_native_fmu

        fmu3 = args.fmu or build_native_fmu(tmp / "fmi3", fmi_version=3)
        fmu2 = args.fmi2 or build_native_fmu(tmp / "fmi2")
        from fmu_src.build_native_fmi3 import PLATFORM

        kinds = {"trivial FMI 3.0": Loaded(build_trivial(tmp / "trivial"), tmp / "trivial_x"),
                 "TubeKinkNative FMI 3.0": Loaded(Path(fmu3), tmp / "fmi3_x"),
                 "TubeKinkNative FMI 2.0": Loaded(Path(fmu2), tmp / "fmi2_x", model=False)}
        trivial, native, _ = kinds.values()

        n = args.steps
        phis = sweep(n)
        scenes = {"CS step, M only": ("cs", ("M",)), "CS step, all six outputs": ("cs", OUTPUTS),
                  "ME evaluation, M": ("me", ("M",))}
        cost = {(label, scene): [] for label in kinds for scene in scenes}
        for _ in range(args.rounds):
            for scene, (kind, names) in scenes.items():
                for label, ld in kinds.items():
                    vr_out = [ld.vr[x] for x in names]
                    if kind == "cs":
                        cost[(label, scene)].append(cs_steps(ld.slave, ld.vr["phi"], vr_out, phis))
                    elif ld.model is not None and ld.fmu.fmi_version == 3:
                        cost[(label, scene)].append(me_evaluations(ld.model, ld.vr["phi"], vr_out, phis))

        print(f"per-call cost through fmpy, median of {args.rounds} rounds x {n} calls, Python "
              f"{sys.version.split()[0]}, fmpy {version('fmpy')}\n")
        print("| scene | trivial FMI 3.0 [us] | TubeKinkNative FMI 3.0 [us] | ratio (median / fastest) "
              "| TubeKinkNative FMI 2.0 [us] |")
        print("|---|---:|---:|---:|---:|")
        for scene in scenes:
            a, b, ratio = ratio_cell(*(cost[(label, scene)] for label in list(kinds)[:2]))
            c2 = cost[("TubeKinkNative FMI 2.0", scene)]
            fmi2 = f"{statistics.median(c2) * 1e6:.2f}" if c2 else "n/a"
            print(f"| {scene} | {a:.2f} | {b:.2f} | {ratio} | {fmi2} |")

        exe = compile_host(HOST_C, tmp / "host_fmi3", ["-D_POSIX_C_SOURCE=200809L"])
        print(f"\nco-simulation steps in a plain C host (tests/native_host/host_fmi3.c, gcc -O2), "
              f"{args.rounds} rounds x {args.host_steps} steps, ns per step (fastest / median)\n")
        print("| scene | trivial FMI 3.0 | TubeKinkNative FMI 3.0 |")
        print("|---|---:|---:|")
        for scene, nout in (("M only", 1), ("all six outputs", 6)):
            cells = [host_cell(exe, ld.library(PLATFORM), ld.md.guid, "bench", args.host_steps, args.rounds, nout)
                     for ld in (trivial, native)]
            print(f"| {scene} | " + " | ".join(cells) + " |")
        for ld in kinds.values():
            ld.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
