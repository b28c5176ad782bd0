"""Per-step cost of TubeKink.fmu through fmpy, side by side with a trivial pythonfmu slave.

    .venv/bin/python benchmarks/fmu_step_cost.py [--fmu dist/TubeKink.fmu] [--steps 3000] [--rounds 101]

A step is fmi2SetReal (phi, or phi and p) + fmi2DoStep + fmi2GetReal (outputs), called
through fmpy.fmi2.FMU2Slave in this process.  The reference is a trivial slave built
here with plain pythonfmu (its own wrapper, no guard.c) with the same variables (names,
types, causalities, value references) whose doStep sets each output to a constant
times phi (times p for M, Q, dM_dphi).  Both FMUs are loaded at once and measured back
to back in each round (in alternating order); the table gives the median costs and the
median (and quartiles) of the rounds' ratios.  Three scenes: reading M only; reading all
eight outputs; a gas-coupled master (phi and p set, M, V and dV_dphi read).  phi (and
p) sweep their ranges, so no two consecutive steps see the same inputs (no cache hits).

Also: instantiation time, from fmpy's FMU2Slave (the library bound) through
fmi2ExitInitializationMode (the table is loaded there), first instance in the process
and the median of later ones.

Targets: per-step cost <= 1.3 x the trivial slave; instantiation < 50 ms.
Without --fmu the FMU is built first (tubefold build-fmu into a temporary directory).
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import FMU, OUTPUTS, arguments, cs_steps, sweep  # noqa: E402

TRIVIAL_SLAVE = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real


    class TubeKinkTrivial(Fmi2Slave):
        """Same variables as TubeKink; the law is a constant times phi (times p)."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.phi, self.p = 0.0, 6900.0
            self.M = self.Q = self.delta = self.M_star = self.Q_star = self.dM_dphi = self.V = self.dV_dphi = 0.0
            self.R0, self.L, self.partition, self.phi_reg = 0.03, 1.38, 0, 1e-3
            c, v = Fmi2Causality, Fmi2Variability
            self.register_variable(Real("phi", causality=c.input, variability=v.continuous, start=0.0))
            for name in ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi"):
                self.register_variable(Real(name, causality=c.output, variability=v.continuous,
                                            initial=Fmi2Initial.exact, start=0.0))
            self.register_variable(Real("p", causality=c.input, variability=v.continuous, start=6900.0))
            for name in ("R0", "L"):
                self.register_variable(Real(name, causality=c.parameter, variability=v.fixed))
            self.register_variable(Integer("partition", causality=c.parameter, variability=v.fixed))
            self.register_variable(Real("phi_reg", causality=c.parameter, variability=v.fixed))
            for name in ("V", "dV_dphi"):
                self.register_variable(Real(name, causality=c.output, variability=v.continuous,
                                            initial=Fmi2Initial.exact, start=0.0))

        def do_step(self, current_time, step_size):
            phi, p = self.phi, self.p
            self.M = 4e-5 * p * phi
            self.Q = 1e-4 * p * phi
            self.delta = 0.1 * phi
            self.M_star = 2.0 * phi
            self.Q_star = 0.5 * phi
            self.dM_dphi = -1e-5 * p * phi
            self.V = 0.0039 - 1e-4 * phi
            self.dV_dphi = -1e-4 * phi
            return True
''')


def build_trivial(dest: Path) -> Path:
    src = dest / "src"
    src.mkdir(parents=True)
    script = src / "tubekink_trivial_slave.py"
    script.write_text(TRIVIAL_SLAVE)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(dest),
                    "--no-external-tool"], check=True, capture_output=True, cwd=dest)
    return dest / "TubeKinkTrivial.fmu"


def new_slave(fmu: FMU, name: str):
    """A slave past initialization, and the seconds from its FMU2Slave (library bound)
    through fmi2ExitInitializationMode."""
    t0 = time.perf_counter()
    s = fmu.slave(name)
    fmu.initialize(s)
    return s, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = arguments(__doc__, steps=3000, rounds=101)
    ap.add_argument("--fmu", type=Path, help="TubeKink.fmu to measure (default: build one)")
    ap.add_argument("--instances", type=int, default=20, help="instantiations timed after the first")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="fmu_bench_") as tmpd:
        tmp = Path(tmpd)
        fmu = args.fmu
        if fmu is None:
            from tubefold.fmu_src.python.build import build_fmu

            t0 = time.perf_counter()
            fmu = build_fmu(tmp / "dist")
            print(f"built {fmu.name} in {time.perf_counter() - t0:.1f} s")
        trivial = build_trivial(tmp / "trivial")
        kinds = {"trivial pythonfmu slave": FMU(trivial, unzipdir=tmp / "TubeKinkTrivial"),
                 "TubeKink": FMU(fmu, unzipdir=tmp / "TubeKink")}

        inst_first, inst_later, slaves = {}, {}, {}
        for label, ld in kinds.items():
            s, inst_first[label] = new_slave(ld, label + "0")
            times = []
            for i in range(args.instances):
                s2, dt = new_slave(ld, f"{label}{i + 1}")
                times.append(dt)
                FMU.release(s2)
            inst_later[label] = statistics.median(times)
            slaves[label] = s

        n = args.steps
        phis = sweep(n)
        ps = [6900.0 * (1.5 + 0.5 * phi) for phi in phis]  # a pressure that changes every step too
        scenes = {"M only": (("M",), False), "all eight outputs": (OUTPUTS, False),
                  "phi, p in; M, V, dV_dphi out": (("M", "V", "dV_dphi"), True)}
        cost = {(label, scene): [] for label in kinds for scene in scenes}
        ratio = {scene: [] for scene in scenes}
        labels = list(kinds)
        for r in range(args.rounds):
            for scene, (names, with_p) in scenes.items():
                # the two FMUs back to back, in alternating order: a load that changes
                # slowly hits both alike, and the ratio of each pair cancels it
                for label in (labels if r % 2 == 0 else labels[::-1]):
                    ld = kinds[label]
                    vr_out = [ld.vr[x] for x in names]
                    vr_in, rows = ([ld.vr["phi"], ld.vr["p"]], list(zip(phis, ps))) if with_p else (ld.vr["phi"], phis)
                    cost[(label, scene)].append(cs_steps(slaves[label], vr_in, vr_out, rows))
                ratio[scene].append(cost[("TubeKink", scene)][-1] / cost[(labels[0], scene)][-1])

        print(f"\nper-step cost through fmpy (setReal + doStep + getReal), {args.rounds} rounds x {n} steps, "
              f"Python {sys.version.split()[0]}; costs: medians; ratio: median of the rounds' ratios "
              f"[quartiles]")
        print(f"{'scene':30s} {'trivial [us]':>13s} {'TubeKink [us]':>14s} {'ratio':>7s} {'quartiles':>15s}")
        for scene in scenes:
            a = statistics.median(cost[(labels[0], scene)]) * 1e6
            b = statistics.median(cost[("TubeKink", scene)]) * 1e6
            q1, q2, q3 = statistics.quantiles(ratio[scene], n=4)
            print(f"{scene:30s} {a:13.2f} {b:14.2f} {q2:7.3f}   [{q1:.3f}, {q3:.3f}]")
        print("\ninstantiation (FMU2Slave, library bound, .. fmi2ExitInitializationMode)")
        print(f"{'FMU':26s} {'first [ms]':>11s} {'later, median [ms]':>19s}")
        for label in kinds:
            print(f"{label:26s} {inst_first[label] * 1e3:11.2f} {inst_later[label] * 1e3:19.2f}")
        for s in slaves.values():
            FMU.release(s)
    return 0


if __name__ == "__main__":
    sys.exit(main())
