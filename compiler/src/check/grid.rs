//! The sample grid's one diagnostic: every rule of
//! [`SampleGrid::new`](stlc_runtime::mission::SampleGrid::new) (the runtime's, so that
//! the checker, the compiler and the planner's layout cannot disagree) reports as
//! `invalid-sample-grid`, with the message and labels of the rule that failed.

use crate::diag::{Code, Diagnostic};
use crate::source::Span;
#[cfg(test)]
use stlc_runtime::mission::SampleGrid;
use stlc_runtime::mission::{GridError, MAX_SAMPLES_PER_SEGMENT};

/// Where the plan settings were written, to label the diagnostic.
#[derive(Clone, Copy, Debug)]
pub(crate) struct GridSpans {
    pub(crate) sample_period: Span,
    pub(crate) waypoint_period: Span,
    pub(crate) horizon: Span,
}

/// The diagnostic for a plan whose grid [`SampleGrid::new`] rejects.
pub(crate) fn grid_diagnostic(e: &GridError, at: GridSpans) -> Diagnostic {
    let code = Code::InvalidSampleGrid;
    match e {
        GridError::NonPositive { name, value } => {
            let span = match *name {
                "sample period" => at.sample_period,
                "waypoint period" => at.waypoint_period,
                _ => at.horizon,
            };
            Diagnostic::error(code, format!("the {name} must be positive and finite, got {value} s"))
                .primary(span, "not a positive time")
        }
        GridError::SamplePeriodDoesNotDivide {
            waypoint_period,
            sample_period,
            ..
        } => Diagnostic::error(
            code,
            format!("sample_period ({sample_period} s) does not divide waypoint_period ({waypoint_period} s)"),
        )
        .primary(at.sample_period, "must divide the waypoint period")
        .secondary(at.waypoint_period, "waypoint period")
        .help("choose e.g. 50 ms for a 1 s waypoint period"),
        GridError::TooManySamplesPerSegment { per_segment } => {
            Diagnostic::error(code, format!("{per_segment} samples per waypoint period is too many"))
                .primary(at.sample_period, "too small")
                .help(format!("use at most {MAX_SAMPLES_PER_SEGMENT} samples per segment"))
        }
        GridError::HorizonNotMultiple {
            horizon,
            waypoint_period,
            ratio,
        } => Diagnostic::error(
            code,
            format!("the horizon ({horizon} s) is not a whole number of waypoint periods ({waypoint_period} s)"),
        )
        .primary(at.horizon, "not a multiple of the waypoint period")
        .secondary(at.waypoint_period, "waypoint period")
        .help(format!(
            "use {} s or {} s",
            ratio.floor().max(1.0) * waypoint_period,
            ratio.ceil() * waypoint_period
        )),
        GridError::NoSegments {
            horizon,
            waypoint_period,
        } => Diagnostic::error(
            code,
            format!("the horizon ({horizon} s) is shorter than one waypoint period ({waypoint_period} s)"),
        )
        .primary(at.horizon, "no whole segment")
        .secondary(at.waypoint_period, "waypoint period")
        .help(format!("use at least {waypoint_period} s")),
        GridError::TooManySamples { horizon, .. } => {
            Diagnostic::error(code, format!("a horizon of {horizon} s gives too many samples"))
                .primary(at.horizon, "too long")
                .help("shorten the horizon or lengthen the sample period")
        }
        // A rule added to the runtime later: its own message, the same code.
        other => Diagnostic::error(code, other.to_string()).primary(at.horizon, "in this plan"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(tf: f64, dt: f64, t: f64) -> Result<SampleGrid, Diagnostic> {
        let at = GridSpans {
            sample_period: Span::new(0, 1, 2),
            waypoint_period: Span::new(0, 3, 4),
            horizon: Span::new(0, 5, 6),
        };
        SampleGrid::new(tf, dt, t).map_err(|e| grid_diagnostic(&e, at))
    }

    #[test]
    fn every_grid_rule_reports_one_code() {
        assert!(build(1.0, 0.05, 6.0).is_ok());
        for (tf, dt, t, primary) in [
            (1.0, 0.03, 6.0, 1),
            (1.0, 1e-5, 6.0, 1),
            (1.0, 0.05, 5.5, 5),
            (1.0, 0.05, 1e-12, 5),
            (1.0, 0.05, 2e9, 5),
            (0.0, 0.05, 6.0, 3),
        ] {
            let d = build(tf, dt, t).unwrap_err();
            assert_eq!(d.code, Code::InvalidSampleGrid, "{tf} {dt} {t}");
            assert_eq!(
                d.primary_span().map(|s| s.start),
                Some(primary),
                "{tf} {dt} {t}: {}",
                d.message
            );
        }
    }
}
