//! The `stlc` command line: exit codes, summaries, emitted output, output files, messages and
//! hostile inputs.

use std::path::PathBuf;
use std::process::{Command, Output};

fn stlc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("cannot run stlc")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stlc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stlc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn check_prints_a_summary_and_succeeds() {
    let out = stlc(&["check", "examples/reach_avoid.fbl", "--set", "D=3"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    for needle in ["reach_avoid", "drones", "predicates", "formula", "horizon"] {
        assert!(s.contains(needle), "summary lacks `{needle}`:\n{s}");
    }
}

#[test]
fn every_example_checks_from_the_command_line() {
    for entry in std::fs::read_dir(root().join("examples")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "fbl") {
            let out = stlc(&["check", p.to_str().unwrap()]);
            assert_eq!(out.status.code(), Some(0), "{}: {}", p.display(), text(&out.stderr));
        }
    }
}

#[test]
fn emit_ast_prints_the_elaborated_formula() {
    for args in [
        &["examples/reach_avoid.fbl", "--emit", "ast", "--set", "D=2"][..],
        &["check", "examples/reach_avoid.fbl", "--emit", "ast", "--set", "D=2"],
    ] {
        let out = stlc(args);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let s = text(&out.stdout);
        assert!(s.contains("dist(drones[0], drones[1]) >= 0.1"), "{s}");
        assert!(s.contains("eventually[0, 6] (drones[1] in goal)"), "{s}");
    }
}

#[test]
fn errors_exit_1_with_located_diagnostics() {
    let p = temp_file("bad.fbl", b"world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nfleet d[2] { vmax = 1 m/s amax = 2 m/s^2 }\nspec = forall a in d: always[0, 6 m] (a.z >= 1)\n");
    let out = stlc(&["check", p.to_str().unwrap(), "--color", "never"]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(e.contains("error[unit-mismatch]") && e.contains("bad.fbl:3:"), "{e}");
}

#[test]
fn json_message_format_is_one_object_per_line() {
    let p = temp_file("bad2.fbl", b"world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nfleet d[2] { vmax = 1 m/s amax = 2 m/s^2 }\nregion goal = box(x: [1, 2], y: [1, 2], z: [0, 1])\nspec = forall a in d: eventually[0, 5] (a in gaol)\n");
    let out = stlc(&["check", p.to_str().unwrap(), "--message-format", "json"]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    let first: serde_json::Value = serde_json::from_str(e.lines().next().unwrap()).unwrap();
    assert_eq!(first["code"], "unknown-name");
    assert_eq!(first["severity"], "error");
    assert_eq!(first["spans"][0]["line_start"], 4);
    assert_eq!(first["help"][0], "did you mean `goal`?");
}

#[test]
fn io_and_usage_errors_exit_2() {
    assert_eq!(stlc(&["check", "no/such/file.fbl"]).status.code(), Some(2));
    assert_eq!(stlc(&["check", "examples"]).status.code(), Some(2));
    assert_eq!(stlc(&[]).status.code(), Some(2));
    assert_eq!(
        stlc(&["check", "examples/reach_avoid.fbl", "--set", "novalue"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(stlc(&["examples/reach_avoid.fbl"]).status.code(), Some(2));
    let help = stlc(&["check", "--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(text(&help.stdout).contains("--set"));
}

#[test]
fn hostile_inputs_get_diagnostics_not_crashes() {
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.fbl", vec![], "missing-item"),
        ("binary.fbl", vec![b'w', 0xff, 0xfe, b'\n'], "invalid-utf8"),
        ("parens.fbl", "(".repeat(100_000).into_bytes(), "nesting-too-deep"),
        (
            "nots.fbl",
            format!("spec = {}true", "!".repeat(100_000)).into_bytes(),
            "nesting-too-deep",
        ),
        (
            "ands.fbl",
            format!("spec = true{}", " && true".repeat(100_000)).into_bytes(),
            "error[",
        ),
    ];
    for (name, bytes, code) in cases {
        let p = temp_file(name, &bytes);
        let out = stlc(&["check", p.to_str().unwrap(), "--color", "never"]);
        assert_eq!(out.status.code(), Some(1), "{name}: {}", text(&out.stderr));
        assert!(text(&out.stderr).contains(code), "{name}: {}", text(&out.stderr));
    }
    let out = stlc(&["check", "examples/reach_avoid.fbl", "--set", "D=100000"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("fleet-too-large"));
}

fn hover_trace(rows: usize, p: [f64; 3]) -> String {
    let mut s = String::from("t,drones[0].x,drones[0].y,drones[0].z\n");
    for i in 0..rows {
        s += &format!("{},{},{},{}\n", i as f64 * 0.05, p[0], p[1], p[2]);
    }
    s
}

#[test]
fn eval_reports_robustness_as_json() {
    let trace = temp_file("hover.csv", hover_trace(121, [1.75, 1.75, 0.75]).as_bytes());
    let out = stlc(&[
        "eval",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "robustness",
        "strict_robustness",
        "smooth_robustness",
        "satisfied",
        "critical",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}` in {v}");
    }
    // Hovering at the goal centre: the goal depth (0.25 m) decides, and φ holds.
    assert!((v["robustness"].as_f64().unwrap() - 0.25).abs() < 1e-9, "{v}");
    assert_eq!(v["satisfied"], true);
    let human = stlc(&[
        "eval",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert_eq!(human.status.code(), Some(0));
    // The deciding predicate is in the standard library's template, not in the mission file:
    // its location names the file (it once said only "line 5, column 51").
    assert!(
        text(&human.stdout).contains("= +0.250000 at t = 0 s (<std>/reach_avoid.fbl:5:"),
        "{}",
        text(&human.stdout)
    );
    assert_eq!(v["critical"]["span"]["path"], "<std>/reach_avoid.fbl", "{v}");
}

#[test]
fn eval_makes_no_continuous_claim_for_a_trace_that_breaks_the_speed_bound() {
    // Parked west of the obstacle for 1 s, then 3.5 m further east at once (70 m/s against
    // vmax 1): every sample is outside `unsafe`, the straight path between two of them is not.
    let mut s = String::from("t,drones[0].x,drones[0].y,drones[0].z\n");
    for i in 0..121 {
        let p = if i <= 20 { [-1.75, 0.0, 0.5] } else { [1.75, 1.75, 0.75] };
        s += &format!("{},{},{},{}\n", i as f64 * 0.05, p[0], p[1], p[2]);
    }
    let trace = temp_file("jump.csv", s.as_bytes());
    let args = [
        "eval",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--trace",
        trace.to_str().unwrap(),
    ];
    let out = stlc(&[&args[..], &["--json"]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The samples satisfy φ and even φ_s ...
    assert_eq!(v["satisfied"], true);
    assert!(v["strict_robustness"].as_f64().unwrap() > 0.0, "{v}");
    // ... but nothing follows for continuous time.
    assert_eq!(v["certified"], false, "{v}");
    assert_eq!(v["continuous_time"]["claimed"], false);
    assert_eq!(v["motion"]["within_bounds"], false);
    assert_eq!(v["motion"]["worst"]["drone"], "drones[0]");
    assert!(
        (v["motion"]["worst"]["value"].as_f64().unwrap() - 70.0).abs() < 1e-6,
        "{v}"
    );
    let human = text(&stlc(&args).stdout);
    assert!(human.contains("no continuous-time statement follows"), "{human}");
    assert!(human.contains("moves at 70.000 m/s along x"), "{human}");
    assert!(!human.contains("certified: the spline"), "{human}");
    // Hovering in the goal respects the bounds: the claim is made, with its assumption.
    let hover = temp_file("hover2.csv", hover_trace(121, [1.75, 1.75, 0.75]).as_bytes());
    let out = stlc(&[
        "eval",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--trace",
        hover.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["certified"], true);
    assert_eq!(v["continuous_time"]["claimed"], true);
    assert!(v["continuous_time"]["assumption"].as_str().unwrap().contains("vmax"));
    // Margins: per conjunct (□¬unsafe, ◇goal) and per drone, in JSON and on stdout.
    assert_eq!(v["margins"]["conjuncts"].as_array().unwrap().len(), 2, "{v}");
    assert_eq!(v["margins"]["drones"][0]["drone"], "drones[0]");
    let row = &v["margins"]["conjuncts"][1];
    assert!(
        row["call"]
            .as_str()
            .unwrap()
            .starts_with("reach_avoid(drones[0], goal, unsafe, T)"),
        "{row}"
    );
    assert!(row["call_site"]["line"].as_u64().is_some(), "{row}");
}

#[test]
fn eval_rejects_bad_traces_with_line_and_column() {
    let mut bad = hover_trace(121, [1.75, 1.75, 0.75]);
    bad = bad.replacen("0.1,1.75,1.75,0.75", "0.1,1.75,NaN,0.75", 1);
    let cases = [
        ("nan.csv", bad, "nan.csv:4:"),
        ("short.csv", hover_trace(10, [0.0, 0.0, 1.5]), "sample"),
        (
            "cols.csv",
            "t,drones[7].x,drones[7].y,drones[7].z\n0,0,0,0\n".to_string(),
            "drones[7]",
        ),
    ];
    for (name, body, needle) in cases {
        let p = temp_file(name, body.as_bytes());
        let out = stlc(&[
            "eval",
            "examples/reach_avoid.fbl",
            "--set",
            "D=1",
            "--trace",
            p.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(1), "{name}: {}", text(&out.stdout));
        assert!(text(&out.stderr).contains(needle), "{name}: {}", text(&out.stderr));
    }
}

#[test]
fn emit_ir_prints_both_formulas() {
    let out = stlc(&["examples/reach_avoid.fbl", "--emit", "ir", "--set", "D=2"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("// φ (") && s.contains("// φ_s"), "{s}");
}

#[test]
fn emit_ir_json_round_trips_into_the_library_types() {
    let out = stlc(&["examples/reach_avoid.fbl", "--emit", "ir", "--json", "--set", "D=2"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["version"], 1);
    assert!(
        doc["files"][0].as_str().unwrap().ends_with("reach_avoid.fbl"),
        "{}",
        doc["files"]
    );
    // Deserialising validates: both formulas are valid IRs.
    let phi: stlc::ir::Ir = serde_json::from_value(doc["phi"].clone()).unwrap();
    let phi_s: stlc::ir::Ir = serde_json::from_value(doc["phi_s"].clone()).unwrap();
    let origin: Vec<Option<usize>> = serde_json::from_value(doc["strict_origin"].clone()).unwrap();
    assert_eq!(origin.len(), phi_s.len());
    assert!(origin.iter().flatten().all(|&o| o < phi.len()));
    // The same IR the library compiles.
    let mut front = stlc::driver::check_path(
        &root().join("examples/reach_avoid.fbl"),
        &[stlc::check::Override {
            name: "D".into(),
            value: "2".into(),
        }],
    )
    .unwrap();
    let c = front.compile().unwrap();
    assert_eq!((phi, phi_s), (c.phi, c.phi_s));
    // `--json` belongs to `--emit ir`.
    let out = stlc(&["examples/reach_avoid.fbl", "--emit", "ast", "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
}

#[test]
fn plan_writes_a_certified_plan_json() {
    let out_path = std::env::temp_dir().join(format!("stlc-cli-{}-plan.json", std::process::id()));
    let out = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--random-starts",
        "3",
        "--mode",
        "boolean",
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}{}", text(&out.stdout), text(&out.stderr));
    assert!(text(&out.stdout).contains("certified"), "{}", text(&out.stdout));
    let plan: serde_json::Value = serde_json::from_slice(&std::fs::read(&out_path).unwrap()).unwrap();
    for key in [
        "mission",
        "params",
        "mode",
        "motion",
        "waypoint_period",
        "sample_period",
        "drones",
        "robustness",
        "solve_time_s",
    ] {
        assert!(plan.get(key).is_some(), "PLAN.json lacks `{key}`");
    }
    assert_eq!(plan["params"]["D"], 1);
    assert_eq!(plan["mode"], "boolean");
    let drone = &plan["drones"][0];
    assert_eq!(drone["name"], "drones[0]");
    assert_eq!(drone["waypoints"].as_array().unwrap().len(), 7);
    let piece = &drone["pieces"][0];
    assert_eq!(piece["x"].as_array().unwrap().len(), 6);
    assert_eq!(piece["duration"], 1.0);
    for key in ["smooth", "sampled", "strict", "continuous_lower_bound"] {
        assert!(
            plan["robustness"][key].as_f64().unwrap() > 0.0,
            "{key}: {}",
            plan["robustness"]
        );
    }
    // The dense-time check ran by default and agrees.
    assert_eq!(plan["verified"], true, "{}", plan["verification"]);
    assert_eq!(plan["verification"]["verdict"], "satisfied");
    let summary = text(&out.stdout);
    assert!(
        summary.contains("verification (dense time, on the pieces): SATISFIED"),
        "{summary}"
    );
    assert!(summary.contains("margins per conjunct"), "{summary}");
    // --no-verify skips it and says so in the file.
    let out = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--random-starts",
        "3",
        "--mode",
        "boolean",
        "--no-verify",
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let plan: serde_json::Value = serde_json::from_slice(&std::fs::read(&out_path).unwrap()).unwrap();
    assert!(plan["verified"].is_null() && plan["robustness"]["continuous_lower_bound"].is_null());
    assert!(!text(&out.stdout).contains("verification"));
}

#[test]
fn plan_reads_starts_files_and_rejects_bad_ones() {
    let good = temp_file(
        "starts.json",
        br#"{"drones[0]": [-1.5, -1.5, 1.5], "drones[1]": [-1.5, 1.5, 1.5]}"#,
    );
    let out = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=2",
        "--starts",
        good.to_str().unwrap(),
        "--mode",
        "boolean",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}{}", text(&out.stdout), text(&out.stderr));
    assert!(
        text(&out.stdout).contains("start (-1.50, -1.50, 1.50)"),
        "{}",
        text(&out.stdout)
    );
    let bad = temp_file("bad-starts.json", br#"{"drones[0]": [0, 0, 1], "drone[1]": [0, 0, 1]}"#);
    let out = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=2",
        "--starts",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("did you mean `drones[1]`"),
        "{}",
        text(&out.stderr)
    );
    // No starts declared in the mission, none given: a clear error.
    let out = stlc(&["plan", "examples/reach_avoid.fbl", "--set", "D=2"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("--random-starts"), "{}", text(&out.stderr));
}

#[test]
fn corridor_example_plans_from_its_starts_file() {
    let out = stlc(&[
        "plan",
        "examples/corridor.fbl",
        "--starts",
        "examples/corridor.starts.json",
        "--mode",
        "boolean",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}{}", text(&out.stdout), text(&out.stderr));
    assert!(text(&out.stdout).contains("certified"));
}

/// A mission the planner cannot satisfy: one drone, 3.5 m from the goal per axis, 1 s to get
/// there at 1 m/s. Planning it is fast and never certified.
const UNREACHABLE: &str = "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])
region goal = box(x: [1.5, 2], y: [1.5, 2], z: [0.5, 1])
fleet drones[1] { vmax = 1 m/s  amax = 2 m/s^2  start = (-1.5, -1.5, 1) }
spec = forall d in drones: eventually[0, 1] (d in goal)
";

/// A mission with a type error (exit 1 once read).
const BROKEN: &str = "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])
fleet d[1] { vmax = 1 m/s  amax = 2 m/s^2 }
spec = forall a in d: always[0, 6 m] (a.z >= 1)
";

#[test]
fn every_subcommand_uses_the_same_exit_codes() {
    let broken = temp_file("codes-broken.fbl", BROKEN.as_bytes());
    let broken = broken.to_str().unwrap();
    let unreachable = temp_file("codes-unreachable.fbl", UNREACHABLE.as_bytes());
    let unreachable = unreachable.to_str().unwrap();
    let inside = temp_file("codes-inside.csv", hover_trace(121, [1.75, 1.75, 0.75]).as_bytes());
    let outside = temp_file("codes-outside.csv", hover_trace(121, [0.0, 0.0, 1.5]).as_bytes());
    let bad_trace = temp_file("codes-bad.csv", b"t,drones[0].x\n");
    let ra = "examples/reach_avoid.fbl";
    let eval = |trace: &PathBuf| {
        stlc(&["eval", ra, "--set", "D=1", "--trace", trace.to_str().unwrap()])
            .status
            .code()
    };
    let cases: Vec<(Vec<&str>, i32)> = vec![
        // 0: success.
        (vec!["check", ra], 0),
        (vec![ra, "--emit", "ir"], 0),
        (
            vec!["plan", ra, "--set", "D=1", "--random-starts", "3", "--mode", "boolean"],
            0,
        ),
        // 1: errors in the mission or its inputs.
        (vec!["check", broken], 1),
        (vec![broken, "--emit", "rust"], 1),
        (vec!["plan", broken, "--random-starts", "1"], 1),
        (vec!["eval", broken, "--trace", "x.csv"], 1),
        // 2: usage or I/O.
        (vec!["check", "no/such/file.fbl"], 2),
        (vec!["plan", "no/such/file.fbl"], 2),
        (vec!["eval", ra, "--trace", "no/such/trace.csv"], 2),
        (vec!["plan", ra, "--starts", "no/such/starts.json"], 2),
        (vec!["check", ra, "--no-such-flag"], 2),
        (vec!["plan", ra, "--threads", "5000"], 2),
        // 3: the result was produced but is not certified.
        (vec!["plan", unreachable], 3),
    ];
    for (args, code) in &cases {
        let out = stlc(args);
        assert_eq!(out.status.code(), Some(*code), "stlc {args:?}: {}", text(&out.stderr));
    }
    assert_eq!(eval(&inside), Some(0), "a satisfying trace");
    assert_eq!(eval(&outside), Some(3), "a violating trace");
    assert_eq!(eval(&bad_trace), Some(1), "an invalid trace");
}

#[test]
fn every_help_lists_the_exit_codes() {
    for args in [
        &["--help"][..],
        &["check", "--help"],
        &["eval", "--help"],
        &["plan", "--help"],
        &["export", "--help"],
        &["verify", "--help"],
        &["render", "--help"],
        &["fly", "--help"],
    ] {
        let out = stlc(args);
        assert_eq!(out.status.code(), Some(0));
        let help = text(&out.stdout);
        for line in [
            "Exit codes",
            "0  success",
            "1  errors in the mission",
            "2  usage or I/O",
            "3  result written",
            "101  internal error",
        ] {
            assert!(help.contains(line), "`stlc {args:?}` lacks `{line}`:\n{help}");
        }
    }
}

/// Each subcommand is summarised by its own doc comment, in `stlc --help`'s list and atop its
/// own help (a doc comment once sat on the wrong variant: `verify` described flying and `fly`
/// showed an argument struct's comment).
#[test]
fn every_subcommand_is_described_by_its_own_summary() {
    let summaries = [
        ("check", "Check a mission"),
        ("eval", "Evaluate a recorded or simulated trajectory"),
        ("plan", "Plan trajectories"),
        ("export", "Export a plan for Crazyflies"),
        ("fly", "Fly a plan"),
        ("verify", "Verify a plan on its pieces in dense time"),
        ("render", "Draw a plan"),
    ];
    let top = text(&stlc(&["--help"]).stdout);
    for (name, summary) in summaries {
        let listed = top
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{name} ")))
            .unwrap_or_else(|| panic!("`stlc --help` does not list `{name}`:\n{top}"));
        assert!(
            listed.contains(summary),
            "`stlc --help` describes `{name}` as `{listed}`"
        );
        let own = text(&stlc(&[name, "--help"]).stdout);
        assert!(
            own.starts_with(summary),
            "`stlc {name} --help` starts `{}`",
            own.lines().next().unwrap_or("")
        );
    }
}

#[test]
fn unwritable_outputs_fail_before_any_work() {
    let dir = temp_dir().join("outputs");
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("no/such/folder/out.json");
    let mut refused = vec![
        (dir.to_str().unwrap().to_string(), "is a folder"),
        (missing.to_str().unwrap().to_string(), "does not exist"),
    ];
    if std::path::Path::new("/proc/self").is_dir() {
        refused.push(("/proc/x.json".to_string(), "no file can be created in `/proc`"));
    }
    // The mission has errors: exit 2 (not 1) shows the output was checked first.
    let broken = temp_file("outputs-broken.fbl", BROKEN.as_bytes());
    let broken = broken.to_str().unwrap();
    for (out, why) in &refused {
        for args in [
            vec!["plan", broken, "--random-starts", "1", "-o", out],
            vec!["check", broken, "-o", out],
            vec![broken, "--emit", "rust", "-o", out],
            vec!["check", broken, "--emit", "ast", "-o", out],
        ] {
            let o = stlc(&args);
            let e = text(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "stlc {args:?}: {e}");
            assert!(
                e.contains("error[cannot-write]") && e.contains(why),
                "stlc {args:?}: {e}"
            );
            assert!(!e.contains("unit-mismatch"), "the mission was checked first: {e}");
        }
    }
}

#[test]
fn outputs_are_written_whole_and_only_the_result() {
    let dir = temp_dir().join("written");
    std::fs::create_dir_all(&dir).unwrap();
    // `check -o` writes the summary there, not to stdout.
    let summary = dir.join("summary.txt");
    let o = stlc(&["check", "examples/reach_avoid.fbl", "-o", summary.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(o.stdout.is_empty(), "{}", text(&o.stdout));
    assert!(
        std::fs::read_to_string(&summary)
            .unwrap()
            .contains("mission reach_avoid")
    );
    // `--emit rust -o` replaces an existing file and leaves no temporary behind.
    let rs = dir.join("mission.rs");
    std::fs::write(&rs, "old").unwrap();
    let o = stlc(&[
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--emit",
        "rust",
        "-o",
        rs.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(std::fs::read_to_string(&rs).unwrap().contains("impl"));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["mission.rs", "summary.txt"]);
}

#[test]
fn plan_to_stdout_prints_the_json_alone() {
    let o = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--random-starts",
        "3",
        "--mode",
        "boolean",
        "-o",
        "-",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let plan: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is one JSON document");
    assert_eq!(plan["mission"], "reach_avoid");
    let e = text(&o.stderr);
    assert!(
        e.contains("robustness:") && e.contains("certified"),
        "the summary goes to stderr: {e}"
    );
}

#[test]
fn repeated_set_is_last_wins() {
    let o = stlc(&["check", "examples/reach_avoid.fbl", "--set", "D=3", "--set", "D=5"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(s.contains("5 drones"), "{s}");
    let o = stlc(&[
        "examples/reach_avoid.fbl",
        "--emit",
        "ast",
        "--set",
        "D=5",
        "--set",
        "D=2",
    ]);
    let s = text(&o.stdout);
    assert!(s.contains("drones[1]") && !s.contains("drones[2]"), "{s}");
}

#[test]
fn a_misspelt_subcommand_gets_a_suggestion() {
    for args in [
        &["chek", "examples/reach_avoid.fbl"][..],
        &["--set", "D=2", "paln", "x.fbl"],
    ] {
        let o = stlc(args);
        assert_eq!(o.status.code(), Some(2));
        let e = text(&o.stderr);
        let wanted = if args.contains(&"chek") { "'check'" } else { "'plan'" };
        assert!(e.contains("unrecognized subcommand") && e.contains(wanted), "{e}");
    }
    // An existing file is never taken for a misspelt subcommand.
    let p = temp_file("chek", b"");
    let o = stlc(&[p.to_str().unwrap(), "--emit", "ast"]);
    assert!(
        !text(&o.stderr).contains("unrecognized subcommand"),
        "{}",
        text(&o.stderr)
    );
}

/// Every line of stderr is a JSON diagnostic; returns them.
fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    let e = text(&out.stderr);
    assert!(!e.trim().is_empty(), "no diagnostics");
    e.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|err| panic!("not JSON ({err}): {l}")))
        .collect()
}

#[test]
fn json_message_format_covers_io_trace_starts_and_usage_errors() {
    let trace = temp_file("json-trace.csv", b"t,drones[0].x,drones[0].y,drones[0].z\n0,1,NaN,2\n");
    let starts = temp_file(
        "json-starts.json",
        br#"{"drones[0]": [0, 0, 1], "drone[1]": [0, 0, 1]}"#,
    );
    let cases: Vec<(Vec<&str>, &str, i32)> = vec![
        (vec!["check", "no/such/file.fbl"], "cannot-read", 2),
        (
            vec!["check", "examples/reach_avoid.fbl", "-o", "no/such/dir/x"],
            "cannot-write",
            2,
        ),
        (
            vec![
                "eval",
                "examples/reach_avoid.fbl",
                "--set",
                "D=1",
                "--trace",
                trace.to_str().unwrap(),
            ],
            "trace-not-finite",
            1,
        ),
        (
            vec![
                "plan",
                "examples/reach_avoid.fbl",
                "--set",
                "D=2",
                "--starts",
                starts.to_str().unwrap(),
            ],
            "starts-unknown-drone",
            1,
        ),
        (vec!["check", "examples/reach_avoid.fbl", "--bogus"], "invalid-usage", 2),
        (vec!["examples/reach_avoid.fbl"], "invalid-usage", 2),
    ];
    for (mut args, code, exit) in cases {
        args.extend(["--message-format", "json"]);
        let out = stlc(&args);
        assert_eq!(out.status.code(), Some(exit), "stlc {args:?}");
        let first = &json_lines(&out)[0];
        assert_eq!(first["code"], code, "stlc {args:?}: {first}");
        assert_eq!(first["severity"], "error");
    }
    // The trace error points into the trace file.
    let out = stlc(&[
        "eval",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--trace",
        trace.to_str().unwrap(),
        "--message-format",
        "json",
    ]);
    let d = &json_lines(&out)[0];
    assert_eq!(d["spans"][0]["file"], trace.to_str().unwrap());
    assert_eq!(
        (
            d["spans"][0]["line_start"].as_u64(),
            d["spans"][0]["column_start"].as_u64()
        ),
        (Some(2), Some(5))
    );
}

#[test]
fn trace_and_starts_errors_are_located_with_codes() {
    let trace = temp_file(
        "located.csv",
        b"t,drones[0].x,drones[0].y,drones[0].z\n0,1,2,1\n0.05,1,abc,1\n",
    );
    let out = stlc(&[
        "eval",
        "examples/reach_avoid.fbl",
        "--set",
        "D=1",
        "--trace",
        trace.to_str().unwrap(),
        "--color",
        "never",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(
        e.contains("error[trace-bad-number]: cannot parse `abc` as a number"),
        "{e}"
    );
    assert!(e.contains(&format!("{}:3:8", trace.display())), "{e}");
    let starts = temp_file(
        "located.json",
        b"{\n  \"drones[0]\": [0, 0, 1],\n  \"drones[1]\": [0, 0, ]\n}\n",
    );
    let out = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=2",
        "--starts",
        starts.to_str().unwrap(),
        "--color",
        "never",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let e = text(&out.stderr);
    assert!(e.contains("error[starts-invalid-json]"), "{e}");
    assert!(e.contains(&format!("{}:3:", starts.display())), "{e}");
}

#[test]
fn verify_and_render_read_a_plan_back() {
    let dir = std::env::temp_dir().join(format!("stlc-cli-{}-verify", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plan = dir.join("plan.json");
    let out = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=2",
        "--random-starts",
        "3",
        "--mode",
        "boolean",
        "--no-verify",
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let p = plan.to_str().unwrap();
    // The mission and its parameters come from the plan.
    let out = stlc(&["verify", p]);
    assert_eq!(out.status.code(), Some(0), "{}{}", text(&out.stdout), text(&out.stderr));
    let human = text(&out.stdout);
    assert!(human.contains("SATISFIED"), "{human}");
    assert!(
        human.contains("margins per drone") && human.contains("margins per conjunct"),
        "{human}"
    );
    let out = stlc(&["verify", p, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"], "satisfied");
    assert_eq!(v["verified"], true);
    assert!(v["continuous_lower_bound"].as_f64().unwrap() > 0.0);
    // □¬unsafe and ◇goal per drone, and the pair.
    assert_eq!(v["margins"]["conjuncts"].as_array().unwrap().len(), 5, "{v}");
    // The same plan against a mission it was not made for: 2 m apart is impossible in the 0.5 m
    // goal, so the pair conjunct fails, and the report says where and who.
    let out = stlc(&["verify", p, "--set", "delta=2", "--json"]);
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("another version"), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"], "violated");
    let first = &v["first_violation"];
    assert_eq!(first["drones"], serde_json::json!(["drones[0]", "drones[1]"]), "{v}");
    assert!(
        first["subformula"]
            .as_str()
            .unwrap()
            .contains("dist(drones[0], drones[1])"),
        "{first}"
    );
    assert!(first["time"].as_f64().unwrap() >= 0.0);
    // Pictures: every requested file is written.
    let (svg, png, html) = (dir.join("p.svg"), dir.join("p.png"), dir.join("p.html"));
    let out = stlc(&[
        "render",
        p,
        "--svg",
        svg.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<g id=\"top-view\""));
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    assert!(std::fs::read_to_string(&html).unwrap().contains("<canvas id=\"view\">"));
    // Usage errors come before any work.
    let out = stlc(&["render", p]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("nothing to draw"), "{}", text(&out.stderr));
    let out = stlc(&["render", p, "--png", "/nonexistent-folder/x.png"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let out = stlc(&["verify", "/nonexistent-plan.json"]);
    assert_eq!(out.status.code(), Some(2));
    let bad = temp_file("bad-plan.json", b"{\"schema\": 1}");
    let out = stlc(&["verify", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("plan-file"), "{}", text(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--version` and `-V` alone take a path that bypasses clap: it must print what clap prints
/// for the version flag anywhere else on the line (`stlc --version --color never`).
#[test]
fn the_version_fast_path_prints_what_clap_prints() {
    let by_clap = stlc(&["--color", "never", "--version"]);
    assert_eq!(by_clap.status.code(), Some(0), "{}", text(&by_clap.stderr));
    let expected = text(&by_clap.stdout);
    assert_eq!(expected, format!("stlc {}\n", env!("CARGO_PKG_VERSION")));
    for flag in ["--version", "-V"] {
        let out = stlc(&[flag]);
        assert_eq!(out.status.code(), Some(0), "{flag}: {}", text(&out.stderr));
        assert_eq!(text(&out.stdout), expected, "{flag}");
        assert!(out.stderr.is_empty(), "{flag}: {}", text(&out.stderr));
    }
}

/// The benchmark runners answer `--help` with their flags and refuse a value they cannot read
/// (`plan-bench --help` once said "unknown argument --help", and `--runs x` ran the default 5).
#[test]
fn benchmark_runners_have_help_and_refuse_bad_values() {
    // Next to `stlc`: the rustc wrapper is a POSIX shell script, which does not pass on
    // variables with a `-` in their name, such as `CARGO_BIN_EXE_plan-bench`.
    let bin = |name: &str| std::path::Path::new(env!("CARGO_BIN_EXE_stlc")).with_file_name(name);
    for name in ["plan-bench", "paper-tables"] {
        let out = Command::new(bin(name)).arg("--help").output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{name} --help: {}", text(&out.stderr));
        assert!(
            text(&out.stdout).contains("--runs R"),
            "{name} --help: {}",
            text(&out.stdout)
        );
    }
    for bad in [
        &["--runs", "x"][..],
        &["--mode", "robst"],
        &["--search", "lse"],
        &["--bogus"],
    ] {
        let out = Command::new(bin("plan-bench")).args(bad).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "plan-bench {bad:?}: {}", text(&out.stdout));
        assert!(
            text(&out.stderr).contains("try --help"),
            "plan-bench {bad:?}: {}",
            text(&out.stderr)
        );
    }
}

/// `stlc` alone is a usage error that shows the subcommands; it used to say only that `<FILE>`
/// was missing, which sends a new user looking for a mission file to compile.
#[test]
fn bare_stlc_shows_the_subcommands() {
    let out = stlc(&[]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    for word in ["Commands:", "check", "plan", "fly", "Exit codes"] {
        assert!(err.contains(word), "`stlc` lacks `{word}`:\n{err}");
    }
}
