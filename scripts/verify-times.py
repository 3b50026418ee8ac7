#!/usr/bin/env python3
"""What the dense-time verification costs whole `stlc plan` processes (docs/benchmarks.md,
"Dense-time verification of a plan"): two stlc binaries (before and after a change), each run
with and without --no-verify on reach-avoid D = 1, 4, 16 and multi-mission D = 2, 8 from
--random-starts S, S = 0 … 4, alternated, REPS times; medians. Also checks that both binaries
print the same verification report.

    python3 scripts/verify-times.py OLD_STLC NEW_STLC [REPS]   (from the repository root)
"""
import statistics
import subprocess
import sys
import time

old, new = sys.argv[1], sys.argv[2]
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 3
cases = [("reach_avoid", 1), ("reach_avoid", 4), ("reach_avoid", 16), ("multi_mission", 2), ("multi_mission", 8)]
times, reports = {}, {}
for m, d in cases:
    for s in range(5):
        for r in range(reps):
            for name, exe in (("old", old), ("new", new)):
                for skip in (False, True):
                    cmd = [exe, "plan", f"examples/{m}.fbl", "--set", f"D={d}", "--random-starts", str(s)]
                    cmd += ["--no-verify"] if skip else []
                    t = time.perf_counter()
                    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
                    times.setdefault((m, d, name, skip), []).append((time.perf_counter() - t) * 1e3)
                    if r == 0 and not skip:
                        lines = p.stdout.decode().splitlines()
                        reports[(m, d, name, s)] = [line for line in lines if "verification" in line or "ρ^c" in line]
for m, d in cases:
    row = []
    for name in ("old", "new"):
        with_v = statistics.median(times[(m, d, name, False)])
        without = statistics.median(times[(m, d, name, True)])
        row.append(f"{name} {with_v:.1f} / {without:.1f} ms (verification {with_v - without:.1f})")
    same = all(reports[(m, d, "old", s)] == reports[(m, d, "new", s)] for s in range(5))
    print(f"{m} D={d}: " + "; ".join(row) + f"; reports identical: {same}")
