//! Every tunable of the planner, in one `Deserialize` struct with validation.
//!
//! Nothing numeric that steers the search lives as a literal elsewhere: the SQP's trust region
//! and line search, the Hessian model, the QP solver's tolerances, the continuation on k, the
//! initial guess and the retry policy all read these fields. A JSON (or any serde) document
//! may give any subset; missing fields keep their defaults, unknown ones are errors, and
//! [`PlannerOptions::validate`] (run by [`Planner::new`](super::Planner::new)) rejects values
//! that cannot work, naming the field.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::PlanError;
use crate::plan::Mode;

/// Which smooth robustness drives the search (the certificate is always exact ρ(φ_s) > 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchSmoothing {
    /// The mission's own smoothing (sound SMIN/LME by default) at every stage.
    Mission,
    /// The paper's log-sum-exp in the intermediate stages, the mission's smoothing in the last:
    /// LSE over-approximates maxima, which keeps an "eventually" pulling from far away.
    LseStages,
}

/// Continuation on the sharpness k (`docs/semantics.md` §7): stages k₀, k₀·r, …, ending at the
/// mission's k.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContinuationOptions {
    /// First sharpness; `None` is the mission's k divided by `start_ratio`.
    pub k_start: Option<f64>,
    /// Mission k / first k when `k_start` is not given, ≥ 1.
    pub start_ratio: f64,
    /// Growth of k per stage, > 1.
    pub k_factor: f64,
    /// An intermediate stage ends when the QP's predicted increase of ρ̃ is below this (m).
    pub stage_tolerance: f64,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        Self {
            k_start: None,
            start_ratio: 25.0,
            k_factor: 3.0,
            stage_tolerance: 1e-3,
        }
    }
}

/// The ℓ∞ trust region on the reduced variables (m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrustRegionOptions {
    /// Radius of the first step.
    pub initial: f64,
    /// Largest radius.
    pub max: f64,
    /// Smallest radius; a line search that fails there stalls the stage.
    pub min: f64,
    /// Growth after a full step that hit the boundary with a good model, > 1.
    pub grow: f64,
    /// Shrink after a failed line search or a QP failure, in (0, 1).
    pub shrink: f64,
    /// Ratio of actual to predicted decrease above which the model counts as good, in (0, 1).
    pub good_ratio: f64,
    /// A step counts as on the boundary when ‖d‖∞ ≥ this fraction of the radius, in (0, 1].
    pub boundary_fraction: f64,
}

impl Default for TrustRegionOptions {
    fn default() -> Self {
        Self {
            initial: 0.5,
            max: 4.0,
            min: 1e-7,
            grow: 2.0,
            shrink: 0.25,
            good_ratio: 0.75,
            boundary_fraction: 0.9,
        }
    }
}

/// Armijo backtracking on f = −ρ̃ along the QP step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LineSearchOptions {
    /// Sufficient-decrease constant c₁, in (0, 1).
    pub armijo: f64,
    /// Step lengths tried, ≥ 1.
    pub backtracks: usize,
    /// Step length factor between tries, in (0, 1).
    pub factor: f64,
}

impl Default for LineSearchOptions {
    fn default() -> Self {
        Self {
            armijo: 1e-4,
            backtracks: 8,
            factor: 0.5,
        }
    }
}

/// The damped BFGS model (Nocedal and Wright, Procedure 18.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HessianOptions {
    /// Scale of the identity a block starts from (and returns to after a QP failure).
    pub initial_scale: f64,
    /// Bounds on the Shanno–Phua scale yᵀy/sᵀy of a block's first update: near a kink of the
    /// smooth robustness one pair can suggest a curvature of 10⁶, and starting there freezes
    /// the steps.
    pub first_scale_min: f64,
    /// Upper bound on that first scale (see `first_scale_min`).
    pub first_scale_max: f64,
    /// Powell's damping threshold: sᵀy below this fraction of sᵀBs is damped, in (0, 1).
    pub damping: f64,
}

impl Default for HessianOptions {
    fn default() -> Self {
        Self {
            initial_scale: 1.0,
            first_scale_min: 1e-2,
            first_scale_max: 1e4,
            damping: 0.2,
        }
    }
}

/// The interior-point solvers of every SQP step and of the phase-1 projection (one
/// small problem per drone and axis, or per drone with a Euclidean bound).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QpOptions {
    /// Interior-point iterations of one block of a step QP.
    pub max_iterations: u32,
    /// Interior-point iterations of one block of the phase-1 projection.
    pub projection_max_iterations: u32,
    /// Relative tolerance on the residuals and the duality gap (both solvers; Clarabel's gap
    /// and feasibility tolerances).
    pub tolerance: f64,
    /// A guess satisfying every row to this (absolute) skips phase 1.
    pub guess_tolerance: f64,
    /// Clarabel's Ruiz equilibration of each block's data, computed once per SQP run.
    pub equilibrate: bool,
    /// Clarabel's iterative refinement of every KKT solve.
    pub iterative_refinement: bool,
    /// Fraction τ of the way to the boundary an interior-point step may go (slacks and duals
    /// stay ≥ (1 − τ) of their value), in (0, 1): closer to 1 takes longer steps, at the risk of
    /// ill-conditioned iterates. Both solvers (Clarabel's `max_step_fraction`).
    pub step_fraction: f64,
    /// Which solver the QPs go to.
    pub solver: QpSolver,
}

/// The QP solver of the SQP steps and the phase-1 projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpSolver {
    /// The dense IPM for missions with linear rows only, Clarabel for those with Euclidean
    /// bounds (the dense IPM was measured faster on linear rows: docs/benchmarks.md).
    Auto,
    /// Clarabel, per (drone, axis) block or per drone with a Euclidean bound.
    Clarabel,
    /// The dense interior-point method per (drone, axis) block, for linear rows only: a
    /// mission with Euclidean bounds is refused.
    DenseIpm,
}

impl Default for QpOptions {
    fn default() -> Self {
        Self {
            max_iterations: 60,
            projection_max_iterations: 200,
            tolerance: 1e-8,
            guess_tolerance: 1e-9,
            equilibrate: true,
            iterative_refinement: false,
            step_fraction: 0.99,
            solver: QpSolver::Auto,
        }
    }
}

/// Where the starts come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuessOptions {
    /// Without a caller's guess, route every drone by the formula's structure (the global
    /// initialiser: A* around avoided regions, schedules fitted to the windows) instead of
    /// hovering at its start.
    pub routes: bool,
    /// Amplitude of the seeded multi-start waypoint noise once the distinct routes are used up
    /// (m).
    pub perturbation: f64,
    /// Alternative routes (homotopy classes, orders, either-or choices) the initialiser builds
    /// per drone at most.
    pub alternatives: usize,
    /// Clearance the routes keep from avoided regions and the world's faces (m).
    pub clearance: f64,
    /// Obligation sets (combinations of either-or choices) the initialiser explores at most: a
    /// formula with many disjunctions would otherwise multiply them out.
    pub max_choices: usize,
    /// Patrol windows generated per `always … eventually` at most (the scheduler also stops
    /// after 4× this many visits per drone), bounding the work of a long patrol.
    pub max_patrol_windows: usize,
    /// The route grid splits every cell longer than 1/`grid_divisions` of the world's extent
    /// along an axis, so routes may bend inside open space; more divisions give more room to
    /// bend at the cost of a larger A* search.
    pub grid_divisions: usize,
    /// Factor on the cost of every grid cell a drone's earlier routes crossed, > 1: alternative
    /// routes are pushed into other homotopy classes (left, right or over an obstacle).
    pub route_penalty: f64,
    /// Margin, in waypoint periods, by which routes aim to arrive after a visit window opens
    /// and before it closes (a visit at the window's very edge is fragile once phase 1 and the
    /// SQP move the waypoints), ≥ 0.
    pub window_margin: f64,
    /// Time step at which candidate routes of different drones are compared for separation
    /// when choosing route variants (s), > 0.
    pub deconflict_period: f64,
    /// In Robust mode, fleets of at most this many drones search their first routes for the
    /// corridor fastest to fly under their speed bounds rather than the shortest (0: never).
    /// Measured on the paper's missions (docs/benchmarks.md): more robustness from fleets of
    /// 4 and 6 on the multi-mission, none lost on reach-avoid; fleets of 8 took more SQP
    /// iterations from those routes, so the default stops at 6.
    pub timed_route_drones: usize,
    /// Region legs per drone at most in the sequenced retry guess (visit A, then B, ...).
    pub sequence_legs: usize,
    /// How many of the best first legs the sequenced guess extends greedily.
    pub sequence_first_legs: usize,
    /// Sharpness k at which the sequenced guess scores schedules: soft enough that every
    /// conjunct, not only the worst, moves the score.
    pub sequence_k: f64,
    /// In the directed guess (missions the structure cannot route), drones sharing a box
    /// region aim at a 3×3×3 lattice of points this fraction of the box's half-size from its
    /// centre, so that they do not share a point; in [0, 1].
    pub target_spread: f64,
    /// In the directed guess, the altitude of the path over the top, as a fraction of the
    /// world's height, when no altitude clears every region; in [0, 1].
    pub cruise_fraction: f64,
}

impl Default for GuessOptions {
    fn default() -> Self {
        Self {
            routes: true,
            perturbation: 0.3,
            alternatives: 6,
            clearance: 0.15,
            max_choices: 12,
            max_patrol_windows: 400,
            grid_divisions: 6,
            route_penalty: 4.0,
            window_margin: 0.5,
            deconflict_period: 0.25,
            timed_route_drones: 6,
            sequence_legs: 5,
            sequence_first_legs: 3,
            sequence_k: 1.0,
            target_spread: 0.3,
            cruise_fraction: 0.75,
        }
    }
}

/// Options of [`Planner`](super::Planner).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerOptions {
    /// Stop at the first certified iterate (Boolean) or run to convergence (Robust).
    pub mode: Mode,
    /// Multi-start count, ≥ 1: starts run in parallel, the best plan is kept.
    pub starts: usize,
    /// Seed of the multi-start perturbations (starts beyond the distinct routes).
    pub seed: u64,
    /// Threads of the local rayon pool; 0 lets rayon choose. Other than 1, the (drone, axis)
    /// blocks of a step QP on the dense IPM are also solved in parallel (on that pool, or on
    /// rayon's global one with a single start); 1 keeps a run on one thread.
    pub threads: usize,
    /// SQP iterations per start, over all stages.
    pub max_iterations: usize,
    /// Wall-clock budget of a whole `plan` call, set-up included (seconds in serde).
    #[serde(with = "seconds")]
    pub time_budget: Option<Duration>,
    /// When no start certifies, up to this many further starts run one after another until one
    /// does (default 8).
    pub retries: usize,
    /// No retry starts once this much time has passed (seconds in serde; `None`: no limit).
    #[serde(with = "seconds")]
    pub retry_time_limit: Option<Duration>,
    /// Stop the final stage when the QP's predicted increase of ρ̃ is below this (m).
    pub tolerance: f64,
    /// ... or when ‖d‖∞ is below this (m).
    pub step_tolerance: f64,
    /// Absolute tolerance of the final feasibility check.
    pub feasibility_tolerance: f64,
    /// Memory the planner may reserve (MB), checked against an estimate before any
    /// allocation (it grows with the square of the segment count up to 32 waypoints per
    /// drone and axis, linearly beyond).
    pub max_memory_mb: u64,
    /// Which smoothing the search climbs (the certificate is exact ρ(φ_s) > 0 either way).
    pub search: SearchSmoothing,
    /// Continuation on the sharpness k.
    pub continuation: ContinuationOptions,
    /// The SQP's ℓ∞ trust region.
    pub trust_region: TrustRegionOptions,
    /// Armijo backtracking along the QP step.
    pub line_search: LineSearchOptions,
    /// The damped BFGS Hessian model.
    pub hessian: HessianOptions,
    /// The QP solvers of the steps and of phase 1.
    pub qp: QpOptions,
    /// The initial guesses (routes, perturbations).
    pub guess: GuessOptions,
    /// The tie-breaker phase of an unweighted `minimize COST`.
    pub objective: ObjectiveOptions,
}

/// The tie-breaker phase of `minimize COST` (unweighted): after the search, the cost is
/// descended from the certified plan while exact ρ(φ_s) stays at or above
/// (1 − `slack`)·(its value at the certified plan).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectiveOptions {
    /// The fraction of the certified plan's ρ(φ_s) the tie-breaker may give up, in [0, 1).
    pub slack: f64,
    /// QP iterations of the tie-breaker.
    pub max_iterations: usize,
    /// Stop when a step's predicted decrease is below this fraction of the cost.
    pub tolerance: f64,
}

impl Default for ObjectiveOptions {
    fn default() -> Self {
        Self {
            slack: 0.5,
            max_iterations: 100,
            tolerance: 1e-6,
        }
    }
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
            retries: 8,
            retry_time_limit: Some(Duration::from_secs(30)),
            tolerance: 1e-4,
            step_tolerance: 1e-7,
            feasibility_tolerance: 1e-6,
            max_memory_mb: 2048,
            search: SearchSmoothing::Mission,
            continuation: ContinuationOptions::default(),
            trust_region: TrustRegionOptions::default(),
            line_search: LineSearchOptions::default(),
            hessian: HessianOptions::default(),
            qp: QpOptions::default(),
            guess: GuessOptions::default(),
            objective: ObjectiveOptions::default(),
        }
    }
}

/// The most starts one call accepts (each running start holds one worker's memory, not each
/// start, so this bounds time, not memory).
pub const MAX_STARTS: usize = 100_000;

impl PlannerOptions {
    /// Rejects values that cannot work, naming the field (`trust_region.shrink`, …).
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |name: &'static str, reason: String| Err(PlanError::InvalidOption { name, reason });
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                bad(name, format!("must be positive and finite, got {v}"))
            }
        };
        let open_unit = |name: &'static str, v: f64| {
            if v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                bad(name, format!("must lie in (0, 1), got {v}"))
            }
        };
        if self.starts == 0 || self.starts > MAX_STARTS {
            return bad("starts", format!("must be in 1..={MAX_STARTS}, got {}", self.starts));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "at least one iteration is needed".into());
        }
        for (name, d) in [
            ("time_budget", self.time_budget),
            ("retry_time_limit", self.retry_time_limit),
        ] {
            if d.is_some_and(|d| d.is_zero()) {
                return bad(name, "must be positive".into());
            }
        }
        if self.max_memory_mb == 0 {
            return bad("max_memory_mb", "must be positive".into());
        }
        positive("tolerance", self.tolerance)?;
        let ob = &self.objective;
        if !(ob.slack >= 0.0 && ob.slack < 1.0) {
            return bad("objective.slack", format!("must lie in [0, 1), got {}", ob.slack));
        }
        positive("objective.tolerance", ob.tolerance)?;
        positive("step_tolerance", self.step_tolerance)?;
        positive("feasibility_tolerance", self.feasibility_tolerance)?;
        let c = &self.continuation;
        if let Some(k) = c.k_start {
            positive("continuation.k_start", k)?;
        }
        if !(c.start_ratio.is_finite() && c.start_ratio >= 1.0) {
            return bad(
                "continuation.start_ratio",
                format!("must be finite and ≥ 1, got {}", c.start_ratio),
            );
        }
        if !(c.k_factor.is_finite() && c.k_factor > 1.0) {
            return bad(
                "continuation.k_factor",
                format!("must be finite and > 1, got {}", c.k_factor),
            );
        }
        positive("continuation.stage_tolerance", c.stage_tolerance)?;
        let t = &self.trust_region;
        positive("trust_region.initial", t.initial)?;
        positive("trust_region.max", t.max)?;
        positive("trust_region.min", t.min)?;
        if !(t.min <= t.initial && t.initial <= t.max) {
            return bad(
                "trust_region.initial",
                format!("must lie in [min, max] = [{}, {}], got {}", t.min, t.max, t.initial),
            );
        }
        if !(t.grow.is_finite() && t.grow > 1.0) {
            return bad("trust_region.grow", format!("must be finite and > 1, got {}", t.grow));
        }
        open_unit("trust_region.shrink", t.shrink)?;
        open_unit("trust_region.good_ratio", t.good_ratio)?;
        if !(t.boundary_fraction > 0.0 && t.boundary_fraction <= 1.0) {
            return bad(
                "trust_region.boundary_fraction",
                format!("must lie in (0, 1], got {}", t.boundary_fraction),
            );
        }
        let l = &self.line_search;
        open_unit("line_search.armijo", l.armijo)?;
        open_unit("line_search.factor", l.factor)?;
        if l.backtracks == 0 {
            return bad("line_search.backtracks", "at least one step length is needed".into());
        }
        let h = &self.hessian;
        positive("hessian.initial_scale", h.initial_scale)?;
        positive("hessian.first_scale_min", h.first_scale_min)?;
        positive("hessian.first_scale_max", h.first_scale_max)?;
        if h.first_scale_min > h.first_scale_max {
            return bad(
                "hessian.first_scale_min",
                format!("must not exceed first_scale_max = {}", h.first_scale_max),
            );
        }
        open_unit("hessian.damping", h.damping)?;
        let q = &self.qp;
        if q.max_iterations == 0 || q.projection_max_iterations == 0 {
            return bad("qp.max_iterations", "at least one iteration is needed".into());
        }
        positive("qp.tolerance", q.tolerance)?;
        positive("qp.guess_tolerance", q.guess_tolerance)?;
        open_unit("qp.step_fraction", q.step_fraction)?;
        let g = &self.guess;
        if !(g.perturbation.is_finite() && g.perturbation >= 0.0) {
            return bad(
                "guess.perturbation",
                format!("must be non-negative and finite, got {}", g.perturbation),
            );
        }
        if !(g.clearance.is_finite() && g.clearance >= 0.0) {
            return bad(
                "guess.clearance",
                format!("must be non-negative and finite, got {}", g.clearance),
            );
        }
        for (name, count) in [
            ("guess.max_choices", g.max_choices),
            ("guess.max_patrol_windows", g.max_patrol_windows),
            ("guess.grid_divisions", g.grid_divisions),
            ("guess.sequence_legs", g.sequence_legs),
            ("guess.sequence_first_legs", g.sequence_first_legs),
        ] {
            if count == 0 {
                return bad(name, "must be at least 1".into());
            }
        }
        if !(g.route_penalty.is_finite() && g.route_penalty > 1.0) {
            return bad(
                "guess.route_penalty",
                format!("must be finite and > 1, got {}", g.route_penalty),
            );
        }
        if !(g.window_margin.is_finite() && g.window_margin >= 0.0) {
            return bad(
                "guess.window_margin",
                format!("must be non-negative and finite, got {}", g.window_margin),
            );
        }
        positive("guess.deconflict_period", g.deconflict_period)?;
        positive("guess.sequence_k", g.sequence_k)?;
        for (name, v) in [
            ("guess.target_spread", g.target_spread),
            ("guess.cruise_fraction", g.cruise_fraction),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(name, format!("must lie in [0, 1], got {v}"));
            }
        }
        Ok(())
    }
}

/// `Option<Duration>` as a number of seconds (or null).
mod seconds {
    use std::time::Duration;

    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub(super) fn serialize<S: Serializer>(d: &Option<Duration>, s: S) -> Result<S::Ok, S::Error> {
        match d {
            Some(d) => s.serialize_some(&d.as_secs_f64()),
            None => s.serialize_none(),
        }
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Duration>, D::Error> {
        match Option::<f64>::deserialize(d)? {
            None => Ok(None),
            Some(v) => Duration::try_from_secs_f64(v)
                .map(Some)
                .map_err(|_| D::Error::custom(format!("expected a non-negative number of seconds, got {v}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_document_keeps_defaults_and_unknown_fields_are_errors() {
        let o: PlannerOptions =
            serde_json::from_str(r#"{"mode": "boolean", "time_budget": 2.5, "trust_region": {"shrink": 0.5}}"#)
                .unwrap();
        assert_eq!(o.mode, Mode::Boolean);
        assert_eq!(o.time_budget, Some(Duration::from_millis(2500)));
        assert_eq!(o.trust_region.shrink, 0.5);
        assert_eq!(o.trust_region.grow, TrustRegionOptions::default().grow);
        assert_eq!(o.line_search, LineSearchOptions::default());
        o.validate().unwrap();
        assert!(serde_json::from_str::<PlannerOptions>(r#"{"trust_radius": 1}"#).is_err());
        assert!(serde_json::from_str::<PlannerOptions>(r#"{"time_budget": -1}"#).is_err());
        let round: PlannerOptions = serde_json::from_str(&serde_json::to_string(&o).unwrap()).unwrap();
        assert_eq!(round, o);
    }

    #[test]
    fn validation_names_the_field() {
        let name = |o: PlannerOptions| match o.validate() {
            Err(PlanError::InvalidOption { name, .. }) => name,
            other => panic!("{other:?}"),
        };
        let mut o = PlannerOptions::default();
        o.trust_region.shrink = 1.5;
        assert_eq!(name(o), "trust_region.shrink");
        let mut o = PlannerOptions::default();
        o.line_search.backtracks = 0;
        assert_eq!(name(o), "line_search.backtracks");
        let mut o = PlannerOptions::default();
        o.continuation.k_factor = 1.0;
        assert_eq!(name(o), "continuation.k_factor");
        let mut o = PlannerOptions::default();
        o.hessian.first_scale_min = 1e5;
        assert_eq!(name(o), "hessian.first_scale_min");
        let o = PlannerOptions {
            starts: MAX_STARTS + 1,
            ..PlannerOptions::default()
        };
        assert_eq!(name(o), "starts");
        PlannerOptions::default().validate().unwrap();
    }

    #[test]
    fn the_initialiser_and_step_fraction_fields_are_validated_by_name() {
        let name = |o: PlannerOptions| match o.validate() {
            Err(PlanError::InvalidOption { name, .. }) => name,
            other => panic!("{other:?}"),
        };
        let guess = |edit: fn(&mut GuessOptions)| {
            let mut o = PlannerOptions::default();
            edit(&mut o.guess);
            name(o)
        };
        assert_eq!(guess(|g| g.max_choices = 0), "guess.max_choices");
        assert_eq!(guess(|g| g.max_patrol_windows = 0), "guess.max_patrol_windows");
        assert_eq!(guess(|g| g.grid_divisions = 0), "guess.grid_divisions");
        assert_eq!(guess(|g| g.route_penalty = 1.0), "guess.route_penalty");
        assert_eq!(guess(|g| g.window_margin = -0.1), "guess.window_margin");
        assert_eq!(guess(|g| g.deconflict_period = 0.0), "guess.deconflict_period");
        assert_eq!(guess(|g| g.sequence_legs = 0), "guess.sequence_legs");
        assert_eq!(guess(|g| g.sequence_first_legs = 0), "guess.sequence_first_legs");
        assert_eq!(guess(|g| g.sequence_k = f64::NAN), "guess.sequence_k");
        assert_eq!(guess(|g| g.target_spread = 1.5), "guess.target_spread");
        assert_eq!(guess(|g| g.cruise_fraction = f64::NAN), "guess.cruise_fraction");
        let mut o = PlannerOptions::default();
        o.qp.step_fraction = 1.0;
        assert_eq!(name(o), "qp.step_fraction");
        let o: PlannerOptions =
            serde_json::from_str(r#"{"guess": {"grid_divisions": 9}, "qp": {"step_fraction": 0.95}}"#).unwrap();
        assert_eq!((o.guess.grid_divisions, o.qp.step_fraction), (9, 0.95));
        assert_eq!(o.guess.max_choices, GuessOptions::default().max_choices);
        o.validate().unwrap();
    }
}
