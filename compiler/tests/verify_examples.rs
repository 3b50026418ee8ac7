//! Every bundled example, planned and then verified on its pieces: the dense-time verifier and
//! the planner's certificate agree that the plan satisfies the mission, the certified bound
//! never exceeds the robustness on a 1 ms grid, and it is at least the planner's ρ(φ_s) minus
//! the documented slack (docs/semantics.md, "Verifying a plan").

use std::path::Path;
use stlc::check::formula::Mission;
use stlc::driver;
use stlc::eval::IrEvaluator;
use stlc::ir::Ir;
use stlc::passes::compile;
use stlc::planning::{self, Starts};
use stlc::verify::{self, Fleet, Options, Verdict};
use stlc_runtime::optimize::{Mode, PlannerOptions};
use stlc_runtime::spec::Samples;
use stlc_runtime::trajectory::{Piece, Trajectory};

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// Nesting depth of temporal operators.
fn temporal_depth(ir: &Ir) -> usize {
    let mut d = vec![0usize; ir.len()];
    for (id, n) in ir.nodes.iter().enumerate() {
        let below = n.children().iter().map(|&c| d[c]).max().unwrap_or(0);
        d[id] = below + usize::from(n.window().is_some());
    }
    d[ir.root()]
}

fn samples(trajs: &[Trajectory], h: f64, n: usize, velocity: bool) -> (Vec<f64>, Vec<f64>) {
    let (mut pos, mut vel) = (Vec::new(), Vec::new());
    for t in trajs {
        for i in 0..n {
            let s = t.eval(i as f64 * h).unwrap();
            pos.extend_from_slice(&s.pos);
            if velocity {
                vel.extend_from_slice(&s.vel);
            }
        }
    }
    (pos, vel)
}

/// ρ(φ) on a 1 ms grid: the mission lowered at dt' = 1 ms, evaluated on the pieces sampled there.
fn rho_1ms(mission: &Mission, trajs: &[Trajectory]) -> f64 {
    let mut m = mission.clone();
    m.plan.sample_period = 0.001;
    let c = compile(&m).expect("the mission compiles at 1 ms");
    let n = c.info.samples();
    let (pos, vel) = samples(trajs, 0.001, n, c.info.uses_velocity);
    let mut ev = IrEvaluator::new(c.phi.clone(), trajs.len());
    ev.exact(Samples { pos: &pos, vel: &vel }, n).unwrap()
}

fn check(file: &str, starts: Starts) {
    let mut front = driver::check_path(&root().join(file), &[]).unwrap();
    let compiled = front.compile().unwrap_or_else(|| panic!("{file} compiles"));
    let mission = front.mission.clone().unwrap();
    let positions = planning::start_positions(&compiled, &mission, &starts).unwrap();
    let options = PlannerOptions {
        mode: Mode::Boolean,
        ..PlannerOptions::default()
    };
    let plan = planning::plan(&compiled, &mission, &positions, options).unwrap();
    assert!(
        plan.certified(),
        "{file}: the planner does not certify its plan: {:?}",
        plan.reason
    );
    let trajs: Vec<Trajectory> = plan
        .drones
        .iter()
        .map(|d| {
            let pieces = d
                .pieces
                .iter()
                .map(|p| Piece {
                    duration: p.duration,
                    coeffs: [p.x, p.y, p.z],
                })
                .collect();
            Trajectory::new(pieces).unwrap()
        })
        .collect();
    let opts = Options::default();
    let v = verify::verify_plan(&compiled, &mission, &trajs, None, &opts).unwrap();
    // Pruning the bound and skipping the satisfaction sets change nothing in the report.
    let full = verify::verify_plan(&compiled, &mission, &trajs, None, &Options::exhaustive()).unwrap();
    assert_eq!(v, full, "{file}: pruned and exhaustive verification differ");
    // Conjuncts verified one after another or on several threads at once: the same report,
    // rows in conjunct order.
    for threads in [1, 3] {
        let on = verify::verify_plan(&compiled, &mission, &trajs, None, &opts.with_threads(threads)).unwrap();
        assert_eq!(on, v, "{file}: verification on {threads} threads differs");
    }
    assert_eq!(v.verdict, Verdict::Satisfied, "{file}: {v}");
    let fine = rho_1ms(&mission, &trajs);
    let strict = plan.robustness.strict;
    let r_max = compiled.phi.predicates().map(|(_, p)| p.rate).fold(0.0, f64::max);
    let slack = (temporal_depth(&compiled.phi) + 1) as f64 * r_max * v.grid_cell;
    eprintln!(
        "{file}: verified, bound {:.5} ≤ ρ_1ms {:.5}; ρ(φ_s) = {:.5}, slack {:.5}",
        v.continuous_lower_bound, fine, strict, slack
    );
    assert!(
        v.continuous_lower_bound <= fine + 1e-12,
        "{file}: bound above the 1 ms robustness"
    );
    assert!(
        v.continuous_lower_bound > 0.0,
        "{file}: the bound does not confirm satisfaction"
    );
    assert!(
        v.continuous_lower_bound >= strict - slack,
        "{file}: bound {} below ρ(φ_s) {strict} − slack {slack}",
        v.continuous_lower_bound
    );
    // The conjunct-by-conjunct verification is the verification of φ itself.
    let whole = verify::verify(&compiled.phi, &Fleet::new(&trajs).unwrap(), &opts).unwrap();
    assert_eq!(whole.verdict, v.verdict);
    assert!(
        (whole.lower_bound - v.continuous_lower_bound).abs() < 1e-12,
        "{file}: {} vs {}",
        whole.lower_bound,
        v.continuous_lower_bound
    );
    // Margins: one row per conjunct, each drone's row the lowest of its conjuncts.
    assert!(!v.margins.conjuncts.is_empty());
    assert_eq!(v.margins.drones.len(), mission.drones.len());
}

#[test]
fn reach_avoid_plan_verifies() {
    check("examples/reach_avoid.fbl", Starts::Random(1));
}

#[test]
fn multi_mission_plan_verifies() {
    check("examples/multi_mission.fbl", Starts::Random(1));
}

#[test]
fn package_delivery_plan_verifies() {
    check("examples/package_delivery.fbl", Starts::Random(1));
}

#[test]
fn surveillance_loop_plan_verifies() {
    check("examples/surveillance_loop.fbl", Starts::Random(2));
}

#[test]
fn corridor_plan_verifies() {
    let text = std::fs::read_to_string(root().join("examples/corridor.starts.json")).unwrap();
    let names = vec!["drones[0]".to_string(), "drones[1]".to_string()];
    check(
        "examples/corridor.fbl",
        Starts::Given(planning::parse_starts(&text, &names).unwrap()),
    );
}

#[test]
fn keys_doors_2d_plan_verifies() {
    // Planar walls and doors: the verifier sees only their x and y faces.
    check("examples/keys_doors_2d.fbl", Starts::Declared);
}
