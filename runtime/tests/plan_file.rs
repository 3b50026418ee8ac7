//! The plan file format: round trip, validation with located errors, sampling.

use stlc_runtime::mission::{Aabb, Motion};
use stlc_runtime::plan::{
    DronePlan, Mode, PiecePlan, Plan, PlanFileError, PolynomialConvention, Robustness, SCHEMA, STLC_VERSION, Status,
    Units, Unreachable, mission_hash,
};
use stlc_runtime::trajectory::{InitialState, Piece};

/// A two-drone free-velocity plan through fixed waypoints, built the way the planner does.
fn plan() -> Plan {
    let routes = [
        vec![[0.0, 0.0, 1.0], [0.5, 0.2, 1.1], [1.0, 0.6, 1.0], [1.2, 1.0, 0.9]],
        vec![[-1.0, 0.0, 0.5], [-0.6, -0.3, 0.8], [-0.2, -0.4, 1.0], [0.0, -0.5, 1.0]],
    ];
    let drones = routes
        .iter()
        .enumerate()
        .map(|(d, route)| {
            let mut state = InitialState::at_rest(route[0]);
            let mut pieces = Vec::new();
            let mut waypoints = vec![route[0]];
            let mut velocities = vec![[0.0; 3]];
            for p in &route[1..] {
                let piece = Piece::segment(Motion::FreeVelocity, &state, *p, 1.0);
                state = piece.end_state();
                waypoints.push(state.pos);
                velocities.push(state.vel);
                pieces.push(PiecePlan::from_piece(&piece));
            }
            DronePlan {
                name: format!("drones[{d}]"),
                vmax: [1.0; 3],
                amax: [2.0; 3],
                speed: None,
                accel: None,
                altitude: None,
                start: route[0],
                start_velocity: [0.0; 3],
                waypoints,
                velocities,
                pieces,
                min_slack: 0.1,
            }
        })
        .collect();
    Plan {
        schema: SCHEMA,
        stlc_version: STLC_VERSION.into(),
        mission: "test".into(),
        mission_hash: Some(mission_hash("mission test")),
        mission_file: None,
        params: serde_json::json!({"D": 2}),
        mode: Mode::Robust,
        motion: Motion::FreeVelocity,
        waypoint_period: 1.0,
        sample_period: 0.05,
        horizon: 3.0,
        units: Units::default(),
        polynomial: PolynomialConvention::default(),
        world: Aabb {
            lo: [-2.0, -2.0, 0.0],
            hi: [2.0, 2.0, 2.0],
        },
        drones,
        guarantee: Default::default(),
        robustness: Robustness {
            smooth: 0.1,
            sampled: 0.12,
            strict: 0.11,
            satisfied: true,
            certified: true,
            threshold: 0.0,
            k: 50.0,
            continuous_lower_bound: None,
        },
        objective: None,
        solve_time_s: 0.01,
        iterations: 12,
        status: Status::Converged,
        start_index: 0,
        starts: 1,
        retries: 0,
        reason: None,
        verified: None,
        verification: None,
        unreachable: None,
        decision: Vec::new(),
    }
}

fn edited(f: impl FnOnce(&mut serde_json::Value)) -> Result<Plan, PlanFileError> {
    let mut v = serde_json::to_value(plan()).unwrap();
    f(&mut v);
    Plan::from_json(&serde_json::to_string_pretty(&v).unwrap())
}

fn message(r: Result<Plan, PlanFileError>) -> String {
    r.expect_err("the edited plan must be rejected").to_string()
}

#[test]
fn round_trips_and_keeps_every_key() {
    let p = plan();
    let json = p.to_json();
    let back = Plan::from_json(&json).unwrap();
    assert_eq!(back, p);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    for key in [
        "schema",
        "stlc_version",
        "mission",
        "mission_hash",
        "params",
        "mode",
        "motion",
        "waypoint_period",
        "sample_period",
        "horizon",
        "units",
        "polynomial",
        "world",
        "drones",
        "robustness",
        "solve_time_s",
        "iterations",
        "status",
        "start_index",
        "starts",
        "retries",
        "reason",
        "verified",
        "verification",
        "unreachable",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    for key in [
        "name",
        "vmax",
        "amax",
        "start",
        "start_velocity",
        "waypoints",
        "velocities",
        "pieces",
        "min_slack",
    ] {
        assert!(v["drones"][0].get(key).is_some(), "missing drone key {key}");
    }
    for key in [
        "smooth",
        "sampled",
        "strict",
        "satisfied",
        "certified",
        "threshold",
        "k",
        "continuous_lower_bound",
    ] {
        assert!(v["robustness"].get(key).is_some(), "missing robustness key {key}");
    }
    assert_eq!(v["drones"][0]["pieces"][0]["x"].as_array().unwrap().len(), 6);
    // Unknown keys (a newer stlc's additions) are ignored.
    let more = edited(|v| v["added_by_a_newer_stlc"] = serde_json::json!(true)).unwrap();
    assert_eq!(more, p);
}

#[test]
fn errors_are_located() {
    assert!(message(Plan::from_json("{\n  \"schema\": 1,\n")).contains("line 3"));
    assert!(message(Plan::from_json("[1]")).contains("JSON object"));
    assert!(
        message(edited(|v| v
            .as_object_mut()
            .unwrap()
            .remove("schema")
            .map(|_| ())
            .unwrap()))
        .contains("schema")
    );
    assert!(message(edited(|v| v["schema"] = 7.into())).contains("newer stlc"));
    let e = message(edited(|v| {
        v["drones"][1]["pieces"][2]["x"] = serde_json::json!([1, 2, 3])
    }));
    assert!(e.contains("drones[1].pieces[2].x") && e.contains("line"), "{e}");
    // The position once, not serde_json's "at line L column C" and then "(line L, column C)".
    assert_eq!(e.matches("line").count(), 1, "{e}");
    let e = message(Plan::from_json("{\n  \"schema\": 1,\n"));
    assert_eq!(e.matches("line").count(), 1, "{e}");
    let e = message(edited(|v| v["drones"][0]["pieces"][1]["duration"] = (-1.0).into()));
    assert!(
        e.contains("drones[0].pieces[1].duration") && e.contains("positive"),
        "{e}"
    );
    // A velocity jump at a joint, and a piece that misses its waypoint.
    let e = message(edited(|v| v["drones"][1]["pieces"][2]["y"][1] = 5.0.into()));
    assert!(e.contains("drones[1].pieces[2].y") && e.contains("not C²"), "{e}");
    let e = message(edited(|v| v["drones"][1]["pieces"][1]["y"][3] = 5.0.into()));
    assert!(
        e.contains("drones[1].waypoints[2][1]") && e.contains("piece 1 ends"),
        "{e}"
    );
    let e = message(edited(|v| v["drones"][0]["pieces"][0]["z"][0] = 0.0.into()));
    assert!(e.contains("first piece starts"), "{e}");
    let e = message(edited(|v| v["horizon"] = 4.0.into()));
    assert!(e.contains("drones[0].pieces") && e.contains("horizon"), "{e}");
    let e = message(edited(|v| v["drones"][1]["name"] = "drones[0]".into()));
    assert!(e.contains("also the name"), "{e}");
    let e = message(edited(|v| v["units"]["length"] = "mm".into()));
    assert!(e.contains("units"), "{e}");
    let e = message(edited(|v| v["sample_period"] = 0.3.into()));
    assert!(e.contains("does not divide"), "{e}");
    let e = message(edited(|v| {
        v["drones"][0]["waypoints"].as_array_mut().unwrap().pop();
    }));
    assert!(e.contains("drones[0].waypoints"), "{e}");
    // serde_json writes NaN as null: reading it back is a located error, not a NaN.
    let e = message(edited(|v| v["robustness"]["smooth"] = serde_json::Value::Null));
    assert!(e.contains("robustness.smooth"), "{e}");
}

/// An uncertified plan whose mission the reachability bound refuted.
fn refuted() -> Plan {
    let mut p = plan();
    p.robustness.strict = -0.4;
    p.robustness.certified = false;
    p.status = Status::Interrupted;
    p.starts = 3;
    p.retries = 2;
    p.reason = Some("exact strict robustness ρ(φ_s) = -0.4000 ≤ 0 (interrupted)".into());
    p.unreachable = Some(Unreachable {
        drone: "drones[1]".into(),
        region: Some("goal".into()),
        by: 3.0,
        axis: 0,
        distance: 5.0,
        reach: 3.0,
        stop_and_go: false,
    });
    p
}

#[test]
fn retries_and_unreachable_round_trip_and_are_checked() {
    let p = refuted();
    let json = p.to_json();
    assert!(
        json.contains("\"interrupted\"") && json.contains("\"retries\": 2"),
        "{json}"
    );
    assert_eq!(Plan::from_json(&json).unwrap(), p);
    // Files written before the keys existed read with their defaults.
    let mut v = serde_json::to_value(plan()).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("retries").unwrap();
    o.remove("unreachable").unwrap();
    let old = Plan::from_json(&serde_json::to_string(&v).unwrap()).unwrap();
    assert_eq!((old.retries, old.unreachable), (0, None));

    let bad = |f: fn(&mut Plan)| {
        let mut q = refuted();
        f(&mut q);
        message(Plan::from_json(&q.to_json()))
    };
    let e = bad(|q| q.retries = 4);
    assert!(e.contains("`retries`") && e.contains("3 starts"), "{e}");
    let e = bad(|q| q.robustness.certified = true);
    assert!(e.contains("`unreachable`") && e.contains("certified"), "{e}");
    let e = bad(|q| q.unreachable.as_mut().unwrap().drone = "drones[7]".into());
    assert!(e.contains("unreachable.drone") && e.contains("drones[7]"), "{e}");
    let e = bad(|q| q.unreachable.as_mut().unwrap().axis = 3);
    assert!(e.contains("unreachable.axis"), "{e}");
    let e = bad(|q| q.unreachable.as_mut().unwrap().by = -1.0);
    assert!(e.contains("unreachable.by"), "{e}");
    let e = bad(|q| q.unreachable.as_mut().unwrap().reach = 5.0);
    assert!(e.contains("unreachable.distance") && e.contains("not a proof"), "{e}");
    assert!(
        p.unreachable
            .unwrap()
            .to_string()
            .contains("drones[1] must be in `goal` by t = 3 s"),
        "the proof reads as a sentence"
    );
}

#[test]
fn samples_are_the_pieces() {
    let p = plan();
    let s = p.sample(1.5).unwrap();
    let piece = p.drones[1].pieces[1].to_piece().eval(0.5);
    assert_eq!(s[1], piece);
    assert!(p.sample(3.5).is_err());
    let trace = p.sample_trace(0.05, true).unwrap();
    assert_eq!(trace.layout.samples, 61);
    let l = trace.layout;
    let end = p.drones[0].waypoints[3];
    for (a, e) in end.iter().enumerate() {
        assert!((trace.pos[l.index(0, 60, a)] - e).abs() < 1e-12);
    }
    assert_eq!(trace.vel.len(), trace.pos.len());
}

#[test]
fn mission_hash_is_fnv1a() {
    // Reference values of 64-bit FNV-1a.
    assert_eq!(mission_hash(""), "fnv1a64:cbf29ce484222325");
    assert_eq!(mission_hash("a"), "fnv1a64:af63dc4c8601ec8c");
}
