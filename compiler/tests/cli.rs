//! The `stlc` command line: exit codes, summaries, emitted output and hostile inputs.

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
    assert!(!human.stdout.is_empty());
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
        ("nan.csv", bad, "line 4"),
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
    for key in ["smooth", "sampled", "strict"] {
        assert!(
            plan["robustness"][key].as_f64().unwrap() > 0.0,
            "{key}: {}",
            plan["robustness"]
        );
    }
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
