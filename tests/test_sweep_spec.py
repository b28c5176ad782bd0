"""A design study's spec checked before anything runs (tubefold.deploy.spec): every case
the model refuses, and a study too large to make, are spec errors naming the field;
nothing is written.  No case runs here."""
from __future__ import annotations

import textwrap
import tracemalloc

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from tubefold.cli import main  # noqa: E402
from tubefold.deploy.case import build_model  # noqa: E402
from tubefold.deploy.spec import MAX_CASES, SpecError, parse_spec  # noqa: E402

RUN = '[run]\nstep = 1e-3\nuntil = "deployed"\n'


def refused(text: str) -> str:
    """The message of the SpecError that the spec ``RUN + text`` raises."""
    with pytest.raises(SpecError) as info:
        parse_spec(RUN + textwrap.dedent(text))
    return str(info.value)


# Each spec has a value the model (the scene) refuses: the spec names the field and the
# value, and gives the model's reason.  Before the spec checked the model's domain, each
# of these read as a study whose cases then ran and failed as rows.  A value refused
# alone is named where it is read; one the model refuses with the other fields (a start
# angle past the stop, a segment too short for the kink) when every case's model is
# built.
@pytest.mark.parametrize("text, message", [
    ("[grid]\npressure = [-100.0, 6900.0]\n", "grid.pressure[0]: pressure must be > 0, got -100.0"),
    ("[fixed]\ndamping = -0.5\n", "fixed.damping: damping must be >= 0, got -0.5"),
    ("[grid]\ndamping = {from = -1.0, to = 1.0, num = 3}\n", "grid.damping: damping must be >= 0, got -1.0"),
    ("[fixed]\nradius = 0.0\n", "fixed.radius: radius must be > 0, got 0.0"),
    ("[grid]\nsegments = [2, 3]\n", "grid.segments[0]: segments must be an integer >= 3"),
    ("[grid]\nsegments = {from = 1, to = 4}\n", "grid.segments: segments must be an integer >= 3"),
    ("[random]\nsamples = 3\nseed = 1\npressure = {choice = [6900.0, 0.0]}\n",
     "random.pressure.choice[1]: pressure must be > 0, got 0.0"),
    ("[fixed]\nphi0 = 2.0\n", "fixed.phi0 = 2.0 is outside the model's domain: phi0 = 2.0 rad"),
    ("[grid]\nphi0 = [1.2, 2.0]\n", "grid.phi0[1] = 2.0 is outside the model's domain: phi0 = 2.0 rad"),
    ("[grid]\nsegment_length = [0.23, 0.1]\n", "grid.segment_length[1] = 0.1 is outside the model's domain: "),
    ("[fixed]\nsegments = 3\nperturbation = [0.0, 0.0, 0.01]\n",
     "fixed.segments = 3 with fixed.perturbation = [0.0, 0.0, 0.01] is outside the model's domain: "),
])
def test_a_value_outside_the_models_domain_is_refused_naming_its_field(text, message):
    msg = refused(text)
    assert msg.startswith(message)
    if "outside the model's domain" in message:
        assert "nothing was run" in msg


def test_every_refused_case_is_counted_and_the_other_values_named():
    msg = refused("[grid]\nphi0 = [1.2, 2.0]\nsegment_length = [0.23, 0.1]\n")
    # 3 of the 4 cases are refused: L_seg = 0.1 m (too short for the kink), phi0 = 2 (past the stop)
    assert msg.startswith("grid.segment_length[1] = 0.1 is outside the model's domain: ")
    assert "too short for the kink" in msg
    assert msg.endswith("(3 of 4 cases refused; nothing was run; also grid.phi0[1] = 2.0)")


def test_a_refused_combination_names_the_values_that_make_it():
    # R0 = 0.05 m needs L_seg >= 2 pi R0 = 0.314 m: either value alone is fine
    msg = refused("[grid]\nradius = [0.03, 0.05]\nsegment_length = [0.23, 0.4]\n")
    assert msg.startswith("grid.radius[1] = 0.05 with grid.segment_length[0] = 0.23 is outside the model's "
                          "domain: ") and "too short for the kink" in msg
    assert "1 of 4 cases refused" in msg


def test_a_case_whose_values_are_all_refused_is_named_whole():
    msg = refused("[grid]\nphi0 = [2.0]\nsegment_length = [0.1]\n")
    assert msg.startswith("case 0 (grid.phi0[0] = 2.0, grid.segment_length[0] = 0.1): the model refuses it: ")


@pytest.mark.parametrize("dist, named", [
    ("{uniform = [-1000.0, 5000.0]}", "random.pressure.uniform: low = -1000.0 is outside the model's domain: "
                                      "pressure must be"),
    ("{uniform = [-2000.0, -1000.0]}", "random.pressure.uniform: low = -2000.0"),
    ("{normal = [-5.0, 100.0]}", "random.pressure.normal: mean = -5.0 is outside"),
])
def test_a_sampled_range_that_leaves_the_domain_is_refused(dist, named):
    # decided from the range itself, whatever the draws: 3 samples of a uniform range
    # [-1000, 5000] may all be positive
    msg = refused(f"[random]\nsamples = 3\nseed = 1\npressure = {dist}\n")
    assert msg.startswith(named)


def test_a_range_is_checked_at_every_grid_point():
    # the perturbation's range put into each grid point: fold 1 starts at phi0 + 0.03 =
    # 1.5808 rad, past the stop pi/2, at both fold counts
    ok = parse_spec(RUN + "[grid]\nsegments = [3, 5]\n[random]\nsamples = 4\nseed = 1\n"
                          "perturbation = {uniform = [-0.01, 0.01]}\n")
    assert len(ok.cases) == 8
    msg = refused("[grid]\nsegments = [3, 5]\n[random]\nsamples = 4\nseed = 1\n"
                  "perturbation = {uniform = [-0.01, 0.03]}\n")
    assert msg.startswith("random.perturbation.uniform: high = 0.03 is outside the model's domain: fold 1's start "
                          "angle")


def test_normal_draws_outside_the_domain_refuse_the_spec_naming_the_sample():
    # phi0 ~ N(1.55, 0.01): a draw above pi/2 = 1.5708 is 2.1 sd out, about 2 % of 200
    text = "[random]\nsamples = 200\nseed = 1\nphi0 = {normal = [1.55, 0.01]}\n"
    msg = refused(text)
    assert msg.startswith("random.phi0 (sample ") and "pi/2 is the stop" in msg
    assert "a normal distribution reaches every value: narrow its standard deviation" in msg
    study = parse_spec(RUN + text.replace("0.01]", "0.002]"))  # 10 sd from the stop: every draw is inside
    assert len(study.cases) == 200
    for c in study.cases:  # and the spec built every case's model
        build_model(c.params)


def test_a_grid_too_large_is_refused_by_its_count_without_making_it():
    # 10^10 cases: counted from the axes' sizes, not made (the spec's own memory stays small)
    tracemalloc.start()
    try:
        msg = refused("[grid]\npressure = {from = 1000.0, to = 10000.0, num = 100000}\n"
                      "damping = {from = 0.1, to = 1.0, num = 100000}\n")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert msg == (f"grid: 10000000000 cases (pressure 100000 x damping 100000), more than the {MAX_CASES} cases "
                   "a study may have: split it into several studies, or sample the space ([random])")
    assert peak < 50e6
    assert refused("[grid]\npressure = {from = 1.0, to = 2.0, num = 10000000000}\n").startswith(
        "grid.pressure.num: 10000000000 values, more than")
    assert refused("[grid]\nsegments = {from = 3, to = 100000000000}\n").startswith(
        "grid.segments: 99999999998 values")
    assert refused("[random]\nsamples = 10000000000\nseed = 1\npressure = {uniform = [5000.0, 6000.0]}\n") \
        .startswith("random.samples: 10000000000 samples")
    msg = refused("[grid]\npressure = {from = 1000.0, to = 10000.0, num = 1001}\ndamping = {from = 0.1, to = 1.0, "
                  "num = 1000}\n")
    assert msg.startswith("grid: 1001000 cases (pressure 1001 x damping 1000)")
    msg = refused("[grid]\npressure = {from = 1000.0, to = 10000.0, num = 1001}\n"
                  "[random]\nsamples = 1000\nseed = 1\ntip_mass = {uniform = [0.0, 0.01]}\n")
    assert msg.startswith("grid x random: 1001000 cases (pressure 1001 x 1000 samples)")


def test_the_cli_refuses_a_spec_outside_the_domain_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(RUN + "[fixed]\nsegments = 3\n[grid]\npressure = [-100.0, 6900.0]\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tubefold sweep: error: grid.pressure[0]: pressure must be > 0, got -100.0")
    assert err.count("\n") == 1
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------- gas and gravity
GAS = '[fixed]\nsegments = 3\ngas_model = "single"\nsupply = "orifice"\n'


def test_the_gas_and_gravity_fields_are_sweepable():
    study = parse_spec(RUN + GAS + textwrap.dedent("""
        [grid]
        supply_pressure = [5000.0, 8000.0]                      # the regulator [Pa abs]
        orifice_area = {from = 1e-5, to = 4e-5, num = 3, log = true}
        start_pressure = [1.0, 100.0]                           # the residual gas [Pa abs]
        gravity = [[0.0, 0.0], [0.0, -9.81]]                    # [m/s^2]
        [random]
        samples = 2
        seed = 3
        discharge_coefficient = {uniform = [0.6, 0.9]}
        """))
    assert len(study.cases) == 2 * 3 * 2 * 2 * 2
    assert study.varied == ("supply_pressure", "orifice_area", "start_pressure", "gravity", "discharge_coefficient")
    assert {tuple(c.params["gravity"]) for c in study.cases} == {(0.0, 0.0), (0.0, -9.81)}
    assert sorted({c.params["orifice_area"] for c in study.cases}) == pytest.approx([1e-5, 2e-5, 4e-5], rel=1e-12)
    assert len({c.case_id for c in study.cases}) == len(study.cases)
    rate = parse_spec(RUN + '[fixed]\nsegments = 3\ngas_model = "single"\n[grid]\n'
                            'supply_rate = [1e-4, 1e-3]\nstart_mass = [1e-7, 1e-6]\n')
    assert [(c.params["supply_rate"], c.params["start_mass"]) for c in rate.cases] == \
        [(1e-4, 1e-7), (1e-4, 1e-6), (1e-3, 1e-7), (1e-3, 1e-6)]
    table = parse_spec(RUN + '[fixed]\nsegments = 3\ngas_model = "single"\n[grid]\n'
                             'supply_table = [[[0.0, 1e-3], [0.1, 2e-3]], [[0.0, 2e-3]]]\n')
    assert [c.params["supply_table"] for c in table.cases] == [[[0.0, 1e-3], [0.1, 2e-3]], [[0.0, 2e-3]]]


@pytest.mark.parametrize("text, message", [
    ("[grid]\ngravity = [[0.0, 0.0], [0.0, 0.0]]\n", "grid.gravity: the value [0.0, 0.0] is repeated"),
    ("[grid]\ngravity = {from = 0.0, to = 9.81, num = 3}\n",
     "grid.gravity: a range {from, to, num} is for a number; give the values of gravity as a list"),
    ("[random]\nsamples = 2\nseed = 1\ngravity = {uniform = [0.0, 9.81]}\n",
     "random.gravity.uniform: gravity takes {choice = [values]}"),
    ("[grid]\ngravity = [[0.0, -9.81, 0.0]]\n", "grid.gravity[0]: gravity must be two numbers"),
    ("[grid]\nsupply_pressure = [-5.0]\n", "grid.supply_pressure[0]: supply_pressure must be > 0, got -5.0"),
    ("[grid]\nsupply_rate = [-1e-3, 1e-3]\n", "grid.supply_rate[0]: supply_rate must be >= 0, got -0.001"),
    ("[random]\nsamples = 2\nseed = 1\norifice_area = {uniform = [-1e-5, 1e-5]}\n",
     "random.orifice_area.uniform: low = -1e-05 is outside the model's domain: orifice_area must be > 0"),
    ("start_mass = 1e-6\n[grid]\nstart_pressure = [1.0, 10.0]\n",
     "fixed.start_mass = 1e-06 with grid.start_pressure[0] = 1.0 is outside the model's domain: start_pressure "
     "and start_mass: give one of them"),
])
def test_bad_gas_and_gravity_values_are_refused_naming_the_field(text, message):
    assert refused(GAS + text).startswith(message)
