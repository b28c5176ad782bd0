"""The gas control volume model: TubeGas.fmu, tubefold.gas.ControlVolume as a native FMU.

Its folder holds the variable table (:mod:`.variables`), the generated ``config.h`` and
``model_variables.c``, the gas's equations in C (``gas.c``, ``gas.h``: tubefold.gas
line by line), the model behind the native layers (``model.c``) and the FMU's README.
``SPEC`` is what the builders read.
"""
from __future__ import annotations

from pathlib import Path

from ...spec import Enumeration, EventIndicator, ModelSpec
from .variables import REGIMES, SUPPLIES, SYMBOLS, THERMAL_MODELS, UNITS, VARIABLES

__all__ = ["SPEC", "DESCRIPTION"]

HERE = Path(__file__).resolve().parent

DESCRIPTION = (
    "Ideal gas in a control volume (the inflated tube), isothermal or adiabatic, fed by a prescribed mass flow "
    "or a regulated supply through an orifice (isentropic, subsonic or choked, check valve); inputs V and dV/dt, "
    "outputs the gauge and absolute pressure, T, m, the mass flow; model exchange (states m, U, W; event "
    "indicators at choking and at the check valve) and co-simulation (the library's second-order step)"
)

_ITEMS = {
    "isothermal": "the wall holds the gas at T0",
    "adiabatic": "no heat through the wall: dU/dt = mdot c_p T_s - p_abs dV/dt",
    "mass-flow": "a prescribed mass flow: the table t_table, mdot_table (n_table points)",
    "orifice": "a regulator at (p_s, T_s) upstream of an orifice of area A and discharge coefficient Cd",
    "prescribed": "the mass-flow supply",
    "choked": "orifice flow choked: p_abs <= p_c = r_c p_s",
    "subsonic": "orifice flow subsonic: p_c < p_abs < p_s",
    "shut": "the check valve is shut: p_abs >= p_s, no flow",
}


def _enumeration(name: str, codes: tuple[str, ...]) -> Enumeration:
    return Enumeration(name, tuple((code, _ITEMS[code]) for code in codes))


SPEC = ModelSpec(
    name="TubeGas",
    identifiers={"native": "TubeGas"},
    description=DESCRIPTION,
    variables=VARIABLES,
    units=UNITS,
    directory=HERE,
    c_files=("model_variables.c", "model.c", "gas.c"),
    headers=("config.h", "gas.h"),
    event_indicators=(
        EventIndicator("eventIndicator[1]", "p_abs - p_c: the orifice flow is choked where <= 0, subsonic where "
                                            "> 0 (1 for the mass-flow supply)"),
        EventIndicator("eventIndicator[2]", "p_s - p_abs: the check valve is open where > 0, shut where <= 0 "
                                            "(1 for the mass-flow supply)"),
    ),
    enumerations=(_enumeration("ThermalModel", THERMAL_MODELS), _enumeration("GasSupply", SUPPLIES),
                  _enumeration("GasRegime", REGIMES)),
    readme={"native": HERE / "README.md"},
    default_experiment={"startTime": "0.0", "stopTime": "3.0", "stepSize": "0.001"},
    readme_symbols=SYMBOLS,
    cosim_step=True,
)
