"""Build TubeKink.fmu: the kink joint law as an FMI 2.0 co-simulation FMU (pythonfmu).

``build_fmu(out_dir)`` (behind ``tubefold build-fmu TubeKink --kind python [--out DIR]``):

1. builds the kink table of each partition (the model's table loop,
   ``fmu_src.models.TubeKink.tables.build_tables``);
2. stages the entry script ``tubekink_slave.py`` next to a private package
   ``_tubekink_rt`` holding the slave (``slave.py``), copies of the modules of
   :func:`runtime_modules` (tubefold's ``joint`` and what it imports, the geometry of
   the straight domain), the model's variable table as a self-contained module
   (``variables.py``, :func:`runtime_variables`) and the tables
   (``tables/<partition>.npz``);
3. runs pythonfmu's builder in a subprocess (it imports and instantiates the slave
   class, and leaves the module in ``sys.modules`` and its folder on ``sys.path``: in the
   calling process that would shadow the FMU's own copy when the FMU is later loaded);
4. writes modelDescription.xml from the model's table (:mod:`..model_description`;
   the GUID from the content), renames pythonfmu's linux64 wrapper and puts ``guard.c``,
   compiled with that GUID, in front of it; adds the README and the licenses (the
   project's, pythonfmu's) as the FMU's documentation; packs the files in a fixed order
   with fixed time stamps and validates the result with fmpy (:mod:`..archive`).

The FMU needs only numpy (and the Python that loads it) at run time; see README.md.
"""
from __future__ import annotations

import argparse
import ast
import io
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Iterable, Mapping

from .. import archive
from ..model_description import model_description, rewrite_model_description
from ..models.TubeKink import SPEC
from ..models.TubeKink.tables import STRAIGHT_TABLE_SLENDERNESS, TOLERANCE, build_tables
from ..models.TubeKink.variables import HALF_PI, PARTITIONS, by_name

__all__ = ["build_fmu", "assemble_fmu", "runtime_modules", "runtime_variables", "slave_variables", "guard_flags",
           "PARTITIONS", "FMU_NAME", "STRAIGHT_TABLE_SLENDERNESS", "DOMAIN_VR"]

HERE = Path(__file__).resolve().parent
SLAVE_SCRIPT = HERE / "tubekink_slave.py"  # the FMU's entry script (tiny)
SLAVE_MODULE = HERE / "slave.py"  # the implementation, copied to _tubekink_rt/slave.py
GUARD_SOURCE = HERE / "guard.c"  # binaries/linux64/TubeKink.so, in front of pythonfmu's wrapper
MODEL_IDENTIFIER = SPEC.identifier("python")
WRAPPED_LIBRARY = "TubeKink_pythonfmu.so"  # pythonfmu's linux64 wrapper, renamed (guard.c loads it)
#: The value reference guard.c reads the slave's domain end through (no variable has it;
#: the guard refuses it from a host).  pythonfmu passes value references as C ints.
DOMAIN_VR = 0x7FFFFF00
README = SPEC.readme["python"]
FMU_NAME = MODEL_IDENTIFIER + ".fmu"
RUNTIME_PACKAGE = "_tubekink_rt"
#: third-party modules the runtime copies may import (besides the standard library)
_ALLOWED_THIRD_PARTY = {"numpy"}
#: The fields of a variable the slave reads (runtime_variables).
_SLAVE_FIELDS = ("name", "value_reference", "causality", "variability", "type", "unit", "start", "min", "max",
                 "initial")


def slave_variables() -> tuple:
    """The variables the slave serves: the model's table."""
    return SPEC.variables


def build_fmu(out_dir: str | Path = "dist", *, tolerance: float = TOLERANCE) -> Path:
    """Build ``out_dir/TubeKink.fmu`` and return its path.

    Builds one kink table per partition (the model's :func:`build_tables`), packs it
    with the slave and tubefold's self-contained runtime modules, rewrites and
    validates the modelDescription.xml.  Raises RuntimeError if pythonfmu fails or
    ``fmpy validate`` reports a problem.
    """
    import tubefold

    with tempfile.TemporaryDirectory(prefix="tubekink_tables_") as tmp:
        tables = {}
        for name, table in build_tables(tolerance).items():
            tables[name] = Path(tmp) / f"{name}.npz"
            table.save(tables[name])
        return assemble_fmu(out_dir, tables=tables, runtime_modules=runtime_modules(), version=tubefold.__version__)


def runtime_modules() -> dict[str, Path]:
    """The modules the FMU's run-time package ``_tubekink_rt`` copies (file name -> source):
    the joint law (tubefold.joint) and what it imports, and the geometry of the straight
    partition's domain."""
    import tubefold

    package = Path(tubefold.__file__).resolve().parent
    return {"joint.py": package / "joint.py", "piecewise.py": package / "piecewise.py",
            "validation.py": package / "validation.py", "geometry.py": package / "kink" / "geometry.py"}


def runtime_variables(variables: Iterable = None) -> str:
    """``_tubekink_rt/variables.py``: the slave's variable table as a self-contained
    module (the standard library only): ``VARIABLES`` (rows with the fields the slave
    reads), ``PARTITIONS``, ``HALF_PI`` and ``DOMAIN_VR``."""
    rows = []
    for v in slave_variables() if variables is None else variables:
        fields = ", ".join(f"{f}={getattr(v, f)!r}" for f in _SLAVE_FIELDS)
        rows.append(f"    Variable({fields}),")
    return ('"""The variables of TubeKink.fmu: written by fmu_src/python/build.py from '
            'fmu_src/models/TubeKink/variables.py."""\n'
            "from collections import namedtuple\n\n"
            f"Variable = namedtuple(\"Variable\", {list(_SLAVE_FIELDS)!r})\n\n"
            f"HALF_PI = {HALF_PI!r}\n"
            f"DOMAIN_VR = {DOMAIN_VR!r}  # guard.c reads the end of the domain through it\n"
            f"PARTITIONS = {tuple(PARTITIONS)!r}\n"
            "VARIABLES = (\n" + "\n".join(rows) + "\n)\n")


def assemble_fmu(out_dir: str | Path, *, tables: Mapping[str, str | Path],
                 runtime_modules: Mapping[str, str | Path], version: str | None = None) -> Path:
    """Pack the slave, ``runtime_modules`` (file name -> source path; they become
    ``_tubekink_rt.<name>``) and ``tables`` (partition name -> .npz) into
    ``out_dir/TubeKink.fmu``; rewrite and validate its modelDescription.xml
    (``version``: the model version written there, tubefold's)."""
    out_dir = Path(out_dir)
    missing = [p for p in PARTITIONS if p not in tables]
    if missing:
        raise ValueError(f"tables missing for partitions {missing}")
    modules = [Path(name).stem for name in runtime_modules]
    for name, src in runtime_modules.items():
        _check_self_contained(Path(src), modules)

    with tempfile.TemporaryDirectory(prefix="tubekink_build_") as tmp:
        stage = Path(tmp) / "stage"
        pkg = stage / RUNTIME_PACKAGE
        (pkg / "tables").mkdir(parents=True)
        shutil.copy2(SLAVE_SCRIPT, stage / SLAVE_SCRIPT.name)
        (pkg / "__init__.py").write_text(
            '"""Runtime copy of tubefold\'s self-contained modules and kink tables for TubeKink.fmu."""\n')
        shutil.copy2(SLAVE_MODULE, pkg / "slave.py")
        for name, src in runtime_modules.items():
            shutil.copy2(src, pkg / name)
        (pkg / "variables.py").write_text(runtime_variables(), encoding="utf-8")
        for name in PARTITIONS:
            shutil.copy2(tables[name], pkg / "tables" / f"{name}.npz")

        raw_dir = Path(tmp) / "raw"
        cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(stage / SLAVE_SCRIPT.name),
               "-d", str(raw_dir), "--no-external-tool", "--handle-state", "--serialize-state", str(pkg)]
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
        res = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        raw = raw_dir / FMU_NAME
        if res.returncode != 0 or not raw.is_file():
            raise RuntimeError(f"pythonfmu build failed ({res.returncode}):\n{res.stdout}\n{res.stderr}")

        return archive.finish(_rewrite_fmu(raw, version, Path(tmp)), out_dir, FMU_NAME)


def _pythonfmu_license() -> bytes:
    """pythonfmu's license text (its wrapper binaries and Python files are in the FMU)."""
    from importlib.metadata import distribution

    dist = distribution("pythonfmu")
    for f in dist.files or []:
        if Path(str(f)).name in ("LICENSE", "LICENSE.txt", "LICENSE.md"):
            return Path(dist.locate_file(f)).read_bytes()
    raise RuntimeError("pythonfmu's license file is missing from its installation; TubeKink.fmu must carry it")


def _rewrite_fmu(raw: Path, version: str | None, work: Path) -> dict[str, bytes]:
    """pythonfmu's FMU ``raw`` -> the files of TubeKink.fmu: the modelDescription
    rewritten with the GUID of the content, pythonfmu's linux64 wrapper renamed to
    WRAPPED_LIBRARY behind the guard (``guard.c``, compiled in ``work``), the README and
    the licenses as documentation."""
    with zipfile.ZipFile(raw) as zin:
        files = {info.filename: zin.read(info.filename) for info in zin.infolist()
                 if not info.is_dir() and "__pycache__" not in info.filename
                 and not info.filename.endswith(".pyc")}
    raw_md = files.pop("modelDescription.xml")
    files[f"binaries/linux64/{WRAPPED_LIBRARY}"] = files.pop(f"binaries/linux64/{MODEL_IDENTIFIER}.so")
    files[f"documentation/{GUARD_SOURCE.name}"] = GUARD_SOURCE.read_bytes()
    files.update(archive.documentation(README, MODEL_IDENTIFIER, {"LICENSE.txt": archive.project_license(),
                                                                  "pythonfmu-LICENSE.txt": _pythonfmu_license()}))

    tool = f"tubefold {version or '?'} build-fmu (PythonFMU {_version_of('pythonfmu')})"
    rewrite_model_description(SPEC, raw_md, variables=slave_variables())  # ValueError if the slave and table differ
    src = ET.fromstring(raw_md)
    md = model_description(
        SPEC, MODEL_IDENTIFIER, interfaces=("CoSimulation",), guid_content=_content(files), variables=slave_variables(),
        description=src.get("description", ""), version=version or src.get("version", ""), generation_tool=tool,
        # the FMU runs in a Python interpreter with numpy: the host's, or the libpython a
        # native host preloads (README, "Native hosts")
        co_simulation_flags={"needsExecutionTool": "true"},
        log_categories={c.get("name"): c.get("description", "") for c in src.findall("LogCategories/Category")})
    files["modelDescription.xml"] = md
    guid = ET.fromstring(md).get("guid")
    files[f"binaries/linux64/{MODEL_IDENTIFIER}.so"] = _compile_guard(guid, work).read_bytes()
    return files


def _content(files: Mapping[str, bytes]) -> list[bytes]:
    """The FMU's files (but the modelDescription and guard.c's binary, which carry the
    GUID) as the parts the GUID is made from: each file's name and bytes, a .npz by its
    members (numpy stamps them with the time of saving).  Identical content gives the
    same GUID; a changed table, source or variable changes it."""
    parts = []
    for name in sorted(files):
        if name.endswith(".npz"):
            with zipfile.ZipFile(io.BytesIO(files[name])) as npz:
                for member in sorted(npz.namelist()):
                    parts += [f"{name}/{member}".encode("utf-8"), npz.read(member)]
        else:
            parts += [name.encode("utf-8"), files[name]]
    return parts


def guard_flags(guid: str) -> list[str]:
    """The compiler flags of guard.c beyond the common ones: the GUID, the value
    references of the inputs, p's max (a hex float: exact), the private value reference
    of the domain end, and libdl (named as the shared object: glibc 2.34 and later link
    the dl* functions from libc, and the binary must name libdl for older ones)."""
    vr_phi, p = by_name("phi").value_reference, by_name("p")
    return [f'-DTUBEKINK_GUID="{guid}"', f"-DTUBEKINK_VR_PHI={vr_phi}u", f"-DTUBEKINK_VR_P={p.value_reference}u",
            f"-DTUBEKINK_P_MAX={float(p.max).hex()}", f"-DTUBEKINK_VR_DOMAIN={DOMAIN_VR:#x}u",
            "-Wl,--push-state,--no-as-needed", "-l:libdl.so.2", "-Wl,--pop-state"]


def _compile_guard(guid: str, work: Path) -> Path:
    """guard.c compiled into work/TubeKink.so for this GUID (C compiler: $CC, else gcc)."""
    from ..native.build import compile_shared_library

    return compile_shared_library([GUARD_SOURCE], work / f"{MODEL_IDENTIFIER}.so", extra_flags=guard_flags(guid))


def _version_of(distribution: str) -> str:
    try:
        from importlib.metadata import version

        return version(distribution)
    except Exception:  # pragma: no cover
        return "?"


def _check_self_contained(path: Path, package: Iterable[str]) -> None:
    """The FMU runs without tubefold: a runtime module may import only the standard
    library, numpy and (relative imports) the other modules of the runtime package
    ``package`` (module names).  A relative import inside a function may reach further:
    it runs only when called, and the FMU calls no such function (JointLaw.from_tube);
    tests/test_fmu_build.py checks that the running FMU imports nothing of tubefold."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    allowed = set(package)

    def visit(node: ast.AST, in_function: bool) -> None:
        if isinstance(node, ast.Import):
            bad = [a.name for a in node.names if not _importable(a.name)]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            bad = [] if _importable(node.module or "") else [node.module or ""]
        elif isinstance(node, ast.ImportFrom):
            target = (node.module or "").split(".")[0]
            names = [target] if target else [a.name for a in node.names]
            bad = [] if in_function or (node.level == 1 and set(names) <= allowed) else \
                ["." * node.level + (node.module or "")]
        else:
            bad = []
        if bad:
            raise RuntimeError(f"{path} imports {bad[0]!r}: a module copied into the FMU may import only "
                               f"the standard library, {sorted(_ALLOWED_THIRD_PARTY)} and the runtime "
                               f"modules {sorted(allowed)}")
        inner = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(tree, False)


def _importable(module: str) -> bool:
    top = module.split(".")[0]
    return top in _ALLOWED_THIRD_PARTY or top in sys.stdlib_module_names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tubefold build-fmu TubeKink --kind python",
                                     description="Build TubeKink.fmu.")
    parser.add_argument("--out", default="dist", help="output directory (default: dist)")
    args = parser.parse_args(argv)
    path = build_fmu(args.out)
    print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
