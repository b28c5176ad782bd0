"""FMI 2.0 modelDescription.xml of the family's FMUs, written from a model's table.

:func:`model_description` writes the whole file from a :class:`~.spec.ModelSpec`: the
interfaces (``<ModelExchange>`` and/or ``<CoSimulation>`` with their capability flags
and source files), UnitDefinitions (base-unit exponents, display units), LogCategories,
DefaultExperiment, ModelVariables (unit, display unit, quantity, inclusive min/max,
start, description; the derivatives of the continuous states) and ModelStructure
(Outputs and Derivatives on the inputs and states they depend on; InitialUnknowns on
the inputs and parameters).  No generation date is written and the GUID is a hash of
the content (:func:`content_guid`), so identical builds give byte-identical files.

:func:`rewrite_model_description` turns pythonfmu's modelDescription.xml of a slave
into the same file (co-simulation only), keeping pythonfmu's GUID and model
identifier; it refuses a slave whose variables differ from the table.
"""
from __future__ import annotations

import hashlib
import uuid
import xml.etree.ElementTree as ET
from typing import Iterable, Mapping, Sequence

from .spec import ModelSpec
from .variables import Unit, Variable

__all__ = ["model_description", "rewrite_model_description", "content_guid", "number_text", "variable_attributes",
           "type_attributes", "unit_definitions", "structure_indices", "CO_SIMULATION_FLAGS",
           "MODEL_EXCHANGE_FLAGS", "INTERFACES", "native_flags"]

INTERFACES = ("ModelExchange", "CoSimulation")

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


def _variable(parent: ET.Element, v: Variable, index: Mapping[str, int]) -> None:
    node = ET.SubElement(parent, "ScalarVariable", variable_attributes(v))
    t = type_attributes(v)
    if v.derivative_of:
        t["derivative"] = str(index[v.derivative_of])
    ET.SubElement(node, v.type, t)


def structure_indices(variables: Sequence[Variable], v: Variable, index: Mapping[str, object],
                      initial: bool = False) -> list:
    """The ModelStructure dependencies of ``v`` as ``index`` numbers them, sorted: the
    inputs and continuous states among its ``depends_on`` (Outputs, Derivatives), or
    with ``initial`` the inputs and parameters (InitialUnknowns: the knowns at
    initialization)."""
    by_name = {w.name: w for w in variables}
    state_names = {w.derivative_of for w in variables if w.derivative_of}
    if initial:
        deps = [d for d in v.depends_on if by_name[d].causality in ("input", "parameter")]
    else:
        deps = [d for d in v.depends_on if by_name[d].causality == "input" or d in state_names]
    return sorted(index[d] for d in deps)


def _structure(root: ET.Element, variables: Sequence[Variable]) -> None:
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    state_names = {v.derivative_of for v in variables if v.derivative_of}
    ms = ET.SubElement(root, "ModelStructure")
    groups = (("Outputs", [v for v in variables if v.causality == "output"]),
              ("Derivatives", [v for v in variables if v.derivative_of]))
    for tag, members in groups:
        if not members:
            continue
        node = ET.SubElement(ms, tag)
        for v in members:
            deps = structure_indices(variables, v, index)
            ET.SubElement(node, "Unknown", {"index": str(index[v.name]), "dependencies": " ".join(map(str, deps)),
                                            "dependenciesKind": " ".join("dependent" for _ in deps)})
    inits = ET.SubElement(ms, "InitialUnknowns")
    for v in variables:  # ordered by index
        if v.initial in ("calculated", "approx") and (v.causality == "output" or v.derivative_of
                                                      or v.name in state_names):
            deps = structure_indices(variables, v, index, initial=True)
            ET.SubElement(inits, "Unknown", {"index": str(index[v.name]), "dependencies": " ".join(map(str, deps))})


def native_flags(spec: ModelSpec) -> tuple[dict[str, str], dict[str, str]]:
    """The <ModelExchange> and <CoSimulation> flags of a native FMU of ``spec`` (beyond the defaults)."""
    flag = {"providesDirectionalDerivative": "true" if spec.directional_derivatives else "false"}
    me = {**flag, "completedIntegratorStepNotNeeded": "false" if spec.completed_integrator_step else "true"}
    return me, flag


def model_description(spec: ModelSpec, model_identifier: str, *, interfaces: Iterable[str] = INTERFACES,
                      guid: str | None = None, guid_content: Sequence[bytes] = (), description: str | None = None,
                      version: str = "", generation_tool: str = "tubefold", generation_date: str | None = None,
                      model_exchange_flags: Mapping[str, str] | None = None,
                      co_simulation_flags: Mapping[str, str] | None = None, source_files: Sequence[str] = (),
                      log_categories: Mapping[str, str] | None = None,
                      variables: Sequence[Variable] | None = None) -> bytes:
    """modelDescription.xml (UTF-8 bytes) of an FMU of the model ``spec`` with
    ``interfaces`` (a subset of ``("ModelExchange", "CoSimulation")``), all with
    ``model_identifier``; ``variables``: instead of the spec's table.

    ``guid``: None -> :func:`content_guid` of this file (written with a placeholder GUID)
    and of ``guid_content`` (e.g. the sources of the binary).  ``*_flags`` override the
    capability attributes of :data:`MODEL_EXCHANGE_FLAGS` / :data:`CO_SIMULATION_FLAGS`.
    ``generation_date``: written only if given (an ISO 8601 time), so that the default
    output depends on the content alone.  Raises ValueError for an unknown interface.
    """
    variables = spec.variables if variables is None else tuple(variables)
    description = spec.description if description is None else description
    log_categories = spec.log_categories if log_categories is None else log_categories
    number_of_event_indicators = len(spec.event_indicators)
    kinds = list(interfaces)
    unknown = [k for k in kinds if k not in INTERFACES]
    if unknown or not kinds:
        raise ValueError(f"interfaces must be a non-empty subset of {INTERFACES}, got {kinds}")
    attrib = {"fmiVersion": "2.0", "modelName": model_identifier, "guid": guid or _GUID_PLACEHOLDER,
              "description": description, "author": "tubefold developers", "version": version, "license": "MIT",
              "generationTool": generation_tool, "generationDateAndTime": generation_date,
              "variableNamingConvention": "structured",
              "numberOfEventIndicators": str(number_of_event_indicators if "ModelExchange" in kinds else 0)}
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

    unit_definitions(root, spec.units)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in log_categories.items():
        ET.SubElement(cats, "Category", {"name": name, "description": text})
    ET.SubElement(root, "DefaultExperiment", dict(spec.default_experiment))
    mv = ET.SubElement(root, "ModelVariables")
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    for v in variables:
        _variable(mv, v, index)
    _structure(root, variables)

    ET.indent(root, space="  ")
    text = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
    if guid is None:
        text = text.replace(_GUID_PLACEHOLDER.encode(), content_guid(text, *guid_content).encode(), 1)
    return text


def rewrite_model_description(spec: ModelSpec, xml: bytes | str, generation_tool: str | None = None,
                              version: str | None = None, variables: Sequence[Variable] | None = None) -> bytes:
    """:func:`model_description` (co-simulation) for pythonfmu's modelDescription.xml
    ``xml`` of the model ``spec``'s slave, keeping its GUID, modelIdentifier, generation
    date and version (``generation_tool``, ``version``: override those; ``variables``:
    the slave's table, if not the spec's).

    Raises ValueError if pythonfmu's variables do not match the table (names, order,
    value references, types, causality): the slave and the table drifted apart.
    """
    src = ET.fromstring(xml.encode("utf-8") if isinstance(xml, str) else xml)
    cs_src = src.find("CoSimulation")
    if src.tag != "fmiModelDescription" or cs_src is None:
        raise ValueError("not an FMI 2.0 co-simulation modelDescription.xml")
    variables = spec.variables if variables is None else tuple(variables)
    _check_variables(list(src.find("ModelVariables")), variables)
    return model_description(
        spec, cs_src.get("modelIdentifier"), interfaces=("CoSimulation",), guid=src.get("guid"), variables=variables,
        description=src.get("description", ""), version=version or src.get("version", ""),
        generation_tool=generation_tool or src.get("generationTool", "pythonfmu"),
        generation_date=src.get("generationDateAndTime"),
        log_categories={c.get("name"): c.get("description", "") for c in src.findall("LogCategories/Category")})


def _check_variables(src_vars: list, variables: Sequence[Variable]) -> None:
    names = [sv.get("name") for sv in src_vars]
    expected = [v.name for v in variables]
    if names != expected:
        raise ValueError(f"slave variables {names} do not match the model's table {expected}")
    for spec, sv in zip(variables, src_vars):
        if (sv[0].tag, sv.get("causality"), sv.get("valueReference")) != (spec.type, spec.causality,
                                                                           str(spec.value_reference)):
            raise ValueError(f"variable {spec.name}: slave declares {sv[0].tag}/{sv.get('causality')}/vr "
                             f"{sv.get('valueReference')}, the model's table has {spec.type}/{spec.causality}"
                             f"/vr {spec.value_reference}")
