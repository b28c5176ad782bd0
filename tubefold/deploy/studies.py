"""The checks of a z-fold deployment as studies: convergence in the communication step,
independence of the regularization width, the p^(-1/2) scaling of the times, two laws
compared, and the whole set of checks of one tube (:func:`check_deployment`, undamped;
:func:`check_damped_deployment`) as ``examples/zfold_deployment.py`` prints them.

Every study takes a law choice (``"library"``, an open :class:`~tubefold.deploy.fmu.FMU`,
an .fmu path or a factory; see :func:`tubefold.deploy.engines.planar.run`) and a communication
step [s]; ``base``: the run at that step, if made already.  ``progress_for(label)``: a
progress callback ``(fraction, t)`` for the run named ``label``, or None.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from .engines.planar import LawChoice, run
from .recorder import Deployment
from .scene import ZFold

__all__ = ["convergence_study", "regularization_study", "pressure_scaling", "compare_laws",
           "check_deployment", "check_damped_deployment", "check_lines", "ENERGY_TOL", "CONVERGENCE_TOL", "LIBRARY_TOL",
           "PRESSURE_TOL", "REGULARIZATION_TOL"]

#: check thresholds (relative)
ENERGY_TOL = 1e-3
CONVERGENCE_TOL = 5e-3
LIBRARY_TOL = 1e-6
PRESSURE_TOL = 1e-3
REGULARIZATION_TOL = 5e-3

ProgressFor = Optional[Callable[[str], Optional[Callable[[float, float], None]]]]


def _bar(progress_for: ProgressFor, label: str) -> dict:
    return {"progress": progress_for(label)} if progress_for is not None else {}


def convergence_study(zfold: ZFold, law: LawChoice, step: float, levels: int = 3,
                      base: Optional[Deployment] = None, progress_for: ProgressFor = None, **kw) -> dict:
    """Deployment time at steps h, h/2, h/4, ...: the relative change on each halving and
    the observed order log2(|T_h - T_h/2| / |T_h/2 - T_h/4|)."""
    steps = [step / 2 ** k for k in range(levels)]
    times = []
    for k, hk in enumerate(steps):
        if k == 0 and base is not None and base.step == hk:
            times.append(base.deploy_time)
            continue
        times.append(run(zfold, law, hk, **kw, **_bar(progress_for, f"h = {hk:.3g} s")).deploy_time)
    changes = [abs(times[k + 1] - times[k]) / times[k + 1] for k in range(levels - 1)]
    orders = []
    for k in range(levels - 2):
        d1, d2 = abs(times[k] - times[k + 1]), abs(times[k + 1] - times[k + 2])
        orders.append(math.log2(d1 / d2) if d1 > 0 and d2 > 0 else float("nan"))
    return {"steps": steps, "deploy_times": times, "rel_changes": changes, "orders": orders}


def regularization_study(zfold: ZFold, law: LawChoice, step: float, factors=(0.5, 1.0, 2.0),
                         base: Optional[Deployment] = None, **kw) -> dict:
    """Deployment time for phi_reg times each factor; the largest relative deviation from
    the one at factor 1."""
    times = {}
    for f in factors:
        if f == 1.0 and base is not None:
            times[f] = base.deploy_time
        else:
            times[f] = run(zfold.replace(phi_reg=zfold.phi_reg * f), law, step, **kw).deploy_time
    ref = times[1.0] if 1.0 in times else run(zfold, law, step, **kw).deploy_time
    return {"phi_reg": [zfold.phi_reg * f for f in factors], "deploy_times": [times[f] for f in factors],
            "max_rel_change": max(abs(T - ref) / ref for T in times.values())}


def pressure_scaling(zfold: ZFold, law: LawChoice, step: float, factor: float = 2.0,
                     base: Optional[Deployment] = None, **kw) -> dict:
    """M scales with p and the masses do not, so the deployment time scales as p^(-1/2):
    T(factor p) = T(p) / sqrt(factor).  The same communication step is used at both."""
    T1 = base.deploy_time if base is not None else run(zfold, law, step, **kw).deploy_time
    T2 = run(zfold.replace(pressure=zfold.pressure * factor), law, step, **kw).deploy_time
    ratio = T2 / T1
    expected = factor ** -0.5
    return {"pressures": [zfold.pressure, zfold.pressure * factor], "deploy_times": [T1, T2],
            "ratio": ratio, "expected": expected, "rel_deviation": abs(ratio - expected) / expected,
            "exponent": math.log(ratio) / math.log(factor)}


def compare_laws(a: Deployment, b: Deployment) -> dict:
    """Deployment time and angle histories of two runs of the same problem (histories
    of different lengths: inf)."""
    out = {"deploy_time_rel_diff": abs(a.deploy_time - b.deploy_time) / a.deploy_time}
    if a.t.shape == b.t.shape:
        out["max_time_diff_s"] = float(np.max(np.abs(a.t - b.t)))
        out["max_phi_diff_rad"] = float(np.max(np.abs(a.phi - b.phi)))
        out["max_moment_rel_diff"] = float(np.max(np.abs(a.moments - b.moments))
                                           / np.max(np.abs(a.moments)))
    else:
        out["max_time_diff_s"] = out["max_phi_diff_rad"] = out["max_moment_rel_diff"] = float("inf")
    return out


def check_deployment(z: ZFold, law: LawChoice, step: float, progress_for: ProgressFor = None) -> dict:
    """The undamped deployment with ``law`` and its checks: energy, convergence (h, h/2,
    h/4), the library law instead (when ``law`` is not it), the p^(-1/2) scaling, phi_reg
    halved and doubled, and the fixed-step master without events for comparison.
    Returns the runs, the numbers and ``checks`` (name -> passed)."""
    out = {"zfold": z, "step": step}
    main = run(z, law, step, **_bar(progress_for, f"h = {step:.3g} s"))
    out["main"] = main
    out["energy"] = main.energy()
    out["convergence"] = convergence_study(z, law, step, levels=3, base=main, progress_for=progress_for)
    lib = run(z, "library", step, **_bar(progress_for, "library law"))
    out["library"] = compare_laws(main, lib)
    out["library_run"] = lib
    out["pressure"] = pressure_scaling(z, law, step, base=main, **_bar(progress_for, "2 p"))
    out["regularization"] = regularization_study(z, law, step, base=main,
                                                 **_bar(progress_for, "phi_reg x 1/2 and x 2"))
    plain = [run(z, law, step / 2 ** k, events=False).deploy_time for k in (0, 1)]
    out["no_events"] = {"deploy_times": plain, "rel_change": abs(plain[1] - plain[0]) / plain[1]}
    c = out
    out["checks"] = {
        "energy": c["energy"]["rel_error"] <= ENERGY_TOL,
        "convergence": max(c["convergence"]["rel_changes"]) <= CONVERGENCE_TOL,
        "library": c["library"]["deploy_time_rel_diff"] <= LIBRARY_TOL
        and c["library"]["max_phi_diff_rad"] <= LIBRARY_TOL,
        "pressure": c["pressure"]["rel_deviation"] <= PRESSURE_TOL,
        "regularization": c["regularization"]["max_rel_change"] <= REGULARIZATION_TOL,
    }
    return out


def check_damped_deployment(z: ZFold, law: LawChoice, step: float, progress_for: ProgressFor = None,
                            quick: bool = False) -> dict:
    """The damped deployment with ``law``, run until settled, and its checks: settled,
    energy, convergence of the deploy time (h, h/2, h/4) and of the settle time (h, h/2),
    the library law, the p^(-1/2) scaling of both times (exact at fixed zeta), and
    phi_reg halved and doubled (deploy time checked, settled every time).  ``quick``:
    the side runs stop at the deployment time, h/4 and phi_reg are left out."""
    out = {"zfold": z, "step": step, "quick": quick}
    side = {"until": "deployed"} if quick else {}
    main = run(z, law, step, **_bar(progress_for, f"h = {step:.3g} s"))
    out["main"] = main
    out["energy"] = main.energy()
    hs = [step, step / 2] if quick else [step, step / 2, step / 4]
    runs = [main]
    for k, hk in enumerate(hs[1:], start=1):
        until = "settled" if (k == 1 and not quick) else "deployed"
        runs.append(run(z, law, hk, until=until, **_bar(progress_for, f"h = {hk:.3g} s")))
    T = [r.deploy_time for r in runs]
    diffs = [abs(T[k] - T[k + 1]) for k in range(len(T) - 1)]
    conv = {"steps": hs, "deploy_times": T, "rel_changes": [x / T[k + 1] for k, x in enumerate(diffs)],
            "orders": [math.log2(diffs[0] / diffs[1]) if diffs[0] > 0 and diffs[1] > 0 else float("nan")]
            if len(diffs) > 1 else []}
    if not quick:
        conv["settle_times"] = [main.settle_time, runs[1].settle_time]
        conv["settle_rel_change"] = abs(main.settle_time - runs[1].settle_time) / runs[1].settle_time
    out["convergence"] = conv
    lib = run(z, "library", step, **_bar(progress_for, "library law"), **side)
    out["library"] = compare_laws(main.head(lib.t.size) if quick else main, lib)
    out["library"]["settle_time_rel_diff"] = (float("nan") if quick else
                                              abs(lib.settle_time - main.settle_time) / main.settle_time)
    out["library_run"] = lib
    d2p = run(z.replace(pressure=2.0 * z.pressure), law, step, **_bar(progress_for, "2 p"), **side)
    expected = 2.0 ** -0.5
    pr = {"pressures": [z.pressure, 2.0 * z.pressure], "deploy_times": [main.deploy_time, d2p.deploy_time],
          "expected": expected, "ratio": d2p.deploy_time / main.deploy_time}
    pr["rel_deviation"] = abs(pr["ratio"] - expected) / expected
    if not quick:
        pr["settle_times"] = [main.settle_time, d2p.settle_time]
        pr["settle_ratio"] = d2p.settle_time / main.settle_time
        pr["settle_rel_deviation"] = abs(pr["settle_ratio"] - expected) / expected
    out["pressure"] = pr
    if not quick:
        reg = {"phi_reg": [], "deploy_times": [], "settle_times": [], "settled": []}
        for f in (0.5, 1.0, 2.0):
            r = main if f == 1.0 else run(z.replace(phi_reg=z.phi_reg * f), law, step,
                                          **_bar(progress_for, f"phi_reg x {f:g}"))
            reg["phi_reg"].append(z.phi_reg * f)
            reg["deploy_times"].append(r.deploy_time)
            reg["settle_times"].append(r.settle_time)
            reg["settled"].append(r.settled)
        # the root fold's half-swing at the end: the resolution of the settling time
        p1 = main.phi[:, 0]
        zc = main.t[1:][np.sign(p1[1:]) != np.sign(p1[:-1])]
        reg["half_swing"] = float(zc[-1] - zc[-2]) if zc.size >= 2 else float("nan")
        reg["max_rel_change"] = max(abs(x - main.deploy_time) / main.deploy_time for x in reg["deploy_times"])
        reg["settle_max_rel_change"] = max(abs(x - main.settle_time) / main.settle_time
                                           for x in reg["settle_times"])
        out["regularization"] = reg
    checks = {
        "settled": main.settled,
        "energy": out["energy"]["rel_error"] <= ENERGY_TOL,
        "convergence": max(conv["rel_changes"]) <= CONVERGENCE_TOL
        and (quick or conv["settle_rel_change"] <= CONVERGENCE_TOL),
        "library": out["library"]["deploy_time_rel_diff"] <= LIBRARY_TOL
        and out["library"]["max_phi_diff_rad"] <= LIBRARY_TOL
        and (quick or out["library"]["settle_time_rel_diff"] <= LIBRARY_TOL),
        "pressure": pr["rel_deviation"] <= PRESSURE_TOL and (quick or pr["settle_rel_deviation"] <= PRESSURE_TOL),
    }
    if not quick:  # the deployment time; the settling time only has to be reached
        checks["regularization"] = out["regularization"]["max_rel_change"] <= REGULARIZATION_TOL \
            and all(out["regularization"]["settled"])
    out["checks"] = checks
    return out


def check_lines(res: dict) -> list[str]:
    """The checks of :func:`check_deployment` or :func:`check_damped_deployment` as lines
    of text: each check's numbers, its tolerance and "ok" or "FAILED"."""
    ok = {True: "ok", False: "FAILED"}
    ch, e, c = res["checks"], res["energy"], res["convergence"]
    lines = []
    if "settled" in ch:
        d = res["main"]
        lines.append(f"settled: {'at %.6f s' % d.settle_time if d.settled else 'NOT by t = %.4f s' % d.t[-1]}  "
                     f"[{ok[ch['settled']]}]")
    lines.append(f"energy book: T + D + L = W_p + W_ramp to {e['rel_error']:.2e} at the end, {e['max_rel_error']:.2e} "
                 f"the largest (tolerance {ENERGY_TOL:g})  [{ok[ch['energy']]}]")
    lines.append("convergence: deploy time " + ", ".join(f"{T:.8f} s" for T in c["deploy_times"])
                 + " at h = " + ", ".join(f"{h:.4g}" for h in c["steps"]) + " s; change on halving "
                 + ", ".join(f"{x:.2e}" for x in c["rel_changes"])
                 + (f", observed order {c['orders'][0]:.2f}" if c["orders"] else "")
                 + (f"; settle time {c['settle_rel_change']:.2e}" if "settle_rel_change" in c else "")
                 + f" (tolerance {CONVERGENCE_TOL:g})  [{ok[ch['convergence']]}]")
    lib = res["library"]
    lines.append(f"library law instead: deploy time differs by {lib['deploy_time_rel_diff']:.1e}, phi by at most "
                 f"{lib['max_phi_diff_rad']:.1e} rad (tolerance {LIBRARY_TOL:g})  [{ok[ch['library']]}]")
    p = res["pressure"]
    lines.append(f"pressure: T(2p)/T(p) = {p['ratio']:.6f} against p^(-1/2) = {p['expected']:.6f}, deviation "
                 f"{p['rel_deviation']:.1e} (tolerance {PRESSURE_TOL:g})  [{ok[ch['pressure']]}]")
    if "regularization" in res:
        r = res["regularization"]
        lines.append("regularization width: " + ", ".join(f"phi_reg = {a:g}: {T:.7f} s" for a, T in
                                                            zip(r["phi_reg"], r["deploy_times"]))
                     + f"; largest change {r['max_rel_change']:.1e} (tolerance {REGULARIZATION_TOL:g})  "
                       f"[{ok[ch['regularization']]}]")
    if "no_events" in res:
        ne = res["no_events"]
        lines.append(f"  (without events at the law's jumps and kinks: {ne['deploy_times'][0]:.6f} s, "
                     f"{ne['deploy_times'][1]:.6f} s at h/2, change {ne['rel_change']:.2e})")
    return lines
