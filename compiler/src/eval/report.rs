//! The report of `stlc eval FILE --trace T.csv [--json]`.

use super::motion::MotionCheck;
use super::{Attribution, EvalError, Evaluator};
use crate::check::formula::Mission;
use crate::ir::fmt_secs;
use crate::margins::{self, Margins, MarginsError};
use crate::passes::Compiled;
use crate::source::SourceMap;
use serde::Serialize;
use std::fmt;
use stlc_runtime::mission::{Guarantee, SmoothingKind};
use stlc_runtime::trace::Trace;
use thiserror::Error;

/// Why `stlc eval`'s report could not be built.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The trace could not be evaluated.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// The per-conjunct margins could not be computed.
    #[error(transparent)]
    Margins(#[from] MarginsError),
}

/// What may be concluded about continuous time, and on which assumption.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContinuousClaim {
    /// Whether a continuous-time statement is made at all.
    pub claimed: bool,
    /// The assumption the statement rests on.
    pub assumption: String,
    /// The statement (or why none follows).
    pub(crate) statement: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub(crate) struct Bound {
    pub(crate) lower: f64,
    pub(crate) upper: f64,
}

/// Robustness of a trace against a compiled mission.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalReport {
    pub(crate) mission: String,
    pub(crate) samples: usize,
    pub(crate) sample_period: f64,
    /// Exact ρ(φ) at t = 0 on the samples.
    pub robustness: f64,
    /// Exact ρ(φ_s).
    pub strict_robustness: f64,
    /// ρ̃_k(φ_s) at the mission's k.
    pub smooth_robustness: f64,
    pub(crate) smoothing: SmoothingKind,
    pub(crate) k: f64,
    /// ρ − lower ≤ ρ̃ ≤ ρ + upper at k (for φ_s).
    pub(crate) smooth_bound: Bound,
    /// ρ(φ) > 0: φ holds at the samples.
    pub satisfied: bool,
    /// ρ(φ_s) > 0 and the samples are consistent with the fleet's bounds (`motion`): φ holds in
    /// continuous time under the assumption stated in `continuous_time`. With `guarantee`
    /// `samples` (φ_s = φ): ρ(φ) > 0, φ holds at the samples only.
    pub certified: bool,
    /// What `certified` means: `continuous`, or `samples` (no continuous-time guarantee).
    pub(crate) guarantee: Guarantee,
    /// The sample-to-sample motion against the fleet's bounds.
    pub motion: MotionCheck,
    /// What follows for continuous time, and on which assumption.
    pub continuous_time: ContinuousClaim,
    /// ρ̃ above the certificate threshold (0 in sound mode, U in paper mode).
    pub(crate) smooth_certified: bool,
    /// Where ρ(φ) is decided.
    pub(crate) critical: Attribution,
    /// Where ρ(φ_s) is decided.
    pub(crate) strict_critical: Attribution,
    /// Robustness per top-level conjunct and per drone, on the samples.
    pub margins: Margins,
}

/// Evaluates `trace` against `compiled` (the compilation of `mission`). With `sources`, spans
/// carry line and column.
pub fn eval_report(
    compiled: &Compiled,
    mission: &Mission,
    trace: &Trace,
    sources: Option<&SourceMap>,
) -> Result<EvalReport, ReportError> {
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
    let motion = MotionCheck::of(trace, &compiled.info);
    let continuous_time = match compiled.info.guarantee {
        Guarantee::Continuous => claim(&motion, strict_robustness, compiled.info.uses_velocity),
        Guarantee::Samples => ContinuousClaim {
            claimed: false,
            assumption: "none: guarantee = samples".to_string(),
            statement: "none: the mission sets guarantee = samples (φ_s = φ), so φ is checked at the samples only and the trajectory may violate it between them".to_string(),
        },
    };
    let conjuncts = margins::conjuncts(mission, compiled, sources)?;
    let names: Vec<String> = compiled.info.drones.iter().map(|d| d.name.clone()).collect();
    let margins = margins::trace_margins(&conjuncts, &names, s, n)?;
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
        certified: match compiled.info.guarantee {
            Guarantee::Continuous => continuous_time.claimed && strict_robustness > 0.0,
            Guarantee::Samples => strict_robustness > 0.0,
        },
        guarantee: compiled.info.guarantee,
        motion,
        continuous_time,
        smooth_certified: smooth_robustness > info.certificate_threshold(k),
        critical,
        strict_critical,
        margins,
    })
}

fn claim(motion: &MotionCheck, strict: f64, velocity: bool) -> ContinuousClaim {
    let assumption = if velocity {
        "between samples every axis velocity stays within vmax and every axis acceleration within amax (A1 of the strictification argument)"
    } else {
        "between samples every axis velocity stays within vmax (A1 of the strictification argument)"
    }
    .to_string();
    if !motion.within_bounds {
        return ContinuousClaim {
            claimed: false,
            assumption,
            statement: format!(
                "no continuous-time statement follows: the samples contradict the assumption ({}); only the sampled and strict robustness above hold, at the samples",
                motion.describe().unwrap_or_default()
            ),
        };
    }
    let consistent = format!(
        "the samples are consistent with it: the fastest sample-to-sample motion is {:.0}% of its bound",
        100.0 * motion.worst_ratio
    );
    ContinuousClaim {
        claimed: true,
        statement: if strict > 0.0 {
            format!("ρ(φ_s) > 0, so φ holds in continuous time if {assumption}; {consistent}")
        } else {
            format!("ρ(φ_s) ≤ 0: no continuous-time certificate (the assumption would be: {assumption}; {consistent})")
        },
        assumption,
    }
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
        if let Some(w) = self.guarantee.warning() {
            writeln!(f, "{w}")?;
        }
        writeln!(f, "robustness ρ(φ)        = {:+.6} m  ({verdict})", self.robustness)?;
        match (self.guarantee, self.certified) {
            (Guarantee::Continuous, _) => writeln!(f, "strict ρ(φ_s)          = {:+.6} m", self.strict_robustness)?,
            (Guarantee::Samples, true) => writeln!(
                f,
                "strict ρ(φ_s)          = {:+.6} m  (= ρ(φ): guarantee = samples, satisfied at the samples only)",
                self.strict_robustness
            )?,
            (Guarantee::Samples, false) => writeln!(
                f,
                "strict ρ(φ_s)          = {:+.6} m  (= ρ(φ): guarantee = samples)",
                self.strict_robustness
            )?,
        }
        writeln!(f, "continuous time: {}", self.continuous_time.statement)?;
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
        let loc = match (&c.span.path, c.span.line, c.span.column) {
            (Some(path), Some(l), Some(col)) => format!(" ({path}:{l}:{col})"),
            (None, Some(l), Some(col)) => format!(" (line {l}, column {col})"),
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
        if self.strict_robustness <= 0.0 && self.satisfied {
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
