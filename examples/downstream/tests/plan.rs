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
