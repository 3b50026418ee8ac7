//! L and Lᵀ at the paper's scale: 16 drones, 6 s (N = 6, Tf = 1 s), dt' = 50 ms.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use stlc_runtime::mission::Motion;
use stlc_runtime::trajectory::{InitialState, Layout, SplineMap};

fn bench(c: &mut Criterion) {
    for motion in [Motion::FreeVelocity, Motion::StopAndGo] {
        let layout = Layout::new(16, 6, motion, 1.0, 0.05).expect("valid layout");
        let map = SplineMap::new(layout);
        let m = map.output_len();
        // Deterministic, non-trivial inputs; the values do not affect the work done.
        let x: Vec<f64> = (0..layout.len())
            .map(|i| ((i * 37 % 101) as f64 - 50.0) * 0.03)
            .collect();
        let init: Vec<InitialState> = (0..16)
            .map(|d| InitialState {
                pos: [d as f64 * 0.1, -0.2, 1.0],
                vel: if motion == Motion::FreeVelocity {
                    [0.1, 0.0, -0.1]
                } else {
                    [0.0; 3]
                },
            })
            .collect();
        let g: Vec<f64> = (0..m).map(|i| ((i * 13 % 17) as f64 - 8.0) * 0.1).collect();
        let (mut q, mut v) = (vec![0.0; m], vec![0.0; m]);
        let mut gx = vec![0.0; layout.len()];
        let name = motion.as_str();

        c.bench_function(&format!("{name}/L pos"), |b| {
            b.iter(|| map.apply(black_box(&x), black_box(&init), &mut q, None, None).unwrap())
        });
        c.bench_function(&format!("{name}/L pos+vel"), |b| {
            b.iter(|| {
                map.apply(black_box(&x), black_box(&init), &mut q, Some(&mut v), None)
                    .unwrap()
            })
        });
        c.bench_function(&format!("{name}/LT pos"), |b| {
            b.iter(|| map.apply_transpose(black_box(&g), None, None, &mut gx).unwrap())
        });
        c.bench_function(&format!("{name}/LT pos+vel"), |b| {
            b.iter(|| {
                map.apply_transpose(black_box(&g), Some(black_box(&g)), None, &mut gx)
                    .unwrap()
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
