"""Build TubeKinkNative.fmu: the kink joint law as a native FMI 2.0 co-simulation FMU.

``build_native_fmu(out_dir)`` (behind ``tubefold build-fmu --native [--out DIR]``):

1. builds the kink table of each partition with ``tubefold.tables.KinkTable`` (the
   settings of :mod:`.build`: tolerance 1e-9, the straight table up to
   ``straight_domain_end(STRAIGHT_TABLE_SLENDERNESS)``);
2. generates ``tubekink_tables.c`` from them (:mod:`.native.generate`) next to the
   hand-written ``tubekink_law.[ch]`` and ``tubekink_fmi2.c`` (``fmu_src/native/``);
3. compiles them with the machine's C compiler (``cc -O2 -Wall -Wextra -Werror -std=c99
   -fPIC -shared ... -lm``) against the FMI 2.0 headers fmpy ships (not copied into the
   FMU: an importing tool brings its own);
4. writes modelDescription.xml (:func:`.model_description.rewrite_model_description`:
   the same variables, units and structure as TubeKink.fmu; here with
   ``providesDirectionalDerivative="true"`` and the list of source files),
   ``sources/buildDescription.xml``, packs the FMU and validates it with fmpy.

The FMU holds ``binaries/<platform>/TubeKinkNative.so`` and ``sources/`` (all C files,
so that any platform can compile it: ``fmpy compile``, or the command in
``fmu_src/native/README.md``).  It needs no Python at run time.
"""
from __future__ import annotations

import argparse
import hashlib
import html
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Sequence

from .python.build import PARTITIONS, STRAIGHT_TABLE_SLENDERNESS
from .model_description import model_description

__all__ = ["build_native_fmu", "build_tables", "compile_shared_library", "native_model_description",
           "FMU_NAME", "MODEL_IDENTIFIER", "C_SOURCES", "CFLAGS"]

HERE = Path(__file__).resolve().parent
NATIVE = HERE / "native"
MODEL_IDENTIFIER = "TubeKinkNative"
FMU_NAME = MODEL_IDENTIFIER + ".fmu"
#: Hand-written C (fmu_src/native/) and the generated tables, in compile order.
HAND_WRITTEN = ("tubekink_law.h", "tubekink_law.c", "tubekink_fmi2.c")
C_SOURCES = ("tubekink_fmi2.c", "tubekink_law.c", "tubekink_tables.c")
CFLAGS = ("-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", "-fPIC", "-shared", "-fvisibility=hidden")
README = NATIVE / "README.md"
DESCRIPTION = (
    "Kink joint law of a pressurized inextensional tube (Fay & Steele 2000): moment M, axial force Q and "
    "end displacement delta as functions of the kink angle phi; native C, tables compiled in"
)
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}


def build_tables(tolerance: float = 1e-9) -> dict:
    """The three verified tables, as fmu_src.build makes them (partition name -> KinkTable)."""
    from tubefold.kink.geometry import straight_domain_end
    from tubefold.kink.table import KinkTable

    tables = {}
    for name in PARTITIONS:
        phi_max = straight_domain_end(STRAIGHT_TABLE_SLENDERNESS) if name == "straight" else None
        tables[name] = KinkTable.build(name, tolerance=tolerance, phi_max=phi_max)
    return tables


def build_native_fmu(out_dir: str | Path = "dist", *, tolerance: float = 1e-9, cc: str | None = None) -> Path:
    """Build ``out_dir/TubeKinkNative.fmu`` and return its path.

    Raises RuntimeError if the compiler fails or warns, or if ``fmpy validate`` (or the
    buildDescription.xml schema) reports a problem.  ``cc``: the C compiler (default:
    $CC, else gcc)."""
    import tubefold

    from .native.generate import write_tables

    out_dir = Path(out_dir)
    tables = build_tables(tolerance)
    with tempfile.TemporaryDirectory(prefix="tubekink_native_") as tmp:
        stage = Path(tmp) / "fmu"
        sources = stage / "sources"
        sources.mkdir(parents=True)
        for name in HAND_WRITTEN:
            shutil.copy2(NATIVE / name, sources / name)
        # the GUID names this build: the hand-written C and the tables
        placeholder = "00000000-0000-0000-0000-000000000000"
        write_tables(tables, sources / "tubekink_tables.c", placeholder)
        digest = hashlib.sha256()
        for name in sorted(HAND_WRITTEN) + ["tubekink_tables.c"]:
            digest.update(name.encode() + b"\0" + (sources / name).read_bytes())
        guid = str(uuid.uuid5(uuid.NAMESPACE_URL, "tubefold:TubeKinkNative:" + digest.hexdigest()))
        write_tables(tables, sources / "tubekink_tables.c", guid)
        (sources / "buildDescription.xml").write_bytes(build_description(MODEL_IDENTIFIER, C_SOURCES))

        binary = stage / "binaries" / _platform() / (MODEL_IDENTIFIER + _shared_library_suffix())
        compile_shared_library([sources / f for f in C_SOURCES], binary, include_dirs=[sources], cc=cc)

        tool = f"tubefold {tubefold.__version__} build-fmu --native ({_compiler_version(cc)})"
        (stage / "modelDescription.xml").write_bytes(native_model_description(
            MODEL_IDENTIFIER, guid, version=tubefold.__version__, generation_tool=tool, source_files=C_SOURCES))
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
                           cc: str | None = None, extra_flags: Sequence[str] = ()) -> Path:
    """Compile ``sources`` into the shared library ``output`` with CFLAGS and -lm,
    against fmpy's FMI headers.  Raises RuntimeError if the compiler fails or prints
    anything (a warning is a failure even without -Werror)."""
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    cc = cc or os.environ.get("CC") or "gcc"
    cmd = [cc, *CFLAGS, *extra_flags, *(f"-I{d}" for d in [*include_dirs, fmi_include_dir()]),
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
                             source_files: Sequence[str] = (),
                             provides_directional_derivative: bool = True) -> bytes:
    """modelDescription.xml of a native FMU with TubeKink's variables
    (:func:`.model_description.model_description`, co-simulation)."""
    return model_description(
        model_identifier, interfaces=("CoSimulation",), guid=guid, description=description,
        version=version or "0.1.0", generation_tool=generation_tool or "tubefold build-fmu --native",
        co_simulation_flags={"providesDirectionalDerivative": "true" if provides_directional_derivative else "false"},
        source_files=source_files, log_categories=LOG_CATEGORIES)


def build_description(model_identifier: str, source_files: Sequence[str]) -> bytes:
    """sources/buildDescription.xml (the FMI 3.0 schema, which FMI 2.0.4 source FMUs use)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    bc = ET.SubElement(root, "BuildConfiguration", {
        "modelIdentifier": model_identifier,
        "description": "Compile the C99 files into a shared library named after the modelIdentifier; "
                       "link the C math library (-lm) where it is separate; the FMI 2.0 headers "
                       "(fmi2Functions.h, ...) come from the importing tool"})
    sfs = ET.SubElement(bc, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        ET.SubElement(sfs, "SourceFile", {"name": name})
    ET.SubElement(bc, "Library", {"name": "m", "external": "true",
                                  "description": "the C math library (libm): sin, cos, sqrt, pow"})
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def pack_fmu(stage: Path, dest: Path) -> Path:
    """Zip the folder ``stage`` (modelDescription.xml first) into ``dest``."""
    files = sorted(p for p in Path(stage).rglob("*") if p.is_file())
    files.sort(key=lambda p: p.name != "modelDescription.xml")
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        for p in files:
            z.write(p, p.relative_to(stage).as_posix())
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
