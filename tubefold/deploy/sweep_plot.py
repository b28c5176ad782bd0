"""Pictures of a design study's results (PNG; needs matplotlib, the 'plots' extra).

For each varied parameter, ``time_vs_<name>.png``: the deployment time and (when the
study has any) the settling time of every case against that parameter, a curve through
the cases that differ in that parameter only, coloured by another varied parameter
(the one with the fewest values); the per-fold perturbation is drawn against its RMS over the
folds.  ``overview.png``: all of these side by side.  A study with random samples
(Monte Carlo) also gets ``histogram.png``: the distributions of the two times.  Failed
cases have no time and are left out (their number is in the titles).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np

from .store import ResultStore

__all__ = ["plot_study"]

_TIMES = (("deploy_time", "deployment time [s]"), ("settle_time", "settling time [s]"))
_UNITS = {"segments": "", "radius": " [m]", "segment_length": " [m]", "pressure": " [Pa]",
          "areal_density": " [kg/m^2]", "tip_mass": " [kg]", "damping": " (zeta)", "phi0": " [rad]",
          "partition": "", "phi_reg": " [rad]", "stop_restitution": "", "perturbation": " RMS [rad]"}


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RuntimeError("sweep-plot needs matplotlib: pip install 'tubefold[plots]'") from None
    return plt


def _axis(rows: list[dict], name: str):
    """x values of a parameter (RMS for the perturbation, positions for the partition)
    and the tick labels of a categorical one (else None)."""
    if name == "perturbation":
        return np.array([math.sqrt(np.mean(np.square(r[name]))) if r[name] else 0.0 for r in rows]), None
    if name == "partition":
        labels = sorted({r[name] for r in rows})
        return np.array([labels.index(r[name]) for r in rows], dtype=float), labels
    return np.array([r[name] for r in rows], dtype=float), None


def _colour_by(rows: list[dict], varied: list[str], name: str) -> Optional[str]:
    """The other varied scalar parameter with the fewest distinct values."""
    others = [v for v in varied if v != name and v != "perturbation"]
    return min(others, key=lambda v: len({r[v] for r in rows}), default=None)


def _panel(ax, rows: list[dict], varied: list[str], name: str, key: str, label: str) -> None:
    """One parameter's panel: a curve through the cases that differ in ``name`` only
    (when each has one point per x; else points), coloured by another varied parameter."""
    ok = [r for r in rows if r[key] is not None]
    x, ticks = _axis(ok, name)
    y = np.array([r[key] for r in ok], dtype=float)
    by = _colour_by(ok, varied, name)
    rest = [v for v in varied if v not in (name, "perturbation")]
    levels = sorted({r[by] for r in ok}) if by is not None else [None]
    cmap = _pyplot().get_cmap("viridis")
    groups: dict = {}
    for i, r in enumerate(ok):
        groups.setdefault(tuple(r[v] for v in rest), []).append(i)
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
            text = f"{by} = {level}" if isinstance(level, str) else f"{by} = {level:g}"
        ax.plot(x[order], y[order], "o-" if line else "o", ms=3.5, lw=0.8, alpha=0.85, color=colour, label=text)
    if labelled:
        ax.legend(fontsize=7)
    if ticks is not None:
        ax.set_xticks(range(len(ticks)), ticks)
    ax.set_xlabel(name + _UNITS.get(name, ""))
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)


def plot_study(results: str, out_dir: Optional[str] = None) -> list[Path]:
    """Write the study's PNGs (module docstring) into ``out_dir`` (default:
    ``RESULTS/plots`` for a local store); returns their paths."""
    plt = _pyplot()
    store = ResultStore(results)
    meta = store.meta()
    rows = store.load().to_pylist()
    if not rows:
        raise ValueError(f"{results} has no rows to plot")
    if out_dir is None:
        if not store.is_local:
            raise ValueError(f"{results} is not a local directory: give the plots' --out")
        out_dir = str(Path(store.root, "plots"))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    varied = list(meta.get("varied", []))
    failed = sum(r["status"] != "ok" for r in rows)
    times = [(k, lab) for k, lab in _TIMES if any(r[k] is not None for r in rows)]
    title = f"{meta['name']}: {len(rows)} cases" + (f", {failed} failed (not shown)" if failed else "")
    paths = []
    for name in varied:
        fig, axes = plt.subplots(1, len(times), figsize=(5.0 * len(times), 3.8), squeeze=False)
        for ax, (key, label) in zip(axes[0], times):
            _panel(ax, rows, varied, name, key, label)
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        paths.append(out / f"time_vs_{name}.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    if varied:
        fig, axes = plt.subplots(len(times), len(varied), figsize=(3.6 * len(varied), 2.9 * len(times)),
                                 squeeze=False)
        for i, (key, label) in enumerate(times):
            for j, name in enumerate(varied):
                _panel(axes[i][j], rows, varied, name, key, label)
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        paths.append(out / "overview.png")
        fig.savefig(paths[-1], dpi=80)
        plt.close(fig)
    if meta.get("monte_carlo"):
        fig, axes = plt.subplots(1, len(times), figsize=(5.0 * len(times), 3.5), squeeze=False)
        for ax, (key, label) in zip(axes[0], times):
            y = np.array([r[key] for r in rows if r[key] is not None], dtype=float)
            ax.hist(y, bins=max(5, min(40, int(math.sqrt(y.size)) + 1)), color="tab:blue", alpha=0.8)
            ax.set_xlabel(label)
            ax.set_ylabel("cases")
            ax.set_title(f"mean {np.mean(y):.6g} s, sd {np.std(y, ddof=1) if y.size > 1 else 0.0:.3g} s",
                         fontsize=9)
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        paths.append(out / "histogram.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    return paths
