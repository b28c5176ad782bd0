"""TubeKink.fmu's linux64 binaries: the symbol versions they need (objdump -T), and the
documentation saying so.

The FMU's requirement is that of pythonfmu 0.7.0's wrapper (TubeKink_pythonfmu.so,
shipped unchanged): its newest glibc and libstdc++ versions.  guard.c (TubeKink.so)
binds the dl* functions to their first versions and calls nothing newer: GLIBC_2.2.5
symbols (x86_64's first version) and, with some compilers, GLIBC_2.4 / 2.14
(__stack_chk_fail, memcpy) -- never above 2.17, the oldest glibc in use (RHEL 7).
"""
from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = {"fmu_src/README.md": ROOT / "fmu_src" / "README.md", "README.md": ROOT / "README.md"}

pytestmark = pytest.mark.skipif(shutil.which("objdump") is None, reason="objdump (Debian: binutils) not installed")


def needed_versions(so: Path) -> dict[str, tuple[int, ...]]:
    """The newest version of each versioned library the binary needs (GLIBC, GLIBCXX,
    CXXABI, GCC) from the undefined symbols `objdump -T` lists."""
    out = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True, check=True).stdout
    newest: dict[str, tuple[int, ...]] = {}
    for line in out.splitlines():
        if "*UND*" not in line:
            continue
        m = re.search(r"\(?([A-Z]+)_(\d+(?:\.\d+)+)\)?\s", line)
        if m:
            version = tuple(int(x) for x in m.group(2).split("."))
            newest[m.group(1)] = max(newest.get(m.group(1), version), version)
    return newest


def needed_libraries(so: Path) -> list[str]:
    out = subprocess.run(["objdump", "-p", str(so)], capture_output=True, text=True, check=True).stdout
    return re.findall(r"NEEDED\s+(\S+)", out)


@pytest.fixture(scope="module")
def binaries(tubekink_fmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("glibc")
    with zipfile.ZipFile(tubekink_fmu) as z:
        for name in ("TubeKink.so", "TubeKink_pythonfmu.so"):
            (d / name).write_bytes(z.read(f"binaries/linux64/{name}"))
        readme = z.read("documentation/README.md").decode()
    return d / "TubeKink.so", d / "TubeKink_pythonfmu.so", readme


def version_text(v: tuple[int, ...]) -> str:
    return ".".join(map(str, v))


def test_the_guard_needs_no_glibc_newer_than_rhel7s(binaries):
    guard, _, _ = binaries
    versions = needed_versions(guard)
    assert set(versions) == {"GLIBC"}, versions  # C only: no libstdc++
    assert versions["GLIBC"] <= (2, 17), versions
    assert sorted(needed_libraries(guard)) == ["libc.so.6", "libdl.so.2"]  # libdl for glibc before 2.34


def test_the_fmus_requirement_is_the_wrappers_and_the_documentation_states_it(binaries):
    guard, wrapper, shipped_readme = binaries
    w = needed_versions(wrapper)
    assert w["GLIBC"] > needed_versions(guard)["GLIBC"]
    glibc, glibcxx = version_text(w["GLIBC"]), version_text(w["GLIBCXX"])
    for name, text in {**{k: p.read_text(encoding="utf-8") for k, p in DOCS.items()},
                       "the FMU's documentation/README.md": shipped_readme}.items():
        stated_glibc = set(re.findall(r"glibc (\d+\.\d+) or later", text))
        stated_cxx = set(re.findall(r"GLIBCXX_(\d+\.\d+\.\d+)", text))
        assert stated_glibc == {glibc}, (name, stated_glibc, glibc)
        assert stated_cxx == {glibcxx}, (name, stated_cxx, glibcxx)
    assert "GLIBC_2.2.5" in DOCS["fmu_src/README.md"].read_text(encoding="utf-8")  # the guard's own


def test_the_guard_builds_from_its_documented_source(binaries, tmp_path):
    """documentation/guard.c compiles warning-free with the documented flags (the build's,
    guard_flags) into a library of the same needs."""
    from tubefold.fmu_src.native.build import fmi_include_dir
    from tubefold.fmu_src.python.build import GUARD_SOURCE, guard_flags

    out = tmp_path / "TubeKink.so"
    cmd = ["gcc", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", "-fvisibility=hidden",
           *guard_flags("{00000000-0000-0000-0000-000000000000}"), f"-I{fmi_include_dir()}", str(GUARD_SOURCE),
           "-o", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0 and not res.stderr, res.stderr
    assert needed_versions(out) == needed_versions(binaries[0])


def test_the_guard_links_without_naming_libdl(binaries, tmp_path):
    """Its .symver lines need no library but libc where glibc is 2.34 or later (the dl*
    functions' first versions are there): compiled as a default build would (fmpy's CMake
    project links no libdl), it links and needs the same symbol versions."""
    import os

    from tubefold.fmu_src.native.build import fmi_include_dir
    from tubefold.fmu_src.python.build import GUARD_SOURCE, guard_flags

    libc = os.confstr("CS_GNU_LIBC_VERSION") if "CS_GNU_LIBC_VERSION" in os.confstr_names else ""
    if not libc.startswith("glibc ") or tuple(map(int, libc.split()[1].split(".")[:2])) < (2, 34):
        pytest.skip(f"the dl* functions are in libdl, not libc, here ({libc or 'not glibc'})")
    defines = [f for f in guard_flags("{00000000-0000-0000-0000-000000000000}") if f.startswith("-D")]
    out = tmp_path / "TubeKink.so"
    res = subprocess.run(["gcc", "-shared", "-fPIC", *defines, f"-I{fmi_include_dir()}", str(GUARD_SOURCE),
                          "-o", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert needed_versions(out)["GLIBC"] <= (2, 17)
