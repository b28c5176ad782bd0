"""The end-loaded bending experiment of Fay & Steele (2000), Fig. 1b, as a quasi-static
co-simulation through TubeKink.fmu, beside the library's curves.

    python examples/bending_experiment.py [--fmu dist/TubeKink.fmu] [--out dist/zfold] [--quick]

The experiment: the tube (R0 = 30 mm, L = 1.380 m) hangs from its inflation hose; a
chain with a calibrated spring joins its end plugs; shortening the chain sets the kink
angle phi, and the spring gives the end force Q, at the pressures of Fig. 4 (4905, 6900,
8800 and 11000 Pa).  Here the master sweeps phi slowly (one communication step per
angle: fmi2DoStep, fmi2SetReal(phi), fmi2GetReal(Q, M_star)), one FMU instance per
pressure and partition, and processes the "measurement" as the paper does:
Q* = Q / (p pi R0^2) (Fig. 4) and the moment at the kink from the force by Eq. (2),
M* = Q* [(L/R0) sin phi - 4 phi sin phi + 2 cos phi] (Fig. 6).  The FMU's own M_star
(Eq. 51) is shown too.  The library's curves (KinkLaw, exact quadrature) are drawn
beside them; the script prints the largest deviation of the FMU from the library and
writes bending_experiment.png.  Exit status 0 if the deviation is below 1e-8.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tubefold import KinkLaw, Tube  # noqa: E402
from tubefold.classic import moment_factor_from_force  # noqa: E402
from tubefold.deploy.fmu import FMU  # noqa: E402

RADIUS, LENGTH = 0.03, 1.38  # the experiment, Sec. 2
PRESSURES = (4905.0, 6900.0, 8800.0, 11000.0)  # Fig. 4
PARTITIONS = {"straight": 1, "wrinkled": 2}  # the two curves of Fig. 4 (FMU codes)
MARKERS = ("o", "^", "s", "D")  # Fig. 4: circles, triangles, squares, rotated squares
PHI_REG = 1e-3
TOLERANCE = 1e-8


def sweep(fmu: FMU, pressure: float, partition: str, phis: np.ndarray, dt: float = 0.1) -> dict:
    """One co-simulation instance of ``fmu``; phi set point by point, one doStep each
    (quasi-static)."""
    s = fmu.slave(f"bend_{partition}_{pressure:g}")
    fmu.initialize(s, {"p": pressure, "R0": RADIUS, "L": LENGTH, "phi_reg": PHI_REG, "phi": float(phis[0])},
                   {"partition": PARTITIONS[partition]})
    vr_phi, vr_out = fmu.vrs("phi"), fmu.vrs("Q", "M_star", "Q_star")
    out = {k: np.empty(phis.size) for k in ("Q", "M_star", "Q_star")}
    t = 0.0
    for i, phi in enumerate(phis):
        s.doStep(t, dt)  # the chain is shortened slowly: one communication step per angle
        t += dt
        s.setReal(vr_phi, [float(phi)])
        q, m, qs = s.getReal(vr_out)
        out["Q"][i], out["M_star"][i], out["Q_star"][i] = q, m, qs
    FMU.release(s)
    out["phi"] = phis
    out["Q_star_measured"] = out["Q"] / (pressure * math.pi * RADIUS ** 2)  # Fig. 4
    out["M_star_eq2"] = moment_factor_from_force(out["Q_star_measured"], phis, LENGTH / RADIUS)  # Eq. (2)
    return out


def run(fmu_path: Path, points: int = 40) -> dict:
    with FMU(fmu_path) as fmu:
        return _run(fmu, points)


def _run(fmu: FMU, points: int) -> dict:
    results, worst = {}, 0.0
    tube = Tube(RADIUS, LENGTH, PRESSURES[1])
    laws = {name: KinkLaw(tube, name, method="exact") for name in PARTITIONS}
    for name, law in laws.items():
        # one grid; each pressure takes every 4th angle (the markers do not hide each other);
        # up to phi = 1 both partitions are case (a), the same law: the wrinkled sweep
        # starts beyond it (and at phi = 0.5, the paper's check point)
        lo = 0.01 if name == "straight" else 1.0 + 0.5 * (law.phi_max - 1.0) / points
        grid = np.linspace(lo, law.phi_max, len(PRESSURES) * (points if name == "straight" else points // 2))
        for k, p in enumerate(PRESSURES):
            phis_p = grid[k::len(PRESSURES)]
            if p == 6900.0:  # and the paper's check point, Sec. 5
                phis_p = np.sort(np.append(phis_p, 0.5))
            r = sweep(fmu, p, name, phis_p)
            q_ref = laws[name].force_factor(phis_p)
            m_ref = laws[name].moment_factor(phis_p)
            r["dev_Q"] = float(np.max(np.abs(r["Q_star_measured"] - q_ref) / q_ref))
            r["dev_M"] = float(np.max(np.abs(r["M_star"] - m_ref) / m_ref))
            worst = max(worst, r["dev_Q"], r["dev_M"])
            results[(name, p)] = r
    return {"results": results, "laws": laws, "worst": worst}


def plot(res: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"straight": "tab:blue", "wrinkled": "tab:orange"}
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12.5, 5.0), dpi=110)
    lam = LENGTH / RADIUS
    for name, law in res["laws"].items():
        grid = np.linspace(1e-4 if name == "straight" else 1.0, law.phi_max, 700)
        if name == "straight":  # lift the pen at the jump at phi = 1
            grid = np.insert(grid, np.searchsorted(grid, 1.0, side="right"), np.nan)
        ok = np.isfinite(grid)
        q = np.full(grid.shape, np.nan)
        m = np.full(grid.shape, np.nan)
        q[ok] = law.force_factor(grid[ok])
        m[ok] = law.moment_factor(grid[ok])
        m2 = np.full(grid.shape, np.nan)
        m2[ok] = moment_factor_from_force(q[ok], grid[ok], lam)
        a1.plot(grid, q, color=colors[name], lw=1.6,
                label=f"library, {name} partition" + (" (and both below phi = 1)" if name == "straight" else ""))
        a2.plot(grid, m, color=colors[name], lw=1.6, label=f"library M* (Eq. 51), {name}")
        a2.plot(grid, m2, color=colors[name], lw=1.0, ls="--", label=f"library Q* through Eq. (2), {name}")
        for k, p in enumerate(PRESSURES):
            r = res["results"][(name, p)]
            lab = f"FMU, p = {p:g} Pa" if name == "straight" else None
            a1.plot(r["phi"], r["Q_star_measured"], MARKERS[k], ms=4, mfc="none", mec=colors[name], mew=0.9,
                    label=lab)
            a2.plot(r["phi"], r["M_star"], MARKERS[k], ms=4, mfc="none", mec=colors[name], mew=0.9)
            a2.plot(r["phi"], r["M_star_eq2"], MARKERS[k], ms=2.5, color=colors[name], alpha=0.6)
    a1.set_ylim(0, 0.6)
    a1.set_xlabel(r"kink angle $\phi$ [rad]")
    a1.set_ylabel(r"$Q^* = Q/(p\pi R_0^2)$")
    a1.set_title("end force (Fig. 4): Q read from the FMU, divided by p pi R0^2", fontsize=9)
    a2.set_xlabel(r"kink angle $\phi$ [rad]")
    a2.set_ylabel(r"$M^* = M/M_w$")
    a2.set_ylim(0, 4.2)
    a2.set_title("moment (Fig. 6): open markers the FMU's M_star, small dots Eq. (2) from the FMU's Q",
                 fontsize=9)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.axvline(1.0, color="0.6", lw=0.6, ls=":")
    a1.legend(fontsize=7.5, loc="upper right")
    a2.legend(fontsize=7.5, loc="upper left")
    fig.suptitle(f"End-loaded bending (Fig. 1b) through TubeKink.fmu: R0 = {RADIUS * 1e3:g} mm, L = {LENGTH} m, "
                 f"4 pressures (markers as in Fig. 4)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=None, help="an existing TubeKink.fmu (default: build one into --out)")
    ap.add_argument("--out", default="dist/zfold", help="output directory (default %(default)s)")
    ap.add_argument("--quick", action="store_true", help="fewer angles")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.fmu:
        fmu = Path(args.fmu)
    else:
        from tubefold.fmu_src.build import build_fmu

        fmu = build_fmu(out, "TubeKink", kind="python")
        print(f"built {fmu}")
    res = run(fmu, points=16 if args.quick else 40)
    n = sum(r["phi"].size for r in res["results"].values())
    print(f"bending experiment, Fig. 1b: {n} quasi-static co-simulation points through TubeKink.fmu "
          f"({len(PARTITIONS)} partitions x {len(PRESSURES)} pressures)")
    for (name, p), r in res["results"].items():
        print(f"  {name:9s} p = {p:7g} Pa: {r['phi'].size} angles in [{r['phi'][0]:.3f}, {r['phi'][-1]:.4f}] rad; "
              f"largest deviation from KinkLaw (exact): Q* {r['dev_Q']:.1e}, M* {r['dev_M']:.1e}")
    for name in PARTITIONS:
        r = res["results"][(name, 6900.0)]
        i = int(np.flatnonzero(r["phi"] == 0.5)[0])
        print(f"  {name}, phi = 0.5: Q* = {r['Q_star_measured'][i]:.12f}, M* = {r['M_star'][i]:.12f} "
              f"(docs/theory.md §4: 0.0530438007877366, 1.30514557989090); M* by Eq. (2) from Q: "
              f"{r['M_star_eq2'][i]:.6f}")
    if not args.no_plots:
        print(f"wrote {plot(res, out / 'bending_experiment.png')}")
    good = res["worst"] <= TOLERANCE
    print(f"FMU against the library: largest relative deviation {res['worst']:.1e} "
          f"(tolerance {TOLERANCE:g}): {'ok' if good else 'FAILED'}")
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
