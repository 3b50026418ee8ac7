//! The front end in process, the part of every `stlc` command that reads the mission:
//! parsing the reach-avoid mission file alone, reading and checking it (with the two standard
//! modules it imports), and the passes and summary after that (`stlc check`'s work), at D = 1
//! and D = 16. A process pays more than these warm figures: `scripts/startup-times.py` times
//! whole processes (docs/benchmarks.md, "Process start-up and front end").

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use stlc::check::Override;

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/reach_avoid.fbl");
    let text = std::fs::read_to_string(&path).expect("the example is readable");
    c.bench_function("parse reach_avoid.fbl", |b| {
        b.iter(|| stlc::syntax::parse_module(0, black_box(&text)))
    });
    for d in [1, 16] {
        let set = [Override::parse(&format!("D={d}")).expect("a valid override")];
        c.bench_function(&format!("read and check reach_avoid D={d}"), |b| {
            b.iter(|| stlc::driver::check_path(&path, &set).expect("the example is readable"))
        });
        c.bench_function(&format!("check, compile and summary reach_avoid D={d}"), |b| {
            b.iter(|| {
                let mut front = stlc::driver::check_path(&path, &set).expect("the example is readable");
                let compiled = front.compile().expect("the example compiles");
                compiled.summary().to_string()
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
