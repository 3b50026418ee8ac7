//! Verifying a whole plan against its mission: the verdict, the certified bound, the first
//! violation, and the margins per conjunct and drone (what `stlc verify` prints and `stlc
//! plan` stores).
//!
//! Each top-level conjunct is verified on its own ([`crate::margins`]); φ's verdict and bound
//! follow because φ is their conjunction: satisfied iff every conjunct is, and ρ^c(φ) is the
//! minimum of the conjuncts' robustness, so the minimum of their certified bounds bounds it.

use super::{Fleet, Options, Verdict, VerifyError};
use crate::check::formula::Mission;
use crate::ir::fmt_secs;
use crate::margins::{self, Margins, MarginsError};
use crate::passes::Compiled;
use crate::source::SourceMap;
use serde::Serialize;
use std::fmt;
use stlc_runtime::trajectory::Trajectory;

/// Where the plan first breaks the mission.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FirstViolation {
    /// The first violating instant, seconds.
    pub time: f64,
    /// The subformula that fails there.
    pub subformula: String,
    /// The drones the failing subformula reads, by name.
    pub drones: Vec<String>,
    /// 1-based conjunct of the margins table.
    pub conjunct: usize,
}

/// The verification of one plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanVerification {
    /// Satisfied, violated or undecided at t = 0.
    pub verdict: Verdict,
    /// `verdict == satisfied`: φ holds in continuous time on the plan's pieces.
    pub verified: bool,
    /// A certified lower bound on ρ^c(φ, 0); `null` in JSON when no bound could be certified.
    pub continuous_lower_bound: f64,
    /// The grid cell of the bound, seconds.
    pub grid_cell: f64,
    /// Where the plan first breaks the mission, when it does.
    pub first_violation: Option<FirstViolation>,
    /// The per-conjunct margins on the plan.
    pub margins: Margins,
}

/// Samples of every drone at t = i·h, i = 0 … n − 1 (positions; velocities when `velocity`).
fn sample(trajs: &[Trajectory], h: f64, n: usize, velocity: bool) -> Result<(Vec<f64>, Vec<f64>), VerifyError> {
    let mut pos = Vec::with_capacity(trajs.len() * n * 3);
    let mut vel = Vec::new();
    for (d, t) in trajs.iter().enumerate() {
        for i in 0..n {
            let s = t.eval(i as f64 * h).map_err(|e| VerifyError::UnalignedPieces {
                drone: d,
                detail: e.to_string(),
            })?;
            pos.extend_from_slice(&s.pos);
            if velocity {
                vel.extend_from_slice(&s.vel);
            }
        }
    }
    Ok((pos, vel))
}

/// Verifies the fleet `trajectories` (one per drone of `mission`, in order) against φ.
pub fn verify_plan(
    compiled: &Compiled,
    mission: &Mission,
    trajectories: &[Trajectory],
    sources: Option<&SourceMap>,
    opts: &Options,
) -> Result<PlanVerification, MarginsError> {
    let drones = compiled.info.drones.len();
    if trajectories.len() != drones {
        return Err(VerifyError::DroneCount {
            plan: trajectories.len(),
            mission: drones,
        }
        .into());
    }
    let fleet = Fleet::new(trajectories)?;
    let plan_end = fleet.duration();
    let needed = super::horizon(&compiled.phi);
    if needed > plan_end * (1.0 + 1e-9) {
        return Err(VerifyError::ReadsPastPlan {
            node: compiled.phi.render(compiled.phi.root(), 80),
            plan: plan_end,
        }
        .into());
    }
    let names: Vec<String> = compiled.info.drones.iter().map(|d| d.name.clone()).collect();
    let n = compiled.info.samples();
    let sampled = sample(
        trajectories,
        compiled.info.grid.sample_period(),
        n,
        compiled.info.uses_velocity,
    );
    let s = sampled
        .as_ref()
        .map(|(pos, vel)| stlc_runtime::spec::Samples { pos, vel })
        .map_err(Clone::clone);
    // Each conjunct is lowered and verified in one go, on threads started once.
    let threads = margins::plan_threads(compiled, fleet.segments(), opts.threads);
    let margins::PlanMargins {
        conjuncts,
        margins,
        checks,
    } = margins::plan_margins(mission, compiled, sources, &names, &fleet, s, n, opts, threads)?;
    let verdict = if checks.iter().all(|c| c.verdict == Verdict::Satisfied) {
        Verdict::Satisfied
    } else if checks.iter().any(|c| c.verdict == Verdict::Violated) {
        Verdict::Violated
    } else {
        Verdict::Undecided
    };
    let first_violation = checks
        .iter()
        .enumerate()
        .filter_map(|(i, c)| c.violation.as_ref().map(|v| (i, v)))
        .min_by(|a, b| a.1.time.total_cmp(&b.1.time))
        .map(|(i, v)| FirstViolation {
            time: v.time,
            subformula: conjuncts[i].phi.render(v.node, 120),
            drones: v.drones.iter().map(|&d| names[d].clone()).collect(),
            conjunct: i + 1,
        });
    Ok(PlanVerification {
        verdict,
        verified: verdict == Verdict::Satisfied,
        continuous_lower_bound: checks.iter().map(|c| c.lower_bound).fold(f64::INFINITY, f64::min),
        grid_cell: checks.first().map_or(0.0, |c| c.grid.delta()),
        first_violation,
        margins,
    })
}

impl fmt::Display for PlanVerification {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.verdict {
            Verdict::Satisfied => "SATISFIED: the plan's pieces satisfy φ in continuous time",
            Verdict::Violated => "VIOLATED: the plan's pieces break φ",
            Verdict::Undecided => "UNDECIDED: robustness is zero up to rounding",
        };
        writeln!(f, "verification (dense time, on the pieces): {what}")?;
        let b = self.continuous_lower_bound;
        if b.is_finite() {
            writeln!(
                f,
                "  certified lower bound on continuous-time robustness: ρ^c(φ) ≥ {b:+.4} m (cells of {} ms)",
                fmt_secs(self.grid_cell * 1e3)
            )?;
        } else {
            writeln!(
                f,
                "  no lower bound could be certified (a window is shorter than a grid cell)"
            )?;
        }
        if let Some(v) = &self.first_violation {
            writeln!(
                f,
                "  first violation at t = {:.9} s: {} ({}), conjunct #{}",
                v.time,
                v.subformula,
                v.drones.join(", "),
                v.conjunct
            )?;
        }
        Ok(())
    }
}
