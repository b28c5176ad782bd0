"""The example study examples/inflation_study.toml and its picture script as a user runs
them: the spec is the study the README describes, and the script's inflation rate is the
textbook choked mass flow of each case's orifice."""
from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")
pytest.importorskip("matplotlib")

from tubefold.deploy.spec import load_spec, parse_spec  # noqa: E402
from tubefold.deploy.sweep import run_sweep  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "inflation_study.toml"


def choked(area: float, p_s: float, cd: float = 0.8, temperature: float = 293.15) -> float:
    """The textbook choked mass flow of nitrogen (R = 296.8 J/(kg K), gamma = 1.4) [kg/s]."""
    g, R = 1.4, 296.8
    return cd * area * p_s * math.sqrt(g / (R * temperature)) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))


def test_the_example_spec_is_the_study_the_readme_describes():
    study = load_spec(SPEC)
    assert len(study.cases) == 100
    assert study.varied == ("orifice_area", "supply_pressure", "start_pressure")
    params = study.cases[0].params
    assert (params["gas_model"], params["supply"], params["species"], params["thermal"], params["segments"]) == \
        ("single", "orifice", "nitrogen", "adiabatic", 6)
    # the range of inflation rates its comment states
    rates = [choked(c.params["orifice_area"], c.params["supply_pressure"]) for c in study.cases]
    assert f"{min(rates):.1e}" == "3.7e-05" and f"{max(rates):.1e}" == "2.1e-03"
    assert "from 3.7e-5 kg/s (A = 5 mm^2, p_s = 4 kPa) to 2.1e-3 kg/s (80 mm^2, 14 kPa)" in SPEC.read_text()


def test_the_picture_script_draws_against_the_choked_rate(tmp_path):
    # the example's fields on 3 segments, 2 orifices x 1 supply pressure x 2 residual gases
    text = SPEC.read_text()
    text = re.sub(r"\[grid\].*", "[grid]\norifice_area = [1e-5, 4e-5]\nsupply_pressure = [6900.0]\n"
                                 "start_pressure = [1.0, 1000.0]\n", text, flags=re.S)
    text = text.replace("[fixed]\n", "[fixed]\nsegments = 3\n").replace("step = 2e-4", "step = 1e-3")
    spec = tmp_path / "small.toml"
    spec.write_text(text)
    assert len(parse_spec(text).cases) == 4
    run_sweep(spec, str(tmp_path / "out"), workers=0, progress=False)
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "inflation_study.py"), str(tmp_path / "out"),
                          "--out", str(tmp_path / "docs")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split()[:3] == ["p_s", "[Pa]", "rate"]
    assert lines[-1] == str(tmp_path / "docs" / "inflation_study.png")
    slow, fast = (line.split() for line in lines[1:3])
    assert float(slow[1]) == pytest.approx(choked(1e-5, 6900.0), rel=1e-3)
    assert float(fast[1]) == pytest.approx(choked(4e-5, 6900.0), rel=1e-3)
    assert float(fast[2]) < float(slow[2])  # the faster inflation deploys sooner
    assert float(slow[3]) < float(slow[2])  # and so does the residual gas
    assert (tmp_path / "docs" / "inflation_study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
