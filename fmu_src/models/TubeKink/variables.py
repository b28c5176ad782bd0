"""The variables of the kink joint model: the one table its FMUs are made from.

``VARIABLES`` (in value-reference order), ``PARTITIONS`` (the ``partition`` parameter's
integer codes) and ``UNITS`` are the source of both modelDescriptions of
TubeKinkNative.fmu and TubeKink.fmu, of the C variable table and ``config.h``
(:mod:`tubefold.fmu_src.native.generate`) and of the variable table of
``fmu_src/README.md`` (:func:`readme_table`; a test checks it).

The bounds of p, R0, L and phi_reg are chosen so that no output over- or underflows for
any combination inside them (M_w = p pi R0^3 / 2 stays below 2e21 N.m, the ramp slope
below 2e12 M_w).  The gauge pressure p is a continuous input: any finite value is
taken (p <= 0: the tube is slack, M = Q = dM_dphi = 0), above its max the FMU answers
fmi2Discard.  What depends on several parameters is checked at
fmi2ExitInitializationMode: L/R0 against the partition's least slenderness, phi_reg
against the end of the domain (``constraint``).  The input phi is declared on
[-pi/2, pi/2], the largest domain of any partition; a finite phi beyond the selected
partition's domain is accepted by fmi2SetReal and answered with fmi2Discard (README,
*Errors*).
"""
from __future__ import annotations

import math

from ...variables import Unit, Variable, by_name as _by_name, readme_table as _readme_table

__all__ = ["VARIABLES", "UNITS", "PARTITIONS", "EVENT_INDICATORS", "partition_code",
           "partition_name", "by_name", "readme_table", "HALF_PI", "PHI_REG_MAX", "SYMBOLS", "P_MAX"]

HALF_PI = math.pi / 2.0
#: Largest double below pi/2: phi_reg must lie below the end of the domain, which is at most pi/2.
PHI_REG_MAX = math.nextafter(HALF_PI, 0.0)
#: The largest gauge pressure [Pa] the FMUs take without fmi2Discard.
P_MAX = 1.0e12

#: Integer codes of the ``partition`` parameter (index = code), as tubefold names the partitions.
PARTITIONS: tuple[str, ...] = ("minimum-energy", "straight", "wrinkled")

#: Event indicators of the model-exchange interface (TubeKinkNative.fmu): for each of the
#: at most three break points b of |phi| where the law or its slope jumps (phi_reg, 1,
#: the crossover angle; fmu_src/native/README.md) one for +b and one for -b.
EVENT_INDICATORS = 6


def partition_code(name: str) -> int:
    """The integer code of partition ``name``; ValueError naming the known ones otherwise."""
    try:
        return PARTITIONS.index(name)
    except ValueError:
        raise ValueError(f"unknown partition {name!r}: expected one of {', '.join(PARTITIONS)}") from None


def partition_name(code: int) -> str:
    """The partition of integer ``code`` (0, 1, 2); ValueError otherwise."""
    if isinstance(code, bool) or not isinstance(code, int) or not 0 <= code < len(PARTITIONS):
        raise ValueError(f"partition code {code!r} is not one of 0 .. {len(PARTITIONS) - 1}")
    return PARTITIONS[code]


#: Units of the Real variables (UnitDefinitions).
UNITS: tuple[Unit, ...] = (
    Unit("1", ()),
    Unit("m", (("m", 1),), (("mm", 1000.0),)),
    Unit("rad", (("rad", 1),), (("deg", 180.0 / math.pi),)),
    Unit("N", (("kg", 1), ("m", 1), ("s", -2))),
    Unit("N.m", (("kg", 1), ("m", 2), ("s", -2))),
    Unit("N.m/rad", (("kg", 1), ("m", 2), ("s", -2), ("rad", -1))),
    Unit("Pa", (("kg", 1), ("m", -1), ("s", -2)), (("kPa", 1.0e-3),)),
    Unit("m3", (("m", 3),), (("l", 1000.0),)),
    Unit("m3/rad", (("m", 3), ("rad", -1)), (("l/rad", 1000.0),)),
)

_RAMP = ("for |phi| < phi_reg the law is regularized: M = M(phi_reg) phi / phi_reg "
         "(continuous and odd; the exact law jumps from 0 to 2 M_w at phi = 0)")


def _output(vr: int, name: str, unit: str, description: str, summary: str, depends_on: tuple[str, ...], *,
            quantity: str | None = None, display_unit: str | None = None, minimum: float | None = None) -> Variable:
    return Variable(name, vr, "output", "continuous", "Real", description, summary, unit=unit,
                    display_unit=display_unit, quantity=quantity, min=minimum, initial="calculated",
                    depends_on=depends_on)


def _parameter(vr: int, name: str, unit: str, start: float, bounds: tuple[float, float], description: str,
               summary: str, *, quantity: str | None = None, display_unit: str | None = None,
               constraint: str = "") -> Variable:
    return Variable(name, vr, "parameter", "fixed", "Real", description, summary, unit=unit,
                    display_unit=display_unit, quantity=quantity, start=start, min=bounds[0], max=bounds[1],
                    initial="exact", constraint=constraint)


#: The variables, in value-reference order (value reference = index).
VARIABLES: tuple[Variable, ...] = (
    Variable("phi", 0, "input", "continuous", "Real",
             "Kink angle: rotation of one half of the tube at the fold, signed (the joint's relative rotation "
             "is 2 phi); |phi| <= pi/2 for the minimum-energy and wrinkled partitions, smaller for the straight "
             "partition (the kink must fit in the tube); beyond the domain the FMU answers fmi2Discard",
             "kink angle: rotation of one half of the tube at the fold, signed; the joint's relative rotation "
             "is 2 phi",
             unit="rad", display_unit="deg", quantity="Angle", start=0.0, min=-HALF_PI, max=HALF_PI,
             constraint="see *Domain*"),
    _output(1, "M", "N.m", "Kink moment M = M_w M*, M_w = p pi R0^3 / 2 (0 where p <= 0); odd in phi, it acts "
            "to straighten the tube; " + _RAMP,
            "kink moment M = M_w M*, odd in phi, acts to straighten the tube",
            ("phi", "p", "R0", "partition", "phi_reg"), quantity="Torque"),
    _output(2, "Q", "N", "Axial force at the tube ends, Q = M / (d delta / d phi) (Eq. 50 as corrected); "
            "even in phi; 0 where p <= 0",
            "axial force at the tube ends, Q = M / (d delta/d phi), even in phi",
            ("phi", "p", "R0", "L", "partition", "phi_reg"), quantity="Force", minimum=0.0),
    _output(3, "delta", "m", "Axial displacement of one tube end, delta = R0 ((L/(2 R0))(1 - cos phi) + "
            "h(phi)) (Eq. 49), at most L/2; even in phi",
            "axial displacement of one tube end, even in phi",
            ("phi", "R0", "L", "partition"), quantity="Length", display_unit="mm", minimum=0.0),
    _output(4, "M_star", "1", "Moment factor M* = M / M_w (Eq. 2); 2 at phi = 0+; odd in phi",
            "moment factor M* = M / M_w (Eq. 2), odd", ("phi", "partition", "phi_reg")),
    _output(5, "Q_star", "1", "Force factor Q* = Q / (p pi R0^2); 1/2 at phi = 0+; even in phi",
            "force factor Q* = Q / (p pi R0^2), even", ("phi", "R0", "L", "partition", "phi_reg"), minimum=0.0),
    _output(6, "dM_dphi", "N.m/rad", "Tangent stiffness of the joint law, dM/dphi = M_w dM*/dphi; even in phi; "
            "M(phi_reg) / phi_reg on the regularization ramp; 0 where p <= 0",
            "tangent stiffness dM/dphi, even", ("phi", "p", "R0", "partition", "phi_reg")),
    Variable("p", 7, "input", "continuous", "Real",
             "Internal (gauge) pressure, an input: M, Q and dM_dphi scale with it; p <= 0: the tube is slack and "
             "M = Q = dM_dphi = 0; above 1e12 Pa the FMU answers fmi2Discard",
             "internal (gauge) pressure; p <= 0: slack, no moment", unit="Pa", display_unit="kPa",
             quantity="Pressure", start=6900.0, max=P_MAX),
    _parameter(8, "R0", "m", 0.03, (1.0e-9, 1.0e3), "Tube radius", "tube radius", quantity="Length",
               display_unit="mm"),
    _parameter(9, "L", "m", 1.38, (1.0e-9, 1.0e9),
               "Total tube length; the kink must fit in it (L/R0 >= about 4 phi_max, checked at "
               "fmi2ExitInitializationMode)",
               "total tube length", quantity="Length", display_unit="mm", constraint="see *Domain*"),
    Variable("partition", 10, "parameter", "fixed", "Integer",
             "Shape of the partition (fold) at the plane of symmetry: "
             + ", ".join(f"{code} {name}" for code, name in enumerate(PARTITIONS))
             + " (minimum potential energy: straight up to the crossover near phi = 1.205, wrinkled beyond)",
             ", ".join(f"{code} {name}" for code, name in enumerate(PARTITIONS)),
             start=0, min=0, max=len(PARTITIONS) - 1, initial="exact", declared_type="Partition"),
    _parameter(11, "phi_reg", "rad", 1.0e-3, (1.0e-12, PHI_REG_MAX),
               "Half-width of the regularization ramp at phi = 0, below the end of the domain (checked at "
               "fmi2ExitInitializationMode); " + _RAMP,
               "half-width of the regularization ramp at phi = 0", quantity="Angle", display_unit="deg",
               constraint="below the end of the domain"),
    _output(12, "V", "m3", "Gas volume of the kinked tube of length L, both halves, V = 2 R0^3 (pi L/(2 R0) + "
            "W(phi)), W = -(pi/2) int_0^|phi| M* (Eq. 51 integrated, the table's M*, no ramp); even in phi",
            "gas volume of the kinked tube of length L, both halves, even in phi",
            ("phi", "R0", "L", "partition"), quantity="Volume", display_unit="l", minimum=0.0),
    _output(13, "dV_dphi", "m3/rad", "Rate of the gas volume, dV/dphi = -pi R0^3 sign(phi) M*(|phi|) (Eq. 51, the "
            "table's M*, no ramp); odd in phi; above the ramp M = -(p/2) dV_dphi",
            "rate of the gas volume dV/dphi, odd in phi", ("phi", "R0", "partition"), display_unit="l/rad"),
)

def by_name(name: str) -> Variable:
    """The variable called ``name``; KeyError otherwise."""
    return _by_name(VARIABLES, name)


#: Numbers the README writes as names.
SYMBOLS = {HALF_PI: "pi/2", -HALF_PI: "-pi/2", PHI_REG_MAX: "pi/2 - 1 ulp"}


def readme_table() -> str:
    """The Markdown table of ``fmu_src/README.md`` (section *Variables*)."""
    return _readme_table(VARIABLES, SYMBOLS)
