"""Build a native FMU of the family: a model of ``fmu_src/models/`` behind the shared FMI
layers of ``fmu_src/native/`` (model exchange and co-simulation in one binary per
platform, FMI 2.0 or 3.0).

``build_native_fmu(spec, out_dir, fmi_version=2)`` (behind ``tubefold build-fmu MODEL
--kind native``):

1. checks that the model's ``config.h`` and ``model_variables.c`` are the rendering of
   its variable table (:mod:`.generate`), and runs the model's generator hook into the
   staged ``sources/`` (TubeKink: its verified kink tables as ``kink_tables.c``);
2. stages the FMI layer of the version (``fmi2.c`` or ``fmi3.c``), what the layers share
   (``fmi_common.c``, ``cosim.c``, ``repr.c`` and their headers, ``model.h``) and the
   model's files into ``sources/``, and writes ``token.c``: the instantiation token is
   a hash of the modelDescription and every source file;
3. compiles them for each platform (:data:`PLATFORMS`) whose compiler is installed, with
   fixed flags (any warning fails the build): the machine's C compiler for x86_64 Linux,
   mingw-w64 for x86_64 Windows, Debian's gcc-aarch64-linux-gnu for aarch64 Linux;
4. writes modelDescription.xml (:mod:`..model_description` or
   :mod:`..model_description_fmi3`), ``sources/buildDescription.xml``, the README and
   the license as documentation, packs the FMU and validates it with fmpy.

The FMI headers are fmpy's (not copied into the FMU: an importing tool brings its own).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from .. import archive
from ..model_description import content_guid, model_description, native_flags
from ..model_description_fmi3 import model_description as model_description_fmi3
from ..spec import ModelSpec
from .generate import TOKEN_FILE, stale_config, token_source

__all__ = ["build_native_fmu", "compile_shared_library", "build_description", "fmi_include_dir", "Platform",
           "PLATFORMS", "platform", "layer_sources", "HERE", "CFLAGS", "LAYER_C", "LAYER_HEADERS"]

HERE = Path(__file__).resolve().parent
#: The shared C of the layers, in compile order after the version's layer (fmi2.c, fmi3.c).
LAYER_C = ("fmi_common.c", "cosim.c", "repr.c")
LAYER_HEADERS = ("model.h", "fmi_common.h", "cosim.h", "repr.h", "strict_fp.h")
#: Flags of every build: C99, every warning an error, no contraction of a * b + c into
#: one rounding (the outputs must equal the library's, operation for operation).
CFLAGS = ("-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", "-ffp-contract=off", "-shared")
_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


@dataclass(frozen=True)
class Platform:
    """A binary platform: its folder per FMI version, the compiler and its flags."""

    name: str                     # the FMI 3.0 platform tuple
    folders: Mapping[int, str]    # FMI version -> folder under binaries/
    compiler: str                 # default compiler command
    env: str                      # environment variable that overrides it
    flags: tuple[str, ...]
    extension: str
    package: str                  # the Debian package of the compiler (for messages)
    native: bool = False          # the machine's own: always built

    def cc(self) -> str | None:
        """The compiler's path, or None if it is not installed."""
        return shutil.which(os.environ.get(self.env) or self.compiler)


PLATFORMS: tuple[Platform, ...] = (
    Platform("x86_64-linux", {2: "linux64", 3: "x86_64-linux"}, "gcc", "CC", CFLAGS + ("-fPIC", "-fvisibility=hidden"),
             ".so", "gcc", native=True),
    # mingw-w64: no -fPIC (PE), libgcc linked in (the DLL needs no MinGW runtime DLL),
    # symbols stripped; byte-reproducible: no time stamp in the PE header and export
    # table, and the default image base (ld would derive one from the output's path)
    Platform("x86_64-windows", {2: "win64", 3: "x86_64-windows"}, "x86_64-w64-mingw32-gcc", "MINGW_CC",
             CFLAGS + ("-static-libgcc", "-s", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base"),
             ".dll", "gcc-mingw-w64-x86-64"),
    # Debian's cross compiler.  FMI 2.0 standardizes no folder for aarch64 ("further
    # names can be introduced by vendors"): the FMI 3.0 platform tuple in both versions.
    # Importers that know only FMI 2.0's names look in linux64 on any 64-bit Linux (fmpy
    # 0.3.32, FMI Library): on aarch64 they need the FMI 3.0 FMU (README: Platforms)
    Platform("aarch64-linux", {2: "aarch64-linux", 3: "aarch64-linux"}, "aarch64-linux-gnu-gcc", "AARCH64_CC",
             CFLAGS + ("-fPIC", "-fvisibility=hidden"), ".so", "gcc-aarch64-linux-gnu"),
)


def platform(name: str) -> Platform:
    """The platform called ``name`` (its FMI 3.0 tuple); ValueError naming the known ones."""
    for p in PLATFORMS:
        if p.name == name:
            return p
    raise ValueError(f"unknown platform {name!r}: expected one of {', '.join(p.name for p in PLATFORMS)}")


def layer_sources(fmi_version: int) -> tuple[str, ...]:
    """The layer's C files of an FMI version, in compile order."""
    return (f"fmi{fmi_version}.c",) + LAYER_C


def fmi_include_dir() -> Path:
    """fmpy's copy of the FMI headers (fmi2Functions.h, fmi3Functions.h, ...)."""
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover
        raise RuntimeError(f"building a native FMU needs fmpy (its FMI headers): {exc}") from None
    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():  # pragma: no cover
        raise RuntimeError(f"fmi2Functions.h not found in {path}")
    return path


def compile_shared_library(sources: Sequence[Path], output: Path, *, include_dirs: Sequence[Path] = (),
                           cc: str | None = None, extra_flags: Sequence[str] = (),
                           flags: Sequence[str] = PLATFORMS[0].flags) -> Path:
    """Compile ``sources`` into the shared library ``output`` with ``flags`` and -lm,
    against fmpy's FMI headers.  RuntimeError if the compiler fails or prints anything
    (a warning is a failure even without -Werror)."""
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
                                  "description": "the C math library (libm): sin, cos, sqrt, cbrt, fmin, fmax, "
                                                 "nextafter"})
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _compiler_version(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()
        return out[0].strip() if out else cc
    except OSError:  # pragma: no cover
        return cc


def default_out(fmi_version: int) -> Path:
    """Where an FMU goes without --out: dist (FMI 2.0) or dist/fmi3 (FMI 3.0; the FMUs of
    both versions have the same file name)."""
    return Path("dist") if fmi_version == 2 else Path("dist") / "fmi3"


def build_native_fmu(spec: ModelSpec, out_dir: str | Path | None = None, *, fmi_version: int = 2,
                     cc: str | None = None, platforms: Sequence[str] | None = None, require: Sequence[str] = (),
                     version: str | None = None, **options) -> Path:
    """Build ``out_dir/<identifier>.fmu``, the native FMU of the model ``spec``, and return its path.

    ``fmi_version``: 2 or 3.  ``cc``: the C compiler of x86_64 Linux (default: $CC, else
    gcc).  ``platforms``: the platforms to build (FMI 3.0 tuples; default: each whose
    compiler is installed, saying on stderr which are left out); ``require``: platforms
    that must be built (RuntimeError naming the missing compiler).  ``options`` go to the
    model's generator hook (TubeKink: ``tolerance``).  Raises RuntimeError if a compiler
    fails or warns, if config.h / model_variables.c are not the rendering of the
    model's table, or if ``fmpy validate`` (or the buildDescription schema) reports a
    problem; ValueError for another fmi_version or an unknown platform."""
    import tubefold

    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    ident = spec.identifier("native")
    stale = stale_config(spec)
    if stale:
        raise RuntimeError(f"fmu_src/models/{spec.name}/{', '.join(stale)} not the rendering of its variable "
                           "table: run python -m tubefold.fmu_src.native.generate " + spec.name)
    chosen = _platforms(platforms, require, cc)
    out_dir = Path(out_dir) if out_dir is not None else default_out(fmi_version)
    version = version or tubefold.__version__
    c_files = layer_sources(fmi_version) + tuple(spec.c_files) + (TOKEN_FILE,)
    headers = LAYER_HEADERS + tuple(spec.headers)
    native_cc = cc or os.environ.get("CC") or "gcc"
    tool = (f"tubefold {version} build-fmu {spec.name} --kind native --fmi-version {fmi_version} "
            f"({_compiler_version(native_cc)})")

    def describe(token: str) -> bytes:
        if fmi_version == 3:
            return model_description_fmi3(spec, ident, instantiation_token=token, version=version,
                                          generation_tool=tool)
        me, cs = native_flags(spec)
        return model_description(spec, ident, guid=token, version=version, generation_tool=tool,
                                 model_exchange_flags=me, co_simulation_flags=cs, source_files=c_files)

    with tempfile.TemporaryDirectory(prefix=f"{ident}_") as tmp:
        stage = Path(tmp) / "fmu"
        sources = stage / "sources"
        sources.mkdir(parents=True)
        for name in layer_sources(fmi_version) + LAYER_HEADERS:
            shutil.copy2(HERE / name, sources / name)
        for name in (*spec.c_files, *spec.headers):
            if name not in spec.generated:
                shutil.copy2(spec.directory / name, sources / name)
        if spec.generate is not None:
            spec.generate(sources, **options)
        elif options:
            raise ValueError(f"{spec.name} has no generator hook: options {sorted(options)} mean nothing to it")
        missing = [n for n in (*c_files, *headers) if n != TOKEN_FILE and not (sources / n).is_file()]
        if missing:
            raise RuntimeError(f"the sources of {ident} lack {missing}")
        # the token names this build: the modelDescription and every source file
        (sources / TOKEN_FILE).write_text(token_source(_PLACEHOLDER), encoding="utf-8")
        token = content_guid(describe(_PLACEHOLDER), *(n.encode() + b"\0" + (sources / n).read_bytes()
                                                       for n in (*headers, *c_files)))
        (sources / TOKEN_FILE).write_text(token_source(token), encoding="utf-8")
        (sources / "buildDescription.xml").write_bytes(build_description(ident, c_files, fmi_version=fmi_version))

        for p, compiler in chosen:
            compile_shared_library([sources / f for f in c_files],
                                   stage / "binaries" / p.folders[fmi_version] / (ident + p.extension),
                                   include_dirs=[sources], cc=compiler, flags=p.flags)
        files = archive.files_of(stage)
        files["modelDescription.xml"] = describe(token)
        files.update(archive.documentation(spec.readme.get("native"), ident,
                                           {"LICENSE.txt": archive.project_license()}))
        return archive.finish(files, out_dir, ident + ".fmu")


def _platforms(names: Sequence[str] | None, require: Sequence[str], cc: str | None) -> list[tuple[Platform, str]]:
    """(platform, compiler) to build: those named (all, if None, whose compiler is here)."""
    wanted = [platform(n) for n in names] if names is not None else list(PLATFORMS)
    for n in require:
        if platform(n) not in wanted:
            wanted.append(platform(n))
    out = []
    for p in wanted:
        compiler = (cc or os.environ.get("CC") or "gcc") if p.native else p.cc()
        if compiler is None:
            if p.name in require or names is not None:
                raise RuntimeError(f"the {p.name} binary needs the compiler {p.compiler} (Debian: {p.package})")
            print(f"build-fmu: {p.compiler} not found: no {p.name} binary", file=sys.stderr)
            continue
        out.append((p, compiler))
    return out
