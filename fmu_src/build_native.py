"""Build TubeKinkNative.fmu: the kink joint law as a native FMI 2.0 FMU (model exchange
and co-simulation in one binary, linux64 and win64).

``build_native_fmu(out_dir)`` (behind ``tubefold build-fmu --native [--out DIR]``):

1. builds the kink table of each partition with ``tubefold.kink.table.KinkTable`` (the
   settings of :mod:`.python.build`: tolerance 1e-9, the straight table up to
   ``straight_domain_end(STRAIGHT_TABLE_SLENDERNESS)``);
2. checks that ``config.h`` and ``model_variables.c`` are the generator's rendering of
   :mod:`.variables`, and generates ``kink_tables.c`` from the tables
   (:mod:`.native.generate`) next to the hand-written C of ``fmu_src/native/``;
3. compiles them with the machine's C compiler (CFLAGS, ``-lm``) against the FMI 2.0
   headers fmpy ships (not copied into the FMU: an importing tool brings its own) into
   ``binaries/linux64/TubeKinkNative.so``, and with mingw-w64
   (``x86_64-w64-mingw32-gcc``, where installed) into ``binaries/win64/TubeKinkNative.dll``;
4. writes modelDescription.xml (:func:`.model_description.model_description`: both
   interfaces, 6 event indicators, directional derivatives, the list of source files;
   the GUID a hash of the content), ``sources/buildDescription.xml``, packs the FMU and
   validates it with fmpy.

It needs no Python at run time; ``sources/`` compiles on any platform (README).
"""
from __future__ import annotations

import argparse
import html
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Sequence

from .python.build import PARTITIONS, STRAIGHT_TABLE_SLENDERNESS
from .model_description import LOG_CATEGORIES, content_guid, model_description
from .variables import EVENT_INDICATORS

__all__ = ["build_native_fmu", "build_tables", "compile_shared_library", "native_model_description",
           "build_description", "pack_fmu", "validate", "fmi_include_dir", "mingw_compiler",
           "FMU_NAME", "MODEL_IDENTIFIER", "C_SOURCES", "HEADERS", "CFLAGS", "WIN64_CFLAGS", "MINGW"]

HERE = Path(__file__).resolve().parent
NATIVE = HERE / "native"
MODEL_IDENTIFIER = "TubeKinkNative"
FMU_NAME = MODEL_IDENTIFIER + ".fmu"
HEADERS = ("config.h", "model.h", "repr.h", "kink_law.h", "fmi_common.h")
#: The C files, in compile order: the FMI 2.0 layer and what it shares with the FMI 3.0 one, the model,
#: the law, the generated tables.
C_SOURCES = ("fmi2.c", "fmi_common.c", "model.c", "kink_law.c", "repr.c", "model_variables.c", "kink_tables.c")
GENERATED = "kink_tables.c"
CFLAGS = ("-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", "-fPIC", "-shared", "-fvisibility=hidden")
#: mingw-w64: no -fPIC (PE), libgcc linked in (the DLL needs no MinGW runtime DLL), symbols
#: stripped (136 kB instead of 409 kB).
WIN64_CFLAGS = ("-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", "-shared", "-static-libgcc",
                "-s")
MINGW = "x86_64-w64-mingw32-gcc"
README = NATIVE / "README.md"
DESCRIPTION = (
    "Kink joint law of a pressurized inextensional tube (Fay & Steele 2000): moment M, axial force Q and "
    "end displacement delta as functions of the kink angle phi; native C, tables compiled in; model exchange "
    "(event indicators at the law's break points) and co-simulation"
)
_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


def build_tables(tolerance: float = 1e-9) -> dict:
    """The three verified tables, as fmu_src.python.build makes them (partition name -> KinkTable)."""
    from tubefold.kink.geometry import straight_domain_end
    from tubefold.kink.table import KinkTable

    tables = {}
    for name in PARTITIONS:
        phi_max = straight_domain_end(STRAIGHT_TABLE_SLENDERNESS) if name == "straight" else None
        tables[name] = KinkTable.build(name, tolerance=tolerance, phi_max=phi_max)
    return tables


def mingw_compiler() -> str | None:
    """The mingw-w64 cross compiler's path, or None if it is not installed."""
    return shutil.which(os.environ.get("MINGW_CC") or MINGW)


def build_native_fmu(out_dir: str | Path | None = None, *, tolerance: float = 1e-9, cc: str | None = None,
                     win64: bool | None = None, fmi_version: int = 2) -> Path:
    """Build ``out_dir/TubeKinkNative.fmu`` and return its path.

    ``cc``: the C compiler for linux64 (default: $CC, else gcc).  ``win64``: True needs
    the win64 DLL (RuntimeError without mingw-w64), False leaves it out, None (default)
    adds it where mingw-w64 is installed and says on stderr when it is not.
    ``fmi_version``: 2, or 3 for the FMI 3.0 FMU (:mod:`.build_native_fmi3`: the FMI 3.0
    layer over the same model, binaries in x86_64-linux and x86_64-windows);
    ``out_dir`` defaults to dist (FMI 2.0) or dist/fmi3 (FMI 3.0).  Raises
    RuntimeError if a compiler fails or warns, if config.h / model_variables.c are not
    the rendering of fmu_src/variables.py, or if ``fmpy validate`` (or the
    buildDescription.xml schema) reports a problem; ValueError for another fmi_version."""
    import tubefold

    from . import build_native_fmi3 as fmi3

    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    v3 = fmi_version == 3
    c_sources = fmi3.C_SOURCES if v3 else C_SOURCES
    platforms = (fmi3.PLATFORM, fmi3.WINDOWS_PLATFORM) if v3 else (_platform(), "win64")
    if out_dir is None:
        out_dir = fmi3.DEFAULT_OUT if v3 else "dist"

    from .native.generate import config_header, variables_source, write_tables

    for name, text in (("config.h", config_header()), ("model_variables.c", variables_source())):
        if (NATIVE / name).read_text(encoding="utf-8") != text:
            raise RuntimeError(f"fmu_src/native/{name} is not the rendering of fmu_src/variables.py: "
                               "run python -m fmu_src.native.generate --config")
    mingw = mingw_compiler()
    if win64 and not mingw:
        raise RuntimeError(f"the win64 binary needs the mingw-w64 cross compiler {MINGW} (Debian: gcc-mingw-w64-x86-64)")
    if win64 is None and not mingw:
        print(f"build_native_fmu: {MINGW} not found: {FMU_NAME} gets no win64 binary", file=sys.stderr)
    out_dir = Path(out_dir)
    tables = build_tables(tolerance)
    with tempfile.TemporaryDirectory(prefix="tubekink_native_") as tmp:
        stage = Path(tmp) / "fmu"
        sources = stage / "sources"
        sources.mkdir(parents=True)
        for name in HEADERS + c_sources:
            if name != GENERATED:
                shutil.copy2(NATIVE / name, sources / name)
        tool = (f"tubefold {tubefold.__version__} build-fmu --native{' --fmi-version 3' if v3 else ''} "
                f"({_compiler_version(cc)})")

        def describe(guid: str) -> bytes:
            if v3:
                return fmi3.model_description_xml(guid, version=tubefold.__version__, generation_tool=tool)
            return native_model_description(MODEL_IDENTIFIER, guid, version=tubefold.__version__,
                                            generation_tool=tool, source_files=C_SOURCES)

        # the GUID names this build: the modelDescription and every source file
        write_tables(tables, sources / GENERATED, _PLACEHOLDER)
        guid = content_guid(describe(_PLACEHOLDER), *(n.encode() + b"\0" + (sources / n).read_bytes()
                                                      for n in HEADERS + c_sources))
        write_tables(tables, sources / GENERATED, guid)
        (sources / "buildDescription.xml").write_bytes(build_description(MODEL_IDENTIFIER, c_sources,
                                                                         fmi_version=fmi_version))

        c_files = [sources / f for f in c_sources]
        compile_shared_library(c_files, stage / "binaries" / platforms[0] / (MODEL_IDENTIFIER + _shared_library_suffix()),
                               include_dirs=[sources], cc=cc)
        if mingw and win64 is not False:
            compile_shared_library(c_files, stage / "binaries" / platforms[1] / (MODEL_IDENTIFIER + ".dll"),
                                   include_dirs=[sources], cc=mingw, flags=WIN64_CFLAGS)
        (stage / "modelDescription.xml").write_bytes(describe(guid))
        if README.is_file():
            text = README.read_text(encoding="utf-8")
            doc = stage / "documentation"
            doc.mkdir()
            (doc / "README.md").write_text(text, encoding="utf-8")
            (doc / "index.html").write_text(
                "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>TubeKinkNative</title></head>"
                f"<body><pre>{html.escape(text)}</pre></body></html>\n", encoding="utf-8")

        out_dir.mkdir(parents=True, exist_ok=True)
        target = out_dir / FMU_NAME
        partial = out_dir / (FMU_NAME + ".part")
        pack_fmu(stage, partial)
        problems = validate(partial)
        if problems:
            partial.unlink()
            raise RuntimeError(f"fmpy reports problems in {FMU_NAME}:\n" + "\n".join(problems))
        os.replace(partial, target)
    return target


# ------------------------------------------------------------------------------ parts

def fmi_include_dir() -> Path:
    """fmpy's copy of the FMI 2.0 headers (fmi2Functions.h, ...)."""
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover
        raise RuntimeError(f"building the native FMU needs fmpy (its FMI headers): {exc}") from None
    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():  # pragma: no cover
        raise RuntimeError(f"fmi2Functions.h not found in {path}")
    return path


def compile_shared_library(sources: Sequence[Path], output: Path, *, include_dirs: Sequence[Path] = (),
                           cc: str | None = None, extra_flags: Sequence[str] = (),
                           flags: Sequence[str] = CFLAGS) -> Path:
    """Compile ``sources`` into the shared library ``output`` with ``flags`` (CFLAGS) and
    -lm, against fmpy's FMI headers.  Raises RuntimeError if the compiler fails or prints
    anything (a warning is a failure even without -Werror)."""
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    cc = cc or os.environ.get("CC") or "gcc"
    cmd = [cc, *flags, *extra_flags, *(f"-I{d}" for d in [*include_dirs, fmi_include_dir()]),
           *map(str, sources), "-o", str(output), "-lm"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True)
    except FileNotFoundError:
        raise RuntimeError(f"C compiler {cc!r} not found (set CC)") from None
    if res.returncode != 0 or res.stdout.strip() or res.stderr.strip() or not output.is_file():
        raise RuntimeError(f"compiling {output.name} failed ({res.returncode}): {' '.join(cmd)}\n"
                           f"{res.stdout}{res.stderr}")
    return output


def native_model_description(model_identifier: str, guid: str, *, version: str | None = None,
                             generation_tool: str | None = None, description: str = DESCRIPTION,
                             source_files: Sequence[str] = (), interfaces: Sequence[str] = ("ModelExchange", "CoSimulation"),
                             provides_directional_derivative: bool = True) -> bytes:
    """modelDescription.xml of a native FMU with TubeKink's variables
    (:func:`.model_description.model_description`): ``interfaces``, EVENT_INDICATORS event
    indicators, fmi2CompletedIntegratorStep needed (it asks for an event when the input
    has left the active branch), directional derivatives."""
    flag = {"providesDirectionalDerivative": "true" if provides_directional_derivative else "false"}
    return model_description(
        model_identifier, interfaces=interfaces, guid=guid, description=description,
        version=version or "0.1.0", generation_tool=generation_tool or "tubefold build-fmu --native",
        model_exchange_flags={**flag, "completedIntegratorStepNotNeeded": "false"}, co_simulation_flags=flag,
        number_of_event_indicators=EVENT_INDICATORS if "ModelExchange" in interfaces else 0,
        source_files=source_files, log_categories=LOG_CATEGORIES)


def build_description(model_identifier: str, source_files: Sequence[str], *, fmi_version: int = 2) -> bytes:
    """sources/buildDescription.xml (the FMI 3.0 schema, which FMI 2.0.4 source FMUs use;
    ``fmi_version``: the FMI headers the sources need)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    bc = ET.SubElement(root, "BuildConfiguration", {
        "modelIdentifier": model_identifier,
        "description": "Compile the C99 files into a shared library named after the modelIdentifier; "
                       f"link the C math library (-lm) where it is separate; the FMI {fmi_version}.0 headers "
                       f"(fmi{fmi_version}Functions.h, ...) come from the importing tool"})
    sfs = ET.SubElement(bc, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        ET.SubElement(sfs, "SourceFile", {"name": name})
    ET.SubElement(bc, "Library", {"name": "m", "external": "true",
                                  "description": "the C math library (libm): sin, cos, sqrt, pow, fmin, nextafter"})
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def pack_fmu(stage: Path, dest: Path) -> Path:
    """Zip the folder ``stage`` (modelDescription.xml first) into ``dest``, with fixed
    time stamps and permissions: the same files give the same bytes."""
    files = sorted(p for p in Path(stage).rglob("*") if p.is_file())
    files.sort(key=lambda p: p.name != "modelDescription.xml")
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        for p in files:
            info = zipfile.ZipInfo(p.relative_to(stage).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, p.read_bytes())
    return dest


def validate(fmu: Path) -> list[str]:
    """fmpy's problems with the FMU, and buildDescription.xml against its schema."""
    from fmpy.model_description import read_build_description
    from fmpy.validation import validate_fmu

    problems = list(validate_fmu(str(fmu)))
    try:
        read_build_description(str(fmu), validate=True)
    except Exception as exc:
        problems.append(f"sources/buildDescription.xml: {exc}")
    return problems


def _platform() -> str:
    import fmpy

    return fmpy.platform  # linux64 here


def _shared_library_suffix() -> str:
    import fmpy

    return fmpy.sharedLibraryExtension


def _compiler_version(cc: str | None) -> str:
    cc = cc or os.environ.get("CC") or "gcc"
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()
        return out[0].strip() if out else cc
    except OSError:  # pragma: no cover
        return cc


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tubefold build-fmu --native", description="Build TubeKinkNative.fmu.")
    parser.add_argument("--out", default="dist", help="output directory (default: dist)")
    args = parser.parse_args(argv)
    print(build_native_fmu(args.out))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
