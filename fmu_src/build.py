"""Build TubeKink.fmu: the kink joint law as an FMI 2.0 co-simulation FMU (pythonfmu).

``build_fmu(out_dir)`` (behind ``tubefold build-fmu [--out DIR]``):

1. builds the kink table of each partition with ``tubefold.kink.table.KinkTable``;
2. stages the entry script ``tubekink_slave.py`` next to a private package
   ``_tubekink_rt`` holding the slave (``slave.py``), copies of tubefold's
   self-contained modules ``piecewise.py`` and ``kink/geometry.py``, and the tables
   (``tables/<partition>.npz``);
3. runs pythonfmu's builder in a subprocess (it imports and instantiates the slave
   class, and leaves the module in ``sys.modules`` and its folder on ``sys.path``: in the
   calling process that would shadow the FMU's own copy when the FMU is later loaded);
4. rewrites modelDescription.xml (:mod:`.model_description`), adds the README as the
   FMU's documentation, and validates the result with fmpy.

The FMU needs only numpy (and the Python that loads it) at run time.
"""
from __future__ import annotations

import argparse
import ast
import html
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Mapping

from .model_description import rewrite_model_description

__all__ = ["build_fmu", "assemble_fmu", "PARTITIONS", "FMU_NAME"]

HERE = Path(__file__).resolve().parent
SLAVE_SCRIPT = HERE / "tubekink_slave.py"  # the FMU's entry script (tiny)
SLAVE_MODULE = HERE / "slave.py"  # the implementation, copied to _tubekink_rt/slave.py
README = HERE / "README.md"
FMU_NAME = "TubeKink.fmu"
RUNTIME_PACKAGE = "_tubekink_rt"
#: partition code (the FMU's Integer parameter) -> tubefold partition name
PARTITIONS = ("minimum-energy", "straight", "wrinkled")
#: The straight partition's table ends where the kink region fills the half tube of
#: this L/R0 (its moment grows without bound as phi -> pi/2); the FMU's straight domain
#: is min(that end, straight_domain_end(L/R0)) of the tube at hand.
STRAIGHT_TABLE_SLENDERNESS = 1.0e4
#: third-party modules the runtime copies may import (besides the standard library)
_ALLOWED_THIRD_PARTY = {"numpy"}


def build_fmu(out_dir: str | Path = "dist", *, tolerance: float = 1e-9) -> Path:
    """Build ``out_dir/TubeKink.fmu`` and return its path.

    Builds one kink table per partition (``KinkTable.build(partition, tolerance)``),
    packs it with the slave and tubefold's self-contained runtime modules, rewrites
    and validates the modelDescription.xml.  Raises RuntimeError if pythonfmu fails or
    ``fmpy validate`` reports a problem.
    """
    import tubefold
    from tubefold.kink.geometry import straight_domain_end
    from tubefold.kink.table import KinkTable

    package = Path(tubefold.__file__).resolve().parent
    runtime = {"piecewise.py": package / "piecewise.py", "geometry.py": package / "kink" / "geometry.py"}
    with tempfile.TemporaryDirectory(prefix="tubekink_tables_") as tmp:
        tables = {}
        for name in PARTITIONS:
            path = Path(tmp) / f"{name}.npz"
            phi_max = straight_domain_end(STRAIGHT_TABLE_SLENDERNESS) if name == "straight" else None
            KinkTable.build(name, tolerance=tolerance, phi_max=phi_max).save(path)
            tables[name] = path
        return assemble_fmu(out_dir, tables=tables, runtime_modules=runtime, version=tubefold.__version__)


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
    for name, src in runtime_modules.items():
        _check_self_contained(Path(src))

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

        out_dir.mkdir(parents=True, exist_ok=True)
        target = out_dir / FMU_NAME
        partial = out_dir / (FMU_NAME + ".part")
        _rewrite_fmu(raw, partial, version)
        problems = _validate(partial)
        if problems:
            partial.unlink()
            raise RuntimeError("fmpy validate reports problems in TubeKink.fmu:\n" + "\n".join(problems))
        os.replace(partial, target)
    return target


def _rewrite_fmu(raw: Path, dest: Path, version: str | None) -> None:
    tool = f"tubefold {version or '?'} build-fmu (PythonFMU {_version_of('pythonfmu')})"
    with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if "__pycache__" in info.filename or info.filename.endswith(".pyc"):
                continue
            data = zin.read(info.filename)
            if info.filename == "modelDescription.xml":
                data = rewrite_model_description(data, generation_tool=tool, version=version)
            zout.writestr(info.filename, data)
        if README.is_file():
            text = README.read_text(encoding="utf-8")
            zout.writestr("documentation/README.md", text)
            zout.writestr("documentation/index.html",
                          "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>TubeKink</title></head>"
                          f"<body><pre>{html.escape(text)}</pre></body></html>\n")


def _validate(fmu: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu)))


def _version_of(distribution: str) -> str:
    try:
        from importlib.metadata import version

        return version(distribution)
    except Exception:  # pragma: no cover
        return "?"


def _check_self_contained(path: Path) -> None:
    """The FMU runs without tubefold: a runtime module may import only the standard
    library and numpy (no tubefold, no scipy, no relative imports)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mods = [node.module or ""] if node.level == 0 else [f"relative import (level {node.level})"]
        else:
            continue
        for mod in mods:
            top = mod.split(".")[0]
            if top not in _ALLOWED_THIRD_PARTY and top not in sys.stdlib_module_names:
                raise RuntimeError(f"{path} imports {mod!r}: a module copied into the FMU may import only "
                                   f"the standard library and {sorted(_ALLOWED_THIRD_PARTY)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tubefold build-fmu", description="Build TubeKink.fmu.")
    parser.add_argument("--out", default="dist", help="output directory (default: dist)")
    args = parser.parse_args(argv)
    path = build_fmu(args.out)
    print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
