"""The variables of the gas control volume model: the one table TubeGas.fmu is made from.

``VARIABLES`` (in value-reference order), ``THERMAL_MODELS``, ``SUPPLIES`` and
``REGIMES`` (the codes of the Integer parameters and of the output ``regime``),
``TABLE_POINTS`` (the fixed number of points of the mass-flow table) and ``UNITS`` are
the source of both modelDescriptions, of the C variable table and ``config.h``
(:mod:`tubefold.fmu_src.native.generate`) and of the variable table of the FMU's
README (:func:`readme_table`; a test checks it).

The model is tubefold.gas.ControlVolume (docs/theory.md §12): an ideal gas of mass m
and internal energy U in the volume V (an input), fed by a prescribed mass flow or a
regulated orifice.  The continuous states are (m, U, W): U rather than T because the
T form divides by m (docs/theory.md §12, and the FMU's README), W = int p_abs dV the
work of the gas on the volume (the energy book; not algebraic when isothermal).

The bounds keep every value finite for any parameters inside them; what depends on
several parameters (gamma > 1, a start pressure or a start mass, the table's times
increasing) is checked at fmi2ExitInitializationMode (``constraint``).
"""
from __future__ import annotations

from ...variables import Unit, Variable, by_name as _by_name, readme_table as _readme_table

__all__ = ["VARIABLES", "UNITS", "THERMAL_MODELS", "SUPPLIES", "REGIMES", "TABLE_POINTS", "STATES",
           "table_names", "by_name", "readme_table", "SYMBOLS", "GAMMA_MAX"]

#: Codes of the ``thermal`` parameter (index = code), as tubefold.gas names the models.
THERMAL_MODELS: tuple[str, ...] = ("isothermal", "adiabatic")
#: Codes of the ``supply`` parameter: tubefold.gas.MassFlowSupply, OrificeSupply.
SUPPLIES: tuple[str, ...] = ("mass-flow", "orifice")
#: Codes of the output ``regime``: the supply's flow now.
REGIMES: tuple[str, ...] = ("prescribed", "choked", "subsonic", "shut")
#: The mass-flow table's points: n_table of them are used (a constant is one point).
TABLE_POINTS = 16
#: The continuous states, in the order of fmi2GetContinuousStates.
STATES: tuple[str, ...] = ("m", "U", "W")
#: The largest ratio of specific heats of an ideal gas (tubefold.gas.MAX_GAMMA).
GAMMA_MAX = 5.0 / 3.0

UNITS: tuple[Unit, ...] = (
    Unit("1", ()),
    Unit("m3", (("m", 3),), (("L", 1000.0),)),
    Unit("m3/s", (("m", 3), ("s", -1)), (("L/s", 1000.0),)),
    Unit("Pa", (("kg", 1), ("m", -1), ("s", -2)), (("kPa", 1.0e-3),)),
    Unit("K", (("K", 1),)),
    Unit("kg", (("kg", 1),), (("g", 1000.0),)),
    Unit("kg/s", (("kg", 1), ("s", -1)), (("g/s", 1000.0),)),
    Unit("J", (("kg", 1), ("m", 2), ("s", -2))),
    Unit("W", (("kg", 1), ("m", 2), ("s", -3))),
    Unit("J/(kg.K)", (("m", 2), ("s", -2), ("K", -1))),
    Unit("m2", (("m", 2),), (("mm2", 1.0e6),)),
    Unit("s", (("s", 1),)),
)


def table_names(kind: str) -> list[str]:
    """The names of the table's time (``kind`` "t") or mass-flow ("mdot") parameters."""
    return [f"{kind}_table[{i}]" for i in range(1, TABLE_POINTS + 1)]


_THERMAL_PARAMETERS = ("thermal", "R", "gamma", "T0", "T_s")
_START = ("V", "p_start", "m_start", "R", "gamma", "T0")
_SUPPLY = ("supply", "R", "gamma", "T_s", "p_s", "A", "Cd", "n_table", *table_names("t"), *table_names("mdot"))



def _deps(*groups: tuple[str, ...]) -> tuple[str, ...]:
    """The names of ``groups`` in order, each once."""
    out: list[str] = []
    for g in groups:
        out += [n for n in g if n not in out]
    return tuple(out)


_GAS_STATE = _deps(("m", "U", "V", "thermal", "R", "gamma", "T0"), _START)


def _output(vr: int, name: str, unit: str, description: str, summary: str, depends_on: tuple[str, ...], *,
            quantity: str | None = None, display_unit: str | None = None, minimum: float | None = None,
            nominal: float | None = None) -> Variable:
    return Variable(name, vr, "output", "continuous", "Real", description, summary, unit=unit,
                    display_unit=display_unit, quantity=quantity, min=minimum, initial="calculated",
                    depends_on=depends_on, nominal=nominal)


def _parameter(vr: int, name: str, unit: str, start: float, bounds: tuple[float, float], description: str,
               summary: str, *, quantity: str | None = None, display_unit: str | None = None,
               constraint: str = "") -> Variable:
    return Variable(name, vr, "parameter", "fixed", "Real", description, summary, unit=unit,
                    display_unit=display_unit, quantity=quantity, start=start, min=bounds[0], max=bounds[1],
                    initial="exact", constraint=constraint)


def _integer(vr: int, name: str, codes: tuple[str, ...], start: int, description: str, declared: str) -> Variable:
    listing = ", ".join(f"{code} {n}" for code, n in enumerate(codes))
    return Variable(name, vr, "parameter", "fixed", "Integer", f"{description}: {listing}", listing, start=start,
                    min=0, max=len(codes) - 1, initial="exact", declared_type=declared)


_V_CS = ("in co-simulation the value set before fmi2DoStep is the volume at the step's end, and the gas takes "
         "the volume linear in time from the one of the last communication point")

#: The variables, in value-reference order (value reference = index).
VARIABLES: tuple[Variable, ...] = (
    Variable("V", 0, "input", "continuous", "Real",
             "Gas volume of the tube, > 0 (else fmi2Discard); " + _V_CS,
             "gas volume (co-simulation: at the step's end)", unit="m3", display_unit="L", quantity="Volume",
             start=0.0039, constraint="> 0, else fmi2Discard"),
    Variable("dV_dt", 1, "input", "continuous", "Real",
             "Rate of the gas volume (model exchange: the adiabatic energy balance and the work take it; "
             "co-simulation: not used, the step's rate is the change of V over the step)",
             "volume rate (model exchange)", unit="m3/s", display_unit="L/s", start=0.0),
    _output(2, "p", "Pa", "Gauge pressure p_abs - p_ambient, what the kink law takes (<= 0: the tube is slack)",
            "gauge pressure p_abs - p_ambient", _deps(_GAS_STATE, ("p_ambient",)), quantity="Pressure",
            display_unit="kPa"),
    _output(3, "p_abs", "Pa", "Absolute pressure of the gas: m R T0 / V (isothermal), (gamma - 1) U / V "
            "(adiabatic)", "absolute pressure", _GAS_STATE, quantity="Pressure", display_unit="kPa", minimum=0.0),
    _output(4, "T", "K", "Temperature of the gas: T0 (isothermal), U / (m c_v) (adiabatic)", "temperature",
            _GAS_STATE, quantity="ThermodynamicTemperature", minimum=0.0),
    _output(5, "m", "kg", "Mass of the gas (a continuous state)", "gas mass (state)", _deps(("m",), _START),
            quantity="Mass", display_unit="g", minimum=0.0),
    _output(6, "mdot", "kg/s", "Mass flow of the supply into the volume: the table at the current time (mass "
            "flow), or the isentropic orifice flow at p_abs, subsonic or choked, 0 where p_abs >= p_s (orifice)",
            "supply mass flow", _deps(_GAS_STATE, _SUPPLY), quantity="MassFlowRate", display_unit="g/s",
            minimum=0.0),
    _output(7, "U", "J", "Internal energy of the gas m c_v T (a continuous state; isothermal: m c_v T0)",
            "internal energy (state)", _deps(("U",), _START), quantity="Energy", minimum=0.0),
    _output(8, "W", "J", "Work of the gas on the volume, int p_abs dV since the start (a continuous state)",
            "work int p_abs dV (state)", ("W",), quantity="Energy"),
    Variable("regime", 9, "output", "discrete", "Integer",
             "The supply's flow: " + ", ".join(f"{c} {n}" for c, n in enumerate(REGIMES))
             + " (model exchange: changed at events, the event indicators' changes of side)",
             ", ".join(f"{c} {n}" for c, n in enumerate(REGIMES)), initial="calculated",
             depends_on=_deps(("m", "U", "V"), _GAS_STATE, _SUPPLY), declared_type="GasRegime"),
    Variable("der(m)", 10, "local", "continuous", "Real", "Time derivative of m: mdot", "dm/dt = mdot",
             unit="kg/s", initial="calculated", depends_on=_deps(_GAS_STATE, _SUPPLY), derivative_of="m"),
    Variable("der(U)", 11, "local", "continuous", "Real",
             "Time derivative of U: mdot c_p T_s - p_abs dV_dt (adiabatic), mdot c_v T0 (isothermal)",
             "dU/dt", unit="W", initial="calculated", depends_on=_deps(_GAS_STATE, ("dV_dt",), _SUPPLY),
             derivative_of="U"),
    Variable("der(W)", 12, "local", "continuous", "Real", "Time derivative of W: p_abs dV_dt", "dW/dt = p_abs dV/dt",
             unit="W", initial="calculated", depends_on=_deps(_GAS_STATE, ("dV_dt",)), derivative_of="W"),
    _integer(13, "thermal", THERMAL_MODELS, 0, "Thermal model (isothermal: the wall holds T = T0; adiabatic: no "
             "heat through the wall)", "ThermalModel"),
    _integer(14, "supply", SUPPLIES, 1, "Gas supply (mass flow: the table; orifice: p_s, T_s, A, Cd)", "GasSupply"),
    _parameter(15, "R", "J/(kg.K)", 296.8, (1.0e-3, 1.0e6), "Specific gas constant (nitrogen: 296.8, air: 287.05)",
               "specific gas constant"),
    _parameter(16, "gamma", "1", 1.4, (1.0, GAMMA_MAX), "Ratio of specific heats c_p / c_v, in (1, 5/3] (1 is "
               "refused at fmi2ExitInitializationMode)", "ratio of specific heats", constraint="> 1"),
    _parameter(17, "T0", "K", 293.15, (1.0e-3, 1.0e5), "Temperature of the gas at the start (and always, "
               "isothermal)", "start temperature", quantity="ThermodynamicTemperature"),
    _parameter(18, "p_ambient", "Pa", 0.0, (0.0, 1.0e9), "Ambient pressure outside the tube (0 in space, 101325 "
               "on the ground): p = p_abs - p_ambient", "ambient pressure", quantity="Pressure",
               display_unit="kPa"),
    _parameter(19, "p_start", "Pa", 1.0, (0.0, 1.0e9), "Absolute pressure of the residual gas at the start "
               "volume and T0 (used where m_start = 0; then > 0)", "residual gas's start pressure",
               quantity="Pressure", display_unit="kPa", constraint="> 0 where m_start = 0"),
    _parameter(20, "m_start", "kg", 0.0, (0.0, 1.0e6), "Mass of the residual gas at the start; 0: from p_start",
               "residual gas's start mass (0: from p_start)", quantity="Mass", display_unit="g"),
    _parameter(21, "T_s", "K", 293.15, (1.0e-3, 1.0e5), "Stagnation temperature of the supply: the gas enters "
               "with the enthalpy c_p T_s", "supply temperature", quantity="ThermodynamicTemperature"),
    _parameter(22, "p_s", "Pa", 6900.0, (1.0e-6, 1.0e9), "Absolute pressure the orifice supply's regulator holds "
               "upstream", "orifice supply pressure (absolute)", quantity="Pressure", display_unit="kPa"),
    _parameter(23, "A", "m2", 2.0e-5, (1.0e-12, 1.0e2), "Throat area of the orifice supply", "orifice area",
               quantity="Area", display_unit="mm2"),
    _parameter(24, "Cd", "1", 0.8, (1.0e-6, 1.0), "Discharge coefficient of the orifice supply",
               "discharge coefficient"),
    Variable("n_table", 25, "parameter", "fixed", "Integer",
             f"Number of points of the mass-flow table used, 1 .. {TABLE_POINTS} (1: the constant mdot_table[1])",
             "points of the mass-flow table used", start=1, min=1, max=TABLE_POINTS, initial="exact"),
    *(_parameter(26 + i, name, "s", float(i), (-1.0e9, 1.0e9),
                 f"Time of point {i + 1} of the mass-flow table; the first n_table increase strictly",
                 f"time of table point {i + 1}", constraint="increasing")
      for i, name in enumerate(table_names("t"))),
    *(_parameter(26 + TABLE_POINTS + i, name, "kg/s", 2.0e-3, (0.0, 1.0e6),
                 f"Mass flow at point {i + 1} of the mass-flow table (linear between points, held before the "
                 "first and after the last)", f"mass flow of table point {i + 1}", quantity="MassFlowRate",
                 display_unit="g/s")
      for i, name in enumerate(table_names("mdot"))),
)


def by_name(name: str) -> Variable:
    """The variable called ``name``; KeyError otherwise."""
    return _by_name(VARIABLES, name)


#: Numbers the README writes as names.
SYMBOLS = {GAMMA_MAX: "5/3"}


def readme_table() -> str:
    """The Markdown table of the FMU's README (section *Variables*)."""
    return _readme_table(VARIABLES, SYMBOLS)
