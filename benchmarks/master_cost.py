"""The z-fold master's cost per communication step and fold, against one scalar table
evaluation of the joint law, measured side by side in this process.

    python benchmarks/master_cost.py [--segments 3 6 10 20] [--repeat 3] [--damped]

For each segment count: one deployment of the default tube (library law, h = 1e-4 s,
undamped until deployed; ``--damped``: zeta = 0.5 until settled as well): the wall time
of its step loop (``Deployment.wall_s``: from the first step to the last, without
building the law) / (steps x folds) is the cost per fold-step, which includes the law's
own evaluations (one per fold and step, two more per fold at an event).  The reference is one scalar call of the law's moment at a
Python float, ``JointLaw.moment(phi)``, timed over angles spread across [0.01, 1.5] rad
(every interval of the table).  Printed: both costs and their ratio (target: at most 10
at the default 6 segments).  The minimum over ``--repeat`` runs of each is taken, so
load from other processes cancels in part; the ratio is what the targets are about.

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


def law_cost(moment, repeat: int) -> float:
    """Seconds per scalar call of ``moment`` at a Python float."""
    phis = np.linspace(0.01, 1.5, 200).tolist()

    def calls():
        for p in phis:
            moment(p)

    n = 50
    return min(timeit.repeat(calls, number=n, repeat=repeat)) / (n * len(phis))


def master_cost(run_one, z, repeat: int) -> tuple[float, int]:
    """(seconds per communication step and fold, steps) of one deployment of ``z``."""
    best, steps = np.inf, 0
    for _ in range(repeat):
        d = run_one(z)
        best = min(best, d.wall_s)
        steps = d.steps
    return best / (steps * z.folds), steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, nargs="+", default=[3, 6, 10, 20])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--damped", action="store_true", help="zeta = 0.5, run until settled")
    args = ap.parse_args(argv)
    ZFold, run_one, law_for, label = _api()
    print(f"{label}; library law, h = 1e-4 s, {'damped zeta = 0.5, until settled' if args.damped else 'undamped'}")
    print(f"{'segments':>8s} {'steps':>7s} {'us/fold-step':>13s} {'law us/call':>12s} {'ratio':>7s}")
    for n in args.segments:
        z = ZFold(segments=n, damping=0.5 if args.damped else 0.0)
        law = law_cost(law_for(z), args.repeat)
        cost, steps = master_cost(run_one, z, args.repeat)
        law2 = law_cost(law_for(z), args.repeat)  # again after the runs: the load drifts
        law = min(law, law2)
        print(f"{n:8d} {steps:7d} {cost * 1e6:13.2f} {law * 1e6:12.3f} {cost / law:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
