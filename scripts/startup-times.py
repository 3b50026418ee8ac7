#!/usr/bin/env python3
"""The fixed cost of `stlc` processes: old against new binaries, alternating, one `perf stat`
batch per binary and command in every round; prints the median over the rounds of each batch's
mean elapsed time and task-clock (CPU), and the page faults.

usage: scripts/startup-times.py [--rounds N] [--runs N] BIN [BIN...]

Commands: `--version`, `check` of reach_avoid at D = 1, and the Boolean `plan` of it from
random starts 0 (issue 9's 12 ms reference row), all from the repository root. Needs `perf`.
Speed is compared only within one run: the machine's load changes between runs.
"""
import argparse, re, statistics, subprocess

COMMANDS = {
    "--version": ["--version"],
    "check D=1": ["check", "examples/reach_avoid.fbl", "--set", "D=1"],
    "plan D=1 boolean": ["plan", "examples/reach_avoid.fbl", "--set", "D=1", "--random-starts", "0",
                         "--mode", "boolean"],
}

ap = argparse.ArgumentParser()
ap.add_argument("--rounds", type=int, default=7)
ap.add_argument("--runs", type=int, default=50, help="processes per perf stat batch")
ap.add_argument("bins", nargs="+")
a = ap.parse_args()


def batch(binary, args):
    p = subprocess.run(["perf", "stat", "-x", ",", "-e", "task-clock,page-faults", "-r", str(a.runs),
                        binary, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    cpu = faults = None
    for line in p.stderr.splitlines():
        f = line.split(",")
        if len(f) > 2 and f[2].startswith("task-clock"):
            cpu = float(f[0])
        if len(f) > 2 and f[2].startswith("page-faults"):
            faults = float(f[0])
    # `-x` drops the elapsed line; time the batch with a second, plain run.
    q = subprocess.run(["perf", "stat", "-r", str(a.runs), binary, *args],
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    m = re.search(r"([0-9.]+) \+- [0-9.]+ seconds time elapsed", q.stderr)
    return cpu, float(m.group(1)) * 1e3 if m else float("nan"), faults


results = {(b, c): [] for b in a.bins for c in COMMANDS}
for r in range(a.rounds):
    for c, args in COMMANDS.items():
        for b in a.bins:
            results[(b, c)].append(batch(b, args))

print("| command | binary | elapsed ms (median) | task-clock ms (median) | page faults |")
print("|---|---|---|---|---|")
for c in COMMANDS:
    for b in a.bins:
        rows = results[(b, c)]
        print(f"| {c} | {b} | {statistics.median(x[1] for x in rows):.2f} "
              f"| {statistics.median(x[0] for x in rows):.2f} | {statistics.median(x[2] for x in rows):.0f} |")
