"""Piecewise polynomials: the run-time half of tubefold's tables.

A `PiecewisePolynomial` holds, for each interval [x_j, x_{j+1}] of its break
points, the coefficients of a polynomial in the local variable
t = (x - mid_j) / half_j in [-1, 1], monomial basis, highest power first (ready
for Horner's rule, `horner`).  The fits are made in the Chebyshev basis
(tubefold.fitting) and converted.

Intervals are closed on the right: x in (x_j, x_{j+1}] belongs to interval j (and
x = x_0 to interval 0), so that at a break point where the law jumps (phi = 1, the
crossover angle) the value of the lower regime is returned, as the exact law does.

This module is self-contained (math, bisect, json and numpy only): the FMU build
copies it into the FMU's resources, where tubefold is not installed.
"""
from __future__ import annotations

import bisect
import json
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

__all__ = ["PiecewisePolynomial", "PiecewiseSet", "horner", "save_polynomials", "load_polynomials",
           "TABLE_FORMAT"]

#: Version of the .npz layout written by `save_polynomials`.
TABLE_FORMAT = 1


def horner(coeffs: Iterable, t):
    """The polynomial with coefficients ``coeffs`` (highest power first) at ``t``, by
    Horner's rule.  Floats, or numpy arrays that broadcast with ``t`` (e.g. the columns
    of a coefficient matrix with t of matching rows)."""
    acc = 0.0
    for c in coeffs:
        acc = acc * t + c
    return acc


class PiecewisePolynomial:
    """A piecewise polynomial on break points ``breaks`` (increasing, n + 1 values)
    with coefficients ``coeffs`` of shape (n, degree + 1), highest power first, in
    the local variable t = (x - mid) / half of each interval."""

    __slots__ = ("breaks", "coeffs", "_mid", "_inv_half", "_blist", "_rows", "_cols")

    def __init__(self, breaks: np.ndarray, coeffs: np.ndarray) -> None:
        breaks = np.ascontiguousarray(breaks, dtype=float)
        coeffs = np.ascontiguousarray(coeffs, dtype=float)
        if breaks.ndim != 1 or coeffs.ndim != 2 or coeffs.shape[0] != breaks.size - 1:
            raise ValueError("PiecewisePolynomial: need breaks (n+1,) and coeffs (n, k+1)")
        if not np.all(np.diff(breaks) > 0.0):
            raise ValueError("PiecewisePolynomial: break points must increase")
        self.breaks = breaks
        self.coeffs = coeffs
        self._mid = 0.5 * (breaks[1:] + breaks[:-1])
        self._inv_half = 2.0 / (breaks[1:] - breaks[:-1])
        # Python-level copies for the scalar path (no numpy calls per evaluation)
        self._blist = breaks.tolist()
        self._rows = [(float(m), float(ih), row.tolist())
                      for m, ih, row in zip(self._mid, self._inv_half, coeffs)]
        self._cols = [np.ascontiguousarray(coeffs[:, j]) for j in range(coeffs.shape[1])]

    @property
    def domain(self) -> tuple[float, float]:
        return self._blist[0], self._blist[-1]

    def interval(self, x: float) -> int:
        """Index j of the interval (x_j, x_{j+1}] that holds x (x_0 -> 0)."""
        j = bisect.bisect_left(self._blist, x) - 1
        return 0 if j < 0 else (len(self._rows) - 1 if j >= len(self._rows) else j)

    def scalar(self, x: float) -> float:
        """Value at one float x (pure Python; x must lie in the domain)."""
        mid, inv_half, row = self._rows[self.interval(x)]
        return horner(row, (x - mid) * inv_half)

    def locate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval indices j and local variables t of the points x (any shape)."""
        x = np.asarray(x, dtype=float)
        j = np.searchsorted(self.breaks, x, side="left")
        j -= 1
        np.clip(j, 0, len(self._rows) - 1, out=j)
        t = x - np.take(self._mid, j, mode="clip")
        t *= np.take(self._inv_half, j, mode="clip")
        return j, t

    def at(self, j: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Values at located points (j, t) from `locate`: Horner's rule with each
        interval's coefficients gathered column by column, in place (the array form of
        `horner`; mode="clip": j is in range already, and take(out=) does not buffer
        then)."""
        acc = np.take(self._cols[0], j, mode="clip")
        buf = np.empty_like(acc)
        for col in self._cols[1:]:
            acc *= t
            acc += np.take(col, j, out=buf, mode="clip")
        return acc

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Values at an array x (any shape; values must lie in the domain)."""
        return self.at(*self.locate(x))

    def derivative(self) -> "PiecewisePolynomial":
        """The exact derivative d/dx (degree one lower, same break points)."""
        k = self.coeffs.shape[1] - 1
        if k == 0:
            return PiecewisePolynomial(self.breaks, np.zeros((self.coeffs.shape[0], 1)))
        powers = np.arange(k, 0, -1, dtype=float)
        return PiecewisePolynomial(self.breaks, self.coeffs[:, :-1] * powers * self._inv_half[:, None])

    def antiderivative(self, scale: float = 1.0,
                       restarts: dict[int, float] | None = None) -> "PiecewisePolynomial":
        """``scale`` times the antiderivative, one degree higher, on the same break points.

        It is 0 at x_0 and continuous, except at the intervals named in ``restarts``
        ({interval index: value at its left end}), where it starts afresh (a function
        with jumps, such as the kink law's moment at phi = 1 and at the crossover)."""
        c = self.coeffs
        k = c.shape[1] - 1
        half = 0.5 * np.diff(self.breaks)
        powers = np.arange(k + 1, 0, -1, dtype=float)
        integ = np.concatenate([c / powers, np.zeros((c.shape[0], 1))], axis=1) * (half * scale)[:, None]
        at_left = horner(integ.T, -1.0)
        at_right = integ.sum(axis=1)
        restarts = restarts or {}
        value = 0.0
        for j in range(c.shape[0]):
            value = restarts.get(j, value)
            integ[j, -1] += value - at_left[j]
            value += at_right[j] - at_left[j]
        return PiecewisePolynomial(self.breaks, integ)

    def refined(self, breaks: np.ndarray) -> "PiecewisePolynomial":
        """The same function on finer break points (which must include the current
        ones): each piece re-expanded exactly in the local variable of its sub-intervals,
        t_old = alpha + gamma t_new with |alpha| + |gamma| <= 1, so nothing is refitted."""
        breaks = np.asarray(breaks, dtype=float)
        if not np.all(np.isin(self.breaks, breaks)):
            raise ValueError("refined: the new break points must include the old ones")
        lo, hi = breaks[:-1], breaks[1:]
        j = np.clip(np.searchsorted(self.breaks, 0.5 * (lo + hi)) - 1, 0, len(self._rows) - 1)
        alpha = (0.5 * (lo + hi) - self._mid[j]) * self._inv_half[j]
        gamma = 0.5 * (hi - lo) * self._inv_half[j]
        k = self.coeffs.shape[1]
        out = np.zeros((lo.size, k))
        for i in range(lo.size):  # Horner in polynomial arithmetic: p(alpha + gamma t)
            acc = np.zeros(k)
            for c in self.coeffs[j[i]]:
                # acc <- acc * (alpha + gamma t) + c, coefficients lowest power first
                acc = np.concatenate([[0.0], acc[:-1]]) * gamma[i] + acc * alpha[i]
                acc[0] += c
            out[i] = acc[::-1]
        return PiecewisePolynomial(breaks, out)

    def times_x(self) -> "PiecewisePolynomial":
        """The product x p(x) (degree one higher, same break points), expanded exactly
        in each interval's local variable: x = mid + half t."""
        c = self.coeffs
        half = (1.0 / self._inv_half)[:, None]
        shifted = np.concatenate([c * half, np.zeros((c.shape[0], 1))], axis=1)  # half t p(t)
        shifted[:, 1:] += c * self._mid[:, None]  # mid p(t)
        return PiecewisePolynomial(self.breaks, shifted)

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {f"{prefix}_breaks": self.breaks, f"{prefix}_coeffs": self.coeffs}

    @classmethod
    def from_arrays(cls, arrays, prefix: str) -> "PiecewisePolynomial":
        return cls(np.asarray(arrays[f"{prefix}_breaks"]), np.asarray(arrays[f"{prefix}_coeffs"]))


class PiecewiseSet:
    """Piecewise polynomials on the same break points, evaluated together: one interval
    search and one local variable for all of them (the fused evaluation of a table).

    ``scalar(x)`` (one float, pure Python) returns a tuple and ``__call__(x)`` (an
    array) a list of the members' values, in order.  The scalar path runs Horner's rule
    for two members (one or two in the set), five (a set of five: a joint law's M*,
    dM*, g, h' and volume in one loop) or four at once (the members zero-padded to one
    degree and to a multiple of the lanes: leading zero coefficients leave every value
    bit for bit unchanged)."""

    __slots__ = ("members", "_blist", "_rows", "_last", "_n", "_lanes", "_trim")

    def __init__(self, members: Iterable["PiecewisePolynomial"]) -> None:
        members = tuple(members)
        if not members or not all(isinstance(p, PiecewisePolynomial) for p in members):
            raise ValueError("PiecewiseSet: need one or more PiecewisePolynomial members")
        first = members[0]
        if not all(np.array_equal(p.breaks, first.breaks) for p in members[1:]):
            raise ValueError("PiecewiseSet: the members must share their break points")
        self.members = members
        self._n = len(members)
        self._lanes = 2 if self._n <= 2 else 5 if self._n == 5 else 4
        self._trim = self._n % self._lanes != 0
        width = max(p.coeffs.shape[1] for p in members)
        lanes = -(-self._n // self._lanes) * self._lanes
        padded = np.zeros((lanes, first.coeffs.shape[0], width))
        for i, p in enumerate(members):
            padded[i, :, width - p.coeffs.shape[1]:] = p.coeffs
        self._blist = first._blist
        # per interval: (mid, 1/half, groups of 2 or 4 members, each as coefficient columns)
        k = self._lanes
        self._rows = [(mid, inv_half, tuple(tuple(zip(*padded[g:g + k, j].tolist())) for g in range(0, lanes, k)))
                      for j, (mid, inv_half, _) in enumerate(first._rows)]
        self._last = len(self._rows) - 1

    @property
    def breaks(self) -> np.ndarray:
        return self.members[0].breaks

    def scalar(self, x: float) -> tuple[float, ...]:
        """The members' values at one float x in the domain (pure Python)."""
        j = bisect.bisect_left(self._blist, x) - 1
        if j < 0:
            j = 0
        elif j > self._last:
            j = self._last
        mid, inv_half, groups = self._rows[j]
        t = (x - mid) * inv_half
        if self._lanes == 2:  # Horner's rule, two polynomials a step
            a = b = 0.0
            for ca, cb in groups[0]:
                a = a * t + ca
                b = b * t + cb
            return (a,) if self._trim else (a, b)
        if self._lanes == 5:  # Horner's rule, five polynomials a step
            a = b = c = d = e = 0.0
            for ca, cb, cc, cd, ce in groups[0]:
                a = a * t + ca
                b = b * t + cb
                c = c * t + cc
                d = d * t + cd
                e = e * t + ce
            return (a, b, c, d, e)
        out = ()
        for cols in groups:  # Horner's rule, four polynomials a step
            a = b = c = d = 0.0
            for ca, cb, cc, cd in cols:
                a = a * t + ca
                b = b * t + cb
                c = c * t + cc
                d = d * t + cd
            out += (a, b, c, d)
        return out[:self._n] if self._trim else out

    def __call__(self, x: np.ndarray) -> list[np.ndarray]:
        """The members' values at an array x (any shape, in the domain)."""
        j, t = self.members[0].locate(x)
        return [p.at(j, t) for p in self.members]


def save_polynomials(path: str | Path, meta: dict, polynomials: Mapping[str, "PiecewisePolynomial"]) -> Path:
    """Write the piecewise polynomials ``polynomials`` ({name: PiecewisePolynomial}) and
    the JSON-able ``meta`` (which should carry ``"format": TABLE_FORMAT`` and a
    ``"kind"``) to an .npz file (no pickles); returns the path written."""
    path = Path(path)
    arrays = {}
    for name, poly in polynomials.items():
        arrays.update(poly.to_arrays(name))
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def load_polynomials(path: str | Path, names: Sequence[str], kind: str | None = None,
                     label: str | None = None) -> tuple[dict, dict]:
    """(meta, {name: PiecewisePolynomial}) of the polynomials ``names`` in a file written
    by `save_polynomials`.  ValueError if its format is not TABLE_FORMAT, if (when given)
    its meta's kind is not ``kind`` ("not a <label> table"), or if a polynomial is missing."""
    with np.load(Path(path), allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        if meta.get("format") != TABLE_FORMAT:
            raise ValueError(f"{path}: table format {meta.get('format')!r}, expected {TABLE_FORMAT}")
        if kind is not None and meta.get("kind") != kind:
            raise ValueError(f"{path}: not a {label or kind} table (kind {meta.get('kind')!r})")
        missing = [n for n in names if f"{n}_breaks" not in data.files or f"{n}_coeffs" not in data.files]
        if missing:
            raise ValueError(f"{path}: no piecewise polynomial {', '.join(missing)} in the file")
        return meta, {name: PiecewisePolynomial.from_arrays(data, name) for name in names}
