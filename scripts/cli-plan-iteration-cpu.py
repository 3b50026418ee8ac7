#!/usr/bin/env python3
"""CPU time per SQP iteration of `stlc plan`, old against new binaries, alternating.

usage: scripts/cli-plan-iteration-cpu.py OLD_BIN NEW_BIN ROUNDS N MODE [ra:D|mm:D ...]

For each configuration (default multi-mission D = 2/4/6/8, reach-avoid D = 4/8/16) and seed
S = 0..4: `stlc plan examples/FILE --set D=… --random-starts S --mode MODE --no-verify
--retries 0 --max-iterations M` for M = 1 and M = N, ROUNDS times, the two binaries
alternating. The CPU time of a process is user + system over all its threads (`os.wait4`).
Per seed, the cost of an iteration is (CPU(M = N) − CPU(M = 1)) / (iterations(M = N) − 1),
medians over the rounds: the set-up (parsing, the route initialiser, the first QP's blocks)
cancels out. The table shows the medians over the seeds, and the whole-process figure of the
M = N run divided by its iterations (set-up included). Run from the repository root.
"""
import os, re, statistics, subprocess, sys

old, new, rounds, cap, mode = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
cfgs = [c.split(":") for c in sys.argv[6:]] or [("mm", "2"), ("mm", "4"), ("mm", "6"), ("mm", "8"), ("ra", "4"), ("ra", "8"), ("ra", "16")]
names = {"ra": "reach_avoid", "mm": "multi_mission"}


def one(b, m, d, s, n):
    p = subprocess.Popen(
        [b, "plan", f"examples/{names[m]}.fbl", "--set", f"D={d}", "--random-starts", str(s), "--mode", mode,
         "--no-verify", "--retries", "0", "--max-iterations", str(n), "-o", "-"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = p.stderr.read().decode()
    _, _, ru = os.wait4(p.pid, 0)
    it = re.search(r"(\d+) SQP iterations", err)
    return (ru.ru_utime + ru.ru_stime) * 1e3, int(it.group(1)) if it else 0


print(f"| mission | D | old CPU ms/it | new CPU ms/it | new/old | old whole ms/it | new whole ms/it | iterations (M = {cap}) |")
print("|---|---|---|---|---|---|---|---|")
for m, d in cfgs:
    per = {old: [], new: []}
    whole = {old: [], new: []}
    its = []
    for s in range(5):
        c1 = {old: [], new: []}
        cn = {old: [], new: []}
        k = {}
        for r in range(rounds):
            for b in ([old, new] if (r + s) % 2 == 0 else [new, old]):
                c1[b].append(one(b, m, d, s, 1)[0])
                c, i = one(b, m, d, s, cap)
                cn[b].append(c)
                k[b] = i
        if k[old] != k[new]:
            print(f"warning: {m} D={d} seed {s}: {k[old]} against {k[new]} iterations", file=sys.stderr)
        its.append(k[new])
        for b in (old, new):
            if k[b] > 1:
                per[b].append((statistics.median(cn[b]) - statistics.median(c1[b])) / (k[b] - 1))
                whole[b].append(statistics.median(cn[b]) / k[b])
    po, pn = statistics.median(per[old]), statistics.median(per[new])
    wo, wn = statistics.median(whole[old]), statistics.median(whole[new])
    print(f"| {names[m]} | {d} | {po:.3f} | {pn:.3f} | {pn/po:.2f} | {wo:.3f} | {wn:.3f} | {'/'.join(map(str, its))} |", flush=True)
