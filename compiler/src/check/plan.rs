//! Plan settings: the `plan { ... }` block.
//!
//! Owns the defaults (1 s waypoint period, 50 ms sample period, free velocity, sound
//! smoothing, the continuous-time guarantee) and the choices each setting accepts, and the
//! warning that `guarantee = samples` gives up the continuous-time guarantee. The sampling
//! rules the settings must meet before any formula is lowered (the sample period divides the
//! waypoint period, an explicit horizon is a whole number of waypoint periods, the
//! sample-count limits) are the runtime's [`SampleGrid::new`], reported through
//! [`super::grid`] as one code.

use super::context::{Checker, Env};
use super::formula::{Guarantee, Motion, PlanSettings, Smoothing, SmoothingKind};
use super::grid::{GridSpans, grid_diagnostic};
use super::units::Dimension;
use super::value::Val;
use crate::diag::{Code, Diagnostic, closest_name};
use crate::ir::fmt_secs;
use crate::limits::{LIMITS, count, raise};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind, ItemKind};
use std::collections::HashMap;
use stlc_runtime::mission::SampleGrid;

const PLAN_SETTINGS: &[&str] = &[
    "horizon",
    "waypoint_period",
    "sample_period",
    "motion",
    "smoothing",
    "terminal_velocity",
    "guarantee",
];

impl Checker<'_> {
    /// The plan settings with their defaults, or `None` when one of them is rejected.
    pub(super) fn plan_settings(
        &mut self,
        main: usize,
        plan: Option<&ast::Item>,
        fallback_span: Span,
    ) -> Option<PlanSettings> {
        let env = Env::top(main);
        let mut s = PlanSettings {
            horizon: f64::NAN,
            horizon_span: plan.map_or(fallback_span, |p| p.span),
            waypoint_period: 1.0,
            sample_period: 0.05,
            motion: Motion::FreeVelocity,
            smoothing: Smoothing {
                kind: SmoothingKind::Sound,
                k: None,
            },
            terminal_velocity_zero: false,
            guarantee: Guarantee::Continuous,
            span: plan.map_or(fallback_span, |p| p.span),
        };
        let mut ok = true;
        let mut tf_span = s.span;
        let mut dt_span = s.span;
        if let Some(ItemKind::Plan(props)) = plan.map(|p| &p.kind) {
            let mut seen: HashMap<&str, Span> = HashMap::new();
            for p in props {
                if let Some(first) = seen.insert(&p.name.name, p.span) {
                    self.diags.push(
                        Diagnostic::error(Code::DuplicateProperty, format!("`{}` is set twice", p.name.name))
                            .primary(p.span, "set again here")
                            .secondary(first, "first set here"),
                    );
                    ok = false;
                    continue;
                }
                let v = self.eval_setting(&env, &p.value);
                match p.name.name.as_str() {
                    "horizon" => match self.positive_time(v, p.value.span, "horizon") {
                        Some(t) => {
                            s.horizon = t;
                            s.horizon_span = p.value.span;
                        }
                        None => ok = false,
                    },
                    "waypoint_period" => match self.positive_time(v, p.value.span, "waypoint_period") {
                        Some(t) => {
                            s.waypoint_period = t;
                            tf_span = p.value.span;
                        }
                        None => ok = false,
                    },
                    "sample_period" => match self.positive_time(v, p.value.span, "sample_period") {
                        Some(t) => {
                            s.sample_period = t;
                            dt_span = p.value.span;
                        }
                        None => ok = false,
                    },
                    "motion" => match v {
                        Val::Symbol(m) if m == "free_velocity" => s.motion = Motion::FreeVelocity,
                        Val::Symbol(m) if m == "stop_and_go" => s.motion = Motion::StopAndGo,
                        Val::Error => ok = false,
                        other => {
                            ok = false;
                            self.bad_choice(&other, p.value.span, "motion", &["free_velocity", "stop_and_go"]);
                        }
                    },
                    "smoothing" => match v {
                        Val::Smoothing(sm) => s.smoothing = sm,
                        Val::Symbol(m) if m == "sound" => {
                            s.smoothing = Smoothing {
                                kind: SmoothingKind::Sound,
                                k: None,
                            }
                        }
                        Val::Symbol(m) if m == "lse" => {
                            s.smoothing = Smoothing {
                                kind: SmoothingKind::LogSumExp,
                                k: None,
                            }
                        }
                        Val::Error => ok = false,
                        other => {
                            ok = false;
                            self.bad_choice(
                                &other,
                                p.value.span,
                                "smoothing",
                                &["sound", "sound(k: 200)", "lse(k: 50)"],
                            );
                        }
                    },
                    "terminal_velocity" => match v {
                        Val::Symbol(m) if m == "zero" => s.terminal_velocity_zero = true,
                        Val::Symbol(m) if m == "free" => s.terminal_velocity_zero = false,
                        Val::Error => ok = false,
                        other => {
                            ok = false;
                            self.bad_choice(&other, p.value.span, "terminal_velocity", &["zero", "free"]);
                        }
                    },
                    "guarantee" => match v {
                        Val::Symbol(m) if m == "continuous" => s.guarantee = Guarantee::Continuous,
                        Val::Symbol(m) if m == "samples" => {
                            s.guarantee = Guarantee::Samples;
                            self.diags.push(
                                Diagnostic::warning(
                                    Code::SampledGuarantee,
                                    "no continuous-time guarantee: this mission is planned and certified at the samples only",
                                )
                                .primary(p.span, "strictification is off (φ_s = φ)")
                                .note("a plan can satisfy φ at every sample t_i = i·dt' and still violate it between samples")
                                .help("remove `guarantee = samples` for plans that hold in continuous time"),
                            );
                        }
                        Val::Error => ok = false,
                        other => {
                            ok = false;
                            self.bad_choice(&other, p.value.span, "guarantee", &["continuous", "samples"]);
                        }
                    },
                    other => {
                        ok = false;
                        let mut d =
                            Diagnostic::error(Code::UnknownProperty, format!("plans have no setting `{other}`"))
                                .primary(p.name.span, "unknown setting");
                        if let Some(c) = closest_name(other, PLAN_SETTINGS.iter().copied()) {
                            d = d.help(format!("did you mean `{c}`?"));
                        }
                        self.diags
                            .push(d.note(format!("plan settings are: {}", PLAN_SETTINGS.join(", "))));
                    }
                }
            }
        }
        if !ok {
            return None;
        }
        // The configurable limits come before the grid's own rules (whose sample-count caps
        // are only the ceilings the arithmetic needs), so a long plan names `--limit`.
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !s.horizon.is_nan() && positive(s.waypoint_period) && positive(s.sample_period) {
            let labels = vec![(s.horizon_span, "the plan's horizon".to_string())];
            if !self.plan_within_limits(&s, (s.horizon / s.waypoint_period).round(), labels, None) {
                return None;
            }
        }
        // Without a `horizon` the plan will be whole segments; check the periods on one.
        let horizon = if s.horizon.is_nan() {
            s.waypoint_period
        } else {
            s.horizon
        };
        if let Err(e) = SampleGrid::new(s.waypoint_period, s.sample_period, horizon) {
            let at = GridSpans {
                sample_period: dt_span,
                waypoint_period: tf_span,
                horizon: s.horizon_span,
            };
            self.diags.push(grid_diagnostic(&e, at));
            return None;
        }
        Some(s)
    }

    /// Whether a plan of `segments` segments fits the segment and sample limits; if not,
    /// reports `plan-too-long` with `labels` (the first is primary) and the `note`.
    pub(super) fn plan_within_limits(
        &mut self,
        s: &PlanSettings,
        segments: f64,
        labels: Vec<(Span, String)>,
        note: Option<String>,
    ) -> bool {
        let per_segment = (s.waypoint_period / s.sample_period).round();
        let samples = segments * per_segment + 1.0;
        let (max_segments, max_samples) = (self.limits.segments as f64, self.limits.samples as f64);
        let (message, limit, needed) = if segments > max_segments {
            (
                format!(
                    "the plan has {} segments of {} s, more than the limit of {max_segments}",
                    count(segments),
                    s.waypoint_period
                ),
                &LIMITS[1],
                segments,
            )
        } else if samples > max_samples {
            (
                format!(
                    "the plan has {} samples per drone, more than the limit of {max_samples}",
                    count(samples)
                ),
                &LIMITS[0],
                samples,
            )
        } else {
            return true;
        };
        let mut d = Diagnostic::error(Code::PlanTooLong, message);
        for (i, (span, label)) in labels.into_iter().enumerate() {
            d = if i == 0 {
                d.primary(span, label)
            } else {
                d.secondary(span, label)
            };
        }
        if let Some(n) = note {
            d = d.note(n);
        }
        let help = if needed <= limit.ceiling as f64 {
            format!(
                "shorten the plan, lengthen the sample period, or {}",
                raise(limit.name, needed)
            )
        } else {
            format!(
                "shorten the plan or lengthen the sample period: {}",
                raise(limit.name, needed)
            )
        };
        self.diags.push(d.help(help));
        false
    }

    fn bad_choice(&mut self, v: &Val, span: Span, what: &str, choices: &[&str]) {
        let mut d = Diagnostic::error(Code::InvalidSetting, format!("`{what}` cannot be {}", v.type_name()))
            .primary(span, "not one of the choices");
        if let Val::Symbol(s) = v
            && let Some(c) = closest_name(s, choices.iter().copied())
        {
            d = d.help(format!("did you mean `{c}`?"));
        }
        self.diags
            .push(d.note(format!("`{what}` is one of: {}", choices.join(", "))));
    }

    fn positive_time(&mut self, v: Val, span: Span, what: &str) -> Option<f64> {
        match v {
            Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::TIME) => {
                if v > 0.0 && v.is_finite() {
                    Some(v)
                } else {
                    self.diags.push(
                        Diagnostic::error(Code::InvalidSetting, format!("`{what}` must be positive, found {v}"))
                            .primary(span, "not a positive duration"),
                    );
                    None
                }
            }
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        Code::UnitMismatch,
                        format!("`{what}` must be a time, found {}", other.type_name()),
                    )
                    .primary(span, "expected a time")
                    .help("write e.g. `1 s` or `50 ms`"),
                );
                None
            }
        }
    }

    /// Plan settings may name choices with bare words (`motion = stop_and_go`).
    fn eval_setting(&mut self, env: &Env, e: &ast::Expr) -> Val {
        if let ExprKind::Name(id) = &e.kind
            && self.lookup(env, &id.name).is_none()
        {
            return Val::Symbol(id.name.clone());
        }
        self.eval(env, e)
    }
}

/// Seconds for messages, in the float form when they are too large for [`fmt_secs`].
pub(super) fn seconds(x: f64) -> String {
    if x.abs() < 1e9 { fmt_secs(x) } else { format!("{x:e}") }
}
