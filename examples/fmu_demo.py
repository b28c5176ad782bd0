"""Build TubeKink.fmu (if needed), drive it with fmpy through a full fold cycle, and
compare it with the library.

    python examples/fmu_demo.py [--fmu dist/TubeKink.fmu] [--out dist]

The inputs are phi(t) = 1.5 sin(2 pi t) rad over one second (both fold directions,
through phi = 0 and past the contact angle phi = 1) and the gauge pressure p(t), rising
from 3450 to 6900 Pa as a gas would drive it; communication step 1 ms.  Prints the largest
deviation of M and Q from `tubefold.KinkLaw` (the paper's tube at 6900 Pa, scaled by
p / 6900 Pa: M and Q are proportional to p) and writes a plot of M*(phi) and Q*(phi),
which do not depend on p.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=None, help="an existing TubeKink.fmu (default: build into --out)")
    ap.add_argument("--out", default="dist", help="output directory (default %(default)s)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from fmpy import simulate_fmu

    from tubefold import KinkLaw, Tube

    fmu = Path(args.fmu) if args.fmu else None
    if fmu is None:
        from tubefold.fmu_src.build import build_fmu

        fmu = build_fmu(out, "TubeKink", kind="python")
        print(f"built {fmu}")

    t = np.linspace(0.0, 1.0, 1001)
    signal = np.zeros(t.size, dtype=[("time", float), ("phi", float), ("p", float)])
    signal["time"], signal["phi"], signal["p"] = t, 1.5 * np.sin(2 * math.pi * t), 6900.0 * (0.5 + 0.5 * t)
    res = simulate_fmu(str(fmu), input=signal, output=["phi", "p", "M", "Q", "M_star", "Q_star"],
                       output_interval=1e-3, stop_time=1.0)

    tube = Tube(radius=0.03, length=1.38, pressure=6900.0)  # the FMU's defaults
    law = KinkLaw(tube, "minimum-energy")
    phi = res["phi"]
    x = np.abs(phi)
    reg = 1e-3  # the FMU's default phi_reg: a linear ramp through phi = 0
    keep = x >= reg
    scale = res["p"][keep] / tube.pressure
    m_ref = np.sign(phi[keep]) * law.moment(x[keep]) * scale
    q_ref = law.force(x[keep]) * scale
    err_m = float(np.max(np.abs(res["M"][keep] - m_ref) / np.abs(m_ref)))
    err_q = float(np.max(np.abs(res["Q"][keep] - q_ref) / np.abs(q_ref)))
    print(f"{res.size} steps through fmpy; |phi| >= phi_reg: max relative deviation from "
          f"tubefold.KinkLaw (exact): M {err_m:.1e}, Q {err_q:.1e}")
    print(f"M at phi = 0.5 rad: {law.moment(0.5):.6f} N m; M_w = {tube.wrinkling_moment:.6f} N m")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot")
        return 0 if max(err_m, err_q) < 1e-9 else 1
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    grid = np.linspace(0, math.pi / 2, 600)
    for ax, key, ref, label in ((a1, "M_star", law.moment_factor(grid), "$M^* = M/M_w$"),
                                (a2, "Q_star", law.force_factor(grid), r"$Q^* = Q/(p\pi R_0^2)$")):
        ax.plot(phi, res[key], ".", ms=2.5, color="tab:blue", label="TubeKink.fmu via fmpy")
        sign = 1.0 if key == "Q_star" else -1.0
        ax.plot(grid, ref, color="black", lw=0.8, label="tubefold.KinkLaw")
        ax.plot(-grid, sign * ref, color="black", lw=0.8)
        ax.set_xlabel(r"kink angle $\phi$ [rad]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a2.set_ylim(0, 0.6)
    fig.suptitle("TubeKink.fmu, minimum-energy partition, p from 3450 to 6900 Pa, R0 = 30 mm, L = 1.38 m",
                 fontsize=10)
    fig.tight_layout()
    png = out / "tubekink_demo.png"
    fig.savefig(png)
    print(f"wrote {png}")
    return 0 if max(err_m, err_q) < 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
