//! Each example elaborates to the formula the paper (or its own comment) writes.

use stlc::check::Override;
use stlc::check::formula::{DistOp, DistTarget, Formula, FormulaKind, Guarantee, Mission, Predicate, Shape};

use stlc::driver;

fn example(name: &str, set: &[&str]) -> Mission {
    let path = format!("{}/../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let overrides: Vec<Override> = set.iter().map(|s| Override::parse(s).unwrap()).collect();
    let front = driver::check_path(path.as_ref(), &overrides).unwrap();
    assert!(
        !front.diagnostics.has_errors(),
        "{name}: {}",
        front.diagnostics.render(&front.sources, false)
    );
    front.mission.unwrap()
}

/// The conjuncts of a formula with nested `and`s flattened.
fn conjuncts(f: &Formula) -> Vec<&Formula> {
    match &f.kind {
        FormulaKind::And(v) => v.iter().flat_map(conjuncts).collect(),
        _ => vec![f],
    }
}

fn region_name(f: &Formula) -> Option<&str> {
    match &f.kind {
        FormulaKind::Pred(Predicate::In { region, .. }) => region.name.as_deref(),
        FormulaKind::Not(a) => region_name(a),
        _ => None,
    }
}

#[derive(Default, Debug, PartialEq)]
struct ReachAvoidShape {
    avoid: usize,
    reach: usize,
    separation: usize,
}

fn reach_avoid_shape(m: &Mission) -> ReachAvoidShape {
    let mut s = ReachAvoidShape::default();
    for c in conjuncts(&m.spec) {
        match &c.kind {
            FormulaKind::Always(i, body) if i.lo == 0.0 && i.hi == 6.0 && !i.lo_open && !i.hi_open => {
                match &body.kind {
                    FormulaKind::Not(inner) if region_name(inner) == Some("unsafe") => s.avoid += 1,
                    FormulaKind::Pred(Predicate::Dist {
                        target: DistTarget::Drone(_),
                        op: DistOp::AtLeast,
                        bound,
                        ..
                    }) => {
                        assert_eq!(*bound, 0.1);
                        s.separation += 1;
                    }
                    other => panic!("unexpected always body {other:?}"),
                }
            }
            FormulaKind::Eventually(i, body) if i.lo == 0.0 && i.hi == 6.0 => {
                assert_eq!(region_name(body), Some("goal"));
                s.reach += 1;
            }
            other => panic!("unexpected conjunct {other:?}"),
        }
    }
    s
}

#[test]
fn reach_avoid_is_the_papers_eq_14() {
    let m = example("reach_avoid.fbl", &["D=3"]);
    assert_eq!(
        m.drones.iter().map(|d| d.name.as_str()).collect::<Vec<_>>(),
        ["drones[0]", "drones[1]", "drones[2]"]
    );
    assert_eq!(
        reach_avoid_shape(&m),
        ReachAvoidShape {
            avoid: 3,
            reach: 3,
            separation: 3
        }
    );
    assert_eq!(m.drones[0].vmax, [1.0; 3]);
    assert_eq!(m.drones[0].amax, [2.0; 3]);
    assert_eq!(
        (m.plan.horizon, m.plan.waypoint_period, m.plan.sample_period),
        (6.0, 1.0, 0.05)
    );
    let goal = m.regions.iter().find(|r| r.name == "goal").unwrap();
    assert_eq!(
        format!("{:?}", goal.shape),
        "Box(Aabb { lo: [1.5, 1.5, 0.5], hi: [2.0, 2.0, 1.0] })"
    );
}

#[test]
fn reach_avoid_scales_to_sixteen_drones() {
    let m = example("reach_avoid.fbl", &["D=16"]);
    assert_eq!(
        reach_avoid_shape(&m),
        ReachAvoidShape {
            avoid: 16,
            reach: 16,
            separation: 120
        }
    );
    assert_eq!(m.drones[15].name, "drones[15]");
}

#[test]
fn multi_mission_is_the_papers_x_mission() {
    let m = example("multi_mission.fbl", &["D=4"]);
    let names: Vec<&str> = m.drones.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names, ["couriers[0]", "couriers[1]", "scouts[0]", "scouts[1]"]);
    let parts = conjuncts(&m.spec);
    let mut eventually = Vec::new();
    let mut always = 0;
    for c in &parts {
        match &c.kind {
            FormulaKind::Eventually(i, body) => {
                eventually.push((region_name(body).unwrap().to_string(), i.lo, i.hi, i.lo_open, i.hi_open))
            }
            FormulaKind::Always(..) => always += 1,
            other => panic!("unexpected {other:?}"),
        }
    }
    // 2 couriers × (deliver, base) + 2 scouts × 4 zone visits.
    assert_eq!(eventually.len(), 2 * 2 + 2 * 4);
    assert!(eventually.contains(&("deliver".into(), 0.0, 10.0, false, false)));
    assert!(eventually.contains(&("base".into(), 10.0, 20.0, true, true)));
    assert!(eventually.contains(&("zone2".into(), 15.0, 20.0, true, true)));
    assert!(eventually.contains(&("zone1".into(), 10.0, 15.0, false, false)));
    // 4 drones avoid the unsafe sets, 6 pairs keep apart.
    assert_eq!(always, 4 + 6);
    assert_eq!(m.plan.horizon, 20.0);
}

#[test]
fn multi_mission_needs_an_even_fleet() {
    let path = format!("{}/../examples/multi_mission.fbl", env!("CARGO_MANIFEST_DIR"));
    let front = driver::check_path(path.as_ref(), &[Override::parse("D=5").unwrap()]).unwrap();
    assert!(front.mission.is_none());
    let text = front.diagnostics.render(&front.sources, false);
    assert!(text.contains("must be a whole number"), "{text}");
    for d in [2, 4, 6, 8] {
        let m = example("multi_mission.fbl", &[&format!("D={d}")]);
        assert_eq!(m.drones.len(), d);
    }
}

#[test]
fn every_example_checks() {
    let dir = format!("{}/../examples", env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "fbl") {
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            let m = example(&name, &[]);
            assert!(!m.drones.is_empty());
            n += 1;
        }
    }
    assert!(n >= 5, "expected at least five example missions, found {n}");
}

#[test]
fn templates_expand_in_their_own_scope() {
    let src = b"use std::patrol\nuse std::stay_in\nuse std::separation\nuse std::reach_avoid\n\
        world box(x: [-4, 4], y: [-4, 4], z: [0, 3])\n\
        region a = box(center: (2, 2, 1), half: 0.5)\nregion b = ball(center: (-2, -2, 1), radius: 0.5)\n\
        fleet f[3] { vmax = (1 m/s, 1 m/s, 0.5 m/s)  amax = 2 m/s^2 }\n\
        spec = (forall d in f: patrol(d, a, b, 4 s, 12 s) && altitude_band(d, 0.5 m, 2 m, 12 s) && speed_limit(d, 0.8 m/s, 12 s)\n\
           && visit_in_order(d, a, b, 12 s) && visit_in_order3(d, a, b, a, 12 s) && stay_out(d, b, 1 s) && reach_and_hold(d, a, 5 s, 1 s))\n\
           && separation(f, 0.2 m, 12 s) && separation_between(f - f[0], f[0], 0.3 m, 12 s) && keep_away(f[0], (0, 0, 1), 0.5 m, 12 s)\n";
    let front = driver::check_bytes("t.fbl", src, &[]);
    assert!(
        !front.diagnostics.has_errors(),
        "{}",
        front.diagnostics.render(&front.sources, false)
    );
    let m = front.mission.unwrap();
    // A vmax tuple sets the bound per axis.
    assert_eq!(m.drones[0].vmax, [1.0, 1.0, 0.5]);
    // separation_between(f - f[0], f[0]) pairs f[0] with each of the other two drones.
    let text = stlc::check::print_mission(&m);
    assert!(text.contains("dist(f[1], f[0]) >= 0.3"), "{text}");
    assert!(text.contains("dist(f[2], f[0]) >= 0.3"), "{text}");
    assert!(!text.contains("dist(f[0], f[0])"), "{text}");
    // The plan horizon defaults to the formula's, rounded up to whole segments.
    assert_eq!(m.plan.horizon, 12.0);
}

#[test]
fn pair_quantifiers_range_over_distinct_drones() {
    let src = b"world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nfleet d[3] { vmax = 1 m/s  amax = 2 m/s^2 }\n\
        spec = forall a, b in d: always[0, 1] dist(a, b) >= 0.1\n";
    let front = driver::check_bytes("t.fbl", src, &[]);
    let m = front.mission.unwrap();
    // Ordered pairs of distinct drones: 3 · 2.
    assert_eq!(conjuncts(&m.spec).len(), 6);
}

#[test]
fn single_drone_fleets_are_drones() {
    let src = b"world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\nregion goal = box(x: [1, 2], y: [1, 2], z: [0, 1])\n\
        fleet solo { vmax = 1 m/s  amax = 2 m/s^2  start = (0, 0, 0.5) }\nfleet d[2] { vmax = 1 m/s  amax = 2 m/s^2 }\n\
        group pair = d[0] + d[1]\n\
        spec = eventually[0, 5] (solo in goal) && always[0, 5] (solo.z >= 0.2 m) && (forall a in pair: always[0, 5] dist(a, solo) >= 0.3)\n";
    let front = driver::check_bytes("t.fbl", src, &[]);
    assert!(
        !front.diagnostics.has_errors(),
        "{}",
        front.diagnostics.render(&front.sources, false)
    );
    let m = front.mission.unwrap();
    assert_eq!(m.drones[0].name, "solo");
    assert_eq!(m.drones[0].start, Some([0.0, 0.0, 0.5]));
    let text = stlc::check::print_mission(&m);
    assert!(
        text.contains("eventually[0, 5] (solo in goal)") && text.contains("dist(d[1], solo) >= 0.3"),
        "{text}"
    );
}

/// Every `in` predicate of a formula: (drone, region name).
fn memberships(f: &Formula) -> Vec<(usize, String)> {
    match &f.kind {
        FormulaKind::Pred(Predicate::In { drone, region }) => {
            vec![(*drone, region.name.clone().unwrap_or_default())]
        }
        FormulaKind::Pred(_) | FormulaKind::True | FormulaKind::False => vec![],
        FormulaKind::Not(a) | FormulaKind::Always(_, a) | FormulaKind::Eventually(_, a) => memberships(a),
        FormulaKind::And(v) | FormulaKind::Or(v) => v.iter().flat_map(memberships).collect(),
        FormulaKind::Until(_, a, b) | FormulaKind::Implies(a, b) => {
            memberships(a).into_iter().chain(memberships(b)).collect()
        }
    }
}

fn checks(src: &str) -> Mission {
    let front = driver::check_bytes("t.fbl", src.as_bytes(), &[]);
    assert!(
        !front.diagnostics.has_errors(),
        "{}",
        front.diagnostics.render(&front.sources, false)
    );
    front.mission.unwrap()
}

#[test]
fn planar_and_prism_shapes_elaborate_to_their_own_kinds() {
    let m = checks(
        "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\n\
         region a = box(x: [0, 1], y: [0, 1])\n\
         region b = box(x: [0, 1], y: [0, 1], z: any)\n\
         region c = box(x: [0, 1], y: [0, 1], z: [0, 1])\n\
         region d = cylinder(center: (0.5, -1), radius: 40 cm)\n\
         region e = cylinder(center: (0.5, -1), radius: 0.4, z: [0.5, 1.5])\n\
         region f = prism(points: [(0, 0), (0, 1), (1, 0)], z: [0, 1])\n\
         fleet q { vmax = 1 m/s  amax = 2 m/s^2 }\n\
         spec = always[0, 2] (q in a || q in b || q in c || q in d || q in e || q in f)\n",
    );
    let shape = |n: &str| &m.regions.iter().find(|r| r.name == n).unwrap().shape;
    assert_eq!(
        *shape("a"),
        Shape::PlanarBox {
            lo: [0.0, 0.0],
            hi: [1.0, 1.0]
        }
    );
    // `z: any` is the planar box spelled out.
    assert_eq!(shape("a"), shape("b"));
    assert!(matches!(shape("c"), Shape::Box(_)));
    assert_eq!(
        *shape("d"),
        Shape::Cylinder {
            center: [0.5, -1.0],
            radius: 0.4,
            z: None
        }
    );
    assert_eq!(
        *shape("e"),
        Shape::Cylinder {
            center: [0.5, -1.0],
            radius: 0.4,
            z: Some([0.5, 1.5])
        }
    );
    // Written clockwise, stored counter-clockwise (the edge rows point outward).
    let Shape::Prism { points, z } = shape("f") else {
        panic!("{:?}", shape("f"))
    };
    assert_eq!(*z, Some([0.0, 1.0]));
    let area2: f64 = (0..points.len())
        .map(|i| {
            let (p, q) = (points[i], points[(i + 1) % points.len()]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum();
    assert!((area2 - 1.0).abs() < 1e-12, "{points:?}");
}

#[test]
fn exists_over_stones_expands_to_one_membership_per_stone() {
    let m = example("stepping_stones.fbl", &[]);
    assert_eq!(m.plan.guarantee, Guarantee::Samples);
    let stones = m.region_sets.iter().find(|s| s.name == "stones").unwrap();
    assert_eq!(stones.members.len(), 15);
    assert!(!stones.set);
    let FormulaKind::Always(_, body) = &conjuncts(&m.spec)[0].kind else {
        panic!("{:?}", m.spec)
    };
    let FormulaKind::Implies(_, on_a_stone) = &body.kind else {
        panic!("{body:?}")
    };
    let FormulaKind::Or(alternatives) = &on_a_stone.kind else {
        panic!("{on_a_stone:?}")
    };
    let names: Vec<String> = alternatives.iter().flat_map(memberships).map(|(_, n)| n).collect();
    let expected: Vec<String> = (0..15).map(|i| format!("stones[{i}]")).collect();
    assert_eq!(names, expected);
}

#[test]
fn any_of_an_array_is_the_disjunction_of_its_members() {
    let m = example("keys_doors_2d.fbl", &[]);
    let FormulaKind::Always(_, body) = &conjuncts(&m.spec)[0].kind else {
        panic!("{:?}", m.spec)
    };
    let FormulaKind::Not(walls) = &body.kind else {
        panic!("{body:?}")
    };
    assert!(
        matches!(walls.kind, FormulaKind::Or(ref v) if v.len() == 2),
        "{walls:?}"
    );
    assert_eq!(
        memberships(walls),
        [(0, "walls[0]".to_string()), (0, "walls[1]".to_string())]
    );
    for r in m.regions.iter().filter(|r| r.name.starts_with("walls")) {
        assert!(matches!(r.shape, Shape::PlanarBox { .. }), "{r:?}");
    }
    // Writing the disjunction out by hand elaborates to the same formula.
    let by_hand = checks(
        &std::fs::read_to_string(format!("{}/../examples/keys_doors_2d.fbl", env!("CARGO_MANIFEST_DIR")))
            .unwrap()
            .replace("!(drone in any(walls))", "!(drone in walls[0] || drone in walls[1])"),
    );
    assert_eq!(stlc::check::print_mission(&by_hand), stlc::check::print_mission(&m));
}

#[test]
fn quantifiers_over_regions_take_filters_unions_and_differences() {
    let m = checks(
        "world box(x: [-2, 2], y: [-2, 2], z: [0, 2])\n\
         region stones = [box(x: [-1.5, -1], y: [0, 0.5]), box(x: [0, 0.5], y: [0, 0.5]), cylinder(center: (1.2, 0.2), radius: 0.3)]\n\
         region door = prism(points: [(-0.5, -1.5), (0.5, -1.5), (0, -1)], z: [0, 1.5])\n\
         regions obstacles = {door}\n\
         fleet drones[2] { vmax = 1 m/s  amax = 2 m/s^2 }\n\
         spec = (forall d in drones: exists r in stones, r != stones[1]: eventually[0, 5] (d in r))\n\
           && (forall r in obstacles + stones[2]: always[0, 5] !(drones[0] in r))\n\
           && eventually[0, 5] (drones[1] in any(stones - {stones[2]}))\n",
    );
    let parts = conjuncts(&m.spec);
    assert_eq!(parts.len(), 2 + 2 + 1, "{parts:?}");
    // exists with a filter: stones[0] or stones[2], for each drone.
    for (d, part) in parts[..2].iter().enumerate() {
        assert!(matches!(part.kind, FormulaKind::Or(ref v) if v.len() == 2), "{part:?}");
        assert_eq!(memberships(part), [(d, "stones[0]".into()), (d, "stones[2]".into())]);
    }
    // forall over a union: one conjunct per member, in order.
    assert_eq!(memberships(parts[2]), [(0, "door".to_string())]);
    assert_eq!(memberships(parts[3]), [(0, "stones[2]".to_string())]);
    // any() over a difference.
    assert_eq!(
        memberships(parts[4]),
        [(1, "stones[0]".into()), (1, "stones[1]".into())]
    );
}
