"""TubeKinkNative.fmu, model exchange, through fmpy (simulate_fmu and FMU2Model).

The input phi(t) ramps and oscillates across the break points of each partition
(tubefold.joint.JointLaw.breakpoints: +-phi_reg, +-1, +-the crossover), piecewise linear
between turning points, the crossings between fmpy's output points.  Checked: with
CVode each event at the right phi (1e-9 rad), one branch change per crossing, at each
event the limit of the law on the side phi comes from before it and the law after it,
and the outputs at every other output point equal to JointLaw bit for bit; with Euler
the same, each event at the first output point past the crossing.  A break point
touched exactly, then left (the input [(0, b -+ d), (1, b), (2, b -+ d)]) gives the law's
value at every output point: from below no event (z = 0 is FMI's z <= 0 side), from
above two (in and out of the lower branch), the law on both sides.  In Event Mode the
outputs are those of the discrete state as it stands: after fmi2NewDiscreteStates the
new branch's, the values continuous-time mode then gives.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from support import FMU, NATIVE_OUTPUTS, NATIVE_VR, native_joint_law, native_outputs

VR = NATIVE_VR
VR_OUT = [VR[n] for n in NATIVE_OUTPUTS]
DT = 1e-3  # fmpy's output grid [s]
SPEED = 1.9  # rad/s along the path: the crossings fall between output points
#: turning points of the input per partition (none on a break point)
PATHS = {
    0: [0.0, 1.1, 0.95, 1.4, 1.1, 1.3, -1.3, -0.5, 0.6],
    1: [0.0, 1.1, 0.9, 1.3, 1.05, 1.45, -1.2, 0.3],
    2: [0.0, 1.1, 0.9, 1.5, -1.2, -0.8, 0.3],
}


def law_values(law, phi, p=None) -> np.ndarray:
    return np.array(native_outputs(law, phi, None if p is None else float(p)))


def input_path(law, turns):
    """Nodes (time, phi, p) through ``turns`` at SPEED, and the crossings of the break
    points (time, break point, direction)."""
    nodes, crossings, t = [(0.0, turns[0])], [], 0.0
    for a, b in zip(turns[:-1], turns[1:]):
        for x in sorted((x for x in law.breakpoints if min(a, b) < x < max(a, b)), reverse=b < a):
            crossings.append((t + abs(x - a) / SPEED, x, 1.0 if b > a else -1.0))
        t += abs(b - a) / SPEED
        nodes.append((t, b))
    return np.array([(t, x, 6900.0) for t, x in nodes], dtype=[("time", float), ("phi", float), ("p", float)]), \
        crossings


def _simulate(fmu, partition, signal, stop, solver, dt=DT):
    from fmpy import simulate_fmu

    events = []

    def logger(env, instance, status, category, message):
        if category == b"logEvents":
            events.append(message.decode())

    res = simulate_fmu(str(fmu), fmi_type="ModelExchange", solver=solver, input=signal,
                       output=["phi", "p", *NATIVE_OUTPUTS], start_values={"partition": partition}, stop_time=stop,
                       output_interval=dt, step_size=dt, record_events=True, debug_logging=True, logger=logger)
    return res, events


def _rows(res):
    """time, phi, the outputs and p (fmpy interpolates the input p too: it may differ from
    6900 Pa in the last bit between the nodes)."""
    return res["time"], res["phi"], np.stack([res[n] for n in NATIVE_OUTPUTS], axis=1), res["p"]


@pytest.mark.parametrize("solver", ["CVode", "Euler"])
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_simulate_me_events_at_the_break_points_and_outputs_the_law(native_fmu, partition, solver):
    law = native_joint_law(partition)
    signal, crossings = input_path(law, PATHS[partition])
    stop = float(signal["time"][-1])
    res, events = _simulate(native_fmu, partition, signal, stop, solver)
    t, phi, out, p = _rows(res)
    pairs = [i for i in range(len(t) - 1) if t[i + 1] == t[i]]

    # one branch change per crossing, past the break point: located by CVode's root finder
    # (1e-9 rad), or at the first output point after it (Euler; CVode where its root lands
    # on z = 0 exactly, FMI's z <= 0 side: then that event changes nothing, and
    # fmi2CompletedIntegratorStep asks for the change at the next point)
    assert len(events) == len(crossings), (events, crossings)
    for msg, (tc, b, direction) in zip(events, crossings):
        at = float(msg.rsplit("phi = ", 1)[1].split()[0])
        outward = direction * b > 0.0  # |phi| grows: the change only once z > 0; inward it may land on b (z = 0)
        assert (0.0 < (at - b) * direction if outward else 0.0 <= (at - b) * direction), (msg, b)
        assert (at - b) * direction <= SPEED * DT * (1 + 1e-6), (msg, b)
        i = min((i for i in pairs if phi[i] == at), key=lambda i: abs(t[i] - tc))
        if solver == "CVode" and abs(at - b) > 1e-9:
            assert [j for j in pairs if phi[j] == b and j < i and out[j].tolist() == out[j + 1].tolist()], (msg, b)
        if abs(at - b) <= 1e-9:  # before the event the law's limit on the side phi comes from
            before = law_values(law, b - direction * 1e-12 * max(1.0, abs(b)))
            np.testing.assert_allclose(out[i], before, rtol=0, atol=1e-8 * np.abs(before).max(), err_msg=str(b))
    for i in pairs:  # after every event: the law at phi
        np.testing.assert_array_equal(out[i + 1], law_values(law, phi[i], p[i]))
        # an event that changes nothing: with CVode only where its root lands on z = 0; fmpy's
        # Euler also reports each crossing again one step late (it reads the indicators
        # before it sets the input)
        if solver == "CVode" and out[i].tolist() == out[i + 1].tolist():
            assert phi[i] in law.breakpoints, (t[i], phi[i])
    # every other row: the law at its phi, bit for bit
    for i in range(len(t)):
        if i not in pairs:
            np.testing.assert_array_equal(out[i], law_values(law, phi[i], p[i]), err_msg=f"t = {t[i]}, phi = {phi[i]}")
    assert np.all(np.isfinite(out))


def _touch(law, b):
    """The inputs that touch the break point b at t = 1 and leave it, from below and from above."""
    d = 0.5 * law.phi_reg if abs(b) == law.phi_reg else 0.02
    return [np.array([(0.0, a, 6900.0), (1.0, b, 6900.0), (2.0, a, 6900.0)],
                     dtype=[("time", float), ("phi", float), ("p", float)]) for a in (b - math.copysign(d, b),
                                                                                     b + math.copysign(d, b))]


@pytest.mark.parametrize("solver", ["CVode", "Euler"])
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_a_break_point_touched_exactly_then_left(native_fmu, partition, solver):
    """Every break point of the partition, touched exactly and left, from inside (|phi|
    below it) and from outside: the law's value at every output point but the events;
    from inside no event, from outside one into the lower branch at b (the law's value
    there is the lower regime's) and one out of it."""
    law = native_joint_law(partition)
    for b in law.breakpoints:
        inside, outside = _touch(law, b)
        for signal, n_events in ((inside, 0), (outside, 2)):
            res, events = _simulate(native_fmu, partition, signal, 2.0, solver, dt=1e-2)
            t, phi, out, p = _rows(res)
            pairs = [i for i in range(len(t) - 1) if t[i + 1] == t[i]]
            assert len(events) == n_events, (b, signal["phi"][0], events)
            for i in range(len(t)):
                if i not in pairs:
                    np.testing.assert_array_equal(out[i], law_values(law, phi[i], p[i]), err_msg=f"b = {b}, t = {t[i]}")
                else:  # an event: the law after it (CVode may also stop at z = 0 and change nothing)
                    np.testing.assert_array_equal(out[i + 1], law_values(law, phi[i], p[i]))
            if n_events:  # into the lower branch at b exactly, out of it just after
                assert events[0].endswith(f"at phi = {b!r} rad"), events
                assert abs(float(events[1].rsplit("phi = ", 1)[1].split()[0])) > abs(b)


def test_outputs_in_event_mode_are_the_new_branchs(native_dir):
    """After fmi2NewDiscreteStates has switched the branch, Event Mode gives the new
    branch's outputs (and derivatives), the same numbers continuous-time mode then
    gives; before it, those of the branch the solver was on."""
    law = native_joint_law(1)  # straight: M* jumps at phi = 1
    f = FMU(native_dir)
    m = f.model("me")
    f.initialize(m, integers={"partition": 1}, reals={"phi": 0.99})
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    for phi in (1.003, 0.997, 1.0 + 1e-15, 1.0):
        m.setReal([VR["phi"]], [phi])
        continued = m.getReal(VR_OUT)  # the active branch, continued past b if needed
        m.completedIntegratorStep()
        m.enterEventMode()
        assert m.getReal(VR_OUT) == continued  # before the update: the branch as it stands
        m.newDiscreteStates()
        event = m.getReal(VR_OUT), m.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])
        assert event[0] == native_outputs(law, phi)  # the new branch: the law at phi
        m.enterContinuousTimeMode()
        assert (m.getReal(VR_OUT), m.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])) == event
    m.terminate()
    m.freeInstance()


class Model:
    """A model-exchange instance through fmpy's FMU2Model."""

    def __init__(self, native_dir, partition=0):
        fmu = FMU(native_dir)
        self.messages: list = []
        self.m = m = fmu.model("me", messages=self.messages, logging=False)
        fmu.initialize(m, integers={"partition": partition})
        self.event()

    def event(self):
        while self.m.newDiscreteStates()[0]:
            pass
        self.m.enterContinuousTimeMode()

    def at(self, phi):
        self.m.setReal([VR["phi"]], [phi])
        return np.array(self.m.getReal(VR_OUT))

    def completed(self):
        return self.m.completedIntegratorStep()[0]


def test_active_branch_is_continued_past_its_end_until_the_event(native_dir):
    law = native_joint_law(1)  # straight: M* jumps at phi = 1
    f = Model(native_dir, partition=1)
    f.at(0.999)
    assert f.completed()  # from branch 0 (phi = 0 at the start) to the one up to 1
    f.m.enterEventMode()
    f.event()
    np.testing.assert_allclose(f.at(0.999), law_values(law, 0.999), rtol=1e-12)
    assert not f.completed()
    below = law_values(law, 1.0)
    cont = f.at(1.004)  # continuous-time mode: still the branch below 1, continued
    assert np.abs(cont - below).max() < 0.05 * np.abs(below).max()
    assert abs(cont[0] - law_values(law, 1.004)[0]) > 0.1 * abs(below[0])  # not the branch beyond
    buf = (ctypes.c_double * 6)()
    f.m.getEventIndicators(buf, 6)
    z = np.array(buf[:])
    np.testing.assert_array_equal(z, [1.004 - 1e-3, -1.004 - 1e-3, 1.004 - 1.0, -1.004 - 1.0, 1.0, 1.0])
    d = f.m.getDirectionalDerivative(VR_OUT, [VR["phi"]], [1.0])
    assert d[0] == cont[5]  # dM/dphi of the continued branch is its dM_dphi output
    assert f.completed()  # the input left the active branch: an event is due
    f.m.enterEventMode()
    f.event()
    np.testing.assert_allclose(f.at(1.004), law_values(law, 1.004), rtol=1e-12)
    # farther than the continuation (0.01 rad) the outputs are the law at phi itself
    f.at(0.9)
    assert f.completed()
    f.m.enterEventMode()
    f.event()
    np.testing.assert_allclose(f.at(1.03), law_values(law, 1.03), rtol=1e-12)
    f.m.terminate()
    f.m.freeInstance()


def test_me_getters_discard_outside_the_domain(native_dir):
    from fmpy.fmi1 import FMICallException

    law = native_joint_law(1)
    f = Model(native_dir, partition=1)
    f.m.setReal([VR["phi"]], [1.56])  # beyond the straight domain (1.5242 rad for L/R0 = 46)
    with pytest.raises(FMICallException, match="status 2"):
        f.m.getReal(VR_OUT)
    assert any("phi = 1.56 rad is outside the domain |phi| <= 1.524" in m for _, m in f.messages), f.messages
    np.testing.assert_allclose(f.at(-0.4), law_values(law, -0.4), rtol=1e-12)  # a good phi: OK again
    assert math.isclose(f.m.getReal([VR["phi"]])[0], -0.4)
    f.m.terminate()
    f.m.freeInstance()
