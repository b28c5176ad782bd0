"""The spec of a design study (a TOML file) and its cases.

::

    [study]
    name = "pressure-damping-segments"

    [run]                         # the same for every case
    law = "library"               # "library", "TubeKink.fmu" or "TubeKinkNative.fmu"
    # fmu = "dist/TubeKink.fmu"   # the FMU of an FMU law (default: built for the study)
    step = 1e-3                   # communication step [s]
    until = "settled"             # "deployed" or "settled" (default: settled when damped)
    t_max = 30.0                  # [s] (default: the master's, 20 or 60 time scales)
    batch = 4                     # cases per Dask task (default: chosen by the sweep)

    [fixed]                       # ZFold fields held at a value (default: the paper's tube)
    radius = 0.03

    [grid]                        # every combination of these
    pressure = [4000.0, 6900.0, 10000.0]           # a list of values
    damping = { from = 0.25, to = 1.0, num = 4 }   # num values evenly spaced (log = true: geometric)
    segments = { from = 3, to = 6 }                # an integer field: every integer

    [random]                      # seeded samples, each crossed with every grid point
    samples = 50
    seed = 1
    method = "latin-hypercube"    # or "monte-carlo" (independent draws)
    tip_mass = { uniform = [0.0, 0.01] }           # [low, high]
    phi0 = { normal = [1.55, 0.005] }              # [mean, standard deviation]
    partition = { choice = ["wrinkled", "minimum-energy"] }
    perturbation = { normal = [0.0, 0.002] }       # each fold's start-angle offset [rad]

The parameters are the fields of :class:`ZFold`, ``perturbation`` (the folds'
start-angle offsets) among them (see :mod:`tubefold.deploy.case`); each is in at most one of [fixed], [grid], [random].
Anything wrong in a spec (an unknown section or field, a value of the wrong type, a
repeated grid value, a bad distribution, a run setting out of its domain) raises
:class:`SpecError` naming the field, when the spec is read, before any case runs.  A
case whose parameters the model rejects (a segment too short for the kink, a start
angle past the law's domain) is not a spec error: it runs, and fails as a row.

A case's id is the first 16 hex digits of the SHA-256 of its parameters and run
settings as canonical JSON (:func:`case_id`): the same case has the same id in every
study, and a resumed sweep knows what it has done.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from statistics import NormalDist
from typing import Optional

import numpy as np

from .case import LAWS, PARAMETERS, Case, RunSettings, check_parameter, identity

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["SpecError", "Study", "load_spec", "parse_spec", "study_from_dict", "case_id", "METHODS"]

#: Sampling methods of [random].
METHODS = ("monte-carlo", "latin-hypercube")
_SECTIONS = ("study", "run", "fixed", "grid", "random")
_STUDY_KEYS = ("name", "description")
_RUN_KEYS = ("law", "fmu", "step", "until", "t_max", "batch")
_RANDOM_KEYS = ("samples", "seed", "method")
_DISTRIBUTIONS = ("uniform", "normal", "choice")


class SpecError(ValueError):
    """A spec that cannot run: the message names the field (``section.key``)."""


@dataclass(frozen=True)
class Study:
    """A study read from a spec: its ``name``, the run ``settings`` of every case, the
    FMU file ``fmu`` given for an FMU law (None: build one), ``batch`` (cases per task,
    None: the sweep chooses), the expanded ``cases`` in order, the ``varied``
    parameter names, ``monte_carlo`` (whether it has random samples), and ``source``
    (the spec's text)."""

    name: str
    settings: RunSettings
    fmu: Optional[Path]
    batch: Optional[int]
    cases: tuple
    varied: tuple
    monte_carlo: bool
    source: str

    @property
    def digest(self) -> str:
        """SHA-256 of the case ids in order: the identity of the study's set of cases."""
        return hashlib.sha256("\n".join(c.case_id for c in self.cases).encode()).hexdigest()

    def describe(self) -> str:
        """One line: name, number of cases, what varies, law and step."""
        varied = " x ".join(self.varied) or "nothing"
        return (f"study {self.name!r}: {len(self.cases)} cases ({varied} varied), law {self.settings.law}, "
                f"step {self.settings.step!r} s")


def case_id(params: dict, settings: RunSettings) -> str:
    """16 hex digits of SHA-256 of the parameters (:func:`tubefold.deploy.case.identity`:
    the first schema's fields, and a later one only where it differs from its default)
    and the run settings (canonical JSON: sorted keys, floats as their shortest
    round-tripping repr)."""
    text = json.dumps({"params": identity(params), "run": settings.identity()}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ------------------------------------------------------------------------- the values
def _number(where: str, x: object) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise SpecError(f"{where}: must be a number, got {x!r}")
    if not math.isfinite(x):
        raise SpecError(f"{where}: must be finite, got {x!r}")
    return float(x)


def _integer(where: str, x: object) -> int:
    if isinstance(x, bool) or not isinstance(x, int):
        raise SpecError(f"{where}: must be an integer, got {x!r}")
    return x


def _value(where: str, name: str, x: object):
    """A parameter's value in its canonical type (int, float, str or list of floats)."""
    kind = PARAMETERS[name][0]
    if kind == "int":
        return _integer(where, x)
    if kind == "float":
        return _number(where, x)
    try:
        return check_parameter(name, x)
    except ValueError as exc:
        raise SpecError(f"{where}: {exc}") from None


def _table(where: str, x: object) -> dict:
    if not isinstance(x, dict):
        raise SpecError(f"{where}: must be a table, got {x!r}")
    return x


def _keys(where: str, table: dict, allowed) -> None:
    for key in table:
        if key not in allowed:
            raise SpecError(f"{where}.{key}: unknown (known: {', '.join(allowed)})")


def _grid_values(where: str, name: str, x: object) -> list:
    """The values of one grid parameter: a list, or {from, to, num[, log]} (an integer
    field: {from, to}, every integer)."""
    if name == "perturbation":
        raise SpecError(f"{where}: the per-fold perturbation is sampled in [random] or fixed in [fixed], "
                        "not a grid")
    if isinstance(x, list):
        if not x:
            raise SpecError(f"{where}: the list of values is empty")
        values = [_value(f"{where}[{k}]", name, v) for k, v in enumerate(x)]
    elif isinstance(x, dict):
        kind = PARAMETERS[name][0]
        if kind == "str":
            raise SpecError(f"{where}: give the partitions as a list")
        if kind == "int":
            _keys(where, x, ("from", "to"))
            lo, hi = (_integer(f"{where}.{k}", x.get(k)) for k in ("from", "to"))
            if hi < lo:
                raise SpecError(f"{where}: to = {hi!r} is below from = {lo!r}")
            values = list(range(lo, hi + 1))
        else:
            _keys(where, x, ("from", "to", "num", "log"))
            lo, hi = (_number(f"{where}.{k}", x.get(k)) for k in ("from", "to"))
            num = _integer(f"{where}.num", x.get("num"))
            log = x.get("log", False)
            if not isinstance(log, bool):
                raise SpecError(f"{where}.log: must be true or false, got {log!r}")
            if num < 2 or not lo < hi:
                raise SpecError(f"{where}: needs num >= 2 and from < to, got {x!r}")
            if log and lo <= 0.0:
                raise SpecError(f"{where}: log spacing needs from > 0, got {lo!r}")
            values = [float(v) for v in (np.geomspace(lo, hi, num) if log else np.linspace(lo, hi, num))]
    else:
        raise SpecError(f"{where}: must be a list of values or a table {{from, to, num}}, got {x!r}")
    seen = set()
    for v in values:
        if v in seen:
            raise SpecError(f"{where}: the value {v!r} is repeated")
        seen.add(v)
    return values


# --------------------------------------------------------------------- random samples
@dataclass(frozen=True)
class _Dist:
    name: str  # the parameter
    kind: str  # uniform, normal, choice
    args: tuple

    def draw(self, u: float):
        """The value at the quantile u in [0, 1) (the inverse CDF)."""
        if self.kind == "uniform":
            lo, hi = self.args
            return lo + u * (hi - lo)
        if self.kind == "normal":
            mean, sd = self.args
            return NormalDist(mean, sd).inv_cdf(max(u, 2.0 ** -54))
        return self.args[min(int(u * len(self.args)), len(self.args) - 1)]


def _distribution(where: str, name: str, x: object) -> _Dist:
    table = _table(where, x)
    if len(table) != 1 or next(iter(table)) not in _DISTRIBUTIONS:
        raise SpecError(f"{where}: must be one of {{uniform = [low, high]}}, {{normal = [mean, sd]}}, "
                        f"{{choice = [values]}}; got {x!r}")
    kind, args = next(iter(table.items()))
    where = f"{where}.{kind}"
    if not isinstance(args, list):
        raise SpecError(f"{where}: must be a list, got {args!r}")
    pkind = PARAMETERS[name][0]
    if kind == "choice":
        if name == "perturbation":
            raise SpecError(f"{where}: the perturbation takes uniform or normal")
        if not args:
            raise SpecError(f"{where}: the list of choices is empty")
        return _Dist(name, kind, tuple(_value(f"{where}[{k}]", name, v) for k, v in enumerate(args)))
    if pkind in ("int", "str"):
        raise SpecError(f"{where}: {name} takes {{choice = [values]}}")
    if len(args) != 2:
        raise SpecError(f"{where}: needs two numbers, got {args!r}")
    a, b = (_number(f"{where}[{k}]", v) for k, v in enumerate(args))
    if kind == "uniform" and not a < b:
        raise SpecError(f"{where}: needs low < high, got {args!r}")
    if kind == "normal" and not b > 0.0:
        raise SpecError(f"{where}: needs a standard deviation > 0, got {b!r}")
    return _Dist(name, kind, (a, b))


def _samples(random: dict, folds: int) -> list[dict]:
    """The random samples: one dict of parameter values per sample."""
    _keys("random", random, _RANDOM_KEYS + tuple(PARAMETERS))
    n = _integer("random.samples", random.get("samples"))
    if n < 1:
        raise SpecError(f"random.samples: must be >= 1, got {n!r}")
    if "seed" not in random:
        raise SpecError("random.seed: required (an integer: the samples must be reproducible)")
    seed = _integer("random.seed", random["seed"])
    if seed < 0:
        raise SpecError(f"random.seed: must be >= 0, got {seed!r}")
    method = random.get("method", "monte-carlo")
    if method not in METHODS:
        raise SpecError(f"random.method: must be one of {', '.join(METHODS)}; got {method!r}")
    dists = [_distribution(f"random.{k}", k, v) for k, v in random.items() if k not in _RANDOM_KEYS]
    if not dists:
        raise SpecError("random: names no parameter to sample")
    # one column of quantiles per scalar parameter, `folds` columns for the perturbation
    columns = [(d, j) for d in dists for j in (range(folds) if d.name == "perturbation" else [None])]
    rng = np.random.default_rng(seed)
    u = rng.random((n, len(columns)))
    if method == "latin-hypercube":  # one sample in each of n equal strata of every column
        for c in range(len(columns)):
            u[:, c] = (rng.permutation(n) + u[:, c]) / n
    out = []
    for i in range(n):
        s: dict = {}
        for c, (d, j) in enumerate(columns):
            x = d.draw(float(u[i, c]))
            if j is None:
                s[d.name] = x
            else:
                s.setdefault(d.name, []).append(x)
        out.append(s)
    return out


# ---------------------------------------------------------------------------- the spec
def _run_settings(run: dict, base_dir: Path) -> tuple[RunSettings, Optional[Path], Optional[int]]:
    _keys("run", run, _RUN_KEYS)
    law = run.get("law", "library")
    if law not in LAWS:
        raise SpecError(f"run.law: must be one of {', '.join(LAWS)}; got {law!r}")
    if "step" not in run:
        raise SpecError("run.step: required (the communication step [s])")
    step = _number("run.step", run["step"])
    if not step > 0.0:
        raise SpecError(f"run.step: must be > 0, got {step!r}")
    until = run.get("until")
    if until is not None and until not in ("deployed", "settled"):
        raise SpecError(f"run.until: must be 'deployed' or 'settled', got {until!r}")
    t_max = run.get("t_max")
    if t_max is not None:
        t_max = _number("run.t_max", t_max)
        if not t_max > 0.0:
            raise SpecError(f"run.t_max: must be > 0, got {t_max!r}")
    batch = run.get("batch")
    if batch is not None and _integer("run.batch", batch) < 1:
        raise SpecError(f"run.batch: must be >= 1, got {batch!r}")
    fmu = run.get("fmu")
    if fmu is not None:
        if law == "library":
            raise SpecError("run.fmu: given, but run.law is 'library'")
        if not isinstance(fmu, str):
            raise SpecError(f"run.fmu: must be a path, got {fmu!r}")
        fmu = (base_dir / fmu).resolve()
        if not fmu.is_file():
            raise SpecError(f"run.fmu: {str(fmu)!r} is not a file")
    return RunSettings(law=law, step=step, until=until, t_max=t_max), fmu, batch


def study_from_dict(spec: dict, base_dir: str | Path = ".", source: str = "") -> Study:
    """The study of a parsed spec (the TOML's tables); ``base_dir``: where relative
    paths (run.fmu) start.  SpecError naming the field for anything wrong."""
    _keys("spec", _table("spec", spec), _SECTIONS)
    meta = _table("study", spec.get("study", {}))
    _keys("study", meta, _STUDY_KEYS)
    name = meta.get("name", "study")
    if not isinstance(name, str) or not name:
        raise SpecError(f"study.name: must be a non-empty string, got {name!r}")
    settings, fmu, batch = _run_settings(_table("run", spec.get("run", {})), Path(base_dir))
    fixed = _table("fixed", spec.get("fixed", {}))
    grid = _table("grid", spec.get("grid", {}))
    random = _table("random", spec.get("random", {}))
    owner: dict[str, str] = {}
    for section, table in (("fixed", fixed), ("grid", grid), ("random", random)):
        for key in table:
            if section == "random" and key in _RANDOM_KEYS:
                continue
            if key not in PARAMETERS:
                raise SpecError(f"{section}.{key}: unknown parameter (known: {', '.join(PARAMETERS)})")
            if key in owner:
                raise SpecError(f"{section}.{key}: already given in [{owner[key]}]")
            owner[key] = section
    base = {k: (list(d) if isinstance(d, tuple) else d) for k, (_, d) in PARAMETERS.items()}
    base.update({k: _value(f"fixed.{k}", k, v) for k, v in fixed.items()})
    axes = {k: _grid_values(f"grid.{k}", k, v) for k, v in grid.items()}
    points = [dict(zip(axes, combo)) for combo in itertools.product(*axes.values())]
    # the perturbation's length: the most folds any case can have
    seg = axes.get("segments") or ([base["segments"]] if "segments" not in random else
                                   list(_distribution("random.segments", "segments", random["segments"]).args))
    samples = _samples(random, max(seg) - 1) if random else [{}]
    params = [{**base, **p, **s} for p in points for s in samples]
    if settings.until == "settled":
        for p in params:
            if p["damping"] == 0.0:
                raise SpecError("run.until: 'settled' needs damping > 0 in every case (the undamped chain "
                                "never settles), but the study has cases with damping = 0")
    cases, seen = [], {}
    for i, p in enumerate(params):
        cid = case_id(p, settings)
        if cid in seen:  # only random draws can repeat (a grid's values are distinct)
            raise SpecError(f"random: samples {seen[cid]} and {i} are the same case; draw from wider "
                            "distributions or fewer choices")
        seen[cid] = i
        cases.append(Case(case_id=cid, index=i, params=p))
    varied = tuple(axes) + tuple(k for k in random if k not in _RANDOM_KEYS)
    return Study(name=name, settings=settings, fmu=fmu, batch=batch, cases=tuple(cases), varied=varied,
                 monte_carlo=bool(random), source=source)


def parse_spec(text: str, base_dir: str | Path = ".") -> Study:
    """The study of a spec given as TOML text."""
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"spec: not valid TOML: {exc}") from None
    return study_from_dict(spec, base_dir, source=text)


def load_spec(path: str | Path) -> Study:
    """The study of the spec file ``path`` (TOML); relative paths in it start at its
    directory."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SpecError(f"spec {str(p)!r}: cannot read: {exc.strerror}") from None
    return parse_spec(text, p.parent)
