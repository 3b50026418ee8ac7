//! The flight simulator flies the paper's plans (reach-avoid and multi-mission, D = 4, as
//! `stlc plan examples/reach_avoid.fbl --random-starts 1 -o` and
//! `stlc plan examples/multi_mission.fbl --random-starts 2 -o` write them; regenerate the
//! files in `tests/data/` with those commands after changing either example) without wind:
//! every drone stays within 5 cm of its plan, lands, and the flown trajectories still satisfy
//! the mission. (Seed 1 of multi-mission is not used: its plan dips 4.5 cm below the floor
//! between two waypoints, which the mission does not forbid, and the simulated drone hits the
//! ground there.)

use stlc::flight::{flown_robustness, mission_for_plan};
use stlc_runtime::crazyflie::script::Via;
use stlc_runtime::plan::Plan;
use stlc_runtime::sim::{SimOptions, fly};

fn plan(name: &str) -> Plan {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("tests/data").join(name)).unwrap();
    Plan::from_json(&text).unwrap()
}

fn flies(file: &str, via: Via) {
    let plan = plan(file);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mission = root.join(plan.mission_file.as_deref().unwrap());
    let (front, compiled) = mission_for_plan(&plan, Some(&mission), &[]).unwrap();
    let flight = fly(
        &plan,
        &SimOptions {
            via,
            ..SimOptions::default()
        },
    )
    .unwrap();
    for d in &flight.drones {
        println!("{file} {via:?} {}: {:?} landed {}", d.name, d.tracking, d.landed);
        assert!(d.tracking.position_max < 0.05, "{}: {:?}", d.name, d.tracking);
        assert!(d.landed, "{} did not land", d.name);
    }
    let report = flown_robustness(&compiled, &flight.flown, &front).unwrap();
    println!(
        "{file} {via:?}: flown ρ(φ) = {}, plan ρ(φ) = {}",
        report.robustness, plan.robustness.sampled
    );
    assert!(report.satisfied, "flown robustness {}", report.robustness);
}

#[test]
fn reach_avoid_flown_through_the_stream() {
    flies("reach_avoid_d4.plan.json", Via::Stream);
}

#[test]
fn reach_avoid_flown_onboard() {
    flies("reach_avoid_d4.plan.json", Via::Hl);
}

#[test]
fn multi_mission_flown_through_the_stream() {
    flies("multi_mission_d4.plan.json", Via::Stream);
}

#[test]
fn multi_mission_flown_onboard() {
    flies("multi_mission_d4.plan.json", Via::Hl);
}
