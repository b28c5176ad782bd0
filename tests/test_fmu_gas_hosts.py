"""TubeGas.fmu in a plain C host (tests/native_host/gas_host.c, FMI 2.0, no Python in the
process): x86_64 Linux against the library, the win64 DLL under Wine and the
aarch64-linux binary under qemu-user against x86_64.

- ``cases``: the gas's bad inputs, each on a fresh instance, give the statuses the
  FMU's README promises, each fmi2Error and fmi2Discard with its message;
- ``cs``: co-simulation runs through the three regimes of the orifice (choked, subsonic,
  shut) and over the mass-flow table, both thermal models: every output within 1e-12 of
  ControlVolume.advance (x86_64);
- ``me``: the model-exchange grid of states and inputs against energy_rates (x86_64);
- Wine and aarch64 (the FMU's binaries/aarch64-linux, under qemu-user): the same
  statuses, and every number within 8 ulp of x86_64's (the platforms' libm may round
  log1p and expm1 differently; the steps do not amplify it; measured: Wine 4 ulp, aarch64
  identical).

- sources/ rebuilt by fmpy's build with its defaults gives the shipped outputs bit for
  bit; the host and sources/ run clean under ASan/UBSan and valgrind.

Tests that need a missing tool skip with the reason.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from support import (AARCH64_CC, aarch64_runner, compile_native_host, gas_parameters, gas_volume, native_guid,
                     run_native_host, within_ulps)

ROOT = Path(__file__).resolve().parents[1]
HOST = ROOT / "tests" / "native_host" / "gas_host.c"
MINGW = "x86_64-w64-mingw32-gcc"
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
    """The host for aarch64 under qemu-user, with the FMU's aarch64-linux binary."""
    runner, why = aarch64_runner()
    if runner is None:
        pytest.skip(why)
    lib = unzipped / "binaries" / "aarch64-linux" / "TubeGas.so"
    assert lib.is_file(), "the FMU has no aarch64-linux binary although the cross compiler is installed"
    exe = compile_native_host(tmp_path_factory.mktemp("gas_aarch64"), cc=AARCH64_CC, source=HOST)
    return [*runner, exe, lib, native_guid(unzipped)]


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


def _same_as_linux(linux_runs, other, what: str) -> None:
    assert parse_cases(other["cases"])[0] == STATUS, what
    for key, got in other.items():
        if key == "cases":
            continue
        want = linux_runs[key]
        assert len(got) == len(want), (what, key)
        assert [g[0] for g in got] == [w[0] for w in want], (what, key)  # the statuses
        assert within_ulps([g[1:] for g in got], [w[1:] for w in want], 8), (what, key)


def test_win64_dll_under_wine_is_the_linux_binary(linux_runs, wine_host):
    cmd, env = wine_host
    _same_as_linux(linux_runs, _host_run(cmd, env), "win64 under Wine")


def test_aarch64_binary_under_qemu_is_the_x86_64_binary(linux_runs, aarch64_host):
    _same_as_linux(linux_runs, _host_run(aarch64_host), "aarch64-linux under qemu-user")


# ---------------------------------------------------------------------------- sources/, sanitizers, valgrind
def test_sources_rebuild_with_fmpys_defaults(tubegas_fmus, unzipped, tmp_path):
    """sources/ alone (no binaries) builds with fmpy.build.build_platform_binary and its
    defaults (gnu99, no -ffp-contract flag: strict_fp.h keeps the roundings), and the
    rebuilt FMU gives the shipped one's outputs bit for bit in fmpy, in co-simulation
    (choked, subsonic, shut) and model exchange."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed (fmpy.build.build_platform_binary needs it)")
    from fmpy.build import build_platform_binary

    from support import FMU

    d = tmp_path / "src"
    shutil.copytree(unzipped, d)
    shutil.rmtree(d / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build")
    shipped, rebuilt = FMU(unzipped), FMU(d)
    names = [shipped.vr[n] for n in ("p", "p_abs", "T", "m", "mdot", "U", "W")]
    for thermal in (0, 1):
        a, b = shipped.slave("shipped"), rebuilt.slave("rebuilt")
        for f, s in ((shipped, a), (rebuilt, b)):
            f.initialize(s, integers={"thermal": thermal})
        for k in range(1, 2001):
            for s in (a, b):
                s.setReal([shipped.vr["V"]], [0.0039 * (1.0 + 0.3 * min(k, 400) / 400.0)])
                s.doStep(1e-3 * (k - 1), 1e-3)
            assert a.getReal(names) == b.getReal(names), (thermal, k)
        for s in (a, b):
            FMU.release(s)


def _sanitized_host(unzipped, tmp_path):
    from tubefold.fmu_src.native.build import fmi_include_dir

    san = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", "-O1", "-std=c99"]
    src = sorted(str(p) for p in (unzipped / "sources").glob("*.c"))
    lib, exe = tmp_path / "TubeGas.so", tmp_path / "gas_host"
    res = subprocess.run(["gcc", *san, "-shared", "-fPIC", f"-I{unzipped / 'sources'}", f"-I{fmi_include_dir()}",
                          *src, "-o", str(lib), "-lm"], capture_output=True, text=True)
    if res.returncode != 0 and "asan" in res.stderr:
        pytest.skip(f"gcc has no AddressSanitizer runtime here: {res.stderr.strip()[:200]}")
    assert res.returncode == 0, res.stderr
    subprocess.run(["gcc", *san, f"-I{fmi_include_dir()}", str(HOST), "-o", str(exe), "-ldl", "-lm"], check=True)
    return exe, lib


def test_host_runs_clean_under_asan_ubsan(unzipped, tmp_path):
    """sources/ and the C host built with AddressSanitizer (leaks included) and UBSan: the
    cases, the co-simulation runs and the model-exchange grids report nothing."""
    exe, lib = _sanitized_host(unzipped, tmp_path)
    run = subprocess.run([str(exe), str(lib), native_guid(unzipped), "all"], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0 and "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, \
        run.stderr[-3000:]


def test_host_runs_clean_under_valgrind(linux_host):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    run = subprocess.run(["valgrind", "-q", "--error-exitcode=9", "--leak-check=full", *map(str, linux_host), "all"],
                         capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0 and not run.stderr.strip(), run.stderr[-3000:]
