"""SpringDamper: the family's small model with continuous states, for the tests of the
shared layers (states, derivatives, the co-simulation solver, state and time events)
through real masters.  Not a product: ``tubefold build-fmu`` builds it only when named.
"""
from __future__ import annotations

from pathlib import Path

from ...spec import EventIndicator, ModelSpec
from .variables import UNITS, VARIABLES

__all__ = ["SPEC"]

HERE = Path(__file__).resolve().parent

SPEC = ModelSpec(
    name="SpringDamper",
    identifiers={"native": "SpringDamper"},
    description="A mass on a linear spring and damper driven by a force, with a force step at t_step "
                "(test model of the FMU family: continuous states, state and time events)",
    variables=VARIABLES,
    units=UNITS,
    directory=HERE,
    c_files=("model_variables.c", "model.c"),
    headers=("config.h",),
    event_indicators=(EventIndicator("eventIndicator[1]", "x: the crossings of x = 0 (counted in crossings)"),),
    readme={"native": HERE / "README.md"},
    product=False,
)
