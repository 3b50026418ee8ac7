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
//! steps of the first segment) become bounds merged with the trust region. Of the rows the
//! screening keeps, a step QP first sees a working set only (those near active at x or moved
//! close to active by the block's previous step) and takes in the rest only when its solution
//! violates them: the step is still the full QP's, at a fraction of the rows' cost.
//!
//! The blocks of a step are independent, so unless the planner runs on one thread they are
//! solved on the rayon pool, with the same arithmetic per block as in order.

use super::bfgs::BlockBfgs;
use super::ipm::{self, Bound, Problem, Settings, Side, Workspace};
use super::ipm_chain::{self, ChainForm, ChainProblem, ChainWorkspace};
use super::reduce::{ChainRows, ReducedRows, SparseRows};
use super::{PlanError, QpOptions};

use super::qp::QpResult;

use rayon::prelude::*;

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
    /// The block's last step (the start of the working set of the next one).
    d: Vec<f64>,
    /// The screened inequalities of the current step QP.
    cand: Vec<Candidate>,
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
fn blocks(cons: &SparseRows, size: usize) -> Result<Vec<Block>, PlanError> {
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
            cand: Vec::new(),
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

/// The blocks of a QP, in the form of its rows.
enum Blocks {
    Dense(Vec<Block>),
    Chain(Vec<ChainBlock>),
}

/// A step QP with at least this many blocks solves them on the rayon pool (when parallel
/// solving is on): a block of the paper's missions takes tens of microseconds, so below a
/// handful the hand-off to the workers would cost a noticeable share of the solve.
const PARALLEL_MIN_BLOCKS: usize = 6;

/// Runs `solve` on every block, on the current rayon pool when `parallel` and there are enough
/// blocks, else in order on this thread. The blocks are independent and each is solved by the
/// same arithmetic either way, so the results are the same bit for bit; the error returned is
/// that of the first failed block in block order.
fn each_block<B: Send, E: Send>(
    blocks: &mut [B],
    parallel: bool,
    solve: impl Fn(usize, &mut B) -> Result<(), E> + Sync,
) -> Result<(), E> {
    if parallel && blocks.len() >= PARALLEL_MIN_BLOCKS {
        let results: Vec<Result<(), E>> = blocks.par_iter_mut().enumerate().map(|(i, b)| solve(i, b)).collect();
        results.into_iter().collect()
    } else {
        blocks.iter_mut().enumerate().try_for_each(|(i, b)| solve(i, b))
    }
}

/// minimise ½dᵀBd + gᵀd s.t. the rows of `cons` hold at x + d and ‖d‖∞ ≤ Δ.
pub(crate) struct StepQp {
    blocks: Blocks,
    settings: Settings,
    /// Solve the blocks on the rayon pool ([`each_block`]).
    parallel: bool,
    /// Start each block from a working set ([`solve_block`]); off, every screened inequality
    /// is in from the start (the tests compare the two).
    working_set: bool,
    pub(crate) d: Vec<f64>,
}

impl StepQp {
    /// `parallel`: solve the blocks of a step on the rayon pool (the caller's thread pool, or
    /// rayon's global one outside it).
    pub(crate) fn new(
        cons: &ReducedRows,
        hessian: &BlockBfgs,
        options: &QpOptions,
        parallel: bool,
    ) -> Result<Self, PlanError> {
        let (blocks, ncols) = match cons {
            ReducedRows::Sparse(c) => (Blocks::Dense(blocks(c, hessian.block())?), c.ncols),
            ReducedRows::Chain(c) => (Blocks::Chain(chain_blocks(c)?), c.ncols),
        };
        Ok(Self {
            blocks,
            settings: Settings {
                max_iterations: options.max_iterations,
                tolerance: options.tolerance,
                step_fraction: options.step_fraction,
            },
            parallel,
            working_set: true,
            d: vec![0.0; ncols],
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
        let settings = self.settings;
        let blocks = match &mut self.blocks {
            Blocks::Dense(b) => b,
            Blocks::Chain(b) => return solve_chain(b, settings, self.parallel, x, g, hessian, radius, &mut self.d),
        };
        let working_set = self.working_set;
        let solved = each_block(blocks, self.parallel, |bi, blk| {
            solve_block(blk, bi, settings, working_set, x, g, hessian, radius)
        });
        if let Err(f) = solved {
            return Ok(QpResult::Failed(f.to_string()));
        }
        for blk in blocks.iter() {
            self.d[blk.offset..blk.offset + blk.n].copy_from_slice(&blk.d);
        }
        Ok(QpResult::Step)
    }
}

/// The working set of a block's step QP starts with the inequalities whose slack is at most
/// this multiple of what the block's previous step moved them by ...
const WORKING_SET_PREVIOUS: f64 = 2.0;
/// ... or at most this fraction of their reach ‖a‖₁·Δ. Either only decides which inequalities
/// the first solve sees: every screened inequality the solution violates is added and the
/// block solved again, so the step is the full QP's whatever these are.
const WORKING_SET_REACH: f64 = 0.05;
/// Solves of one block with a growing working set before the last one takes every screened
/// inequality.
const WORKING_SET_ROUNDS: usize = 3;

/// One screened inequality of a block's step QP: `sign · (row r · d) ≤ h`, and whether the
/// working set holds it.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    row: usize,
    sign: f64,
    h: f64,
    working: bool,
}

/// One block of [`StepQp::solve`]: its screened rows at `x`, the trust region, and the IPM;
/// the block's step is left in `blk.d`.
///
/// Of the inequalities the screening keeps (those a step inside the trust region could make
/// active), most stay far from active, and forming the IPM's normal matrix costs a rank-one
/// update per stored row at every interior-point iteration. So the block is solved on a working
/// set: the inequalities near active at x or moved close to active by the block's previous
/// step. A solution that satisfies every screened inequality solves the full QP (it is feasible
/// for it and optimal for a relaxation of it); one that does not gets the violated inequalities
/// added and is solved again, and after [`WORKING_SET_ROUNDS`] rounds every screened
/// inequality is in.
#[allow(clippy::too_many_arguments)]
fn solve_block(
    blk: &mut Block,
    bi: usize,
    settings: Settings,
    working_set: bool,
    x: &[f64],
    g: &[f64],
    hessian: &BlockBfgs,
    radius: f64,
) -> Result<(), ipm::Failure> {
    let (o, n) = (blk.offset, blk.n);
    let xb = &x[o..o + n];
    blk.clear();
    blk.cand.clear();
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
        let (lo, hi) = blk.span[r];
        let moved: f64 = a[lo..hi].iter().zip(&blk.d[lo..hi]).map(|(p, q)| p * q).sum();
        let near = |slack: f64| !working_set || slack <= WORKING_SET_PREVIOUS * moved.abs() + WORKING_SET_REACH * reach;
        if upper {
            let h = (u - ax).max(0.0);
            blk.cand.push(Candidate {
                row: r,
                sign: 1.0,
                h,
                working: near(h),
            });
        }
        if lower {
            let h = (ax - l).max(0.0);
            blk.cand.push(Candidate {
                row: r,
                sign: -1.0,
                h,
                working: near(h),
            });
        }
    }
    trust_bounds(&blk.bounds, xb, radius, &mut blk.bnd);
    blk.q.copy_from_slice(&g[o..o + n]);
    let p = hessian.matrix(bi);
    for round in 0..=WORKING_SET_ROUNDS {
        if round == WORKING_SET_ROUNDS {
            blk.cand.iter_mut().for_each(|c| c.working = true);
        }
        blk.g.clear();
        blk.spans.clear();
        blk.sides.clear();
        blk.h.clear();
        let mut last_row = usize::MAX;
        for c in blk.cand.iter().filter(|c| c.working) {
            if c.row != last_row {
                blk.g.extend_from_slice(&blk.rows[c.row * n..(c.row + 1) * n]);
                blk.spans.push(blk.span[c.row]);
                last_row = c.row;
            }
            blk.sides.push(Side {
                row: blk.spans.len() - 1,
                sign: c.sign,
            });
            blk.h.push(c.h);
        }
        let pr = Problem {
            n,
            p: &p,
            q: &blk.q,
            g: &blk.g,
            spans: &blk.spans,
            sides: &blk.sides,
            h: &blk.h,
            bounds: &blk.bnd,
            e_rows: &blk.e_rows,
            e: &blk.e,
        };
        ipm::solve(&pr, settings, &mut blk.ws, &mut blk.d)?;
        let mut complete = true;
        for c in blk.cand.iter_mut().filter(|c| !c.working) {
            let (lo, hi) = blk.span[c.row];
            let a = &blk.rows[c.row * n + lo..c.row * n + hi];
            let ad: f64 = a.iter().zip(&blk.d[lo..hi]).map(|(p, q)| p * q).sum();
            if c.sign * ad > c.h {
                c.working = true;
                complete = false;
            }
        }
        if complete {
            break;
        }
    }
    Ok(())
}

/// The bound rows of a step: the trust region intersected with the single-variable rows.
fn trust_bounds(bounds: &[(f64, f64)], xb: &[f64], radius: f64, out: &mut Vec<Bound>) {
    for (i, &(lo, hi)) in bounds.iter().enumerate() {
        out.push(Bound {
            index: i,
            sign: 1.0,
            h: radius.min(hi - xb[i]).max(0.0),
        });
        out.push(Bound {
            index: i,
            sign: -1.0,
            h: radius.min(xb[i] - lo).max(0.0),
        });
    }
}

/// The bound rows of a projection: the finite sides of the single-variable rows.
fn projection_bounds(bounds: &[(f64, f64)], out: &mut Vec<Bound>) {
    for (i, &(lo, hi)) in bounds.iter().enumerate() {
        if hi.is_finite() {
            out.push(Bound {
                index: i,
                sign: 1.0,
                h: hi,
            });
        }
        if lo.is_finite() {
            out.push(Bound {
                index: i,
                sign: -1.0,
                h: -lo,
            });
        }
    }
}

/// One (drone, axis) block of a long horizon: its rows in chain form, O(1) entries each.
struct ChainBlock {
    offset: usize,
    n: usize,
    k3: f64,
    gain: f64,
    rows: Vec<ChainForm>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// An upper bound on ‖a‖₁ of each row over z (its velocity term bounded through the
    /// recursion), for the screening; an over-estimate only keeps a row that could be left out.
    l1: Vec<f64>,
    bounds: Vec<(f64, f64)>,
    ws: ChainWorkspace,
    g: Vec<ChainForm>,
    h: Vec<f64>,
    bnd: Vec<Bound>,
    e_rows: Vec<ChainForm>,
    e: Vec<f64>,
    q: Vec<f64>,
    d: Vec<f64>,
    /// The state (z_j, w_j) of x, j = 0 … n.
    sz: Vec<f64>,
    sw: Vec<f64>,
    u: Vec<f64>,
    c: Vec<f64>,
    /// The values of the rows at the current x (scratch of [`ChainBlock::eval`]).
    vals: Vec<f64>,
}

impl ChainBlock {
    fn clear(&mut self) {
        self.g.clear();
        self.h.clear();
        self.bnd.clear();
        self.e_rows.clear();
        self.e.clear();
    }

    /// The values of the block's rows at its slice `xb` of x, in `vals`.
    fn eval(&mut self, xb: &[f64], vals: &mut Vec<f64>) {
        self.sz[0] = 0.0;
        self.sw[0] = 0.0;
        for j in 1..=self.n {
            self.sz[j] = xb[j - 1];
            self.sw[j] = self.k3 * (self.sz[j] - self.sz[j - 1]) + self.gain * self.sw[j - 1];
        }
        vals.clear();
        for f in &self.rows {
            let s = f.segment;
            vals.push(f.coef[0] * self.sz[s - 1] + f.coef[1] * self.sw[s - 1] + f.coef[2] * self.sz[s]);
        }
    }

    fn problem<'a>(&'a self, sigma: f64, u: &'a [f64], c: &'a [f64]) -> ChainProblem<'a> {
        ChainProblem {
            n: self.n,
            k3: self.k3,
            gain: self.gain,
            sigma,
            low_rank: u,
            low_rank_weights: c,
            q: &self.q,
            g: &self.g,
            h: &self.h,
            bounds: &self.bnd,
            e_rows: &self.e_rows,
            e: &self.e,
        }
    }
}

/// Splits chain rows into their blocks.
fn chain_blocks(cons: &ChainRows) -> Result<Vec<ChainBlock>, PlanError> {
    let n = cons.n;
    let nb = cons.ncols / n.max(1);
    // |w_j| ≤ c_j·‖z‖∞: c_1 = |k3|, c_j = 2|k3| + |gain|·c_{j−1}.
    let mut vel_l1 = vec![0.0; n + 1];
    for j in 1..=n {
        let twice = if j == 1 { 1.0 } else { 2.0 };
        vel_l1[j] = twice * cons.k3.abs() + cons.gain.abs() * vel_l1[j - 1];
    }
    let mut out: Vec<ChainBlock> = (0..nb)
        .map(|b| ChainBlock {
            offset: b * n,
            n,
            k3: cons.k3,
            gain: cons.gain,
            rows: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
            l1: Vec::new(),
            bounds: vec![(f64::NEG_INFINITY, f64::INFINITY); n],
            ws: ChainWorkspace::default(),
            g: Vec::new(),
            h: Vec::new(),
            bnd: Vec::new(),
            e_rows: Vec::new(),
            e: Vec::new(),
            q: vec![0.0; n],
            d: vec![0.0; n],
            sz: vec![0.0; n + 1],
            sw: vec![0.0; n + 1],
            u: Vec::new(),
            c: Vec::new(),
            vals: Vec::new(),
        })
        .collect();
    for row in &cons.rows {
        let Some(blk) = out.get_mut(row.block) else {
            return Err(PlanError::Solver("a chain row lies outside the QP blocks".into()));
        };
        let [a0, a1, a2] = row.coef;
        if !row.is_equality() && a0 == 0.0 && a1 == 0.0 && a2 != 0.0 {
            let c = row.segment - 1;
            let (l, u) = if a2 > 0.0 {
                (row.lower / a2, row.upper / a2)
            } else {
                (row.upper / a2, row.lower / a2)
            };
            blk.bounds[c] = (blk.bounds[c].0.max(l), blk.bounds[c].1.min(u));
            continue;
        }
        blk.rows.push(ChainForm {
            segment: row.segment,
            coef: row.coef,
        });
        blk.lower.push(row.lower);
        blk.upper.push(row.upper);
        blk.l1.push(a0.abs() + a2.abs() + a1.abs() * vel_l1[row.segment - 1]);
    }
    Ok(out)
}

/// [`StepQp::solve`] for chain blocks.
#[allow(clippy::too_many_arguments)]
fn solve_chain(
    blocks: &mut [ChainBlock],
    settings: Settings,
    parallel: bool,
    x: &[f64],
    g: &[f64],
    hessian: &BlockBfgs,
    radius: f64,
    d: &mut [f64],
) -> Result<QpResult, PlanError> {
    if (0..blocks.len()).any(|bi| hessian.limited(bi).is_none()) {
        return Err(PlanError::Solver(
            "chain QP rows need the limited-memory Hessian".into(),
        ));
    }
    let solved = each_block(blocks, parallel, |bi, blk| {
        let model = hessian.limited(bi).expect("checked above");
        let (o, n) = (blk.offset, blk.n);
        let xb = &x[o..o + n];
        blk.clear();
        let mut vals = std::mem::take(&mut blk.vals);
        blk.eval(xb, &mut vals);
        for (r, &ax) in vals.iter().enumerate() {
            let (l, u, f) = (blk.lower[r], blk.upper[r], blk.rows[r]);
            if l == u {
                blk.e_rows.push(f);
                blk.e.push(l - ax);
                continue;
            }
            let reach = blk.l1[r] * radius * (1.0 + 1e-9);
            if u.is_finite() && u - ax <= reach {
                blk.g.push(f);
                blk.h.push((u - ax).max(0.0));
            }
            if l.is_finite() && ax - l <= reach {
                blk.g.push(ChainForm {
                    segment: f.segment,
                    coef: f.coef.map(|v| -v),
                });
                blk.h.push((ax - l).max(0.0));
            }
        }
        blk.vals = vals;
        trust_bounds(&blk.bounds, xb, radius, &mut blk.bnd);
        blk.q.copy_from_slice(&g[o..o + n]);
        let (mut u, mut c) = (std::mem::take(&mut blk.u), std::mem::take(&mut blk.c));
        model.low_rank(&mut u, &mut c);
        let mut ws = std::mem::take(&mut blk.ws);
        let mut step = std::mem::take(&mut blk.d);
        let result = ipm_chain::solve(&blk.problem(model.sigma(), &u, &c), settings, &mut ws, &mut step);
        (blk.u, blk.c, blk.ws, blk.d) = (u, c, ws, step);
        result.map(|_| ())
    });
    if let Err(f) = solved {
        return Ok(QpResult::Failed(f.to_string()));
    }
    for blk in blocks.iter() {
        d[blk.offset..blk.offset + blk.n].copy_from_slice(&blk.d);
    }
    Ok(QpResult::Step)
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
    let cons = match cons {
        ReducedRows::Sparse(c) => c,
        ReducedRows::Chain(c) => return project_chain(c, guess, settings),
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
        projection_bounds(&blk.bounds, &mut blk.bnd);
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

/// [`project`] for chain rows: P = I.
fn project_chain(cons: &ChainRows, guess: &[f64], settings: Settings) -> Result<Vec<f64>, PlanError> {
    let mut out = guess.to_vec();
    for mut blk in chain_blocks(cons)? {
        let (o, n) = (blk.offset, blk.n);
        for r in 0..blk.rows.len() {
            let (l, u, f) = (blk.lower[r], blk.upper[r], blk.rows[r]);
            if l == u {
                blk.e_rows.push(f);
                blk.e.push(l);
                continue;
            }
            if u.is_finite() {
                blk.g.push(f);
                blk.h.push(u);
            }
            if l.is_finite() {
                blk.g.push(ChainForm {
                    segment: f.segment,
                    coef: f.coef.map(|v| -v),
                });
                blk.h.push(-l);
            }
        }
        projection_bounds(&blk.bounds, &mut blk.bnd);
        for i in 0..n {
            blk.q[i] = -guess[o + i];
        }
        let mut ws = ChainWorkspace::default();
        let mut d = vec![0.0; n];
        ipm_chain::solve(&blk.problem(1.0, &[], &[]), settings, &mut ws, &mut d)
            .map_err(|f| PlanError::Infeasible { status: f.to_string() })?;
        out[o..o + n].copy_from_slice(&d);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two blocks of 8 variables with prefix rows (as a spline's velocity rows are), each
    /// |Σ_{i ≤ j} c_i d_i| ≤ 0.5 around x = 0, pulled across several of them by g.
    fn problem() -> (ReducedRows, Vec<f64>) {
        let n = 8;
        let mut rows = Vec::new();
        for b in 0..2 {
            for j in 0..n {
                let entries = (0..=j).map(|i| (b * n + i, 1.0 + 0.1 * i as f64)).collect();
                rows.push((entries, -0.5, 0.5));
            }
        }
        let g = (0..2 * n).map(|i| if i % 3 == 0 { -2.0 } else { -1.0 }).collect();
        (ReducedRows::Sparse(SparseRows::from_rows(2 * n, &rows)), g)
    }

    #[test]
    fn a_step_from_a_working_set_is_the_step_of_every_screened_row() {
        let (cons, g) = problem();
        let hessian = BlockBfgs::new(2, 8, 1.0);
        let x = vec![0.0; 16];
        let options = QpOptions::default();
        let mut ws = StepQp::new(&cons, &hessian, &options, false).unwrap();
        let mut full = StepQp::new(&cons, &hessian, &options, false).unwrap();
        full.working_set = false;
        // The first step starts from no previous step (a working set of nothing, so the rows
        // must come in through the violations); the second one, pulled the other way, from a
        // previous step that points at the wrong side of every row.
        for sign in [1.0, -1.0] {
            let g: Vec<f64> = g.iter().map(|v| sign * v).collect();
            assert!(matches!(ws.solve(&x, &g, &hessian, 1.0).unwrap(), QpResult::Step));
            assert!(matches!(full.solve(&x, &g, &hessian, 1.0).unwrap(), QpResult::Step));
            let ReducedRows::Sparse(rows) = &cons else {
                unreachable!()
            };
            for row in rows.rows() {
                let ad: f64 = row.cols.iter().zip(row.vals).map(|(&c, v)| v * ws.d[c]).sum();
                assert!(ad <= row.upper + 1e-7 && ad >= row.lower - 1e-7, "{ad} outside the row");
            }
            for (a, b) in ws.d.iter().zip(&full.d) {
                assert!((a - b).abs() < 1e-6, "{:?} vs {:?}", ws.d, full.d);
            }
            // The pull makes some row active, so the screening alone would not have done.
            assert!(ws.d.iter().any(|v| v.abs() < 1.0 - 1e-6));
        }
    }

    #[test]
    fn blocks_solved_on_the_pool_give_the_same_step_bit_for_bit() {
        let n = 4;
        let mut rows = Vec::new();
        for b in 0..8 {
            for j in 0..n {
                let entries = (0..=j).map(|i| (b * n + i, 1.0 + 0.2 * (b + i) as f64)).collect();
                rows.push((entries, -0.3 - 0.05 * b as f64, 0.4));
            }
        }
        let cons = ReducedRows::Sparse(SparseRows::from_rows(8 * n, &rows));
        let hessian = BlockBfgs::new(8, n, 1.0);
        let x = vec![0.0; 8 * n];
        let g: Vec<f64> = (0..8 * n).map(|i| ((i * 7) % 5) as f64 - 2.0).collect();
        let options = QpOptions::default();
        let mut serial = StepQp::new(&cons, &hessian, &options, false).unwrap();
        let mut parallel = StepQp::new(&cons, &hessian, &options, true).unwrap();
        serial.solve(&x, &g, &hessian, 0.7).unwrap();
        parallel.solve(&x, &g, &hessian, 0.7).unwrap();
        assert_eq!(serial.d, parallel.d);
    }
}
