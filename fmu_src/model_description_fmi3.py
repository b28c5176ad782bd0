"""The FMI 3.0 modelDescription.xml of TubeKinkNative.fmu, from the one table of variables.

``model_description(...) -> bytes`` writes, from :data:`fmu_src.variables.VARIABLES`,
``UNITS`` and ``PARTITIONS``:

- ``<ModelExchange>`` and ``<CoSimulation>`` with the capability flags of :data:`ME_FLAGS`
  and :data:`CS_FLAGS` (FMU state get/set/serialize, directional and adjoint derivatives,
  variable communication steps; no event mode in co-simulation);
- UnitDefinitions (base-unit exponents, display units: deg for the angles) and a unit,
  quantity and display unit on every Float64;
- the partition as an ``<EnumerationType name="Partition">`` whose items are the
  partitions' names with their integer codes, and the ``partition`` parameter as an
  ``<Enumeration>`` of that type;
- the same value references, defaults and inclusive ranges as the FMI 2.0 FMU;
- the variables FMI 3.0 adds: the independent variable ``time`` and one local Float64
  per event indicator (``<EventIndicator>`` must name a variable), with the value
  references of :func:`time_value_reference` and :func:`event_indicator_value_reference`
  (the FMI 3.0 layer in C serves the same numbers);
- ModelStructure: ``<Output>`` (each output depends on phi), ``<InitialUnknown>`` (on
  phi and the parameters each output uses) and ``<EventIndicator>``.

The texts of the table name FMI 2.0 functions and statuses where they say what the FMU
does; here they name the FMI 3.0 ones (:func:`fmi3_text`).
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Mapping, Sequence

from .model_description import (DEFAULT_EXPERIMENT, LOG_CATEGORIES, content_guid, number_text, type_attributes,
                                unit_definitions, variable_attributes)
from .variables import PARTITIONS, UNITS, VARIABLES, Unit

__all__ = ["EventIndicator", "ME_FLAGS", "CS_FLAGS", "model_description", "time_value_reference",
           "event_indicator_value_reference", "fmi3_text"]

_BOTH_FLAGS: dict[str, str] = {
    "needsExecutionTool": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "providesDirectionalDerivatives": "true",
    "providesAdjointDerivatives": "true",
    "providesPerElementDependencies": "false",
}

#: Capability flags of <ModelExchange> (besides modelIdentifier).
ME_FLAGS: dict[str, str] = {
    **_BOTH_FLAGS,
    "needsCompletedIntegratorStep": "true",  # it asks for an event when phi has left the active branch
    "providesEvaluateDiscreteStates": "false",
}

#: Capability flags of <CoSimulation> (besides modelIdentifier).
CS_FLAGS: dict[str, str] = {
    **_BOTH_FLAGS,
    "canHandleVariableCommunicationStepSize": "true",
    "maxOutputDerivativeOrder": "0",
    "providesIntermediateUpdate": "false",
    "mightReturnEarlyFromDoStep": "false",
    "canReturnEarlyAfterIntermediateUpdate": "false",
    "hasEventMode": "false",
    "providesEvaluateDiscreteStates": "false",
}

#: The FMI 2.0 names the table's texts use, and their FMI 3.0 counterparts.
_FMI3_NAMES = {
    "fmi2OK": "fmi3OK", "fmi2Warning": "fmi3Warning", "fmi2Discard": "fmi3Discard", "fmi2Error": "fmi3Error",
    "fmi2Fatal": "fmi3Fatal", "fmi2SetReal": "fmi3SetFloat64", "fmi2GetReal": "fmi3GetFloat64",
    "fmi2SetInteger": "fmi3SetInt64", "fmi2GetInteger": "fmi3GetInt64", "fmi2DoStep": "fmi3DoStep",
    "fmi2EnterInitializationMode": "fmi3EnterInitializationMode",
    "fmi2ExitInitializationMode": "fmi3ExitInitializationMode",
    "fmi2NewDiscreteStates": "fmi3UpdateDiscreteStates", "fmi2GetDirectionalDerivative": "fmi3GetDirectionalDerivative",
    "fmi2SetFMUstate": "fmi3SetFMUState", "fmi2GetFMUstate": "fmi3GetFMUState", "fmi2Reset": "fmi3Reset",
}
_FMI2_NAME = re.compile(r"\bfmi2[A-Za-z]+")


@dataclass(frozen=True)
class EventIndicator:
    """One event indicator of the model: the name and description of its FMI 3.0 variable."""

    name: str
    description: str


def fmi3_text(text: str) -> str:
    """``text`` with the FMI 2.0 function and status names replaced by FMI 3.0 ones;
    ValueError for an FMI 2.0 name without a counterpart here."""
    def swap(m: re.Match) -> str:
        try:
            return _FMI3_NAMES[m.group(0)]
        except KeyError:
            raise ValueError(f"no FMI 3.0 name for {m.group(0)!r} (in {text!r})") from None
    return _FMI2_NAME.sub(swap, text)


def time_value_reference() -> int:
    """Value reference of the independent variable ``time``: the first after the table's."""
    return len(VARIABLES)


def event_indicator_value_reference(index: int) -> int:
    """Value reference of event indicator ``index`` (0-based): they follow ``time``."""
    return len(VARIABLES) + 1 + index


def model_description(model_identifier: str, *, event_indicators: Sequence[EventIndicator],
                      instantiation_token: str | None = None, token_content: Sequence[bytes] = (),
                      description: str = "", version: str = "", generation_tool: str = "tubefold",
                      generation_date: str | None = None, log_categories: Mapping[str, str] = LOG_CATEGORIES,
                      default_experiment: Mapping[str, str] = DEFAULT_EXPERIMENT) -> bytes:
    """modelDescription.xml (UTF-8 bytes) of the FMI 3.0 FMU ``model_identifier``.

    ``event_indicators``: the model's event indicators, in the order of
    fmi3GetEventIndicators.  ``instantiation_token``: None -> the
    :func:`~fmu_src.model_description.content_guid` of this file (written with a
    placeholder) and of ``token_content`` (e.g. the sources of the binary).
    ``generation_date``: written only if given (ISO 8601), so that the default output
    depends on the content alone.  ``log_categories``: name -> description (FMI 2.0 names
    in it are replaced by FMI 3.0 ones); ``default_experiment``: <DefaultExperiment>'s
    attributes.
    """
    attrib = {"fmiVersion": "3.0", "modelName": model_identifier,
              "instantiationToken": instantiation_token or _TOKEN_PLACEHOLDER, "description": description,
              "author": "tubefold developers", "version": version, "license": "MIT",
              "generationTool": generation_tool, "generationDateAndTime": generation_date,
              "variableNamingConvention": "structured"}
    root = ET.Element("fmiModelDescription", {k: v for k, v in attrib.items() if v})
    ET.SubElement(root, "ModelExchange", {"modelIdentifier": model_identifier, **ME_FLAGS})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": model_identifier, **CS_FLAGS})

    unit_definitions(root, (*UNITS, _SECOND))

    types = ET.SubElement(root, "TypeDefinitions")
    enum = ET.SubElement(types, "EnumerationType", {"name": PARTITION_TYPE})
    for code, name in enumerate(PARTITIONS):
        ET.SubElement(enum, "Item", {"name": name, "value": str(code), "description": _PARTITION_TEXT[name]})

    cats = ET.SubElement(root, "LogCategories")
    for name, text in log_categories.items():
        ET.SubElement(cats, "Category", {"name": name, "description": fmi3_text(text)})
    ET.SubElement(root, "DefaultExperiment", dict(default_experiment))

    mv = ET.SubElement(root, "ModelVariables")
    for v in VARIABLES:
        a = variable_attributes(v, fmi3_text(v.description))
        enumeration = v.type == "Integer"
        if enumeration:
            a["declaredType"] = PARTITION_TYPE
        a.update(type_attributes(v, units=not enumeration, start=v.initial != "calculated"))
        ET.SubElement(mv, "Enumeration" if enumeration else "Float64", a)
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(time_value_reference()),
                                  "description": "Simulation time", "causality": "independent",
                                  "variability": "continuous", "unit": "s"})
    for i, z in enumerate(event_indicators):
        ET.SubElement(mv, "Float64", {"name": z.name, "valueReference": str(event_indicator_value_reference(i)),
                                      "description": z.description, "causality": "local",
                                      "variability": "continuous", "initial": "calculated"})

    vr = {v.name: v.value_reference for v in VARIABLES}
    inputs = [v.value_reference for v in VARIABLES if v.causality == "input"]
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in VARIABLES if v.causality == "output"]
    for v in outputs:
        ET.SubElement(ms, "Output", {"valueReference": str(v.value_reference),
                                     "dependencies": " ".join(map(str, inputs)),
                                     "dependenciesKind": " ".join("dependent" for _ in inputs)})
    for v in outputs:
        deps = sorted(vr[d] for d in v.depends_on)
        ET.SubElement(ms, "InitialUnknown", {"valueReference": str(v.value_reference),
                                             "dependencies": " ".join(map(str, deps))})
    for i in range(len(event_indicators)):
        ET.SubElement(ms, "EventIndicator", {"valueReference": str(event_indicator_value_reference(i))})

    ET.indent(root, space="  ")
    text = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
    if instantiation_token is None:
        text = text.replace(_TOKEN_PLACEHOLDER.encode(), content_guid(text, *token_content).encode(), 1)
    return text


_TOKEN_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
#: Name of the partition's EnumerationType.
PARTITION_TYPE = "Partition"
_PARTITION_TEXT = {
    "minimum-energy": "minimum potential energy: straight up to the crossover near phi = 1.205 rad, "
                      "wrinkled beyond (Fig. 8)",
    "straight": "straight partition, case (b) beyond phi = 1",
    "wrinkled": "wrinkled partition, case (c) beyond phi = 1",
}

#: The unit of ``time`` (FMI 3.0 only: FMI 2.0 has no time variable).
_SECOND = Unit("s", (("s", 1),))
