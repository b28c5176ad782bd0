"""The z-fold master's cost per communication step and fold, against one scalar table
evaluation of the joint law, measured side by side in this process.

    python benchmarks/master_cost.py [--segments 3 6 10 20] [--repeat 5] [--damped]
                                     [--loads constant gravity gas gas+gravity]
                                     [--baseline DIR [DIR ...]]

For each segment count and each of ``--loads`` (``constant``: the step to 6900 Pa at
t = 0, the first schema's scene; ``gravity``: 9.81 m/s^2 down; ``gas``: one control
volume of nitrogen fed by an orifice regulated at 6900 Pa, adiabatic, the folds' volumes
and the gas stepped every step; ``gas+gravity``: both): one deployment of the default
tube (library law, h = 1e-4 s, undamped until deployed; ``--damped``: zeta = 0.5 until
settled as well, or deployed with gravity or a gas): the wall time
of its step loop (``Deployment.wall_s``: from the first step to the last, without
building the law) / (steps x folds) is the cost per fold-step, which includes the law's
own evaluations (one per fold and step, two more per fold at an event).  The reference
is one scalar call of ``JointLaw.moment(phi)`` at a Python float, timed over angles
spread across [0.01, 1.5] rad (every interval of the table) just before and just after
each deployment.  Printed: both costs and their ratio (target: at most 10 at the default
6 segments), from the round (of ``--repeat``) with the smallest ratio, so that load from
other processes cancels in part; the ratio is what the targets are about.

``--baseline DIR [DIR ...]``: each DIR holds an older ``tubefold/`` package (e.g.
``git archive REV | tar -x -C DIR``) whose master is ``tubefold.deploy.run`` or, for
tubefold 0.1.0, ``tubefold.zfold.run``; it is loaded beside this one (as the package
``tubefold_baseline1``, ...), named by the directory, and its deployment is timed in the same rounds, against the
same ``JointLaw.moment``.
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from tubefold import deploy  # noqa: E402
from tubefold.joint import JointLaw  # noqa: E402


def baseline_runner(directory: Path, label: str):
    """run_one(zfold) -> its Deployment, through ``directory/tubefold``: its
    ``deploy.run`` if it has the subpackage, else ``zfold.run`` (tubefold 0.1.0); loaded
    as the package ``label``."""
    init = Path(directory) / "tubefold" / "__init__.py"
    if not init.is_file():
        raise SystemExit(f"--baseline {directory}: no tubefold/__init__.py there")
    spec = importlib.util.spec_from_file_location(label, init, submodule_search_locations=[str(init.parent)])
    package = importlib.util.module_from_spec(spec)
    sys.modules[label] = package
    spec.loader.exec_module(package)
    if (init.parent / "deploy" / "__init__.py").is_file():
        new = importlib.import_module(f"{label}.deploy")
        return lambda z: new.run(new.ZFold(segments=z.segments, damping=z.damping), "library", 1e-4)
    old = importlib.import_module(f"{label}.zfold")
    return lambda z: old.run(old.ZFold(segments=z.segments, damping=z.damping), old.LibraryJointLaw, 1e-4)


def law_cost(moment, rounds: int = 5) -> float:
    """Seconds per scalar call of ``moment`` at a Python float (the best of ``rounds``)."""
    phis = np.linspace(0.01, 1.5, 200).tolist()

    def calls():
        for p in phis:
            moment(p)

    n = 20
    return min(timeit.repeat(calls, number=n, repeat=rounds)) / (n * len(phis))


def measure(runners: dict, moment, repeat: int) -> dict:
    """For each runner (name -> (run_one, scene)): (seconds per fold-step, law seconds per
    call, steps) of its round with the smallest ratio; a round times, for every runner in
    turn, the law, one deployment and the law again, so that they all see about the same
    load."""
    best: dict = {}
    for _ in range(repeat):
        for name, (run_one, z) in runners.items():
            law_before = law_cost(moment)
            d = run_one(z)
            law = 0.5 * (law_before + law_cost(moment))
            cost = d.wall_s / (d.steps * z.folds)
            if name not in best or cost / law < best[name][0] / best[name][1]:
                best[name] = (cost, law, d.steps)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, nargs="+", default=[3, 6, 10, 20])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--damped", action="store_true", help="zeta = 0.5, run until settled")
    ap.add_argument("--loads", nargs="+", choices=LOADS, default=["constant"], help="the scenes (default constant)")
    ap.add_argument("--baseline", type=Path, nargs="+", default=[], metavar="DIR",
                    help="also time the master of an older tubefold/ in each DIR (its tubefold.deploy, "
                         "or tubefold.zfold for 0.1.0)")
    args = ap.parse_args(argv)
    print(f"library law, h = 1e-4 s, {'damped zeta = 0.5, until settled' if args.damped else 'undamped'}; "
          f"law: JointLaw.moment")
    print(f"{'master':>16s} {'loads':>12s} {'segments':>8s} {'steps':>7s} {'us/fold-step':>13s} "
          f"{'law us/call':>12s} {'ratio':>7s}")
    for n in args.segments:
        runners = {}
        for loads in args.loads:
            z, until = scene(n, loads, args.damped)
            runners[("tubefold.deploy", loads)] = (lambda z, until=until: deploy.run(z, "library", 1e-4, until=until),
                                                   z)
            if loads == "constant":
                for i, directory in enumerate(args.baseline):  # named by the directory
                    runners[(Path(directory).name[:16], loads)] = (
                        baseline_runner(directory, f"tubefold_baseline{i + 1}"), z)
        z0 = scene(n, "constant", args.damped)[0]
        moment = JointLaw.from_tube(z0.fold_tube, z0.partition, z0.phi_reg).moment
        for (name, loads), (cost, law, steps) in measure(runners, moment, args.repeat).items():
            print(f"{name:>16s} {loads:>12s} {n:8d} {steps:7d} {cost * 1e6:13.2f} {law * 1e6:12.3f} "
                  f"{cost / law:7.1f}")
    return 0


LOADS = ("constant", "gravity", "gas", "gas+gravity")


def scene(segments: int, loads: str, damped: bool):
    """The benchmark's scene for ``loads`` (module docstring) and the run's ``until``."""
    gas = loads.startswith("gas")
    kw = {"gravity": (0.0, -9.81)} if loads.endswith("gravity") else {}
    if gas:
        kw.update(gas_model="single", supply="orifice", thermal="adiabatic", start_pressure=10.0)
    damping = 0.5 if damped else 0.0
    until = "deployed" if (gas or "gravity" in loads) else None
    return deploy.ZFold(segments=segments, damping=damping, **kw), until


if __name__ == "__main__":
    sys.exit(main())
