//! Strictification str(φ) = φ_s (`docs/semantics.md` §8, S1–S5), so that sampled robustness
//! ρ_d(φ_s) > 0 implies that the continuous-time spline satisfies φ on [0, N·Tf].
//!
//! - **S1** predicate margins: μ ≥ 0 becomes μ − c_μ ≥ 0 with c_μ = R_μ·dt'/2 (refinement 1,
//!   half-period margins) or R_μ·dt' (baseline).
//! - **S2** existential windows (◇, outer window of U) narrowed by one sample at each end:
//!   { j : a + h ≤ j·h ≤ b − h }. An interval shorter than 2h is left empty: an error.
//! - **S3** universal windows (□, outer window of R) widened by one sample at each end, clamped
//!   at 0: { j ≥ 0 : a − h ≤ j·h ≤ b + h }; with refinement 3 (plan-end clipping) offsets past the
//!   last plan sample are dropped at evaluation time.
//! - **S4** the Until's inner φ₁ window widened to 0 ≤ l ≤ j; the Release's stays 0 ≤ l < j.
//! - **S5** ∧ and ∨ unchanged.
//!
//! An IR → IR pass over the NNF formula (before flattening, which `super::flatten` then does
//! for φ_s's own windows): every node of φ_s strictifies exactly one node of the input, which
//! `Strictified::origin` records, so a verifier can relate each φ_s node to the φ node it
//! stands for. Windows are recomputed from the interval each one keeps (open and misaligned
//! ends matter), never from the exact offsets. The soundness argument, including why the two
//! refinements are valid, is in `docs/semantics.md`; the property test
//! `compiler/tests/strictify.rs` checks it on random missions and splines.

use crate::diag::{Code, Diagnostic};
use crate::ir::{
    Inner, Interval, Ir, IrBuilder, NodeId, NodeKind, Role, Window, WindowError, fmt_interval, fmt_secs, strict_window,
};
use serde::Serialize;

/// Which refinements of `docs/semantics.md` §8 the construction uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Strictness {
    /// Refinement 1: c_μ = R_μ·h/2 instead of R_μ·h.
    pub half_period_margins: bool,
    /// Refinement 3: widened universal windows drop samples past the plan end.
    pub clip_plan_end: bool,
}

impl Strictness {
    /// What stlc uses: both refinements, each backed by the strictification property test.
    pub const DEFAULT: Strictness = Strictness {
        half_period_margins: true,
        clip_plan_end: true,
    };
    /// The baseline construction without refinements (`docs/semantics.md` §8).
    pub const BASELINE: Strictness = Strictness {
        half_period_margins: false,
        clip_plan_end: false,
    };

    pub(crate) fn describe(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.half_period_margins {
            v.push("half-period margins (c = R·dt'/2)");
        }
        if self.clip_plan_end {
            v.push("plan-end clipping of widened universal windows");
        }
        v
    }
}

impl Default for Strictness {
    fn default() -> Self {
        Strictness::DEFAULT
    }
}

/// S1: the margin c_μ of a predicate with rate bound `rate` at sample period `h`.
pub fn margin(rate: f64, h: f64, s: Strictness) -> f64 {
    if s.half_period_margins {
        rate * h / 2.0
    } else {
        rate * h
    }
}

pub(crate) fn empty_window_diagnostic(iv: &Interval, h: f64) -> Diagnostic {
    Diagnostic::error(
        Code::EmptyAfterStrictification,
        format!(
            "interval {} is shorter than two sampling periods (2·dt' = {} s): strictification leaves no sample",
            fmt_interval(iv),
            fmt_secs(2.0 * h)
        ),
    )
    .primary(iv.span, "this existential window is narrowed by one sample at each end")
    .note("the continuous-time guarantee needs a witness sample at least dt' inside each end of the interval")
    .help("lengthen it or reduce sample_period")
}

/// φ_s and where each of its nodes came from.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Strictified {
    pub(crate) ir: Ir,
    /// For each node of `ir`, the input node it strictifies.
    pub(crate) origin: Vec<NodeId>,
}

/// str(φ) of an NNF formula `phi` (before flattening) for a plan whose last sample is
/// `plan_last` = N·H. Errors are diagnostics: an existential window that strictification
/// empties.
pub(crate) fn strictify(phi: &Ir, plan_last: usize, strictness: Strictness) -> Result<Strictified, Vec<Diagnostic>> {
    let h = phi.sample_period;
    let mut b = IrBuilder::with_capacity(phi.len());
    let mut to: Vec<NodeId> = Vec::with_capacity(phi.len());
    let mut diags: Vec<Diagnostic> = Vec::new();
    let clips = if strictness.clip_plan_end {
        plan_end_clips(phi, plan_last)
    } else {
        vec![None; phi.len()]
    };
    let window = |w: &Window, role: Role, clip: Option<usize>, diags: &mut Vec<Diagnostic>| -> Option<Window> {
        let iv = &w.interval;
        match strict_window(iv, h, role) {
            Ok(o) => Some(Window {
                lo: o.lo,
                hi: o.hi,
                clip,
                interval: *iv,
            }),
            Err(e) => {
                let d = match e {
                    WindowError::EmptyAfterStrictification => empty_window_diagnostic(iv, h),
                    // The exact window had samples and the formula was lowered; a universal window
                    // only grows. Reaching here means an IR built elsewhere.
                    WindowError::NoSamples | WindowError::TooLong => Diagnostic::error(
                        Code::IntervalWithoutSamples,
                        format!("interval {} has no strictified window", fmt_interval(iv)),
                    )
                    .primary(iv.span, format!("dt' = {} s", fmt_secs(h))),
                };
                if !diags
                    .iter()
                    .any(|e| e.code == d.code && e.primary_span() == d.primary_span())
                {
                    diags.push(d);
                }
                None
            }
        }
    };
    for (n, node) in phi.nodes.iter().enumerate() {
        let clip = clips[n];
        let kind = match &node.kind {
            NodeKind::Pred(p) => {
                let mut p = p.clone();
                p.margin = margin(p.rate, h, strictness);
                Some(NodeKind::Pred(p))
            }
            NodeKind::And(k) => Some(NodeKind::And(k.iter().map(|&c| to[c]).collect())),
            NodeKind::Or(k) => Some(NodeKind::Or(k.iter().map(|&c| to[c]).collect())),
            NodeKind::Always(w, c) => window(w, Role::Universal, clip, &mut diags).map(|w| NodeKind::Always(w, to[*c])),
            NodeKind::Eventually(w, c) => {
                window(w, Role::Existential, None, &mut diags).map(|w| NodeKind::Eventually(w, to[*c]))
            }
            NodeKind::Until { window: w, pair, .. } => {
                window(w, Role::Existential, None, &mut diags).map(|window| NodeKind::Until {
                    window,
                    inner: Inner::Closed,
                    pair: pair.map(|c| to[c]),
                })
            }
            NodeKind::Release { window: w, pair, .. } => {
                window(w, Role::Universal, clip, &mut diags).map(|window| NodeKind::Release {
                    window,
                    inner: Inner::Open,
                    pair: pair.map(|c| to[c]),
                })
            }
        };
        let id = match kind {
            Some(kind) => {
                let id = b.add(kind, node.span);
                if let Some(l) = &node.label {
                    b.set_label(id, l.clone());
                }
                id
            }
            // Failed: stand in with the last child so the remaining nodes still map.
            None => to[*node.children().last().expect("temporal nodes have children")],
        };
        to.push(id);
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let (ir, map) = b.finish_mapped(to[phi.root()], h, phi.drone_names.clone());
    ir.debug_validate("strictification");
    let mut origin = vec![usize::MAX; ir.len()];
    for (from, &built) in to.iter().enumerate().rev() {
        if let Some(id) = map[built] {
            origin[id] = from;
        }
    }
    Ok(Strictified { ir, origin })
}

/// Refinement 3 at every depth (`docs/semantics.md` §8, S3): the clip index of each universal
/// window of the NNF formula `phi`, where it can matter.
///
/// The continuous semantics evaluates the operand ψ of a □ (or the operands of an R) only at
/// times t′ with t′ + hrz(ψ) ≤ hrz(φ), and the sample a widened window rounds t′ to is within
/// h/2 of it; so no sample past ⌊max(N·H, hrz(φ)/h) + ½ − hrz(ψ)/h⌋ is the rounding of such a
/// time (hrz(φ) in seconds can exceed the plan only through misaligned upper ends), nor past
/// N·H, since those times lie inside the plan,
/// and the window may drop the offsets that read past it. hrz is the continuous horizon (the
/// intervals' upper ends, in seconds), so misaligned ends are accounted exactly. A window gets
/// the clip only where its latest evaluation time (propagated from the root through the
/// strictified windows, themselves clipped) can reach past it.
fn plan_end_clips(phi: &Ir, plan_last: usize) -> Vec<Option<usize>> {
    let h = phi.sample_period;
    let n = phi.len();
    // Continuous horizons, children first.
    let mut reach = vec![0.0f64; n];
    for (id, node) in phi.nodes.iter().enumerate() {
        let below = node.children().iter().map(|&c| reach[c]).fold(0.0, f64::max);
        reach[id] = below + node.window().map_or(0.0, |w| w.interval.hi);
    }
    // The latest time the continuous semantics evaluates anything at, in samples. A misaligned
    // upper end can put hrz(φ) in seconds past the plan end while the sampled horizon (rounded
    // inward) fits; reachable times t′ then still satisfy t′ + hrz(ψ) ≤ hrz(φ), but not
    // t′ + hrz(ψ) ≤ T_plan, so the clip is taken from the later of the two.
    let last = if n > 0 {
        (plan_last as f64).max(reach[phi.root()] / h)
    } else {
        plan_last as f64
    };
    let mut clip = vec![None; n];
    let mut reads = vec![(0usize, 0usize); n];
    for (id, node) in phi.nodes.iter().enumerate() {
        let (role, operand) = match &node.kind {
            NodeKind::Always(_, c) => (Role::Universal, reach[*c]),
            NodeKind::Release { pair, .. } => (Role::Universal, reach[pair[0]].max(reach[pair[1]])),
            NodeKind::Eventually(..) | NodeKind::Until { .. } => (Role::Existential, 0.0),
            _ => continue,
        };
        let Some(w) = node.window() else { continue };
        let Ok(o) = strict_window(&w.interval, h, role) else {
            continue;
        };
        reads[id] = (o.lo, o.hi);
        if role == Role::Universal {
            // Rounded up by a hair: a larger clip keeps more samples, which is always sound.
            let c = last + 0.5 - operand / h;
            // Reachable times are inside the plan too, so no clip lies past its last sample.
            clip[id] = Some(((c + 1e-9 * c.abs().max(1.0)).floor().max(0.0) as usize).min(plan_last));
        }
    }
    // Latest evaluation times, from the root down (parents come after their children).
    let mut latest: Vec<Option<usize>> = vec![None; n];
    if n > 0 {
        latest[phi.root()] = Some(0);
    }
    let mut needed = vec![None; n];
    for id in (0..n).rev() {
        let Some(t) = latest[id] else { continue };
        let node = phi.node(id);
        let (_, hi) = reads[id];
        let end = match clip[id] {
            Some(c) if t + hi > c => {
                needed[id] = clip[id];
                (t + hi).min(c.max(t))
            }
            _ => t + hi,
        };
        for &c in node.children() {
            latest[c] = Some(latest[c].map_or(end, |l| l.max(end)));
        }
    }
    needed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{PredFn, PredKind, Predicate, Signal, SignalKind, exact_window};
    use crate::source::Span;

    fn iv(lo: f64, hi: f64, lo_open: bool, hi_open: bool) -> Interval {
        Interval {
            lo,
            hi,
            lo_open,
            hi_open,
            span: Span::default(),
        }
    }

    fn exact(interval: Interval) -> Window {
        let o = exact_window(&interval, 0.05).unwrap();
        Window {
            lo: o.lo,
            hi: o.hi,
            clip: None,
            interval,
        }
    }

    /// ◇(10,20) p ∧ ◇[10.001,19.999] p ∧ (p U[0,6] q) ∧ □[0,0.04] q, over one drone.
    fn phi() -> Ir {
        let mut b = IrBuilder::new();
        let pred = |axis: u8, rate: f64| {
            NodeKind::Pred(Predicate {
                func: PredFn::Affine {
                    terms: vec![(
                        Signal {
                            drone: 0,
                            kind: SignalKind::Pos(axis),
                        },
                        1.0,
                    )],
                    constant: 0.0,
                },
                kind: PredKind::Affine,
                rate,
                margin: 0.0,
                description: format!("axis {axis}"),
            })
        };
        let p = b.add(pred(0, 1.0), Span::default());
        let q = b.add(pred(1, 2.0), Span::default());
        let w1 = exact(iv(10.0, 20.0, true, true));
        let w2 = exact(iv(10.001, 19.999, false, false));
        assert_eq!((w1.lo, w1.hi), (w2.lo, w2.hi));
        let e1 = b.add(NodeKind::Eventually(w1, p), Span::default());
        let e2 = b.add(NodeKind::Eventually(w2, p), Span::default());
        assert_ne!(e1, e2, "windows from different intervals are different nodes");
        let window = exact(iv(0.0, 6.0, false, false));
        let u = b.add(
            NodeKind::Until {
                window,
                inner: Inner::Open,
                pair: [p, q],
            },
            Span::default(),
        );
        let short = exact(iv(0.0, 0.04, false, false));
        let a = b.add(NodeKind::Always(short, q), Span::default());
        let root = b.add(NodeKind::And(vec![e1, e2, u, a]), Span::default());
        b.finish(root, 0.05, vec!["d".into()])
    }

    #[test]
    fn windows_are_recomputed_from_their_intervals_and_every_node_has_an_origin() {
        let phi = phi();
        let s = strictify(&phi, 120, Strictness::DEFAULT).unwrap();
        assert_eq!(s.ir.len(), phi.len());
        for (id, node) in s.ir.nodes.iter().enumerate() {
            let from = &phi.nodes[s.origin[id]];
            assert_eq!(node.kind_name(), from.kind_name());
            match (&node.kind, &from.kind) {
                (NodeKind::Pred(a), NodeKind::Pred(b)) => {
                    assert_eq!(a.func, b.func);
                    assert_eq!(a.margin, margin(b.rate, 0.05, Strictness::DEFAULT));
                }
                (NodeKind::Eventually(w, _), NodeKind::Eventually(v, _)) => {
                    assert_eq!(w.interval, v.interval);
                    // (10, 20) and [10.001, 19.999] share offsets 201..399 but strictify apart.
                    let want = if v.interval.lo_open { (201, 399) } else { (202, 398) };
                    assert_eq!((w.lo, w.hi), want);
                }
                (NodeKind::Until { window, inner, .. }, NodeKind::Until { .. }) => {
                    assert_eq!((window.lo, window.hi, *inner), (1, 119, Inner::Closed));
                }
                // [0, 0.04] holds offset 0 only; strictified it must cover offset 1 too.
                (NodeKind::Always(w, _), _) => assert_eq!((w.lo, w.hi, w.clip), (0, 1, None)),
                _ => {}
            }
        }
    }

    #[test]
    fn clipping_and_emptied_windows() {
        let phi = phi();
        // A plan ending at sample 100: the widened □[0, 0.04] is far inside, nothing clips; the
        // Until's existential window is never clipped.
        let s = strictify(&phi, 100, Strictness::DEFAULT).unwrap();
        assert!(s.ir.nodes.iter().all(|n| n.window().is_none_or(|w| w.clip.is_none())));
        // A plan ending at sample 0 clips the widened universal window at 0.
        let s = strictify(&phi, 0, Strictness::DEFAULT).unwrap();
        assert!(s.ir.nodes.iter().any(|n| n.window().is_some_and(|w| w.clip == Some(0))));
        // An existential window shorter than two periods is an error with the interval's span.
        let mut b = IrBuilder::new();
        let p = b.add(phi.nodes[0].kind.clone(), Span::default());
        let w = exact(iv(1.0, 1.09, false, false));
        let root = b.add(NodeKind::Eventually(w, p), Span::default());
        let err = strictify(&b.finish(root, 0.05, vec!["d".into()]), 120, Strictness::DEFAULT).unwrap_err();
        assert_eq!(err.len(), 1);
        assert_eq!(err[0].code, Code::EmptyAfterStrictification);
    }

    #[test]
    fn clips_never_pass_the_plan_end() {
        // □[0, 5.2] p at h = 0.25 s on a 5 s plan: the sampled window 0..20 fits, the continuous
        // horizon 5.2 s does not. Reachable times stay inside the plan, so the widened 0..21
        // clips at N·H = 20, not at ⌊5.2/h + ½⌋ = 21.
        let mut b = IrBuilder::new();
        let p = b.add(phi().nodes[0].kind.clone(), Span::default());
        let o = exact_window(&iv(0.0, 5.2, false, false), 0.25).unwrap();
        let w = Window {
            lo: o.lo,
            hi: o.hi,
            clip: None,
            interval: iv(0.0, 5.2, false, false),
        };
        let root = b.add(NodeKind::Always(w, p), Span::default());
        let s = strictify(&b.finish(root, 0.25, vec!["d".into()]), 20, Strictness::DEFAULT).unwrap();
        let w = s.ir.node(s.ir.root()).window().unwrap();
        assert_eq!((w.lo, w.hi, w.clip), (0, 21, Some(20)));
    }

    #[test]
    fn margins_follow_the_rate_bound() {
        assert!((margin(1.0, 0.05, Strictness::DEFAULT) - 0.025).abs() < 1e-15);
        assert!((margin(1.0, 0.05, Strictness::BASELINE) - 0.05).abs() < 1e-15);
        let sep = (2.0f64 * 2.0 * 3.0).sqrt();
        assert!((margin(sep, 0.05, Strictness::BASELINE) - 0.1732).abs() < 1e-4);
    }
}
