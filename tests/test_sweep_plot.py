"""`tubefold sweep-plot`: what its pictures show (units in the labels and legends, log
axes against the pressure, the peak base moment and the tip speed beside the times,
whole cases in the histogram) and how they are written (150 dpi PNG)."""
from __future__ import annotations

import struct

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")
pytest.importorskip("matplotlib")

import matplotlib.pyplot as plt  # noqa: E402

from tubefold.cli import main  # noqa: E402
from tubefold.deploy.sweep import run_sweep  # noqa: E402
from tubefold.deploy.sweep_plot import DPI, study_figures  # noqa: E402

SPEC = """[study]
name = "mc"
[run]
step = 5e-4
until = "settled"
[fixed]
segments = 3
[grid]
pressure = [5000.0, 9000.0]
damping = [0.5, 1.0]
[random]
samples = 3
seed = 2
method = "latin-hypercube"
perturbation = {uniform = [-0.003, 0.003]}
"""


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A small Monte Carlo study (2 x 2 grid x 3 samples), run once in this process."""
    root = tmp_path_factory.mktemp("plot")
    spec = root / "mc.toml"
    spec.write_text(SPEC)
    run_sweep(spec, str(root / "out"), workers=0, progress=False)
    return str(root / "out")


@pytest.fixture(scope="module")
def figures(results):
    figs = study_figures(results)
    yield figs
    for fig in figs.values():
        plt.close(fig)


def visible(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def test_every_quantity_is_drawn_with_its_unit(figures):
    assert sorted(figures) == ["histogram.png", "overview.png", "vs_damping.png", "vs_perturbation.png",
                               "vs_pressure.png"]
    labels = [ax.get_ylabel() for ax in visible(figures["vs_pressure.png"])]
    assert labels == ["deployment time [s]", "settling time [s]", "peak base moment [N m]",
                      "tip speed at deployment [m/s]"]
    assert {ax.get_xlabel() for ax in visible(figures["vs_pressure.png"])} == {"pressure [Pa]"}
    assert {ax.get_xlabel() for ax in visible(figures["vs_perturbation.png"])} == {"perturbation RMS [rad]"}
    overview = figures["overview.png"]
    assert len(visible(overview)) == 4 * 3  # each quantity against each varied parameter


def test_legends_give_the_values_with_their_unit(figures):
    against_damping = visible(figures["vs_damping.png"])[0]
    assert [t.get_text() for t in against_damping.get_legend().get_texts()] == ["pressure = 5000 Pa",
                                                                                 "pressure = 9000 Pa"]
    against_pressure = visible(figures["vs_pressure.png"])[0]  # the damping ratio has no unit
    assert [t.get_text() for t in against_pressure.get_legend().get_texts()] == ["damping = 0.5", "damping = 1"]


def test_log_axes_against_the_pressure_only(figures):
    # T ~ p^(-1/2), M ~ p, v ~ p^(1/2): straight lines on log-log axes
    for ax in visible(figures["vs_pressure.png"]):
        assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
    for ax in visible(figures["vs_damping.png"]) + visible(figures["vs_perturbation.png"]):
        assert (ax.get_xscale(), ax.get_yscale()) == ("linear", "linear")


def test_the_histogram_counts_whole_cases(figures):
    axes = visible(figures["histogram.png"])
    assert [ax.get_xlabel() for ax in axes] == ["deployment time [s]", "settling time [s]",
                                                "peak base moment [N m]", "tip speed at deployment [m/s]"]
    for ax in axes:
        assert ax.get_ylabel() == "cases"
        counts = [p.get_height() for p in ax.patches]
        assert sum(counts) == 12 and all(c == int(c) for c in counts)
        ticks = [t for t in ax.get_yticks() if ax.get_ylim()[0] <= t <= ax.get_ylim()[1]]
        assert ticks and all(t == int(t) for t in ticks)  # no tick at half a case
        assert ax.get_title().startswith("12 cases: mean ")


def png_dpi(path) -> float:
    """The resolution a PNG states (its pHYs chunk, pixels per metre) [dpi]."""
    data = path.read_bytes()
    at = data.index(b"pHYs")
    x, y, unit = struct.unpack(">IIB", data[at + 4:at + 13])
    assert unit == 1 and x == y
    return x * 0.0254


def test_cli_writes_each_picture_at_150_dpi(results, tmp_path, capsys):
    assert main(["sweep-plot", results, "--out", str(tmp_path)]) == 0
    paths = capsys.readouterr().out.split()
    assert len(paths) == 5
    for p in paths:
        path = tmp_path / p.rsplit("/", 1)[-1]
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png_dpi(path) == pytest.approx(DPI, abs=0.05) and DPI == 150


def test_gas_and_gravity_studies_are_drawn_against_their_fields(tmp_path):
    from test_sweep_cli import GAS_STUDY

    spec = tmp_path / "gas.toml"
    spec.write_text(GAS_STUDY)
    run_sweep(spec, str(tmp_path / "out"), workers=0, progress=False)
    figs = study_figures(str(tmp_path / "out"))
    try:
        assert sorted(figs) == ["overview.png", "vs_gravity.png", "vs_supply_rate.png"]
        rate = visible(figs["vs_supply_rate.png"])
        assert [ax.get_ylabel() for ax in rate] == ["deployment time [s]", "peak base moment [N m]",
                                                    "tip speed at deployment [m/s]", "gas supplied [kg]"]
        assert {ax.get_xlabel() for ax in rate} == {"inflation rate (supply_rate) [kg/s]"}
        assert all((ax.get_xscale(), ax.get_yscale()) == ("log", "log") for ax in rate)
        assert [t.get_text() for t in rate[0].get_legend().get_texts()] == ["gravity = [0, 0] m/s^2",
                                                                            "gravity = [0, -9.81] m/s^2"]
        gravity = visible(figs["vs_gravity.png"])
        assert {ax.get_xlabel() for ax in gravity} == {"|gravity| [m/s^2]"}
        assert sorted(gravity[0].lines[0].get_xdata()) == pytest.approx([0.0, 9.81])
    finally:
        for fig in figs.values():
            plt.close(fig)
