//! The planner: maximise the smooth robustness ρ̃_k(φ_s)(L·x) over the waypoint vector x
//! subject to the feasibility rows (paper eq. (12)), by SQP on small interior-point QPs, from
//! starts the formula's structure routes.
//!
//! # Method (`stack-notes.md` §6)
//!
//! - **Feasible directions.** Every QP keeps all linear rows exactly, in the step d, around a
//!   feasible iterate; a phase-1 projection (nearest feasible point) makes the initial guess
//!   feasible. Every x + αd, α ∈ [0, 1], is then feasible, so Armijo backtracking on f = −ρ̃
//!   alone suffices, with no merit function.
//! - **Reduced variables.** The SQP works in the waypoint positions alone ([`reduce`]): the
//!   velocities follow from the consistency equalities, which vanish; all rows are rewritten
//!   exactly. The world box holds in continuous time: besides the waypoints, the Bernstein
//!   control points of every free-velocity piece are rows (`RowKind::WorldSpline`), and a
//!   piece lies in the hull of its control points. This is conservative: a piece whose
//!   control points stick out may itself stay inside (a drone flying fast toward a wall just
//!   before braking), so plans keep a little more room from the walls than they strictly need.
//! - **Blocks.** No row couples two drones, and only a Euclidean cone couples the axes of one,
//!   so the Hessian model is damped BFGS in one dense block per (drone, axis) ([`BlockBfgs`])
//!   and every QP splits into one problem per (drone, axis), or per drone with a cone. With
//!   cones the blocks go to Clarabel ([`qp`]); without, by default ([`QpSolver::Auto`]), to a
//!   dense Mehrotra interior-point method ([`ipm`], [`qp_ipm`]) measured 1.8× faster on the
//!   planning benchmark (docs/benchmarks.md). Curvature across axes and drones (separation)
//!   is seen by the gradient only.
//! - **Secondary objective.** `minimize W * COST` adds W·cost (quadratic, `trajectory::cost`)
//!   to the SQP's objective; `minimize COST` descends the cost after the search from the
//!   certified plan while exact ρ(φ_s) stays above a floor ([`ObjectiveOptions`]).
//! - **Trust region.** An ℓ∞ box on d that grows after good full steps and shrinks after
//!   backtracking, so a poor model never throws an iterate far.
//! - **Continuation on k.** Stages k₀, k₀·r, …, ending at the mission's k; each stage starts from
//!   the previous one's point and Hessian model (`semantics.md` §6.7). [`SearchSmoothing`]
//!   chooses the landscape of the intermediate stages: the mission's own (the default) or the
//!   paper's log-sum-exp (measured slower on the planning benchmark, docs/benchmarks.md).
//! - **The certificate** is exact: sampled ρ(φ_s) > 0 implies φ in continuous time
//!   (`semantics.md` §7–8). The smooth robustness only drives the search. [`Mode::Boolean`]
//!   tests the certificate on the start and on every accepted iterate of every stage and stops
//!   at the first that has it; [`Mode::Robust`] runs to convergence at the final k.
//! - **Starts.** Start i flies the initialiser's i-th guess ([`route`]): distinct homotopy
//!   classes, orders and either-or choices, best first; once those are used up, start i adds
//!   seeded uniform noise of ±`guess.perturbation` metres to a guess. Starts run on a local
//!   rayon pool with one evaluator per worker, and only the best result is kept, so memory does
//!   not grow with the number of starts; starts that begin after the deadline, a cancellation
//!   or a lower start's certificate are skipped. The best plan: certified first, then highest
//!   exact ρ(φ_s), then lowest index. In Boolean mode, once start i certifies every start with
//!   a higher index stops; lower ones run on, so the result is the lowest certifying index,
//!   the same for a seed whatever the timing.
//! - **Retries.** When no start certifies, up to `retries` (default 8) further starts run one
//!   after another, none after `retry_time_limit` (default 30 s), and none when the
//!   reachability bound ([`unreachable`]) proves the mission infeasible.
//! - **Control.** [`Control`] cancels a run (Ctrl-C in `stlc plan`): every start ends at its
//!   current, feasible iterate and the best plan so far comes back with status
//!   [`Status::Interrupted`]. It also reports progress: starts, iterations and the best exact
//!   ρ(φ_s) seen.
//! - **Budgets.** `time_budget` runs from the start of the call; `max_memory_mb` bounds an
//!   estimate of what the call reserves, checked before any allocation (the reduced rows grow
//!   with the square of the segment count: a 2000-segment plan is refused at once).
//! - **Options.** Every constant of the method is a field of [`PlannerOptions`] (serde, with
//!   [`PlannerOptions::validate`] naming the field at fault).
//!
//! # Initial guess
//!
//! Unless the caller passes one, the guesses come from the formula ([`route`]: obligations per
//! drone, A* on a rectilinear decomposition of the world around the avoided boxes, schedules
//! fitted to the windows). A mission whose structure gives nothing to route (no region
//! membership in the formula, or a producer that predates the structure) falls back to the
//! directed guess ([`guess`]): per drone the best of hovering and flying to each named region,
//! judged by ρ̃ at the first stage's k, then a *sequenced* guess for missions that visit
//! regions in turn. With `guess.routes = false` every drone hovers at its start.
//!
//! # Per-drone margin
//!
//! The trait gives no per-drone robustness, so [`DronePlan::min_slack`] is the smallest
//! slack of that drone's inequality rows (velocity, acceleration, step or world bound), in the
//! row's own unit: how close the plan comes to its dynamic limits. The caller may add per-drone
//! robustness from its own evaluator.

mod bfgs;
mod bound;
mod control;
mod guess;
mod ipm;
mod options;
mod plan;
mod planner;
mod qp;
mod qp_ipm;
mod reduce;
mod route;
mod sqp;
mod starts;

use thiserror::Error;

use crate::trajectory::TrajectoryError;

pub use crate::plan::{DronePlan, Mode, PiecePlan, Plan, Robustness, Status, Unreachable};
pub use bfgs::BlockBfgs;
pub use bound::unreachable;
pub use control::Control;
pub use options::{
    ContinuationOptions, GuessOptions, HessianOptions, LineSearchOptions, MAX_STARTS, ObjectiveOptions, PlannerOptions,
    QpOptions, QpSolver, SearchSmoothing, TrustRegionOptions,
};
pub use planner::{Planner, ShrinkingHorizon};
pub use starts::{SplitMix64, StartOptions, random_starts, random_starts_where};

/// Everything that stops the planner from producing a plan.
#[derive(Debug, Error)]
pub enum PlanError {
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),

    #[error(
        "the plan is too large for the planner: about {megabytes} MB for {segments} segments, over the limit of {limit} MB (`max_memory_mb`); shorten the horizon or lengthen the waypoint period"
    )]
    TooLarge {
        megabytes: u64,
        limit: u64,
        segments: usize,
    },

    #[error("invalid planner option {name}: {reason}")]
    InvalidOption { name: &'static str, reason: String },

    #[error(
        "the specification's sample layout ({found_drones} drones × {found_samples} samples) does not match its mission ({drones} × {samples})"
    )]
    LayoutMismatch {
        drones: usize,
        samples: usize,
        found_drones: usize,
        found_samples: usize,
    },

    #[error("the mission's sharpness k must be positive and finite, got {0}")]
    InvalidSharpness(f64),

    #[error("drone {drone} ({name}) starts at {pos:?}, outside the world box")]
    StartOutsideWorld { drone: usize, name: String, pos: [f64; 3] },

    #[error("initial guess: expected {expected} finite values, got {found} (or a non-finite one)")]
    BadGuess { expected: usize, found: usize },

    #[error("the guess plan does not fit this mission's fleet: {0}")]
    GuessFleet(String),

    #[error("the feasibility constraints admit no plan (phase 1 ended with {status})")]
    Infeasible { status: String },

    #[error("the plan violates {count} feasibility rows; first: {first}")]
    InfeasiblePlan { count: usize, first: String },

    #[error("QP solver: {0}")]
    Solver(String),

    #[error("thread pool: {0}")]
    ThreadPool(String),

    #[error("cannot place {drones} random starts: {reason}")]
    NoPlacement { drones: usize, reason: String },

    #[error("shrinking horizon: re-plan at waypoint {k} is not in {min}..={max}")]
    ReplanOutOfRange { k: usize, min: usize, max: usize },
}
