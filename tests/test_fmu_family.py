"""The FMU family's structure: one builder over the registry, the CLI, the modules' imports.

- the modules of fmu_src import one another without a circle, and the shared build
  steps (documentation, packing, validation; the table loop) live in one module each;
- ``tubefold build-fmu [MODEL ...] [--kind native|python] [--fmi-version 2|3]`` builds what
  it names (and the older ``--native`` still works), refusing what is not there with a
  message that names the models and kinds;
- a model's FMUs carry its README and the project's license.
"""
from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FMU_SRC = ROOT / "fmu_src"


def _module_name(path: Path) -> str:
    parts = ("tubefold",) + path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The tubefold.fmu_src modules ``path`` imports (module level and inside functions)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            candidates = [target] + [f"{target}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            candidates = [a.name for a in node.names]
        else:
            continue
        found |= {c for c in candidates if c.startswith("tubefold.fmu_src")}
    return found


def test_no_import_circle_in_fmu_src():
    modules = {_module_name(p): p for p in FMU_SRC.rglob("*.py") if "__pycache__" not in p.parts}
    graph = {m: {i for i in _imports(p) if i in modules and i != m} for m, p in modules.items()}
    # a package's __init__ is imported with each of its modules: an edge into it is not a circle
    # back from a member it does not import
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for n in graph[m]:
            if state.get(n) == 1:
                cycle = path[path.index(n):] + [n]
                raise AssertionError(f"import circle: {' -> '.join(cycle)}")
            if n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in modules:
        if m not in state:
            visit(m, [m])
    # the builders: the shared steps below both kinds, neither kind above the other
    assert "tubefold.fmu_src.python.build" not in graph["tubefold.fmu_src.native.build"]
    assert "tubefold.fmu_src.build" not in graph["tubefold.fmu_src.python.build"]
    assert "tubefold.fmu_src.archive" in graph["tubefold.fmu_src.python.build"] & graph["tubefold.fmu_src.native.build"]


def test_shared_build_steps_are_written_once():
    """Packing (zipfile), the README as HTML (html) and fmpy's validation are in archive.py
    only; the kink tables are fitted in the model's tables.py only."""
    owners = {"zipfile.ZipInfo": set(), "html.escape": set(), "validate_fmu": set(), "KinkTable.build": set()}
    for p in FMU_SRC.rglob("*.py"):
        text = p.read_text(encoding="utf-8")
        for key in owners:
            if key in text:
                owners[key].add(p.relative_to(FMU_SRC).as_posix())
    assert owners == {"zipfile.ZipInfo": {"archive.py"}, "html.escape": {"archive.py"},
                      "validate_fmu": {"archive.py"}, "KinkTable.build": {"models/TubeKink/tables.py"}}


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "tubefold.cli", "build-fmu", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


@pytest.mark.parametrize("args, words", [
    (("Nope",), ["unknown model 'Nope'", "TubeKink (TubeKinkNative.fmu, TubeKink.fmu)", "SpringDamper"]),
    (("SpringDamper", "--kind", "python"), ["SpringDamper has no python FMU", "its kinds: native"]),
    (("TubeKink", "--kind", "python", "--fmi-version", "3"), ["TubeKink.fmu (--kind python) is FMI 2.0 only"]),
    (("TubeKinkNative", "--kind", "python"), ["TubeKinkNative is the native FMU of TubeKink"]),
    (("--native", "--kind", "python"), ["--native is --kind native"]),
])
def test_cli_refuses_what_is_not_there(args, words, tmp_path):
    res = _cli(*args, "--out", tmp_path)
    assert res.returncode == 2 and res.stdout == "", res.stdout + res.stderr
    for w in words:
        assert w in res.stderr, (w, res.stderr)
    assert not list(tmp_path.iterdir())  # nothing built


def test_cli_native_kind_and_the_older_flag(tmp_path):
    new = _cli("TubeKink", "--kind", "native", "--out", tmp_path / "new")
    assert new.returncode == 0 and new.stdout.split() == [str(tmp_path / "new" / "TubeKinkNative.fmu")], new.stderr
    old = _cli("--native", "--out", tmp_path / "old")
    assert old.returncode == 0 and "--native is the older spelling of --kind native" in old.stderr
    with zipfile.ZipFile(tmp_path / "new" / "TubeKinkNative.fmu") as a, \
            zipfile.ZipFile(tmp_path / "old" / "TubeKinkNative.fmu") as b:
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
        names = set(a.namelist())
        assert a.read("documentation/README.md") == (FMU_SRC / "native" / "README.md").read_bytes()
        assert a.read("documentation/licenses/LICENSE.txt") == (ROOT / "LICENSE").read_bytes()
    assert {"documentation/index.html", "sources/token.c", "sources/buildDescription.xml"} <= names


def test_build_fmus_plans_before_it_builds(tmp_path):
    """An unknown model among good ones: nothing is built."""
    from tubefold.fmu_src.build import build_fmus

    with pytest.raises(ValueError, match="unknown model 'Nope'"):
        build_fmus(["SpringDamper", "Nope"], out_dir=tmp_path)
    assert not list(tmp_path.iterdir())
