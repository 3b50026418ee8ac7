//! `stlc export` and `stlc fly --sim` end to end, from the plan files `stlc plan -o` writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use stlc_runtime::crazyflie::from_hex;
use stlc_runtime::crazyflie::generic::Setpoint;
use stlc_runtime::crazyflie::memory::decode_raw;
use stlc_runtime::crazyflie::{Packet, hl::HlCommand};
use stlc_runtime::plan::Plan;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn stlc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("cannot run stlc")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stlc-export-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const PLAN: &str = "compiler/tests/data/reach_avoid_d4.plan.json";

fn plan() -> Plan {
    Plan::from_json(&std::fs::read_to_string(root().join(PLAN)).unwrap()).unwrap()
}

fn export(format: &str, name: &str) -> PathBuf {
    let out = temp_dir(name);
    let o = stlc(&["export", PLAN, "--format", format, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("manifest.json"));
    out
}

#[test]
fn crazyswarm_csv_holds_the_pieces_exactly() {
    let out = export("crazyswarm", "cs");
    let plan = plan();
    for (d, drone) in plan.drones.iter().enumerate() {
        let csv = std::fs::read_to_string(out.join(format!("drones_{d}.csv"))).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.len(), 33);
        assert_eq!((header[0], header[1], header[32]), ("duration", "x^0", "yaw^7"));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), drone.pieces.len());
        for (row, piece) in rows.iter().zip(&drone.pieces) {
            assert_eq!(row.len(), 33);
            assert_eq!(row[0], piece.duration);
            assert_eq!(&row[1..7], &piece.x);
            assert_eq!(&row[9..15], &piece.y);
            assert_eq!(&row[17..23], &piece.z);
            assert!(
                row[7..9]
                    .iter()
                    .chain(&row[15..17])
                    .chain(&row[23..])
                    .all(|v| *v == 0.0)
            );
        }
    }
    let starts: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("starts.json")).unwrap()).unwrap();
    assert_eq!(starts["drones[2]"][0].as_f64().unwrap(), plan.drones[2].start[0]);
}

fn records(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn packet(r: &serde_json::Value) -> Packet {
    Packet::new(
        r["port"].as_u64().unwrap() as u8,
        r["channel"].as_u64().unwrap() as u8,
        from_hex(r["payload"].as_str().unwrap()).unwrap(),
    )
    .unwrap()
}

#[test]
fn hl_log_uploads_defines_and_runs() {
    let out = export("hl", "hl");
    let plan = plan();
    let recs = records(&out.join("drones_1.hl.jsonl"));
    assert_eq!(recs[0]["command"], "script");
    assert_eq!(recs[1]["command"], "upload");
    assert_eq!(recs[1]["kind"], "raw");
    let image = from_hex(recs[1]["image"].as_str().unwrap()).unwrap();
    assert_eq!(image.len(), 132 * plan.drones[1].pieces.len());
    let pieces = decode_raw(&image).unwrap();
    assert_eq!(
        f64::from(pieces[2].coeffs[0][3]),
        plan.drones[1].pieces[2].x[3] as f32 as f64
    );
    let commands: Vec<String> = recs[2..]
        .iter()
        .map(|r| r["command"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        commands,
        [
            "define_trajectory",
            "takeoff",
            "go_to",
            "start_trajectory",
            "land",
            "stop"
        ]
    );
    for r in &recs[2..] {
        assert!(HlCommand::decode(&packet(r)).is_ok());
        assert_eq!(r["drone"], "drones[1]");
    }
    assert_eq!(
        recs[5]["t"].as_f64().unwrap(),
        5.0,
        "mission time 0 after take-off, go-to and hover"
    );
    assert_eq!(recs[6]["t"].as_f64().unwrap(), 5.0 + plan.horizon);
}

#[test]
fn stream_log_has_no_gap_and_lands_after_notify_stop() {
    let out = export("stream", "stream");
    let recs = records(&out.join("drones_0.stream.jsonl"));
    let streamed: Vec<&serde_json::Value> = recs.iter().filter(|r| r["port"] == 7).collect();
    assert_eq!(
        streamed.len(),
        6 * 20 + 1 + 1,
        "20 Hz over 6 s, both ends, then notify-stop"
    );
    let mut prev: Option<f64> = None;
    for r in &streamed {
        let t = r["t"].as_f64().unwrap();
        if let Some(p) = prev {
            assert!(t - p < 0.5);
        }
        prev = Some(t);
        if r["channel"] == 0 {
            assert!(matches!(Setpoint::decode(&packet(r)), Ok(Setpoint::FullState { .. })));
        }
    }
    let n = recs.len();
    assert_eq!(recs[n - 3]["command"], "notify_setpoint_stop");
    assert_eq!(recs[n - 2]["command"], "land");
    assert_eq!(
        recs[n - 3]["t"],
        recs[n - 2]["t"],
        "land in the same burst as the notify"
    );
    assert_eq!(recs[n - 1]["command"], "stop");
}

#[test]
fn csv_export_is_a_trace_stlc_eval_reads() {
    let out = export("csv", "csv");
    let trace = out.join("trace.csv");
    let o = stlc(&[
        "eval",
        "examples/reach_avoid.fbl",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let r: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    let rho = r["robustness"].as_f64().unwrap();
    assert!((rho - plan().robustness.sampled).abs() < 1e-9, "{rho}");
}

#[test]
fn bad_plans_and_oversized_uploads_are_errors() {
    let dir = temp_dir("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root().join(PLAN)).unwrap()).unwrap();
    v["drones"][2]["pieces"][1]["duration"] = 0.0.into();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let o = stlc(&[
        "export",
        bad.to_str().unwrap(),
        "--format",
        "hl",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("drones[2].pieces[1].duration"),
        "{}",
        text(&o.stderr)
    );
    assert!(!dir.join("o").exists(), "nothing is written for a bad plan");

    // 100 one-second pieces of zigzag: neither raw (13200 B) nor compressed fits in 4096 B.
    let mut long = plan();
    let drone = &mut long.drones[0];
    let mut state = stlc_runtime::trajectory::InitialState::at_rest(drone.start);
    drone.pieces.clear();
    drone.waypoints = vec![drone.start];
    drone.velocities = vec![[0.0; 3]];
    for k in 0..100 {
        let s = if k % 2 == 0 { 0.3 } else { -0.3 };
        let end = [drone.start[0] + s, drone.start[1] - s, drone.start[2] + s / 2.0];
        let p = stlc_runtime::trajectory::Piece::segment(stlc_runtime::mission::Motion::FreeVelocity, &state, end, 1.0);
        state = p.end_state();
        drone.waypoints.push(state.pos);
        drone.velocities.push(state.vel);
        drone.pieces.push(stlc_runtime::plan::PiecePlan::from_piece(&p));
    }
    long.drones.truncate(1);
    long.horizon = 100.0;
    let path = dir.join("long.json");
    std::fs::write(&path, long.to_json()).unwrap();
    let o = stlc(&[
        "export",
        path.to_str().unwrap(),
        "--format",
        "hl",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("do not fit in the 4096-byte trajectory memory"),
        "{}",
        text(&o.stderr)
    );
    // The error says what does work.
    assert!(
        text(&o.stderr).contains("help: `--format stream`"),
        "{}",
        text(&o.stderr)
    );
    // The same plan streams fine.
    let o = stlc(&[
        "export",
        path.to_str().unwrap(),
        "--format",
        "stream",
        "--out",
        dir.join("s").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

#[test]
fn fly_sim_reports_tracking_and_flown_robustness() {
    let o = stlc(&["fly", PLAN, "--sim", "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let r: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(r["drones"].as_array().unwrap().len(), 4);
    assert!(r["drones"][0]["tracking"]["position_rms"].as_f64().unwrap() < 0.05);
    assert_eq!(r["flown"]["satisfied"], true);
    let o = stlc(&[
        "fly",
        PLAN,
        "--sim",
        "--via",
        "stream",
        "--wind",
        "0.5,0,0",
        "--gust",
        "0.2",
        "--noise",
        "0.005,0.01",
    ]);
    assert!(text(&o.stdout).contains("position error max"), "{}", text(&o.stdout));
    assert!(text(&o.stdout).contains("flown: ρ(φ)"));
    // The first line says what was flown in the flags' own terms, not in Rust's debug form.
    let first = text(&o.stdout).lines().next().unwrap_or_default().to_string();
    assert!(
        first.contains("via stream at 20 Hz")
            && first.contains("wind (0.5, 0, 0) m/s with gusts of 0.2 m/s")
            && first.contains("sensor noise 0.005 m position, 0.01 m/s velocity"),
        "{first}"
    );
    let o = stlc(&["fly", PLAN, "--sim"]);
    let first = text(&o.stdout).lines().next().unwrap_or_default().to_string();
    // Onboard playback streams nothing: no rate to report.
    assert!(
        first.contains("via hl, no wind, no sensor noise") && !first.contains("Hz"),
        "{first}"
    );
    // The plan's hash ties it to its mission.
    let o = stlc(&["fly", PLAN, "--sim", "--mission", "examples/multi_mission.fbl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("mission"), "{}", text(&o.stderr));
}

#[cfg(not(feature = "crazyflie"))]
#[test]
fn live_flight_needs_the_feature() {
    let o = stlc(&["fly", PLAN, "--uri", "drones[0]=radio://0/80/2M/E7E7E7E7E7"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--features crazyflie"));
}

#[test]
fn plan_output_reads_back() {
    let dir = temp_dir("plan");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("p.json");
    let o = stlc(&[
        "plan",
        "examples/reach_avoid.fbl",
        "--set",
        "D=2",
        "--random-starts",
        "3",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", text(&o.stderr));
    let p = Plan::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(p.mission_file.as_deref(), Some("examples/reach_avoid.fbl"));
    assert!(p.mission_hash.as_deref().unwrap().starts_with("fnv1a64:"));
    assert_eq!(p.params["D"], 2);
    // The plan flies against the same mission with its own parameters (D = 2).
    let o = stlc(&["fly", out.to_str().unwrap(), "--sim"]);
    assert!(
        text(&o.stdout).contains("flown: ρ(φ)"),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// A 100 s patrol plans and verifies, but its 100 pieces do not fit the trajectory memory:
/// `fly --sim` (which flies `hl` by default) fails and points to `--via stream`, which flies it.
#[test]
fn a_plan_too_long_for_the_trajectory_memory_is_flown_through_the_stream() {
    let dir = temp_dir("longfly");
    std::fs::create_dir_all(&dir).unwrap();
    let mission = dir.join("long_patrol.fbl");
    std::fs::write(
        &mission,
        "world box(x: [0, 10], y: [0, 10], z: [0, 3])
region north = box(center: (5, 8.5, 1.5), half: 0.6)
region south = box(center: (5, 1.5, 1.5), half: 0.6)
fleet uav { vmax = 1 m/s  amax = 2 m/s^2  start = (5, 5, 1.5) }
spec = always[0, 80] (eventually[0, 20] (uav in north) && eventually[0, 20] (uav in south))
",
    )
    .unwrap();
    let plan = dir.join("long.json");
    let (m, p) = (mission.to_str().unwrap(), plan.to_str().unwrap());
    // Robust mode: its plan moves on every piece (Boolean mode's fits compressed).
    let o = stlc(&["plan", m, "-o", p]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = stlc(&["fly", p, "--sim"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let e = text(&o.stderr);
    assert!(e.contains("do not fit in the 4096-byte trajectory memory"), "{e}");
    assert!(e.contains("help: fly it with `--via stream`"), "{e}");
    let o = stlc(&["fly", p, "--sim", "--via", "stream"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

/// A flight flag out of range is a usage error naming the flag, before the plan is read; it
/// was exit 1 blaming the plan file (`PLAN.json: invalid script option stream_rate: ...`).
#[test]
fn bad_script_flags_are_usage_errors_that_name_the_flag() {
    let dir = temp_dir("bad-flags");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (args, flag) in [
        (
            &["export", PLAN, "--format", "stream", "--rate", "2", "--out", out][..],
            "--rate",
        ),
        (
            &[
                "export",
                PLAN,
                "--format",
                "hl",
                "--firmware",
                "before-2024.10",
                "--trajectory-id",
                "12",
                "--out",
                out,
            ],
            "--trajectory-id 12",
        ),
        (
            &["export", PLAN, "--format", "hl", "--hover=-1", "--out", out],
            "--hover",
        ),
        (&["fly", PLAN, "--sim", "--via", "stream", "--rate", "0"], "--rate"),
        (&["fly", PLAN, "--sim", "--land-duration", "0"], "--land-duration"),
    ] {
        let o = stlc(args);
        assert_eq!(o.status.code(), Some(2), "stlc {args:?}: {}", text(&o.stderr));
        let err = text(&o.stderr);
        assert!(
            err.contains("invalid-usage") && err.contains(flag),
            "stlc {args:?}: {err}"
        );
        assert!(!err.contains(PLAN), "stlc {args:?} blames the plan: {err}");
    }
    assert!(!std::path::Path::new(out).exists(), "nothing is written");
    // The CSV formats fly nothing and read none of these flags.
    let o = stlc(&["export", PLAN, "--format", "crazyswarm", "--rate", "2", "--out", out]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

/// A plan given another mission is told so by name, whichever way that mission fails with the
/// plan's parameters (reach-avoid's `delta` is no parameter of multi-mission: it was reported
/// as "`--set delta=0.1` names no parameter", a flag the user never gave).
#[test]
fn another_mission_is_named_not_blamed_on_a_set_flag() {
    for args in [
        &["fly", PLAN, "--sim", "--mission", "examples/multi_mission.fbl"][..],
        &["verify", PLAN, "--mission", "examples/multi_mission.fbl"],
        &[
            "render",
            PLAN,
            "--mission",
            "examples/multi_mission.fbl",
            "--svg",
            "/dev/null",
        ],
    ] {
        let o = stlc(args);
        assert_eq!(o.status.code(), Some(1), "stlc {args:?}");
        let err = text(&o.stderr);
        assert!(
            err.contains("plan-mission-mismatch") && err.contains("reach_avoid") && err.contains("multi_mission"),
            "stlc {args:?}: {err}"
        );
        assert!(!err.contains("--set"), "stlc {args:?}: {err}");
    }
}
