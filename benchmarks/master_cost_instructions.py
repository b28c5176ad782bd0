"""The z-fold master's cost per communication step and fold in instructions, against
one scalar table call of the joint law: the ratio of ``benchmarks/master_cost.py``,
counted by valgrind's callgrind instead of timed, so that other work on the machine
does not move it (a count is repeatable for the same binary and inputs).

    python benchmarks/master_cost_instructions.py [--segments 6 10] [--loads constant gas+gravity]
                                                  [--baseline DIR]

For each segment count and load (the scenes of ``master_cost.py``) three processes run
under ``valgrind --tool=callgrind``, each after the same set-up (the tables built, one
short run to import and warm everything): one stops there, one then calls
``JointLaw.moment(phi)`` 200 x 997 times at angles spread over [0.01, 1.5] rad (every
interval of the table), one runs the deployment, all with PYTHONHASHSEED=0.  The
set-up's count moves by some 10^7 instructions from process to process (the address
space's layout), so the law's calls are many enough (about 1.9e9 instructions) that it
moves their count by under 1 %.  ``--baseline DIR``: an older master (DIR/tubefold/,
the constant-pressure scene), counted as the difference of two processes that run it
once and twice.  Their differences give the
instructions of one law call and of one fold-step of the master; the ratio is printed
beside the instructions.  Instructions are not seconds: the law's tight loop runs at a
higher rate of instructions per cycle than the master's step, so the timed ratio of
``master_cost.py`` is the larger of the two.  Needs valgrind (Debian: valgrind).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAW_ROUNDS = 200
CALLS = LAW_ROUNDS * 997

_CHILD = r"""
import sys
sys.path.insert(0, {root!r}); sys.path.insert(0, {bench!r})
from master_cost import baseline_runner, scene
from tubefold import deploy
from tubefold.deploy.joints import fold_laws
z, until = scene({segments}, {loads!r}, False)
law = fold_laws(z)
try:
    deploy.run(z, "library", 1e-4, until=until, t_max=1e-3)
except RuntimeError:
    pass
xs = [0.01 + 1.49 * i / 996 for i in range(997)]
m = law.moment
if {what!r} == "law":
    for _ in range({rounds}):
        for x in xs:
            m(x)
elif {what!r} == "run":
    d = deploy.run(z, "library", 1e-4, until=until)
    print("steps", d.steps, d.zfold.folds)
elif {what!r}.startswith("baseline"):  # the older master: imported and run once, then once more
    run_old = baseline_runner({baseline!r}, "tubefold_baseline")
    d = run_old(z)
    if {what!r} == "baseline-run":
        d = run_old(z)
    print("steps", d.steps, z.folds)
"""


def instructions(segments: int, loads: str, what: str, baseline: str = "") -> tuple[int, str]:
    """The instructions callgrind counts for one child (and what it printed)."""
    code = _CHILD.format(root=str(ROOT), bench=str(ROOT / "benchmarks"), segments=segments, loads=loads, what=what,
                         rounds=LAW_ROUNDS, baseline=baseline)
    env = {**os.environ, "PYTHONHASHSEED": "0"}  # the same dicts' layouts in every child
    r = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, "-c", code],
                       capture_output=True, text=True, check=False, env=env)
    m = re.search(r"Collected : (\d+)", r.stderr)
    if r.returncode != 0 or m is None:
        raise SystemExit(f"callgrind run failed ({segments} segments, {loads}, {what}):\n{r.stderr[-2000:]}")
    return int(m.group(1)), r.stdout


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--segments", type=int, nargs="+", default=[6, 10])
    parser.add_argument("--loads", nargs="+", default=["constant", "gas+gravity"],
                        choices=("constant", "gravity", "gas", "gas+gravity"))
    parser.add_argument("--baseline", metavar="DIR", default="",
                        help="also count the master of an older tubefold/ in DIR (constant loads; "
                             "git archive REV tubefold | tar -x -C DIR), as master_cost.py --baseline")
    args = parser.parse_args(argv)
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (Debian: apt-get install valgrind)")
    print("library law, h = 1e-4 s, undamped, instructions counted by callgrind")
    print(f"{'loads':>12s} {'segments':>8s} {'steps':>7s} {'instr/fold-step':>16s} {'instr/law call':>15s} {'ratio':>7s}")
    for n in args.segments:
        for loads in args.loads:
            base, _ = instructions(n, loads, "none")
            law, _ = instructions(n, loads, "law")
            run, out = instructions(n, loads, "run")
            steps, folds = (int(x) for x in out.split()[1:3])
            per_call = (law - base) / CALLS
            per_fold_step = (run - base) / (steps * folds)
            print(f"{loads:>12s} {n:8d} {steps:7d} {per_fold_step:16.0f} {per_call:15.0f} {per_fold_step / per_call:7.2f}")
            if args.baseline and loads == "constant":
                old0, _ = instructions(n, loads, "baseline-none", args.baseline)
                old1, out = instructions(n, loads, "baseline-run", args.baseline)
                steps, folds = (int(x) for x in out.split()[1:3])
                per_fold_step = (old1 - old0) / (steps * folds)
                print(f"{'baseline':>12s} {n:8d} {steps:7d} {per_fold_step:16.0f} {per_call:15.0f} "
                      f"{per_fold_step / per_call:7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
