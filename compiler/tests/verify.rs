//! The dense-time verifier on hand-built pieces: violations that every sample misses, found to
//! 1e-9 s, and the robustness lower bound against sampled robustness on a 1 ms grid.

mod common;

use common::*;
use stlc::eval::IrEvaluator;
use stlc::passes::compile;
use stlc::verify::{self, Fleet, Options, Verdict};
use stlc_runtime::spec::Samples;
use stlc_runtime::trajectory::{Piece, Trajectory};

/// A drone moving at constant velocity `v` through `p_at` at time `t_at`, as pieces of `tf`.
fn straight(p_at: [f64; 3], v: [f64; 3], t_at: f64, segments: usize, tf: f64) -> Trajectory {
    let pieces = (0..segments)
        .map(|k| {
            let t0 = k as f64 * tf;
            Piece {
                duration: tf,
                coeffs: std::array::from_fn(|a| [p_at[a] + v[a] * (t0 - t_at), v[a], 0.0, 0.0, 0.0, 0.0]),
            }
        })
        .collect();
    Trajectory::new(pieces).unwrap()
}

/// Positions of every drone at t = i·h, i = 0..=n, in the evaluator's layout.
fn samples(trajs: &[Trajectory], h: f64, n: usize) -> Vec<f64> {
    let mut pos = Vec::with_capacity(trajs.len() * (n + 1) * 3);
    for t in trajs {
        for i in 0..=n {
            pos.extend_from_slice(&t.eval(i as f64 * h).unwrap().pos);
        }
    }
    pos
}

fn sampled_robustness(ir: &stlc::ir::Ir, trajs: &[Trajectory], h: f64, horizon: f64) -> f64 {
    let n = (horizon / h).round() as usize;
    let pos = samples(trajs, h, n);
    let mut ev = IrEvaluator::new(ir.clone(), trajs.len());
    ev.exact(Samples { pos: &pos, vel: &[] }, n + 1).unwrap()
}

#[test]
fn a_box_corner_grazed_between_samples_is_found() {
    // Through (0.99, 0.99) at t* = 2.025 s, moving (+1, −1) m/s: inside [−1,1]² exactly while
    // x ≤ 1 and y ≤ 1, i.e. on [t* − 0.01, t* + 0.01] = [2.015, 2.035], between the samples
    // at 2.00 and 2.05.
    let unsafe_ = ([-1.0, -1.0, 0.0], [1.0, 1.0, 1.0]);
    let spec = always(closed(0.0, 6.0), not(in_box(0, "unsafe", unsafe_.0, unsafe_.1)));
    let m = mission(
        1,
        spec,
        6.0,
        1.0,
        0.05,
        stlc::check::formula::SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    let trajs = vec![straight([0.99, 0.99, 0.5], [1.0, -1.0, 0.0], 2.025, 6, 1.0)];
    let rho_sampled = sampled_robustness(&c.phi, &trajs, 0.05, 6.0);
    assert!(rho_sampled > 0.0, "the samples all miss the box: ρ = {rho_sampled}");
    let fleet = Fleet::new(&trajs).unwrap();
    let v = verify::verify(&c.phi, &fleet, &Options::default()).unwrap();
    assert_eq!(v.verdict, Verdict::Violated);
    let bad = v.violation.unwrap();
    assert!((bad.time - 2.015).abs() < 1e-9, "first violating instant {}", bad.time);
    assert_eq!(bad.drones, vec![0]);
    assert_eq!(c.phi.node(bad.node).label.as_deref(), Some("drones[0] outside unsafe"));
    // ρ^c = −0.01 (a box's robustness is its signed L∞ depth). On a cell of δ = 10 ms the
    // bound of the ∨ of faces is the max of the faces' minima, at most R·δ = 1 cm lower.
    assert!(v.lower_bound <= -0.01 && v.lower_bound >= -0.02, "{}", v.lower_bound);
    let fine = sampled_robustness(&c.phi, &trajs, 0.001, 6.0);
    assert!(
        v.lower_bound <= fine,
        "bound {} above the 1 ms robustness {fine}",
        v.lower_bound
    );
}

#[test]
fn a_pair_crossing_between_samples_is_found() {
    // Along x at ±1 m/s, 2 cm apart in y, crossing at t* = 3.025 s: their distance is
    // √((2(t − t*))² + 0.02²), below 5 cm for |t − t*| < √(0.05² − 0.02²)/2.
    let spec = always(closed(0.0, 6.0), separation(0, 1, 0.05));
    let m = mission(
        2,
        spec,
        6.0,
        1.0,
        0.05,
        stlc::check::formula::SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    let trajs = vec![
        straight([0.0, 0.01, 1.0], [1.0, 0.0, 0.0], 3.025, 6, 1.0),
        straight([0.0, -0.01, 1.0], [-1.0, 0.0, 0.0], 3.025, 6, 1.0),
    ];
    let rho_sampled = sampled_robustness(&c.phi, &trajs, 0.05, 6.0);
    assert!(rho_sampled > 0.0, "ρ on the samples = {rho_sampled}");
    let v = verify::verify(&c.phi, &Fleet::new(&trajs).unwrap(), &Options::default()).unwrap();
    assert_eq!(v.verdict, Verdict::Violated);
    let bad = v.violation.unwrap();
    let expected = 3.025 - (0.05f64 * 0.05 - 0.02 * 0.02).sqrt() / 2.0;
    assert!((bad.time - expected).abs() < 1e-9, "{} vs {expected}", bad.time);
    assert_eq!(bad.drones, vec![0, 1]);
    // Closest approach 2 cm: ρ^c = 0.02 − 0.05 = −0.03.
    assert!(v.lower_bound <= -0.03 && v.lower_bound > -0.031, "{}", v.lower_bound);
    assert!(v.lower_bound <= sampled_robustness(&c.phi, &trajs, 0.001, 6.0));
}

#[test]
fn satisfied_plans_are_confirmed_with_a_tight_bound() {
    // Hovering at (1.75, 1.75, 0.75), the centre of the goal, 2 m from the other corner: ◇goal
    // holds with depth 0.25 and □¬unsafe with margin 0.75.
    let goal = ([1.5, 1.5, 0.5], [2.0, 2.0, 1.0]);
    let unsafe_ = ([-1.0, -1.0, 0.0], [1.0, 1.0, 1.0]);
    let t = closed(0.0, 6.0);
    let spec = and(vec![
        always(t, not(in_box(0, "unsafe", unsafe_.0, unsafe_.1))),
        eventually(t, in_box(0, "goal", goal.0, goal.1)),
    ]);
    let m = mission(
        1,
        spec,
        6.0,
        1.0,
        0.05,
        stlc::check::formula::SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    let trajs = vec![straight([1.75, 1.75, 0.75], [0.0; 3], 0.0, 6, 1.0)];
    let v = verify::verify(&c.phi, &Fleet::new(&trajs).unwrap(), &Options::default()).unwrap();
    assert_eq!(v.verdict, Verdict::Satisfied);
    assert!(v.violation.is_none());
    assert!((v.lower_bound - 0.25).abs() < 1e-12, "{}", v.lower_bound);
}

struct Case {
    mission: stlc::check::formula::Mission,
    splines: Vec<Trajectory>,
    fine: Vec<Vec<stlc_runtime::trajectory::State>>,
    depth: usize,
}

/// A random mission over random feasible splines (the strictification test's generator),
/// with the plan as long as the formula's horizon.
fn random_case(seed: u64) -> Option<Case> {
    use common::random::*;
    let mut rng = Rng(seed);
    let h: f64 = [0.05, 0.1, 0.25][rng.below(3)];
    let tf = if rng.chance(0.5) { 0.5 } else { 1.0 };
    let drones = 1 + rng.below(3);
    let max_segments = 8;
    let (fine, bounds, splines) = trajectories(&mut rng, drones, max_segments, tf, FINE_DT);
    let depth = 1 + rng.below(3);
    let spec = formula(&mut rng, &fine, h, depth);
    let kind = stlc::check::formula::SmoothingKind::Sound;
    let mut m = mission(drones, spec, max_segments as f64 * tf, tf, h, kind, Some(50.0));
    for (d, (v, a)) in m.drones.iter_mut().zip(&bounds) {
        d.vmax = *v;
        d.amax = *a;
    }
    let c = compile(&m).ok()?;
    let hz = c.horizon.seconds.max(verify::horizon(&c.phi));
    let segments = ((hz / tf) - 1e-9).ceil().max(1.0) as usize;
    if segments > max_segments {
        return None;
    }
    m.plan.horizon = segments as f64 * tf;
    let keep = (segments as f64 * tf / FINE_DT).round() as usize + 1;
    let fine = fine.into_iter().map(|mut s| {
        s.truncate(keep);
        s
    });
    let splines = splines
        .iter()
        .map(|t| Trajectory::new(t.pieces()[..segments].to_vec()).unwrap())
        .collect();
    Some(Case {
        mission: m,
        splines,
        fine: fine.collect(),
        depth,
    })
}

const FINE_DT: f64 = 0.001;

#[derive(Debug, Default)]
struct Tally {
    cases: usize,
    decided: usize,
    satisfied: usize,
    violated: usize,
    undecided_verdicts: usize,
    /// Smallest ρ_1ms − bound.
    min_gap: f64,
}

fn property_run(cases: u64, seed0: u64) -> Tally {
    let mut t = Tally {
        min_gap: f64::INFINITY,
        ..Tally::default()
    };
    for c in 0..cases {
        let seed = seed0.wrapping_add(c.wrapping_mul(0x9E37_79B9));
        let Some(case) = random_case(seed) else { continue };
        let Ok(compiled) = compile(&case.mission) else { continue };
        t.cases += 1;
        let sig = Signal2 {
            pos: case.fine.iter().map(|s| s.iter().map(|x| x.pos).collect()).collect(),
            vel: case.fine.iter().map(|s| s.iter().map(|x| x.vel).collect()).collect(),
        };
        let rho_fine = common::random::fine_eval(&case.mission.spec, &sig, FINE_DT)[0];
        let fleet = Fleet::new(&case.splines).unwrap();
        let v = verify::verify(&compiled.phi, &fleet, &Options::exhaustive())
            .unwrap_or_else(|e| panic!("seed {seed}: {e}\n{:#?}", case.mission.spec));
        // The default verification prunes the bound to the elements that can change it and
        // skips the satisfaction sets when the bound proves φ: the same results.
        let quick = verify::verify(&compiled.phi, &fleet, &Options::default()).unwrap();
        assert_eq!(quick, v, "seed {seed}: pruned and exhaustive verification differ");
        let context = || {
            format!(
                "seed {seed}: ρ_1ms = {rho_fine}, verdict {:?}, bound {}\nφ:\n{}",
                v.verdict, v.lower_bound, compiled.phi
            )
        };
        // The bound never exceeds robustness on the 1 ms grid (every grid element holds a
        // 1 ms sample, see `verify::bound`).
        assert!(v.lower_bound <= rho_fine + 1e-9, "bound above ρ_1ms: {}", context());
        t.min_gap = t.min_gap.min(rho_fine - v.lower_bound);
        // The dense verdict agrees with fine sampling wherever fine sampling itself decides:
        // every robustness signal is R_max-Lipschitz in time, so each temporal level moves the
        // 1 ms value by at most 2·R_max·1 ms from the continuous one.
        let r_max = compiled.phi.predicates().map(|(_, p)| p.rate).fold(0.0, f64::max);
        let tol = 2.0 * (case.depth + 1) as f64 * r_max * FINE_DT + 1e-6;
        match v.verdict {
            Verdict::Satisfied => t.satisfied += 1,
            Verdict::Violated => t.violated += 1,
            Verdict::Undecided => t.undecided_verdicts += 1,
        }
        if rho_fine.abs() > tol {
            t.decided += 1;
            let want = if rho_fine > 0.0 {
                Verdict::Satisfied
            } else {
                Verdict::Violated
            };
            assert_eq!(v.verdict, want, "{}", context());
        }
        // A satisfied verdict never comes with a negative certified bound above ... and the
        // bound's sign is consistent with the verdict.
        if v.lower_bound > 0.0 {
            assert_eq!(v.verdict, Verdict::Satisfied, "{}", context());
        }
    }
    eprintln!("verify property: {t:?}");
    t
}

fn case_count(default: u64) -> u64 {
    std::env::var("VERIFY_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
fn dense_verdict_agrees_with_fine_sampling_and_the_bound_stays_below_it() {
    let t = property_run(case_count(300), 0xD15E);
    assert!(t.cases >= 200, "{t:?}");
    assert!(
        t.decided * 10 >= t.cases * 6,
        "too few cases decided by fine sampling: {t:?}"
    );
    assert!(t.satisfied >= 20 && t.violated >= 20, "{t:?}");
}

#[test]
#[ignore = "long run: 5000 random missions (VERIFY_CASES overrides)"]
fn dense_verification_long_run() {
    property_run(case_count(5000), 0xBEEF);
}
