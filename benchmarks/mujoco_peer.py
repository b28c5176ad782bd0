"""One damped z-fold deployment through tubefold against the same planar chain in
MuJoCo, side by side: wall time at the step each needs for the deployment time to
1e-5 relative.

    pip install 'tubefold[bench]'      # mujoco, for this benchmark only
    python benchmarks/mujoco_peer.py [--damping 0.5] [--tol 1e-5]

The problem: the default tube (6 segments of 0.23 m, R0 = 30 mm, 6900 Pa, 0.30 kg/m^2),
damping ratio zeta (default 0.5), from rest at +-(pi/2 - 0.02) until every fold has
reached phi = 0 (the deployment time).  No fold reaches its stop |phi| = pi/2 in this
run (checked in both), so the stops' impacts play no part.

* tubefold: ``tubefold.deploy.run(zfold, "library", h, until="deployed")``, the
  co-simulation master with events at the law's breakpoints (second order).
* MuJoCo: a chain of 5 bodies with hinge joints about z, each with the segment's mass at
  mid-length and its inertia about the centre ``m (L^2/12 + R0^2/2)`` (the model's thin
  shell, ``tubefold/deploy/scene.py``), the first segment the world (clamped), no
  gravity, no geoms (no contacts); RK4 with a fixed timestep.  The joint law enters as a
  Python passive-force callback (``mujoco.set_mjcb_passive``): ``qfrc_passive_j =
  -M(q_j / 2) - c dq_j/dt`` with M the same library law and regularization
  (``tubefold.joint.JointLaw.moment``, as the library joints of the master) and c = ``ZFold.damping_coefficient``; q_j = psi_j = 2 phi_j
  is the hinge angle.  A fold's deployment instant is the root of the cubic Hermite
  interpolant of q_j over the step where it changes sign.

The reference deployment time is tubefold's at h = 1.25e-5 s; MuJoCo's at 3.125e-6 s is
printed beside it (the same equations of motion and law: they agree to the smaller
code's error).  Each code's step is the largest of h0, h0/2, h0/4, ... at which it and
half of it are both within ``--tol`` of the reference; the two then run alternately
``--repeat`` times (default 5), and the best wall times and the median ratio are printed.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # a source checkout without an installed tubefold
    sys.path.insert(0, str(ROOT))

from tubefold.deploy import ZFold, run  # noqa: E402
from tubefold.joint import JointLaw  # noqa: E402

#: The reference: tubefold's master at a fine step (second order: its error there is
#: about 1e-9 relative); MuJoCo at a finer one, printed beside it as a check.
H_REF = 1.25e-5
H_REF_MUJOCO = 3.125e-6


def tubefold_deploy(zfold: ZFold, h: float) -> tuple[float, float]:
    """Deployment time [s] and wall time [s] of tubefold's master at step h."""
    t0 = time.perf_counter()
    dep = run(zfold, "library", h, until="deployed")
    wall = time.perf_counter() - t0
    if dep.impacts:
        raise RuntimeError(f"tubefold: {dep.impacts} stop impacts; the comparison assumes none")
    return float(dep.deploy_time), wall


def mujoco_xml(zfold: ZFold, h: float) -> str:
    L, R = zfold.segment_length, zfold.radius
    m, J = zfold.segment_mass, zfold.segment_inertia
    axial = m * R * R  # about the tube's axis (plays no part in planar motion)
    body = ""
    for k in reversed(range(zfold.folds)):
        body = (f'<body name="s{k + 1}" pos="{L!r} 0 0"><joint name="f{k + 1}" type="hinge" axis="0 0 1"/>'
                f'<inertial pos="{0.5 * L!r} 0 0" mass="{m!r}" diaginertia="{axial!r} {J!r} {J!r}"/>'
                + body + "</body>")
    if zfold.tip_mass:
        raise ValueError("the MuJoCo chain has no tip mass")
    return (f'<mujoco><option timestep="{h!r}" gravity="0 0 0" integrator="RK4"/>'
            f'<worldbody>{body}</worldbody></mujoco>')


def mujoco_deploy(zfold: ZFold, h: float) -> tuple[float, float]:
    """Deployment time [s] and wall time [s] of MuJoCo (RK4, the law in a Python callback)."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(mujoco_xml(zfold, h))
    data = mujoco.MjData(model)
    moment = JointLaw.from_tube(zfold.fold_tube, zfold.partition, zfold.phi_reg).moment
    c = zfold.damping_coefficient
    nf = zfold.folds

    def passive(m, d):  # Python floats in: the law's scalar path
        f = d.qfrc_passive
        for j, (q, dq) in enumerate(zip(d.qpos.tolist(), d.qvel.tolist())):
            f[j] = -moment(0.5 * q) - c * dq

    psi0 = 2.0 * zfold.initial_phi()
    data.qpos[:] = psi0
    mujoco.set_mjcb_passive(passive)
    try:
        zero = np.full(nf, np.nan)
        t_max = 20.0 * zfold.time_scale()
        t0 = time.perf_counter()
        q, dq = data.qpos.copy(), data.qvel.copy()
        biggest = 0.0
        while np.isnan(zero).any():
            mujoco.mj_step(model, data)
            q1, dq1 = data.qpos.copy(), data.qvel.copy()
            biggest = max(biggest, float(np.max(np.abs(q1))))
            for j in np.flatnonzero(np.isnan(zero) & (np.sign(q1) != np.sign(psi0))):
                zero[j] = data.time - h + h * _hermite_root(q[j], q1[j], h * dq[j], h * dq1[j])
            q, dq = q1, dq1
            if data.time > t_max:
                raise RuntimeError(f"MuJoCo: not deployed by t = {t_max!r} s")
        wall = time.perf_counter() - t0
    finally:
        mujoco.set_mjcb_passive(None)
    if biggest >= math.pi:
        raise RuntimeError("MuJoCo: a fold reached its stop; the comparison assumes none")
    return float(np.max(zero)), wall


def _hermite_root(p0: float, p1: float, m0: float, m1: float) -> float:
    """The root in [0, 1] of the cubic Hermite interpolant with values p0, p1 and slopes
    m0, m1 (per unit s), by bisection (p0 and p1 have opposite signs or p1 = 0)."""
    def f(s):
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (p0 > 0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def choose_step(fn, zfold: ZFold, h0: float, ref: float, tol: float, label: str) -> float:
    """The largest h = h0 / 2^k whose deployment time and that at h/2 are both within
    ``tol`` of ``ref`` (an error that falls with h only on average is not taken at a
    lucky step); prints the ladder."""
    h, last_ok = h0, None
    while h > 1e-7:
        T, wall = fn(zfold, h)
        err = abs(T - ref) / ref
        print(f"{label}: h = {h:.4g} s  deployment time {T!r} s  rel. error {err:.2e}  wall {wall:.3f} s")
        if err <= tol and last_ok is not None:
            return last_ok
        last_ok = h if err <= tol else None
        h /= 2.0
    raise RuntimeError(f"{label}: no step above 1e-7 s reaches {tol}")


def side_by_side(zfold: ZFold, h_tf: float, h_mj: float, repeat: int) -> tuple[list, list]:
    """Wall times of tubefold at h_tf and MuJoCo at h_mj, run alternately ``repeat`` times."""
    tf, mj = [], []
    for _ in range(repeat):
        tf.append(tubefold_deploy(zfold, h_tf)[1])
        mj.append(mujoco_deploy(zfold, h_mj)[1])
    return tf, mj


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--damping", type=float, default=0.5)
    ap.add_argument("--tol", type=float, default=1e-5)
    ap.add_argument("--repeat", type=int, default=5, help="alternate runs of each at its step")
    args = ap.parse_args(argv)
    zfold = ZFold(damping=args.damping)
    print(f"damped z-fold: {zfold.segments} segments, zeta = {zfold.damping}, until deployed; "
          f"load average {os.getloadavg()}")
    ref, ref_wall = tubefold_deploy(zfold, H_REF)
    mj_ref, mj_wall = mujoco_deploy(zfold, H_REF_MUJOCO)
    print(f"reference: tubefold at h = {H_REF:g} s: {ref!r} s ({ref_wall:.1f} s wall); MuJoCo at "
          f"h = {H_REF_MUJOCO:g} s: {mj_ref!r} s ({mj_wall:.1f} s wall), {abs(mj_ref - ref) / ref:.1e} from it")
    h_tf = choose_step(tubefold_deploy, zfold, 1.6e-3, ref, args.tol, "tubefold")
    h_mj = choose_step(mujoco_deploy, zfold, 4e-4, ref, args.tol, "MuJoCo  ")
    tf, mj = side_by_side(zfold, h_tf, h_mj, args.repeat)
    print()
    print(f"{'':10s}{'step [s]':>12s}{'steps':>9s}{'best wall [s]':>15s}{'per step [us]':>15s}{'rel. error':>12s}")
    for name, fn, h, walls in (("tubefold", tubefold_deploy, h_tf, tf), ("MuJoCo", mujoco_deploy, h_mj, mj)):
        T = fn(zfold, h)[0]
        n = math.ceil(T / h)
        print(f"{name:10s}{h:12.4g}{n:9d}{min(walls):15.3f}{min(walls) / n * 1e6:15.1f}{abs(T - ref) / ref:12.1e}")
    ratios = sorted(b / a for a, b in zip(tf, mj))
    print(f"MuJoCo / tubefold wall time at {args.tol:g}: {min(mj) / min(tf):.2f} (best against best), "
          f"{ratios[len(ratios) // 2]:.2f} (median of {args.repeat} side-by-side pairs); "
          f"load average {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
