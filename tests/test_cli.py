"""The tubefold command line: kink, pinch and figures, and its error path."""
from __future__ import annotations

import csv
import io
import json
import subprocess
import sys

import pytest

from tubefold import KinkLaw, PinchLaw, Tube
from tubefold.cli import main

EXPERIMENT = Tube(radius=0.03, length=1.38, pressure=6900.0)


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_kink_table(capsys):
    status, out, err = run(capsys, "kink", "--phi", "0.2", "0.5", "1.1", "--partition", "wrinkled",
                           "--pressure", "6900")
    assert status == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].split() == ["phi[rad]", "M[N.m]", "Q[N]", "delta[m]", "M*", "Q*"]
    assert len(lines) == 4
    law = KinkLaw(EXPERIMENT, "wrinkled")
    m = float(lines[2].split()[1])
    assert m == pytest.approx(law.moment(0.5), rel=1e-9)


def test_kink_csv_and_json(capsys):
    status, out, _ = run(capsys, "kink", "--phi", "0.3", "1.3", "--csv", "--partition", "straight")
    assert status == 0
    rows = list(csv.DictReader(io.StringIO(out)))
    law = KinkLaw(EXPERIMENT, "straight")
    assert [float(r["phi[rad]"]) for r in rows] == [0.3, 1.3]
    assert float(rows[1]["Q[N]"]) == law.force(1.3)  # repr() round-trips exactly
    status, out, _ = run(capsys, "kink", "--phi", "0.3", "--json", "--method", "table")
    data = json.loads(out)
    assert data[0]["phi"] == 0.3
    assert data[0]["moment_factor"] == pytest.approx(KinkLaw(EXPERIMENT).moment_factor(0.3), rel=1e-9)


def test_pinch(capsys):
    status, out, _ = run(capsys, "pinch", "--delta", "0.003", "0.01", "--end-stiffness", "1", "--json")
    assert status == 0
    data = json.loads(out)
    law = PinchLaw(EXPERIMENT, end_stiffness=1.0)
    assert data[1]["force"] == law.force(0.01)
    assert data[1]["force_factor"] == law.force_factor(0.01 / 0.03)
    status, out, _ = run(capsys, "pinch", "--delta", "0.003")
    assert status == 0 and "Q*_contact" in out.splitlines()[0]


@pytest.mark.parametrize("argv, needle", [
    (["kink", "--phi", "2.0"], "phi must be in [0, 1.5707963267948966] rad"),
    (["kink", "--phi", "nan"], "got nan"),
    (["kink", "--phi", "0.5", "--pressure", "-3"], "pressure must be a finite positive number"),
    (["kink", "--phi", "0.5", "--length", "0.1"], "tube too short"),
    (["pinch", "--delta", "0.05"], "delta must be in"),
    (["pinch", "--delta", "0.01", "--end-stiffness", "-1"], "end_stiffness"),
])
def test_errors_are_one_line_with_status_2(capsys, argv, needle):
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and needle in err and err.startswith("tubefold ")


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["kink"])  # --phi missing
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["kink", "--phi", "half"])
    assert info.value.code == 2


def test_console_script_has_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "tubefold.cli", "kink", "--phi", "-1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert "Traceback" not in proc.stderr and "phi must be in" in proc.stderr


def test_figures(tmp_path, capsys):
    status, out, _ = run(capsys, "figures", str(tmp_path / "figs"))
    assert status == 0
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["fig3_pinch.png", "fig4_force_angle.png", "fig5_force_displacement.png",
                     "fig6_moment_angle.png"]
    for p in (tmp_path / "figs").iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20_000
    assert len(out.splitlines()) == 4
