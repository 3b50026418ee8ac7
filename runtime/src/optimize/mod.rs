//! The planner: maximise the smooth robustness ρ̃_k(φ_s)(L·x) over the waypoint vector x
//! subject to the feasibility rows (paper eq. (12)), by SQP on small interior-point QPs, from
//! starts the formula's structure routes.
//!
//! # Method
//!
//! - **Feasible directions.** Every QP keeps all linear rows exactly, in the step d, around a
//!   feasible iterate; a phase-1 projection (nearest feasible point) makes the initial guess
//!   feasible. Every x + αd, α ∈ [0, 1], is then feasible, so Armijo backtracking on f = −ρ̃
//!   alone suffices, with no merit function.
//! - **Reduced variables.** The SQP works in the waypoint positions alone: the velocities
//!   follow from the consistency equalities, which vanish; all rows are rewritten exactly. The world box holds in continuous time: besides the waypoints, the Bernstein
//!   control points of every free-velocity piece are rows (`RowKind::WorldSpline`), and a
//!   piece lies in the hull of its control points. This is conservative: a piece whose
//!   control points stick out may itself stay inside (a drone flying fast toward a wall just
//!   before braking), so plans keep a little more room from the walls than they strictly need.
//! - **Blocks.** No row couples two drones, and only a Euclidean cone couples the axes of one,
//!   so the Hessian model is damped BFGS in one dense block per (drone, axis) and every QP
//!   splits into one problem per (drone, axis), or per drone with a cone. With cones the
//!   blocks go to Clarabel; without, by default ([`QpSolver::Auto`]), to a dense Mehrotra
//!   interior-point method measured 1.8× faster on the planning benchmark
//!   (docs/benchmarks.md). Curvature across axes and drones (separation) is seen by the
//!   gradient only.
//! - **Secondary objective.** `minimize W * COST` adds W·cost (quadratic, `trajectory::cost`)
//!   to the SQP's objective; `minimize COST` descends the cost after the search from the
//!   certified plan while exact ρ(φ_s) stays above a floor ([`ObjectiveOptions`]).
//! - **Trust region.** An ℓ∞ box on d that grows after good full steps and shrinks after
//!   backtracking, so a poor model never throws an iterate far.
//! - **Continuation on k.** Stages k₀, k₀·r, …, ending at the mission's k; each stage starts from
//!   the previous one's point and Hessian model (`docs/semantics.md` §7). [`SearchSmoothing`]
//!   chooses the landscape of the intermediate stages: the mission's own (the default) or the
//!   paper's log-sum-exp (measured slower on the planning benchmark, docs/benchmarks.md).
//! - **The certificate** is exact: sampled ρ(φ_s) > 0 implies φ in continuous time
//!   (`docs/semantics.md` §8–9). The smooth robustness only drives the search. [`Mode::Boolean`]
//!   tests the certificate on the start and on every accepted iterate of every stage and stops
//!   at the first that has it; [`Mode::Robust`] runs to convergence at the final k.
//! - **Starts.** Start i flies the initialiser's i-th guess (below): distinct homotopy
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
//!   reachability bound proves the mission infeasible (the proof is [`Plan::unreachable`]:
//!   a region some drone cannot reach in time along some axis at its speed bound).
//! - **Control.** [`Control`] cancels a run (Ctrl-C in `stlc plan`): every start ends at its
//!   current, feasible iterate and the best plan so far comes back with status
//!   [`Status::Interrupted`]. It also reports progress: starts, iterations and the best exact
//!   ρ(φ_s) seen.
//! - **Budgets.** `time_budget` runs from the start of the call; `max_memory_mb` bounds an
//!   estimate of what the call reserves, checked before any allocation (the reduced rows grow
//!   with the square of the segment count: a 2000-segment plan is refused at once).
//! - **Options.** Every constant that tunes the method is a field of [`PlannerOptions`] (serde,
//!   with [`PlannerOptions::validate`] naming the field at fault). What stays a constant in
//!   the code is a numerical guard (a division-by-zero floor, a tolerance for float noise, a
//!   diagonal nudge before a factorisation), which no mission should need to change.
//!
//! # Initial guess
//!
//! Unless the caller passes one, the guesses come from the formula (the global initialiser:
//! obligations per drone, A* on a rectilinear decomposition of the world around the avoided
//! boxes, schedules fitted to the windows; tuned by [`GuessOptions`]). A mission whose
//! structure gives nothing to route (no region membership in the formula, or a producer that
//! predates the structure) falls back to the directed guess: per drone the best of hovering
//! and flying to each named region, judged by ρ̃ at the first stage's k, then a *sequenced*
//! guess for missions that visit regions in turn. With `guess.routes = false` every drone
//! hovers at its start.
//!
//! # Per-drone margin
//!
//! The trait gives no per-drone robustness, so [`DronePlan::min_slack`](crate::plan::DronePlan::min_slack) is the smallest
//! slack of that drone's inequality rows (velocity, acceleration, step or world bound), in the
//! row's own unit: how close the plan comes to its dynamic limits. The caller may add per-drone
//! robustness from its own evaluator.

mod bfgs;
mod bound;
mod control;
mod guess;
mod ipm;
mod ipm_chain;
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

// What a planning call returns, here as well as in `crate::plan`, so that a caller of the
// planner needs one import path.
pub use crate::plan::{Mode, Plan, Status};
pub use control::Control;
pub use options::{
    ContinuationOptions, GuessOptions, HessianOptions, LineSearchOptions, MAX_STARTS, ObjectiveOptions, PlannerOptions,
    QpOptions, QpSolver, SearchSmoothing, TrustRegionOptions,
};
pub use planner::{Planner, ShrinkingHorizon};
pub use starts::{SplitMix64, StartOptions, random_starts, random_starts_where};

/// Everything that stops the planner from producing a plan.
///
/// Non-exhaustive: new failure modes may be added without a major version.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The mission's trajectory layout or feasibility rows could not be built (bad starts,
    /// bounds or grid).
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),

    #[error(
        "the plan is too large for the planner: about {megabytes} MB for {segments} segments, over the limit of {limit} MB (`max_memory_mb`); shorten the horizon or lengthen the waypoint period"
    )]
    /// The estimated memory of the call exceeds `max_memory_mb`; refused before allocating.
    TooLarge {
        /// The estimate (MB).
        megabytes: u64,
        /// The limit, `PlannerOptions::max_memory_mb` (MB).
        limit: u64,
        /// The mission's segment count (the reduced rows grow with its square).
        segments: usize,
    },

    /// A [`PlannerOptions`] value that cannot work, found by [`PlannerOptions::validate`].
    #[error("invalid planner option {name}: {reason}")]
    InvalidOption {
        /// The field's dotted path (`trust_region.shrink`).
        name: &'static str,
        /// What the value must satisfy, and the value.
        reason: String,
    },

    #[error(
        "the specification's sample layout ({found_drones} drones × {found_samples} samples) does not match its mission ({drones} × {samples})"
    )]
    /// The specification evaluates a different sample layout than its mission describes (a
    /// generated module out of step with its `MissionInfo`).
    LayoutMismatch {
        /// Drones of the mission.
        drones: usize,
        /// Samples per drone of the mission.
        samples: usize,
        /// Drones the specification evaluates.
        found_drones: usize,
        /// Samples per drone the specification evaluates.
        found_samples: usize,
    },

    #[error("the mission's sharpness k must be positive and finite, got {0}")]
    /// The smoothing sharpness k, which the continuation ends at, is not positive and finite.
    InvalidSharpness(f64),

    #[error("drone {drone} ({name}) starts at {pos:?}, outside the world box")]
    /// A drone's start position lies outside the world box, where no feasible plan begins.
    StartOutsideWorld {
        /// The drone's index.
        drone: usize,
        /// The drone's name.
        name: String,
        /// Its start position (m).
        pos: [f64; 3],
    },

    #[error("initial guess: expected {expected} finite values, got {found} (or a non-finite one)")]
    /// The caller's initial guess has the wrong length or a non-finite value.
    BadGuess {
        /// The decision vector's length.
        expected: usize,
        /// The guess's length.
        found: usize,
    },

    #[error("the guess plan does not fit this mission's fleet: {0}")]
    /// A guess plan (`Planner::guess_from_plan`) lacks a drone of this mission.
    GuessFleet(String),

    #[error("the feasibility constraints admit no plan (phase 1 ended with {status})")]
    /// Phase 1 (the projection onto the feasibility rows) found no feasible point: the starts,
    /// bounds and horizon admit no plan.
    Infeasible {
        /// How the QP solver ended.
        status: String,
    },

    #[error("the plan violates {count} feasibility rows; first: {first}")]
    /// The final plan fails the feasibility check (a numerical failure the planner reports
    /// rather than returning a plan that cannot be flown).
    InfeasiblePlan {
        /// Rows violated beyond `feasibility_tolerance`.
        count: usize,
        /// The first violated row, described.
        first: String,
    },

    #[error("QP solver: {0}")]
    /// The QP solver refused its problem or its settings.
    Solver(String),

    #[error("thread pool: {0}")]
    /// The multi-start rayon pool could not be built.
    ThreadPool(String),

    #[error("cannot place {drones} random starts: {reason}")]
    /// [`random_starts`] found no placement within its tries.
    NoPlacement {
        /// Drones to place.
        drones: usize,
        /// Why placement failed (world too small, separation too large, ...).
        reason: String,
    },

    #[error("shrinking horizon: re-plan at waypoint {k} is not in {min}..={max}")]
    /// [`ShrinkingHorizon::step`] at a waypoint not after the last re-plan or past the end.
    ReplanOutOfRange {
        /// The waypoint asked for.
        k: usize,
        /// The first waypoint allowed.
        min: usize,
        /// The last waypoint allowed.
        max: usize,
    },
}
