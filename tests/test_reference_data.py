"""The fast code against the mpmath reference data in tests/data, declaratively.

Each entry of REFERENCE_CHECKS (in the style of scipy.special's ``data_local`` lists)
names a data file, the columns passed to a function, the columns it must reproduce,
and the relative tolerance; ``where`` selects rows, ``vary`` names the input that the
array path takes as one array (the rows grouped by the other inputs).  The data files
are written by tests/reference/make_*_table.py from the independent mpmath references
(tests/reference/kink.py, pinch.py); test_kink_accuracy.py and test_pinch.py check that
they agree with those references.  Every check runs on the scalar path (one Python float
at a time: a float must come back) and, where ``vary`` is given, on the array path.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable

import numpy as np
import pytest

from support import read_reference, rel_error
from tubefold import JointLaw, KinkLaw, PinchLaw, Tube

KINK = "kink_reference.csv"
PINCH = "pinch_reference.csv"
R0 = 0.03  # the experiment's radius, for the checks in SI


@dataclass(frozen=True)
class Check:
    name: str
    data: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    function: Callable  # (*inputs) -> tuple of outputs, in order
    rtol: float
    where: dict = field(default_factory=dict)
    vary: str | None = None
    min_rows: int = 30

    def rows(self) -> list[dict[str, str]]:
        rows = read_reference(self.data)
        for key, keep in self.where.items():
            rows = [r for r in rows if keep(r[key])]
        return rows


# ------------------------------------------------------------------ the functions
@lru_cache(maxsize=None)
def _kink(partition: str, lam: float, method: str) -> KinkLaw:
    return KinkLaw(Tube(radius=1.0, length=lam, pressure=1.0), partition=partition, method=method)


@lru_cache(maxsize=None)
def _joint(partition: str, lam: float) -> JointLaw:
    return JointLaw.from_tube(Tube(radius=1.0, length=lam, pressure=1.0), partition, phi_reg=1e-3)


@lru_cache(maxsize=None)
def _pinch(c_star: float, method: str, radius: float = 1.0) -> PinchLaw:
    return PinchLaw(Tube(radius, 10.0 * radius, 1.0), c_star, method=method)


def kink_law(method: str):
    def f(partition, lam, phi):
        law = _kink(partition, float(lam), method)
        return tuple(getattr(law, q)(phi) for q in ("moment_factor", "force_factor", "end_displacement", "volume"))
    return f


def joint_law(partition, lam, phi):
    """The signed law at -phi: M* odd, Q* and delta even (R0 = 1, p = 1)."""
    law = _joint(partition, float(lam))
    v = law.evaluate(-phi)
    return -v.moment_factor, v.force_factor, v.delta


def joint_volume(partition, lam, phi):
    """The joint law's gas volume at -phi (R0 = 1, both halves: 2 V_half, even) and its
    rate (odd): dV/dphi at -phi is pi M*(phi) by Eq. (51), so -(2/pi) dV_half/dphi = M*."""
    law = _joint(partition, float(lam))
    v = law.evaluate(-phi)
    return 0.5 * v.volume, v.volume_rate / np.pi


def pinch_force_factor(method: str):
    return lambda c_star, d: (_pinch(float(c_star), method).force_factor(d),)


def pinch_in_si(method: str):
    """beta, Delta/R0 and Q* from the SI methods at delta = d R0 (R0 = 30 mm)."""
    def f(c_star, d):
        law = _pinch(float(c_star), method, R0)
        delta = d * R0
        return law.angle(delta), law.axial_shortening(delta) / R0, law.force(delta) / law.tube.pressure_force
    return f


def _beyond_ramp(phi: str) -> bool:
    return float(phi) >= 1e-3


KINK_IN, KINK_OUT = ("partition", "lam", "phi"), ("m_star", "q_star", "delta", "half_volume")
PINCH_IN = ("end_stiffness", "delta_ratio")
REFERENCE_CHECKS = [
    Check("kink exact", KINK, KINK_IN, KINK_OUT, kink_law("exact"), 1e-10, vary="phi"),
    Check("joint law (table, signed)", KINK, KINK_IN, KINK_OUT[:3], joint_law, 1e-9,
          where={"phi": _beyond_ramp}, vary="phi"),
    # the volume and its rate have no ramp: every row
    Check("joint law volume (table)", KINK, KINK_IN, ("half_volume", "m_star"), joint_volume, 1e-9, vary="phi"),
    # the exact solve reaches a few ulp
    Check("pinch exact Q*", PINCH, PINCH_IN, ("q_star",), pinch_force_factor("exact"), 2e-15, vary="delta_ratio"),
    Check("pinch exact, SI", PINCH, PINCH_IN, ("beta", "shortening_ratio"),
          lambda c, d: pinch_in_si("exact")(c, d)[:2], 4e-15, vary="delta_ratio"),
    Check("pinch table Q*", PINCH, PINCH_IN, ("q_star",), pinch_force_factor("table"), 1e-9, vary="delta_ratio"),
    Check("pinch table, SI", PINCH, PINCH_IN, ("beta", "shortening_ratio", "q_star"), pinch_in_si("table"), 1e-9,
          vary="delta_ratio"),
]


# ------------------------------------------------------------------ the tests
def _args(check: Check, row: dict[str, str]) -> list:
    return [row[c] if c == "partition" else float(row[c]) for c in check.inputs]


@pytest.mark.parametrize("check", REFERENCE_CHECKS, ids=lambda c: c.name)
def test_scalar_path(check: Check) -> None:
    rows = check.rows()
    assert len(rows) >= check.min_rows
    for row in rows:
        got = check.function(*_args(check, row))
        assert all(type(g) is float for g in got), (check.name, row, got)
        for column, value in zip(check.outputs, got):
            err = rel_error(value, row[column])
            assert err <= check.rtol, f"{check.name}: {column} {value!r}, reference {row[column]} ({err:.2e}), {row}"


@pytest.mark.parametrize("check", [c for c in REFERENCE_CHECKS if c.vary], ids=lambda c: c.name)
def test_array_path(check: Check) -> None:
    groups: dict[tuple, list] = {}
    for row in check.rows():
        key = tuple(row[c] for c in check.inputs if c != check.vary)
        groups.setdefault(key, []).append(row)
    for rows in groups.values():
        args = _args(check, rows[0])
        x = np.array([float(r[check.vary]) for r in rows])
        args[check.inputs.index(check.vary)] = x
        got = check.function(*args)
        for column, value in zip(check.outputs, got):
            assert isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == x.shape
            err = rel_error(value, [r[column] for r in rows])
            i = int(np.argmax(err))
            assert err[i] <= check.rtol, (f"{check.name}: {column} {value[i]!r}, reference {rows[i][column]} "
                                          f"({err[i]:.2e}), {rows[i]}")
