//! The runtime planner is generic over `Specification`, so it plans with generated code as it
//! does with the reference evaluator: no other change in a downstream crate.

use stlc_runtime::optimize::{Mode, Planner, PlannerOptions};
use stlc_runtime::spec::{Samples, Specification};
use stlc_runtime::trajectory::InitialState;

#[test]
fn plans_reach_avoid_with_generated_code() {
    let spec = stlc_downstream::ReachAvoid::new();
    let starts = [
        InitialState::at_rest([-1.8, -1.8, 1.5]),
        InitialState::at_rest([-1.8, 1.8, 1.5]),
    ];
    let options = PlannerOptions {
        mode: Mode::Boolean,
        ..PlannerOptions::default()
    };
    let planner = Planner::new(spec, options).expect("the generated spec matches the planner's layout");
    let plan = planner.plan(&starts).expect("planning runs");
    assert!(plan.certified(), "{:?} {:?}", plan.status, plan.reason);
    assert!(plan.robustness.smooth > 0.0 && plan.robustness.satisfied);
    // The certificate is about the generated spec's values: re-check one against the reference.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/reach_avoid_small.fbl");
    let mut front = stlc::driver::check_path(&path, &[]).unwrap();
    let mut reference = stlc::eval::Evaluator::new(&front.compile().unwrap());
    let mut generated = stlc_downstream::ReachAvoid::new();
    let hover = vec![0.5; generated.layout().len()];
    let s = Samples { pos: &hover, vel: &[] };
    assert!((generated.strict_robustness(s) - reference.strict_robustness(s)).abs() < 1e-12);
}

#[test]
fn plans_a_planar_fleet_with_euclidean_bounds_a_cost_and_a_hint_from_generated_code() {
    let spec = stlc_downstream::PlanarPair::new();
    let starts = [
        InitialState::at_rest([1.0, 2.0, 1.0]),
        InitialState::at_rest([5.0, 2.0, 1.0]),
    ];
    let options = PlannerOptions {
        mode: Mode::Boolean,
        ..PlannerOptions::default()
    };
    let planner = Planner::new(spec, options).expect("the generated spec matches the planner's layout");
    let plan = planner.plan(&starts).expect("planning runs");
    assert!(plan.certified(), "{:?} {:?}", plan.status, plan.reason);
    for d in &plan.drones {
        assert_eq!((d.speed, d.accel, d.altitude), (Some(0.8), Some(1.5), Some(1.0)));
        assert!(
            d.waypoints.iter().all(|w| w[2] == 1.0),
            "{} leaves its altitude",
            d.name
        );
    }
    let objective = plan.objective.as_ref().expect("the generated info carries `minimize`");
    assert_eq!(objective.weight, Some(0.01));
}
