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
    assert!(
        verified.contains("for mission keys_doors_2d (1 drone, 50 s)"),
        "{verified}"
    );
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

/// `stlc plan` on a search that runs long (`args`: starts from which no plan is found, many
/// retries), with stderr read as it comes; returns once the progress line of `mission` shows
/// the search running, so the signal handlers are in place.
fn long_search(
    mission: &str,
    args: &[&str],
    plan: &std::path::Path,
) -> (std::process::Child, std::sync::mpsc::Receiver<String>) {
    use std::io::BufRead;
    let mut child = Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(["plan", &format!("examples/{mission}.fbl")])
        .args(args)
        .args(["-o", plan.to_str().unwrap()])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (lines, seen) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
            if lines.send(line).is_err() {
                return;
            }
        }
    });
    let started = std::time::Instant::now();
    loop {
        let line = seen
            .recv_timeout(std::time::Duration::from_secs(120))
            .expect("no progress line within 120 s");
        if line.starts_with(&format!("planning {}", mission.rsplit('/').next().unwrap())) {
            break;
        }
        assert!(started.elapsed().as_secs() < 120, "no progress line");
    }
    (child, seen)
}

fn interrupt(child: &std::process::Child) {
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Waits at most `secs` for the process to end (and kills it if it does not).
fn exit_within(child: &mut std::process::Child, secs: u64) -> std::process::ExitStatus {
    let until = std::time::Instant::now() + std::time::Duration::from_secs(secs);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if std::time::Instant::now() > until {
            child.kill().ok();
            panic!("`stlc plan` did not exit within {secs} s of Ctrl-C");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// The plan kept after Ctrl-C says the search was interrupted even when it is a retry that
/// ended on its own before the signal: here every retry stops after one iteration, so the
/// best of the ~1000 finished in the first second is kept (it once kept its `max_iterations`,
/// and the summary said the search gave up).
#[test]
fn ctrl_c_stops_the_search_and_keeps_the_best_plan() {
    let dir = scratch("ctrl-c");
    let plan = dir.join("plan.json");
    let options = dir.join("options.json");
    std::fs::write(&options, r#"{"guess": {"routes": false}, "max_iterations": 1}"#).unwrap();
    let args = ["--planner-options", options.to_str().unwrap(), "--retries", "100000"];
    let (mut child, stderr) = long_search("bench/line_obstacle", &args, &plan);
    interrupt(&child);
    let status = exit_within(&mut child, 120);
    // The best plan found does not certify (no start does here): exit 3, and it is written.
    assert_eq!(status.code(), Some(3), "{status}");
    // The reader thread ends at the pipe's end, after the process's last line.
    let said: Vec<String> = stderr.iter().collect();
    assert!(
        said.iter()
            .any(|l| l.starts_with("interrupted: reporting the best plan found so far")),
        "{said:?}"
    );
    let mut out = String::new();
    std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut out).unwrap();
    assert!(out.contains("result: interrupted"), "{out}");
    assert!(out.contains("the search was interrupted (1 start + "), "{out}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(json["status"], "interrupted");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_second_ctrl_c_exits_at_once_with_130() {
    let dir = scratch("ctrl-c-twice");
    let plan = dir.join("plan.json");
    // A start of four drones that no search certifies: the report after the first signal
    // (verifying the plan kept) takes long enough for the second to land.
    let args = ["--set", "D=4", "--random-starts", "24", "--retries", "100"];
    let (mut child, _stderr) = long_search("multi_mission", &args, &plan);
    interrupt(&child);
    // Two signals sent back to back can merge into one pending signal: let the first land.
    std::thread::sleep(std::time::Duration::from_millis(20));
    if child.try_wait().unwrap().is_some() {
        // Finished its report within 20 ms: the first test's case, nothing left to interrupt.
        return;
    }
    interrupt(&child);
    let status = exit_within(&mut child, 10);
    assert_eq!(status.code(), Some(130), "{status}");
    std::fs::remove_dir_all(&dir).ok();
}
