"""The z-fold deployed by the planar master and by MuJoCo at the same deploy-time
accuracy: the step each needs and its wall time per simulated second, side by side.

    pip install 'tubefold[mujoco]'
    python benchmarks/mujoco_deploy.py [--tol 1e-4] [--repeat 5] [--ladder 1.4142] [--scenes damped undamped]

The scenes: the default tube (6 segments, 6900 Pa, the paper's wall), contact off,
gravity off, parallel folds with their hinges on the axis (the planar master's model),
until deployed; "damped" with zeta = 0.5 (no stop reached), "undamped" (two stop
impacts).  The engines:

* ``planar``: ``tubefold.deploy.run(scene, "library", h)``: the planar master (second
  order, events at the law's breakpoints and the stops);
* ``MuJoCo, plugin``: ``tubefold.deploy.engines.mujoco.deploy(scene, h)``: RK4, the law
  in the plugin hosting TubeKinkNative.fmu, the runner cutting MuJoCo's steps at the
  law's breakpoints and the stops, the quiet stretches in rollouts;
* ``MuJoCo, callback``: the library's law in a Python passive-force callback and
  MuJoCo's plain step (events = "stages": the law's jumps where RK4's stages meet them;
  the stops still located), as a MuJoCo user would first write it (the same runner).

The reference: the planar master at h = 1.25e-5 s (its error there ~1e-6 of the
deployment time, a tenth of --tol's default at most).  Each engine runs a ladder of
steps h0, h0/r, h0/r^2, ... (--ladder r, default sqrt(2); 2 is coarser, and may pass
over an engine's largest converged step); a step is *converged* where it and half of it are both
within --tol of the reference (so that an error that falls only on average is not taken
at a lucky step).  Two choices per engine: the *largest* converged step, and the
*cheapest* (the least wall time per simulated second among the converged ones: where a
step at the edge of RK4's stability makes the folds chatter across the law's
breakpoints, a smaller step costs less).  The chosen runs then alternate --repeat times
and the best wall times are kept: the stepping alone (the engine's own ``wall_s``, per
simulated second: the deployment time) and the whole call (with building MuJoCo's model
and loading the FMU's instances, about 15 ms).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # a source checkout without an installed tubefold
    sys.path.insert(0, str(ROOT))

from tubefold.deploy import ZFold, run  # noqa: E402
from tubefold.deploy.engines import mujoco as engine  # noqa: E402

H_REF = 1.25e-5
H_MIN = 1e-6
SCENES = {"damped": dict(damping=0.5), "undamped": dict()}


def planar(z: ZFold, h: float):
    return run(z, "library", h, until="deployed")


def mujoco_plugin(z: ZFold, h: float):
    return engine.deploy(z.replace(contact="none"), h, until="deployed")


def mujoco_callback(z: ZFold, h: float):
    return engine.deploy(z.replace(contact="none", events="stages"), h, law="callback", until="deployed")


ENGINES = (("planar", planar, 1.6e-3), ("MuJoCo, plugin", mujoco_plugin, 1.6e-3),
           ("MuJoCo, callback", mujoco_callback, 8e-4))


def measure(fn, z: ZFold, h: float) -> dict:
    """One run at step h: the deployment time, the steps, the walls [s]."""
    t0 = time.perf_counter()
    d = fn(z, h)
    total = time.perf_counter() - t0
    return {"T": float(d.deploy_time), "steps": int(d.steps), "quiet": int(getattr(d, "quiet_steps", 0)),
            "events": int(d.event_steps), "wall": float(d.wall_s), "total": total}


def ladder(fn, z: ZFold, h0: float, ratio: float, ref: float, tol: float, label: str) -> dict:
    """The runs down the ladder h0 / ratio^k (ratio 2^(1/m)), far enough to find the
    largest and the cheapest converged step; prints them.  {"largest": h, "cheapest": h}."""
    rows: list = []
    half = round(math.log(2.0) / math.log(ratio))  # the rungs from a step to half of it
    k = 0
    while True:
        h = h0 * 2.0 ** (-k / half)
        if h < H_MIN:
            break
        try:
            r = measure(fn, z, h)
            r["err"] = abs(r["T"] - ref) / ref
            print(f"  {label}: h = {h:.4g} s  rel. error {r['err']:.2e}  {r['steps']} steps ({r['quiet']} quiet, "
                  f"{r['events']} events)  wall {r['wall']:.4f} s")
        except Exception as exc:  # unstable at this step (RK4 and the light outer folds' dampers)
            print(f"  {label}: h = {h:.4g} s  fails: {type(exc).__name__}: {str(exc)[:80]}")
            r = {"err": math.inf, "wall": math.inf, "T": math.nan}
        r["h"] = h
        rows.append(r)
        k += 1
        conv = [i for i in range(len(rows) - half) if rows[i]["err"] <= tol and rows[i + half]["err"] <= tol]
        if conv:
            best = min(rows[i]["wall"] / rows[i]["T"] for i in conv)
            # smaller steps take longer from here on: the last two cost twice the cheapest
            if all(rows[-j]["wall"] / rows[-j]["T"] > 2.0 * best for j in (1, 2) if math.isfinite(rows[-j]["T"])):
                break
    conv = [i for i in range(len(rows) - half) if rows[i]["err"] <= tol and rows[i + half]["err"] <= tol]
    if not conv:
        raise RuntimeError(f"{label}: no step above {H_MIN} s reaches {tol}")
    # the cheapest: the converged steps within 1.5 x of the least cost, each timed again, best of 3
    least = min(rows[i]["wall"] / rows[i]["T"] for i in conv)
    near = [rows[i]["h"] for i in conv if rows[i]["wall"] / rows[i]["T"] <= 1.5 * least]
    cost = {h: min(measure(fn, z, h)["wall"] for _ in range(3)) for h in near}
    cheapest = min(near, key=lambda h: (cost[h], -h))  # the deployment times alike: wall per simulated second
    return {"largest": rows[conv[0]]["h"], "cheapest": cheapest}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--repeat", type=int, default=5, help="alternate runs of each at its steps")
    ap.add_argument("--ladder", type=float, default=math.sqrt(2.0),
                    help="the ratio of a step to the next on the ladder, 2^(1/m) (default sqrt(2))")
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    args = ap.parse_args(argv)
    engine.load_plugin()
    print(f"MuJoCo deployment against the planar master at {args.tol:g}, steps {args.ladder:.4g} apart; "
          f"load average {os.getloadavg()}")
    for name in args.scenes:
        z = ZFold(**SCENES[name])
        ref = float(planar(z, H_REF).deploy_time)
        print(f"\n{name}: reference (planar, h = {H_REF:g} s) {ref!r} s")
        chosen = {label: ladder(fn, z, h0, args.ladder, ref, args.tol, label) for label, fn, h0 in ENGINES}
        runs = [(label, which, fn, chosen[label][which]) for label, fn, _ in ENGINES for which in ("largest", "cheapest")]
        best: dict = {}
        for _ in range(args.repeat):
            for label, which, fn, h in runs:
                r = measure(fn, z, h)
                b = best.setdefault((label, which), r)
                b["wall"], b["total"] = min(b["wall"], r["wall"]), min(b["total"], r["total"])
        print(f"\n{'':20s}{'step':>9s}{'step [s]':>10s}{'steps':>7s}{'quiet':>7s}{'events':>7s}"
              f"{'per sim. s [s]':>16s}{'with set-up':>13s}{'per step [us]':>15s}{'rel. error':>12s}")
        for (label, which), r in best.items():
            print(f"{label:20s}{which:>9s}{chosen[label][which]:10.3g}{r['steps']:7d}{r['quiet']:7d}{r['events']:7d}"
                  f"{r['wall'] / r['T']:16.4f}{r['total'] / r['T']:13.4f}{r['wall'] / r['steps'] * 1e6:15.1f}"
                  f"{abs(r['T'] - ref) / ref:12.1e}")
        for which in ("largest", "cheapest"):
            p, c, q = (best[(label, which)] for label in ("MuJoCo, plugin", "MuJoCo, callback", "planar"))
            print(f"{which} converged steps, per simulated second: MuJoCo (callback) / MuJoCo (plugin) "
                  f"{c['wall'] / c['T'] / (p['wall'] / p['T']):.1f} (with set-up {c['total'] / p['total']:.1f}); "
                  f"MuJoCo (plugin) / planar {p['wall'] / p['T'] / (q['wall'] / q['T']):.2f}")
        print(f"load average {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
