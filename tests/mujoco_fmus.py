"""What the MuJoCo tests share: the plugin built for the installed MuJoCo, and the test
FMU LinearSpring (``tests/mujoco_spring/spring.c``: ``tau = k p theta``) built into an
.fmu with its modelDescription, in variants (model exchange and co-simulation, or
co-simulation only; a modelDescription with another GUID than its binary's)."""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SPRING_C = HERE / "mujoco_spring" / "spring.c"
GUID = "{5b7e1f4e-2d9c-4c1a-9a66-3f0c0d1e0a17}"

VARIABLES = (  # name, vr, causality, variability, start
    ("theta", 0, "input", "continuous", "0.0"),
    ("tau", 1, "output", "continuous", None),
    ("k", 2, "parameter", "fixed", "1.0"),
    ("p", 3, "input", "continuous", "1.0"),
    ("nan_above", 4, "parameter", "fixed", "1e300"),
    ("discard_above", 5, "parameter", "fixed", "1e300"),
    ("steps", 6, "output", "discrete", None),
)


def require_mujoco():
    """mujoco, or the test skipped with the reason."""
    mujoco = pytest.importorskip("mujoco", reason="MuJoCo is not installed (the 'mujoco' extra)")
    return mujoco


def require_compiler() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (gcc or cc) to build the MuJoCo plugin")
    return cc


def model_description(guid: str, model_exchange: bool = True, p_parameter: bool = False) -> str:
    rows = []
    for name, vr, causality, variability, start in VARIABLES:
        if p_parameter and name == "p":  # the same binary; p declared as a parameter
            causality, variability = "parameter", "fixed"
        initial = ' initial="exact"' if causality == "parameter" else ""
        attr = f' start="{start}"' if start is not None else ""
        rows.append(f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
                    f'variability="{variability}"{initial}><Real{attr}/></ScalarVariable>')
    me = '  <ModelExchange modelIdentifier="LinearSpring" completedIntegratorStepNotNeeded="true"/>\n' \
        if model_exchange else ""
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiModelDescription fmiVersion="2.0" modelName="LinearSpring" guid="{guid}" '
            'numberOfEventIndicators="0">\n'
            f'{me}  <CoSimulation modelIdentifier="LinearSpring" canHandleVariableCommunicationStepSize="true"/>\n'
            '  <ModelVariables>\n' + "\n".join(rows) + '\n  </ModelVariables>\n'
            '  <ModelStructure><Outputs><Unknown index="2"/><Unknown index="7"/></Outputs></ModelStructure>\n'
            '</fmiModelDescription>\n')


def build_spring(directory: Path, *, model_exchange: bool = True, description_guid: str = GUID,
                 name: str = "LinearSpring.fmu", p_parameter: bool = False) -> Path:
    """LinearSpring.fmu in ``directory``: the binary compiled with the GUID ``GUID``, the
    modelDescription with ``description_guid``; ``model_exchange=False``: CS only;
    ``p_parameter``: p declared a parameter, not an input."""
    from tubefold.fmu_src.native.build import fmi_include_dir

    cc = require_compiler()
    stage = directory / (name + ".stage")
    lib = stage / "binaries" / "linux64" / "LinearSpring.so"
    lib.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared", f"-I{fmi_include_dir()}",
           f'-DSPRING_GUID="{GUID}"', str(SPRING_C), "-o", str(lib), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0 and not res.stderr, res.stderr
    (stage / "modelDescription.xml").write_text(model_description(description_guid, model_exchange, p_parameter))
    fmu = directory / name
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(stage.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(stage).as_posix())
    return fmu


@pytest.fixture(scope="session")
def plugin(tmp_path_factory) -> Path:
    """The plugin library built for the installed MuJoCo and loaded into it."""
    require_mujoco()
    require_compiler()
    from tubefold.deploy.engines.mujoco.build import build_plugin, load_plugin

    try:
        path = build_plugin(tmp_path_factory.mktemp("mujoco_plugin"))
    except RuntimeError as exc:
        if "zlib.h" in str(exc):
            pytest.skip(f"the plugin cannot be built here: {exc}")
        raise
    return load_plugin(path)


@pytest.fixture(scope="session")
def spring_fmus(tmp_path_factory) -> dict:
    """LinearSpring.fmu in its variants: "me" (ME and CS), "cs" (CS only), "wrong_guid",
    "p_parameter" (p a parameter)."""
    d = tmp_path_factory.mktemp("spring")
    return {"me": build_spring(d), "cs": build_spring(d, model_exchange=False, name="LinearSpringCS.fmu"),
            "wrong_guid": build_spring(d, description_guid="{00000000-0000-0000-0000-000000000000}",
                                       name="LinearSpringBadGUID.fmu"),
            "p_parameter": build_spring(d, p_parameter=True, name="LinearSpringFixedP.fmu")}
