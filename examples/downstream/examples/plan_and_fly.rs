//! Plan a mission with its generated code and fly the plan in the simulator, through the
//! runtime API alone: `cargo run --release -p stlc-downstream --example plan_and_fly`.
//!
//! The planner maximises the generated specification's smooth robustness; the simulator flies
//! each drone through the same 20 Hz full-state setpoints a real Crazyflie would receive; the
//! generated specification then scores the flown trajectories.

use stlc_runtime::crazyflie::script::Via;
use stlc_runtime::optimize::{Mode, Planner, PlannerOptions};
use stlc_runtime::plan::Plan;
use stlc_runtime::sim::{DroneFlight, SimOptions, fly};
use stlc_runtime::spec::{Samples, Specification};
use stlc_runtime::trajectory::InitialState;

/// What one run found.
pub struct Outcome {
    pub plan: Plan,
    pub drones: Vec<DroneFlight>,
    /// Exact robustness ρ(φ) of the flown trajectories, by the generated code.
    pub flown_robustness: f64,
}

pub fn run(via: Via) -> Result<Outcome, Box<dyn std::error::Error>> {
    let starts = [
        InitialState::at_rest([-1.8, -1.8, 1.5]),
        InitialState::at_rest([-1.8, 1.8, 1.5]),
    ];
    let planner = Planner::new(
        stlc_downstream::ReachAvoid::new(),
        PlannerOptions {
            mode: Mode::Robust,
            ..PlannerOptions::default()
        },
    )?;
    let plan = planner.plan(&starts)?;
    let flight = fly(
        &plan,
        &SimOptions {
            via,
            ..SimOptions::default()
        },
    )?;
    let mut spec = stlc_downstream::ReachAvoid::new();
    let vel: &[f64] = if spec.info().uses_velocity {
        &flight.flown.vel
    } else {
        &[]
    };
    let flown_robustness = spec.robustness(Samples {
        pos: &flight.flown.pos,
        vel,
    });
    Ok(Outcome {
        plan,
        drones: flight.drones,
        flown_robustness,
    })
}

#[allow(dead_code)] // The flight test includes this file for `run` alone.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    for via in [Via::Stream, Via::Hl] {
        let o = run(via)?;
        println!(
            "{} via {}: planned ρ(φ) = {:.4} (certified: {}), flown ρ(φ) = {:.4}",
            o.plan.mission,
            via.as_str(),
            o.plan.robustness.sampled,
            o.plan.certified(),
            o.flown_robustness
        );
        for d in &o.drones {
            println!(
                "  {}: position error max {:.4} m, RMS {:.4} m; velocity error max {:.4} m/s, RMS {:.4} m/s",
                d.name,
                d.tracking.position_max,
                d.tracking.position_rms,
                d.tracking.velocity_max,
                d.tracking.velocity_rms
            );
        }
    }
    Ok(())
}
