"""FMU variables and units: what every model's variable table is made of.

A model (``fmu_src/models/<Name>/``) lists its variables as :class:`Variable` rows in
value-reference order and its units as :class:`Unit`; from that one table the build
writes both modelDescriptions (:mod:`.model_description`, :mod:`.model_description_fmi3`),
the C variable table and ``config.h`` (:mod:`.native.generate`) and the variable table
of the model's README (:func:`readme_table`).

``min`` and ``max`` are inclusive (FMI 2.0, section 2.2.7) and say what the FMUs accept
for each variable alone: a parameter outside them is refused with fmi2Error; an input
outside them is the model's to answer (fmi2Discard).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence, Union

__all__ = ["Variable", "Unit", "Number", "calculated_output", "fixed_parameter", "by_name", "check_table",
           "readme_table", "readme_number", "states"]

Number = Union[float, int]

CAUSALITIES = ("parameter", "input", "output", "local")
VARIABILITIES = ("fixed", "tunable", "discrete", "continuous")


@dataclass(frozen=True)
class Unit:
    """A unit: its SI base-unit exponents and display units (name -> factor: display = factor * value)."""

    name: str
    base: tuple[tuple[str, int], ...]
    display: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Variable:
    """One FMU variable (FMI 2.0 ScalarVariable, FMI 3.0 Float64/Int64/Enumeration).

    ``start``: the default (None for calculated variables); ``min``/``max``: inclusive
    bounds of what is accepted (None: none declared); ``summary``: the README's short
    meaning; ``constraint``: what is checked with other variables (README);
    ``depends_on``: the inputs, states and parameters the variable's value depends on
    (ModelStructure: Outputs, Derivatives and InitialUnknowns); ``derivative_of``: the
    continuous state this variable is the time derivative of (a state is a variable some
    other one is the derivative of); ``declared_type``: the model's enumeration type of
    an Integer (FMI 3.0 Enumeration); ``nominal``: the state's nominal value.
    """

    name: str
    value_reference: int
    causality: str  # "input" | "output" | "parameter" | "local"
    variability: str  # "continuous" | "discrete" | "fixed" | "tunable"
    type: str  # "Real" | "Integer"
    description: str
    summary: str
    unit: str | None = None
    display_unit: str | None = None
    quantity: str | None = None
    start: Number | None = None
    min: Number | None = None
    max: Number | None = None
    initial: str | None = None
    constraint: str = ""
    depends_on: tuple[str, ...] = ()
    derivative_of: str | None = None
    declared_type: str | None = None
    nominal: float | None = None


def calculated_output(vr: int, name: str, unit: str, description: str, summary: str, depends_on: tuple[str, ...],
                      *, quantity: str | None = None, display_unit: str | None = None, minimum: float | None = None,
                      nominal: float | None = None) -> Variable:
    """A continuous Real output the model calculates (initial "calculated"), depending on
    ``depends_on``; ``minimum``: its declared min, if any."""
    return Variable(name, vr, "output", "continuous", "Real", description, summary, unit=unit,
                    display_unit=display_unit, quantity=quantity, min=minimum, initial="calculated",
                    depends_on=depends_on, nominal=nominal)


def fixed_parameter(vr: int, name: str, unit: str, start: float, bounds: tuple[float, float], description: str,
                    summary: str, *, quantity: str | None = None, display_unit: str | None = None,
                    constraint: str = "") -> Variable:
    """A fixed Real parameter (initial "exact") with its default ``start`` and inclusive
    ``bounds`` (min, max)."""
    return Variable(name, vr, "parameter", "fixed", "Real", description, summary, unit=unit,
                    display_unit=display_unit, quantity=quantity, start=start, min=bounds[0], max=bounds[1],
                    initial="exact", constraint=constraint)


def by_name(variables: Sequence[Variable], name: str) -> Variable:
    """The variable called ``name``; KeyError otherwise."""
    for v in variables:
        if v.name == name:
            return v
    raise KeyError(f"no FMU variable {name!r}")


def states(variables: Sequence[Variable]) -> tuple[Variable, ...]:
    """The continuous states, in the order of their derivatives in the table."""
    return tuple(by_name(variables, v.derivative_of) for v in variables if v.derivative_of)


def check_table(variables: Sequence[Variable], units: Sequence[Unit]) -> None:
    """ValueError unless the value references are the indices, the names unique, every
    unit declared, every dependency and derivative a variable of the table."""
    names = [v.name for v in variables]
    declared = {u.name for u in units}
    for i, v in enumerate(variables):
        if v.value_reference != i:
            raise ValueError(f"variable {v.name}: value reference {v.value_reference}, expected its index {i}")
        if names.count(v.name) != 1:
            raise ValueError(f"variable name {v.name!r} is not unique")
        if v.causality not in CAUSALITIES or v.variability not in VARIABILITIES or v.type not in ("Real", "Integer"):
            raise ValueError(f"variable {v.name}: causality {v.causality!r}, variability {v.variability!r}, "
                             f"type {v.type!r}")
        if v.unit is not None and v.unit not in declared:
            raise ValueError(f"variable {v.name}: unit {v.unit!r} is not among the units {sorted(declared)}")
        for d in (*v.depends_on, *((v.derivative_of,) if v.derivative_of else ())):
            if d not in names:
                raise ValueError(f"variable {v.name} refers to {d!r}, not a variable of the table")


def readme_number(x: Number, symbols: Mapping[float, str] | None = None) -> str:
    """A number for the README: its symbol if it has one (pi/2, ...), else %g."""
    if isinstance(x, int):
        return str(x)
    if symbols and x in symbols:
        return symbols[x]
    return f"{x:g}"


def _range(v: Variable, symbols: Mapping[float, str] | None) -> str:
    if v.type == "Integer" and v.min is not None and v.max is not None:
        text = ", ".join(str(k) for k in range(int(v.min), int(v.max) + 1))
    elif v.min is not None and v.max is not None:
        text = f"[{readme_number(v.min, symbols)}, {readme_number(v.max, symbols)}]"
    elif v.min is not None:
        text = f">= {readme_number(v.min, symbols)}"
    elif v.max is not None:
        text = f"<= {readme_number(v.max, symbols)}"
    else:
        text = ""
    return f"{text}, {v.constraint}" if v.constraint and text else (text or v.constraint)


def readme_table(variables: Sequence[Variable], symbols: Mapping[float, str] | None = None) -> str:
    """The Markdown table of a model's README (section *Variables*), one line per
    variable (the display unit in parentheses; ``symbols``: numbers written as names)."""
    kinds = {"parameter": "parameter (fixed)"}
    lines = ["| vr | name | causality | type | unit | default | range | meaning |",
             "|---:|---|---|---|---|---|---|---|"]
    for v in variables:
        unit = f"{v.unit} ({v.display_unit})" if v.display_unit else (v.unit or "")
        start = "" if v.start is None else readme_number(v.start, symbols)
        kind = kinds.get(v.causality, v.causality) if v.variability == "fixed" or v.causality != "parameter" \
            else f"parameter ({v.variability})"
        lines.append(f"| {v.value_reference} | `{v.name}` | {kind} | {v.type} | "
                     f"{unit} | {start} | {_range(v, symbols)} | {v.summary} |")
    return "\n".join(lines) + "\n"
