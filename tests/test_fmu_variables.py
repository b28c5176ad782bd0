"""The variable tables of the FMU family: TubeKink's (fmu_src/models/TubeKink/variables.py)
and the README copy of it; every registered model's table checked."""
from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from tubefold.fmu_src.models.TubeKink import variables as V

README = Path(__file__).resolve().parents[1] / "fmu_src" / "README.md"


def test_readme_table_is_the_rendering():
    text = README.read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("|")]
    table = "\n".join(r for r in rows if r.startswith("| vr ") or r.startswith("|---:") or re.match(r"\| \d+ \| `", r))
    assert table + "\n" == V.readme_table()


def test_partition_codes_are_the_librarys_partitions():
    """The FMUs' codes 0, 1, 2 name the library's partitions (TubeKink.fmu carries a copy
    of the table and cannot import tubefold)."""
    from tubefold import PARTITIONS

    assert V.PARTITIONS == PARTITIONS == ("minimum-energy", "straight", "wrinkled")
    assert [V.partition_code(n) for n in PARTITIONS] == [0, 1, 2]


def test_value_references_are_the_order_and_names_unique():
    assert [v.value_reference for v in V.VARIABLES] == list(range(len(V.VARIABLES)))
    assert len({v.name for v in V.VARIABLES}) == len(V.VARIABLES)
    assert [v.name for v in V.VARIABLES] == ["phi", "M", "Q", "delta", "M_star", "Q_star", "dM_dphi",
                                             "p", "R0", "L", "partition", "phi_reg", "V", "dV_dphi"]


def test_defaults_are_the_papers_experiment():
    starts = {v.name: v.start for v in V.VARIABLES if v.start is not None}
    assert starts == {"phi": 0.0, "p": 6900.0, "R0": 0.03, "L": 1.38, "partition": 0, "phi_reg": 1e-3}


def test_bounds_hold_the_defaults_and_are_positive():
    for v in V.VARIABLES:
        if v.start is not None and v.min is not None:
            assert v.min <= v.start <= v.max, v.name
        if v.causality == "parameter" and v.type == "Real":
            assert 0.0 < v.min < v.max < math.inf, v.name
    p = V.by_name("p")  # the gauge pressure: an input, any finite value, at most P_MAX without discard
    assert (p.causality, p.variability, p.min, p.max, p.start) == ("input", "continuous", None, V.P_MAX, 6900.0)
    assert math.nextafter(V.by_name("phi_reg").max, 2.0) == math.pi / 2  # the largest double below pi/2


def test_units_are_declared_for_every_real():
    names = {u.name for u in V.UNITS}
    for v in V.VARIABLES:
        assert (v.unit in names) == (v.type == "Real"), v.name
        if v.display_unit:
            assert v.display_unit in dict(next(u for u in V.UNITS if u.name == v.unit).display), v.name


def test_partition_codes_round_trip_and_refuse_unknowns():
    assert [V.partition_code(V.partition_name(k)) for k in range(3)] == [0, 1, 2]
    assert V.partition_name(0) == "minimum-energy" and V.partition_name(2) == "wrinkled"
    with pytest.raises(ValueError, match="'bent'"):
        V.partition_code("bent")
    for bad in (3, -1, True, 1.0):
        with pytest.raises(ValueError, match="partition code"):
            V.partition_name(bad)
    with pytest.raises(KeyError, match="'x'"):
        V.by_name("x")


def test_every_registered_model_has_a_consistent_table():
    from tubefold.fmu_src.registry import MODELS, model, products
    from tubefold.fmu_src.variables import check_table

    assert [s.name for s in products()] == ["TubeKink", "TubeGas"]
    for spec in MODELS.values():
        check_table(spec.variables, spec.units)  # value references = indices, units declared, names unique
        for ident in spec.identifiers.values():
            assert model(ident) is spec
        for v in spec.variables:
            if v.derivative_of:
                state = next(w for w in spec.variables if w.name == v.derivative_of)
                assert state.variability == "continuous" and state.type == "Real", v.name
    assert [v.name for v in model("SpringDamper").states] == ["x", "v"]
    with pytest.raises(ValueError, match="unknown model 'Nope'.*TubeKink"):
        model("Nope")
