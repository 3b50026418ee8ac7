//! Shrinking-horizon re-planning with the reference evaluator: reach-avoid, D = 2 (target
//! under 5 ms per re-plan), the paper's online setting (Table IV).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use stlc::check::Override;
use stlc::eval::Evaluator;
use stlc_runtime::optimize::{Mode, PlannerOptions, ShrinkingHorizon, StartOptions, random_starts};
use stlc_runtime::trajectory::InitialState;

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/reach_avoid.fbl");
    let mut front = stlc::driver::check_path(&path, &[Override::parse("D=2").unwrap()]).unwrap();
    let compiled = front.compile().expect("reach_avoid compiles");
    for mode in [Mode::Boolean, Mode::Robust] {
        let init: Vec<InitialState> = random_starts(&compiled.info, 1, &StartOptions::default())
            .unwrap()
            .into_iter()
            .map(InitialState::at_rest)
            .collect();
        let options = PlannerOptions {
            mode,
            ..PlannerOptions::default()
        };
        let fresh = || ShrinkingHorizon::new(Evaluator::new(&compiled), options.clone(), &init).unwrap();
        // The measured state at waypoint 1: 2 cm off the plan, toward the world's centre.
        let measured: Vec<InitialState> = fresh()
            .plan()
            .drones
            .iter()
            .map(|d| {
                let p = d.waypoints[1];
                InitialState {
                    pos: [p[0] - 0.02 * p[0].signum(), p[1], p[2]],
                    vel: d.velocities[1],
                }
            })
            .collect();
        let mut probe = fresh();
        let replan = probe.step(1, &measured).unwrap();
        println!(
            "replan D=2 {mode:?}: {} iterations, certified {}, sampled ρ {:.4}, {:.2} ms",
            replan.iterations,
            replan.robustness.certified,
            replan.robustness.sampled,
            replan.solve_time_s * 1e3
        );
        c.bench_function(&format!("replan reach_avoid D=2 {mode:?}"), |b| {
            b.iter_batched(fresh, |mut sh| sh.step(1, &measured).unwrap(), BatchSize::LargeInput)
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
