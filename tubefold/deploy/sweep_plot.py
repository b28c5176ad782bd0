"""Pictures of a design study's results (PNG at 150 dpi in 256 colours; needs
matplotlib, the 'plots' extra).

The quantities (:data:`QUANTITIES`, those the table has values of): the deployment
time, the settling time (studies run until settled), the peak moment of the clamp's
reaction (the base moment), the tip speed at the deployment and, with a gas model, the
gas supplied, each in its unit (:data:`tubefold.deploy.store.UNITS`).

* ``vs_<name>.png`` for each varied parameter: every quantity of every case against
  that parameter, a curve through the cases that differ in that parameter only,
  coloured by another varied parameter (the one with the fewest values; the legend
  gives its values with their unit).  The per-fold perturbation is drawn against its
  RMS over the folds, gravity against |g|, a name (the partition, the supply) or a
  supply table as categories.  Against a parameter whose effect is a power law
  (:data:`POWER_LAW`: with a constant pressure the times scale as p^(-1/2), the moments
  as p, the speeds as p^(1/2); the supply's rate, pressure and orifice set the
  inflation's rate), both axes are logarithmic, so a power law is a straight line;
  against the residual gas (:data:`LOG_X`, given over decades) the x axis is.
* ``overview.png``: all of these panels, a row per quantity.
* ``histogram.png`` for a study with random samples (Monte Carlo): the distribution of
  each quantity over the cases, counted in whole cases.

Failed cases have no measured values and are left out (their number is in the titles).
"""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Optional

import numpy as np

from .store import UNITS, ResultStore

__all__ = ["plot_study", "study_figures", "log_axes", "save_png", "QUANTITIES", "POWER_LAW", "LOG_X", "DPI"]

#: The measured columns drawn, with their names: (column, name).
QUANTITIES = (("deploy_time", "deployment time"), ("settle_time", "settling time"),
              ("peak_base_moment", "peak base moment"), ("tip_speed", "tip speed at deployment"),
              ("gas_mass_supplied", "gas supplied"))
#: Parameters against which the quantities follow power laws: log-log axes.
POWER_LAW = frozenset({"pressure", "radius", "segment_length", "areal_density", "supply_rate", "supply_pressure",
                       "orifice_area"})
#: Parameters given over decades: a log x axis.
LOG_X = frozenset({"start_pressure", "start_mass"})
#: Resolution of every picture [dots per inch].
DPI = 150
_NAMES = {"damping": "damping ratio zeta", "perturbation": "perturbation RMS", "gravity": "|gravity|",
          "start_pressure": "residual gas pressure", "start_mass": "residual gas mass",
          "supply_rate": "inflation rate (supply_rate)"}


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RuntimeError("sweep-plot needs matplotlib: pip install 'tubefold[plots]'") from None
    return plt


def _unit(name: str) -> str:
    """The unit of a column as written after a value ('' for none)."""
    unit = UNITS.get(name, "")
    return "" if unit in ("", "1") else unit


def _label(name: str, text: Optional[str] = None) -> str:
    """An axis label: the name and [unit]."""
    unit = _unit(name)
    return (text or _NAMES.get(name, name)) + (f" [{unit}]" if unit else "")


def _key(v):
    """A value as a dict key or a set member (lists as tuples)."""
    return tuple(_key(x) for x in v) if isinstance(v, list) else v


def _axis(rows: list[dict], name: str):
    """x values of a parameter (RMS for the perturbation, the norm of another vector,
    positions for a name or a table) and the tick labels of a categorical one (else
    None)."""
    values = [r[name] for r in rows]
    if name == "perturbation":
        return np.array([math.sqrt(np.mean(np.square(v))) if v else 0.0 for v in values]), None
    if any(isinstance(v, list) for v in values):
        return np.array([math.hypot(*v) if v else 0.0 for v in values]), None
    if any(isinstance(v, str) for v in values):
        labels = sorted({v for v in values})
        return np.array([labels.index(v) for v in values], dtype=float), labels
    return np.array(values, dtype=float), None


def _colour_by(rows: list[dict], varied: list[str], name: str) -> Optional[str]:
    """The other varied scalar parameter with the fewest distinct values."""
    others = [v for v in varied if v != name and v != "perturbation"]
    return min(others, key=lambda v: len({_key(r[v]) for r in rows}), default=None)


def _level_text(by: str, level) -> str:
    unit = _unit(by)
    if isinstance(level, tuple):
        value = "[" + ", ".join(f"{x:g}" for x in level) + "]"
    else:
        value = level if isinstance(level, str) else f"{level:g}"
    return f"{by} = {value}" + (f" {unit}" if unit else "")


def _log_ticks(minor: bool):
    """A log axis' tick formatter: plain numbers (%g); at the minor ticks, every one on an
    axis shorter than half a decade, 2, 3 and 5 up to 1.2 decades, 2 and 5 up to two
    decades, none beyond."""
    from matplotlib.ticker import Formatter

    class LogTicks(Formatter):
        def __call__(self, x, pos=None):
            if not minor:
                return f"{x:g}"
            lo, hi = sorted(self.axis.get_view_interval())
            decades = math.log10(hi / lo) if lo > 0 else math.inf
            mantissa = round(x / 10.0 ** math.floor(math.log10(x) + 1e-9), 6)
            shown = (2.0, 3.0, 5.0) if decades <= 1.2 else (2.0, 5.0)
            if decades > 2.0 or (decades > 0.5 and mantissa not in shown):
                return ""
            return f"{x:g}"

    return LogTicks()


def log_axes(ax, x: bool = True, y: bool = True) -> None:
    """Make the x and/or y axis of ``ax`` logarithmic, its ticks labelled as plain
    numbers (%g), also at the minor ticks of a short axis."""
    for axis, on, scale in ((ax.xaxis, x, ax.set_xscale), (ax.yaxis, y, ax.set_yscale)):
        if on:
            scale("log")
            axis.set_major_formatter(_log_ticks(minor=False))
            axis.set_minor_formatter(_log_ticks(minor=True))


def _panel(ax, rows: list[dict], varied: list[str], name: str, key: str, label: str) -> None:
    """One parameter's panel: a curve through the cases that differ in ``name`` only
    (when each has one point per x; else points), coloured by another varied parameter."""
    ok = [r for r in rows if r[key] is not None]
    x, ticks = _axis(ok, name)
    y = np.array([r[key] for r in ok], dtype=float)
    by = _colour_by(ok, varied, name)
    rest = [v for v in varied if v not in (name, "perturbation")]
    levels = sorted({_key(r[by]) for r in ok}) if by is not None else [None]
    cmap = _pyplot().get_cmap("viridis")
    groups: dict = {}
    for i, r in enumerate(ok):
        groups.setdefault(tuple(_key(r[v]) for v in rest), []).append(i)
    labelled = set()
    for key_values, idx in groups.items():
        idx = np.array(idx)
        level = key_values[rest.index(by)] if by is not None else None
        k = levels.index(level)
        colour = cmap(k / max(len(levels) - 1, 1)) if by is not None else "tab:blue"
        order = idx[np.argsort(x[idx], kind="stable")]
        line = np.unique(x[idx]).size == idx.size and idx.size > 1  # one point per x: a curve
        text = None
        if by is not None and level not in labelled and len(levels) <= 8:
            labelled.add(level)
            text = _level_text(by, level)
        ax.plot(x[order], y[order], "o-" if line else "o", ms=3.5, lw=0.8, alpha=0.85, color=colour, label=text)
    if labelled:
        ax.legend(fontsize=7)
    if ticks is not None:
        ax.set_xticks(range(len(ticks)), ticks)
    if (name in POWER_LAW or name in LOG_X) and x.size and np.all(x > 0):
        log_axes(ax, x=True, y=name in POWER_LAW and bool(np.all(y > 0)))
    ax.set_xlabel(_label(name))
    ax.set_ylabel(label)
    ax.grid(alpha=0.3, which="both")


def _histogram(ax, rows: list[dict], key: str, label: str) -> None:
    """The distribution of one quantity over the cases; the counts are whole cases."""
    from matplotlib.ticker import MaxNLocator

    y = np.array([r[key] for r in rows if r[key] is not None], dtype=float)
    ax.hist(y, bins=max(5, min(40, int(math.sqrt(y.size)) + 1)), color="tab:blue", alpha=0.8)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(label)
    ax.set_ylabel("cases")
    unit = _unit(key)
    sd = np.std(y, ddof=1) if y.size > 1 else 0.0
    ax.set_title(f"{y.size} cases: mean {np.mean(y):.6g} {unit}, sd {sd:.3g} {unit}", fontsize=9)


def study_figures(results: str) -> dict:
    """The study's figures (module docstring), not yet written: file name -> matplotlib
    Figure (the caller closes them)."""
    plt = _pyplot()
    store = ResultStore(results)
    meta = store.meta()
    rows = store.load().to_pylist()
    if not rows:
        raise ValueError(f"{results} has no rows to plot")
    varied = list(meta.get("varied", []))
    failed = sum(r["status"] != "ok" for r in rows)
    shown = [(k, _label(k, name)) for k, name in QUANTITIES if k in rows[0] and any(r[k] is not None for r in rows)]
    title = f"{meta['name']}: {len(rows)} cases" + (f", {failed} failed (not shown)" if failed else "")
    figures: dict = {}
    cols = min(len(shown), 2)
    nrows = math.ceil(len(shown) / cols)

    def grid(height: float):
        fig, axes = plt.subplots(nrows, cols, figsize=(5.0 * cols, height * nrows), squeeze=False)
        for ax in list(axes.flat)[len(shown):]:
            ax.set_visible(False)
        fig.suptitle(title, fontsize=10)
        return fig, axes.flat

    for name in varied:
        fig, axes = grid(3.6)
        for ax, (key, label) in zip(axes, shown):
            _panel(ax, rows, varied, name, key, label)
        figures[f"vs_{name}.png"] = fig
    if varied:
        fig, axes = plt.subplots(len(shown), len(varied), figsize=(3.6 * len(varied), 2.8 * len(shown)),
                                 squeeze=False)
        for i, (key, label) in enumerate(shown):
            for j, name in enumerate(varied):
                _panel(axes[i][j], rows, varied, name, key, label)
        fig.suptitle(title, fontsize=10)
        figures["overview.png"] = fig
    if meta.get("monte_carlo"):
        fig, axes = grid(3.4)
        for ax, (key, label) in zip(axes, shown):
            _histogram(ax, rows, key, label)
        figures["histogram.png"] = fig
    return figures


def plot_study(results: str, out_dir: Optional[str] = None) -> list[Path]:
    """Write the study's PNGs (module docstring) into ``out_dir`` (default:
    ``RESULTS/plots`` for a local store); returns their paths."""
    store = ResultStore(results)
    if out_dir is None and not store.is_local:
        raise ValueError(f"{results} is not a local directory: give the plots' --out")
    figures = study_figures(results)
    out = Path(out_dir if out_dir is not None else Path(store.root, "plots"))
    out.mkdir(parents=True, exist_ok=True)
    plt = _pyplot()
    paths = []
    for name, fig in figures.items():
        fig.tight_layout()
        save_png(fig, out / name)
        plt.close(fig)
        paths.append(out / name)
    return paths


def save_png(fig, path: Path) -> None:
    """Write ``fig`` as a PNG at :data:`DPI`, in 256 colours (a quarter of the bytes of
    the full-colour image, no visible change in line plots; Pillow comes with
    matplotlib)."""
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    image = Image.open(buf).convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    image.save(path, format="png", optimize=True, dpi=(DPI, DPI))
