"""TubeKinkNative.fmu, model exchange, through fmpy (simulate_fmu and FMU2Model).

The input phi(t) ramps and oscillates across the break points of each partition
(tubefold.joint.JointLaw.breakpoints: +-phi_reg, +-1, +-the crossover), piecewise
linear with a node at every crossing on fmpy's output grid (so that Euler, which sees
the input only there, meets each break point exactly).  Checked: each event at the
right phi (1e-9 rad), one branch change per crossing, the outputs at every output
point equal to the library law (1e-8), and at each event the left and right limits of
the law before and after it.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from support import FMU, NATIVE_OUTPUTS, NATIVE_VR, native_joint_law

VR = NATIVE_VR
VR_OUT = [VR[n] for n in NATIVE_OUTPUTS]
DT = 1e-3  # fmpy's output grid [s]
SPEED = 2.0  # rad/s along the path
TOL = 1e-8
#: turning points of the input per partition (none on a break point)
PATHS = {
    0: [0.0, 1.1, 0.95, 1.4, 1.1, 1.3, -1.3, -0.5, 0.6],
    1: [0.0, 1.1, 0.9, 1.3, 1.05, 1.45, -1.2, 0.3],
    2: [0.0, 1.1, 0.9, 1.5, -1.2, -0.8, 0.3],
}


def law_values(law, phi) -> np.ndarray:
    v = law.evaluate(float(phi))
    return np.array([v.moment, v.end_force, v.delta, v.moment_factor, v.force_factor, v.stiffness])


def input_path(law, turns):
    """Nodes (time, phi) through ``turns`` with a node at every break point crossed, all
    on the grid n * DT; and the crossings (time, break point, direction)."""
    nodes, crossings = [(0.0, turns[0])], []
    n = 0
    for a, b in zip(turns[:-1], turns[1:]):
        inside = sorted((x for x in law.breakpoints if min(a, b) < x < max(a, b)), reverse=b < a)
        prev = a
        for x in [*inside, b]:
            n += max(1, round(abs(x - prev) / SPEED / DT))
            nodes.append((n * DT, x))
            if x is not b:
                crossings.append((n * DT, x, 1.0 if b > a else -1.0))
            prev = x
    return np.array(nodes, dtype=[("time", float), ("phi", float)]), crossings


@pytest.mark.parametrize("solver", ["CVode", "Euler"])
@pytest.mark.parametrize("partition", [0, 1, 2])
def test_simulate_me_events_at_the_break_points_and_outputs_the_law(native_fmu, partition, solver):
    from fmpy import simulate_fmu

    law = native_joint_law(partition)
    signal, crossings = input_path(law, PATHS[partition])
    stop = float(signal["time"][-1])
    events = []

    def logger(env, instance, status, category, message):
        if category == b"logEvents":
            events.append(message.decode())

    res = simulate_fmu(str(native_fmu), fmi_type="ModelExchange", solver=solver, input=signal,
                       output=["phi", *NATIVE_OUTPUTS], start_values={"partition": partition}, stop_time=stop,
                       output_interval=DT, step_size=DT, record_events=True, debug_logging=True, logger=logger)
    t, phi = res["time"], res["phi"]
    out = np.stack([res[n] for n in NATIVE_OUTPUTS], axis=1)

    # one branch change per crossing, at the break point
    assert len(events) == len(crossings), (events, crossings)
    for msg, (tc, b, _) in zip(events, crossings):
        at = float(msg.rsplit("phi = ", 1)[1].split()[0])
        assert abs(at - b) <= 1e-9, (msg, b)
    # the recorded events: a pair of rows at one time; those at crossings jump from the
    # left to the right limit of the law
    pairs = [i for i in range(len(t) - 1) if t[i + 1] == t[i]]
    at_crossing, jumps = [], 0
    for tc, b, direction in crossings:
        (i,) = [i for i in pairs if abs(phi[i] - b) <= 1e-9 and abs(t[i] - tc) <= 1e-6] or [None]
        assert i is not None, (tc, b, [(t[i], phi[i]) for i in pairs])
        at_crossing.append(i)
        step = 1e-12 * max(1.0, abs(b))
        before, after = law_values(law, b - direction * step), law_values(law, b + direction * step)
        scale = np.maximum(1.0, np.abs(after))
        np.testing.assert_allclose(out[i], before, rtol=0, atol=TOL * scale.max(), err_msg=f"before {b}")
        np.testing.assert_allclose(out[i + 1], after, rtol=0, atol=TOL * scale.max(), err_msg=f"after {b}")
        if np.abs(after - before).max() > 1e-6:  # M* jumps (1, the crossover) or dM/dphi (phi_reg)
            jumps += 1
    assert jumps >= len(crossings) - sum(abs(b) == 1.0 for _, b, _ in crossings if partition == 2)
    if solver == "CVode":
        assert len(pairs) == len(crossings)
    else:  # fmpy's Euler also reports each crossing one step late (it reads the indicators
        # before it sets the input); those events change nothing
        for i in set(pairs) - set(at_crossing):
            np.testing.assert_array_equal(out[i], out[i + 1])
    # every other row: the law at its phi
    skip = {j for i in at_crossing for j in (i, i + 1)}
    rows = [i for i in range(len(t)) if i not in skip]
    ref = np.array([law_values(law, phi[i]) for i in rows])
    got = out[rows]
    bad = np.abs(got - ref) > TOL * np.maximum(1.0, np.abs(ref))
    # rows exactly on a break point after a crossing hold the branch entered: its limit
    for r, k in zip(*np.nonzero(bad)):
        i = rows[r]
        hits = [(b, d) for tc, b, d in crossings if phi[i] == b and abs(t[i] - tc) <= 1.5 * DT]
        assert hits, (t[i], phi[i], NATIVE_OUTPUTS[k], got[r, k], ref[r, k])
        b, d = hits[0]
        assert abs(got[r, k] - law_values(law, b + d * 1e-12)[k]) <= TOL * max(1.0, abs(ref[r, k]))
    assert np.all(np.isfinite(out))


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
