//! What the runtime knows about a compiled mission: plain data, no formula.
//!
//! Both the reference evaluator (in the compiler) and generated code hand this to the planner,
//! the verifier and the exporters, so it is the one place where drone names, dynamic bounds,
//! the world box and the sampling grid are defined for the runtime.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The interface version of the code `stlc` generates against this runtime: the names, the
/// [`MissionInfo`] constructor and the [`crate::kernels`] it calls. Generated code asserts at
/// compile time that the runtime it is built with has the version it was generated for, so a
/// runtime and a generator that disagree fail with a message naming both versions instead of
/// an unresolved name or a missing struct field. Bumped whenever any of these changes.
pub const GENERATED_CODE_VERSION: u32 = 4;

/// Relative tolerance for "this ratio is an integer": the sample period dividing the waypoint
/// period, the horizon being whole waypoint periods, and (in the compiler) an interval end
/// being a multiple of the sample period. 1e-9 absorbs decimal periods such as 0.3 / 0.1 =
/// 2.9999999999999996, and is far below any ratio a mission author would mean.
pub const GRID_TOLERANCE: f64 = 1e-9;

/// At most this many samples per waypoint period H.
pub const MAX_SAMPLES_PER_SEGMENT: usize = 10_000;
/// At most this many segments N: the ceiling the arithmetic supports (sample offsets stay below
/// 10⁹). The compiler's configurable limits (`--limit segments`, 100,000 by default) come first.
pub const MAX_SEGMENTS: usize = 1_000_000_000;
/// At most this many sample intervals N·H per drone, the same ceiling (`--limit samples`,
/// 10⁷ by default, comes first in the compiler).
pub const MAX_SAMPLES: usize = 1_000_000_000;

/// Why a sample grid cannot be built.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum GridError {
    /// A period or the horizon is zero, negative or not finite.
    #[error("the {name} must be positive and finite, got {value} s")]
    NonPositive {
        /// Which value.
        name: &'static str,
        /// Its value, seconds.
        value: f64,
    },
    #[error(
        "the sample period ({sample_period} s) does not divide the waypoint period ({waypoint_period} s): \
         the ratio is {ratio}"
    )]
    /// The sample period is not an integer fraction of the waypoint period.
    SamplePeriodDoesNotDivide {
        /// Tf, seconds.
        waypoint_period: f64,
        /// dt', seconds.
        sample_period: f64,
        /// Tf / dt'.
        ratio: f64,
    },
    /// H = Tf/dt' is above [`MAX_SAMPLES_PER_SEGMENT`].
    #[error("{per_segment} samples per waypoint period is too many (at most {MAX_SAMPLES_PER_SEGMENT})")]
    TooManySamplesPerSegment {
        /// Tf / dt'.
        per_segment: f64,
    },
    /// The horizon is not N·Tf for a whole N.
    #[error("the horizon ({horizon} s) is not a whole number of waypoint periods ({waypoint_period} s)")]
    HorizonNotMultiple {
        /// The horizon, seconds.
        horizon: f64,
        /// Tf, seconds.
        waypoint_period: f64,
        /// horizon / waypoint period.
        ratio: f64,
    },
    /// The horizon is shorter than Tf.
    #[error("the horizon ({horizon} s) is shorter than one waypoint period ({waypoint_period} s)")]
    NoSegments {
        /// The horizon, seconds.
        horizon: f64,
        /// Tf, seconds.
        waypoint_period: f64,
    },
    #[error(
        "a horizon of {horizon} s gives too many samples ({segments} segments of {per_segment}; \
         at most {MAX_SEGMENTS} segments and {MAX_SAMPLES} samples)"
    )]
    /// N or N·H is above [`MAX_SEGMENTS`] or [`MAX_SAMPLES`].
    TooManySamples {
        /// The horizon, seconds.
        horizon: f64,
        /// N = horizon / Tf.
        segments: f64,
        /// H, samples per segment.
        per_segment: usize,
    },
}

/// The sampling grid of a plan: N segments of Tf seconds, each sampled H times at dt' = Tf/H,
/// so N·H + 1 samples per drone at t_i = i·dt', t = 0 included.
///
/// Only [`SampleGrid::new`] builds one (deserialisation goes through it too), so a grid in
/// hand is valid: every consumer (the checker's diagnostics, the trajectory
/// [`Layout`](crate::trajectory::Layout), the mission data generated code carries) takes it as
/// given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridFields", into = "GridFields")]
pub struct SampleGrid {
    waypoint_period: f64,
    sample_period: f64,
    per_segment: usize,
    segments: usize,
}

/// The serialised form: the two periods and N.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct GridFields {
    waypoint_period: f64,
    sample_period: f64,
    segments: usize,
}

impl TryFrom<GridFields> for SampleGrid {
    type Error = GridError;
    fn try_from(f: GridFields) -> Result<SampleGrid, GridError> {
        SampleGrid::new(
            f.waypoint_period,
            f.sample_period,
            f.segments as f64 * f.waypoint_period,
        )
    }
}

impl From<SampleGrid> for GridFields {
    fn from(g: SampleGrid) -> GridFields {
        GridFields {
            waypoint_period: g.waypoint_period,
            sample_period: g.sample_period,
            segments: g.segments,
        }
    }
}

/// `x` as an integer if it is one within [`GRID_TOLERANCE`] (relative, at least absolute).
fn whole(x: f64) -> Option<f64> {
    let r = x.round();
    (x.is_finite() && (x - r).abs() <= GRID_TOLERANCE * x.abs().max(1.0)).then_some(r)
}

impl SampleGrid {
    /// The grid of a plan `horizon` seconds long with waypoints every `waypoint_period` = Tf
    /// seconds and samples every `sample_period` = dt' seconds.
    ///
    /// The rules, in order: both periods and the horizon positive and finite; Tf/dt' a whole
    /// number H ≥ 1 (within [`GRID_TOLERANCE`]), at most [`MAX_SAMPLES_PER_SEGMENT`]; the horizon a
    /// whole number N ≥ 1 of waypoint periods, with N ≤ [`MAX_SEGMENTS`] and N·H ≤
    /// [`MAX_SAMPLES`].
    pub fn new(waypoint_period: f64, sample_period: f64, horizon: f64) -> Result<SampleGrid, GridError> {
        for (name, value) in [("waypoint period", waypoint_period), ("sample period", sample_period)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GridError::NonPositive { name, value });
            }
        }
        let ratio = waypoint_period / sample_period;
        let per_segment = match whole(ratio) {
            Some(h) if h >= 1.0 => h,
            _ => {
                return Err(GridError::SamplePeriodDoesNotDivide {
                    waypoint_period,
                    sample_period,
                    ratio,
                });
            }
        };
        if per_segment > MAX_SAMPLES_PER_SEGMENT as f64 {
            return Err(GridError::TooManySamplesPerSegment { per_segment });
        }
        let per_segment = per_segment as usize;
        if !(horizon.is_finite() && horizon >= 0.0) {
            return Err(GridError::NonPositive {
                name: "plan horizon",
                value: horizon,
            });
        }
        let n = horizon / waypoint_period;
        let Some(segments) = whole(n) else {
            return Err(GridError::HorizonNotMultiple {
                horizon,
                waypoint_period,
                ratio: n,
            });
        };
        if segments < 1.0 {
            return Err(GridError::NoSegments {
                horizon,
                waypoint_period,
            });
        }
        if segments > MAX_SEGMENTS as f64 || segments * per_segment as f64 > MAX_SAMPLES as f64 {
            return Err(GridError::TooManySamples {
                horizon,
                segments,
                per_segment,
            });
        }
        Ok(SampleGrid {
            waypoint_period,
            sample_period,
            per_segment,
            segments: segments as usize,
        })
    }

    /// Tf, seconds between waypoints.
    pub fn waypoint_period(&self) -> f64 {
        self.waypoint_period
    }
    /// dt', seconds between samples, as given.
    pub fn sample_period(&self) -> f64 {
        self.sample_period
    }
    /// H = Tf/dt', samples per segment.
    pub fn samples_per_segment(&self) -> usize {
        self.per_segment
    }
    /// N, the number of spline segments.
    pub fn segments(&self) -> usize {
        self.segments
    }
    /// N·H + 1: samples per drone, t = 0 included.
    pub fn samples(&self) -> usize {
        self.segments * self.per_segment + 1
    }
    /// N·H, the index of the last sample.
    pub fn last_sample(&self) -> usize {
        self.segments * self.per_segment
    }
    /// N·Tf, seconds.
    pub fn horizon(&self) -> f64 {
        self.segments as f64 * self.waypoint_period
    }
}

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
    /// `stop_and_go` or `free_velocity`, as missions and plan files spell it.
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
    /// Lower corner.
    pub lo: [f64; 3],
    /// Upper corner.
    pub hi: [f64; 3],
}

impl Aabb {
    /// Closed membership test.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| self.lo[a] <= p[a] && p[a] <= self.hi[a])
    }
}

/// One drone of the fleet, with the bounds its splines must respect.
///
/// Built with [`DroneInfo::new`] and the `with_*` setters (`#[non_exhaustive]`: fields may
/// grow). Every bound holds on the whole continuous trajectory, not only at waypoints or
/// samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct DroneInfo {
    /// The name the checker prints, e.g. `drones[3]`.
    pub name: String,
    /// Per-axis speed bound v̄ (m/s): `|v_a(t)| ≤ vmax[a]` for all t.
    pub vmax: [f64; 3],
    /// Per-axis acceleration bound ā (m/s²).
    pub amax: [f64; 3],
    /// Optional start position declared in the mission (examples only).
    pub start: Option<[f64; 3]>,
    /// Euclidean speed bound (m/s): ‖v(t)‖₂ ≤ speed for all t, besides the per-axis `vmax`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Euclidean acceleration bound (m/s²): ‖a(t)‖₂ ≤ accel for all t.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel: Option<f64>,
    /// A planar drone: z(t) = altitude (m) for all t, and z is no decision variable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude: Option<f64>,
}

impl DroneInfo {
    /// A drone with per-axis bounds only, no declared start, free in 3-D.
    pub fn new(name: impl Into<String>, vmax: [f64; 3], amax: [f64; 3]) -> DroneInfo {
        DroneInfo {
            name: name.into(),
            vmax,
            amax,
            start: None,
            speed: None,
            accel: None,
            altitude: None,
        }
    }
    /// Sets the declared start position.
    pub fn with_start(mut self, start: Option<[f64; 3]>) -> DroneInfo {
        self.start = start;
        self
    }
    /// Sets the Euclidean speed bound (m/s).
    pub fn with_speed(mut self, speed: Option<f64>) -> DroneInfo {
        self.speed = speed;
        self
    }
    /// Sets the Euclidean acceleration bound (m/s²).
    pub fn with_accel(mut self, accel: Option<f64>) -> DroneInfo {
        self.accel = accel;
        self
    }
    /// Makes the drone planar at this altitude (m), or free in 3-D with `None`.
    pub fn with_altitude(mut self, altitude: Option<f64>) -> DroneInfo {
        self.altitude = altitude;
        self
    }
    /// Whether the drone flies at a fixed altitude.
    pub fn is_planar(&self) -> bool {
        self.altitude.is_some()
    }
    /// The axes that are decision variables: x, y and (unless planar) z.
    pub fn free_axes(&self) -> &'static [usize] {
        if self.is_planar() { &[0, 1] } else { &[0, 1, 2] }
    }
    /// Whether a bound couples the drone's axes (a Euclidean speed or acceleration bound).
    pub fn couples_axes(&self) -> bool {
        self.speed.is_some() || self.accel.is_some()
    }
    /// A bound on |w·v(t)| for weights `w` over the axes: min(Σ |w_a|·v̄_a, ‖w‖₂·speed), with
    /// the z axis of a planar drone contributing nothing (v_z = 0). The rate bound of every
    /// predicate on positions is built from it (`docs/semantics.md` §4).
    pub fn velocity_rate(&self, w: [f64; 3]) -> f64 {
        Self::rate(w, self.vmax, self.speed, self.is_planar())
    }
    /// The same for accelerations: a bound on |w·a(t)|.
    pub fn acceleration_rate(&self, w: [f64; 3]) -> f64 {
        Self::rate(w, self.amax, self.accel, self.is_planar())
    }
    fn rate(w: [f64; 3], per_axis: [f64; 3], norm: Option<f64>, planar: bool) -> f64 {
        let w = if planar { [w[0], w[1], 0.0] } else { w };
        let axes: f64 = (0..3).map(|a| w[a].abs() * per_axis[a]).sum();
        let len = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        match norm {
            Some(s) => axes.min(len * s),
            None => axes,
        }
    }
    /// A bound on ‖v(t)‖₂: min(‖v̄‖₂, speed), without z for a planar drone.
    pub fn speed_bound(&self) -> f64 {
        let v = self.vmax;
        let z = if self.is_planar() { 0.0 } else { v[2] * v[2] };
        let axes = (v[0] * v[0] + v[1] * v[1] + z).sqrt();
        self.speed.map_or(axes, |s| axes.min(s))
    }
    /// The largest speed along one axis: min(v̄_a, speed), 0 on z for a planar drone.
    pub fn axis_speed(&self, axis: usize) -> f64 {
        if axis == 2 && self.is_planar() {
            return 0.0;
        }
        self.speed.map_or(self.vmax[axis], |s| self.vmax[axis].min(s))
    }
}

/// Which smooth max/min the smooth robustness uses (`docs/semantics.md` §7).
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
    /// Sound or log-sum-exp.
    pub kind: SmoothingKind,
    /// The sharpness the mission asks for (the last stage of continuation).
    pub k: f64,
    /// Σ over the formula's paths of the lower error terms (L·k).
    pub lower_path: f64,
    /// Σ over the paths of the upper error terms (U·k; 0 in sound mode).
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

/// A cost the planner minimises besides maximising robustness (`minimize` in the mission),
/// quadratic in the waypoints (`trajectory::cost`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cost {
    /// ∫‖jerk‖² dt over the plan, summed over the drones (m²/s⁵).
    Effort,
    /// ∫‖v‖² dt over the plan, summed over the drones (m²/s): the quadratic surrogate of path
    /// length (length² ≤ T·∫‖v‖², equal at constant speed).
    Distance,
}

impl Cost {
    /// The name written after `minimize`.
    pub fn as_str(self) -> &'static str {
        match self {
            Cost::Effort => "effort",
            Cost::Distance => "distance",
        }
    }
    /// The cost's unit, for messages.
    pub fn unit(self) -> &'static str {
        match self {
            Cost::Effort => "m^2/s^5",
            Cost::Distance => "m^2/s",
        }
    }
}

/// The mission's secondary objective.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Objective {
    /// What is minimised.
    pub cost: Cost,
    /// `None`: a tie-breaker, applied once the search has ended (the robustness it reached is
    /// kept up to the planner's `objective.slack`); `Some(w)`: the search maximises
    /// ρ̃ − w·cost throughout (w in metres of robustness per unit of cost).
    pub weight: Option<f64>,
}

/// A region of space. Polytope rows are as written (not normalised): `normal · p ≤ offset`.
///
/// The vertical shapes (`PlanarBox`, `Cylinder`, `Prism`) are bounded in x and y; their `z`
/// is a range `[lo, hi]`, or `None` for no bound in z (a planar region: only x and y enter
/// its robustness).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// An axis-aligned box.
    Box(Aabb),
    /// An axis-aligned rectangle in x and y, unbounded in z.
    PlanarBox {
        /// Lower corner (x, y).
        lo: [f64; 2],
        /// Upper corner (x, y).
        hi: [f64; 2],
    },
    /// A closed ball.
    Ball {
        /// Centre, metres.
        center: [f64; 3],
        /// Radius, metres.
        radius: f64,
    },
    /// A vertical cylinder: the disk of `radius` around `center` in x and y, over `z`.
    Cylinder {
        /// Axis position (x, y).
        center: [f64; 2],
        /// Radius, metres.
        radius: f64,
        /// The z range, or `None` for no bound in z.
        z: Option<[f64; 2]>,
    },
    /// A vertical prism: a convex polygon in x and y (vertices counter-clockwise), over `z`.
    Prism {
        /// The polygon's vertices (x, y), counter-clockwise.
        points: Vec<[f64; 2]>,
        /// The z range, or `None` for no bound in z.
        z: Option<[f64; 2]>,
    },
    /// The intersection of half-spaces `normals[i] · p ≤ offsets[i]`.
    Polytope {
        /// Row normals.
        normals: Vec<[f64; 3]>,
        /// Row offsets.
        offsets: Vec<f64>,
    },
}

/// Whether `z` lies in the optional vertical range (always, without one).
fn in_z(z: Option<[f64; 2]>, p: f64) -> bool {
    z.is_none_or(|[lo, hi]| lo <= p && p <= hi)
}

/// The outward edge rows of a counter-clockwise convex polygon: for each edge from vertex i
/// to vertex i + 1, the normal n = (dy, −dx) and offset n · vertex_i, so that the polygon is
/// { q : n · q ≤ offset for every edge }. Rows are not normalised.
pub fn polygon_edges(points: &[[f64; 2]]) -> Vec<([f64; 2], f64)> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            let normal = [b[1] - a[1], a[0] - b[0]];
            (normal, normal[0] * a[0] + normal[1] * a[1])
        })
        .collect()
}

/// The vertices of { p : nᵢ·p ≤ oᵢ for every row } ∩ `bx` (every feasible meeting point of
/// three of those planes, the box's faces included), within a tolerance relative to the box's
/// size, each once. Empty when the polytope has no point in the box. The checker decides with
/// it whether a polytope is empty or flat, and the initialiser bounds a polytope obstacle by it.
pub fn polytope_vertices(rows: &[([f64; 3], f64)], bx: &Aabb) -> Vec<[f64; 3]> {
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let dist =
        |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let mut all: Vec<([f64; 3], f64)> = rows.to_vec();
    for a in 0..3 {
        let mut e = [0.0; 3];
        e[a] = 1.0;
        all.push((e, bx.hi[a]));
        e[a] = -1.0;
        all.push((e, -bx.lo[a]));
    }
    let scale = (0..3).map(|a| bx.lo[a].abs().max(bx.hi[a].abs())).fold(1.0, f64::max);
    let tol = 1e-9 * scale;
    let mut out: Vec<[f64; 3]> = Vec::new();
    let m = all.len();
    for i in 0..m {
        for j in i + 1..m {
            let nij = cross(all[i].0, all[j].0);
            if dot(nij, nij).sqrt() < 1e-12 {
                continue;
            }
            for k in j + 1..m {
                let (a, b, c) = (all[i], all[j], all[k]);
                let det = dot(a.0, cross(b.0, c.0));
                if det.abs() < 1e-12 {
                    continue;
                }
                // Cramer's rule for aᵀp = a_b, bᵀp = b_b, cᵀp = c_b.
                let p: [f64; 3] = std::array::from_fn(|x| {
                    (a.1 * cross(b.0, c.0)[x] + b.1 * cross(c.0, a.0)[x] + c.1 * cross(a.0, b.0)[x]) / det
                });
                if p.iter().all(|v| v.is_finite())
                    && all.iter().all(|(n, off)| dot(*n, p) <= off + tol)
                    && !out.iter().any(|q| dist(*q, p) <= tol)
                {
                    out.push(p);
                }
            }
        }
    }
    out
}

impl Shape {
    /// Closed membership test.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        match self {
            Shape::Box(b) => b.contains(p),
            Shape::PlanarBox { lo, hi } => (0..2).all(|a| lo[a] <= p[a] && p[a] <= hi[a]),
            Shape::Ball { center, radius } => {
                let d2: f64 = (0..3).map(|a| (p[a] - center[a]).powi(2)).sum();
                d2 <= radius * radius
            }
            Shape::Cylinder { center, radius, z } => {
                let d2 = (p[0] - center[0]).powi(2) + (p[1] - center[1]).powi(2);
                d2 <= radius * radius && in_z(*z, p[2])
            }
            Shape::Prism { points, z } => {
                in_z(*z, p[2])
                    && polygon_edges(points)
                        .iter()
                        .all(|(n, b)| n[0] * p[0] + n[1] * p[1] <= *b)
            }
            Shape::Polytope { normals, offsets } => normals
                .iter()
                .zip(offsets)
                .all(|(n, b)| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] <= *b),
        }
    }

    /// The axis-aligned bounding box of the shape's part inside `world` (an unbounded z
    /// takes the world's z range), or `None` for a polytope, whose extent is not computed
    /// here. The box may be empty (hi < lo) when the shape misses the world.
    pub fn bounds_within(&self, world: &Aabb) -> Option<Aabb> {
        let z = |z: &Option<[f64; 2]>| z.unwrap_or([world.lo[2], world.hi[2]]);
        let b = match self {
            Shape::Box(b) => *b,
            Shape::PlanarBox { lo, hi } => Aabb {
                lo: [lo[0], lo[1], world.lo[2]],
                hi: [hi[0], hi[1], world.hi[2]],
            },
            Shape::Ball { center, radius } => Aabb {
                lo: center.map(|c| c - radius),
                hi: center.map(|c| c + radius),
            },
            Shape::Cylinder { center, radius, z: zr } => {
                let [zl, zh] = z(zr);
                Aabb {
                    lo: [center[0] - radius, center[1] - radius, zl],
                    hi: [center[0] + radius, center[1] + radius, zh],
                }
            }
            Shape::Prism { points, z: zr } => {
                let [zl, zh] = z(zr);
                let lo = [0, 1].map(|a| points.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min));
                let hi = [0, 1].map(|a| points.iter().map(|p| p[a]).fold(f64::NEG_INFINITY, f64::max));
                Aabb {
                    lo: [lo[0], lo[1], zl],
                    hi: [hi[0], hi[1], zh],
                }
            }
            Shape::Polytope { .. } => return None,
        };
        Some(Aabb {
            lo: std::array::from_fn(|a| b.lo[a].max(world.lo[a])),
            hi: std::array::from_fn(|a| b.hi[a].min(world.hi[a])),
        })
    }

    /// An axis-aligned box inside the shape (its part within `world`): the box itself, a cube
    /// inscribed in a ball, a square inscribed in a cylinder's disk, a square inscribed in the
    /// largest disk around a prism's vertex mean; `None` for a polytope. Every point of it is
    /// in the shape, so planners aim there and stay there.
    pub fn inner_box_within(&self, world: &Aabb) -> Option<Aabb> {
        let outer = self.bounds_within(world)?;
        let square = |c: [f64; 2], half: f64| Aabb {
            lo: [c[0] - half, c[1] - half, outer.lo[2]],
            hi: [c[0] + half, c[1] + half, outer.hi[2]],
        };
        let b = match self {
            Shape::Box(_) | Shape::PlanarBox { .. } => return Some(outer),
            Shape::Ball { center, radius } => {
                let h = radius / 3f64.sqrt();
                Aabb {
                    lo: center.map(|c| c - h),
                    hi: center.map(|c| c + h),
                }
            }
            Shape::Cylinder { center, radius, .. } => square(*center, radius / 2f64.sqrt()),
            Shape::Prism { points, .. } => {
                let c = self.center_within(world)?;
                let depth = polygon_edges(points)
                    .iter()
                    .map(|(n, b)| (b - n[0] * c[0] - n[1] * c[1]) / n[0].hypot(n[1]))
                    .fold(f64::INFINITY, f64::min);
                square([c[0], c[1]], depth.max(0.0) / 2f64.sqrt())
            }
            Shape::Polytope { .. } => return None,
        };
        Some(Aabb {
            lo: std::array::from_fn(|a| b.lo[a].max(world.lo[a])),
            hi: std::array::from_fn(|a| b.hi[a].min(world.hi[a])),
        })
    }

    /// A point inside the shape's part within `world` (its centre, or the centroid of its
    /// polygon), for initial guesses; `None` for a polytope.
    pub fn center_within(&self, world: &Aabb) -> Option<[f64; 3]> {
        let b = self.bounds_within(world)?;
        let mid = |a: usize| 0.5 * (b.lo[a] + b.hi[a]);
        Some(match self {
            Shape::Ball { center, .. } => *center,
            Shape::Cylinder { center, .. } => [center[0], center[1], mid(2)],
            Shape::Prism { points, .. } => {
                // The vertex mean is inside a convex polygon.
                let n = points.len() as f64;
                let sx: f64 = points.iter().map(|p| p[0]).sum();
                let sy: f64 = points.iter().map(|p| p[1]).sum();
                [sx / n, sy / n, mid(2)]
            }
            _ => [mid(0), mid(1), mid(2)],
        })
    }
}

/// What a certified plan guarantees (`plan { guarantee = ... }`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guarantee {
    /// ρ(φ_s) > 0 on the samples of a feasible spline ⇒ the spline satisfies φ in continuous
    /// time (strictification).
    #[default]
    Continuous,
    /// No strictification (φ_s = φ): ρ(φ) > 0 means φ holds at the samples t_i = i·dt' only,
    /// and nothing is claimed between them.
    Samples,
}

impl Guarantee {
    /// `continuous` or `samples`, as missions and plan files spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            Guarantee::Continuous => "continuous",
            Guarantee::Samples => "samples",
        }
    }
    /// The warning every output carries for a sampled-only mission; `None` for `continuous`.
    pub fn warning(self) -> Option<&'static str> {
        match self {
            Guarantee::Continuous => None,
            Guarantee::Samples => Some(
                "NO CONTINUOUS-TIME GUARANTEE: guarantee = samples, so φ is checked at the samples only and the trajectory may violate it between them",
            ),
        }
    }
}

/// A region the mission names (random starts are drawn outside all of them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionInfo {
    /// The region's name.
    pub name: String,
    /// Its shape.
    pub shape: Shape,
}

/// Everything the runtime needs about a mission besides its formula.
///
/// Built with [`MissionInfo::new`] and the `with_*` setters (fields may grow; the struct is
/// `#[non_exhaustive]` so that adding one breaks no caller). Generated code calls the same
/// constructor, behind a compile-time check of [`GENERATED_CODE_VERSION`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct MissionInfo {
    /// The mission's name.
    pub name: String,
    /// Every drone with its limits and start, in mission order.
    pub drones: Vec<DroneInfo>,
    /// The world box the drones must stay inside.
    pub world: Aabb,
    /// Tf, dt' and N (serialised as `waypoint_period`, `sample_period`, `segments`).
    #[serde(flatten)]
    pub grid: SampleGrid,
    /// Stop-and-go or free-velocity waypoints.
    pub motion: Motion,
    /// Whether any predicate reads velocities (then samples carry them).
    pub uses_velocity: bool,
    /// The smoothing and its error bounds.
    pub smoothing: SmoothingInfo,
    /// The named regions.
    pub regions: Vec<RegionInfo>,
    /// The largest separation bound between two drones in the formula (0 if none).
    pub max_separation: f64,
    /// Whether the plan must end at rest (v_N = 0).
    pub terminal_velocity_zero: bool,
    /// What the formula asks of each drone, for the planner's initialiser (empty when the
    /// producer predates it: the planner then guesses from the region list alone).
    #[serde(default)]
    pub structure: crate::structure::MissionStructure,
    /// The secondary objective (`minimize`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<Objective>,
    /// What a positive ρ(φ_s) certifies: continuous time, or the samples only.
    #[serde(default)]
    pub guarantee: Guarantee,
}

impl MissionInfo {
    /// A mission with no velocity predicates, no named regions, no separation bound, a free
    /// terminal velocity, no formula structure and the continuous-time guarantee; the `with_*`
    /// setters change those.
    pub fn new(
        name: impl Into<String>,
        drones: Vec<DroneInfo>,
        world: Aabb,
        grid: SampleGrid,
        motion: Motion,
        smoothing: SmoothingInfo,
    ) -> MissionInfo {
        MissionInfo {
            name: name.into(),
            drones,
            world,
            grid,
            motion,
            uses_velocity: false,
            smoothing,
            regions: Vec::new(),
            max_separation: 0.0,
            terminal_velocity_zero: false,
            structure: crate::structure::MissionStructure::default(),
            objective: None,
            guarantee: Guarantee::Continuous,
        }
    }
    /// Sets whether any predicate reads velocities.
    pub fn with_uses_velocity(mut self, uses_velocity: bool) -> MissionInfo {
        self.uses_velocity = uses_velocity;
        self
    }
    /// Sets the named regions.
    pub fn with_regions(mut self, regions: Vec<RegionInfo>) -> MissionInfo {
        self.regions = regions;
        self
    }
    /// Sets the largest separation bound between two drones.
    pub fn with_max_separation(mut self, max_separation: f64) -> MissionInfo {
        self.max_separation = max_separation;
        self
    }
    /// Sets whether the plan must end at rest.
    pub fn with_terminal_velocity_zero(mut self, terminal_velocity_zero: bool) -> MissionInfo {
        self.terminal_velocity_zero = terminal_velocity_zero;
        self
    }
    /// Sets the formula's task structure for the planner's initialiser.
    pub fn with_structure(mut self, structure: crate::structure::MissionStructure) -> MissionInfo {
        self.structure = structure;
        self
    }
    /// Sets the secondary objective (`minimize`).
    pub fn with_objective(mut self, objective: Option<Objective>) -> MissionInfo {
        self.objective = objective;
        self
    }
    /// Sets what a positive certified robustness guarantees.
    pub fn with_guarantee(mut self, guarantee: Guarantee) -> MissionInfo {
        self.guarantee = guarantee;
        self
    }
    /// H = Tf/dt', samples per segment.
    pub fn samples_per_segment(&self) -> usize {
        self.grid.samples_per_segment()
    }
    /// N·H + 1: samples per drone, t = 0 included.
    pub fn samples(&self) -> usize {
        self.grid.samples()
    }
    /// N·Tf, seconds.
    pub fn horizon(&self) -> f64 {
        self.grid.horizon()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_follow_the_one_rule() {
        let g = SampleGrid::new(1.0, 0.05, 6.0).unwrap();
        assert_eq!((g.samples_per_segment(), g.segments(), g.samples()), (20, 6, 121));
        // 0.3 / 0.1 = 2.9999999999999996 counts as 3; so does a period off by 1e-12.
        assert_eq!(SampleGrid::new(0.3, 0.1, 0.9).unwrap().samples_per_segment(), 3);
        assert_eq!(
            SampleGrid::new(1.0, 0.05 * (1.0 + 1e-12), 1.0)
                .unwrap()
                .samples_per_segment(),
            20
        );
        use GridError::*;
        let err = |tf, dt, t| SampleGrid::new(tf, dt, t).unwrap_err();
        assert!(matches!(
            err(0.0, 0.1, 1.0),
            NonPositive {
                name: "waypoint period",
                ..
            }
        ));
        assert!(matches!(
            err(1.0, f64::NAN, 1.0),
            NonPositive {
                name: "sample period",
                ..
            }
        ));
        assert!(matches!(
            err(1.0, 0.1, -1.0),
            NonPositive {
                name: "plan horizon",
                ..
            }
        ));
        assert!(matches!(err(1.0, 0.03, 1.0), SamplePeriodDoesNotDivide { .. }));
        assert!(matches!(err(1.0, 2.0, 1.0), SamplePeriodDoesNotDivide { .. }));
        assert!(matches!(
            err(1.0, 0.05 * (1.0 + 1e-7), 1.0),
            SamplePeriodDoesNotDivide { .. }
        ));
        assert!(matches!(err(1.0, 1e-5, 1.0), TooManySamplesPerSegment { .. }));
        assert!(matches!(err(1.0, 0.05, 5.5), HorizonNotMultiple { .. }));
        assert!(matches!(err(1.0, 0.05, 0.0), NoSegments { .. }));
        assert!(matches!(err(1.0, 0.05, 2e9), TooManySamples { .. }));
        assert!(matches!(err(1.0, 1e-3, 2e6), TooManySamples { .. }));
        assert_eq!(
            SampleGrid::new(1.0, 1e-4, 1.0).unwrap().samples_per_segment(),
            MAX_SAMPLES_PER_SEGMENT
        );
    }

    #[test]
    fn grids_deserialise_only_through_the_rule() {
        let g = SampleGrid::new(0.5, 0.1, 3.0).unwrap();
        let json = serde_json::to_value(g).unwrap();
        assert_eq!(
            json,
            serde_json::json!({"waypoint_period": 0.5, "sample_period": 0.1, "segments": 6})
        );
        assert_eq!(serde_json::from_value::<SampleGrid>(json).unwrap(), g);
        let bad = serde_json::json!({"waypoint_period": 1.0, "sample_period": 0.3, "segments": 6});
        assert!(serde_json::from_value::<SampleGrid>(bad).is_err());
    }

    #[test]
    fn mission_info_keeps_its_serialised_shape() {
        let grid = SampleGrid::new(1.0, 0.05, 6.0).unwrap();
        let smoothing = SmoothingInfo {
            kind: SmoothingKind::Sound,
            k: 100.0,
            lower_path: 7.0,
            upper_path: 0.0,
        };
        let world = Aabb {
            lo: [0.0; 3],
            hi: [1.0; 3],
        };
        let info = MissionInfo::new("m", vec![], world, grid, Motion::FreeVelocity, smoothing).with_max_separation(0.1);
        let v = serde_json::to_value(&info).unwrap();
        assert_eq!(v["sample_period"], 0.05);
        assert_eq!(v["segments"], 6);
        assert_eq!(v["max_separation"], 0.1);
        assert_eq!(serde_json::from_value::<MissionInfo>(v).unwrap(), info);
    }
}
