"""Convergence of the exact path in the number of Gauss-Legendre nodes per integral.

    .venv/bin/python benchmarks/convergence.py

Prints the relative error of M* from ``KinkLaw(tube, partition, nodes=n)`` for
n = 8 .. 64:

1. against the mpmath reference tests/data/kink_reference.csv (L/R0 = 46) at angles
   close to phi = 1, where the integrand of cases (a) and (c) is nearly singular
   (1 - 1e-3, 1 - 1e-6 in case (a); 1 + 1e-6 in cases (b) and (c)), at generic angles
   of each case, and the largest error over all reference angles of all partitions;
2. against a 160-node rule on a dense grid (uniform, plus 1 -+ 10^-k, k = 1 .. 12, for
   every partition): the figure that tubefold/kink/volume.py quotes for DEFAULT_NODES.
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tubefold.kink.law import PARTITIONS, KinkLaw, crossover_angle  # noqa: E402
from tubefold.tube import Tube  # noqa: E402

CSV = ROOT / "tests" / "data" / "kink_reference.csv"
TUBE = Tube(radius=1.0, length=46.0, pressure=1.0)
NODES = (8, 12, 16, 20, 24, 28, 32, 40, 48, 64)
#: (label, partition, phi): phi must be a row of the reference CSV
POINTS = (
    ("(a) 1-1e-3", "wrinkled", 0.999),
    ("(a) 1-1e-6", "wrinkled", 0.999999),
    ("(b) 1+1e-6", "straight", 1.000001),
    ("(c) 1+1e-6", "wrinkled", 1.000001),
    ("(a) 0.5", "wrinkled", 0.5),
    ("(b) 1.3", "straight", 1.3),
    ("(c) 1.4", "wrinkled", 1.4),
    ("(c) pi/2", "wrinkled", 1.5707963267948966),
)


def load_reference() -> dict[str, dict[float, float]]:
    with CSV.open(encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))
                if float(r["lam"]) == 46.0]
    return {p: {float(r["phi"]): float(r["m_star"]) for r in rows if r["partition"] == p} for p in PARTITIONS}


def dense_grid(phi_max: float) -> np.ndarray:
    near = 1.0 + np.concatenate([-(10.0 ** -np.arange(1, 13)), 10.0 ** -np.arange(1, 13)])
    x = np.concatenate([np.linspace(1e-6, phi_max, 2001), near, [1.0, phi_max]])
    return np.unique(x[(x > 0.0) & (x <= phi_max)])


def main() -> None:
    ref = load_reference()
    print("Relative error of M* against the mpmath reference (L/R0 = 46)\n")
    head = "| nodes | " + " | ".join(lbl for lbl, _, _ in POINTS) + " | max, all ref. angles |"
    print(head)
    print("|---:|" + "---:|" * (len(POINTS) + 1))
    for n in NODES:
        laws = {p: KinkLaw(TUBE, p, nodes=n) for p in PARTITIONS}
        cells = [abs(laws[p].moment_factor(phi) / ref[p][phi] - 1.0) for _, p, phi in POINTS]
        worst = 0.0
        for p in PARTITIONS:
            phis = np.array(sorted(ref[p]))
            m = laws[p].moment_factor(phis)
            worst = max(worst, float(np.max(np.abs(m / np.array([ref[p][x] for x in phis]) - 1.0))))
        print(f"| {n} | " + " | ".join(f"{c:.1e}" for c in cells) + f" | {worst:.1e} |")

    print("\nLargest relative difference of M* from a 160-node rule, dense grid "
          f"(~2000 angles + 1 -+ 10^-k per partition; crossover {crossover_angle():.6f})\n")
    print("| nodes | " + " | ".join(PARTITIONS) + " |")
    print("|---:|" + "---:|" * len(PARTITIONS))
    grids, fine = {}, {}
    for p in PARTITIONS:
        law = KinkLaw(TUBE, p, nodes=160)
        grids[p] = dense_grid(law.phi_max)
        fine[p] = law.moment_factor(grids[p])
    for n in NODES:
        cells = []
        for p in PARTITIONS:
            m = KinkLaw(TUBE, p, nodes=n).moment_factor(grids[p])
            cells.append(float(np.max(np.abs(m / fine[p] - 1.0))))
        print(f"| {n} | " + " | ".join(f"{c:.1e}" for c in cells) + " |")


if __name__ == "__main__":
    main()
