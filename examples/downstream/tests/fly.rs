//! The downstream crate plans with its generated code and flies the plan in the simulator,
//! through the runtime API alone (the `plan_and_fly` example).

#[path = "../examples/plan_and_fly.rs"]
mod plan_and_fly;

use stlc_runtime::crazyflie::script::Via;

#[test]
fn plans_with_generated_code_and_flies_it() {
    for via in [Via::Stream, Via::Hl] {
        let o = plan_and_fly::run(via).unwrap();
        assert!(o.plan.certified());
        for d in &o.drones {
            assert!(d.tracking.position_max < 0.05, "{}: {:?}", d.name, d.tracking);
            assert!(d.landed);
        }
        assert!(o.flown_robustness > 0.0, "flown ρ = {}", o.flown_robustness);
    }
}
