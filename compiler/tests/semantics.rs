//! Semantics of the IR and the reference evaluator: hand-computed operator cases, window
//! offsets, the Until convention, horizon, diagnostics, attribution, and property tests against
//! the oracle of `common` (plain loops over the un-normalised formula).

mod common;

use common::*;
use proptest::prelude::*;
use stlc::check::formula::*;
use stlc::eval::{EvalError, Evaluator, IrEvaluator, ReportError, eval_report};
use stlc::ir::NodeKind;
use stlc::passes::{Strictness, compile, compile_with, nnf, smoothing};
use stlc_runtime::spec::{SampleGradient, Samples, Specification};
use stlc_runtime::trace::{Trace, parse_trace, write_trace};

/// A one-drone trace with x = xs[i], y = ys[i] (or 0), z = 0.
fn xy(xs: &[f64], ys: &[f64]) -> Vec<f64> {
    let mut v = Vec::new();
    for (i, x) in xs.iter().enumerate() {
        v.extend([*x, ys.get(i).copied().unwrap_or(0.0), 0.0]);
    }
    v
}

/// ρ(φ) of `spec` over one drone whose x and y follow `xs`, `ys`, at period h with a plan of
/// (len − 1)·h seconds (Tf = h).
fn rho(spec: Formula, h: f64, xs: &[f64], ys: &[f64]) -> f64 {
    let n = xs.len();
    let m = mission(1, spec, (n - 1) as f64 * h, h, h, SmoothingKind::Sound, Some(50.0));
    // φ only: strictification would reject the short existential windows of these cases.
    let ir = match nnf::lower(&m, &m.spec) {
        Ok(nnf::Lowered::Ir(ir)) => ir,
        other => panic!("{other:?}"),
    };
    let pos = xy(xs, ys);
    let r = IrEvaluator::new(ir, 1)
        .exact(Samples { pos: &pos, vel: &[] }, n)
        .unwrap();
    let oracle_value = oracle(&m.spec, &Signal2::from_flat(1, n, &pos, &[]), h, 0);
    assert!(
        (r - oracle_value).abs() < 1e-12,
        "evaluator {r} vs oracle {oracle_value}"
    );
    r
}

fn p() -> Formula {
    axis_ge(0, 0, 1.0, 0.0)
}
fn q() -> Formula {
    axis_ge(0, 1, 1.0, 0.0)
}

const XS: [f64; 11] = [1.0, 3.0, -2.0, 5.0, 0.5, 4.0, -1.0, 2.0, 2.5, -0.5, 1.5];
const YS: [f64; 11] = [-1.0, -2.0, 0.5, -3.0, 2.0, -1.0, 1.0, 0.0, 3.0, 1.0, -4.0];

#[test]
fn boolean_operators_on_a_hand_trace() {
    let h = 0.1;
    assert_eq!(rho(p(), h, &XS, &YS), 1.0);
    assert_eq!(rho(not(p()), h, &XS, &YS), -1.0);
    assert_eq!(rho(and(vec![p(), q()]), h, &XS, &YS), -1.0);
    assert_eq!(rho(or(vec![p(), q()]), h, &XS, &YS), 1.0);
    assert_eq!(rho(implies(p(), q()), h, &XS, &YS), -1.0);
    assert_eq!(rho(implies(q(), p()), h, &XS, &YS), 1.0);
    assert_eq!(rho(not(and(vec![p(), not(q())])), h, &XS, &YS), -1.0);
}

#[test]
fn temporal_operators_on_a_hand_trace() {
    let h = 0.1;
    assert_eq!(rho(always(closed(0.0, 0.3), p()), h, &XS, &YS), -2.0);
    assert_eq!(rho(always(closed(0.0, 0.1), p()), h, &XS, &YS), 1.0);
    assert_eq!(rho(eventually(closed(0.1, 0.2), p()), h, &XS, &YS), 3.0);
    // (0.1, 0.3) holds only offset 2.
    assert_eq!(rho(eventually(iv(0.1, 0.3, true, true), p()), h, &XS, &YS), -2.0);
    assert_eq!(rho(eventually(iv(0.1, 0.3, true, false), p()), h, &XS, &YS), 5.0);
    // Non-aligned ends: [0.15, 0.45] holds offsets 2..4.
    assert_eq!(rho(eventually(closed(0.15, 0.45), p()), h, &XS, &YS), 5.0);
    assert_eq!(rho(always(closed(0.15, 0.45), p()), h, &XS, &YS), -2.0);
    // □[0,0.2] ◇[0,0.1] p: min over t = 0..2 of max(x_t, x_{t+1}) = min(3, 3, 5).
    assert_eq!(
        rho(always(closed(0.0, 0.2), eventually(closed(0.0, 0.1), p())), h, &XS, &YS),
        3.0
    );
    // ¬□ = ◇¬ after NNF.
    assert_eq!(rho(not(always(closed(0.0, 0.3), p())), h, &XS, &YS), 2.0);
}

#[test]
fn until_and_release_on_a_hand_trace() {
    let h = 0.1;
    // p U[0.2,0.4] q: j = 2: min(y2, x0, x1) = 0.5; j = 3: min(-3, ...) ; j = 4: min(2, -2) = -2.
    assert_eq!(rho(until(closed(0.2, 0.4), p(), q()), h, &XS, &YS), 0.5);
    // ¬(p U q) = ¬p R ¬q: the negated value.
    assert_eq!(rho(not(until(closed(0.2, 0.4), p(), q())), h, &XS, &YS), -0.5);
    // j = 0 reads q at t only: q U[0,0.3] p with x0 = 1 gives at least 1.
    assert_eq!(rho(until(closed(0.0, 0.3), q(), p()), h, &XS, &YS), 1.0);
    // Folded forms: true U p = ◇p, p U true = □_[0,a) p, false U p = p iff 0 ∈ I.
    assert_eq!(rho(until(closed(0.1, 0.2), tt(), p()), h, &XS, &YS), 3.0);
    assert_eq!(rho(until(closed(0.3, 0.5), p(), tt()), h, &XS, &YS), -2.0);
    assert_eq!(rho(until(iv(0.1, 0.5, true, false), p(), tt()), h, &XS, &YS), 1.0);
    assert_eq!(rho(until(closed(0.0, 0.5), ff(), p()), h, &XS, &YS), 1.0);
    // ¬(p U ⊥) = ⊤: joined with q it leaves q.
    assert_eq!(
        rho(and(vec![not(until(closed(0.3, 0.5), p(), ff())), q()]), h, &XS, &YS),
        -1.0
    );
    // p R ⊥ = ◇_[0,a) p: ¬(¬p U ⊤) with a = 0.3.
    assert_eq!(rho(not(until(closed(0.3, 0.5), not(p()), tt())), h, &XS, &YS), 3.0);
}

#[test]
fn until_convention_phi1_false_only_at_t_is_violated() {
    // docs/semantics.md §3, first Until-convention test: φ₁ false only at t, φ₂ true only at
    // t + h, I = [0, 1 s].
    let h = 0.05;
    let n = 41;
    let xs: Vec<f64> = (0..n).map(|i| if i == 0 { -1.0 } else { 1.0 }).collect();
    let ys: Vec<f64> = (0..n).map(|i| if i == 1 { 1.0 } else { -1.0 }).collect();
    let r = rho(until(closed(0.0, 1.0), p(), q()), h, &xs, &ys);
    assert!(r < 0.0, "{r}");
}

#[test]
fn until_convention_phi1_may_fail_at_t_prime() {
    // docs/semantics.md §3, second Until-convention test: φ₁ true on [t, t'), false exactly at
    // t' where φ₂ holds: satisfied.
    let h = 0.05;
    let n = 41;
    let xs: Vec<f64> = (0..n).map(|i| if i == 3 { -1.0 } else { 1.0 }).collect();
    let ys: Vec<f64> = (0..n).map(|i| if i == 3 { 1.0 } else { -1.0 }).collect();
    let r = rho(until(closed(0.0, 1.0), p(), q()), h, &xs, &ys);
    assert_eq!(r, 1.0);
}

#[test]
fn windows_in_offsets_at_h_005() {
    let h = 0.05;
    let m = mission(
        1,
        and(vec![
            eventually(closed(0.0, 10.0), p()),
            eventually(iv(10.0, 20.0, true, false), q()),
        ]),
        20.0,
        1.0,
        h,
        SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    let mut windows: Vec<(usize, usize)> = c
        .phi
        .nodes
        .iter()
        .filter_map(|n| n.window().map(|w| (w.lo, w.hi)))
        .collect();
    windows.sort();
    assert_eq!(windows, vec![(0, 200), (201, 400)]);
    let n = 401;
    let at = |k: usize| -> Vec<f64> { (0..n).map(|i| if i == k { 1.0 } else { -1.0 }).collect() };
    // p only at sample 200 (t = 10 s): inside [0, 10].
    assert_eq!(rho(eventually(closed(0.0, 10.0), p()), h, &at(200), &[]), 1.0);
    let ones = vec![1.0; n];
    // ...but outside (10, 20]; the first sample inside is 201.
    let open = |xs: &[f64]| {
        rho(
            and(vec![eventually(iv(10.0, 20.0, true, false), p()), q()]),
            h,
            xs,
            &ones,
        )
    };
    assert_eq!(open(&at(200)), -1.0);
    assert_eq!(open(&at(201)), 1.0);
    assert_eq!(open(&at(400)), 1.0);
    // (10, 20) excludes 400.
    assert_eq!(
        rho(
            and(vec![eventually(iv(10.0, 20.0, true, true), p()), q()]),
            h,
            &at(400),
            &ones
        ),
        -1.0
    );
}

#[test]
fn horizon_of_the_papers_example_is_6_s() {
    let spec = always(closed(0.0, 2.0), eventually(closed(2.0, 4.0), p()));
    let m = mission(1, spec, 6.0, 1.0, 0.05, SmoothingKind::Sound, None);
    let c = compile(&m).unwrap();
    assert_eq!(c.horizon.samples, 120);
    assert!((c.horizon.seconds - 6.0).abs() < 1e-12);
    // φ_s: □ widened to [0, 2.05], ◇ narrowed to [2.05, 3.95]; the ◇ needs 4 s after its time
    // in a 6 s plan, so the □ clips at offset ⌊120 + ½ − 80⌋ = 40: 40 + 79 offsets.
    assert_eq!(c.strict_horizon.samples, 119);
    assert_eq!(c.info.grid.segments(), 6);
    assert_eq!(c.info.samples(), 121);
    // Open ends: (10, 20) reads up to 399, (10, 20] up to 400.
    for (hi_open, want) in [(true, 399), (false, 400)] {
        let m = mission(
            1,
            eventually(iv(10.0, 20.0, true, hi_open), p()),
            20.0,
            1.0,
            0.05,
            SmoothingKind::Sound,
            None,
        );
        assert_eq!(compile(&m).unwrap().horizon.samples, want);
    }
}

fn diag_codes(m: &Mission, s: Strictness) -> Vec<(&'static str, String, Vec<String>)> {
    match compile_with(m, s) {
        Ok(c) => c
            .warnings
            .iter()
            .map(|d| (d.code.as_str(), d.message.clone(), d.help.clone()))
            .collect(),
        Err(d) => d
            .iter()
            .map(|d| (d.code.as_str(), d.message.clone(), d.help.clone()))
            .collect(),
    }
}

#[test]
fn horizon_beyond_the_plan_is_a_diagnostic_naming_the_chain() {
    let spec = always(closed(0.0, 4.0), eventually(closed(1.0, 3.0), p()));
    let m = mission(1, spec, 6.0, 1.0, 0.05, SmoothingKind::Sound, None);
    let err = compile(&m).unwrap_err();
    let d = err
        .iter()
        .find(|d| d.code == "horizon-exceeds-plan")
        .expect("diagnostic");
    assert_eq!(d.message, "horizon of the formula (7 s) exceeds the plan (6 s)");
    // Both operators of the chain are labelled, outermost as primary.
    assert_eq!(d.labels.len(), 3, "{:?}", d.labels);
    assert!(d.labels[0].primary && d.labels[0].span == closed(0.0, 4.0).span);
    assert_eq!(d.labels[1].span, closed(1.0, 3.0).span);
    assert!(
        d.help[0].contains("lengthen the plan to 7 s (7 waypoint periods of 1 s)"),
        "{:?}",
        d.help
    );
}

#[test]
fn strict_horizon_needs_plan_end_clipping_for_the_paper_mission() {
    let m = reach_avoid(1);
    let base = diag_codes(&m, Strictness::BASELINE);
    assert_eq!(base[0].0, "horizon-exceeds-plan");
    assert_eq!(
        base[0].1,
        "horizon of the strictified formula (6.05 s) exceeds the plan (6 s)"
    );
    assert!(base[0].2.iter().any(|h| h.contains("clipping")));
    assert!(compile(&m).is_ok());
}

#[test]
fn windows_emptied_by_strictification_and_sample_free_intervals_are_errors() {
    let m = mission(
        1,
        eventually(closed(1.0, 1.05), p()),
        6.0,
        1.0,
        0.05,
        SmoothingKind::Sound,
        None,
    );
    let d = diag_codes(&m, Strictness::DEFAULT);
    assert_eq!(d.len(), 1);
    assert_eq!(d[0].0, "empty-after-strictification");
    assert!(
        d[0].1
            .contains("[1, 1.05] is shorter than two sampling periods (2·dt' = 0.1 s)"),
        "{}",
        d[0].1
    );
    assert_eq!(d[0].2, vec!["lengthen it or reduce sample_period".to_string()]);
    let err = compile(&m).unwrap_err();
    assert_eq!(err.0[0].primary_span(), Some(closed(1.0, 1.05).span));
    // A universal window of the same length is fine: it only grows.
    assert!(
        compile(&mission(
            1,
            always(closed(1.0, 1.05), p()),
            6.0,
            1.0,
            0.05,
            SmoothingKind::Sound,
            None
        ))
        .is_ok()
    );
    let m = mission(
        1,
        eventually(closed(0.51, 0.54), p()),
        6.0,
        1.0,
        0.05,
        SmoothingKind::Sound,
        None,
    );
    assert_eq!(diag_codes(&m, Strictness::DEFAULT)[0].0, "interval-without-samples");
}

#[test]
fn constant_formulas_and_misaligned_intervals_are_reported() {
    let m = |spec| mission(1, spec, 6.0, 1.0, 0.05, SmoothingKind::Sound, None);
    assert_eq!(
        diag_codes(&m(always(closed(0.0, 1.0), tt())), Strictness::DEFAULT)[0].0,
        "vacuous-formula"
    );
    assert_eq!(
        diag_codes(&m(and(vec![p(), ff()])), Strictness::DEFAULT)[0].0,
        "unsatisfiable-formula"
    );
    assert_eq!(
        diag_codes(&m(implies(ff(), p())), Strictness::DEFAULT)[0].0,
        "vacuous-formula"
    );
    let w = diag_codes(&m(eventually(closed(0.52, 1.0), p())), Strictness::DEFAULT);
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].0, "misaligned-interval");
    let c = compile(&m(eventually(closed(0.52, 1.0), p()))).unwrap();
    let label = &c.warnings.0[0].labels[0].message;
    assert!(
        label.contains("rounds up to the sample at 0.55 s (offset 11)"),
        "{label}"
    );
}

#[test]
fn nnf_has_no_negation_above_predicates_and_release_for_negated_until() {
    let spec = not(and(vec![
        until(closed(0.0, 1.0), p(), q()),
        always(closed(0.0, 1.0), in_box(0, "b", [0.0; 3], [1.0; 3])),
    ]));
    let m = mission(1, spec, 2.0, 1.0, 0.05, SmoothingKind::Sound, None);
    let c = compile(&m).unwrap();
    let kinds: Vec<&str> = c.phi.nodes.iter().map(|n| n.kind_name()).collect();
    assert!(
        kinds.contains(&"release") && kinds.contains(&"eventually") && kinds.contains(&"or"),
        "{kinds:?}"
    );
    assert!(!kinds.contains(&"until") && !kinds.contains(&"always"));
    // The root ∨ absorbed the outside-box ∨? No: it sits under ◇. The root is ∨(R, ◇).
    assert!(matches!(c.phi.node(c.phi.root()).kind, NodeKind::Or(ref k) if k.len() == 2));
    let text = c.phi.to_string();
    assert!(text.contains("drones[0] outside b (face x <= 0)"), "{text}");
}

#[test]
fn shared_subformulas_are_one_node() {
    let goal = || in_box(0, "goal", [1.0; 3], [2.0; 3]);
    let spec = and(vec![
        eventually(closed(0.0, 1.0), goal()),
        eventually(closed(0.0, 2.0), goal()),
        always(closed(0.0, 1.0), goal()),
    ]);
    let c = compile(&mission(1, spec, 2.0, 1.0, 0.05, SmoothingKind::Sound, None)).unwrap();
    assert_eq!(c.phi.predicates().count(), 6);
    let boxes = c
        .phi
        .nodes
        .iter()
        .filter(|n| n.label.as_deref() == Some("drones[0] in goal"))
        .count();
    assert_eq!(boxes, 1);
}

#[test]
fn flattening_lowers_the_bound_and_is_not_blind() {
    // Reach-avoid D = 1: the root has 2 terms, path sum ln 2 + ln 121 + ln 6
    // (docs/semantics.md §7).
    let c = compile(&reach_avoid(1)).unwrap();
    let phi = smoothing::path_bounds(&c.phi, SmoothingKind::Sound)[c.phi.root()];
    assert!(
        (phi.lower - (2f64.ln() + 121f64.ln() + 6f64.ln())).abs() < 1e-9,
        "{phi:?}"
    );
    // φ_s: □ widened to 122 offsets (clipped to 121 at t = 0; the bound uses 122), ◇ narrowed.
    let expect = 2f64.ln() + 122f64.ln() + 6f64.ln();
    assert!((c.smoothing.path.lower - expect).abs() < 1e-9, "{:?}", c.smoothing);
    assert!(c.smoothing.k_chosen && (c.smoothing.k - c.smoothing.path.lower / 0.02).abs() < 1e-9);
    // D = 16: nesting (drones, pairs) beats one flat root of 2·16 + 120 = 152 terms, whose worst
    // path would be ln 152 + ln 122 + ln 6; the compiler keeps the smaller.
    let c = compile(&reach_avoid(16)).unwrap();
    let flat = 152f64.ln() + 122f64.ln() + 6f64.ln();
    assert!(c.smoothing.path.lower < flat - 0.5, "{:?}", c.smoothing.path);
    // A deep binary chain is flattened into one node.
    let chain = (0..5).fold(p(), |acc, i| and(vec![acc, axis_ge(0, 1, 1.0, i as f64)]));
    let c = compile(&mission(1, chain, 1.0, 1.0, 0.05, SmoothingKind::Sound, None)).unwrap();
    assert_eq!(c.phi.len(), 7);
    // But a same-kind child is not merged where that raises the worst path: the ◇'s long
    // path stays under a 2-term root instead of a 7-term one.
    let spec = and(vec![
        eventually(closed(0.0, 6.0), p()),
        and((0..6).map(|i| axis_ge(0, 1, 1.0, i as f64)).collect()),
    ]);
    let c = compile(&mission(1, spec, 6.0, 1.0, 0.05, SmoothingKind::Sound, None)).unwrap();
    assert!(matches!(&c.phi.node(c.phi.root()).kind, NodeKind::And(k) if k.len() == 2));
}

#[test]
fn paper_mission_info_margins_and_summary() {
    let c = compile(&reach_avoid(4)).unwrap();
    let info = &c.info;
    assert_eq!(info.drones.len(), 4);
    assert_eq!(info.grid.segments(), 6);
    assert_eq!(info.samples(), 121);
    assert_eq!(info.max_separation, 0.1);
    assert!(!info.uses_velocity);
    assert_eq!(info.regions.len(), 2);
    let face = c
        .margins
        .iter()
        .find(|m| m.kind == stlc::ir::PredKind::BoxFace)
        .unwrap();
    assert!((face.margin - 0.025).abs() < 1e-12);
    let sep = c
        .margins
        .iter()
        .find(|m| m.kind == stlc::ir::PredKind::Separation)
        .unwrap();
    assert!((sep.rate - 12f64.sqrt()).abs() < 1e-12 && (sep.margin - 12f64.sqrt() * 0.025).abs() < 1e-12);
    let s = c.summary().to_string();
    for needle in [
        "4 drones",
        "horizon: φ 6 s (120 samples), φ_s 6 s (120 samples)",
        "N 6 segments, 121 samples",
        "continuous-time guarantee: sampled ρ(φ_s) > 0 ⇒ spline ⊨ φ",
        "half-period margins",
        "smoothing: sound",
        "separation",
    ] {
        assert!(s.contains(needle), "missing {needle:?} in\n{s}");
    }
    let ir = c.phi_s.to_string();
    assert!(ir.contains("clip@120") && ir.contains("[0..121] = [0, 6.05] s"), "{ir}");
}

/// Drone 0 parked at `p0`, drone 1 (if any) parked at `p1`, for `n` samples.
fn parked(ps: &[[f64; 3]], n: usize) -> Vec<f64> {
    let mut v = Vec::new();
    for p in ps {
        for _ in 0..n {
            v.extend(p);
        }
    }
    v
}

#[test]
fn attribution_names_conjunct_predicate_drone_time_and_span() {
    let m = reach_avoid(2);
    let c = compile(&m).unwrap();
    let mut ev = Evaluator::new(&c);
    // Drone 0 starts 0.5 m deep in the unsafe box and then sits in the goal; drone 1 sits in
    // the goal's centre throughout.
    let mut pos = parked(&[[0.5, 0.0, 0.5], [1.75, 1.75, 0.75]], 121);
    for i in 61..121 {
        pos[i * 3..i * 3 + 3].copy_from_slice(&[1.75, 1.75, 0.6]);
    }
    let s = Samples { pos: &pos, vel: &[] };
    let r = ev.robustness(s);
    assert!((r + 0.5).abs() < 1e-12, "{r}");
    let a = ev.attribution_on(s, 121).unwrap();
    assert!(
        a.predicate.starts_with("drones[0] outside unsafe (face"),
        "{}",
        a.predicate
    );
    assert_eq!(a.drones, vec!["drones[0]".to_string()]);
    assert_eq!(a.time, 0.0);
    assert!((a.value - r).abs() < 1e-15);
    let json = serde_json::to_value(&a).unwrap();
    assert!(json.get("span").is_some() && json.get("conjunct_text").is_some());
    // Separation violated at t = 3 s only.
    let mut pos = parked(&[[1.75, 1.75, 0.75], [1.75, 1.75, 1.5]], 121);
    pos[(121 + 60) * 3 + 2] = 0.78;
    let a = ev.attribution_on(Samples { pos: &pos, vel: &[] }, 121).unwrap();
    assert_eq!(a.predicate, "dist(drones[0], drones[1]) >= 0.1");
    assert_eq!(a.drones, vec!["drones[0]".to_string(), "drones[1]".to_string()]);
    assert!((a.time - 3.0).abs() < 1e-12 && (a.value - (0.03 - 0.1)).abs() < 1e-12);
    assert!(a.conjunct_text.contains("always"), "{}", a.conjunct_text);
}

#[test]
fn eval_report_from_a_csv_trace() {
    let m = reach_avoid(2);
    let c = compile(&m).unwrap();
    let names: Vec<String> = c.info.drones.iter().map(|d| d.name.clone()).collect();
    // Both drones deep in the goal, 0.5 m apart in z... the goal is 0.5 m tall: 0.1 apart.
    let pos = parked(&[[1.75, 1.75, 0.7], [1.75, 1.75, 0.85]], 121);
    let t = Trace {
        layout: stlc_runtime::spec::SampleLayout {
            drones: 2,
            samples: 121,
        },
        sample_period: 0.05,
        pos,
        vel: vec![],
    };
    let text = write_trace(&t, &names);
    let trace = parse_trace(&text, &names, 0.05).unwrap();
    let r = eval_report(&c, &m, &trace, None).unwrap();
    let v = serde_json::to_value(&r).unwrap();
    for key in [
        "robustness",
        "strict_robustness",
        "smooth_robustness",
        "smooth_bound",
        "satisfied",
        "certified",
        "critical",
        "motion",
        "continuous_time",
        "margins",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    // Parked drones: the samples respect the bounds, so the claim is made on that assumption.
    assert!(r.motion.within_bounds && r.continuous_time.claimed);
    assert!(r.continuous_time.assumption.contains("vmax"));
    // One conjunct per drone and task, plus the pair: □¬unsafe, ◇goal for each, separation.
    assert_eq!(r.margins.conjuncts.len(), 5, "{:#?}", r.margins.conjuncts);
    let lowest = r
        .margins
        .conjuncts
        .iter()
        .map(|c| c.robustness)
        .fold(f64::INFINITY, f64::min);
    assert!((lowest - r.robustness).abs() < 1e-12);
    assert_eq!(r.margins.drones.len(), 2);
    assert!(v["smooth_bound"].get("lower").is_some() && v["smooth_bound"].get("upper").is_some());
    assert!(r.satisfied && r.robustness > 0.0);
    assert!(r.strict_robustness <= r.robustness);
    assert!(r.smooth_robustness <= r.strict_robustness);
    assert!(r.to_string().contains("critical:"));
    // Too few rows: a clear error naming the count.
    let short: String = text.lines().take(100).map(|l| format!("{l}\n")).collect();
    let trace = parse_trace(&short, &names, 0.05).unwrap();
    let e = eval_report(&c, &m, &trace, None).unwrap_err();
    assert!(
        matches!(
            e,
            ReportError::Eval(EvalError::TooFewSamples {
                have: 99,
                need: 121,
                ..
            })
        ),
        "{e}"
    );
    assert!(e.to_string().contains("needs at least 121"), "{e}");
}

#[test]
fn longer_traces_than_the_plan_are_accepted_and_read_only_up_to_the_horizon() {
    let m = mission(
        1,
        eventually(closed(0.0, 1.0), p()),
        2.0,
        1.0,
        0.05,
        SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    let mut ev = Evaluator::new(&c);
    let mut xs = vec![-1.0; 300];
    let a = ev
        .robustness_on(
            Samples {
                pos: &xy(&xs, &[]),
                vel: &[],
            },
            300,
        )
        .unwrap();
    xs[250] = 5.0;
    let b = ev
        .robustness_on(
            Samples {
                pos: &xy(&xs, &[]),
                vel: &[],
            },
            300,
        )
        .unwrap();
    assert_eq!(a, b);
    assert_eq!(ev.required_samples(), 21);
}

/// ρ of `f` over one drone at the positions `ps` (period 0.05, φ only).
fn rho_at(f: Formula, ps: &[[f64; 3]]) -> f64 {
    let n = ps.len();
    let m = mission(
        1,
        f,
        (n - 1) as f64 * 0.05,
        0.05,
        0.05,
        SmoothingKind::Sound,
        Some(50.0),
    );
    let Ok(nnf::Lowered::Ir(ir)) = nnf::lower(&m, &m.spec) else {
        panic!("constant")
    };
    let pos: Vec<f64> = ps.iter().flatten().copied().collect();
    let r = IrEvaluator::new(ir, 1)
        .exact(Samples { pos: &pos, vel: &[] }, n)
        .unwrap();
    let o = oracle(&m.spec, &Signal2::from_flat(1, n, &pos, &[]), 0.05, 0);
    assert!((r - o).abs() < 1e-12, "evaluator {r} vs oracle {o}");
    r
}

#[test]
fn planar_box_robustness_has_no_z_face() {
    let planar = Shape::PlanarBox {
        lo: [0.0, 0.0],
        hi: [2.0, 1.0],
    };
    let inside = |p| rho_at(in_shape(0, planar.clone()), &[p]);
    // The depth is the distance to the nearest x or y face, at any height.
    assert!((inside([0.5, 0.5, 0.0]) - 0.5).abs() < 1e-12);
    assert!((inside([1.8, 0.5, 100.0]) - 0.2).abs() < 1e-12);
    assert!((inside([1.8, 0.5, -3.0]) - 0.2).abs() < 1e-12);
    // Outside: the signed L∞ distance in x and y.
    assert!((inside([3.0, 0.5, 1.0]) + 1.0).abs() < 1e-12);
    assert!((rho_at(not(in_shape(0, planar)), &[[2.5, 1.25, 7.0]]) - 0.5).abs() < 1e-12);
    // The elaborated box with `z: any` and the planar box lower to the same four faces.
    let m = mission(
        1,
        in_shape(
            0,
            Shape::PlanarBox {
                lo: [0.0; 2],
                hi: [1.0; 2],
            },
        ),
        1.0,
        1.0,
        0.05,
        SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    assert_eq!(c.phi.predicates().count(), 4);
    assert!(c.phi.predicates().all(|(_, p)| p.kind == stlc::ir::PredKind::BoxFace));
}

#[test]
fn cylinder_robustness_is_the_signed_distance_to_the_side_and_caps() {
    let side = Shape::Cylinder {
        center: [1.0, 1.0],
        radius: 0.5,
        z: None,
    };
    // Unbounded in z: r − ‖p_xy − c‖, whatever the height.
    assert!((rho_at(in_shape(0, side.clone()), &[[1.0, 1.0, 9.0]]) - 0.5).abs() < 1e-12);
    assert!((rho_at(in_shape(0, side.clone()), &[[1.3, 1.4, 0.0]]) - 0.0).abs() < 1e-12);
    assert!((rho_at(not(in_shape(0, side)), &[[4.0, 5.0, 0.0]]) - 4.5).abs() < 1e-12);
    // With a z range, the caps count too: min(side, z − lo, hi − z) inside.
    let can = Shape::Cylinder {
        center: [0.0, 0.0],
        radius: 1.0,
        z: Some([0.0, 2.0]),
    };
    assert!((rho_at(in_shape(0, can.clone()), &[[0.0, 0.0, 1.8]]) - 0.2).abs() < 1e-12);
    assert!((rho_at(in_shape(0, can.clone()), &[[0.6, 0.0, 1.0]]) - 0.4).abs() < 1e-12);
    // Outside: the largest violation, exact in sign.
    assert!((rho_at(not(in_shape(0, can)), &[[0.0, 0.0, 2.5]]) - 0.5).abs() < 1e-12);
    // The side's rate bound is ‖(v̄_x, v̄_y)‖₂, the caps' v̄_z.
    let m = mission(
        1,
        in_shape(
            0,
            Shape::Cylinder {
                center: [0.0; 2],
                radius: 1.0,
                z: Some([0.0, 1.0]),
            },
        ),
        1.0,
        1.0,
        0.05,
        SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    let rate = |k| {
        c.phi_s
            .predicates()
            .find(|(_, p)| p.kind == k)
            .map(|(_, p)| (p.rate, p.margin))
            .unwrap()
    };
    let (r, margin) = rate(stlc::ir::PredKind::Cylinder);
    assert!((r - 2f64.sqrt()).abs() < 1e-12 && (margin - 2f64.sqrt() * 0.025).abs() < 1e-12);
    assert_eq!(rate(stlc::ir::PredKind::CapFace), (1.0, 0.025));
}

#[test]
fn prism_robustness_is_the_depth_behind_the_nearest_edge() {
    // The right triangle (0, 0), (4, 0), (0, 3), counter-clockwise as the checker stores it.
    let tri = Shape::Prism {
        points: vec![[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]],
        z: None,
    };
    // At (1, 1): 1 from both legs, (12 − 3 − 4)/5 = 1 from the hypotenuse 3x + 4y = 12.
    assert!((rho_at(in_shape(0, tri.clone()), &[[1.0, 1.0, 5.0]]) - 1.0).abs() < 1e-12);
    assert!((rho_at(in_shape(0, tri.clone()), &[[0.5, 0.25, 0.0]]) - 0.25).abs() < 1e-12);
    // Outside, beyond the hypotenuse: (3·4 + 4·3 − 12)/5 = 2.4.
    assert!((rho_at(not(in_shape(0, tri.clone())), &[[4.0, 3.0, 0.0]]) - 2.4).abs() < 1e-12);
    let m = mission(
        1,
        in_shape(
            0,
            Shape::Prism {
                points: vec![[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]],
                z: Some([0.0, 1.0]),
            },
        ),
        1.0,
        1.0,
        0.05,
        SmoothingKind::Sound,
        None,
    );
    let c = compile(&m).unwrap();
    let edges: Vec<f64> = c
        .phi
        .predicates()
        .filter(|(_, p)| p.kind == stlc::ir::PredKind::PrismEdge)
        .map(|(_, p)| p.rate)
        .collect();
    // Rate of an edge row: (|n_x| v̄_x + |n_y| v̄_y)/‖n‖, here 1, 1 and 7/5.
    let mut sorted = edges.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(sorted.len(), 3);
    assert!((sorted[0] - 1.0).abs() < 1e-12 && (sorted[1] - 1.0).abs() < 1e-12 && (sorted[2] - 1.4).abs() < 1e-12);
    assert_eq!(
        c.phi
            .predicates()
            .filter(|(_, p)| p.kind == stlc::ir::PredKind::CapFace)
            .count(),
        2
    );
}

#[test]
fn sampled_only_guarantee_plans_for_phi_itself() {
    let goal = in_box(0, "goal", [1.0, 1.0, 0.0], [2.0, 2.0, 1.0]);
    let mut m = mission(
        1,
        eventually(closed(0.0, 1.0), goal),
        1.0,
        1.0,
        0.05,
        SmoothingKind::Sound,
        None,
    );
    m.plan.guarantee = Guarantee::Samples;
    let c = compile(&m).unwrap();
    assert_eq!(c.phi, c.phi_s, "φ_s = φ: no margins, no window changes");
    assert!(c.phi_s.predicates().all(|(_, p)| p.margin == 0.0));
    assert!(c.margins.is_empty());
    assert_eq!(c.strict_origin, (0..c.phi.len()).map(Some).collect::<Vec<_>>());
    assert_eq!(c.info.guarantee, Guarantee::Samples);
    let summary = c.summary().to_string();
    assert!(summary.contains("NO CONTINUOUS-TIME GUARANTEE"), "{summary}");
    // A [0, 1 s] window with the goal reached at the last sample only: satisfied at the
    // samples, and with guarantee = samples that is what `certified` means.
    let mut ev = Evaluator::new(&c);
    let ps: Vec<f64> = (0..=20)
        .flat_map(|i| if i == 20 { [1.5, 1.5, 0.5] } else { [0.0, 0.0, 0.5] })
        .collect();
    let s = Samples { pos: &ps, vel: &[] };
    assert_eq!(ev.robustness(s), ev.strict_robustness(s));
    assert!(ev.strict_robustness(s) > 0.0);
    // The continuous guarantee rejects the same trace: its window ends a sample earlier.
    m.plan.guarantee = Guarantee::Continuous;
    let strict = compile(&m).unwrap();
    assert!(Evaluator::new(&strict).strict_robustness(s) < 0.0);
}

// ---------------------------------------------------------------------------------------------
// Property tests.

const H: f64 = 0.05;
const PLAN: f64 = 3.0;
const N: usize = 61;

fn interval() -> impl Strategy<Value = Interval> {
    (
        prop::sample::select(vec![0.0, 0.05, 0.1, 0.13, 0.2, 0.3]),
        prop::sample::select(vec![0.1, 0.17, 0.3, 0.4, 0.55]),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(lo, len, a, b)| iv(lo, lo + len, a, b))
}

fn leaf() -> impl Strategy<Value = Formula> {
    let c = -1.5..1.5f64;
    prop_oneof![
        4 => (0..2usize, 0..3u8, prop::sample::select(vec![1.0, -1.0, 2.0]), c.clone()).prop_map(|(d, a, k, b)| axis_ge(d, a, k, b)),
        3 => (0..2usize, c.clone(), c.clone(), 0.2..1.5f64).prop_map(|(d, x, y, s)| in_box(d, "r", [x, y, -1.0], [x + s, y + s, 1.0])),
        2 => (0..2usize, c.clone(), c.clone(), 0.3..1.5f64).prop_map(|(d, x, y, r)| in_ball(d, [x, y, 0.0], r)),
        2 => (0.1..1.5f64).prop_map(|b| separation(0, 1, b)),
        1 => (0..2usize, c.clone(), 0.1..1.0f64).prop_map(|(d, x, b)| pred(Predicate::Dist { drone: d, target: DistTarget::Point([x, 0.0, 0.0]), op: DistOp::AtMost, bound: b })),
        1 => (0..2usize, c.clone()).prop_map(|(d, b)| pred(Predicate::In { drone: d, region: Region { name: None, shape: Shape::Polytope { normals: vec![[1.0, 1.0, 0.0], [-2.0, 0.5, 0.0], [0.0, 0.0, 3.0]], offsets: vec![b, 1.0, 2.0] } } })),
        2 => (0..2usize, c.clone(), c.clone(), 0.2..1.5f64, any::<bool>()).prop_map(|(d, x, y, s, out)| {
            let f = in_shape(d, Shape::PlanarBox { lo: [x, y], hi: [x + s, y + 0.5 * s] });
            if out { not(f) } else { f }
        }),
        2 => (0..2usize, c.clone(), c.clone(), 0.2..1.5f64, prop::option::of(-1.0..0.5f64)).prop_map(|(d, x, y, r, z)| {
            in_shape(d, Shape::Cylinder { center: [x, y], radius: r, z: z.map(|z| [z, z + 0.8]) })
        }),
        2 => (0..2usize, c.clone(), c.clone(), 0.3..1.5f64, prop::option::of(-1.0..0.5f64), any::<bool>()).prop_map(|(d, x, y, s, z, out)| {
            // A counter-clockwise pentagon.
            let points = vec![[x, y], [x + s, y], [x + 1.3 * s, y + 0.6 * s], [x + 0.5 * s, y + s], [x - 0.2 * s, y + 0.5 * s]];
            let f = in_shape(d, Shape::Prism { points, z: z.map(|z| [z, z + 0.8]) });
            if out { not(f) } else { f }
        }),
        1 => (0..2usize, c.clone()).prop_map(|(d, b)| pred(Predicate::Affine(Affine { terms: vec![(Signal { drone: d, kind: SignalKind::Vel(0) }, 1.0), (Signal { drone: 1 - d, kind: SignalKind::Pos(1) }, -0.5)], constant: b, dim: Dim::Speed }))),
        1 => Just(tt()),
        1 => Just(ff()),
    ]
}

fn formula() -> impl Strategy<Value = Formula> {
    leaf().prop_recursive(3, 24, 3, |inner| {
        prop_oneof![
            inner.clone().prop_map(not),
            prop::collection::vec(inner.clone(), 2..4).prop_map(and),
            prop::collection::vec(inner.clone(), 2..4).prop_map(or),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| implies(a, b)),
            (interval(), inner.clone()).prop_map(|(i, a)| always(i, a)),
            (interval(), inner.clone()).prop_map(|(i, a)| eventually(i, a)),
            (interval(), inner.clone(), inner).prop_map(|(i, a, b)| until(i, a, b)),
        ]
    })
}

fn trace(scale: f64) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    let n = 2 * N * 3;
    (
        prop::collection::vec(-scale..scale, n),
        prop::collection::vec(-scale..scale, n),
    )
}

fn compiled(spec: Formula, kind: SmoothingKind) -> Option<(Mission, stlc::passes::Compiled)> {
    let m = mission(2, spec, PLAN, 0.5, H, kind, Some(20.0));
    compile(&m).ok().map(|c| (m, c))
}

/// ∧ and ∨ nodes needed at more times than the evaluator gathers their arguments for at once
/// (64) give the oracle's robustness: the batches join at their boundaries. Random formulas
/// over 161 samples, each under an `always` whose window covers most of the plan.
#[test]
fn conjunctions_over_many_times_match_the_oracle() {
    use proptest::strategy::ValueTree;
    const LONG: usize = 161;
    let plan = (LONG - 1) as f64 * H;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strat = (
        prop::collection::vec(formula(), 2..4),
        prop::collection::vec(-1.5..1.5f64, 2 * LONG * 3),
        prop::collection::vec(-1.5..1.5f64, 2 * LONG * 3),
    );
    let mut checked = 0;
    for _ in 0..60 {
        let (parts, pos, vel) = strat.new_tree(&mut runner).unwrap().current();
        let spec = always(iv(0.0, 6.0, false, false), or(parts));
        let m = mission(2, spec, plan, 0.5, H, SmoothingKind::Sound, Some(20.0));
        let Ok(c) = compile(&m) else { continue };
        let mut ev = Evaluator::new(&c);
        let got = ev.robustness(Samples { pos: &pos, vel: &vel });
        let want = oracle(&m.spec, &Signal2::from_flat(2, LONG, &pos, &vel), H, 0);
        assert!(
            (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
            "evaluator {got} vs oracle {want}\n{}",
            c.phi
        );
        checked += 1;
    }
    assert!(checked >= 30, "only {checked} of 60 formulas compiled");
}

/// The properties below skip formulas that do not compile (constant, window emptied by
/// strictification, horizon past the plan); make sure that is the exception.
#[test]
fn most_random_formulas_compile() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strat = formula();
    let total = 500;
    let ok = (0..total)
        .filter(|_| compiled(strat.new_tree(&mut runner).unwrap().current(), SmoothingKind::Sound).is_some())
        .count();
    assert!(ok * 10 >= total * 6, "only {ok} of {total} random formulas compile");
}

/// The Boolean planner's certificate test, `exact_if_positive`, is the exact value when it is
/// positive (the same bits) and `None` otherwise, on random formulas under a random ∧ (so that
/// the root splits) and alone, over a sequence of traces on one evaluator (the conjunct that
/// failed last goes first next time), interleaved with whole exact and smooth passes.
#[test]
fn the_sign_test_agrees_with_the_exact_value() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strat = (
        any::<bool>(),
        prop::collection::vec(formula(), 2..6),
        prop::collection::vec(trace(1.5), 6),
    );
    let (mut positive, mut not_positive, mut split) = (0, 0, 0);
    for _ in 0..400 {
        let (single, parts, traces) = strat.new_tree(&mut runner).unwrap().current();
        let spec = if single { parts[0].clone() } else { and(parts) };
        let Some((_, c)) = compiled(spec, SmoothingKind::Sound) else {
            continue;
        };
        for ir in [&c.phi, &c.phi_s] {
            split += usize::from(matches!(ir.node(ir.root()).kind, NodeKind::And(_)));
            let mut ev = IrEvaluator::new(ir.clone(), 2);
            for (i, (pos, vel)) in traces.iter().enumerate() {
                let s = Samples { pos, vel };
                let got = ev.exact_if_positive(s, N).unwrap();
                let exact = IrEvaluator::new(ir.clone(), 2).exact(s, N).unwrap();
                let want = (exact > 0.0).then_some(exact);
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "trace {i}: {got:?} vs exact {exact}\n{ir}"
                );
                if got.is_some() {
                    positive += 1
                } else {
                    not_positive += 1
                }
                match i % 3 {
                    0 => assert_eq!(ev.exact(s, N).unwrap().to_bits(), exact.to_bits()),
                    1 => {
                        ev.smooth(s, N, 20.0, SmoothingKind::Sound).unwrap();
                    }
                    _ => {}
                }
            }
        }
    }
    assert!(
        positive >= 200 && not_positive >= 200 && split >= 200,
        "{positive} positive, {not_positive} not, {split} split roots"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn nnf_preserves_exact_robustness((spec, (pos, vel)) in (formula(), trace(1.5))) {
        let Some((m, c)) = compiled(spec, SmoothingKind::Sound) else { return Ok(()) };
        let mut ev = Evaluator::new(&c);
        let got = ev.robustness(Samples { pos: &pos, vel: &vel });
        let want = oracle(&m.spec, &Signal2::from_flat(2, N, &pos, &vel), H, 0);
        prop_assert!(want.is_finite());
        prop_assert!((got - want).abs() <= 1e-9 * (1.0 + want.abs()), "evaluator {} vs oracle {}\n{}", got, want, c.phi);
    }

    #[test]
    fn smoothing_bounds_hold(spec in formula(), (pos, vel) in trace(1.5), k in prop::sample::select(vec![0.5, 3.0, 20.0, 300.0])) {
        for kind in [SmoothingKind::Sound, SmoothingKind::LogSumExp] {
            let Some((_, c)) = compiled(spec.clone(), kind) else { return Ok(()) };
            for ir in [&c.phi, &c.phi_s] {
                let b = smoothing::path_bounds(ir, kind)[ir.root()];
                let mut ev = IrEvaluator::new(ir.clone(), 2);
                let s = Samples { pos: &pos, vel: &vel };
                let exact = ev.exact(s, N).unwrap();
                let smooth = ev.smooth(s, N, k, kind).unwrap();
                let tol = 1e-9 * (1.0 + exact.abs());
                prop_assert!(smooth >= exact - b.lower / k - tol, "{:?}: {} < {} - {}", kind, smooth, exact, b.lower / k);
                prop_assert!(smooth <= exact + b.upper / k + tol, "{:?}: {} > {} + {}", kind, smooth, exact, b.upper / k);
                if kind == SmoothingKind::Sound {
                    prop_assert_eq!(b.upper, 0.0);
                    prop_assert!(smooth <= exact + tol);
                }
            }
        }
    }

    #[test]
    fn gradient_matches_central_differences(spec in formula(), (pos, vel) in trace(1.5), k in prop::sample::select(vec![1.0, 5.0, 20.0]), lse in any::<bool>()) {
        let kind = if lse { SmoothingKind::LogSumExp } else { SmoothingKind::Sound };
        let Some((_, c)) = compiled(spec, kind) else { return Ok(()) };
        for ir in [&c.phi, &c.phi_s] {
            let mut ev = IrEvaluator::new(ir.clone(), 2);
            let (mut gp, mut gv) = (vec![0.0; pos.len()], vec![0.0; vel.len()]);
            let v0 = ev.smooth_gradient(Samples { pos: &pos, vel: &vel }, N, k, kind, SampleGradient { pos: &mut gp, vel: &mut gv }).unwrap();
            let v1 = ev.smooth(Samples { pos: &pos, vel: &vel }, N, k, kind).unwrap();
            prop_assert!((v0 - v1).abs() < 1e-12);
            let eps = 1e-6;
            for which in 0..2 {
                let (base, grad) = if which == 0 { (&pos, &gp) } else { (&vel, &gv) };
                for i in 0..base.len() {
                    let mut plus = base.clone();
                    let mut minus = base.clone();
                    plus[i] += eps;
                    minus[i] -= eps;
                    let (sp, sm) = if which == 0 {
                        (Samples { pos: &plus, vel: &vel }, Samples { pos: &minus, vel: &vel })
                    } else {
                        (Samples { pos: &pos, vel: &plus }, Samples { pos: &pos, vel: &minus })
                    };
                    let fd = (ev.smooth(sp, N, k, kind).unwrap() - ev.smooth(sm, N, k, kind).unwrap()) / (2.0 * eps);
                    let g = grad[i];
                    prop_assert!((g - fd).abs() <= 1e-6 * (1.0 + g.abs()), "coordinate {} ({}): reverse {} vs fd {}", i, which, g, fd);
                }
            }
        }
    }

    #[test]
    fn a_gradient_after_a_smooth_pass_at_the_same_point_is_a_fresh_gradient(spec in formula(), (pos, vel) in trace(1.5), (other, _) in trace(1.5), k in prop::sample::select(vec![1.0, 20.0]), lse in any::<bool>()) {
        // The evaluator reuses the forward pass of `smooth` for a gradient at the same samples,
        // k and smoothing; any other pass in between, or another point, k or smoothing, must
        // not be reused.
        let kind = if lse { SmoothingKind::LogSumExp } else { SmoothingKind::Sound };
        let other_kind = if lse { SmoothingKind::Sound } else { SmoothingKind::LogSumExp };
        let Some((_, c)) = compiled(spec, kind) else { return Ok(()) };
        let s = Samples { pos: &pos, vel: &vel };
        let moved = Samples { pos: &other, vel: &vel };
        let gradient = |ev: &mut IrEvaluator| {
            let (mut gp, mut gv) = (vec![0.0; pos.len()], vec![0.0; vel.len()]);
            let v = ev.smooth_gradient(s, N, k, kind, SampleGradient { pos: &mut gp, vel: &mut gv }).unwrap();
            (v.to_bits(), gp.iter().chain(&gv).map(|g| g.to_bits()).collect::<Vec<_>>())
        };
        for ir in [&c.phi, &c.phi_s] {
            let want = gradient(&mut IrEvaluator::new(ir.clone(), 2));
            let before: [&dyn Fn(&mut IrEvaluator); 6] = [
                &|ev| { ev.smooth(s, N, k, kind).unwrap(); },
                &|ev| { ev.smooth(s, N, k, kind).unwrap(); ev.exact(s, N).unwrap(); },
                &|ev| { ev.smooth(moved, N, k, kind).unwrap(); },
                &|ev| { ev.smooth(s, N, 2.0 * k, kind).unwrap(); },
                &|ev| { ev.smooth(s, N, k, other_kind).unwrap(); },
                // A finished backward sweep leaves its adjoints zero for the next one: a gradient
                // at another point first must leave nothing behind.
                &|ev| {
                    let (mut gp, mut gv) = (vec![0.0; pos.len()], vec![0.0; vel.len()]);
                    ev.smooth_gradient(moved, N, k, kind, SampleGradient { pos: &mut gp, vel: &mut gv }).unwrap();
                },
            ];
            for (i, first) in before.iter().enumerate() {
                let mut ev = IrEvaluator::new(ir.clone(), 2);
                first(&mut ev);
                prop_assert_eq!(gradient(&mut ev), want.clone(), "case {}", i);
                // And again: the backward sweep leaves the forward values in place.
                prop_assert_eq!(gradient(&mut ev), want.clone(), "case {} repeated", i);
            }
        }
    }

    #[test]
    fn samples_after_the_horizon_never_matter(spec in formula(), (pos, vel) in trace(1.5), (noise, _) in trace(3.0)) {
        let Some((_, c)) = compiled(spec, SmoothingKind::Sound) else { return Ok(()) };
        let mut ev = Evaluator::new(&c);
        let s = Samples { pos: &pos, vel: &vel };
        let (r, rs, sm) = (ev.robustness(s), ev.strict_robustness(s), ev.smooth_robustness(s, 20.0));
        let hz = c.horizon.samples;
        let shz = c.strict_horizon.samples;
        let mutate = |v: &[f64], after: usize| -> Vec<f64> {
            let mut v = v.to_vec();
            for d in 0..2 {
                for i in after + 1..N {
                    for a in 0..3 {
                        let j = (d * N + i) * 3 + a;
                        v[j] = noise[j];
                    }
                }
            }
            v
        };
        let (p2, v2) = (mutate(&pos, hz), mutate(&vel, hz));
        prop_assert_eq!(ev.robustness(Samples { pos: &p2, vel: &v2 }), r);
        let (p3, v3) = (mutate(&pos, shz), mutate(&vel, shz));
        let s3 = Samples { pos: &p3, vel: &v3 };
        prop_assert_eq!(ev.strict_robustness(s3), rs);
        prop_assert_eq!(ev.smooth_robustness(s3, 20.0), sm);
    }

    #[test]
    fn smooth_robustness_is_stable_at_large_k_and_magnitudes(spec in formula(), (pos, vel) in trace(1000.0), k in prop::sample::select(vec![1e3, 5e3, 1e4])) {
        let Some((_, c)) = compiled(spec, SmoothingKind::Sound) else { return Ok(()) };
        let mut ev = Evaluator::new(&c);
        let s = Samples { pos: &pos, vel: &vel };
        let exact = ev.strict_robustness(s);
        let (mut gp, mut gv) = (vec![0.0; pos.len()], vec![0.0; vel.len()]);
        let smooth = ev.smooth_gradient(s, k, SampleGradient { pos: &mut gp, vel: &mut gv });
        prop_assert!(smooth.is_finite() && gp.iter().chain(&gv).all(|g| g.is_finite()));
        let l = c.info.smoothing.lower_bound(k);
        prop_assert!(smooth <= exact + 1e-9 * (1.0 + exact.abs()) && smooth >= exact - l - 1e-9 * (1.0 + exact.abs()));
    }
}

#[test]
fn evaluator_is_clone_and_send_and_reuses_buffers() {
    fn assert_send<T: Send + Clone>() {}
    assert_send::<Evaluator>();
    let c = compile(&reach_avoid(2)).unwrap();
    let mut a = Evaluator::new(&c);
    let mut b = a.clone();
    let pos = parked(&[[1.75, 1.75, 0.7], [0.0, 1.75, 1.5]], 121);
    let s = Samples { pos: &pos, vel: &[] };
    assert_eq!(a.robustness(s), b.robustness(s));
    assert_eq!(a.smooth_robustness(s, 100.0), b.smooth_robustness(s, 100.0));
}

// ---------------------------------------------------------------------------------------------
// The IR as an artifact: validation, serde, the φ_s → φ map, the one grid rule.

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn compiled_irs_validate_round_trip_and_map_phi_s_to_phi(spec in formula(), lse in any::<bool>()) {
        let kind = if lse { SmoothingKind::LogSumExp } else { SmoothingKind::Sound };
        let Some((_, c)) = compiled(spec, kind) else { return Ok(()) };
        for ir in [&c.phi, &c.phi_s] {
            prop_assert!(ir.validate().is_ok(), "{}", ir);
            let back: stlc::ir::Ir = serde_json::from_str(&serde_json::to_string(ir).unwrap()).unwrap();
            prop_assert_eq!(&back, ir);
        }
        prop_assert_eq!(c.strict_origin.len(), c.phi_s.len());
        prop_assert_eq!(c.strict_origin[c.phi_s.root()], Some(c.phi.root()));
        for (s, o) in c.strict_origin.iter().enumerate() {
            let Some(o) = *o else { continue };
            let (ns, no) = (&c.phi_s.nodes[s].kind, &c.phi.nodes[o].kind);
            match (ns, no) {
                // The same predicate, tightened by its margin.
                (NodeKind::Pred(ps), NodeKind::Pred(po)) => {
                    prop_assert_eq!(&ps.func, &po.func);
                    prop_assert_eq!(po.margin, 0.0);
                    prop_assert_eq!(ps.margin, stlc::passes::strictify::margin(po.rate, H, Strictness::DEFAULT));
                }
                // The same operator over the same interval...
                _ if c.phi_s.nodes[s].kind_name() == c.phi.nodes[o].kind_name()
                    && c.phi_s.nodes[s].window().map(|w| w.interval) == c.phi.nodes[o].window().map(|w| w.interval) => {}
                // ...or one whose exact window holds only offset 0, which φ drops for its operand
                // (whatever that operand is: `(□[0, 0.1] p) U[0.05, 0.15] true` keeps □[0, 0.05) in
                // φ_s and maps it to the inner □[0, 0.1] of φ, an operator of the same kind).
                _ => {
                    let w = c.phi_s.nodes[s].window().expect("a temporal node");
                    let exact = stlc::ir::exact_window(&w.interval, H).unwrap();
                    prop_assert_eq!((exact.lo, exact.hi), (0, 0));
                }
            }
        }
    }
}

#[test]
fn hand_built_missions_meet_the_checkers_grid_rule() {
    for (tf, h, t) in [(1.0, 0.03, 6.0), (1.0, 0.05, 5.5), (1.0, 1e-5, 6.0), (0.0, 0.05, 6.0)] {
        let m = mission(1, p(), t, tf, h, SmoothingKind::Sound, None);
        let codes: Vec<_> = diag_codes(&m, Strictness::DEFAULT).into_iter().map(|d| d.0).collect();
        assert_eq!(codes, ["invalid-sample-grid"], "Tf = {tf}, dt' = {h}, T = {t}");
    }
}
