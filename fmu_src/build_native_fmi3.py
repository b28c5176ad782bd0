"""What the FMI 3.0 TubeKinkNative.fmu differs in from the FMI 2.0 one, for
:func:`.build_native.build_native_fmu` with ``fmi_version=3`` (``tubefold build-fmu
--native --fmi-version 3 [--out DIR]``): the FMI 3.0 layer ``native/fmi3.c`` in place of
``fmi2.c`` over the same model files, the FMI 3.0 platform folders (``x86_64-linux``,
``x86_64-windows``), the modelDescription of :mod:`.model_description_fmi3` with the
model's event indicators as variables, and the default output folder ``dist/fmi3``
(the FMI 2.0 and 3.0 FMUs have the same file name, each in its version's folder).
"""
from __future__ import annotations

from pathlib import Path

from . import build_native
from .model_description_fmi3 import EventIndicator, model_description
from .variables import EVENT_INDICATORS

__all__ = ["model_description_xml", "event_indicators", "C_SOURCES", "PLATFORM", "WINDOWS_PLATFORM", "DEFAULT_OUT"]

#: The C files: the FMI 3.0 layer, then the model's (build_native.C_SOURCES but fmi2.c).
C_SOURCES = ("fmi3.c",) + tuple(f for f in build_native.C_SOURCES if f != "fmi2.c")
PLATFORM = "x86_64-linux"
WINDOWS_PLATFORM = "x86_64-windows"
DEFAULT_OUT = Path("dist") / "fmi3"


def event_indicators() -> list[EventIndicator]:
    """The model's event indicators as FMI 3.0 variables (``model.c``: for the k-th break
    point b_k of |phi|, z[2k] = phi - b_k and z[2k+1] = -phi - b_k)."""
    out = []
    for i in range(EVENT_INDICATORS):
        k, sign = divmod(i, 2)
        expr = f"{'-' if sign else ''}phi - b{k + 1}"
        out.append(EventIndicator(
            f"eventIndicator[{i + 1}]",
            f"{expr}: b1 < b2 < ... are the selected partition's break points of |phi| (phi_reg; 1 for the "
            f"straight and minimum-energy partitions; the crossover angle for minimum-energy); "
            f"1 where the partition has fewer"))
    return out


def model_description_xml(token: str, *, version: str, generation_tool: str) -> bytes:
    """modelDescription.xml of the FMI 3.0 TubeKinkNative.fmu with instantiation token ``token``."""
    return model_description(build_native.MODEL_IDENTIFIER, event_indicators=event_indicators(),
                             instantiation_token=token, description=build_native.DESCRIPTION, version=version,
                             generation_tool=generation_tool)
