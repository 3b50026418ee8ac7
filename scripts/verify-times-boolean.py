#!/usr/bin/env python3
"""What the dense-time verification costs whole Boolean `stlc plan` processes (docs/benchmarks.md,
"Dense-time verification of a plan"): two stlc binaries (before and after a change), each run
with and without --no-verify on multi-mission D = 2, 4, 6, 8 and reach-avoid D = 1, 2, 4, 8, 16
(`--mode boolean --random-starts S`, S = 0 … SEEDS − 1), alternated, REPS times. Prints one
Markdown row per mission: medians of wall time and of the process's CPU time (user + system,
all threads), and the verification's share (with minus without --no-verify).

    python3 scripts/verify-times-boolean.py OLD_STLC NEW_STLC [REPS] [SEEDS]   (from the repository root)
"""
import resource
import statistics
import subprocess
import sys
import time

old, new = sys.argv[1], sys.argv[2]
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 5
seeds = int(sys.argv[4]) if len(sys.argv) > 4 else 3
cases = [("multi_mission", d) for d in (2, 4, 6, 8)] + [("reach_avoid", d) for d in (1, 2, 4, 8, 16)]
print("| mission | old wall: plan / --no-verify | verification | new wall | verification "
      "| old CPU | verification | new CPU | verification |")
print("|---|---|---|---|---|---|---|---|---|")
for m, d in cases:
    runs = {}
    for _ in range(reps):
        for s in range(seeds):
            for name, exe in (("old", old), ("new", new)):
                for skip in (False, True):
                    cmd = [exe, "plan", f"examples/{m}.fbl", "--set", f"D={d}", "--random-starts", str(s)]
                    cmd += ["--mode", "boolean"] + (["--no-verify"] if skip else [])
                    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                    t = time.perf_counter()
                    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                    wall = (time.perf_counter() - t) * 1e3
                    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                    cpu = (r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime) * 1e3
                    runs.setdefault((name, skip), []).append((wall, cpu))
    cells = []
    for i in (0, 1):
        for name in ("old", "new"):
            with_v = statistics.median(x[i] for x in runs[(name, False)])
            without = statistics.median(x[i] for x in runs[(name, True)])
            cells += [f"{with_v:.1f} / {without:.1f} ms", f"{with_v - without:.1f} ms"]
    print(f"| {m.replace('_', '-')}, D = {d} | " + " | ".join(cells) + " |", flush=True)
