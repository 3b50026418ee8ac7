//! Planar fleets, Euclidean bounds, `minimize` and `via` as the checker elaborates them, and
//! as the compiler hands them to the runtime (`MissionInfo`).

use stlc::check::formula::{FormulaKind, Mission};
use stlc::driver;
use stlc_runtime::mission::{Cost, Objective};
use stlc_runtime::structure::Task;

fn check(text: &str) -> (Mission, stlc::driver::Frontend) {
    let mut front = driver::check_bytes("fleet.fbl", text.as_bytes(), &[]);
    assert!(
        !front.diagnostics.has_errors(),
        "{}",
        front.diagnostics.render(&front.sources, false)
    );
    let mission = front.mission.take().unwrap();
    front.mission = Some(mission.clone());
    (mission, front)
}

const MISSION: &str = "param s: speed = 0.5 m/s\n\
    world box(x: [0, 6], y: [0, 4], z: [0, 2])\n\
    region goal = box(x: [5, 6], y: [1, 3])\n\
    region gate = box(x: [2.5, 3.5], y: [3, 4])\n\
    fleet planar[2] { vmax = (1, 1, 0.5)  amax = 2  speed <= 2 * s  accel <= 1500 mm/s^2  altitude = 80 cm }\n\
    fleet free { vmax = 1 m/s  amax = 2 m/s^2  start = (0.5, 0.5, 1) }\n\
    plan { horizon = 10 s  waypoint_period = 1 s  sample_period = 50 ms  motion = free_velocity }\n\
    spec = forall d in planar + free: eventually[0, 9] (d in goal)\n\
    minimize (distance) * 0.25\n\
    via forall d in planar: eventually[0, 4] (d in gate)\n\
    via eventually[0, 5] (free in gate)\n";

#[test]
fn fleet_bounds_are_si_values_per_drone() {
    let (m, _) = check(MISSION);
    for d in &m.drones[..2] {
        assert_eq!(
            (d.speed, d.accel, d.altitude),
            (Some(1.0), Some(1.5), Some(0.8)),
            "{}",
            d.name
        );
        // Rates: |v_a| ≤ min(v̄_a, speed), nothing on z for a planar drone.
        assert_eq!(d.rate_vmax(), [1.0, 1.0, 0.0]);
        assert_eq!(d.rate_amax(), [1.5, 1.5, 0.0]);
    }
    let free = &m.drones[2];
    assert_eq!((free.speed, free.accel, free.altitude), (None, None, None));
    assert_eq!(free.rate_vmax(), [1.0; 3]);
}

#[test]
fn minimize_and_via_elaborate_beside_the_formula() {
    let (m, mut front) = check(MISSION);
    assert_eq!(
        m.objective,
        Some(Objective {
            cost: Cost::Distance,
            weight: Some(0.25)
        })
    );
    assert_eq!(m.hints.len(), 2);
    // The quantifier of the first hint unrolls like the spec's: one conjunct per planar drone.
    match &m.hints[0].kind {
        FormulaKind::And(v) => assert_eq!(v.len(), 2),
        other => panic!("{other:?}"),
    }
    let compiled = front.compile().unwrap();
    let info = &compiled.info;
    assert_eq!(info.objective, m.objective);
    assert!(info.drones[0].is_planar() && !info.drones[2].is_planar());
    assert_eq!(info.drones[1].speed, Some(1.0));
    // The hints reach the planner's initialiser as their own task, never in the formula's.
    let hints = info.structure.hints.as_ref().expect("hints extracted");
    let Task::All(parts) = hints else { panic!("{hints:?}") };
    assert_eq!(parts.len(), 2);
    let task = format!("{:?}", info.structure.task);
    let gate = info
        .structure
        .regions
        .iter()
        .position(|r| format!("{r:?}").contains("2.5"))
        .expect("the gate is a structure region");
    assert!(
        !task.contains(&format!("region: {gate}")),
        "the gate is not in φ's task: {task}"
    );
}

#[test]
fn a_tie_breaker_has_no_weight() {
    let text = MISSION.replace("minimize (distance) * 0.25", "minimize (effort)");
    let (m, _) = check(&text);
    assert_eq!(
        m.objective,
        Some(Objective {
            cost: Cost::Effort,
            weight: None
        })
    );
}
