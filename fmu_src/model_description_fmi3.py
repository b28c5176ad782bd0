"""FMI 3.0 modelDescription.xml of the family's native FMUs, from a model's table.

``model_description(spec, ...) -> bytes`` writes, from a :class:`~.spec.ModelSpec`:

- ``<ModelExchange>`` and ``<CoSimulation>`` with the capability flags of :data:`ME_FLAGS`
  and :data:`CS_FLAGS` (FMU state get/set/serialize, directional and adjoint derivatives
  as the model has them, variable communication steps; no event mode in co-simulation);
- UnitDefinitions (base-unit exponents, display units) and a unit, quantity and display
  unit on every Float64 that has them;
- the model's enumeration types (``<EnumerationType>``, items with the codes 0, 1, ...),
  and an Integer variable with a ``declared_type`` as an ``<Enumeration>`` of it (others
  as ``<Int64>``);
- the same value references, defaults and inclusive ranges as the FMI 2.0 FMU; the
  derivatives of the continuous states (``derivative`` = the state's value reference);
- the variables FMI 3.0 adds: the independent variable ``time`` and one local Float64
  per event indicator (``<EventIndicator>`` must name a variable), with the value
  references of :func:`time_value_reference` and :func:`event_indicator_value_reference`
  (the FMI 3.0 layer in C serves the same numbers);
- ModelStructure: ``<Output>``, ``<ContinuousStateDerivative>`` (on the inputs and states
  each depends on), ``<InitialUnknown>`` (on the inputs and parameters) and
  ``<EventIndicator>``.

The texts of the table name FMI 2.0 functions and statuses where they say what the FMU
does; here they name the FMI 3.0 ones (:func:`fmi3_text`).
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Mapping, Sequence

from .model_description import content_guid, structure_indices, type_attributes, unit_definitions, variable_attributes
from .spec import ModelSpec
from .variables import Unit

__all__ = ["ME_FLAGS", "CS_FLAGS", "model_description", "time_value_reference", "event_indicator_value_reference",
           "fmi3_text"]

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
    "fmi2SetupExperiment": "fmi3EnterInitializationMode",
}
_FMI2_NAME = re.compile(r"\bfmi2[A-Za-z]+")


def fmi3_text(text: str) -> str:
    """``text`` with the FMI 2.0 function and status names replaced by FMI 3.0 ones;
    ValueError for an FMI 2.0 name without a counterpart here."""
    def swap(m: re.Match) -> str:
        try:
            return _FMI3_NAMES[m.group(0)]
        except KeyError:
            raise ValueError(f"no FMI 3.0 name for {m.group(0)!r} (in {text!r})") from None
    return _FMI2_NAME.sub(swap, text)


def time_value_reference(spec: ModelSpec) -> int:
    """Value reference of the independent variable ``time``: the first after the table's."""
    return len(spec.variables)


def event_indicator_value_reference(spec: ModelSpec, index: int) -> int:
    """Value reference of event indicator ``index`` (0-based): they follow ``time``."""
    return len(spec.variables) + 1 + index


def model_description(spec: ModelSpec, model_identifier: str, *, instantiation_token: str | None = None,
                      token_content: Sequence[bytes] = (), description: str | None = None, version: str = "",
                      generation_tool: str = "tubefold", generation_date: str | None = None,
                      log_categories: Mapping[str, str] | None = None) -> bytes:
    """modelDescription.xml (UTF-8 bytes) of the FMI 3.0 FMU ``model_identifier`` of the
    model ``spec``.

    ``instantiation_token``: None -> the :func:`~.model_description.content_guid` of this
    file (written with a placeholder) and of ``token_content`` (e.g. the sources of the
    binary).  ``generation_date``: written only if given (ISO 8601), so that the default
    output depends on the content alone.  ``log_categories``: name -> description (FMI
    2.0 names in it are replaced by FMI 3.0 ones; default: the spec's).
    """
    variables, event_indicators = spec.variables, spec.event_indicators
    description = spec.description if description is None else description
    log_categories = spec.log_categories if log_categories is None else log_categories
    flag = "true" if spec.directional_derivatives else "false"
    derivative_flags = {"providesDirectionalDerivatives": flag, "providesAdjointDerivatives": flag}
    me_flags = {**ME_FLAGS, **derivative_flags,
                "needsCompletedIntegratorStep": "true" if spec.completed_integrator_step else "false"}
    attrib = {"fmiVersion": "3.0", "modelName": model_identifier,
              "instantiationToken": instantiation_token or _TOKEN_PLACEHOLDER, "description": description,
              "author": "tubefold developers", "version": version, "license": "MIT",
              "generationTool": generation_tool, "generationDateAndTime": generation_date,
              "variableNamingConvention": "structured"}
    root = ET.Element("fmiModelDescription", {k: v for k, v in attrib.items() if v})
    ET.SubElement(root, "ModelExchange", {"modelIdentifier": model_identifier, **me_flags})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": model_identifier, **CS_FLAGS, **derivative_flags})

    unit_definitions(root, (*spec.units, _SECOND))

    if spec.enumerations:
        types = ET.SubElement(root, "TypeDefinitions")
        for e in spec.enumerations:
            enum = ET.SubElement(types, "EnumerationType", {"name": e.name})
            for code, (name, text) in enumerate(e.items):
                ET.SubElement(enum, "Item", {"name": name, "value": str(code), "description": text})

    cats = ET.SubElement(root, "LogCategories")
    for name, text in log_categories.items():
        ET.SubElement(cats, "Category", {"name": name, "description": fmi3_text(text)})
    ET.SubElement(root, "DefaultExperiment", dict(spec.default_experiment))

    mv = ET.SubElement(root, "ModelVariables")
    vr = {v.name: v.value_reference for v in variables}
    for v in variables:
        a = variable_attributes(v, fmi3_text(v.description))
        enumeration = v.type == "Integer" and v.declared_type is not None
        if enumeration:
            a["declaredType"] = v.declared_type
        a.update(type_attributes(v, units=not enumeration, start=v.initial != "calculated"))
        if v.derivative_of:
            a["derivative"] = str(vr[v.derivative_of])
        ET.SubElement(mv, "Enumeration" if enumeration else "Int64" if v.type == "Integer" else "Float64", a)
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(time_value_reference(spec)),
                                  "description": "Simulation time", "causality": "independent",
                                  "variability": "continuous", "unit": "s"})
    for i, z in enumerate(event_indicators):
        ET.SubElement(mv, "Float64", {"name": z.name, "valueReference": str(event_indicator_value_reference(spec, i)),
                                      "description": z.description, "causality": "local",
                                      "variability": "continuous", "initial": "calculated"})

    ms = ET.SubElement(root, "ModelStructure")
    for tag, members in (("Output", [v for v in variables if v.causality == "output"]),
                         ("ContinuousStateDerivative", [v for v in variables if v.derivative_of])):
        for v in members:
            deps = structure_indices(variables, v, vr)
            ET.SubElement(ms, tag, {"valueReference": str(v.value_reference),
                                    "dependencies": " ".join(map(str, deps)),
                                    "dependenciesKind": " ".join("dependent" for _ in deps)})
    state_names = {v.derivative_of for v in variables if v.derivative_of}
    for v in variables:
        if v.initial in ("calculated", "approx") and (v.causality == "output" or v.derivative_of
                                                      or v.name in state_names):
            deps = structure_indices(variables, v, vr, initial=True)
            ET.SubElement(ms, "InitialUnknown", {"valueReference": str(v.value_reference),
                                                 "dependencies": " ".join(map(str, deps))})
    for i in range(len(event_indicators)):
        ET.SubElement(ms, "EventIndicator", {"valueReference": str(event_indicator_value_reference(spec, i))})

    ET.indent(root, space="  ")
    text = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
    if instantiation_token is None:
        text = text.replace(_TOKEN_PLACEHOLDER.encode(), content_guid(text, *token_content).encode(), 1)
    return text


_TOKEN_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"

#: The unit of ``time`` (FMI 3.0 only: FMI 2.0 has no time variable).
_SECOND = Unit("s", (("s", 1),))
