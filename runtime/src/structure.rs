//! The formula's structure as plain data: what each drone must reach, hold and avoid, when,
//! in which order and with which alternatives.
//!
//! The compiler extracts it from the elaborated formula (pass `structure`) and both the
//! reference evaluator and generated code hand it over in [`MissionInfo`](crate::mission::MissionInfo),
//! so the planner's global initialiser reads the formula without the runtime ever depending on
//! the compiler. It is the formula in negation normal form with region membership as its only
//! atoms: every predicate that is not "drone d inside / outside region R" (separation between
//! drones, velocities, affine terms over several signals) is [`Task::Other`], which the
//! initialiser leaves to the optimiser. Single-axis position bounds (`d.z >= 0.9`) and
//! distances to a point become box and ball regions, so altitude bands and keep-out spheres are
//! planned around like named regions.

use serde::{Deserialize, Serialize};

use crate::mission::Shape;

/// The formula's task tree and the regions it refers to.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MissionStructure {
    /// The regions, referred to by index from [`Task::In`] and [`Task::Out`].
    pub regions: Vec<Shape>,
    /// The whole formula; `None` when the mission was compiled without the pass.
    pub task: Option<Task>,
    /// The mission's `via` hints: tasks the initialiser plans for as if they were part of the
    /// formula, although they are not (they shape the initial guess, never the certificate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hints: Option<Task>,
}

impl MissionStructure {
    /// What the initialiser routes for: the formula's task and the hints together.
    pub fn routed(&self) -> Option<Task> {
        match (&self.task, &self.hints) {
            (Some(t), Some(h)) => Some(Task::All(vec![t.clone(), h.clone()])),
            (Some(t), None) => Some(t.clone()),
            (None, Some(h)) => Some(h.clone()),
            (None, None) => None,
        }
    }
}

/// One node of the task tree. Windows are in seconds, relative to the time the node is
/// evaluated at (t = 0 for the root), as in the formula.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// Every one of these (an empty list is `true`).
    All(Vec<Task>),
    /// At least one of these (an empty list is `false`).
    Any(Vec<Task>),
    /// Drone `drone` is inside region `region` at the evaluation time.
    In {
        /// Drone index.
        drone: usize,
        /// Index into [`MissionInfo::regions`](crate::mission::MissionInfo::regions).
        region: usize,
    },
    /// Drone `drone` is outside region `region` at the evaluation time.
    Out {
        /// Drone index.
        drone: usize,
        /// Index into [`MissionInfo::regions`](crate::mission::MissionInfo::regions).
        region: usize,
    },
    /// `task` holds at every t in [t₀ + lo, t₀ + hi].
    Always {
        /// Window start after t₀, seconds.
        lo: f64,
        /// Window end after t₀, seconds.
        hi: f64,
        /// What must hold.
        task: Box<Task>,
    },
    /// `task` holds at some t in [t₀ + lo, t₀ + hi].
    Eventually {
        /// Window start after t₀, seconds.
        lo: f64,
        /// Window end after t₀, seconds.
        hi: f64,
        /// What must hold.
        task: Box<Task>,
    },
    /// `reach` holds at some t' in [t₀ + lo, t₀ + hi], and `hold` on [t₀, t').
    Until {
        /// Window start after t₀, seconds.
        lo: f64,
        /// Window end after t₀, seconds.
        hi: f64,
        /// What must hold until then.
        hold: Box<Task>,
        /// What must be reached.
        reach: Box<Task>,
    },
    /// A condition the initialiser does not plan for (separation, velocity bounds, …).
    Other,
}

impl Task {
    /// The drones the task mentions, sorted and distinct.
    pub fn drones(&self) -> Vec<usize> {
        let mut out = Vec::new();
        self.visit(&mut |t| {
            if let Task::In { drone, .. } | Task::Out { drone, .. } = t {
                out.push(*drone);
            }
        });
        out.sort_unstable();
        out.dedup();
        out
    }

    fn visit(&self, f: &mut impl FnMut(&Task)) {
        f(self);
        match self {
            Task::All(ts) | Task::Any(ts) => ts.iter().for_each(|t| t.visit(f)),
            Task::Always { task, .. } | Task::Eventually { task, .. } => task.visit(f),
            Task::Until { hold, reach, .. } => {
                hold.visit(f);
                reach.visit(f);
            }
            Task::In { .. } | Task::Out { .. } | Task::Other => {}
        }
    }
}
