//! The strictification property test (`docs/semantics.md` §8, "Evidence"), the backbone of the
//! continuous-time guarantee.
//!
//! Random missions (formulas over boxes, boxes unbounded in z, vertical cylinders with and
//! without a z range, convex prisms with and without one, balls, separations, point distances
//! and velocity comparisons, with aligned and non-aligned windows, open and closed ends,
//! nesting depth up to 3; generated in `common/random.rs`) and random quintic splines from the runtime's trajectory module (stop-and-go and
//! free-velocity, including overshoot between waypoints). Each drone's speed and acceleration
//! bounds are set to the tightest values its spline actually respects, per axis and (for half
//! the drones) Euclidean, which makes the margins as small as the construction allows. The plan is made exactly as long as the formula's
//! horizon, so windows reach the plan end and plan-end clipping is exercised.
//!
//! For every case and every strictification variant that compiles, with h_f = 1 ms:
//!   ρ_fine(φ) ≥ ρ_d(φ_s) − R_max·h_f, and ρ_d(φ_s) > 0 ⇒ ρ_fine(φ) > 0,
//! where ρ_fine is computed by an independent evaluator of the un-normalised formula on the
//! fine grid. `STRICTIFY_CASES` overrides the case count; the ignored test runs 20 000.
//! `STRICTIFY_SEED=<seed>` checks that one case (the seed a failure reports) instead, e.g.
//! `STRICTIFY_SEED=4164822369991 cargo test --release -p stlc --test strictify -- --ignored
//! strictification_long_run`.

mod common;

use common::random::*;
use common::*;
use stlc::check::formula::*;
use stlc::diag::Code;
use stlc::eval::Evaluator;
use stlc::passes::{Strictness, compile_with};
use stlc_runtime::spec::Samples;
use stlc_runtime::trajectory::State;

const VARIANTS: [(Strictness, &str); 4] = [
    (Strictness::DEFAULT, "half-period margins + plan-end clipping (default)"),
    (
        Strictness {
            half_period_margins: true,
            clip_plan_end: false,
        },
        "half-period margins only",
    ),
    (
        Strictness {
            half_period_margins: false,
            clip_plan_end: true,
        },
        "plan-end clipping only",
    ),
    (Strictness::BASELINE, "baseline"),
];

struct Case {
    mission: Mission,
    /// Fine-grid states per drone.
    fine: Vec<Vec<State>>,
    h: f64,
    fine_per_sample: usize,
}

fn make_case(seed: u64) -> Option<Case> {
    make_case_with(seed, |rng, fine, h| {
        let depth = 1 + rng.below(3);
        formula(rng, fine, h, depth)
    })
}

/// A case whose formula `spec` draws, on random splines, with the plan as long as hrz(φ).
fn make_case_with(seed: u64, spec: impl Fn(&mut Rng, &[Vec<State>], f64) -> Formula) -> Option<Case> {
    let mut rng = Rng(seed);
    // Coarse periods make the sampling gap large against the splines' curvature, which is
    // where a too-small margin or window shift would show.
    let h: f64 = [0.05, 0.05, 0.1, 0.25][rng.below(4)];
    let tf = if rng.chance(0.5) { 0.5 } else { 1.0 };
    let fine_per_sample = (h / 0.001).round() as usize;
    let drones = 1 + rng.below(3);
    // Generate splines long enough for any depth-3 formula, then size the plan to the horizon.
    let max_segments = 8;
    let (fine, bounds, _) = trajectories(&mut rng, drones, max_segments, tf, h / fine_per_sample as f64);
    let spec = spec(&mut rng, &fine, h);
    let mut m = mission(
        drones,
        spec,
        max_segments as f64 * tf,
        tf,
        h,
        SmoothingKind::Sound,
        Some(50.0),
    );
    for (d, (v, a)) in m.drones.iter_mut().zip(&bounds) {
        d.vmax = *v;
        d.amax = *a;
    }
    // Half the drones also get the tightest Euclidean speed and acceleration bounds their
    // splines respect (grid maxima widened as for the per-axis ones): the rates then use
    // min(v̄_a, speed) and min(ā_a, accel) per axis.
    // Drawn from their own stream, so that the cases stay those of the per-axis test.
    let mut euclidean = Rng(seed ^ 0x9e37_79b9_7f4a_7c15);
    for (d, states) in m.drones.iter_mut().zip(&fine) {
        if euclidean.chance(0.5) {
            let dt = h / fine_per_sample as f64;
            let norm = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let peak = |f: &dyn Fn(&State) -> [f64; 3]| states.iter().map(|s| norm(f(s))).fold(0.0, f64::max);
            let (v, a, j) = (peak(&|s| s.vel), peak(&|s| s.acc), peak(&|s| s.jerk));
            d.speed = Some(1.01 * (v + (a + j * dt) * dt) + 1e-6);
            d.accel = Some(1.01 * (a + 2.0 * j * dt) + 1e-6);
        }
    }
    // The shortest plan that holds hrz(φ): windows then reach the plan end.
    let hz = compile_with(&m, Strictness::DEFAULT).ok()?.horizon.seconds;
    let segments = ((hz / tf) - 1e-9).ceil().max(1.0) as usize;
    m.plan.horizon = segments as f64 * tf;
    let keep = segments * (tf / h).round() as usize * fine_per_sample + 1;
    let fine = fine.into_iter().map(|mut s| {
        s.truncate(keep);
        s
    });
    Some(Case {
        mission: m,
        fine: fine.collect(),
        h,
        fine_per_sample,
    })
}

#[derive(Default, Debug)]
struct Tally {
    checked: usize,
    positive: usize,
    min_gap: f64,
}

fn run(cases: u64, seed0: u64) -> Vec<Tally> {
    let (cases, seed0) = match std::env::var("STRICTIFY_SEED") {
        Ok(s) => (
            1,
            s.parse()
                .expect("STRICTIFY_SEED is a case's seed (an unsigned integer)"),
        ),
        Err(_) => (cases, seed0),
    };
    let mut tallies: Vec<Tally> = VARIANTS
        .iter()
        .map(|_| Tally {
            min_gap: f64::INFINITY,
            ..Tally::default()
        })
        .collect();
    let mut made = 0;
    for c in 0..cases {
        let seed = seed0.wrapping_add(c.wrapping_mul(0x9E37_79B9));
        let Some(case) = make_case(seed) else { continue };
        made += 1;
        for (v, (strictness, name)) in VARIANTS.iter().enumerate() {
            let Some((gap, positive)) = check_case(&case, *strictness, name, seed) else {
                continue;
            };
            let t = &mut tallies[v];
            t.checked += 1;
            t.min_gap = t.min_gap.min(gap);
            t.positive += usize::from(positive);
        }
    }
    assert!(made as u64 * 10 >= cases * 7, "only {made} of {cases} cases generated");
    for (t, (_, name)) in tallies.iter().zip(VARIANTS) {
        eprintln!(
            "strictify [{name}]: {} checks, {} with ρ_d(φ_s) > 0, 0 counterexamples, min (ρ_fine − ρ_d(φ_s) + R·h_f) = {:.3e}",
            t.checked, t.positive, t.min_gap
        );
    }
    tallies
}

/// Checks one case under one variant: `None` when the variant does not compile it, else
/// ρ_fine(φ) − ρ_d(φ_s) + R_max·h_f and whether ρ_d(φ_s) > 0. Panics on a counterexample.
fn check_case(case: &Case, strictness: Strictness, name: &str, seed: u64) -> Option<(f64, bool)> {
    let compiled = compile_with(&case.mission, strictness).ok()?;
    let dt = case.h / case.fine_per_sample as f64;
    let drones = case.fine.len();
    let fine_sig = Signal2 {
        pos: case.fine.iter().map(|s| s.iter().map(|x| x.pos).collect()).collect(),
        vel: case.fine.iter().map(|s| s.iter().map(|x| x.vel).collect()).collect(),
    };
    let rho_fine = fine_eval(&case.mission.spec, &fine_sig, dt)[0];
    // Plan samples: every fine_per_sample-th fine state.
    let samples = (case.fine[0].len() - 1) / case.fine_per_sample + 1;
    let mut pos = vec![0.0; drones * samples * 3];
    let mut vel = vec![0.0; drones * samples * 3];
    for d in 0..drones {
        for i in 0..samples {
            let st = &case.fine[d][i * case.fine_per_sample];
            pos[(d * samples + i) * 3..][..3].copy_from_slice(&st.pos);
            vel[(d * samples + i) * 3..][..3].copy_from_slice(&st.vel);
        }
    }
    assert_eq!(compiled.info.samples(), samples);
    let mut ev = Evaluator::new(&compiled);
    let s = Samples {
        pos: &pos,
        vel: if compiled.info.uses_velocity { &vel } else { &[] },
    };
    let rho_s = ev.strict_robustness_on(s, samples).unwrap();
    let r_max = compiled.phi_s.predicates().map(|(_, p)| p.rate).fold(0.0, f64::max);
    let fail = |what: &str| {
        panic!(
            "{what} [{name}] seed {seed}: ρ_fine(φ) = {rho_fine}, ρ_d(φ_s) = {rho_s}, R_max·h_f = {}\n\
             formula: {:#?}\nφ_s:\n{}",
            r_max * dt,
            case.mission.spec,
            compiled.phi_s
        )
    };
    if rho_fine < rho_s - r_max * dt - 1e-9 {
        fail("inequality violated");
    }
    if rho_s > 0.0 && rho_fine <= 0.0 {
        fail("certificate violated");
    }
    Some((rho_fine - rho_s + r_max * dt, rho_s > 0.0))
}

/// Nested universal windows under other operators, with the outer window's end on the plan
/// end: `□ □ ψ`, `□ ◇ □ ψ`, `□ ¬◇ ψ` (a universal window under a negation), `(□ ψ) U ψ′`,
/// `□ (ψ R ψ′)`, where ψ may itself be temporal.
fn nested_universal(rng: &mut Rng, fine: &[Vec<State>], h: f64) -> Formula {
    let inner = |rng: &mut Rng| {
        if rng.chance(0.5) {
            leaf(rng, fine)
        } else {
            always(interval(rng, h), leaf(rng, fine))
        }
    };
    let body = match rng.below(5) {
        0 => always(interval(rng, h), inner(rng)),
        1 => eventually(interval(rng, h), always(interval(rng, h), inner(rng))),
        2 => not(eventually(interval(rng, h), not(inner(rng)))),
        3 => {
            let a = always(interval(rng, h), inner(rng));
            until(interval(rng, h), a, inner(rng))
        }
        _ => {
            let (a, b) = (inner(rng), inner(rng));
            not(until(interval(rng, h), not(a), not(b)))
        }
    };
    always(interval(rng, h), body)
}

fn case_count(default: u64) -> u64 {
    std::env::var("STRICTIFY_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
fn strictified_sampled_robustness_bounds_fine_grid_robustness() {
    let tallies = run(case_count(1500), 0x5EED);
    let default = &tallies[0];
    assert!(default.checked >= 1000, "{default:?}");
    // The test is only meaningful if many cases are certified by ρ_d(φ_s) > 0.
    assert!(default.positive * 10 >= default.checked, "{default:?}");
}

#[test]
#[ignore = "long run: 20 000 missions (about a minute in release)"]
fn strictification_long_run() {
    run(case_count(20_000), 0xC0FFEE);
}

#[test]
fn fine_evaluator_agrees_with_the_oracle_on_a_coarse_grid() {
    // The fine-grid evaluator is itself checked against the `docs/semantics.md` §3 oracle, on a
    // short trace.
    let mut rng = Rng(7);
    let mut compared = 0;
    for _ in 0..200 {
        let (fine, _, _) = trajectories(&mut rng, 2, 6, 0.5, 0.05);
        let spec = formula(&mut rng, &fine, 0.05, 3);
        let sig = Signal2 {
            pos: fine.iter().map(|s| s.iter().map(|x| x.pos).collect()).collect(),
            vel: fine.iter().map(|s| s.iter().map(|x| x.vel).collect()).collect(),
        };
        let all = fine_eval(&spec, &sig, 0.05);
        // Only times whose windows stay inside the trace are comparable.
        let m = mission(2, spec.clone(), 10.0, 0.5, 0.05, SmoothingKind::Sound, None);
        let Ok(c) = compile_with(&m, Strictness::DEFAULT) else {
            continue;
        };
        let hz = c.horizon.samples;
        if hz >= 50 {
            continue;
        }
        compared += 1;
        let n = sig.pos[0].len();
        for (t, &value) in all.iter().enumerate().take(n - hz) {
            let o = oracle(&spec, &sig, 0.05, t);
            assert!((value - o).abs() < 1e-12 || (value == o), "t = {t}: {value} vs {o}");
        }
    }
    assert!(compared >= 50, "{compared}");
}

/// hrz(φ) in seconds: the intervals' upper ends, which misaligned ends put past the sampled
/// horizon (rounded inward).
fn continuous_horizon(f: &Formula) -> f64 {
    match &f.kind {
        FormulaKind::True | FormulaKind::False | FormulaKind::Pred(_) => 0.0,
        FormulaKind::Not(a) => continuous_horizon(a),
        FormulaKind::And(v) | FormulaKind::Or(v) => v.iter().map(continuous_horizon).fold(0.0, f64::max),
        FormulaKind::Implies(a, b) => continuous_horizon(a).max(continuous_horizon(b)),
        FormulaKind::Always(i, a) | FormulaKind::Eventually(i, a) => i.hi + continuous_horizon(a),
        FormulaKind::Until(i, a, b) => i.hi + continuous_horizon(a).max(continuous_horizon(b)),
    }
}

/// Plan-end clipping at every depth: with the plan exactly as long as the sampled hrz(φ),
/// nested universal windows reach past the plan end once widened. Every such case whose
/// continuous horizon fits the plan must compile with the default construction (no
/// `horizon-exceeds-plan` for φ_s) and satisfy the bound; without clipping they do not compile
/// at all. Where misaligned upper ends put the continuous horizon past the plan, the clip moves
/// out with it (`docs/semantics.md` §8) and φ_s may then need a longer plan: the only rejection
/// allowed.
#[test]
fn nested_universal_windows_at_the_plan_end_compile_and_are_sound() {
    let (mut made, mut certified, mut unclipped, mut longer) = (0, 0, 0, 0);
    for c in 0..case_count(400) {
        let seed = 0xC11F_u64.wrapping_add(c.wrapping_mul(0x9E37_79B9));
        let Some(case) = make_case_with(seed, nested_universal) else {
            continue;
        };
        made += 1;
        let unclipped_variant = Strictness {
            half_period_margins: true,
            clip_plan_end: false,
        };
        unclipped += usize::from(compile_with(&case.mission, unclipped_variant).is_err());
        let Some((_, positive)) = check_case(&case, Strictness::DEFAULT, "default", seed) else {
            let err = compile_with(&case.mission, Strictness::DEFAULT).err();
            let past_plan = continuous_horizon(&case.mission.spec) > case.mission.plan.horizon + 1e-9;
            let only_horizon = err.as_ref().is_some_and(|e| {
                e.iter()
                    .filter(|d| d.is_error())
                    .all(|d| d.code == Code::HorizonExceedsPlan)
            });
            assert!(
                past_plan && only_horizon,
                "seed {seed}: the default construction rejects {:#?}: {err:?}",
                case.mission.spec
            );
            longer += 1;
            continue;
        };
        certified += usize::from(positive);
    }
    eprintln!(
        "nested universal windows: {made} cases, {certified} certified, {unclipped} rejected without clipping, \
         {longer} needing a longer plan (continuous horizon past it)"
    );
    assert!(made >= 300, "{made}");
    assert!(longer * 5 <= made, "{longer} of {made} cases need a longer plan");
    assert!(
        certified * 20 >= made,
        "too few certified cases to mean anything: {certified} of {made}"
    );
    // About a third of the family reaches past the plan end at some depth (the rest ends
    // earlier inside it): those are the cases this test is for.
    assert!(
        unclipped * 5 >= made,
        "the family should need clipping: {unclipped} of {made}"
    );
}

/// The long run's seed 4164822369991, minimised: `□(0.97, 3.24] ◇(0, 2.15) (x ≤ 1.74)` at
/// h = 0.25 s. The sampled horizon is 12 + 8 samples = 5 s, so the plan is 5 s (N·H = 20), but
/// the misaligned upper ends put the continuous horizon at 5.39 s. Times t′ ∈ (2.875, 3.24] of
/// the □ are reachable and round to samples 12 and 13 of its widened window 3..13; a clip from
/// the plan end, ⌊20 + ½ − 2.15/h⌋ = 11, dropped them and certified ρ_d(φ_s) = 1.2175 against
/// ρ_fine = 1.2043 (the seed's own case: 1.2179 against 1.2090). The clip comes from
/// max(T_plan, hrz φ) (`docs/semantics.md` §8): here 13, so nothing is clipped.
#[test]
fn clipping_counts_the_continuous_horizon_past_the_plan_end() {
    let seed = 4_164_822_369_991;
    let case = make_case_with(seed, |_, _, _| {
        always(
            iv(0.97, 3.24, true, false),
            eventually(iv(0.0, 2.15, true, true), axis_ge(0, 0, -1.0, 1.74)),
        )
    })
    .expect("the case compiles");
    assert_eq!((case.h, case.mission.plan.horizon), (0.25, 5.0));
    let compiled = compile_with(&case.mission, Strictness::DEFAULT).unwrap();
    for (strictness, name) in VARIANTS {
        check_case(&case, strictness, name, seed);
    }
    let listing = compiled.phi_s.to_string();
    assert!(!listing.contains("clip@"), "{listing}");
}
