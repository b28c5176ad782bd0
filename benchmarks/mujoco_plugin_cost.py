"""The MuJoCo plugin's cost: one MuJoCo step of the z-fold with the fold laws in the
plugin tubefold.fmu_joint (TubeKinkNative.fmu by model exchange, the law evaluated at
each of RK4's four stages) against the same model with MuJoCo's built-in linear joint
springs, and against the library's law in a Python passive-force callback; side by
side in one run.

    pip install 'tubefold[mujoco]'
    python benchmarks/mujoco_plugin_cost.py [--steps 20000] [--rounds 7] [--h 1e-4]

The model: the default scene (6 segments, RK4, h = 1e-4 s), contact off (the laws are
what is compared), stepped in C (``mujoco.mj_step(model, data, nstep)``, no Python in
the loop but the callback's), from the folded start, each round from the same state:

* ``springs``: the model without the plugin, each hinge a built-in spring of the law's
  reference stiffness (``ZFold.joint_stiffness``) about straight;
* ``plugin``: the plugin hosting TubeKinkNative.fmu (model exchange; events="stages":
  MuJoCo's plain step, what a user's loop would run);
* ``plugin, LinearSpring``: the plugin hosting a trivial spring FMU (tau = k theta;
  tests/mujoco_spring/spring.c): the plugin's and FMI's own cost, without the law;
* ``callback``: the library's law in ``mujoco.set_mjcb_passive`` (held at the stop as
  the plugin holds it).

Each round times every variant once, in turn (a burst of load hits all alike); the
table has the best round's time per step and the median over rounds of each variant's
ratio to ``springs`` (plugin) or to ``plugin`` (callback) within its round.  Targets:
plugin <= 1.5 x springs; callback >= 10 x plugin (per simulated second: the same step).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # a source checkout without an installed tubefold
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import mujoco  # noqa: E402

from tubefold.deploy import ZFold  # noqa: E402
from tubefold.deploy.engines.mujoco import default_fmu, load_plugin, model_xml  # noqa: E402
from tubefold.deploy.joints import fold_law  # noqa: E402


def models(zfold: ZFold, h: float, spring_fmu: Path):
    """(name, MjModel, passive callback or None) of each variant."""
    fmu = default_fmu()
    plugin = model_xml(zfold, h, fmu=fmu, events="stages")
    k = zfold.joint_stiffness
    springs = model_xml(zfold, h, law="callback").replace('<joint type="hinge"',
                                                         f'<joint type="hinge" stiffness="{k!r}"', 1)
    linear = re.sub(r'<config key="fmu" value="[^"]*" />', f'<config key="fmu" value="{spring_fmu}" />', plugin)
    linear = (linear.replace('<config key="input" value="phi" />', '<config key="input" value="theta" />')
              .replace('<config key="output" value="M" />', '<config key="output" value="tau" />'))
    for name in ("p", "R0", "L", "partition", "phi_reg"):
        linear = re.sub(rf'<config key="{name}" value="[^"]*" />', "", linear)
    linear = linear.replace('<config key="events" value="stages" />',
                            f'<config key="events" value="stages" /><config key="parameters" value="k={k!r}" />')
    moment = fold_law(zfold).moment
    half_pi = 0.5 * math.pi

    def passive(m, d):  # held at the stop as the plugin holds it (its limit_tolerance)
        f = d.qfrc_passive
        for j, q in enumerate(d.qpos.tolist()):
            f[j] -= moment(min(max(0.5 * q, -half_pi), half_pi))

    out = [("springs", mujoco.MjModel.from_xml_string(springs), None),
           ("plugin", mujoco.MjModel.from_xml_string(plugin), None),
           ("plugin, LinearSpring", mujoco.MjModel.from_xml_string(linear), None),
           ("callback", mujoco.MjModel.from_xml_string(model_xml(zfold, h, law="callback")), passive)]
    return out


def per_step(model, passive, steps: int) -> float:
    """Seconds per MuJoCo step over ``steps`` steps from the folded start."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.set_mjcb_passive(passive)
    try:
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        return (time.perf_counter() - t0) / steps
    finally:
        mujoco.set_mjcb_passive(None)


def main(argv=None) -> int:
    from mujoco_fmus import build_spring

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="MuJoCo steps per round and variant")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--h", type=float, default=1e-4, help="MuJoCo's step [s]")
    ap.add_argument("--segments", type=int, default=6)
    args = ap.parse_args(argv)
    load_plugin()
    zfold = ZFold(contact="none", segments=args.segments)
    with tempfile.TemporaryDirectory() as tmp:
        variants = models(zfold, args.h, build_spring(Path(tmp)))
        print(f"MuJoCo {mujoco.__version__}, the z-fold of {zfold.segments} segments ({zfold.folds} folds, RK4, "
              f"h = {args.h:g} s, contact off), "
              f"{args.steps} steps a round, {args.rounds} rounds; load average {os.getloadavg()}")
        times: dict[str, list[float]] = {name: [] for name, _, _ in variants}
        for _ in range(args.rounds):
            for name, model, passive in variants:
                times[name].append(per_step(model, passive, args.steps))
    best = {k: min(v) for k, v in times.items()}
    ratio = {name: statistics.median(t / s for t, s in zip(times[name], times["springs"])) for name in times}
    callback = statistics.median(c / p for c, p in zip(times["callback"], times["plugin"]))
    print()
    print(f"{'':24s}{'per step [us]':>15s}{'per simulated s [s]':>22s}{'/ springs':>12s}")
    for name in times:
        print(f"{name:24s}{best[name] * 1e6:15.2f}{best[name] / args.h:22.3f}{ratio[name]:12.2f}")
    print(f"\nplugin / springs: {ratio['plugin']:.2f} (median of {args.rounds} rounds; target <= 1.5); "
          f"callback / plugin: {callback:.1f} (target >= 10); load average {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
