//! Whether a trace's sample-to-sample motion is consistent with the fleet's bounds.
//!
//! Strictification turns ρ(φ_s) > 0 on samples into φ in continuous time under one assumption:
//! between samples every predicate changes no faster than its rate bound, which holds when each
//! axis velocity stays within vmax (and, for velocity predicates, each axis acceleration within
//! amax). A plan's splines satisfy it by construction; a recorded trace is only samples, so the
//! best a checker can do is refuse the claim when the samples themselves contradict it: a
//! per-axis displacement larger than vmax·dt' between two samples (or, with velocity columns, a
//! velocity above vmax or a velocity change above amax·dt').

use serde::Serialize;
use stlc_runtime::mission::MissionInfo;
use stlc_runtime::trace::Trace;

/// The quantity that broke a bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum Quantity {
    /// Mean per-axis speed between two samples, |Δp|/dt'.
    SampleSpeed,
    /// A velocity column's value.
    Velocity,
    /// Mean per-axis acceleration between two samples, |Δv|/dt'.
    SampleAcceleration,
}

impl Quantity {
    fn describe(self) -> &'static str {
        match self {
            Quantity::SampleSpeed => "moves at",
            Quantity::Velocity => "has velocity",
            Quantity::SampleAcceleration => "changes velocity at",
        }
    }
}

/// The largest excess over a bound.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(crate) struct Excess {
    pub(crate) drone: String,
    pub(crate) axis: char,
    pub(crate) quantity: Quantity,
    /// Between these sample times (equal for a velocity value).
    pub(crate) from: f64,
    pub(crate) to: f64,
    /// Speed (m/s) or acceleration (m/s²).
    pub(crate) value: f64,
    pub(crate) bound: f64,
}

/// The motion check of one trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MotionCheck {
    /// The sample-to-sample speeds (and, with velocity columns, the velocities and their
    /// differences) stay within the fleet's bounds.
    pub within_bounds: bool,
    /// max over drones, axes and sample pairs of value / bound (≤ 1 within bounds).
    pub(crate) worst_ratio: f64,
    /// Where the ratio is largest.
    pub(crate) worst: Option<Excess>,
}

impl MotionCheck {
    pub(crate) fn of(trace: &Trace, info: &MissionInfo) -> MotionCheck {
        let l = trace.layout;
        let h = trace.sample_period;
        let mut worst: Option<(f64, Excess)> = None;
        let mut consider = |ratio: f64, e: Excess| {
            if worst.as_ref().is_none_or(|(r, _)| ratio > *r) {
                worst = Some((ratio, e));
            }
        };
        for (d, drone) in info.drones.iter().enumerate().take(l.drones) {
            for a in 0..3 {
                let axis = ['x', 'y', 'z'][a];
                let excess = |quantity, from: usize, to: usize, value: f64, bound: f64| Excess {
                    drone: drone.name.clone(),
                    axis,
                    quantity,
                    from: from as f64 * h,
                    to: to as f64 * h,
                    value,
                    bound,
                };
                for i in 1..l.samples {
                    let dp = trace.pos[l.index(d, i, a)] - trace.pos[l.index(d, i - 1, a)];
                    let speed = dp.abs() / h;
                    consider(
                        speed / drone.vmax[a],
                        excess(Quantity::SampleSpeed, i - 1, i, speed, drone.vmax[a]),
                    );
                    if trace.has_velocity() && info.uses_velocity {
                        let dv = trace.vel[l.index(d, i, a)] - trace.vel[l.index(d, i - 1, a)];
                        let acc = dv.abs() / h;
                        consider(
                            acc / drone.amax[a],
                            excess(Quantity::SampleAcceleration, i - 1, i, acc, drone.amax[a]),
                        );
                    }
                }
                if trace.has_velocity() {
                    for i in 0..l.samples {
                        let v = trace.vel[l.index(d, i, a)].abs();
                        consider(v / drone.vmax[a], excess(Quantity::Velocity, i, i, v, drone.vmax[a]));
                    }
                }
            }
        }
        // A tiny relative slack absorbs the rounding of samples written in decimal.
        let ratio = worst.as_ref().map_or(0.0, |(r, _)| *r);
        MotionCheck {
            within_bounds: ratio <= 1.0 + 1e-9,
            worst_ratio: ratio,
            worst: worst.map(|(_, e)| e),
        }
    }

    /// One sentence on the worst excess, e.g. `drones[0] moves 3.5 m/s along x between
    /// t = 1 s and t = 1.05 s (bound 1 m/s)`.
    pub(crate) fn describe(&self) -> Option<String> {
        let e = self.worst.as_ref()?;
        let unit = match e.quantity {
            Quantity::SampleAcceleration => "m/s²",
            _ => "m/s",
        };
        let when = if e.from == e.to {
            format!("at t = {} s", crate::ir::fmt_secs(e.from))
        } else {
            format!(
                "between t = {} s and t = {} s",
                crate::ir::fmt_secs(e.from),
                crate::ir::fmt_secs(e.to)
            )
        };
        Some(format!(
            "{} {} {:.3} {unit} along {} {when} (bound {} {unit})",
            e.drone,
            e.quantity.describe(),
            e.value,
            e.axis,
            crate::ir::fmt_secs(e.bound)
        ))
    }
}
