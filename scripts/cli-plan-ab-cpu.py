#!/usr/bin/env python3
"""Old against new `stlc plan` binaries, alternating, with the CPU time of each process.

usage: scripts/cli-plan-ab-cpu.py OLD_BIN NEW_BIN ROUNDS MODE [ra:D|mm:D ...] [-- EXTRA_PLAN_ARGS...]

For reach-avoid D = 1/2/4/8/16 and multi-mission D = 2/4/6/8 (or the configurations given,
e.g. `ra:16 mm:8`): seeds 0..4 x ROUNDS, the two binaries alternating, medians of the wall
time and of the process's CPU time (user + system over all its threads, from `os.wait4`), their
ratios, and the exit codes seen. On a shared machine the CPU column is the one that compares.
Run from the repository root.
"""
import os, subprocess, sys, time, statistics
old, new, rounds, mode = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
rest = sys.argv[5:]
extra = []
if "--" in rest:
    i = rest.index("--"); extra = rest[i+1:]; rest = rest[:i]
cfgs = [c.split(":") for c in rest] or [("ra","1"),("ra","2"),("ra","4"),("ra","8"),("ra","16"),("mm","2"),("mm","4"),("mm","6"),("mm","8")]
names = {"ra": "reach_avoid", "mm": "multi_mission"}
def one(b, m, d, s):
    t0 = time.perf_counter()
    p = subprocess.Popen([b, "plan", f"examples/{names[m]}.fbl", "--set", f"D={d}", "--random-starts", str(s), "--mode", mode, *extra], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    return (time.perf_counter() - t0) * 1e3, (ru.ru_utime + ru.ru_stime) * 1e3, os.waitstatus_to_exitcode(status)
print("| mission | D | old wall | new wall | new/old | old CPU | new CPU | new/old | exit old/new |")
print("|---|---|---|---|---|---|---|---|---|")
for m, d in cfgs:
    w = {old: [], new: []}; c = {old: [], new: []}; codes = {old: set(), new: set()}
    for r in range(rounds):
        for s in range(5):
            for b in ([old, new] if (r + s) % 2 == 0 else [new, old]):
                wt, ct, code = one(b, m, d, s)
                w[b].append(wt); c[b].append(ct); codes[b].add(code)
    wo, wn, co, cn = (statistics.median(x) for x in (w[old], w[new], c[old], c[new]))
    print(f"| {m} | {d} | {wo:.2f} | {wn:.2f} | {wn/wo:.2f} | {co:.2f} | {cn:.2f} | {cn/co:.2f} | {sorted(codes[old])}/{sorted(codes[new])} |", flush=True)
