"""FMI 2.0 modelDescription.xml of the kink joint FMUs, written from :mod:`fmu_src.variables`.

:func:`model_description` writes the whole file from the one table of variables: the
interfaces (``<ModelExchange>`` and/or ``<CoSimulation>`` with their capability flags
and source files), UnitDefinitions (base-unit exponents, display units), LogCategories,
DefaultExperiment, ModelVariables (unit, display unit, quantity, inclusive min/max,
start, description) and ModelStructure (Outputs depend on the inputs; InitialUnknowns on
the inputs and parameters each output uses).  No generation date is written and the
GUID is a hash of the content (:func:`content_guid`), so identical builds give
byte-identical files.

:func:`rewrite_model_description` turns pythonfmu's modelDescription.xml of TubeKink
into the same file (co-simulation only), keeping pythonfmu's GUID and model identifier;
it refuses a slave whose variables differ from the table.
"""
from __future__ import annotations

import hashlib
import uuid
import xml.etree.ElementTree as ET
from typing import Iterable, Mapping, Sequence

from .variables import UNITS, VARIABLES, Unit, Variable

__all__ = ["model_description", "rewrite_model_description", "content_guid", "number_text", "variable_attributes",
           "type_attributes", "unit_definitions", "CO_SIMULATION_FLAGS",
           "MODEL_EXCHANGE_FLAGS", "DEFAULT_EXPERIMENT", "LOG_CATEGORIES", "INTERFACES"]

INTERFACES = ("ModelExchange", "CoSimulation")

DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "1.0", "stepSize": "0.001"}

#: Defaults of the <CoSimulation> attributes (FMI 2.0, section 4.3.1).
CO_SIMULATION_FLAGS = {
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}

#: Defaults of the <ModelExchange> attributes (FMI 2.0, section 3.3.1).
MODEL_EXCHANGE_FLAGS = {
    "needsExecutionTool": "false",
    "completedIntegratorStepNotNeeded": "true",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}

LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logEvents": "Log events: branch changes in fmi2NewDiscreteStates.",
    "logAll": "Log all messages.",
}

_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


def content_guid(*parts: bytes) -> str:
    """A GUID (``{...}``) that names ``parts``: UUID 5 of their SHA-256, stable across builds."""
    digest = hashlib.sha256()
    for part in parts:
        digest.update(len(part).to_bytes(8, "little") + part)
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "tubefold:" + digest.hexdigest())) + "}"


def number_text(x: float | int) -> str:
    """Shortest text that reads back as the same number."""
    return str(int(x)) if isinstance(x, int) else repr(float(x))


def variable_attributes(v: Variable, description: str | None = None) -> dict[str, str]:
    """The attributes of a variable's element that FMI 2.0 and 3.0 share: name, value
    reference, description (``description`` if given), causality, variability, initial."""
    a = {"name": v.name, "valueReference": str(v.value_reference),
         "description": v.description if description is None else description,
         "causality": v.causality, "variability": v.variability}
    if v.initial is not None:
        a["initial"] = v.initial
    return a


def type_attributes(v: Variable, units: bool = True, start: bool = True) -> dict[str, str]:
    """quantity, unit, displayUnit (if ``units``), min, max and start (if ``start``) of a
    variable, those it has."""
    t: dict[str, str] = {}
    if units:
        for key, value in (("quantity", v.quantity), ("unit", v.unit), ("displayUnit", v.display_unit)):
            if value:
                t[key] = value
    for key, value in (("min", v.min), ("max", v.max), ("start", v.start if start else None)):
        if value is not None:
            t[key] = number_text(value)
    return t


def unit_definitions(root: ET.Element, units: Iterable[Unit]) -> None:
    """<UnitDefinitions>: each unit's base-unit exponents and display units."""
    node = ET.SubElement(root, "UnitDefinitions")
    for unit in units:
        u = ET.SubElement(node, "Unit", {"name": unit.name})
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in unit.base})
        for name, factor in unit.display:
            ET.SubElement(u, "DisplayUnit", {"name": name, "factor": repr(factor)})


def _variable(parent: ET.Element, v: Variable) -> None:
    node = ET.SubElement(parent, "ScalarVariable", variable_attributes(v))
    ET.SubElement(node, v.type, type_attributes(v))


def _structure(root: ET.Element, variables: Sequence[Variable]) -> None:
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    inputs = [index[v.name] for v in variables if v.causality == "input"]
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    inits = ET.SubElement(ms, "InitialUnknowns")
    for v in variables:
        if v.causality != "output":
            continue
        ET.SubElement(outs, "Unknown", {"index": str(index[v.name]), "dependencies": " ".join(map(str, inputs)),
                                        "dependenciesKind": " ".join("dependent" for _ in inputs)})
        ET.SubElement(inits, "Unknown", {"index": str(index[v.name]),
                                         "dependencies": " ".join(map(str, sorted(index[d] for d in v.depends_on)))})


def model_description(model_identifier: str, *, interfaces: Iterable[str] = INTERFACES, guid: str | None = None,
                      guid_content: Sequence[bytes] = (), description: str = "", version: str = "",
                      generation_tool: str = "tubefold", generation_date: str | None = None,
                      model_exchange_flags: Mapping[str, str] | None = None,
                      co_simulation_flags: Mapping[str, str] | None = None,
                      number_of_event_indicators: int = 0, source_files: Sequence[str] = (),
                      log_categories: Mapping[str, str] = LOG_CATEGORIES,
                      variables: Sequence[Variable] = VARIABLES) -> bytes:
    """modelDescription.xml (UTF-8 bytes) of an FMU with ``variables`` and ``interfaces``
    (a subset of ``("ModelExchange", "CoSimulation")``), all with ``model_identifier``.

    ``guid``: None -> :func:`content_guid` of this file (written with a placeholder GUID)
    and of ``guid_content`` (e.g. the sources of the binary).  ``*_flags`` override the
    capability attributes of :data:`MODEL_EXCHANGE_FLAGS` / :data:`CO_SIMULATION_FLAGS`.
    ``generation_date``: written only if given (an ISO 8601 time), so that the default
    output depends on the content alone.  Raises ValueError for an unknown interface.
    """
    kinds = list(interfaces)
    unknown = [k for k in kinds if k not in INTERFACES]
    if unknown or not kinds:
        raise ValueError(f"interfaces must be a non-empty subset of {INTERFACES}, got {kinds}")
    attrib = {"fmiVersion": "2.0", "modelName": model_identifier, "guid": guid or _GUID_PLACEHOLDER,
              "description": description, "author": "tubefold developers", "version": version, "license": "MIT",
              "generationTool": generation_tool, "generationDateAndTime": generation_date,
              "variableNamingConvention": "structured", "numberOfEventIndicators": str(number_of_event_indicators)}
    root = ET.Element("fmiModelDescription", {k: v for k, v in attrib.items() if v})
    defaults = {"ModelExchange": (MODEL_EXCHANGE_FLAGS, model_exchange_flags),
                "CoSimulation": (CO_SIMULATION_FLAGS, co_simulation_flags)}
    for kind in INTERFACES:
        if kind not in kinds:
            continue
        base, override = defaults[kind]
        node = ET.SubElement(root, kind, {"modelIdentifier": model_identifier, **base, **(override or {})})
        if source_files:
            files = ET.SubElement(node, "SourceFiles")
            for name in source_files:
                ET.SubElement(files, "File", {"name": name})

    unit_definitions(root, UNITS)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in log_categories.items():
        ET.SubElement(cats, "Category", {"name": name, "description": text})
    ET.SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        _variable(mv, v)
    _structure(root, variables)

    ET.indent(root, space="  ")
    text = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
    if guid is None:
        text = text.replace(_GUID_PLACEHOLDER.encode(), content_guid(text, *guid_content).encode(), 1)
    return text


def rewrite_model_description(xml: bytes | str, generation_tool: str | None = None,
                              version: str | None = None) -> bytes:
    """:func:`model_description` (co-simulation) for pythonfmu's modelDescription.xml
    ``xml`` of TubeKink, keeping its GUID, modelIdentifier, generation date and version
    (``generation_tool``, ``version``: override those).

    Raises ValueError if pythonfmu's variables do not match :data:`VARIABLES`
    (names, order, value references, types, causality): the slave and the table drifted apart.
    """
    src = ET.fromstring(xml.encode("utf-8") if isinstance(xml, str) else xml)
    cs_src = src.find("CoSimulation")
    if src.tag != "fmiModelDescription" or cs_src is None:
        raise ValueError("not an FMI 2.0 co-simulation modelDescription.xml")
    _check_variables(list(src.find("ModelVariables")))
    return model_description(
        cs_src.get("modelIdentifier"), interfaces=("CoSimulation",), guid=src.get("guid"),
        description=src.get("description", ""), version=version or src.get("version", ""),
        generation_tool=generation_tool or src.get("generationTool", "pythonfmu"),
        generation_date=src.get("generationDateAndTime"),
        log_categories={c.get("name"): c.get("description", "") for c in src.findall("LogCategories/Category")})


def _check_variables(src_vars: list) -> None:
    names = [sv.get("name") for sv in src_vars]
    expected = [v.name for v in VARIABLES]
    if names != expected:
        raise ValueError(f"slave variables {names} do not match fmu_src.variables.VARIABLES {expected}")
    for spec, sv in zip(VARIABLES, src_vars):
        if (sv[0].tag, sv.get("causality"), sv.get("valueReference")) != (spec.type, spec.causality,
                                                                           str(spec.value_reference)):
            raise ValueError(f"variable {spec.name}: slave declares {sv[0].tag}/{sv.get('causality')}/vr "
                             f"{sv.get('valueReference')}, fmu_src.variables expects {spec.type}/{spec.causality}"
                             f"/vr {spec.value_reference}")
