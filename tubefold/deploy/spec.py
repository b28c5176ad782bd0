"""The spec of a design study (a TOML file) and its cases.

::

    [study]
    name = "pressure-damping-segments"

    [run]                         # the same for every case
    # engine = "mujoco"           # "planar" (default) or "mujoco" (the scenes' [mujoco] fields)
    law = "library"               # "library", "TubeKink.fmu" or "TubeKinkNative.fmu"
    # fmu = "dist/TubeKink.fmu"   # the FMU of an FMU law (default: built for the study)
    step = 1e-3                   # communication step [s]
    until = "settled"             # "deployed" or "settled" (default: settled when damped)
    t_max = 30.0                  # [s] (default: the master's, 20 or 60 time scales)
    batch = 4                     # cases per Dask task (default: chosen by the sweep)

    [fixed]                       # scene fields held at a value (default: the paper's tube)
    radius = 0.03
    gas_model = "single"          # one control volume fed by a supply (default "constant": a step)
    supply = "mass-flow"

    [grid]                        # every combination of these
    pressure = [4000.0, 6900.0, 10000.0]           # a list of values
    damping = { from = 0.25, to = 1.0, num = 4 }   # num values evenly spaced (log = true: geometric)
    segments = { from = 3, to = 6 }                # an integer field: every integer
    supply_rate = { from = 1e-4, to = 1e-3, num = 3, log = true }   # the inflation rate [kg/s]
    gravity = [[0.0, 0.0], [0.0, -9.81]]           # a vector field: a list of vectors [m/s^2]

    [random]                      # seeded samples, each crossed with every grid point
    samples = 50
    seed = 1
    method = "latin-hypercube"    # or "monte-carlo" (independent draws)
    tip_mass = { uniform = [0.0, 0.01] }           # [low, high]
    phi0 = { normal = [1.55, 0.005] }              # [mean, standard deviation]
    partition = { choice = ["wrinkled", "minimum-energy"] }
    perturbation = { normal = [0.0, 0.002] }       # each fold's start-angle offset [rad]

The parameters are the scene's fields (:data:`tubefold.deploy.scene.FIELDS`, flat, with
their units: the geometry, the wall, the gas and its supply, the law, the loads and the
start), ``perturbation`` (the folds' start-angle offsets) among them (see
:mod:`tubefold.deploy.case`); each is in at most one of [fixed], [grid], [random].  The
gas's and gravity's: ``supply_rate`` [kg/s] (the inflation rate of a mass-flow supply)
or ``supply_table``, ``supply_pressure`` [Pa abs], ``orifice_area`` [m^2] and
``discharge_coefficient`` of an orifice supply, the residual gas ``start_pressure`` [Pa
abs] or ``start_mass`` [kg], ``ambient_pressure`` [Pa], the temperatures [K], and
``gravity`` (g_x, g_y) [m/s^2].  A scalar field takes every form; a list-valued one
(``gravity``, ``supply_table``) a list of its values in [grid], or a ``choice`` in
[random]; the perturbation a distribution in [random], each fold's offset drawn from
it.  A sampled perturbation has an offset for each fold of the case with the most folds;
a case with fewer folds takes the first ones.

Anything wrong in a spec raises :class:`SpecError` naming the field, when the spec is
read, before any case runs (and before anything is written):

* an unknown section or field, a value of the wrong type, a repeated grid value, a bad
  distribution, a run setting out of its domain;
* more than :data:`MAX_CASES` cases (counted before any case is made);
* a case the model refuses (a negative pressure or damping ratio, a radius of 0, fewer
  than 3 segments, a start angle at or past the stop pi/2, a segment too short for the
  kink): every case's model is built (:func:`tubefold.deploy.case.build_model`), and the
  message names the field whose value alone makes a case refused (``grid.pressure[0] =
  -100.0``), or the whole case when only the combination is refused;
* a sampled range the model refuses at one of its ends (``uniform``), a normal
  distribution whose mean it refuses, a choice it refuses, at any grid point.  A normal
  distribution reaches every value, so no spec keeps it inside a domain: its draws
  (fixed by the seed) are checked as every case is, and one outside the domain refuses
  the spec, naming the sample; narrow the standard deviation, or sample a uniform range.

What the model cannot tell before it runs (a case that does not deploy by t_max, or
does not settle) is a row with status "failed" and its error, not a spec error.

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

from .case import ENGINES, LAWS, PARAMETERS, Case, RunSettings, build_model, check_parameter, identity

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["SpecError", "Study", "load_spec", "parse_spec", "study_from_dict", "case_id", "METHODS",
           "MAX_CASES"]

#: Sampling methods of [random].
METHODS = ("monte-carlo", "latin-hypercube")
#: The most cases a study may have.  Each costs about 1 kB and 0.1 ms (its id, its
#: model's check) on the client before the first one runs; a larger design is several
#: studies, or a sample of the space ([random]).
MAX_CASES = 1_000_000
_SECTIONS = ("study", "run", "fixed", "grid", "random")
_STUDY_KEYS = ("name", "description")
_RUN_KEYS = ("engine", "law", "fmu", "step", "until", "t_max", "batch")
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
    """A parameter's value in its canonical type (int, float, str, a list), checked as
    the scene checks the field alone (:func:`tubefold.deploy.case.check_parameter`; what
    joins fields is checked when every case's model is built)."""
    kind = PARAMETERS[name][0]
    if kind == "int":
        _integer(where, x)
    elif kind == "float":
        x = _number(where, x)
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


def _check_count(where: str, n: int, what: str, factors: str = "") -> None:
    """SpecError if ``n`` (a count of values or cases) exceeds MAX_CASES."""
    if n > MAX_CASES:
        raise SpecError(f"{where}: {n} {what}{factors}, more than the {MAX_CASES} cases a study may have: "
                        "split it into several studies, or sample the space ([random])")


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
        if kind not in ("int", "float", "optional-float"):
            raise SpecError(f"{where}: a range {{from, to, num}} is for a number; give the values of {name} "
                            "as a list")
        if kind == "int":
            _keys(where, x, ("from", "to"))
            lo, hi = (_integer(f"{where}.{k}", x.get(k)) for k in ("from", "to"))
            if hi < lo:
                raise SpecError(f"{where}: to = {hi!r} is below from = {lo!r}")
            _check_count(where, hi - lo + 1, "values")
            values = [_value(where, name, v) for v in range(lo, hi + 1)]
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
            _check_count(f"{where}.num", num, "values")
            values = [_value(where, name, float(v))
                      for v in (np.geomspace(lo, hi, num) if log else np.linspace(lo, hi, num))]
    else:
        raise SpecError(f"{where}: must be a list of values or a table {{from, to, num}}, got {x!r}")
    seen = set()
    for v in values:
        key = json.dumps(v)  # lists (a vector, a table) too
        if key in seen:
            raise SpecError(f"{where}: the value {v!r} is repeated")
        seen.add(key)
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
    if pkind not in ("float", "optional-float") and name != "perturbation":
        raise SpecError(f"{where}: {name} takes {{choice = [values]}}")
    if len(args) != 2:
        raise SpecError(f"{where}: needs two numbers, got {args!r}")
    a, b = (_number(f"{where}[{k}]", v) for k, v in enumerate(args))
    if kind == "uniform" and not a < b:
        raise SpecError(f"{where}: needs low < high, got {args!r}")
    if kind == "normal" and not b > 0.0:
        raise SpecError(f"{where}: needs a standard deviation > 0, got {b!r}")
    return _Dist(name, kind, (a, b))


@dataclass(frozen=True)
class _Random:
    """The [random] section read: ``samples`` draws of ``dists`` by ``method``, seeded."""

    samples: int
    seed: int
    method: str
    dists: tuple

    def draw(self, folds: int) -> list[dict]:
        """The samples: one dict of parameter values per sample (``folds`` offsets for
        the perturbation)."""
        # one column of quantiles per scalar parameter, `folds` columns for the perturbation
        columns = [(d, j) for d in self.dists for j in (range(folds) if d.name == "perturbation" else [None])]
        n = self.samples
        rng = np.random.default_rng(self.seed)
        u = rng.random((n, len(columns)))
        if self.method == "latin-hypercube":  # one sample in each of n equal strata of every column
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


def _random(random: dict) -> _Random:
    """The [random] section, checked."""
    _keys("random", random, _RANDOM_KEYS + tuple(PARAMETERS))
    n = _integer("random.samples", random.get("samples"))
    if n < 1:
        raise SpecError(f"random.samples: must be >= 1, got {n!r}")
    _check_count("random.samples", n, "samples")
    if "seed" not in random:
        raise SpecError("random.seed: required (an integer: the samples must be reproducible)")
    seed = _integer("random.seed", random["seed"])
    if seed < 0:
        raise SpecError(f"random.seed: must be >= 0, got {seed!r}")
    method = random.get("method", "monte-carlo")
    if method not in METHODS:
        raise SpecError(f"random.method: must be one of {', '.join(METHODS)}; got {method!r}")
    dists = tuple(_distribution(f"random.{k}", k, v) for k, v in random.items() if k not in _RANDOM_KEYS)
    if not dists:
        raise SpecError("random: names no parameter to sample")
    return _Random(n, seed, method, dists)


# ------------------------------------------------------------------ the model's domain
def _refusal(params: dict) -> Optional[str]:
    """The model's reason to refuse the parameters (None: it takes them)."""
    try:
        build_model(params)
    except ValueError as exc:
        return str(exc)
    return None


def _show(x) -> str:
    """A value as a message shows it (lists of numbers to 6 digits)."""
    if isinstance(x, list):
        return "[" + ", ".join(_show(v) for v in x) + "]"
    return f"{x:.6g}" if isinstance(x, float) and len(repr(x)) > 8 else repr(x)


def _probe(value, dist: _Dist, folds: int):
    """A distribution's probe value as the parameter takes it (the same offset at each
    of ``folds`` folds for the perturbation)."""
    return [value] * folds if dist.name == "perturbation" else value


def _check_ranges(rnd: _Random, grid_cases: list[dict]) -> None:
    """Every sampled range's ends, normal mean and choice, put into each grid point (the
    other sampled fields at their defaults) that the model takes: SpecError naming the
    distribution if the model refuses one."""
    defaults = {d.name: PARAMETERS[d.name][1] for d in rnd.dists}
    points = [p for p in ({**g, **defaults} for g in grid_cases) if _refusal(p) is None]
    for d in rnd.dists:
        where = f"random.{d.name}.{d.kind}"
        if d.kind == "uniform":
            probes = [(f"low = {d.args[0]!r}", d.args[0]), (f"high = {d.args[1]!r}", d.args[1])]
            why = "the range must lie inside the domain"
        elif d.kind == "normal":
            probes = [(f"mean = {d.args[0]!r}", d.args[0])]
            why = "the mean must lie inside the domain"
        else:
            probes = [(f"[{k}] = {v!r}", v) for k, v in enumerate(d.args)]
            why = "every choice must lie inside the domain"
        for text, value in probes:
            for p in points:
                msg = _refusal({**p, d.name: _probe(value, d, p["segments"] - 1)})
                if msg is not None:
                    raise SpecError(f"{where}: {text} is outside the model's domain: {msg} ({why}; "
                                    "nothing was run)")


def _check_cases(params: list[dict], sources, alternatives, hints: dict) -> None:
    """Build every case's model; SpecError if the model refuses one.  ``sources(i)``:
    the (parameter, spec label) pairs the spec sets in case i; ``alternatives(name,
    value)``: other values of that parameter to try.  The message names the spec's
    values of a refused case any one of which, changed alone, makes a case the model
    takes (one value outside its domain, or the values of a refused combination), else
    the whole case."""
    refused = [(i, msg) for i, p in enumerate(params) if (msg := _refusal(p)) is not None]
    if not refused:
        return
    found: dict = {}  # (the spec's values that make a case refused) -> (parameter, the model's message)
    for i, msg in refused[:200]:  # enough to name what is wrong, bounded in cost
        p = params[i]
        fixes = tuple((label, _show(p[name])) for name, label in sources(i)
                      if any(_refusal({**p, name: alt}) is None for alt in alternatives(name, p[name])))
        if fixes:
            found.setdefault(fixes, (next(n for n, lab in sources(i) if lab == fixes[0][0]), msg))
    tail = f"{len(refused)} of {len(params)} cases refused; nothing was run"

    def said(fixes) -> str:  # changing any one of these values alone makes the case one the model takes
        return " with ".join(f"{label} = {value}" for label, value in fixes)

    if found:
        (fixes, (name, msg)), *rest = found.items()
        also = ""
        if rest:
            also = "; also " + ", ".join(said(f) for f, _ in rest[:3])
            also += f" and {len(rest) - 3} more" if len(rest) > 3 else ""
        raise SpecError(f"{said(fixes)} is outside the model's domain: {msg}{hints.get(name, '')} ({tail}{also})")
    i, msg = refused[0]
    given = ", ".join(f"{label} = {_show(params[i][name])}" for name, label in sources(i))
    raise SpecError(f"case {i} ({given}): the model refuses it: {msg} ({tail})")


# ---------------------------------------------------------------------------- the spec
def _run_settings(run: dict, base_dir: Path) -> tuple[RunSettings, Optional[Path], Optional[int]]:
    _keys("run", run, _RUN_KEYS)
    engine = run.get("engine", "planar")
    if engine not in ENGINES:
        raise SpecError(f"run.engine: must be one of {', '.join(ENGINES)}; got {engine!r}")
    law = run.get("law", "library")
    if law not in LAWS:
        raise SpecError(f"run.law: must be one of {', '.join(LAWS)}; got {law!r}")
    if engine == "mujoco" and law == "TubeKink.fmu":
        raise SpecError("run.law: MuJoCo's plugin hosts native FMUs: 'library' (a Python callback) or "
                        "'TubeKinkNative.fmu'")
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
    return RunSettings(law=law, step=step, until=until, t_max=t_max, engine=engine), fmu, batch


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
    rnd = _random(random) if random else None
    n_samples = rnd.samples if rnd else 1
    sizes = [len(v) for v in axes.values()]
    factors = [f"{k} {len(v)}" for k, v in axes.items()] + ([f"{n_samples} samples"] if rnd else [])
    _check_count("grid x random" if axes and rnd else "grid" if axes else "random", math.prod(sizes) * n_samples,
                 "cases", f" ({' x '.join(factors)})")
    combos = list(itertools.product(*(range(n) for n in sizes)))
    grid_cases = [{**base, **{k: axes[k][j] for k, j in zip(axes, combo)}} for combo in combos]
    # the perturbation's length: the most folds any case can have (a case takes its own folds' offsets)
    dists = {d.name: d for d in rnd.dists} if rnd else {}
    seg = axes.get("segments") or (list(dists["segments"].args) if "segments" in dists else [base["segments"]])
    folds = max(seg) - 1
    if rnd:
        _check_ranges(rnd, grid_cases)
    samples = rnd.draw(folds) if rnd else [{}]
    params = []
    for g in grid_cases:
        for smp in samples:
            p = {**g, **smp}
            if "perturbation" in smp:
                p["perturbation"] = smp["perturbation"][:max(p["segments"] - 1, 0)]
            params.append(p)
    ranged = {k for k, v in grid.items() if isinstance(v, dict)}

    def sources(i: int) -> list:
        combo, j = combos[i // n_samples], i % n_samples
        return ([(k, f"fixed.{k}") for k in fixed]
                + [(k, f"grid.{k}" if k in ranged else f"grid.{k}[{c}]") for k, c in zip(axes, combo)]
                + [(k, f"random.{k} (sample {j})") for k in dists])

    def alternatives(name: str, value) -> list:
        default = PARAMETERS[name][1]
        others = [v for v in axes.get(name, ())[:8] if v != value]
        return others + ([list(default) if isinstance(default, tuple) else default] if default != value else [])

    hints = {k: ("; a normal distribution reaches every value: narrow its standard deviation, or sample a "
                 "uniform range inside the domain") for k, d in dists.items() if d.kind == "normal"}
    _check_cases(params, sources, alternatives, hints)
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
