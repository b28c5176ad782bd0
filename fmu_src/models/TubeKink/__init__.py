"""The kink joint model (Fay & Steele's kink law of a pressurized tube): TubeKinkNative.fmu
and TubeKink.fmu.

Its folder holds the variable table (:mod:`.variables`), the generated ``config.h`` and
``model_variables.c``, the model behind the native layers (``model.c``), the law in C
(``kink_law.c``, ``kink_law.h``) and the table generator hook (:mod:`.tables`, which
writes ``kink_tables.c`` at build time).  ``SPEC`` is what the builders read.
"""
from __future__ import annotations

from pathlib import Path

from ...spec import Enumeration, EventIndicator, ModelSpec
from . import tables
from .variables import EVENT_INDICATORS, PARTITIONS, SYMBOLS, UNITS, VARIABLES

__all__ = ["SPEC", "DESCRIPTION"]

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE.parents[1]

DESCRIPTION = (
    "Kink joint law of a pressurized inextensional tube (Fay & Steele 2000): moment M, axial force Q and "
    "end displacement delta as functions of the kink angle phi; native C, tables compiled in; model exchange "
    "(event indicators at the law's break points) and co-simulation"
)

_PARTITION_TEXT = {
    "minimum-energy": "minimum potential energy: straight up to the crossover near phi = 1.205 rad, "
                      "wrinkled beyond (Fig. 8)",
    "straight": "straight partition, case (b) beyond phi = 1",
    "wrinkled": "wrinkled partition, case (c) beyond phi = 1",
}


def _event_indicators() -> tuple[EventIndicator, ...]:
    """model.c: for the k-th break point b_k of |phi|, z[2k] = phi - b_k and z[2k+1] = -phi - b_k."""
    out = []
    for i in range(EVENT_INDICATORS):
        k, sign = divmod(i, 2)
        expr = f"{'-' if sign else ''}phi - b{k + 1}"
        out.append(EventIndicator(
            f"eventIndicator[{i + 1}]",
            f"{expr}: b1 < b2 < ... are the selected partition's break points of |phi| (phi_reg; 1 for the "
            f"straight and minimum-energy partitions; the crossover angle for minimum-energy); "
            f"1 where the partition has fewer"))
    return tuple(out)


SPEC = ModelSpec(
    name="TubeKink",
    identifiers={"native": "TubeKinkNative", "python": "TubeKink"},
    description=DESCRIPTION,
    variables=VARIABLES,
    units=UNITS,
    directory=HERE,
    c_files=("model_variables.c", "model.c", "kink_law.c", tables.GENERATED),
    headers=("config.h", "kink_law.h"),
    generated=(tables.GENERATED,),
    generate=tables.generate,
    event_indicators=_event_indicators(),
    enumerations=(Enumeration("Partition", tuple((name, _PARTITION_TEXT[name]) for name in PARTITIONS)),),
    readme={"native": FMU_SRC / "native" / "README.md", "python": FMU_SRC / "README.md"},
    completed_integrator_step=True,
    readme_symbols=SYMBOLS,
)
