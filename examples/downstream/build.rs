//! Compiles the crate's missions with `stlc::build`, plus, for the differential tests, every
//! example mission of the repository at a small fleet size and a fixed list of random missions.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // The crate's own missions: the common case.
    if let Err(e) = stlc::build::compile_missions(&[
        "missions/reach_avoid_small.fbl",
        "missions/patrol_pair.fbl",
        "missions/planar_pair.fbl",
    ]) {
        fail(e);
    }
    // A mission importing the lab's own modules from an include folder: Cargo reruns this
    // script when the mission or any module it reaches changes (`tests/rerun.rs` checks).
    if let Err(e) = stlc::build::Config::new()
        .include("modules")
        .compile(&["missions/arena_visit.fbl"])
    {
        fail(e);
    }
    // The repository's examples at small fleet sizes (tests only).
    let examples: &[(&str, &[(&str, &str)])] = &[
        ("reach_avoid", &[("D", "2")]),
        ("multi_mission", &[("D", "2")]),
        ("corridor", &[("n", "1")]),
        ("package_delivery", &[("couriers_n", "1")]),
        ("surveillance_loop", &[]),
        ("keys_doors_2d", &[]),
        ("stepping_stones", &[]),
        ("planar_fleet", &[]),
    ];
    for (name, params) in examples {
        let mut c = stlc::build::Config::new();
        for (k, v) in *params {
            c.set_param(*k, *v);
        }
        if let Err(e) = c.compile(&[format!("../{name}.fbl")]) {
            fail(e);
        }
    }
    // Benchmark sizes of reach-avoid (D = 1, 4, 16) and multi-mission (D = 8), under their own stems.
    let bench_dir = out.join("bench");
    std::fs::create_dir_all(&bench_dir).expect("create OUT_DIR/bench");
    for (stem, src, d) in [
        ("ra_d1", "../reach_avoid.fbl", "1"),
        ("ra_d4", "../reach_avoid.fbl", "4"),
        ("ra_d16", "../reach_avoid.fbl", "16"),
        ("mm_d8", "../multi_mission.fbl", "8"),
    ] {
        let copy = bench_dir.join(format!("{stem}.fbl"));
        write_if_changed(&copy, &std::fs::read_to_string(src).expect("read example"));
        let mut c = stlc::build::Config::new();
        c.set_param("D", d).emit_rerun_directives(false);
        if let Err(e) = c.compile(&[&copy]) {
            fail(e);
        }
    }
    println!("cargo::rerun-if-changed=../reach_avoid.fbl");
    println!("cargo::rerun-if-changed=../multi_mission.fbl");
    println!("cargo::rerun-if-changed=build.rs");
    random_missions(&out);
}

fn fail(e: stlc::build::Error) -> ! {
    eprintln!("{e}");
    std::process::exit(1);
}

fn write_if_changed(path: &Path, text: &str) {
    if std::fs::read_to_string(path).is_ok_and(|t| t == text) {
        return;
    }
    std::fs::write(path, text).expect("write OUT_DIR file");
}

/// Random missions from a fixed seed list, for the differential tests: `OUT_DIR/random/*.fbl`,
/// their generated modules, and `OUT_DIR/random.rs` tying each text to its constructor.
fn random_missions(out: &Path) {
    let dir = out.join("random");
    std::fs::create_dir_all(&dir).expect("create OUT_DIR/random");
    let mut table = String::new();
    let mut entries = Vec::new();
    for seed in 0..RANDOM_MISSIONS {
        // Retry with derived seeds until the mission compiles (some random formulas fold to a
        // constant or read past the plan); the sequence is deterministic.
        let mut attempt = 0u64;
        loop {
            let stem = format!("rand_{seed}");
            let text = random_mission(&stem, seed * 1000 + attempt);
            let path = dir.join(format!("{stem}.fbl"));
            write_if_changed(&path, &text);
            let mut c = stlc::build::Config::new();
            c.emit_rerun_directives(false);
            match c.compile(&[&path]) {
                Ok(_) => break,
                Err(_) if attempt < 50 => attempt += 1,
                Err(e) => fail(e),
            }
        }
        entries.push(seed);
    }
    for s in &entries {
        writeln!(table, "include!(concat!(env!(\"OUT_DIR\"), \"/stlc/rand_{s}.rs\"));").unwrap();
    }
    table.push_str("/// (mission text, generated specification) per random mission.\n");
    table.push_str(
        "pub fn random_missions() -> Vec<(&'static str, Box<dyn ::stlc_runtime::spec::Specification>)> {\n    vec![\n",
    );
    for s in &entries {
        writeln!(
            table,
            "        (include_str!(concat!(env!(\"OUT_DIR\"), \"/random/rand_{s}.fbl\")), Box::new(rand_{s}::Mission::new())),"
        )
        .unwrap();
    }
    table.push_str("    ]\n}\n");
    write_if_changed(&out.join("random.rs"), &table);
}

const RANDOM_MISSIONS: u64 = 24;

/// SplitMix64: a fixed, dependency-free generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn random_mission(name: &str, seed: u64) -> String {
    let mut r = Rng(seed ^ 0x5eed);
    let drones = 1 + r.below(3);
    // Both smoothing modes, and explicit as well as compiler-chosen sharpness.
    let smoothing = ["", "\n  smoothing = lse(k: 30)", "\n  smoothing = sound(k: 50)"][r.below(3) as usize];
    let mut f = String::new();
    formula(&mut r, drones, 3, &mut f);
    format!(
        "mission {name}\n\n\
         world box(x: [-3, 3], y: [-3, 3], z: [0, 3])\n\
         region r0 = box(x: [-1, 1], y: [0.5, 2], z: [0.5, 1.5])\n\
         region r1 = ball(center: (1, -1, 1), radius: 0.8 m)\n\
         region r2 = polytope(x >= -2, x <= 0.5, y - 0.5 * x <= 0.6, y >= -1.5, z <= 2)\n\
         region r3 = box(x: [-2, 0], y: [-2, -0.5])\n\
         region r4 = cylinder(center: (0.5, 1), radius: 0.7 m, z: [0.5, 2])\n\
         region r5 = prism(points: [(-1, -1), (1, -1.5), (2, 0), (0, 1)])\n\
         region r6 = cylinder(center: (-1.5, 1.5), radius: 0.5 m)\n\
         region pads = [r0, r3, r4]\n\
         regions others = {{r1, r5, r6}}\n\n\
         fleet drones[{drones}] {{ vmax = 1 m/s  amax = 2 m/s^2 }}\n\n\
         plan {{\n  horizon = 8 s\n  waypoint_period = 1 s\n  sample_period = 100 ms\n  motion = free_velocity{smoothing}\n}}\n\n\
         spec = {f}\n"
    )
}

fn interval(r: &mut Rng) -> String {
    let a = r.below(4) as f64 * 0.5;
    let b = a + 0.3 + r.below(4) as f64 * 0.4;
    let (l, h) = match r.below(4) {
        0 => ("(", "]"),
        1 => ("[", ")"),
        _ => ("[", "]"),
    };
    format!("{l}{a}, {b}{h}")
}

fn formula(r: &mut Rng, drones: u64, depth: u32, out: &mut String) {
    let d = |r: &mut Rng| format!("drones[{}]", r.below(drones));
    if depth == 0 || r.below(5) == 0 {
        let s = match r.below(16) {
            0 => format!("({} in r0)", d(r)),
            1 => format!("!({} in r1)", d(r)),
            2 => format!("({} in r2)", d(r)),
            3 if drones > 1 => {
                let i = r.below(drones);
                let j = (i + 1 + r.below(drones - 1)) % drones;
                format!("dist(drones[{i}], drones[{j}]) >= 0.4 m")
            }
            4 => format!("dist({}, (0.5, -0.5, 1)) >= 0.7 m", d(r)),
            5 => format!("{}.vx <= 0.5 m/s", d(r)),
            6 => format!("{}.z >= 0.8 m", d(r)),
            // Planar box, cylinder with and without a z range, prism.
            8 => format!("({} in r3)", d(r)),
            9 => format!("!({} in r4)", d(r)),
            10 => format!("({} in r5)", d(r)),
            11 => format!("!({} in r6)", d(r)),
            // Region sets: any(), quantifiers over an array and a set, with a filter.
            12 => format!("({} in any(pads))", d(r)),
            13 => format!("(exists r in pads: ({} in r))", d(r)),
            14 => format!("(forall r in others: !({} in r))", d(r)),
            15 => format!("(exists r in others, r != r1: ({} in r))", d(r)),
            _ => format!("({} in r1)", d(r)),
        };
        out.push_str(&s);
        return;
    }
    let sub = |r: &mut Rng, out: &mut String| {
        out.push('(');
        formula(r, drones, depth - 1, out);
        out.push(')');
    };
    match r.below(7) {
        0 => {
            sub(r, out);
            out.push_str(" && ");
            sub(r, out);
        }
        1 => {
            sub(r, out);
            out.push_str(" || ");
            sub(r, out);
        }
        2 => {
            out.push('!');
            sub(r, out);
        }
        3 => {
            out.push_str(&format!("always{} ", interval(r)));
            sub(r, out);
        }
        4 => {
            out.push_str(&format!("eventually{} ", interval(r)));
            sub(r, out);
        }
        5 => {
            sub(r, out);
            out.push_str(&format!(" until{} ", interval(r)));
            sub(r, out);
        }
        _ => {
            sub(r, out);
            out.push_str(" -> ");
            sub(r, out);
        }
    }
}
