"""The paper's theory figures (Figs. 3-6) for its experiment, as PNG files.

Needs matplotlib (the 'plots' extra).  The experiment (Sec. 2): R0 = 30 mm,
L = 1.380 m; the dimensionless curves do not depend on the pressure.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .classic import (
    COLLAPSE_MOMENT_FACTOR,
    WRINKLING_MOMENT_FACTOR,
    end_displacement_factor,
    lukasiewicz_glockner_force_factor,
)
from .kink.law import KinkLaw, crossover_angle
from .tube import Tube

__all__ = ["write_figures", "EXPERIMENT"]

#: The paper's experiment (Sec. 2); 6900 Pa is one of the pressures of Fig. 4.
EXPERIMENT = Tube(radius=0.03, length=1.38, pressure=6900.0)
#: Blade width ratio of the pinch experiment, Eq. (44).
EXPERIMENT_BLADE_RATIO = 0.067

_STYLE = {
    "straight": dict(color="tab:blue", lw=1.8, label="straight partition (Fig. 8b)"),
    "wrinkled": dict(color="tab:orange", lw=1.8, label="wrinkled partition (Fig. 8c)"),
    "minimum-energy": dict(color="black", lw=1.0, ls="--", label="minimum potential energy"),
}


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise RuntimeError("the figures need matplotlib: pip install 'tubefold[plots]'") from exc
    return plt


def _kink_curves(tube: Tube, n: int = 800) -> dict[str, dict[str, np.ndarray]]:
    """phi, M*, Q*, delta* = 2 delta / L per partition, with NaN breaks at the jumps
    (phi = 1 for the straight partition, the crossover for the minimum-energy one)."""
    curves = {}
    jumps = {"straight": [1.0], "wrinkled": [], "minimum-energy": [1.0, crossover_angle()]}
    for partition in ("straight", "wrinkled", "minimum-energy"):
        law = KinkLaw(tube, partition, method="table")
        phi = np.linspace(0.0, law.phi_max, n)
        values = law.evaluate(phi, ("moment_factor", "force_factor", "end_displacement"))
        m, q = values["moment_factor"], values["force_factor"]
        d = 2.0 * values["end_displacement"] / tube.length
        for jump in jumps[partition]:  # lift the pen at the jumps
            k = np.searchsorted(phi, jump, side="right")
            phi, m, q, d = (np.insert(a, k, np.nan) for a in (phi, m, q, d))
        curves[partition] = {"phi": phi, "m": m, "q": q, "d": d}
    return curves


def _finish(ax, xlabel: str, ylabel: str, title: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def write_figures(directory: str | Path, tube: Tube = EXPERIMENT) -> list[Path]:
    """Write fig3_pinch.png, fig4_force_angle.png, fig5_force_displacement.png and
    fig6_moment_angle.png into ``directory`` (created if missing); return the paths."""
    plt = _pyplot()
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    lam = tube.slenderness
    curves = _kink_curves(tube)
    phi_lg = np.linspace(0.0, 1.0, 200)
    q_lg = lukasiewicz_glockner_force_factor(phi_lg, lam)  # Eq. (53), phi <= 1
    caption = f"L = {tube.length:g} m, R0 = {tube.radius * 1e3:g} mm (L/R0 = {lam:.4g})"
    paths = []

    kink_x = {"phi": (r"kink angle $\phi$ [rad]", (0.0, math.pi / 2)),
              "d": (r"end displacement factor $\delta^* = 2\delta/L$", (0.0, None))}
    figures = [  # file, x, y, y label, y range, title, extra curves
        ("fig4_force_angle.png", "phi", "q", r"end force factor $Q^* = Q/(p\pi R_0^2)$", (0.0, 0.55),
         "Fig. 4: end force against kink angle",
         lambda ax: ax.plot(phi_lg, q_lg, color="tab:green", lw=1.2, ls=":",
                            label="Lukasiewicz & Glockner, Eq. (53)")),
        ("fig5_force_displacement.png", "d", "q", r"end force factor $Q^*$", (0.0, 0.55),
         "Fig. 5: end force against end displacement",
         lambda ax: ax.plot(end_displacement_factor(phi_lg, lam), q_lg, color="tab:green", lw=1.2,
                            ls=":", label="Lukasiewicz & Glockner, Eqs. (1), (53)")),
        ("fig6_moment_angle.png", "phi", "m", r"moment factor $M^* = M/M_w = 2M/(p\pi R_0^3)$",
         (0.0, 4.0), "Fig. 6: moment at the kink against kink angle", _moment_bounds),
    ]
    for name, x, y, ylabel, ylim, title, extra in figures:
        fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
        for partition, c in curves.items():
            ax.plot(c[x], c[y], **_STYLE[partition])
        extra(ax)
        ax.set_ylim(*ylim)
        ax.set_xlim(*kink_x[x][1])
        _finish(ax, kink_x[x][0], ylabel, f"{title}\n{caption}")
        paths.append(_save(plt, fig, out / name))
    paths.append(_pinch_figure(plt, out / "fig3_pinch.png", tube))
    return paths


def _moment_bounds(ax) -> None:
    """The bounds of Stein & Hedgepeth on Fig. 6: wrinkles at M* = 1, collapse at 2."""
    ax.axhline(WRINKLING_MOMENT_FACTOR, color="gray", lw=1.0, ls="-.", label="$M^* = 1$: first wrinkles")
    ax.axhline(COLLAPSE_MOMENT_FACTOR, color="gray", lw=1.0, ls="--",
               label="$M^* = 2$: collapse; Lukasiewicz & Glockner, Eq. (55)")


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _pinch_figure(plt, path: Path, tube: Tube) -> Path:
    """Fig. 3: the blade pinch, Q* against delta* = delta/R0."""
    from .pinch import PinchLaw

    d = np.linspace(0.0, 1.0, 400)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    for c_star, color in ((0.0, "tab:blue"), (1.0, "tab:orange")):
        law = PinchLaw(tube, end_stiffness=c_star, blade_width=EXPERIMENT_BLADE_RATIO * tube.radius)
        ax.plot(d, law.force_factor(d), color=color, lw=1.8,
                label=f"volume solution, $C^* = {c_star:g}$, Eqs. (19)-(20)")
    law = PinchLaw(tube, blade_width=EXPERIMENT_BLADE_RATIO * tube.radius)
    ax.plot(d, law.series_force_factor(d), color="gray", lw=1.0, ls="--", label="series, Eq. (23)")
    ax.plot(d, law.contact_force_factor(d), color="tab:green", lw=1.4, ls=":",
            label=f"small-displacement contact, Eq. (43), $B/R_0 = {EXPERIMENT_BLADE_RATIO}$")
    ax.plot(d, law.estimate_force_factor(d), color="black", lw=1.0, ls="-.",
            label="estimate: contact, then volume ($C^* = 0$)")
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0.0, 1.6)
    _finish(ax, r"blade displacement $\delta^* = \delta/R_0$", r"load factor $Q^* = Q/(p\pi R_0^2)$",
            "Fig. 3: symmetric blade pinch")
    return _save(plt, fig, path)
