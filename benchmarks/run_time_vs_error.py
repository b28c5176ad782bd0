"""Run time against error for the kink law: the paper's procedure, the exact
path at several quadrature orders, and the verified tables at several tolerances.

    .venv/bin/python benchmarks/run_time_vs_error.py            # full run, < 5 min
    .venv/bin/python benchmarks/run_time_vs_error.py --quick    # smoke run

Every row is measured in the same run, on the same angles and arrays:

* error: the largest relative error of M* and of Q* against the mpmath reference
  tests/data/kink_reference.csv, rows with L/R0 = 46, all three partitions (the
  reference's fixed angles: 48-50 per partition, including 1e-8, 1 -+ 1e-12 .. 1e-3,
  1, the crossover -+ 1e-9 and 1e-4, and the end of each domain).  For the library
  rows both the array path (one call on all angles) and the scalar path (one call per
  float) are checked and the larger error is reported.
* scalar: best of REPEATS passes over the 50 minimum-energy reference angles, per call,
  of ``law.evaluate(phi, ("moment", "force"))`` (M and Q together) and of
  ``law.moment(phi)``; ``phi`` is a Python float.
* array: time per element of ``law.evaluate(x)`` (M and Q) and ``law.moment(x)`` on a
  uniform random array x in [0, pi/2] (minimum-energy partition), 10^6 elements for
  the tables, 10^5 for the exact path (a 10^6 call is also made once, see the notes),
  fewer for the paper's procedure (its cost is linear in the array size: it works in
  chunks).  ``np.sin(x)`` is timed on the same array, alternating with the law, and
  the ratio is printed.
* tables: the build time of each (partition, tolerance), its verified error and
  interval counts, from the table object itself.

Results: a Markdown table on stdout and in benchmarks/results/run_time_vs_error.md, a
log-log plot (time per scalar evaluation against error) in
benchmarks/results/run_time_vs_error.png.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import paper_procedure as paper  # noqa: E402
from tubefold import KinkTable  # noqa: E402
from tubefold.kink.law import PARTITIONS, KinkLaw, crossover_angle  # noqa: E402
from tubefold.tube import Tube  # noqa: E402

CSV = ROOT / "tests" / "data" / "kink_reference.csv"
OUT = Path(__file__).resolve().parent / "results"
LAM = 46.0
TUBE = Tube(radius=1.0, length=LAM, pressure=1.0)  # L/R0 = 46 exactly; timing does not depend on SI values
TIMING_PARTITION = "minimum-energy"
PAPER_N = (50, 500, 5000)
EXACT_NODES = (32, 24, 16, 12, 8)
TABLE_TOLS = (1e-6, 1e-9, 1e-10, 1e-11)
PAPER_STEPS = (1e-3, 1e-4, 1e-5)

# the targets
T_TABLE_ERR, T_TABLE_BUILD, T_TABLE_SCALAR, T_TABLE_SIN = 1e-9, 1.0, 3e-6, 10.0
T_EXACT_ERR, T_EXACT_SCALAR, T_EXACT_1E4 = 1e-10, 100e-6, 50e-3


# ----------------------------------------------------------------------- reference
def load_reference() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    with CSV.open(encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))
                if float(r["lam"]) == LAM]
    out = {}
    for p in PARTITIONS:
        sub = [r for r in rows if r["partition"] == p]
        out[p] = tuple(np.array([float(r[k]) for r in sub]) for k in ("phi", "m_star", "q_star"))
    return out


def rel_err(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(x) / ref - 1.0)))


def law_errors(laws: dict, ref) -> dict[str, tuple[float, float]]:
    """{partition: (max rel err M*, max rel err Q*)} over the array and scalar paths."""
    out = {}
    for p, law in laws.items():
        phi, m_ref, q_ref = ref[p]
        arr = law.evaluate(phi, ("moment_factor", "force_factor"))
        m_s = np.array([law.moment_factor(float(x)) for x in phi])
        q_s = np.array([law.force_factor(float(x)) for x in phi])
        out[p] = (max(rel_err(arr["moment_factor"], m_ref), rel_err(m_s, m_ref)),
                  max(rel_err(arr["force_factor"], q_ref), rel_err(q_s, q_ref)))
    return out


#: angle ranges for the paper's procedure by region: (label, mask)
REGIONS = (("0 < phi < 0.99", lambda x: x < 0.99),
           ("0.99 <= phi <= 1", lambda x: (x >= 0.99) & (x <= 1.0)),
           ("1 < phi <= 1.01", lambda x: (x > 1.0) & (x <= 1.01)),
           ("phi > 1.01", lambda x: x > 1.01))


def paper_region_errors(ref, n: int, h: float, crossover: float) -> dict[str, list[float]]:
    """{partition: [max rel err of M* in each of REGIONS]} (Q* has the same error: delta' is exact)."""
    out = {}
    for p in ("straight", "wrinkled"):
        phi, m_ref, _ = ref[p]
        m, _ = paper.kink_law(phi, p, LAM, n, h, crossover)
        e = np.abs(m / m_ref - 1.0)
        out[p] = [float(np.max(e[mask(phi)])) for _, mask in REGIONS]
    return out


def paper_errors(ref, n: int, h: float, crossover: float | None, split_c: bool = False):
    out = {}
    for p in PARTITIONS:
        phi, m_ref, q_ref = ref[p]
        m, q = paper.kink_law(phi, p, LAM, n, h, crossover, split_c)
        out[p] = (rel_err(m, m_ref), rel_err(q, q_ref))
    return out


# -------------------------------------------------------------------------- timing
def scalar_time(fn, angles: list[float], repeats: int, passes: int = 1) -> float:
    """Best over ``repeats`` of the time per call of fn(phi) over ``passes`` sweeps of angles."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(passes):
            for a in angles:
                fn(a)
        best = min(best, time.perf_counter() - t0)
    return best / (passes * len(angles))


def side_by_side(fn, x: np.ndarray, repeats: int) -> tuple[float, float]:
    """Best times [s] of fn(x) and np.sin(x), measured alternately."""
    t_fn = t_sin = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(x)
        t1 = time.perf_counter()
        np.sin(x)
        t2 = time.perf_counter()
        t_fn, t_sin = min(t_fn, t1 - t0), min(t_sin, t2 - t1)
    return t_fn, t_sin


class Timings:
    """Round-robin timing: every measurement is repeated once per round, all rows in
    turn, and the best of the rounds is kept, so that a burst of load from other
    processes on the shared machine hits all rows alike rather than one row."""

    def __init__(self) -> None:
        self.tasks: list[dict] = []

    def scalar(self, row: dict, key: str, fn, angles: list[float], passes: int = 1, rounds=None) -> None:
        self.tasks.append({"row": row, "key": key, "kind": "scalar", "fn": fn, "angles": angles,
                           "passes": passes, "rounds": rounds, "best": math.inf})

    def array(self, row: dict, key: str, fn, x: np.ndarray, rounds=None) -> None:
        self.tasks.append({"row": row, "key": key, "kind": "array", "fn": fn, "x": x,
                           "rounds": rounds, "best": math.inf, "best_sin": math.inf})

    def run(self, rounds: int, log) -> None:
        for r in range(rounds):
            for t in self.tasks:
                if t["rounds"] is not None and r >= t["rounds"]:
                    continue
                if t["kind"] == "scalar":
                    t["best"] = min(t["best"], scalar_time(t["fn"], t["angles"], 2, t["passes"]))
                else:
                    # two back-to-back calls, the better kept: the first may pay for page
                    # faults after another row freed its large temporaries
                    t_fn, t_sin = side_by_side(t["fn"], t["x"], 2)
                    t["best"], t["best_sin"] = min(t["best"], t_fn), min(t["best_sin"], t_sin)
            log(f"timing round {r + 1}/{rounds}")
        for t in self.tasks:
            row, key = t["row"], t["key"]
            if t["kind"] == "scalar":
                row[key] = t["best"]
            else:
                n = t["x"].size
                row["n_array"] = n
                row[f"t_array_{key}"] = t["best"] / n
                row[f"ratio_{key}"] = t["best"] / t["best_sin"]
                row["t_sin"] = min(row.get("t_sin", math.inf), t["best_sin"] / n)


# ------------------------------------------------------------------------ formatting
def f_err(v) -> str:
    return "-" if v is None else f"{v:.1e}"


def f_us(v) -> str:
    if v is None:
        return "-"
    us = v * 1e6
    return f"{us:.3g}" if us < 1000 else f"{us:,.0f}"


def f_ns(v) -> str:
    return "-" if v is None else (f"{v * 1e9:.3g}" if v * 1e9 < 1000 else f"{v * 1e9:,.0f}")


def f_ratio(v) -> str:
    return "-" if v is None else f"{v:.3g}"


def f_n(n) -> str:
    return "-" if n is None else f"10^{round(math.log10(n))}"


def main_table(rows: list[dict]) -> str:
    head = ("| method | max rel err M* | max rel err Q* | scalar M+Q [us] | scalar M [us] "
            "| array M+Q [ns/elem] | array M [ns/elem] | array size | M+Q / np.sin | M / np.sin |")
    lines = [head, "|" + "|".join(["---"] + ["---:"] * 9) + "|"]
    for r in rows:
        if r.get("failed"):
            lines.append(f"| {r['name']} | build failed: {r['failed']} |  |  |  |  |  |  |  |  |")
            continue
        lines.append(
            f"| {r['name']} | {f_err(r['err_m'])} | {f_err(r['err_q'])} | {f_us(r['t_scalar_eval'])} "
            f"| {f_us(r['t_scalar_moment'])} | {f_ns(r['t_array_eval'])} | {f_ns(r['t_array_moment'])} "
            f"| {f_n(r['n_array'])} | {f_ratio(r['ratio_eval'])} | {f_ratio(r['ratio_moment'])} |")
    return "\n".join(lines)


def per_partition_table(rows: list[dict]) -> str:
    head = "| method | " + " | ".join(f"{p} M* | {p} Q*" for p in PARTITIONS) + " |"
    lines = [head, "|---|" + "---:|" * (2 * len(PARTITIONS))]
    for r in rows:
        if r.get("failed"):
            continue
        cells = " | ".join(f"{f_err(r['errors'][p][0])} | {f_err(r['errors'][p][1])}" for p in PARTITIONS)
        lines.append(f"| {r['name']} | {cells} |")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ plot
def plot(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    style = {"paper": ("s", "tab:red"), "exact": ("o", "tab:blue"), "table": ("^", "tab:green")}
    fig, ax = plt.subplots(figsize=(8.5, 6.0), dpi=130)
    for kind, (marker, colour) in style.items():
        sel = [r for r in rows if r["kind"] == kind and not r.get("failed")]
        if not sel:
            continue
        err = [max(r["err_m"], r["err_q"]) for r in sel]
        t = [r["t_scalar_eval"] * 1e6 for r in sel]
        ax.plot(err, t, marker=marker, color=colour, linestyle="-", alpha=0.85, markersize=8,
                label={"paper": "paper: N-point trapezoid + central FD",
                       "exact": "exact path, evaluate(phi, (M, Q))",
                       "table": "verified table, evaluate(phi, (M, Q))"}[kind])
        offset = (7, -13) if kind == "table" else (7, 5)
        for r, e, tt in zip(sel, err, t):
            ax.annotate(r["short"], (e, tt), textcoords="offset points", xytext=offset, fontsize=8.5,
                        color=colour)
        if kind == "table":  # the pure-Python scalar path: moment(phi) + force(phi), two calls
            t2 = [r["t_two_calls"] * 1e6 for r in sel]
            ax.plot(err, t2, marker=marker, color=colour, linestyle="--", markerfacecolor="white",
                    markersize=8, label="verified table, moment(phi) + force(phi) (two scalar calls)")
            for r, e, tt in zip(sel, err, t2):
                ax.annotate(r["short"], (e, tt), textcoords="offset points", xytext=(7, 5),
                            fontsize=8.5, color=colour)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(bottom=1.0)
    ax.set_xlabel("max relative error of M* and Q* vs mpmath reference (all partitions, L/R0 = 46)")
    ax.set_ylabel("time per scalar evaluation of M and Q [µs] (best of rounds)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="major", alpha=0.4)
    ax.grid(True, which="minor", alpha=0.12)
    ax.axhline(T_TABLE_SCALAR * 1e6, color="tab:green", linestyle=":", linewidth=1)
    ax.axhline(T_EXACT_SCALAR * 1e6, color="tab:blue", linestyle=":", linewidth=1)
    ax.text(ax.get_xlim()[0] * 1.5, T_TABLE_SCALAR * 1e6 * 1.08, "table target 3 µs", fontsize=7.5,
            color="tab:green")
    ax.text(ax.get_xlim()[0] * 1.5, T_EXACT_SCALAR * 1e6 * 1.08, "exact target 100 µs", fontsize=7.5,
            color="tab:blue")
    ax.legend(loc="center right", fontsize=8.5)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ------------------------------------------------------------------------------ main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller arrays (smoke run)")
    ap.add_argument("--out", type=Path, default=OUT, help="directory for the .md and .png results")
    args = ap.parse_args()
    quick = args.quick
    rounds = 2 if quick else 7
    paper_rounds = 1 if quick else 2
    n_table = 10**5 if quick else 10**6
    n_exact = 10**4 if quick else 10**5
    n_paper = {50: 10**4, 500: 10**3, 5000: 10**2} if quick else {50: 10**6, 500: 10**5, 5000: 10**4}
    started = time.perf_counter()

    def log(msg: str) -> None:
        print(f"  [{time.perf_counter() - started:5.0f} s] {msg}", file=sys.stderr)

    ref = load_reference()
    angles = [float(a) for a in ref[TIMING_PARTITION][0]]
    rng = np.random.default_rng(20000)
    x_full = rng.uniform(0.0, 0.5 * math.pi, max(n_table, n_exact, *n_paper.values()))
    phi_x = crossover_angle()  # warm the cache (~15 ms once per process)
    rows: list[dict] = []
    notes: list[str] = []
    timings = Timings()

    # -- the paper's procedure -------------------------------------------------------
    for n in PAPER_N:
        row = {"name": f"paper, trapezoid N = {n} + central FD (h = {paper.DEFAULT_STEP:g})",
               "short": f"N={n}", "kind": "paper", "t_scalar_moment": None,
               "t_array_moment": None, "ratio_moment": None}
        row["errors"] = paper_errors(ref, n, paper.DEFAULT_STEP, phi_x)
        row["err_m"] = max(e[0] for e in row["errors"].values())
        row["err_q"] = max(e[1] for e in row["errors"].values())
        one = lambda a, n=n: paper.kink_law(np.array([a]), TIMING_PARTITION, LAM, n, crossover=phi_x)  # noqa: E731
        arr = lambda x, n=n: paper.kink_law(x, TIMING_PARTITION, LAM, n, crossover=phi_x)  # noqa: E731
        timings.scalar(row, "t_scalar_eval", one, angles, 1, paper_rounds)
        timings.array(row, "eval", arr, x_full[: n_paper[n]], paper_rounds)
        rows.append(row)
        log(row["name"])

    # paper variants: other FD steps, its own crossover, and the split diagnostic
    variants = []
    for n in PAPER_N:
        for h in PAPER_STEPS:
            e = paper_errors(ref, n, h, phi_x) if h != paper.DEFAULT_STEP else \
                next(r["errors"] for r in rows if r["short"] == f"N={n}")
            variants.append((f"N = {n}, h = {h:g}", e))
        own = paper.own_crossover(n)
        e_own = paper_errors(ref, n, paper.DEFAULT_STEP, own)  # only minimum-energy changes
        variants.append((f"N = {n}, h = 1e-4, own crossover {own:.6f} (exact {phi_x:.6f})", e_own))
    for n in PAPER_N:
        variants.append((f"N = {n}, h = 1e-4, case (c) split at t = 1 (diagnostic, not the paper)",
                         paper_errors(ref, n, paper.DEFAULT_STEP, phi_x, split_c=True)))
    regions = {n: paper_region_errors(ref, n, paper.DEFAULT_STEP, phi_x) for n in PAPER_N}
    log("paper variants")

    # -- the exact path --------------------------------------------------------------
    exact_default = None
    for nodes in EXACT_NODES:
        laws = {p: KinkLaw(TUBE, p, method="exact", nodes=nodes) for p in PARTITIONS}
        row = {"name": f"exact, nodes = {nodes}" + (" (default)" if nodes == 32 else ""),
               "short": f"nodes={nodes}", "kind": "exact"}
        row["errors"] = law_errors(laws, ref)
        row["err_m"] = max(e[0] for e in row["errors"].values())
        row["err_q"] = max(e[1] for e in row["errors"].values())
        law = laws[TIMING_PARTITION]
        timings.scalar(row, "t_scalar_eval", law.evaluate, angles)
        timings.scalar(row, "t_scalar_moment", law.moment, angles)
        timings.array(row, "eval", law.evaluate, x_full[:n_exact])
        timings.array(row, "moment", law.moment, x_full[:n_exact])
        if nodes == 32:
            exact_default = law
            row["per_case"] = {}
            for c, v in (("a", 0.7), ("b", 1.1), ("c", 1.4)):
                timings.scalar(row["per_case"], c, law.evaluate, [v], 50)
            row["e4"] = {}
            timings.array(row["e4"], "eval", law.evaluate, x_full[:10**4])
        rows.append(row)
        log(row["name"])

    # -- the tables ------------------------------------------------------------------
    builds = []
    for tol in TABLE_TOLS:
        laws, failed = {}, None
        for p in PARTITIONS:
            KinkTable.clear_cache()
            t0 = time.perf_counter()
            try:
                law = KinkLaw(TUBE, p, method="table", tolerance=tol)
            except RuntimeError as exc:
                dt = time.perf_counter() - t0
                msg = str(exc).split(";")[0]
                builds.append((p, tol, dt, None, None, msg))
                failed = failed or msg
                continue
            dt = time.perf_counter() - t0
            laws[p] = law
            builds.append((p, tol, dt, law.table.verified_error, law.table.meta["intervals"], None))
        row = {"name": f"table, tolerance = {tol:g}", "short": f"tol={tol:g}", "kind": "table"}
        if failed:
            row["failed"] = f"{failed} ({', '.join(p for p in PARTITIONS if p not in laws)})"
            rows.append(row)
            log(row["name"] + ": failed")
            continue
        row["errors"] = law_errors(laws, ref)
        row["err_m"] = max(e[0] for e in row["errors"].values())
        row["err_q"] = max(e[1] for e in row["errors"].values())
        law = laws[TIMING_PARTITION]
        timings.scalar(row, "t_scalar_eval", law.evaluate, angles, 10)
        timings.scalar(row, "t_scalar_moment", law.moment, angles, 20)
        timings.scalar(row, "t_two_calls", lambda a, law=law: (law.moment(a), law.force(a)), angles, 20)
        timings.array(row, "eval", law.evaluate, x_full[:n_table])
        timings.array(row, "moment", law.moment, x_full[:n_table])
        rows.append(row)
        log(row["name"])

    timings.run(rounds, log)
    ex = next(r for r in rows if r["short"] == "nodes=32")
    exact_1e4 = ex["e4"]["t_array_eval"] * 10**4
    exact_1e6 = exact_1e6_chunked = None
    if not quick:  # one call on the 10^6 array (not a target; ~10-20 s)
        t0 = time.perf_counter()
        exact_default.evaluate(x_full[:10**6])
        exact_1e6 = time.perf_counter() - t0
        t0 = time.perf_counter()
        for i in range(0, 10**6, 4096):  # the same, in chunks (a loop here, not in the library)
            exact_default.evaluate(x_full[i:i + 4096])
        exact_1e6_chunked = time.perf_counter() - t0
        log("exact path, one 10^6 call and the same in chunks")

    total = time.perf_counter() - started

    # -- report ------------------------------------------------------------------------
    by = {r["short"]: r for r in rows}
    out = []
    out.append(f"# Run time against error, kink law ({'quick' if quick else 'full'} run)\n")
    out.append(f"Machine: {os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}, "
               f"numpy {np.__version__}; shared and noisy, so timings are best-of-repeats and the "
               f"np.sin ratios are measured side by side (alternating calls on the same array). "
               f"Whole run: {total:.0f} s.\n")
    out.append("Errors: max over the L/R0 = 46 rows of tests/data/kink_reference.csv (mpmath), all "
               "three partitions. Timings: minimum-energy partition; scalar = per call of "
               "`law.evaluate(phi, (\"moment\", \"force\"))` (M+Q) and `law.moment(phi)` (M), phi a float, "
               "over the 50 reference angles; array = per element, uniform random angles in [0, pi/2]; "
               "the paper's procedure always computes M and Q together.\n")
    out.append(main_table(rows))
    out.append("\n## Errors per partition (same run)\n")
    out.append(per_partition_table(rows))
    out.append("\n## The paper's procedure: other steps, its own crossover, the case-(c) jump\n")
    head = "| variant | " + " | ".join(f"{p} M* | {p} Q*" for p in PARTITIONS) + " |"
    out.append("\n".join([head, "|---|" + "---:|" * (2 * len(PARTITIONS))] + [
        f"| {name} | " + " | ".join(f"{f_err(e[p][0])} | {f_err(e[p][1])}" for p in PARTITIONS) + " |"
        for name, e in variants]))
    out.append("\n## The paper's procedure by region (M*, h = 1e-4; Q* has the same error)\n")
    head = "| N | " + " | ".join(f"{p} {name}" for p in ("straight", "wrinkled") for name, _ in REGIONS) + " |"
    out.append("\n".join([head, "|---|" + "---:|" * (2 * len(REGIONS))] + [
        f"| {n} | " + " | ".join(f_err(v) for p in ("straight", "wrinkled") for v in regions[n][p]) + " |"
        for n in PAPER_N]))
    out.append("\n## Table builds (same run)\n")
    out.append("| partition | tolerance | build [s] | verified_error | intervals (moment, ratio) |")
    out.append("|---|---:|---:|---:|---|")
    for p, tol, dt, ve, iv, msg in builds:
        if msg:
            out.append(f"| {p} | {tol:g} | {dt:.2f} | failed | {msg} |")
        else:
            out.append(f"| {p} | {tol:g} | {dt:.3f} | {ve:.1e} | {iv['moment']}, {iv['ratio']} |")

    # targets
    out.append("\n## Targets\n")
    t9 = by.get("tol=1e-09")

    def verdict(ok: bool) -> str:
        return "met" if ok else "**missed**"
    lines = []
    if t9 and not t9.get("failed"):
        build9 = max(dt for p, tol, dt, *_ in builds if tol == 1e-9)
        lines += [
            f"- table 1e-9, max rel err of M*, Q* <= 1e-9 on all partitions: "
            f"{max(t9['err_m'], t9['err_q']):.1e} — {verdict(max(t9['err_m'], t9['err_q']) <= T_TABLE_ERR)}",
            f"- table 1e-9, build <= 1 s (slowest partition): {build9:.3f} s — {verdict(build9 <= T_TABLE_BUILD)}",
            f"- table 1e-9, scalar <= 3 us: `moment(phi)` {f_us(t9['t_scalar_moment'])} us — "
            f"{verdict(t9['t_scalar_moment'] <= T_TABLE_SCALAR)}; `moment(phi)` + `force(phi)` (two "
            f"calls) {f_us(t9['t_two_calls'])} us — {verdict(t9['t_two_calls'] <= T_TABLE_SCALAR)}; "
            f"`evaluate(phi, (M, Q))` {f_us(t9['t_scalar_eval'])} us — "
            f"{verdict(t9['t_scalar_eval'] <= T_TABLE_SCALAR)} (one call, one interval search for both)",
            f"- table 1e-9, {f_n(t9['n_array'])} array <= 10 x np.sin: `moment(x)` "
            f"{t9['ratio_moment']:.2f} x — {verdict(t9['ratio_moment'] <= T_TABLE_SIN)}; `evaluate(x)` "
            f"{t9['ratio_eval']:.2f} x — {verdict(t9['ratio_eval'] <= T_TABLE_SIN)} "
            f"(np.sin: {t9['t_sin'] * 1e9:.2f} ns/elem)",
        ]
    lines += [
        f"- exact (nodes = 32), max rel err <= 1e-10: {max(ex['err_m'], ex['err_q']):.1e} — "
        f"{verdict(max(ex['err_m'], ex['err_q']) <= T_EXACT_ERR)}",
        f"- exact, one scalar evaluation of M and Q <= 100 us: {f_us(ex['t_scalar_eval'])} us (mean over "
        f"the 50 angles, best pass) — {verdict(ex['t_scalar_eval'] <= T_EXACT_SCALAR)}; by case, "
        + ", ".join(f"({c}) phi = {v}: {f_us(ex['per_case'][c])} us"
                    for c, v in (("a", 0.7), ("b", 1.1), ("c", 1.4))),
        f"- exact, 10^4 angles in one array call <= 50 ms: {exact_1e4 * 1e3:.1f} ms — "
        f"{verdict(exact_1e4 <= T_EXACT_1E4)}",
    ]
    if exact_1e6 is not None:
        lines.append(f"- (not a target) exact, one `evaluate` call on the 10^6 array: {exact_1e6:.1f} s "
                     f"({exact_1e6 * 1e3:.0f} ns/elem, vs {ex['t_array_eval'] * 1e9:.0f} ns/elem at "
                     f"10^5 and {exact_1e4 / 10**4 * 1e9:.0f} ns/elem at 10^4); the same 10^6 angles "
                     f"in 245 calls of 4096: {exact_1e6_chunked:.1f} s ({exact_1e6_chunked * 1e3:.0f} ns/elem)")
    out.append("\n".join(lines))
    out.extend(notes)
    text = "\n".join(out) + "\n"
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "_quick" if quick else ""
    (args.out / f"run_time_vs_error{suffix}.md").write_text(text, encoding="utf-8")
    plot(rows, args.out / f"run_time_vs_error{suffix}.png",
         f"Kink law: time per scalar evaluation vs error ({os.cpu_count()}-core shared machine"
         f"{', quick run' if quick else ''})")
    print(f"wrote {args.out / f'run_time_vs_error{suffix}.md'} and .png", file=sys.stderr)


if __name__ == "__main__":
    main()
