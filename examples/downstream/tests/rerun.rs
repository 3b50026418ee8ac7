//! `build.rs` rerun directives: Cargo reruns the build script when a mission or any local
//! module it imports changes, so the script must have printed `cargo::rerun-if-changed` for
//! each. Cargo keeps what the script printed next to `OUT_DIR`, in `output`: this reads it.

use std::path::Path;

fn build_script_output() -> String {
    let out_dir = Path::new(env!("OUT_DIR"));
    let output = out_dir.parent().expect("OUT_DIR has a parent").join("output");
    std::fs::read_to_string(&output).unwrap_or_else(|e| panic!("{}: {e}", output.display()))
}

fn reruns(output: &str) -> Vec<&str> {
    output
        .lines()
        .filter_map(|l| {
            l.strip_prefix("cargo::rerun-if-changed=")
                .or_else(|| l.strip_prefix("cargo:rerun-if-changed="))
        })
        .collect()
}

#[test]
fn every_imported_module_is_a_rerun_trigger() {
    let output = build_script_output();
    let files = reruns(&output);
    // The mission, the module it imports, and the module that one imports (transitively).
    for expected in [
        "missions/arena_visit.fbl",
        "modules/lab/arena.fbl",
        "modules/lab/column.fbl",
    ] {
        assert!(
            files.iter().any(|f| Path::new(f) == Path::new(expected)),
            "no rerun directive for {expected}; the script printed:\n{output}"
        );
    }
    // Every trigger names a file that exists (a typo would make Cargo rerun on every build).
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in &files {
        assert!(dir.join(f).exists(), "rerun directive for a missing file: {f}");
    }
    // The standard library is embedded in the compiler: never a rerun trigger.
    assert!(!files.iter().any(|f| f.contains("std")), "{files:?}");
}
