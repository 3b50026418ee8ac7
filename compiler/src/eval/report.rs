//! The report of `stlc eval FILE --trace T.csv [--json]`.

use super::{Attribution, EvalError, Evaluator};
use crate::ir::fmt_secs;
use crate::passes::Compiled;
use crate::source::SourceMap;
use serde::Serialize;
use std::fmt;
use stlc_runtime::mission::SmoothingKind;
use stlc_runtime::trace::Trace;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bound {
    pub lower: f64,
    pub upper: f64,
}

/// Robustness of a trace against a compiled mission.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalReport {
    pub mission: String,
    pub samples: usize,
    pub sample_period: f64,
    /// Exact ρ(φ) at t = 0 on the samples.
    pub robustness: f64,
    /// Exact ρ(φ_s).
    pub strict_robustness: f64,
    /// ρ̃_k(φ_s) at the mission's k.
    pub smooth_robustness: f64,
    pub smoothing: SmoothingKind,
    pub k: f64,
    /// ρ − lower ≤ ρ̃ ≤ ρ + upper at k (for φ_s).
    pub smooth_bound: Bound,
    /// ρ(φ) > 0: φ holds at the samples.
    pub satisfied: bool,
    /// ρ(φ_s) > 0: φ holds in continuous time, provided the trace samples a spline that keeps
    /// the velocity (and, for velocity predicates, acceleration) bounds.
    pub certified: bool,
    /// ρ̃ above the certificate threshold (0 in sound mode, U in paper mode).
    pub smooth_certified: bool,
    /// Where ρ(φ) is decided.
    pub critical: Attribution,
    /// Where ρ(φ_s) is decided.
    pub strict_critical: Attribution,
}

/// Evaluates `trace` against `compiled`. With `sources`, spans carry line and column.
pub fn eval_report(compiled: &Compiled, trace: &Trace, sources: Option<&SourceMap>) -> Result<EvalReport, EvalError> {
    let mut ev = Evaluator::new(compiled);
    let n = trace.len();
    let s = trace.samples();
    let k = compiled.info.smoothing.k;
    let robustness = ev.robustness_on(s, n)?;
    let strict_robustness = ev.strict_robustness_on(s, n)?;
    let smooth_robustness = ev.smooth_on(s, n, k)?;
    let mut critical = ev.attribution_on(s, n)?;
    let mut strict_critical = ev.strict_attribution_on(s, n)?;
    if let Some(src) = sources {
        critical.resolve(src);
        strict_critical.resolve(src);
    }
    let info = &compiled.info.smoothing;
    Ok(EvalReport {
        mission: compiled.info.name.clone(),
        samples: n,
        sample_period: compiled.info.grid.sample_period(),
        robustness,
        strict_robustness,
        smooth_robustness,
        smoothing: info.kind,
        k,
        smooth_bound: Bound {
            lower: info.lower_bound(k),
            upper: info.upper_bound(k),
        },
        satisfied: robustness > 0.0,
        certified: strict_robustness > 0.0,
        smooth_certified: smooth_robustness > info.certificate_threshold(k),
        critical,
        strict_critical,
    })
}

impl fmt::Display for EvalReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verdict = if self.satisfied {
            "satisfied at the samples"
        } else {
            "violated at the samples"
        };
        writeln!(
            f,
            "mission {}: {} samples at dt' = {} s",
            self.mission,
            self.samples,
            fmt_secs(self.sample_period)
        )?;
        writeln!(f, "robustness ρ(φ)        = {:+.6} m  ({verdict})", self.robustness)?;
        let cert = if self.certified {
            "certified: the spline satisfies φ in continuous time"
        } else {
            "not certified in continuous time"
        };
        writeln!(f, "strict ρ(φ_s)          = {:+.6} m  ({cert})", self.strict_robustness)?;
        let kind = match self.smoothing {
            SmoothingKind::Sound => "sound",
            SmoothingKind::LogSumExp => "lse",
        };
        writeln!(
            f,
            "smooth ρ̃(φ_s), {kind} k = {:.1} = {:+.6} m  (ρ − {:.4} ≤ ρ̃ ≤ ρ + {:.4})",
            self.k, self.smooth_robustness, self.smooth_bound.lower, self.smooth_bound.upper
        )?;
        let c = &self.critical;
        let loc = match (c.span.line, c.span.column) {
            (Some(l), Some(col)) => format!(" (line {l}, column {col})"),
            _ => String::new(),
        };
        writeln!(
            f,
            "critical: {} = {:+.6} at t = {} s{loc}",
            c.predicate,
            c.value,
            fmt_secs(c.time)
        )?;
        if c.conjuncts > 1 {
            writeln!(
                f,
                "  in conjunct {} of {}: {}",
                c.conjunct + 1,
                c.conjuncts,
                c.conjunct_text
            )?;
        }
        if !self.certified && self.satisfied {
            let s = &self.strict_critical;
            writeln!(
                f,
                "  the certificate fails at {} = {:+.6} at t = {} s",
                s.predicate,
                s.value,
                fmt_secs(s.time)
            )?;
        }
        Ok(())
    }
}
