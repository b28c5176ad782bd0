"""The largest relative error of the kink and pinch laws over every row of the mpmath
reference tables, for the exact path and the verified tables: the README's accuracy table.

    .venv/bin/python benchmarks/accuracy.py        # a few seconds

Kink: M* and Q* over the rows of tests/data/kink_reference.csv (all partitions,
L/R0 = 7 .. 1e5, phi = 1e-8 .. pi/2, one-sided at the jumps); pinch: Q* over
tests/data/pinch_reference.csv (C* = 0, 1, 120, 720, delta* = 1e-8 .. 1).  The errors
are computed in mpmath against the tables' 25-digit strings (tests/support.rel_error).
The tests assert the same errors against their tolerances (tests/test_reference_data.py).
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from support import read_reference, rel_error  # noqa: E402  (the tests' one CSV reader)
from tubefold import KinkLaw, PinchLaw, Tube  # noqa: E402


def kink_error(method: str, rows: list[dict]) -> float:
    """Largest relative error of M* and Q* of KinkLaw(method) over ``rows`` (R0 = 1, p = 1)."""
    worst = 0.0
    for r in rows:
        law = KinkLaw(Tube(radius=1.0, length=float(r["lam"]), pressure=1.0), r["partition"], method=method)
        phi = float(r["phi"])
        for name, column in (("moment_factor", "m_star"), ("force_factor", "q_star")):
            if r[column]:
                worst = max(worst, float(rel_error(getattr(law, name)(phi), r[column])))
    return worst


def pinch_error(method: str, rows: list[dict]) -> float:
    """Largest relative error of Q* of PinchLaw(method) over ``rows``."""
    tube = Tube(radius=1.0, length=46.0, pressure=1.0)
    worst = 0.0
    for r in rows:
        law = PinchLaw(tube, end_stiffness=float(r["end_stiffness"]), method=method)
        worst = max(worst, float(rel_error(law.force_factor(float(r["delta_ratio"])), r["q_star"])))
    return worst


def main() -> int:
    kink, pinch = read_reference("kink_reference.csv"), read_reference("pinch_reference.csv")
    print("| path | rows | max relative error |\n|---|---:|---:|")
    for label, error, rows in (("kink, exact", kink_error("exact", kink), kink),
                               ("kink, table (tolerance 1e-9)", kink_error("table", kink), kink),
                               ("pinch, exact", pinch_error("exact", pinch), pinch),
                               ("pinch, table (tolerance 1e-9)", pinch_error("table", pinch), pinch)):
        print(f"| {label} | {len(rows)} | {error:.2g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
