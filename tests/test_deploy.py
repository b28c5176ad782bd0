"""The z-fold deployment: tubefold.deploy driven through TubeKink.fmu (fmpy) and the
library law, against the reference deployments of tests/data/zfold_reference.json, and
the examples zfold_deployment.py and bending_experiment.py on their --quick paths (run as
scripts).

The four checks of the deployment: energy (kinetic energy = pressure work p dV over all
fold halves, 1e-3), convergence in the communication step (0.5 % on halving, second
order), the library law instead of the FMU (1e-6), and the p^(-1/2) scaling of the
deployment time; plus the independence of the regularization width phi_reg.
With joint damping (``damping = zeta``): the chain settles straight, kinetic energy plus
the dampers' work = p dV (1e-3), zeta = 0 is the undamped run, more damping takes a
larger share of the work, and bad zeta values are refused.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tubefold import KinkLaw
from tubefold import deploy as zf

ROOT = Path(__file__).resolve().parents[1]
ZF = zf.ZFold()  # the examples' tube: the paper's 1.38 m tube in 6 segments
STEP = 1e-4  # examples/zfold_deployment.py --quick
REFERENCE = json.loads((ROOT / "tests" / "data" / "zfold_reference.json").read_text())


def _example(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run examples/NAME.py as a script, as a user would."""
    return subprocess.run([sys.executable, str(ROOT / "examples" / f"{name}.py"), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def fmu(tubekink_fmu):
    with zf.FMU(tubekink_fmu) as f:
        yield f


@pytest.fixture(scope="module")
def main_run(fmu):
    return zf.run(ZF, fmu, STEP)


@pytest.fixture(scope="module")
def reference_runs():
    return {name: zf.run(zf.ZFold(**case["zfold"]), case["law"], case["step"]) for name, case in REFERENCE.items()}


# ------------------------------------------------------------------------ the model
def test_start_angle_perturbation():
    """Fold j starts at +-(phi0 + d_j), signs alternating; missing offsets are 0."""
    z = ZF.replace(perturbation=[0.01, -0.02])
    assert z.perturbation == (0.01, -0.02)
    np.testing.assert_array_equal(z.initial_phi(), [ZF.phi0 + 0.01, -(ZF.phi0 - 0.02), ZF.phi0, -ZF.phi0, ZF.phi0])
    np.testing.assert_array_equal(ZF.initial_phi(), ZF.replace(perturbation=()).initial_phi())


@pytest.mark.parametrize("bad, words", [
    ([0.0] * 6, "6 offsets for 5 folds"),
    ([float("nan")], "finite"),
    ([0.0, 0.05], "fold 2's start angle"),           # phi0 + 0.05 > pi/2: beyond the stop
    ([-1.6], "must be above phi_reg"),
])
def test_bad_perturbation_is_refused(bad, words):
    with pytest.raises(ValueError, match=words):
        ZF.replace(perturbation=bad)


def test_segment_mass_and_inertia():
    m = 2 * math.pi * 0.03 * 0.23 * 0.30
    assert ZF.segment_mass == pytest.approx(m, rel=1e-15)
    assert ZF.segment_inertia == pytest.approx(m * (0.23 ** 2 / 12 + 0.03 ** 2 / 2), rel=1e-15)
    assert ZF.folds == 5
    assert list(np.sign(ZF.initial_phi())) == [1, -1, 1, -1, 1]
    assert ZF.fold_tube.length == ZF.segment_length  # L given to the law = L_seg


@pytest.mark.parametrize("bad", [dict(segments=2), dict(segment_length=0.15), dict(phi0=math.pi / 2),
                                 dict(phi_reg=2.0), dict(partition="straight"), dict(tip_mass=-1.0),
                                 dict(stop_restitution=1.5)])
def test_bad_configurations(bad):
    # L_seg = 0.15 m: L/R0 = 5 < 2 pi, the kink does not fit; the straight partition's
    # domain ends (1.287 rad for L/R0 = 7.67) below the start angle
    with pytest.raises(ValueError):
        zf.ZFold(**bad)


def test_joint_moment_is_minus_pressure_d_volume_d_psi(fmu):
    """M_joint dpsi = -p d(2 V_half): the moment conjugate to psi = 2 phi is M itself."""
    law = KinkLaw(ZF.fold_tube, ZF.partition, method="table")
    phis = np.array([0.3, 0.8, 1.1, 1.4])
    d = 1e-6
    dV2_dpsi = (2 * law.volume(phis + d) - 2 * law.volume(phis - d)) / (4 * d)  # dpsi = 2 dphi
    p = [ZF.pressure] * 4
    with zf.FMUJoints(ZF.replace(segments=5), fmu) as fl:
        m_fmu = fl.start(phis, p)
    np.testing.assert_allclose(m_fmu, -ZF.pressure * dV2_dpsi, rtol=1e-6)
    with zf.LibraryJoints(ZF.replace(segments=5)) as ll:
        np.testing.assert_allclose(ll.start(-phis, p), -np.asarray(m_fmu), rtol=1e-12)  # odd


def dense_terms(chain, psi):
    """The chain's equations written densely from its definition (docs/theory.md §10),
    independently of tubefold.deploy.mechanics: A[a, b] = sum_k m_k c_ka c_kb + m_tip
    L_a L_b (c_ka = L_a for a < k, L_k/2 for a = k), M = A cos(theta_a - theta_b) + J,
    B = A sin(theta_a - theta_b); returns (M, B)."""
    L, m, J = chain.lengths, chain.masses, chain.inertias
    n = L.size
    c = np.zeros((n, n))
    for k in range(n):
        c[k, :k] = L[:k]
        c[k, k] = 0.5 * L[k]
    c = c[:, 1:]
    A = (c.T * m) @ c + chain.tip_mass * np.outer(L[1:], L[1:])
    th = np.cumsum(psi)
    d = th[:, None] - th[None, :]
    return A * np.cos(d) + np.diag(J[1:]), A * np.sin(d)


def dense_accelerations(chain, psi, dpsi, tau, gravity=(0.0, 0.0)):
    """ddpsi from the dense equations (moments tau on the pairs, Q_a = tau_a - tau_{a+1},
    gravity's generalized force from the segments' centres written out)."""
    M, B = dense_terms(chain, psi)
    q = np.array(tau, dtype=float)
    q[:-1] -= tau[1:]
    w = np.cumsum(dpsi)
    alpha = np.linalg.solve(M, q + gravity_force(chain, psi, gravity) - B @ (w * w))
    return np.diff(np.concatenate([[0.0], alpha]))


def gravity_force(chain, psi, gravity):
    """d/dtheta_a of g . sum m x, the centres and the tip written out (finite sums)."""
    L, m = chain.lengths, chain.masses
    th = np.concatenate([[0.0], np.cumsum(psi)])
    g = np.asarray(gravity, dtype=float)
    Q = np.zeros(chain.dof)
    for a in range(1, L.size):
        de = L[a] * np.array([-np.sin(th[a]), np.cos(th[a])])
        mass = 0.5 * m[a] + np.sum(m[a + 1:]) + chain.tip_mass
        Q[a - 1] = mass * (de @ g)
    return Q


@pytest.mark.parametrize("segments, tip, zeta, g", [(3, 0.0, 0.0, (0, 0)), (6, 0.0, 0.0, (0, -9.81)),
                                                    (6, 0.2, 0.5, (3.0, -9.81)), (20, 0.0, 0.5, (0, 0))])
def test_kernel_against_dense_solves(segments, tip, zeta, g):
    """The master's O(n) kernel (quasiseparable LDL^T, B omega^2 by running sums, gravity
    from the generators) against the dense equations written in this test and solved
    with numpy, at a random configuration: the velocity fixed point, the accelerations,
    the kinetic energy, an impact."""
    z = zf.ZFold(segments=segments, tip_mass=tip, damping=zeta)
    chain = zf.Chain.of(z)
    n, c, hh = chain.dof, z.damping_coefficient, 1e-4
    rng = np.random.default_rng(segments)
    psi, v, a = rng.uniform(-3, 3, n), 10 * rng.normal(size=n), 100 * rng.normal(size=n)
    moments, w, alpha = rng.normal(size=n), np.cumsum(v), np.cumsum(a)
    Q = -moments.copy()
    Q[:-1] += moments[1:]
    Q += gravity_force(chain, psi, g)
    kernel = zf.ChainKernel(chain, c, g)
    kernel.start(v.tolist(), a.tolist())
    kernel.configure(psi.tolist())
    M, B = dense_terms(chain, psi)
    Si = np.linalg.inv(np.tril(np.ones((n, n))))
    K = np.linalg.inv(M + 0.5 * hh * c * Si.T @ Si)
    c0 = K @ (M @ (w + 0.5 * hh * alpha) + 0.5 * hh * Q)
    w1 = w + hh * alpha
    for _ in range(4):
        w1 = c0 - 0.5 * hh * K @ B @ (w1 * w1)
    v1, a1 = [0.0] * n, [0.0] * n
    kernel.velocities(moments.tolist(), hh, 4, v1)
    np.testing.assert_allclose(np.cumsum(v1), w1, rtol=0, atol=1e-13 * np.max(np.abs(w1)))
    v1 = rng.normal(size=n)  # as after an impact
    kernel.set_rates(v1.tolist())
    kernel.accelerations(moments.tolist(), v1.tolist(), a1)
    np.testing.assert_allclose(a1, dense_accelerations(chain, psi, v1, -(moments + c * v1), g), rtol=0,
                               atol=1e-12 * np.max(np.abs(a1)))
    w1 = np.cumsum(v1)
    assert kernel.kinetic_energy() == pytest.approx(0.5 * w1 @ M @ w1, rel=1e-13)
    assert chain.kinetic_energy(psi, v1) == pytest.approx(0.5 * w1 @ M @ w1, rel=1e-13)
    # an impact of fold j: the impulse reverses its rate, M_psi^-1 e_j from the dense M
    j = n // 2
    S = np.tril(np.ones((n, n)))
    col = np.linalg.solve(S.T @ M @ S, np.eye(n)[j])
    want = v1 - (1.0 + 0.7) * v1[j] / col[j] * col
    got = v1.tolist()
    kernel.impact(j, 0.7, got)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.max(np.abs(want)))


def test_bad_iterations():
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="iterations"):
            zf.run(ZF, "library", STEP, iterations=bad)


def test_chain_kinetic_energy_from_positions():
    """T = 1/2 dpsi' M(psi) dpsi against the segments' velocities by finite differences."""
    z = ZF.replace(tip_mass=0.05)
    chain = zf.Chain.of(z)
    rng = np.random.default_rng(1)
    psi, dpsi = rng.uniform(-3, 3, z.folds), rng.uniform(-50, 50, z.folds)
    eps = 1e-7

    def state(t):
        P = chain.points(psi + t * dpsi)
        return 0.5 * (P[:-1] + P[1:]), P[-1], np.concatenate([[0.0], np.cumsum(psi + t * dpsi)])

    (c1, tip1, th1), (c0, tip0, th0) = state(eps), state(-eps)
    v, vtip, w = (c1 - c0) / (2 * eps), (tip1 - tip0) / (2 * eps), (th1 - th0) / (2 * eps)
    T = 0.5 * z.segment_mass * np.sum(v ** 2) + 0.5 * z.segment_inertia * np.sum(w ** 2) \
        + 0.5 * z.tip_mass * np.sum(vtip ** 2)
    assert chain.kinetic_energy(psi, dpsi) == pytest.approx(T, rel=1e-8)


def test_free_chain_conserves_energy():
    """No joint moments: the centripetal terms must keep T constant (RK4, small steps;
    the dense equations of this test)."""
    chain = zf.Chain.of(ZF)
    rng = np.random.default_rng(2)
    y = np.concatenate([rng.uniform(-2, 2, ZF.folds), rng.uniform(-20, 20, ZF.folds)])
    tau = np.zeros(ZF.folds)
    n = ZF.folds

    def f(y):
        return np.concatenate([y[n:], dense_accelerations(chain, y[:n], y[n:], tau)])

    T0 = chain.kinetic_energy(y[:n], y[n:])
    h = 2e-5
    for _ in range(2000):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert chain.kinetic_energy(y[:n], y[n:]) == pytest.approx(T0, rel=1e-9)


# --------------------------------------------------------------------- the deployment
@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_reference_deployments(reference_runs, name):
    """Each fold's deploy time, the settle time, the steps and the energy balance of the
    recorded reference deployments (tubefold 0.1.0's master), to 1e-12 relative.  The
    master takes the same four fixed-point iterations from the same start and makes the
    same event decisions; its floating-point operations come in another order (O(n)
    LDL^T sweeps instead of a matrix inverse), which moves the times by up to ~3e-14."""
    ref, d = REFERENCE[name], reference_runs[name]
    np.testing.assert_allclose(d.zero_times, ref["zero_times"], rtol=1e-12, atol=0)
    assert d.deploy_time == pytest.approx(ref["deploy_time"], rel=1e-12)
    assert d.until == ref["until"]
    if ref["settle_time"] is None:
        assert math.isnan(d.settle_time)
    else:
        assert d.settle_time == pytest.approx(ref["settle_time"], rel=1e-12)
    assert d.steps == ref["steps"]
    # the file's energy error: T + D + L against p dV, the ramp's share not booked
    e = d.energy()
    old = abs(e["kinetic_J"] + e["damping_J"] + e["dissipated_J"] - e["pressure_work_J"]) / e["pressure_work_J"]
    assert old == pytest.approx(ref["energy_rel_error"], rel=1e-6)


def test_deployed(main_run):
    d = main_run
    assert np.all(np.isfinite(d.zero_times))
    assert d.t[-1] == d.deploy_time  # the run ends where the last fold reaches phi = 0
    last = int(np.argmax(d.zero_times))
    assert abs(d.final_phi[last]) < 1e-12
    assert np.all(np.abs(d.phi) <= math.pi / 2 + 1e-12)  # the stops hold
    assert d.impacts >= 1 and d.dissipated[-1] == pytest.approx(0.0, abs=1e-12)
    assert 0.1 < d.deploy_time < 0.4
    assert d.fmu_calls >= 3 * ZF.folds * d.steps


def test_energy(main_run):
    """The book closes: T = p dV (both halves of every fold) + the ramp's work."""
    e = main_run.energy()
    assert e["rel_error"] < 1e-3 and e["max_rel_error"] < 1e-3
    assert 0 < -e["ramp_work_J"] < 2 * ZF.folds * ZF.wrinkling_moment * ZF.phi_reg  # at most 2 M_w phi_reg a fold


def test_convergence(fmu, main_run):
    c = zf.convergence_study(ZF, fmu, STEP, levels=3, base=main_run)
    assert max(c["rel_changes"]) <= 5e-3
    assert 1.7 < c["orders"][0] < 3.2  # second order


def test_library_law_agrees(main_run):
    lib = zf.run(ZF, "library", STEP)
    cmp = zf.compare_laws(main_run, lib)
    assert cmp["deploy_time_rel_diff"] <= 1e-6
    assert cmp["max_phi_diff_rad"] <= 1e-6
    assert cmp["max_moment_rel_diff"] <= 1e-6


def test_pressure_scaling(fmu, main_run):
    s = zf.pressure_scaling(ZF, fmu, STEP, base=main_run)
    assert s["rel_deviation"] <= 1e-3
    assert s["exponent"] == pytest.approx(-0.5, abs=2e-3)


def test_regularization_width_does_not_matter(fmu, main_run):
    r = zf.regularization_study(ZF, fmu, STEP, base=main_run)
    assert r["max_rel_change"] <= 5e-3


# ------------------------------------------------------------------------ joint damping
ZETA = 0.5  # the damping of the damped examples


@pytest.fixture(scope="module")
def damped_run(reference_runs):
    d = reference_runs["damped"]
    assert d.zfold == ZF.replace(damping=ZETA) and d.step == STEP
    return d


@pytest.mark.parametrize("bad", [-0.1, -1e-300, float("nan"), float("inf"), -float("inf"), "0.5", "abc", None,
                                 True, [0.5]])
def test_bad_damping(bad):
    with pytest.raises(ValueError, match="damping"):
        zf.ZFold(damping=bad)
    with pytest.raises(ValueError, match="damping"):
        ZF.replace(damping=bad)


def test_damping_coefficient():
    """c = 2 zeta sqrt(k J_1), k = M_w / (pi/2), J_1 the straight chain about fold 1."""
    z = ZF.replace(damping=ZETA)
    m, J, L = z.segment_mass, z.segment_inertia, z.segment_length
    J1 = sum(J + m * ((k - 0.5) * L) ** 2 for k in range(1, 6))  # segments 2..6 about x = L
    assert z.fold_inertia == pytest.approx(J1, rel=1e-14)
    assert z.joint_stiffness == pytest.approx(z.wrinkling_moment / (math.pi / 2), rel=1e-15)
    assert z.damping_coefficient == pytest.approx(2 * ZETA * math.sqrt(z.joint_stiffness * J1), rel=1e-14)
    assert ZF.damping_coefficient == 0.0
    # c ~ sqrt(p) at fixed zeta: the damped chain keeps the p^(-1/2) scaling
    assert z.replace(pressure=2 * z.pressure).damping_coefficient == pytest.approx(
        math.sqrt(2) * z.damping_coefficient, rel=1e-12)


def test_fold_potential_is_the_laws():
    """dV/dphi = 2 M (both halves; M is conjugate to psi = 2 phi), V(0) = 0."""
    phis = np.array([2e-4, 0.3, 0.8, 1.1, 1.4])
    d = 1e-7
    dV = (zf.fold_potential(ZF, phis + d) - zf.fold_potential(ZF, phis - d)) / (2 * d)
    with zf.LibraryJoints(ZF.replace(segments=6)) as ll:
        np.testing.assert_allclose(dV, 2 * np.asarray(ll.start(phis, [ZF.pressure] * 5)), rtol=1e-6)
    assert zf.fold_potential(ZF, 0.0) == 0.0
    np.testing.assert_array_equal(zf.fold_potential(ZF, -phis), zf.fold_potential(ZF, phis))
    # linear in p > 0, none at p <= 0
    np.testing.assert_allclose(zf.fold_potential(ZF, phis, 2 * ZF.pressure), 2 * zf.fold_potential(ZF, phis),
                               rtol=1e-15)
    assert not np.any(zf.fold_potential(ZF, phis, -1.0))


def test_damped_settles_straight(damped_run):
    d = damped_run
    assert d.until == "settled" and d.settled
    assert np.all(np.isfinite(d.zero_times))
    assert d.deploy_time < d.settle_time == d.t[-1] < zf.SETTLE_T_MAX * ZF.time_scale()
    assert np.all(np.abs(d.final_phi) <= zf.SETTLE_TOL)  # straight at the end
    E = d.mechanical_energy()
    assert E[-1] <= d.band_energy < E[-2]  # the first point where it holds
    # the energy left never grows (damping; the stops are elastic): settled for good
    assert np.all(np.diff(E) <= 1e-8 * E[0])
    assert np.all(np.abs(d.phi) <= math.pi / 2 + 1e-12)
    assert 0.5 < d.deploy_time < 1.0 and 2.0 < d.settle_time < 3.5


def test_damped_energy_balance(damped_run):
    """Kinetic energy + the dampers' work = p dV, at the end and all along."""
    d = damped_run
    e = d.energy()
    assert e["rel_error"] < 1e-5 and e["max_rel_error"] < 1e-5  # the ramp booked: the integrator's error
    assert e["damping_J"] > 0.99 * e["pressure_work_J"]  # nearly all dissipated
    assert np.all(np.diff(d.damping_work) >= 0.0)
    W = d.pressure_work()
    assert np.max(np.abs(d.kinetic + d.damping_work - W)) < 1e-3 * W[-1]


def test_zero_damping_is_undamped(reference_runs):
    """damping = 0 (an int) is the undamped tube: the recorded undamped deployment."""
    und = reference_runs["default"]
    z0 = ZF.replace(damping=0)
    assert z0 == ZF and z0.damping_coefficient == 0.0
    d0 = zf.run(z0, "library", STEP)
    np.testing.assert_allclose(d0.zero_times, REFERENCE["default"]["zero_times"], rtol=1e-12, atol=0)
    assert d0.until == "deployed" and d0.steps == REFERENCE["default"]["steps"]
    assert not np.any(d0.damping_work) and math.isnan(d0.settle_time)
    assert d0.summary()["settle_time"] is None
    # the damped code path tends to the undamped run as zeta -> 0
    tiny = zf.run(ZF.replace(damping=1e-12), "library", STEP, until="deployed")
    assert tiny.steps == und.steps
    assert tiny.deploy_time == pytest.approx(und.deploy_time, rel=1e-9)
    assert np.max(np.abs(tiny.phi - und.phi)) < 1e-6


def test_more_damping_dissipates_more(damped_run):
    """While the folds open, a larger zeta has taken a larger share of the pressure's work
    (the work itself is smaller: stronger damping slows the opening)."""
    runs = [zf.run(ZF.replace(damping=zeta), "library", STEP, until="deployed") for zeta in (0.1, 0.3)]
    runs.append(damped_run)
    for t in (0.02, 0.05, 0.1):
        share = [float(d.damping_work[np.searchsorted(d.t, t)] / d.pressure_work()[np.searchsorted(d.t, t)])
                 for d in runs]
        assert share[0] < share[1] < share[2] < 1.0
    assert runs[0].deploy_time < runs[1].deploy_time < damped_run.deploy_time  # and deploys more slowly


def test_settling_needs_damping_and_is_capped():
    with zf.LibraryJoints(ZF) as law:
        with pytest.raises(ValueError, match="damping"):
            zf.deploy(ZF, law, STEP, until="settled")
        with pytest.raises(ValueError, match="until"):
            zf.deploy(ZF, law, STEP, until="straight")
    # deployed (at 0.74 s) but not settled by t_max: reported, not raised
    d = zf.run(ZF.replace(damping=ZETA), "library", 2e-4, t_max=0.8)
    assert not d.settled and math.isnan(d.settle_time) and d.summary()["settle_time"] is None
    assert np.all(np.isfinite(d.zero_times)) and 0.8 < d.t[-1] < 0.8 + 2e-4 + 1e-12
    with pytest.raises(RuntimeError, match="not deployed"):
        zf.run(ZF.replace(damping=ZETA), "library", 2e-4, t_max=0.5)


def test_fmu_refuses_beyond_flat(fmu):
    """The FMU rejects |phi| > pi/2; the master says which fold and when."""
    with zf.FMUJoints(ZF, fmu) as law:
        with pytest.raises(RuntimeError, match="fold 1"):
            law.advance(0.0, 1e-4, np.full(ZF.folds, 1.6), [ZF.pressure] * ZF.folds)


# ------------------------------------------------------- TubeKinkNative.fmu, model exchange
@pytest.fixture(scope="module")
def native(native_fmu):
    with zf.FMU(native_fmu) as f:
        yield f


@pytest.mark.parametrize("partition", ["minimum-energy", "wrinkled"])
def test_me_learns_the_breakpoints(native, partition):
    """The model-exchange joints take the breakpoints from the FMU's event indicators:
    they are the library law's (+-phi_reg, +-1, +-crossover for minimum-energy)."""
    z = ZF.replace(partition=partition)
    with zf.MEJoints(z, native) as me:
        learned = me.breakpoints
    want = zf.fold_law(z).breakpoints
    assert len(learned) == len(want) == (6 if partition == "minimum-energy" else 4)
    np.testing.assert_allclose(learned, want, rtol=0, atol=1e-15)


@pytest.mark.parametrize("changes", [{}, {"damping": ZETA}], ids=["undamped", "damped"])
def test_me_deploys_as_cosimulation(native, changes):
    """Model exchange (event indicators watched, branch switched in event mode) deploys
    the tube as co-simulation does: each fold's deploy time within 1e-9 relative."""
    z = ZF.replace(**changes)
    cs = zf.run(z, native, STEP, until="deployed")
    with zf.MEJoints(z, native) as me:
        d = zf.deploy(z, me, STEP, until="deployed")
        switches = me.switches
    np.testing.assert_allclose(d.zero_times, cs.zero_times, rtol=1e-9, atol=0)
    assert d.deploy_time == pytest.approx(cs.deploy_time, rel=1e-9) and d.steps == cs.steps
    assert switches >= 2 * z.folds  # every fold has crossed +-phi_reg and more, in event mode
    assert d.law_name != cs.law_name


def test_me_passes_over_breakpoints_as_cosimulation(native):
    """events=False: the master strides over the breakpoints; the adapter sees the
    indicators change sign within the step and switches the branch, as co-simulation
    follows phi."""
    cs = zf.run(ZF, native, STEP, events=False)
    me = zf.run(ZF, native, STEP, events=False, interface="model-exchange")
    assert me.deploy_time == pytest.approx(cs.deploy_time, rel=1e-9)


@pytest.mark.parametrize("bad", ["kinklaw", "TubeKink.zip", 3.0, None])
def test_bad_law_choice(bad):
    with pytest.raises(ValueError, match="law must be"):
        zf.run(ZF, bad, STEP)


def test_me_needs_event_indicators(fmu):
    with pytest.raises(ValueError, match="model-exchange"):
        zf.MEJoints(ZF, fmu)  # TubeKink.fmu: co-simulation only
    with pytest.raises(ValueError, match="interface"):
        zf.run(ZF, fmu, STEP, interface="cs")


# ------------------------------------------------------------------------ the examples
SUMMARY_KEYS = {"deploy_time", "settle_time", "fold_times", "energy_error", "max_energy_error", "energy",
                "base_peaks", "collapse", "first_crossing", "tip_speed", "final_phi", "until", "steps",
                "event_steps", "impacts", "fmu_calls", "wall_s", "law", "step", "written"}


def test_zfold_example_quick(tubekink_fmu, tmp_path):
    """The example through TubeKink.fmu with its checks: the library's deploy time, the
    histories and pictures written, the summary of `tubefold deploy --json`."""
    js = tmp_path / "summary.json"
    r = _example("zfold_deployment", "--quick", "--checks", "--fmu", str(tubekink_fmu), "--out", str(tmp_path),
                 "--json", str(js), cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "checks: all passed" in r.stdout
    summary = json.loads(js.read_text())
    assert set(summary) == SUMMARY_KEYS
    assert summary["settle_time"] is None  # undamped
    assert len(summary["final_phi"]) == ZF.folds
    assert summary["energy_error"] < 1e-3
    assert summary["deploy_time"] == pytest.approx(REFERENCE["default"]["deploy_time"], rel=1e-6)  # FMU vs library
    for name in ("zfold_shapes.png", "zfold_histories.png", "histories.parquet"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_zfold_example_quick_damped(tubekink_fmu, tmp_path):
    """The damped scene through the FMU: runs until settled, the tube ends straight."""
    js = tmp_path / "summary.json"
    r = _example("zfold_deployment", str(ROOT / "examples" / "zfold_damped.toml"), "--quick", "--fmu",
                 str(tubekink_fmu), "--out", str(tmp_path), "--json", str(js), "--no-plots", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads(js.read_text())
    assert summary["deploy_time"] < summary["settle_time"] < zf.SETTLE_T_MAX * ZF.time_scale()
    assert summary["settle_time"] == pytest.approx(REFERENCE["damped"]["settle_time"], rel=1e-6)
    assert max(abs(x) for x in summary["final_phi"]) <= zf.SETTLE_TOL
    assert summary["energy_error"] < 1e-3


def test_zfold_example_model_exchange(native_fmu, tmp_path):
    """--interface model-exchange through TubeKinkNative.fmu: the checks pass and the
    deployment is the co-simulation's (the library's: the same tables)."""
    js = tmp_path / "summary.json"
    r = _example("zfold_deployment", "--quick", "--checks", "--interface", "model-exchange", "--fmu",
                 str(native_fmu), "--out", str(tmp_path), "--json", str(js), "--no-plots", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "TubeKinkNative.fmu by model-exchange" in r.stdout and "checks: all passed" in r.stdout
    summary = json.loads(js.read_text())
    assert summary["deploy_time"] == pytest.approx(REFERENCE["default"]["deploy_time"], rel=1e-9)


@pytest.mark.parametrize("args, words", [
    (["--damping", "-0.1"], "--damping: damping"), (["--damping", "nan"], "--damping"),
    (["--damping", "abc"], "--damping"), (["--step", "-1"], "--step: the communication step must be a number > 0"),
    (["--segments", "2"], "--segments: segments must be an integer >= 3"),
    (["--phi0", "2"], "phi0 = 2.0 rad: start below pi/2"),
    (["--segment-length", "0.1"], "too short for the kink"),
])
def test_zfold_example_bad_arguments(args, words, tmp_path):
    """Bad arguments: one clear line naming the argument and the value, exit 2, no traceback."""
    r = _example("zfold_deployment", *args, "--out", str(tmp_path), cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert words in r.stderr


def test_zfold_example_help_is_whole(tmp_path):
    r = _example("zfold_deployment", "--help", cwd=tmp_path)
    assert r.returncode == 0
    assert "the regularization width)." in r.stdout and "zfold_gas.toml" in r.stdout


@pytest.mark.parametrize("name", ["default", "damped", "gravity", "gas"])
def test_example_scenes_load(name):
    """Every scene beside the example reads; the default one is ZFold()."""
    scene, run = zf.scene.read_scene(ROOT / "examples" / f"zfold_{name}.toml")
    assert run["step"] == 1e-4
    if name == "default":
        assert scene == zf.ZFold()


def test_cli_deploy_json_and_errors(tmp_path, capsys):
    """`tubefold deploy SCENE --json`: one JSON object; a bad field: one line, exit 2."""
    from tubefold.cli import main

    scene = tmp_path / "s.toml"
    scene.write_text("[geometry]\nsegments = 3\n[run]\nstep = 2e-4\n")
    assert main(["deploy", str(scene), "--out", str(tmp_path / "o"), "--json", "--no-plots", "--csv"]) == 0
    out = capsys.readouterr().out
    summary = json.loads(out)
    assert set(summary) == SUMMARY_KEYS and summary["step"] == 2e-4 and len(summary["fold_times"]) == 2
    head = (tmp_path / "o" / "histories.csv").read_text().splitlines()[0]
    assert head.startswith("t [s],phi_1 [rad],dphi_1 [rad/s],M_1 [N m],p_1 [Pa]")
    for text, words in [("[geometry]\nradius = 0\n", "radius must be > 0, got 0"),
                        ("[loads]\ngravity = 1\n", "gravity must be a list of numbers, got 1"),
                        ("[run]\nstep = -1\n", "run.step: must be a number > 0"),
                        ("[run]\nlaw = 'x.fmu'\n", "is not a file"),
                        ("[wrong]\na = 1\n", "wrong: unknown field")]:
        scene.write_text(text)
        assert main(["deploy", str(scene), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err


def test_bending_example_quick(tubekink_fmu, tmp_path):
    r = _example("bending_experiment", "--quick", "--fmu", str(tubekink_fmu), "--out", str(tmp_path), cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ok" in r.stdout.splitlines()[-1]
    assert (tmp_path / "bending_experiment.png").stat().st_size > 10_000


# --------------------------------------------------------------- every fold-law path, FMI 3.0
@pytest.fixture(scope="module")
def native3(tmp_path_factory):
    """TubeKinkNative.fmu for FMI 3.0, as `tubefold build-fmu --kind native --fmi-version 3` builds it."""
    from tubefold.fmu_src.build import build_fmu

    with zf.FMU(build_fmu(tmp_path_factory.mktemp("fmi3") / "fmi3", "TubeKink", kind="native", fmi_version=3)) as f:
        yield f


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("interface", zf.INTERFACES)
def test_every_law_path_deploys_as_the_library(native, native3, version, interface, reference_runs):
    """TubeKinkNative.fmu, FMI 2.0 and 3.0, co-simulation and model exchange, drives the
    master with the library law's deploy times (the same tables), at constant p."""
    fmu = native if version == 2 else native3
    assert fmu.fmi_version == version
    d = zf.run(ZF, fmu, STEP, interface=interface)
    np.testing.assert_allclose(d.zero_times, REFERENCE["default"]["zero_times"], rtol=1e-12, atol=0)
    assert d.steps == REFERENCE["default"]["steps"] and d.fmu_calls > 0


@pytest.mark.parametrize("root, shape", [(0.3, "line"), (0.7, "cubic"), (1e-6, "exp")])
def test_sign_change_ends_just_past_the_root(root, shape):
    """The gas's event location: the bracket's upper end, within 1e-12 past the root,
    on f(s_hi)'s side or at it, for a root near either end and a lopsided function."""
    from tubefold.deploy.stepper import sign_change

    f = {"line": lambda s: s - root,
         "cubic": lambda s: (s - root) ** 3 + 1e-3 * (s - root),
         "exp": lambda s: math.expm1(40.0 * (s - root))}[shape]
    for g in (f, lambda x: -f(x)):  # either sign order
        s = sign_change(g, 1.0, g(0.0), g(1.0))
        assert root <= s <= root + 2e-12 and g(s) * g(1.0) >= 0.0
