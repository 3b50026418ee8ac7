//! One SQP solve of the hand-coded reach-avoid mission (tests/reach_avoid), to track QP cost.

#[path = "../tests/reach_avoid/mod.rs"]
mod reach_avoid;

use criterion::BatchSize;
use criterion::{Criterion, criterion_group, criterion_main};
use stlc_runtime::optimize::{Mode, Planner, PlannerOptions, ShrinkingHorizon, StartOptions, random_starts};
use stlc_runtime::trajectory::InitialState;

fn bench(c: &mut Criterion) {
    for drones in [1, 2, 4] {
        let spec = reach_avoid::mission(drones, 0.05);
        let init: Vec<InitialState> = random_starts(&spec.info, 1, &StartOptions::default())
            .unwrap()
            .into_iter()
            .map(InitialState::at_rest)
            .collect();
        for mode in [Mode::Boolean, Mode::Robust] {
            let planner = Planner::new(
                spec.clone(),
                PlannerOptions {
                    mode,
                    ..PlannerOptions::default()
                },
            )
            .unwrap();
            let plan = planner.plan(&init).unwrap();
            eprintln!(
                "D={drones} {mode:?}: {} iterations, status {}, smooth {:.4}, strict {:.4}, {:.2} ms",
                plan.iterations,
                plan.status,
                plan.robustness.smooth,
                plan.robustness.strict,
                plan.solve_time_s * 1e3
            );
            c.bench_function(&format!("plan D={drones} {mode:?}"), |b| {
                b.iter(|| planner.plan(&init).unwrap())
            });
        }
    }
    // One shrinking-horizon re-plan at waypoint 1 from a measurement 2 cm off the plan.
    let spec = reach_avoid::mission(2, 0.05);
    let init: Vec<InitialState> = random_starts(&spec.info, 1, &StartOptions::default())
        .unwrap()
        .into_iter()
        .map(InitialState::at_rest)
        .collect();
    let options = PlannerOptions {
        mode: Mode::Boolean,
        ..PlannerOptions::default()
    };
    let fresh = || ShrinkingHorizon::new(spec.clone(), options.clone(), &init).unwrap();
    let measured: Vec<InitialState> = fresh()
        .plan()
        .drones
        .iter()
        .map(|d| InitialState {
            pos: [d.waypoints[1][0] + 0.02, d.waypoints[1][1], d.waypoints[1][2]],
            vel: d.velocities[1],
        })
        .collect();
    c.bench_function("replan D=2 Boolean", |b| {
        b.iter_batched(fresh, |mut sh| sh.step(1, &measured).unwrap(), BatchSize::LargeInput)
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
