//! Reference evaluator on the paper's reach-avoid (docs/semantics.md §5 and §7): robustness
//! and smooth robustness + reverse-mode gradient of φ_s for D = 1, 4, 16 drones, 121 samples
//! per drone. The mission is built programmatically as a `check::formula::Mission`.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use stlc::eval::Evaluator;
use stlc::passes::compile;
use stlc_runtime::spec::{SampleGradient, Samples, Specification};

/// Drones spread on a line, each with a gentle deterministic wiggle, so no two samples tie.
fn samples(d: usize, n: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(d * n * 3);
    for i in 0..d {
        for s in 0..n {
            let t = s as f64 * 0.05;
            v.extend([
                -1.8 + 0.2 * i as f64 + 0.5 * t.sin(),
                -1.5 + 0.5 * t + 0.01 * i as f64,
                0.8 + 0.1 * (t + i as f64).cos(),
            ]);
        }
    }
    v
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("reach_avoid");
    for d in [1usize, 4, 16] {
        let compiled = compile(&common::reach_avoid(d)).expect("reach-avoid compiles");
        let mut ev = Evaluator::new(&compiled);
        let n = compiled.info.samples();
        let pos = samples(d, n);
        let k = compiled.info.smoothing.k;
        let mut grad = vec![0.0; pos.len()];
        g.bench_with_input(BenchmarkId::new("robustness", d), &d, |b, _| {
            b.iter(|| ev.robustness(black_box(Samples { pos: &pos, vel: &[] })))
        });
        g.bench_with_input(BenchmarkId::new("smooth_gradient", d), &d, |b, _| {
            b.iter(|| {
                ev.smooth_gradient(
                    black_box(Samples { pos: &pos, vel: &[] }),
                    k,
                    SampleGradient {
                        pos: &mut grad,
                        vel: &mut [],
                    },
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
