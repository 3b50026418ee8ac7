//! Strictification str(φ) = φ_s (`semantics.md` §7.3, S1–S5), so that sampled robustness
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
//! An IR → IR pass over the NNF formula (before flattening, which [`super::flatten`] then does
//! for φ_s's own windows): every node of φ_s strictifies exactly one node of the input, which
//! [`Strictified::origin`] records, so a verifier can relate each φ_s node to the φ node it
//! stands for. Windows are recomputed from the interval each one keeps (open and misaligned
//! ends matter), never from the exact offsets. The soundness argument, including why the two
//! refinements are valid, is in `docs/semantics.md`; the property test
//! `compiler/tests/strictify.rs` checks it on random missions and splines.

use crate::diag::Diagnostic;
use crate::ir::{
    Inner, Interval, Ir, IrBuilder, NodeId, NodeKind, Role, Window, WindowError, fmt_interval, fmt_secs, strict_window,
};
use serde::Serialize;

/// Which refinements of `semantics.md` §7.4 the construction uses.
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
    /// The baseline construction of §7.3 without refinements.
    pub const BASELINE: Strictness = Strictness {
        half_period_margins: false,
        clip_plan_end: false,
    };

    pub fn describe(&self) -> Vec<&'static str> {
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
        "empty-after-strictification",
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
pub struct Strictified {
    pub ir: Ir,
    /// For each node of `ir`, the input node it strictifies.
    pub origin: Vec<NodeId>,
}

/// str(φ) of an NNF formula `phi` (before flattening) for a plan whose last sample is
/// `plan_last` = N·H. Errors are diagnostics: an existential window that strictification
/// empties.
pub fn strictify(phi: &Ir, plan_last: usize, strictness: Strictness) -> Result<Strictified, Vec<Diagnostic>> {
    let h = phi.sample_period;
    let mut b = IrBuilder::new();
    let mut to: Vec<NodeId> = Vec::with_capacity(phi.len());
    let mut diags: Vec<Diagnostic> = Vec::new();
    let window = |w: &Window, role: Role, diags: &mut Vec<Diagnostic>| -> Option<Window> {
        let iv = &w.interval;
        match strict_window(iv, h, role) {
            Ok(o) => Some(Window {
                lo: o.lo,
                hi: o.hi,
                clip: (strictness.clip_plan_end && role == Role::Universal && o.hi > plan_last).then_some(plan_last),
                interval: *iv,
            }),
            Err(e) => {
                let d = match e {
                    WindowError::EmptyAfterStrictification => empty_window_diagnostic(iv, h),
                    // The exact window had samples and the formula was lowered; a universal window
                    // only grows. Reaching here means an IR built elsewhere.
                    WindowError::NoSamples | WindowError::TooLong => Diagnostic::error(
                        "interval-without-samples",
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
    for node in &phi.nodes {
        let kind = match &node.kind {
            NodeKind::Pred(p) => {
                let mut p = p.clone();
                p.margin = margin(p.rate, h, strictness);
                Some(NodeKind::Pred(p))
            }
            NodeKind::And(k) => Some(NodeKind::And(k.iter().map(|&c| to[c]).collect())),
            NodeKind::Or(k) => Some(NodeKind::Or(k.iter().map(|&c| to[c]).collect())),
            NodeKind::Always(w, c) => window(w, Role::Universal, &mut diags).map(|w| NodeKind::Always(w, to[*c])),
            NodeKind::Eventually(w, c) => {
                window(w, Role::Existential, &mut diags).map(|w| NodeKind::Eventually(w, to[*c]))
            }
            NodeKind::Until { window: w, pair, .. } => {
                window(w, Role::Existential, &mut diags).map(|window| NodeKind::Until {
                    window,
                    inner: Inner::Closed,
                    pair: pair.map(|c| to[c]),
                })
            }
            NodeKind::Release { window: w, pair, .. } => {
                window(w, Role::Universal, &mut diags).map(|window| NodeKind::Release {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn margins_follow_the_rate_bound() {
        assert!((margin(1.0, 0.05, Strictness::DEFAULT) - 0.025).abs() < 1e-15);
        assert!((margin(1.0, 0.05, Strictness::BASELINE) - 0.05).abs() < 1e-15);
        let sep = (2.0f64 * 2.0 * 3.0).sqrt();
        assert!((margin(sep, 0.05, Strictness::BASELINE) - 0.1732).abs() < 1e-4);
    }
}
