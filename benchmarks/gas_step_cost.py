"""The cost of one gas step, against one scalar evaluation of the joint law, measured
side by side in this process.

    python benchmarks/gas_step_cost.py [--rounds 5] [--steps 2000] [--segments 3 6 10]

The reference is one ``JointLaw.moment_volume(phi, p)`` call at a Python float (what a
gas-coupled master calls per fold and step), timed over angles across [0.01, 1.5] rad in
the same round.  Timed:

* ``ControlVolume.advance``: a fill of 3 L from 100 Pa, the volume growing, for the
  regulated orifice (adiabatic and isothermal) and a mass flow table;
* ``ControlVolumeChain.advance``: the default tube's gas per segment (R0 = 30 mm,
  L_seg = 0.23 m), the supply at the base, the folds opening one after another (their
  flow areas from ``fold_flow_area`` at a leak of 1 %), h = 5e-5 s, both thermal models.

Printed per case: microseconds per step and the ratio to the law's call, from the round
with the smallest ratio (load from other processes cancels in part).  The deployment
master's budget is about 10 law calls per step and fold, everything included.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tubefold import JointLaw, Tube  # noqa: E402
from tubefold.gas import (NITROGEN, ControlVolume, ControlVolumeChain, MassFlowSupply,  # noqa: E402
                          OrificeSupply)
from tubefold.kink.geometry import fold_flow_area  # noqa: E402

R0, LSEG, H = 0.03, 0.23, 5e-5


def law_cost(law: JointLaw, calls: int) -> float:
    """Seconds per moment_volume(phi, p) call over angles across the table."""
    phis = [0.01 + 1.49 * (0.5 + 0.5 * math.sin(0.37 * k)) for k in range(calls)]
    mv = law.moment_volume
    t0 = time.perf_counter()
    for phi in phis:
        mv(phi, 5000.0)
    return (time.perf_counter() - t0) / calls


def single_cost(thermal: str, supply, steps: int) -> float:
    """Seconds per ControlVolume.advance over a fill with the volume growing."""
    cv = ControlVolume(NITROGEN, thermal, supply, temperature=293.15, start_pressure=100.0)
    vols = [3e-3 * (1.0 + 2.0 * k * H) for k in range(steps + 1)]
    s = cv.start(vols[0])
    adv = cv.advance
    t0 = time.perf_counter()
    for k in range(steps):
        s = adv(s, s.t, H, vols[k], vols[k + 1])
    return (time.perf_counter() - t0) / steps


def chain_cost(thermal: str, segments: int, steps: int) -> float:
    """Seconds per ControlVolumeChain.advance: the folds open one after another."""
    cv = ControlVolume(NITROGEN, thermal, OrificeSupply(7000.0, 293.15, 3e-5, 0.8), temperature=293.15,
                       start_pressure=50.0)
    chain = ControlVolumeChain(cv, segments)
    vseg = math.pi * R0 ** 2 * LSEG

    def areas(t):
        return [fold_flow_area(max(0.0, 1.55 - max(0.0, t - 0.003 * k) * 50.0), R0, 0.01) for k in range(segments - 1)]

    def vols(t):
        return [vseg * (0.6 + 0.4 * min(1.0, t / 0.1))] * segments

    # warm up to the middle of the opening, where flows run between every segment
    s = chain.start(vols(0.0), areas(0.0))
    while s.t < 0.01 - 1e-12:
        t1 = s.t + H
        s = chain.advance(s, s.t, H, s.V, vols(t1), areas(t1))
    inputs = [(vols(s.t + (k + 1) * H), areas(s.t + (k + 1) * H)) for k in range(steps)]
    adv = chain.advance
    t0 = time.perf_counter()
    for v1, a1 in inputs:
        s = adv(s, s.t, H, s.V, v1, a1)
    return (time.perf_counter() - t0) / steps


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--segments", type=int, nargs="+", default=[3, 6, 10])
    args = ap.parse_args(argv)
    law = JointLaw.from_tube(Tube(radius=R0, length=LSEG, pressure=6900.0), "minimum-energy")
    orifice = OrificeSupply(7000.0, 293.15, 2e-5, 0.8)
    table = MassFlowSupply(((0.0, 1e-4), (0.05, 5e-4), (0.2, 5e-4)), 293.15)
    cases = [("volume, orifice, adiabatic", lambda n: single_cost("adiabatic", orifice, n)),
             ("volume, orifice, isothermal", lambda n: single_cost("isothermal", orifice, n)),
             ("volume, table, adiabatic", lambda n: single_cost("adiabatic", table, n))]
    for seg in args.segments:
        for thermal in ("isothermal", "adiabatic"):
            cases.append((f"chain of {seg}, {thermal}", lambda n, seg=seg, th=thermal: chain_cost(th, seg, n // 4)))
    best = {name: (math.inf, 0.0, 0.0) for name, _ in cases}
    for _ in range(args.rounds):
        for name, run in cases:
            ref = law_cost(law, 20000)
            cost = run(args.steps)
            ref = 0.5 * (ref + law_cost(law, 20000))
            if cost / ref < best[name][0]:
                best[name] = (cost / ref, cost, ref)
    print(f"{'case':32s} {'us/step':>9s} {'law call [us]':>14s} {'ratio':>7s}")
    for name, (ratio, cost, ref) in best.items():
        print(f"{name:32s} {cost * 1e6:9.2f} {ref * 1e6:14.3f} {ratio:7.1f}")


if __name__ == "__main__":
    main()
