#!/usr/bin/env python3
"""Planner options files against each other on one `stlc plan` binary: SQP iterations and CPU.

usage: scripts/cli-plan-options-sweep.py BIN MODE SEEDS ROUNDS OPTIONS.json... [-- ra:D|mm:D ...]

For reach-avoid D = 1/2/4/8/16 and multi-mission D = 2/4/6/8 (or the configurations given after
`--`), seeds 0..SEEDS-1 x ROUNDS: every options file (`--planner-options`) on every seed, their
order rotating from seed to seed and round to round. Per configuration and options file: the
SQP iterations per seed (from the plan's JSON; they are the same in every round), their sum, how
many seeds certified, and the median and mean CPU time (user + system of the whole process,
from `os.wait4`). The first file is the reference of the CPU ratios. Run from the repository
root; on a shared machine compare CPU, not wall time.
"""
import json, os, statistics, subprocess, sys

args = sys.argv[1:]
cfg_args = []
if "--" in args:
    i = args.index("--")
    cfg_args = args[i + 1:]
    args = args[:i]
binary, mode, seeds, rounds, files = args[0], args[1], int(args[2]), int(args[3]), args[4:]
cfgs = [c.split(":") for c in cfg_args] or [
    ("ra", "1"), ("ra", "2"), ("ra", "4"), ("ra", "8"), ("ra", "16"),
    ("mm", "2"), ("mm", "4"), ("mm", "6"), ("mm", "8"),
]
names = {"ra": "reach_avoid", "mm": "multi_mission"}


def one(options, m, d, seed):
    p = subprocess.Popen(
        [binary, "plan", f"examples/{names[m]}.fbl", "--set", f"D={d}", "--random-starts", str(seed),
         "--mode", mode, "--planner-options", options, "-o", "-"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    out = p.stdout.read()
    _, _, usage = os.wait4(p.pid, 0)
    plan = json.loads(out)
    return plan["iterations"], plan["status"] == "certified", (usage.ru_utime + usage.ru_stime) * 1e3


print("| mission | D | options | iterations per seed | sum | certified | CPU median ms | CPU mean ms | CPU median / first |")
print("|---|---|---|---|---|---|---|---|---|")
for m, d in cfgs:
    its = {f: [None] * seeds for f in files}
    cert = {f: [None] * seeds for f in files}
    cpu = {f: [] for f in files}
    for r in range(rounds):
        for s in range(seeds):
            k = (r + s) % len(files)
            for f in files[k:] + files[:k]:
                n, c, t = one(f, m, d, s)
                its[f][s], cert[f][s] = n, c
                cpu[f].append(t)
    ref = statistics.median(cpu[files[0]])
    for f in files:
        med = statistics.median(cpu[f])
        print(f"| {m} | {d} | {os.path.basename(f)} | {'/'.join(map(str, its[f]))} | {sum(its[f])} | "
              f"{sum(cert[f])}/{seeds} | {med:.2f} | {statistics.mean(cpu[f]):.2f} | {med / ref:.2f} |", flush=True)
