//! Dense-time verification of a plan (`stlc verify`, and the check `stlc plan` runs by default):
//! reach-avoid at D = 4 and D = 16, planned once in robust mode, verified on its pieces
//! (per-conjunct exact satisfaction and certified bound, plus the sampled columns of the
//! margins table). The plan's own solve time is printed for the ratio.

use criterion::{Criterion, criterion_group, criterion_main};
use stlc::check::Override;
use stlc::planning::{self, Starts};
use stlc::verify::{self, Options};
use stlc_runtime::optimize::{Mode, PlannerOptions};
use stlc_runtime::trajectory::{Piece, Trajectory};

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/reach_avoid.fbl");
    for d in [4, 16] {
        let set = [Override::parse(&format!("D={d}")).unwrap()];
        let mut front = stlc::driver::check_path(&path, &set).unwrap();
        let compiled = front.compile().expect("reach_avoid compiles");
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
            "reach_avoid D={d}: plan {:.1} ms (certified {}, ρ(φ_s) {:.4}); verified {:?}, bound {:.4}, {} conjuncts",
            plan.solve_time_s * 1e3,
            plan.certified(),
            plan.robustness.strict,
            v.verdict,
            v.continuous_lower_bound,
            v.margins.conjuncts.len()
        );
        c.bench_function(&format!("verify reach_avoid D={d}"), |b| {
            b.iter(|| verify::verify_plan(&compiled, &mission, &trajs, None, &opts).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(5));
    targets = bench
}
criterion_main!(benches);
