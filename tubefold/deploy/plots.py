"""Pictures of a z-fold deployment (matplotlib, the 'plots' extra): the tube's shapes
at several instants (:func:`plot_shapes`), the histories (:func:`plot_histories`: the
fold angles, moments, pressure and base reaction, the energy book) and an animation
(:func:`write_gif`).  150 dpi; the titles are wrapped to the figure's width."""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from .recorder import Deployment

__all__ = ["plot_shapes", "plot_histories", "write_gif"]

DPI = 150


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise RuntimeError("the pictures need matplotlib: pip install 'tubefold[plots]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _title(fig, text: str, width_in: float, fontsize: float = 10) -> None:
    """A suptitle wrapped to the figure's width (about 0.55 fontsize points a character)."""
    chars = max(40, int(width_in * 72 / (0.55 * fontsize)) - 4)
    lines = []
    for part in text.split("\n"):
        lines += textwrap.wrap(part, chars) or [""]
    fig.suptitle("\n".join(lines), fontsize=fontsize)


def _limits(d: Deployment):
    pts = d.chain.points(d.psi[:: max(1, d.psi.shape[0] // 400)])
    pts = np.concatenate([pts, d.chain.points(d.psi[-1])[None]], axis=0)
    pad = 2 * d.zfold.radius + 0.03
    x0, x1 = pts[..., 0].min() - pad, pts[..., 0].max() + pad
    y0, y1 = pts[..., 1].min() - pad, pts[..., 1].max() + pad
    return (min(x0, -0.08), x1), (y0, y1)


def _draw(ax, d: Deployment, i: int, lims, colors) -> None:
    z = d.zfold
    P = d.chain.points(d.psi[i])
    deployed = d.zero_times <= d.t[i] + 1e-15
    ax.fill([-0.06, 0.0, 0.0, -0.06], [-0.07, -0.07, 0.07, 0.07], color="0.55", hatch="///", ec="0.3", lw=0.6)
    for k in range(z.segments):
        ax.plot(P[k:k + 2, 0], P[k:k + 2, 1], color=colors[k], lw=5, solid_capstyle="round", alpha=0.85)
    for j in range(z.folds):
        ax.plot(*P[j + 1], "o", ms=4.5, mfc="white" if not deployed[j] else "tab:green", mec="k", mew=0.7)
    if z.tip_mass > 0:
        ax.plot(*P[-1], "s", ms=5, color="k")
    if z.has_gravity:
        g = np.asarray(z.gravity) / math.hypot(*z.gravity)
        size = 0.1 * (lims[0][1] - lims[0][0])
        x, y = lims[0][1] - 1.2 * size, lims[1][1] - 1.2 * size
        ax.annotate("", xy=(x + 0.5 * size * g[0], y + 0.5 * size * g[1]), xytext=(x - 0.5 * size * g[0],
                    y - 0.5 * size * g[1]), arrowprops={"arrowstyle": "-|>", "color": "tab:red"})
        ax.text(x + 0.15 * size, y, "g", fontsize=8, color="tab:red")
    ax.set_xlim(*lims[0])
    ax.set_ylim(*lims[1])
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)


def _snapshot_times(d: Deployment, panels: int) -> np.ndarray:
    """``panels`` instants from 0 to the deployment time; a run to the settled state:
    half as many more, evenly, up to its end."""
    end = d.deploy_time if math.isfinite(d.deploy_time) else d.t[-1]
    if d.until != "settled":
        return np.linspace(0.0, end, panels)
    return np.concatenate([np.linspace(0.0, end, panels), np.linspace(end, d.t[-1], panels // 2 + 1)[1:]])


def _describe(d: Deployment, label: str) -> str:
    z = d.zfold
    gas = {"constant": f"p = {z.pressure:g} Pa from t = 0",
           "single": f"gas: {z.species}, {z.thermal}, {z.supply} supply",
           "segments": f"gas per segment: {z.species}, {z.thermal}, {z.supply} supply"}[z.gas_model]
    grav = f", gravity {tuple(z.gravity)} m/s^2" if z.has_gravity else ""
    return (f"z-fold deployment through {label}: {z.segments} segments x {z.segment_length} m, "
            f"R0 = {1e3 * z.radius:g} mm, {gas}{grav}, {z.partition} partition "
            f"(o fold, filled once it has reached phi = 0; segment 1 clamped)")


def plot_shapes(d: Deployment, path: Path, label: str, panels: int = 8) -> Path:
    """The tube at ``panels`` instants (more after the deployment of a settled run)."""
    plt = _pyplot()
    z = d.zfold
    lims = _limits(d)
    colors = plt.get_cmap("viridis")(np.linspace(0.05, 0.9, z.segments))
    times = _snapshot_times(d, panels)
    panels = times.size
    cols = 4
    rows = int(math.ceil(panels / cols))
    w, hgt = lims[0][1] - lims[0][0], lims[1][1] - lims[1][0]
    width = 13.0
    fig, axes = plt.subplots(rows, cols, figsize=(width, width / cols * rows * hgt / w + 1.3), dpi=DPI,
                             sharex=True, sharey=True, squeeze=False, layout="constrained")
    for k, (ax, t) in enumerate(zip(axes.flat, times)):
        i = int(np.argmin(np.abs(d.t - t)))
        _draw(ax, d, i, lims, colors)
        deployed = int(np.sum(d.zero_times <= d.t[i] + 1e-15))
        title = f"t = {1e3 * d.t[i]:.1f} ms,  {deployed}/{z.folds} folds deployed"
        if d.until == "settled" and deployed == z.folds:
            title = f"t = {1e3 * d.t[i]:.1f} ms,  max |phi| = {float(np.max(np.abs(d.phi[i]))):.3f} rad"
            if k == panels - 1 and d.settled:
                title += ": settled"
        ax.set_title(title, fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    for ax in axes.flat[panels:]:
        ax.set_visible(False)
    text = _describe(d, label)
    if d.until == "settled":
        end = (f"settled (every |phi - phi_eq| <= {d.settle_tol:g} rad for good) at {d.settle_time:.3f} s"
               if d.settled else f"NOT settled by {d.t[-1]:.3f} s")
        text += (f"\njoint damping zeta = {z.damping:g} (c = {z.damping_coefficient:.4g} N m s/rad): "
                 f"deployed at {d.deploy_time:.3f} s, {end}")
    _title(fig, text, width)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_histories(d: Deployment, path: Path) -> Path:
    """Fold angles, moments, the pressure and the base reaction, the energy book."""
    plt = _pyplot()
    z = d.zfold
    fig, (a1, a2, a3, a4, a5) = plt.subplots(5, 1, figsize=(10, 15), dpi=DPI, sharex=True, layout="constrained")
    t = 1e3 * d.t
    colors = plt.get_cmap("tab10")(np.arange(z.folds) % 10)
    for j in range(z.folds):
        a1.plot(t, d.phi[:, j], color=colors[j], lw=1.3, label=f"fold {j + 1}")
        a2.plot(t, d.moments[:, j], color=colors[j], lw=1.1)
        if math.isfinite(d.zero_times[j]):
            a1.plot(1e3 * d.zero_times[j], 0.0, "o", color=colors[j], ms=5)
    a1.axhline(0, color="k", lw=0.6)
    for y in (math.pi / 2, -math.pi / 2):
        a1.axhline(y, color="0.4", lw=0.6, ls="--")
    a1.set_ylabel(r"kink angle $\phi$ [rad]")
    a1.legend(fontsize=8, ncol=min(z.folds, 10), loc="upper center", framealpha=0.9)
    a1.set_title("fold angles (dots: each fold reaches phi = 0; dashed: the stops, folded flat)", fontsize=9)
    a2.set_ylabel("fold moment M [N m]")
    a2.axhline(0, color="k", lw=0.6)
    a2.set_title("the folds' law moments (odd in phi, acting to straighten)", fontsize=9)
    a3.plot(t, d.pressure[:, 0] / 1e3, color="tab:red", lw=1.3, label="gauge pressure p [kPa]")
    a3.set_ylabel("p [kPa]")
    a3.set_title("the pressure" + (" (the gas)" if z.has_gas else " (constant from t = 0)"), fontsize=9)
    if d.gas is not None:
        a3r = a3.twinx()
        a3r.plot(t, 1e3 * d.gas["mass"], color="tab:blue", lw=1.0, label="gas mass [g]")
        a3r.set_ylabel("gas mass [g]", color="tab:blue")
    b = d.base
    a4.plot(t, b[:, 0], lw=1.0, label="F_x [N]")
    a4.plot(t, b[:, 1], lw=1.0, label="F_y [N]")
    a4.set_ylabel("base force [N]")
    a4r = a4.twinx()
    a4r.plot(t, b[:, 2], color="k", lw=1.0, label="M [N m]")
    a4r.plot(t, 2 * d.wrinkling_moment(), color="tab:red", lw=0.8, ls="--", label="2 M_w(p): collapse at the clamp")
    a4r.plot(t, -2 * d.wrinkling_moment(), color="tab:red", lw=0.8, ls="--")
    a4r.set_ylabel("base moment [N m]")
    a4.legend(fontsize=8, loc="upper left")
    a4r.legend(fontsize=8, loc="upper right")
    a4.set_title("the clamp's reaction on the tube (moment about the root)", fontsize=9)
    a5.plot(t, d.kinetic, lw=1.4, label="kinetic T")
    a5.plot(t, d.pressure_work(), lw=1.0, ls="--", label=r"pressure work $\int p\,dV$")
    if np.any(d.damping_work):
        a5.plot(t, d.damping_work, lw=1.2, label="dampers D")
    if z.has_gravity:
        a5.plot(t, d.gravity_energy(), lw=1.0, label="gravity dU")
    if np.any(d.dissipated):
        a5.plot(t, d.dissipated, lw=1.0, label="impacts L")
    a5.set_ylabel("energy [J]")
    a5.set_xlabel("t [ms]")
    a5.legend(fontsize=8, loc="center right")
    a5r = a5.twinx()
    scale = float(np.max(np.abs(d.pressure_work()))) or 1.0
    a5r.semilogy(t[1:], np.maximum(np.abs(d.balance()[1:]) / scale, 1e-16), color="0.45", lw=0.8)
    a5r.set_ylabel("|balance| / max W_p", color="0.35")
    a5.set_title("the energy book: T + D + L + dU_g = W_p + W_ramp", fontsize=9)
    text = f"z-fold deployment, h = {d.step:g} s, deploy time {d.deploy_time * 1e3:.3f} ms"
    if d.until == "settled":
        text += ", " + (f"settled at {d.settle_time * 1e3:.1f} ms" if d.settled else "NOT settled")
    _title(fig, text, 10.0)
    fig.savefig(path)
    plt.close(fig)
    return path


def write_gif(d: Deployment, path: Path, label: str, frames: int = 90) -> Path:
    """An animation of the deployment (Pillow)."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    lims = _limits(d)
    colors = plt.get_cmap("viridis")(np.linspace(0.05, 0.9, d.zfold.segments))
    w, hgt = lims[0][1] - lims[0][0], lims[1][1] - lims[1][0]
    fig, ax = plt.subplots(figsize=(5.6, 5.0 * hgt / w + 0.8), dpi=80)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.06, top=0.94)
    end = d.deploy_time if d.until != "settled" else d.t[-1]
    times = np.linspace(0.0, end, frames)

    def frame(k):
        ax.clear()
        i = int(np.argmin(np.abs(d.t - times[k])))
        _draw(ax, d, i, lims, colors)
        ax.set_title(f"z-fold deployment through {label}, t = {1e3 * d.t[i]:6.1f} ms", fontsize=9)
        return []

    FuncAnimation(fig, frame, frames=frames).save(str(path), writer=PillowWriter(fps=15))
    plt.close(fig)
    return path
