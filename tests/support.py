"""Helpers shared by the test modules (no test module imports another).

* `read_reference(file, **where)`: the rows of a reference CSV in tests/data (written
  by the scripts in tests/reference from the mpmath references), as dicts of strings;
* `rel_error(got, want)`: the relative error of a result against a reference value;
* TubeKink.fmu: value references, the library reference of its outputs, `assert_close`,
  `unzip_fmu` and `FMUInstance` (an fmpy FMU2Slave with its log messages);
* `FMU`, `open_fmu(path)`: the project's one fmpy loader (tubefold.deploy.fmu);
* TubeKinkNative.fmu: `NATIVE_VR` (value references), `native_joint_law` (the library's
  law for the FMU's parameters), `compile_native_host` / `run_native_host` (the C
  master tests/native_host/host.c, natively or with mingw-w64 for Wine),
  `native_guid`;
* TubeGas.fmu: `GAS_CASES` (the tests' parameter sets), `gas_parameters` (the FMU's
  defaults and changes), `gas_volume` (the library's ControlVolume of them),
  `gas_start_values`.
"""
from __future__ import annotations

import csv
from functools import lru_cache
from pathlib import Path

import numpy as np
from mpmath import mp, mpf

from tubefold.deploy.fmu import FMU

DATA = Path(__file__).resolve().parent / "data"

__all__ = ["DATA", "read_reference", "rel_error", "FMU", "open_fmu", "FMU_OUTPUTS", "FMU_DEFAULTS", "FMU_RTOL",
           "FMI2_DISCARD", "FMI2_ERROR", "fmu_value_references", "kink_law", "fmu_reference", "assert_close",
           "unzip_fmu", "FMUInstance", "NATIVE_VR", "NATIVE_OUTPUTS", "native_joint_law", "native_outputs",
           "compile_native_host", "aarch64_runner", "within_ulps", "AARCH64_CC", "run_native_host", "native_guid",
           "HOST_C", "GAS_CASES", "gas_parameters", "gas_volume", "gas_start_values"]

#: Digits of the mpmath arithmetic that compares a result with a reference string.
_COMPARE_DPS = 40


@lru_cache(maxsize=None)
def _rows(path: Path) -> tuple[dict[str, str], ...]:
    with open(path, encoding="utf-8") as fh:
        return tuple(csv.DictReader(line for line in fh if line.strip() and not line.startswith("#")))


def read_reference(file: str, **where) -> list[dict[str, str]]:
    """The rows of tests/data/``file`` (comment lines start with '#'), optionally only
    those whose columns equal ``where`` (compared as floats: ``lam=46.0``, or as strings
    for string values: ``partition="straight"``)."""
    rows = _rows(DATA / file)
    for key, value in where.items():
        if isinstance(value, str):
            rows = tuple(r for r in rows if r[key] == value)
        else:
            rows = tuple(r for r in rows if r[key] != "" and float(r[key]) == value)
    return [dict(r) for r in rows]


def _is_mp(value) -> bool:
    return isinstance(value, (str, mpf))


def rel_error(got, want):
    """|got - want| / |want|: 0 where got == want (also 0 == 0), inf where only want is 0.

    With floats or arrays: in float64, elementwise (a float for scalars, an ndarray
    for arrays).  With a reference string (the tables' 25 digits) or an mpf on either
    side, or sequences of them: in mpmath (at least 40 digits), as floats."""
    if _is_mp(want) or _is_mp(got):
        with mp.workdps(max(mp.dps, _COMPARE_DPS)):
            a = got if isinstance(got, mpf) else mpf(got if isinstance(got, str) else float(got))
            b = want if isinstance(want, mpf) else mpf(want if isinstance(want, str) else float(want))
            if a == b:
                return 0.0
            return float(abs(a - b) / abs(b)) if b != 0 else float("inf")
    if not isinstance(want, np.ndarray) and np.ndim(want) and _is_mp(np.ravel(np.asarray(want, dtype=object))[0]):
        return np.array([rel_error(g, w) for g, w in zip(np.ravel(got), np.ravel(np.asarray(want, dtype=object)))])
    a, b = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    same = a == b
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(same, 0.0, np.abs(a - b) / np.where(same, 1.0, np.abs(b)))
    return float(out) if out.ndim == 0 else out


def open_fmu(path: str | Path, unzipdir: str | Path | None = None) -> FMU:
    """The FMU at ``path`` read and extracted once (into ``unzipdir`` if given), by the
    project's one fmpy loader (tubefold.deploy.fmu.FMU): ``.slave(name, messages=list)``
    and ``.model(...)`` instantiate it, ``.initialize(instance, reals, integers)`` sets
    start values by name, ``FMU.release(instance)`` frees it, ``.close()`` removes the
    extracted files."""
    return FMU(path, unzipdir)


# ----------------------------------------------------------------------------- TubeKink.fmu
# Helpers of the FMU tests (test_fmu_fmpy, test_fmu_errors, test_fmu_libcosim, ...):
# value references from the one table of FMU variables, the library's reference values of
# the FMU's outputs, and FMU2Slave instances through fmpy.

#: the FMUs' outputs, in value-reference order (V and dV_dphi after the parameters)
FMU_OUTPUTS = ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi", "V", "dV_dphi")
#: the default parameters of the FMU (the paper's experiment)
FMU_DEFAULTS = dict(p=6900.0, R0=0.03, L=1.38, partition=0, phi_reg=1e-3)
#: relative tolerance of the FMU against the library (with an absolute floor, see assert_close)
FMU_RTOL = 1e-9
FMI2_DISCARD, FMI2_ERROR = 2, 3


def fmu_value_references() -> dict[str, int]:
    """{name: value reference} of the variables of both FMUs of the kink model (the one
    table of fmu_src/models/TubeKink/variables.py)."""
    from tubefold.fmu_src.models.TubeKink.variables import VARIABLES

    return {v.name: v.value_reference for v in VARIABLES}


@lru_cache(maxsize=None)
def kink_law(p: float, R0: float, L: float, partition: int, method: str = "table"):
    """tubefold.KinkLaw of the tube (p [Pa], R0 [m], L [m]) and partition code, cached."""
    from tubefold.fmu_src.models.TubeKink.variables import PARTITIONS
    from tubefold import KinkLaw, Tube

    return KinkLaw(Tube(radius=R0, length=L, pressure=p), PARTITIONS[partition], method=method)


def fmu_reference(phi, p=6900.0, R0=0.03, L=1.38, partition=0, phi_reg=1e-3, method="table") -> dict:
    """The FMU's outputs from the library, made here from tubefold.KinkLaw (p > 0): the
    law at |phi|, the ramp up to phi_reg, the symmetries (M, M*, dV/dphi odd; the rest
    even); V of both halves, dV/dphi = -2 M / p of the law (no ramp, Eq. 51)."""
    import math

    law = kink_law(p, R0, L, partition, method)
    phi = np.asarray(phi, dtype=float)
    x = np.abs(phi)
    mw = p * math.pi * R0 ** 3 / 2.0
    m_law = law.moment_factor(x)
    m_reg = law.moment_factor(phi_reg)
    ramp = x <= phi_reg
    ms = np.where(ramp, m_reg * x / phi_reg, m_law)
    dms = np.where(ramp, m_reg / phi_reg, law.stiffness(x) / mw)
    scale = ms / m_law  # 1 off the ramp
    return {
        "M": np.sign(phi) * mw * ms,
        "M_star": np.sign(phi) * ms,
        "Q": law.force(x) * scale,
        "Q_star": law.force_factor(x) * scale,
        "delta": law.end_displacement(x),
        "dM_dphi": mw * dms,
        "V": 2.0 * law.volume(x),
        "dV_dphi": np.where(phi < 0.0, 1.0, -1.0) * 2.0 * law.moment(x) / p,
    }


def assert_close(got, ref, names=FMU_OUTPUTS, rtol=FMU_RTOL) -> None:
    """got[n] equals ref[n] within rtol (relative, with an absolute floor of rtol times
    the largest |ref[n]|, for zero crossings) for each output name n, and is finite."""
    for n in names:
        g, r = np.asarray(got[n], dtype=float), np.asarray(ref[n], dtype=float)
        assert np.all(np.isfinite(g)), n
        np.testing.assert_allclose(g, r, rtol=rtol, atol=rtol * float(np.max(np.abs(r))), err_msg=n)


def unzip_fmu(fmu: Path, directory: Path):
    """(model description, unzip directory) of ``fmu`` extracted into ``directory`` (by the loader)."""
    f = FMU(fmu, unzipdir=directory)
    return f.model_description, f.directory


class FMUInstance:
    """An fmpy FMU2Slave of TubeKink.fmu (``.s``), instantiated by the loader with logging on:
    ``messages`` collects (status, text) of every log message.  ``params`` are set in
    initialization mode (``partition`` with fmi2SetInteger), then ``phi``; ``init``:
    leave initialization mode.  ``guid``: instead of the model description's;
    ``messages``: the list to collect into (it survives a failed instantiation)."""

    def __init__(self, unzipped, name="s", init=True, phi=None, guid=None, messages=None, **params):
        md, d = unzipped
        self.vr = fmu_value_references()
        self.out = [self.vr[n] for n in FMU_OUTPUTS]
        self.messages: list[tuple[int, str]] = [] if messages is None else messages
        self.s = FMU(d).slave(name, messages=self.messages, logging=True, guid=guid or md.guid)
        self.start(params, phi, init)

    def start(self, params, phi=None, init=True) -> None:
        s = self.s
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        reals = {k: v for k, v in params.items() if k != "partition"}
        if reals:
            s.setReal([self.vr[k] for k in reals], list(reals.values()))
        if "partition" in params:
            s.setInteger([self.vr["partition"]], [params["partition"]])
        if phi is not None:
            s.setReal([self.vr["phi"]], [phi])
        if init:
            s.exitInitializationMode()

    def outputs(self) -> list[float]:
        """All outputs now (getReal), checked finite."""
        out = self.s.getReal(self.out)
        assert all(np.isfinite(out)), out
        return out

    def step(self, phi: float, t: float = 0.0, h: float = 1e-3) -> dict[str, float]:
        """setReal(phi) + doStep (must succeed) + the outputs."""
        self.s.setReal([self.vr["phi"]], [phi])
        self.s.doStep(t, h)
        return dict(zip(FMU_OUTPUTS, self.outputs()))

    def assert_discard(self, t: float = 0.0) -> None:
        """doStep returns fmi2Discard (fmpy raises) and the outputs stay finite."""
        import pytest
        from fmpy.fmi1 import FMICallException

        with pytest.raises(FMICallException) as e:
            self.s.doStep(t, 1e-3)
        assert e.value.status == FMI2_DISCARD
        self.outputs()

    def one_error(self, *words: str) -> str:
        """Exactly one fmi2Error message was logged since the last check, and it holds
        every one of ``words``; returns it and clears the messages."""
        errors = [m for st, m in self.messages if st == FMI2_ERROR]
        assert len(errors) == 1, self.messages
        for w in words:
            assert w in errors[0], (w, errors[0])
        self.messages.clear()
        return errors[0]

    def close(self) -> None:
        self.s.terminate()
        self.s.freeInstance()


# ---------------------------------------------------------------------------- TubeKinkNative.fmu
ROOT = Path(__file__).resolve().parents[1]
HOST_C = ROOT / "tests" / "native_host" / "host.c"
NATIVE_VR = fmu_value_references()  # both FMUs are made from the model's one table
NATIVE_OUTPUTS = FMU_OUTPUTS


@lru_cache(maxsize=None)
def native_joint_law(partition: int, p: float = 6900.0, R0: float = 0.03, L: float = 1.38,
                     phi_reg: float = 1e-3):
    """tubefold.joint.JointLaw.from_tube of the FMU's parameters (default pressure p): the
    reference of its outputs, bit for bit."""
    from tubefold.joint import JointLaw
    from tubefold.tube import Tube

    from tubefold.fmu_src.models.TubeKink.variables import partition_name

    return JointLaw.from_tube(Tube(radius=R0, length=L, pressure=p), partition_name(partition), phi_reg)


def native_outputs(law, phi: float, p: float | None = None) -> list[float]:
    """The FMU's outputs in NATIVE_OUTPUTS order from the library's JointLaw at (phi, p)."""
    v = law.evaluate(float(phi), p)
    return [v.moment, v.end_force, v.delta, v.moment_factor, v.force_factor, v.stiffness, v.volume, v.volume_rate]


def native_guid(unzipped: Path) -> str:
    import xml.etree.ElementTree as ET

    return ET.parse(Path(unzipped) / "modelDescription.xml").getroot().get("guid")


def compile_native_host(dest: Path, cc: str = "gcc", flags: tuple[str, ...] = (), source: Path = HOST_C) -> Path:
    """tests/native_host/host.c (or ``source``, e.g. host_fmi3.c) compiled with ``cc`` (gcc,
    or x86_64-w64-mingw32-gcc: NAME.exe) into ``dest``; AssertionError with the
    compiler's output on failure."""
    import subprocess

    from fmpy import __file__ as fmpy_file

    include = Path(fmpy_file).resolve().parent / "c-code"
    windows = "mingw" in cc
    exe = Path(dest) / (Path(source).stem + (".exe" if windows else ""))
    cmd = [cc, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", *flags, f"-I{include}", str(source), "-o", str(exe)]
    cmd += [] if windows else ["-ldl", "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0 and not res.stderr, " ".join(cmd) + "\n" + res.stderr
    return exe


AARCH64_CC = "aarch64-linux-gnu-gcc"
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")


def aarch64_runner() -> tuple[list[str] | None, str]:
    """([qemu-aarch64, -L, sysroot], "") to run aarch64-linux programs here, or (None, the
    reason they cannot run: Debian's gcc-aarch64-linux-gnu, qemu-user)."""
    import shutil

    if shutil.which(AARCH64_CC) is None:
        return None, f"{AARCH64_CC} (Debian: gcc-aarch64-linux-gnu) not installed"
    qemu = shutil.which("qemu-aarch64") or shutil.which("qemu-aarch64-static")
    if qemu is None:
        return None, "qemu-aarch64 (Debian: qemu-user) not installed"
    if not (AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").is_file():
        return None, f"no aarch64 C library in {AARCH64_SYSROOT} (Debian: libc6-arm64-cross)"
    return [qemu, "-L", str(AARCH64_SYSROOT)], ""


def within_ulps(a, b, n: int = 4) -> bool:
    """Every number of ``a`` within ``n`` ulps of the one of ``b`` (scaled by the larger)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all((x == y) | (np.abs(x - y) <= n * np.spacing(np.maximum(np.abs(x), np.abs(y))))))


def run_native_host(cmd: list, *args, env: dict | None = None, timeout: float = 300) -> list[str]:
    """Run the host (``cmd``: its command, e.g. [exe, lib, guid] or ["wine", exe, lib, guid])
    with ``args``; its stdout lines.  AssertionError if it fails."""
    import subprocess

    res = subprocess.run([*map(str, cmd), *map(str, args)], capture_output=True, text=True, env=env,
                         timeout=timeout)
    assert res.returncode == 0, f"{res.returncode}: {res.stdout[-3000:]}{res.stderr[-3000:]}"
    return res.stdout.splitlines()


# ----------------------------------------------------------------------------- TubeGas.fmu
#: the cases of the TubeGas.fmu tests: parameters beyond the FMU's defaults (an orifice
#: supply in space, isothermal, from 1 Pa)
GAS_CASES = {
    "isothermal-orifice": {},
    "adiabatic-orifice": dict(thermal=1, T0=250.0, T_s=300.0, p_ambient=101325.0, p_start=101325.0, p_s=250000.0,
                              A=1.2e-5, Cd=0.9),
    "isothermal-table": {"supply": 0, "n_table": 4, "t_table[1]": 0.0, "t_table[2]": 0.01, "t_table[3]": 0.02,
                         "t_table[4]": 0.05, "mdot_table[1]": 1e-3, "mdot_table[2]": 3e-3, "mdot_table[3]": 3e-3,
                         "mdot_table[4]": 0.0},
    "adiabatic-table-air": {"thermal": 1, "supply": 0, "R": 287.05, "n_table": 3, "t_table[1]": -0.01,
                            "t_table[2]": 0.004, "t_table[3]": 0.03, "mdot_table[1]": 2e-3, "mdot_table[2]": 5e-4,
                            "mdot_table[3]": 4e-3, "m_start": 2e-6, "T_s": 320.0},
    "adiabatic-constant-monatomic": dict(thermal=1, supply=0, gamma=5.0 / 3.0, R=2077.1, T0=300.0, p_start=50.0),
}


def gas_parameters(**over) -> dict:
    """The parameters (and the input V) of TubeGas.fmu: its defaults, then ``over``."""
    from tubefold.fmu_src.models.TubeGas.variables import VARIABLES

    out = {v.name: v.start for v in VARIABLES if v.causality == "parameter" or v.name == "V"}
    unknown = set(over) - set(out)
    assert not unknown, unknown
    out.update(over)
    return out


def gas_volume(params: dict):
    """tubefold.gas.ControlVolume of TubeGas.fmu's parameters (``gas_parameters``): the
    library model the FMU must equal."""
    from tubefold import gas
    from tubefold.fmu_src.models.TubeGas.variables import THERMAL_MODELS

    g = gas.GasProperties("fmu-gas", params["R"], params["gamma"])
    if params["supply"] == 0:
        pts = [(params[f"t_table[{i}]"], params[f"mdot_table[{i}]"]) for i in range(1, params["n_table"] + 1)]
        supply = gas.MassFlowSupply(pts, temperature=params["T_s"])
    else:
        supply = gas.OrificeSupply(params["p_s"], params["T_s"], params["A"], params["Cd"], gas=g)
    start = {"start_mass": params["m_start"]} if params["m_start"] > 0 else {"start_pressure": params["p_start"]}
    return gas.ControlVolume(g, THERMAL_MODELS[params["thermal"]], supply, ambient_pressure=params["p_ambient"],
                             temperature=params["T0"], **start)


def gas_start_values(params: dict) -> tuple[dict, dict]:
    """(reals, integers) of ``params`` for FMU.initialize."""
    integers = {k: v for k, v in params.items() if k in ("thermal", "supply", "n_table")}
    return {k: v for k, v in params.items() if k not in integers}, integers
