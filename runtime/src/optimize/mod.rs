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
mod guess;
mod plan;
mod planner;
mod qp;
mod reduce;
mod sqp;
mod starts;

use std::time::Duration;

use thiserror::Error;

use crate::trajectory::TrajectoryError;

pub use crate::plan::{DronePlan, Mode, PiecePlan, Plan, Robustness, Status};
pub use bfgs::BlockBfgs;
pub use planner::{Planner, ShrinkingHorizon};
pub use starts::{SplitMix64, StartOptions, random_starts, random_starts_where};

/// Options of [`Planner`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerOptions {
    pub mode: Mode,
    /// Multi-start count, ≥ 1.
    pub starts: usize,
    pub seed: u64,
    /// Threads of the local rayon pool; 0 lets rayon choose.
    pub threads: usize,
    /// SQP iterations per start, over all stages.
    pub max_iterations: usize,
    /// Wall-clock budget of a whole `plan` call.
    pub time_budget: Option<Duration>,
    /// First sharpness of the continuation; `None` is the mission's k / 25.
    pub k_start: Option<f64>,
    /// Growth of k per stage, > 1.
    pub k_factor: f64,
    /// Initial and largest ℓ∞ trust radius on the reduced variables (m).
    pub trust_radius: f64,
    pub max_trust_radius: f64,
    /// Amplitude of the multi-start waypoint noise (m).
    pub perturbation: f64,
    /// Stop a stage when the QP's predicted decrease of ρ̃ is below this (m).
    pub tolerance: f64,
    /// The same test for the intermediate stages of the continuation (m).
    pub stage_tolerance: f64,
    /// ... or when ‖d‖∞ is below this.
    pub step_tolerance: f64,
    /// Absolute tolerance of the final feasibility check.
    pub feasibility_tolerance: f64,
    /// When no start certifies, up to this many further perturbed starts (indices `starts`,
    /// `starts` + 1, …) run one after another until one does.
    pub retries: usize,
    /// Without a caller's guess, start from the directed guess (per drone the best of hover
    /// and flying to each region, judged by ρ̃ at the first stage's k) instead of hover.
    pub directed_guess: bool,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        Self {
            mode: Mode::Robust,
            starts: 1,
            seed: 0,
            threads: 0,
            max_iterations: 300,
            time_budget: None,
            k_start: None,
            k_factor: 3.0,
            trust_radius: 0.5,
            max_trust_radius: 4.0,
            perturbation: 0.3,
            tolerance: 1e-4,
            stage_tolerance: 1e-3,
            step_tolerance: 1e-7,
            feasibility_tolerance: 1e-6,
            retries: 8,
            directed_guess: true,
        }
    }
}

impl PlannerOptions {
    fn validate(&self) -> Result<(), PlanError> {
        let bad = |name: &'static str, reason: String| Err(PlanError::InvalidOption { name, reason });
        if self.starts == 0 {
            return bad("starts", "at least one start is needed".into());
        }
        if !(self.k_factor.is_finite() && self.k_factor > 1.0) {
            return bad("k_factor", format!("must be finite and > 1, got {}", self.k_factor));
        }
        if let Some(k) = self.k_start
            && !(k.is_finite() && k > 0.0)
        {
            return bad("k_start", format!("must be positive and finite, got {k}"));
        }
        for (name, v) in [
            ("trust_radius", self.trust_radius),
            ("max_trust_radius", self.max_trust_radius),
            ("tolerance", self.tolerance),
            ("stage_tolerance", self.stage_tolerance),
            ("step_tolerance", self.step_tolerance),
            ("feasibility_tolerance", self.feasibility_tolerance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be positive and finite, got {v}"));
            }
        }
        if !(self.perturbation.is_finite() && self.perturbation >= 0.0) {
            return bad(
                "perturbation",
                format!("must be non-negative, got {}", self.perturbation),
            );
        }
        Ok(())
    }
}

/// Everything that stops the planner from producing a plan.
#[derive(Debug, Error)]
pub enum PlanError {
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),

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
