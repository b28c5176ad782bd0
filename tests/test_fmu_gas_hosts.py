"""TubeGas.fmu in a plain C host (tests/native_host/gas_host.c, FMI 2.0, no Python in the
process): x86_64 Linux against the library, the win64 DLL under Wine and the
aarch64-linux binary under qemu-user against x86_64.

- ``cases``: the gas's bad inputs, each on a fresh instance, give the statuses the
  FMU's README promises, each fmi2Error and fmi2Discard with its message;
- ``cs``: co-simulation runs through the three regimes of the orifice (choked, subsonic,
  shut) and over the mass-flow table, both thermal models: every output within 1e-12 of
  ControlVolume.advance (x86_64);
- ``me``: the model-exchange grid of states and inputs against energy_rates (x86_64);
- Wine and aarch64: the same statuses, and every number within 8 ulp of x86_64's (the
  platforms' libm may round log1p and expm1 differently; the steps do not amplify it).

Tests that need a missing tool skip with the reason.
"""
from __future__ import annotations

import math
import os
import shutil
import struct
import zipfile
from pathlib import Path

import pytest

from support import compile_native_host, gas_parameters, gas_volume, native_guid, run_native_host

ROOT = Path(__file__).resolve().parents[1]
HOST = ROOT / "tests" / "native_host" / "gas_host.c"
MINGW = "x86_64-w64-mingw32-gcc"
AARCH64 = "aarch64-linux-gnu-gcc"
OK, DISCARD, ERROR = 0, 2, 3
TABLE = {"supply": 0, "n_table": 4, "t_table[1]": 0.0, "t_table[2]": 0.01, "t_table[3]": 0.02, "t_table[4]": 0.05,
         "mdot_table[1]": 1e-3, "mdot_table[2]": 3e-3, "mdot_table[3]": 3e-3, "mdot_table[4]": 0.0}
#: (thermal, supply, steps, h): the host's co-simulation runs
RUNS = ((0, 1, 2000, 1e-3), (1, 1, 2000, 1e-3), (0, 0, 600, 1e-4), (1, 0, 600, 1e-4))

#: case -> status (gas_host.c, ``cases``)
STATUS = {
    "gamma_1_at_exit": ERROR, "no_residual_gas_at_exit": ERROR, "table_not_increasing_at_exit": ERROR,
    "start_volume_zero_at_exit": ERROR, "V_nan": ERROR, "Cd_above_1": ERROR, "n_table_17": ERROR,
    "cs_step": OK, "cs_step_V_negative": DISCARD, "cs_expansion_beyond_U": DISCARD,
    "me_V_negative": DISCARD, "me_V_back": OK, "me_m_negative": DISCARD, "me_derivatives_m_negative": DISCARD,
    "me_U_zero": DISCARD, "me_states_back": OK,
}


@pytest.fixture(scope="module")
def unzipped(tubegas_fmus, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("tubegas_unzipped")
    with zipfile.ZipFile(tubegas_fmus[2]) as z:
        z.extractall(d)
    return d


@pytest.fixture(scope="module")
def linux_host(unzipped, tmp_path_factory):
    exe = compile_native_host(tmp_path_factory.mktemp("gas_host"), source=HOST)
    return [exe, unzipped / "binaries" / "linux64" / "TubeGas.so", native_guid(unzipped)]


@pytest.fixture(scope="module")
def wine_host(unzipped, tmp_path_factory):
    if shutil.which(MINGW) is None:
        pytest.skip(f"{MINGW} (Debian: gcc-mingw-w64-x86-64) not installed")
    wine = shutil.which("wine64") or shutil.which("wine")
    if wine is None:
        pytest.skip("wine (Debian: wine64) not installed")
    dll = unzipped / "binaries" / "win64" / "TubeGas.dll"
    assert dll.is_file(), "the FMU has no win64 binary although mingw-w64 is installed"
    exe = compile_native_host(tmp_path_factory.mktemp("gas_winhost"), cc=MINGW, source=HOST)
    env = {**os.environ, "WINEPREFIX": str(tmp_path_factory.mktemp("gas_wineprefix")), "WINEDEBUG": "-all",
           "WINEDLLOVERRIDES": "mscoree,mshtml="}
    return [wine, exe, dll, native_guid(unzipped)], env


@pytest.fixture(scope="module")
def aarch64_host(unzipped, tmp_path_factory):
    """The host for aarch64 under qemu-user, with the FMU's aarch64-linux binary (or, from
    a build without that platform, its sources/ compiled with the build's flags)."""
    qemu = shutil.which("qemu-aarch64")
    if shutil.which(AARCH64) is None or qemu is None:
        pytest.skip(f"{AARCH64} (Debian: gcc-aarch64-linux-gnu) or qemu-aarch64 (qemu-user) not installed")
    d = tmp_path_factory.mktemp("gas_aarch64")
    shipped = sorted(unzipped.glob("binaries/aarch64-linux/TubeGas.so"))
    if shipped:
        lib = shipped[0]
    else:
        from tubefold.fmu_src.native.build import PLATFORMS, compile_shared_library

        sources = sorted((unzipped / "sources").glob("*.c"))
        lib = compile_shared_library(sources, d / "TubeGas.so", include_dirs=[unzipped / "sources"], cc=AARCH64,
                                     flags=PLATFORMS[0].flags)
    exe = compile_native_host(d, cc=AARCH64, source=HOST)
    return [qemu, "-L", "/usr/aarch64-linux-gnu", exe, lib, native_guid(unzipped)]


def parse_cases(lines):
    statuses, messages, pending = {}, {}, []
    for line in lines:
        kind, _, rest = line.partition(" ")
        if kind == "log":
            pending.append(rest)
        elif kind == "case":
            name, status = rest.split()
            statuses[name], messages[name], pending = int(status), pending, []
    return statuses, messages


def rows(lines, kind):
    return [[float(x) for x in line.split()[1:]] for line in lines if line.startswith(kind + " ")]


def _host_run(cmd, env=None):
    """{"cases": lines, ("cs", thermal, supply): rows, ("me", thermal, supply): rows} of a
    host's ``all`` (its runs are RUNS)."""
    out, key, lines = {}, "cases", []
    for line in run_native_host(cmd, "all", env=env) + ["section end 0 0"]:
        if line.startswith("section "):
            out[key] = lines if key == "cases" else rows(lines, key[0])
            _, kind, thermal, supply = line.split()
            key, lines = (kind, int(thermal), int(supply)), []
        else:
            lines.append(line)
    assert [k[1:] for k in out if k[0] == "cs"] == [r[:2] for r in RUNS]
    return out


@pytest.fixture(scope="module")
def linux_runs(linux_host):
    return _host_run(linux_host)


def _params(thermal, supply):
    return gas_parameters(thermal=thermal, **(TABLE if supply == 0 else {}))


def test_cases_give_the_readmes_statuses(linux_runs):
    statuses, messages = parse_cases(linux_runs["cases"])
    assert statuses == STATUS
    for name, status in statuses.items():
        if status != OK and name != "me_derivatives_m_negative":  # (its message came with the states)
            assert messages[name] and all(m.split()[0] == str(status) for m in messages[name]), (name, messages)


@pytest.mark.parametrize("thermal,supply,steps,h", RUNS)
def test_cosimulation_in_c_is_the_library_step(linux_runs, thermal, supply, steps, h):
    params = _params(thermal, supply)
    lib = gas_volume(params)
    st, t, worst = lib.start(params["V"]), 0.0, 0.0
    got = linux_runs[("cs", thermal, supply)]
    assert len(got) == steps and all(r[0] == OK for r in got)
    regimes = set()
    for k, row in enumerate(got, 1):
        hk = h * (1.0 + 0.5 * math.sin(k))
        v = 0.0039 * (1.0 + 0.02 * math.sin(k / 37.0) + 0.3 * min(k, 400) / 400.0)
        st = lib.advance(st, t, hk, st.V, v)
        t += hk
        want = (t, st.p, st.p_abs, st.T, st.m, st.mdot, st.U, st.work)
        floors = (0, st.p_abs, 0, 0, 0, 0, 0, 1e-12 * abs(st.U))
        worst = max(worst, *(abs(g - w) / max(abs(w), f, 1e-300) for g, w, f in zip(row[1:], want, floors)))
        regimes.add(int(row[-1]))
    assert worst <= 1e-12, worst
    assert regimes == ({1, 2, 3} if supply == 1 else {0})


@pytest.mark.parametrize("thermal", [0, 1])
@pytest.mark.parametrize("supply", [0, 1])
def test_model_exchange_in_c_is_energy_rates(linux_runs, thermal, supply):
    lib = gas_volume(_params(thermal, supply))
    got = linux_runs[("me", thermal, supply)]
    assert len(got) >= 90
    for status, t, m, U, W, V, dV, dm, dU, dW, p, p_abs, T, mdot, z1, z2 in got:
        assert status == OK
        want_dm, want_dU = lib.energy_rates(t, m, U, V, dV)
        p_lib = (lib.gas.gamma - 1.0) * U / V if lib.adiabatic else m * lib.gas.R * lib.temperature / V
        assert p_abs == p_lib and mdot == dm and dW == p_lib * dV
        assert abs(dm - want_dm) <= 1e-12 * abs(want_dm)
        assert abs(dU - want_dU) <= 1e-12 * (abs(want_dm * lib.gas.cp * lib.supply.temperature) + abs(p_lib * dV))
        assert p == p_lib - lib.ambient_pressure
        if supply == 1:
            assert (z1, z2) == (p_abs - lib.supply.critical_pressure, lib.supply.pressure - p_abs)
        else:
            assert (z1, z2) == (1.0, 1.0)


def _ulps(a: float, b: float) -> int:
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0
    ia, ib = (struct.unpack("<q", struct.pack("<d", x))[0] for x in (a, b))
    if (ia < 0) != (ib < 0):
        return abs(ia) + abs(ib)
    return abs(ia - ib)


def _same_as_linux(linux_runs, other, what: str) -> None:
    assert parse_cases(other["cases"])[0] == STATUS, what
    worst = 0
    for key, got in other.items():
        if key == "cases":
            continue
        want = linux_runs[key]
        assert len(got) == len(want), (what, key)
        for g, w in zip(got, want):
            assert g[0] == w[0], (what, key)
            worst = max(worst, *(_ulps(x, y) for x, y in zip(g[1:], w[1:])))
    assert worst <= 8, (what, worst)


def test_win64_dll_under_wine_is_the_linux_binary(linux_runs, wine_host):
    cmd, env = wine_host
    _same_as_linux(linux_runs, _host_run(cmd, env), "win64 under Wine")


def test_aarch64_binary_under_qemu_is_the_x86_64_binary(linux_runs, aarch64_host):
    _same_as_linux(linux_runs, _host_run(aarch64_host), "aarch64-linux under qemu-user")
