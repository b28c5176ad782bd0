"""The deployment driven by the gas (tubefold.gas coupled through the folds' volumes,
docs/theory.md §13), each test against an independent fact: the constant-pressure limit
(a fast supply gives the constant-pressure deploy time), the mass (start + supplied, to
round-off, for both supplies and both thermal models), the energy (both books close and
converge at order 2 as the step halves), the gauge pressure <= 0 (no fold moment), the
supply's events (its table's times and the end of choking are step ends), the gas per
segment (the folds open in the order the gas reaches them), and the FMU paths."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubefold import deploy as zf

pytest.importorskip("tubefold.gas")

STEP = 1e-4
ORIFICE = dict(gas_model="single", supply="orifice", start_pressure=10.0)


@pytest.fixture(scope="module")
def constant_run():
    return zf.run(zf.ZFold(), "library", STEP)


def test_fast_supply_is_the_constant_pressure_limit(constant_run):
    """An orifice supply regulated at p, so wide that the gas reaches 0.999 p within 0.5 %
    of the deploy time, deploys as the step to p at t = 0 does, to 1e-3."""
    z = zf.ZFold(**ORIFICE, orifice_area=0.03, discharge_coefficient=1.0, thermal="isothermal")
    d = zf.run(z, "library", STEP)
    p = d.pressure[:, 0]
    reached = d.t[np.argmax(p >= 0.999 * z.pressure)]
    assert p[0] < 0.01 * z.pressure and reached < 0.005 * constant_run.deploy_time
    assert d.deploy_time == pytest.approx(constant_run.deploy_time, rel=1e-3)


@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
@pytest.mark.parametrize("supply", [dict(supply="orifice"),
                                    dict(supply="mass-flow", supply_table=((0.0, 0.0), (0.02, 4e-3), (0.1, 1e-3)))])
def test_mass_is_start_plus_supplied(thermal, supply):
    """At every record the gas's mass is its start mass plus what the supply delivered,
    to round-off; the supplied mass is the supply's flow integrated over the records."""
    z = zf.ZFold(gas_model="single", start_pressure=10.0, thermal=thermal, damping=0.5, **supply)
    d = zf.run(z, "library", STEP, until="deployed")
    g = d.gas
    np.testing.assert_allclose(g["mass"], g["mass"][0] + g["supplied_mass"], rtol=2e-15, atol=0)
    quad = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(d.t) * (g["mdot"][1:] + g["mdot"][:-1]))])
    assert quad[-1] == pytest.approx(g["supplied_mass"][-1], rel=1e-5)
    s = d.summary()["gas"]
    assert s["mass_end"] == pytest.approx(s["mass_start"] + s["mass_supplied"], rel=1e-15)


def test_energy_books_close_and_converge_at_order_two():
    """Gas-driven (adiabatic orifice supply, choked and then not, damped): the structure's
    book T + D + L = int p dV + W_ramp (its largest error over the run) and the gas's
    (supplied enthalpy = dU_gas + int p_abs dV: no heat) close within 1e-3 at the default
    step and their errors fall by about 4 each time the step halves.  (Under gravity:
    tests/test_deploy_loads.py.)"""
    z = zf.ZFold(**ORIFICE, thermal="adiabatic", damping=0.3)
    errs, heat = [], []
    for h in (2e-4, 1e-4, 5e-5):
        d = zf.run(z, "library", h, until="deployed")
        e = d.energy()
        errs.append(e["max_rel_error"])
        g = e["gas"]
        heat.append(abs(g["heat_J"]) / g["supplied_enthalpy_J"])
        # each piece against the gas model's own book (its update, not the records' quadrature)
        assert g["supplied_enthalpy_J"] == pytest.approx(g["supplied_enthalpy_model_J"], rel=1e-4)
        assert g["work_J"] == pytest.approx(g["work_model_J"], rel=1e-3)
        assert e["pressure_work_J"] == pytest.approx(g["work_J"], rel=1e-12)  # in space p_abs = p_gauge
    assert errs[1] < 1e-3 and heat[1] < 1e-3
    for series in (errs, heat):
        orders = [math.log2(series[i] / series[i + 1]) for i in range(2)]
        assert all(1.7 < o < 2.5 for o in orders), (series, orders)


def test_slack_tube_carries_no_moment():
    """On the ground with the residual gas at the ambient pressure, gauge p = 0: until
    the supply has raised p above the ambient the folds carry no moment and stay put."""
    z = zf.ZFold(gas_model="single", ambient_pressure=101325.0, start_pressure=101325.0,
                 supply="mass-flow", supply_table=((0.0, 0.0), (0.01, 0.0), (0.02, 5e-3)), damping=0.5)
    d = zf.run(z, "library", STEP, until="deployed")
    slack = d.pressure[:, 0] <= 0.0
    assert slack[:50].all() and not slack[-1]
    assert not np.any(d.moments[slack])
    np.testing.assert_array_equal(d.psi[slack], np.broadcast_to(d.psi[0], d.psi[slack].shape))


def test_supply_events_are_step_ends():
    """The supply table's times and the instant the orifice stops choking end steps."""
    z = zf.ZFold(gas_model="single", start_pressure=10.0, supply="mass-flow",
                 supply_table=((0.0, 1e-3), (0.01234, 4e-3), (0.05, 2e-3)))
    d = zf.run(z, "library", STEP)
    for t in (0.01234, 0.05):
        assert np.min(np.abs(d.t - t)) <= 1e-15
    z = zf.ZFold(**ORIFICE, orifice_area=2e-5, damping=0.5)
    d = zf.run(z, "library", STEP, until="deployed")
    from tubefold.deploy.loads import supply_of

    p_c = supply_of(z).critical_pressure
    k = np.argmax(d.gas["p_abs"] >= p_c)
    assert 0 < k and abs(d.gas["p_abs"][k] - p_c) <= 1e-6 * p_c  # the step ended where choking ends


def test_gas_per_segment_opens_the_folds_in_the_order_the_gas_reaches_them():
    """One control volume per segment, the supply at the clamped one: the folds start to
    move and open (|phi| < 1, the kink's section opens) from the root out; with one
    volume for the whole tube the tip's light folds move first."""
    base = dict(**ORIFICE, thermal="adiabatic", damping=0.5)

    def order(d, z):
        moved = [d.t[np.argmax(np.abs(np.abs(d.phi[:, j]) - z.phi0) > 0.05)] for j in range(z.folds)]
        opened = [d.t[np.argmax(np.abs(d.phi[:, j]) < 1.0)] for j in range(z.folds)]
        return np.array(moved), np.array(opened)

    z = zf.ZFold(**{**base, "gas_model": "segments"})
    d = zf.run(z, "library", STEP, until="deployed")
    moved, opened = order(d, z)
    assert np.all(np.diff(moved) > 0) and np.all(np.diff(opened) > 0)
    g = d.gas
    np.testing.assert_allclose(g["mass"], g["mass"][0] + g["supplied_mass"], rtol=1e-13, atol=0)  # sums of 6
    assert d.energy()["max_rel_error"] < 1e-3
    z1 = zf.ZFold(**base)
    moved1, _ = order(zf.run(z1, "library", STEP, until="deployed"), z1)
    assert moved1[-1] < moved1[0]


def test_fmu_with_p_as_a_parameter_refuses_a_changing_pressure(tubekink_fmu, tmp_path):
    """An FMU of the first family has p as a fixed parameter (here TubeKink.fmu with its
    modelDescription saying so): with a gas it stops with a message naming the FMU and
    what it needs, rather than run at the wrong pressure."""
    import re
    import zipfile

    first = tmp_path / "TubeKink.fmu"
    with zipfile.ZipFile(tubekink_fmu) as src, zipfile.ZipFile(first, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = re.sub(rb'(<ScalarVariable name="p" [^>]*?)causality="input" '
                              rb'variability="continuous"', rb'\1causality="parameter" variability="fixed" '
                              rb'initial="exact"', data, count=1)
                assert b'causality="parameter" variability="fixed" initial="exact"' in data
            dst.writestr(info, data)
    z = zf.ZFold(**ORIFICE)
    with pytest.raises(RuntimeError, match="needs an FMU that takes p as an input"):
        zf.run(z, first, STEP)


@pytest.fixture(scope="module")
def fold_fmus(tubekink_fmu, native_fmu, tmp_path_factory):
    """TubeKink.fmu, TubeKinkNative.fmu for FMI 2.0 and for FMI 3.0, each opened once."""
    from tubefold.fmu_src.build import build_fmu

    native3 = build_fmu(tmp_path_factory.mktemp("fmi3") / "fmi3", "TubeKink", kind="native", fmi_version=3)
    fmus = {"python": zf.FMU(tubekink_fmu), "native2": zf.FMU(native_fmu), "native3": zf.FMU(native3)}
    yield fmus
    for f in fmus.values():
        f.close()


@pytest.mark.parametrize("path", [("python", "co-simulation"), ("native2", "co-simulation"),
                                  ("native2", "model-exchange"), ("native3", "co-simulation"),
                                  ("native3", "model-exchange")], ids="-".join)
def test_gas_driven_deploy_time_is_the_same_through_every_law_path(fold_fmus, path):
    """The folds' law through TubeKink.fmu (co-simulation) and TubeKinkNative.fmu (FMI 2.0
    and 3.0, co-simulation and model exchange), each taking the gas's p(t) as its input
    at every step and giving the folds' volumes: the same steps, fold times and gas as the
    library's law (the FMUs' outputs are JointLaw's bit for bit at every p), while the
    pressure runs from 10 Pa through choking to above the regulated 6900 Pa."""
    z = zf.ZFold(**ORIFICE, orifice_area=1e-4, thermal="adiabatic")
    ref = zf.run(z, "library", STEP, until="deployed")
    name, interface = path
    d = zf.run(z, fold_fmus[name], STEP, interface=interface, until="deployed")
    p = ref.pressure[:, 0]
    assert p[0] == 10.0 - z.ambient_pressure and p.max() > z.pressure  # the pressure the FMUs followed
    assert d.steps == ref.steps and d.event_steps == ref.event_steps and d.fmu_calls > 0
    np.testing.assert_allclose(d.zero_times, ref.zero_times, rtol=1e-12, atol=0)
    np.testing.assert_allclose(d.gas["p_abs"], ref.gas["p_abs"], rtol=1e-12, atol=0)
    np.testing.assert_allclose(d.moments, ref.moments, rtol=1e-12, atol=1e-12 * np.abs(ref.moments).max())


def test_cli_deploy_json_with_gas(tmp_path, capsys):
    """`tubefold deploy examples/zfold_gas.toml --json`: the gas's masses and pressures."""
    import json
    from pathlib import Path

    from tubefold.cli import main

    scene = Path(__file__).resolve().parents[1] / "examples" / "zfold_gas.toml"
    assert main(["deploy", str(scene), "--out", str(tmp_path), "--json", "--no-plots", "--step", "2e-4"]) == 0
    s = json.loads(capsys.readouterr().out)
    g = s["gas"]
    assert g["mass_end"] == pytest.approx(g["mass_start"] + g["mass_supplied"], rel=1e-15)
    assert g["pressure_start"] == 10.0 and g["pressure_start"] < g["pressure_end"] <= g["pressure_peak"] < 6900.0
    assert s["deploy_time"] == max(s["fold_times"]) and s["energy_error"] < 1e-3
