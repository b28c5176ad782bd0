"""The z-fold master's cost per communication step and fold, against one scalar table
evaluation of the joint law, measured side by side in this process.

    python benchmarks/master_cost.py [--segments 3 6 10 20] [--repeat 3] [--damped]

For each segment count: one deployment of the default tube (library law, h = 1e-4 s,
undamped until deployed; ``--damped``: zeta = 0.5 until settled as well): the wall time
of its step loop (``Deployment.wall_s``: from the first step to the last, without
building the law) / (steps x folds) is the cost per fold-step, which includes the law's
own evaluations (one per fold and step, two more per fold at an event).  The reference is one scalar call of the law's moment at a
Python float, ``JointLaw.moment(phi)``, timed over angles spread across [0.01, 1.5] rad
(every interval of the table) just before and just after each deployment.  Printed:
both costs and their ratio (target: at most 10 at the default 6 segments), from the
round (of ``--repeat``) with the smallest ratio, so that load from other processes
cancels in part; the ratio is what the targets are about.

Run against tubefold 0.1.0 (which had ``tubefold.zfold`` and no ``tubefold.joint``) it
times that master and ``KinkLaw(method="table").moment`` instead: put a copy of its
``tubefold/`` on PYTHONPATH (``PYTHONPATH=/path/to/old python benchmarks/master_cost.py``).
"""
from __future__ import annotations

import argparse
import sys
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))  # appended: a PYTHONPATH copy of an older tubefold comes first

import numpy as np  # noqa: E402


def _api():
    """(ZFold, run_one(zfold) -> Deployment, scalar moment function factory, label)."""
    try:
        from tubefold import deploy
        from tubefold.joint import JointLaw
    except ImportError:  # tubefold 0.1.0
        from tubefold import KinkLaw
        from tubefold import zfold

        def law_for(z):
            return KinkLaw(z.fold_tube, z.partition, method="table").moment

        return zfold.ZFold, lambda z: zfold.run(z, zfold.LibraryJointLaw, 1e-4), law_for, \
            "tubefold.zfold (0.1.0) vs KinkLaw(table).moment"

    def law_for(z):
        return JointLaw.from_tube(z.fold_tube, z.partition, z.phi_reg).moment

    return deploy.ZFold, lambda z: deploy.run(z, "library", 1e-4), law_for, "tubefold.deploy vs JointLaw.moment"


def law_cost(moment, rounds: int = 5) -> float:
    """Seconds per scalar call of ``moment`` at a Python float (the best of ``rounds``)."""
    phis = np.linspace(0.01, 1.5, 200).tolist()

    def calls():
        for p in phis:
            moment(p)

    n = 20
    return min(timeit.repeat(calls, number=n, repeat=rounds)) / (n * len(phis))


def measure(run_one, moment, z, repeat: int) -> tuple[float, float, int]:
    """(master seconds per fold-step, law seconds per call, steps) of the round with the
    smallest ratio: each round times the law, one deployment of ``z`` (its step loop,
    ``Deployment.wall_s``) and the law again, so that both see the same load."""
    best = None
    for _ in range(repeat):
        law_before = law_cost(moment)
        d = run_one(z)
        law = 0.5 * (law_before + law_cost(moment))
        cost = d.wall_s / (d.steps * z.folds)
        if best is None or cost / law < best[0] / best[1]:
            best = (cost, law, d.steps)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, nargs="+", default=[3, 6, 10, 20])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--damped", action="store_true", help="zeta = 0.5, run until settled")
    args = ap.parse_args(argv)
    ZFold, run_one, law_for, label = _api()
    print(f"{label}; library law, h = 1e-4 s, {'damped zeta = 0.5, until settled' if args.damped else 'undamped'}")
    print(f"{'segments':>8s} {'steps':>7s} {'us/fold-step':>13s} {'law us/call':>12s} {'ratio':>7s}")
    for n in args.segments:
        z = ZFold(segments=n, damping=0.5 if args.damped else 0.0)
        cost, law, steps = measure(run_one, law_for(z), z, args.repeat)
        print(f"{n:8d} {steps:7d} {cost * 1e6:13.2f} {law * 1e6:12.3f} {cost / law:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
