//! Planning with generated code against planning with the reference evaluator: the same
//! planner (`stlc_runtime::optimize::Planner`, generic over `Specification`), the same seeded
//! random starts, reach-avoid D = 1, 4, 16, both modes. Prints median wall times of
//! `Planner::plan` and the certified counts. `cargo bench -p stlc-downstream --bench plan`.

use std::time::Instant;
use stlc::check::Override;
use stlc::eval::Evaluator;
use stlc_runtime::optimize::{Mode, Plan, Planner, PlannerOptions, StartOptions, random_starts};
use stlc_runtime::spec::Specification;
use stlc_runtime::trajectory::InitialState;

mod generated {
    stlc_runtime::include_mission!("ra_d1");
    stlc_runtime::include_mission!("ra_d4");
    stlc_runtime::include_mission!("ra_d16");
}

const SEEDS: u64 = 10;

fn reference(d: &str) -> Evaluator {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../reach_avoid.fbl");
    let overrides = [Override {
        name: "D".into(),
        value: d.into(),
    }];
    let mut front = stlc::driver::check_path(&path, &overrides).unwrap();
    Evaluator::new(&front.compile().expect("reach_avoid compiles"))
}

/// Median milliseconds and certified count over the seeds.
fn run<S: Specification + Clone>(spec: S, mode: Mode) -> (f64, u64) {
    let planner = Planner::new(
        spec,
        PlannerOptions {
            mode,
            threads: 1,
            ..PlannerOptions::default()
        },
    )
    .unwrap();
    let mut times = Vec::new();
    let mut certified = 0;
    for seed in 0..SEEDS {
        let starts: Vec<InitialState> = random_starts(planner.info(), seed, &StartOptions::default())
            .unwrap()
            .into_iter()
            .map(InitialState::at_rest)
            .collect();
        let t0 = Instant::now();
        let plan: Plan = planner.plan(&starts).unwrap();
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        certified += plan.certified() as u64;
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], certified)
}

fn main() {
    println!("| D | mode | generated: median ms | certified | reference: median ms | certified |");
    println!("|---|---|---|---|---|---|");
    for mode in [Mode::Boolean, Mode::Robust] {
        let rows = [
            (
                "1",
                run(generated::ra_d1::Mission::new(), mode),
                run(reference("1"), mode),
            ),
            (
                "4",
                run(generated::ra_d4::Mission::new(), mode),
                run(reference("4"), mode),
            ),
            (
                "16",
                run(generated::ra_d16::Mission::new(), mode),
                run(reference("16"), mode),
            ),
        ];
        for (d, (g, gc), (r, rc)) in rows {
            println!("| {d} | {mode:?} | {g:.2} | {gc}/{SEEDS} | {r:.2} | {rc}/{SEEDS} |");
        }
    }
}
