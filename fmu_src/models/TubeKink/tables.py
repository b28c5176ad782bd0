"""The table generator hook of the kink joint model: its verified tables as C.

``build_tables(tolerance)`` fits the three tables (``tubefold.kink.table.KinkTable``,
the straight one up to ``straight_domain_end(STRAIGHT_TABLE_SLENDERNESS)``): the one
loop both FMUs take their tables from (TubeKinkNative.fmu compiles them in,
TubeKink.fmu ships them as .npz).

``generate(directory, tolerance=1e-9)`` (the model's ``ModelSpec.generate``) writes
``kink_tables.c`` into ``directory``: for each partition (in the order of the FMU's
``partition`` parameter) the break points of its two fits, the interval midpoints and
inverse half-widths, and the coefficients of

    M*(x), dM*/dx, d2M*/dx2                     from KinkTable.moment
    g(x) = h/x, h'(x) = (x g)', h''(x)          from KinkTable.ratio
    W(x) = -(pi/2) int_0^x M*                   the moment's antiderivative (the volume)

as static arrays, in the layout ``kink_law.h`` declares (per interval, highest power
first, in t = (x - mid) * inv_half).  The derivative polynomials are made with
tubefold.piecewise (``derivative()``, ``times_x()``), exactly as tubefold.joint.JointLaw
makes them, and the midpoints with the same numpy expressions, so the C evaluates the
same numbers operation for operation.  Every number is written as Python's ``repr``:
the shortest decimal that reads back as the same double.  Also the constants of
``tubefold.kink.geometry`` the straight partition's domain needs and the domain data of
each table (``min(phi_max, pi/2)``, ``geometry.min_slenderness``, the crossover angle).

    python -m tubefold.fmu_src.models.TubeKink.tables OUT.c
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from tubefold.kink.table import STRAIGHT_TABLE_SLENDERNESS

from .variables import PARTITIONS

__all__ = ["build_tables", "generate", "table_source", "write_tables", "GENERATED", "STRAIGHT_TABLE_SLENDERNESS",
           "TOLERANCE"]

#: The file the hook writes.
GENERATED = "kink_tables.c"
#: Relative tolerance of the tables the FMUs are built with.
TOLERANCE = 1e-9
HALF_PI = math.pi / 2.0
_PREFIX = {"minimum-energy": "me", "straight": "st", "wrinkled": "wr"}


def build_tables(tolerance: float = TOLERANCE) -> dict:
    """The three verified tables (partition name -> KinkTable), in the order of PARTITIONS:
    those every law of the library evaluates (the straight one to
    straight_domain_end(STRAIGHT_TABLE_SLENDERNESS), ``tubefold.kink.table.table_extent``);
    the FMUs' straight domain is min(that end, straight_domain_end(L/R0))."""
    from tubefold.kink.geometry import straight_domain_end
    from tubefold.kink.table import KinkTable

    tables = {}
    for name in PARTITIONS:
        phi_max = straight_domain_end(STRAIGHT_TABLE_SLENDERNESS) if name == "straight" else None
        tables[name] = KinkTable.build(name, tolerance=tolerance, phi_max=phi_max)
    return tables


def generate(directory: str | Path, tolerance: float = TOLERANCE) -> list[Path]:
    """Write ``kink_tables.c`` of the tables of ``tolerance`` into ``directory``; its path."""
    return [write_tables(build_tables(tolerance), Path(directory) / GENERATED)]


def _num(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"a table number is not finite: {x!r}")
    return repr(x)


def _array(name: str, values: np.ndarray, per_line: int) -> str:
    flat = [_num(v) for v in np.asarray(values, dtype=float).reshape(-1)]
    lines = [", ".join(flat[i:i + per_line]) for i in range(0, len(flat), per_line)]
    body = ",\n    ".join(lines)
    return f"static const double {name}[{len(flat)}] = {{\n    {body}\n}};\n"


def _poly_set(prefix: str, polys: Sequence, breaks_name: str | None, out: list[str]) -> str:
    """Arrays of one TkPoly (p, p', p'' on the same break points) -> its C initializer.
    ``breaks_name``: reuse these arrays (the break points equal an earlier set's)."""
    base = polys[0]
    b = np.asarray(base.breaks, dtype=float)
    for q in polys[1:]:
        if not np.array_equal(np.asarray(q.breaks, dtype=float), b):
            raise ValueError("a polynomial and its derivatives must share their break points")
    if breaks_name is None:
        breaks_name = prefix
        out.append(_array(f"{prefix}_breaks", b, 6))
        out.append(_array(f"{prefix}_mid", 0.5 * (b[1:] + b[:-1]), 6))  # as tubefold/piecewise.py
        out.append(_array(f"{prefix}_inv_half", 2.0 / (b[1:] - b[:-1]), 6))
    ncs = []
    for k, q in enumerate(polys):
        c = np.asarray(q.coeffs, dtype=float)
        if c.shape[0] != b.size - 1:
            raise ValueError("coefficient rows do not match the intervals")
        ncs.append(c.shape[1])
        out.append(_array(f"{prefix}_c{k}", c, c.shape[1]))
    return (f"{{{b.size - 1}, {breaks_name}_breaks, {breaks_name}_mid, {breaks_name}_inv_half, "
            f"{{{', '.join(map(str, ncs))}}}, {{{', '.join(f'{prefix}_c{k}' for k in range(len(polys)))}}}}}")


def table_source(tables: Mapping[str, object]) -> str:
    """The C source of the tables (``tables``: partition name -> tubefold KinkTable)."""
    from tubefold.kink import geometry

    missing = [p for p in PARTITIONS if p not in tables]
    if missing:
        raise ValueError(f"tables missing for partitions {missing}")
    out = [
        "/* Generated by fmu_src/models/TubeKink/tables.py from tubefold.kink.table.KinkTable; do not edit.\n"
        " * Numbers are Python's repr of the doubles of the tables (they read back exactly). */\n",
        '#include "kink_law.h"\n\n',
    ]
    entries = []
    for name in PARTITIONS:
        t = tables[name]
        meta = t.meta
        if meta.get("partition", name) != name:
            raise ValueError(f"table for {name} is a {meta.get('partition')} table")
        pre = _PREFIX[name]
        moment, ratio = t.moment, t.ratio
        slope = moment.derivative()
        shift_slope = ratio.times_x().derivative()
        out.append(f"/* {name}: M* on {moment.breaks.size - 1} intervals, g = h/phi on "
                   f"{ratio.breaks.size - 1}; phi_max = {_num(meta['phi_max'])} rad, tolerance "
                   f"{meta['tolerance']!r}, verified error {meta['verified_error']:.3g} */\n")
        m_init = _poly_set(f"{pre}_m", [moment, slope, slope.derivative()], None, out)
        # W = -(pi/2) int_0^x M*, as tubefold.joint.JointLaw makes it (Eq. 51 integrated)
        v_init = _poly_set(f"{pre}_v", [moment.antiderivative(-HALF_PI)], f"{pre}_m", out)
        shared = np.array_equal(np.asarray(ratio.breaks), np.asarray(moment.breaks))
        s_init = _poly_set(f"{pre}_s", [ratio, shift_slope, shift_slope.derivative()],
                           f"{pre}_m" if shared else None, out)
        table_max = min(float(meta["phi_max"]), HALF_PI)
        straight = name == "straight"
        need = 0.0 if straight else geometry.min_slenderness(name, table_max, meta.get("crossover"))
        # as tubefold/joint.py: above this angle (and below 1) the law is case (a) or (c); straight: never
        closed_above = {"straight": 1e308, "wrinkled": 1.0}.get(name, meta.get("crossover"))
        crossover = _num(meta["crossover"]) if name == "minimum-energy" else "0.0"
        entries.append(f'    {{"{name}", {int(straight)}, {_num(table_max)}, {_num(need)}, {_num(closed_above)}, '
                       f'{crossover},\n'
                       f"     {m_init},\n     {s_init},\n     {v_init}}}")
        out.append("\n")
    out.append("const TkTable tk_tables[3] = {\n" + ",\n".join(entries) + "\n};\n\n")

    xms, smxc = list(geometry.SERIES_X_MINUS_SIN), list(geometry.SERIES_SIN_MINUS_X_COS)  # the exact doubles tubefold uses
    if len(xms) != len(smxc):
        raise ValueError("geometry series of different lengths")
    out.append("/* tubefold.kink.geometry: series of x - sin x and sin x - x cos x, Newton steps */\n")
    out.append(_array("geo_xms", np.array(xms), 4))
    out.append(_array("geo_smxc", np.array(smxc), 4))
    out.append(f"const TkGeometry tk_geometry = {{{len(xms)}, geo_xms, geo_smxc, "
               f"{_num(geometry.SERIES_SWITCH)}, {int(geometry.NEWTON_STEPS)}, "
               f"{_num(geometry.HALF_PI_LO)}}};\n\n")
    return "".join(out)


def write_tables(tables: Mapping[str, object], path: str | Path) -> Path:
    """Write :func:`table_source` to ``path``; returns the path."""
    path = Path(path)
    path.write_text(table_source(tables), encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - a developer's tool
    import argparse

    ap = argparse.ArgumentParser(description="Write kink_tables.c for TubeKinkNative.fmu.")
    ap.add_argument("out", type=Path)
    args = ap.parse_args(argv)
    print(write_tables(build_tables(), args.out))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
