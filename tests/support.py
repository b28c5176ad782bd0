"""Helpers shared by the test modules (no test module imports another).

* `read_reference(file, **where)`: the rows of a reference CSV in tests/data (written
  by the scripts in tests/reference from the mpmath references), as dicts of strings;
* `rel_error(got, want)`: the relative error of a result against a reference value.
"""
from __future__ import annotations

import csv
from functools import lru_cache
from pathlib import Path

import numpy as np
from mpmath import mp, mpf

DATA = Path(__file__).resolve().parent / "data"

__all__ = ["DATA", "read_reference", "rel_error"]

#: Digits of the mpmath arithmetic that compares a result with a reference string.
_COMPARE_DPS = 40


@lru_cache(maxsize=None)
def _rows(path: Path) -> tuple[dict[str, str], ...]:
    with open(path, encoding="utf-8") as fh:
        return tuple(csv.DictReader(line for line in fh if line.strip() and not line.startswith("#")))


def read_reference(file: str, **where) -> list[dict[str, str]]:
    """The rows of tests/data/``file`` (comment lines start with '#'), optionally only
    those whose columns equal ``where`` (compared as floats: ``lam=46.0``, or as strings
    for string values: ``partition="straight"``)."""
    rows = _rows(DATA / file)
    for key, value in where.items():
        if isinstance(value, str):
            rows = tuple(r for r in rows if r[key] == value)
        else:
            rows = tuple(r for r in rows if r[key] != "" and float(r[key]) == value)
    return [dict(r) for r in rows]


def _is_mp(value) -> bool:
    return isinstance(value, (str, mpf))


def rel_error(got, want):
    """|got - want| / |want|: 0 where got == want (also 0 == 0), inf where only want is 0.

    With floats or arrays: in float64, elementwise (a float for scalars, an ndarray
    for arrays).  With a reference string (the tables' 25 digits) or an mpf on either
    side, or sequences of them: in mpmath (at least 40 digits), as floats."""
    if _is_mp(want) or _is_mp(got):
        with mp.workdps(max(mp.dps, _COMPARE_DPS)):
            a = got if isinstance(got, mpf) else mpf(got if isinstance(got, str) else float(got))
            b = want if isinstance(want, mpf) else mpf(want if isinstance(want, str) else float(want))
            if a == b:
                return 0.0
            return float(abs(a - b) / abs(b)) if b != 0 else float("inf")
    if not isinstance(want, np.ndarray) and np.ndim(want) and _is_mp(np.ravel(np.asarray(want, dtype=object))[0]):
        return np.array([rel_error(g, w) for g, w in zip(np.ravel(got), np.ravel(np.asarray(want, dtype=object)))])
    a, b = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    same = a == b
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(same, 0.0, np.abs(a - b) / np.where(same, 1.0, np.abs(b)))
    return float(out) if out.ndim == 0 else out
