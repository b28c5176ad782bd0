"""A gas-driven z-fold deployment through FMUs only, in fmpy: N TubeKinkNative.fmu
co-simulation instances (one per fold) and one TubeGas.fmu instance, connected by the
planar master (tubefold.deploy): the gauge pressure p fans out from the gas to every
fold's input p, and the gas's input V is the sum of the folds' outputs V (plus the
straight ends).  The deployment gives the library's (LibraryJoints, the library's gas)
deploy time within 1e-9, and its pressure and gas histories to rounding.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from support import FMU

from tubefold.deploy.engines.planar import deploy
from tubefold.deploy.joints import FMUJoints, LibraryJoints
from tubefold.deploy.loads import FMUGasPressure, FoldVolumes, fmu_gas_parameters, pressure_source
from tubefold.deploy.scene import ZFold, scene_from_dict

#: the scenes: the orifice supply (adiabatic, damped: choked, then subsonic) and a
#: mass-flow table on the ground (isothermal, undamped)
SCENES = {
    "orifice": dict(gas_model="single", thermal="adiabatic", start_pressure=10.0, supply="orifice",
                    orifice_area=2e-5, discharge_coefficient=0.8, damping=0.5),
    "table": dict(gas_model="single", thermal="isothermal", ambient_pressure=101325.0, supply="mass-flow",
                  supply_table=[[0.0, 0.0], [0.02, 4e-3], [0.2, 4e-3], [0.4, 1e-3]], segments=4),
}
STEP = 1e-4


@pytest.fixture(scope="module")
def kink_fmus(tmp_path_factory):
    from tubefold.fmu_src.build import build_fmu

    d = tmp_path_factory.mktemp("kink_for_gas")
    return {v: build_fmu(d / f"fmi{v}", "TubeKink", kind="native", fmi_version=v) for v in (2, 3)}


def _scene(name: str) -> ZFold:
    return scene_from_dict(SCENES[name])


def _both(zfold: ZFold, kink, gas):
    """(the library's deployment, the one through the FMUs)."""
    with LibraryJoints(zfold) as joints:
        lib = deploy(zfold, joints, STEP)
    with FMU(kink) as fk, FMU(gas) as fg:
        with FMUJoints(zfold, fk) as joints:
            assert joints.pressure_input and joints.gives_volumes
            through = deploy(zfold, joints, STEP, gas=fg)
            calls = joints.calls
    return lib, through, calls


def _check(lib, through, calls, zfold):
    assert math.isfinite(lib.deploy_time)
    assert abs(through.deploy_time - lib.deploy_time) <= 1e-9 * lib.deploy_time, (through.deploy_time,
                                                                                   lib.deploy_time)
    np.testing.assert_allclose(through.zero_times, lib.zero_times, rtol=1e-9)
    assert through.steps == lib.steps and through.event_steps == lib.event_steps
    for name in ("p_abs", "mass", "temperature", "volume", "work"):
        a, b = lib.gas[name], through.gas[name]
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a)), name
    np.testing.assert_allclose(through.pressure, lib.pressure, rtol=0, atol=1e-12 * np.max(lib.pressure))
    # every step read V from every fold's FMU (set phi, get V and dV_dphi) and stepped it
    assert calls >= lib.steps * zfold.folds * 5


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_deployment_through_fmus_is_the_librarys(kink_fmus, tubegas_fmus, scene):
    """FMI 2.0: the library's deploy time within 1e-9 (measured: 1e-15), the gas's
    histories within 1e-12."""
    zfold = _scene(scene)
    lib, through, calls = _both(zfold, kink_fmus[2], tubegas_fmus[2])
    _check(lib, through, calls, zfold)


@pytest.mark.slow
@pytest.mark.parametrize("scene", sorted(SCENES))
def test_deployment_through_fmi3_fmus_is_the_librarys(kink_fmus, tubegas_fmus, scene):
    zfold = _scene(scene)
    lib, through, calls = _both(zfold, kink_fmus[3], tubegas_fmus[3])
    _check(lib, through, calls, zfold)


def test_the_folds_volumes_come_from_their_fmus(kink_fmus):
    """FoldVolumes sums the folds' FMU outputs V where the joints give them; they equal the
    library's law's volumes (the FMU's V is JointLaw's)."""
    zfold = _scene("orifice")
    phi = [0.3, -1.1, 1.4, -0.02, 0.7]
    with FMU(kink_fmus[2]) as fk, FMUJoints(zfold, fk) as joints:
        volumes = FoldVolumes(zfold, joints)
        before = joints.calls
        got = volumes.of(phi)
        assert joints.calls == before + 2 * zfold.folds
    want = FoldVolumes(zfold, None).of(phi)
    assert list(got[0]) == list(want[0]) and list(got[1]) == list(want[1])


def test_the_gas_fmu_takes_the_scenes_gas(tubegas_fmus):
    """The scene's supply and gas become the FMU's parameters; what the FMU cannot take
    is refused with a message."""
    from tubefold.deploy.loads import control_volume

    reals, ints = fmu_gas_parameters(control_volume(_scene("table")))
    assert ints == {"thermal": 0, "supply": 0, "n_table": 4}
    assert [reals[f"t_table[{i}]"] for i in range(1, 5)] == [0.0, 0.02, 0.2, 0.4]
    assert [reals[f"mdot_table[{i}]"] for i in range(1, 5)] == [0.0, 4e-3, 4e-3, 1e-3]
    assert reals["p_ambient"] == 101325.0 and reals["m_start"] == 0.0 and reals["p_start"] == 101325.0
    reals, ints = fmu_gas_parameters(control_volume(_scene("orifice")))
    assert ints == {"thermal": 1, "supply": 1} and reals["p_s"] == 6900.0 and reals["A"] == 2e-5
    constant = scene_from_dict(dict(gas_model="single", supply="mass-flow", supply_rate=3e-3))
    reals, ints = fmu_gas_parameters(control_volume(constant))
    assert ints["n_table"] == 1 and reals["mdot_table[1]"] == 3e-3
    long = scene_from_dict(dict(gas_model="single", supply="mass-flow",
                                supply_table=[[0.01 * k, 1e-3] for k in range(17)]))
    with pytest.raises(ValueError, match="at most 16 points; the supply has 17"):
        fmu_gas_parameters(control_volume(long))
    segments = scene_from_dict(dict(gas_model="segments", supply="orifice"))
    with pytest.raises(ValueError, match="needs gas_model = 'single', not 'segments'"):
        pressure_source(segments, FoldVolumes(segments, None), gas=tubegas_fmus[2])
    with pytest.raises(ValueError, match="an FMU or an .fmu path"):
        pressure_source(_scene("orifice"), FoldVolumes(_scene("orifice"), None), gas="gas.txt")


def test_a_refused_gas_step_names_the_fmu(tubegas_fmus):
    """A step the FMU discards (a volume <= 0) is a RuntimeError naming it; the instance
    is freed by close()."""
    zfold = _scene("orifice")
    with FMU(tubegas_fmus[2]) as fg:
        src = pressure_source(zfold, FoldVolumes(zfold, None), gas=fg)
        assert isinstance(src, FMUGasPressure)
        volumes, _ = FoldVolumes(zfold, None).of(zfold.initial_phi().tolist())
        p = src.start(volumes, None)
        assert p == [src.state.p] * zfold.folds and src.state.p_abs == 10.0
        with pytest.raises(RuntimeError, match=r"TubeGas.fmu \(FMI 2.0\) refused the gas step at t = 0.0 s"):
            src.advance(0.0, 1e-4, [-1.0] * zfold.folds, None)
        src.close()
        assert src.instance is None


def test_tubefold_deploy_takes_the_gas_fmu_from_the_scenes_run_table(kink_fmus, tubegas_fmus, tmp_path, capsys):
    """`tubefold deploy SCENE.toml` with ``[run] law`` = TubeKinkNative.fmu and ``gas`` =
    TubeGas.fmu (paths relative to the scene): the summary's deploy time and gas masses are
    the library run's to 1e-9; a gas path that is not an .fmu file is one line naming
    run.gas, exit status 2."""
    import json
    import shutil
    from pathlib import Path

    from tubefold.cli import main

    scene = Path(__file__).resolve().parents[1] / "examples" / "zfold_gas.toml"
    shutil.copy(kink_fmus[2], tmp_path / "TubeKinkNative.fmu")
    shutil.copy(tubegas_fmus[2], tmp_path / "TubeGas.fmu")
    text = scene.read_text().replace('[run]\n', '[run]\nlaw = "TubeKinkNative.fmu"\ngas = "TubeGas.fmu"\n')
    (tmp_path / "gas.toml").write_text(text)
    assert main(["deploy", str(scene), "--out", str(tmp_path / "lib"), "--json", "--no-plots", "--step", "2e-4"]) == 0
    lib = json.loads(capsys.readouterr().out)
    assert main(["deploy", str(tmp_path / "gas.toml"), "--out", str(tmp_path / "fmu"), "--json", "--no-plots",
                 "--step", "2e-4"]) == 0
    fmus = json.loads(capsys.readouterr().out)
    assert fmus["deploy_time"] == pytest.approx(lib["deploy_time"], rel=1e-9)
    for key in ("mass_start", "mass_supplied", "mass_end", "pressure_peak"):
        assert fmus["gas"][key] == pytest.approx(lib["gas"][key], rel=1e-9), key
    (tmp_path / "bad.toml").write_text(text.replace('gas = "TubeGas.fmu"', 'gas = "TubeGas.zip"'))
    assert main(["deploy", str(tmp_path / "bad.toml"), "--json"]) == 2
    assert "run.gas: must be the path of TubeGas.fmu, got 'TubeGas.zip'" in capsys.readouterr().err
