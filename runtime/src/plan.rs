//! The plan file, `PLAN.json`: what `stlc plan -o` writes and every consumer (export, flight,
//! simulator, scripts) reads. The format is documented for users in `docs/plan-format.md`.
//!
//! A [`Plan`] is plain data: the mission it was planned for (name, parameters, a hash of the
//! elaborated mission text), the sampling grid, the world box, every drone's bounds, waypoints
//! and quintic pieces, and how good the plan is (robustness, status). [`Plan::from_json`]
//! validates everything a consumer relies on — finite numbers, positive durations, C² joints,
//! pieces that cover the horizon — and names the offending key in every error, so a corrupted
//! or hand-edited file never reaches a drone.
//!
//! # Versioning
//!
//! `schema` is [`SCHEMA`]. Additions that old readers may ignore (a new key) keep the number;
//! anything that changes the meaning of an existing key bumps it, and readers reject schemas
//! they do not know. Unknown keys are ignored, so files from a newer stlc with only additions
//! still read.

// Axis loops index several per-axis arrays at once; an index reads better than zips there.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::mission::{Aabb, Cost, Guarantee, Motion};
use crate::trace::Trace;
use crate::trajectory::{Piece, State, Trajectory, TrajectoryError};

/// The version of the plan format this runtime writes and reads.
pub const SCHEMA: u32 = 1;

/// The stlc release that wrote a plan (the workspace shares one version).
pub const STLC_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Relative tolerance of the joint and waypoint checks: a piece must end where the next one
/// starts, in position, velocity and acceleration, to this fraction of the values (plus the
/// same absolute amount).
pub(crate) const JOINT_TOLERANCE: f64 = 1e-6;

/// The identity of a mission's elaborated text (the formula over named drones that
/// `stlc check --emit ast` prints): 64-bit FNV-1a of its UTF-8 bytes, as `fnv1a64:` and 16
/// lower-case hex digits. It tells whether a plan was made for the mission at hand; it is not a
/// cryptographic hash.
pub fn mission_hash(elaborated: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in elaborated.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// What the optimisation aimed for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Maximise ρ̃ to convergence.
    Robust,
    /// Stop at the first iterate whose exact ρ(φ_s) is positive: the continuous-time certificate.
    Boolean,
}

/// Why a planner run ended.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Status {
    /// The predicted decrease (or the step) fell below tolerance at the final k: a KKT point.
    Converged,
    /// Boolean mode: the certificate holds.
    Certified,
    /// The line search failed with a trust region at its minimum: no progress possible.
    Stalled,
    /// The iteration budget ran out.
    MaxIterations,
    /// The time budget ran out.
    TimeBudget,
    /// A start with a lower index certified first (Boolean multi-start only).
    Cancelled,
    /// The caller cancelled the run (the planner's `Control::cancel`, e.g. on Ctrl-C): the
    /// plan is the best feasible iterate reached so far.
    Interrupted,
    /// The QP (the planner's interior-point blocks) failed twice in a row, even after a
    /// Hessian reset.
    QpFailure {
        /// The QP solver's failure, as its message.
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

/// The units of every number in a plan. Fixed: the key is there so a reader never guesses.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Units {
    pub(crate) length: String,
    pub(crate) time: String,
    pub(crate) velocity: String,
    pub(crate) acceleration: String,
}

impl Default for Units {
    fn default() -> Self {
        Self {
            length: "m".into(),
            time: "s".into(),
            velocity: "m/s".into(),
            acceleration: "m/s^2".into(),
        }
    }
}

/// How the piece coefficients are to be read. Fixed, like [`Units`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PolynomialConvention {
    /// `monomial`: p(τ) = Σᵢ cᵢ τⁱ.
    pub(crate) basis: String,
    /// `ascending`: c₀ (the constant term) first.
    pub(crate) order: String,
    /// `local`: τ runs from 0 to the piece's duration; pieces play back to back from t = 0.
    pub(crate) time: String,
    /// Coefficients per axis (degree + 1).
    pub(crate) coefficients: usize,
}

impl Default for PolynomialConvention {
    fn default() -> Self {
        Self {
            basis: "monomial".into(),
            order: "ascending".into(),
            time: "local".into(),
            coefficients: 6,
        }
    }
}

/// One quintic piece: per axis the coefficients c₀…c₅ of local time, ascending powers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PiecePlan {
    /// Length of the piece in seconds.
    pub duration: f64,
    /// x(τ) coefficients c₀…c₅.
    pub x: [f64; 6],
    /// y(τ) coefficients.
    pub y: [f64; 6],
    /// z(τ) coefficients.
    pub z: [f64; 6],
}

impl PiecePlan {
    /// The piece's coefficients as written to the file.
    pub fn from_piece(p: &Piece) -> Self {
        Self {
            duration: p.duration,
            x: p.coeffs[0],
            y: p.coeffs[1],
            z: p.coeffs[2],
        }
    }
    /// The runtime piece these coefficients describe.
    pub fn to_piece(&self) -> Piece {
        Piece {
            duration: self.duration,
            coeffs: [self.x, self.y, self.z],
        }
    }
}

/// One drone's part of a plan: limits, waypoints, velocities and polynomial pieces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DronePlan {
    /// The drone's name in the mission.
    pub name: String,
    /// Per-axis speed bound v̄ the plan respects (m/s).
    pub vmax: [f64; 3],
    /// Per-axis acceleration bound ā (m/s²).
    pub amax: [f64; 3],
    /// Euclidean speed bound ‖v(t)‖₂ ≤ speed the plan respects (m/s), if the mission has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Euclidean acceleration bound ‖a(t)‖₂ ≤ accel (m/s²), if the mission has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel: Option<f64>,
    /// The fixed altitude of a planar drone (m): z(t) = altitude on the whole plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude: Option<f64>,
    /// p₀, the start position.
    pub start: [f64; 3],
    /// v₀, the start velocity.
    pub start_velocity: [f64; 3],
    /// p₀ … p_N, the start included.
    pub waypoints: Vec<[f64; 3]>,
    /// v₀ … v_N (zero for stop-and-go).
    pub velocities: Vec<[f64; 3]>,
    /// The trajectory as N quintic pieces, one per segment.
    pub pieces: Vec<PiecePlan>,
    /// The smallest slack over this drone's inequality rows and cones, in the row's own unit:
    /// how close the plan comes to its dynamic limits.
    pub min_slack: f64,
}

impl DronePlan {
    /// The pieces as a trajectory (validated plans always give one).
    pub fn trajectory(&self) -> Result<Trajectory, TrajectoryError> {
        Trajectory::new(self.pieces.iter().map(PiecePlan::to_piece).collect())
    }
}

/// The robustness figures of a plan, smooth and exact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Robustness {
    /// ρ̃(φ_s) at the mission's final k.
    pub smooth: f64,
    /// Exact ρ(φ) on the dt' samples.
    pub sampled: f64,
    /// Exact ρ(φ_s).
    pub strict: f64,
    /// `sampled > 0`: φ holds at the samples.
    pub satisfied: bool,
    /// `strict > 0`: the sampled strictified formula holds, so φ holds in continuous time (with
    /// the plan's `guarantee` `samples`, φ_s = φ: at the samples only); the smooth value only
    /// steers the search.
    pub certified: bool,
    /// The certificate threshold at the final k (0 in sound mode).
    pub threshold: f64,
    /// The final sharpness.
    pub k: f64,
    /// A certified lower bound on the continuous-time robustness ρ^c(φ) of the pieces, from
    /// the dense-time verification (`stlc plan` runs it unless `--no-verify`); `null` when it
    /// did not run or could not bound anything.
    #[serde(default)]
    pub continuous_lower_bound: Option<f64>,
}

/// The outcome of the dense-time verification of a plan's pieces against φ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// `satisfied`, `violated` or `undecided` (robustness zero up to rounding).
    pub verdict: String,
    /// The cell of the robustness bound's grid, s.
    pub grid_cell: f64,
    /// Where the pieces first break φ, when they do.
    #[serde(default)]
    pub first_violation: Option<FirstViolation>,
}

/// The first violating instant of a plan, the subformula failing there and its drones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FirstViolation {
    /// The first violating instant, seconds.
    pub time: f64,
    /// The subformula that fails there.
    pub subformula: String,
    /// The drones it reads, by name.
    pub drones: Vec<String>,
    /// The 1-based top-level conjunct of the mission's formula.
    pub conjunct: usize,
}

/// A feasible plan, whatever its robustness: `status` and `robustness` say how good it is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// [`SCHEMA`] when written by this runtime.
    pub schema: u32,
    /// The stlc release that wrote the plan.
    pub stlc_version: String,
    /// The mission's name.
    pub mission: String,
    /// [`mission_hash`] of the elaborated mission; `null` when the planner ran without the
    /// mission text (generated code called directly).
    #[serde(default)]
    pub mission_hash: Option<String>,
    /// The mission file the plan was made from, as given on the command line.
    #[serde(default)]
    pub mission_file: Option<String>,
    /// The mission's parameters (after `--set`); `null` when the caller set none.
    pub params: serde_json::Value,
    /// Robust or Boolean planning.
    pub mode: Mode,
    /// Stop-and-go or free-velocity waypoints.
    pub motion: Motion,
    /// Tf, seconds.
    pub waypoint_period: f64,
    /// dt', seconds.
    pub sample_period: f64,
    /// The plan's duration N·Tf, s: every drone's pieces cover [0, horizon].
    pub horizon: f64,
    /// The units of every number in the file.
    pub units: Units,
    /// How the piece coefficients are to be read.
    pub polynomial: PolynomialConvention,
    /// The mission's world box.
    pub world: Aabb,
    /// Every drone's plan, in mission order.
    pub drones: Vec<DronePlan>,
    /// What `robustness.certified` means: `continuous` (φ holds in continuous time) or
    /// `samples` (the mission's `guarantee = samples`: φ holds at the samples only, nothing is
    /// claimed between them). Absent in files from before the key: `continuous`.
    #[serde(default)]
    pub guarantee: Guarantee,
    /// The robustness of the plan at the end of the run.
    pub robustness: Robustness,
    /// The mission's secondary objective (`minimize`) and its value on this plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<PlanObjective>,
    /// Wall-clock time of the whole planner call (phase 1, all starts, evaluation).
    pub solve_time_s: f64,
    /// SQP iterations of the kept start.
    pub iterations: usize,
    /// Why the planner stopped.
    pub status: Status,
    /// Which start was kept, of how many (retries included).
    pub start_index: usize,
    /// How many starts were tried.
    pub starts: usize,
    /// How many of `starts` were retries, run one after another once the parallel starts had
    /// not certified (0 in plans from before the key existed).
    #[serde(default)]
    pub retries: usize,
    /// Why the plan is not certified, when it is not.
    pub reason: Option<String>,
    /// Whether the dense-time verification found the pieces to satisfy φ; `null` when it did
    /// not run.
    #[serde(default)]
    pub verified: Option<bool>,
    /// The verification's verdict and first violation, when it ran.
    #[serde(default)]
    pub verification: Option<Verification>,
    /// When not certified: a proof that no plan exists from these starts (a required region
    /// beyond the speed bound's reach), if the planner's cheap bound finds one. `None` then
    /// means the search gave up, not that the mission is infeasible.
    #[serde(default)]
    pub unreachable: Option<Unreachable>,
    /// The decision vector (layout in [`crate::trajectory`]), for warm starts; not written.
    #[serde(skip)]
    pub decision: Vec<f64>,
}

/// The value of the mission's secondary objective on a plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanObjective {
    /// What is minimised.
    pub cost: Cost,
    /// `None`: a tie-breaker among certified plans; otherwise the weight against robustness.
    pub weight: Option<f64>,
    /// The cost of this plan's pieces, integrated exactly (unit: [`Cost::unit`]).
    pub value: f64,
}

/// Why no plan can satisfy the mission: a region the formula requires a drone to be in by
/// time `by` lies farther from its start, along `axis`, than the drone's speed bound lets it
/// fly in that time (the planner's reachability bound computes it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Unreachable {
    /// The drone's name.
    pub drone: String,
    /// The region's name when the mission names it.
    pub region: Option<String>,
    /// The latest time by which the drone must be inside (s).
    pub by: f64,
    /// The axis (0 = x) and the distance to the region along it (m).
    pub axis: usize,
    /// The distance to the region along `axis`, m.
    pub distance: f64,
    /// The farthest the drone can fly along the axis by then (m): v̄_axis · by, or with
    /// stop-and-go motion the sum of the per-segment step bounds σ (about v̄_axis · by / 1.875).
    pub reach: f64,
    /// Whether `reach` is the stop-and-go bound (the drone rests at every waypoint).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stop_and_go: bool,
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let region = self
            .region
            .as_deref()
            .map(|r| format!("`{r}`"))
            .unwrap_or("a region".into());
        let bound = if self.stop_and_go {
            "stopping at every waypoint (stop_and_go), at most"
        } else {
            "at most v̄·t ="
        };
        write!(
            f,
            "{} must be in {region} by t = {} s, but it starts {:.3} m from it along {} and can fly {bound} {:.3} m",
            self.drone,
            self.by,
            self.distance,
            AXES.get(self.axis).unwrap_or(&"?"),
            self.reach
        )
    }
}

/// A plan file that cannot be used. Every variant names where: a JSON line and column, or the
/// key path (`drones[1].pieces[3].duration`).
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum PlanFileError {
    /// The file is not valid JSON.
    #[error("line {line}, column {column}: {message}")]
    Syntax {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde_json's message.
        message: String,
    },
    /// A JSON value of the wrong type or shape at a key path.
    #[error("`{path}`: {message} (line {line}, column {column})")]
    Shape {
        /// The key path, e.g. `drones[1].pieces[3]`.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What was expected.
        message: String,
    },
    /// A schema version this stlc does not read.
    #[error("`schema`: this stlc reads plan schema {SCHEMA}, the file has {found}{}", if *found > SCHEMA { " (written by a newer stlc)" } else { "" })]
    Schema {
        /// The file's `schema`.
        found: u32,
    },
    /// A value that parses but breaks a rule (lengths, finiteness, continuity).
    #[error("`{path}`: {message}")]
    Invalid {
        /// The key path.
        path: String,
        /// Which rule and how.
        message: String,
    },
}

fn invalid(path: impl Into<String>, message: impl Into<String>) -> PlanFileError {
    PlanFileError::Invalid {
        path: path.into(),
        message: message.into(),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= JOINT_TOLERANCE * (1.0 + a.abs().max(b.abs()))
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// serde_json's message without the " at line L column C" it appends: the error variants
/// carry the position themselves, and printed both it read twice.
fn bare_message(e: &serde_json::Error) -> String {
    let message = e.to_string();
    let position = format!(" at line {} column {}", e.line(), e.column());
    match message.strip_suffix(&position) {
        Some(bare) => bare.to_string(),
        None => message,
    }
}

impl Plan {
    /// Whether the plan carries the continuous-time certificate.
    pub fn certified(&self) -> bool {
        self.robustness.certified
    }

    /// Reads and validates a plan (`Plan::validate`).
    pub fn from_json(text: &str) -> Result<Self, PlanFileError> {
        // The schema first, so a future format gets the schema message rather than a shape error.
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| PlanFileError::Syntax {
            line: e.line(),
            column: e.column(),
            message: bare_message(&e),
        })?;
        let Some(object) = value.as_object() else {
            return Err(invalid("", "a plan is a JSON object"));
        };
        match object.get("schema").map(|s| s.as_u64()) {
            None => {
                return Err(invalid(
                    "schema",
                    "missing: not a versioned stlc plan (plans from before schema 1 must be re-planned)",
                ));
            }
            Some(Some(found)) if found == u64::from(SCHEMA) => {}
            Some(Some(found)) => {
                return Err(PlanFileError::Schema {
                    found: u32::try_from(found).unwrap_or(u32::MAX),
                });
            }
            Some(None) => return Err(invalid("schema", "must be a non-negative integer")),
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let plan: Plan = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            PlanFileError::Shape {
                path,
                line: inner.line(),
                column: inner.column(),
                message: bare_message(&inner),
            }
        })?;
        plan.validate()?;
        Ok(plan)
    }

    /// Pretty JSON, one trailing newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a plan always serialises") + "\n"
    }

    /// Checks what consumers rely on: known conventions, finite numbers, a sampling grid,
    /// positive durations, pieces that start at the start, join with C² continuity, pass
    /// through the waypoints and cover `[0, horizon]` for every drone.
    pub(crate) fn validate(&self) -> Result<(), PlanFileError> {
        if self.schema != SCHEMA {
            return Err(PlanFileError::Schema { found: self.schema });
        }
        if self.units != Units::default() {
            return Err(invalid(
                "units",
                format!("this stlc writes and reads {:?}", Units::default()),
            ));
        }
        if self.polynomial != PolynomialConvention::default() {
            return Err(invalid(
                "polynomial",
                format!("this stlc writes and reads {:?}", PolynomialConvention::default()),
            ));
        }
        let positive = |path: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(path, format!("must be positive and finite, got {v}")))
            }
        };
        positive("waypoint_period", self.waypoint_period)?;
        positive("sample_period", self.sample_period)?;
        positive("horizon", self.horizon)?;
        let ratio = self.waypoint_period / self.sample_period;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) || ratio.round() < 1.0 {
            return Err(invalid(
                "sample_period",
                format!(
                    "{} s does not divide the waypoint period {} s",
                    self.sample_period, self.waypoint_period
                ),
            ));
        }
        for a in 0..3 {
            if !(self.world.lo[a].is_finite() && self.world.hi[a].is_finite() && self.world.lo[a] <= self.world.hi[a]) {
                return Err(invalid(
                    format!("world.{}", AXES[a]),
                    format!("[{}, {}] is not a finite interval", self.world.lo[a], self.world.hi[a]),
                ));
            }
        }
        let r = &self.robustness;
        for (name, v) in [
            ("smooth", r.smooth),
            ("sampled", r.sampled),
            ("strict", r.strict),
            ("threshold", r.threshold),
            ("k", r.k),
        ] {
            if !v.is_finite() {
                return Err(invalid(
                    format!("robustness.{name}"),
                    format!("must be finite, got {v}"),
                ));
            }
        }
        if self.drones.is_empty() {
            return Err(invalid("drones", "a plan needs at least one drone"));
        }
        for (d, drone) in self.drones.iter().enumerate() {
            self.validate_drone(d, drone)?;
        }
        if self.retries > self.starts {
            return Err(invalid(
                "retries",
                format!(
                    "{} retries, but the plan counts {} starts in all",
                    self.retries, self.starts
                ),
            ));
        }
        if let Some(proof) = &self.unreachable {
            self.validate_unreachable(proof)?;
        }
        Ok(())
    }

    /// A proof of infeasibility must be one: about a drone of the plan, on a real axis, with a
    /// distance beyond the reach, and only on a plan that is not certified.
    fn validate_unreachable(&self, proof: &Unreachable) -> Result<(), PlanFileError> {
        if self.robustness.certified {
            return Err(invalid(
                "unreachable",
                "a certified plan cannot carry a proof that the mission is infeasible",
            ));
        }
        if !self.drones.iter().any(|d| d.name == proof.drone) {
            return Err(invalid(
                "unreachable.drone",
                format!("`{}` is not a drone of the plan", proof.drone),
            ));
        }
        if proof.axis >= 3 {
            return Err(invalid(
                "unreachable.axis",
                format!("must be 0, 1 or 2 (x, y, z), got {}", proof.axis),
            ));
        }
        for (name, v) in [("by", proof.by), ("distance", proof.distance), ("reach", proof.reach)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(
                    format!("unreachable.{name}"),
                    format!("must be non-negative and finite, got {v}"),
                ));
            }
        }
        if proof.distance <= proof.reach {
            return Err(invalid(
                "unreachable.distance",
                format!(
                    "{} m is within the reach of {} m: not a proof of infeasibility",
                    proof.distance, proof.reach
                ),
            ));
        }
        Ok(())
    }

    fn validate_drone(&self, d: usize, drone: &DronePlan) -> Result<(), PlanFileError> {
        let at = |key: &str| format!("drones[{d}].{key}");
        if drone.name.is_empty() {
            return Err(invalid(at("name"), "empty drone name"));
        }
        if let Some(first) = self.drones[..d].iter().position(|o| o.name == drone.name) {
            return Err(invalid(
                at("name"),
                format!("`{}` is also the name of drones[{first}]", drone.name),
            ));
        }
        for (key, v) in [("vmax", drone.vmax), ("amax", drone.amax)] {
            for (a, x) in v.iter().enumerate() {
                if !(x.is_finite() && *x > 0.0) {
                    return Err(invalid(
                        format!("{}[{a}]", at(key)),
                        format!("must be positive and finite, got {x}"),
                    ));
                }
            }
        }
        let finite3 = |path: String, p: &[f64; 3]| match p.iter().position(|x| !x.is_finite()) {
            Some(a) => Err(invalid(format!("{path}[{a}]"), "not finite")),
            None => Ok(()),
        };
        finite3(at("start"), &drone.start)?;
        finite3(at("start_velocity"), &drone.start_velocity)?;
        if !drone.min_slack.is_finite() {
            return Err(invalid(
                at("min_slack"),
                format!("must be finite, got {}", drone.min_slack),
            ));
        }
        let n = drone.pieces.len();
        if n == 0 {
            return Err(invalid(at("pieces"), "no pieces"));
        }
        for (key, list) in [("waypoints", &drone.waypoints), ("velocities", &drone.velocities)] {
            if list.len() != n + 1 {
                return Err(invalid(
                    at(key),
                    format!(
                        "{n} pieces need {} entries (the start included), found {}",
                        n + 1,
                        list.len()
                    ),
                ));
            }
            for (k, p) in list.iter().enumerate() {
                finite3(format!("{}[{k}]", at(key)), p)?;
            }
        }
        let mut total = 0.0;
        let mut prev: Option<State> = None;
        for (k, p) in drone.pieces.iter().enumerate() {
            let piece_at = |key: &str| format!("drones[{d}].pieces[{k}].{key}");
            if !(p.duration.is_finite() && p.duration > 0.0) {
                return Err(invalid(
                    piece_at("duration"),
                    format!("must be positive and finite, got {}", p.duration),
                ));
            }
            for (a, c) in [&p.x, &p.y, &p.z].into_iter().enumerate() {
                if let Some(i) = c.iter().position(|v| !v.is_finite()) {
                    return Err(invalid(format!("{}[{i}]", piece_at(AXES[a])), "not finite"));
                }
            }
            total += p.duration;
            let piece = p.to_piece();
            let start = piece.eval(0.0);
            match prev {
                None => {
                    for a in 0..3 {
                        if !close(start.pos[a], drone.start[a]) || !close(start.vel[a], drone.start_velocity[a]) {
                            return Err(invalid(
                                piece_at(AXES[a]),
                                format!(
                                    "the first piece starts at {} m, {} m/s, not at the drone's start {} m, {} m/s",
                                    start.pos[a], start.vel[a], drone.start[a], drone.start_velocity[a]
                                ),
                            ));
                        }
                    }
                }
                Some(end) => {
                    for a in 0..3 {
                        for (what, x, y) in [
                            ("position", end.pos[a], start.pos[a]),
                            ("velocity", end.vel[a], start.vel[a]),
                            ("acceleration", end.acc[a], start.acc[a]),
                        ] {
                            if !close(x, y) {
                                return Err(invalid(
                                    piece_at(AXES[a]),
                                    format!("not C² at the joint with piece {}: {what} jumps from {x} to {y}", k - 1),
                                ));
                            }
                        }
                    }
                }
            }
            let end = piece.eval(p.duration);
            for a in 0..3 {
                if !close(end.pos[a], drone.waypoints[k + 1][a]) || !close(end.vel[a], drone.velocities[k + 1][a]) {
                    return Err(invalid(
                        format!("drones[{d}].waypoints[{}][{a}]", k + 1),
                        format!(
                            "piece {k} ends at {} m, {} m/s; the waypoint says {} m, {} m/s",
                            end.pos[a],
                            end.vel[a],
                            drone.waypoints[k + 1][a],
                            drone.velocities[k + 1][a]
                        ),
                    ));
                }
            }
            prev = Some(end);
        }
        for a in 0..3 {
            if !close(drone.waypoints[0][a], drone.start[a]) || !close(drone.velocities[0][a], drone.start_velocity[a])
            {
                return Err(invalid(
                    format!("drones[{d}].waypoints[0][{a}]"),
                    "the first waypoint must be the start",
                ));
            }
        }
        if (total - self.horizon).abs() > 1e-9 * self.horizon.max(1.0) {
            return Err(invalid(
                at("pieces"),
                format!("the pieces last {total} s, the horizon is {} s", self.horizon),
            ));
        }
        Ok(())
    }

    /// Drone names in plan order.
    pub fn drone_names(&self) -> Vec<String> {
        self.drones.iter().map(|d| d.name.clone()).collect()
    }

    /// Every drone's trajectory, in plan order.
    pub fn trajectories(&self) -> Result<Vec<Trajectory>, TrajectoryError> {
        self.drones.iter().map(DronePlan::trajectory).collect()
    }

    /// Position, velocity, acceleration and jerk of every drone at time `t` ∈ [0, horizon].
    pub fn sample(&self, t: f64) -> Result<Vec<State>, TrajectoryError> {
        self.drones.iter().map(|d| d.trajectory()?.eval(t)).collect()
    }

    /// The number of samples at `period` over the horizon, t = 0 and t = horizon included.
    pub(crate) fn sample_count(&self, period: f64) -> Result<usize, TrajectoryError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(TrajectoryError::NonPositivePeriod {
                name: "sample period",
                value: period,
            });
        }
        // Round so that a period dividing the horizon lands exactly on it.
        Ok((self.horizon / period + 1e-9).floor() as usize + 1)
    }

    /// The plan sampled every `period` seconds from t = 0 to the horizon, in the trace layout
    /// `stlc eval` reads: positions, and velocities when `velocity`.
    pub fn sample_trace(&self, period: f64, velocity: bool) -> Result<Trace, TrajectoryError> {
        let samples = self.sample_count(period)?;
        let layout = crate::spec::SampleLayout {
            drones: self.drones.len(),
            samples,
        };
        let mut pos = vec![0.0; layout.len()];
        let mut vel = if velocity { vec![0.0; layout.len()] } else { Vec::new() };
        for (d, traj) in self.trajectories()?.iter().enumerate() {
            for i in 0..samples {
                let s = traj.eval(i as f64 * period)?;
                for a in 0..3 {
                    pos[layout.index(d, i, a)] = s.pos[a];
                    if velocity {
                        vel[layout.index(d, i, a)] = s.vel[a];
                    }
                }
            }
        }
        Ok(Trace {
            layout,
            sample_period: period,
            pos,
            vel,
        })
    }
}
