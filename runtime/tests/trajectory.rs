//! Tests of the trajectory module against `docs/trajectories.md`: closed forms, the derived
//! constants, feasibility (soundness and tightness), L against direct evaluation, and errors.

use proptest::prelude::*;
use stlc_runtime::mission::{Aabb, DroneInfo, Motion};
use stlc_runtime::trajectory::{
    FeasibilityConstants, FeasibilityOptions, InitialState, Layout, LinearConstraints, Piece, RowKind, SplineMap,
    Trajectory, TrajectoryError,
};

const MOTIONS: [Motion; 2] = [Motion::StopAndGo, Motion::FreeVelocity];

/// SplitMix64: test data from one proptest seed, so cases are reproducible and shrink by seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

fn drone(vmax: [f64; 3], amax: [f64; 3]) -> DroneInfo {
    DroneInfo::new("d", vmax, amax)
}

/// The feasible interval of the step p_k − p_{k−1} on one axis, given v_{k−1}: the rows of
/// `docs/trajectories.md` §4/§5 solved for the step.
fn step_interval(motion: Motion, c: &FeasibilityConstants, vmax: f64, amax: f64, v_prev: f64) -> (f64, f64) {
    match motion {
        Motion::StopAndGo => {
            let s = c.stop_and_go_step(vmax, amax);
            (-s, s)
        }
        Motion::FreeVelocity => {
            let (g, m) = (c.k3_end, c.v0_end_gain);
            let dev = c.free_velocity_deviation(amax);
            let v = ((-vmax - m * v_prev) / g, (vmax - m * v_prev) / g);
            let a = (c.tf * v_prev - dev, c.tf * v_prev + dev);
            (v.0.max(a.0), v.1.min(a.1))
        }
    }
}

struct Scenario {
    layout: Layout,
    drones: Vec<DroneInfo>,
    init: Vec<InitialState>,
    x: Vec<f64>,
}

impl Scenario {
    /// Random bounds, initial states within them and waypoints satisfying every row. With
    /// probability `edge` a step lands exactly on an end of its interval.
    fn feasible(layout: Layout, seed: u64, edge: f64) -> Self {
        let mut rng = Rng(seed);
        let c = FeasibilityConstants::new(layout.waypoint_period());
        let free = layout.motion() == Motion::FreeVelocity;
        let mut drones = Vec::new();
        let mut init = Vec::new();
        let mut x = vec![0.0; layout.len()];
        for d in 0..layout.drones() {
            let vmax = [0; 3].map(|_| rng.range(0.5, 3.0));
            let amax = [0; 3].map(|_| rng.range(0.5, 6.0));
            let pos = [0; 3].map(|_| rng.range(-2.0, 2.0));
            let vel = std::array::from_fn(|a| if free { vmax[a] * rng.range(-1.0, 1.0) } else { 0.0 });
            let s0 = InitialState { pos, vel };
            let (mut p, mut v) = (s0.pos, s0.vel);
            for k in 1..=layout.segments() {
                for a in 0..3 {
                    let (lo, hi) = step_interval(layout.motion(), &c, vmax[a], amax[a], v[a]);
                    let r = rng.unit();
                    let u = if r < edge / 2.0 {
                        0.0
                    } else if r < edge {
                        1.0
                    } else {
                        rng.unit()
                    };
                    let step = lo + u * (hi - lo);
                    p[a] += step;
                    if free {
                        v[a] = c.k3_end * step + c.v0_end_gain * v[a];
                    }
                    x[layout.pos(d, k, a)] = p[a];
                    if let Some(i) = layout.vel(d, k, a) {
                        x[i] = v[a];
                    }
                }
            }
            drones.push(drone(vmax, amax));
            init.push(s0);
        }
        Self {
            layout,
            drones,
            init,
            x,
        }
    }

    /// The smallest box holding every waypoint, so World rows are active but satisfied.
    /// The smallest box holding every waypoint and every Bernstein control point of every piece
    /// (the world box the plan just fits in).
    fn hull(&self) -> Aabb {
        let mut w = Aabb {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        };
        for d in 0..self.layout.drones() {
            for k in 1..=self.layout.segments() {
                for a in 0..3 {
                    let p = self.x[self.layout.pos(d, k, a)];
                    w.lo[a] = w.lo[a].min(p);
                    w.hi[a] = w.hi[a].max(p);
                }
            }
        }
        for traj in self.trajectories() {
            for piece in traj.pieces() {
                for a in 0..3 {
                    for b in bernstein(&piece.coeffs[a], piece.duration) {
                        w.lo[a] = w.lo[a].min(b);
                        w.hi[a] = w.hi[a].max(b);
                    }
                }
            }
        }
        w
    }

    fn constraints(&self, world: Option<Aabb>, terminal: bool) -> LinearConstraints {
        let options = FeasibilityOptions {
            world,
            terminal_velocity_zero: terminal,
        };
        LinearConstraints::feasibility(&self.layout, &self.drones, &self.init, &options).unwrap()
    }

    fn trajectories(&self) -> Vec<Trajectory> {
        SplineMap::new(self.layout).trajectories(&self.x, &self.init).unwrap()
    }
}

/// The degree-5 Bernstein control points of a piece c₀ + c₁t + … + c₅t⁵ on [0, duration].
fn bernstein(c: &[f64; 6], duration: f64) -> [f64; 6] {
    let binom = |n: usize, k: usize| (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64);
    let a: Vec<f64> = (0..6).map(|i| c[i] * duration.powi(i as i32)).collect();
    std::array::from_fn(|j| (0..=j).map(|i| binom(j, i) / binom(5, i) * a[i]).sum())
}

/// Max over [t0, t1] of |v|/v̄ and |a|/ā per axis (the worst axis), sampling every `step` and
/// at the extra local times `extra` (offsets from t0).
fn peak_ratios(traj: &Trajectory, d: &DroneInfo, t0: f64, t1: f64, step: f64, extra: &[f64]) -> (f64, f64) {
    let n = ((t1 - t0) / step).floor() as usize;
    let times = (0..=n)
        .map(|i| t0 + i as f64 * step)
        .chain(extra.iter().map(|e| t0 + e))
        .chain([t1]);
    let (mut rv, mut ra) = (0.0f64, 0.0f64);
    for t in times {
        let s = traj.eval(t.min(t1)).unwrap();
        for a in 0..3 {
            rv = rv.max(s.vel[a].abs() / d.vmax[a]);
            ra = ra.max(s.acc[a].abs() / d.amax[a]);
        }
    }
    (rv, ra)
}

fn layout_strategy() -> impl Strategy<Value = Layout> {
    (0..2usize, 1..4usize, 1..6usize, 0.5..2.0f64, 1..25usize)
        .prop_map(|(m, nd, n, tf, h)| Layout::new(nd, n, MOTIONS[m], tf, tf / h as f64).unwrap())
}

// ---------------------------------------------------------------------------------------------
// Closed forms.

/// The fixed-end quintic with a₀ = a_f = 0 (Mueller et al.), c₃…c₅ by elimination, and its
/// jerk cost ∫₀ᵀ j² dt in closed form.
fn fixed_end_cost(p0: f64, v0: f64, pf: f64, vf: f64, t: f64) -> f64 {
    // c₃T³ + c₄T⁴ + c₅T⁵ = D, 3c₃T² + 4c₄T³ + 5c₅T⁴ = V, 6c₃T + 12c₄T² + 20c₅T³ = 0, in the
    // scaled unknowns e_i = c_i·T^i.
    let (dd, vv) = (pf - p0 - v0 * t, (vf - v0) * t);
    let mut m = [[1.0, 1.0, 1.0, dd], [3.0, 4.0, 5.0, vv], [6.0, 12.0, 20.0, 0.0]];
    for i in 0..3 {
        for r in i + 1..3 {
            let (pivot, f) = (m[i], m[r][i] / m[i][i]);
            for (dst, src) in m[r][i..].iter_mut().zip(&pivot[i..]) {
                *dst -= f * src;
            }
        }
    }
    let mut e = [0.0; 3];
    for i in (0..3).rev() {
        e[i] = (m[i][3] - (i + 1..3).map(|j| m[i][j] * e[j]).sum::<f64>()) / m[i][i];
    }
    let (c3, c4, c5) = (e[0] / t.powi(3), e[1] / t.powi(4), e[2] / t.powi(5));
    // j = A + Bt + Ct²
    let (a, b, c) = (6.0 * c3, 24.0 * c4, 60.0 * c5);
    a * a * t
        + a * b * t * t
        + (b * b + 2.0 * a * c) * t.powi(3) / 3.0
        + b * c * t.powi(4) / 2.0
        + c * c * t.powi(5) / 5.0
}

/// Brute force: a grid scan then golden-section refinement of the cost over v_f.
fn brute_force_best_vf(p0: f64, v0: f64, pf: f64, t: f64) -> f64 {
    let cost = |vf| fixed_end_cost(p0, v0, pf, vf, t);
    // Wide enough for any end velocity the segment could want.
    let reach = 10.0 * ((pf - p0).abs() / t + v0.abs()) + 1.0;
    let (lo, hi) = (v0 - reach, v0 + reach);
    let n = 4000;
    let best = (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .fold(lo, |b, v| if cost(v) < cost(b) { v } else { b });
    let (mut a, mut b) = (best - (hi - lo) / n as f64, best + (hi - lo) / n as f64);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if cost(c) < cost(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

proptest! {
    #[test]
    fn free_velocity_segment_reaches_target_with_the_jerk_optimal_end_velocity(
        p0 in -5.0..5.0f64, v0 in -3.0..3.0f64, pf in -5.0..5.0f64, tf in 0.3..3.0f64,
    ) {
        let start = InitialState { pos: [p0, 0.0, 0.0], vel: [v0, 0.0, 0.0] };
        let piece = Piece::segment(Motion::FreeVelocity, &start, [pf, 0.0, 0.0], tf);
        let (s0, s1) = (piece.eval(0.0), piece.eval(tf));
        prop_assert!((s0.pos[0] - p0).abs() < 1e-12);
        prop_assert!((s0.vel[0] - v0).abs() < 1e-12);
        prop_assert!((s1.pos[0] - pf).abs() < 1e-12 * (1.0 + pf.abs()));
        prop_assert!(s0.acc[0].abs() < 1e-12 && s1.acc[0].abs() < 1e-9);
        let delta = pf - p0 - v0 * tf;
        let vf = v0 + 1.875 * delta / tf;
        prop_assert!((s1.vel[0] - vf).abs() < 1e-10 * (1.0 + vf.abs()));
        let best = brute_force_best_vf(p0, v0, pf, tf);
        prop_assert!((s1.vel[0] - best).abs() < 1e-6, "spline {} vs brute force {}", s1.vel[0], best);
        // Eq. (6) with the corrected 1/(2Tf⁵): α = 45Δ/Tf⁵, β = −45Δ/Tf⁴, γ = 15Δ/Tf³ in eq. (4),
        // and eq. (8) with its Tf factors restored.
        let (al, be, ga) = (45.0 * delta / tf.powi(5), -45.0 * delta / tf.powi(4), 15.0 * delta / tf.powi(3));
        for i in 0..=20 {
            let t = tf * i as f64 / 20.0;
            let s = piece.eval(t);
            let p = al * t.powi(5) / 120.0 + be * t.powi(4) / 24.0 + ga * t.powi(3) / 6.0 + v0 * t + p0;
            let v = al * t.powi(4) / 24.0 + be * t.powi(3) / 6.0 + ga * t * t / 2.0 + v0;
            let a = al * t.powi(3) / 6.0 + be * t * t / 2.0 + ga * t;
            let j = al * t * t / 2.0 + be * t + ga;
            let k3 = 90.0 * t.powi(4) / (48.0 * tf.powi(5)) - 90.0 * t.powi(3) / (12.0 * tf.powi(4))
                + 30.0 * t * t / (4.0 * tf.powi(3));
            let k4 = 90.0 * t.powi(3) / (12.0 * tf.powi(5)) - 90.0 * t * t / (4.0 * tf.powi(4))
                + 30.0 * t / (2.0 * tf.powi(3));
            let scale = 1.0 + delta.abs() / tf.powi(3);
            prop_assert!((s.pos[0] - p).abs() < 1e-11 * scale);
            prop_assert!((s.vel[0] - v).abs() < 1e-11 * scale);
            prop_assert!((s.acc[0] - a).abs() < 1e-11 * scale);
            prop_assert!((s.jerk[0] - j).abs() < 1e-10 * scale);
            // p₀ = 0 form of eq. (8), shifted: v = K₃·(p_f − p₀) + (1 − Tf·K₃)·v₀, a = K₄·Δ.
            prop_assert!((s.vel[0] - (k3 * (pf - p0) + (1.0 - tf * k3) * v0)).abs() < 1e-11 * scale);
            prop_assert!((s.acc[0] - k4 * delta).abs() < 1e-11 * scale);
        }
    }

    #[test]
    fn stop_and_go_segment_matches_eq_5_and_7(
        p0 in -5.0..5.0f64, pf in -5.0..5.0f64, tf in 0.3..3.0f64,
    ) {
        let piece = Piece::segment(Motion::StopAndGo, &InitialState::at_rest([0.0, p0, 0.0]), [0.0, pf, 0.0], tf);
        let d = pf - p0;
        let (al, be, ga) = (720.0 * d / tf.powi(5), -360.0 * d / tf.powi(4), 60.0 * d / tf.powi(3));
        let scale = 1.0 + d.abs() / tf.powi(3);
        for i in 0..=20 {
            let t = tf * i as f64 / 20.0;
            let s = piece.eval(t);
            let p = al * t.powi(5) / 120.0 + be * t.powi(4) / 24.0 + ga * t.powi(3) / 6.0 + p0;
            let k1 = 30.0 * t.powi(4) / tf.powi(5) - 60.0 * t.powi(3) / tf.powi(4) + 30.0 * t * t / tf.powi(3);
            let k2 = 120.0 * t.powi(3) / tf.powi(5) - 180.0 * t * t / tf.powi(4) + 60.0 * t / tf.powi(3);
            let j = al * t * t / 2.0 + be * t + ga;
            prop_assert!((s.pos[1] - p).abs() < 1e-11 * scale);
            prop_assert!((s.vel[1] - k1 * d).abs() < 1e-11 * scale);
            prop_assert!((s.acc[1] - k2 * d).abs() < 1e-11 * scale);
            prop_assert!((s.jerk[1] - j).abs() < 1e-10 * scale);
            prop_assert_eq!(s.pos[0], 0.0);
        }
        let (s0, s1) = (piece.eval(0.0), piece.eval(tf));
        prop_assert!((s1.pos[1] - pf).abs() < 1e-12 * (1.0 + pf.abs()));
        prop_assert!(s0.vel[1] == 0.0 && s1.vel[1].abs() < 1e-12 * scale);
        prop_assert!(s0.acc[1] == 0.0 && s1.acc[1].abs() < 1e-10 * scale);
    }
}

// ---------------------------------------------------------------------------------------------
// Constants.

#[test]
fn derived_constants_match_a_dense_grid_maximum() {
    for tf in [0.5, 1.0, 1.7, 3.0] {
        let c = FeasibilityConstants::new(tf);
        // The paper's t-forms (K₂ corrected), independent of the module's basis polynomials.
        let k1 = |t: f64| 30.0 * t.powi(4) / tf.powi(5) - 60.0 * t.powi(3) / tf.powi(4) + 30.0 * t * t / tf.powi(3);
        let k2 = |t: f64| 120.0 * t.powi(3) / tf.powi(5) - 180.0 * t * t / tf.powi(4) + 60.0 * t / tf.powi(3);
        let k3 = |t: f64| {
            90.0 * t.powi(4) / (48.0 * tf.powi(5)) - 90.0 * t.powi(3) / (12.0 * tf.powi(4))
                + 30.0 * t * t / (4.0 * tf.powi(3))
        };
        let k4 = |t: f64| {
            90.0 * t.powi(3) / (12.0 * tf.powi(5)) - 90.0 * t * t / (4.0 * tf.powi(4)) + 30.0 * t / (2.0 * tf.powi(3))
        };
        let n = 100_000;
        let grid = |f: &dyn Fn(f64) -> f64| {
            (0..=n)
                .map(|i| tf * i as f64 / n as f64)
                .map(|t| (f(t), t))
                .fold((f64::NEG_INFINITY, 0.0), |b, v| if v.0 > b.0 { v } else { b })
        };
        let g1 = grid(&|t| k1(t).abs());
        let g2 = grid(&|t| k2(t).abs());
        let g3 = grid(&k3);
        let g4 = grid(&k4);
        // The grid misses an interior peak by up to half a step, which costs a second-order
        // amount: about 4e-10 relative for K₂ at this resolution.
        for (grid, exact, name) in [
            (g1.0, c.k1_star, "K1*"),
            (g2.0, c.k2_star, "K2*"),
            (g3.0, c.k3_end, "K3(Tf)"),
            (g4.0, c.k4_star, "K4(t')"),
        ] {
            assert!(
                (grid - exact).abs() <= 1e-9 * exact,
                "{name} at Tf = {tf}: grid {grid}, derived {exact}"
            );
            assert!(
                grid <= exact * (1.0 + 1e-14),
                "{name}: the grid exceeds the derived maximum"
            );
        }
        assert!((k4(c.t_prime) - c.k4_star).abs() <= 1e-12 * c.k4_star);
        assert!((g4.1 - c.t_prime).abs() <= tf / n as f64);
        assert!((g1.1 - c.k1_argmax).abs() <= tf / n as f64);
        assert!((k2(c.k2_argmax) - c.k2_star).abs() <= 1e-12 * c.k2_star);
        assert!((k2(tf - c.k2_argmax) + c.k2_star).abs() <= 1e-12 * c.k2_star);
        assert!((k3(tf) - c.k3_end).abs() <= 1e-12 * c.k3_end);
        assert!((1.0 - tf * k3(tf) - c.v0_end_gain).abs() <= 1e-12);
    }
}

// ---------------------------------------------------------------------------------------------
// Feasibility.

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn waypoints_inside_the_rows_give_feasible_splines(layout in layout_strategy(), seed: u64) {
        let sc = Scenario::feasible(layout, seed, 0.3);
        let rows = sc.constraints(Some(sc.hull()), false);
        let violations = rows.check(&sc.x, 1e-9).unwrap();
        prop_assert!(violations.is_empty(), "{}", violations[0]);
        let trajs = sc.trajectories();
        for (d, traj) in trajs.iter().enumerate() {
            let (rv, ra) = peak_ratios(traj, &sc.drones[d], 0.0, traj.duration(), 1e-3, &[]);
            prop_assert!(rv <= 1.0 + 1e-9, "drone {d}: |v| reaches {rv}·v̄");
            prop_assert!(ra <= 1.0 + 1e-9, "drone {d}: |a| reaches {ra}·ā");
            // With consistent velocities the pieces join with continuous p, v and a = 0.
            for w in traj.pieces().windows(2) {
                let (end, start) = (w[0].eval(w[0].duration), w[1].eval(0.0));
                for a in 0..3 {
                    prop_assert!((end.pos[a] - start.pos[a]).abs() < 1e-9);
                    prop_assert!((end.vel[a] - start.vel[a]).abs() < 1e-9);
                    prop_assert!(end.acc[a].abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn a_waypoint_on_a_bound_reaches_the_bound(layout in layout_strategy(), seed: u64, pick: u64, high: bool) {
        let mut sc = Scenario::feasible(layout, seed, 0.0);
        let c = FeasibilityConstants::new(layout.waypoint_period());
        let n = layout.segments();
        let (d, k, a) = ((pick % layout.drones() as u64) as usize, 1 + (pick / 7 % n as u64) as usize, (pick / 131 % 3) as usize);
        // Move waypoint k of (d, a) onto an end of its interval and keep the rest of that
        // axis's plan consistent (later steps keep their offsets; velocities follow (E)).
        let l = sc.layout;
        let tf = l.waypoint_period();
        let (p_prev, v_prev) = if k == 1 {
            (sc.init[d].pos[a], sc.init[d].vel[a])
        } else {
            (sc.x[l.pos(d, k - 1, a)], l.vel(d, k - 1, a).map_or(0.0, |i| sc.x[i]))
        };
        let (lo, hi) = step_interval(l.motion(), &c, sc.drones[d].vmax[a], sc.drones[d].amax[a], v_prev);
        let step = if high { hi } else { lo };
        sc.x[l.pos(d, k, a)] = p_prev + step;
        if let Some(i) = l.vel(d, k, a) {
            sc.x[i] = c.k3_end * step + c.v0_end_gain * v_prev;
        }
        // Later segments may now leave their rows; only segment k is examined, and it does not
        // depend on them.
        let traj = &sc.trajectories()[d];
        let t0 = (k - 1) as f64 * tf;
        let extra = [c.k1_argmax, c.k2_argmax, tf - c.k2_argmax, c.t_prime];
        let mut one_axis = sc.drones[d].clone();
        for b in 0..3 {
            if b != a {
                one_axis.vmax[b] = f64::INFINITY;
                one_axis.amax[b] = f64::INFINITY;
            }
        }
        let (rv, ra) = peak_ratios(traj, &one_axis, t0, t0 + tf, 1e-3, &extra);
        prop_assert!(rv <= 1.0 + 1e-9 && ra <= 1.0 + 1e-9, "beyond the bound: {rv}, {ra}");
        prop_assert!(rv.max(ra) >= 1.0 - 1e-6, "the bound is not reached: |v|/v̄ = {rv}, |a|/ā = {ra}");
    }

    #[test]
    fn waypoints_outside_a_row_are_reported(layout in layout_strategy(), seed: u64, pick: u64, high: bool) {
        let mut sc = Scenario::feasible(layout, seed, 0.0);
        let c = FeasibilityConstants::new(layout.waypoint_period());
        let l = sc.layout;
        let n = l.segments();
        let (d, k, a) = ((pick % l.drones() as u64) as usize, 1 + (pick / 7 % n as u64) as usize, (pick / 131 % 3) as usize);
        let tf = l.waypoint_period();
        let (p_prev, v_prev) = if k == 1 {
            (sc.init[d].pos[a], sc.init[d].vel[a])
        } else {
            (sc.x[l.pos(d, k - 1, a)], l.vel(d, k - 1, a).map_or(0.0, |i| sc.x[i]))
        };
        let (lo, hi) = step_interval(l.motion(), &c, sc.drones[d].vmax[a], sc.drones[d].amax[a], v_prev);
        let eps = 1e-3 * (hi - lo);
        let step = if high { hi + eps } else { lo - eps };
        sc.x[l.pos(d, k, a)] = p_prev + step;
        if let Some(i) = l.vel(d, k, a) {
            sc.x[i] = c.k3_end * step + c.v0_end_gain * v_prev;
        }
        let rows = sc.constraints(None, false);
        let violations = rows.check(&sc.x, 1e-9).unwrap();
        let dynamic = [RowKind::Velocity, RowKind::Acceleration, RowKind::StepBound];
        prop_assert!(
            violations.iter().any(|v| v.info.drone == d && v.info.k == k && v.info.axis == a && dynamic.contains(&v.info.kind)),
            "not reported: {violations:?}"
        );
        // The rows are tight, so the curve itself leaves the bounds on that segment.
        let traj = &sc.trajectories()[d];
        let t0 = (k - 1) as f64 * tf;
        let extra = [c.k1_argmax, c.k2_argmax, tf - c.k2_argmax, c.t_prime];
        let (rv, ra) = peak_ratios(traj, &sc.drones[d], t0, t0 + tf, 1e-3, &extra);
        prop_assert!(rv.max(ra) > 1.0 + 1e-5, "no sample violates: {rv}, {ra}");
    }
}

#[test]
fn world_rows_stop_a_piece_bending_out_of_the_box_between_waypoints() {
    // Rising at 1 m/s toward a ceiling at z = 2 with both waypoints at 1.8 m: the free-velocity
    // piece overshoots to about 1.8 + 0.293 m between them.
    let layout = Layout::new(1, 2, Motion::FreeVelocity, 1.0, 0.05).unwrap();
    let drones = vec![drone([1.0; 3], [4.0; 3])];
    let init = vec![InitialState {
        pos: [1.0, 1.0, 1.8],
        vel: [0.0, 0.0, 1.0],
    }];
    let world = Aabb {
        lo: [0.0; 3],
        hi: [2.0; 3],
    };
    let options = FeasibilityOptions {
        world: Some(world),
        terminal_velocity_zero: false,
    };
    let rows = LinearConstraints::feasibility(&layout, &drones, &init, &options).unwrap();
    let c = FeasibilityConstants::new(1.0);
    let mut x = vec![0.0; layout.len()];
    let (mut p, mut v) = (1.8, 1.0);
    for k in 1..=2 {
        x[layout.pos(0, k, 0)] = 1.0;
        x[layout.pos(0, k, 1)] = 1.0;
        x[layout.pos(0, k, 2)] = 1.8;
        v = c.k3_end * (1.8 - p) + c.v0_end_gain * v;
        p = 1.8;
        x[layout.vel(0, k, 2).unwrap()] = v;
    }
    let traj = &SplineMap::new(layout).trajectories(&x, &init).unwrap()[0];
    let peak = (0..=2000)
        .map(|i| traj.eval(i as f64 * 1e-3).unwrap().pos[2])
        .fold(f64::MIN, f64::max);
    assert!(peak > 2.05, "the piece should bulge out: {peak}");
    let violated = rows.check(&x, 1e-9).unwrap();
    assert!(!violated.is_empty());
    assert!(
        violated.iter().all(|v| v.info.kind == RowKind::WorldSpline),
        "{violated:?}"
    );
    assert!(violated.iter().any(|v| v.info.k == 1 && v.info.axis == 2));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random free-velocity plans that satisfy every row, the world rows included, stay inside
    /// the world box on a 1 ms grid.
    #[test]
    fn plans_satisfying_the_world_rows_stay_inside_in_continuous_time(seed in any::<u64>()) {
        let layout = Layout::new(2, 4, Motion::FreeVelocity, 1.0, 0.05).unwrap();
        let sc = Scenario::feasible(layout, seed, 0.5);
        let hull = sc.hull();
        let rows = sc.constraints(Some(hull), false);
        prop_assert!(rows.check(&sc.x, 1e-9).unwrap().is_empty());
        for traj in sc.trajectories() {
            for i in 0..=4000 {
                let p = traj.eval(i as f64 * 1e-3).unwrap().pos;
                for a in 0..3 {
                    prop_assert!(p[a] >= hull.lo[a] - 1e-9 && p[a] <= hull.hi[a] + 1e-9, "{p:?} outside {hull:?}");
                }
            }
        }
    }
}

#[test]
fn world_terminal_consistency_and_pinned_rows_are_checked() {
    let layout = Layout::new(2, 3, Motion::FreeVelocity, 1.0, 0.1).unwrap();
    let sc = Scenario::feasible(layout, 7, 0.0);
    let hull = sc.hull();
    let rows = sc.constraints(Some(hull), true);
    let kinds = |x: &[f64]| {
        rows.check(x, 1e-9)
            .unwrap()
            .into_iter()
            .map(|v| (v.info.kind, v.info.drone, v.info.k, v.info.axis))
            .collect::<Vec<_>>()
    };

    // The random plan does not end at rest: every terminal row of a moving axis is reported.
    let reported = kinds(&sc.x);
    assert!(!reported.is_empty());
    assert!(reported.iter().all(|r| r.0 == RowKind::TerminalVelocity && r.2 == 3));

    // A waypoint outside the world box.
    let mut x = sc.x.clone();
    x[layout.pos(1, 2, 0)] = hull.hi[0] + 0.01;
    let worlds: Vec<_> = kinds(&x).into_iter().filter(|r| r.0 == RowKind::World).collect();
    assert_eq!(worlds, vec![(RowKind::World, 1, 2, 0)]);

    // A velocity variable inconsistent with the spline.
    let mut x = sc.x.clone();
    x[layout.vel(0, 2, 1).unwrap()] += 0.1;
    assert!(kinds(&x).contains(&(RowKind::Consistency, 0, 2, 1)));

    // Pinning: the current values satisfy the pins; others do not.
    let mut pinned = sc.constraints(None, false);
    let p: [f64; 3] = std::array::from_fn(|a| sc.x[layout.pos(1, 1, a)]);
    let v: [f64; 3] = std::array::from_fn(|a| sc.x[layout.vel(1, 1, a).unwrap()]);
    pinned.pin(1, 1, p, Some(v)).unwrap();
    assert!(pinned.check(&sc.x, 1e-12).unwrap().is_empty());
    let mut x = sc.x.clone();
    x[layout.vel(1, 1, 2).unwrap()] += 1e-6;
    let v = pinned.check(&x, 1e-9).unwrap();
    assert!(
        v.iter()
            .any(|v| v.info.kind == RowKind::Pinned && v.info.drone == 1 && v.info.k == 1 && v.info.axis == 2)
    );
    assert!(
        pinned
            .rows()
            .filter(|r| r.info.kind == RowKind::Pinned)
            .all(|r| r.is_equality())
    );
}

#[test]
fn rows_carry_the_initial_state_in_their_bounds() {
    // One drone, one segment, free velocity: every row is on p_1 (and v_1) with data in bounds.
    let layout = Layout::new(1, 1, Motion::FreeVelocity, 2.0, 0.5).unwrap();
    let d = drone([1.0; 3], [2.0; 3]);
    let init = [InitialState {
        pos: [1.0, 2.0, 3.0],
        vel: [0.5, -0.5, 0.0],
    }];
    let rows = LinearConstraints::feasibility(&layout, &[d], &init, &FeasibilityOptions::default()).unwrap();
    let c = FeasibilityConstants::new(2.0);
    let vel_x = rows
        .rows()
        .find(|r| r.info.kind == RowKind::Velocity && r.info.axis == 0)
        .unwrap();
    // g·p₁ + (−g·p₀ − 0.875·v₀) ∈ [−1, 1].
    assert_eq!(vel_x.cols, &[layout.pos(0, 1, 0)]);
    let shift = -c.k3_end * 1.0 + c.v0_end_gain * 0.5;
    assert!((vel_x.lower - (-1.0 - shift)).abs() < 1e-15 && (vel_x.upper - (1.0 - shift)).abs() < 1e-15);
    // V, A and E per axis.
    assert_eq!(rows.len(), 9);
    let triplets: Vec<_> = rows.triplets().collect();
    assert_eq!(triplets.len(), rows.vals().len());
    assert!(triplets.iter().all(|&(r, col, _)| r < rows.len() && col < layout.len()));
    assert_eq!(rows.row_start().len(), rows.len() + 1);
}

// ---------------------------------------------------------------------------------------------
// The map L.

fn random_vec(rng: &mut Rng, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.range(-scale, scale)).collect()
}

fn random_init(rng: &mut Rng, layout: &Layout) -> Vec<InitialState> {
    (0..layout.drones())
        .map(|_| InitialState {
            pos: [0; 3].map(|_| rng.range(-3.0, 3.0)),
            vel: [0; 3].map(|_| {
                if layout.motion() == Motion::FreeVelocity {
                    rng.range(-2.0, 2.0)
                } else {
                    0.0
                }
            }),
        })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn l_and_its_transpose_are_adjoint(layout in layout_strategy(), seed: u64) {
        let mut rng = Rng(seed);
        let map = SplineMap::new(layout);
        let m = map.output_len();
        let x = random_vec(&mut rng, layout.len(), 3.0);
        let zero = vec![InitialState::default(); layout.drones()];
        let (mut q, mut v, mut a) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        map.apply(&x, &zero, &mut q, Some(&mut v), Some(&mut a)).unwrap();
        let (yq, yv, ya) = (random_vec(&mut rng, m, 1.0), random_vec(&mut rng, m, 1.0), random_vec(&mut rng, m, 1.0));
        let mut g = vec![f64::NAN; layout.len()];
        map.apply_transpose(&yq, Some(&yv), Some(&ya), &mut g).unwrap();
        let lhs = dot(&q, &yq) + dot(&v, &yv) + dot(&a, &ya);
        prop_assert!(close(lhs, dot(&x, &g), 1e-11), "{lhs} vs {}", dot(&x, &g));
        // Positions alone.
        map.apply_transpose(&yq, None, None, &mut g).unwrap();
        prop_assert!(close(dot(&q, &yq), dot(&x, &g), 1e-11));
    }

    #[test]
    fn l_is_affine_in_the_initial_state(layout in layout_strategy(), seed: u64) {
        let mut rng = Rng(seed);
        let map = SplineMap::new(layout);
        let m = map.output_len();
        let x = random_vec(&mut rng, layout.len(), 3.0);
        let init = random_init(&mut rng, &layout);
        let zero_init = vec![InitialState::default(); layout.drones()];
        let zero_x = vec![0.0; layout.len()];
        let run = |x: &[f64], init: &[InitialState]| {
            let (mut q, mut v, mut a) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
            map.apply(x, init, &mut q, Some(&mut v), Some(&mut a)).unwrap();
            [q, v, a]
        };
        let (full, lin, off) = (run(&x, &init), run(&x, &zero_init), run(&zero_x, &init));
        for c in 0..3 {
            for i in 0..m {
                prop_assert!(close(full[c][i], lin[c][i] + off[c][i], 1e-12));
            }
        }
    }

    #[test]
    fn l_matches_direct_spline_evaluation_at_every_sample(layout in layout_strategy(), seed: u64) {
        let mut rng = Rng(seed);
        let map = SplineMap::new(layout);
        let m = map.output_len();
        let x = random_vec(&mut rng, layout.len(), 3.0);
        let init = random_init(&mut rng, &layout);
        let (mut q, mut v, mut a) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        map.apply(&x, &init, &mut q, Some(&mut v), Some(&mut a)).unwrap();
        let sl = layout.sample_layout();
        let trajs = map.trajectories(&x, &init).unwrap();
        let h = layout.samples_per_segment();
        let tf = layout.waypoint_period();
        for (d, traj) in trajs.iter().enumerate() {
            for i in 0..layout.samples() {
                // Sample i lies in segment ⌈i/H⌉ (the segment's end is its last sample).
                let (seg, j) = if i == 0 { (0, 0) } else { ((i - 1) / h, (i - 1) % h + 1) };
                let tau = tf * j as f64 / h as f64;
                let s = traj.eval(i as f64 * layout.sample_period()).unwrap();
                // Horner on the raw exported coefficients, independent of Piece::eval.
                let piece = &traj.pieces()[seg];
                for ax in 0..3 {
                    let idx = sl.index(d, i, ax);
                    prop_assert!(close(q[idx], s.pos[ax], 1e-12), "pos {} vs {}", q[idx], s.pos[ax]);
                    // x is random, so velocities jump at junctions: there the sample is the
                    // end of its own segment, which the global evaluation (next piece) is not.
                    let vel = if j == h { piece.eval(tau).vel[ax] } else { s.vel[ax] };
                    prop_assert!(close(v[idx], vel, 1e-12), "vel {} vs {}", v[idx], vel);
                    prop_assert!(close(a[idx], s.acc[ax], 1e-12 / (tf * tf)), "acc {} vs {}", a[idx], s.acc[ax]);
                    let horner = piece.coeffs[ax].iter().rev().fold(0.0, |acc, &c| acc * tau + c);
                    prop_assert!(close(q[idx], horner, 1e-12));
                }
            }
            let s0 = sl.index(d, 0, 0);
            prop_assert_eq!(&q[s0..s0 + 3], &init[d].pos[..]);
            prop_assert_eq!(&v[s0..s0 + 3], &init[d].vel[..]);
            prop_assert_eq!(&a[s0..s0 + 3], &[0.0; 3][..]);
        }
    }
}

#[test]
fn stop_and_go_ignores_the_initial_velocity_in_the_map_but_the_rows_reject_it() {
    let layout = Layout::new(1, 2, Motion::StopAndGo, 1.0, 0.25).unwrap();
    let map = SplineMap::new(layout);
    let x = vec![1.0, 0.0, 0.0, 2.0, 0.0, 0.0];
    let m = map.output_len();
    let (mut q1, mut q2) = (vec![0.0; m], vec![0.0; m]);
    let moving = [InitialState {
        pos: [0.0; 3],
        vel: [0.3, 0.0, 0.0],
    }];
    map.apply(&x, &moving, &mut q1, None, None).unwrap();
    map.apply(&x, &[InitialState::default()], &mut q2, None, None).unwrap();
    assert_eq!(q1, q2);
    let err = LinearConstraints::feasibility(
        &layout,
        &[drone([1.0; 3], [1.0; 3])],
        &moving,
        &FeasibilityOptions::default(),
    );
    assert!(matches!(
        err,
        Err(TrajectoryError::NonZeroInitialVelocity { drone: 0, axis: 0, .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Bad input.

#[test]
fn bad_layouts_are_errors() {
    use TrajectoryError::*;
    let fv = Motion::FreeVelocity;
    assert!(matches!(Layout::new(1, 1, fv, 0.0, 0.1), Err(NonPositivePeriod { .. })));
    assert!(matches!(
        Layout::new(1, 1, fv, -1.0, 0.1),
        Err(NonPositivePeriod { .. })
    ));
    assert!(matches!(
        Layout::new(1, 1, fv, f64::NAN, 0.1),
        Err(NonPositivePeriod { .. })
    ));
    assert!(matches!(Layout::new(1, 1, fv, 1.0, 0.0), Err(NonPositivePeriod { .. })));
    assert!(matches!(
        Layout::new(1, 1, fv, 1.0, f64::INFINITY),
        Err(NonPositivePeriod { .. })
    ));
    assert!(matches!(
        Layout::new(1, 1, fv, 1.0, 0.3),
        Err(SamplePeriodDoesNotDivide { .. })
    ));
    assert!(matches!(
        Layout::new(1, 1, fv, 1.0, 2.0),
        Err(SamplePeriodDoesNotDivide { .. })
    ));
    assert!(matches!(
        Layout::new(1, 1, fv, 1.0, 1e-300),
        Err(Grid(stlc_runtime::mission::GridError::TooManySamplesPerSegment { .. }))
    ));
    assert!(matches!(
        Layout::new(1, 1, fv, 1.0, 0.05 * (1.0 + 1e-7)),
        Err(SamplePeriodDoesNotDivide { .. })
    ));
    assert!(matches!(Layout::new(1, 0, fv, 1.0, 0.1), Err(NoSegments)));
    assert!(matches!(Layout::new(0, 1, fv, 1.0, 0.1), Err(NoDrones)));
    // Within the relative 1e-9 a period counts as dividing.
    let l = Layout::new(1, 1, fv, 1.0, 0.05 * (1.0 + 1e-12)).unwrap();
    assert_eq!(l.samples_per_segment(), 20);
    assert_eq!(Layout::new(1, 1, fv, 0.3, 0.1).unwrap().samples_per_segment(), 3);
}

#[test]
fn bad_vectors_are_errors() {
    use TrajectoryError::*;
    let layout = Layout::new(2, 2, Motion::FreeVelocity, 1.0, 0.5).unwrap();
    let map = SplineMap::new(layout);
    let m = map.output_len();
    let x = vec![0.0; layout.len()];
    let init = vec![InitialState::default(); 2];
    let mut q = vec![0.0; m];
    assert!(matches!(
        map.apply(&x[1..], &init, &mut q, None, None),
        Err(LengthMismatch { .. })
    ));
    assert!(matches!(
        map.apply(&x, &init[1..], &mut q, None, None),
        Err(LengthMismatch { .. })
    ));
    assert!(matches!(
        map.apply(&x, &init, &mut q[1..], None, None),
        Err(LengthMismatch { .. })
    ));
    let mut short = vec![0.0; m - 1];
    assert!(matches!(
        map.apply(&x, &init, &mut q, Some(&mut short), None),
        Err(LengthMismatch { .. })
    ));
    assert!(matches!(
        map.apply(&x, &init, &mut q, None, Some(&mut short)),
        Err(LengthMismatch { .. })
    ));
    let nan = vec![
        InitialState {
            pos: [f64::NAN, 0.0, 0.0],
            vel: [0.0; 3],
        },
        InitialState::default(),
    ];
    assert!(matches!(
        map.apply(&x, &nan, &mut q, None, None),
        Err(NonFiniteInitialState { drone: 0 })
    ));
    let mut g = vec![0.0; layout.len()];
    assert!(matches!(
        map.apply_transpose(&q[1..], None, None, &mut g),
        Err(LengthMismatch { .. })
    ));
    assert!(matches!(
        map.apply_transpose(&q, Some(&short), None, &mut g),
        Err(LengthMismatch { .. })
    ));
    assert!(matches!(
        map.apply_transpose(&q, None, None, &mut g[1..]),
        Err(LengthMismatch { .. })
    ));
    assert!(matches!(map.trajectories(&x[1..], &init), Err(LengthMismatch { .. })));
    assert!(matches!(map.waypoints(&x, &init, 2), Err(IndexOutOfRange { .. })));

    let drones = vec![drone([1.0; 3], [1.0; 3]); 2];
    let opts = FeasibilityOptions::default();
    let rows = LinearConstraints::feasibility(&layout, &drones, &init, &opts).unwrap();
    assert!(matches!(rows.check(&x[1..], 1e-9), Err(LengthMismatch { .. })));
    assert!(matches!(rows.check(&x, -1.0), Err(InvalidTolerance(_))));
    assert!(matches!(rows.check(&x, f64::NAN), Err(InvalidTolerance(_))));
    assert!(matches!(rows.eval(&x[1..]), Err(LengthMismatch { .. })));
    assert!(matches!(
        LinearConstraints::feasibility(&layout, &drones[1..], &init, &opts),
        Err(LengthMismatch { .. })
    ));
}

#[test]
fn bad_feasibility_data_is_named() {
    use TrajectoryError::*;
    let layout = Layout::new(2, 2, Motion::FreeVelocity, 1.0, 0.5).unwrap();
    let opts = FeasibilityOptions::default();
    let ok = drone([1.0; 3], [1.0; 3]);
    let init = vec![InitialState::default(); 2];

    let fast = vec![
        InitialState::default(),
        InitialState {
            pos: [0.0; 3],
            vel: [0.0, 0.0, -1.5],
        },
    ];
    let drones = vec![ok.clone(), {
        let mut d = ok.clone();
        d.name = "drones[1]".into();
        d
    }];
    match LinearConstraints::feasibility(&layout, &drones, &fast, &opts) {
        Err(e @ InitialVelocityExceedsBound { drone: 1, axis: 2, .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("drones[1]") && msg.contains("axis z"), "{msg}");
        }
        other => panic!("expected a named bound error, got {other:?}"),
    }
    // |v₀| = v̄ exactly is allowed.
    let edge = vec![
        InitialState::default(),
        InitialState {
            pos: [0.0; 3],
            vel: [0.0, -1.0, 0.0],
        },
    ];
    assert!(LinearConstraints::feasibility(&layout, &drones, &edge, &opts).is_ok());

    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let d = vec![ok.clone(), drone([1.0, bad, 1.0], [1.0; 3])];
        assert!(matches!(
            LinearConstraints::feasibility(&layout, &d, &init, &opts),
            Err(InvalidBound {
                drone: 1,
                axis: 1,
                what: "vmax",
                ..
            })
        ));
        let d = vec![drone([1.0; 3], [bad, 1.0, 1.0]), ok.clone()];
        assert!(matches!(
            LinearConstraints::feasibility(&layout, &d, &init, &opts),
            Err(InvalidBound {
                drone: 0,
                axis: 0,
                what: "amax",
                ..
            })
        ));
    }
    let world = Aabb {
        lo: [0.0, 0.0, 1.0],
        hi: [1.0, 1.0, 0.0],
    };
    let opts_w = FeasibilityOptions {
        world: Some(world),
        terminal_velocity_zero: false,
    };
    assert!(matches!(
        LinearConstraints::feasibility(&layout, &drones, &init, &opts_w),
        Err(InvalidWorld { axis: 2, .. })
    ));

    let mut rows = LinearConstraints::feasibility(&layout, &drones, &init, &opts).unwrap();
    let before = rows.len();
    assert!(matches!(
        rows.pin(2, 1, [0.0; 3], None),
        Err(IndexOutOfRange { what: "drone", .. })
    ));
    assert!(matches!(
        rows.pin(0, 0, [0.0; 3], None),
        Err(IndexOutOfRange { what: "waypoint", .. })
    ));
    assert!(matches!(
        rows.pin(0, 3, [0.0; 3], None),
        Err(IndexOutOfRange { what: "waypoint", .. })
    ));
    assert!(matches!(
        rows.pin(0, 1, [f64::NAN, 0.0, 0.0], None),
        Err(NonFinitePin { .. })
    ));
    assert!(matches!(
        rows.push(rows.infos()[0], &[0, 1], &[1.0], 0.0, 1.0),
        Err(LengthMismatch { .. })
    ));
    assert!(matches!(
        rows.push(rows.infos()[0], &[layout.len()], &[1.0], 0.0, 1.0),
        Err(IndexOutOfRange { .. })
    ));
    assert_eq!(rows.len(), before, "a failed call must not leave rows behind");

    let sg = Layout::new(1, 2, Motion::StopAndGo, 1.0, 0.5).unwrap();
    let mut rows = LinearConstraints::feasibility(&sg, &[ok], &init[..1], &opts).unwrap();
    assert!(matches!(
        rows.pin(0, 1, [0.0; 3], Some([0.0; 3])),
        Err(NoVelocityVariables)
    ));
    rows.pin(0, 2, [0.1; 3], None).unwrap();
}
