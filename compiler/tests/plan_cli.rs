//! `stlc plan` as a user runs it: the failure report, the retry count in the summary, planner
//! options from a file, and the plan written after a budget runs out.
#![cfg(feature = "cli")]

use std::process::Command;

fn stlc(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn an_infeasible_mission_says_which_conjunct_fails_and_why_no_plan_exists() {
    let (code, out, _) = stlc(&["plan", "examples/bench/infeasible.fbl"]);
    assert_eq!(code, 3, "{out}");
    assert!(out.contains("fails: conjunct 1 of 1"), "{out}");
    assert!(out.contains("drone in goal"), "{out}");
    assert!(out.contains("infeasible: drone must be in `goal` by t = 6 s"), "{out}");
    assert!(
        out.contains("(start 1 of 1)"),
        "no retries for a refuted mission: {out}"
    );
}

#[test]
fn retries_are_counted_in_the_summary_and_a_gave_up_search_says_so() {
    // Hovering and one iteration cannot reach the goal: every retry runs and none certifies.
    let dir = std::env::temp_dir().join(format!("stlc-plan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let options = dir.join("options.json");
    std::fs::write(&options, r#"{"guess": {"routes": false}, "max_iterations": 1}"#).unwrap();
    let plan = dir.join("plan.json");
    let (code, out, _) = stlc(&[
        "plan",
        "examples/bench/line_obstacle.fbl",
        "--retries",
        "2",
        "--planner-options",
        options.to_str().unwrap(),
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{out}");
    assert!(out.contains("of 1 (+2 retries)"), "{out}");
    assert!(out.contains("the search gave up (1 start + 2 retries)"), "{out}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(json["retries"], 2);
    assert_eq!(json["starts"], 3);
    assert_eq!(json["robustness"]["certified"], false);
    assert!(json["unreachable"].is_null());
    let (code, _, err) = stlc(&[
        "plan",
        "examples/bench/line_obstacle.fbl",
        "--planner-options",
        "/nonexistent/options.json",
    ]);
    assert_eq!(code, 2, "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
