"""The ``tubefold`` command line: kink and pinch laws as tables, the paper's figures,
and the FMU build.

    tubefold kink --phi 0.2 0.5 1.1 --partition wrinkled --pressure 6900
    tubefold pinch --delta 0.003 0.01 --end-stiffness 1
    tubefold figures DIR
    tubefold build-fmu [MODEL ...] [--kind native|python] [--fmi-version 2|3] [--out DIR]
    tubefold build-mujoco-plugin [--out DIR]
    tubefold deploy SCENE.toml [--out DIR] [--json] [--step H] [--law library|PATH.fmu] [--engine mujoco]
    tubefold sweep SPEC.toml --out RESULTS [--scheduler ADDRESS] [--workers N] [--csv [--convert]]
    tubefold sweep-plot RESULTS [--out DIR]

Errors are reported as one line on stderr with exit status 2 (no traceback).  A sweep
whose every case failed prints its summary and exits with status 1.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from typing import Sequence

from . import __version__
from .kink.exact import PARTITIONS
from .tube import Tube

# The paper's experiment (Sec. 2): R0 = 30 mm, L = 1.380 m; 6900 Pa is one of the
# pressures of Fig. 4.
DEFAULT_RADIUS = 0.03
DEFAULT_LENGTH = 1.38
DEFAULT_PRESSURE = 6900.0


class CLIError(Exception):
    """An error to report on one line with exit status 2."""


class CommandFailed(CLIError):
    """A command that ran and failed: what it wrote is printed, then the error on one
    line, exit status 1."""


def _tube_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--radius", type=float, default=DEFAULT_RADIUS, help="tube radius R0 [m] (default %(default)s)")
    p.add_argument("--length", type=float, default=DEFAULT_LENGTH, help="tube length L [m] (default %(default)s)")
    p.add_argument("--pressure", type=float, default=DEFAULT_PRESSURE,
                   help="internal pressure p [Pa] (default %(default)s)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--csv", action="store_true", help="write CSV instead of a table")
    out.add_argument("--json", action="store_true", help="write JSON instead of a table")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tubefold",
        description="Kink and pinch laws of pressurized tubes (Fay & Steele 2000) and the "
                    "TubeKink FMU.")
    parser.add_argument("--version", action="version", version=f"tubefold {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    k = sub.add_parser("kink", help="moment, end force and end displacement of a kinked tube",
                       description="Evaluate the kink law (Eqs. 49-51) at kink angles phi.")
    k.add_argument("--phi", type=float, nargs="+", required=True, metavar="RAD",
                   help="kink angles [rad], 0 <= phi <= pi/2")
    k.add_argument("--partition", default="minimum-energy",
                   choices=PARTITIONS,
                   help="model of the fold beyond phi = 1 (default %(default)s)")
    k.add_argument("--method", default="exact", choices=("exact", "table"),
                   help="exact quadrature or the verified table (default %(default)s)")
    _tube_arguments(k)

    q = sub.add_parser("pinch", help="force of the symmetric blade pinch",
                       description="Evaluate the pinch law (Eqs. 13-23, 43) at blade displacements delta.")
    q.add_argument("--delta", type=float, nargs="+", required=True, metavar="M",
                   help="displacement of each blade [m], 0 <= delta <= R0")
    q.add_argument("--end-stiffness", type=float, default=0.0,
                   help="dimensionless end stiffness C* of Eq. (18) (default %(default)s)")
    q.add_argument("--blade-width", type=float, default=0.0,
                   help="blade width [m] for the contact solution, Eq. (43) (default %(default)s)")
    _tube_arguments(q)

    f = sub.add_parser("figures", help="write the paper's theory figures (Figs. 3-6) as PNG",
                       description="Write PNGs of the theory curves of Figs. 3, 4, 5 and 6 for the "
                                   "paper's experiment (L = 1.38 m, R0 = 30 mm).")
    f.add_argument("directory", help="output directory (created if missing)")

    b = sub.add_parser("build-fmu", help="build the FMUs (TubeKinkNative.fmu, TubeKink.fmu, ...)",
                       description="Build the FMUs of the registered models (tubefold.fmu_src.registry): "
                                   "--kind native, the model in C behind the FMI 2.0 / 3.0 layers, no Python "
                                   "at run time (needs a C compiler and fmpy's FMI headers); --kind python, "
                                   "the pythonfmu slave (FMI 2.0 co-simulation; needs the 'fmu' extra).  "
                                   "Without MODEL: every product model; without --kind: every kind the "
                                   "model has in the FMI version.")
    b.add_argument("models", nargs="*", metavar="MODEL",
                   help="a model (TubeKink) or the name of one of its FMUs (TubeKinkNative: that kind only)")
    b.add_argument("--kind", choices=("native", "python"), action="append",
                   help="the kind of FMU (repeatable; default: every kind the model has)")
    b.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="FMI version (default %(default)s; python FMUs are FMI 2.0 only)")
    b.add_argument("--out", help="output directory (default dist; dist/fmi3 for --fmi-version 3)")
    b.add_argument("--native", action="store_true", help="the older spelling of --kind native")

    d = sub.add_parser("deploy", help="deploy one z-fold scene (histories, pictures, summary)",
                       description="Deploy the z-fold of SCENE.toml (its tables [geometry], [wall], [gas], "
                                   "[law], [loads], [start]: the fields a sweep spec's [fixed] takes; and [run]: "
                                   "law, interface, step, until, t_max), write its histories (Parquet, or CSV) "
                                   "and pictures into --out, and print a summary.")
    d.add_argument("scene", help="the scene (TOML)")
    d.add_argument("--out", help="output directory (default dist/SCENE-NAME)")
    d.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    d.add_argument("--step", type=float, help="communication step [s] (default: [run] step, else 1e-4)")
    d.add_argument("--law", help="'library' or the path of TubeKink.fmu / TubeKinkNative.fmu (FMI 2.0 or 3.0)")
    d.add_argument("--interface", choices=("co-simulation", "model-exchange", "auto"),
                   help="how an FMU law is driven (auto: MuJoCo's plugin picks model exchange where offered)")
    d.add_argument("--until", choices=("deployed", "settled"), help="default: settled when damped")
    d.add_argument("--t-max", type=float, help="[s] (default: 20 time scales to deploy, 60 to settle)")
    d.add_argument("--csv", action="store_true", help="write the histories as CSV instead of Parquet")
    d.add_argument("--no-plots", action="store_true", help="write no picture")
    d.add_argument("--gif", action="store_true", help="also write an animated GIF")
    d.add_argument("--gas", metavar="FMU", help="the path of TubeGas.fmu for the scene's control volume "
                                                 "(default: [run] gas, else the library's gas)")
    d.add_argument("--engine", choices=("planar", "mujoco"), help="the engine (default: [run] engine, else planar)")
    d.add_argument("--mjcf", metavar="FILE", help="MuJoCo: also write the model as MJCF (XML) to FILE")

    mp = sub.add_parser("build-mujoco-plugin", help="build the MuJoCo engine plugin that hosts the FMU",
                        description="Compile the MuJoCo plugin tubefold.fmu_joint (and tubefold.power) against "
                                    "the installed MuJoCo into DIR/libtubefold_fmu_joint.so (needs the 'mujoco' "
                                    "extra, a C compiler and zlib's header); load it with "
                                    "mujoco.mj_loadPluginLibrary.  `tubefold deploy --engine mujoco` builds one "
                                    "into the user's cache by itself.")
    mp.add_argument("--out", default="dist", help="output directory (default %(default)s)")

    w = sub.add_parser("sweep", help="run a design study of z-fold deployments (Dask)",
                       description="Run every case of the study SPEC.toml (tubefold/deploy/spec.py) on a "
                                   "Dask cluster, streaming one row per case into RESULTS; rerunning "
                                   "resumes.  Exits 1 if every case failed.  Needs the 'sweep' extra.")
    w.add_argument("spec", help="the study's spec (TOML)")
    w.add_argument("--out", required=True, help="results directory, or a URL fsspec understands")
    w.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler (tcp://HOST:PORT)")
    w.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: one per core; 0: run in this process)")
    w.add_argument("--csv", action="store_true", help="write the table as CSV instead of Parquet")
    w.add_argument("--convert", action="store_true",
                   help="for a study whose table is in the other format: write this format too, keeping it")
    w.add_argument("--quiet", action="store_true", help="no progress bar")

    sp = sub.add_parser("sweep-plot", help="draw a design study's results (PNG)",
                        description="The deployment and settling time, the peak base moment, the tip speed "
                                    "and the gas supplied against each varied field (vs_FIELD.png, with units; "
                                    "log-log where a power law is expected), all of them (overview.png), and "
                                    "for Monte Carlo studies their histograms in whole cases (histogram.png); "
                                    "150 dpi.  Needs the 'sweep' and 'plots' extras.")
    sp.add_argument("results", help="the results directory of `tubefold sweep`")
    sp.add_argument("--out", help="output directory (default RESULTS/plots)")
    return parser


def _emit(rows: list[dict], columns: list[tuple[str, str]], args, out) -> None:
    """Write rows as an aligned table, CSV or JSON; columns are (key, header)."""
    if args.json:
        json.dump([{key: row[key] for key, _ in columns} for row in rows], out, indent=2)
        out.write("\n")
        return
    if args.csv:
        w = csv.writer(out, lineterminator="\n")
        w.writerow([h for _, h in columns])
        for row in rows:
            w.writerow([repr(row[key]) for key, _ in columns])
        return
    cells = [[h for _, h in columns]] + [[f"{row[key]:.10g}" for key, _ in columns] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(columns))]
    for r in cells:
        out.write("  ".join(c.rjust(w) for c, w in zip(r, widths)).rstrip() + "\n")


def _kink(args, out) -> None:
    from .kink.law import KinkLaw

    tube = Tube(args.radius, args.length, args.pressure)
    law = KinkLaw(tube, args.partition, method=args.method)
    rows = []
    for phi in args.phi:
        v = law.evaluate(phi, ("moment", "force", "end_displacement", "moment_factor", "force_factor"))
        rows.append({"phi": phi, **v})
    _emit(rows, [("phi", "phi[rad]"), ("moment", "M[N.m]"), ("force", "Q[N]"),
                 ("end_displacement", "delta[m]"), ("moment_factor", "M*"), ("force_factor", "Q*")],
          args, out)


def _pinch(args, out) -> None:
    from .pinch import PinchLaw

    tube = Tube(args.radius, args.length, args.pressure)
    law = PinchLaw(tube, end_stiffness=args.end_stiffness, blade_width=args.blade_width)
    rows = []
    for delta in args.delta:
        ratio = delta / tube.radius
        rows.append({
            "delta": delta,
            "delta_ratio": ratio,
            "force": law.force(delta),
            "force_factor": law.force_factor(ratio),
            "angle": law.angle(delta),
            "contact_force_factor": law.contact_force_factor(ratio),
            "estimate_force_factor": law.estimate_force_factor(ratio),
        })
    _emit(rows, [("delta", "delta[m]"), ("delta_ratio", "delta*"), ("force", "Q[N]"),
                 ("force_factor", "Q*"), ("angle", "beta[rad]"),
                 ("contact_force_factor", "Q*_contact"), ("estimate_force_factor", "Q*_estimate")],
          args, out)


def _figures(args, out) -> None:
    from .figures import write_figures

    for path in write_figures(args.directory):
        out.write(f"{path}\n")


def _build_fmu(args, out) -> None:
    kinds = list(args.kind or [])
    if args.native:
        if kinds and kinds != ["native"]:
            raise CLIError("--native is --kind native; give one of them")
        kinds = ["native"]
        print("tubefold build-fmu: --native is the older spelling of --kind native", file=sys.stderr)
    try:
        from .fmu_src.build import build_fmus
    except ImportError as exc:  # the FMU sources missing
        raise CLIError(f"cannot build the FMUs: {exc} (install the 'fmu' extra: pip install 'tubefold[fmu]')") \
            from None
    try:
        paths = build_fmus(args.models, kinds or None, fmi_version=args.fmi_version, out_dir=args.out)
    except ImportError as exc:  # pythonfmu or fmpy missing
        raise CLIError(f"cannot build the FMU: {exc} (install the 'fmu' extra: pip install 'tubefold[fmu]')") from None
    for path in paths:
        out.write(f"{path}\n")


def _build_mujoco_plugin(args, out) -> None:
    try:
        from .deploy.engines.mujoco.build import build_plugin
    except ImportError as exc:  # pragma: no cover
        raise CLIError(f"cannot build the plugin: {exc}") from None
    try:
        out.write(f"{build_plugin(args.out)}\n")
    except ImportError as exc:
        raise CLIError(f"the MuJoCo plugin needs the 'mujoco' extra ({exc}): pip install 'tubefold[mujoco]'") \
            from None


def _deploy(args, out) -> None:
    from .deploy.command import deploy_scene, summary_text

    _, summary = deploy_scene(args.scene, args.out, step=args.step, law=args.law, interface=args.interface,
                              until=args.until, t_max=args.t_max, table_format="csv" if args.csv else "parquet",
                              plots=not args.no_plots, gif=args.gif, engine=args.engine, mjcf=args.mjcf,
                              gas=args.gas)
    out.write(json.dumps(summary) + "\n" if args.json else summary_text(summary))


def _sweep(args, out) -> None:
    try:
        from .deploy.sweep import run_sweep
    except ImportError as exc:  # dask, pyarrow missing
        raise CLIError(f"the sweep needs the 'sweep' extra ({exc}): pip install 'tubefold[sweep]'") from None
    if args.scheduler and args.workers is not None:
        raise CLIError("give --scheduler or --workers, not both")
    try:
        result = run_sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                           table_format="csv" if args.csv else "parquet", progress=not args.quiet,
                           convert=args.convert)
    except KeyboardInterrupt:
        raise CLIError(f"interrupted; every finished case is in {args.out}: rerun the same command to resume") \
            from None
    out.write(result.summary() + "\n")
    if result.all_failed:
        raise CommandFailed(f"every case failed ({result.failed_total} of {result.cases}); the first: "
                            f"{result.first_error}; each row has its error: {result.table}")


def _sweep_plot(args, out) -> None:
    try:
        from .deploy.sweep_plot import plot_study
    except ImportError as exc:
        raise CLIError(f"sweep-plot needs the 'sweep' extra ({exc}): pip install 'tubefold[sweep]'") from None
    for path in plot_study(args.results, args.out):
        out.write(f"{path}\n")


_COMMANDS = {"kink": _kink, "pinch": _pinch, "figures": _figures, "build-fmu": _build_fmu,
             "deploy": _deploy, "build-mujoco-plugin": _build_mujoco_plugin, "sweep": _sweep,
             "sweep-plot": _sweep_plot}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0; 2 on any error; 1 for a
    sweep whose every case failed)."""
    parser = _parser()
    args = parser.parse_args(argv)  # exits with status 2 on bad usage
    out = io.StringIO()
    try:
        _COMMANDS[args.command](args, out)
    except CommandFailed as exc:
        sys.stdout.write(out.getvalue())
        print(f"tubefold {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except (CLIError, ValueError, TypeError, OSError, RuntimeError) as exc:
        # nothing of a failed command is printed but the error, on one line
        print(f"tubefold {args.command}: error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(out.getvalue())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
