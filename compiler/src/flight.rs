//! `stlc export` and `stlc fly`: a plan file back to its mission, and the flown trajectories
//! of the simulator evaluated against it.

use std::path::{Path, PathBuf};

use crate::check::Override;
use crate::driver::{self, Frontend};
use crate::eval::{EvalReport, eval_report};
use crate::passes::Compiled;
use crate::planning::mission_hash;
use stlc_runtime::plan::Plan;
use stlc_runtime::trace::Trace;

/// Why a flown or exported plan could not be matched to its mission and evaluated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FlightError {
    /// The plan records no mission path and none was given.
    #[error("the plan does not say which mission file it was made from: give --mission FILE")]
    NoMissionFile,
    /// The mission file could not be read.
    #[error(transparent)]
    Load(#[from] driver::LoadError),
    /// The mission has errors with the plan's parameters.
    #[error("`{}` has errors with the plan's parameters (run `stlc check` on it)", path.display())]
    MissionErrors {
        /// The mission file.
        path: PathBuf,
        /// The rendered diagnostics.
        diagnostics: String,
    },
    #[error(
        "the plan was made for another mission: it records {recorded}, `{}` elaborates to {found} (the file or its parameters changed; re-plan, or give the mission the plan was made from)",
        path.display()
    )]
    /// The mission elaborates to a different hash than the plan records.
    HashMismatch {
        /// The mission file.
        path: PathBuf,
        /// The hash in the plan.
        recorded: String,
        /// The mission's hash now.
        found: String,
    },
    /// The plan names another mission.
    #[error("the plan is for mission `{plan}`, `{}` is mission `{found}`", path.display())]
    NameMismatch {
        /// The mission file.
        path: PathBuf,
        /// The mission name in the plan.
        plan: String,
        /// The mission name in the file.
        found: String,
    },
    /// The flown trajectories could not be evaluated (the message says why).
    #[error("evaluating the flown trajectories: {0}")]
    Eval(String),
}

/// The plan's parameters as `--set` overrides, so the mission elaborates as it did for the plan.
pub fn plan_overrides(plan: &Plan) -> Vec<Override> {
    let Some(map) = plan.params.as_object() else {
        return Vec::new();
    };
    map.iter()
        .map(|(name, v)| Override {
            name: name.clone(),
            value: v.to_string(),
        })
        .collect()
}

/// The name of the mission in `path` when it is not the plan's, read without the plan's
/// parameters: they are the likely cause of that mission's errors (`--set delta=0.1` names no
/// parameter of another mission), and the mismatch is what the user needs to hear. `None`
/// when the file is the plan's mission or has errors of its own.
pub fn other_mission(plan: &Plan, path: &Path, include: &[PathBuf]) -> Option<String> {
    let front = driver::check_path_with(path, &[], include).ok()?;
    let name = &front.mission.as_ref()?.name;
    (name != &plan.mission).then(|| name.clone())
}

/// Checks and compiles the mission a plan was made for: `mission`, or the file the plan
/// records, with the plan's parameters and local modules also looked up in `include`; the
/// mission's name and hash must match the plan's.
pub fn mission_for_plan(
    plan: &Plan,
    mission: Option<&Path>,
    include: &[PathBuf],
) -> Result<(Frontend, Compiled), FlightError> {
    let path = match mission {
        Some(p) => p.to_path_buf(),
        None => PathBuf::from(plan.mission_file.as_deref().ok_or(FlightError::NoMissionFile)?),
    };
    let mut front = driver::check_path_with(&path, &plan_overrides(plan), include)?;
    let compiled = front.compile();
    let (Some(compiled), Some(m)) = (compiled, front.mission.as_ref()) else {
        if let Some(found) = other_mission(plan, &path, include) {
            return Err(FlightError::NameMismatch {
                path,
                plan: plan.mission.clone(),
                found,
            });
        }
        let diagnostics = front
            .diagnostics
            .iter()
            .map(|d| d.render(&front.sources, false))
            .collect();
        return Err(FlightError::MissionErrors { path, diagnostics });
    };
    if m.name != plan.mission {
        return Err(FlightError::NameMismatch {
            path,
            plan: plan.mission.clone(),
            found: m.name.clone(),
        });
    }
    if let Some(recorded) = &plan.mission_hash {
        let found = mission_hash(m);
        if &found != recorded {
            return Err(FlightError::HashMismatch {
                path,
                recorded: recorded.clone(),
                found,
            });
        }
    }
    Ok((front, compiled))
}

/// The robustness of flown trajectories (positions and velocities at the mission's sample
/// period, mission time 0 first) against the mission `front` checked and `compiled` compiled.
pub fn flown_robustness(compiled: &Compiled, flown: &Trace, front: &Frontend) -> Result<EvalReport, FlightError> {
    let mission = front
        .mission
        .as_ref()
        .ok_or_else(|| FlightError::Eval("the mission has errors".into()))?;
    eval_report(compiled, mission, flown, Some(&front.sources)).map_err(|e| FlightError::Eval(e.to_string()))
}
