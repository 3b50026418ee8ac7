//! What the runtime knows about a compiled mission: plain data, no formula.
//!
//! Both the reference evaluator (in the compiler) and generated code hand this to the planner,
//! the verifier and the exporters, so it is the one place where drone names, dynamic bounds,
//! the world box and the sampling grid are defined for the runtime.

use serde::{Deserialize, Serialize};

/// How the minimum-jerk generator joins consecutive waypoints (paper §IV-A).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// v = a = 0 at every waypoint: straight-line segments.
    StopAndGo,
    /// a = 0 at every waypoint, the end velocity is the jerk-optimal one.
    FreeVelocity,
}

impl Motion {
    pub fn as_str(self) -> &'static str {
        match self {
            Motion::StopAndGo => "stop_and_go",
            Motion::FreeVelocity => "free_velocity",
        }
    }
}

/// An axis-aligned box `[lo, hi]` in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl Aabb {
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| self.lo[a] <= p[a] && p[a] <= self.hi[a])
    }
}

/// One drone of the fleet, with the per-axis bounds its splines must respect.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DroneInfo {
    /// The name the checker prints, e.g. `drones[3]`.
    pub name: String,
    /// Per-axis speed bound v̄ (m/s): |v_a(t)| ≤ vmax[a] for all t.
    pub vmax: [f64; 3],
    /// Per-axis acceleration bound ā (m/s²).
    pub amax: [f64; 3],
    /// Optional start position declared in the mission (examples only).
    pub start: Option<[f64; 3]>,
}

/// Which smooth max/min the smooth robustness uses (`semantics.md` §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SmoothingKind {
    /// Negation normal form, SMIN for min and log-mean-exp for max: smooth ≤ exact.
    Sound,
    /// The paper's plain log-sum-exp for max and its dual for min: two-sided error.
    LogSumExp,
}

/// The smoothing of a mission and its error bound as a function of the sharpness k.
///
/// The bounds scale as 1/k, so they are stored as path sums: with sharpness k,
/// ρ − lower_path/k ≤ ρ̃ ≤ ρ + upper_path/k.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmoothingInfo {
    pub kind: SmoothingKind,
    /// The sharpness the mission asks for (the last stage of continuation).
    pub k: f64,
    pub lower_path: f64,
    pub upper_path: f64,
}

impl SmoothingInfo {
    /// Under-approximation bound L at sharpness `k`.
    pub fn lower_bound(&self, k: f64) -> f64 {
        self.lower_path / k
    }
    /// Over-approximation bound U at sharpness `k` (0 in sound mode).
    pub fn upper_bound(&self, k: f64) -> f64 {
        self.upper_path / k
    }
    /// The smallest smooth value that certifies exact robustness > 0 at sharpness `k`.
    pub fn certificate_threshold(&self, k: f64) -> f64 {
        match self.kind {
            SmoothingKind::Sound => 0.0,
            SmoothingKind::LogSumExp => self.upper_bound(k),
        }
    }
}

/// A region of space. Polytope rows are as written (not normalised): `normal · p ≤ offset`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    Box(Aabb),
    Ball { center: [f64; 3], radius: f64 },
    Polytope { normals: Vec<[f64; 3]>, offsets: Vec<f64> },
}

impl Shape {
    /// Closed membership test.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        match self {
            Shape::Box(b) => b.contains(p),
            Shape::Ball { center, radius } => {
                let d2: f64 = (0..3).map(|a| (p[a] - center[a]).powi(2)).sum();
                d2 <= radius * radius
            }
            Shape::Polytope { normals, offsets } => normals
                .iter()
                .zip(offsets)
                .all(|(n, b)| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] <= *b),
        }
    }
}

/// A region the mission names (random starts are drawn outside all of them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionInfo {
    pub name: String,
    pub shape: Shape,
}

/// Everything the runtime needs about a mission besides its formula.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionInfo {
    pub name: String,
    pub drones: Vec<DroneInfo>,
    pub world: Aabb,
    /// Tf, seconds between waypoints.
    pub waypoint_period: f64,
    /// dt', seconds between samples; divides Tf.
    pub sample_period: f64,
    /// N, the number of spline segments; the plan lasts N·Tf.
    pub segments: usize,
    pub motion: Motion,
    /// Whether any predicate reads velocities (then samples carry them).
    pub uses_velocity: bool,
    pub smoothing: SmoothingInfo,
    pub regions: Vec<RegionInfo>,
    /// The largest separation bound between two drones in the formula (0 if none).
    pub max_separation: f64,
    /// Whether the plan must end at rest (v_N = 0).
    pub terminal_velocity_zero: bool,
    /// What the formula asks of each drone, for the planner's initialiser (empty when the
    /// producer predates it: the planner then guesses from the region list alone).
    #[serde(default)]
    pub structure: crate::structure::MissionStructure,
}

impl MissionInfo {
    /// H = Tf/dt', samples per segment.
    pub fn samples_per_segment(&self) -> usize {
        (self.waypoint_period / self.sample_period).round() as usize
    }
    /// N·H + 1: samples per drone, t = 0 included.
    pub fn samples(&self) -> usize {
        self.segments * self.samples_per_segment() + 1
    }
    pub fn horizon(&self) -> f64 {
        self.segments as f64 * self.waypoint_period
    }
}
