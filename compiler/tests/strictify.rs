//! The strictification property test (`semantics.md` §7.7 item 7), the backbone of the
//! continuous-time guarantee.
//!
//! Random missions (formulas over boxes, balls, separations, point distances and velocity
//! comparisons, with aligned and non-aligned windows, open and closed ends, nesting depth up to
//! 3) and random quintic splines from the runtime's trajectory module (stop-and-go and
//! free-velocity, including overshoot between waypoints). Each drone's speed and acceleration
//! bounds are set to the tightest values its spline actually respects, which makes the margins
//! as small as the construction allows. The plan is made exactly as long as the formula's
//! horizon, so windows reach the plan end and plan-end clipping is exercised.
//!
//! For every case and every strictification variant that compiles, with h_f = 1 ms:
//!   ρ_fine(φ) ≥ ρ_d(φ_s) − R_max·h_f, and ρ_d(φ_s) > 0 ⇒ ρ_fine(φ) > 0,
//! where ρ_fine is computed by an independent evaluator of the un-normalised formula on the
//! fine grid. `STRICTIFY_CASES` overrides the case count; the ignored test runs 20 000.

mod common;

use common::*;
use stlc::check::formula::*;
use stlc::eval::Evaluator;
use stlc::passes::{Strictness, compile_with};
use stlc_runtime::spec::Samples;
use stlc_runtime::trajectory::{InitialState, Piece, State, Trajectory};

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

fn interval(rng: &mut Rng, h: f64) -> Interval {
    let aligned = rng.chance(0.5);
    let (lo, len) = if aligned {
        let lo = if rng.chance(0.4) { 0.0 } else { rng.below(10) as f64 * h };
        (lo, (2 + rng.below(14)) as f64 * h)
    } else {
        let lo = if rng.chance(0.3) { 0.0 } else { rng.range(0.0, 10.0 * h) };
        (lo, rng.range(1.5 * h, 16.0 * h))
    };
    iv(lo, lo + len, rng.chance(0.5), rng.chance(0.5))
}

/// A point on drone `d`'s trajectory at a random fine time (often between samples).
fn point_on(rng: &mut Rng, fine: &[Vec<State>], d: usize) -> [f64; 3] {
    let s = &fine[d][rng.below(fine[d].len())];
    s.pos
}

fn leaf(rng: &mut Rng, fine: &[Vec<State>]) -> Formula {
    let drones = fine.len();
    let d = rng.below(drones);
    match rng.below(10) {
        0..=2 => {
            // A box around a trajectory point; sometimes a face exactly through it.
            let c = point_on(rng, fine, d);
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for a in 0..3 {
                let (l, u) = (rng.range(0.02, 0.6), rng.range(0.02, 0.6));
                lo[a] = c[a] - l;
                hi[a] = c[a] + u;
            }
            if rng.chance(0.3) {
                let a = rng.below(3);
                if rng.chance(0.5) {
                    lo[a] = c[a];
                } else {
                    hi[a] = c[a];
                }
            }
            let f = in_box(d, "r", lo, hi);
            if rng.chance(0.4) { not(f) } else { f }
        }
        3 | 4 => {
            let c = point_on(rng, fine, d);
            let f = in_ball(d, c, rng.range(0.05, 0.8));
            if rng.chance(0.4) { not(f) } else { f }
        }
        5 | 6 if drones > 1 => {
            let e = (d + 1 + rng.below(drones - 1)) % drones;
            let f = separation(d, e, rng.range(0.02, 0.8));
            if rng.chance(0.2) { not(f) } else { f }
        }
        7 => {
            let c = point_on(rng, fine, d);
            let op = if rng.chance(0.5) {
                DistOp::AtLeast
            } else {
                DistOp::AtMost
            };
            pred(Predicate::Dist {
                drone: d,
                target: DistTarget::Point(c),
                op,
                bound: rng.range(0.05, 0.6),
            })
        }
        8 => {
            // A velocity comparison: c·v_a ≥ b, the rate bound is the acceleration bound.
            let a = rng.below(3) as u8;
            let v = fine[d][rng.below(fine[d].len())].vel[a as usize];
            let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
            pred(Predicate::Affine(Affine {
                terms: vec![(
                    Signal {
                        drone: d,
                        kind: SignalKind::Vel(a),
                    },
                    sign,
                )],
                constant: -sign * v + rng.range(-0.1, 0.1),
                dim: Dim::Speed,
            }))
        }
        _ => {
            let a = rng.below(3) as u8;
            let c = point_on(rng, fine, d)[a as usize];
            let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
            axis_ge(d, a, sign, -sign * c + rng.range(-0.05, 0.05))
        }
    }
}

fn formula(rng: &mut Rng, fine: &[Vec<State>], h: f64, depth: usize) -> Formula {
    if depth == 0 || rng.chance(0.2) {
        return leaf(rng, fine);
    }
    let sub = |rng: &mut Rng| formula(rng, fine, h, depth - 1);
    match rng.below(8) {
        0 => {
            let n = 2 + rng.below(2);
            and((0..n).map(|_| sub(rng)).collect())
        }
        1 => {
            let n = 2 + rng.below(2);
            or((0..n).map(|_| sub(rng)).collect())
        }
        2 => not(sub(rng)),
        3 => {
            let a = sub(rng);
            implies(a, sub(rng))
        }
        4 => always(interval(rng, h), sub(rng)),
        5 => eventually(interval(rng, h), sub(rng)),
        _ => {
            let i = interval(rng, h);
            let a = sub(rng);
            until(i, a, sub(rng))
        }
    }
}

/// Per drone: (vmax, amax) per axis.
type Bounds = Vec<([f64; 3], [f64; 3])>;

/// Random feasible splines; returns the fine-grid states and per-drone (vmax, amax) that the
/// splines respect on the whole continuous trajectory.
fn trajectories(rng: &mut Rng, drones: usize, segments: usize, tf: f64, fine_dt: f64) -> (Vec<Vec<State>>, Bounds) {
    let total = segments as f64 * tf;
    let steps = (total / fine_dt).round() as usize;
    let mut fine = Vec::new();
    let mut bounds = Vec::new();
    for _ in 0..drones {
        let motion = if rng.chance(0.5) {
            Motion::StopAndGo
        } else {
            Motion::FreeVelocity
        };
        let mut start = InitialState {
            pos: [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.2, 1.5)],
            vel: if motion == Motion::FreeVelocity && rng.chance(0.7) {
                [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-0.5, 0.5)]
            } else {
                [0.0; 3]
            },
        };
        let mut pieces = Vec::new();
        for _ in 0..segments {
            // Overshoot case: the next waypoint equals the current one while moving.
            let end = if rng.chance(0.25) {
                start.pos
            } else {
                let mut e = start.pos;
                for x in &mut e {
                    *x += rng.range(-0.8, 0.8) * tf;
                }
                e
            };
            let p = Piece::segment(motion, &start, end, tf);
            start = p.end_state();
            pieces.push(p);
        }
        let traj = Trajectory::new(pieces).expect("valid pieces");
        let states: Vec<State> = (0..=steps)
            .map(|i| traj.eval(i as f64 * fine_dt).expect("in range"))
            .collect();
        let mut vmax = [0.0f64; 3];
        let mut amax = [0.0f64; 3];
        let mut jmax = [0.0f64; 3];
        for s in &states {
            for a in 0..3 {
                amax[a] = amax[a].max(s.acc[a].abs());
                jmax[a] = jmax[a].max(s.jerk[a].abs());
                vmax[a] = vmax[a].max(s.vel[a].abs());
            }
        }
        // Between grid points |v| can exceed its grid max by at most sup|a|·dt/2, and sup|a| by
        // sup|jerk|·dt/2; the 1% and 1e-6 cover the (tiny) remaining higher-order terms.
        let v: [f64; 3] = std::array::from_fn(|a| 1.01 * (vmax[a] + (amax[a] + jmax[a] * fine_dt) * fine_dt) + 1e-6);
        let acc: [f64; 3] = std::array::from_fn(|a| 1.01 * (amax[a] + 2.0 * jmax[a] * fine_dt) + 1e-6);
        fine.push(states);
        bounds.push((v, acc));
    }
    (fine, bounds)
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
    let (fine, bounds) = trajectories(&mut rng, drones, max_segments, tf, h / fine_per_sample as f64);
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

/// Sliding min (or max) over offsets lo..=hi of `v`, truncated at the end of the grid (those
/// truncated values are never read by the root: the plan covers the horizon).
fn sliding(v: &[f64], lo: usize, hi: usize, min: bool) -> Vec<f64> {
    let n = v.len();
    let no_better = |x: f64, y: f64| if min { x >= y } else { x <= y };
    let mut out = vec![if min { f64::INFINITY } else { f64::NEG_INFINITY }; n];
    // Indices in the window, largest at the front; values get better towards the front.
    let mut dq: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    for t in (0..n).rev() {
        let a = t + lo;
        if a < n {
            while dq.back().is_some_and(|&j| no_better(v[j], v[a])) {
                dq.pop_back();
            }
            dq.push_back(a);
        }
        while dq.front().is_some_and(|&j| j > t + hi) {
            dq.pop_front();
        }
        if let Some(&j) = dq.front() {
            out[t] = v[j];
        }
    }
    out
}

fn fine_window(i: &Interval, dt: f64) -> (usize, usize) {
    let max = (i.hi / dt).ceil() as usize + 1;
    let js: Vec<usize> = (0..=max).filter(|&j| in_interval(j, dt, i)).collect();
    (js[0], *js.last().unwrap())
}

/// ρ(φ, t) for every fine time t, straight from the §3 table on the fine grid.
fn fine_eval(f: &Formula, s: &Signal2, dt: f64) -> Vec<f64> {
    let n = s.pos[0].len();
    match &f.kind {
        FormulaKind::True => vec![f64::INFINITY; n],
        FormulaKind::False => vec![f64::NEG_INFINITY; n],
        FormulaKind::Pred(p) => (0..n).map(|t| oracle_pred(p, s, t)).collect(),
        FormulaKind::Not(a) => fine_eval(a, s, dt).into_iter().map(|x| -x).collect(),
        FormulaKind::And(v) | FormulaKind::Or(v) => {
            let min = matches!(f.kind, FormulaKind::And(_));
            let mut acc = vec![if min { f64::INFINITY } else { f64::NEG_INFINITY }; n];
            for a in v {
                for (x, y) in acc.iter_mut().zip(fine_eval(a, s, dt)) {
                    *x = if min { x.min(y) } else { x.max(y) };
                }
            }
            acc
        }
        FormulaKind::Implies(a, b) => fine_eval(a, s, dt)
            .into_iter()
            .zip(fine_eval(b, s, dt))
            .map(|(x, y)| (-x).max(y))
            .collect(),
        FormulaKind::Always(i, a) | FormulaKind::Eventually(i, a) => {
            let (lo, hi) = fine_window(i, dt);
            sliding(&fine_eval(a, s, dt), lo, hi, matches!(f.kind, FormulaKind::Always(..)))
        }
        FormulaKind::Until(i, a, b) => {
            let (lo, hi) = fine_window(i, dt);
            let (r1, r2) = (fine_eval(a, s, dt), fine_eval(b, s, dt));
            (0..n)
                .map(|t| {
                    let mut best = f64::NEG_INFINITY;
                    let mut prefix = f64::INFINITY; // min of r1 over [t, t + j)
                    for j in 0..=hi {
                        if t + j >= n || prefix <= best {
                            break;
                        }
                        if j >= lo {
                            best = best.max(r2[t + j].min(prefix));
                        }
                        prefix = prefix.min(r1[t + j]);
                    }
                    best
                })
                .collect()
        }
    }
}

#[derive(Default, Debug)]
struct Tally {
    checked: usize,
    positive: usize,
    min_gap: f64,
}

fn run(cases: u64, seed0: u64) -> Vec<Tally> {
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
    // The fine-grid evaluator is itself checked against the §3 oracle, on a short trace.
    let mut rng = Rng(7);
    let mut compared = 0;
    for _ in 0..200 {
        let (fine, _) = trajectories(&mut rng, 2, 6, 0.5, 0.05);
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

/// Plan-end clipping at every depth: with the plan exactly as long as hrz(φ), nested universal
/// windows reach past the plan end once widened. Every such case must compile with the default
/// construction (no `horizon-exceeds-plan` for φ_s) and satisfy the bound; without clipping
/// they do not compile at all.
#[test]
fn nested_universal_windows_at_the_plan_end_compile_and_are_sound() {
    let (mut made, mut certified, mut unclipped) = (0, 0, 0);
    for c in 0..case_count(400) {
        let seed = 0xC11F_u64.wrapping_add(c.wrapping_mul(0x9E37_79B9));
        let Some(case) = make_case_with(seed, nested_universal) else {
            continue;
        };
        made += 1;
        let Some((_, positive)) = check_case(&case, Strictness::DEFAULT, "default", seed) else {
            panic!(
                "seed {seed}: the default construction rejects {:#?}: {:?}",
                case.mission.spec,
                compile_with(&case.mission, Strictness::DEFAULT).err()
            );
        };
        certified += usize::from(positive);
        let unclipped_variant = Strictness {
            half_period_margins: true,
            clip_plan_end: false,
        };
        unclipped += usize::from(compile_with(&case.mission, unclipped_variant).is_err());
    }
    eprintln!("nested universal windows: {made} cases, {certified} certified, {unclipped} rejected without clipping");
    assert!(made >= 300, "{made}");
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
