"""Deploy a z-folded pressurized tube: a planar chain of rigid segments whose folds are
driven by TubeKink.fmu (one FMU instance per fold, through fmpy), with the checks.

    python examples/zfold_deployment.py [--quick] [--fmu dist/TubeKink.fmu] [--out dist/zfold]
                                        [--json PATH] [--gif] [--step H] [--segments N]
                                        [--damping ZETA] [--interface model-exchange] ...

``--interface model-exchange`` drives TubeKinkNative.fmu through model exchange instead
(built into --out unless --fmu names it): the breakpoints come from its event
indicators and its branch is switched in event mode (``tubefold.deploy.MEJoints``).

The model, the joint law at phi = 0, the definition of "deployed" and the integrator are
described in the package ``tubefold.deploy``.  In short: the paper's tube (R0 = 30 mm, 1.38 m,
6900 Pa) in 6 rigid segments, the first clamped, no gravity, folded nearly flat
(|phi| = pi/2 - 0.02, alternating); the regularization ramp of the FMU at phi = 0; a
fold has deployed when its phi first reaches 0, the tube when the last fold has (the
chain is undamped, so folds swing on through straight); the flat fold |phi| = pi/2 is an
elastic stop.  The master (second order, events at the law's jumps and kinks) advances
the segments, sets phi on each fold's FMU, steps it and reads M.  The script prints and
checks:

* energy: kinetic energy = pressure work p dV summed over both halves of every fold,
  relative error below 1e-3 at the default step;
* convergence: halving the communication step changes the deployment time by at most
  0.5 % (observed order printed);
* the same deployment with the library law (tubefold.joint.JointLaw) called directly
  agrees within 1e-6;
* pressure: the deployment time scales as p^(-1/2) (M ~ p, masses fixed);
* and that the deployment time does not depend on the regularization width phi_reg
  (halved, doubled).

``--damping ZETA`` (default 0: undamped, the run and the output above) gives every fold
a viscous damper, moment -c dpsi/dt with c = 2 zeta sqrt(k J_1), k = M_w / (pi/2) and J_1
the straight chain's inertia about the first fold (``ZFold.damping_coefficient``).  The
run then goes on after the deployment until the tube has settled straight: every
|phi| <= 0.01 rad and the mechanical energy left, kinetic plus the folds' potential,
below the potential of one fold at 0.01 rad, so that no fold can leave that band again
(``tubefold.deploy.master``); it is capped at 60 time scales sqrt(J_chain / M_w), 24.6 s
for the default tube, and reports and fails if not settled by then.  The checks become:
energy (kinetic + the dampers' work = p dV, 1e-3), settled, convergence of the
deployment time on halving the step (and of the settling time, without --quick), the
library law (up to the deployment time with --quick), the p^(-1/2) scaling (exact with
zeta fixed: c ~ sqrt(p)), and phi_reg (without --quick: the deployment time, 0.5 %, and
settled every time; the settling time's change is printed, not checked: it is a
threshold on an energy that falls in steps, one per half-swing of the root fold, and the
ramp shifts that energy by about M(phi_reg) phi_reg a fold, so it moves by up to a
half-swing, about 1 %).  The pictures end with the settled tube.

Writes zfold_shapes.png (tube shapes at several instants), zfold_histories.png (fold
angles, moments and energies against time), with --gif zfold_deployment.gif; --json
PATH a summary of the main run through the FMU: deploy_time_s, energy_rel_error
(|T + D - p dV| / p dV at the end, D the energy dissipated: 0 undamped), final_phi
(rad, each fold, at the end of the run: the deployment time, or the settling time
when damped), steps (communication steps), fmu_calls (fmi2SetReal + fmi2DoStep +
fmi2GetReal calls), wall_s (wall time of that run), settle_time_s (the settling time,
null when undamped or not settled).
Exit status 0 if every check passes, 1 otherwise.  ``--quick`` (a coarser step, no GIF)
runs in a few seconds (about 13 s with --damping 0.5; a smaller zeta settles later and
takes longer); the tests use it.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # a source checkout without an installed tubefold
    sys.path.insert(0, str(ROOT))

from tubefold import PARTITIONS  # noqa: E402
from tubefold import deploy as zf  # noqa: E402
from tubefold.deploy.studies import (CONVERGENCE_TOL, ENERGY_TOL, PRESSURE_TOL,  # noqa: E402
                                     REGULARIZATION_TOL, check_damped_deployment, check_deployment)

#: communication steps [s]: the default run and --quick
DEFAULT_STEP = 5e-5
QUICK_STEP = 1e-4
class ProgressBar:
    """A one-line progress bar on stderr (updated at most 10 times a second)."""

    def __init__(self, label: str, enabled: bool, width: int = 30) -> None:
        self.label, self.enabled, self.width = label, enabled, width
        self._last = 0.0
        self._shown = False

    def __call__(self, fraction: float, t: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if fraction < 1.0 and now - self._last < 0.1:
            return
        self._last = now
        n = int(round(self.width * min(max(fraction, 0.0), 1.0)))
        sys.stderr.write(f"\r  {self.label:<28s} [{'#' * n}{'.' * (self.width - n)}] "
                         f"{100 * fraction:5.1f} %  t = {t:.4f} s")
        sys.stderr.flush()
        self._shown = True
        if fraction >= 1.0:
            sys.stderr.write("\n")
            self._shown = False


def get_fmu(path: str | None, out: Path, native: bool) -> Path:
    """--fmu, or TubeKink.fmu (TubeKinkNative.fmu when ``native``) built into ``out``."""
    if path:
        return Path(path)
    from tubefold.fmu_src.build import build_fmu

    fmu = build_fmu(out, "TubeKink", kind="native" if native else "python")
    print(f"built {fmu}")
    return fmu


def _header(z: zf.ZFold) -> None:
    print(f"z-fold: {z.segments} segments of {z.segment_length} m, R0 = {z.radius} m, p = {z.pressure:g} Pa, "
          f"{z.partition} partition, phi_reg = {z.phi_reg:g} rad")
    print(f"  segment: m = {z.segment_mass * 1e3:.3f} g (rho_A = {z.areal_density} kg/m^2), "
          f"J = {z.segment_inertia:.4e} kg m^2; tip mass {z.tip_mass} kg; M_w = {z.wrinkling_moment:.4f} N m; "
          f"law tube L = L_seg, L/R0 = {z.fold_tube.slenderness:.3f}")
    print(f"  start: |phi| = {z.phi0:.4f} rad at every fold, alternating, at rest; no gravity")


def report_damped(res: dict) -> None:
    z, d = res["zfold"], res["main"]
    ok = {True: "ok", False: "FAILED"}
    ch = res["checks"]
    quick = res["quick"]
    _header(z)
    J_last = z.segment_inertia + z.segment_mass * (0.5 * z.segment_length) ** 2 \
        + z.tip_mass * z.segment_length ** 2
    print(f"  joint damping: moment -c dpsi/dt at every fold, c = 2 zeta sqrt(k J_1) = {z.damping_coefficient:.5g} "
          f"N m s/rad with zeta = {z.damping:g}, k = M_w/(pi/2) = {z.joint_stiffness:.4f} N m/rad, J_1 = "
          f"{z.fold_inertia:.4e} kg m^2 (the straight chain about fold 1); the last fold (J = {J_last:.3e}) "
          f"sees zeta = {z.damping_coefficient / (2 * math.sqrt(z.joint_stiffness * J_last)):.3g}")
    print(f"deployment through {res['label']} (fmpy, {z.folds} instances), communication step h = {res['step']:g} s:")
    print(f"  deploy time {d.deploy_time:.6f} s (every fold has reached phi = 0; folds reach it at "
          + ", ".join(f"{x:.4f}" for x in d.zero_times) + " s)")
    E = d.mechanical_energy()[-1]
    phimax = float(np.max(np.abs(d.final_phi)))
    ratemax = float(np.max(np.abs(0.5 * d.dpsi[-1])))
    if d.settled:
        print(f"  settled at {d.settle_time:.6f} s: every |phi| <= {d.settle_tol:g} rad (largest {phimax:.2e}), "
              f"energy left T + V = {E:.3e} J <= V({d.settle_tol:g} rad) = {d.band_energy:.3e} J (no fold can leave "
              f"the band again), largest |dphi/dt| {ratemax:.3f} rad/s  [{ok[ch['settled']]}]")
    else:
        print(f"  NOT settled by t = {d.t[-1]:.4f} s (the cap): largest |phi| {phimax:.2e} rad, energy left "
              f"{E:.3e} J > V({d.settle_tol:g} rad) = {d.band_energy:.3e} J  [{ok[ch['settled']]}]")
    print("  final phi [rad]: " + ", ".join(f"{x:+.5f}" for x in d.final_phi))
    print(f"  {d.steps} communication steps ({d.event_steps} ended at events, {d.impacts} stop impacts at |phi| = pi/2), "
          f"{d.fmu_calls} FMU calls, {d.wall_s:.2f} s wall")
    e = res["energy"]
    print(f"energy: kinetic {e['kinetic_J']:.6f} J + dissipated by the dampers {e['damping_J']:.6f} J"
          + (f" + lost in the stops {e['dissipated_J']:.6f} J" if e["dissipated_J"] else "")
          + f" = {e['kinetic_J'] + e['damping_J'] + e['dissipated_J']:.6f} J, pressure work p dV "
          f"{e['pressure_work_J']:.6f} J: relative error {e['rel_error']:.2e} (tolerance {ENERGY_TOL:g})  "
          f"[{ok[ch['energy']]}]")
    print(f"  against the regularized law's own work {e['law_work_J']:.6f} J: {e['rel_error_law']:.2e} at the end, "
          f"{e['max_rel_error_law']:.2e} the largest over the run")
    c = res["convergence"]
    print("convergence with the communication step:")
    for k, (hk, T) in enumerate(zip(c["steps"], c["deploy_times"])):
        extra = f", settle time {c['settle_times'][k]:.8f} s" if "settle_times" in c and k < 2 else ""
        print(f"  h = {hk:.4g} s: deploy time {T:.8f} s{extra}")
    line = ("  deploy time, relative change on halving: " + ", ".join(f"{x:.2e}" for x in c["rel_changes"])
            + (f"; observed order {c['orders'][0]:.2f}" if c["orders"] else ""))
    if "settle_rel_change" in c:
        line += f"; settle time {c['settle_rel_change']:.2e}"
    print(line + f" (tolerance {CONVERGENCE_TOL:g})  [{ok[ch['convergence']]}]")
    lib = res["library"]
    span = "up to the deployment time" if quick else "the whole run"
    print(f"library law (tubefold.joint.JointLaw) instead of the FMU, {span}: deploy time differs by "
          f"{lib['deploy_time_rel_diff']:.1e} (relative)"
          + ("" if quick else f", settle time by {lib['settle_time_rel_diff']:.1e}")
          + f", phi by at most {lib['max_phi_diff_rad']:.1e} rad, M by {lib['max_moment_rel_diff']:.1e}  "
            f"[{ok[ch['library']]}]")
    p = res["pressure"]
    line = (f"pressure (zeta fixed: c ~ sqrt(p), the damped chain scales exactly): deploy time ratio "
            f"T(2p)/T(p) = {p['ratio']:.6f}")
    if "settle_ratio" in p:
        line += f", settle time ratio {p['settle_ratio']:.6f}"
    print(line + f"; p^(-1/2) gives {p['expected']:.6f} (deviation {p['rel_deviation']:.1e}"
          + (f" and {p['settle_rel_deviation']:.1e}" if "settle_ratio" in p else "")
          + f", tolerance {PRESSURE_TOL:g})  [{ok[ch['pressure']]}]")
    if "regularization" in res:
        r = res["regularization"]
        print("regularization width: " + ", ".join(f"phi_reg = {a:g}: {T:.7f} s / {S:.6f} s" for a, T, S in
                                                    zip(r["phi_reg"], r["deploy_times"], r["settle_times"]))
              + f" (deploy / settle); deploy time changes by at most {r['max_rel_change']:.1e} (tolerance "
                f"{REGULARIZATION_TOL:g}), settled every time  [{ok[ch['regularization']]}]")
        print(f"  the settling time changes by up to {r['settle_max_rel_change']:.1e} "
              f"({r['settle_max_rel_change'] * d.settle_time * 1e3:.0f} ms; not checked): the energy left falls in "
              f"steps, one per half-swing of the root fold ({r['half_swing'] * 1e3:.0f} ms at the end), and the ramp "
              f"moves a fold's energy near straight by about M(phi_reg) phi_reg, a few % of V({d.settle_tol:g} rad), "
              f"so the crossing moves within a half-swing")
    else:
        print("regularization width: not varied with --quick")


def report(res: dict) -> None:
    z, d = res["zfold"], res["main"]
    ok = {True: "ok", False: "FAILED"}
    ch = res["checks"]
    _header(z)
    print(f"deployment through {res['label']} (fmpy, {z.folds} instances), communication step h = {res['step']:g} s:")
    print(f"  deploy time {d.deploy_time:.6f} s (every fold has reached phi = 0; folds reach it at "
          + ", ".join(f"{x:.4f}" for x in d.zero_times) + " s)")
    print("  final phi [rad]: " + ", ".join(f"{x:+.4f}" for x in d.final_phi)
          + "  (undamped: the folds that deployed first swing on through straight)")
    print(f"  {d.steps} communication steps ({d.event_steps} ended at events, {d.impacts} stop impacts at |phi| = pi/2), "
          f"{d.fmu_calls} FMU calls, {d.wall_s:.2f} s wall")
    e = res["energy"]
    print(f"energy: kinetic {e['kinetic_J']:.6f} J, pressure work p dV {e['pressure_work_J']:.6f} J: "
          f"relative error {e['rel_error']:.2e} (tolerance {ENERGY_TOL:g})  [{ok[ch['energy']]}]")
    print(f"  against the regularized law's own work {e['law_work_J']:.6f} J: {e['rel_error_law']:.2e} at the end, "
          f"{e['max_rel_error_law']:.2e} the largest over the run")
    c = res["convergence"]
    print("convergence of the deployment time with the communication step:")
    for hk, T in zip(c["steps"], c["deploy_times"]):
        print(f"  h = {hk:.4g} s: {T:.8f} s")
    print("  relative change on halving: " + ", ".join(f"{x:.2e}" for x in c["rel_changes"])
          + f" (tolerance {CONVERGENCE_TOL:g}); observed order {c['orders'][0]:.2f}  [{ok[ch['convergence']]}]")
    ne = res["no_events"]
    print(f"  (without events at the law's jumps and kinks: {ne['deploy_times'][0]:.6f} s, "
          f"{ne['deploy_times'][1]:.6f} s at h/2, change {ne['rel_change']:.2e})")
    lib = res["library"]
    print(f"library law (tubefold.joint.JointLaw) instead of the FMU: deploy time differs by "
          f"{lib['deploy_time_rel_diff']:.1e} (relative), phi by at most {lib['max_phi_diff_rad']:.1e} rad, "
          f"M by {lib['max_moment_rel_diff']:.1e}  [{ok[ch['library']]}]")
    p = res["pressure"]
    print(f"pressure: T({p['pressures'][1]:g} Pa) / T({p['pressures'][0]:g} Pa) = {p['ratio']:.6f}, "
          f"p^(-1/2) gives {p['expected']:.6f} (deviation {p['rel_deviation']:.1e}, tolerance {PRESSURE_TOL:g}); "
          f"exponent {p['exponent']:.4f}  [{ok[ch['pressure']]}]")
    r = res["regularization"]
    print("regularization width: " + ", ".join(f"phi_reg = {a:g}: {T:.7f} s" for a, T in
                                                zip(r["phi_reg"], r["deploy_times"]))
          + f"; largest change {r['max_rel_change']:.1e} (tolerance {REGULARIZATION_TOL:g})  "
            f"[{ok[ch['regularization']]}]")


# ------------------------------------------------------------------------------ plots
def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _limits(z: zf.ZFold, d: zf.Deployment):
    chain = z.chain()
    pts = np.array([chain.points(p) for p in d.psi[:: max(1, d.psi.shape[0] // 400)]] + [chain.points(d.psi[-1])])
    pad = 2 * z.radius + 0.03
    x0, x1 = pts[..., 0].min() - pad, pts[..., 0].max() + pad
    y0, y1 = pts[..., 1].min() - pad, pts[..., 1].max() + pad
    return (min(x0, -0.08), x1), (y0, y1)


def _draw(ax, z: zf.ZFold, psi: np.ndarray, deployed: np.ndarray, lims, colors) -> None:
    chain = z.chain()
    P = chain.points(psi)
    # base: a clamp at the root of segment 1
    ax.fill([-0.06, 0.0, 0.0, -0.06], [-0.07, -0.07, 0.07, 0.07], color="0.55", hatch="///", ec="0.3", lw=0.6)
    for k in range(z.segments):
        ax.plot(P[k:k + 2, 0], P[k:k + 2, 1], color=colors[k], lw=5, solid_capstyle="round", alpha=0.85)
    for j in range(z.folds):
        ax.plot(*P[j + 1], "o", ms=4.5, mfc="white" if not deployed[j] else "tab:green", mec="k", mew=0.7)
    if z.tip_mass > 0:
        ax.plot(*P[-1], "s", ms=5, color="k")
    ax.set_xlim(*lims[0])
    ax.set_ylim(*lims[1])
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)


def _snapshot_times(d: zf.Deployment, panels: int) -> np.ndarray:
    """Undamped: ``panels`` instants from 0 to the deployment time.  A run to the settled
    state: ``panels`` of them up to the deployment time, then half as many more, evenly,
    up to the end of the run (the settled tube last)."""
    if d.until != "settled":
        return np.linspace(0.0, d.deploy_time, panels)
    return np.concatenate([np.linspace(0.0, d.deploy_time, panels),
                           np.linspace(d.deploy_time, d.t[-1], panels // 2 + 1)[1:]])


def plot_shapes(z: zf.ZFold, d: zf.Deployment, path: Path, label: str, panels: int = 8) -> Path:
    plt = _pyplot()
    lims = _limits(z, d)
    colors = plt.get_cmap("viridis")(np.linspace(0.05, 0.9, z.segments))
    times = _snapshot_times(d, panels)
    panels = times.size
    damped = d.until == "settled"
    cols = 4
    rows = int(math.ceil(panels / cols))
    w = lims[0][1] - lims[0][0]
    hgt = lims[1][1] - lims[1][0]
    fig, axes = plt.subplots(rows, cols, figsize=(13, 13 / cols * rows * hgt / w + 0.9), dpi=110,
                             sharex=True, sharey=True)
    for k, (ax, t) in enumerate(zip(axes.flat, times)):
        i = int(np.argmin(np.abs(d.t - t)))
        deployed = d.zero_times <= d.t[i] + 1e-15
        _draw(ax, z, d.psi[i], deployed, lims, colors)
        title = f"t = {1e3 * d.t[i]:.1f} ms,  {int(deployed.sum())}/{z.folds} folds deployed"
        if damped and deployed.all():
            phimax = float(np.max(np.abs(d.phi[i])))
            title = f"t = {1e3 * d.t[i]:.1f} ms,  max |phi| = {phimax:.3f} rad"
            if k == panels - 1 and d.settled:
                title += ": settled"
        ax.set_title(title, fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    title = (f"z-fold deployment through {label}: {z.segments} segments x {z.segment_length} m, "
             f"R0 = {1e3 * z.radius:g} mm, p = {z.pressure:g} Pa, {z.partition} partition "
             f"(o fold, filled once it has reached phi = 0; segment 1 clamped)")
    if damped:
        end = (f"settled (every |phi| <= {d.settle_tol:g} rad for good) at {d.settle_time:.3f} s" if d.settled
               else f"NOT settled by {d.t[-1]:.3f} s")
        title += (f"\njoint damping zeta = {z.damping:g} (c = {z.damping_coefficient:.4g} N m s/rad): "
                  f"deployed at {d.deploy_time:.3f} s, {end}")
    for ax in axes.flat[panels:]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_histories(z: zf.ZFold, d: zf.Deployment, path: Path) -> Path:
    plt = _pyplot()
    damped = d.until == "settled"
    if damped:
        fig, (a1, a2, a3, a4) = plt.subplots(4, 1, figsize=(10, 12), dpi=110, sharex=True)
    else:
        fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(10, 9.5), dpi=110, sharex=True)
    t = 1e3 * d.t
    colors = plt.get_cmap("tab10")(np.arange(z.folds))
    for j in range(z.folds):
        a1.plot(t, d.phi[:, j], color=colors[j], lw=1.3, label=f"fold {j + 1}")
        a2.plot(t, d.moments[:, j], color=colors[j], lw=1.1)
        a1.plot(1e3 * d.zero_times[j], 0.0, "o", color=colors[j], ms=5)
    for ax in (a1, a2, a3):
        for tz in d.zero_times:
            ax.axvline(1e3 * tz, color="0.6", lw=0.6, ls=":")
    a1.axhline(0, color="k", lw=0.6)
    for y in (math.pi / 2, -math.pi / 2):
        a1.axhline(y, color="0.4", lw=0.6, ls="--")
    a1.set_ylabel(r"kink angle $\phi$ [rad]  ($\psi = 2\phi$)")
    a1.legend(fontsize=8, ncol=z.folds, loc="upper center", framealpha=0.9)
    a1.set_title("fold angles (dots: each fold reaches phi = 0; dashed: the stops, folded flat)", fontsize=9)
    Mw = z.wrinkling_moment
    a2.set_ylabel("fold moment M [N m]")
    sec = a2.secondary_yaxis("right", functions=(lambda m: m / Mw, lambda s: s * Mw))
    sec.set_ylabel(r"$M^* = M/M_w$")
    a2.axhline(0, color="k", lw=0.6)
    a2.set_title("moments read from the FMUs (odd in phi, acting to straighten)", fontsize=9)
    W = d.pressure_work()
    a3.plot(t, d.kinetic, color="tab:blue", lw=1.6, label="kinetic energy T")
    if damped:
        a3.plot(t, d.damping_work, color="tab:green", lw=1.4, label="dissipated by the dampers D")
        a3.plot(t, d.kinetic + d.damping_work + d.dissipated, color="k", lw=1.0, label="T + D")
    a3.plot(t, W, color="tab:red", lw=1.0, ls="--", label=r"pressure work $p\,\Delta V$ (both halves of every fold)")
    a3.set_ylabel("energy [J]")
    (a4 if damped else a3).set_xlabel("t [ms]")
    a3.legend(fontsize=8, loc="upper left" if not damped else "center right")
    a3r = a3.twinx()
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.abs(d.kinetic + d.dissipated + d.damping_work - W) / W[-1]
    a3r.semilogy(t[1:], np.maximum(rel[1:], 1e-12), color="0.45", lw=0.8)
    a3r.set_ylabel(r"$|T - p\Delta V| / p\Delta V_{end}$" if not damped
                   else r"$|T + D - p\Delta V| / p\Delta V_{end}$", color="0.35")
    a3.set_title("energy balance", fontsize=9)
    title = f"z-fold deployment, h = {d.step:g} s, deploy time {d.deploy_time * 1e3:.3f} ms"
    if damped:
        E = d.mechanical_energy()
        a4.semilogy(t, np.maximum(E, 1e-12), color="tab:purple", lw=1.3, label="energy left T + V (kinetic + folds)")
        a4.axhline(d.band_energy, color="k", lw=0.8, ls="--",
                   label=f"V({d.settle_tol:g} rad): below it no fold can leave |phi| <= {d.settle_tol:g} rad")
        if d.settled:
            a4.axvline(1e3 * d.settle_time, color="tab:green", lw=1.0)
        a4.set_ylabel("energy [J]")
        a4.legend(fontsize=8, loc="upper right")
        a4.set_title("settling: the mechanical energy left, dissipated by the dampers", fontsize=9)
        title += (f", joint damping zeta = {z.damping:g}, "
                  + (f"settled at {d.settle_time * 1e3:.1f} ms" if d.settled else "NOT settled"))
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_gif(z: zf.ZFold, d: zf.Deployment, path: Path, label: str, frames: int = 90) -> Path:
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    lims = _limits(z, d)
    colors = plt.get_cmap("viridis")(np.linspace(0.05, 0.9, z.segments))
    w, hgt = lims[0][1] - lims[0][0], lims[1][1] - lims[1][0]
    fig, ax = plt.subplots(figsize=(5.6, 5.0 * hgt / w + 0.8), dpi=80)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.06, top=0.94)
    times = np.linspace(0.0, d.deploy_time if d.until != "settled" else d.t[-1], frames)

    def frame(k):
        ax.clear()
        i = int(np.argmin(np.abs(d.t - times[k])))
        _draw(ax, z, d.psi[i], d.zero_times <= d.t[i] + 1e-15, lims, colors)
        ax.set_title(f"z-fold deployment through {label}, t = {1e3 * d.t[i]:6.1f} ms", fontsize=9)
        return []

    anim = FuncAnimation(fig, frame, frames=frames)
    anim.save(str(path), writer=PillowWriter(fps=15))
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------- main
def build_zfold(args) -> zf.ZFold:
    return zf.ZFold(segments=args.segments, radius=args.radius, segment_length=args.segment_length,
                    pressure=args.pressure, areal_density=args.areal_density, tip_mass=args.tip_mass,
                    partition=args.partition, phi_reg=args.phi_reg, phi0=args.phi0, damping=args.damping)


def damping_ratio(text: str) -> float:
    """argparse type of --damping: a finite number >= 0."""
    try:
        return zf.check_damping_ratio(float(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}") from None


def parser() -> argparse.ArgumentParser:
    d = zf.ZFold()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"coarser step ({QUICK_STEP:g} s), no GIF: a few seconds")
    ap.add_argument("--fmu", default=None, help="an existing TubeKink.fmu or TubeKinkNative.fmu (default: build "
                    "TubeKink.fmu, or TubeKinkNative.fmu with --interface model-exchange, into --out)")
    ap.add_argument("--interface", default="co-simulation", choices=zf.INTERFACES,
                    help="drive the FMU through co-simulation (default) or model exchange (TubeKinkNative.fmu: "
                         "breakpoints from its event indicators, branch switched in event mode)")
    ap.add_argument("--out", default="dist/zfold", help="output directory (default %(default)s)")
    ap.add_argument("--json", default=None, metavar="PATH", help="write a JSON summary to PATH")
    ap.add_argument("--gif", action="store_true", help="also write an animated GIF")
    ap.add_argument("--no-plots", action="store_true", help="write no PNG")
    ap.add_argument("--step", type=float, default=None, help=f"communication step [s] (default {DEFAULT_STEP:g})")
    ap.add_argument("--segments", type=int, default=d.segments, help="number of segments (default %(default)s)")
    ap.add_argument("--segment-length", type=float, default=d.segment_length, help="[m] (default %(default)s)")
    ap.add_argument("--radius", type=float, default=d.radius, help="R0 [m] (default %(default)s)")
    ap.add_argument("--pressure", type=float, default=d.pressure, help="p [Pa] (default %(default)s)")
    ap.add_argument("--areal-density", type=float, default=d.areal_density,
                    help="wall areal density [kg/m^2] (default %(default)s)")
    ap.add_argument("--tip-mass", type=float, default=0.0, help="point mass at the free end [kg] (default 0)")
    ap.add_argument("--partition", default=d.partition, choices=PARTITIONS)
    ap.add_argument("--phi-reg", type=float, default=d.phi_reg, help="regularization width [rad] (default %(default)s)")
    ap.add_argument("--phi0", type=float, default=d.phi0, help="start angle |phi| of every fold [rad] (default %(default).4f)")
    ap.add_argument("--damping", type=damping_ratio, default=0.0, metavar="ZETA",
                    help="damping ratio zeta of the folds' viscous dampers, c = 2 zeta sqrt(k J_1) with "
                         "k = M_w/(pi/2), J_1 the straight chain's inertia about fold 1; > 0: run until the tube "
                         "has settled straight (default 0: undamped)")
    prog = ap.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None,
                      help="progress bars on stderr (default: when stderr is a terminal)")
    prog.add_argument("--no-progress", dest="progress", action="store_false")
    return ap


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    step = args.step if args.step is not None else (QUICK_STEP if args.quick else DEFAULT_STEP)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    z = build_zfold(args)
    fmu = get_fmu(args.fmu, out, native=args.interface == "model-exchange")
    def bar(label):
        return ProgressBar(label, progress)

    with zf.FMU(fmu) as opened:
        kind = zf.FMUJoints if args.interface == "co-simulation" else zf.MEJoints

        def law(zfold):
            return kind(zfold, opened)

        label = f"{fmu.name} by {args.interface}"
        if z.damping > 0.0:
            res = check_damped_deployment(z, law, step, progress_for=bar, quick=args.quick)
            res["label"] = label
            report_damped(res)
        else:
            res = check_deployment(z, law, step, progress_for=bar)
            res["label"] = label
            report(res)
    d = res["main"]
    if not args.no_plots:
        for p in (plot_shapes(z, d, out / "zfold_shapes.png", label), plot_histories(z, d, out / "zfold_histories.png")):
            print(f"wrote {p}")
        if args.gif and not args.quick:
            print(f"wrote {write_gif(z, d, out / 'zfold_deployment.gif', label)}")
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(d.summary(), indent=2) + "\n")
        print(f"wrote {path}")
    failed = [k for k, v in res["checks"].items() if not v]
    print(f"checks: {'all passed' if not failed else 'FAILED: ' + ', '.join(failed)} "
          f"({time.perf_counter() - t0:.1f} s in all)")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
