"""Deploy a z-folded pressurized tube from a scene file, as `tubefold deploy` does
(histories, pictures, a summary), optionally through an FMU and with the checks of the
run (energy book, convergence in the step, the library law instead, the p^(-1/2)
scaling, the regularization width).

    python examples/zfold_deployment.py [SCENE.toml] [--quick] [--checks] [--out DIR] [--json PATH]
                                        [--fmu PATH | --fmu build] [--interface model-exchange]
                                        [--step H] [--segments N] [--damping ZETA] [--phi0 RAD] ...

The scenes beside this script: ``zfold_default.toml`` (the paper's tube in 6 segments,
a step to 6900 Pa at t = 0, undamped: the default), ``zfold_damped.toml`` (dampers,
run until settled), ``zfold_gravity.toml`` (damped, on the ground: it settles at its
static equilibrium) and ``zfold_gas.toml`` (inflated by nitrogen through an orifice).
The options --segments, --damping, --phi0, ... change the scene's fields; ``--fmu PATH``
drives the folds with TubeKink.fmu or TubeKinkNative.fmu (FMI 2.0 or 3.0), ``--fmu
build`` builds TubeKink.fmu (or TubeKinkNative.fmu with --interface model-exchange)
into --out first.  ``--checks`` (constant-pressure scenes without gravity) runs the
checks of ``tubefold.deploy.studies`` and prints them.  ``--json PATH`` writes the
summary of `tubefold deploy --json`.  Exit status 0, 1 if a check fails, 2 for bad
input (one line on stderr).  ``--quick``: h = 1e-4 s and no GIF, a few seconds.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # a source checkout without an installed tubefold
    sys.path.insert(0, str(ROOT))

from tubefold import PARTITIONS  # noqa: E402
from tubefold import deploy as zf  # noqa: E402
from tubefold.deploy.command import deploy_scene, summary_text  # noqa: E402
from tubefold.deploy.scene import FIELDS, SceneError, read_scene  # noqa: E402
from tubefold.deploy.studies import check_damped_deployment, check_deployment, check_lines  # noqa: E402

HERE = Path(__file__).resolve().parent
#: communication steps [s]: the default run and --quick
DEFAULT_STEP = 5e-5
QUICK_STEP = 1e-4
_CHECK = {f.name: f.check for f in FIELDS}


def field(name: str, convert=float):
    """An argparse type: the scene field ``name``'s own check, as a one-line usage error."""
    def parse(text: str):
        try:
            return _CHECK[name](name, convert(text))
        except (ValueError, SceneError) as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def positive_step(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        x = float("nan")
    if not (x > 0.0 and x < float("inf")):
        raise argparse.ArgumentTypeError(f"the communication step must be a number > 0 [s], got {text!r}")
    return x


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "),
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 2)[2])
    ap.add_argument("scene", nargs="?", default=str(HERE / "zfold_default.toml"),
                    help="the scene (default: zfold_default.toml beside this script)")
    ap.add_argument("--quick", action="store_true", help=f"step {QUICK_STEP:g} s, no GIF: a few seconds")
    ap.add_argument("--checks", action="store_true", help="run and print the checks (constant p, no gravity)")
    ap.add_argument("--fmu", default=None, help="TubeKink.fmu or TubeKinkNative.fmu (FMI 2.0 or 3.0) for the "
                    "folds, or 'build' to build one into --out (default: the scene's law, the library's)")
    ap.add_argument("--interface", default="co-simulation", choices=zf.INTERFACES, help="how the FMU is driven")
    ap.add_argument("--out", default="dist/zfold", help="output directory (default %(default)s)")
    ap.add_argument("--json", default=None, metavar="PATH", help="write the summary as JSON to PATH")
    ap.add_argument("--gif", action="store_true", help="also write an animated GIF")
    ap.add_argument("--no-plots", action="store_true", help="write no picture")
    ap.add_argument("--csv", action="store_true", help="the histories as CSV instead of Parquet")
    ap.add_argument("--step", type=positive_step, default=None,
                    help=f"communication step [s] (default: the scene's, else {DEFAULT_STEP:g}; --quick {QUICK_STEP:g})")
    ap.add_argument("--segments", type=field("segments", int), help="number of segments (>= 3)")
    ap.add_argument("--segment-length", type=field("segment_length"), help="[m]")
    ap.add_argument("--radius", type=field("radius"), help="R0 [m]")
    ap.add_argument("--pressure", type=field("pressure"), help="gauge pressure p [Pa]")
    ap.add_argument("--tip-mass", type=field("tip_mass"), help="point mass at the free end [kg]")
    ap.add_argument("--partition", choices=PARTITIONS)
    ap.add_argument("--phi-reg", type=field("phi_reg"), help="the law's ramp half width [rad]")
    ap.add_argument("--phi0", type=field("phi0"), help="start angle |phi| of every fold [rad], below pi/2")
    ap.add_argument("--damping", type=field("damping"), metavar="ZETA", help="the folds' damping ratio zeta >= 0")
    return ap


def get_fmu(choice: str, out: Path, native: bool) -> Path:
    """--fmu: a path, or 'build': TubeKink.fmu (TubeKinkNative.fmu when ``native``) built into ``out``."""
    if choice != "build":
        return Path(choice)
    from tubefold.fmu_src.build import build_fmu

    fmu = build_fmu(out, "TubeKink", kind="native" if native else "python")
    print(f"built {fmu}")
    return fmu


def main(argv=None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    try:
        scene, settings = read_scene(args.scene)
        names = ("segments", "segment_length", "radius", "pressure", "tip_mass", "partition", "phi_reg", "phi0",
                 "damping")
        scene = scene.replace(**{n: getattr(args, n) for n in names if getattr(args, n) is not None})
    except SceneError as exc:
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    step = args.step or (QUICK_STEP if args.quick else settings.get("step", DEFAULT_STEP))
    law = "library"
    if args.fmu:
        out.mkdir(parents=True, exist_ok=True)
        law = str(get_fmu(args.fmu, out, native=args.interface == "model-exchange"))
    elif settings.get("law", "library") != "library":
        law = str(Path(args.scene).parent / settings["law"])
    until = settings.get("until") if scene.damping > 0 else None
    try:
        d, summary = deploy_scene(scene, out, step=step, law=law, interface=args.interface, until=until,
                                  t_max=settings.get("t_max"), table_format="csv" if args.csv else "parquet",
                                  plots=not args.no_plots, gif=args.gif and not args.quick)
    except (SceneError, ValueError, RuntimeError) as exc:
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    label = "the library law" if law == "library" else f"{Path(law).name} by {args.interface}"
    print(f"{Path(args.scene).name}: {scene!r} through {label}")
    sys.stdout.write(summary_text(summary))
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(summary, indent=2) + "\n")
        print(f"wrote {path}")
    if not args.checks:
        return 0
    if scene.has_gas or scene.has_gravity:
        print("checks: the checks are those of the constant-pressure tube without gravity; none run")
        return 0
    with (zf.FMU(law) if law != "library" else _Library()) as opened:
        choice = "library" if law == "library" else (
            (lambda z: zf.joints_for(z, opened, args.interface)))
        check = check_damped_deployment if scene.damping > 0 else check_deployment
        kw = {"quick": args.quick} if scene.damping > 0 else {}
        res = check(scene, choice, step, **kw)
    for line in check_lines(res):
        print(line)
    failed = [k for k, v in res["checks"].items() if not v]
    print(f"checks: {'all passed' if not failed else 'FAILED: ' + ', '.join(failed)} "
          f"({time.perf_counter() - t0:.1f} s in all)")
    return 0 if not failed else 1


class _Library:
    """A stand-in context for the library law (nothing to open)."""

    def __enter__(self):
        return "library"

    def __exit__(self, *exc):
        return None


if __name__ == "__main__":
    sys.exit(main())
