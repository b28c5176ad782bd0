"""The deployment time and the peak base moment against the inflation rate, from the
results of the example study examples/inflation_study.toml:

    tubefold sweep examples/inflation_study.toml --out results/inflation_study
    python examples/inflation_study.py results/inflation_study --out docs

The inflation rate of a case is its orifice's choked mass flow, C_d A p_s sqrt(gamma /
(R T_s)) (2 / (gamma + 1))^((gamma + 1) / (2 (gamma - 1))) (docs/theory.md §12), the
flow while the tube's pressure is below 0.528 p_s: the case's own supply
(tubefold.deploy.loads.supply_of) tells it.  Writes OUT/inflation_study.png (150 dpi)
and prints, for each supply pressure, the deployment time and the peak base moment at
the slowest and the fastest inflation, without and with the most residual gas.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from tubefold.deploy.case import PARAMETERS, build_model  # noqa: E402
from tubefold.deploy.loads import supply_of  # noqa: E402
from tubefold.deploy.store import ResultStore  # noqa: E402
from tubefold.deploy.sweep_plot import log_axes, save_png  # noqa: E402

MARKERS = "osD^v"


def inflation_rate(row: dict) -> float:
    """The choked mass flow of the case's orifice supply [kg/s]."""
    params = {k: json.loads(row[k]) if kind == "pairs" else row[k] for k, (kind, _) in PARAMETERS.items()}
    return supply_of(build_model(params)).choked_mass_flow


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", help="the results directory of `tubefold sweep examples/inflation_study.toml`")
    parser.add_argument("--out", default=".", help="where the picture goes (default: here)")
    args = parser.parse_args(argv)
    rows = [r for r in ResultStore(args.results).load().to_pylist() if r["status"] == "ok"]
    if not rows:
        print(f"{args.results}: no case ran to its end", file=sys.stderr)
        return 2
    for r in rows:
        r["rate"] = inflation_rate(r)
    supplies = sorted({r["supply_pressure"] for r in rows})
    residuals = sorted({r["start_pressure"] for r in rows})
    colours = plt.get_cmap("viridis")
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.4))
    quantities = (("deploy_time", "deployment time [s]"), ("peak_base_moment", "peak base moment [N m]"))
    for ax, (key, label) in zip(axes, quantities):
        for i, ps in enumerate(supplies):
            colour = colours(i / max(len(supplies) - 1, 1))
            for j, res in enumerate(residuals):
                pts = sorted((r["rate"], r[key]) for r in rows
                             if r["supply_pressure"] == ps and r["start_pressure"] == res)
                ax.plot([x for x, _ in pts], [y for _, y in pts], "-", marker=MARKERS[j % len(MARKERS)], ms=4,
                        lw=0.8, alpha=0.85, color=colour, mfc="none" if j else colour)
        log_axes(ax)
        ax.set_xlabel("inflation rate (the orifice's choked mass flow) [kg/s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend([Line2D([], [], color=colours(i / max(len(supplies) - 1, 1))) for i in range(len(supplies))],
                   [f"p_s = {ps:g} Pa" for ps in supplies], fontsize=7, title="supply pressure", title_fontsize=7)
    axes[1].legend([Line2D([], [], ls="", marker=MARKERS[j % len(MARKERS)], color="0.3",
                           mfc="none" if j else "0.3") for j in range(len(residuals))],
                   [f"{res:g} Pa" for res in residuals], fontsize=7, title="residual gas", title_fontsize=7)
    fig.suptitle(f"{len(rows)} gas-driven deployments (nitrogen, adiabatic, in space): inflation rate x supply "
                 "pressure x residual gas", fontsize=10)
    fig.tight_layout()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    save_png(fig, out / "inflation_study.png")
    plt.close(fig)
    lo, hi = residuals[0], residuals[-1]
    print(f"{'p_s [Pa]':>9} {'rate [kg/s]':>12} {'T [s], ' + f'{lo:g} Pa':>14} {f'{hi:g} Pa':>8} "
          f"{'M_base [N m]':>13} {'v_tip [m/s]':>11}")
    for ps in supplies:
        for pick in (min, max):
            rate = pick(r["rate"] for r in rows if r["supply_pressure"] == ps)
            at = {r["start_pressure"]: r for r in rows if r["supply_pressure"] == ps and r["rate"] == rate}
            print(f"{ps:9g} {rate:12.3e} {at[lo]['deploy_time']:14.4f} {at[hi]['deploy_time']:8.4f} "
                  f"{at[lo]['peak_base_moment']:13.4f} {at[lo]['tip_speed']:11.3f}")
    print(out / "inflation_study.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
