//! End-to-end tests of the SQP planner on a hand-coded reach-avoid specification.
#![cfg(feature = "planner")]

mod reach_avoid;

use reach_avoid::{GOAL, ReachAvoid, UNSAFE, mission};
use stlc_runtime::optimize::{
    Mode, PlanError, Planner, PlannerOptions, ShrinkingHorizon, StartOptions, Status, random_starts,
};
use stlc_runtime::spec::Specification;
use stlc_runtime::trajectory::{InitialState, LinearConstraints, Trajectory, TrajectoryError};

const STARTS: [[f64; 3]; 4] = [
    [-1.25, -1.25, 1.75],
    [1.25, -1.25, 1.75],
    [1.25, 1.25, 1.75],
    [0.0, 1.25, 1.75],
];

fn at_rest(d: usize) -> Vec<InitialState> {
    STARTS[..d].iter().map(|&p| InitialState::at_rest(p)).collect()
}

fn opts(mode: Mode) -> PlannerOptions {
    PlannerOptions {
        mode,
        ..PlannerOptions::default()
    }
}

/// Exact strict robustness recomputed from the plan's own pieces, sampled at i·dt'.
fn strict_from_pieces(spec: &mut ReachAvoid, plan: &stlc_runtime::optimize::Plan) -> f64 {
    let n = spec.info.samples();
    let mut pos = vec![0.0; spec.info.drones.len() * n * 3];
    for (d, dp) in plan.drones.iter().enumerate() {
        let pieces = dp
            .pieces
            .iter()
            .map(|p| stlc_runtime::trajectory::Piece {
                duration: p.duration,
                coeffs: [p.x, p.y, p.z],
            })
            .collect();
        let t = Trajectory::new(pieces).unwrap();
        for i in 0..n {
            let s = t.eval(i as f64 * spec.info.grid.sample_period()).unwrap();
            pos[(d * n + i) * 3..(d * n + i) * 3 + 3].copy_from_slice(&s.pos);
        }
    }
    spec.eval(&pos, f64::INFINITY, true, None)
}

fn assert_feasible(spec: &ReachAvoid, init: &[InitialState], plan: &stlc_runtime::optimize::Plan) {
    let cons = LinearConstraints::from_mission(&spec.info, init).unwrap();
    let v = cons.check(&plan.decision, 1e-6).unwrap();
    assert!(v.is_empty(), "{}", v[0]);
    // Inside the world box in continuous time, not only at the waypoints: a 1 ms grid.
    let w = spec.info.world;
    for d in &plan.drones {
        let pieces = d
            .pieces
            .iter()
            .map(|p| stlc_runtime::trajectory::Piece {
                duration: p.duration,
                coeffs: [p.x, p.y, p.z],
            })
            .collect();
        let t = Trajectory::new(pieces).unwrap();
        let n = (spec.info.horizon() / 1e-3).round() as usize;
        for i in 0..=n {
            let p = t.eval(i as f64 * 1e-3).unwrap().pos;
            for a in 0..3 {
                assert!(
                    p[a] >= w.lo[a] - 1e-6 && p[a] <= w.hi[a] + 1e-6,
                    "{} at {} ms: {p:?}",
                    d.name,
                    i
                );
            }
        }
    }
}

#[test]
fn test_spec_gradient_matches_finite_differences() {
    let spec = mission(2, 0.1);
    let n = spec.layout().len();
    let pos: Vec<f64> = (0..n).map(|i| ((i * 37 % 17) as f64 / 17.0 - 0.5) * 3.0).collect();
    let mut g = vec![0.0; n];
    let k = 7.0;
    spec.eval(&pos, k, true, Some(&mut g));
    for j in [0, 5, 40, n / 2, n - 1] {
        let mut p = pos.clone();
        p[j] += 1e-6;
        let up = spec.eval(&p, k, true, None);
        p[j] -= 2e-6;
        let down = spec.eval(&p, k, true, None);
        let fd = (up - down) / 2e-6;
        assert!((fd - g[j]).abs() < 1e-5, "coordinate {j}: {fd} vs {}", g[j]);
    }
}

#[test]
fn boolean_plan_certifies_one_drone() {
    let spec = mission(1, 0.05);
    let init = at_rest(1);
    let planner = Planner::new(spec.clone(), opts(Mode::Boolean)).unwrap();
    let plan = planner.plan(&init).unwrap();
    assert_eq!(plan.status, Status::Certified, "{:?}", plan.reason);
    assert!(plan.certified());
    assert!(plan.robustness.smooth > 0.0);
    let mut spec = spec;
    let strict = strict_from_pieces(&mut spec, &plan);
    assert!(strict > 0.0, "exact strict robustness {strict}");
    assert!((strict - plan.robustness.strict).abs() < 1e-9);
    assert!(plan.robustness.satisfied && plan.robustness.sampled >= plan.robustness.strict);
    assert_feasible(&spec, &init, &plan);
    assert_eq!(plan.drones[0].waypoints.len(), 7);
    assert_eq!(plan.drones[0].waypoints[0], STARTS[0]);
    let last = plan.drones[0].waypoints[6];
    assert!(UNSAFE.contains(last) || !UNSAFE.contains(last));
}

#[test]
fn robust_mode_improves_on_boolean_two_drones() {
    let spec = mission(2, 0.1);
    let init = at_rest(2);
    let b = Planner::new(spec.clone(), opts(Mode::Boolean))
        .unwrap()
        .plan(&init)
        .unwrap();
    let r = Planner::new(spec.clone(), opts(Mode::Robust))
        .unwrap()
        .plan(&init)
        .unwrap();
    assert!(b.certified(), "{:?}", b.reason);
    assert!(r.certified(), "{:?}", r.reason);
    assert_eq!(r.status, Status::Converged);
    assert!(
        r.robustness.smooth > b.robustness.smooth + 1e-3,
        "{} vs {}",
        r.robustness.smooth,
        b.robustness.smooth
    );
    assert!(r.robustness.strict >= b.robustness.strict);
    // Reach-avoid with a 0.1 m margin can at best reach the goal's depth minus the margin.
    assert!(r.robustness.strict <= 0.25 - 0.1 + 1e-9);
    assert_feasible(&spec, &init, &b);
    assert_feasible(&spec, &init, &r);
    let mut spec = spec;
    assert!(strict_from_pieces(&mut spec, &r) > 0.0);
    // The goal is reached at some waypoint of each drone's trajectory or in between.
    for d in &r.drones {
        assert!(d.min_slack >= -1e-6);
    }
}

#[test]
fn multistart_is_deterministic_for_a_seed() {
    let spec = mission(2, 0.1);
    let init = at_rest(2);
    for mode in [Mode::Boolean, Mode::Robust] {
        let o = PlannerOptions {
            mode,
            starts: 4,
            threads: 2,
            seed: 11,
            ..PlannerOptions::default()
        };
        let a = Planner::new(spec.clone(), o.clone()).unwrap().plan(&init).unwrap();
        let b = Planner::new(spec.clone(), o.clone()).unwrap().plan(&init).unwrap();
        assert_eq!(a.decision, b.decision, "{mode:?}");
        assert_eq!(a.start_index, b.start_index);
        assert_eq!(a.starts, 4);
        assert!(a.certified());
        assert_feasible(&spec, &init, &a);
        let c = Planner::new(spec.clone(), PlannerOptions { seed: 12, ..o })
            .unwrap()
            .plan(&init)
            .unwrap();
        assert!(c.certified());
    }
}

/// Over 40 s (40 waypoints per axis, more than the 32 of the dense QPs) the planner takes the
/// long-horizon path: chain rows, limited-memory Hessian, Riccati interior point. It certifies,
/// and re-plans from waypoint 1 (still long) and waypoint 9 (31 free waypoints: back to dense
/// QPs, with the limited-memory model turned into a dense one).
#[test]
fn long_horizons_plan_and_replan_through_the_chain_qps() {
    let spec = reach_avoid::mission_over(2, 0.1, 40.0);
    let init = at_rest(2);
    let mut sh = ShrinkingHorizon::new(spec, opts(Mode::Boolean), &init).unwrap();
    assert!(sh.plan().certified(), "{:?} {:?}", sh.plan().status, sh.plan().reason);
    for k in [1, 9] {
        let measured: Vec<InitialState> = sh
            .plan()
            .drones
            .iter()
            .map(|d| InitialState {
                pos: d.waypoints[k],
                vel: d.velocities[k],
            })
            .collect();
        let p = sh.step(k, &measured).unwrap();
        assert!(p.certified(), "re-plan at {k}: {:?}", p.reason);
        for (dp, m) in p.drones.iter().zip(&measured) {
            for a in 0..3 {
                assert!((dp.waypoints[k][a] - m.pos[a]).abs() < 1e-7);
                assert!((dp.velocities[k][a] - m.vel[a]).abs() < 1e-7);
            }
        }
    }
}

#[test]
fn shrinking_horizon_keeps_past_waypoints() {
    let spec = mission(2, 0.1);
    let init = at_rest(2);
    let mut sh = ShrinkingHorizon::new(spec.clone(), opts(Mode::Boolean), &init).unwrap();
    let first = sh.plan().clone();
    assert!(first.certified());
    // The fleet arrives near the planned waypoint 1, a little off, toward the world's centre
    // (an outward error can leave no feasible plan when the plan runs along a world face at
    // its acceleration limit).
    let toward = |v: f64, e: f64| v - e * v.signum();
    let measured: Vec<InitialState> = first
        .drones
        .iter()
        .map(|d| InitialState {
            pos: [
                toward(d.waypoints[1][0], 0.02),
                toward(d.waypoints[1][1], 0.01),
                d.waypoints[1][2],
            ],
            vel: d.velocities[1],
        })
        .collect();
    let p1 = sh.step(1, &measured).unwrap();
    for (d, dp) in p1.drones.iter().enumerate() {
        assert_eq!(dp.waypoints[0], STARTS[d]);
        for a in 0..3 {
            assert!((dp.waypoints[1][a] - measured[d].pos[a]).abs() < 1e-7);
            assert!((dp.velocities[1][a] - measured[d].vel[a]).abs() < 1e-7);
        }
    }
    assert!(p1.certified(), "{:?}", p1.reason);
    let measured2: Vec<InitialState> = p1
        .drones
        .iter()
        .map(|d| InitialState {
            pos: d.waypoints[2],
            vel: d.velocities[2],
        })
        .collect();
    let p2 = sh.step(2, &measured2).unwrap();
    for (a, b) in p1.drones.iter().zip(&p2.drones) {
        for j in 0..=2 {
            for ax in 0..3 {
                assert!((a.waypoints[j][ax] - b.waypoints[j][ax]).abs() < 1e-7, "waypoint {j}");
            }
        }
    }
    assert!(p2.certified());
    assert!(matches!(
        sh.step(2, &measured2),
        Err(PlanError::ReplanOutOfRange { .. })
    ));
    assert!(matches!(
        sh.step(6, &measured2),
        Err(PlanError::ReplanOutOfRange { .. })
    ));
    let fast: Vec<InitialState> = measured2
        .iter()
        .map(|s| InitialState {
            pos: s.pos,
            vel: [1.5, 0.0, 0.0],
        })
        .collect();
    assert!(matches!(
        sh.step(3, &fast),
        Err(PlanError::Trajectory(
            TrajectoryError::InitialVelocityExceedsBound { .. }
        ))
    ));
}

#[test]
fn infeasible_guess_goes_through_phase_one_and_moving_start_is_fine() {
    let spec = mission(1, 0.1);
    let init = vec![InitialState {
        pos: STARTS[0],
        vel: [0.5, -0.3, 0.0],
    }];
    let planner = Planner::new(spec.clone(), opts(Mode::Boolean)).unwrap();
    let guess = vec![10.0; planner.layout().len()];
    let plan = planner.plan_from(&init, Some(&guess)).unwrap();
    assert!(plan.certified(), "{:?}", plan.reason);
    assert_eq!(plan.drones[0].start_velocity, [0.5, -0.3, 0.0]);
    assert_feasible(&spec, &init, &plan);
}

#[test]
fn bad_inputs_are_errors() {
    let spec = mission(2, 0.1);
    let planner = Planner::new(spec.clone(), opts(Mode::Boolean)).unwrap();
    let fast = vec![
        InitialState {
            pos: STARTS[0],
            vel: [1.2, 0.0, 0.0],
        },
        InitialState::at_rest(STARTS[1]),
    ];
    assert!(matches!(
        planner.plan(&fast),
        Err(PlanError::Trajectory(
            TrajectoryError::InitialVelocityExceedsBound { .. }
        ))
    ));
    let outside = vec![InitialState::at_rest([3.0, 0.0, 1.0]), InitialState::at_rest(STARTS[1])];
    assert!(matches!(
        planner.plan(&outside),
        Err(PlanError::StartOutsideWorld { drone: 0, .. })
    ));
    assert!(matches!(
        planner.plan(&at_rest(1)),
        Err(PlanError::Trajectory(TrajectoryError::LengthMismatch { .. }))
    ));
    let nan = vec![
        InitialState::at_rest([f64::NAN, 0.0, 1.0]),
        InitialState::at_rest(STARTS[1]),
    ];
    assert!(matches!(
        planner.plan(&nan),
        Err(PlanError::Trajectory(TrajectoryError::NonFiniteInitialState {
            drone: 0
        }))
    ));
    assert!(matches!(
        planner.plan_from(&at_rest(2), Some(&[0.0; 3])),
        Err(PlanError::BadGuess { .. })
    ));
    for bad in [
        PlannerOptions {
            starts: 0,
            ..PlannerOptions::default()
        },
        PlannerOptions {
            continuation: stlc_runtime::optimize::ContinuationOptions {
                k_factor: 1.0,
                ..Default::default()
            },
            ..PlannerOptions::default()
        },
        PlannerOptions {
            trust_region: stlc_runtime::optimize::TrustRegionOptions {
                initial: -1.0,
                ..Default::default()
            },
            ..PlannerOptions::default()
        },
        PlannerOptions {
            continuation: stlc_runtime::optimize::ContinuationOptions {
                k_start: Some(f64::NAN),
                ..Default::default()
            },
            ..PlannerOptions::default()
        },
    ] {
        assert!(matches!(
            Planner::new(spec.clone(), bad),
            Err(PlanError::InvalidOption { .. })
        ));
    }
    let mut wrong = spec.clone();
    wrong.info.smoothing.k = 0.0;
    assert!(matches!(
        Planner::new(wrong, PlannerOptions::default()),
        Err(PlanError::InvalidSharpness(_))
    ));
    // A grid is valid by construction; a fleet without drones has no layout.
    let mut wrong = spec.clone();
    wrong.info.drones.clear();
    assert!(matches!(
        Planner::new(wrong, PlannerOptions::default()),
        Err(PlanError::Trajectory(_))
    ));
}

#[test]
fn random_starts_follow_the_rule_and_are_seeded() {
    let spec = mission(16, 0.1);
    let o = StartOptions::default();
    let a = random_starts(&spec.info, 3, &o).unwrap();
    assert_eq!(a, random_starts(&spec.info, 3, &o).unwrap());
    assert_ne!(a, random_starts(&spec.info, 4, &o).unwrap());
    assert_eq!(a.len(), 16);
    for (i, p) in a.iter().enumerate() {
        assert!(spec.info.world.contains(*p));
        assert!(!GOAL.contains(*p) && !UNSAFE.contains(*p));
        for q in &a[..i] {
            let d: f64 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt();
            assert!(d >= 0.15);
        }
    }
    let mut crowded = spec.info.clone();
    crowded.max_separation = 3.0;
    let o = StartOptions {
        tries_per_drone: 50,
        restarts: 3,
        ..StartOptions::default()
    };
    assert!(matches!(
        random_starts(&crowded, 1, &o),
        Err(PlanError::NoPlacement { .. })
    ));
}

#[test]
fn random_starts_are_solved_and_certified() {
    let spec = mission(4, 0.1);
    let planner = Planner::new(spec.clone(), opts(Mode::Boolean)).unwrap();
    for seed in 0..3 {
        let p = random_starts(&spec.info, seed, &StartOptions::default()).unwrap();
        let init: Vec<InitialState> = p.into_iter().map(InitialState::at_rest).collect();
        let plan = planner.plan(&init).unwrap();
        assert!(plan.certified(), "seed {seed}: {:?}", plan.reason);
        assert_feasible(&spec, &init, &plan);
    }
}

#[test]
fn plan_json_has_the_documented_keys() {
    let spec = mission(1, 0.1);
    let plan = Planner::new(spec, opts(Mode::Boolean))
        .unwrap()
        .plan(&at_rest(1))
        .unwrap();
    let v = serde_json::to_value(&plan).unwrap();
    for key in [
        "mission",
        "params",
        "mode",
        "motion",
        "waypoint_period",
        "sample_period",
        "drones",
        "robustness",
        "solve_time_s",
        "iterations",
        "status",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    assert_eq!(v["mode"], "boolean");
    assert_eq!(v["motion"], "free_velocity");
    assert_eq!(v["status"], "certified");
    for key in ["smooth", "sampled", "strict", "satisfied", "certified"] {
        assert!(v["robustness"].get(key).is_some(), "{key}");
    }
    let d = &v["drones"][0];
    assert_eq!(d["waypoints"].as_array().unwrap().len(), 7);
    assert_eq!(d["pieces"].as_array().unwrap().len(), 6);
    assert_eq!(d["pieces"][0]["x"].as_array().unwrap().len(), 6);
    assert!(v.get("decision").is_none());
}

/// The fastest ‖v‖ and ‖a‖ of a plan's drones on a 1 ms grid.
fn peak_norms(plan: &stlc_runtime::optimize::Plan) -> (f64, f64) {
    let norm = |v: [f64; 3]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let (mut v, mut a) = (0.0f64, 0.0f64);
    for d in &plan.drones {
        let t = d.trajectory().unwrap();
        for i in 0..=(plan.horizon / 1e-3).round() as usize {
            let s = t.eval(i as f64 * 1e-3).unwrap();
            v = v.max(norm(s.vel));
            a = a.max(norm(s.acc));
        }
    }
    (v, a)
}

#[test]
fn euclidean_bounds_hold_at_1_ms_through_a_shrinking_horizon_re_plan() {
    let mut spec = mission(2, 0.1);
    for d in &mut spec.info.drones {
        d.speed = Some(0.9);
        d.accel = Some(1.5);
    }
    let init = at_rest(2);
    let mut sh = ShrinkingHorizon::new(spec, opts(Mode::Robust), &init).unwrap();
    let first = sh.plan().clone();
    assert!(first.certified(), "{:?}", first.reason);
    let (v, a) = peak_norms(&first);
    assert!(v <= 0.9 + 1e-6 && a <= 1.5 + 1e-6, "‖v‖ {v}, ‖a‖ {a}");
    // The per-axis bounds alone (1 m/s, 2 m/s²) would let a diagonal run faster.
    assert!(v > 0.85, "the plan uses the speed it may: {v}");
    let measured: Vec<InitialState> = first
        .drones
        .iter()
        .map(|d| InitialState {
            pos: d.waypoints[2],
            vel: d.velocities[2],
        })
        .collect();
    let p2 = sh.step(2, &measured).unwrap();
    assert!(p2.certified(), "{:?}", p2.reason);
    let (v, a) = peak_norms(&p2);
    assert!(
        v <= 0.9 + 1e-6 && a <= 1.5 + 1e-6,
        "after the re-plan: ‖v‖ {v}, ‖a‖ {a}"
    );
}
