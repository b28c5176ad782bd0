"""Design studies (tubefold.deploy.sweep): specs, rows, streaming and resuming, Dask
against serial, worker loss, failures, the CLI and the plots.  The clusters are
LocalClusters on loopback started here; the cases are small (3 segments, coarse steps)."""
from __future__ import annotations

import os
import signal
import textwrap
import time

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from distributed import Client, LocalCluster  # noqa: E402

from tubefold.cli import main  # noqa: E402
from tubefold.deploy.case import COLUMNS, opened_fmus  # noqa: E402
from tubefold.deploy.spec import SpecError, parse_spec  # noqa: E402
from tubefold.deploy.store import ResultStore  # noqa: E402
from tubefold.deploy.sweep import run_sweep  # noqa: E402

from support import SIX_STUDY, study_text  # noqa: E402

#: Columns that depend on where and how fast a case ran.
RUN_COLUMNS = ["wall_s", "worker"]


def write_spec(tmp_path, text: str, **run):
    path = tmp_path / "study.toml"
    path.write_text(study_text(text, **run))
    return path


def table(out, drop=RUN_COLUMNS):
    return ResultStore(str(out)).load().drop_columns(drop)


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded worker processes on loopback."""
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as c, Client(c) as client:
        yield client


# ------------------------------------------------------------------------------ specs
def test_spec_grid_order_ids_and_ranges():
    study = parse_spec(study_text(SIX_STUDY))
    assert [(c.params["pressure"], c.params["damping"]) for c in study.cases] == \
        [(p, d) for p in (5000.0, 6900.0, 9000.0) for d in (0.0, 1.0)]
    assert all(c.params["segments"] == 3 and c.params["radius"] == 0.03 for c in study.cases)
    assert len({c.case_id for c in study.cases}) == 6
    assert [c.case_id for c in parse_spec(study_text(SIX_STUDY)).cases] == [c.case_id for c in study.cases]
    # the id follows the parameters and the run settings, not the position
    other = parse_spec(study_text(SIX_STUDY).replace("[5000.0, 6900.0, 9000.0]", "[9000.0]"))
    assert other.cases[0].case_id == study.cases[4].case_id
    slower = parse_spec(study_text(SIX_STUDY).replace("step = 5e-4", "step = 1e-3"))
    assert slower.cases[0].case_id != study.cases[0].case_id
    ranged = parse_spec("[run]\nstep = 1e-3\n[grid]\nsegments = {from = 3, to = 5}\n"
                        "tip_mass = {from = 0.001, to = 0.1, num = 3, log = true}\n")
    assert [c.params["segments"] for c in ranged.cases] == [3, 3, 3, 4, 4, 4, 5, 5, 5]
    assert [c.params["tip_mass"] for c in ranged.cases[:3]] == pytest.approx([0.001, 0.01, 0.1], rel=1e-12)


def test_spec_latin_hypercube_is_stratified_and_seeded():
    text = """
    [run]
    step = 1e-3
    [grid]
    segments = [3, 5]
    [random]
    samples = 20
    seed = 7
    method = "latin-hypercube"
    pressure = {uniform = [4000.0, 8000.0]}
    phi0 = {normal = [1.5, 0.01]}
    perturbation = {normal = [0.0, 0.002]}
    """
    study = parse_spec(textwrap.dedent(text))
    assert len(study.cases) == 40 and study.monte_carlo
    assert study.varied == ("segments", "pressure", "phi0", "perturbation")
    first = study.cases[:20]
    strata = sorted(int((c.params["pressure"] - 4000.0) / 4000.0 * 20) for c in first)
    assert strata == list(range(20))  # one sample in each twentieth of [4000, 8000)
    # a sample has an offset for each fold of the case with the most (5 segments, 4 folds);
    # the 3-segment case of the same sample takes the first 2 (the model refuses more)
    assert all(len(c.params["perturbation"]) == 2 for c in first)
    assert all(len(c.params["perturbation"]) == 4 for c in study.cases[20:])
    assert [c.params for c in first] == [{**c.params, "segments": 3, "perturbation": c.params["perturbation"][:2]}
                                         for c in study.cases[20:]]
    again = parse_spec(textwrap.dedent(text))
    assert [c.case_id for c in again.cases] == [c.case_id for c in study.cases]
    reseeded = parse_spec(textwrap.dedent(text).replace("seed = 7", "seed = 8"))
    assert reseeded.cases[0].params["pressure"] != study.cases[0].params["pressure"]


@pytest.mark.parametrize("text, field", [
    ("[run]\nstep = 1e-3\n[grid]\npresure = [1.0]\n", "grid.presure"),
    ("[run]\nstep = -1e-3\n", "run.step"),
    ("[run]\n", "run.step"),
    ("[run]\nstep = 1e-3\nlaw = \"Tube.fmu\"\n", "run.law"),
    ("[run]\nstep = 1e-3\nuntil = \"settled\"\n", "run.until"),
    ("[run]\nstep = 1e-3\nfmu = \"x.fmu\"\n", "run.fmu"),
    ("[run]\nstep = 1e-3\nlaw = \"TubeKink.fmu\"\nfmu = \"missing.fmu\"\n", "run.fmu"),
    ("[run]\nstep = 1e-3\nbatch = 0\n", "run.batch"),
    ("[run]\nstep = 1e-3\n[grid]\npressure = [6900.0, 6900]\n", "grid.pressure"),
    ("[run]\nstep = 1e-3\n[grid]\npressure = [\"high\"]\n", "grid.pressure[0]"),
    ("[run]\nstep = 1e-3\n[grid]\nsegments = [3.5]\n", "grid.segments[0]"),
    ("[run]\nstep = 1e-3\n[grid]\npartition = [\"folded\"]\n", "grid.partition[0]"),
    ("[run]\nstep = 1e-3\n[grid]\ndamping = {from = 1.0, to = 0.0, num = 3}\n", "grid.damping"),
    ("[run]\nstep = 1e-3\n[fixed]\npressure = 1.0\n[grid]\npressure = [2.0]\n", "grid.pressure"),
    ("[run]\nstep = 1e-3\n[random]\nsamples = 3\npressure = {uniform = [1.0, 2.0]}\n", "random.seed"),
    ("[run]\nstep = 1e-3\n[random]\nsamples = 3\nseed = 1\npressure = {normal = [1.0, 0.0]}\n",
     "random.pressure.normal"),
    ("[run]\nstep = 1e-3\n[random]\nsamples = 3\nseed = 1\nsegments = {uniform = [3, 6]}\n",
     "random.segments.uniform"),
    ("[run]\nstep = 1e-3\n[random]\nsamples = 3\nseed = 1\nmethod = \"sobol\"\npressure = {uniform = [1, 2]}\n",
     "random.method"),
    ("[run]\nstep = 1e-3\n[sweep]\n", "spec.sweep"),
    ("[run\n", "not valid TOML"),
])
def test_bad_spec_is_rejected_naming_the_field(text, field):
    with pytest.raises(SpecError, match=field.replace("[", r"\[").replace("]", r"\]")):
        parse_spec(text)


# ------------------------------------------------------------------------------- rows
def test_failing_cases_are_rows_with_their_error(tmp_path):
    # p = 2000 Pa deploys after 0.1 s: a case that runs and fails (the model cannot tell
    # before it runs), a row with its error; the others are measured
    path = write_spec(tmp_path, "[run]\nstep = 5e-4\nt_max = 0.1\n[fixed]\nsegments = 3\n"
                                "[grid]\npressure = [6900.0, 2000.0]\nsegment_length = [0.23, 0.26]\n")
    result = run_sweep(path, str(tmp_path / "out"), workers=0, progress=False)
    rows = ResultStore(str(tmp_path / "out")).load().to_pylist()
    assert (result.ran, result.failed, len(rows), result.failed_total) == (4, 2, 4, 2)
    assert not result.all_failed
    by = {(r["pressure"], r["segment_length"]): r for r in rows}
    for length in (0.23, 0.26):
        ok = by[(6900.0, length)]
        assert ok["status"] == "ok" and ok["error"] is None
        assert ok["deploy_time"] == max(ok["fold_deploy_times"]) and ok["steps"] > 0
        assert ok["energy_error"] < 1e-3 and ok["tip_speed"] > 0.0 and ok["settle_time"] is None
        bad = by[(2000.0, length)]
        assert bad["status"] == "failed" and "not deployed by t = 0.1" in bad["error"]
        assert bad["deploy_time"] is None and bad["wall_s"] is not None
    assert "not deployed by t = 0.1" in result.first_error


def test_stop_impacts_are_counted_for_each_fold(tmp_path):
    # undamped, 10 segments: folds hit their stops on the way out
    path = write_spec(tmp_path, "[run]\nstep = 2e-4\n[fixed]\nsegments = 10\n")
    run_sweep(path, str(tmp_path / "out"), workers=0, progress=False)
    (row,) = ResultStore(str(tmp_path / "out")).load().to_pylist()
    assert row["status"] == "ok" and row["stop_impacts"] > 0
    assert len(row["fold_stop_impacts"]) == 9 and sum(row["fold_stop_impacts"]) == row["stop_impacts"]


def test_rows_have_every_column_and_the_csv_round_trips_bit_for_bit(tmp_path):
    path = write_spec(tmp_path, SIX_STUDY)
    assert main(["sweep", str(path), "--out", str(tmp_path / "csv"), "--workers", "0", "--csv", "--quiet"]) == 0
    assert (tmp_path / "csv" / "cases.csv").is_file() and not list((tmp_path / "csv" / "parts").iterdir())
    run_sweep(path, str(tmp_path / "pq"), workers=0, progress=False)
    a, b = table(tmp_path / "csv"), table(tmp_path / "pq")
    assert a.column_names == [n for n, _ in COLUMNS if n not in RUN_COLUMNS]
    assert a.equals(b)
    damped = [r for r in b.to_pylist() if r["damping"] > 0]
    assert all(r["settle_time"] > r["deploy_time"] for r in damped)  # damped runs go on until settled


# ---------------------------------------------------------------------- Dask, resume
def test_distributed_equals_serial_bit_for_bit(tmp_path, cluster):
    path = write_spec(tmp_path, SIX_STUDY, batch=1)
    serial = run_sweep(path, str(tmp_path / "serial"), workers=0, progress=False)
    dist = run_sweep(path, str(tmp_path / "dask"), client=cluster, progress=False)
    assert (serial.ran, dist.ran, dist.workers, dist.failed) == (6, 6, 2, 0)
    assert table(tmp_path / "dask").equals(table(tmp_path / "serial"))
    workers = set(ResultStore(str(tmp_path / "dask")).load().column("worker").to_pylist())
    pids = set(cluster.run(os.getpid).values())
    assert {int(w.rsplit(":", 1)[1]) for w in workers} <= pids and os.getpid() not in pids


@pytest.mark.parametrize("where", ["serial", "dask"])
def test_interrupted_sweep_resumes_to_the_same_table(tmp_path, where, request):
    path = write_spec(tmp_path, SIX_STUDY, batch=1)
    out = str(tmp_path / "out")
    run = {"workers": 0} if where == "serial" else {"client": request.getfixturevalue("cluster")}

    def interrupt(done, failed, total):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, out, progress=interrupt, **run)
    assert len(list((tmp_path / "out" / "parts").iterdir())) == 3  # nothing finished is lost
    assert ResultStore(out).load().num_rows == 3
    resumed = run_sweep(path, out, progress=False, **run)
    assert (resumed.skipped, resumed.ran) == (3, 3)
    again = run_sweep(path, out, progress=False, **run)
    assert (again.skipped, again.ran) == (6, 0)
    run_sweep(path, str(tmp_path / "whole"), workers=0, progress=False)
    t = table(out)
    assert t.num_rows == 6 and len(set(t.column("case_id").to_pylist())) == 6
    assert t.equals(table(tmp_path / "whole"))


def test_results_go_to_a_url_that_fsspec_understands(tmp_path):
    path = write_spec(tmp_path, SIX_STUDY)
    url = f"memory://tubefold-tests/{tmp_path.name}/study"
    result = run_sweep(path, url, workers=0, progress=False)
    assert result.table == url + "/cases.parquet"
    run_sweep(path, str(tmp_path / "local"), workers=0, progress=False)
    assert table(url).equals(table(tmp_path / "local"))


def test_a_results_directory_refuses_another_study(tmp_path):
    out = str(tmp_path / "out")
    run_sweep(write_spec(tmp_path, SIX_STUDY), out, workers=0, progress=False)
    other = write_spec(tmp_path, SIX_STUDY.replace("9000.0", "9500.0"))
    with pytest.raises(ValueError, match="holds another study"):
        run_sweep(other, out, workers=0, progress=False)


def test_a_killed_worker_loses_no_case_and_counts_none_twice(tmp_path):
    # damped runs to settled, about 0.2 s a case: the kill lands while cases run
    path = write_spec(tmp_path, "[run]\nstep = 1e-3\n[fixed]\nsegments = 3\n"
                                "[grid]\npressure = [5000.0, 6000.0, 6900.0, 8000.0]\ndamping = [0.3, 0.5]\n",
                      batch=1)
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as c, Client(c) as client:
        pids = client.run(os.getpid)

        def kill_busy_worker(done, failed, total):
            if killed:
                return
            for _ in range(200):  # a worker that is running a case now
                busy = [w for w, tasks in client.processing().items() if tasks and w in pids]
                if busy:
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append(busy[0])
                    return
                time.sleep(0.01)

        result = run_sweep(path, str(tmp_path / "out"), client=client, progress=kill_busy_worker)
    assert killed
    rows = ResultStore(str(tmp_path / "out")).load().to_pylist()
    assert (result.ran, result.failed, len(rows)) == (8, 0, 8)
    assert len({r["case_id"] for r in rows}) == 8 and all(r["status"] == "ok" for r in rows)
    serial = run_sweep(path, str(tmp_path / "serial"), workers=0, progress=False)
    assert serial.ran == 8 and table(tmp_path / "out").equals(table(tmp_path / "serial"))


def test_fmu_cases_open_the_fmu_once_per_worker(tmp_path, cluster, tubekink_fmu):
    text = "[run]\nstep = 5e-4\n[fixed]\nsegments = 3\n[grid]\npressure = [5000.0, 6900.0, 9000.0]\n"
    fmu_path = write_spec(tmp_path, text, law="TubeKink.fmu", fmu=str(tubekink_fmu), batch=1)
    run_sweep(fmu_path, str(tmp_path / "fmu"), client=cluster, progress=False)
    lib_path = tmp_path / "library.toml"
    lib_path.write_text(text)
    run_sweep(lib_path, str(tmp_path / "lib"), workers=0, progress=False)
    rows = ResultStore(str(tmp_path / "fmu")).load().to_pylist()
    assert all(r["status"] == "ok" and r["law"] == "TubeKink.fmu" for r in rows)
    lib = ResultStore(str(tmp_path / "lib")).load().column("deploy_time").to_pylist()
    np.testing.assert_allclose([r["deploy_time"] for r in rows], lib, rtol=1e-9)
    # the FMU reached every worker through the plugin (also one that ran no case), opened once
    opened = cluster.run(opened_fmus)
    assert len(opened) == 2 and all(len(v) == 1 for v in opened.values())
    assert len({v[0] for v in opened.values()}) == 1


@pytest.mark.parametrize("law", ["TubeKink.fmu", "TubeKinkNative.fmu"])
def test_fmu_laws_give_the_library_numbers(tmp_path, law, request):
    text = "[run]\nstep = 5e-4\n[fixed]\nsegments = 3\n[grid]\npressure = [5000.0, 9000.0]\n"
    lib = tmp_path / "library.toml"
    lib.write_text(text)
    run_sweep(lib, str(tmp_path / "lib"), workers=0, progress=False)
    if law == "TubeKinkNative.fmu":  # the spec names the FMU
        path = write_spec(tmp_path, text, law=law, fmu=str(request.getfixturevalue("native_fmu")))
    else:  # none named: built for the study, once, into RESULTS/fmu/
        path = write_spec(tmp_path, text, law=law)
    run_sweep(path, str(tmp_path / "fmu"), workers=0, progress=False)
    if law == "TubeKink.fmu":
        assert (tmp_path / "fmu" / "fmu" / "TubeKink.fmu").is_file()
    rows = ResultStore(str(tmp_path / "fmu")).load().to_pylist()
    assert all(r["status"] == "ok" and r["law"] == law for r in rows)
    expected = ResultStore(str(tmp_path / "lib")).load().column("deploy_time").to_pylist()
    np.testing.assert_allclose([r["deploy_time"] for r in rows], expected, rtol=1e-9)


# -------------------------------------------------------------------------- CLI, plots
def test_cli_sweep_and_plot(tmp_path, capsys):
    text = textwrap.dedent("""
    [run]
    step = 5e-4
    [fixed]
    segments = 3
    [grid]
    pressure = [5000.0, 9000.0]
    [random]
    samples = 3
    seed = 2
    method = "latin-hypercube"
    perturbation = {uniform = [-0.003, 0.003]}
    """)
    path = tmp_path / "mc.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    line = capsys.readouterr().out
    assert "6 done, 0 failed, 0 already done" in line and "cases/s" in line
    assert main(["sweep-plot", str(out), "--out", str(tmp_path / "plots")]) == 0
    written = capsys.readouterr().out.split()
    names = sorted(os.path.basename(p) for p in written)
    assert names == ["histogram.png", "overview.png", "vs_perturbation.png", "vs_pressure.png"]
    for p in written:
        with open(p, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_cli_bad_spec_exits_2_naming_the_field(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[run]\nstep = 1e-3\n[grid]\ndamping = [0.5, -x]\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    path.write_text("[run]\nstep = 1e-3\nlaw = \"fast\"\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tubefold sweep: error: run.law") and "library" in err
    assert not (tmp_path / "out").exists()  # nothing ran
