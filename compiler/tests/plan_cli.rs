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
    // The kept plan is one of the starts or of the retries, named with the counts of both.
    assert!(
        out.contains("of 1 (+2 retries)") || out.contains("of 2, after 1 start)"),
        "{out}"
    );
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

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("stlc-plan-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The position of `drone` of a plan file at time `t` (pieces play back to back from 0).
fn position_at(plan: &serde_json::Value, drone: usize, t: f64) -> [f64; 3] {
    let mut start = 0.0;
    let pieces = plan["drones"][drone]["pieces"].as_array().unwrap();
    for (i, piece) in pieces.iter().enumerate() {
        let dur = piece["duration"].as_f64().unwrap();
        if t <= start + dur + 1e-12 || i + 1 == pieces.len() {
            let tau = (t - start).clamp(0.0, dur);
            let ev = |axis: &str| {
                piece[axis]
                    .as_array()
                    .unwrap()
                    .iter()
                    .rev()
                    .fold(0.0, |acc, c| acc * tau + c.as_f64().unwrap())
            };
            return [ev("x"), ev("y"), ev("z")];
        }
        start += dur;
    }
    unreachable!("a plan has pieces")
}

/// `drone`'s position every `step` seconds over the plan's horizon.
fn positions(plan: &serde_json::Value, drone: usize, step: f64) -> Vec<[f64; 3]> {
    let n = (plan["horizon"].as_f64().unwrap() / step).round() as usize;
    (0..=n).map(|k| position_at(plan, drone, k as f64 * step)).collect()
}

#[test]
fn keys_and_doors_on_a_floor_with_region_arrays_is_certified() {
    // Planar walls, doors and keys in arrays, a template pairing door i with key i.
    let dir = scratch("keys");
    let plan = dir.join("plan.json");
    let (code, out, err) = stlc(&["plan", "examples/keys_doors_2d.fbl", "-o", plan.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    // One drone is "1 drone" in every report's first line (plan, verify, fly).
    assert!(out.starts_with("mission keys_doors_2d: 1 drone, robust mode"), "{out}");
    let (_, verified, _) = stlc(&["verify", plan.to_str().unwrap()]);
    assert!(verified.contains("for mission keys_doors_2d (1 drone, 50 s)"), "{verified}");
    let (_, flown, _) = stlc(&["fly", plan.to_str().unwrap(), "--sim"]);
    assert!(flown.starts_with("simulated keys_doors_2d (1 drone, via hl"), "{flown}");
    assert!(
        out.contains("certified: the spline satisfies φ in continuous time"),
        "{out}"
    );
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(json["guarantee"], "continuous");
    assert_eq!(json["robustness"]["certified"], true);
    // In continuous time the drone never touches a wall (planar: at any height), and it is
    // in door 0's x band only after it has been in key 0.
    let path = positions(&json, 0, 1e-3);
    let in_wall =
        |p: &[f64; 3]| (4.0..=4.5).contains(&p[0]) && p[1] <= 5.0 || (8.0..=8.5).contains(&p[0]) && p[1] >= 3.0;
    assert!(!path.iter().any(in_wall), "the plan enters a wall");
    let key0 = path
        .iter()
        .position(|p| (1.0..=2.0).contains(&p[0]) && (0.5..=1.5).contains(&p[1]))
        .expect("key 0 is visited");
    let door0 = path
        .iter()
        .position(|p| (4.0..=4.5).contains(&p[0]) && p[1] >= 5.0)
        .expect("door 0 is passed");
    assert!(
        key0 < door0,
        "door 0 passed (at {door0} ms) before key 0 (at {key0} ms)"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn stepping_stones_are_certified_at_the_samples_only_and_every_output_says_so() {
    let dir = scratch("stones");
    let plan = dir.join("plan.json");
    let (code, out, err) = stlc(&["plan", "examples/stepping_stones.fbl", "-o", plan.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("certified at the samples only (guarantee = samples)"),
        "{out}"
    );
    assert!(out.contains("NO CONTINUOUS-TIME GUARANTEE"), "{out}");
    assert!(err.contains("warning[sampled-guarantee]"), "{err}");
    // The dense-time verification of the pieces finds the violation between samples, and says
    // why that does not revoke the sampled-only certificate (exit 0 above).
    assert!(
        out.contains("VIOLATED") && out.contains("guarantee = samples: the plan is certified at the samples only"),
        "{out}"
    );
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(json["guarantee"], "samples");
    assert_eq!(json["robustness"]["certified"], true);
    assert_eq!(json["verified"], false);
    // The samples are on stones while over the river, and the continuous path is not: it
    // crosses the gaps between them.
    let on_stone = |x: f64| {
        (0..15).any(|i| {
            let lo = 1.0 + 0.4 * i as f64;
            (lo..=lo + 0.36).contains(&x)
        })
    };
    let over_river = |p: &[f64; 3]| (1.0..=7.0).contains(&p[0]) && p[1].abs() <= 2.0;
    assert!(
        positions(&json, 0, 0.1)
            .iter()
            .all(|p| !over_river(p) || on_stone(p[0])),
        "a sample over the river is off the stones"
    );
    assert!(
        positions(&json, 0, 1e-3)
            .iter()
            .any(|p| over_river(p) && !on_stone(p[0])),
        "the continuous path never leaves the stones: the mission would hold in continuous time"
    );
    // `stlc check` says it too; so does the same mission asked for the continuous guarantee,
    // which no plan meets.
    let (code, out, _) = stlc(&["check", "examples/stepping_stones.fbl"]);
    assert_eq!(code, 0);
    assert!(out.contains("NO CONTINUOUS-TIME GUARANTEE"), "{out}");
    assert!(
        out.contains("strictification: none (guarantee = samples, φ_s = φ)"),
        "{out}"
    );
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/stepping_stones.fbl"))
        .unwrap()
        .replace("  guarantee = samples", "");
    let continuous = dir.join("stones_continuous.fbl");
    std::fs::write(&continuous, text).unwrap();
    let (code, out, _) = stlc(&["plan", continuous.to_str().unwrap(), "--retries", "1"]);
    assert_eq!(code, 3, "{out}");
    assert!(out.contains("satisfied at the samples only, not certified"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}
