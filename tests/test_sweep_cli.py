"""`tubefold sweep` as a user meets it: exit statuses, the summary and progress lines, a
results directory never emptied or left behind, units in the table, a scheduler that
does not answer, Ctrl-C.  Cases run in this process (--workers 0) but for Ctrl-C, which
needs the command's own LocalCluster."""
from __future__ import annotations

import io
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

import pyarrow.parquet as pq  # noqa: E402

import tubefold.deploy.sweep as sweep  # noqa: E402
from tubefold.cli import main  # noqa: E402
from tubefold.deploy.case import COLUMNS  # noqa: E402
from tubefold.deploy.store import UNITS, ResultStore  # noqa: E402
from tubefold.deploy.sweep import ProgressBar, SweepResult, run_sweep  # noqa: E402

from support import SIX_STUDY, study_text  # noqa: E402

#: Two cases that run and fail: not deployed by t_max.
NOT_DEPLOYED = '[run]\nstep = 1e-3\nt_max = 0.01\nuntil = "deployed"\n[fixed]\nsegments = 3\n' \
               '[grid]\npressure = [5000.0, 6900.0]\n'


@pytest.fixture
def six(tmp_path):
    path = tmp_path / "six.toml"
    path.write_text(study_text(SIX_STUDY, until="deployed", batch=1))
    return path


def sweep_cli(*args) -> int:
    return main(["sweep", *map(str, args)])


# ----------------------------------------------------------------- exit status, lines
def test_a_study_whose_every_case_failed_exits_1_saying_how_many(tmp_path, capsys):
    path = tmp_path / "fail.toml"
    path.write_text(NOT_DEPLOYED)
    out = tmp_path / "out"
    assert sweep_cli(path, "--out", out, "--workers", "0", "--quiet") == 1
    cap = capsys.readouterr()
    assert cap.out.startswith("0 done, 2 failed, 0 already done; 2 cases in ")
    assert cap.err.startswith("tubefold sweep: error: every case failed (2 of 2); the first: RuntimeError: "
                              "not deployed by t = 0.01 s")
    assert cap.err.endswith(f"each row has its error: {out / 'cases.parquet'}\n") and cap.err.count("\n") == 1
    # rerun: nothing to run, and still every case failed
    assert sweep_cli(path, "--out", out, "--workers", "0", "--quiet") == 1
    cap = capsys.readouterr()
    assert cap.out.startswith("nothing to run: all 2 cases have a row already (2 failed)")
    # some failed, not all: the study ran, exit 0
    path.write_text(NOT_DEPLOYED.replace("t_max = 0.01", "t_max = 0.1").replace("5000.0, ", "1000.0, "))
    assert sweep_cli(path, "--out", tmp_path / "some", "--workers", "0", "--quiet") == 0
    assert capsys.readouterr().out.startswith("1 done, 1 failed, 0 already done")


def test_a_run_with_nothing_left_to_do_says_so(six, tmp_path, capsys):
    out = tmp_path / "out"
    assert sweep_cli(six, "--out", out, "--workers", "0", "--quiet") == 0
    capsys.readouterr()
    assert sweep_cli(six, "--out", out, "--quiet") == 0  # the default LocalCluster is not even started
    line = capsys.readouterr().out
    assert line == f"nothing to run: all 6 cases have a row already (0 failed) -> {out / 'cases.parquet'}\n"


def test_the_summary_counts_in_words():
    one = SweepResult(table="t", cases=3, skipped=2, ran=1, failed=0, wall_s=0.5, workers=1)
    assert one.summary() == "1 done, 0 failed, 2 already done; 1 case in 0.5 s, 2 cases/s on 1 worker -> t"
    two = SweepResult(table="t", cases=8, skipped=0, ran=8, failed=1, wall_s=2.0, workers=2, failed_total=1)
    assert two.summary() == "7 done, 1 failed, 0 already done; 8 cases in 2.0 s, 4 cases/s on 2 workers -> t"
    here = SweepResult(table="t", cases=8, skipped=0, ran=8, failed=0, wall_s=2.0, workers=0)
    assert "on this process" in here.summary() and not here.all_failed


class Clock:
    """Seconds that a test sets."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_the_progress_rate_counts_this_runs_cases_only():
    stream, clock = io.StringIO(), Clock()
    bar = ProgressBar(stream, start=90, clock=clock)  # a resumed study: 90 of 100 done before
    clock.t += 2.0
    bar(95, 0, 100)
    clock.t += 3.0
    bar(100, 1, 100)
    lines = stream.getvalue().splitlines()
    assert lines[0].endswith("95/100  0 failed  2.5 cases/s  ETA 2 s")  # 5 cases in 2 s, 5 to go
    assert lines[1].endswith("100/100  1 failed  2 cases/s  ETA 0 s")  # 10 cases in 5 s


def test_a_resumed_sweeps_progress_rate_is_its_own(six, tmp_path, capsys):
    out = str(tmp_path / "out")

    def stop(done, failed, total):
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(six, out, workers=0, progress=stop)
    capsys.readouterr()
    result = run_sweep(six, out, workers=0, progress=True)
    assert (result.skipped, result.ran) == (5, 1)
    last = capsys.readouterr().err.splitlines()[-1]
    rate = float(re.search(r"([0-9.e+-]+) cases/s", last).group(1))
    # one case in about the sweep's wall time; counting the 5 before would give 6 x that
    assert 0.5 < rate / result.rate < 2.0


# ------------------------------------------------------------------------ the table
def test_a_format_change_never_deletes_the_table(six, tmp_path, capsys):
    out = tmp_path / "out"
    assert sweep_cli(six, "--out", out, "--workers", "0", "--quiet") == 0
    parquet = (out / "cases.parquet").read_bytes()
    capsys.readouterr()
    assert sweep_cli(six, "--out", out, "--workers", "0", "--quiet", "--csv") == 2
    err = capsys.readouterr().err
    assert err == (f"tubefold sweep: error: {out} holds the study's table as cases.parquet; --csv asks for "
                   "cases.csv: rerun without --csv to keep cases.parquet, or add --convert to write cases.csv "
                   "beside it (cases.parquet is kept)\n")
    assert (out / "cases.parquet").read_bytes() == parquet and not (out / "cases.csv").exists()
    # converted on request: both, with the same rows
    assert sweep_cli(six, "--out", out, "--workers", "0", "--quiet", "--csv", "--convert") == 0
    assert capsys.readouterr().out.endswith(f"-> {out / 'cases.csv'}\n")
    assert (out / "cases.parquet").read_bytes() == parquet
    rows = ResultStore(str(out)).load()
    assert rows.num_rows == 6 and pq.read_table(out / "cases.parquet").equals(rows)
    # and the other way: a CSV study asked for Parquet
    assert sweep_cli(six, "--out", tmp_path / "csv", "--workers", "0", "--quiet", "--csv") == 0
    assert sweep_cli(six, "--out", tmp_path / "csv", "--workers", "0", "--quiet") == 2
    assert "holds the study's table as cases.csv; no --csv asks for cases.parquet: rerun with --csv" in \
        capsys.readouterr().err
    assert (tmp_path / "csv" / "cases.csv").is_file()


def test_the_table_and_study_json_carry_every_columns_unit(six, tmp_path):
    out = tmp_path / "out"
    run_sweep(six, str(out), workers=0, progress=False)
    schema = pq.read_schema(out / "cases.parquet")
    assert schema.names == [n for n, _ in COLUMNS]
    units = {f.name: f.metadata[b"unit"].decode() for f in schema}
    assert units == {n: UNITS[n] for n, _ in COLUMNS}
    assert json.loads(schema.metadata[b"units"]) == units
    assert json.loads((out / "study.json").read_text())["units"] == units
    assert (units["pressure"], units["deploy_time"], units["peak_root_moment"], units["tip_speed"],
            units["max_fold_rate"], units["damping"], units["segments"]) == \
        ("Pa", "s", "N m", "m/s", "rad/s", "1", "1")


# ---------------------------------------------------------------- the scheduler
def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_fails_at_once_and_leaves_nothing(six, tmp_path, capsys):
    address = f"tcp://127.0.0.1:{closed_port()}"
    t0 = time.perf_counter()
    assert sweep_cli(six, "--out", tmp_path / "out", "--scheduler", address, "--quiet") == 2
    assert time.perf_counter() - t0 < sweep.CONNECT_TIMEOUT  # refused: no waiting for a timeout
    assert capsys.readouterr().err == (
        f"tubefold sweep: error: cannot reach the Dask scheduler at {address}: Connection refused; nothing was "
        "written; start one (`dask scheduler`), or leave out the scheduler to run on a LocalCluster\n")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("answer", [b"", b"\xff" * 64])
def test_a_port_that_is_not_a_dask_scheduler_fails_within_the_timeout(six, tmp_path, monkeypatch, answer):
    # a listener that says nothing (distributed would wait for its handshake forever) or garbage
    server = socket.create_server(("127.0.0.1", 0))
    accepted = []

    def serve():
        conn, _ = server.accept()
        accepted.append(conn)
        conn.sendall(answer)

    threading.Thread(target=serve, daemon=True).start()
    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT", 0.5)
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        with pytest.raises(RuntimeError, match=re.escape(f"{address} does not answer as a Dask scheduler (")):
            run_sweep(six, str(tmp_path / "out"), scheduler=address, progress=False)
    finally:
        for c in accepted:
            c.close()
        server.close()
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------- Ctrl-C
def test_ctrl_c_prints_one_line_and_keeps_every_finished_case(tmp_path):
    # cases of about 1 s on the command's own 2-worker LocalCluster; SIGINT to the whole
    # process group once the first batch is stored, as a terminal's Ctrl-C
    spec = tmp_path / "long.toml"
    spec.write_text('[run]\nstep = 2e-4\nuntil = "settled"\nbatch = 1\n[fixed]\nsegments = 6\n'
                    '[grid]\ndamping = [0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0]\n')
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "tubefold.cli", "sweep", str(spec), "--out", str(out),
                             "--workers", "2", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / "parts").is_dir() or not any((out / "parts").glob("part-*.parquet")):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 2 and stdout == ""
    assert stderr == (f"tubefold sweep: error: interrupted; every finished case is in {out}: rerun the same "
                      "command to resume\n")
    stored = ResultStore(str(out)).load().num_rows
    assert 1 <= stored < 8
    assert len(list((out / "parts").glob("part-*.parquet"))) == stored


# ------------------------------------------------------------------- gas and gravity
GAS_STUDY = """[study]
name = "inflation"
[run]
step = 1e-3
until = "deployed"
[fixed]
segments = 3
gas_model = "single"
supply = "mass-flow"
[grid]
supply_rate = {from = 2e-4, to = 2e-3, num = 3, log = true}
gravity = [[0.0, 0.0], [0.0, -9.81]]
"""


def test_a_gas_and_gravity_study_has_its_rows_with_units(tmp_path):
    path = tmp_path / "gas.toml"
    path.write_text(GAS_STUDY)
    out = tmp_path / "out"
    result = run_sweep(path, str(out), workers=0, progress=False)
    assert (result.ran, result.failed) == (6, 0)
    rows = ResultStore(str(out)).load().to_pylist()
    for r in rows:
        # a constant mass flow from t = 0 until the run stops at the deployment
        assert r["gas_mass_supplied"] == pytest.approx(r["supply_rate"] * r["deploy_time"], rel=1e-12)
        assert r["gas_mass_end"] == pytest.approx(r["gas_mass_start"] + r["gas_mass_supplied"], rel=1e-12)
        assert r["peak_base_moment"] > 0.0 and r["pressure_peak"] > 0.0
    for g in ([0.0, 0.0], [0.0, -9.81]):  # a faster inflation deploys sooner
        times = [r["deploy_time"] for r in rows if r["gravity"] == g]
        assert times == sorted(times, reverse=True)
    units = {f.name: f.metadata[b"unit"].decode() for f in pq.read_schema(out / "cases.parquet")}
    assert (units["supply_rate"], units["gravity"], units["start_pressure"], units["orifice_area"],
            units["gas_mass_supplied"], units["pressure_peak"], units["peak_base_moment"], units["gas_model"]) == \
        ("kg/s", "m/s^2", "Pa", "m^2", "kg", "Pa", "N m", "")
