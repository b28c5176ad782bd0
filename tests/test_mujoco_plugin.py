"""The MuJoCo plugin tubefold.fmu_joint (tubefold/deploy/engines/mujoco/plugin/): an FMI
2.0 FMU as a joint's passive force inside MuJoCo's step.

* its moments are the FMU's and the library's JointLaw's, to the bit (TubeKinkNative.fmu
  against the same FMU through fmpy and JointLaw), at the same angles, on every branch of
  the law, in both of the plugin's event modes, at the pressure its state hands to the
  FMU's input (or scales M by, for an FMU whose p is a parameter);
* a second FMU, the trivial LinearSpring (tests/mujoco_spring/spring.c): its force is
  MuJoCo's own joint spring's to rounding; model exchange converges as RK4 (order 4)
  and co-simulation with its output held over a step at order 1, stepped once a step;
  its pressure input takes the plugin's state;
* failures are MuJoCo errors naming the fold and the FMU: a missing file, a wrong GUID,
  fmi2Discard, fmi2Error, NaN, bad attributes; mj_resetData makes the data usable again;
* the data's copies (mj_copyData) carry the FMU's state.

Skips without mujoco or a C compiler.
"""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from mujoco_fmus import plugin, require_mujoco, spring_fmus  # noqa: F401  (fixtures)

mujoco = require_mujoco()

from tubefold.deploy import ZFold  # noqa: E402
from tubefold.deploy.engines.mujoco.mjcf import model_xml  # noqa: E402
from tubefold.deploy.joints import fold_law  # noqa: E402


def pendulum_xml(fmu, *, config: dict, h: float = 1e-3, inertia: float = 2.0, integrator: str = "RK4",
                 stiffness: float = 0.0) -> str:
    """One hinge about z (rotational inertia ``inertia``) with the plugin's instance "spring"."""
    cfg = {"fmu": str(fmu), "joint": "hinge", **config}
    keys = "".join(f'<config key="{k}" value="{v}"/>' for k, v in cfg.items())
    return (f'<mujoco><compiler angle="radian"/><option timestep="{h!r}" integrator="{integrator}" gravity="0 0 0"/>'
            f'<extension><plugin plugin="tubefold.fmu_joint"><instance name="spring">{keys}</instance></plugin>'
            '</extension><worldbody><body name="arm"><joint name="hinge" type="hinge" axis="0 0 1" '
            f'stiffness="{stiffness!r}"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 {inertia!r}"/></body>'
            '</worldbody></mujoco>')


def spring_config(**extra) -> dict:
    return {"input": "theta", "output": "tau", "angle_scale": "1", "parameters": "k=3.0", **extra}


def zfold_model(native_fmu, zfold=ZFold(contact="none"), events="stages", interface="auto"):
    xml = model_xml(zfold, 1e-4, law="plugin", fmu=native_fmu, interface=interface, events=events)
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def angles(law) -> np.ndarray:
    """phi on every branch: around each breakpoint, both signs, the ends of the domain."""
    b = [x for x in law.breakpoints if x > 0]
    phis = [0.0, 1e-4, 0.3, 0.7, 1.1, 1.4, 1.55, law.phi_max]
    for x in b:
        phis += [x * (1 - 1e-9), x * (1 + 1e-9), x - 1e-3, x + 1e-3]
    phis = np.array(sorted(set(phis)))
    return np.concatenate([phis, -phis[::-1]])


def plugin_moments(model, data, phis: np.ndarray) -> np.ndarray:
    """-qfrc_passive of every fold at psi = 2 phi (all folds at the same angle)."""
    out = []
    for x in phis:
        data.qpos[:] = 2.0 * x
        mujoco.mj_forward(model, data)
        out.append(-data.qfrc_passive.copy())
    return np.array(out)


# ---------------------------------------------------------------------- the kink law
@pytest.mark.parametrize("events", ["stages", "steps"])
def test_moments_equal_the_fmu_to_the_bit_and_the_library_law(plugin, native_fmu, events):
    from tubefold.deploy.fmu import FMU

    z = ZFold(contact="none")
    model, data = zfold_model(native_fmu, z, events)
    law = fold_law(z)
    phis = angles(law)
    got = plugin_moments(model, data, phis)
    assert np.all(got == got[:, :1])  # every fold the same law
    with FMU(native_fmu) as fmu:
        s = fmu.slave("reference")
        fmu.initialize(s, {"p": z.pressure, "R0": z.radius, "L": z.segment_length, "phi_reg": z.phi_reg,
                           "phi": 0.0}, {"partition": 0})
        vr_phi, vr_m = fmu.vrs("phi")[0], fmu.vrs("M")[0]
        ref = []
        for x in phis:
            s.setReal([vr_phi], [float(x)])
            ref.append(s.getReal([vr_m])[0])
        FMU.release(s)
    np.testing.assert_array_equal(got[:, 0], ref)  # the FMU's own numbers, to the bit
    np.testing.assert_array_equal(got[:, 0], [law.moment(float(x)) for x in phis])  # and JointLaw's


def test_events_at_stages_and_at_steps(plugin, native_fmu):
    """events="stages" switches the branch at any evaluation; "steps" only at the time of
    the last accepted point: a later stage continues the branch (the law beyond the
    crossover continued), the next step's first evaluation switches."""
    z = ZFold(contact="none")
    law = fold_law(z)
    b = max(law.breakpoints)  # the crossover angle
    for events in ("stages", "steps"):
        model, data = zfold_model(native_fmu, z, events)
        data.qpos[:] = 2.0 * (b + 1e-3)
        mujoco.mj_forward(model, data)
        data.time = 1e-4  # a stage within the step: the time has moved on since the accepted point
        data.qpos[:] = 2.0 * (b - 1e-3)
        mujoco.mj_forward(model, data)
        m = -data.qfrc_passive[0]
        if events == "stages":
            assert m == law.moment(b - 1e-3)
        else:  # the branch above the crossover, continued
            assert m != law.moment(b - 1e-3) and abs(m - law.moment(b + 1e-3)) < 0.05 * abs(m)


def test_pressure_reaches_the_kink_law(plugin, native_fmu):
    """TubeKinkNative.fmu takes p as an input: the plugin hands its pressure state to it,
    and the moments are JointLaw's at that pressure (none at p <= 0)."""
    z = ZFold(contact="none")
    law = fold_law(z)
    model = mujoco.MjModel.from_xml_string(model_xml(z, 1e-4, law="plugin", fmu=native_fmu))
    data = mujoco.MjData(model)
    adr = [int(model.plugin_stateadr[i]) for i in range(model.nplugin) if model.plugin_statenum[i] == 4]
    assert np.all(data.plugin_state[adr] == z.pressure)  # the attribute p is the state's start
    for p in (3450.0, 13800.0, 0.0, -5.0):
        data.plugin_state[adr] = p
        data.qpos[:] = 0.8
        mujoco.mj_forward(model, data)
        assert np.all(-data.qfrc_passive == law.moment(0.4, p))


def test_pressure_scaling_linear(plugin, spring_fmus):
    """An FMU whose p is a parameter: with pressure_scaling="linear" the plugin's pressure
    state scales M by p / p0 (exact for a law linear in p, as the kink law; none at
    p <= 0); without it a changed pressure is an error naming the fold."""
    fmu = spring_fmus["p_parameter"]
    scaled = mujoco.MjModel.from_xml_string(pendulum_xml(fmu, config=spring_config(p="2.0",
                                                                                   pressure_scaling="linear")))
    data = mujoco.MjData(scaled)
    data.qpos[0] = 0.5
    for p, factor in ((2.0, 1.0), (6.0, 3.0), (0.0, 0.0), (-1.0, 0.0)):
        data.plugin_state[0] = p
        mujoco.mj_forward(scaled, data)
        assert -data.qfrc_passive[0] == 3.0 * 2.0 * 0.5 * factor
    fixed = mujoco.MjModel.from_xml_string(pendulum_xml(fmu, config=spring_config(p="2.0")))
    data = mujoco.MjData(fixed)
    data.plugin_state[0] = 5.0
    with pytest.raises(mujoco.FatalError, match=r"'spring'.*no input 'p'.*pressure_scaling"):
        mujoco.mj_forward(fixed, data)
    with pytest.raises(ValueError, match="pressure_scaling=\"linear\" is for FMUs without a pressure input"):
        mujoco.MjModel.from_xml_string(pendulum_xml(spring_fmus["me"], config=spring_config(
            p="2.0", pressure_scaling="linear")))


# ---------------------------------------------------------------------- a linear spring
def oscillate(fmu, h: float, T: float, interface: str, k: float = 3.0, I: float = 2.0, q0: float = 0.4):
    model = mujoco.MjModel.from_xml_string(pendulum_xml(fmu, config=spring_config(interface=interface), h=h,
                                                        inertia=I))
    data = mujoco.MjData(model)
    data.qpos[0] = q0
    n = int(round(T / h))
    mujoco.mj_step(model, data, nstep=n)
    exact = q0 * math.cos(math.sqrt(k / I) * data.time)
    return data, abs(float(data.qpos[0]) - exact)


def test_linear_spring_is_a_spring(plugin, spring_fmus):
    """The LinearSpring FMU in the plugin pushes as MuJoCo's own joint stiffness k does,
    the same trajectory to rounding (model exchange, RK4)."""
    fmu = spring_fmus["me"]
    a = mujoco.MjModel.from_xml_string(pendulum_xml(fmu, config=spring_config(), h=1e-3))
    b_xml = pendulum_xml(fmu, config=spring_config(), h=1e-3).replace('stiffness="0.0"', 'stiffness="3.0"')
    b_xml = b_xml.replace('"k=3.0"', '"k=0.0"')
    b = mujoco.MjModel.from_xml_string(b_xml)
    da, db = mujoco.MjData(a), mujoco.MjData(b)
    da.qpos[0] = db.qpos[0] = 0.4
    for _ in range(2000):
        mujoco.mj_step(a, da)
        mujoco.mj_step(b, db)
    np.testing.assert_allclose(da.qpos, db.qpos, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(da.qvel, db.qvel, rtol=1e-12, atol=1e-14)


def test_model_exchange_order_4_co_simulation_order_1(plugin, spring_fmus):
    """Model exchange: the FMU at every RK4 stage, error ~ h^4.  Co-simulation: one
    fmi2DoStep a MuJoCo step, its output held over the next: error ~ h (the order the
    docs give), and the FMU stepped exactly once per step."""
    T = 2.0
    me = [oscillate(spring_fmus["me"], h, T, "model-exchange")[1] for h in (4e-2, 2e-2)]
    assert 12.0 < me[0] / me[1] < 20.0, me
    cs = [oscillate(spring_fmus["cs"], h, T, "auto") for h in (4e-3, 2e-3, 1e-3)]
    errors = [e for _, e in cs]
    assert all(1.7 < a / b < 2.3 for a, b in zip(errors, errors[1:])), errors
    data = cs[-1][0]
    assert data.plugin_state[2] == data.qpos[0]  # the accepted angle


def test_co_simulation_steps_once_per_step(plugin, spring_fmus, tmp_path):
    """CS: the plugin calls fmi2DoStep once per MuJoCo step (the FMU counts them; its
    output `steps` is read as the plugin's output in a second instance's place)."""
    fmu = spring_fmus["cs"]
    xml = pendulum_xml(fmu, config={**spring_config(), "output": "steps"}, h=1e-3)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for n in range(1, 6):
        mujoco.mj_step(model, data)
        assert -data.qfrc_passive[0] == pytest.approx(n - 1)  # held from the last step's end
        assert data.plugin_state[3] == n  # the moment at the accepted point: n steps done


def test_pressure_reaches_the_fmus_input(plugin, spring_fmus):
    """LinearSpring has a Real input p: the plugin hands its pressure state to it at
    every evaluation (tau = k p theta)."""
    model = mujoco.MjModel.from_xml_string(pendulum_xml(spring_fmus["me"], config=spring_config(p="2.0")))
    data = mujoco.MjData(model)
    assert data.plugin_state[0] == 2.0  # the attribute p is the state's start
    data.qpos[0] = 0.5
    for p in (2.0, 7.0, -1.0):
        data.plugin_state[0] = p
        mujoco.mj_forward(model, data)
        assert -data.qfrc_passive[0] == 3.0 * p * 0.5


def test_law_work_in_the_state(plugin, spring_fmus):
    """The plugin's state books the law's work: for the spring, -k (q^2 - q0^2) / 2 to the
    trapezoidal rule's error."""
    model = mujoco.MjModel.from_xml_string(pendulum_xml(spring_fmus["me"], config=spring_config(), h=1e-3))
    data = mujoco.MjData(model)
    data.qpos[0] = 0.4
    mujoco.mj_step(model, data, nstep=700)
    work = -0.5 * 3.0 * (data.qpos[0] ** 2 - 0.4 ** 2)
    assert abs(data.plugin_state[1] - work) < 1e-6 * 0.24


def test_copy_carries_the_fmu_state(plugin, native_fmu):
    model, data = zfold_model(native_fmu)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=300)
    twin = mujoco.MjData(model)
    mujoco.mj_copyData(twin, model, data)
    again = copy.copy(data)  # a new data made by mj_copyData
    for d in (data, twin, again):
        mujoco.mj_step(model, d, nstep=300)
    np.testing.assert_array_equal(twin.qpos, data.qpos)
    np.testing.assert_array_equal(again.qpos, data.qpos)


# ---------------------------------------------------------------------- failures
def test_missing_fmu_is_an_error_naming_it_and_the_fold(plugin, tmp_path):
    missing = tmp_path / "nowhere" / "TubeKinkNative.fmu"
    xml = model_xml(ZFold(contact="none"), 1e-4, law="plugin", fmu=missing)
    with pytest.raises(ValueError, match=r"tubefold.fmu_joint 'fold1' \(joint 'fold1', FMU .*nowhere.*No such file"):
        mujoco.MjModel.from_xml_string(xml)


def test_wrong_guid_is_an_error(plugin, spring_fmus, native_fmu):
    with pytest.raises(ValueError, match=r"'spring'.*LinearSpringBadGUID.fmu.*fmi2Instantiate failed.*wrong GUID"):
        mujoco.MjModel.from_xml_string(pendulum_xml(spring_fmus["wrong_guid"], config=spring_config()))
    xml = pendulum_xml(native_fmu, config={"guid": "{not-this-one}"})
    with pytest.raises(ValueError, match=r"GUID is \{.*\}, not the \{not-this-one\} asked for"):
        mujoco.MjModel.from_xml_string(xml)


def test_discard_error_and_nan_are_errors_naming_the_fold(plugin, spring_fmus, native_fmu):
    cases = [
        (spring_config(parameters="k=3.0 discard_above=0.5"), 0.6, r"fmi2GetReal\(tau\) at theta = 0.6.*fmi2Discard"
         r".*the FMU says: theta is beyond discard_above"),
        (spring_config(parameters="k=3.0 nan_above=0.5"), 0.6, r"tau = nan at theta = 0.6.*not finite"),
    ]
    for config, q, message in cases:
        model = mujoco.MjModel.from_xml_string(pendulum_xml(spring_fmus["me"], config=config))
        data = mujoco.MjData(model)
        data.qpos[0] = q
        with pytest.raises(mujoco.FatalError, match=r"tubefold.fmu_joint 'spring' \(joint 'hinge', FMU .*"
                                                    + message):
            mujoco.mj_forward(model, data)
        with pytest.raises(mujoco.FatalError):  # still failed
            mujoco.mj_forward(model, data)
        mujoco.mj_resetData(model, data)  # a fresh instance
        mujoco.mj_forward(model, data)
        assert data.qfrc_passive[0] == 0.0
    # the kink law beyond its domain: the straight partition ends before pi/2 (fmi2Discard),
    # and |phi| > pi/2 is beyond the declared range (fmi2Error at fmi2SetReal)
    z = ZFold(contact="none", partition="straight", phi0=1.2)
    model, data = zfold_model(native_fmu, z)
    data.qpos[:] = 2.0 * 1.4
    with pytest.raises(mujoco.FatalError, match=r"'fold1'.*fmi2GetReal.*fmi2Discard.*phi = 1.4 rad is outside the domain"):
        mujoco.mj_forward(model, data)
    model, data = zfold_model(native_fmu)
    data.qpos[:] = 2.0 * 1.7  # beyond pi/2 by more than the stop's tolerance
    with pytest.raises(mujoco.FatalError, match=r"'fold1'.*phi = 1.7.*beyond the input's max 1.57"):
        mujoco.mj_forward(model, data)


def test_bad_attributes_are_errors(plugin, spring_fmus):
    fmu = spring_fmus["me"]
    bad = [({"interface": "fast"}, "interface must be auto, model-exchange or co-simulation"),
           ({"parameters": "stiffness=2"}, "the FMU has no variable 'stiffness'"),
           ({"parameters": "k=soft"}, "'soft' is not a finite number"),
           ({"output": "theta"}, "'theta' .* is a Real input, not a Real output"),
           ({"angle_scale": "nan"}, "angle_scale must be a finite number"),
           ({"pressure_input": "q"}, "no Real input 'q'"),
           ({"joint": "elbow"}, "no joint named 'elbow'")]
    for change, message in bad:
        with pytest.raises(ValueError, match=message):
            mujoco.MjModel.from_xml_string(pendulum_xml(fmu, config={**spring_config(), **change}))
    with pytest.raises(ValueError, match="has no model-exchange interface"):
        mujoco.MjModel.from_xml_string(pendulum_xml(spring_fmus["cs"],
                                                    config=spring_config(interface="model-exchange")))
