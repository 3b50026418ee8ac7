#!/usr/bin/env python3
"""Old against new `stlc plan` binaries, alternating, on issue 9's two paper missions.

usage: scripts/cli-plan-ab.py OLD_BIN NEW_BIN [ROUNDS] [EXTRA_PLAN_ARGS...]

For every (mission, D, mode) of scripts/cli-plan-times.py: seeds 0..4 x ROUNDS (default 3),
the two binaries alternating, whole-process wall-time medians, their ratio, and the mean exact
sampled rho(phi) of the first round. Run from the repository root.
"""
import re, statistics, subprocess, sys, time

old, new = sys.argv[1], sys.argv[2]
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
extra = sys.argv[4:]
cfgs = [(m, d, mode) for mode in ["boolean", "robust"] for m, ds in [("reach_avoid", [1,2,4,8,16]), ("multi_mission", [2,4,6,8])] for d in ds]
print("| mission | D | mode | old ms | new ms | new/old | old ρ | new ρ |")
print("|---|---|---|---|---|---|---|---|")
for m, d, mode in cfgs:
    t = {old: [], new: []}; rho = {old: [], new: []}; ok = {old: 0, new: 0}
    for r in range(rounds):
        for s in range(5):
            for b in ([old, new] if (r + s) % 2 == 0 else [new, old]):
                t0 = time.perf_counter()
                p = subprocess.run([b, "plan", f"examples/{m}.fbl", "--set", f"D={d}", "--random-starts", str(s), "--mode", mode, *extra], capture_output=True, text=True)
                t[b].append((time.perf_counter() - t0) * 1e3)
                ok[b] += p.returncode == 0
                if r == 0:
                    x = re.search(r"sampled ρ\(φ\) = (-?[0-9.]+)", p.stdout)
                    if x: rho[b].append(float(x.group(1)))
    mo, mn = statistics.median(t[old]), statistics.median(t[new])
    print(f"| {m} | {d} | {mode} | {mo:.1f} | {mn:.1f} | {mn/mo:.2f} | {statistics.mean(rho[old]):.3f} | {statistics.mean(rho[new]):.3f} |", flush=True)
