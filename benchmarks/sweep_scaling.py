"""Throughput of a design study on a LocalCluster with 1 and with 2 worker processes,
side by side, and the Dask scheduler's cost per task.

    python benchmarks/sweep_scaling.py [--cases 24] [--rounds 2] [--tasks 400]

* Scaling: the same study (damped 4-segment deployments run until settled, step 1e-3 s,
  about 0.3 s a case alone; one case per task) into a fresh results directory each time,
  alternating 1 and 2 workers for ``--rounds`` rounds, so that load from other processes
  falls on both alike.  cases/s = cases / (first task submitted .. last row stored);
  the ratio 2 workers / 1 worker is the target (>= 1.7 on 2 cores).
  The workers' busy fraction (the cases' wall times over workers x the sweep's wall
  time) is printed too: it is what the sweep itself loses (scheduling, the client
  writing parts, the tail of the last tasks), apart from the machine's other load,
  which on a shared machine slows each case instead.
* Per-task cost: ``--tasks`` empty tasks (a batch of no cases) on the 1-worker
  cluster, all submitted at once (the cost per task of the scheduler, the worker and the
  client, amortized), and 50 sequential round trips (submit, wait, result: the latency).
  Printed next to the mean wall time of one case, as the fraction a case-per-task
  sweep spends on scheduling.
Prints the machine's load average before and after: on a shared machine the absolute
numbers move, the side-by-side ratio less.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # a source checkout without an installed tubefold
    sys.path.insert(0, str(ROOT))

import logging  # noqa: E402

from distributed import Client, LocalCluster, wait  # noqa: E402

from tubefold.deploy.case import run_cases  # noqa: E402
from tubefold.deploy.spec import parse_spec  # noqa: E402
from tubefold.deploy.store import ResultStore  # noqa: E402
from tubefold.deploy.sweep import run_sweep  # noqa: E402

SPEC = """
[study]
name = "scaling"
[run]
step = 1e-3
until = "settled"
batch = 1
[fixed]
segments = 4
[random]
samples = {cases}
seed = 3
method = "latin-hypercube"
pressure = {{ uniform = [5000.0, 9000.0] }}
damping = {{ uniform = [0.4, 0.8] }}
"""


def cluster(n: int) -> tuple[LocalCluster, Client]:
    c = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                     dashboard_address="127.0.0.1:0")
    return c, Client(c)


def study_rate(study, client: Client, scratch: Path, tag: str) -> tuple[float, float, float]:
    """cases/s of one sweep of the study, the mean wall time of a case [s], and the
    workers' busy fraction: the cases' wall times over workers x the sweep's."""
    out = str(scratch / tag)
    result = run_sweep(study, out, client=client, progress=False)
    assert result.ran == len(study.cases) and result.failed == 0, result.summary()
    walls = ResultStore(out).load().column("wall_s").to_pylist()
    return result.rate, statistics.mean(walls), sum(walls) / (result.workers * result.wall_s)


def task_cost(client: Client, settings, tasks: int) -> tuple[float, float]:
    """Seconds per empty task submitted at once, and per sequential round trip."""
    t0 = time.perf_counter()
    futures = [client.submit(run_cases, (), settings, pure=False) for _ in range(tasks)]
    wait(futures)
    amortized = (time.perf_counter() - t0) / tasks
    del futures
    trips = []
    for _ in range(50):
        t0 = time.perf_counter()
        client.submit(run_cases, (), settings, pure=False).result()
        trips.append(time.perf_counter() - t0)
    return amortized, statistics.median(trips)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=24)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--tasks", type=int, default=400)
    args = ap.parse_args(argv)
    logging.getLogger("distributed").setLevel(logging.WARNING)  # no INFO lines as the clusters close
    study = parse_spec(SPEC.format(cases=args.cases))
    print(f"{study.describe()}; {os.cpu_count()} cores; load average before {os.getloadavg()}")
    c1, k1 = cluster(1)
    c2, k2 = cluster(2)
    rates = {1: [], 2: []}
    busies = {1: [], 2: []}
    walls = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            scratch = Path(tmp)
            run_sweep(parse_spec(SPEC.format(cases=2)), str(scratch / "warm1"), client=k1, progress=False)
            run_sweep(parse_spec(SPEC.format(cases=2)), str(scratch / "warm2"), client=k2, progress=False)
            for r in range(args.rounds):
                for n, client in ((1, k1), (2, k2)):
                    rate, wall, busy = study_rate(study, client, scratch, f"r{r}-w{n}")
                    rates[n].append(rate)
                    walls.append(wall)
                    busies[n].append(busy)
                    print(f"round {r + 1}: {n} worker{'s' if n > 1 else ' '}  {rate:7.3f} cases/s  "
                          f"(mean case {wall * 1e3:.0f} ms, workers busy {busy:.1%} of the time)")
        amortized, trip = task_cost(k1, study.settings, args.tasks)
    finally:
        for k, c in ((k1, c1), (k2, c2)):
            k.close()
            c.close()
    best1, best2 = max(rates[1]), max(rates[2])
    ratios = [b / a for a, b in zip(rates[1], rates[2])]
    case = statistics.mean(walls)
    print()
    print(f"{'':24s}{'1 worker':>12s}{'2 workers':>12s}{'ratio':>9s}")
    print(f"{'best cases/s':24s}{best1:12.3f}{best2:12.3f}{best2 / best1:9.2f}")
    print(f"{'median cases/s':24s}{statistics.median(rates[1]):12.3f}{statistics.median(rates[2]):12.3f}"
          f"{statistics.median(rates[2]) / statistics.median(rates[1]):9.2f}")
    print(f"ratio per round (side by side): {', '.join(f'{x:.2f}' for x in ratios)}  (target >= 1.7)")
    b1, b2 = statistics.median(busies[1]), statistics.median(busies[2])
    print(f"workers busy (median): {b1:.1%} with 1, {b2:.1%} with 2: the sweep leaves "
          f"{1 - b2:.1%} of 2 workers' time idle, so on 2 otherwise idle cores (a case as fast with 2 "
          f"workers as with 1) the ratio would be 2 x {b2:.3f} / {b1:.3f} = {2 * b2 / b1:.2f}")
    print(f"per task, {args.tasks} empty tasks at once: {amortized * 1e3:.2f} ms; "
          f"one round trip (submit, run, result): {trip * 1e3:.2f} ms")
    print(f"mean case {case * 1e3:.0f} ms: with one case per task the scheduling is "
          f"{amortized / case:.2%} of a case ({trip / case:.2%} per round trip)")
    print(f"load average after {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
