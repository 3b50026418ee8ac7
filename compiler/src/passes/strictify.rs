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
//! The construction is applied while lowering (see [`super::nnf`]), so folding of constants
//! uses the strict windows, and the resulting IR is already in NNF. The soundness argument,
//! including why the two refinements are valid, is in `docs/semantics.md`; the property test
//! `compiler/tests/strictify.rs` checks it on random missions and splines.

use super::nnf::{self, Lowered, fmt_interval};
use crate::check::formula::{Interval, Mission};
use crate::diag::{Code, Diagnostic};
use crate::ir::fmt_secs;
use serde::Serialize;
use stlc_runtime::mission::SmoothingKind;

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

/// φ_s of the mission's formula, in NNF.
pub fn strictify(
    mission: &Mission,
    plan_last: usize,
    smoothing: SmoothingKind,
    strictness: Strictness,
) -> Result<Lowered, Vec<Diagnostic>> {
    nnf::lower(mission, &mission.spec, plan_last, smoothing, Some(strictness))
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
