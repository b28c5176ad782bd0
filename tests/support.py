"""Helpers shared by the test modules (no test module imports another).

* `read_reference(name)`: the rows of a reference CSV in tests/data (written by the
  scripts in tests/reference from the mpmath references), as dicts of strings;
* `rel_error(got, want)`: the relative error of a result against a reference value;
* `FMU`, `open_fmu(path)`: the project's one fmpy loader (tubefold.deploy.fmu).
"""
from __future__ import annotations

import csv
from functools import lru_cache
from pathlib import Path

import numpy as np

from tubefold.deploy.fmu import FMU

DATA = Path(__file__).resolve().parent / "data"

__all__ = ["DATA", "read_reference", "rel_error", "FMU", "open_fmu"]


@lru_cache(maxsize=None)
def _rows(path: Path) -> tuple[dict[str, str], ...]:
    with open(path, encoding="utf-8") as fh:
        return tuple(csv.DictReader(line for line in fh if line.strip() and not line.startswith("#")))


def read_reference(name: str, **where) -> list[dict[str, str]]:
    """The rows of tests/data/``name`` (comment lines start with '#'), optionally only
    those whose columns equal ``where`` (compared as floats: ``lam=46.0``, or as strings
    for string values: ``partition="straight"``)."""
    rows = _rows(DATA / name)
    for key, value in where.items():
        if isinstance(value, str):
            rows = tuple(r for r in rows if r[key] == value)
        else:
            rows = tuple(r for r in rows if r[key] != "" and float(r[key]) == value)
    return [dict(r) for r in rows]


def rel_error(got, want):
    """|got - want| / |want|, elementwise (0 where got == want, also for 0 == 0; inf where
    only want is 0).  A float for scalars, an ndarray for arrays.  ``want`` may be the
    reference's decimal string (rounded to float64: 1e-16 relative, far below every
    tolerance tested)."""
    if isinstance(want, str):
        want = float(want)
    a, b = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    same = a == b
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(same, 0.0, np.abs(a - b) / np.where(same, 1.0, np.abs(b)))
    return float(out) if out.ndim == 0 else out


def open_fmu(path: str | Path, unzipdir: str | Path | None = None) -> FMU:
    """The FMU at ``path`` read and extracted once (into ``unzipdir`` if given), by the
    project's one fmpy loader (tubefold.deploy.fmu.FMU): ``.slave(name, messages=list)``
    and ``.model(...)`` instantiate it, ``.initialize(instance, reals, integers)`` sets
    start values by name, ``FMU.release(instance)`` frees it, ``.close()`` removes the
    extracted files."""
    return FMU(path, unzipdir)
