"""The package list in pyproject.toml names every subpackage of tubefold (a wheel ships
only what is listed there; an editable install would not notice a missing one)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(sys.version_info < (3, 11), reason="tomllib is in the standard library from Python 3.11")
def test_every_subpackage_is_listed() -> None:
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "tubefold").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    # fmu_src/ is installed as tubefold.fmu_src (its one importable name)
    found |= {".".join(("tubefold",) + p.parent.relative_to(ROOT).parts)
              for p in (ROOT / "fmu_src").rglob("__init__.py") if "__pycache__" not in p.parts}
    assert found <= listed, f"not in pyproject.toml's packages: {sorted(found - listed)}"
    dirs = config["package-dir"]
    for name in found - {n for n in found if not n.startswith("tubefold.fmu_src")}:
        assert dirs.get(name) == "/".join(name.split(".")[1:]), name
    data = config["package-data"]
    for c in (ROOT / "fmu_src").rglob("*.[ch]"):  # every C file ships (an installed build needs it)
        package = ".".join(("tubefold",) + c.parent.relative_to(ROOT).parts)
        assert f"*{c.suffix}" in data.get(package, []), c


def test_fmu_src_is_importable_under_one_name_only() -> None:
    """tubefold.fmu_src imports; the folder as a top-level ``fmu_src`` refuses with a message."""
    import subprocess

    ok = subprocess.run([sys.executable, "-c", "import tubefold.fmu_src.build"], capture_output=True, text=True,
                        cwd=ROOT)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run([sys.executable, "-c", "import fmu_src"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode != 0 and "import it under that name" in bad.stderr, bad.stderr
