#!/usr/bin/env python3
"""Whole `stlc plan` processes (start to exit), as issue 9's CasADi + IPOPT reference was
timed: the median wall time over seeded random starts, how many were certified (exit 0), the
mean exact sampled ρ(φ), and the speed-up over the reference's figures.

usage: scripts/cli-plan-times.py [--stlc BIN] [--seeds N] [--mission reach_avoid|multi_mission]...
                                 [--mode boolean|robust]... [-- EXTRA_PLAN_ARGS...]

Defaults: target/release/stlc, 5 seeds (0..4), both missions, both modes. Extra arguments go
to every `stlc plan` call (e.g. `-- --no-verify`).
"""
import argparse, re, statistics, subprocess, time

# Issue 9's reference: whole runs of a CasADi + IPOPT implementation of the paper (ms; ρ*).
REFERENCE = {
    ("reach_avoid", "boolean"): {1: 12, 2: 19, 4: 45, 8: 132, 16: 440},
    ("reach_avoid", "robust"): {1: 67, 2: 537, 4: 931, 8: 464, 16: 3153},
    ("multi_mission", "boolean"): {2: 41, 4: 86, 6: 140, 8: 235},
    ("multi_mission", "robust"): {2: 1700, 4: 2900, 6: 3300, 8: 1900},
}
REFERENCE_RHO = {
    "reach_avoid": {1: 0.23, 2: 0.20, 4: 0.20, 8: 0.12, 16: 0.10},
    "multi_mission": {2: 0.47, 4: 0.39, 6: 0.27, 8: 0.20},
}

ap = argparse.ArgumentParser()
ap.add_argument("--stlc", default="target/release/stlc")
ap.add_argument("--seeds", type=int, default=5)
ap.add_argument("--mission", action="append")
ap.add_argument("--mode", action="append")
ap.add_argument("extra", nargs="*")
a = ap.parse_args()
missions = a.mission or ["reach_avoid", "multi_mission"]
modes = a.mode or ["boolean", "robust"]

print("| mission | D | mode | median wall ms | reference ms | speed-up | certified | mean ρ* (reference) |")
print("|---|---|---|---|---|---|---|---|")
for mission in missions:
    for mode in modes:
        for d, ref in REFERENCE[(mission, mode)].items():
            times, ok, rho = [], 0, []
            for s in range(a.seeds):
                t0 = time.perf_counter()
                p = subprocess.run([a.stlc, "plan", f"examples/{mission}.fbl", "--set", f"D={d}",
                                    "--random-starts", str(s), "--mode", mode, *a.extra],
                                   capture_output=True, text=True)
                times.append((time.perf_counter() - t0) * 1e3)
                ok += p.returncode == 0
                m = re.search(r"sampled ρ\(φ\) = (-?[0-9.]+)", p.stdout)
                if m:
                    rho.append(float(m.group(1)))
            med = statistics.median(times)
            r = f"{statistics.mean(rho):.3f}" if rho else "—"
            rr = f" ({REFERENCE_RHO[mission][d]:.2f})" if mode == "robust" else ""
            print(f"| {mission} | {d} | {mode} | {med:.1f} | {ref} | {ref / med:.1f}× | {ok}/{a.seeds} | {r}{rr} |", flush=True)
