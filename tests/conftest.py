"""Shared fixtures."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def tubekink_fmu(tmp_path_factory) -> Path:
    """TubeKink.fmu, built once per session (as `tubefold build-fmu`) into a tmp dir."""
    try:
        from tubefold.fmu_src.build import build_fmu
    except ImportError:  # a source checkout: fmu_src/ next to tubefold/
        if str(ROOT) not in sys.path:
            sys.path.insert(0, str(ROOT))
        from fmu_src.build import build_fmu
    return build_fmu(tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory) -> Path:
    """TubeKinkNative.fmu, built once per session (as `tubefold build-fmu --native`);
    with its win64 DLL where mingw-w64 is installed."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from fmu_src.build_native import build_native_fmu

    return build_native_fmu(tmp_path_factory.mktemp("native") / "dist")


@pytest.fixture(scope="session")
def native_dir(native_fmu, tmp_path_factory) -> Path:
    """TubeKinkNative.fmu unzipped."""
    import zipfile

    d = tmp_path_factory.mktemp("native_unzipped")
    with zipfile.ZipFile(native_fmu) as z:
        z.extractall(d)
    return d
