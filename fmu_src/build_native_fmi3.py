"""Build the FMI 3.0 TubeKinkNative.fmu: the FMI 3.0 layer (``native/fmi3.c``) over the same
model as the FMI 2.0 FMU (``tubefold build-fmu --native --fmi-version 3 [--out DIR]``).

``build_fmi3_fmu(out_dir)`` does what :func:`.build_native.build_native_fmu` does, in FMI
3.0 form: the same tables and model sources with ``fmi3.c`` in place of ``fmi2.c``,
compiled for ``x86_64-linux`` and (mingw-w64) ``x86_64-windows`` (FMI 3.0 platform
tuples), the modelDescription of :mod:`.model_description_fmi3`, an FMI 3.0
``sources/buildDescription.xml``; the instantiation token is a hash of the
modelDescription and every source file.  The default ``out_dir`` is ``dist/fmi3``: the
FMI 2.0 and 3.0 FMUs have the same file name, each in its version's folder.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Sequence

from . import build_native as fmi2
from .model_description import content_guid
from .model_description_fmi3 import EventIndicator, model_description
from .variables import EVENT_INDICATORS

__all__ = ["build_fmi3_fmu", "build_description", "event_indicators", "C_SOURCES", "PLATFORM", "WINDOWS_PLATFORM",
           "DEFAULT_OUT"]

#: The C files: the FMI 3.0 layer, then the FMI 2.0 FMU's model files.
C_SOURCES = ("fmi3.c",) + tuple(f for f in fmi2.C_SOURCES if f != "fmi2.c")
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


def build_description(model_identifier: str, source_files: Sequence[str]) -> bytes:
    """sources/buildDescription.xml of the FMI 3.0 FMU."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    bc = ET.SubElement(root, "BuildConfiguration", {
        "modelIdentifier": model_identifier,
        "description": "Compile the C99 files into a shared library named after the modelIdentifier; "
                       "link the C math library (-lm) where it is separate; the FMI 3.0 headers "
                       "(fmi3Functions.h, ...) come from the importing tool"})
    sfs = ET.SubElement(bc, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        ET.SubElement(sfs, "SourceFile", {"name": name})
    ET.SubElement(bc, "Library", {"name": "m", "external": "true",
                                  "description": "the C math library (libm): sin, cos, sqrt, pow, fmin, nextafter"})
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def build_fmi3_fmu(out_dir: str | Path = DEFAULT_OUT, *, tolerance: float = 1e-9, cc: str | None = None,
                   win64: bool | None = None) -> Path:
    """Build ``out_dir/TubeKinkNative.fmu`` (FMI 3.0) and return its path.

    ``cc``, ``win64``, the checks and the errors: as :func:`.build_native.build_native_fmu`
    (``win64``: the x86_64-windows DLL)."""
    import tubefold

    from .native.generate import write_tables

    fmi2.check_generated_sources()
    mingw = fmi2.mingw_compiler()
    if win64 and not mingw:
        raise RuntimeError(f"the x86_64-windows binary needs the mingw-w64 cross compiler {fmi2.MINGW} "
                           "(Debian: gcc-mingw-w64-x86-64)")
    if win64 is None and not mingw:
        print(f"build_fmi3_fmu: {fmi2.MINGW} not found: {fmi2.FMU_NAME} gets no x86_64-windows binary",
              file=sys.stderr)
    out_dir = Path(out_dir)
    tables = fmi2.build_tables(tolerance)
    with tempfile.TemporaryDirectory(prefix="tubekink_native3_") as tmp:
        stage = Path(tmp) / "fmu"
        sources = stage / "sources"
        sources.mkdir(parents=True)
        names = fmi2.HEADERS + C_SOURCES
        for name in names:
            if name != fmi2.GENERATED:
                shutil.copy2(fmi2.NATIVE / name, sources / name)
        tool = f"tubefold {tubefold.__version__} build-fmu --native --fmi-version 3 ({fmi2.compiler_version(cc)})"

        def describe(token: str | None) -> bytes:
            return model_description(fmi2.MODEL_IDENTIFIER, event_indicators=event_indicators(),
                                     instantiation_token=token, description=fmi2.DESCRIPTION,
                                     version=tubefold.__version__, generation_tool=tool)

        # the token names this build: the modelDescription and every source file
        write_tables(tables, sources / fmi2.GENERATED, fmi2.GUID_PLACEHOLDER)
        token = content_guid(describe(fmi2.GUID_PLACEHOLDER),
                             *(n.encode() + b"\0" + (sources / n).read_bytes() for n in names))
        write_tables(tables, sources / fmi2.GENERATED, token)
        (sources / "buildDescription.xml").write_bytes(build_description(fmi2.MODEL_IDENTIFIER, C_SOURCES))

        c_files = [sources / f for f in C_SOURCES]
        library = fmi2.MODEL_IDENTIFIER
        fmi2.compile_shared_library(c_files, stage / "binaries" / PLATFORM / (library + ".so"),
                                    include_dirs=[sources], cc=cc)
        if mingw and win64 is not False:
            fmi2.compile_shared_library(c_files, stage / "binaries" / WINDOWS_PLATFORM / (library + ".dll"),
                                        include_dirs=[sources], cc=mingw, flags=fmi2.WIN64_CFLAGS)
        (stage / "modelDescription.xml").write_bytes(describe(token))
        fmi2.write_documentation(stage)
        return fmi2.pack_validated(stage, out_dir)
