//! The QP subproblem and the phase-1 projection on the dense IPM (`QpSolver::DenseIpm`),
//! block by block, for missions without Euclidean bounds.
//!
//! Every feasibility row lies on one axis of one drone, and the Hessian model is
//! block-diagonal over the same (drone, axis) blocks ([`BlockBfgs`]), so both QPs split into
//! 3·D independent problems of N variables (the free waypoints of one axis). Each is solved by
//! the dense interior-point method of [`super::ipm`]: for the few dozen variables of a block
//! that costs microseconds, far less than one sparse factorisation of the whole fleet's KKT
//! system, and memory grows with the blocks, not with their product.
//!
//! Rows that no step inside the trust region can make active (slack > ‖a‖₁·Δ, since
//! |a·d| ≤ ‖a‖₁‖d‖∞) are left out of the step QP: an exact screening that shrinks the
//! problems as the trust region shrinks. Rows on a single variable (world bounds, stop-and-go
//! steps of the first segment) become bounds merged with the trust region.

use super::bfgs::BlockBfgs;
use super::ipm::{self, Bound, Problem, Settings, Side, Workspace};
use super::reduce::ReducedRows;
use super::{PlanError, QpOptions};

use super::qp::QpResult;

/// One (drone, axis) block: its rows, dense over its `n` variables.
struct Block {
    offset: usize,
    n: usize,
    rows: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// ‖a‖₁ of each row, for the screening.
    l1: Vec<f64>,
    /// The nonzero columns `lo..hi` of each row.
    span: Vec<(usize, usize)>,
    /// Per variable, the intersection of its single-variable rows.
    bounds: Vec<(f64, f64)>,
    ws: Workspace,
    /// The rows of the current QP (each once, whether one or both of its sides are in), their
    /// spans, and the inequalities on them with their right-hand sides.
    g: Vec<f64>,
    spans: Vec<(usize, usize)>,
    sides: Vec<Side>,
    h: Vec<f64>,
    bnd: Vec<Bound>,
    e_rows: Vec<f64>,
    e: Vec<f64>,
    q: Vec<f64>,
    d: Vec<f64>,
}

impl Block {
    fn rows(&self) -> usize {
        self.lower.len()
    }
    fn row(&self, r: usize) -> &[f64] {
        &self.rows[r * self.n..(r + 1) * self.n]
    }
    fn clear(&mut self) {
        self.g.clear();
        self.spans.clear();
        self.sides.clear();
        self.h.clear();
        self.bnd.clear();
        self.e_rows.clear();
        self.e.clear();
    }
}

/// Splits `cons` into blocks of `size` consecutive variables.
fn blocks(cons: &ReducedRows, size: usize) -> Result<Vec<Block>, PlanError> {
    let nb = cons.ncols / size.max(1);
    let mut out: Vec<Block> = (0..nb)
        .map(|b| Block {
            offset: b * size,
            n: size,
            rows: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
            l1: Vec::new(),
            span: Vec::new(),
            bounds: vec![(f64::NEG_INFINITY, f64::INFINITY); size],
            ws: Workspace::default(),
            g: Vec::new(),
            spans: Vec::new(),
            sides: Vec::new(),
            h: Vec::new(),
            bnd: Vec::new(),
            e_rows: Vec::new(),
            e: Vec::new(),
            q: vec![0.0; size],
            d: vec![0.0; size],
        })
        .collect();
    for row in cons.rows() {
        let Some(&first) = row.cols.first() else { continue };
        let b = first / size;
        if row.cols.iter().any(|&c| c / size != b) || b >= nb {
            return Err(PlanError::Solver("a feasibility row couples two QP blocks".into()));
        }
        let blk = &mut out[b];
        if !row.is_equality() && row.cols.len() == 1 && row.vals[0] != 0.0 {
            let (c, a) = (row.cols[0] - blk.offset, row.vals[0]);
            let (l, u) = if a > 0.0 {
                (row.lower / a, row.upper / a)
            } else {
                (row.upper / a, row.lower / a)
            };
            blk.bounds[c] = (blk.bounds[c].0.max(l), blk.bounds[c].1.min(u));
            continue;
        }
        let start = blk.rows.len();
        blk.rows.resize(start + size, 0.0);
        for (&c, &v) in row.cols.iter().zip(row.vals) {
            blk.rows[start + c - blk.offset] = v;
        }
        blk.lower.push(row.lower);
        blk.upper.push(row.upper);
        blk.l1.push(row.vals.iter().map(|v| v.abs()).sum());
        let local = row.cols.iter().map(|&c| c - blk.offset);
        blk.span
            .push((local.clone().min().unwrap_or(0), local.max().map_or(0, |m| m + 1)));
    }
    Ok(out)
}

/// minimise ½dᵀBd + gᵀd s.t. the rows of `cons` hold at x + d and ‖d‖∞ ≤ Δ.
pub(crate) struct StepQp {
    blocks: Vec<Block>,
    settings: Settings,
    pub(crate) d: Vec<f64>,
}

impl StepQp {
    pub(crate) fn new(cons: &ReducedRows, hessian: &BlockBfgs, options: &QpOptions) -> Result<Self, PlanError> {
        Ok(Self {
            blocks: blocks(cons, hessian.block())?,
            settings: Settings {
                max_iterations: options.max_iterations,
                tolerance: options.tolerance,
                step_fraction: options.step_fraction,
            },
            d: vec![0.0; cons.ncols],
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
        for (bi, blk) in self.blocks.iter_mut().enumerate() {
            let (o, n) = (blk.offset, blk.n);
            let xb = &x[o..o + n];
            blk.clear();
            for r in 0..blk.rows() {
                let a = &blk.rows[r * n..(r + 1) * n];
                let ax: f64 = a.iter().zip(xb).map(|(p, q)| p * q).sum();
                let (l, u) = (blk.lower[r], blk.upper[r]);
                if l == u {
                    blk.e_rows.extend_from_slice(a);
                    blk.e.push(l - ax);
                    continue;
                }
                // A row x violates by rounding gets a zero right-hand side: d = 0 stays feasible.
                let reach = blk.l1[r] * radius * (1.0 + 1e-9);
                let upper = u.is_finite() && u - ax <= reach;
                let lower = l.is_finite() && ax - l <= reach;
                if !(upper || lower) {
                    continue;
                }
                let row = blk.spans.len();
                blk.g.extend_from_slice(a);
                blk.spans.push(blk.span[r]);
                if upper {
                    blk.sides.push(Side { row, sign: 1.0 });
                    blk.h.push((u - ax).max(0.0));
                }
                if lower {
                    blk.sides.push(Side { row, sign: -1.0 });
                    blk.h.push((ax - l).max(0.0));
                }
            }
            for (i, &(lo, hi)) in blk.bounds.iter().enumerate() {
                blk.bnd.push(Bound {
                    index: i,
                    sign: 1.0,
                    h: radius.min(hi - xb[i]).max(0.0),
                });
                blk.bnd.push(Bound {
                    index: i,
                    sign: -1.0,
                    h: radius.min(xb[i] - lo).max(0.0),
                });
            }
            blk.q.copy_from_slice(&g[o..o + n]);
            let pr = Problem {
                n,
                p: hessian.matrix(bi),
                q: &blk.q,
                g: &blk.g,
                spans: &blk.spans,
                sides: &blk.sides,
                h: &blk.h,
                bounds: &blk.bnd,
                e_rows: &blk.e_rows,
                e: &blk.e,
            };
            if let Err(f) = ipm::solve(&pr, self.settings, &mut blk.ws, &mut blk.d) {
                return Ok(QpResult::Failed(f.to_string()));
            }
            self.d[o..o + n].copy_from_slice(&blk.d);
        }
        Ok(QpResult::Step)
    }
}

/// Phase 1: the point of the constraint set nearest to `guess` in the Euclidean norm, block by
/// block (`size` variables each).
pub(crate) fn project(
    cons: &ReducedRows,
    guess: &[f64],
    size: usize,
    options: &QpOptions,
) -> Result<Vec<f64>, PlanError> {
    let settings = Settings {
        max_iterations: options.projection_max_iterations,
        tolerance: options.tolerance,
        step_fraction: options.step_fraction,
    };
    let mut out = guess.to_vec();
    let mut identity: Vec<f64> = Vec::new();
    for mut blk in blocks(cons, size)? {
        let (o, n) = (blk.offset, blk.n);
        identity.clear();
        identity.resize(n * n, 0.0);
        for i in 0..n {
            identity[i * n + i] = 1.0;
        }
        for r in 0..blk.rows() {
            let (l, u) = (blk.lower[r], blk.upper[r]);
            let a = blk.row(r).to_vec();
            if l == u {
                blk.e_rows.extend_from_slice(&a);
                blk.e.push(l);
                continue;
            }
            if !(u.is_finite() || l.is_finite()) {
                continue;
            }
            let row = blk.spans.len();
            blk.g.extend_from_slice(&a);
            blk.spans.push(blk.span[r]);
            if u.is_finite() {
                blk.sides.push(Side { row, sign: 1.0 });
                blk.h.push(u);
            }
            if l.is_finite() {
                blk.sides.push(Side { row, sign: -1.0 });
                blk.h.push(-l);
            }
        }
        for (i, &(lo, hi)) in blk.bounds.iter().enumerate() {
            if hi.is_finite() {
                blk.bnd.push(Bound {
                    index: i,
                    sign: 1.0,
                    h: hi,
                });
            }
            if lo.is_finite() {
                blk.bnd.push(Bound {
                    index: i,
                    sign: -1.0,
                    h: -lo,
                });
            }
        }
        for i in 0..n {
            blk.q[i] = -guess[o + i];
        }
        let pr = Problem {
            n,
            p: &identity,
            q: &blk.q,
            g: &blk.g,
            spans: &blk.spans,
            sides: &blk.sides,
            h: &blk.h,
            bounds: &blk.bnd,
            e_rows: &blk.e_rows,
            e: &blk.e,
        };
        ipm::solve(&pr, settings, &mut blk.ws, &mut blk.d)
            .map_err(|f| PlanError::Infeasible { status: f.to_string() })?;
        out[o..o + n].copy_from_slice(&blk.d);
    }
    Ok(out)
}
