"""TubeGasTrivial: TubeGas's variables, three continuous states and two event indicators
with trivial values (linear in the states and inputs), behind the same FMI layers and
with its own co-simulation step as TubeGas has: the reference of the gas FMU's step-cost
benchmark (benchmarks/gas_fmu_cost.py), so that its ratios measure the gas model alone.
Not a product: ``tubefold build-fmu`` builds it only when named.
"""
from __future__ import annotations

from pathlib import Path

from ...spec import ModelSpec
from ..TubeGas import SPEC as TUBEGAS

__all__ = ["SPEC"]

HERE = Path(__file__).resolve().parent

SPEC = ModelSpec(
    name="TubeGasTrivial",
    identifiers={"native": "TubeGasTrivial"},
    description="Trivial model with TubeGas's variables, states and indicators: values linear in the states and "
                "inputs (benchmark reference)",
    variables=TUBEGAS.variables,
    units=TUBEGAS.units,
    directory=HERE,
    c_files=("model_variables.c", "model.c"),
    headers=("config.h",),
    event_indicators=TUBEGAS.event_indicators,
    enumerations=TUBEGAS.enumerations,
    default_experiment=TUBEGAS.default_experiment,
    product=False,
    directional_derivatives=False,
    cosim_step=True,
)
