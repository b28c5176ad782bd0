"""The z-fold deployed in MuJoCo (tubefold/deploy/engines/mujoco/): the MJCF model, the
runner, its books, against the planar master.

* agreement: contact off, gravity off, parallel folds, hinges on the axis: every fold's
  deployment time equals the planar master's within 1e-4 of the deployment time,
  undamped (two stop impacts) and damped (zeta = 0.5), at a converged step (the step
  and half of it agree, the error falls with the step), with the plugin and with the
  library's law in the callback; the base reaction from MuJoCo's force sensor equals
  the planar master's;
* contact: the default undamped scene with contact on: no segment passes through
  another (their axes stay 2 R0 apart less what a contact reaches into its skin), the
  largest penetration within the margin, the energy lost in contacts booked (the
  balance closes, at order 2);
* ground and gravity: a tube that cannot hold itself up deploys onto the ground and
  comes to rest on it, the base and the ground carrying its weight; hanging from a rig
  it comes to rest straight, the base carrying it;
* tilted folds: out-of-plane motion, the energy balanced;
* the scene's [mujoco] group, the MJCF (it loads in MuJoCo on its own), `tubefold
  deploy --engine mujoco --mjcf`, and a bad FMU path;
* the quiet path (the steps where nothing can happen in one rollout) gives the careful
  path's steps and records to the bit, in every kind of scene, and takes most steps;
  the cubic Hermite interpolant's first root; the book's kinetic energy is the
  recorded state's; the gas's table times and the choke's end end steps.

Skips without mujoco or a C compiler.
"""
from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from mujoco_fmus import plugin, require_mujoco  # noqa: F401  (fixtures)

mujoco = require_mujoco()

from tubefold.cli import main  # noqa: E402
from tubefold.deploy import SceneError, ZFold, run  # noqa: E402
from tubefold.deploy.engines.mujoco import deploy, model_xml, write_mjcf  # noqa: E402
from tubefold.deploy.engines.mujoco.mjcf import LIMIT_TOLERANCE  # noqa: E402

PLANAR = dict(contact="none")


@pytest.fixture(scope="module")
def planar_refs():
    """The planar master at a fine step (second order: ~1e-6 of the deployment time)."""
    return {zeta: run(ZFold(damping=zeta), "library", 1.25e-5, until="deployed") for zeta in (0.0, 0.5)}


@pytest.mark.parametrize("zeta", [0.0, 0.5])
def test_agrees_with_the_planar_master_at_a_converged_step(plugin, native_fmu, planar_refs, zeta):
    ref = planar_refs[zeta]
    z = ZFold(damping=zeta, **PLANAR)
    runs = {h: deploy(z, h, fmu=native_fmu, until="deployed") for h in (1e-4, 5e-5)}
    errors = {h: np.max(np.abs(d.zero_times - ref.zero_times)) / ref.deploy_time for h, d in runs.items()}
    print(f"zeta = {zeta}: fold times' largest error against the planar master", errors)
    for d in runs.values():
        assert d.impacts == ref.impacts  # the stops: 2 undamped, none damped
    assert max(errors.values()) < 1e-4
    # converged: the two steps agree as well as each agrees with the reference
    gap = np.max(np.abs(runs[1e-4].zero_times - runs[5e-5].zero_times)) / ref.deploy_time
    assert gap < 1e-4
    # the clamp's reaction from MuJoCo's force and torque sensors is the planar master's
    d = runs[5e-5]
    k = np.searchsorted(d.t, ref.t[1:-1:97])
    near = np.abs(d.t[k] - ref.t[1:-1:97]) < 1e-12
    i = np.arange(1, ref.t.size - 1, 97)[near]
    scale = float(np.max(np.abs(ref.base)))
    np.testing.assert_allclose(d.base_force[k[near], :2], ref.base[i, :2], atol=2e-3 * scale)
    np.testing.assert_allclose(d.base_torque[k[near], 2], ref.base[i, 2], atol=2e-3 * scale)


def test_the_callback_law_agrees_with_the_plugin(plugin, native_fmu):
    z = ZFold(**PLANAR)
    a = deploy(z, 1e-4, fmu=native_fmu)
    b = deploy(z, 1e-4, law="callback")
    assert np.max(np.abs(a.zero_times - b.zero_times)) < 1e-5 * a.deploy_time
    assert a.energy()["max_rel_error"] < 2e-4 and b.energy()["max_rel_error"] < 2e-4


def test_step_convergence_and_the_energy_book(plugin, native_fmu, planar_refs):
    """The deployment time converges (its error shrinks with the step at least as fast
    as h: the runner cuts MuJoCo's step at the law's breakpoints and the stops), and the
    energy book closes at order 2 (the trapezoidal rule of the law's work)."""
    ref = planar_refs[0.0]
    z = ZFold(**PLANAR)
    runs = [deploy(z, h, fmu=native_fmu) for h in (4e-4, 2e-4, 1e-4)]
    err = [abs(d.deploy_time - ref.deploy_time) / ref.deploy_time for d in runs]
    book = [d.energy()["max_rel_error"] for d in runs]
    print("deploy-time errors", err, "energy book", book)
    assert err[2] < err[0] / 4 and err[2] < 5e-6
    assert book[0] / book[1] > 3.0 and book[1] / book[2] > 3.0 and book[2] < 1e-4


def test_plain_mujoco_events_cost_accuracy(plugin, native_fmu, planar_refs):
    """Without the cuts (events = "stages": the plugin switches the law's branch where
    MuJoCo's stages meet a breakpoint) the error at the same step is far larger: the
    cost of MuJoCo not locating events (docs/theory.md §14)."""
    ref = planar_refs[0.5]
    z = ZFold(damping=0.5, **PLANAR)
    located = deploy(z, 1e-4, fmu=native_fmu, until="deployed")
    plain = deploy(z.replace(events="stages"), 1e-4, fmu=native_fmu, until="deployed")
    e_located = abs(located.deploy_time - ref.deploy_time) / ref.deploy_time
    e_plain = abs(plain.deploy_time - ref.deploy_time) / ref.deploy_time
    assert e_plain > 10 * e_located and e_plain < 1e-3


# ---------------------------------------------------------------------- contact
def segment_axes(model, data, psi: np.ndarray) -> np.ndarray:
    """The segments' axes (start, end) in the world, (k, segments, 2, 3), at the rows psi."""
    gid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"segment{k + 1}") for k in range(model.nbody - 1)]
    out = []
    for q in psi:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        rows = []
        for g in gid:
            c, R = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
            half = model.geom_size[g, 1]
            rows.append([c - half * R[:, 2], c + half * R[:, 2]])
        out.append(rows)
    return np.array(out)


def segment_distance(a0, a1, b0, b1, samples: int = 41) -> np.ndarray:
    """The least distance of two 3D segments (rows), by sampling each finely."""
    s = np.linspace(0.0, 1.0, samples)
    pa = a0[:, None, :] + s[None, :, None] * (a1 - a0)[:, None, :]
    pb = b0[:, None, :] + s[None, :, None] * (b1 - b0)[:, None, :]
    return np.min(np.linalg.norm(pa[:, :, None, :] - pb[:, None, :, :], axis=-1), axis=(1, 2))


def test_contact_no_segment_passes_through_another(plugin, native_fmu):
    z = ZFold()  # the default scene: undamped, contact on (hinges at the edges: the stack's layers 2 R0 apart)
    runs = {h: deploy(z, h, fmu=native_fmu) for h in (1e-4, 5e-5)}
    d = runs[5e-5]
    c = d.contact_summary()
    assert c["pairs"] >= 2 and c["episodes"] >= 2  # the tube swings back onto itself
    assert c["max_penetration"] <= c["margin"] and c["max_depth"] <= c["margin"]
    model = mujoco.MjModel.from_xml_string(d.xml)
    data = mujoco.MjData(model)
    axes = segment_axes(model, data, d.psi[::5])
    n, R = z.segments, z.radius
    for a in range(n):
        for b in range(a + 2, n):
            dist = segment_distance(axes[:, a, 0], axes[:, a, 1], axes[:, b, 0], axes[:, b, 1])
            assert np.min(dist) >= 2 * R - c["margin"], (a + 1, b + 1, float(np.min(dist)))
    # the energy lost in contacts is booked: the balance closes, better at the finer step
    e = [r.energy() for r in runs.values()]
    assert e[1]["contact_J"] > 1.0
    assert e[1]["max_rel_error"] < e[0]["max_rel_error"] / 1.5 and e[1]["max_rel_error"] < 3e-3, e
    s = d.summary()
    assert s["first_crossing"]["time"] == c["first_time"] and s["contacts"]["pairs"] == c["pairs"]


# ---------------------------------------------------------------------- ground and gravity
def test_comes_to_rest_on_the_ground_carrying_its_weight(plugin, native_fmu):
    """At 2000 Pa the folds hold less than the tube's weight (2 M_w < its moment at the
    root): clamped horizontally above a ground plane, gravity down in the chain's plane,
    the tube deploys onto the ground and comes to rest there; the base's force and the
    ground's carry its weight."""
    z = ZFold(damping=0.5, gravity=(0.0, -9.81), ground="plane", friction=0.3, phi0=1.2, hinge="axis",
              pressure=2000.0)
    d = deploy(z, 1e-4, fmu=native_fmu, until="settled")
    W = z.segments * z.segment_mass * 9.81
    assert d.settled and d.kinetic[-1] < 1e-12
    support = d.base_force[-1] + d.ground_force[-1]
    np.testing.assert_allclose(support, [0.0, W, 0.0], atol=1e-6 * W)
    assert d.ground_force[-1, 1] > 0.3 * W  # the ground carries much of it
    assert d.contact_summary()["pairs"] >= 1 and d.energy()["max_rel_error"] < 1e-3


def test_hanging_from_a_rig_the_base_carries_the_weight(plugin, native_fmu):
    z = ZFold(damping=0.5, gravity=(9.81, 0.0), contact="none")
    d = deploy(z, 2e-4, fmu=native_fmu, settle_tol=1e-4)
    W = z.segments * z.segment_mass * 9.81
    assert d.settled and np.max(np.abs(d.final_phi)) <= 1e-4
    np.testing.assert_allclose(d.base_force[-1], [-W, 0.0, 0.0], atol=1e-2 * W)
    assert abs(d.base_force[-1, 0] + W) < 1e-4 * W


# ---------------------------------------------------------------------- tilted folds
def test_tilted_folds_move_out_of_the_plane_and_balance_energy(plugin, native_fmu):
    z = ZFold(fold_tilts=(0.2, -0.15, 0.1), **PLANAR)
    d = deploy(z, 1e-4, fmu=native_fmu)
    assert math.isfinite(d.deploy_time)
    z_tip = np.max(np.abs(d.tip_velocity[:, 2]))
    assert z_tip > 0.1  # [m/s] out of the plane
    assert np.max(np.abs(deploy(ZFold(**PLANAR), 1e-4, fmu=native_fmu).tip_velocity[:, 2])) == 0.0
    assert d.energy()["max_rel_error"] < 2e-4


# ---------------------------------------------------------------------- the model, the scene, the command
def test_mjcf_is_the_wall_model_and_loads_on_its_own(plugin, native_fmu, tmp_path):
    z = ZFold(tip_mass=0.01)
    path = write_mjcf(tmp_path / "zfold.xml", z, 1e-4, fmu=native_fmu)
    root = ET.parse(path).getroot()
    bodies = root.findall(".//body")
    assert [b.get("name") for b in bodies] == [f"segment{k}" for k in range(1, 7)]
    inertial = [b.find("inertial") for b in bodies]
    for b in inertial[:-1]:
        assert float(b.get("mass")) == z.segment_mass
        assert [float(x) for x in b.get("diaginertia").split()][1] == pytest.approx(z.segment_inertia, rel=1e-15)
    assert float(inertial[-1].get("mass")) == pytest.approx(z.segment_mass + 0.01, rel=1e-15)
    assert root.find("compiler").get("inertiafromgeom") == "false"
    assert float(root.find("default/geom").get("size")) == z.radius
    assert len(root.findall("contact/exclude")) == z.folds
    assert len(root.findall(".//body/joint")) == z.folds and len(root.findall("extension/plugin/instance")) == z.folds
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    np.testing.assert_array_equal(data.qpos, 2.0 * z.initial_phi())
    np.testing.assert_allclose(model.body_mass[1:], [z.segment_mass] * 5 + [z.segment_mass + 0.01], rtol=1e-15)
    mujoco.mj_step(model, data, nstep=500)  # on its own: the plugin's events at stages, the stops MuJoCo's limits
    assert np.all(np.abs(data.qpos) <= math.pi + 2 * LIMIT_TOLERANCE)


def test_scene_group_is_checked():
    for bad, message in [({"integrator": "leapfrog"}, "integrator must be one of"),
                         ({"contact": True}, "contact must be one of"),
                         ({"fold_tilts": [0.1] * 6}, "fold_tilts has 6 angles for 5 folds"),
                         ({"timestep": -1e-4}, "timestep must be > 0"),
                         ({"friction": -0.1}, "friction must be >= 0")]:
        with pytest.raises(SceneError, match=message):
            ZFold(mujoco=bad)
    z = ZFold(mujoco={"ground": "plane", "gravity_normal": -9.81})
    assert z.group("mujoco")["ground"] == "plane" and z.changes() == {"ground": "plane", "gravity_normal": -9.81}


def test_deploy_command_with_mujoco(plugin, native_fmu, tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text('[loads]\ndamping = 0.5\n[mujoco]\ncontact = "none"\n[run]\nengine = "mujoco"\n'
                     f'law = "{native_fmu}"\nuntil = "deployed"\n')
    xml = tmp_path / "model.xml"
    assert main(["deploy", str(scene), "--out", str(tmp_path / "out"), "--json", "--mjcf", str(xml), "--csv"]) == 0
    s = json.loads(capsys.readouterr().out)
    planar_keys = set(run(ZFold(damping=0.5), "library", 1e-3, until="deployed").summary())
    assert planar_keys <= set(s) and s["engine"] == "mujoco" and "contacts" in s
    assert abs(s["deploy_time"] - 0.7356753) < 1e-5
    assert xml.is_file() and (tmp_path / "out" / "histories.csv").is_file()
    assert main(["deploy", str(scene), "--out", str(tmp_path / "out"), "--law", str(tmp_path / "none.fmu")]) == 2
    assert "none.fmu" in capsys.readouterr().err


def test_bad_fmu_path_is_a_clear_error(plugin, tmp_path):
    with pytest.raises(ValueError, match=r"fold1.*FMU .*missing.fmu.*No such file"):
        deploy(ZFold(**PLANAR), 1e-4, fmu=tmp_path / "missing.fmu")
    with pytest.raises(ValueError, match="law must be one of plugin, callback"):
        deploy(ZFold(**PLANAR), 1e-4, law="python")


def test_mjcf_for_the_callback_has_no_plugin():
    xml = model_xml(ZFold(), 1e-4, law="callback")
    assert "tubefold.fmu_joint" not in xml and 'name="power"' in xml
    with pytest.raises(ValueError, match="needs the law's FMU"):
        model_xml(ZFold(), 1e-4)


def test_a_sweep_in_mujoco(plugin, native_fmu, tmp_path):
    """engine = "mujoco" in a study's [run]: every case in MuJoCo (the plugin hosting the
    study's FMU), the rows as the planar engine's, the engine in the case id."""
    from tubefold.deploy.spec import parse_spec
    from tubefold.deploy.store import ResultStore
    from tubefold.deploy.sweep import run_sweep

    text = ('[study]\nname = "mujoco"\n[run]\nengine = "mujoco"\nlaw = "TubeKinkNative.fmu"\n'
            f'fmu = "{native_fmu}"\nstep = 1e-4\nuntil = "deployed"\n'
            '[fixed]\ndamping = 0.5\ncontact = "none"\n[grid]\npressure = [6900.0, 13800.0]\n')
    spec = tmp_path / "study.toml"
    spec.write_text(text)
    result = run_sweep(str(spec), str(tmp_path / "out"), workers=0, progress=False)
    rows = ResultStore(str(tmp_path / "out")).load().to_pylist()
    assert result.failed == 0 and [r["status"] for r in rows] == ["ok", "ok"]
    assert {r["engine"] for r in rows} == {"mujoco"}
    t = sorted((r["pressure"], r["deploy_time"]) for r in rows)
    assert abs(t[0][1] - 0.7356753) < 1e-5 and abs(t[1][1] / t[0][1] - 2 ** -0.5) < 1e-5
    planar = parse_spec(text.replace('engine = "mujoco"\n', ""))
    assert planar.cases[0].case_id not in {r["case_id"] for r in rows}  # the engine is in the id


def test_the_gas_drives_the_folds_in_mujoco(plugin, native_fmu):
    """examples/zfold_gas.toml (nitrogen through a choked orifice, one control volume):
    the gas's pressure reaches each fold's FMU through its p input every step; the
    deployment and the gas's pressure match the planar gas master's."""
    from pathlib import Path

    from tubefold.deploy.scene import read_scene

    z = read_scene(Path(__file__).resolve().parents[1] / "examples" / "zfold_gas.toml")[0].replace(contact="none")
    ref = run(z, "library", 5e-5, until="deployed")
    d = deploy(z, 1e-4, fmu=native_fmu, until="deployed")
    assert np.max(np.abs(d.zero_times - ref.zero_times)) < 1e-5 * ref.deploy_time
    g, gr = d.summary()["gas"], ref.summary()["gas"]
    assert abs(g["pressure_peak"] - gr["pressure_peak"]) < 1e-4 * gr["pressure_peak"]
    assert g["mass_supplied"] == pytest.approx(gr["mass_supplied"], rel=1e-5)
    assert d.pressure[0, 0] < 100.0 < d.pressure[-1, 0]  # from the residual gas up
    assert d.energy()["max_rel_error"] < 1e-4


def test_build_mujoco_plugin_command(tmp_path, capsys):
    from mujoco_fmus import require_compiler

    require_compiler()
    assert main(["build-mujoco-plugin", "--out", str(tmp_path)]) == 0
    built = capsys.readouterr().out.strip()
    assert built == str(tmp_path / "libtubefold_fmu_joint.so") and (tmp_path / "libtubefold_fmu_joint.so").is_file()


# ---------------------------------------------------------------------- the quiet path
HISTORIES = ("t", "psi", "dpsi", "moments", "kinetic", "potential", "law_work", "constraint_work", "damping_work",
             "impact_loss", "base_force", "base_torque", "tip_velocity", "ground_force", "pressure")


@pytest.mark.parametrize("name, scene, step, kw, share", [
    ("damped, deployed", dict(damping=0.5, **PLANAR), 8e-4, dict(until="deployed"), 0.45),
    ("damped, settled", dict(damping=0.5, **PLANAR), 4e-4, {}, 0.85),
    ("undamped, two impacts", PLANAR, 4e-4, {}, 0.6),
    ("contact", {}, 1e-4, {}, 0.4),
    ("tilted, damped, settled", dict(damping=0.5, fold_tilts=(0.2, -0.15, 0.1), **PLANAR), 4e-4, {}, 0.8),
    ("callback", dict(events="stages", **PLANAR), 2e-4, dict(law="callback"), 0.9),
])
def test_the_quiet_path_takes_the_careful_steps_to_the_bit(plugin, native_fmu, name, scene, step, kw, share):
    """Where no fold can reach a breakpoint or a stop and no contact can begin, MuJoCo's
    steps run in one rollout: the same steps, events, times and records as one step at a
    time, to the bit; and the rollouts take at least ``share`` of the steps (with
    contact, the steps in contact are the careful path's)."""
    z = ZFold(**scene)
    fmu = {} if kw.get("law") == "callback" else {"fmu": native_fmu}
    careful = deploy(z, step, quiet=False, **fmu, **kw)
    quiet = deploy(z, step, **fmu, **kw)
    assert careful.quiet_steps == 0 and quiet.quiet_steps > share * quiet.steps, (quiet.quiet_steps, quiet.steps)
    for key in HISTORIES:
        np.testing.assert_array_equal(getattr(quiet, key), getattr(careful, key), err_msg=key)
    np.testing.assert_array_equal(quiet.zero_times, careful.zero_times)
    assert (quiet.steps, quiet.event_steps, quiet.impacts) == (careful.steps, careful.event_steps, careful.impacts)
    assert quiet.settle_time == careful.settle_time or (math.isnan(quiet.settle_time)
                                                        and math.isnan(careful.settle_time))
    assert quiet.contacts == careful.contacts


def test_hermite_root_is_the_first_root():
    from tubefold.deploy.engines.mujoco import hermite_root

    def f(s, p0, p1, m0, m1):
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1

    rng = np.random.default_rng(7)
    grid = np.linspace(0.0, 1.0, 20001)
    for _ in range(2000):
        p0 = rng.uniform(-1, 1) * 10 ** rng.uniform(-12, 0)
        p1 = -math.copysign(rng.uniform(0, 1) * 10 ** rng.uniform(-6, 0), p0)
        m0, m1 = rng.uniform(-3, 3, 2)
        s = hermite_root(p0, p1, m0, m1)
        values = f(grid, p0, p1, m0, m1)
        first = grid[np.argmax(np.sign(values) != np.sign(p0))]  # the first grid point past the first root
        assert 0.0 < s <= first and abs(f(s, p0, p1, m0, m1)) <= 4e-15 * max(1.0, abs(m0), abs(m1))
    # a fold just past a breakpoint that comes back to it at once (it dips below and rises again)
    s = hermite_root(-2e-12, 1.69e-5, 8.34e-5, 2.94e-3)
    assert 2e-8 < s < 3e-8
    assert hermite_root(1.0, 0.0, -1.0, -1.0) == 1.0 and hermite_root(1.0, -1.0, -2.0, -2.0) == 0.5


def test_the_books_kinetic_energy_is_the_recorded_states(plugin, native_fmu):
    """The book's kinetic energy is MuJoCo's 1/2 v.M(q).v at each recorded state (after
    mj_step MuJoCo 4.1's e_kinetic sensor holds the last RK4 stage's)."""
    z = ZFold(damping=0.5, **PLANAR)
    d = deploy(z, 4e-4, fmu=native_fmu, until="deployed")
    model = mujoco.MjModel.from_xml_string(d.xml)
    data = mujoco.MjData(model)
    M = np.zeros((model.nv, model.nv))
    rows = np.linspace(0, d.t.size - 1, 40).astype(int)
    T = []
    for q, v in zip(d.psi[rows], d.dpsi[rows]):
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_fwdPosition(model, data)
        mujoco.mj_fullM(model, data, M)
        T.append(0.5 * v @ M @ v)
    np.testing.assert_allclose(d.kinetic[rows], T, rtol=1e-12, atol=1e-15)


def test_the_gas_events_end_steps(plugin, native_fmu):
    """The supply table's times and the instant the orifice stops choking end MuJoCo's
    steps, as they end the planar master's."""
    from tubefold.deploy.loads import supply_of

    z = ZFold(gas_model="single", start_pressure=10.0, supply="mass-flow", damping=0.5, contact="none",
              supply_table=((0.0, 1e-3), (0.01234, 4e-3), (0.05, 2e-3)))
    d = deploy(z, 2e-4, fmu=native_fmu, until="deployed")
    for t in (0.01234, 0.05):
        assert np.min(np.abs(d.t - t)) <= 1e-15
    assert d.gas_events == 2 and d.summary()["gas_events"] == 2
    z = ZFold(gas_model="single", start_pressure=10.0, supply="orifice", orifice_area=2e-5, damping=0.5,
              contact="none")
    d = deploy(z, 2e-4, fmu=native_fmu, until="deployed")
    p_c = supply_of(z).critical_pressure
    k = np.argmax(d.gas["p_abs"] >= p_c)
    assert 0 < k and abs(d.gas["p_abs"][k] - p_c) <= 1e-9 * p_c and d.gas_events >= 1
