"""TubeGas.fmu: the gas control volume of tubefold.gas as a native FMU, through fmpy.

- the model description: inputs, outputs, the states (m, U, W) and their derivatives,
  the event indicators, units, enumerations, the README's table;
- agreement with the library on the same inputs, to 1e-12: the model-exchange
  derivatives and outputs against ControlVolume.energy_rates / rates and the supplies
  over a sweep of states and inputs (choked, subsonic, near and past the check valve, the
  table's pieces, both thermal models), the co-simulation steps against
  ControlVolume.advance over moving volumes (FMI 2.0 and 3.0);
- model exchange through fmpy's CVode against the closed forms of the mpmath reference
  (the fixed-volume fill, the choke and valve events at their times), time events at the
  table's points, the directional derivatives against central differences;
- statuses: bad parameters, NaN inputs, V <= 0, states out of the domain, a step that
  expands more than the gas allows; FMU states replaying bit for bit;
- the Compliance Checker in both interfaces, the glibc the binary needs; a second
  master (libcosim) against the library.
"""
from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from mpmath import mpf

from support import FMU, GAS_CASES, gas_parameters, gas_start_values, gas_volume

try:
    from reference import gas as ref
except ImportError:  # pragma: no cover - run from the repository root
    from tests.reference import gas as ref

ROOT = Path(__file__).resolve().parents[1]
CHECKER = next((p for p in (ROOT.parent / "shared" / "tools" / "fmucheck" / "fmuCheck.linux64",
                            Path("/work/shared/tools/fmucheck/fmuCheck.linux64")) if p.is_file()), None)
OUTPUTS = ("p", "p_abs", "T", "m", "mdot", "U", "W")
DERIVATIVES = ("der(m)", "der(U)", "der(W)")
DISCARD, ERROR = 2, 3
RTOL = 1e-12


def _get(inst, v):
    return inst.getReal if v == 2 else inst.getFloat64


def _set(inst, v):
    return inst.setReal if v == 2 else inst.setFloat64


def _close(got, want, scale=None, rtol=RTOL) -> float:
    """|got - want| / max(|want|, scale): the relative error, with the floor ``scale``
    (the size of the terms a value is the difference of)."""
    floor = abs(want) if scale is None else max(abs(want), scale)
    return 0.0 if got == want else abs(got - want) / floor


def _slave(fmu, v, params, messages=None):
    f = FMU(fmu)
    s = f.slave(messages=messages if messages is not None else [], logging=messages is not None)
    reals, ints = gas_start_values(params)
    f.initialize(s, reals, ints)
    return f, s


def _model(fmu, v, params, messages=None):
    """An ME instance of ``params`` in continuous-time mode, after the event iteration."""
    f = FMU(fmu)
    m = f.model(messages=messages if messages is not None else [], logging=messages is not None)
    reals, ints = gas_start_values(params)
    f.initialize(m, reals, ints)
    update = m.newDiscreteStates if v == 2 else m.updateDiscreteStates
    while update()[0]:
        pass
    m.enterContinuousTimeMode()
    return f, m


# ---------------------------------------------------------------------------- the model description
def test_model_description(tubegas_fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    from tubefold.fmu_src.models.TubeGas.variables import readme_table

    for v, fmu in tubegas_fmus.items():
        assert validate_fmu(str(fmu)) == [], v
        md = read_model_description(str(fmu))
        by = {x.name: x for x in md.modelVariables}
        assert [d.variable.name for d in md.derivatives] == list(DERIVATIVES)
        assert [d.variable.derivative.name for d in md.derivatives] == ["m", "U", "W"]
        assert [x.name for x in md.modelVariables if x.causality == "input"] == ["V", "dV_dt"]
        assert [o.variable.name for o in md.outputs] == [*OUTPUTS, "regime"]
        assert (md.numberOfEventIndicators if v == 2 else len(md.eventIndicators)) == 2
        for name, unit in (("V", "m3"), ("dV_dt", "m3/s"), ("p", "Pa"), ("T", "K"), ("m", "kg"), ("mdot", "kg/s"),
                           ("U", "J"), ("W", "J"), ("R", "J/(kg.K)"), ("A", "m2"), ("t_table[16]", "s")):
            assert by[name].unit == unit, name
        assert all(x.description for x in md.modelVariables), v
        deps = {d.variable.name: sorted(x.name for x in d.dependencies) for d in md.derivatives}
        assert deps["der(U)"] == ["U", "V", "dV_dt", "m"] and deps["der(m)"] == ["U", "V", "m"]
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            readme = z.read("documentation/README.md").decode()
        assert "documentation/licenses/LICENSE.txt" in names
        assert "binaries/" + ("linux64" if v == 2 else "x86_64-linux") + "/TubeGas.so" in names
        assert readme_table() in readme
    text = (ROOT / "fmu_src" / "models" / "TubeGas" / "README.md").read_text(encoding="utf-8")
    assert readme_table() in text


# ---------------------------------------------------------------------------- agreement: model exchange
def _sweep(params):
    """(t, m, U, W, V, dV_dt) over the regimes: pressures from far below choking to past
    the valve, volumes, rates, temperatures, the table's times."""
    lib = gas_volume(params)
    R, T0 = params["R"], params["T0"]
    p_s = params["p_s"] if params["supply"] == 1 else 1e5
    r_c = lib.supply.flow.critical_ratio if params["supply"] == 1 else 0.5
    ratios = (1e-6, 0.01, 0.3, r_c * (1 - 1e-9), r_c * (1 + 1e-9), 0.7, 0.99, 1 - 1e-10, 1.0, 1.2)
    times = (0.0, 0.003, 0.0123, 0.02, 0.04, 0.2) if params["supply"] == 0 else (0.0, 0.5)
    temps = (T0,) if params["thermal"] == 0 else (150.0, T0, 420.0)
    for r in ratios:
        for V in (1e-3, 0.0039, 0.02):
            for T in temps:
                m = r * p_s * V / (R * T)
                U = m * lib.gas.cv * T
                for dV in (-0.05, 0.0, 0.03):
                    for t in times:
                        yield t, m, U, 1.5 - 40 * r, V, dV


@pytest.mark.parametrize("case", sorted(GAS_CASES))
@pytest.mark.parametrize("v", [2, 3])
def test_model_exchange_agrees_with_the_library(tubegas_fmus, v, case):
    """Derivatives and outputs at the same (t, m, U, W, V, dV/dt) as
    ControlVolume.energy_rates, the supply's mass_flow and rates (dT/dt), to 1e-12."""
    params = gas_parameters(**GAS_CASES[case])
    lib = gas_volume(params)
    g = lib.gas
    f, m = _model(tubegas_fmus[v], v, params)
    vr = f.vr
    x, dx = (ctypes.c_double * 3)(), (ctypes.c_double * 3)()
    deriv = m.getDerivatives if v == 2 else m.getContinuousStateDerivatives
    outs = [vr[n] for n in OUTPUTS]
    worst, n = 0.0, 0
    for t, mass, U, W, V, dV in _sweep(params):
        m.setTime(t)
        _set(m, v)([vr["V"], vr["dV_dt"]], [V, dV])
        x[:] = [mass, U, W]
        m.setContinuousStates(x, 3)
        deriv(dx, 3)
        p, p_abs, T, m_out, mdot, U_out, W_out = _get(m, v)(outs)
        dm, dU = lib.energy_rates(t, mass, U, V, dV)
        want_p = (g.gamma - 1.0) * U / V if lib.adiabatic else mass * g.R * lib.temperature / V
        T_lib = U / (mass * g.cv) if lib.adiabatic else lib.temperature
        errs = [_close(dx[0], dm), _close(mdot, lib.supply.mass_flow(t, want_p)), _close(p_abs, want_p),
                _close(p, want_p - lib.ambient_pressure, scale=want_p), _close(T, T_lib),
                _close(dx[1], dU, scale=abs(dm * g.cp * lib.supply.temperature) + abs(want_p * dV)),
                _close(dx[2], want_p * dV), float((m_out, U_out, W_out) != (mass, U, W))]
        # dT/dt (ControlVolume.rates, the T form: p_abs = m R T / V, which differs from the
        # U form's in the last bits; mdot ~ sqrt(p_s - p_abs) magnifies that near the valve)
        if params["supply"] == 1 and abs(1.0 - want_p / params["p_s"]) < 1e-6:
            worst = max(worst, *errs)
            n += 1
            continue
        dm_T, dT = lib.rates(t, mass, T_lib, V, dV)
        dT_fmu = (dx[1] - g.cv * T_lib * dx[0]) / (mass * g.cv) if lib.adiabatic else 0.0
        terms = abs(dm * g.gamma * lib.supply.temperature / mass) + abs(dm * T_lib / mass) + abs(
            (g.gamma - 1.0) * T_lib * dV / V)
        errs += [_close(dx[0], dm_T), _close(dT_fmu, dT, scale=terms)]
        worst = max(worst, *errs)
        n += 1
    assert n >= 180 and worst <= RTOL, (case, worst)
    FMU.release(m)


@pytest.mark.parametrize("v", [2, 3])
def test_event_indicators_and_regimes(tubegas_fmus, v):
    """z = (p_abs - p_c, p_s - p_abs) of the orifice, each sign a regime; constant 1 for
    the mass-flow supply."""
    params = gas_parameters(**GAS_CASES["adiabatic-orifice"])
    lib = gas_volume(params)
    f, m = _model(tubegas_fmus[v], v, params)
    vr, z = f.vr, (ctypes.c_double * 2)()
    p_c, p_s = lib.supply.critical_pressure, lib.supply.pressure
    V, T = 0.0039, 300.0
    for p_abs in (1e3, 0.9 * p_c, 1.1 * p_c, 0.999 * p_s, 1.001 * p_s):
        mass = p_abs * V / (lib.gas.R * T)
        m.setContinuousStates((ctypes.c_double * 3)(mass, mass * lib.gas.cv * T, 0.0), 3)
        m.getEventIndicators(z, 2)
        p = _get(m, v)([vr["p_abs"]])[0]
        assert list(z) == [p - p_c, p_s - p]
        assert (z[0] > 0, z[1] > 0) == (p_abs > p_c, p_abs < p_s)
    FMU.release(m)
    f, m = _model(tubegas_fmus[v], v, gas_parameters(**GAS_CASES["isothermal-table"]))
    m.getEventIndicators(z, 2)
    assert list(z) == [1.0, 1.0]
    FMU.release(m)


# ---------------------------------------------------------------------------- agreement: co-simulation
def _volume(k: int, V0: float, amplitude: float = 0.02) -> float:
    return V0 * (1.0 + amplitude * math.sin(k / 37.0) + 0.3 * min(k, 400) / 400.0)


@pytest.mark.parametrize("case", sorted(GAS_CASES))
@pytest.mark.parametrize("v", [2, 3])
def test_cosimulation_step_is_the_library_step(tubegas_fmus, v, case):
    """doStep(t, h) with V set to the step's end is ControlVolume.advance(state, t, h, V(t),
    V(t + h)): every output at every step within 1e-12 (W with a floor of 1e-12 of its
    largest value, where it passes 0), over steps of varying size and a moving volume."""
    params = gas_parameters(**GAS_CASES[case])
    lib = gas_volume(params)
    f, s = _slave(tubegas_fmus[v], v, params)
    vr = f.vr
    names = [vr[n] for n in OUTPUTS]
    st = lib.start(params["V"])
    rows = [(_get(s, v)(names), st)]
    t = 0.0
    for k in range(1, 900):
        h = 1e-4 * (1.0 + 0.5 * math.sin(k))
        v1 = _volume(k, params["V"])
        _set(s, v)([vr["V"]], [v1])
        s.doStep(t, h)
        st = lib.advance(st, t, h, st.V, v1)
        t += h
        rows.append((_get(s, v)(names), st))
    W_max = max(abs(st.work) for _, st in rows)
    worst = 0.0
    for got, st in rows:
        want = (st.p, st.p_abs, st.T, st.m, st.mdot, st.U, st.work)
        scales = (st.p_abs, None, None, None, None, None, W_max)
        worst = max(worst, *(_close(g, w, sc) for g, w, sc in zip(got, want, scales)))
    assert worst <= RTOL, (case, worst)
    regime = (s.getInteger if v == 2 else s.getInt64)([vr["regime"]])[0]
    if params["supply"] == 1:
        assert regime == ("choked", "subsonic", "shut").index(
            "shut" if st.p_abs >= lib.supply.pressure else
            "choked" if lib.supply.choke_indicator(st.p_abs) <= 0 else "subsonic") + 1
    else:
        assert regime == 0
    FMU.release(s)


# ---------------------------------------------------------------------------- model exchange through CVode
@pytest.mark.parametrize("thermal", ["isothermal", "adiabatic"])
@pytest.mark.parametrize("v", [2, 3])
def test_cvode_fills_a_fixed_volume_as_the_closed_form(tubegas_fmus, v, thermal):
    """fmpy's CVode (rtol 1e-10) on the FMU in model exchange, a fixed volume fed by the
    orifice from 100 Pa: p_abs(t) within 1e-7 of the mpmath closed form through the choked
    and the subsonic phase and after the valve shuts; the events at choking (1e-8 s) and
    at the valve (2e-5 s: a double root) at their times, and the regime steps there."""
    from fmpy import simulate_fmu

    params = gas_parameters(thermal=("isothermal", "adiabatic").index(thermal), p_start=100.0)
    lib = gas_volume(params)
    start = {k: v for k, v in params.items() if k in ("thermal", "p_start")}
    res = simulate_fmu(str(tubegas_fmus[v]), fmi_type="ModelExchange", output=["p_abs", "regime", "m"],
                       start_values=start, stop_time=3.0, output_interval=0.01, relative_tolerance=1e-10,
                       record_events=True)
    g = ref.Gas(lib.gas.R, lib.gas.gamma)
    supply = ref.Orifice(lib.supply.pressure, lib.supply.temperature, lib.supply.discharge * lib.supply.area, g)
    p_ref = [float(ref.fixed_volume_fill(t, 100.0, params["V"], supply, g, thermal, T0=params["T0"]))
             for t in res["time"]]
    np.testing.assert_allclose(res["p_abs"], p_ref, rtol=1e-7, atol=1e-7 * lib.supply.pressure)
    # the event times: choking ends at p_c; the valve shuts where sqrt(1 - s) reaches 0
    RT = g.R * params["T0"] if thermal == "isothermal" else g.gamma * g.R * supply.Ts
    p_c = ref.critical_ratio(g.gamma) * supply.ps
    t_c = (p_c - 100) / (RT * supply(0, mpf(100)) / params["V"])
    kappa = supply.cda * RT * (g.gamma / (g.R * supply.Ts)) ** 0.5 / params["V"]
    s_c = (p_c / supply.ps) ** ((g.gamma - 1) / g.gamma)
    t_v = t_c + (1 - s_c) ** 0.5 / (kappa * ((g.gamma - 1) / 2) ** 0.5 / g.gamma)
    pairs = [i for i in range(len(res) - 1) if res["time"][i + 1] == res["time"][i]]
    event_times = [res["time"][i] for i in pairs]
    assert len(event_times) == 2, event_times
    # choking: a simple root; the valve: p_s - p_abs ~ (t_v - t)^2 touches 0 with no slope,
    # so its time is known to the square root of the pressure's error
    assert abs(event_times[0] - float(t_c)) < 1e-8 and abs(event_times[1] - float(t_v)) < 2e-5, event_times
    assert [(res["regime"][i], res["regime"][i + 1]) for i in pairs] == [(1, 2), (2, 3)]


@pytest.mark.parametrize("v", [2, 3])
def test_cvode_steps_to_the_tables_times(tubegas_fmus, v):
    """The mass-flow table's times are time events (the flow's slope jumps there): CVode
    stops at each, and the mass is the table's integral (the flow does not depend on p)."""
    from fmpy import simulate_fmu

    params = gas_parameters(**GAS_CASES["isothermal-table"])
    lib = gas_volume(params)
    res = simulate_fmu(str(tubegas_fmus[v]), fmi_type="ModelExchange", output=["m", "mdot"],
                       start_values={k: v for k, v in GAS_CASES["isothermal-table"].items()}, stop_time=0.08,
                       output_interval=1e-3, relative_tolerance=1e-10, record_events=True)
    pairs = [res["time"][i] for i in range(len(res) - 1) if res["time"][i + 1] == res["time"][i]]
    assert pairs == [0.01, 0.02, 0.05]  # t_table[1] = 0 is the start
    m0 = lib.start(params["V"]).m
    want = [m0 + lib.supply.supplied_mass(0.0, t) for t in res["time"]]
    np.testing.assert_allclose(res["m"], want, rtol=1e-9)
    np.testing.assert_allclose(res["mdot"], [lib.supply.mass_flow(t) for t in res["time"]], rtol=1e-12, atol=0)


@pytest.mark.parametrize("case", ["isothermal-orifice", "adiabatic-orifice", "adiabatic-table-air"])
@pytest.mark.parametrize("v", [2, 3])
def test_directional_derivatives_against_central_differences(tubegas_fmus, v, case):
    """d(outputs, derivatives)/d(m, U, W, V, dV_dt) from fmi2GetDirectionalDerivative
    against central differences of the FMU's own values (relative 1e-6)."""
    params = gas_parameters(**GAS_CASES[case])
    lib = gas_volume(params)
    f, m = _model(tubegas_fmus[v], v, params)
    vr = f.vr
    unknowns = [vr[n] for n in (*OUTPUTS, *DERIVATIVES)]
    knowns = ("m", "U", "W", "V", "dV_dt")
    ratios = (0.1, 0.7, 0.95) if params["supply"] == 1 else (0.1, 0.7)
    p_s = params["p_s"] if params["supply"] == 1 else 2e4
    for r in ratios:
        V, T, dV = 0.0039, 280.0 if lib.adiabatic else params["T0"], 0.02
        base = {"m": r * p_s * V / (lib.gas.R * T), "V": V, "dV_dt": dV, "W": 3.0}
        base["U"] = base["m"] * lib.gas.cv * T

        def values(point):
            m.setContinuousStates((ctypes.c_double * 3)(point["m"], point["U"], point["W"]), 3)
            _set(m, v)([vr["V"], vr["dV_dt"]], [point["V"], point["dV_dt"]])
            return np.array(_get(m, v)(unknowns))

        for k in knowns:
            step = 1e-6 * abs(base[k]) if base[k] else 1e-8
            hi, lo = values({**base, k: base[k] + step}), values({**base, k: base[k] - step})
            fd = (hi - lo) / (2 * step)
            values(base)
            dd = np.array(m.getDirectionalDerivative(unknowns, [vr[k]], [1.0]))
            scale = np.maximum(np.abs(fd), 1e-9 * np.max(np.abs(fd)) + 1e-300)
            assert np.all(np.abs(dd - fd) <= 1e-6 * scale + 1e-12 * np.abs(values(base))), (case, r, k, dd, fd)
    FMU.release(m)


# ---------------------------------------------------------------------------- statuses
def _error_at_exit(fmu, v, params, *words):
    from fmpy.fmi1 import FMICallException

    log: list = []
    f = FMU(fmu)
    s = f.slave(messages=log, logging=True)
    reals, ints = gas_start_values(params)
    with pytest.raises(FMICallException) as e:
        f.initialize(s, reals, ints)
    assert e.value.status == ERROR
    text = " ".join(m for _, m in log)
    for w in words:
        assert w in text, (w, text)
    s.freeInstance()


@pytest.mark.parametrize("v", [2, 3])
def test_parameters_that_do_not_fit_together_are_refused(tubegas_fmus, v):
    fmu = tubegas_fmus[v]
    _error_at_exit(fmu, v, gas_parameters(gamma=1.0), "gamma = 1.0", "(1, 5/3]")
    _error_at_exit(fmu, v, gas_parameters(p_start=0.0), "p_start = 0.0 Pa", "m_start = 0.0 kg")
    _error_at_exit(fmu, v, gas_parameters(**{"supply": 0, "n_table": 3, "t_table[3]": 0.5}),
                   "t_table[3] = 0.5 s follows t_table[2] = 1.0 s")
    _error_at_exit(fmu, v, gas_parameters(V=0.0), "the start volume V = 0.0 m^3 must be > 0")
    # n_table counts: the table's later points are not checked
    f, s = _slave(fmu, v, gas_parameters(**{"supply": 0, "n_table": 2, "t_table[3]": -5.0}))
    FMU.release(s)


@pytest.mark.parametrize("v", [2, 3])
def test_values_outside_the_bounds_and_nan_are_refused(tubegas_fmus, v):
    from fmpy.fmi1 import FMICallException

    f = FMU(tubegas_fmus[v])
    for name, value in (("gamma", 1.7), ("Cd", 1.5), ("p_ambient", -1.0), ("mdot_table[2]", -1e-3), ("V", math.nan),
                        ("dV_dt", math.inf)):
        log: list = []
        s = f.slave(messages=log, logging=True)
        if v == 2:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
        else:
            s.enterInitializationMode(startTime=0.0)
        with pytest.raises(FMICallException) as e:
            _set(s, v)([f.vr[name]], [value])
        assert e.value.status == ERROR and name in log[-1][1], (name, log)
        s.freeInstance()
    s = f.slave(messages=[])
    if v == 2:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        with pytest.raises(FMICallException):
            s.setInteger([f.vr["n_table"]], [17])
    s.freeInstance()


@pytest.mark.parametrize("v", [2, 3])
def test_a_volume_at_or_below_zero_is_discarded(tubegas_fmus, v):
    """Co-simulation: a step to V <= 0 is fmi2Discard and the FMU stays where it was;
    model exchange: the getters return fmi2Discard with NaN."""
    from fmpy.fmi1 import FMICallException

    params = gas_parameters()
    log: list = []
    f, s = _slave(tubegas_fmus[v], v, params, log)
    vr = f.vr
    s.doStep(0.0, 1e-3)
    before = _get(s, v)([vr[n] for n in OUTPUTS])
    _set(s, v)([vr["V"]], [-1e-3])
    with pytest.raises(FMICallException) as e:
        s.doStep(1e-3, 1e-3)
    assert e.value.status == DISCARD and "V = -0.001 m^3" in log[-1][1]
    assert _get(s, v)([vr[n] for n in OUTPUTS]) == before
    if v == 3:  # FMI 3.0: the FMU stays at the step's start, and a good step goes on from there
        lib = gas_volume(params)
        st = lib.advance(lib.start(params["V"]), 0.0, 1e-3, params["V"], params["V"])
        _set(s, v)([vr["V"]], [0.004])
        s.doStep(1e-3, 1e-3)
        st = lib.advance(st, 1e-3, 1e-3, st.V, 0.004)
        assert _get(s, v)([vr["p_abs"], vr["m"]]) == [st.p_abs, st.m]
        FMU.release(s)
    else:  # FMI 2.0: StepFailed, where only the getters, terminate and reset remain
        FMU.release(s)
    f, m = _model(tubegas_fmus[v], v, params, log)
    _set(m, v)([vr["V"]], [0.0])
    with pytest.raises(FMICallException) as e:
        _get(m, v)([vr["p"]])
    assert e.value.status == DISCARD and "V = 0.0 m^3: the gas volume must be > 0" in log[-1][1]
    FMU.release(m)


@pytest.mark.parametrize("v", [2, 3])
def test_states_out_of_the_domain_are_discarded(tubegas_fmus, v):
    from fmpy.fmi1 import FMICallException

    log: list = []
    params = gas_parameters(thermal=1)
    f, m = _model(tubegas_fmus[v], v, params, log)
    dx = (ctypes.c_double * 3)()
    deriv = m.getDerivatives if v == 2 else m.getContinuousStateDerivatives
    for x, words in (((-1e-9, 1.0, 0.0), "m = -1e-09 kg"), ((1e-6, 0.0, 0.0), "U = 0.0 J")):
        with pytest.raises(FMICallException) as e:
            m.setContinuousStates((ctypes.c_double * 3)(*x), 3)
        assert e.value.status == DISCARD and words in log[-1][1]
        with pytest.raises(FMICallException):
            deriv(dx, 3)
        assert all(math.isnan(d) for d in dx)
    m.setContinuousStates((ctypes.c_double * 3)(1e-6, 0.2, 0.0), 3)  # back in the domain
    deriv(dx, 3)
    assert all(math.isfinite(d) for d in dx)
    FMU.release(m)


@pytest.mark.parametrize("v", [2, 3])
def test_states_start_and_nominals(tubegas_fmus, v):
    """The start states are ControlVolume.start's (m, U; W = 0), the nominals the start
    mass and energy; before the run starts, the start follows the input V."""
    params = gas_parameters(thermal=1, p_start=50.0)
    lib = gas_volume(params)
    f = FMU(tubegas_fmus[v])
    m = f.model(messages=[])
    reals, ints = gas_start_values({**params, "V": 0.002})
    if v == 2:
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
    else:
        m.enterInitializationMode(startTime=0.0)
    _set(m, v)(f.vrs(*reals), list(reals.values()))
    (m.setInteger if v == 2 else m.setInt64)(f.vrs(*ints), list(ints.values()))
    assert _get(m, v)([f.vr["m"]]) == [lib.start(0.002).m]
    _set(m, v)([f.vr["V"]], [params["V"]])  # the start volume changes in initialization mode
    m.exitInitializationMode()
    x, nominal = (ctypes.c_double * 3)(), (ctypes.c_double * 3)()
    m.getContinuousStates(x, 3)
    st = lib.start(params["V"])
    assert list(x) == [st.m, st.U, 0.0]
    m.getNominalsOfContinuousStates(nominal, 3)
    assert list(nominal) == [st.m, st.U, st.U]
    FMU.release(m)


@pytest.mark.parametrize("v", [2, 3])
def test_an_expansion_beyond_the_gas_in_one_step_is_discarded(tubegas_fmus, v):
    """Adiabatic, a step that expands the volume more than U allows (U would be <= 0): the
    library raises, the FMU discards the step and stays at its start."""
    from fmpy.fmi1 import FMICallException

    params = gas_parameters(**GAS_CASES["adiabatic-table-air"])
    lib = gas_volume(params)
    st = lib.start(params["V"])
    with pytest.raises(ValueError, match="take a smaller step"):
        lib.advance(st, 0.0, 1e-3, st.V, 400.0 * st.V)
    log: list = []
    f, s = _slave(tubegas_fmus[v], v, params, log)
    before = _get(s, v)([f.vr[n] for n in OUTPUTS])
    _set(s, v)([f.vr["V"]], [400.0 * st.V])
    with pytest.raises(FMICallException) as e:
        s.doStep(0.0, 1e-3)
    assert e.value.status == DISCARD and "take a smaller step" in log[-1][1]
    assert _get(s, v)([f.vr[n] for n in OUTPUTS]) == before
    FMU.release(s)


@pytest.mark.parametrize("v", [2, 3])
def test_fmu_state_replays_bit_for_bit(tubegas_fmus, v):
    """Get the FMU state mid-run (choked), serialize it, run on past choking; set it back
    (and into a fresh instance from the bytes): the same outputs bit for bit."""
    params = gas_parameters(thermal=1)
    f, s = _slave(tubegas_fmus[v], v, params)
    names = [f.vr[n] for n in OUTPUTS]
    for k in range(500):
        _set(s, v)([f.vr["V"]], [_volume(k + 1, params["V"])])
        s.doStep(1e-3 * k, 1e-3)
    state = (s.getFMUstate if v == 2 else s.getFMUState)()
    blob = (s.serializeFMUstate if v == 2 else s.serializeFMUState)(state)

    def run(inst):
        out = []
        for k in range(500, 1500):
            _set(inst, v)([f.vr["V"]], [_volume(k + 1, params["V"])])
            inst.doStep(1e-3 * k, 1e-3)
            out.append(_get(inst, v)(names) + (inst.getInteger if v == 2 else inst.getInt64)([f.vr["regime"]]))
        return out

    first = run(s)
    assert first[0][-1] == 1 and 2 in [row[-1] for row in first]  # choked, then subsonic
    (s.setFMUstate if v == 2 else s.setFMUState)(state)
    g, b = _slave(tubegas_fmus[v], v, params)
    (b.setFMUstate if v == 2 else b.setFMUState)((b.deSerializeFMUstate if v == 2 else b.deserializeFMUState)(blob))
    assert run(s) == first and run(b) == first
    FMU.release(s)
    FMU.release(b)


# ---------------------------------------------------------------------------- the binary and the checker
@pytest.mark.parametrize("folder,objdump", [("linux64", "objdump"), ("aarch64-linux", "aarch64-linux-gnu-objdump")])
def test_binary_needs_glibc_2_17_at_most(tubegas_fmus, tmp_path, folder, objdump):
    """No exp, log or pow (gas.h): the gas loads on glibc 2.17 as the kink FMU does."""
    if shutil.which(objdump) is None:
        pytest.skip(f"{objdump} (binutils) not installed")
    with zipfile.ZipFile(tubegas_fmus[2]) as z:
        if f"binaries/{folder}/TubeGas.so" not in z.namelist():
            pytest.skip(f"no {folder} binary: its compiler is not installed")
        (tmp_path / "g.so").write_bytes(z.read(f"binaries/{folder}/TubeGas.so"))
    dyn = subprocess.run([objdump, "-T", str(tmp_path / "g.so")], capture_output=True, text=True, check=True).stdout
    versions = sorted({tuple(map(int, x.split("."))) for x in re.findall(r"GLIBC_([0-9.]+)", dyn)})
    assert versions and max(versions) <= (2, 17), versions
    exported = {line.split()[-1] for line in dyn.splitlines() if " .text" in line and " g " in line}
    assert exported and all(name.startswith("fmi2") for name in exported), exported


@pytest.mark.parametrize("kind", ["me", "cs"])
def test_compliance_checker_is_clean(tubegas_fmus, kind, tmp_path):
    """The checker's run of the defaults (3 s: choked, subsonic, the valve shut) in both
    interfaces: no warning or error; co-simulation ends where the library's steps do."""
    if CHECKER is None:
        pytest.skip("the FMU Compliance Checker (../shared/tools/fmucheck/fmuCheck.linux64) is absent")
    res = subprocess.run([str(CHECKER), "-k", kind, "-h", "1e-3", "-s", "3", "-l", "4", "-o", str(tmp_path / "o.csv"),
                          str(tubegas_fmus[2])], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    text = res.stdout + res.stderr
    assert res.returncode == 0 and "0 Warning(s)" in text and "0 Error(s)" in text, text[-3000:]
    out = np.genfromtxt(tmp_path / "o.csv", delimiter=",", names=True)
    assert out["time"][-1] == 3.0 and out["regime"][-1] == 3
    params = gas_parameters()
    lib = gas_volume(params)
    if kind == "cs":
        st, t = lib.start(params["V"]), 0.0
        for k in range(3000):
            st = lib.advance(st, t, 1e-3, st.V, st.V)
            t += 1e-3
        assert _close(out["p_abs"][-1], st.p_abs) < 1e-12 and _close(out["m"][-1], st.m) < 1e-12
    else:  # the checker's forward Euler on the FMU's derivatives: p_abs within the Euler's error of p_s
        assert abs(out["p_abs"][-1] / lib.supply.pressure - 1.0) < 1e-3


# ---------------------------------------------------------------------------- a second master
def test_two_instances_in_libcosim_are_the_library(tubegas_fmus):
    """libcosim (Open Simulation Platform, through libcosimpy): an isothermal and an
    adiabatic instance in one execution, V overridden before each 1 ms step (the volume at
    its end), through choking, subsonic flow and the valve's closing: every output within
    1e-12 of ControlVolume.advance (mdot relative to the choked flow)."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(1_000_000)
    idx = {th: ex.add_local_slave(CosimLocalSlave(fmu_path=str(tubegas_fmus[2].resolve()), instance_name=f"gas{th}"))
           for th in (0, 1)}
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx[0])}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    for th in (0, 1):
        ex.integer_initial_value(idx[th], vr["thermal"], th)
    libs = {th: gas_volume(gas_parameters(thermal=th)) for th in (0, 1)}
    states = {th: libs[th].start(0.0039) for th in (0, 1)}
    out = [vr[n] for n in OUTPUTS]
    worst, seen = 0.0, set()
    for k in range(1, 1800):
        v1 = _volume(k, 0.0039)
        for th in (0, 1):
            man.slave_real_values(idx[th], [vr["V"]], [v1])
        assert ex.step(1)
        for th in (0, 1):
            st = states[th] = libs[th].advance(states[th], (k - 1) * 1e-3, 1e-3, states[th].V, v1)
            got = obs.last_real_values(idx[th], out)
            want = (st.p, st.p_abs, st.T, st.m, st.mdot, st.U, st.work)
            # mdot ~ sqrt(p_s - p_abs) near the valve: 1 ulp of p_abs is 1e-12 of mdot there,
            # so its error is taken relative to the choked flow, the flow's scale
            scales = (st.p_abs, None, None, None, libs[th].supply.choked_mass_flow, None, abs(st.U))
            worst = max(worst, *(_close(g, w, sc) for g, w, sc in zip(got, want, scales)))
            seen.add(obs.last_integer_values(idx[th], [vr["regime"]])[0])
    assert worst <= RTOL, worst
    assert seen == {1, 2, 3}
