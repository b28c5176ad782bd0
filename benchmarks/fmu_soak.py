"""Soak test of TubeKink.fmu: 10^6 co-simulation steps through fmpy, resident memory growth.

    .venv/bin/python benchmarks/fmu_soak.py [--fmu dist/TubeKink.fmu] [--steps 1000000]
                                            [--error-every 10000] [--logging]

Each step: fmi2SetReal(phi, p) + fmi2DoStep + fmi2GetReal(all eight outputs), phi
sweeping the domain with both signs and p from a slack tube to 2 x 6900 Pa.  Every
``--error-every`` steps a bad input comes instead, in turn: a NaN (fmi2Error from
fmi2SetReal; the master then calls fmi2Reset and initializes again) and a phi beyond
the domain (fmi2Discard from fmi2DoStep; the master restores an FMU state saved at the
start), so the error, logging, reset and FMU-state paths are soaked too.  RSS (VmRSS
from /proc/self/status) is sampled after a warm-up of 10^4 steps and then every 10 % of
the run; the growth reported is last sample - first sample.  Target: under 1 MB.  Exit
status 1 if the target is missed.
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_MB = 1.0


def rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


class MessageCount(list):
    """Counts the messages the loader would collect, without keeping them (the soak
    measures the FMU's memory, not the list's)."""

    count = 0

    def append(self, message) -> None:
        self.count += 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", type=Path, help="TubeKink.fmu (default: build one)")
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--error-every", type=int, default=10_000, help="0: no bad inputs")
    ap.add_argument("--logging", action="store_true", help="instantiate with loggingOn (messages counted)")
    args = ap.parse_args(argv)

    from fmpy.fmi1 import FMICallException

    sys.path.insert(0, str(ROOT))
    from tubefold.deploy.fmu import FMU

    with tempfile.TemporaryDirectory(prefix="fmu_soak_") as tmpd:
        fmu = args.fmu
        if fmu is None:
            from tubefold.fmu_src.python.build import build_fmu

            fmu = build_fmu(Path(tmpd) / "dist")
        loader = FMU(fmu, unzipdir=Path(tmpd) / "x")
        vr = loader.vr
        messages = MessageCount()
        s = loader.slave("soak", messages=messages if args.logging else None, logging=args.logging)
        loader.initialize(s)

        vin = [vr["phi"], vr["p"]]
        vout = [vr[n] for n in ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi", "V", "dV_dphi")]
        set_real, do_step, get_real = s.setReal, s.doStep, s.getReal
        start = s.getFMUstate()
        warmup, n = 10_000, args.steps
        every = args.error_every or (n + warmup + 1)
        samples = []
        errors = discards = 0
        h = 1e-3
        t0 = time.perf_counter()
        for k in range(warmup + n):
            if k == warmup or (k > warmup and (k - warmup) % max(n // 10, 1) == 0):
                samples.append((k - warmup, rss_kib()))
            phi, p = 1.5 * math.sin(0.001 * k), 6900.0 * (1.0 + math.sin(0.0007 * k))
            bad = k % every == every - 1
            if bad and (k // every) % 2 == 0:
                try:
                    set_real(vin, [math.nan, p])
                except FMICallException:  # fmi2Error: the instance is in the error state
                    errors += 1
                s.reset()
                loader.initialize(s)
                continue
            set_real(vin, [3.0 if bad else phi, p])
            try:
                do_step(k * h, h)
            except FMICallException:  # fmi2Discard: StepFailed, back to the saved state
                discards += 1
                s.setFMUstate(start)
                continue
            out = get_real(vout)
            if out[0] != out[0]:
                raise SystemExit(f"NaN output at step {k}")
        elapsed = time.perf_counter() - t0
        samples.append((n, rss_kib()))
        s.freeFMUstate(start)
        FMU.release(s)

    growth_mb = (samples[-1][1] - samples[0][1]) / 1024.0
    print(f"{n} steps (+{warmup} warm-up) in {elapsed:.1f} s, {elapsed / (n + warmup) * 1e6:.2f} us/step; "
          f"{errors} refused NaNs and {discards} discarded steps (one of them every "
          f"{args.error_every or 'never'} steps), "
          f"{messages.count if args.logging else 'n/a'} log messages")
    print("RSS [MiB] at step: " + ", ".join(f"{k}: {r / 1024:.2f}" for k, r in samples))
    print(f"RSS growth: {growth_mb:+.3f} MiB (target < {TARGET_MB} MB)")
    return 0 if growth_mb < TARGET_MB else 1


if __name__ == "__main__":
    sys.exit(main())
