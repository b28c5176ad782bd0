"""What the builders know of a model: :class:`ModelSpec`.

Each model folder (``fmu_src/models/<Name>/__init__.py``) defines one ``SPEC``; the
registry (:mod:`.registry`) collects them, and the builders (:mod:`.native.build`,
:mod:`.python.build`) read nothing else of a model.  A spec names

- the model, the FMUs it gives (``identifiers``: kind -> modelIdentifier, e.g.
  ``{"native": "TubeKinkNative", "python": "TubeKink"}``) and their description;
- its variable table and units (:mod:`.variables`), its FMI 3.0 enumeration types, its
  event indicators (their FMI 3.0 variables) and log categories;
- its folder and the C files there: ``c_files`` (compiled, in order: ``config.h``'s
  ``model_variables.c`` and the model's own), ``headers``, and the files its generator
  hook writes at build time (``generated``, by ``generate(directory, **options)``: the
  kink tables, for instance);
- its READMEs (kind -> path), shipped as the FMUs' documentation;
- ``product``: built by ``tubefold build-fmu`` when no model is named (test and
  benchmark models are not).

Continuous states are variables that another variable is the derivative of
(``Variable.derivative_of``); their number, like that of the event indicators, goes
into the generated ``config.h`` (and ``MODEL_COSIM_STEP`` for a model with its own
co-simulation step, ``cosim_step``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Optional

from .variables import Unit, Variable, check_table, states

__all__ = ["ModelSpec", "EventIndicator", "Enumeration", "LOG_CATEGORIES", "DEFAULT_EXPERIMENT", "KINDS"]

#: The kinds of FMU a model may have: "native" (C, FMI 2.0 and 3.0) and "python" (pythonfmu, FMI 2.0).
KINDS = ("native", "python")

#: Log categories of the native FMUs (the order of fmu_src/native/fmi_common.c).
LOG_CATEGORIES: Mapping[str, str] = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logEvents": "Log events: changes of the discrete states in fmi2NewDiscreteStates.",
    "logAll": "Log all messages.",
}

DEFAULT_EXPERIMENT: Mapping[str, str] = {"startTime": "0.0", "stopTime": "1.0", "stepSize": "0.001"}


@dataclass(frozen=True)
class EventIndicator:
    """One event indicator of a model: the name and description of its FMI 3.0 variable."""

    name: str
    description: str


@dataclass(frozen=True)
class Enumeration:
    """An FMI 3.0 enumeration type: items (name, description) with the codes 0, 1, ..."""

    name: str
    items: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class ModelSpec:
    """One model of the family (see the module's docstring)."""

    name: str
    identifiers: Mapping[str, str]
    description: str
    variables: tuple[Variable, ...]
    units: tuple[Unit, ...]
    directory: Path
    c_files: tuple[str, ...]
    headers: tuple[str, ...] = ()
    generated: tuple[str, ...] = ()
    generate: Optional[Callable[..., None]] = None
    event_indicators: tuple[EventIndicator, ...] = ()
    enumerations: tuple[Enumeration, ...] = ()
    log_categories: Mapping[str, str] = field(default_factory=lambda: dict(LOG_CATEGORIES))
    readme: Mapping[str, Path] = field(default_factory=dict)
    product: bool = True
    directional_derivatives: bool = True
    #: model exchange: fmi2CompletedIntegratorStep may ask for an event
    completed_integrator_step: bool = False
    #: co-simulation: the model integrates its continuous states over a communication step
    #: itself (model_cosim_step, fmu_src/native/model.h) instead of the layers' solver
    cosim_step: bool = False
    default_experiment: Mapping[str, str] = field(default_factory=lambda: dict(DEFAULT_EXPERIMENT))
    #: symbols of numbers in the README's variable table (pi/2, ...)
    readme_symbols: Mapping[float, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_table(self.variables, self.units)
        unknown = set(self.identifiers) - set(KINDS)
        if unknown or not self.identifiers:
            raise ValueError(f"model {self.name}: kinds {sorted(self.identifiers)}, expected some of {KINDS}")

    @property
    def states(self) -> tuple[Variable, ...]:
        """The continuous states (:func:`.variables.states`)."""
        return states(self.variables)

    def identifier(self, kind: str) -> str:
        """The modelIdentifier (and FMU name) of the ``kind`` FMU; ValueError if the model has none."""
        try:
            return self.identifiers[kind]
        except KeyError:
            raise ValueError(f"{self.name} has no {kind} FMU (its kinds: {', '.join(self.identifiers)})") from None

    def value_references(self) -> dict[str, int]:
        """{name: value reference} of the variable table."""
        return {v.name: v.value_reference for v in self.variables}
