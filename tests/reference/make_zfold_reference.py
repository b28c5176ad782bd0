"""Write tests/data/zfold_reference.json: reference z-fold deployments with the library
law (``KinkLaw(method="table")`` with the regularization ramp), h = 1e-4 s (the step of
``examples/zfold_deployment.py --quick``):

* ``default``: the default tube (6 segments), undamped, until deployed;
* ``damped``: the same with joint damping zeta = 0.5, until settled;
* ``segments3``, ``segments10``: 3 and 10 segments, undamped, until deployed.

For each: every fold's deploy time (first instant phi = 0), the deploy time, the
settle time (damped only), the number of communication steps and the energy balance's
relative error.  The file in the repository was written by the master of tubefold 0.1.0
(``tubefold/zfold.py`` at commit 90630f2, before the deployment subpackage and its
faster master); tests/test_deploy.py checks that the current master reproduces it (to
1e-12 relative in every deploy time; rerun now, the script writes the current master's
numbers, which differ from the file's by rounding, below 3e-14).

    python tests/reference/make_zfold_reference.py [--out tests/data/zfold_reference.json]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tubefold import deploy  # noqa: E402

STEP = 1e-4
CASES = {
    "default": {},
    "damped": {"damping": 0.5},
    "segments3": {"segments": 3},
    "segments10": {"segments": 10},
}


def record(changes: dict) -> dict:
    d = deploy.run(deploy.ZFold(**changes), "library", STEP)
    e = d.energy()
    return {
        "zfold": changes,
        "law": "library",
        "step": STEP,
        "until": d.until,
        "zero_times": [float(x) for x in d.zero_times],
        "deploy_time": float(d.deploy_time),
        "settle_time": float(d.settle_time) if d.settled else None,
        "steps": int(d.steps),
        # T + D + L against p dV, the ramp's share not booked (the file's definition)
        "energy_rel_error": abs(e["kinetic_J"] + e["damping_J"] + e["dissipated_J"] - e["pressure_work_J"])
        / e["pressure_work_J"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "tests" / "data" / "zfold_reference.json"))
    args = ap.parse_args(argv)
    out = {name: record(ch) for name, ch in CASES.items()}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
