"""The z-fold deployed by the planar master and by MuJoCo at the same deploy-time
accuracy: the step each needs and its wall time per simulated second, side by side.

    pip install 'tubefold[mujoco]'
    python benchmarks/mujoco_deploy.py [--tol 1e-4] [--repeat 5] [--scenes damped undamped]

The scenes: the default tube (6 segments, 6900 Pa, the paper's wall), contact off,
gravity off, parallel folds with their hinges on the axis (the planar master's model),
until deployed; "damped" with zeta = 0.5 (no stop reached), "undamped" (two stop
impacts).  The engines:

* ``planar``: ``tubefold.deploy.run(scene, "library", h)``: the planar master (second
  order, events at the law's breakpoints and the stops);
* ``MuJoCo, plugin``: ``tubefold.deploy.engines.mujoco.deploy(scene, h)``: RK4, the law
  in the plugin hosting TubeKinkNative.fmu, the runner cutting MuJoCo's steps at the
  law's breakpoints and the stops;
* ``MuJoCo, callback``: the library's law in a Python passive-force callback and
  MuJoCo's plain step (events = "stages": the law's jumps where RK4's stages meet them;
  the stops still located), as a MuJoCo user would first write it.

The reference: the planar master at h = 1.25e-5 s (its error there ~1e-6 of the
deployment time, a tenth of --tol's default at most).  Each engine's step is the largest
of h0, h0/2, ... at which it and half of it are both within --tol of the reference (so
that an error that falls only on average is not taken at a lucky step); the engines then
run alternately --repeat times and the best wall times are kept.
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
SCENES = {"damped": dict(damping=0.5), "undamped": dict()}


def planar(z: ZFold, h: float) -> tuple[float, float, int]:
    """(deployment time [s], wall [s], steps) of the planar master at step h."""
    t0 = time.perf_counter()
    d = run(z, "library", h, until="deployed")
    return float(d.deploy_time), time.perf_counter() - t0, int(d.steps)


def mujoco_plugin(z: ZFold, h: float) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    d = engine.deploy(z.replace(contact="none"), h, until="deployed")
    return float(d.deploy_time), time.perf_counter() - t0, int(d.steps)


def mujoco_callback(z: ZFold, h: float) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    d = engine.deploy(z.replace(contact="none", events="stages"), h, law="callback", until="deployed")
    return float(d.deploy_time), time.perf_counter() - t0, int(d.steps)


ENGINES = (("planar", planar, 1.6e-3), ("MuJoCo, plugin", mujoco_plugin, 8e-4),
           ("MuJoCo, callback", mujoco_callback, 8e-4))


def choose_step(fn, z: ZFold, h0: float, ref: float, tol: float, label: str) -> float:
    """The largest h = h0 / 2^k whose deployment time and that at h/2 are both within
    ``tol`` of ``ref``; prints the ladder."""
    h, last_ok = h0, None
    while h > 1e-7:
        try:
            T, wall, steps = fn(z, h)
            err = abs(T - ref) / ref
        except Exception as exc:  # unstable at this step (RK4 and the light outer folds' dampers)
            print(f"  {label}: h = {h:.4g} s  fails: {type(exc).__name__}: {str(exc)[:80]}")
            T, err, wall, steps = math.nan, math.inf, math.nan, 0
        else:
            print(f"  {label}: h = {h:.4g} s  deployment time {T!r} s  rel. error {err:.2e}  {steps} steps  "
                  f"wall {wall:.3f} s")
        if err <= tol and last_ok is not None:
            return last_ok
        last_ok = h if err <= tol else None
        h /= 2.0
    raise RuntimeError(f"{label}: no step above 1e-7 s reaches {tol}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--repeat", type=int, default=5, help="alternate runs of each at its step")
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    args = ap.parse_args(argv)
    engine.load_plugin()
    print(f"MuJoCo deployment against the planar master at {args.tol:g}; load average {os.getloadavg()}")
    for name in args.scenes:
        z = ZFold(**SCENES[name])
        ref = planar(z, H_REF)[0]
        print(f"\n{name}: reference (planar, h = {H_REF:g} s) {ref!r} s")
        chosen = {label: choose_step(fn, z, h0, ref, args.tol, label) for label, fn, h0 in ENGINES}
        walls = {label: [] for label, _, _ in ENGINES}
        results = {}
        for _ in range(args.repeat):
            for label, fn, _ in ENGINES:
                T, wall, steps = fn(z, chosen[label])
                walls[label].append(wall)
                results[label] = (T, steps)
        print(f"\n{'':20s}{'step [s]':>10s}{'steps':>8s}{'wall [s]':>10s}{'per sim. s [s]':>16s}{'per step [us]':>15s}"
              f"{'rel. error':>12s}")
        best = {}
        for label, _, _ in ENGINES:
            T, steps = results[label]
            w = min(walls[label])
            best[label] = w / T
            print(f"{label:20s}{chosen[label]:10.3g}{steps:8d}{w:10.3f}{w / T:16.4f}{w / steps * 1e6:15.1f}"
                  f"{abs(T - ref) / ref:12.1e}")
        print(f"per simulated second: MuJoCo (plugin) / planar {best['MuJoCo, plugin'] / best['planar']:.2f}; "
              f"MuJoCo (callback) / MuJoCo (plugin) {best['MuJoCo, callback'] / best['MuJoCo, plugin']:.1f}; "
              f"load average {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
