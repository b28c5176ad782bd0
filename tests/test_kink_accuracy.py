"""The kink reference data against the mpmath reference code, and the kink law's constants.

tests/data/kink_reference.csv is written by tests/reference/make_kink_table.py from the
independent mpmath reference tests/reference/kink.py (25 significant digits); the fast
code is checked against it in test_reference_data.py.  Here the data itself is checked
against the reference code (a few rows here, every row in the slow test), so it cannot
silently go stale, and the crossover angle and the straight partition's domain end
against tests/data/kink_constants.csv.
"""
from __future__ import annotations

import math
from functools import lru_cache

import pytest
from mpmath import mp, mpf

from support import read_reference, rel_error
from tubefold import KinkLaw, Tube, crossover_angle

try:
    from reference import kink as ref
except ImportError:  # tests/ is a package
    from tests.reference import kink as ref

RTOL = 1e-10  # fast code vs reference
RTOL_TABLE = 1e-23  # table (25 significant digits) vs reference code
LAM_MAIN = 46.0

#: table column -> KinkLaw method
QUANTITIES = {
    "m_star": "moment_factor",
    "q_star": "force_factor",
    "delta": "end_displacement",  # delta/R0, R0 = 1 here
    "half_volume": "volume",  # V_half/R0^3
}


ROWS = read_reference("kink_reference.csv")
CONSTANTS = read_reference("kink_constants.csv")


def _row_id(row: dict[str, str]) -> str:
    return f"{row['partition']}-lam{float(row['lam']):g}-phi{row['phi']}"


def _find_row(partition: str, lam: float, phi: float) -> dict[str, str]:
    for row in ROWS:
        if row["partition"] == partition and float(row["lam"]) == lam and float(row["phi"]) == phi:
            return row
    raise LookupError(f"no reference row for {partition}, lam={lam!r}, phi={phi!r}")


def _constant(name: str, lam: float | None = None) -> float:
    for row in CONSTANTS:
        if row["name"] == name and (lam is None or float(row["lam"]) == lam):
            return float(row["value"])
    raise LookupError(f"no constant {name} (lam={lam!r})")


# ------------------------------------------------------------- the fast code
@lru_cache(maxsize=None)
def _law(lam: float, partition: str):
    return KinkLaw(Tube(radius=1.0, length=lam, pressure=1.0), partition=partition)


def test_crossover_angle_matches_reference():
    got = crossover_angle()
    want = _constant("crossover_angle")
    assert rel_error(float(got), want) <= RTOL, f"crossover angle {got!r}, reference {want!r}"


@pytest.mark.parametrize("lam", sorted({float(r["lam"]) for r in CONSTANTS if r["lam"]}),
                         ids=lambda lam: f"lam{lam:g}")
def test_straight_domain_end_matches_reference(lam):
    got = _law(lam, "straight").phi_max
    want = _constant("straight_domain_end", lam)
    assert rel_error(float(got), want) <= RTOL, f"straight phi_max {got!r}, reference {want!r}"


# ------------------------------------------------ the table vs the reference code
def _check_row_against_reference(row: dict[str, str]) -> None:
    with mp.workdps(ref.DPS):
        r = ref.kink_values(mpf(float(row["phi"])), row["partition"], mpf(float(row["lam"])))
        errors = {c: abs(r[c] - mpf(row[c])) / abs(r[c]) for c in QUANTITIES}
    worst = max(errors, key=errors.get)
    assert errors[worst] <= RTOL_TABLE, (
        f"table is stale: {worst} differs from the reference by {mp.nstr(errors[worst], 3)}"
        f" relative (table {row[worst]}, reference {mp.nstr(r[worst], 25)});"
        " rerun tests/reference/make_kink_table.py")


_CROSS = _constant("crossover_angle")
FAST_ROWS = [
    ("straight", LAM_MAIN, 0.5),
    ("straight", LAM_MAIN, 1 + 1e-9),
    ("wrinkled", LAM_MAIN, math.pi / 2),
    ("minimum-energy", LAM_MAIN, _CROSS + 1e-4),
    ("straight", 1e5, 0.3),
]


@pytest.mark.parametrize("key", FAST_ROWS, ids=lambda k: f"{k[0]}-lam{k[1]:g}-phi{k[2]!r}")
def test_table_rows_agree_with_reference_code(key):
    _check_row_against_reference(_find_row(*key))


def test_constants_agree_with_reference_code():
    with mp.workdps(ref.DPS):
        for row in CONSTANTS:
            if row["name"] == "crossover_angle":
                want = ref.crossover_angle()
            else:
                want = ref.straight_domain_end(mpf(float(row["lam"])))
            assert abs(mpf(row["value"]) - want) / want <= RTOL_TABLE, (row, mp.nstr(want, 25))


@pytest.mark.slow
@pytest.mark.parametrize("row", ROWS, ids=[_row_id(r) for r in ROWS])
def test_every_table_row_agrees_with_reference_code(row):
    _check_row_against_reference(row)
