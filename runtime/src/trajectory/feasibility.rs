//! Dynamic feasibility (Theorems 4.1 and 4.2, `docs/trajectories.md` §4–§6) and the other linear
//! conditions on waypoints, as sparse rows `lower ≤ a·x ≤ upper` over the decision vector.
//!
//! The initial state is data, so rows of the first segment carry it in their bounds: a row
//! `a·x + c ∈ [l, u]` is stored as `a·x ∈ [l − c, u − c]`. Rebuild the rows when the initial
//! state changes.

use super::cones;
use super::constants::FeasibilityConstants;
use super::error::{TrajectoryError, axis_name};
use super::layout::{Layout, expect_len};
use super::spline::InitialState;
use crate::mission::{Aabb, DroneInfo, MissionInfo, Motion};

/// What a row constrains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RowKind {
    /// Free velocity (V): the segment's end velocity (1.875/Tf)(p_k − p_{k−1}) − 0.875·v_{k−1}
    /// within ±v̄. Written on the spline's own end velocity rather than on the variable v_k, so
    /// it bounds the curve actually flown even where the consistency rows hold only
    /// approximately (an SQP iterate).
    Velocity,
    /// Free velocity (A): Δ_k = p_k − p_{k−1} − Tf·v_{k−1} within ±ā/K₄(t').
    Acceleration,
    /// Stop-and-go: |p_k − p_{k−1}| ≤ σ = min(v̄/K₁*, ā/K₂*), Theorem 4.1's two rows in one.
    StepBound,
    /// Waypoint p_k inside the world box.
    World,
    /// Free velocity: a Bernstein control point of segment k's quintic inside the world box
    /// (with the waypoint rows, the whole piece stays inside in continuous time).
    WorldSpline,
    /// Free velocity: the end velocity of the last segment is zero.
    TerminalVelocity,
    /// Free velocity (E): v_k equals the previous segment's end velocity.
    Consistency,
    /// A waypoint position or velocity fixed by [`LinearConstraints::pin`].
    Pinned,
}

/// Which quantity a row is about, for messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RowInfo {
    /// The constraint family.
    pub kind: RowKind,
    /// Drone index.
    pub drone: usize,
    /// Segment (or, for World and Pinned, waypoint) k, 1 … N.
    pub k: usize,
    /// Axis, 0 = x.
    pub axis: usize,
}

impl std::fmt::Display for RowInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.kind {
            RowKind::Velocity => "velocity bound of segment",
            RowKind::Acceleration => "acceleration bound of segment",
            RowKind::StepBound => "step bound of segment",
            RowKind::World => "world box at waypoint",
            RowKind::WorldSpline => "world box between the waypoints of segment",
            RowKind::TerminalVelocity => "terminal velocity at waypoint",
            RowKind::Consistency => "velocity consistency of segment",
            RowKind::Pinned => "pinned value of waypoint",
        };
        write!(
            f,
            "drone {}: {what} {}, axis {}",
            self.drone,
            self.k,
            axis_name(self.axis)
        )
    }
}

/// One row, borrowed.
#[derive(Clone, Copy, Debug)]
pub struct Row<'a> {
    /// Column indices of the row's non-zeros.
    pub cols: &'a [usize],
    pub(crate) vals: &'a [f64],
    /// Lower bound (−∞ when absent).
    pub lower: f64,
    /// Upper bound (+∞ when absent).
    pub upper: f64,
    /// What the row is about.
    pub info: RowInfo,
}

impl Row<'_> {
    /// a·x.
    pub(crate) fn dot(&self, x: &[f64]) -> f64 {
        self.cols.iter().zip(self.vals).map(|(&c, &v)| v * x[c]).sum()
    }
    /// Whether lower = upper.
    pub fn is_equality(&self) -> bool {
        self.lower == self.upper
    }
}

/// A violated row: `value` = a·x lies `amount` outside [lower, upper].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    pub(crate) row: usize,
    /// What the violated row is about.
    pub info: RowInfo,
    pub(crate) value: f64,
    pub(crate) lower: f64,
    pub(crate) upper: f64,
    pub(crate) amount: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} violated by {:.3e} ({} not in [{}, {}])",
            self.info, self.amount, self.value, self.lower, self.upper
        )
    }
}

/// Bernstein control points b₂, b₃, b₄ of a free-velocity piece as (coefficient of p_{k−1},
/// of p_k, of Tf·v_{k−1}). With s = t/Tf the piece is p₀ + v₀Tf·s + Δ·P(s), Δ = p_k − p_{k−1}
/// − Tf·v_{k−1}, P(s) = 2.5s³ − 1.875s⁴ + 0.375s⁵; converting its monomial coefficients to the
/// degree-5 Bernstein basis gives b₀ = p_{k−1}, b₁ = p_{k−1} + Tf·v/5, b₂ = p_{k−1} + 2Tf·v/5,
/// b₃ = 0.75p_{k−1} + 0.25p_k + 0.35Tf·v, b₄ = 0.375p_{k−1} + 0.625p_k + 0.175Tf·v, b₅ = p_k. The
/// piece lies in the convex hull of its control points, so control points inside the box keep
/// it inside for every t. (A stop-and-go piece has b₀ = b₁ = b₂ and b₃ = b₄ = b₅: its
/// waypoints suffice.)
pub(crate) const BERNSTEIN_WORLD_POINTS: [(f64, f64, f64); 3] =
    [(1.0, 0.0, 0.4), (0.75, 0.25, 0.35), (0.375, 0.625, 0.175)];

/// What besides dynamics the rows include.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FeasibilityOptions {
    /// Keep the trajectory inside this box: waypoints p_1 … p_N, and in free velocity the
    /// Bernstein control points of every piece, so in continuous time (conservatively: a piece
    /// whose control points leave the box may itself stay inside).
    pub world: Option<Aabb>,
    /// Free velocity: end the plan at rest (v_N = 0). Stop-and-go always does, so no rows.
    pub terminal_velocity_zero: bool,
}

/// Sparse rows `lower ≤ A·x ≤ upper` in compressed-row form, one [`RowInfo`] per row.
/// Equalities have `lower == upper`; one-sided rows use ±∞.
#[derive(Clone, Debug)]
pub struct LinearConstraints {
    layout: Layout,
    row_start: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    info: Vec<RowInfo>,
}

/// A row under construction: entries on variables plus a constant from the data. Inline
/// storage: the rows have at most four terms, and building a mission's few thousand rows
/// through heap vectors cost more than the planning of a Boolean run that certifies at once.
#[derive(Default)]
struct Terms {
    cols: [usize; MAX_TERMS],
    vals: [f64; MAX_TERMS],
    len: usize,
    constant: f64,
}

/// The most terms a feasibility row has (velocity consistency: v_k, p_k, p_{k−1}, v_{k−1}).
const MAX_TERMS: usize = 4;

impl Terms {
    fn var(&mut self, col: usize, v: f64) -> &mut Self {
        self.cols[self.len] = col;
        self.vals[self.len] = v;
        self.len += 1;
        self
    }
    /// `v·value`, where `value` is a variable from `var` or, for waypoint 0, data.
    fn term(&mut self, q: Quantity, v: f64) -> &mut Self {
        match q {
            Quantity::Var(c) => self.var(c, v),
            Quantity::Data(d) => {
                self.constant += v * d;
                self
            }
        }
    }
}

#[derive(Clone, Copy)]
enum Quantity {
    Var(usize),
    Data(f64),
}

impl LinearConstraints {
    /// No rows yet.
    pub(crate) fn empty(layout: Layout) -> Self {
        Self {
            layout,
            row_start: vec![0],
            cols: Vec::new(),
            vals: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
            info: Vec::new(),
        }
    }

    /// The feasibility rows of every drone, plus the world box and terminal velocity if asked.
    pub fn feasibility(
        layout: &Layout,
        drones: &[DroneInfo],
        init: &[InitialState],
        options: &FeasibilityOptions,
    ) -> Result<Self, TrajectoryError> {
        expect_len("drones", layout.drones(), drones.len())?;
        layout.check_init(init)?;
        validate_drones(layout.motion(), drones, init)?;
        if let Some(w) = &options.world {
            for axis in 0..3 {
                let (lo, hi) = (w.lo[axis], w.hi[axis]);
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(TrajectoryError::InvalidWorld { axis, lo, hi });
                }
            }
        }
        let c = FeasibilityConstants::new(layout.waypoint_period());
        let tf = layout.waypoint_period();
        let free = layout.motion() == Motion::FreeVelocity;
        let n = layout.segments();
        let mut out = Self::empty(*layout);
        // At most 8 rows (free velocity: V, A, E, terminal, world, 3 control points) or 2
        // (stop-and-go) per drone, segment and axis, of at most 3 terms on average.
        let rows = drones.len() * n * 3 * if free { 8 } else { 2 };
        out.reserve(rows, 3 * rows);
        for (d, drone) in drones.iter().enumerate() {
            let p = |k: usize, a: usize| {
                if k == 0 {
                    Quantity::Data(init[d].pos[a])
                } else {
                    Quantity::Var(layout.pos(d, k, a))
                }
            };
            let v = |k: usize, a: usize| {
                if k == 0 {
                    Quantity::Data(if free { init[d].vel[a] } else { 0.0 })
                } else {
                    layout.vel(d, k, a).map_or(Quantity::Data(0.0), Quantity::Var)
                }
            };
            // The spline's end velocity on segment k, as terms.
            let end_velocity = |t: &mut Terms, k: usize, a: usize| {
                t.term(p(k, a), c.k3_end)
                    .term(p(k - 1, a), -c.k3_end)
                    .term(v(k - 1, a), c.v0_end_gain);
            };
            for k in 1..=n {
                for a in 0..3 {
                    let info = |kind| RowInfo {
                        kind,
                        drone: d,
                        k,
                        axis: a,
                    };
                    let (vmax, amax) = (drone.vmax[a], drone.amax[a]);
                    if free {
                        // A per-axis bound the drone's Euclidean cone implies is left to the cone.
                        if !cones::implied(vmax, drone.speed) {
                            let mut t = Terms::default();
                            end_velocity(&mut t, k, a);
                            out.push_terms(info(RowKind::Velocity), &t, -vmax, vmax);
                        }
                        if !cones::implied(amax, drone.accel) {
                            let mut t = Terms::default();
                            t.term(p(k, a), 1.0).term(p(k - 1, a), -1.0).term(v(k - 1, a), -tf);
                            let dev = c.free_velocity_deviation(amax);
                            out.push_terms(info(RowKind::Acceleration), &t, -dev, dev);
                        }

                        // v_k minus the end velocity of segment k.
                        let mut t = Terms::default();
                        t.term(v(k, a), 1.0)
                            .term(p(k, a), -c.k3_end)
                            .term(p(k - 1, a), c.k3_end)
                            .term(v(k - 1, a), -c.v0_end_gain);
                        out.push_terms(info(RowKind::Consistency), &t, 0.0, 0.0);

                        if k == n && options.terminal_velocity_zero {
                            let mut t = Terms::default();
                            end_velocity(&mut t, k, a);
                            out.push_terms(info(RowKind::TerminalVelocity), &t, 0.0, 0.0);
                        }
                    } else {
                        let sigma = c.stop_and_go_step(vmax, amax);
                        if !cones::step_implied(&c, drone, sigma) {
                            let mut t = Terms::default();
                            t.term(p(k, a), 1.0).term(p(k - 1, a), -1.0);
                            out.push_terms(info(RowKind::StepBound), &t, -sigma, sigma);
                        }
                    }
                    if let Some(w) = &options.world {
                        let mut t = Terms::default();
                        t.var(layout.pos(d, k, a), 1.0);
                        out.push_terms(info(RowKind::World), &t, w.lo[a], w.hi[a]);
                        if free {
                            // Control points b₂, b₃, b₄ of the piece (b₀ and b₅ are the waypoints,
                            // b₁ lies between b₀ and b₂); on the first segment b₂ is data.
                            for (c_prev, c_next, c_vel) in BERNSTEIN_WORLD_POINTS {
                                if k == 1 && c_next == 0.0 {
                                    continue;
                                }
                                let mut t = Terms::default();
                                t.term(p(k - 1, a), c_prev).term(v(k - 1, a), c_vel * tf);
                                if c_next != 0.0 {
                                    t.term(p(k, a), c_next);
                                }
                                out.push_terms(info(RowKind::WorldSpline), &t, w.lo[a], w.hi[a]);
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }

    /// [`feasibility`](Self::feasibility) with the mission's drones, world box and terminal
    /// velocity setting.
    pub fn from_mission(info: &MissionInfo, init: &[InitialState]) -> Result<Self, TrajectoryError> {
        let layout = Layout::from_mission(info)?;
        let options = FeasibilityOptions {
            world: Some(info.world),
            terminal_velocity_zero: info.terminal_velocity_zero,
        };
        Self::feasibility(&layout, &info.drones, init, &options)
    }

    fn reserve(&mut self, rows: usize, entries: usize) {
        self.row_start.reserve(rows);
        self.lower.reserve(rows);
        self.upper.reserve(rows);
        self.info.reserve(rows);
        self.cols.reserve(entries);
        self.vals.reserve(entries);
    }

    fn push_terms(&mut self, info: RowInfo, t: &Terms, lower: f64, upper: f64) {
        self.push_unchecked(
            info,
            &t.cols[..t.len],
            &t.vals[..t.len],
            lower - t.constant,
            upper - t.constant,
        );
    }

    fn push_unchecked(&mut self, info: RowInfo, cols: &[usize], vals: &[f64], lower: f64, upper: f64) {
        self.cols.extend_from_slice(cols);
        self.vals.extend_from_slice(vals);
        self.row_start.push(self.cols.len());
        self.lower.push(lower);
        self.upper.push(upper);
        self.info.push(info);
    }

    /// Adds the row `lower ≤ Σ vals[i]·x[cols[i]] ≤ upper`.
    pub fn push(
        &mut self,
        info: RowInfo,
        cols: &[usize],
        vals: &[f64],
        lower: f64,
        upper: f64,
    ) -> Result<(), TrajectoryError> {
        expect_len("row values", cols.len(), vals.len())?;
        if let Some(&c) = cols.iter().find(|&&c| c >= self.layout.len()) {
            return Err(TrajectoryError::IndexOutOfRange {
                what: "column",
                index: c,
                max: self.layout.len() - 1,
            });
        }
        self.push_unchecked(info, cols, vals, lower, upper);
        Ok(())
    }

    /// Fixes waypoint k of `drone` to `pos` (and, free velocity only, its velocity to `vel`)
    /// by equality rows: the vector keeps its size across replans, so warm starts carry over.
    pub fn pin(&mut self, drone: usize, k: usize, pos: [f64; 3], vel: Option<[f64; 3]>) -> Result<(), TrajectoryError> {
        let l = self.layout;
        if drone >= l.drones() {
            return Err(TrajectoryError::IndexOutOfRange {
                what: "drone",
                index: drone,
                max: l.drones() - 1,
            });
        }
        if !(1..=l.segments()).contains(&k) {
            return Err(TrajectoryError::IndexOutOfRange {
                what: "waypoint",
                index: k,
                max: l.segments(),
            });
        }
        if vel.is_some() && l.motion() == Motion::StopAndGo {
            return Err(TrajectoryError::NoVelocityVariables);
        }
        if !pos.iter().chain(vel.iter().flatten()).all(|v| v.is_finite()) {
            return Err(TrajectoryError::NonFinitePin { drone, k });
        }
        for (axis, &p) in pos.iter().enumerate() {
            let info = RowInfo {
                kind: RowKind::Pinned,
                drone,
                k,
                axis,
            };
            self.push_unchecked(info, &[l.pos(drone, k, axis)], &[1.0], p, p);
        }
        if let Some(vel) = vel {
            for (axis, &v) in vel.iter().enumerate() {
                let info = RowInfo {
                    kind: RowKind::Pinned,
                    drone,
                    k,
                    axis,
                };
                let col = l.vel(drone, k, axis).expect("free velocity has velocity variables");
                self.push_unchecked(info, &[col], &[1.0], v, v);
            }
        }
        Ok(())
    }

    /// The decision-vector layout the rows index.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.info.len()
    }
    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.info.is_empty()
    }
    /// Number of columns: the decision vector's length.
    pub fn ncols(&self) -> usize {
        self.layout.len()
    }
    /// Row `i`.
    ///
    /// # Panics
    /// If `i >= len()`, like slice indexing.
    pub(crate) fn row(&self, i: usize) -> Row<'_> {
        let (s, e) = (self.row_start[i], self.row_start[i + 1]);
        Row {
            cols: &self.cols[s..e],
            vals: &self.vals[s..e],
            lower: self.lower[i],
            upper: self.upper[i],
            info: self.info[i],
        }
    }
    /// Every row in order.
    pub fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        (0..self.len()).map(|i| self.row(i))
    }
    /// (row, column, value) of every stored entry, row by row.
    pub fn triplets(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.len()).flat_map(move |i| {
            let (s, e) = (self.row_start[i], self.row_start[i + 1]);
            (s..e).map(move |n| (i, self.cols[n], self.vals[n]))
        })
    }
    /// Compressed-row offsets: row i's entries are `row_start[i]..row_start[i + 1]`.
    pub fn row_start(&self) -> &[usize] {
        &self.row_start
    }
    /// Column indices of every stored entry, row by row (see [`Self::row_start`]).
    pub fn cols(&self) -> &[usize] {
        &self.cols
    }
    /// Values of every stored entry, aligned with [`Self::cols`].
    pub fn vals(&self) -> &[f64] {
        &self.vals
    }
    /// Lower bound of every row.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }
    /// Upper bound of every row.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }
    /// What every row is about.
    pub fn infos(&self) -> &[RowInfo] {
        &self.info
    }

    /// A·x.
    pub fn eval(&self, x: &[f64]) -> Result<Vec<f64>, TrajectoryError> {
        self.layout.check_x(x.len())?;
        Ok(self.rows().map(|r| r.dot(x)).collect())
    }

    /// The rows that `x` violates by more than `tol` (absolute), in row order.
    pub fn check(&self, x: &[f64], tol: f64) -> Result<Vec<Violation>, TrajectoryError> {
        if tol.is_nan() || tol < 0.0 {
            return Err(TrajectoryError::InvalidTolerance(tol));
        }
        self.layout.check_x(x.len())?;
        Ok(self
            .rows()
            .enumerate()
            .filter_map(|(i, r)| {
                let value = r.dot(x);
                let amount = if value < r.lower {
                    r.lower - value
                } else if value > r.upper {
                    value - r.upper
                } else if value.is_nan() {
                    f64::INFINITY
                } else {
                    0.0
                };
                (amount > tol).then_some(Violation {
                    row: i,
                    info: r.info,
                    value,
                    lower: r.lower,
                    upper: r.upper,
                    amount,
                })
            })
            .collect())
    }
}

/// Bounds positive and finite; the start within the velocity bound (Theorem 4.2 needs it) or,
/// for stop-and-go, at rest; a planar drone starting at its altitude without vertical velocity.
fn validate_drones(motion: Motion, drones: &[DroneInfo], init: &[InitialState]) -> Result<(), TrajectoryError> {
    for (d, (drone, s)) in drones.iter().zip(init).enumerate() {
        if let Some(h) = drone.altitude
            && (!h.is_finite() || (s.pos[2] - h).abs() > 1e-9 * h.abs().max(1.0) || s.vel[2] != 0.0)
        {
            return Err(TrajectoryError::StartOffAltitude {
                drone: d,
                name: drone.name.clone(),
                altitude: h,
                z: s.pos[2],
                vz: s.vel[2],
            });
        }
        for axis in 0..3 {
            for (what, value) in [("vmax", drone.vmax[axis]), ("amax", drone.amax[axis])] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(TrajectoryError::InvalidBound {
                        drone: d,
                        name: drone.name.clone(),
                        axis,
                        what,
                        value,
                    });
                }
            }
            let v = s.vel[axis];
            match motion {
                Motion::StopAndGo if v != 0.0 => {
                    return Err(TrajectoryError::NonZeroInitialVelocity {
                        drone: d,
                        axis,
                        value: v,
                    });
                }
                Motion::FreeVelocity if v.abs() > drone.vmax[axis] => {
                    return Err(TrajectoryError::InitialVelocityExceedsBound {
                        drone: d,
                        name: drone.name.clone(),
                        axis,
                        value: v,
                        bound: drone.vmax[axis],
                    });
                }
                _ => {}
            }
        }
    }
    Ok(())
}
