#!/usr/bin/env python3
"""An upper bound on a drone's robustness for two consecutive visits, one axis at a time,
under the planner's free-velocity rows (docs/trajectories.md §1, §5): how much of issue 9's
multi-mission rho* a start allows, whatever the search does.

usage: scripts/visit-pair-bound.py X Y Z [--strict]

X Y Z is a scout's start (at rest; `stlc plan ... -o plan.json` records it under `starts`).
The bound is for the multi-mission's first two surveillance visits: zone 1 (centre (0, 0, 4),
half-size 0.5) in [0, 5] s, then zone 2 (centre (4, -4, 2)) in (5, 10) s, in the world
[-5, 5]² × [0, 5], v̄ = 1 m/s and ā = 2 m/s² per axis, waypoints every 1 s, samples every
50 ms. Per axis it maximises r such that the sampled position is at least r inside both
boxes' slabs at some sample t1 of the first window and t2 of the second (a linear programme
for each pair (t1, t2), pruned by the single-visit bounds), over positions and velocities
that satisfy the rows (V), (A) and (E) and the world box. Dropping the other axes, conjuncts
and drones only relaxes the problem, so the mission's sampled rho(phi) cannot exceed the
smallest of the three axis bounds. With --strict it uses the windows of phi_s
(docs/semantics.md §8, S2: [0.05, 4.95] and [5.05, 9.95]) and subtracts the predicate margin
c = v̄·h/2 = 0.025 m: a bound on the strict rho(phi_s) the search maximises.
Needs numpy and scipy (not dependencies of the project; `pip install scipy`).
"""
import sys
import numpy as np
from scipy.optimize import linprog

N, TF, H = 20, 1.0, 0.05
VMAX, AMAX = 1.0, 2.0
DEV = AMAX * TF**2 / (5 / np.sqrt(3))  # row (A): |p_k - p_{k-1} - Tf v_{k-1}| <= ā/K₄(t')
ZONE1, ZONE2, HALF = (0.0, 0.0, 4.0), (4.0, -4.0, 2.0), 0.5
WORLD = [(-5.0, 5.0), (-5.0, 5.0), (0.0, 5.0)]


def shape(s):
    return 2.5 * s**3 - 1.875 * s**4 + 0.375 * s**5


def position_row(t, p0):
    """Coefficients over [p_1..p_N, v_1..v_N, r] and the constant of the position at t."""
    k = min(int(np.floor(t / TF + 1e-9)) + 1, N)
    s = t / TF - (k - 1)
    c, const = np.zeros(2 * N + 1), 0.0
    w_prev_p, w_prev_v, w_p = 1 - shape(s), TF * (s - shape(s)), shape(s)
    if k - 1 == 0:
        const += w_prev_p * p0  # v_0 = 0
    else:
        c[k - 2] += w_prev_p
        c[N + k - 2] += w_prev_v
    c[k - 1] += w_p
    return c, const


def rows(p0):
    a_eq, b_eq, a_ub, b_ub = [], [], [], []
    for k in range(1, N + 1):
        e = np.zeros(2 * N + 1)  # (E): v_k - (1.875/Tf)(p_k - p_{k-1}) + 0.875 v_{k-1} = 0
        e[N + k - 1], e[k - 1] = 1.0, -1.875 / TF
        const = 0.0
        if k > 1:
            e[k - 2] += 1.875 / TF
            e[N + k - 2] += 0.875
        else:
            const = 1.875 / TF * p0
        a_eq.append(e), b_eq.append(-const)
        a = np.zeros(2 * N + 1)  # (A)
        a[k - 1] = 1.0
        const = 0.0
        if k > 1:
            a[k - 2], a[N + k - 2] = -1.0, -TF
        else:
            const = -p0
        a_ub += [a, -a]
        b_ub += [DEV - const, DEV + const]
    return a_eq, b_eq, a_ub, b_ub


def bound(p0, axis, windows):
    a_eq, b_eq, a_ub, b_ub = rows(p0)
    lo, hi = WORLD[axis]
    # (V) on the end velocities, the world box on the waypoints; r free.
    bounds = [(lo, hi)] * N + [(-VMAX, VMAX)] * N + [(None, None)]
    goal = np.zeros(2 * N + 1)
    goal[-1] = -1.0

    def solve(visits):
        a, b = list(a_ub), list(b_ub)
        for t, centre in visits:
            c, const = position_row(t, p0)
            low = -c.copy()
            low[-1] = 1.0  # x >= centre - half + r
            high = c.copy()
            high[-1] = 1.0  # x <= centre + half - r
            a += [low, high]
            b += [const - (centre - HALF), (centre + HALF) - const]
        res = linprog(goal, A_ub=np.array(a), b_ub=np.array(b), A_eq=np.array(a_eq), b_eq=np.array(b_eq),
                      bounds=bounds, method="highs")
        return -res.fun if res.status == 0 else -np.inf

    (w1, c1), (w2, c2) = windows
    single1 = sorted(((solve([(t, c1[axis])]), t) for t in w1), reverse=True)
    single2 = sorted(((solve([(t, c2[axis])]), t) for t in w2), reverse=True)
    best, at = -np.inf, None
    for u1, t1 in single1:
        if u1 <= best:
            break
        for u2, t2 in single2:
            if min(u1, u2) <= best:
                break
            r = solve([(t1, c1[axis]), (t2, c2[axis])])
            if r > best:
                best, at = r, (t1, t2)
    return best, at


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    strict = "--strict" in sys.argv
    if len(args) != 3:
        sys.exit(__doc__)
    start = [float(a) for a in args]
    samples = np.round(np.arange(0, N * TF + H / 2, H), 10)
    if strict:
        w1 = [t for t in samples if 0.05 - 1e-9 <= t <= 4.95 + 1e-9]
        w2 = [t for t in samples if 5.05 - 1e-9 <= t <= 9.95 + 1e-9]
        margin = VMAX * H / 2
    else:
        w1 = [t for t in samples if t <= 5.0 + 1e-9]
        w2 = [t for t in samples if 5.0 + 1e-9 < t < 10.0 - 1e-9]
        margin = 0.0
    worst = np.inf
    for axis in range(3):
        r, at = bound(start[axis], axis, [(w1, ZONE1), (w2, ZONE2)])
        print(f"axis {'xyz'[axis]}: r <= {r - margin:.4f} (visits at t = {at})")
        worst = min(worst, r - margin)
    print(f"bound on {'rho(phi_s)' if strict else 'sampled rho(phi)'}: {worst:.4f}")


if __name__ == "__main__":
    main()
