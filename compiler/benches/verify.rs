//! Dense-time verification of a plan (`stlc verify`, and the check `stlc plan` runs by default):
//! reach-avoid at D = 4 and D = 16 and multi-mission at D = 8, planned once in robust mode,
//! verified on its pieces (per-conjunct exact satisfaction and certified bound, plus the
//! sampled columns of the margins table), with the default options and with
//! `Options::exhaustive()` (no pruning of the bound, satisfaction sets always: what the
//! verifier computed before the pruning; the two reports must be equal). The plan's own solve
//! time is printed for the ratio.

use criterion::{Criterion, criterion_group, criterion_main};
use stlc::check::Override;
use stlc::planning::{self, Starts};
use stlc::verify::{self, Options};
use stlc_runtime::optimize::{Mode, PlannerOptions};
use stlc_runtime::trajectory::{Piece, Trajectory};

fn bench(c: &mut Criterion) {
    for (name, d) in [("reach_avoid", 4), ("reach_avoid", 16), ("multi_mission", 8)] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../examples/{name}.fbl"));
        let set = [Override::parse(&format!("D={d}")).unwrap()];
        let mut front = stlc::driver::check_path(&path, &set).unwrap();
        let compiled = front.compile().expect("the example compiles");
        let mission = front.mission.clone().unwrap();
        let starts = planning::start_positions(&compiled, &mission, &Starts::Random(1)).unwrap();
        let options = PlannerOptions {
            mode: Mode::Robust,
            ..PlannerOptions::default()
        };
        let plan = planning::plan(&compiled, &mission, &starts, options).unwrap();
        let trajs: Vec<Trajectory> = plan
            .drones
            .iter()
            .map(|dp| {
                Trajectory::new(
                    dp.pieces
                        .iter()
                        .map(|p| Piece {
                            duration: p.duration,
                            coeffs: [p.x, p.y, p.z],
                        })
                        .collect(),
                )
                .unwrap()
            })
            .collect();
        let opts = Options::default();
        let v = verify::verify_plan(&compiled, &mission, &trajs, None, &opts).unwrap();
        println!(
            "{name} D={d}: plan {:.1} ms (certified {}, ρ(φ_s) {:.4}); verified {:?}, bound {:.4}, {} conjuncts",
            plan.solve_time_s * 1e3,
            plan.certified(),
            plan.robustness.strict,
            v.verdict,
            v.continuous_lower_bound,
            v.margins.conjuncts.len()
        );
        c.bench_function(&format!("verify {name} D={d}"), |b| {
            b.iter(|| verify::verify_plan(&compiled, &mission, &trajs, None, &opts).unwrap())
        });
        // Without the pruning and the shortcut: the full evaluation they must agree with.
        let full = Options::exhaustive();
        assert_eq!(
            verify::verify_plan(&compiled, &mission, &trajs, None, &full).unwrap(),
            v
        );
        c.bench_function(&format!("verify {name} D={d} (exhaustive)"), |b| {
            b.iter(|| verify::verify_plan(&compiled, &mission, &trajs, None, &full).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(5));
    targets = bench
}
criterion_main!(benches);
