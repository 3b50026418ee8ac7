//! Random missions and feasible splines shared by the property tests (strictification and
//! dense-time verification), and an evaluator of the un-normalised formula on a fine grid.
//! Leaves draw boxes, planar boxes, vertical cylinders and convex prisms (with and without a z
//! range), balls, separations, point distances and axis and velocity comparisons.

use super::*;
use stlc::check::formula::*;
use stlc_runtime::trajectory::{InitialState, Piece, State, Trajectory};

pub fn interval(rng: &mut Rng, h: f64) -> Interval {
    let aligned = rng.chance(0.5);
    let (lo, len) = if aligned {
        let lo = if rng.chance(0.4) { 0.0 } else { rng.below(10) as f64 * h };
        (lo, (2 + rng.below(14)) as f64 * h)
    } else {
        let lo = if rng.chance(0.3) { 0.0 } else { rng.range(0.0, 10.0 * h) };
        (lo, rng.range(1.5 * h, 16.0 * h))
    };
    iv(lo, lo + len, rng.chance(0.5), rng.chance(0.5))
}

/// A point on drone `d`'s trajectory at a random fine time (often between samples).
pub fn point_on(rng: &mut Rng, fine: &[Vec<State>], d: usize) -> [f64; 3] {
    let s = &fine[d][rng.below(fine[d].len())];
    s.pos
}

pub fn leaf(rng: &mut Rng, fine: &[Vec<State>]) -> Formula {
    let drones = fine.len();
    let d = rng.below(drones);
    match rng.below(15) {
        10 | 11 => {
            // A box unbounded in z around a trajectory point: only its four x and y faces.
            let c = point_on(rng, fine, d);
            let (lo, hi) = (
                [c[0] - rng.range(0.02, 0.6), c[1] - rng.range(0.02, 0.6)],
                [c[0] + rng.range(0.02, 0.6), c[1] + rng.range(0.02, 0.6)],
            );
            let f = in_shape(d, Shape::PlanarBox { lo, hi });
            if rng.chance(0.4) { not(f) } else { f }
        }
        12 | 13 => {
            // A vertical cylinder near a trajectory point, with or without a z range.
            let c = point_on(rng, fine, d);
            let center = [c[0] + rng.range(-0.3, 0.3), c[1] + rng.range(-0.3, 0.3)];
            let z = rng
                .chance(0.5)
                .then(|| [c[2] - rng.range(0.02, 0.5), c[2] + rng.range(0.02, 0.5)]);
            let f = in_shape(
                d,
                Shape::Cylinder {
                    center,
                    radius: rng.range(0.05, 0.8),
                    z,
                },
            );
            if rng.chance(0.4) { not(f) } else { f }
        }
        14 => {
            // A convex prism: a regular polygon around a trajectory point, stretched and
            // rotated (an affine image of a convex polygon is convex), counter-clockwise.
            let c = point_on(rng, fine, d);
            let n = 3 + rng.below(4);
            let (sx, sy, rot, r) = (
                rng.range(0.5, 1.5),
                rng.range(0.5, 1.5),
                rng.range(0.0, 6.3),
                rng.range(0.1, 0.7),
            );
            let (off_x, off_y) = (rng.range(-0.2, 0.2), rng.range(-0.2, 0.2));
            let points = (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    let (x, y) = (r * sx * a.cos(), r * sy * a.sin());
                    [
                        c[0] + off_x + x * rot.cos() - y * rot.sin(),
                        c[1] + off_y + x * rot.sin() + y * rot.cos(),
                    ]
                })
                .collect();
            let z = rng
                .chance(0.5)
                .then(|| [c[2] - rng.range(0.02, 0.5), c[2] + rng.range(0.02, 0.5)]);
            let f = in_shape(d, Shape::Prism { points, z });
            if rng.chance(0.4) { not(f) } else { f }
        }
        0..=2 => {
            // A box around a trajectory point; sometimes a face exactly through it.
            let c = point_on(rng, fine, d);
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for a in 0..3 {
                let (l, u) = (rng.range(0.02, 0.6), rng.range(0.02, 0.6));
                lo[a] = c[a] - l;
                hi[a] = c[a] + u;
            }
            if rng.chance(0.3) {
                let a = rng.below(3);
                if rng.chance(0.5) {
                    lo[a] = c[a];
                } else {
                    hi[a] = c[a];
                }
            }
            let f = in_box(d, "r", lo, hi);
            if rng.chance(0.4) { not(f) } else { f }
        }
        3 | 4 => {
            let c = point_on(rng, fine, d);
            let f = in_ball(d, c, rng.range(0.05, 0.8));
            if rng.chance(0.4) { not(f) } else { f }
        }
        5 | 6 if drones > 1 => {
            let e = (d + 1 + rng.below(drones - 1)) % drones;
            let f = separation(d, e, rng.range(0.02, 0.8));
            if rng.chance(0.2) { not(f) } else { f }
        }
        7 => {
            let c = point_on(rng, fine, d);
            let op = if rng.chance(0.5) {
                DistOp::AtLeast
            } else {
                DistOp::AtMost
            };
            pred(Predicate::Dist {
                drone: d,
                target: DistTarget::Point(c),
                op,
                bound: rng.range(0.05, 0.6),
            })
        }
        8 => {
            // A velocity comparison: c·v_a ≥ b, the rate bound is the acceleration bound.
            let a = rng.below(3) as u8;
            let v = fine[d][rng.below(fine[d].len())].vel[a as usize];
            let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
            pred(Predicate::Affine(Affine {
                terms: vec![(
                    Signal {
                        drone: d,
                        kind: SignalKind::Vel(a),
                    },
                    sign,
                )],
                constant: -sign * v + rng.range(-0.1, 0.1),
                dim: Dim::Speed,
            }))
        }
        _ => {
            let a = rng.below(3) as u8;
            let c = point_on(rng, fine, d)[a as usize];
            let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
            axis_ge(d, a, sign, -sign * c + rng.range(-0.05, 0.05))
        }
    }
}

pub fn formula(rng: &mut Rng, fine: &[Vec<State>], h: f64, depth: usize) -> Formula {
    if depth == 0 || rng.chance(0.2) {
        return leaf(rng, fine);
    }
    let sub = |rng: &mut Rng| formula(rng, fine, h, depth - 1);
    match rng.below(8) {
        0 => {
            let n = 2 + rng.below(2);
            and((0..n).map(|_| sub(rng)).collect())
        }
        1 => {
            let n = 2 + rng.below(2);
            or((0..n).map(|_| sub(rng)).collect())
        }
        2 => not(sub(rng)),
        3 => {
            let a = sub(rng);
            implies(a, sub(rng))
        }
        4 => always(interval(rng, h), sub(rng)),
        5 => eventually(interval(rng, h), sub(rng)),
        _ => {
            let i = interval(rng, h);
            let a = sub(rng);
            until(i, a, sub(rng))
        }
    }
}

/// Per drone: (vmax, amax) per axis.
pub type Bounds = Vec<([f64; 3], [f64; 3])>;

/// Random feasible splines; returns the fine-grid states, per-drone (vmax, amax) that the
/// splines respect on the whole continuous trajectory, and the splines themselves.
pub fn trajectories(
    rng: &mut Rng,
    drones: usize,
    segments: usize,
    tf: f64,
    fine_dt: f64,
) -> (Vec<Vec<State>>, Bounds, Vec<Trajectory>) {
    let total = segments as f64 * tf;
    let steps = (total / fine_dt).round() as usize;
    let mut fine = Vec::new();
    let mut bounds = Vec::new();
    let mut splines = Vec::new();
    for _ in 0..drones {
        let motion = if rng.chance(0.5) {
            Motion::StopAndGo
        } else {
            Motion::FreeVelocity
        };
        let mut start = InitialState {
            pos: [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.2, 1.5)],
            vel: if motion == Motion::FreeVelocity && rng.chance(0.7) {
                [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-0.5, 0.5)]
            } else {
                [0.0; 3]
            },
        };
        let mut pieces = Vec::new();
        for _ in 0..segments {
            // Overshoot case: the next waypoint equals the current one while moving.
            let end = if rng.chance(0.25) {
                start.pos
            } else {
                let mut e = start.pos;
                for x in &mut e {
                    *x += rng.range(-0.8, 0.8) * tf;
                }
                e
            };
            let p = Piece::segment(motion, &start, end, tf);
            start = p.end_state();
            pieces.push(p);
        }
        let traj = Trajectory::new(pieces).expect("valid pieces");
        let states: Vec<State> = (0..=steps)
            .map(|i| traj.eval(i as f64 * fine_dt).expect("in range"))
            .collect();
        let mut vmax = [0.0f64; 3];
        let mut amax = [0.0f64; 3];
        let mut jmax = [0.0f64; 3];
        for s in &states {
            for a in 0..3 {
                amax[a] = amax[a].max(s.acc[a].abs());
                jmax[a] = jmax[a].max(s.jerk[a].abs());
                vmax[a] = vmax[a].max(s.vel[a].abs());
            }
        }
        // Between grid points |v| can exceed its grid max by at most sup|a|·dt/2, and sup|a| by
        // sup|jerk|·dt/2; the 1% and 1e-6 cover the (tiny) remaining higher-order terms.
        let v: [f64; 3] = std::array::from_fn(|a| 1.01 * (vmax[a] + (amax[a] + jmax[a] * fine_dt) * fine_dt) + 1e-6);
        let acc: [f64; 3] = std::array::from_fn(|a| 1.01 * (amax[a] + 2.0 * jmax[a] * fine_dt) + 1e-6);
        fine.push(states);
        bounds.push((v, acc));
        splines.push(traj);
    }
    (fine, bounds, splines)
}

/// Sliding min (or max) over offsets lo..=hi of `v`, truncated at the end of the grid (those
/// truncated values are never read by the root: the plan covers the horizon).
pub fn sliding(v: &[f64], lo: usize, hi: usize, min: bool) -> Vec<f64> {
    let n = v.len();
    let no_better = |x: f64, y: f64| if min { x >= y } else { x <= y };
    let mut out = vec![if min { f64::INFINITY } else { f64::NEG_INFINITY }; n];
    // Indices in the window, largest at the front; values get better towards the front.
    let mut dq: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    for t in (0..n).rev() {
        let a = t + lo;
        if a < n {
            while dq.back().is_some_and(|&j| no_better(v[j], v[a])) {
                dq.pop_back();
            }
            dq.push_back(a);
        }
        while dq.front().is_some_and(|&j| j > t + hi) {
            dq.pop_front();
        }
        if let Some(&j) = dq.front() {
            out[t] = v[j];
        }
    }
    out
}

pub fn fine_window(i: &Interval, dt: f64) -> (usize, usize) {
    let max = (i.hi / dt).ceil() as usize + 1;
    let js: Vec<usize> = (0..=max).filter(|&j| in_interval(j, dt, i)).collect();
    (js[0], *js.last().unwrap())
}

/// ρ(φ, t) for every fine time t, straight from the `docs/semantics.md` §3 table on the fine grid.
pub fn fine_eval(f: &Formula, s: &Signal2, dt: f64) -> Vec<f64> {
    let n = s.pos[0].len();
    match &f.kind {
        FormulaKind::True => vec![f64::INFINITY; n],
        FormulaKind::False => vec![f64::NEG_INFINITY; n],
        FormulaKind::Pred(p) => (0..n).map(|t| oracle_pred(p, s, t)).collect(),
        FormulaKind::Not(a) => fine_eval(a, s, dt).into_iter().map(|x| -x).collect(),
        FormulaKind::And(v) | FormulaKind::Or(v) => {
            let min = matches!(f.kind, FormulaKind::And(_));
            let mut acc = vec![if min { f64::INFINITY } else { f64::NEG_INFINITY }; n];
            for a in v {
                for (x, y) in acc.iter_mut().zip(fine_eval(a, s, dt)) {
                    *x = if min { x.min(y) } else { x.max(y) };
                }
            }
            acc
        }
        FormulaKind::Implies(a, b) => fine_eval(a, s, dt)
            .into_iter()
            .zip(fine_eval(b, s, dt))
            .map(|(x, y)| (-x).max(y))
            .collect(),
        FormulaKind::Always(i, a) | FormulaKind::Eventually(i, a) => {
            let (lo, hi) = fine_window(i, dt);
            sliding(&fine_eval(a, s, dt), lo, hi, matches!(f.kind, FormulaKind::Always(..)))
        }
        FormulaKind::Until(i, a, b) => {
            let (lo, hi) = fine_window(i, dt);
            let (r1, r2) = (fine_eval(a, s, dt), fine_eval(b, s, dt));
            (0..n)
                .map(|t| {
                    let mut best = f64::NEG_INFINITY;
                    let mut prefix = f64::INFINITY; // min of r1 over [t, t + j)
                    for j in 0..=hi {
                        if t + j >= n || prefix <= best {
                            break;
                        }
                        if j >= lo {
                            best = best.max(r2[t + j].min(prefix));
                        }
                        prefix = prefix.min(r1[t + j]);
                    }
                    best
                })
                .collect()
        }
    }
}
