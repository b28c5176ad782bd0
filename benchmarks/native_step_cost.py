"""Per-call cost of TubeKinkNative.fmu, side by side with a trivial native FMU: a
co-simulation step and a model-exchange evaluation.

    .venv/bin/python benchmarks/native_step_cost.py [--steps 10000] [--rounds 15]
        [--native dist/TubeKinkNative.fmu] [--host-steps 500000]

* Co-simulation step: fmi2SetReal(phi) + fmi2DoStep + fmi2GetReal(outputs).
* Model-exchange evaluation (continuous-time mode): fmi2SetReal(phi) + fmi2GetReal(outputs).

The trivial FMU has the same variables and modelDescription (both interfaces), outputs
= constants times phi, every other function a one-liner, and is built here with the same
compiler and flags.  Two hosts:

* fmpy (FMU2Slave and FMU2Model, in this process): both FMUs loaded at once, measured in
  alternating rounds; the tables give the median over the rounds and, for the ratio,
  also the ratio of the fastest rounds (the least disturbed by other load).  Two scenes:
  reading M only, and reading all six outputs.  phi sweeps the domain (0, 1.5], so no
  two consecutive calls see the same angle, and in model exchange the FMU stays on its
  branch's continuation or follows phi (no event handling is timed).
* a plain C host (tests/native_host/host.c, compiled here, no Python in the process):
  the same calls, ns per call, minimum and median of the rounds.

Targets (issue 10): through fmpy at most 1.2 x the trivial native FMU, for both.
Without --native the FMU is built first.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import (OUTPUTS, ROOT, Loaded, arguments, compile_host, cs_steps, host_cell, me_evaluations,  # noqa: E402
                    ratio_cell, sweep, version)

HOST_C = ROOT / "tests" / "native_host" / "host.c"

TRIVIAL_C = r"""
/* A trivial FMI 2.0 FMU (model exchange and co-simulation) with TubeKink's variables:
 * outputs = constants x phi. */
#include <stdlib.h>
#include "fmi2Functions.h"

typedef struct { double v[12]; int partition; } T;
static const double K[7] = {0.0, 0.29, 0.9, 0.1, 2.0, 0.5, -0.5};

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Component fmi2Instantiate(fmi2String n, fmi2Type t, fmi2String g, fmi2String r,
                              const fmi2CallbackFunctions *f, fmi2Boolean vis, fmi2Boolean log)
{
    T *c = (T *)calloc(1, sizeof *c);
    (void)n, (void)t, (void)g, (void)r, (void)f, (void)vis, (void)log;
    if (c) { c->v[7] = 6900.0; c->v[8] = 0.03; c->v[9] = 1.38; c->v[11] = 1e-3; }
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real x[])
{
    size_t i;
    for (i = 0; i < n; i++)
        if (vr[i] < 12) ((T *)c)->v[vr[i]] = x[i];
    return fmi2OK;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real x[])
{
    const T *t = (const T *)c;
    size_t i;
    for (i = 0; i < n; i++)
        x[i] = vr[i] >= 1 && vr[i] <= 6 ? K[vr[i]] * t->v[0] : vr[i] < 12 ? t->v[vr[i]] : 0.0;
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer x[])
{
    size_t i;
    for (i = 0; i < n; i++)
        if (vr[i] == 10) ((T *)c)->partition = x[i];
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer x[])
{
    size_t i;
    for (i = 0; i < n; i++)
        x[i] = vr[i] == 10 ? ((T *)c)->partition : 0;
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean b)
{
    (void)c, (void)t, (void)h, (void)b;
    return fmi2OK;
}
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{ (void)c, (void)on, (void)n, (void)cat; return fmi2OK; }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real s, fmi2Boolean d, fmi2Real e)
{ (void)c, (void)a, (void)b, (void)s, (void)d, (void)e; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean x[])
{ (void)c, (void)vr, (void)n, (void)x; return fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean x[])
{ (void)c, (void)vr, (void)n, (void)x; return fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String x[])
{ (void)c, (void)vr, (void)n, (void)x; return fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String x[])
{ (void)c, (void)vr, (void)n, (void)x; return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{ (void)c, (void)s, (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{ (void)c, (void)s, (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{ (void)c, (void)s, (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{ (void)c, (void)s; *v = fmi2False; return fmi2OK; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{ (void)c, (void)s, (void)v; return fmi2Discard; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c, (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c, (void)s, (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c, (void)s, (void)b, (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c, (void)s, (void)b, (void)n; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[])
{ (void)c, (void)u, (void)nu, (void)k, (void)nk, (void)dk, (void)du; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real x[])
{ (void)c, (void)vr, (void)n, (void)o, (void)x; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real x[])
{ (void)c, (void)vr, (void)n, (void)o, (void)x; return fmi2Error; }
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e)
{
    (void)c;
    e->newDiscreteStatesNeeded = e->terminateSimulation = e->nominalsOfContinuousStatesChanged = fmi2False;
    e->valuesOfContinuousStatesChanged = e->nextEventTimeDefined = fmi2False;
    e->nextEventTime = 0.0;
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean a, fmi2Boolean *e, fmi2Boolean *t)
{ (void)c, (void)a; *e = *t = fmi2False; return fmi2OK; }
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)c, (void)t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{ (void)c, (void)x; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{ (void)c, (void)x; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real x[], size_t n)
{ (void)c, (void)x; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{ (void)c, (void)x; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n)
{ size_t i; (void)c; for (i = 0; i < n; i++) z[i] = 1.0; return fmi2OK; }
"""


def build_trivial(dest: Path) -> Path:
    """TubeKinkTrivial.fmu: TRIVIAL_C, compiled as TubeKinkNative is, with its modelDescription."""
    import uuid

    import fmpy

    from fmu_src.build_native import compile_shared_library, native_model_description, pack_fmu

    stage = dest / "stage"
    (stage / "sources").mkdir(parents=True)
    src = stage / "sources" / "trivial.c"
    src.write_text(TRIVIAL_C)
    compile_shared_library([src], stage / "binaries" / fmpy.platform / ("TubeKinkTrivial" + fmpy.sharedLibraryExtension))
    (stage / "modelDescription.xml").write_bytes(native_model_description(
        "TubeKinkTrivial", "{" + str(uuid.uuid4()) + "}",
        description="Trivial FMU with TubeKink's variables (benchmark reference)", provides_directional_derivative=False))
    return pack_fmu(stage, dest / "TubeKinkTrivial.fmu")


def main(argv=None) -> int:
    ap = arguments(__doc__, steps=10000, rounds=15, host_calls="calls")
    ap.add_argument("--native", type=Path, help="TubeKinkNative.fmu (default: build one)")
    args = ap.parse_args(argv)

    import fmpy

    with tempfile.TemporaryDirectory(prefix="native_bench_") as tmpd:
        tmp = Path(tmpd)
        native = args.native
        if native is None:
            from fmu_src.build_native import build_native_fmu

            native = build_native_fmu(tmp / "dist", win64=False)
        kinds = {"trivial native": Loaded(build_trivial(tmp / "trivial"), tmp / "TubeKinkTrivial"),
                 "TubeKinkNative": Loaded(Path(native), tmp / "TubeKinkNative")}

        n = args.steps
        phis = sweep(n)
        scenes = {"M only": ("M",), "all six outputs": OUTPUTS}
        calls = {"CS step": lambda ld, vr_out: cs_steps(ld.slave, ld.vr["phi"], vr_out, phis),
                 "ME evaluation": lambda ld, vr_out: me_evaluations(ld.model, ld.vr["phi"], vr_out, phis)}
        cost = {(call, scene, label): [] for call in calls for scene in scenes for label in kinds}
        for _ in range(args.rounds):
            for call, run in calls.items():
                for scene, names in scenes.items():
                    for label, ld in kinds.items():
                        cost[(call, scene, label)].append(run(ld, [ld.vr[x] for x in names]))

        print(f"per-call cost through fmpy, median of {args.rounds} rounds x {n} calls, "
              f"Python {sys.version.split()[0]}, fmpy {version('fmpy')}\n")
        print("| call | scene | trivial native [us] | TubeKinkNative [us] | ratio (median / fastest rounds) |")
        print("|---|---|---:|---:|---:|")
        for call in calls:
            for scene in scenes:
                a, b, ratio = ratio_cell(*(cost[(call, scene, label)] for label in kinds))
                print(f"| {call} | {scene} | {a:.2f} | {b:.2f} | {ratio} |")

        exe = compile_host(HOST_C, tmp / "host")
        print(f"\nper-call cost in a plain C host (tests/native_host/host.c, gcc -O2), "
              f"{args.rounds} rounds x {args.host_steps} calls, ns per call (fastest round / median)\n")
        print("| call | scene | trivial native | TubeKinkNative |")
        print("|---|---|---:|---:|")
        for call, mode in (("CS step", "bench"), ("ME evaluation", "benchme")):
            for scene, nout in (("M only", 1), ("all six outputs", 6)):
                cells = [host_cell(exe, ld.library(fmpy.platform, fmpy.sharedLibraryExtension), ld.md.guid, mode,
                                   args.host_steps, args.rounds, nout, env={"PATH": "/usr/bin:/bin"})
                         for ld in kinds.values()]
                print(f"| {call} | {scene} | " + " | ".join(cells) + " |")
        for ld in kinds.values():
            ld.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
