"""The deployment's loads and what is watched, each against an independent fact:
gravity's static equilibrium (the static moment balance solved here by Newton's method,
written from the segments' positions), the base reaction (the rate of change of the
tube's momentum and angular momentum, from the recorded positions by central
differences), the energy book (closes, and converges at order 2 as the step halves),
the crossings (a configuration built by hand), the collapse bound, and the scene (TOML,
checks, case identities that keep the stored studies' ids)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tubefold import JointLaw
from tubefold import deploy as zf
from tubefold.deploy.scene import FIRST_FIELDS, SceneError, case_identity, load_scene

G = (0.0, -9.81)


# ------------------------------------------------------------------ the test's own mechanics
def centres(z: zf.ZFold, psi: np.ndarray):
    """Every segment's centre, the joints and the tip, from psi (rows), written out."""
    n, L = z.segments, z.segment_length
    th = np.concatenate([np.zeros(psi.shape[:-1] + (1,)), np.cumsum(psi, axis=-1)], axis=-1)
    e = np.stack([np.cos(th), np.sin(th)], axis=-1)  # (..., n, 2)
    joints = np.concatenate([np.zeros(psi.shape[:-1] + (1, 2)), np.cumsum(L * e, axis=-2)], axis=-2)
    mid = joints[..., :n, :] + 0.5 * L * e
    return mid, joints, th


def momenta(z: zf.ZFold, psi: np.ndarray, dpsi: np.ndarray):
    """Linear momentum and angular momentum about the root of the whole tube, from
    finite sums over the segments' centres (velocities differentiated by hand)."""
    n, L, m, J = z.segments, z.segment_length, z.segment_mass, z.segment_inertia
    mid, joints, th = centres(z, psi)
    w = np.concatenate([np.zeros(psi.shape[:-1] + (1,)), np.cumsum(dpsi, axis=-1)], axis=-1)
    de = np.stack([-np.sin(th), np.cos(th)], axis=-1) * w[..., None]  # d e_k / dt
    jv = np.concatenate([np.zeros(psi.shape[:-1] + (1, 2)), np.cumsum(L * de, axis=-2)], axis=-2)
    vmid = jv[..., :n, :] + 0.5 * L * de
    P = m * np.sum(vmid, axis=-2) + z.tip_mass * jv[..., n, :]

    def cross(a, b):
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

    H = m * np.sum(cross(mid, vmid), axis=-1) + J * np.sum(w, axis=-1) + z.tip_mass * cross(joints[..., n, :],
                                                                                            jv[..., n, :])
    S = m * np.sum(mid, axis=-2) + z.tip_mass * joints[..., n, :]  # first moment of mass
    return P, H, S


def static_balance(z: zf.ZFold, law: JointLaw, phi: np.ndarray) -> np.ndarray:
    """Each fold's residual M_j(phi_j) - sum over what lies beyond it of (r - r_pin) x m g:
    the outer part's moment balance about fold j's pin."""
    psi = 2.0 * phi
    mid, joints, _ = centres(z, psi)
    g = np.array(z.gravity)
    out = np.empty(z.folds)
    for j in range(z.folds):
        pin = joints[j + 1]
        moment = 0.0
        for k in range(j + 1, z.segments):
            r = mid[k] - pin
            moment += z.segment_mass * (r[0] * g[1] - r[1] * g[0])
        r = joints[z.segments] - pin
        moment += z.tip_mass * (r[0] * g[1] - r[1] * g[0])
        out[j] = law.moment(float(phi[j])) - moment
    return out


def newton(z: zf.ZFold, law: JointLaw) -> np.ndarray:
    """The static equilibrium from straight: Newton's method, finite-difference Jacobian."""
    phi = np.zeros(z.folds)
    for _ in range(40):
        F = static_balance(z, law, phi)
        Jac = np.empty((z.folds, z.folds))
        d = 1e-9
        for i in range(z.folds):
            e = np.zeros(z.folds)
            e[i] = d
            Jac[:, i] = (static_balance(z, law, phi + e) - static_balance(z, law, phi - e)) / (2 * d)
        step = np.linalg.solve(Jac, -F)
        phi += step
        if np.max(np.abs(step)) < 1e-15:
            break
    return phi


# ----------------------------------------------------------------------------- gravity
@pytest.fixture(scope="module")
def gravity_run():
    """Damped, under gravity, tip mass, settled to a narrow band."""
    z = zf.ZFold(damping=0.5, gravity=G, tip_mass=0.002)
    return zf.run(z, "library", 1e-4, settle_tol=2e-4)


def test_static_equilibrium_is_the_moment_balance(gravity_run):
    """The library's phi_eq (its Newton on the generators' form) equals the static moment
    balance written from the segments' positions and solved here, and the damped run
    under gravity settles there (not straight)."""
    z = gravity_run.zfold
    law = zf.fold_law(z)
    mine = newton(z, law)
    assert np.max(np.abs(static_balance(z, law, mine))) < 1e-12
    np.testing.assert_allclose(zf.static_equilibrium(z, zf.Chain.of(z)), mine, rtol=1e-9, atol=1e-14)
    assert np.all(np.abs(mine) < z.phi_reg) and np.all(mine < 0)  # sagging, inside the ramp
    d = gravity_run
    assert d.settled and d.deploy_time < d.settle_time
    assert np.max(np.abs(d.final_phi - mine)) <= 2e-4
    assert np.max(np.abs(d.final_phi)) > 0.3 * np.max(np.abs(mine))


def test_too_much_gravity_has_no_equilibrium():
    """Beyond what the folds hold (about 2 M_w at the root), no equilibrium near straight."""
    z = zf.ZFold(gravity=(0.0, -30.0))
    with pytest.raises(RuntimeError, match="no static equilibrium"):
        zf.static_equilibrium(z, zf.Chain.of(z))


def test_base_reaction_is_the_rate_of_momentum(gravity_run):
    """F = dP/dt - m g and M = dH/dt - S x g, with P, H, S from the recorded angles and
    rates (this file's sums) differentiated by central differences over steps of equal
    length that hold no event and no fold in or near the law's stiff ramp (whose fast
    motion the differences do not resolve)."""
    d = gravity_run
    z = d.zfold
    P, H, S = momenta(z, d.psi, d.dpsi)
    g = np.array(z.gravity)
    mass = z.segments * z.segment_mass + z.tip_mass
    t = d.t
    k = np.arange(1, t.size - 1)
    ev = np.zeros(t.size, bool)
    ev[list(d.event_rows)] = True
    smooth = np.all(np.abs(d.phi) > 10 * z.phi_reg, axis=1)
    ok = ~(ev[k - 1] | ev[k] | ev[k + 1]) & np.isclose(t[k + 1] - t[k], t[k] - t[k - 1], rtol=1e-9, atol=0)
    ok &= smooth[k - 1] & smooth[k] & smooth[k + 1]
    k = k[ok]
    assert k.size > 1000
    dt = t[k + 1] - t[k - 1]
    F = (P[k + 1] - P[k - 1]) / dt[:, None] - mass * g
    M = (H[k + 1] - H[k - 1]) / dt - (S[k, 0] * g[1] - S[k, 1] * g[0])
    base = d.base[k]
    np.testing.assert_allclose(base[:, :2], F, rtol=0, atol=2e-4 * np.max(np.abs(F)))
    np.testing.assert_allclose(base[:, 2], M, rtol=0, atol=2e-4 * np.max(np.abs(M)))
    # at rest under gravity (settled): the clamp carries the weight and its moment
    assert d.base[-1, 1] == pytest.approx(-mass * g[1], rel=1e-2)
    assert d.base[-1, 2] == pytest.approx(-(S[-1, 0] * g[1] - S[-1, 1] * g[0]), rel=1e-2)


def test_gravity_energy_is_booked(gravity_run):
    e = gravity_run.energy()
    assert e["gravity_J"] < 0.0  # the tube sags
    assert e["rel_error"] < 1e-4 and e["max_rel_error"] < 1e-4


# ----------------------------------------------------------------------- the energy book
def test_energy_book_converges_at_order_two():
    """The balance T + D + L + dU_g - W_p - W_ramp (each piece its own integral of the
    records) shrinks by about 4 when the step halves: the integrator's second order,
    under gravity and with the stops' impacts (restitution 0.8)."""
    z = zf.ZFold(gravity=(2.0, -9.81), stop_restitution=0.8, segments=4)
    errs = []
    for h in (2e-4, 1e-4, 5e-5):
        d = zf.run(z, "library", h)
        errs.append(d.energy()["max_rel_error"])
        assert d.impacts >= 1 and d.energy()["dissipated_J"] > 0
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert errs[1] < 1e-3
    assert all(1.7 < o < 2.6 for o in orders), (errs, orders)


# --------------------------------------------------------------------- crossings, collapse
def test_crossing_of_a_folded_back_chain():
    """Four segments, straight, then folded back at fold 2 so that segment 3 ends 11 mm
    from segment 1's end (capsules of radius 30 mm): the pair (1, 3) is reported at that
    instant; neighbours never count, and the packed start does not either."""
    z = zf.ZFold(segments=4)
    chain = zf.Chain.of(z)
    psi = np.array([[0.0, 0.0, 0.0], [0.0, math.pi - 0.05, 0.0], [0.0, math.pi - 0.01, 0.0]])
    t = np.array([0.0, 1.0, 2.0])
    c = zf.criteria.crossings(chain, t, psi, z.radius)
    assert c["segments"] == [1, 3] and c["time"] == 1.0
    assert c["distance"] == pytest.approx(z.segment_length * math.sin(0.05),  # segment 1's end to 3
                                          rel=1e-9)
    # the packed start (everything on each other) counts only once it has opened
    packed = np.array([[0.0, math.pi - 0.01, -(math.pi - 0.01)]] * 3)
    assert zf.criteria.crossings(chain, t, packed, z.radius) is None


def test_default_run_watches(reference_default):
    """The default undamped run: its tip swings back onto the stack (a crossing), and the
    clamp's moment exceeds the straight tube's 2 M_w (its segment 1 would kink)."""
    d = reference_default
    c = d.crossing()
    assert c is not None and 0.1 < c["time"] < d.deploy_time and c["segments"][1] - c["segments"][0] >= 2
    col = d.collapse()
    assert col["first_time"] is not None and col["max_ratio"] > 1.0
    bound = 2 * d.wrinkling_moment()
    k = np.flatnonzero(np.abs(d.base[:, 2]) > bound)[0]
    assert d.t[k] == col["first_time"]
    assert col["max_ratio"] == pytest.approx(float(np.max(np.abs(d.base[:, 2]) / bound)), rel=1e-15)


@pytest.fixture(scope="module")
def reference_default():
    return zf.run(zf.ZFold(), "library", 1e-4)


# ----------------------------------------------------------------------------- the scene
def test_scene_groups_flat_and_toml(tmp_path):
    z = zf.ZFold(geometry={"segments": 4}, loads={"gravity": [0, -9.81], "damping": 0.5})
    assert z == zf.ZFold(segments=4, gravity=(0.0, -9.81), damping=0.5)
    assert z.group("loads") == {"damping": 0.5, "stop_restitution": 1.0, "gravity": (0.0, -9.81)}
    path = tmp_path / "scene.toml"
    path.write_text("[geometry]\nsegments = 4\n[loads]\ngravity = [0.0, -9.81]\ndamping = 0.5\n")
    assert load_scene(path) == z
    assert z.replace(damping=0.0).changes() == {"segments": 4, "gravity": (0.0, -9.81)}
    import pickle

    assert pickle.loads(pickle.dumps(z)) == z and hash(z) == hash(zf.ZFold(**z.changes()))


@pytest.mark.parametrize("table, words", [
    ({"geometry": {"segmets": 4}}, "geometry.segmets"),
    ({"radius": 0.0}, "radius must be > 0, got 0.0"),
    ({"segments": 2}, "segments must be an integer >= 3"),
    ({"phi0": 2.0}, "phi0 = 2.0 rad"),
    ({"gravity": [1.0]}, "gravity must be two numbers"),
    ({"pressure": -5.0}, "pressure must be > 0"),
    ({"damping": -1.0}, "damping"),
    ({"gas_model": "double"}, "gas_model must be one of"),
    ({"supply_table": [[0.0, 1e-3], [0.0, 2e-3]]}, "supply_table[1]: the times must increase"),
    ({"start_pressure": 1.0, "start_mass": 1.0}, "give one of them"),
    ({"gas": {"segments": 3}}, "gas.segments: unknown field of [gas]"),
])
def test_bad_scene_names_the_field(table, words):
    with pytest.raises(SceneError) as exc:
        zf.scene_from_dict(table)
    assert words in str(exc.value)


def test_case_identity_keeps_the_first_schema_and_new_defaults():
    """A case id hashes the first schema's twelve fields always (the stored studies
    hashed them) and a later field only where it differs from its default: a new field
    at its default leaves every id as it was."""
    first = {f.name: (list(f.default) if isinstance(f.default, tuple) else f.default)
             for f in zf.FIELDS if f.name in FIRST_FIELDS}
    assert set(first) == set(FIRST_FIELDS) and len(FIRST_FIELDS) == 12
    every = {f.name: f.default for f in zf.FIELDS}
    assert case_identity(every) == first  # the later fields at their defaults add nothing
    assert case_identity({**every, "gravity": (0.0, -9.81)}) == {**first, "gravity": [0.0, -9.81]}
    # the id of a case of the first schema, as a study stored it (tubefold 0.1.0's spec)
    from tubefold.deploy.case import RunSettings
    from tubefold.deploy.spec import case_id

    stored = json.dumps({"params": first, "run": RunSettings().identity()}, sort_keys=True, separators=(",", ":"))
    import hashlib

    assert case_id(every, RunSettings()) == hashlib.sha256(stored.encode()).hexdigest()[:16]


def test_a_study_stored_before_the_new_fields_resumes(tmp_path):
    """A study whose table holds only the first schema's columns (as tubefold 0.1.0
    wrote it) resumes with nothing to run: its case ids are unchanged by the fields added
    since, at their defaults."""
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    from tubefold.deploy.case import COLUMNS
    from tubefold.deploy.sweep import run_sweep

    spec = tmp_path / "s.toml"
    spec.write_text('[study]\nname = "old"\n[run]\nstep = 5e-4\n[fixed]\nsegments = 3\n'
                    "[grid]\npressure = [5000.0, 6900.0]\n")
    out = tmp_path / "out"
    run_sweep(spec, str(out), workers=0, progress=False)
    table = pq.read_table(out / "cases.parquet")
    first = ["case_id", "index", *FIRST_FIELDS, "law", "step", "until", "t_max", "status", "error", "deploy_time",
             "settle_time", "fold_deploy_times", "peak_root_moment", "tip_speed", "max_fold_rate", "stop_impacts",
             "fold_stop_impacts", "energy_error", "steps", "wall_s", "worker"]
    assert set(first) < {name for name, _ in COLUMNS}
    pq.write_table(table.select(first), out / "cases.parquet")  # the first schema's table
    again = run_sweep(spec, str(out), workers=0, progress=False)
    assert again.ran == 0 and again.skipped == 2


def test_the_new_fields_are_sweepable():
    """The gas and gravity fields go in a spec's [fixed] and [grid] as the scene takes
    them (lists for gravity and a supply table); a value out of its domain is refused
    naming it; a repeated list value too."""
    pytest.importorskip("pyarrow")
    from tubefold.deploy.spec import SpecError, parse_spec

    s = parse_spec("[run]\nstep = 1e-3\n[fixed]\nsegments = 3\ngas_model = 'single'\nsupply = 'orifice'\n"
                   "[grid]\ngravity = [[0.0, -9.81], [0.0, -3.71]]\norifice_area = [1e-5, 2e-5]\n")
    assert len(s.cases) == 4 and s.cases[1].params["orifice_area"] == 2e-5
    assert s.cases[2].params["gravity"] == [0.0, -3.71]
    with pytest.raises(SpecError, match="supply_rate must be >= 0, got -1.0"):
        parse_spec("[run]\nstep = 1e-3\n[grid]\nsupply_rate = [-1.0, 1e-3]\n")
    with pytest.raises(SpecError, match="repeated"):
        parse_spec("[run]\nstep = 1e-3\n[grid]\ngravity = [[0.0, -9.81], [0.0, -9.81]]\n")
