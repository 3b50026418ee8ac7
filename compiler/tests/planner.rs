//! The planner on compiled missions: the formula-reading initialiser, Boolean mode's early
//! stop, the reachability bound and cancellation.
#![cfg(feature = "cli")]

use std::path::Path;
use stlc::passes::Compiled;
use stlc_runtime::optimize::{Control, GuessOptions, Mode, Plan, PlannerOptions, Status};

fn compile(file: &str) -> (Compiled, stlc::check::formula::Mission) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples").join(file);
    let mut front = stlc::driver::check_path(&path, &[]).unwrap();
    let compiled = front.compile().expect("the mission compiles");
    (compiled, front.mission.unwrap())
}

fn plan(file: &str, options: PlannerOptions) -> (Compiled, Plan) {
    let (c, m) = compile(file);
    let starts: Vec<[f64; 3]> = c.info.drones.iter().map(|d| d.start.unwrap()).collect();
    let p = stlc::planning::plan(&c, &m, &starts, options).unwrap();
    (c, p)
}

fn boolean() -> PlannerOptions {
    PlannerOptions {
        mode: Mode::Boolean,
        retries: 0,
        ..PlannerOptions::default()
    }
}

#[test]
fn the_initialiser_routes_around_an_obstacle_on_the_straight_line() {
    // Start (1, 2), goal (7..8, 8..9), a floor-to-ceiling pillar (3..5, 4..6) on the line.
    let (c, p) = plan("bench/line_obstacle.fbl", boolean());
    assert!(p.certified(), "{:?} {:?}", p.status, p.reason);
    assert_eq!(p.status, Status::Certified);
    assert!(
        p.iterations <= 3,
        "the route should nearly certify by itself: {} iterations",
        p.iterations
    );
    // The straight line would cross the pillar; the plan never does, at 1 ms.
    let pillar = &c.info.regions.iter().find(|r| r.name == "pillar").unwrap().shape;
    let d = &p.drones[0];
    for piece in &d.pieces {
        for i in 0..=1000 {
            let t = piece.duration * i as f64 / 1000.0;
            let ev = |c: &[f64; 6]| c.iter().rev().fold(0.0, |acc, v| acc * t + v);
            assert!(!pillar.contains([ev(&piece.x), ev(&piece.y), ev(&piece.z)]));
        }
    }
    // Hovering at the start instead, the same search does not certify in one start.
    let hover = PlannerOptions {
        guess: GuessOptions {
            routes: false,
            ..GuessOptions::default()
        },
        max_iterations: 40,
        ..boolean()
    };
    let (_, h) = plan("bench/line_obstacle.fbl", hover);
    assert!(h.iterations > p.iterations, "{} vs {}", h.iterations, p.iterations);
}

#[test]
fn the_initialisers_multi_mission_guess_certifies_without_iterations() {
    // The paper's multi-mission, D = 4, from fixed starts: the routes are timed on the waypoint
    // grid within the speed and acceleration rows, aim into the regions and fly through late
    // visits, so the guess itself has exact ρ(φ_s) > 0 and Boolean mode stops before any SQP
    // iteration. Hovering instead needs many.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/multi_mission.fbl");
    let set = [stlc::check::Override::parse("D=4").unwrap()];
    let mut front = stlc::driver::check_path(&path, &set).unwrap();
    let c = front.compile().unwrap();
    let m = front.mission.unwrap();
    // couriers[0], couriers[1], scouts[0], scouts[1]
    let starts = [
        [0.66, 2.43, 4.81],
        [-0.55, -0.55, 3.79],
        [3.74, 0.23, 1.45],
        [2.91, -0.95, 3.02],
    ];
    let run = |o: PlannerOptions| stlc::planning::plan(&c, &m, &starts, o).unwrap();
    let p = run(boolean());
    assert_eq!(p.status, Status::Certified, "{:?}", p.reason);
    assert!(p.robustness.strict > 0.0);
    assert!(p.iterations <= 3, "{} iterations", p.iterations);
    let hover = run(PlannerOptions {
        guess: GuessOptions {
            routes: false,
            ..GuessOptions::default()
        },
        max_iterations: 20,
        ..boolean()
    });
    assert!(
        !hover.certified() || hover.iterations > p.iterations + 3,
        "hover: {} iterations",
        hover.iterations
    );
}

#[test]
fn boolean_mode_stops_at_the_first_iterate_with_positive_strict_robustness() {
    // The paper's reach-avoid, two drones from hover: the search needs iterations, and Boolean
    // mode must stop at the first accepted iterate whose exact ρ(φ_s) is positive, well before
    // Robust mode converges.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/reach_avoid.fbl");
    let set = [stlc::check::Override::parse("D=2").unwrap()];
    let mut front = stlc::driver::check_path(&path, &set).unwrap();
    let c = front.compile().unwrap();
    let m = front.mission.unwrap();
    let starts = [[-1.25, -1.25, 1.75], [1.25, -1.25, 1.75]];
    let b = PlannerOptions {
        guess: GuessOptions {
            routes: false,
            ..GuessOptions::default()
        },
        ..boolean()
    };
    let run = |o: PlannerOptions| stlc::planning::plan(&c, &m, &starts, o).unwrap();
    let pb = run(b.clone());
    let pr = run(PlannerOptions {
        mode: Mode::Robust,
        ..b.clone()
    });
    assert_eq!(pb.status, Status::Certified, "{:?}", pb.reason);
    assert!(pb.robustness.strict > 0.0);
    assert!(
        pb.iterations > 0 && pb.iterations < pr.iterations,
        "{} vs {}",
        pb.iterations,
        pr.iterations
    );
    assert!(pr.robustness.strict >= pb.robustness.strict);
    // One iteration fewer is not certified: the stop came at the first certifying iterate.
    let ps = run(PlannerOptions {
        max_iterations: pb.iterations - 1,
        ..b
    });
    assert!(!ps.certified(), "{:?}", ps.robustness);
}

#[test]
fn an_unreachable_goal_is_proved_infeasible_and_never_certified() {
    let (_, p) = plan("bench/infeasible.fbl", PlannerOptions::default());
    assert!(!p.certified());
    let u = p.unreachable.expect("the bound proves it");
    assert_eq!((u.axis, u.by), (0, 6.0));
    assert!(u.distance > u.reach);
    // No retries are spent on a mission the bound refutes.
    assert_eq!(p.retries, 0);
}

#[test]
fn a_stop_and_go_mission_beyond_its_step_bounds_is_proved_infeasible() {
    // v̄·t = 10 m covers the 5.5 m to the first shelf; ten rest-to-rest segments of at most
    // 0.346 m do not.
    let (_, p) = plan("fresh/stop_and_go_out_of_reach.fbl", PlannerOptions::default());
    assert!(!p.certified());
    let u = p.unreachable.expect("the stop-and-go bound proves it");
    assert!(u.stop_and_go);
    assert_eq!((u.axis, u.by, u.region.as_deref()), (1, 10.0, Some("sh1")));
    assert!((u.reach - 10.0 * 2.0 * 3f64.sqrt() / 10.0).abs() < 1e-9, "{u:?}");
    assert_eq!(p.retries, 0);
}

#[test]
fn a_release_is_routed_through_its_gate_and_certified() {
    // `!(!gate until shelf)`: the straight line to the shelf breaks it; the initialiser reads
    // the ordering (gate first) from the negated until. Without it no start certified.
    for options in [
        boolean(),
        PlannerOptions {
            retries: 0,
            ..PlannerOptions::default()
        },
    ] {
        let (_, p) = plan("fresh/release_gate.fbl", options);
        assert!(
            p.certified(),
            "{:?} {:?} ρ(φ_s) = {}",
            p.status,
            p.reason,
            p.robustness.strict
        );
        assert_eq!(p.retries, 0);
    }
}

#[test]
fn a_cancelled_run_returns_its_best_plan_marked_interrupted() {
    let (c, m) = compile("bench/line_obstacle.fbl");
    let starts: Vec<[f64; 3]> = c.info.drones.iter().map(|d| d.start.unwrap()).collect();
    let control = Control::new();
    control.cancel();
    let p = stlc::planning::plan_with(&c, &m, &starts, PlannerOptions::default(), &control).unwrap();
    assert_eq!(p.status, Status::Interrupted);
    assert_eq!(p.iterations, 0);
    assert_eq!(p.drones.len(), 1);
}

#[test]
fn planner_options_read_from_json_reject_bad_values_by_name() {
    let o: PlannerOptions = serde_json::from_str(r#"{"line_search": {"factor": 0.3}, "retries": 2}"#).unwrap();
    assert_eq!(o.retries, 2);
    o.validate().unwrap();
    let bad: PlannerOptions = serde_json::from_str(r#"{"trust_region": {"grow": 0.5}}"#).unwrap();
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("trust_region.grow"), "{e}");
}

#[test]
fn slanted_obstacles_and_a_goal_half_filled_by_an_obstacle_are_routed_round() {
    // A polytope band across the room (formerly not avoided by the routes at all), a thin
    // diagonal prism (formerly blocked as its bounding box, which covers the goal's approach)
    // and a goal box half taken by a cabinet (formerly aimed at inside the cabinet). Before,
    // each failed its first start and every retry; the routes now certify at once.
    for (file, obstacle) in [
        ("fresh/slanted_slab.fbl", "slab"),
        ("fresh/diagonal_wall.fbl", "wall"),
        ("fresh/furnished_goal.fbl", "cabinet"),
    ] {
        let (c, p) = plan(file, boolean());
        assert!(p.certified(), "{file}: {:?} {:?}", p.status, p.reason);
        assert!(
            p.iterations <= 3,
            "{file}: the route should nearly certify by itself: {} iterations",
            p.iterations
        );
        let shape = &c.info.regions.iter().find(|r| r.name == obstacle).unwrap().shape;
        for piece in &p.drones[0].pieces {
            for i in 0..=1000 {
                let t = piece.duration * i as f64 / 1000.0;
                let ev = |c: &[f64; 6]| c.iter().rev().fold(0.0, |acc, v| acc * t + v);
                assert!(
                    !shape.contains([ev(&piece.x), ev(&piece.y), ev(&piece.z)]),
                    "{file}: inside {obstacle}"
                );
            }
        }
    }
}
