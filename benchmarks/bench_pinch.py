"""Benchmark of PinchLaw.force_factor: time per call and accuracy against the reference CSV.

Run from the repository root:  .venv/bin/python benchmarks/bench_pinch.py

Targets: <= 100 us per scalar call, <= 50 ms per 10^4-element array call,
<= 1e-10 relative error against tests/data/pinch_reference.csv (mpmath).
The table path (``method="table"``, tolerance 1e-9): <= 1 s to build, <= 3 us per
scalar call, <= 10 x ``np.sin`` on the same 10^6-element array, timed side by side.
"""
from __future__ import annotations

import csv
import sys
import timeit
from pathlib import Path

import numpy as np
from mpmath import mp, mpf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tubefold.pinch import PinchLaw, PinchTable  # noqa: E402
from tubefold.tube import Tube  # noqa: E402

CSV = ROOT / "tests" / "data" / "pinch_reference.csv"
REPEAT = 7


def best(stmt, number: int) -> float:  # type: ignore[no-untyped-def]
    """Best time per call [s] over REPEAT repeats of ``number`` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=REPEAT)) / number


def main() -> None:
    with CSV.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    tube = Tube(radius=0.03, length=1.38, pressure=6900.0)
    rng = np.random.default_rng(1)
    x_array = rng.uniform(0.0, 1.0, 10_000)
    scalars = [float(v) for v in rng.uniform(0.0, 1.0, 64)]

    print(f"{'C*':>6} {'scalar [us]':>12} {'1e4 array [ms]':>15} {'max rel err (scalar)':>21} "
          f"{'max rel err (array)':>20} {'rows':>5}")
    for c_star in sorted({float(r["end_stiffness"]) for r in rows}):
        law = PinchLaw(tube, end_stiffness=c_star)
        it = iter(scalars * 10**6)
        t_scalar = best(lambda: law.force_factor(next(it)), 2000)
        t_array = best(lambda: law.force_factor(x_array), 20)

        sub = [r for r in rows if float(r["end_stiffness"]) == c_star]
        d = np.array([float(r["delta_ratio"]) for r in sub])
        q_arr = law.force_factor(d)
        with mp.workdps(40):
            exact = [mpf(r["q_star"]) for r in sub]
            err_s = max(float(abs(mpf(law.force_factor(float(x))) / e - 1)) for x, e in zip(d, exact))
            err_a = max(float(abs(mpf(float(q)) / e - 1)) for q, e in zip(q_arr, exact))
        print(f"{c_star:6g} {t_scalar * 1e6:12.1f} {t_array * 1e3:15.2f} {err_s:21.2e} "
              f"{err_a:20.2e} {len(sub):5d}")
    table_path(tube, scalars, rng.uniform(0.0, 1.0, 10**6))


def table_path(tube: Tube, scalars: list, x: np.ndarray) -> None:
    """Build time, scalar call and array call of the pinch table against np.sin."""
    import time

    print(f"\ntable path (tolerance 1e-9)\n{'C*':>6} {'build [s]':>10} {'scalar [us]':>12} "
          f"{'10^6 array / np.sin':>20}")
    for c_star in (0.0, 1.0, 120.0, 720.0):
        PinchTable.clear_cache()
        t0 = time.perf_counter()
        law = PinchLaw(tube, end_stiffness=c_star, method="table")
        law.force_factor(0.5)  # the table is built on first use at the latest
        t_build = time.perf_counter() - t0
        it = iter(scalars * 10**6)
        t_scalar = best(lambda: law.force_factor(next(it)), 10_000)
        ratios = []
        for _ in range(REPEAT):  # law and np.sin alternate on the same array
            t_law = min(timeit.repeat(lambda: law.force_factor(x), number=1, repeat=1))
            t_sin = min(timeit.repeat(lambda: np.sin(x), number=1, repeat=1))
            ratios.append(t_law / t_sin)
        print(f"{c_star:6g} {t_build:10.3f} {t_scalar * 1e6:12.2f} {min(ratios):20.2f}")


if __name__ == "__main__":
    main()
