//! The result of planning: what the CLI writes as PLAN.json.

use serde::Serialize;

use super::sqp::Evaluator;
use super::{Mode, PlanError, Status};
use crate::mission::Motion;
use crate::spec::Specification;
use crate::trajectory::{LinearConstraints, RowKind};

/// One quintic piece: per axis the coefficients c₀…c₅ of local time, ascending powers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PiecePlan {
    pub duration: f64,
    pub x: [f64; 6],
    pub y: [f64; 6],
    pub z: [f64; 6],
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DronePlan {
    pub name: String,
    pub start: [f64; 3],
    pub start_velocity: [f64; 3],
    /// p₀ … p_N, the start included.
    pub waypoints: Vec<[f64; 3]>,
    /// v₀ … v_N (zero for stop-and-go).
    pub velocities: Vec<[f64; 3]>,
    pub pieces: Vec<PiecePlan>,
    /// The smallest slack over this drone's inequality rows (module docs, "Per-drone margin").
    pub min_slack: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Robustness {
    /// ρ̃(φ_s) at the mission's final k.
    pub smooth: f64,
    /// Exact ρ(φ) on the dt' samples.
    pub sampled: f64,
    /// Exact ρ(φ_s).
    pub strict: f64,
    /// `sampled > 0`: φ holds at the samples.
    pub satisfied: bool,
    /// `smooth > threshold` (and, as a cross-check of the evaluator's bounds, `strict > 0`):
    /// φ holds in continuous time.
    pub certified: bool,
    /// The certificate threshold at the final k (0 in sound mode).
    pub threshold: f64,
    /// The final sharpness.
    pub k: f64,
}

/// A feasible plan, whatever its robustness: `status` and `robustness` say how good it is.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    pub mission: String,
    /// Left for the caller (the CLI's command-line parameters); `null` from the planner.
    pub params: serde_json::Value,
    pub mode: Mode,
    pub motion: Motion,
    pub waypoint_period: f64,
    pub sample_period: f64,
    pub drones: Vec<DronePlan>,
    pub robustness: Robustness,
    /// Wall-clock time of the whole call (phase 1, all starts, evaluation).
    pub solve_time_s: f64,
    /// SQP iterations of the kept start.
    pub iterations: usize,
    pub status: Status,
    /// Which start was kept, of how many.
    pub start_index: usize,
    pub starts: usize,
    /// Why the plan is not certified, when it is not.
    pub reason: Option<String>,
    /// The decision vector (layout in [`crate::trajectory`]), for warm starts.
    #[serde(skip)]
    pub decision: Vec<f64>,
}

impl Plan {
    /// Whether the plan carries the continuous-time certificate.
    pub fn certified(&self) -> bool {
        self.robustness.certified
    }
}

/// Builds the plan for `x`, after the feasibility check that every returned plan passes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build<S: Specification>(
    ev: &mut Evaluator<S>,
    cons: &LinearConstraints,
    x: &[f64],
    mode: Mode,
    status: Status,
    iterations: usize,
    start_index: usize,
    starts: usize,
    feasibility_tolerance: f64,
) -> Result<Plan, PlanError> {
    let violations = cons.check(x, feasibility_tolerance)?;
    if let Some(first) = violations.first() {
        return Err(PlanError::InfeasiblePlan {
            count: violations.len(),
            first: first.to_string(),
        });
    }
    let info = ev.spec.info().clone();
    let k = info.smoothing.k;
    let threshold = info.smoothing.certificate_threshold(k);
    let smooth = ev.smooth(x, k)?;
    let (sampled, strict) = ev.exact(x)?;
    let certified = smooth > threshold && strict > 0.0;
    let trajectories = ev.map.trajectories(x, &ev.init)?;
    let layout = *ev.map.layout();
    let mut slack = vec![f64::INFINITY; layout.drones()];
    for row in cons.rows() {
        if row.is_equality() || row.info.kind == RowKind::Pinned {
            continue;
        }
        let v = row.dot(x);
        let s = (row.upper - v).min(v - row.lower);
        slack[row.info.drone] = slack[row.info.drone].min(s);
    }
    let mut drones = Vec::with_capacity(layout.drones());
    for (d, traj) in trajectories.iter().enumerate() {
        let w = ev.map.waypoints(x, &ev.init, d)?;
        drones.push(DronePlan {
            name: info.drones[d].name.clone(),
            start: w[0].pos,
            start_velocity: w[0].vel,
            waypoints: w.iter().map(|s| s.pos).collect(),
            velocities: w.iter().map(|s| s.vel).collect(),
            pieces: traj
                .pieces()
                .iter()
                .map(|p| PiecePlan {
                    duration: p.duration,
                    x: p.coeffs[0],
                    y: p.coeffs[1],
                    z: p.coeffs[2],
                })
                .collect(),
            min_slack: slack[d],
        });
    }
    let reason = if certified {
        None
    } else if smooth > threshold {
        Some(format!(
            "smooth robustness {smooth:.4} clears the threshold but exact ρ(φ_s) = {strict:.4} ≤ 0: the evaluator's error bound is wrong"
        ))
    } else {
        Some(format!(
            "smooth robustness {smooth:.4} ≤ certificate threshold {threshold:.4} at k = {k} ({status})"
        ))
    };
    Ok(Plan {
        mission: info.name.clone(),
        params: serde_json::Value::Null,
        mode,
        motion: info.motion,
        waypoint_period: info.grid.waypoint_period(),
        sample_period: info.grid.sample_period(),
        drones,
        robustness: Robustness {
            smooth,
            sampled,
            strict,
            satisfied: sampled > 0.0,
            certified,
            threshold,
            k,
        },
        solve_time_s: 0.0,
        iterations,
        status,
        start_index,
        starts,
        reason,
        decision: x.to_vec(),
    })
}
