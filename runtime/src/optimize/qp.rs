//! The QP subproblem in the step d and the phase-1 projection, solved block by block by
//! Clarabel.
//!
//! No feasibility row couples two drones, and none couples two axes, so with a Hessian model
//! over the same (drone, axis) blocks ([`BlockBfgs`]) both QPs split into independent
//! problems: one per (drone, axis), or one per drone when a Euclidean speed or acceleration
//! cone couples its axes ([`Reduction::blocks`]). Each block has its own Clarabel
//! [`DefaultSolver`], built once per SQP run with presolve off, which Clarabel requires before
//! it accepts data updates: every iteration rewrites P (the block's BFGS matrices), q and b in
//! place, while the sparsity pattern (the rows, the cones and the ℓ∞ trust region) stays fixed.
//!
//! # Sparse rows
//!
//! The SQP's variables are the free waypoint positions z ([`Reduction`]); the velocities follow
//! from them by the consistency recursion, so in z every velocity-dependent row is dense over
//! the waypoints before it. A block's QP is instead posed over that block's positions *and*
//! velocities, with the consistency rows (E) as equalities: the feasibility rows keep their
//! two or three entries, Clarabel's KKT factor stays small (about 3× fewer entries than with
//! the dense rows at 20 waypoints), and the problem is the same one: P is the BFGS matrix on
//! the positions and zero on the velocities, q is ∇f on the positions, and E fixes the
//! velocity steps to the ones the recursion gives. Memory grows linearly with the horizon.
//!
//! Clarabel's rows read `A·d + s = b` with s in a cone. Per block, in this order:
//! - the zero cone: equality rows (consistency, terminal velocity), a·d = e − a·x;
//! - the nonnegative cone: both finite sides of every inequality row (a·d ≤ u − a·x and
//!   −a·d ≤ a·x − l), then per position the trust region merged with the position's own
//!   single-variable rows (world bounds): d_i ≤ min(Δ, hi_i − x_i) and −d_i ≤ min(Δ, x_i − lo_i);
//! - one second-order cone of dimension 4 per Euclidean bound: (r, −w(x + d)) with w the
//!   cone's affine vector, so that ‖w(x + d)‖ ≤ r.
//!
//! A row that x violates by rounding gets a zero right-hand side (and a cone a radius of at
//! least ‖w(x)‖): d = 0 then stays feasible and the trust region can never make a QP
//! infeasible. Rows without a free variable (pins, a planar drone's z) are checked once and
//! left out.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

use super::bfgs::BlockBfgs;
use super::reduce::{Block, Reduction};
use super::{PlanError, QpOptions};
use crate::mission::Motion;
use crate::trajectory::{ConeConstraints, LinearConstraints};

/// A constant row must hold to this (absolute, in the row's unit).
const CONSTANT_ROW_TOLERANCE: f64 = 1e-9;

/// The outcome of one QP solve.
pub(crate) enum QpResult {
    Step,
    Failed(String),
}

/// The feasible set of a plan over the decision vector x: the mission's rows and cones.
#[derive(Clone, Debug)]
pub(crate) struct Constraints {
    pub(crate) rows: LinearConstraints,
    pub(crate) cones: ConeConstraints,
}

impl Constraints {
    /// Whether x satisfies every row and cone to `tol`.
    pub(crate) fn holds(&self, x: &[f64], tol: f64) -> Result<bool, PlanError> {
        Ok(self.rows.check(x, tol)?.is_empty() && self.cones.check(x, tol).is_empty())
    }
}

/// Where one Clarabel row of a block comes from.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// a·d = e − a·x (row index).
    Equal(usize),
    /// a·d ≤ u − a·x.
    Upper(usize),
    /// −a·d ≤ a·x − l.
    Lower(usize),
    /// d_i ≤ min(Δ, hi_i − x_i) (local variable, x index).
    TrustUpper(usize, usize),
    /// −d_i ≤ min(Δ, x_i − lo_i).
    TrustLower(usize, usize),
    /// The cone's radius (cone index).
    ConeRadius(usize),
    /// −w_a(x) for component a of the cone.
    ConeRow(usize, usize),
}

/// One block's variables: per axis of the block its free positions, then (free velocity) its
/// free velocities, waypoints fixed + 1 … N.
struct Vars {
    drone: usize,
    axes: Vec<usize>,
    fixed: usize,
    n: usize,
    /// Variables per axis: n or 2n.
    width: usize,
}

impl Vars {
    fn new(blk: &Block, red: &Reduction, motion: Motion) -> Self {
        let n = red.per_axis();
        Self {
            drone: blk.drone,
            axes: blk.axes.clone(),
            fixed: red.fixed(),
            n,
            width: if motion == Motion::FreeVelocity { 2 * n } else { n },
        }
    }
    fn len(&self) -> usize {
        self.axes.len() * self.width
    }
    /// The local variable of entry `c` of x, if it is one of this block's free values.
    fn local(&self, red: &Reduction, c: usize) -> Option<usize> {
        let e = red.entry(c);
        let rank = self.axes.iter().position(|&a| a == e.axis)?;
        (e.drone == self.drone && e.k > self.fixed)
            .then(|| rank * self.width + if e.velocity { self.n } else { 0 } + (e.k - self.fixed - 1))
    }
    /// The local variable of z index `offset + rank·n + i` (a free position).
    fn position(&self, rank: usize, i: usize) -> usize {
        rank * self.width + i
    }
}

/// One block's rows in Clarabel's form.
struct Assembly {
    vars: Vars,
    sources: Vec<Source>,
    triplets: (Vec<usize>, Vec<usize>, Vec<f64>),
    cones: Vec<SupportedConeT<f64>>,
    /// Per local variable, the absolute bounds of its single-variable rows (positions only).
    bounds: Vec<(f64, f64)>,
}

/// A row's block and its (local variable, coefficient) entries.
type Placed = (usize, Vec<(usize, f64)>);

/// Assigns the rows and cones to blocks and builds each block's Clarabel rows; `trust`: with
/// the trust-region pairs on every position (the step QP), otherwise with the finite
/// single-variable bounds only (the projection).
fn assemble(set: &Constraints, red: &Reduction, trust: bool) -> Result<Vec<Assembly>, PlanError> {
    let layout = *set.rows.layout();
    let blocks = red.blocks();
    let mut out: Vec<Assembly> = blocks
        .iter()
        .map(|b| Assembly {
            vars: Vars::new(b, red, layout.motion()),
            sources: Vec::new(),
            triplets: (Vec::new(), Vec::new(), Vec::new()),
            cones: Vec::new(),
            bounds: Vec::new(),
        })
        .collect();
    let block_of = |d: usize, a: usize| blocks.iter().position(|b| b.drone == d && b.axes.contains(&a));
    let x0 = red.x0();
    // Per row: its block and local entries, or the check of a constant row.
    let mut placed: Vec<Option<Placed>> = Vec::with_capacity(set.rows.len());
    for row in set.rows.rows() {
        let Some(b) = block_of(row.info.drone, row.info.axis) else {
            placed.push(None);
            continue;
        };
        let vars = &out[b].vars;
        let entries: Vec<(usize, f64)> = row
            .cols
            .iter()
            .zip(row.vals)
            .filter(|(_, v)| **v != 0.0)
            .filter_map(|(&c, &v)| vars.local(red, c).map(|l| (l, v)))
            .collect();
        placed.push((!entries.is_empty()).then_some((b, entries)));
    }
    for (r, row) in set.rows.rows().enumerate() {
        if placed[r].is_none() {
            let v = row.dot(x0);
            if v < row.lower - CONSTANT_ROW_TOLERANCE || v > row.upper + CONSTANT_ROW_TOLERANCE {
                return Err(PlanError::Infeasible {
                    status: format!("{} is fixed at {v}, outside [{}, {}]", row.info, row.lower, row.upper),
                });
            }
        }
    }
    let push = |a: &mut Assembly, src: Source, entries: &mut dyn Iterator<Item = (usize, f64)>| {
        let j = a.sources.len();
        for (c, v) in entries {
            a.triplets.0.push(j);
            a.triplets.1.push(c);
            a.triplets.2.push(v);
        }
        a.sources.push(src);
    };
    let mut eq = vec![0usize; out.len()];
    for (r, p) in placed.iter().enumerate() {
        if let Some((b, entries)) = p
            && set.rows.row(r).is_equality()
        {
            push(&mut out[*b], Source::Equal(r), &mut entries.iter().copied());
            eq[*b] += 1;
        }
    }
    let start: Vec<usize> = out.iter().map(|a| a.sources.len()).collect();
    // Single-variable rows on a position merge into that position's bounds.
    let mut var_bounds: Vec<Vec<(f64, f64)>> = out
        .iter()
        .map(|a| vec![(f64::NEG_INFINITY, f64::INFINITY); a.vars.len()])
        .collect();
    let mut is_position: Vec<Vec<bool>> = out.iter().map(|a| vec![false; a.vars.len()]).collect();
    for (b, a) in out.iter().enumerate() {
        for rank in 0..a.vars.axes.len() {
            for i in 0..a.vars.n {
                is_position[b][a.vars.position(rank, i)] = true;
            }
        }
    }
    for (r, p) in placed.iter().enumerate() {
        let Some((b, entries)) = p else { continue };
        let row = set.rows.row(r);
        if row.is_equality() {
            continue;
        }
        if let [(l, v)] = entries.as_slice()
            && row.cols.len() == 1
            && is_position[*b][*l]
        {
            let (lo, hi) = if *v > 0.0 {
                (row.lower / v, row.upper / v)
            } else {
                (row.upper / v, row.lower / v)
            };
            let vb = &mut var_bounds[*b][*l];
            *vb = (vb.0.max(lo), vb.1.min(hi));
            continue;
        }
        let a = &mut out[*b];
        if row.upper.is_finite() {
            push(a, Source::Upper(r), &mut entries.iter().copied());
        }
        if row.lower.is_finite() {
            push(a, Source::Lower(r), &mut entries.iter().copied().map(|(l, v)| (l, -v)));
        }
    }
    for (b, blk) in blocks.iter().enumerate() {
        let a = &mut out[b];
        for (rank, &axis) in blk.axes.iter().enumerate() {
            for i in 0..a.vars.n {
                let local = a.vars.position(rank, i);
                let col = set.rows.layout().pos(blk.drone, red.fixed() + 1 + i, axis);
                let (lo, hi) = var_bounds[b][local];
                if trust || hi.is_finite() {
                    push(a, Source::TrustUpper(local, col), &mut std::iter::once((local, 1.0)));
                }
                if trust || lo.is_finite() {
                    push(a, Source::TrustLower(local, col), &mut std::iter::once((local, -1.0)));
                }
            }
        }
    }
    for (a, vb) in out.iter_mut().zip(var_bounds) {
        a.bounds = vb;
    }
    let nonneg: Vec<usize> = out.iter().zip(&start).map(|(a, s)| a.sources.len() - s).collect();
    let mut socs = vec![0usize; out.len()];
    for (i, cone) in set.cones.cones().iter().enumerate() {
        let Some(b) = blocks.iter().position(|bl| bl.drone == cone.drone) else {
            continue;
        };
        let a = &mut out[b];
        let comps: Vec<Vec<(usize, f64)>> = cone
            .rows
            .iter()
            .map(|r| {
                r.cols
                    .iter()
                    .zip(&r.vals)
                    .filter_map(|(&c, &v)| a.vars.local(red, c).map(|l| (l, v)))
                    .collect()
            })
            .collect();
        if comps.iter().all(Vec::is_empty) {
            let v = cone.norm(x0);
            if v > cone.bound + CONSTANT_ROW_TOLERANCE {
                return Err(PlanError::Infeasible {
                    status: format!("{cone} is fixed at {v}, over {}", cone.bound),
                });
            }
            continue;
        }
        push(a, Source::ConeRadius(i), &mut std::iter::empty());
        for (comp, entries) in comps.iter().enumerate() {
            push(a, Source::ConeRow(i, comp), &mut entries.iter().copied());
        }
        socs[b] += 1;
    }
    for (b, a) in out.iter_mut().enumerate() {
        if eq[b] > 0 {
            a.cones.push(ZeroConeT(eq[b]));
        }
        if nonneg[b] > 0 {
            a.cones.push(NonnegativeConeT(nonneg[b]));
        }
        a.cones.extend((0..socs[b]).map(|_| SecondOrderConeT(4)));
    }
    Ok(out)
}

fn settings(max_iter: u32, o: &QpOptions) -> Result<DefaultSettings<f64>, PlanError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .max_iter(max_iter)
        .tol_gap_abs(o.tolerance)
        .tol_gap_rel(o.tolerance)
        .tol_feas(o.tolerance)
        .equilibrate_enable(o.equilibrate)
        .iterative_refinement_enable(o.iterative_refinement)
        .max_step_fraction(o.step_fraction)
        .direct_solve_method("qdldl".to_string())
        .build()
        .map_err(|e| PlanError::Solver(e.to_string()))
}

fn status_ok(s: SolverStatus) -> bool {
    matches!(s, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

/// The upper-triangle CSC pattern of P: per axis of the block a dense n × n block on its
/// positions, nothing on its velocities.
fn upper_pattern(vars: &Vars) -> (Vec<usize>, Vec<usize>) {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for rank in 0..vars.axes.len() {
        for j in 0..vars.width {
            if j < vars.n {
                rowval.extend((0..=j).map(|i| vars.position(rank, i)));
            }
            colptr.push(rowval.len());
        }
    }
    (colptr, rowval)
}

/// The values of [`upper_pattern`] from the block's Hessian blocks, symmetrised so that
/// rounding in the rank-two updates never leaks asymmetry.
fn write_upper(hessian: &BlockBfgs, blk: &Block, out: &mut [f64]) {
    let n = hessian.block();
    let mut k = 0;
    for b in blk.first_hessian_block..blk.first_hessian_block + blk.axes.len() {
        let a = hessian.matrix(b);
        for j in 0..n {
            for i in 0..=j {
                out[k] = 0.5 * (a[i * n + j] + a[j * n + i]);
                k += 1;
            }
        }
    }
}

fn build_solver(
    a: &Assembly,
    p: CscMatrix<f64>,
    q: &[f64],
    b: &[f64],
    st: &DefaultSettings<f64>,
) -> Result<DefaultSolver<f64>, PlanError> {
    let (ri, ci, vi) = a.triplets.clone();
    let amat = CscMatrix::new_from_triplets(a.sources.len(), a.vars.len(), ri, ci, vi);
    DefaultSolver::new(&p, q, &amat, b, &a.cones, st.clone()).map_err(|e| PlanError::Solver(e.to_string()))
}

/// One block of the step QP with its solver.
struct StepBlock {
    blk: Block,
    asm: Assembly,
    solver: DefaultSolver<f64>,
    b: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

/// minimise ½dᵀBd + gᵀd s.t. the rows and cones hold at x + d and ‖d‖∞ ≤ Δ.
pub(crate) struct StepQp {
    set: Constraints,
    red: Reduction,
    blocks: Vec<StepBlock>,
    x: Vec<f64>,
    pub(crate) d: Vec<f64>,
}

impl StepQp {
    pub(crate) fn new(
        set: &Constraints,
        red: &Reduction,
        hessian: &BlockBfgs,
        options: &QpOptions,
    ) -> Result<Self, PlanError> {
        let st = settings(options.max_iterations, options)?;
        let mut out = Vec::new();
        for (blk, asm) in red.blocks().into_iter().zip(assemble(set, red, true)?) {
            let (colptr, rowval) = upper_pattern(&asm.vars);
            let mut p = vec![0.0; rowval.len()];
            write_upper(hessian, &blk, &mut p);
            let len = asm.vars.len();
            let pmat = CscMatrix::new(len, len, colptr, rowval, p.clone());
            // Feasible placeholder data: the first solve rewrites q and b.
            let b = vec![1.0; asm.sources.len()];
            let solver = build_solver(&asm, pmat, &vec![0.0; len], &b, &st)?;
            if !solver.is_data_update_allowed() {
                return Err(PlanError::Solver("Clarabel refuses in-place data updates".into()));
            }
            out.push(StepBlock {
                blk,
                asm,
                solver,
                b,
                p,
                q: vec![0.0; len],
            });
        }
        Ok(Self {
            set: set.clone(),
            red: red.clone(),
            blocks: out,
            x: vec![0.0; set.rows.ncols()],
            d: vec![0.0; red.len()],
        })
    }

    /// Solves the subproblem at the reduced point `z`; on success the step is in `self.d`.
    pub(crate) fn solve(
        &mut self,
        z: &[f64],
        g: &[f64],
        hessian: &BlockBfgs,
        radius: f64,
    ) -> Result<QpResult, PlanError> {
        self.red.expand(z, &mut self.x);
        let (x, set) = (&self.x, &self.set);
        let upd = |e: clarabel::solver::DataUpdateError| PlanError::Solver(e.to_string());
        for sb in &mut self.blocks {
            let blk = &sb.blk;
            for (b, src) in sb.b.iter_mut().zip(&sb.asm.sources) {
                *b = match *src {
                    Source::Equal(r) => set.rows.row(r).lower - set.rows.row(r).dot(x),
                    Source::Upper(r) => (set.rows.row(r).upper - set.rows.row(r).dot(x)).max(0.0),
                    Source::Lower(r) => (set.rows.row(r).dot(x) - set.rows.row(r).lower).max(0.0),
                    Source::TrustUpper(l, c) => radius.min(sb.asm.bounds[l].1 - x[c]).max(0.0),
                    Source::TrustLower(l, c) => radius.min(x[c] - sb.asm.bounds[l].0).max(0.0),
                    Source::ConeRadius(c) => {
                        let cone = &set.cones.cones()[c];
                        cone.bound.max(cone.norm(x))
                    }
                    Source::ConeRow(c, a) => -set.cones.cones()[c].rows[a].eval(x),
                };
            }
            write_upper(hessian, blk, &mut sb.p);
            sb.q.fill(0.0);
            for rank in 0..blk.axes.len() {
                for i in 0..sb.asm.vars.n {
                    sb.q[sb.asm.vars.position(rank, i)] = g[blk.offset + rank * sb.asm.vars.n + i];
                }
            }
            sb.solver.update_P(&sb.p).map_err(upd)?;
            sb.solver.update_q(&sb.q).map_err(upd)?;
            sb.solver.update_b(&sb.b).map_err(upd)?;
            sb.solver.solve();
            let sol = &sb.solver.solution;
            if !status_ok(sol.status) || sol.x.iter().any(|v| !v.is_finite()) {
                return Ok(QpResult::Failed(format!("{:?}", sol.status)));
            }
            for rank in 0..blk.axes.len() {
                for i in 0..sb.asm.vars.n {
                    self.d[blk.offset + rank * sb.asm.vars.n + i] = sol.x[sb.asm.vars.position(rank, i)];
                }
            }
        }
        Ok(QpResult::Step)
    }
}

/// Phase 1: the reduced point whose waypoint positions are nearest to those of `guess` (in the
/// Euclidean norm) among the feasible ones, block by block.
pub(crate) fn project(
    set: &Constraints,
    red: &Reduction,
    guess: &[f64],
    options: &QpOptions,
) -> Result<Vec<f64>, PlanError> {
    let st = settings(options.projection_max_iterations, options)?;
    let x0 = red.x0();
    let mut out = guess.to_vec();
    for (blk, asm) in red.blocks().into_iter().zip(assemble(set, red, false)?) {
        // Over absolute values v = x₀ + (the block's free entries): rows read a·v + (their
        // constant part, from x₀) within their bounds.
        let constant = |cols: &[usize], vals: &[f64]| -> f64 {
            cols.iter()
                .zip(vals)
                .filter(|(c, _)| asm.vars.local(red, **c).is_none())
                .map(|(&c, &v)| v * x0[c])
                .sum()
        };
        let row_const = |r: usize| {
            let row = set.rows.row(r);
            constant(row.cols, row.vals)
        };
        let b: Vec<f64> = asm
            .sources
            .iter()
            .map(|s| match *s {
                Source::Equal(r) => set.rows.row(r).lower - row_const(r),
                Source::Upper(r) => set.rows.row(r).upper - row_const(r),
                Source::Lower(r) => row_const(r) - set.rows.row(r).lower,
                Source::TrustUpper(l, _) => asm.bounds[l].1,
                Source::TrustLower(l, _) => -asm.bounds[l].0,
                Source::ConeRadius(c) => set.cones.cones()[c].bound,
                Source::ConeRow(c, a) => {
                    let r = &set.cones.cones()[c].rows[a];
                    -(r.constant + constant(&r.cols, &r.vals))
                }
            })
            .collect();
        let len = asm.vars.len();
        // ½‖p − guess‖² on the positions only.
        let mut diag = vec![0.0; len];
        let mut q = vec![0.0; len];
        for rank in 0..blk.axes.len() {
            for i in 0..asm.vars.n {
                let l = asm.vars.position(rank, i);
                diag[l] = 1.0;
                q[l] = -guess[blk.offset + rank * asm.vars.n + i];
            }
        }
        let (colptr, rowval, nzval) = {
            let mut colptr = vec![0];
            let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
            for (j, &v) in diag.iter().enumerate() {
                if v != 0.0 {
                    rowval.push(j);
                    nzval.push(v);
                }
                colptr.push(rowval.len());
            }
            (colptr, rowval, nzval)
        };
        let pmat = CscMatrix::new(len, len, colptr, rowval, nzval);
        let mut solver = build_solver(&asm, pmat, &q, &b, &st)?;
        solver.solve();
        let sol = &solver.solution;
        if !status_ok(sol.status) || sol.x.iter().any(|v| !v.is_finite()) {
            return Err(PlanError::Infeasible {
                status: format!("{:?}", sol.status),
            });
        }
        for rank in 0..blk.axes.len() {
            for i in 0..asm.vars.n {
                out[blk.offset + rank * asm.vars.n + i] = sol.x[asm.vars.position(rank, i)];
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::DroneInfo;
    use crate::trajectory::{FeasibilityOptions, InitialState, Layout};

    fn problem(drone: DroneInfo) -> (Reduction, Constraints, Layout) {
        let layout = Layout::new(1, 4, Motion::FreeVelocity, 1.0, 0.1).unwrap();
        let init = [InitialState::at_rest([0.0, 0.0, 1.0])];
        let drones = [drone];
        let opts = FeasibilityOptions {
            world: None,
            terminal_velocity_zero: false,
        };
        let rows = LinearConstraints::feasibility(&layout, &drones, &init, &opts).unwrap();
        let cones = ConeConstraints::new(&layout, &drones, &init).unwrap();
        let red = Reduction::new(layout, &drones, &init, 0, None);
        (red, Constraints { rows, cones }, layout)
    }

    fn expanded(red: &Reduction, layout: &Layout, z: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; layout.len()];
        red.expand(z, &mut x);
        x
    }

    /// Pulled far along a diagonal, the step stops at the speed cone, which the per-axis rows
    /// alone would let it cross by √3.
    #[test]
    fn a_step_respects_the_euclidean_speed_cone() {
        let (red, set, layout) = problem(DroneInfo::new("d", [1.0; 3], [10.0; 3]).with_speed(Some(1.0)));
        assert_eq!(red.blocks().len(), 1, "one block: the cone couples the axes");
        let hessian = BlockBfgs::new(red.hessian_blocks(), red.per_axis(), 1.0);
        let mut qp = StepQp::new(&set, &red, &hessian, &QpOptions::default()).unwrap();
        // Hovering at the start (z = 1 m), a feasible point.
        let n = red.per_axis();
        let z: Vec<f64> = (0..red.len()).map(|i| if i >= 2 * n { 1.0 } else { 0.0 }).collect();
        assert!(set.holds(&expanded(&red, &layout, &z), 1e-9).unwrap());
        let g = vec![-10.0; red.len()];
        assert!(matches!(qp.solve(&z, &g, &hessian, 5.0).unwrap(), QpResult::Step));
        let stepped: Vec<f64> = z.iter().zip(&qp.d).map(|(a, b)| a + b).collect();
        let x = expanded(&red, &layout, &stepped);
        assert!(set.holds(&x, 1e-6).unwrap());
        let peak = set.cones.cones().iter().map(|c| c.norm(&x)).fold(0.0, f64::max);
        assert!(peak > 0.99, "the step uses the speed it may: {peak}");
    }

    #[test]
    fn the_projection_lands_inside_rows_and_cones() {
        let (red, set, layout) = problem(
            DroneInfo::new("d", [1.0; 3], [2.0; 3])
                .with_speed(Some(0.8))
                .with_accel(Some(1.0)),
        );
        let guess: Vec<f64> = (0..red.len()).map(|i| 3.0 * ((i % 5) as f64 - 2.0)).collect();
        assert!(!set.holds(&expanded(&red, &layout, &guess), 1e-6).unwrap());
        let z = project(&set, &red, &guess, &QpOptions::default()).unwrap();
        assert!(set.holds(&expanded(&red, &layout, &z), 1e-6).unwrap());
    }

    #[test]
    fn planar_drones_have_no_z_variables() {
        let (red, set, layout) = problem(DroneInfo::new("d", [1.0; 3], [2.0; 3]).with_altitude(Some(1.0)));
        assert_eq!(red.len(), 2 * layout.segments());
        assert_eq!(red.blocks().len(), 2);
        let guess = vec![3.0; red.len()];
        let z = project(&set, &red, &guess, &QpOptions::default()).unwrap();
        let x = expanded(&red, &layout, &z);
        assert!(set.holds(&x, 1e-6).unwrap());
        for k in 1..=layout.segments() {
            assert_eq!(x[layout.pos(0, k, 2)], 1.0);
            assert_eq!(x[layout.vel(0, k, 2).unwrap()], 0.0);
        }
    }
}
