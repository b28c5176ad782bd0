"""TubeKinkTrivial: the kink joint's variables with trivial outputs (constants times phi),
behind the same FMI layers: the reference of the native step-cost benchmarks
(benchmarks/native_step_cost*.py), so that their ratios measure the model alone.  Not a
product: ``tubefold build-fmu`` builds it only when named.
"""
from __future__ import annotations

from pathlib import Path

from ...spec import ModelSpec
from ..TubeKink import SPEC as TUBEKINK

__all__ = ["SPEC"]

HERE = Path(__file__).resolve().parent

SPEC = ModelSpec(
    name="TubeKinkTrivial",
    identifiers={"native": "TubeKinkTrivial"},
    description="Trivial model with TubeKink's variables: outputs = constants x phi (benchmark reference)",
    variables=TUBEKINK.variables,
    units=TUBEKINK.units,
    directory=HERE,
    c_files=("model_variables.c", "model.c"),
    headers=("config.h",),
    event_indicators=TUBEKINK.event_indicators,
    enumerations=TUBEKINK.enumerations,
    product=False,
    directional_derivatives=False,
    completed_integrator_step=True,
)
