//! The fuzz targets' entry points (`stlc_tests::entry`) without nightly: every committed seed
//! (`fuzz/corpus/TARGET/`) and every input a fuzzer once crashed on
//! (`tests/fuzz-regressions/TARGET/`), then random bytes and random mutations of the seeds.
//!
//! `scripts/fuzz.sh TARGET SECONDS` runs the same functions under libFuzzer; this is the
//! stable-toolchain pass `.ci/run` falls back to (more cases: `PROPTEST_CASES=5000`).

use proptest::prelude::*;
use std::path::PathBuf;
use stlc_tests::entry;

/// A fuzz target's entry point.
type Entry = fn(&[u8]);

const TARGETS: &[(&str, Entry)] = &[
    ("mission", entry::mission),
    ("trace", entry::trace),
    ("starts", entry::starts),
    ("plan", entry::plan),
    ("crazyflie", entry::crazyflie),
];

fn files(dir: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(dir);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut out: Vec<(PathBuf, Vec<u8>)> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    out.sort();
    out
}

fn seeds(target: &str) -> Vec<Vec<u8>> {
    files(&format!("fuzz/corpus/{target}"))
        .into_iter()
        .map(|(_, b)| b)
        .collect()
}

#[test]
fn every_seed_and_every_regression_input_is_handled() {
    for (target, run) in TARGETS {
        let seeds = files(&format!("fuzz/corpus/{target}"));
        assert!(!seeds.is_empty(), "fuzz/corpus/{target} has no seeds");
        for (path, bytes) in seeds.iter().chain(&files(&format!("tests/fuzz-regressions/{target}"))) {
            let result = std::panic::catch_unwind(|| run(bytes));
            assert!(result.is_ok(), "{target}: {} fails", path.display());
        }
    }
}

/// Deletes, inserts, overwrites or duplicates a few byte ranges of `bytes`.
fn mutate(mut bytes: Vec<u8>, edits: &[(u8, prop::sample::Index, prop::sample::Index, u8)]) -> Vec<u8> {
    for (kind, a, b, byte) in edits {
        if bytes.is_empty() {
            bytes.push(*byte);
            continue;
        }
        let i = a.index(bytes.len());
        let j = (i + b.index(bytes.len() - i).min(40)).min(bytes.len());
        match kind % 4 {
            0 => {
                bytes.drain(i..j);
            }
            1 => bytes.insert(i, *byte),
            2 => bytes[i] = *byte,
            _ => {
                let slice = bytes[i..j].to_vec();
                bytes.splice(i..i, slice);
            }
        }
    }
    bytes
}

fn edits() -> impl Strategy<Value = Vec<(u8, prop::sample::Index, prop::sample::Index, u8)>> {
    prop::collection::vec(
        (
            any::<u8>(),
            any::<prop::sample::Index>(),
            any::<prop::sample::Index>(),
            any::<u8>(),
        ),
        1..8,
    )
}

/// 256 cases per property, or `PROPTEST_CASES`.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(256)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), .. ProptestConfig::default() })]

    #[test]
    fn random_bytes_are_handled(target in 0..TARGETS.len(), bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        (TARGETS[target].1)(&bytes);
    }

    #[test]
    fn mutated_trace_seeds_are_handled(which in any::<prop::sample::Index>(), edits in edits()) {
        let s = seeds("trace");
        entry::trace(&mutate(which.get(&s).clone(), &edits));
    }

    #[test]
    fn mutated_plan_seeds_are_handled(which in any::<prop::sample::Index>(), edits in edits()) {
        let s = seeds("plan");
        entry::plan(&mutate(which.get(&s).clone(), &edits));
    }

    #[test]
    fn mutated_crazyflie_seeds_are_handled(which in any::<prop::sample::Index>(), edits in edits()) {
        let s = seeds("crazyflie");
        entry::crazyflie(&mutate(which.get(&s).clone(), &edits));
    }

    #[test]
    fn mutated_starts_seeds_are_handled(which in any::<prop::sample::Index>(), edits in edits()) {
        let s = seeds("starts");
        entry::starts(&mutate(which.get(&s).clone(), &edits));
    }
}
