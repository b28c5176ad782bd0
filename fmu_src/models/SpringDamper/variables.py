"""The variables of SpringDamper: a mass on a linear spring and damper, driven by a force.

    m x'' + c x' + k x = F + F_step [t >= t_step]

Continuous states x and v = x' (outputs), their derivatives der(x), der(v) (locals), the
input F, the parameters m, k, c, the start values x0, v0 and a force step F_step at
t_step (a time event); the event indicator x counts the crossings of x = 0 in the
discrete output ``crossings``.
"""
from __future__ import annotations

from ...variables import Unit, Variable

__all__ = ["VARIABLES", "UNITS"]

UNITS: tuple[Unit, ...] = (
    Unit("m", (("m", 1),)),
    Unit("m/s", (("m", 1), ("s", -1))),
    Unit("m/s2", (("m", 1), ("s", -2))),
    Unit("N", (("kg", 1), ("m", 1), ("s", -2))),
    Unit("kg", (("kg", 1),)),
    Unit("N/m", (("kg", 1), ("s", -2))),
    Unit("N.s/m", (("kg", 1), ("s", -1))),
    Unit("s", (("s", 1),)),
)

_DYNAMICS = ("F", "x", "v", "m", "k", "c", "F_step", "t_step")


def _parameter(vr: int, name: str, unit: str, start: float, bounds: tuple[float, float], text: str) -> Variable:
    return Variable(name, vr, "parameter", "fixed", "Real", text, text, unit=unit, start=start, min=bounds[0],
                    max=bounds[1], initial="exact")


VARIABLES: tuple[Variable, ...] = (
    Variable("F", 0, "input", "continuous", "Real", "External force on the mass", "external force", unit="N",
             start=0.0),
    Variable("x", 1, "output", "continuous", "Real", "Position of the mass (a continuous state)", "position",
             unit="m", initial="calculated", depends_on=("x", "x0"), nominal=1.0),
    Variable("v", 2, "output", "continuous", "Real", "Velocity of the mass (a continuous state)", "velocity",
             unit="m/s", initial="calculated", depends_on=("v", "v0"), nominal=1.0),
    Variable("der(x)", 3, "local", "continuous", "Real", "Time derivative of x: v", "dx/dt", unit="m/s",
             initial="calculated", depends_on=("v", "v0"), derivative_of="x"),
    Variable("der(v)", 4, "local", "continuous", "Real",
             "Time derivative of v: (F + F_step [t >= t_step] - k x - c v) / m", "dv/dt", unit="m/s2",
             initial="calculated", depends_on=("F", "x", "v", "x0", "v0", "m", "k", "c", "F_step", "t_step"),
             derivative_of="v"),
    Variable("crossings", 5, "output", "discrete", "Integer", "Number of crossings of x = 0 since the start",
             "crossings of x = 0", initial="calculated", depends_on=("x0",)),
    _parameter(6, "m", "kg", 1.0, (1e-6, 1e6), "Mass"),
    _parameter(7, "k", "N/m", 100.0, (0.0, 1e9), "Spring stiffness"),
    _parameter(8, "c", "N.s/m", 0.5, (0.0, 1e9), "Damping coefficient"),
    _parameter(9, "x0", "m", 0.1, (-1e3, 1e3), "Position at the start"),
    _parameter(10, "v0", "m/s", 0.0, (-1e3, 1e3), "Velocity at the start"),
    _parameter(11, "F_step", "N", 0.0, (-1e9, 1e9), "Force added from t_step on"),
    _parameter(12, "t_step", "s", 0.5, (-1e9, 1e9),
               "Time of the force step (a time event; at or before the start: on from the start)"),
)
