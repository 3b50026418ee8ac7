#!/usr/bin/env python3
"""Horizon scaling of whole `stlc plan` processes on examples/long_patrol.fbl (two scouts,
1 s waypoints, 100 ms samples, T = 25 … 400 s), two binaries alternating in one run: median
wall and user CPU seconds, peak RSS (from /usr/bin/time), SQP iterations and certified runs.

usage: scripts/long-horizon-times.py OLD_STLC NEW_STLC [REPEATS] [MODE]   (defaults: 3, robust)
"""
import re, statistics, subprocess, sys

old, new = sys.argv[1], sys.argv[2]
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
mode = sys.argv[4] if len(sys.argv) > 4 else "robust"
print(f"mode {mode}, {repeats} runs each, medians")
print("| T (s) | binary | wall s | user s | peak RSS MB | SQP iterations | certified |")
print("|---|---|---|---|---|---|---|")
for horizon in (25, 50, 100, 200, 400):
    runs = {old: [], new: []}
    for _ in range(repeats):
        for b in (old, new):
            p = subprocess.run(["/usr/bin/time", "-f", "TIME %e %U %M", b, "plan", "examples/long_patrol.fbl",
                                "--set", f"T={horizon}s", "--random-starts", "1", "--mode", mode],
                               capture_output=True, text=True)
            wall, user, rss = map(float, re.search(r"TIME ([0-9.]+) ([0-9.]+) ([0-9]+)", p.stderr).groups())
            it = re.search(r"; ([0-9]+) SQP iterations", p.stdout)
            runs[b].append((wall, user, rss / 1024, int(it.group(1)) if it else -1, p.returncode == 0))
    for b, label in ((old, "old"), (new, "new")):
        r = runs[b]
        med = lambda i: statistics.median(x[i] for x in r)
        print(f"| {horizon} | {label} | {med(0):.2f} | {med(1):.2f} | {max(x[2] for x in r):.1f} | "
              f"{'/'.join(str(x[3]) for x in r)} | {sum(x[4] for x in r)}/{len(r)} |", flush=True)
