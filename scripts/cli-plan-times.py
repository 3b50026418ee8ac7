#!/usr/bin/env python3
"""Whole `stlc plan` runs (process start to exit) on reach-avoid, as the issue's reference
table measures CasADi + IPOPT: median wall time over seeded random starts, success counts
(exit 0 = certified) and mean sampled robustness in Robust mode.

usage: scripts/cli-plan-times.py [STLC_BINARY] [SEEDS]   (defaults: target/release/stlc, 20)
"""
import re, statistics, subprocess, sys, time

stlc = sys.argv[1] if len(sys.argv) > 1 else "target/release/stlc"
seeds = int(sys.argv[2]) if len(sys.argv) > 2 else 20
print(f"| D | mode | median wall ms | certified | mean sampled ρ(φ) |")
print("|---|---|---|---|---|")
for d in (1, 4, 8, 16):
    for mode in ("boolean", "robust"):
        times, ok, rho = [], 0, []
        for s in range(seeds):
            t0 = time.perf_counter()
            p = subprocess.run([stlc, "plan", "examples/reach_avoid.fbl", "--set", f"D={d}",
                                "--random-starts", str(s), "--mode", mode], capture_output=True, text=True)
            times.append((time.perf_counter() - t0) * 1e3)
            ok += p.returncode == 0
            m = re.search(r"sampled ρ\(φ\) = (-?[0-9.]+)", p.stdout)
            if m:
                rho.append(float(m.group(1)))
        print(f"| {d} | {mode} | {statistics.median(times):.1f} | {ok}/{seeds} | {statistics.mean(rho):.3f} |", flush=True)
