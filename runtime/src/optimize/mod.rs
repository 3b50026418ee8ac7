//! The planner: maximise the smooth robustness ρ̃_k(φ_s)(L·x) over the waypoint vector x
//! subject to the feasibility rows (paper eq. (12)), by SQP with Clarabel QPs.
//!
//! # Method (`stack-notes.md` §6)
//!
//! - **Feasible directions.** Every QP keeps all linear rows exactly, in the step d, around a
//!   feasible iterate; a phase-1 projection (nearest feasible point, one Clarabel QP) makes
//!   the initial guess feasible. Every x + αd, α ∈ [0, 1], is then feasible, so Armijo
//!   backtracking on f = −ρ̃ alone suffices, with no merit function.
//! - **Reduced variables.** The SQP works in the waypoint positions alone ([`reduce`]): the
//!   velocities follow from the consistency equalities, which vanish, so every QP has half the
//!   variables, no consistency rows, and 18×18 Hessian blocks for six segments; all rows are
//!   rewritten exactly, and the world box becomes bounds merged into the trust region.
//! - **Hessian model.** Damped BFGS in per-drone dense blocks ([`BlockBfgs`]): the rows never
//!   couple drones, so the KKT system stays block-diagonal and cheap for hundreds of variables.
//! - **Trust region.** An ℓ∞ box on d that grows after good full steps and shrinks after
//!   backtracking, so a poor model never throws an iterate far.
//! - **Continuation on k.** Stages k₀, k₀·r, …, ending at the mission's k; each stage starts from
//!   the previous one's point and Hessian model (`semantics.md` §6.7).
//! - **Modes.** [`Mode::Robust`] runs to convergence at the final k; [`Mode::Boolean`] stops as
//!   soon as ρ̃ at the *final* k exceeds `smoothing.certificate_threshold(k)` (0 in sound
//!   mode), which certifies φ in continuous time (`semantics.md` §8).
//! - **Retries.** When no start certifies, up to `retries` further perturbed starts run in
//!   turn (indices `starts`, `starts` + 1, …, deterministic for a seed) until one does. With
//!   the directed guess, retries start from the *sequenced* guess instead when it differs
//!   (the first unperturbed, later ones perturbed; see below).
//! - **Multi-start.** Start 0 is the initial guess; start i > 0 adds seeded uniform noise of
//!   ±`perturbation` metres to every waypoint position. Starts run on a local rayon pool; the
//!   best plan is kept: certified first, then highest exact ρ(φ_s), then lowest index. In
//!   Boolean mode, once start i certifies every start with a higher index stops; lower ones run
//!   on, so the result is the lowest certifying index, the same for a seed whatever the timing.
//!
//! # Initial guess
//!
//! Unless the caller passes one, the guess starts with every drone hovering at its start:
//! p_k = p₀ (clamped into the world box) and v_k = 0. With `directed_guess` (the default) each
//! drone then takes, in turn, the best of hovering and flying to each named region (directly
//! or over the top), judged by the specification's ρ̃ at the first stage's k ([`guess`]).
//! Phase 1 repairs any infeasibility (a non-zero start velocity, a too-fast path).
//!
//! Missions that visit regions in sequence (zone 1 in [0, 5], zone 2 in (5, 10), …) defeat a
//! one-region guess, so before the first retry the planner builds a *sequenced* guess
//! ([`guess`]): per drone, schedules of legs to region targets, each departing at a waypoint
//! after the last arrival, grown greedily from the best few first legs while ρ̃ at a soft
//! k = 1 improves (a soft k lets every conjunct, not only the worst, move the score).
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
mod reduce;
mod route;
mod sqp;
mod starts;

use serde::Serialize;
use thiserror::Error;

use crate::trajectory::TrajectoryError;

pub use bfgs::BlockBfgs;
pub use bound::{Unreachable, unreachable};
pub use control::Control;
pub use options::{
    ContinuationOptions, GuessOptions, HessianOptions, LineSearchOptions, MAX_STARTS, Mode, PlannerOptions, QpOptions,
    SearchSmoothing, TrustRegionOptions,
};
pub use plan::{DronePlan, PiecePlan, Plan, Robustness};
pub use planner::{Planner, ShrinkingHorizon};
pub use starts::{SplitMix64, StartOptions, random_starts};

/// Why a run ended.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The predicted decrease (or the step) fell below tolerance at the final k: a KKT point.
    Converged,
    /// Boolean mode: the certificate holds.
    Certified,
    /// The line search failed with a trust region at its minimum: no progress possible.
    Stalled,
    MaxIterations,
    TimeBudget,
    /// A start with a lower index certified first (Boolean multi-start only).
    Cancelled,
    /// The caller cancelled the run ([`Control::cancel`], e.g. on Ctrl-C).
    Interrupted,
    /// Clarabel failed twice in a row, even after a Hessian reset.
    QpFailure {
        solver_status: String,
    },
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Converged => write!(f, "converged"),
            Status::Certified => write!(f, "certified"),
            Status::Stalled => write!(f, "stalled"),
            Status::MaxIterations => write!(f, "iteration limit"),
            Status::TimeBudget => write!(f, "time budget"),
            Status::Cancelled => write!(f, "cancelled"),
            Status::Interrupted => write!(f, "interrupted"),
            Status::QpFailure { solver_status } => write!(f, "QP failure ({solver_status})"),
        }
    }
}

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
