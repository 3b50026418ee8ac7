//! Generated code against the reference evaluator: smooth robustness + gradient (one forward,
//! one reverse sweep) and exact robustness, for reach-avoid with D = 1, 4, 16 and the
//! multi-mission example with D = 8, at the mission's final k on a random-walk trajectory.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use stlc::check::Override;
use stlc::eval::Evaluator;
use stlc_runtime::spec::{SampleGradient, Samples, Specification};

mod generated {
    stlc_runtime::include_mission!("ra_d1");
    stlc_runtime::include_mission!("ra_d4");
    stlc_runtime::include_mission!("ra_d16");
    stlc_runtime::include_mission!("mm_d8");
}

fn reference(file: &str, d: &str) -> Evaluator {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let mut front = stlc::driver::check_path(
        &path,
        &[Override {
            name: "D".into(),
            value: d.into(),
        }],
    )
    .unwrap();
    Evaluator::new(&front.compile().expect("example compiles"))
}

fn trajectory(spec: &dyn Specification) -> Vec<f64> {
    let (info, layout) = (spec.info(), spec.layout());
    let mut state = 0x1234_5678_u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pos = vec![0.0; layout.len()];
    for d in 0..layout.drones {
        let mut p: [f64; 3] =
            std::array::from_fn(|a| info.world.lo[a] + next() * (info.world.hi[a] - info.world.lo[a]));
        for i in 0..layout.samples {
            for a in 0..3 {
                p[a] = (p[a] + (next() - 0.5) * 0.1).clamp(info.world.lo[a], info.world.hi[a]);
                pos[layout.index(d, i, a)] = p[a];
            }
        }
    }
    pos
}

fn bench_pair(c: &mut Criterion, name: &str, mut generated: Box<dyn Specification>, mut reference: Evaluator) {
    let pos = trajectory(generated.as_ref());
    let k = generated.info().smoothing.k;
    let s = Samples { pos: &pos, vel: &[] };
    let mut g = vec![0.0; pos.len()];
    let mut group = c.benchmark_group(name);
    group.bench_function("generated/gradient", |b| {
        b.iter(|| {
            generated.smooth_gradient(
                black_box(s),
                k,
                SampleGradient {
                    pos: &mut g,
                    vel: &mut [],
                },
            )
        })
    });
    group.bench_function("reference/gradient", |b| {
        b.iter(|| {
            reference.smooth_gradient(
                black_box(s),
                k,
                SampleGradient {
                    pos: &mut g,
                    vel: &mut [],
                },
            )
        })
    });
    group.bench_function("generated/exact", |b| b.iter(|| generated.robustness(black_box(s))));
    group.bench_function("reference/exact", |b| b.iter(|| reference.robustness(black_box(s))));
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_pair(
        c,
        "reach_avoid_d1",
        Box::new(generated::ra_d1::Mission::new()),
        reference("../reach_avoid.fbl", "1"),
    );
    bench_pair(
        c,
        "reach_avoid_d4",
        Box::new(generated::ra_d4::Mission::new()),
        reference("../reach_avoid.fbl", "4"),
    );
    bench_pair(
        c,
        "reach_avoid_d16",
        Box::new(generated::ra_d16::Mission::new()),
        reference("../reach_avoid.fbl", "16"),
    );
    bench_pair(
        c,
        "multi_mission_d8",
        Box::new(generated::mm_d8::Mission::new()),
        reference("../multi_mission.fbl", "8"),
    );
}

criterion_group! {
    name = codegen;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(codegen);
