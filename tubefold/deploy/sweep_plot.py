"""Pictures of a design study's results (PNG; needs matplotlib, the 'plots' extra).

For each varied parameter, ``time_vs_<name>.png``: the deployment time and (when the
study has any) the settling time of every case against that parameter, coloured by
another varied parameter; the per-fold perturbation is drawn against its RMS over the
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
    ok = [r for r in rows if r[key] is not None]
    x, ticks = _axis(ok, name)
    y = np.array([r[key] for r in ok], dtype=float)
    by = _colour_by(ok, varied, name)
    if by is None:
        ax.plot(x, y, "o", ms=4, color="tab:blue")
    else:
        levels = sorted({r[by] for r in ok})
        cmap = _pyplot().get_cmap("viridis")
        for k, level in enumerate(levels):
            sel = np.array([r[by] == level for r in ok])
            order = np.argsort(x[sel], kind="stable")
            colour = cmap(k / max(len(levels) - 1, 1))
            line = len(levels) <= 8 and np.unique(x[sel]).size == x[sel].size  # one point per x: a curve
            ax.plot(x[sel][order], y[sel][order], "o-" if line else "o", ms=4, lw=0.8,
                    color=colour, label=f"{by} = {level:g}" if not isinstance(level, str) else f"{by} = {level}")
        if len(levels) <= 8:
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
