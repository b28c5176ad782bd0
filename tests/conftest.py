"""Shared fixtures."""
from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def tubekink_fmu(tmp_path_factory) -> Path:
    """TubeKink.fmu, built once per session (as `tubefold build-fmu`) into a tmp dir."""
    from tubefold.fmu_src.build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("fmu"), "TubeKink", kind="python")


@pytest.fixture(scope="session")
def tubekink_unzipped(tubekink_fmu, tmp_path_factory):
    """(model description, unzip directory) of TubeKink.fmu, extracted once per session."""
    from support import unzip_fmu

    return unzip_fmu(tubekink_fmu, tmp_path_factory.mktemp("tubekink"))


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory) -> Path:
    """TubeKinkNative.fmu, built once per session (as `tubefold build-fmu TubeKinkNative`);
    with its win64 DLL where mingw-w64 is installed."""
    from tubefold.fmu_src.build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("native") / "dist", "TubeKink", kind="native")


@pytest.fixture(scope="session")
def native_dir(native_fmu, tmp_path_factory) -> Path:
    """TubeKinkNative.fmu unzipped."""
    import zipfile

    d = tmp_path_factory.mktemp("native_unzipped")
    with zipfile.ZipFile(native_fmu) as z:
        z.extractall(d)
    return d


@pytest.fixture(scope="session")
def tubegas_fmus(tmp_path_factory) -> dict:
    """{2: TubeGas.fmu FMI 2.0, 3: FMI 3.0}, built once per session (as `tubefold build-fmu
    TubeGas [--fmi-version 3]`); with the win64 DLL where mingw-w64 is installed."""
    from tubefold.fmu_src.build import build_fmu

    d = tmp_path_factory.mktemp("tubegas")
    return {v: build_fmu(d / f"fmi{v}", "TubeGas", kind="native", fmi_version=v) for v in (2, 3)}
