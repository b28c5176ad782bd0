"""Rewrite pythonfmu's modelDescription.xml for TubeKink into a unit-complete FMI 2.0 one.

pythonfmu 0.7.0 can declare neither units nor min/max, writes no InitialUnknowns and no
output dependencies, and its Real start values carry 16 significant digits.  The
rewrite keeps what identifies the build (guid, modelName, modelIdentifier, generation
date, log categories, value references, start values) and adds, from the tables below:
UnitDefinitions (base-unit exponents), a unit on every Real, descriptions, min/max where
they hold, a DefaultExperiment, ModelStructure/Outputs with their dependency on phi and
ModelStructure/InitialUnknowns with their dependencies on phi and the parameters, and
the co-simulation capability flags (needsExecutionTool="false").
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

__all__ = ["VARIABLES", "UNITS", "rewrite_model_description"]

#: Units: name -> (base-unit exponents, display units {name: factor}).
UNITS: dict[str, tuple[dict[str, int], dict[str, float]]] = {
    "1": ({}, {}),
    "m": ({"m": 1}, {"mm": 1000.0}),
    "rad": ({"rad": 1}, {"deg": 180.0 / math.pi}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, {}),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, {"kPa": 1.0e-3}),
}

_HALF_PI = math.pi / 2.0


@dataclass(frozen=True)
class Var:
    name: str
    type: str  # "Real" | "Integer"
    causality: str
    variability: str
    initial: str | None
    description: str
    unit: str | None = None
    quantity: str | None = None
    min: float | int | None = None
    max: float | int | None = None
    #: InitialUnknowns dependencies (names); outputs depend on phi in step mode.
    depends_on: tuple[str, ...] = field(default=())


_PHI_REG_TEXT = (
    "for |phi| < phi_reg the law is regularized: M = M(phi_reg) phi / phi_reg "
    "(continuous and odd; the exact law jumps from 0 to 2 M_w at phi = 0)"
)

#: The variables, in value-reference order (the slave registers them in this order).
VARIABLES: tuple[Var, ...] = (
    Var("phi", "Real", "input", "continuous", None,
        "Kink angle: rotation of one half of the tube at the fold, signed (the joint's relative "
        "rotation is 2 phi); |phi| <= pi/2 for the minimum-energy and wrinkled partitions, smaller "
        "for the straight partition (the kink must fit in the tube)",
        unit="rad", quantity="Angle", min=-_HALF_PI, max=_HALF_PI),
    Var("M", "Real", "output", "continuous", "calculated",
        "Kink moment M = M_w M*, M_w = p pi R0^3 / 2; odd in phi, it acts to straighten the tube; "
        + _PHI_REG_TEXT,
        unit="N.m", quantity="Torque", depends_on=("phi", "p", "R0", "partition", "phi_reg")),
    Var("Q", "Real", "output", "continuous", "calculated",
        "Axial force at the tube ends, Q = M / (d delta / d phi) (Eq. 50 as corrected); even in phi",
        unit="N", quantity="Force", min=0.0, depends_on=("phi", "p", "R0", "L", "partition", "phi_reg")),
    Var("delta", "Real", "output", "continuous", "calculated",
        "Axial displacement of one tube end, delta = R0 ((L/(2 R0))(1 - cos phi) + h(phi)) (Eq. 49); "
        "even in phi",
        unit="m", quantity="Length", min=0.0, depends_on=("phi", "R0", "L", "partition")),
    Var("M_star", "Real", "output", "continuous", "calculated",
        "Moment factor M* = M / M_w (Eq. 2); 2 at phi = 0+; odd in phi",
        unit="1", depends_on=("phi", "partition", "phi_reg")),
    Var("Q_star", "Real", "output", "continuous", "calculated",
        "Force factor Q* = Q / (p pi R0^2); 1/2 at phi = 0+; even in phi",
        unit="1", min=0.0, depends_on=("phi", "R0", "L", "partition", "phi_reg")),
    Var("dM_dphi", "Real", "output", "continuous", "calculated",
        "Tangent stiffness of the joint law, dM/dphi = M_w dM*/dphi; even in phi; "
        "M(phi_reg) / phi_reg on the regularization ramp",
        unit="N.m/rad", depends_on=("phi", "p", "R0", "partition", "phi_reg")),
    Var("p", "Real", "parameter", "fixed", "exact",
        "Internal (gauge) pressure, finite and > 0", unit="Pa", quantity="Pressure", min=0.0),
    Var("R0", "Real", "parameter", "fixed", "exact",
        "Tube radius, finite and > 0", unit="m", quantity="Length", min=0.0),
    Var("L", "Real", "parameter", "fixed", "exact",
        "Total tube length, finite and > 0; the kink must fit in it (L/R0 >= about 4 phi_max)",
        unit="m", quantity="Length", min=0.0),
    Var("partition", "Integer", "parameter", "fixed", "exact",
        "Shape of the partition (fold) at the plane of symmetry: 0 minimum potential energy "
        "(straight up to the crossover near phi = 1.205, wrinkled beyond), 1 straight, 2 wrinkled",
        min=0, max=2),
    Var("phi_reg", "Real", "parameter", "fixed", "exact",
        "Half-width of the regularization ramp at phi = 0, finite, > 0 and below the end of the "
        "domain; " + _PHI_REG_TEXT,
        unit="rad", quantity="Angle", min=0.0, max=_HALF_PI),
)

DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "1.0", "stepSize": "0.001"}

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


def _num(x: float | int) -> str:
    """Shortest text that reads back as the same number."""
    return str(int(x)) if isinstance(x, int) else repr(float(x))


def rewrite_model_description(xml: bytes | str, generation_tool: str | None = None,
                              version: str | None = None) -> bytes:
    """Return the rewritten modelDescription.xml (UTF-8 bytes) for pythonfmu's ``xml``
    (``generation_tool``, ``version``: override those attributes).

    Raises ValueError if pythonfmu's variables do not match :data:`VARIABLES`
    (names, order, types, causality), i.e. if the slave and this table drifted apart.
    """
    src = ET.fromstring(xml.encode("utf-8") if isinstance(xml, str) else xml)
    cs_src = src.find("CoSimulation")
    if src.tag != "fmiModelDescription" or cs_src is None:
        raise ValueError("not an FMI 2.0 co-simulation modelDescription.xml")
    src_vars = list(src.find("ModelVariables"))
    _check_variables(src_vars)

    attrib = {k: src.get(k) for k in ("fmiVersion", "modelName", "guid", "description", "author",
                                       "version", "copyright", "license")
              if src.get(k) is not None}
    if version:
        attrib["version"] = version
    attrib["generationTool"] = generation_tool or src.get("generationTool", "pythonfmu")
    attrib["generationDateAndTime"] = src.get("generationDateAndTime")
    attrib["variableNamingConvention"] = "structured"
    attrib["numberOfEventIndicators"] = "0"
    root = ET.Element("fmiModelDescription", {k: v for k, v in attrib.items() if v is not None})

    ET.SubElement(root, "CoSimulation", {"modelIdentifier": cs_src.get("modelIdentifier"),
                                         **CO_SIMULATION_FLAGS})

    units = ET.SubElement(root, "UnitDefinitions")
    for name, (base, display) in UNITS.items():
        u = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in base.items()})
        for dname, factor in display.items():
            ET.SubElement(u, "DisplayUnit", {"name": dname, "factor": repr(factor)})

    cats = src.find("LogCategories")
    if cats is not None:
        root.append(cats)
    ET.SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)

    mv = ET.SubElement(root, "ModelVariables")
    for spec, sv in zip(VARIABLES, src_vars):
        a = {"name": spec.name, "valueReference": sv.get("valueReference"), "description": spec.description,
             "causality": spec.causality, "variability": spec.variability}
        if spec.initial is not None:
            a["initial"] = spec.initial
        node = ET.SubElement(mv, "ScalarVariable", a)
        t = {}
        if spec.quantity:
            t["quantity"] = spec.quantity
        if spec.unit:
            t["unit"] = spec.unit
        if spec.min is not None:
            t["min"] = _num(spec.min)
        if spec.max is not None:
            t["max"] = _num(spec.max)
        start = sv[0].get("start")
        if spec.initial != "calculated" and start is not None:
            t["start"] = _num(int(start) if spec.type == "Integer" else float(start))
        ET.SubElement(node, spec.type, t)

    index = {v.name: i + 1 for i, v in enumerate(VARIABLES)}
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    inits = ET.SubElement(ms, "InitialUnknowns")
    inputs = [index[v.name] for v in VARIABLES if v.causality == "input"]
    for v in VARIABLES:
        if v.causality != "output":
            continue
        ET.SubElement(outs, "Unknown", {"index": str(index[v.name]),
                                        "dependencies": " ".join(map(str, inputs)),
                                        "dependenciesKind": " ".join("dependent" for _ in inputs)})
        deps = sorted(index[d] for d in v.depends_on)
        ET.SubElement(inits, "Unknown", {"index": str(index[v.name]),
                                         "dependencies": " ".join(map(str, deps))})

    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _check_variables(src_vars) -> None:
    names = [sv.get("name") for sv in src_vars]
    expected = [v.name for v in VARIABLES]
    if names != expected:
        raise ValueError(f"slave variables {names} do not match model_description.VARIABLES {expected}")
    for spec, sv in zip(VARIABLES, src_vars):
        if sv[0].tag != spec.type or sv.get("causality") != spec.causality:
            raise ValueError(f"variable {spec.name}: slave declares {sv[0].tag}/{sv.get('causality')}, "
                             f"model_description expects {spec.type}/{spec.causality}")
