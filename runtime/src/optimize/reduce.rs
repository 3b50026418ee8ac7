//! The reduced decision vector z the SQP works in: x = x₀ + blockdiag(M, …, M)·z.
//!
//! # Layout (`trajectories.md` §9)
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
//! one axis of one drone, so the QPs split into independent (drone, axis) blocks.
//!
//! Every row of the mission's [`LinearConstraints`] is rewritten exactly in z
//! ([`Reduction::constrain`]); rows that become constant (consistency, pins) are checked and
//! dropped, so every QP still keeps every constraint, and x₀ + M·z satisfies the original rows
//! whenever z satisfies the reduced ones.

use super::PlanError;
use crate::mission::Motion;
use crate::trajectory::{FeasibilityConstants, InitialState, Layout, LinearConstraints};

/// Coefficients below this (relative to the row's largest) are rounding of exact zeros.
const ZERO: f64 = 1e-12;
/// A constant row must hold to this at x₀ (absolute, in the row's unit).
const CONSTANT_ROW_TOLERANCE: f64 = 1e-9;

/// The affine map z ↦ x.
#[derive(Clone, Debug)]
pub(crate) struct Reduction {
    layout: Layout,
    /// Waypoints 1 … `fixed` are fixed.
    fixed: usize,
    /// Reduced variables per drone.
    nz: usize,
    /// x at z = 0.
    x0: Vec<f64>,
    /// The per-drone block, per_drone × nz, row-major (the same for every drone).
    m: Vec<f64>,
}

/// Rows `lower ≤ a·z ≤ upper` in compressed-row form.
#[derive(Clone, Debug)]
pub(crate) struct ReducedRows {
    ncols: usize,
    row_start: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// One reduced row, borrowed.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ReducedRow<'a> {
    pub(crate) cols: &'a [usize],
    pub(crate) vals: &'a [f64],
    pub(crate) lower: f64,
    pub(crate) upper: f64,
}

impl ReducedRow<'_> {
    pub(crate) fn dot(&self, z: &[f64]) -> f64 {
        self.cols.iter().zip(self.vals).map(|(&c, &v)| v * z[c]).sum()
    }
    pub(crate) fn is_equality(&self) -> bool {
        self.lower == self.upper
    }
}

impl ReducedRows {
    pub(crate) fn ncols(&self) -> usize {
        self.ncols
    }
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
    /// Whether z satisfies every row to `tol`.
    pub(crate) fn holds(&self, z: &[f64], tol: f64) -> bool {
        self.rows().all(|r| {
            let v = r.dot(z);
            v >= r.lower - tol && v <= r.upper + tol
        })
    }
}

impl Reduction {
    /// Waypoints 1 … `fixed` keep their values in `x` (ignored when `fixed` = 0); the rest
    /// start from waypoint `fixed`'s state (the initial state when `fixed` = 0).
    pub(crate) fn new(layout: Layout, init: &[InitialState], fixed: usize, x: Option<&[f64]>) -> Self {
        let n = layout.segments();
        let per = layout.per_drone();
        let nz = 3 * (n - fixed);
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
            nz,
            x0,
            m: vec![0.0; per * nz],
        };
        // x₀: the free waypoints from the fixed state with z = 0.
        let zero = vec![0.0; nz];
        let mut x0 = std::mem::take(&mut red.x0);
        for d in 0..layout.drones() {
            let (p, v) = red.state(&x0, init, d, fixed);
            red.propagate(&mut x0, d, p, v, &zero);
        }
        red.x0 = x0;
        // M: the response of one drone's block to each unit z, from a zero state.
        let mut col = vec![0.0; layout.len()];
        let mut e = vec![0.0; nz];
        for jz in 0..nz {
            e.fill(0.0);
            e[jz] = 1.0;
            col.fill(0.0);
            red.propagate(&mut col, 0, [0.0; 3], [0.0; 3], &e);
            for (i, &c) in col[..per].iter().enumerate() {
                red.m[i * nz + jz] = c;
            }
        }
        red
    }

    pub(crate) fn len(&self) -> usize {
        self.nz * self.layout.drones()
    }

    /// Free waypoints per drone and axis: the size of one QP block.
    pub(crate) fn per_axis(&self) -> usize {
        self.nz / 3
    }

    /// Index within a drone's block of waypoint j's coordinate on `axis`: axis-major, so every
    /// (drone, axis) is one contiguous block (the rows never couple axes).
    fn local(&self, j: usize, axis: usize) -> usize {
        axis * self.per_axis() + (j - self.fixed - 1)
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

    /// Writes the free waypoints of drone `d` into `x` from state (p, v) at waypoint `fixed`
    /// and the drone's reduced values `z` (length nz).
    fn propagate(&self, x: &mut [f64], d: usize, mut p: [f64; 3], mut v: [f64; 3], z: &[f64]) {
        let l = &self.layout;
        let c = FeasibilityConstants::new(l.waypoint_period());
        for j in self.fixed + 1..=l.segments() {
            for a in 0..3 {
                let zi = z[self.local(j, a)];
                match l.motion() {
                    Motion::FreeVelocity => {
                        let pn = zi;
                        let vn = c.k3_end * (pn - p[a]) + c.v0_end_gain * v[a];
                        p[a] = pn;
                        v[a] = vn;
                        x[l.pos(d, j, a)] = pn;
                        x[l.vel(d, j, a).expect("free velocity")] = vn;
                    }
                    Motion::StopAndGo => {
                        p[a] = zi;
                        x[l.pos(d, j, a)] = zi;
                    }
                }
            }
        }
    }

    /// x = x₀ + M·z.
    pub(crate) fn expand(&self, z: &[f64], x: &mut [f64]) {
        let (per, nz) = (self.layout.per_drone(), self.nz);
        x.copy_from_slice(&self.x0);
        for d in 0..self.layout.drones() {
            let zd = &z[d * nz..(d + 1) * nz];
            let xd = &mut x[d * per..(d + 1) * per];
            for (i, xi) in xd.iter_mut().enumerate() {
                let row = &self.m[i * nz..(i + 1) * nz];
                *xi += row.iter().zip(zd).map(|(a, b)| a * b).sum::<f64>();
            }
        }
    }

    /// g_z = Mᵀ·g_x.
    pub(crate) fn pull_back(&self, gx: &[f64], gz: &mut [f64]) {
        let (per, nz) = (self.layout.per_drone(), self.nz);
        gz.fill(0.0);
        for d in 0..self.layout.drones() {
            let gzd = &mut gz[d * nz..(d + 1) * nz];
            for i in 0..per {
                let g = gx[d * per + i];
                if g == 0.0 {
                    continue;
                }
                let row = &self.m[i * nz..(i + 1) * nz];
                for (o, &mij) in gzd.iter_mut().zip(row) {
                    *o += mij * g;
                }
            }
        }
    }

    /// The z whose expansion has the free waypoint positions of `x` (velocities are recomputed
    /// from the consistency recursion).
    pub(crate) fn reduce(&self, x: &[f64], init: &[InitialState]) -> Vec<f64> {
        let l = &self.layout;
        let tf = l.waypoint_period();
        let c = FeasibilityConstants::new(tf);
        let mut z = vec![0.0; self.len()];
        for d in 0..l.drones() {
            let (mut p, mut v) = self.state(&self.x0, init, d, self.fixed);
            for j in self.fixed + 1..=l.segments() {
                for a in 0..3 {
                    let zi = &mut z[d * self.nz + self.local(j, a)];
                    let pn = x[l.pos(d, j, a)];
                    match l.motion() {
                        Motion::FreeVelocity => {
                            *zi = pn;
                            v[a] = c.k3_end * (pn - p[a]) + c.v0_end_gain * v[a];
                        }
                        Motion::StopAndGo => *zi = pn,
                    }
                    p[a] = pn;
                }
            }
        }
        z
    }

    /// The rows of `cons` in z. A row that becomes constant must hold at x₀ and is dropped.
    pub(crate) fn constrain(&self, cons: &LinearConstraints) -> Result<ReducedRows, PlanError> {
        let (per, nz) = (self.layout.per_drone(), self.nz);
        let mut out = ReducedRows {
            ncols: self.len(),
            row_start: vec![0],
            cols: Vec::new(),
            vals: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
        };
        let mut acc = vec![0.0; self.len()];
        let mut mark = vec![false; self.len()];
        let mut touched: Vec<usize> = Vec::new();
        for row in cons.rows() {
            let constant = row.dot(&self.x0);
            let mut scale = 0.0f64;
            for (&c, &v) in row.cols.iter().zip(row.vals) {
                let (d, i) = (c / per, c % per);
                let mrow = &self.m[i * nz..(i + 1) * nz];
                for (jz, &mij) in mrow.iter().enumerate() {
                    if mij != 0.0 {
                        let col = d * nz + jz;
                        if !mark[col] {
                            mark[col] = true;
                            touched.push(col);
                        }
                        acc[col] += v * mij;
                    }
                }
                scale = scale.max(v.abs());
            }
            touched.sort_unstable();
            let before = out.cols.len();
            for &col in &touched {
                let a = acc[col];
                if a.abs() > ZERO * scale.max(1.0) {
                    out.cols.push(col);
                    out.vals.push(a);
                }
                acc[col] = 0.0;
                mark[col] = false;
            }
            touched.clear();
            if out.cols.len() == before {
                let ok =
                    constant >= row.lower - CONSTANT_ROW_TOLERANCE && constant <= row.upper + CONSTANT_ROW_TOLERANCE;
                if !ok {
                    return Err(PlanError::Infeasible {
                        status: format!(
                            "{} is fixed at {constant}, outside [{}, {}]",
                            row.info, row.lower, row.upper
                        ),
                    });
                }
                continue;
            }
            out.row_start.push(out.cols.len());
            out.lower.push(row.lower - constant);
            out.upper.push(row.upper - constant);
        }
        Ok(out)
    }
}
