//! Building the result of planning, a [`Plan`] (the types and the file format are in
//! [`crate::plan`]).

use super::sqp::Evaluator;
use super::{Mode, PlanError, Status};
pub(crate) use crate::plan::Plan;
use crate::plan::{DronePlan, PiecePlan, PlanObjective, PolynomialConvention, Robustness, SCHEMA, STLC_VERSION, Units};
use crate::spec::Specification;
use crate::trajectory::{ConeConstraints, LinearConstraints, RowKind, cost};

/// Builds the plan for `x`, after the feasibility check that every returned plan passes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build<S: Specification>(
    ev: &mut Evaluator<S>,
    cons: &LinearConstraints,
    cones: &ConeConstraints,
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
    let over = cones.check(x, feasibility_tolerance);
    if let Some(&(i, amount)) = over.first() {
        return Err(PlanError::InfeasiblePlan {
            count: over.len(),
            first: format!("{} violated by {amount:.3e}", cones.cones()[i]),
        });
    }
    let info = ev.spec.info().clone();
    let k = info.smoothing.k;
    let threshold = info.smoothing.certificate_threshold(k);
    let smooth = ev.smooth(x, k)?;
    let (sampled, strict) = ev.exact(x)?;
    let certified = strict > 0.0;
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
    for c in cones.cones() {
        slack[c.drone] = slack[c.drone].min(c.bound - c.norm(x));
    }
    let mut drones = Vec::with_capacity(layout.drones());
    for (d, traj) in trajectories.iter().enumerate() {
        let w = ev.map.waypoints(x, &ev.init, d)?;
        drones.push(DronePlan {
            name: info.drones[d].name.clone(),
            vmax: info.drones[d].vmax,
            amax: info.drones[d].amax,
            speed: info.drones[d].speed,
            accel: info.drones[d].accel,
            altitude: info.drones[d].altitude,
            start: w[0].pos,
            start_velocity: w[0].vel,
            waypoints: w.iter().map(|s| s.pos).collect(),
            velocities: w.iter().map(|s| s.vel).collect(),
            pieces: traj.pieces().iter().map(PiecePlan::from_piece).collect(),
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
        Some(format!("exact strict robustness ρ(φ_s) = {strict:.4} ≤ 0 ({status})"))
    };
    Ok(Plan {
        schema: SCHEMA,
        stlc_version: STLC_VERSION.to_string(),
        mission: info.name.clone(),
        mission_hash: None,
        mission_file: None,
        params: serde_json::Value::Null,
        mode,
        motion: info.motion,
        waypoint_period: info.grid.waypoint_period(),
        sample_period: info.grid.sample_period(),
        horizon: info.horizon(),
        units: Units::default(),
        polynomial: PolynomialConvention::default(),
        world: info.world,
        drones,
        guarantee: info.guarantee,
        robustness: Robustness {
            smooth,
            sampled,
            strict,
            satisfied: sampled > 0.0,
            certified,
            threshold,
            k,
            continuous_lower_bound: None,
        },
        objective: info.objective.map(|o| PlanObjective {
            cost: o.cost,
            weight: o.weight,
            value: trajectories.iter().map(|t| cost::of_pieces(o.cost, t.pieces())).sum(),
        }),
        solve_time_s: 0.0,
        iterations,
        status,
        start_index,
        starts,
        retries: 0,
        reason,
        verified: None,
        verification: None,
        unreachable: None,
        decision: x.to_vec(),
    })
}
