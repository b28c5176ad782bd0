"""TubeKinkNative.fmu by model exchange through fmpy, FMI 2.0 and FMI 3.0.

An input phi(t) sweeps the minimum-energy law across its break points (phi = 1 and the
crossover angle) and back; fmpy's CVode integrates the FMU (no continuous states, six
event indicators), locates each branch change and records it.  Printed: where each
branch change fell, against the law's break point (tubefold.joint.JointLaw.breakpoints):
on it, or, where the root finder lands on the break point exactly (z = 0, FMI's z <= 0
side, still the branch below), at the next output point; and the largest deviation of
M from the library law over the output points but the rows before an event (where the
branch that was active is continued); plotted: M* against phi with the events marked.

    python examples/native_fmu_demo.py --fmu dist/TubeKinkNative.fmu [--fmu dist/fmi3/TubeKinkNative.fmu]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tubefold import JointLaw, Tube

P, R0, L = 6900.0, 0.03, 1.38  # the FMU's defaults: the paper's experiment


def sweep_input(stop: float = 4.0) -> np.ndarray:
    """phi(t): 0 -> 1.45 rad -> 0.2 rad, piecewise linear, as fmpy's input signal (p held
    at the FMU's start value)."""
    t = np.array([0.0, stop / 2, stop])
    return np.array([(a, b, P) for a, b in zip(t, [0.0, 1.45, 0.2])],
                    dtype=[("time", float), ("phi", float), ("p", float)])


def run(fmu: str, law: JointLaw) -> dict:
    """Simulate ``fmu`` by model exchange; the events and the largest deviation of M."""
    from fmpy import read_model_description, simulate_fmu

    events: list[float] = []

    def logger(*args):  # (..., status, category, message): the FMU logs each branch change
        category, message = args[-2], args[-1]
        if category == b"logEvents" and b"phi = " in message:
            events.append(float(message.decode().rsplit("phi = ", 1)[1].split()[0]))

    version = read_model_description(fmu).fmiVersion
    signal = sweep_input()
    res = simulate_fmu(fmu, fmi_type="ModelExchange", solver="CVode", input=signal, output=["phi", "M", "M_star"],
                       stop_time=float(signal["time"][-1]), output_interval=1e-3, record_events=True,
                       debug_logging=True, logger=logger)
    # at an event fmpy records two rows at one time, the branch before (continued past
    # the break point) and the branch after: compare every row but those before an event
    t, phi = res["time"], res["phi"]
    before = np.zeros(len(t), dtype=bool)
    before[:-1] = t[1:] == t[:-1]
    err = np.abs(res["M"] - law.moment(phi))[~before] / np.max(np.abs(res["M"]))
    return {"version": version, "events": events, "max_rel_dev_M": float(err.max()), "res": res}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", action="append", required=True, help="a TubeKinkNative.fmu (FMI 2.0 or 3.0); repeatable")
    ap.add_argument("--out", default="dist", help="directory of the picture (default %(default)s)")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args()

    law = JointLaw.from_tube(Tube(radius=R0, length=L, pressure=P), "minimum-energy", phi_reg=1e-3)
    breaks = [b for b in law.breakpoints if b > 0.0]
    runs = []
    for fmu in args.fmu:
        r = run(fmu, law)
        runs.append(r)
        print(f"FMI {r['version']} {fmu}: {len(r['events'])} branch changes")
        for at in r["events"]:
            b = min(breaks, key=lambda x: abs(x - at))
            print(f"   at phi = {at:.13f} rad, break point {b:.13f}, |diff| = {abs(at - b):.1e}")
        print(f"   largest |M - JointLaw.moment| / max |M| over {len(r['res'])} output rows (but those "
              f"before an event): {r['max_rel_dev_M']:.1e}")
    if not args.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for r in runs:
            ax.plot(r["res"]["phi"], r["res"]["M_star"], lw=1.2, label=f"TubeKinkNative.fmu, FMI {r['version']} (ME)")
        x = np.linspace(0.0, 1.45, 2000)
        ax.plot(x, law.moment_factor(x), "k:", lw=1, label="tubefold.JointLaw")
        for b in breaks:
            ax.axvline(b, color="0.7", lw=0.8)
        ax.set(xlabel="phi [rad]", ylabel="M* = M / M_w", title="minimum-energy law: events at phi_reg, 1 and the crossover")
        ax.legend(fontsize=8)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        fig.savefig(out / "tubekink_native_me.png", dpi=120, bbox_inches="tight")
        print(f"picture: {out / 'tubekink_native_me.png'}")


if __name__ == "__main__":
    main()
