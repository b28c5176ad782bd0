"""Design studies: every case of a spec run on Dask workers (or in this process), each
row streamed into a results store as its batch finishes.

::

    from tubefold.deploy.sweep import run_sweep
    result = run_sweep("examples/sweep_study.toml", "results/study")   # LocalCluster, one worker a core
    print(result.summary())

* **Where cases run.**  ``workers=0``: in this process, no Dask.  Otherwise on a
  dask.distributed cluster: ``scheduler="tcp://HOST:PORT"`` (or ``client=``) uses an
  existing one as it is; by default a LocalCluster on loopback with ``workers``
  (default: one per core) single-threaded worker processes, closed at the end.
* **Batches.**  Cases go out in tasks of ``batch`` cases (the spec's run.batch, else
  about :data:`TASKS_PER_WORKER` tasks per worker, at most :data:`MAX_BATCH` cases),
  so the scheduler's cost per task (about a millisecond, ``benchmarks/sweep_scaling.py``)
  stays small next to a task's cases, while tasks stay small enough to balance.
* **Worker loss.**  A task whose worker dies is run again by the scheduler elsewhere
  (up to its ``allowed-failures``), and one that raises is retried :data:`RETRIES`
  times.  A batch given up on (KilledWorker) is split into one task per case, and a case
  given up on alone becomes a failed row: a case that kills its worker cannot stop the
  study.  Rows come only from finished tasks and each case id is written once, so no
  case is lost or counted twice.
* **FMUs.**  For an FMU law the FMU (given in the spec, or built once into
  ``RESULTS/fmu/``) is sent to every worker by :class:`FMUPlugin`, which writes it into
  the worker's directory and opens it there once, for all the cases that worker runs
  (also on a worker that joins or restarts later).
* **Streaming and resuming.**  Each finished batch is one Parquet part in the store
  (:mod:`tubefold.deploy.store`); a crash or Ctrl-C loses nothing finished; the same
  call again skips the case ids that have a row and writes each remaining case once; at
  the end the rows are compacted into one table (Parquet, or CSV).
"""
from __future__ import annotations

import asyncio
import dataclasses
import hashlib
import logging
import math
import os
import signal
import socket
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence, TextIO, Union

from distributed import Client, LocalCluster, as_completed
from distributed.comm import connect
from distributed.comm.addressing import parse_address, parse_host_port
from distributed.diagnostics.plugin import WorkerPlugin
from distributed.scheduler import KilledWorker

from .case import Case, RunSettings, failed_row, open_fmu, run_case, run_cases
from .spec import Study, load_spec
from .store import FORMATS, ResultStore

__all__ = ["run_sweep", "SweepResult", "FMUPlugin", "ProgressBar", "batches", "batch_size",
           "TASKS_PER_WORKER", "MAX_BATCH", "RETRIES", "CONNECT_TIMEOUT", "dask_setup"]

#: Tasks per worker aimed at when the spec gives no batch size.
TASKS_PER_WORKER = 8
#: The largest automatic batch [cases].
MAX_BATCH = 16
#: Retries of a task that raises (a case's own errors are rows, not exceptions).
RETRIES = 2
#: How long the sweep waits for a scheduler given by address [s].
CONNECT_TIMEOUT = 5.0
#: How long the workers of the sweep's own cluster get to stop after a Ctrl-C [s].
INTERRUPT_GRACE = 2.0

#: progress(done, failed, total): called after each finished batch.
ProgressCallback = Callable[[int, int, int], None]


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did: the ``table`` written, ``cases`` in the study, ``skipped`` (had a
    row already), ``ran`` (this call), of those ``failed``, ``wall_s`` (from the first
    task to the last row), ``workers`` (0: in this process), ``failed_total`` (the
    study's failed rows, this call's and earlier ones) and ``first_error`` (the error
    of the first failed row, None if none failed)."""

    table: str
    cases: int
    skipped: int
    ran: int
    failed: int
    wall_s: float
    workers: int
    failed_total: int = 0
    first_error: Optional[str] = None

    @property
    def rate(self) -> float:
        """Cases per second of this call (nan if it ran none)."""
        return self.ran / self.wall_s if self.ran and self.wall_s > 0 else math.nan

    @property
    def all_failed(self) -> bool:
        """Whether every case of the study failed."""
        return self.cases > 0 and self.failed_total == self.cases

    def summary(self) -> str:
        """One line: done, failed, skipped, cases per second, where the table is."""
        if not self.ran:
            return (f"nothing to run: all {self.cases} cases have a row already ({self.failed_total} failed) "
                    f"-> {self.table}")
        where = _count(self.workers, "worker") if self.workers else "this process"
        return (f"{self.ran - self.failed} done, {self.failed} failed, {self.skipped} already done; "
                f"{_count(self.ran, 'case')} in {self.wall_s:.1f} s, {self.rate:.3g} cases/s on {where} "
                f"-> {self.table}")


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


class ProgressBar:
    """A progress bar on ``stream`` (default: stderr): redrawn in place on a terminal,
    otherwise a line at every tenth of the cases.  ``start``: the cases done before this run (a resumed
    study), counted in the bar but not in the rate; ``clock``: seconds."""

    def __init__(self, stream: Optional[TextIO] = None, width: int = 30, start: int = 0,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        stream = sys.stderr if stream is None else stream
        self.stream, self.width, self.start, self.clock = stream, width, start, clock
        self.t0 = clock()
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.shown = -1

    def __call__(self, done: int, failed: int, total: int) -> None:
        elapsed = self.clock() - self.t0
        rate = (done - self.start) / elapsed if elapsed > 0 else 0.0
        eta = f"{(total - done) / rate:.0f} s" if rate > 0 else "?"
        n = int(self.width * done / total) if total else self.width
        line = (f"[{'#' * n}{'.' * (self.width - n)}] {done}/{total}  {failed} failed  "
                f"{rate:.3g} cases/s  ETA {eta}")
        tenth = 10 * done // total if total else 10
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done == total else ""))
        elif tenth > self.shown:
            self.stream.write(line + "\n")
        self.shown = tenth
        self.stream.flush()


def dask_setup(worker) -> None:
    """The preload of the workers of the sweep's own LocalCluster (started with
    ``preload=["tubefold.deploy.sweep"]``).  A Ctrl-C reaches every process of the
    terminal's group, and the sweep stops its workers itself: so a worker ignores
    SIGINT, and does not warn about the running tasks that its closing cancels."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("distributed.worker.state_machine").setLevel(logging.ERROR)


def _connect(address: str) -> Client:
    """A Client of the scheduler at ``address``, or RuntimeError within about
    CONNECT_TIMEOUT seconds (at once when nothing listens there)."""
    advice = ("nothing was written; start one (`dask scheduler`), or leave out the scheduler to run on a "
              "LocalCluster")
    try:
        scheme, loc = parse_address(address)
        host, port = parse_host_port(loc, 8786) if scheme in ("tcp", "tls") else (None, None)
    except ValueError as exc:
        raise ValueError(f"scheduler address {address!r}: {exc}") from None
    if host is not None:  # a plain TCP connection first: distributed would retry until its timeout
        try:
            socket.create_connection((host, port), timeout=CONNECT_TIMEOUT).close()
        except OSError as exc:
            raise RuntimeError(f"cannot reach the Dask scheduler at {address}: "
                               f"{exc.strerror or exc}; {advice}") from None
    not_dask = (f"{address} does not answer as a Dask scheduler ({{}}): is it the scheduler's port (8786 by "
                f"default, not the dashboard's)? {advice}")
    try:  # distributed waits for the other side's handshake without a timeout
        asyncio.run(asyncio.wait_for(_handshake(address), CONNECT_TIMEOUT))
    except (asyncio.TimeoutError, TimeoutError):
        raise RuntimeError(not_dask.format(f"no handshake within {CONNECT_TIMEOUT:g} s")) from None
    except OSError as exc:
        raise RuntimeError(f"cannot connect to the Dask scheduler at {address}: {exc}; {advice}") from None
    except Exception as exc:  # something listens there, but does not speak Dask's protocol
        raise RuntimeError(not_dask.format(type(exc).__name__)) from None
    return Client(address, timeout=CONNECT_TIMEOUT)


async def _handshake(address: str) -> None:
    """Open a comm to ``address`` (the Dask handshake both ways) and close it."""
    comm = await connect(address, timeout=CONNECT_TIMEOUT)
    await comm.close()


class FMUPlugin(WorkerPlugin):
    """Sends an FMU's bytes to every worker, which writes them into its local directory
    and opens the FMU once (:func:`tubefold.deploy.case.open_fmu`), keyed by digest."""

    name = "tubefold-fmu"

    def __init__(self, data: bytes, filename: str) -> None:
        self.data, self.filename = data, filename
        self.digest = hashlib.sha256(data).hexdigest()

    def setup(self, worker) -> None:
        path = Path(worker.local_directory) / f"{self.digest[:16]}-{self.filename}"
        path.write_bytes(self.data)
        unzipped = path.with_suffix("")
        unzipped.mkdir(exist_ok=True)
        open_fmu(path, self.digest, unzipped)


def batch_size(cases: int, workers: int) -> int:
    """About TASKS_PER_WORKER tasks per worker, 1 to MAX_BATCH cases each."""
    return max(1, min(MAX_BATCH, math.ceil(cases / (TASKS_PER_WORKER * max(workers, 1)))))


def batches(cases: Sequence[Case], size: int) -> list[tuple[Case, ...]]:
    """The cases in order, in tuples of ``size`` (the last may be shorter)."""
    return [tuple(cases[i:i + size]) for i in range(0, len(cases), size)]


def _fmu_settings(study: Study, store: ResultStore) -> RunSettings:
    """The run settings with the FMU's path and digest (built for the study if the spec
    names none: into RESULTS/fmu/ for a local store, once)."""
    s = study.settings
    if s.law == "library":
        return s
    path = study.fmu
    if path is None:
        native = s.law == "TubeKinkNative.fmu"
        where = Path(store.root, "fmu") if store.is_local else Path(tempfile.mkdtemp(prefix="tubefold-fmu-"))
        path = where / s.law
        if not path.is_file():
            try:
                from ..fmu_src.build import build_fmu

                path = Path(build_fmu(where, "TubeKink", kind="native" if native else "python"))
            except ImportError as exc:
                raise RuntimeError(f"cannot build {s.law} for the study: {exc} "
                                   "(install the 'fmu' extra, or give run.fmu in the spec)") from None
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return dataclasses.replace(s, fmu=str(path), fmu_digest=digest)


class _Tally:
    """Rows written by this call, each case id once; the progress callback after each batch."""

    def __init__(self, store: ResultStore, total: int, skipped: int, progress: Optional[ProgressCallback]):
        self.store, self.total, self.progress = store, total, progress
        self.done, self.failed, self.written = skipped, 0, set()

    def add(self, rows: list[dict]) -> None:
        rows = [r for r in rows if r["case_id"] not in self.written]
        self.store.write(rows)
        self.written.update(r["case_id"] for r in rows)
        self.done += len(rows)
        self.failed += sum(r["status"] != "ok" for r in rows)
        if self.progress is not None:
            self.progress(self.done, self.failed, self.total)


def _run_serial(groups, settings: RunSettings, tally: _Tally) -> None:
    if settings.fmu is not None:
        open_fmu(settings.fmu, settings.fmu_digest)
    for group in groups:
        tally.add(run_cases(group, settings))


def _run_dask(client: Client, groups, settings: RunSettings, tally: _Tally) -> None:
    if settings.fmu is not None:
        client.register_plugin(FMUPlugin(Path(settings.fmu).read_bytes(), Path(settings.fmu).name))

    def submit(fn, group, arg):
        key = "tubefold-cases-" + hashlib.sha256("".join(c.case_id for c in group).encode()).hexdigest()[:20]
        fut = client.submit(fn, arg, settings, key=key, pure=False, retries=RETRIES)
        owner[fut.key] = group
        futures.append(fut)
        return fut

    owner: dict = {}
    futures: list = []
    pending = as_completed([submit(run_cases, g, g) for g in groups])
    try:
        for fut in pending:
            group = owner.pop(fut.key)
            try:
                rows = fut.result()
                rows = rows if isinstance(rows, list) else [rows]
            except KilledWorker as exc:
                if len(group) > 1:  # find the case that kills workers: one task per case
                    for c in group:
                        pending.add(submit(run_case, (c,), c))
                    continue
                rows = [failed_row(group[0], settings, f"the worker running it died ({exc})")]
            except Exception as exc:  # the task raised RETRIES + 1 times
                rows = [failed_row(c, settings, f"{type(exc).__name__}: {exc}") for c in group]
            tally.add(rows)
            fut.release()
    finally:  # an interrupted sweep leaves nothing running
        for fut in futures:
            fut.cancel()


def _close(client: Optional[Client], cluster: Optional[LocalCluster], interrupted: bool) -> None:
    """Close the sweep's own client and cluster.  After a Ctrl-C the workers are still
    running cases (a thread cannot be stopped): they are given INTERRUPT_GRACE seconds,
    then killed, and the nanny's warnings about it are not shown (the user asked for
    the stop)."""
    log = logging.getLogger("distributed")
    level = log.level
    if interrupted:
        log.setLevel(logging.ERROR)
    try:
        if client is not None:
            client.close()
        if cluster is not None:
            if interrupted:  # each worker's nanny: stop it, SIGKILL after 0.8 x the grace
                cluster.sync(_close_nannies, list(cluster.workers.values()))
            cluster.close()
    finally:
        log.setLevel(level)


async def _close_nannies(nannies) -> None:
    await asyncio.gather(*(n.close(timeout=INTERRUPT_GRACE) for n in nannies))


def run_sweep(spec: Union[Study, str, Path], out: str, *, workers: Optional[int] = None,
              scheduler: Optional[str] = None, client: Optional[Client] = None, table_format: str = "parquet",
              batch: Optional[int] = None, progress: Union[bool, ProgressCallback] = True,
              convert: bool = False) -> SweepResult:
    """Run every case of ``spec`` (a :class:`Study` or a spec file) that ``out`` (the
    results directory or URL) has no row of yet; write the table (``table_format``
    "parquet" or "csv") when all have one.  ``workers``: 0 runs the cases in this
    process; otherwise the number of LocalCluster workers (default: one per core).
    ``scheduler``: the address of an existing Dask scheduler; ``client``: an existing
    Client (neither is closed).  ``batch``: cases per task (default: the spec's, else
    :func:`batch_size`).  ``progress``: True for a :class:`ProgressBar` on stderr, or a
    callback ``(done, failed, total)``.  ``convert``: a study whose table is in the
    other format gets it in this one too (else StoreError: a table is never replaced).

    Nothing is written before the spec, the store and the cluster are known good (a
    scheduler that does not answer is a RuntimeError within :data:`CONNECT_TIMEOUT`).
    A KeyboardInterrupt stops the sweep with every finished batch stored (the same call
    resumes)."""
    study = spec if isinstance(spec, Study) else load_spec(spec)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise ValueError(f"batch must be an integer >= 1, got {batch!r}")
    if table_format not in FORMATS:
        raise ValueError(f"table_format must be one of {', '.join(FORMATS)}; got {table_format!r}")
    if workers is not None and (scheduler or client):
        raise ValueError("workers sizes a LocalCluster (0: this process): give it without a scheduler or client")
    store = ResultStore(out)
    store.check(study.digest)  # reads only: nothing is written before the cluster is up
    store.check_format(table_format, convert)
    done = store.done_ids()
    todo = [c for c in study.cases if c.case_id not in done]
    own_cluster = own_client = None
    n_workers = 0
    interrupted = False
    try:
        if todo and workers != 0:
            if client is None:
                if scheduler is None:
                    own_cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                               processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                               preload=[__name__])
                    own_client = client = Client(own_cluster)
                else:
                    own_client = client = _connect(scheduler)
            n_workers = len(client.nthreads())
        store.open(study.name, study.digest, len(study.cases), study.source, varied=list(study.varied),
                   monte_carlo=study.monte_carlo)
        settings = _fmu_settings(study, store) if todo else study.settings
        skipped = len(study.cases) - len(todo)
        callback = ProgressBar(start=skipped) if progress is True else (progress or None)
        tally = _Tally(store, len(study.cases), skipped, callback)
        size = batch or study.batch or batch_size(len(todo), n_workers)
        groups = batches(todo, size)
        t0 = time.perf_counter()
        if groups:
            if client is None:
                _run_serial(groups, settings, tally)
            else:
                _run_dask(client, groups, settings, tally)
        wall = time.perf_counter() - t0
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        _close(own_client, own_cluster, interrupted)
    path = store.compact(table_format, convert)
    status = store.load().select(["status", "error"]).to_pylist()
    failed = [r["error"] for r in status if r["status"] != "ok"]
    return SweepResult(table=path, cases=len(study.cases), skipped=skipped, ran=len(tally.written),
                       failed=tally.failed, wall_s=wall, workers=n_workers, failed_total=len(failed),
                       first_error=failed[0] if failed else None)
