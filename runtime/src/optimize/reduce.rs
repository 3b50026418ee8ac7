//! The reduced decision vector z the SQP works in: x = x₀ + blockdiag(M, …, M)·z.
//!
//! # Layout (`docs/trajectories.md` §9)
//!
//! Waypoints 1 … s of every drone are fixed (s = 0 for a one-shot plan; s = k for a
//! shrinking-horizon re-plan at waypoint k); the free ones are parametrised per drone:
//!
//! - **free velocity: layout B**, the positions p_j alone; the velocities follow from the
//!   consistency equality v_j = K₃(Tf)·(p_j − p_{j−1}) + (1 − Tf·K₃(Tf))·v_{j−1} (built in:
//!   those rows vanish), a stable recursion (|−0.875| < 1). The world rows stay boxes (merged
//!   into the trust region), the velocity and acceleration rows become short lower-triangular
//!   rows on one axis of one drone. Half the variables of the (p, v) layout. (Layout D, the
//!   jerk amplitudes Δ_j, makes the acceleration rows boxes too, but positions become prefix
//!   sums of Δ, and with a unit initial Hessian and trust region in Δ the SQP found poor local
//!   optima on the reach-avoid benchmark: 2 of 5 D = 8 starts failed, against 0 with B.)
//! - **stop-and-go:** z is the free positions themselves.
//!
//! Within a drone, z is axis-major (all free x, then y, then z): every feasibility row lies on
//! one axis of one drone, so the QPs split into independent (drone, axis) blocks, or one block
//! per drone when a Euclidean cone couples its axes ([`Reduction::blocks`]).
//!
//! **Planar drones** (a fixed altitude) have no z variables at all: their z stays at the
//! altitude in x₀ (the start's z, which the feasibility checks tie to the altitude) with zero
//! vertical velocity, and z rows become constants.
//!
//! Clarabel's QPs read the mission's rows and cones over x directly (`qp`); for the dense IPM
//! every row of the mission's [`LinearConstraints`] is rewritten exactly in z
//! ([`Reduction::constrain`]); rows that become constant (consistency, pins, a planar drone's
//! z) are checked and dropped, so every QP still keeps every constraint, and x₀ + M·z
//! satisfies the original rows whenever z satisfies the reduced ones.

use super::PlanError;
use super::bfgs::LONG_BLOCK;
use crate::mission::{DroneInfo, Motion};
use crate::trajectory::{FeasibilityConstants, InitialState, Layout, LinearConstraints, RowInfo};

/// Coefficients below this (relative to the row's largest) are rounding of exact zeros.
const ZERO: f64 = 1e-12;
/// A constant row must hold to this at x₀ (absolute, in the row's unit).
const CONSTANT_ROW_TOLERANCE: f64 = 1e-9;

/// One drone's share of z: its free axes, stored from `offset` on, `n` values per axis.
#[derive(Clone, Debug)]
struct DroneVars {
    axes: Vec<usize>,
    offset: usize,
    /// Whether a cone couples its axes (one QP block for the drone).
    coupled: bool,
}

/// The affine map z ↦ x.
#[derive(Clone, Debug)]
pub(crate) struct Reduction {
    layout: Layout,
    /// Waypoints 1 … `fixed` are fixed.
    fixed: usize,
    /// Free waypoints per axis.
    n: usize,
    drones: Vec<DroneVars>,
    len: usize,
    /// x at z = 0.
    x0: Vec<f64>,
    /// The velocity recursion w_j = k3·(z_j − z_{j−1}) + gain·w_{j−1} (from w = z = 0 at the
    /// last fixed waypoint) by which one axis's free waypoint velocities respond to its free
    /// positions; both zero for stop-and-go, whose velocities are not variables.
    k3: f64,
    gain: f64,
    /// `lag_response[l]`: the velocity w_{i+l} that a unit z_i alone causes (the recursion is
    /// time-invariant, so one column of the dense map serves every column); the dense rows of
    /// short blocks read it, O(n) storage instead of the N × n map.
    lag_response: Vec<f64>,
}

/// The reduced rows, in the form the solver of the block size reads: compressed rows over z
/// for the dense IPM, or chain rows (O(1) entries each) for long horizons.
#[derive(Clone, Debug)]
pub(crate) enum ReducedRows {
    Sparse(SparseRows),
    Chain(ChainRows),
}

/// Rows in chain form, for blocks of more than [`LONG_BLOCK`] waypoints: every row lies on one
/// (drone, axis) block of `n` consecutive variables z_1 … z_n and reads
/// `α·z_{s−1} + β·w_{s−1} + γ·z_s` for one free segment s = 1 … n, with z_0 = w_0 = 0 and w
/// the velocity recursion w_j = k3·(z_j − z_{j−1}) + gain·w_{j−1}. It is exact: the velocity
/// of a later waypoint is one recursion step from the segment's own state, so no coefficient
/// is dropped, and applying a row to z costs O(n) for all rows of a block together.
#[derive(Clone, Debug)]
pub(crate) struct ChainRows {
    pub(crate) ncols: usize,
    /// Variables per block.
    pub(crate) n: usize,
    pub(crate) k3: f64,
    pub(crate) gain: f64,
    pub(crate) rows: Vec<ChainRow>,
}

/// One chain row: `lower ≤ coef·(z_{s−1}, w_{s−1}, z_s) ≤ upper` on block `block`, segment
/// `segment` = s (1-based).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChainRow {
    pub(crate) block: usize,
    pub(crate) segment: usize,
    pub(crate) coef: [f64; 3],
    pub(crate) lower: f64,
    pub(crate) upper: f64,
}

impl ChainRow {
    pub(crate) fn is_equality(&self) -> bool {
        self.lower == self.upper
    }
}

/// Rows `lower ≤ a·z ≤ upper` in compressed-row form.
#[derive(Clone, Debug)]
pub(crate) struct SparseRows {
    pub(crate) ncols: usize,
    row_start: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// A row as (columns and values, lower, upper), the input of [`SparseRows::from_rows`].
#[cfg(test)]
pub(crate) type RowEntries = (Vec<(usize, f64)>, f64, f64);

/// One reduced row, borrowed.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ReducedRow<'a> {
    pub(crate) cols: &'a [usize],
    pub(crate) vals: &'a [f64],
    pub(crate) lower: f64,
    pub(crate) upper: f64,
}

impl ReducedRow<'_> {
    pub(crate) fn is_equality(&self) -> bool {
        self.lower == self.upper
    }
}

/// An affine function a·z + c.
#[derive(Clone, Debug, Default)]
pub(crate) struct Affine {
    pub(crate) cols: Vec<usize>,
    pub(crate) vals: Vec<f64>,
    pub(crate) constant: f64,
}

impl SparseRows {
    pub(crate) fn len(&self) -> usize {
        self.lower.len()
    }
    pub(crate) fn row(&self, r: usize) -> ReducedRow<'_> {
        let (a, b) = (self.row_start[r], self.row_start[r + 1]);
        ReducedRow {
            cols: &self.cols[a..b],
            vals: &self.vals[a..b],
            lower: self.lower[r],
            upper: self.upper[r],
        }
    }
    pub(crate) fn rows(&self) -> impl Iterator<Item = ReducedRow<'_>> {
        (0..self.len()).map(|r| self.row(r))
    }

    /// Rows given as (columns and values, lower, upper), for tests of the QP solvers.
    #[cfg(test)]
    pub(crate) fn from_rows(ncols: usize, rows: &[RowEntries]) -> Self {
        let mut out = Self {
            ncols,
            row_start: vec![0],
            cols: Vec::new(),
            vals: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
        };
        for (entries, lower, upper) in rows {
            for &(c, v) in entries {
                out.cols.push(c);
                out.vals.push(v);
            }
            out.row_start.push(out.cols.len());
            out.lower.push(*lower);
            out.upper.push(*upper);
        }
        out
    }
}

/// Accumulators of [`Reduction::affine`], reused across rows.
struct Scratch {
    values: Vec<f64>,
    mark: Vec<bool>,
    touched: Vec<usize>,
}

/// A QP block: drone `drone`'s free `axes`, whose positions are the `len` consecutive
/// variables of z from `offset` (axis-major), with the `axes.len()` consecutive (drone, axis)
/// Hessian blocks from `first_hessian_block` on.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Block {
    pub(crate) drone: usize,
    pub(crate) axes: Vec<usize>,
    pub(crate) offset: usize,
    pub(crate) len: usize,
    pub(crate) first_hessian_block: usize,
}

/// Where an entry of x lies: drone, axis, waypoint, and whether it is a velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Entry {
    pub(crate) drone: usize,
    pub(crate) axis: usize,
    pub(crate) k: usize,
    pub(crate) velocity: bool,
}

impl Reduction {
    /// Waypoints 1 … `fixed` keep their values in `x` (ignored when `fixed` = 0); the rest
    /// start from waypoint `fixed`'s state (the initial state when `fixed` = 0). Planar drones
    /// keep their z at the fixed state's.
    pub(crate) fn new(
        layout: Layout,
        drones: &[DroneInfo],
        init: &[InitialState],
        fixed: usize,
        x: Option<&[f64]>,
    ) -> Self {
        let segments = layout.segments();
        let n = segments - fixed;
        let mut offset = 0;
        let vars = drones
            .iter()
            .map(|d| {
                let axes = d.free_axes().to_vec();
                let v = DroneVars {
                    offset,
                    coupled: d.couples_axes() && axes.len() > 1,
                    axes,
                };
                offset += v.axes.len() * n;
                v
            })
            .collect();
        let mut x0 = vec![0.0; layout.len()];
        if fixed > 0 {
            let x = x.expect("fixed waypoints need values");
            for d in 0..layout.drones() {
                for j in 1..=fixed {
                    for a in 0..3 {
                        let i = layout.pos(d, j, a);
                        x0[i] = x[i];
                        if let Some(i) = layout.vel(d, j, a) {
                            x0[i] = x[i];
                        }
                    }
                }
            }
        }
        let mut red = Self {
            layout,
            fixed,
            n,
            drones: vars,
            len: offset,
            x0,
            k3: 0.0,
            gain: 0.0,
            lag_response: vec![0.0; n],
        };
        if layout.motion() == Motion::FreeVelocity {
            let c = FeasibilityConstants::new(layout.waypoint_period());
            (red.k3, red.gain) = (c.k3_end, c.v0_end_gain);
            let (mut v, mut p) = (0.0, 0.0);
            for (lag, out) in red.lag_response.iter_mut().enumerate() {
                let pn = if lag == 0 { 1.0 } else { 0.0 };
                v = c.k3_end * (pn - p) + c.v0_end_gain * v;
                p = pn;
                *out = v;
            }
        }
        // x₀: free axes from the fixed state with zero positions, held axes at the fixed state.
        let mut x0 = std::mem::take(&mut red.x0);
        for d in 0..layout.drones() {
            let (p, v) = red.state(&x0, init, d, fixed);
            for a in 0..3 {
                let free = red.drones[d].axes.contains(&a);
                red.propagate(&mut x0, d, a, p[a], v[a], |_| if free { 0.0 } else { p[a] });
            }
        }
        red.x0 = x0;
        red
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Free waypoints per drone and axis: the size of one Hessian block.
    pub(crate) fn per_axis(&self) -> usize {
        self.n
    }

    /// The number of (drone, free axis) Hessian blocks.
    pub(crate) fn hessian_blocks(&self) -> usize {
        self.drones.iter().map(|d| d.axes.len()).sum()
    }

    /// The QP blocks: one per drone whose axes a cone couples, one per (drone, axis) otherwise.
    pub(crate) fn blocks(&self) -> Vec<Block> {
        let mut out = Vec::new();
        let mut hb = 0;
        for (drone, d) in self.drones.iter().enumerate() {
            let groups: Vec<Vec<usize>> = if d.coupled {
                vec![d.axes.clone()]
            } else {
                d.axes.iter().map(|&a| vec![a]).collect()
            };
            let mut offset = d.offset;
            for axes in groups {
                let len = axes.len() * self.n;
                let count = axes.len();
                out.push(Block {
                    drone,
                    axes,
                    offset,
                    len,
                    first_hessian_block: hb,
                });
                offset += len;
                hb += count;
            }
        }
        out.retain(|b| b.len > 0);
        out
    }

    /// Waypoints 1 … `fixed` are fixed.
    pub(crate) fn fixed(&self) -> usize {
        self.fixed
    }

    /// x at z = 0: the fixed waypoints, and the planar drones' held z.
    pub(crate) fn x0(&self) -> &[f64] {
        &self.x0
    }

    /// What entry `c` of x is.
    pub(crate) fn entry(&self, c: usize) -> Entry {
        let l = &self.layout;
        let (per, segs) = (l.per_drone(), l.segments());
        let (drone, i) = (c / per, c % per);
        if i < 3 * segs {
            Entry {
                drone,
                axis: i % 3,
                k: i / 3 + 1,
                velocity: false,
            }
        } else {
            Entry {
                drone,
                axis: i % 3,
                k: (i - 3 * segs) / 3 + 1,
                velocity: true,
            }
        }
    }

    /// z index of waypoint j's free coordinate on `axis` of drone `d`, if it is one.
    fn zindex(&self, d: usize, j: usize, axis: usize) -> Option<usize> {
        let dv = &self.drones[d];
        let rank = dv.axes.iter().position(|&a| a == axis)?;
        (j > self.fixed).then(|| dv.offset + rank * self.n + (j - self.fixed - 1))
    }

    /// (p, v) of drone `d` at waypoint `j` in `x` (the initial state at j = 0).
    fn state(&self, x: &[f64], init: &[InitialState], d: usize, j: usize) -> ([f64; 3], [f64; 3]) {
        let l = &self.layout;
        let free = l.motion() == Motion::FreeVelocity;
        if j == 0 {
            let v = if free { init[d].vel } else { [0.0; 3] };
            (init[d].pos, v)
        } else {
            let p = std::array::from_fn(|a| x[l.pos(d, j, a)]);
            let v = std::array::from_fn(|a| l.vel(d, j, a).map_or(0.0, |i| x[i]));
            (p, v)
        }
    }

    /// Writes the free waypoints of drone `d` on `axis` into `x` from state (p, v) at waypoint
    /// `fixed`, with position `pos(j)` at waypoint j.
    fn propagate(&self, x: &mut [f64], d: usize, axis: usize, mut p: f64, mut v: f64, pos: impl Fn(usize) -> f64) {
        let l = &self.layout;
        let c = FeasibilityConstants::new(l.waypoint_period());
        for j in self.fixed + 1..=l.segments() {
            let pn = pos(j);
            x[l.pos(d, j, axis)] = pn;
            if let Some(i) = l.vel(d, j, axis) {
                v = c.k3_end * (pn - p) + c.v0_end_gain * v;
                x[i] = v;
            }
            p = pn;
        }
    }

    /// x = x₀ + M·z. Long blocks run the velocity recursion, O(n) per axis; short ones sum
    /// the dense rows of M from `lag_response`, O(n²) but with the
    /// rounding the tuned short-horizon benchmarks (`docs/benchmarks.md`) were measured with.
    pub(crate) fn expand(&self, z: &[f64], x: &mut [f64]) {
        let l = &self.layout;
        let (n, f) = (self.n, self.fixed);
        let long = n > LONG_BLOCK;
        x.copy_from_slice(&self.x0);
        for (d, dv) in self.drones.iter().enumerate() {
            for (rank, &a) in dv.axes.iter().enumerate() {
                let za = &z[dv.offset + rank * n..dv.offset + (rank + 1) * n];
                let (mut prev, mut w) = (0.0, 0.0);
                for (i, (j, &zj)) in (f + 1..=l.segments()).zip(za).enumerate() {
                    x[l.pos(d, j, a)] += zj;
                    if let Some(c) = l.vel(d, j, a) {
                        if long {
                            w = self.k3 * (zj - prev) + self.gain * w;
                        } else {
                            // Waypoint j's velocity depends on positions up to j only.
                            w = (0..=i).map(|col| self.lag_response[i - col] * za[col]).sum::<f64>();
                        }
                        x[c] += w;
                    }
                    prev = zj;
                }
            }
        }
    }

    /// g_z = Mᵀ·g_x: the adjoint of [`expand`](Self::expand), as the recursion run backward for
    /// long blocks and by the dense rows for short ones.
    pub(crate) fn pull_back(&self, gx: &[f64], gz: &mut [f64]) {
        let l = &self.layout;
        let (n, f) = (self.n, self.fixed);
        gz.fill(0.0);
        for (d, dv) in self.drones.iter().enumerate() {
            for (rank, &a) in dv.axes.iter().enumerate() {
                let ga = &mut gz[dv.offset + rank * n..dv.offset + (rank + 1) * n];
                if n <= LONG_BLOCK {
                    for (i, j) in (f + 1..=l.segments()).enumerate() {
                        ga[i] += gx[l.pos(d, j, a)];
                        if let Some(c) = l.vel(d, j, a) {
                            let g = gx[c];
                            if g != 0.0 {
                                for (col, o) in ga[..=i].iter_mut().enumerate() {
                                    *o += self.lag_response[i - col] * g;
                                }
                            }
                        }
                    }
                    continue;
                }
                // λ_j = ∂/∂w_j of the pulled-back function: g_v(j) + gain·λ_{j+1}.
                let mut lambda = 0.0;
                for (i, j) in (f + 1..l.segments() + 1).enumerate().rev() {
                    ga[i] += gx[l.pos(d, j, a)];
                    if let Some(c) = l.vel(d, j, a) {
                        lambda = gx[c] + self.gain * lambda;
                        ga[i] += self.k3 * lambda;
                        if i > 0 {
                            ga[i - 1] -= self.k3 * lambda;
                        }
                    }
                }
            }
        }
    }

    /// The z whose expansion has the free waypoint positions of `x` (velocities are recomputed
    /// from the consistency recursion; planar drones' z comes from x₀).
    pub(crate) fn reduce(&self, x: &[f64]) -> Vec<f64> {
        let l = &self.layout;
        let mut z = vec![0.0; self.len];
        for d in 0..l.drones() {
            for j in self.fixed + 1..=l.segments() {
                for a in 0..3 {
                    if let Some(i) = self.zindex(d, j, a) {
                        z[i] = x[l.pos(d, j, a)];
                    }
                }
            }
        }
        z
    }

    /// The row a·x + c (columns of x) in z: (columns, values, constant at z = 0).
    fn affine(&self, cols: &[usize], vals: &[f64], constant: f64, acc: &mut Scratch) -> Affine {
        let l = &self.layout;
        let (per, segs, f) = (l.per_drone(), l.segments(), self.fixed);
        let mut out = Affine {
            constant: constant + cols.iter().zip(vals).map(|(&c, &v)| v * self.x0[c]).sum::<f64>(),
            ..Affine::default()
        };
        let mut scale = 0.0f64;
        let add = |col: usize, v: f64, acc: &mut Scratch| {
            if !acc.mark[col] {
                acc.mark[col] = true;
                acc.touched.push(col);
            }
            acc.values[col] += v;
        };
        for (&c, &v) in cols.iter().zip(vals) {
            scale = scale.max(v.abs());
            let (d, i) = (c / per, c % per);
            let (is_vel, j, a) = if i < 3 * segs {
                (false, i / 3 + 1, i % 3)
            } else {
                (true, (i - 3 * segs) / 3 + 1, i % 3)
            };
            let Some(first) = self.zindex(d, f + 1, a) else {
                continue;
            };
            if j <= f {
                continue;
            }
            if is_vel {
                // Waypoint j's velocity depends on the free positions up to j only.
                for col in 0..j - f {
                    let m = self.lag_response[j - f - 1 - col];
                    if m != 0.0 {
                        add(first + col, v * m, acc);
                    }
                }
            } else {
                add(first + j - f - 1, v, acc);
            }
        }
        acc.touched.sort_unstable();
        for &col in &acc.touched {
            let a = acc.values[col];
            if a.abs() > ZERO * scale.max(1.0) {
                out.cols.push(col);
                out.vals.push(a);
            }
            acc.values[col] = 0.0;
            acc.mark[col] = false;
        }
        acc.touched.clear();
        out
    }

    /// The rows of `cons` in z, for the interior-point QPs: compressed rows when a block has at
    /// most [`LONG_BLOCK`] variables, chain rows otherwise. A row that becomes constant must
    /// hold at x₀ and is dropped.
    pub(crate) fn constrain(&self, cons: &LinearConstraints) -> Result<ReducedRows, PlanError> {
        if self.n > LONG_BLOCK {
            self.constrain_chain(cons).map(ReducedRows::Chain)
        } else {
            self.constrain_sparse(cons).map(ReducedRows::Sparse)
        }
    }

    /// The rows as compressed rows over z (dense prefixes for free-velocity rows).
    pub(crate) fn constrain_sparse(&self, cons: &LinearConstraints) -> Result<SparseRows, PlanError> {
        let mut rows = SparseRows {
            ncols: self.len,
            row_start: vec![0],
            cols: Vec::new(),
            vals: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
        };
        let mut acc = Scratch {
            values: vec![0.0; self.len],
            mark: vec![false; self.len],
            touched: Vec::new(),
        };
        for row in cons.rows() {
            let a = self.affine(row.cols, row.vals, 0.0, &mut acc);
            let constant = a.constant;
            if a.cols.is_empty() {
                check_constant(&row.info, constant, row.lower, row.upper)?;
                continue;
            }
            rows.cols.extend_from_slice(&a.cols);
            rows.vals.extend_from_slice(&a.vals);
            rows.row_start.push(rows.cols.len());
            rows.lower.push(row.lower - constant);
            rows.upper.push(row.upper - constant);
        }
        Ok(rows)
    }

    /// The rows in chain form ([`ChainRows`]).
    pub(crate) fn constrain_chain(&self, cons: &LinearConstraints) -> Result<ChainRows, PlanError> {
        let mut out = ChainRows {
            ncols: self.len,
            n: self.n,
            k3: self.k3,
            gain: self.gain,
            rows: Vec::new(),
        };
        let f = self.fixed;
        let mut terms: Vec<(usize, usize, bool, f64)> = Vec::new();
        for row in cons.rows() {
            let constant: f64 = row.cols.iter().zip(row.vals).map(|(&c, &v)| v * self.x0[c]).sum();
            terms.clear();
            let mut scale = 0.0f64;
            for (&c, &v) in row.cols.iter().zip(row.vals) {
                scale = scale.max(v.abs());
                let e = self.entry(c);
                if e.k <= f {
                    continue;
                }
                let Some(first) = self.zindex(e.drone, f + 1, e.axis) else {
                    continue;
                };
                terms.push((first / self.n, e.k - f, e.velocity, v));
            }
            let Some(&(block, _, _, _)) = terms.first() else {
                check_constant(&row.info, constant, row.lower, row.upper)?;
                continue;
            };
            let segment = terms.iter().map(|t| t.1).max().unwrap_or(1);
            // (α, β, γ) on (z_{s−1}, w_{s−1}, z_s).
            let mut coef = [0.0; 3];
            for &(b, j, velocity, v) in &terms {
                if b != block {
                    return Err(PlanError::Solver(format!("{} couples two QP blocks", row.info)));
                }
                match (j == segment, velocity) {
                    (true, false) => coef[2] += v,
                    // w_s = k3·(z_s − z_{s−1}) + gain·w_{s−1}: one step of the recursion.
                    (true, true) => {
                        coef[2] += v * self.k3;
                        coef[0] -= v * self.k3;
                        coef[1] += v * self.gain;
                    }
                    (false, false) if j + 1 == segment => coef[0] += v,
                    (false, true) if j + 1 == segment => coef[1] += v,
                    _ => {
                        return Err(PlanError::Solver(format!(
                            "{} spans more than one segment, which chain rows cannot hold",
                            row.info
                        )));
                    }
                }
            }
            if segment == 1 {
                // z_0 = w_0 = 0: the last fixed state is data, already in the constant.
                coef[0] = 0.0;
                coef[1] = 0.0;
            }
            for c in &mut coef {
                if c.abs() <= ZERO * scale.max(1.0) {
                    *c = 0.0;
                }
            }
            if coef == [0.0; 3] {
                check_constant(&row.info, constant, row.lower, row.upper)?;
                continue;
            }
            out.rows.push(ChainRow {
                block,
                segment,
                coef,
                lower: row.lower - constant,
                upper: row.upper - constant,
            });
        }
        Ok(out)
    }
}

/// A row that no free variable enters must already hold at x₀.
fn check_constant(info: &RowInfo, constant: f64, lower: f64, upper: f64) -> Result<(), PlanError> {
    if constant >= lower - CONSTANT_ROW_TOLERANCE && constant <= upper + CONSTANT_ROW_TOLERANCE {
        Ok(())
    } else {
        Err(PlanError::Infeasible {
            status: format!("{info} is fixed at {constant}, outside [{lower}, {upper}]"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::{Aabb, DroneInfo};
    use crate::optimize::starts::SplitMix64;
    use crate::trajectory::FeasibilityOptions;

    /// A free drone and a planar one, with loose bounds so that random small waypoints are
    /// feasible (the rows of fixed segments must hold at x₀).
    fn fleet() -> ([DroneInfo; 2], [InitialState; 2]) {
        let drones = [
            DroneInfo::new("a", [50.0; 3], [80.0; 3]),
            DroneInfo::new("b", [40.0; 3], [90.0; 3]).with_altitude(Some(1.0)),
        ];
        let init = [
            InitialState {
                pos: [0.1, -0.2, 0.5],
                vel: [0.3, 0.1, -0.2],
            },
            InitialState {
                pos: [1.0, 0.5, 1.0],
                vel: [-0.1, 0.2, 0.0],
            },
        ];
        (drones, init)
    }

    /// The old dense map: per column, the velocity response of every later waypoint by the
    /// recursion from a zero state, N × n, and x = x₀ + M·z summed densely.
    fn dense_expand(red: &Reduction, z: &[f64]) -> Vec<f64> {
        let l = &red.layout;
        let (n, f, segs) = (red.n, red.fixed, l.segments());
        let mut m_vel = vec![0.0; segs * n];
        for col in 0..n {
            let (mut v, mut p) = (0.0, 0.0);
            for j in f + 1..=segs {
                let pn = if j - f - 1 == col { 1.0 } else { 0.0 };
                v = red.k3 * (pn - p) + red.gain * v;
                p = pn;
                m_vel[(j - 1) * n + col] = v;
            }
        }
        let mut x = red.x0.clone();
        for (d, dv) in red.drones.iter().enumerate() {
            for (rank, &a) in dv.axes.iter().enumerate() {
                let za = &z[dv.offset + rank * n..dv.offset + (rank + 1) * n];
                for j in f + 1..=segs {
                    x[l.pos(d, j, a)] += za[j - f - 1];
                    if let Some(i) = l.vel(d, j, a) {
                        x[i] += (0..n).map(|c| m_vel[(j - 1) * n + c] * za[c]).sum::<f64>();
                    }
                }
            }
        }
        x
    }

    fn random(rng: &mut SplitMix64, len: usize, a: f64) -> Vec<f64> {
        (0..len).map(|_| rng.uniform(-a, a)).collect()
    }

    /// Reductions over random layouts: both motions, short and long blocks, with and without
    /// fixed leading waypoints (shrinking horizon), with the rows of each.
    fn cases() -> Vec<(Reduction, LinearConstraints)> {
        let (drones, init) = fleet();
        let mut rng = SplitMix64::new(7);
        let mut out = Vec::new();
        for motion in [Motion::FreeVelocity, Motion::StopAndGo] {
            for segments in [3, 17, LONG_BLOCK, LONG_BLOCK + 1, 90] {
                for fixed in [0, 1, segments / 3] {
                    let init = if motion == Motion::StopAndGo {
                        init.map(|s| InitialState::at_rest(s.pos))
                    } else {
                        init
                    };
                    let tf = [0.5, 1.0, 2.0][(segments + fixed) % 3];
                    let layout = Layout::new(2, segments, motion, tf, 0.1).unwrap();
                    let opts = FeasibilityOptions {
                        world: Some(Aabb {
                            lo: [-100.0; 3],
                            hi: [100.0; 3],
                        }),
                        terminal_velocity_zero: motion == Motion::FreeVelocity,
                    };
                    let mut rows = LinearConstraints::feasibility(&layout, &drones, &init, &opts).unwrap();
                    // The fixed waypoints' values: a small expansion from a one-shot reduction.
                    let free = Reduction::new(layout, &drones, &init, 0, None);
                    let mut x = vec![0.0; layout.len()];
                    free.expand(&random(&mut rng, free.len(), 0.05), &mut x);
                    for d in 0..2 {
                        for k in 1..=fixed {
                            let pos = std::array::from_fn(|a| x[layout.pos(d, k, a)]);
                            let vel = layout
                                .vel(d, k, 0)
                                .map(|_| std::array::from_fn(|a| x[layout.vel(d, k, a).unwrap()]));
                            rows.pin(d, k, pos, vel).unwrap();
                        }
                    }
                    out.push((Reduction::new(layout, &drones, &init, fixed, Some(&x)), rows));
                }
            }
        }
        out
    }

    fn close(a: f64, b: f64, scale: f64) -> bool {
        (a - b).abs() <= 1e-12 * scale.max(1.0)
    }

    #[test]
    fn expand_by_recursion_agrees_with_the_dense_map() {
        let mut rng = SplitMix64::new(11);
        for (red, _) in cases() {
            let z = random(&mut rng, red.len(), 3.0);
            let mut x = vec![0.0; red.layout.len()];
            red.expand(&z, &mut x);
            let reference = dense_expand(&red, &z);
            let scale = reference.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for (i, (a, b)) in x.iter().zip(&reference).enumerate() {
                assert!(
                    close(*a, *b, scale),
                    "entry {i}: {a} vs {b} (n = {}, fixed {})",
                    red.n,
                    red.fixed
                );
            }
            // And the reduction keeps the free part of z.
            let back = red.reduce(&x);
            assert!(back.iter().zip(&z).all(|(a, b)| close(*a, *b, 3.0)));
        }
    }

    #[test]
    fn pull_back_is_the_adjoint_of_expand() {
        let mut rng = SplitMix64::new(12);
        for (red, _) in cases() {
            let z = random(&mut rng, red.len(), 2.0);
            let g = random(&mut rng, red.layout.len(), 2.0);
            let mut x = vec![0.0; red.layout.len()];
            red.expand(&z, &mut x);
            let lz: f64 = x.iter().zip(&red.x0).zip(&g).map(|((a, b), c)| (a - b) * c).sum();
            let mut gz = vec![0.0; red.len()];
            red.pull_back(&g, &mut gz);
            let zg: f64 = z.iter().zip(&gz).map(|(a, b)| a * b).sum();
            let scale: f64 = z.iter().zip(&gz).map(|(a, b)| (a * b).abs()).sum();
            assert!(
                close(lz, zg, scale * 10.0),
                "⟨Mz, g⟩ = {lz}, ⟨z, Mᵀg⟩ = {zg} (n = {})",
                red.n
            );
        }
    }

    /// Every row that survives reduction reads, at any z, what the original row reads at
    /// x₀ + M·z, against bounds shifted by its value at x₀.
    #[test]
    fn reduced_rows_are_the_original_rows_in_z() {
        let mut rng = SplitMix64::new(13);
        for (red, cons) in cases() {
            let z = random(&mut rng, red.len(), 2.0);
            let mut x = vec![0.0; red.layout.len()];
            red.expand(&z, &mut x);
            let sparse = red.constrain_sparse(&cons).unwrap();
            let chain = red.constrain_chain(&cons).unwrap();
            assert_eq!(sparse.len(), chain.rows.len(), "n = {}", red.n);
            let mut next = 0;
            for row in cons.rows() {
                let at = |x: &[f64]| row.cols.iter().zip(row.vals).map(|(&c, &v)| v * x[c]).sum::<f64>();
                let (value, base) = (at(&x), at(&red.x0));
                let scale = row.vals.iter().fold(1.0f64, |a, v| a.max(v.abs())) * 200.0;
                if close(value, base, scale) {
                    continue;
                }
                let s = sparse.row(next);
                let c = chain.rows[next];
                next += 1;
                let sv: f64 = s.cols.iter().zip(s.vals).map(|(&i, &v)| v * z[i]).sum();
                let cv = chain_value(&chain, &c, &z);
                // The dense rows drop the tail of the velocity response below 1e-12 of the
                // largest coefficient; the chain rows drop nothing.
                assert!(
                    (sv - (value - base)).abs() <= 1e-9 * scale,
                    "{}: sparse {sv} vs {}",
                    row.info,
                    value - base
                );
                assert!(
                    close(cv, value - base, scale),
                    "{}: chain {cv} vs {}",
                    row.info,
                    value - base
                );
                for (reduced, original) in [
                    (s.lower, row.lower),
                    (s.upper, row.upper),
                    (c.lower, row.lower),
                    (c.upper, row.upper),
                ] {
                    assert!(reduced == original - base || close(reduced, original - base, scale));
                }
            }
            assert_eq!(next, chain.rows.len());
        }
    }

    /// A chain row's value at z, by the velocity recursion of its block.
    fn chain_value(rows: &ChainRows, row: &ChainRow, z: &[f64]) -> f64 {
        let zb = &z[row.block * rows.n..(row.block + 1) * rows.n];
        let (mut zp, mut w) = (0.0, 0.0);
        for zj in &zb[..row.segment - 1] {
            w = rows.k3 * (zj - zp) + rows.gain * w;
            zp = *zj;
        }
        row.coef[0] * zp + row.coef[1] * w + row.coef[2] * zb[row.segment - 1]
    }

    #[test]
    fn chain_rows_have_at_most_three_entries_and_long_blocks_choose_them() {
        for (red, cons) in cases() {
            match red.constrain(&cons).unwrap() {
                ReducedRows::Chain(c) => {
                    assert!(red.n > LONG_BLOCK);
                    assert!(c.rows.iter().all(|r| (1..=red.n).contains(&r.segment)));
                }
                ReducedRows::Sparse(_) => assert!(red.n <= LONG_BLOCK),
            }
        }
    }
}
