//! Resource limits and the check-time feasibility analysis, through the command line and the
//! library: `--limit`, `plan-too-long`, `memory-limit`, `trace-too-long`, what t = 0 requires
//! of the starts (declared, given, random), and the feasibility analysis's robustness at a
//! start against the reference evaluator.

use std::path::PathBuf;
use std::process::{Command, Output};
use stlc::check::InitialConditions;
use stlc::planning::{PlanningError, Starts, start_positions};
use stlc_runtime::optimize::SplitMix64;
use stlc_runtime::spec::Samples;

fn stlc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .expect("cannot run stlc")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stlc-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

const LONG: &str = "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])
region goal = box(x: [1.5, 2], y: [1.5, 2], z: [0.5, 1])
fleet drones[1] { vmax = 1 m/s  amax = 2 m/s^2 }
spec = eventually[0, 1e6] (drones[0] in goal)
";

#[test]
fn a_plan_beyond_the_limits_is_a_located_error_and_the_limits_can_be_raised() {
    let p = temp_file("long.fbl", LONG.as_bytes());
    let out = stlc(&["check", p.to_str().unwrap(), "--color", "never"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stdout));
    let e = text(&out.stderr);
    assert!(
        e.contains("error[plan-too-long]") && e.contains("long.fbl:4:18") && e.contains("--limit segments=1000000"),
        "{e}"
    );
    // Raised, the check passes (20,000,001 samples per drone) …
    let raised = ["--limit", "segments=1e6", "--limit", "samples=2.1e7"];
    let out = stlc(&[&["check", p.to_str().unwrap()][..], &raised].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("20000001 samples per drone"),
        "{}",
        text(&out.stdout)
    );
    // … and planning stops at the memory estimate instead of allocating it.
    let out = stlc(
        &[
            &["plan", p.to_str().unwrap(), "--random-starts", "1", "--color", "never"][..],
            &raised,
        ]
        .concat(),
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stdout));
    let e = text(&out.stderr);
    assert!(e.contains("error[memory-limit]") && e.contains("long.fbl:4:8"), "{e}");
}

#[test]
fn bad_limit_flags_are_usage_errors() {
    for (flag, says) in [
        ("sample=5", "did you mean `samples`"),
        ("samples=lots", "cannot read `lots`"),
        ("memory=0", "between 1 and"),
        ("samples", "expected NAME=VALUE"),
    ] {
        let out = stlc(&["check", "examples/reach_avoid.fbl", "--limit", flag]);
        assert_eq!(out.status.code(), Some(2), "{flag}");
        assert!(text(&out.stderr).contains(says), "{flag}: {}", text(&out.stderr));
    }
}

/// The memory limit covers the evaluators (one per planner worker) and the planner's own rows,
/// whose estimate grows with the segments: both are stopped before planning.
#[test]
fn plans_beyond_the_memory_limit_are_stopped_before_planning() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let reach_avoid = std::fs::read_to_string(root.join("examples/reach_avoid.fbl")).unwrap();
    assert!(reach_avoid.contains("let T = 6 s"));
    let long = temp_file(
        "long_reach_avoid.fbl",
        reach_avoid.replace("let T = 6 s", "let T = 80000 s").as_bytes(),
    );
    let started = std::time::Instant::now();
    for (mission, extra) in [
        (long.to_str().unwrap(), &[][..]),
        ("examples/reach_avoid.fbl", &["--limit", "memory=128KiB"][..]),
    ] {
        let args = [
            &["plan", mission, "--random-starts", "1", "--message-format", "json"][..],
            extra,
        ]
        .concat();
        let out = stlc(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", text(&out.stdout));
        let line = text(&out.stderr);
        let d: serde_json::Value = serde_json::from_str(line.lines().next().unwrap()).unwrap();
        assert_eq!(d["code"], "memory-limit", "{line}");
        assert!(d["help"][0].as_str().unwrap().contains("--limit memory="), "{line}");
    }
    // Nothing was planned: the answers come at once.
    assert!(started.elapsed().as_secs() < 60);
    // Raised, the same limit lets the small mission plan.
    let out = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--random-starts",
        "1",
        "--limit",
        "memory=64MiB",
    ]);
    assert!(
        out.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}",
        text(&out.stderr)
    );
}

fn hover_trace(rows: usize) -> String {
    let mut s = String::from("t,drones[0].x,drones[0].y,drones[0].z\n");
    for i in 0..rows {
        s += &format!("{},1.75,1.75,0.75\n", i as f64 * 0.05);
    }
    s
}

#[test]
fn traces_beyond_the_row_limit_are_rejected_at_the_first_extra_row() {
    let m = temp_file(
        "hover.fbl",
        b"world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nregion goal = box(x: [1.5, 2], y: [1.5, 2], z: [0.5, 1])\nfleet drones[1] { vmax = 1 m/s  amax = 2 m/s^2 }\nspec = always[0, 1] (drones[0] in goal)\n",
    );
    let t = temp_file("hover.csv", hover_trace(30).as_bytes());
    let (m, t) = (m.to_str().unwrap(), t.to_str().unwrap());
    let out = stlc(&["eval", m, "--trace", t, "--limit", "trace-rows=25", "--color", "never"]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(
        e.contains("error[trace-too-long]") && e.contains("hover.csv:27:1"),
        "{e}"
    );
    assert!(e.contains("--limit trace-rows=30"), "{e}");
    let out = stlc(&["eval", m, "--trace", t, "--limit", "memory=1KiB", "--color", "never"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("error[memory-limit]"),
        "{}",
        text(&out.stderr)
    );
    let out = stlc(&["eval", m, "--trace", t]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

#[test]
fn starts_that_violate_the_mission_at_t0_are_located_errors() {
    // The surveillance loop keeps every scout in 0.5 m ≤ z ≤ 2.5 m from t = 0.
    let starts = temp_file(
        "high.json",
        br#"{"scouts[0]": [-3, -3, 1.0],
  "scouts[1]": [3, 3, 2.8]}"#,
    );
    let out = stlc(&[
        "plan",
        "examples/surveillance_loop.fbl",
        "--starts",
        starts.to_str().unwrap(),
        "--color",
        "never",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stdout));
    let e = text(&out.stderr);
    assert!(e.contains("error[start-violates-spec]"), "{e}");
    assert!(e.contains("the start of scouts[1] violates"), "{e}");
    assert!(e.contains("stay_in.fbl") || e.contains("surveillance_loop.fbl"), "{e}");
    assert!(e.contains("high.json:2:3"), "the starts file entry is labelled: {e}");
}

fn front(path: &str) -> (stlc::passes::Compiled, stlc::check::formula::Mission) {
    let mut f =
        stlc::driver::check_path(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(path), &[]).unwrap();
    let c = f.compile().expect("the example compiles");
    (c, f.mission.unwrap())
}

#[test]
fn random_starts_respect_what_the_mission_requires_at_t0() {
    let (c, m) = front("examples/surveillance_loop.fbl");
    let init = InitialConditions::of(&m);
    assert!(!init.literals.is_empty());
    // The band, shrunk by the strictification margin v̄·dt'/2 = 1.5·0.05/2.
    let boxes = init.start_boxes(&m);
    let b = boxes[0].expect("the altitude band bounds the start");
    assert!(
        (b.lo[2] - 0.5375).abs() < 1e-12 && (b.hi[2] - 2.4625).abs() < 1e-12,
        "{b:?}"
    );
    // Seeds 1 and 4 used to start above the band; no seed may now.
    for seed in 0..20 {
        let p = start_positions(&c, &m, &Starts::Random(seed)).unwrap();
        for s in &p {
            assert!((0.5375..=2.4625).contains(&s[2]), "seed {seed}: {p:?}");
        }
        assert!(init.violation(&p).is_none());
    }
    // Given starts are checked too.
    let high = vec![[-3.0, -3.0, 1.0], [3.0, 3.0, 2.8]];
    match start_positions(&c, &m, &Starts::Given(high)) {
        Err(PlanningError::StartViolatesSpec { drones, value, .. }) => {
            assert_eq!(drones, ["scouts[1]"]);
            assert!(value < 0.0);
        }
        other => panic!("{other:?}"),
    }
}

/// `(d.z <= 1) until[0, 8] (d in inspect)` holds at t = 0 when the drone starts in `inspect`,
/// so φ requires neither side there; φ_s's until window starts one sample later and
/// reads its left side from t = 0 on, so no plan from a start above 1 m can be certified.
/// Random starts (outside every region) must be drawn below it; seeds 1 and 2 were not.
#[test]
fn random_starts_meet_what_the_certificate_requires_at_t0() {
    let path = temp_file(
        "until_low.fbl",
        b"world box(x: [0, 10], y: [0, 10], z: [0, 3])
region inspect = box(x: [6, 7], y: [6, 7], z: [0.4, 0.9])
fleet uav { vmax = 1 m/s  amax = 2 m/s^2  start = (1, 1, 0.6) }
spec = ((uav.z <= 1) until[0, 8] (uav in inspect)) && always[0, 16] (uav.z >= 0.3)
",
    );
    let (c, m) = front(path.to_str().unwrap());
    let exact = InitialConditions::of(&m);
    let strict = InitialConditions::for_certificate(&m);
    assert_eq!(exact.literals.len(), 1, "{:?}", exact.literals);
    assert_eq!(strict.literals.len(), 2, "{:?}", strict.literals);
    let b = strict.start_boxes(&m)[0].expect("both bounds box the start");
    assert!(
        (b.lo[2] - 0.325).abs() < 1e-12 && (b.hi[2] - 0.975).abs() < 1e-12,
        "{b:?}"
    );
    for seed in 0..20 {
        let p = start_positions(&c, &m, &Starts::Random(seed)).unwrap();
        assert!((0.325..=0.975).contains(&p[0][2]), "seed {seed}: {p:?}");
        assert!(strict.violation(&p).is_none());
    }
}

/// The feasibility analysis computes a literal's robustness at a start by itself; it must
/// agree with the reference evaluator on a one-sample trace, for every kind of predicate, both
/// polarities, at random points.
#[test]
fn robustness_at_rest_agrees_with_the_evaluator() {
    let preds = [
        "d[0] in box(x: [-1, 1.5], y: [0, 1], z: [0.5, 1.5])",
        "d[0] in ball(center: (0.5, -0.5, 1), radius: 0.8)",
        "d[0] in polytope(x + y <= 1, z >= 0.3, x - 2 * z >= -2)",
        "dist(d[0], d[1]) >= 0.7",
        "dist(d[0], (1, 1, 1)) <= 1.2",
        "d[0].x - 0.5 * d[1].z >= 0.1",
    ];
    let mut rng = SplitMix64::new(7);
    for pred in preds {
        for negated in [false, true] {
            let spec = if negated {
                format!("!({pred})")
            } else {
                pred.to_string()
            };
            let src = format!(
                "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nfleet d[2] {{ vmax = 1 m/s  amax = 2 m/s^2 }}\nspec = {spec}\n"
            );
            let mut f = stlc::driver::check_bytes("p.fbl", src.as_bytes(), &[]);
            let c = f.compile().unwrap_or_else(|| panic!("{spec}: {:?}", f.diagnostics));
            let m = f.mission.unwrap();
            let init = InitialConditions::of(&m);
            assert_eq!(init.literals.len(), 1, "{spec}");
            let mut ev = stlc::eval::Evaluator::new(&c);
            for _ in 0..50 {
                let p: Vec<[f64; 3]> = (0..2)
                    .map(|_| [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(0.0, 2.0)])
                    .collect();
                let pos: Vec<f64> = p.iter().flatten().copied().collect();
                let rho = ev.robustness_on(Samples { pos: &pos, vel: &[] }, 1).unwrap();
                let ours = init.literals[0].value_at_rest(&p);
                assert!(
                    (rho - ours).abs() < 1e-9,
                    "{spec} at {p:?}: evaluator {rho}, analysis {ours}"
                );
            }
        }
    }
}

/// A valid plan file whose horizon is 10¹² s: sampling it for `export --format csv` used to ask
/// for 24 PB (an abort), and `fly --sim` and `export --format stream` for as many steps (a
/// hang). Each is now `plan-too-long` before anything is sampled.
#[test]
fn plan_files_that_would_sample_beyond_the_limit_are_rejected_first() {
    let mission = temp_file(
        "one.fbl",
        b"world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nregion goal = box(x: [0.5, 1], y: [-0.25, 0.25], z: [0.5, 1])\nfleet drones[1] { vmax = 1 m/s  amax = 2 m/s^2 }\nspec = eventually[0, 2] (drones[0] in goal)\n",
    );
    let planned = mission.with_extension("plan.json");
    let out = stlc(&[
        "plan",
        mission.to_str().unwrap(),
        "--random-starts",
        "1",
        "-o",
        planned.to_str().unwrap(),
    ]);
    assert!(
        out.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}",
        text(&out.stderr)
    );
    let mut p: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&planned).unwrap()).unwrap();
    // One piece holding the start for 10^12 s, at the plan's 1 kHz sample period.
    let start = p["drones"][0]["start"].clone();
    let hold = |c: &serde_json::Value| serde_json::json!([c, 0, 0, 0, 0, 0]);
    p["horizon"] = 1e12.into();
    p["waypoint_period"] = 1e12.into();
    p["sample_period"] = 1e-3.into();
    let d = &mut p["drones"][0];
    d["pieces"] = serde_json::json!([{
        "duration": 1e12, "x": hold(&start[0]), "y": hold(&start[1]), "z": hold(&start[2])
    }]);
    d["waypoints"] = serde_json::json!([start, start]);
    d["velocities"] = serde_json::json!([[0, 0, 0], [0, 0, 0]]);
    let huge = temp_file("huge.plan.json", p.to_string().as_bytes());
    let dir = huge.with_extension("out");
    let (h, o) = (huge.to_str().unwrap(), dir.to_str().unwrap());
    for args in [
        &["export", h, "--format", "csv", "--out", o][..],
        &["export", h, "--format", "stream", "--out", o],
        &["fly", h, "--sim"],
    ] {
        let out = stlc(&[args, &["--color", "never"]].concat());
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", text(&out.stderr));
        let e = text(&out.stderr);
        assert!(
            e.contains("error[plan-too-long]") && e.contains("samples per drone"),
            "{args:?}: {e}"
        );
    }
    assert!(!dir.exists(), "nothing was written");
    // The simulator flies the script around a short plan too: a 10^6 s hover is 10^9 physics
    // steps, which ran for minutes (the check allowed a fixed minute for the script).
    let (ok, out_dir) = (planned.to_str().unwrap(), dir.to_str().unwrap());
    let out = stlc(&["fly", ok, "--sim", "--hover", "1e6", "--color", "never"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let e = text(&out.stderr);
    assert!(
        e.contains("error[plan-too-long]") && e.contains("and its 1000006 s of take-off, go-to, hover and landing"),
        "{e}"
    );
    // A stream sends setpoints over the plan only, so the same hover exports.
    let out = stlc(&["export", ok, "--format", "stream", "--hover", "1e6", "--out", out_dir]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

/// `stlc eval` needs max(hrz(φ), hrz(φ_s)) + 1 rows, as its help and `docs/semantics.md` §6 say:
/// `always[0, 1]` reads 21 samples, its strictified window 22.
#[test]
fn eval_needs_the_strictified_horizon_plus_one_rows() {
    let m = temp_file(
        "rows.fbl",
        b"world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nregion goal = box(x: [1.5, 2], y: [1.5, 2], z: [0.5, 1])\nfleet drones[1] { vmax = 1 m/s  amax = 2 m/s^2 }\nplan { horizon = 2 s }\nspec = always[0, 1] (drones[0] in goal)\n",
    );
    let check = stlc(&["check", m.to_str().unwrap()]);
    assert!(
        text(&check.stdout).contains("horizon: φ 1 s (20 samples), φ_s 1.05 s (21 samples)"),
        "{}",
        text(&check.stdout)
    );
    let short = temp_file("rows21.csv", hover_trace(21).as_bytes());
    let out = stlc(&[
        "eval",
        m.to_str().unwrap(),
        "--trace",
        short.to_str().unwrap(),
        "--color",
        "never",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(e.contains("error[trace-too-short]") && e.contains("22"), "{e}");
    let enough = temp_file("rows22.csv", hover_trace(22).as_bytes());
    let out = stlc(&["eval", m.to_str().unwrap(), "--trace", enough.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

/// Plan-end clipping at every depth: `always[0, 1] always[0, 1] p` without a `plan` block gets
/// the 2 s plan it needs, like `always[0, 2] p`, instead of `horizon-exceeds-plan` at 2.1 s.
#[test]
fn nested_always_windows_fit_the_plan_they_need() {
    for spec in [
        "always[0, 1] always[0, 1] (drones[0].x >= 0.5)",
        "always[0, 2] (drones[0].x >= 0.5)",
    ] {
        let m = temp_file(
            "nested.fbl",
            format!("world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nfleet drones[1] {{ vmax = 1 m/s  amax = 2 m/s^2 }}\nspec = {spec}\n").as_bytes(),
        );
        let out = stlc(&["check", m.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{spec}: {}", text(&out.stderr));
        assert!(
            text(&out.stdout).contains("plan: 2 s = N 2 segments"),
            "{spec}: {}",
            text(&out.stdout)
        );
    }
}
