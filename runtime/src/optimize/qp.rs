//! The QP subproblem in the step d and the phase-1 projection, both solved by Clarabel.
//!
//! One [`StepQp`] lives for a whole SQP run: its sparsity pattern (block-diagonal P, the
//! constraint rows and the ℓ∞ trust region) never changes, so every iteration only rewrites
//! P's values, q and b in place (presolve off, which Clarabel requires for updates).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};

use super::bfgs::BlockBfgs;
use super::reduce::{ReducedRow, ReducedRows};
use super::{PlanError, QpOptions};

/// Where one Clarabel row comes from. Clarabel's nonnegative cone reads `A·d ≤ b`.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// a·d = e − a·x.
    Equal { row: usize },
    /// a·d ≤ u − a·x.
    Upper { row: usize },
    /// −a·d ≤ a·x − l.
    Lower { row: usize },
    /// d_i ≤ min(Δ, hi_i − x_i): the trust region merged with the variable's own bounds.
    TrustUpper { col: usize },
    /// −d_i ≤ min(Δ, x_i − lo_i).
    TrustLower { col: usize },
}

fn settings(max_iter: u32, o: &QpOptions) -> Result<DefaultSettings<f64>, PlanError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .max_iter(max_iter)
        .tol_gap_abs(o.tol_gap_abs)
        .tol_gap_rel(o.tol_gap_rel)
        .tol_feas(o.tol_feas)
        // These QPs are small and well conditioned; refinement doubled the solve time for no
        // change in the SQP's path (measured on the reach-avoid benchmark).
        .iterative_refinement_enable(false)
        .build()
        .map_err(|e| PlanError::Solver(e.to_string()))
}

/// Clarabel rows for `cons`: equalities first (the zero cone), then both sides of every
/// inequality with a finite bound, then `extra` trust-region pairs per variable.
struct Rows {
    sources: Vec<Source>,
    eq: usize,
    triplets: (Vec<usize>, Vec<usize>, Vec<f64>),
    /// With a trust region: per variable, the intersection of its single-variable rows.
    bounds: Vec<(f64, f64)>,
}

/// A row `l ≤ a·z_c ≤ u` on one variable (an acceleration box in layout D, a world box in
/// stop-and-go), which the trust region rows absorb as bounds on z_c: two fewer rows each.
fn variable_bound(row: &ReducedRow<'_>) -> Option<(usize, f64, f64)> {
    if row.is_equality() || row.cols.len() != 1 || row.vals[0] == 0.0 {
        return None;
    }
    let a = row.vals[0];
    let (l, u) = if a > 0.0 {
        (row.lower / a, row.upper / a)
    } else {
        (row.upper / a, row.lower / a)
    };
    Some((row.cols[0], l, u))
}

fn rows(cons: &ReducedRows, trust: bool) -> Rows {
    let mut sources = Vec::new();
    let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
    let mut add = |sources: &mut Vec<Source>, src: Source, sign: f64, r: usize| {
        let row = cons.row(r);
        let j = sources.len();
        for (&c, &v) in row.cols.iter().zip(row.vals) {
            ri.push(j);
            ci.push(c);
            vi.push(sign * v);
        }
        sources.push(src);
    };
    for (r, row) in cons.rows().enumerate() {
        if row.is_equality() {
            add(&mut sources, Source::Equal { row: r }, 1.0, r);
        }
    }
    let eq = sources.len();
    let mut bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); if trust { cons.ncols() } else { 0 }];
    for (r, row) in cons.rows().enumerate() {
        if row.is_equality() {
            continue;
        }
        if trust && let Some((c, l, u)) = variable_bound(&row) {
            bounds[c] = (bounds[c].0.max(l), bounds[c].1.min(u));
            continue;
        }
        if row.upper.is_finite() {
            add(&mut sources, Source::Upper { row: r }, 1.0, r);
        }
        if row.lower.is_finite() {
            add(&mut sources, Source::Lower { row: r }, -1.0, r);
        }
    }
    if trust {
        for i in 0..cons.ncols() {
            for (sign, src) in [
                (1.0, Source::TrustUpper { col: i }),
                (-1.0, Source::TrustLower { col: i }),
            ] {
                ri.push(sources.len());
                ci.push(i);
                vi.push(sign);
                sources.push(src);
            }
        }
    }
    Rows {
        sources,
        eq,
        triplets: (ri, ci, vi),
        bounds,
    }
}

fn cones(rows: &Rows) -> Vec<SupportedConeT<f64>> {
    let mut c = Vec::with_capacity(2);
    if rows.eq > 0 {
        c.push(ZeroConeT(rows.eq));
    }
    if rows.sources.len() > rows.eq {
        c.push(NonnegativeConeT(rows.sources.len() - rows.eq));
    }
    c
}

fn status_ok(s: SolverStatus) -> bool {
    matches!(s, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

/// The outcome of one QP solve.
pub(crate) enum QpResult {
    Step,
    Failed(String),
}

/// minimise ½dᵀBd + gᵀd s.t. the rows of `cons` hold at x + d and ‖d‖∞ ≤ Δ.
pub(crate) struct StepQp {
    solver: DefaultSolver<f64>,
    sources: Vec<Source>,
    bounds: Vec<(f64, f64)>,
    cons: ReducedRows,
    ax: Vec<f64>,
    b: Vec<f64>,
    pnz: Vec<f64>,
    q: Vec<f64>,
    pub(crate) d: Vec<f64>,
}

impl StepQp {
    pub(crate) fn new(cons: &ReducedRows, hessian: &BlockBfgs, options: &QpOptions) -> Result<Self, PlanError> {
        let n = cons.ncols();
        let rows = rows(cons, true);
        let (ri, ci, vi) = &rows.triplets;
        let a = CscMatrix::new_from_triplets(rows.sources.len(), n, ri.clone(), ci.clone(), vi.clone());
        let (colptr, rowval) = hessian.upper_pattern();
        let mut pnz = vec![0.0; hessian.upper_len()];
        hessian.write_upper(&mut pnz);
        let p = CscMatrix::new(n, n, colptr, rowval, pnz.clone());
        let b = vec![1.0; rows.sources.len()];
        let solver = DefaultSolver::new(
            &p,
            &vec![0.0; n],
            &a,
            &b,
            &cones(&rows),
            settings(options.max_iterations, options)?,
        )
        .map_err(|e| PlanError::Solver(e.to_string()))?;
        if !solver.is_data_update_allowed() {
            return Err(PlanError::Solver("Clarabel refuses in-place data updates".into()));
        }
        Ok(Self {
            solver,
            sources: rows.sources,
            bounds: rows.bounds,
            cons: cons.clone(),
            ax: vec![0.0; cons.len()],
            b,
            pnz,
            q: vec![0.0; n],
            d: vec![0.0; n],
        })
    }

    /// Solves the subproblem at `x`; on success the step is in `self.d`.
    pub(crate) fn solve(
        &mut self,
        x: &[f64],
        g: &[f64],
        hessian: &BlockBfgs,
        radius: f64,
    ) -> Result<QpResult, PlanError> {
        for (r, ax) in self.ax.iter_mut().enumerate() {
            *ax = self.cons.row(r).dot(x);
        }
        let (lower, upper) = (self.cons.lower(), self.cons.upper());
        for (b, src) in self.b.iter_mut().zip(&self.sources) {
            *b = match *src {
                Source::Equal { row } => lower[row] - self.ax[row],
                // A row that x violates by rounding gets a zero right-hand side: d = 0 then stays
                // feasible and the trust region can never make the QP infeasible.
                Source::Upper { row } => (upper[row] - self.ax[row]).max(0.0),
                Source::Lower { row } => (self.ax[row] - lower[row]).max(0.0),
                Source::TrustUpper { col } => radius.min(self.bounds[col].1 - x[col]).max(0.0),
                Source::TrustLower { col } => radius.min(x[col] - self.bounds[col].0).max(0.0),
            };
        }
        hessian.write_upper(&mut self.pnz);
        let upd = |e: clarabel::solver::DataUpdateError| PlanError::Solver(e.to_string());
        self.solver.update_P(&self.pnz).map_err(upd)?;
        self.q.copy_from_slice(g);
        self.solver.update_q(&self.q).map_err(upd)?;
        self.solver.update_b(&self.b).map_err(upd)?;
        self.solver.solve();
        let status = self.solver.solution.status;
        if !status_ok(status) || self.solver.solution.x.iter().any(|v| !v.is_finite()) {
            return Ok(QpResult::Failed(format!("{status:?}")));
        }
        self.d.copy_from_slice(&self.solver.solution.x);
        Ok(QpResult::Step)
    }
}

/// Phase 1: the point of the constraint set nearest to `guess` in the Euclidean norm.
pub(crate) fn project(cons: &ReducedRows, guess: &[f64], options: &QpOptions) -> Result<Vec<f64>, PlanError> {
    let n = cons.ncols();
    let rows = rows(cons, false);
    let (ri, ci, vi) = &rows.triplets;
    let a = CscMatrix::new_from_triplets(rows.sources.len(), n, ri.clone(), ci.clone(), vi.clone());
    let (lower, upper) = (cons.lower(), cons.upper());
    let b: Vec<f64> = rows
        .sources
        .iter()
        .map(|s| match *s {
            Source::Equal { row } => lower[row],
            Source::Upper { row } => upper[row],
            Source::Lower { row } => -lower[row],
            Source::TrustUpper { .. } | Source::TrustLower { .. } => unreachable!("phase 1 has no trust region"),
        })
        .collect();
    let p = CscMatrix::identity(n);
    let q: Vec<f64> = guess.iter().map(|v| -v).collect();
    let mut solver = DefaultSolver::new(
        &p,
        &q,
        &a,
        &b,
        &cones(&rows),
        settings(options.projection_max_iterations, options)?,
    )
    .map_err(|e| PlanError::Solver(e.to_string()))?;
    solver.solve();
    let status = solver.solution.status;
    if !status_ok(status) {
        return Err(PlanError::Infeasible {
            status: format!("{status:?}"),
        });
    }
    Ok(solver.solution.x.clone())
}
