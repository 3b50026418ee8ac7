//! Planar fleets, Euclidean bounds, `minimize`, `via` and `--guess` through `stlc plan`, each
//! checked on the written plan: dense playback at 1 ms, the effort integrated exactly from the
//! pieces, the waypoints a hint bends.
#![cfg(feature = "cli")]

use std::path::{Path, PathBuf};
use std::process::Command;
use stlc_runtime::mission::Cost;
use stlc_runtime::plan::Plan;
use stlc_runtime::trajectory::cost;

const PLANAR: &str = "examples/planar_fleet.fbl";
const STARTS: &str = "examples/planar_fleet.starts.json";

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn stlc(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stlc-fleet-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Plans `mission` with `extra` flags into `out`; asserts a certified plan and returns it.
fn certified_plan(mission: &Path, out: &Path, extra: &[&str]) -> (Plan, String) {
    let mut args = vec!["plan", mission.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = stlc(&args);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let plan = Plan::from_json(&std::fs::read_to_string(out).unwrap()).unwrap();
    assert!(plan.robustness.certified, "{stdout}");
    (plan, stdout)
}

/// The planar fleet mission with `line` appended, written into `dir`.
fn planar_with(dir: &Path, name: &str, line: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join(PLANAR)).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, format!("{text}\n{line}\n")).unwrap();
    path
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

fn effort(plan: &Plan) -> f64 {
    plan.drones
        .iter()
        .map(|d| cost::of_pieces(Cost::Effort, d.trajectory().unwrap().pieces()))
        .sum()
}

#[test]
fn a_planar_fleet_keeps_its_altitude_and_its_euclidean_bounds_at_1_ms() {
    let dir = scratch("planar");
    let out = dir.join("plan.json");
    let (plan, _) = certified_plan(&root().join(PLANAR), &out, &["--mode", "boolean", "--starts", STARTS]);
    for d in &plan.drones {
        assert_eq!((d.altitude, d.speed, d.accel), (Some(1.0), Some(0.8), Some(1.5)));
        let t = d.trajectory().unwrap();
        let n = (plan.horizon / 1e-3).round() as usize;
        let (mut vmax, mut amax) = (0.0f64, 0.0f64);
        for i in 0..=n {
            let s = t.eval(i as f64 * 1e-3).unwrap();
            assert!(
                (s.pos[2] - 1.0).abs() < 1e-9,
                "{} leaves its altitude: z = {}",
                d.name,
                s.pos[2]
            );
            vmax = vmax.max(norm(s.vel));
            amax = amax.max(norm(s.acc));
        }
        assert!(vmax <= 0.8 + 1e-6, "{}: ‖v‖ reaches {vmax}", d.name);
        assert!(amax <= 1.5 + 1e-6, "{}: ‖a‖ reaches {amax}", d.name);
        // The per-axis vmax (1 m/s) alone would allow ‖v‖ up to √2 m/s in the plane.
        assert!(vmax > 0.3, "{}: the drone hardly moves ({vmax} m/s)", d.name);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn minimize_effort_lowers_the_integrated_squared_jerk_and_stays_certified() {
    let dir = scratch("effort");
    let flags = ["--mode", "boolean", "--starts", STARTS];
    let (plain, _) = certified_plan(&root().join(PLANAR), &dir.join("plain.json"), &flags);
    let tie = planar_with(&dir, "tie.fbl", "minimize effort");
    let (smooth, summary) = certified_plan(&tie, &dir.join("tie.json"), &flags);
    let (before, after) = (effort(&plain), effort(&smooth));
    assert!(
        after < 0.8 * before,
        "effort {after} m²/s⁵ vs {before} without `minimize`"
    );
    let reported = smooth.objective.as_ref().expect("the plan reports its objective");
    assert_eq!((reported.cost, reported.weight), (Cost::Effort, None));
    assert!(
        (reported.value - after).abs() < 1e-6 * after,
        "{} vs {after}",
        reported.value
    );
    assert!(summary.contains("objective: effort"), "{summary}");
    // Weighted against robustness: the same cost in the SQP objective throughout.
    let weighted = planar_with(&dir, "weighted.fbl", "minimize 0.002 * effort");
    let (w, _) = certified_plan(&weighted, &dir.join("weighted.json"), &flags);
    assert!(effort(&w) < before, "weighted effort {} vs {before}", effort(&w));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_guess_plan_warm_starts_this_mission_and_another_with_the_same_fleet() {
    let dir = scratch("guess");
    let first = dir.join("first.json");
    let (_, _) = certified_plan(&root().join(PLANAR), &first, &["--mode", "boolean", "--starts", STARTS]);
    // The same mission from its own certified plan: start 1 is certified before any step, and
    // the starts come from the guess plan.
    let (again, out) = certified_plan(
        &root().join(PLANAR),
        &dir.join("again.json"),
        &["--mode", "boolean", "--guess", first.to_str().unwrap()],
    );
    assert_eq!(again.iterations, 0, "{out}");
    assert_eq!(again.drones[0].start, [1.0, 2.0, 1.0]);
    // Another mission of the same fleet, on a finer waypoint grid: the guess is resampled.
    let text = std::fs::read_to_string(root().join(PLANAR))
        .unwrap()
        .replace("waypoint_period = 1 s", "waypoint_period = 0.5 s");
    let other = dir.join("other.fbl");
    std::fs::write(&other, text).unwrap();
    let (resampled, _) = certified_plan(
        &other,
        &dir.join("other.json"),
        &["--mode", "boolean", "--guess", first.to_str().unwrap()],
    );
    assert_eq!(resampled.waypoint_period, 0.5);
    // A plan of another fleet is refused, naming the missing drone.
    let (code, stdout, stderr) = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--random-starts",
        "1",
        "--guess",
        first.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stdout}{stderr}");
    assert!(stderr.contains("does not fit this mission's fleet"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_via_hint_bends_the_initial_route_without_changing_the_formula() {
    let dir = scratch("via");
    let mission = "world box(x: [0, 6], y: [0, 4], z: [0, 2])\n\
                   region goal = box(x: [5, 5.8], y: [1.6, 2.4], z: [0.6, 1.4])\n\
                   region north = box(x: [2.6, 3.4], y: [3.0, 3.8], z: [0.6, 1.4])\n\
                   fleet drone { vmax = 1 m/s  amax = 2 m/s^2  start = (0.5, 2, 1) }\n\
                   plan { horizon = 12 s  waypoint_period = 1 s  sample_period = 50 ms  motion = free_velocity }\n\
                   spec = eventually[0, 11] always[0, 1] (drone in goal)\n";
    // The same file name in two folders, the hint last: spans agree line for line.
    let (plain, hinted) = (dir.join("plain/mission.fbl"), dir.join("hinted/mission.fbl"));
    for p in [&plain, &hinted] {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    }
    std::fs::write(&plain, mission).unwrap();
    std::fs::write(&hinted, format!("{mission}via eventually[0, 5] (drone in north)\n")).unwrap();
    let north_y = |p: &Plan| p.drones[0].waypoints.iter().map(|w| w[1]).fold(f64::MIN, f64::max);
    let (a, _) = certified_plan(&plain, &dir.join("plain.json"), &["--mode", "boolean"]);
    let (b, _) = certified_plan(&hinted, &dir.join("hinted.json"), &["--mode", "boolean"]);
    assert!(
        north_y(&a) < 2.5,
        "without the hint the route stays low: y ≤ {}",
        north_y(&a)
    );
    assert!(
        north_y(&b) >= 3.0,
        "the hinted route passes `north`: y ≤ {}",
        north_y(&b)
    );
    // The hint is no requirement: φ and φ_s are the same formulas, node for node.
    let ir = |p: &Path| {
        let (code, out, err) = stlc(&["check", p.to_str().unwrap(), "--emit", "ir"]);
        assert_eq!(code, 0, "{err}");
        out.replace(p.to_str().unwrap(), "mission.fbl")
    };
    assert_eq!(ir(&plain), ir(&hinted));
    std::fs::remove_dir_all(&dir).ok();
}
