//! The command line's side of verification: checking a freshly planned fleet (`stlc plan`,
//! unless `--no-verify`) and recording the result in PLAN.json.

use stlc::check::formula::Mission;
use stlc::passes::Compiled;
use stlc::source::SourceMap;
use stlc::verify::{self, Options, PlanVerification};
use stlc_runtime::trajectory::{Piece, Trajectory};

/// Rows of the margins table `stlc plan` prints.
pub const PLAN_MARGIN_ROWS: usize = 5;

/// The drones' pieces as trajectories.
pub fn trajectories(plan: &stlc_runtime::optimize::Plan) -> Result<Vec<Trajectory>, String> {
    plan.drones
        .iter()
        .map(|d| {
            let pieces = d
                .pieces
                .iter()
                .map(|p| Piece {
                    duration: p.duration,
                    coeffs: [p.x, p.y, p.z],
                })
                .collect();
            Trajectory::new(pieces).map_err(|e| format!("{}: {e}", d.name))
        })
        .collect()
}

/// Verifies a plan the planner just made.
pub fn check_plan(
    compiled: &Compiled,
    mission: &Mission,
    plan: &stlc_runtime::optimize::Plan,
    sources: &SourceMap,
) -> Result<PlanVerification, String> {
    let trajs = trajectories(plan)?;
    verify::verify_plan(compiled, mission, &trajs, Some(sources), &Options::default()).map_err(|e| e.to_string())
}

/// PLAN.json with the verification recorded: `verified` (`null` when skipped) and
/// `robustness.continuous_lower_bound` (`null` when skipped or unbounded), plus the verdict and
/// the first violation under `verification`.
pub fn record(mut plan: serde_json::Value, v: Option<&PlanVerification>) -> serde_json::Value {
    use serde_json::{Value, json};
    let Some(obj) = plan.as_object_mut() else { return plan };
    obj.insert("verified".into(), v.map_or(Value::Null, |v| Value::Bool(v.verified)));
    if let Some(Value::Object(r)) = obj.get_mut("robustness") {
        r.insert(
            "continuous_lower_bound".into(),
            v.and_then(|v| v.continuous_lower_bound.is_finite().then_some(v.continuous_lower_bound))
                .map_or(Value::Null, |b| json!(b)),
        );
    }
    if let Some(v) = v {
        obj.insert(
            "verification".into(),
            json!({
                "verdict": v.verdict,
                "grid_cell": v.grid_cell,
                "first_violation": v.first_violation,
            }),
        );
    }
    plan
}
