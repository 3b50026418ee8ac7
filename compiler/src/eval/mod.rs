//! The reference evaluator: exact robustness of φ and φ_s, smooth robustness of φ_s and its
//! gradient, on sampled fleet signals.
//!
//! - It interprets the IR on the shared `Schedule`: every node at the sample times its
//!   parents need, values in one flat buffer reused across calls (no allocation per
//!   evaluation), the predicates of a fused group computed inside their parent. The code
//!   generator emits specialised code for the same schedule.
//! - All arithmetic is [`stlc_runtime::kernels`]: the exact and smooth folds, the softmax
//!   weights, the Until/Release running prefix and its reverse, the norm and its guard. Generated
//!   code calls the same functions, so the two differ only in what is specialised around them.
//! - ◇/□ cost O(w) per evaluation time, Until/Release O(w + j_max) (a running prefix, never a
//!   nested loop), and so does `Attribution`, which reuses the forward pass's prefix.
//! - The gradient is reverse mode: one forward sweep storing node values, one backward sweep
//!   adding softmax-weighted adjoints into children, weights recomputed from stored values.

mod attribution;
mod leaf;
pub(crate) mod motion;
pub(crate) mod report;
mod sign;

pub use attribution::{Attribution, SpanRef};
pub use motion::MotionCheck;
pub use report::{ContinuousClaim, EvalReport, ReportError, eval_report};

use crate::ir::{Ir, NodeKind, NormTarget, PredFn, Predicate, SignalKind};
use crate::passes::Compiled;
use crate::passes::horizon;
use crate::passes::schedule::Schedule;
use leaf::Leaf;
use std::sync::{Arc, OnceLock};
use stlc_runtime::kernels::{self, Chain, ChainScratch, Exact, Semantics, Smooth};
use stlc_runtime::mission::{MissionInfo, SmoothingKind};
use stlc_runtime::spec::{SampleGradient, SampleLayout, Samples, Specification};
use thiserror::Error;

/// Why an evaluation could not run.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum EvalError {
    #[error(
        "the trace has {have} samples per drone, but {what} needs at least {need} (its horizon is {horizon_seconds} s at dt' = {sample_period} s, plus t = 0)"
    )]
    /// The trace is shorter than the formula's horizon needs.
    TooFewSamples {
        /// Which formula (φ or φ_s) needed the samples.
        what: &'static str,
        /// Samples per drone in the trace.
        have: usize,
        /// Samples per drone the formula reads.
        need: usize,
        /// The formula's horizon, seconds.
        horizon_seconds: f64,
        /// dt', seconds.
        sample_period: f64,
    },
    /// A position or velocity array does not match the layout.
    #[error("{what} has {got} values, expected {expected} ({drones} drones × {samples} samples × 3 axes)")]
    WrongLength {
        /// Which slice, e.g. `the position slice`.
        what: &'static str,
        /// Values the layout needs.
        expected: usize,
        /// Values given.
        got: usize,
        /// Drones in the layout.
        drones: usize,
        /// Samples per drone in the layout.
        samples: usize,
    },
    /// A formula over velocities was evaluated on positions only.
    #[error("the mission reads velocities, but the trace has none")]
    MissingVelocity,
    /// A smoothed evaluation with k ≤ 0 or a non-finite k.
    #[error("the smoothing sharpness must be positive and finite, got {0}")]
    InvalidSharpness(f64),
}

/// Scratch space, sized once at construction.
#[derive(Debug)]
struct Buffers {
    vals: Vec<f64>,
    adj: Vec<f64>,
    /// Whether every adjoint is 0, as a finished backward sweep leaves them.
    adj_clean: bool,
    /// An ∧/∨ node's arguments over at most [`ARG_BATCH`] times: one column of times per
    /// child, then one row of children per time.
    cols: Vec<f64>,
    chain: ChainScratch,
    /// What `vals` holds after a smooth forward pass: its (k, sound) and a copy of the samples
    /// it read, so that a gradient at the same point (the SQP asks for one right after its line
    /// search accepted a point by its value) runs only the backward sweep. `None` after any
    /// other pass.
    smooth_at: Option<(f64, bool)>,
    smooth_pos: Vec<f64>,
    smooth_vel: Vec<f64>,
}

impl Buffers {
    /// Zeroed scratch for `sched`, holding no pass.
    fn for_schedule(sched: &Schedule) -> Buffers {
        Buffers {
            vals: vec![0.0; sched.total],
            adj: vec![0.0; sched.total],
            adj_clean: true,
            cols: vec![0.0; 2 * ARG_BATCH * sched.fan],
            chain: ChainScratch::new(sched.longest + 1),
            smooth_at: None,
            smooth_pos: Vec::new(),
            smooth_vel: Vec::new(),
        }
    }

    /// Records that `vals` holds the smooth forward pass (k, sound) on `s`.
    fn remember_smooth(&mut self, k: f64, sound: bool, s: &Samples<'_>) {
        self.smooth_at = Some((k, sound));
        self.smooth_pos.clear();
        self.smooth_pos.extend_from_slice(s.pos);
        self.smooth_vel.clear();
        self.smooth_vel.extend_from_slice(s.vel);
    }

    /// Whether `vals` already holds the smooth forward pass (k, sound) on `s`. Bitwise
    /// equality of the samples (a NaN never matches, so it is recomputed): the pass is
    /// deterministic, so reusing it gives the very bits a new pass would.
    fn holds_smooth(&self, k: f64, sound: bool, s: &Samples<'_>) -> bool {
        self.smooth_at == Some((k, sound)) && self.smooth_pos == s.pos && self.smooth_vel == s.vel
    }
}

/// An evaluator of one IR formula at t = 0.
///
/// Cloning shares the formula and its schedule (they never change after construction) and
/// gives the copy fresh scratch: the planner hands one copy to every worker and initialiser,
/// and a copy of the value buffers (one value per node and needed time, megabytes for a large
/// fleet) would be written over by its first pass anyway.
#[derive(Debug)]
pub struct IrEvaluator {
    ir: Arc<Ir>,
    sched: Arc<Schedule>,
    /// Every node's predicate, flat (see [`Leaf`]), by node id.
    leaves: Arc<Vec<Leaf>>,
    buf: Buffers,
    /// Samples a trace must have: hrz + 1 of this formula (table form, `docs/semantics.md` §6).
    required: usize,
    horizon_seconds: f64,
    what: &'static str,
    drones: usize,
    /// The root's conjuncts for [`exact_if_positive`](Self::exact_if_positive), built on its
    /// first call and shared by clones (`None`: the root does not split).
    conjuncts: Arc<OnceLock<Option<sign::Conjuncts>>>,
    sign: sign::Scratch,
}

impl IrEvaluator {
    /// An evaluator of `ir` for a fleet of `drones` drones.
    pub fn new(ir: Ir, drones: usize) -> IrEvaluator {
        IrEvaluator::shared(Arc::new(ir), drones)
    }

    /// An evaluator of a formula held elsewhere too (no copy of it).
    pub(crate) fn shared(ir: Arc<Ir>, drones: usize) -> IrEvaluator {
        let hz = horizon::horizon(&ir);
        let sched = Schedule::new(&ir);
        IrEvaluator {
            buf: Buffers::for_schedule(&sched),
            sched: Arc::new(sched),
            leaves: Arc::new(Leaf::all(&ir)),
            required: hz.samples + 1,
            horizon_seconds: hz.seconds,
            what: "the formula",
            ir,
            drones,
            conjuncts: Arc::default(),
            sign: sign::Scratch::default(),
        }
    }

    fn named(mut self, what: &'static str) -> Self {
        self.what = what;
        self
    }

    /// The formula this evaluator runs.
    pub fn ir(&self) -> &Ir {
        &self.ir
    }

    /// Samples per drone a trace needs: hrz + 1.
    pub(crate) fn required_samples(&self) -> usize {
        self.required.max(self.sched.reads)
    }

    fn check(&self, s: &Samples<'_>, samples: usize) -> Result<SampleLayout, EvalError> {
        let layout = SampleLayout {
            drones: self.drones,
            samples,
        };
        if samples < self.required_samples() {
            return Err(EvalError::TooFewSamples {
                what: self.what,
                have: samples,
                need: self.required_samples(),
                horizon_seconds: (self.horizon_seconds * 1e9).round() / 1e9,
                sample_period: self.ir.sample_period,
            });
        }
        let wrong = |what, got| EvalError::WrongLength {
            what,
            expected: layout.len(),
            got,
            drones: self.drones,
            samples,
        };
        if s.pos.len() != layout.len() {
            return Err(wrong("the position slice", s.pos.len()));
        }
        if self.ir.uses_velocity() {
            if s.vel.is_empty() {
                return Err(EvalError::MissingVelocity);
            }
            if s.vel.len() != layout.len() {
                return Err(wrong("the velocity slice", s.vel.len()));
            }
        }
        Ok(layout)
    }

    /// Exact robustness at t = 0 of a trace with `samples` samples per drone.
    pub fn exact(&mut self, s: Samples<'_>, samples: usize) -> Result<f64, EvalError> {
        let layout = self.check(&s, samples)?;
        self.buf.smooth_at = None;
        self.forward(&Exact, false, &s, layout);
        Ok(self.root_value())
    }

    /// [`exact`](Self::exact) when it is positive, `None` when it is not (zero, negative or
    /// NaN), bit for bit; a value that is not positive is not computed: the test stops at the
    /// first of the root's conjuncts that is not positive (`sign.rs`).
    pub fn exact_if_positive(&mut self, s: Samples<'_>, samples: usize) -> Result<Option<f64>, EvalError> {
        let layout = self.check(&s, samples)?;
        self.buf.smooth_at = None;
        let conjuncts = Arc::clone(&self.conjuncts);
        let whole = |me: &mut Self| {
            me.forward(&Exact, false, &s, layout);
            let v = me.root_value();
            Ok((v > 0.0).then_some(v))
        };
        let Some(cs) = conjuncts.get_or_init(|| sign::Conjuncts::of(&self.ir, &self.sched)) else {
            return whole(self);
        };
        self.sign.begin(self.ir.len());
        let n = cs.len();
        let mut least = f64::INFINITY;
        for k in 0..n {
            let i = (self.sign.first + k) % n;
            let (leaf, cone) = cs.get(i);
            let todo = self.sign.take_new(cone);
            self.forward_over(&Exact, false, &s, layout, todo.iter().copied());
            self.sign.todo = todo;
            let v = self.buf.vals[self.sched.index(leaf, 0)];
            if v.is_nan() {
                // How the root's fold treats a NaN is the whole pass's business.
                return whole(self);
            }
            if v <= 0.0 {
                self.sign.first = i;
                return Ok(None);
            }
            least = least.min(v);
        }
        Ok(Some(least))
    }

    /// Smooth robustness at t = 0.
    pub fn smooth(&mut self, s: Samples<'_>, samples: usize, k: f64, kind: SmoothingKind) -> Result<f64, EvalError> {
        let layout = self.check(&s, samples)?;
        if !(k.is_finite() && k > 0.0) {
            return Err(EvalError::InvalidSharpness(k));
        }
        let sound = kind == SmoothingKind::Sound;
        self.forward(&Smooth { k }, sound, &s, layout);
        self.buf.remember_smooth(k, sound, &s);
        Ok(self.root_value())
    }

    /// Smooth robustness and its gradient, written (not added) into `grad`.
    pub fn smooth_gradient(
        &mut self,
        s: Samples<'_>,
        samples: usize,
        k: f64,
        kind: SmoothingKind,
        mut grad: SampleGradient<'_>,
    ) -> Result<f64, EvalError> {
        let layout = self.check(&s, samples)?;
        if !(k.is_finite() && k > 0.0) {
            return Err(EvalError::InvalidSharpness(k));
        }
        let wrong = |what, got| EvalError::WrongLength {
            what,
            expected: layout.len(),
            got,
            drones: self.drones,
            samples,
        };
        if grad.pos.len() != layout.len() {
            return Err(wrong("the position gradient", grad.pos.len()));
        }
        if self.ir.uses_velocity() && grad.vel.len() != layout.len() {
            return Err(wrong("the velocity gradient", grad.vel.len()));
        }
        let sound = kind == SmoothingKind::Sound;
        if !self.buf.holds_smooth(k, sound, &s) {
            self.forward(&Smooth { k }, sound, &s, layout);
            self.buf.remember_smooth(k, sound, &s);
        }
        grad.pos.fill(0.0);
        grad.vel.fill(0.0);
        self.backward(k, sound, &s, layout, &mut grad);
        Ok(self.root_value())
    }

    /// The exact value's critical predicate (the argmin/argmax chain from the root).
    pub(crate) fn attribution(&mut self, s: Samples<'_>, samples: usize) -> Result<Attribution, EvalError> {
        let layout = self.check(&s, samples)?;
        self.buf.smooth_at = None;
        self.forward(&Exact, false, &s, layout);
        Ok(attribution::trace_back(
            &self.ir,
            &self.sched,
            &self.buf.vals,
            &mut self.buf.chain,
            &s,
            layout,
        ))
    }

    fn root_value(&self) -> f64 {
        self.buf.vals[self.sched.index(self.ir.root(), 0)]
    }

    /// Every node's values at its needed times, in topological order. `sound` makes the
    /// smooth max an LME (it passes ln m), which [`Exact`] ignores.
    fn forward<S: Semantics>(&mut self, o: &S, sound: bool, s: &Samples<'_>, layout: SampleLayout) {
        let n = self.ir.nodes.len();
        self.forward_over(o, sound, s, layout, 0..n);
    }

    /// [`forward`](Self::forward) over the nodes `ids` only, each after its children.
    fn forward_over<S: Semantics>(
        &mut self,
        o: &S,
        sound: bool,
        s: &Samples<'_>,
        layout: SampleLayout,
        ids: impl Iterator<Item = usize>,
    ) {
        let (ir, sc, lv, buf) = (&self.ir, &self.sched, &self.leaves, &mut self.buf);
        let ln = |m: usize| if sound { (m as f64).ln() } else { 0.0 };
        for id in ids {
            let node = &ir.nodes[id];
            let Some((lo, hi)) = sc.range[id] else { continue };
            if sc.fused[id] {
                continue;
            }
            let out = sc.index(id, lo);
            match &node.kind {
                NodeKind::Pred(_) => {
                    // The hot loop of every evaluation: one predicate over its needed times.
                    lv[id].fill(ir, s, layout, lo, &mut buf.vals[out..=out + hi - lo]);
                }
                NodeKind::And(k) | NodeKind::Or(k) => {
                    let and = matches!(node.kind, NodeKind::And(_));
                    let ln_m = ln(k.len());
                    let m = k.len();
                    // The children's values a column each over a batch of times (a fused
                    // group's predicates by one dispatch and a strided loop per child,
                    // `Leaf::fill`; other children copied from their stored values), then
                    // transposed to one row of arguments per time: the values `Leaf::value` or
                    // the buffer would give one at a time, so the same bits. A batch's rows are
                    // all written before the first is read: the kernel reads its arguments
                    // with vector loads, which cannot be forwarded from the scalar stores of a
                    // row written just before (a stall of about a dozen cycles per call).
                    let (cols, rows) = buf.cols.split_at_mut(ARG_BATCH * sc.fan);
                    for t0 in (lo..=hi).step_by(ARG_BATCH) {
                        let w = ARG_BATCH.min(hi + 1 - t0);
                        let (cols, rows) = (&mut cols[..m * w], &mut rows[..m * w]);
                        for (col, &c) in cols.chunks_exact_mut(w).zip(k) {
                            if sc.group[id] {
                                lv[c].fill(ir, s, layout, t0, col);
                            } else {
                                let first = sc.index(c, t0);
                                col.copy_from_slice(&buf.vals[first..first + w]);
                            }
                        }
                        for (j, col) in cols.chunks_exact(w).enumerate() {
                            for (i, &v) in col.iter().enumerate() {
                                rows[i * m + j] = v;
                            }
                        }
                        let at = out + (t0 - lo);
                        for (v, a) in buf.vals[at..at + w].iter_mut().zip(rows.chunks_exact(m)) {
                            *v = if and { o.min(a) } else { o.lme(a, ln_m) };
                        }
                    }
                }
                NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                    let always = matches!(node.kind, NodeKind::Always(..));
                    for t in lo..=hi {
                        let (jlo, jhi) = w.at(t);
                        let a = &buf.vals[sc.index(*c, t + jlo)..=sc.index(*c, t + jhi)];
                        let v = if always { o.min(a) } else { o.lme(a, ln(a.len())) };
                        buf.vals[out + t - lo] = v;
                    }
                }
                NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                    let until = matches!(node.kind, NodeKind::Until { .. });
                    for t in lo..=hi {
                        let c = chain_at(sc, until, sound, window.at(t), inner.extra(), *pair, t);
                        let m = kernels::chain(o, &buf.vals, &c, &mut buf.chain);
                        let a = &buf.chain.inner[..m];
                        buf.vals[out + t - lo] = if until { o.lme(a, ln(m)) } else { o.min(a) };
                    }
                }
            }
            debug_assert!(
                buf.vals[out..=out + hi - lo].iter().all(|v| !v.is_nan())
                    || s.pos.iter().chain(s.vel).any(|x| x.is_nan()),
                "NaN at node {id}"
            );
        }
    }

    /// Adjoints from the root down, then into the samples, for the smooth values the forward
    /// pass at sharpness `k` left in the buffer.
    fn backward(&mut self, k: f64, sound: bool, s: &Samples<'_>, layout: SampleLayout, grad: &mut SampleGradient<'_>) {
        let (ir, sc, lv, buf) = (&self.ir, &self.sched, &self.leaves, &mut self.buf);
        // An LME value becomes its LSE value (whose weights are the softmax) by adding ln(m)/k.
        let lme_off = |m: usize| if sound { (m as f64).ln() / k } else { 0.0 };
        // A finished sweep leaves every adjoint 0 (below), so only an unfinished one costs a fill.
        if !buf.adj_clean {
            buf.adj.fill(0.0);
        }
        buf.adj_clean = false;
        buf.adj[sc.index(ir.root(), 0)] = 1.0;
        for (id, node) in ir.nodes.iter().enumerate().rev() {
            let Some((lo, hi)) = sc.range[id] else { continue };
            if sc.fused[id] {
                continue;
            }
            let base = sc.index(id, lo);
            let mut next = lo;
            while next <= hi {
                let me = base + (next - lo);
                // Most adjoints are exactly 0 (weights beyond the cut-off): skip them a run of
                // `SKIP` at a time, one vector comparison instead of a branch each.
                if next + SKIP <= hi + 1 && !buf.adj[me..me + SKIP].iter().fold(false, |a, &g| a | (g != 0.0)) {
                    next += SKIP;
                    continue;
                }
                let t = next;
                next += 1;
                let g = buf.adj[me];
                if g == 0.0 {
                    continue;
                }
                // Read for the last time (the children come later, the parents are done): zero
                // it for the next sweep.
                buf.adj[me] = 0.0;
                let val = buf.vals[me];
                match &node.kind {
                    NodeKind::Pred(_) => lv[id].grad(ir, s, layout, t, g, grad),
                    NodeKind::And(kids) | NodeKind::Or(kids) => {
                        let and = matches!(node.kind, NodeKind::And(_));
                        let val = if and { val } else { val + lme_off(kids.len()) };
                        let w = |a: f64| {
                            if and {
                                kernels::wmin(k, a, val)
                            } else {
                                kernels::wmax(k, a, val)
                            }
                        };
                        for &c in kids {
                            if sc.group[id] {
                                lv[c].adjoint(ir, s, layout, t, |v| g * w(v), grad);
                            } else {
                                let i = sc.index(c, t);
                                buf.adj[i] += g * w(buf.vals[i]);
                            }
                        }
                    }
                    NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                        let (jlo, jhi) = w.at(t);
                        let (i0, i1) = (sc.index(*c, t + jlo), sc.index(*c, t + jhi));
                        if matches!(node.kind, NodeKind::Always(..)) {
                            for i in i0..=i1 {
                                buf.adj[i] += g * kernels::wmin(k, buf.vals[i], val);
                            }
                        } else {
                            let val = val + lme_off(i1 - i0 + 1);
                            for i in i0..=i1 {
                                buf.adj[i] += g * kernels::wmax(k, buf.vals[i], val);
                            }
                        }
                    }
                    NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                        let until = matches!(node.kind, NodeKind::Until { .. });
                        let c = chain_at(sc, until, sound, window.at(t), inner.extra(), *pair, t);
                        kernels::chain_back(k, &buf.vals, &mut buf.adj, &c, g, val, &mut buf.chain);
                    }
                }
            }
        }
        buf.adj_clean = true;
    }
}

/// Times of an ∧/∨ node whose arguments the forward sweep gathers at once.
pub(crate) const ARG_BATCH: usize = 64;

/// Adjoints the backward sweep tests for zero at once.
const SKIP: usize = 8;

/// The predicate of node `id`, a fused group's child.
fn leaf(ir: &Ir, id: usize) -> &Predicate {
    match &ir.node(id).kind {
        NodeKind::Pred(p) => p,
        _ => unreachable!("a fused group's children are predicates"),
    }
}

/// The kernel's view of one Until/Release at time `t` with outer offsets `(jlo, jhi)`.
fn chain_at(
    sc: &Schedule,
    until: bool,
    sound: bool,
    (jlo, jhi): (usize, usize),
    extra: usize,
    [lhs, rhs]: [usize; 2],
    t: usize,
) -> Chain {
    let ((lhs, lhs_lo), (rhs, rhs_lo)) = (sc.origin(lhs, t), sc.origin(rhs, t));
    Chain {
        lhs,
        lhs_lo,
        rhs,
        rhs_lo,
        jlo,
        jhi,
        extra,
        until,
        sound,
    }
}

#[inline]
fn signal(s: &Samples<'_>, layout: SampleLayout, drone: usize, t: usize, kind: SignalKind) -> f64 {
    match kind {
        SignalKind::Pos(a) => s.pos[layout.index(drone, t, a as usize)],
        SignalKind::Vel(a) => s.vel[layout.index(drone, t, a as usize)],
    }
}

#[inline]
fn position(s: &Samples<'_>, layout: SampleLayout, drone: usize, t: usize) -> [f64; 3] {
    let i = layout.index(drone, t, 0);
    [s.pos[i], s.pos[i + 1], s.pos[i + 2]]
}

/// The difference vector of a norm predicate and its length; a planar norm's z component is
/// 0, as generated code writes it.
#[inline]
fn norm_parts(
    target: &NormTarget,
    planar: bool,
    s: &Samples<'_>,
    layout: SampleLayout,
    drone: usize,
    t: usize,
) -> ([f64; 3], f64) {
    let p = position(s, layout, drone, t);
    let q = match target {
        NormTarget::Drone(e) => position(s, layout, *e, t),
        NormTarget::Point(q) => *q,
    };
    let dz = if planar { 0.0 } else { p[2] - q[2] };
    let d = [p[0] - q[0], p[1] - q[1], dz];
    (d, kernels::norm(d))
}

/// μ(x_t) − margin, with the operations of generated code in its order (the terms left to
/// right, then the constant with the margin folded in), so that both compute the same bits.
pub(crate) fn pred_value(p: &Predicate, s: &Samples<'_>, layout: SampleLayout, t: usize) -> f64 {
    match &p.func {
        PredFn::Affine { terms, constant } => {
            let k = constant - p.margin;
            match terms.as_slice() {
                [(sig, c)] => c * signal(s, layout, sig.drone, t, sig.kind) + k,
                _ => {
                    terms
                        .iter()
                        .map(|(sig, c)| c * signal(s, layout, sig.drone, t, sig.kind))
                        .sum::<f64>()
                        + k
                }
            }
        }
        PredFn::Norm {
            drone,
            target,
            sign,
            offset,
            planar,
        } => {
            let (_, n) = norm_parts(target, *planar, s, layout, *drone, t);
            sign * n + (offset - p.margin)
        }
    }
}

fn pred_grad(p: &Predicate, s: &Samples<'_>, layout: SampleLayout, t: usize, g: f64, grad: &mut SampleGradient<'_>) {
    match &p.func {
        PredFn::Affine { terms, .. } => {
            for (sig, c) in terms {
                match sig.kind {
                    SignalKind::Pos(a) => grad.pos[layout.index(sig.drone, t, a as usize)] += g * c,
                    SignalKind::Vel(a) => grad.vel[layout.index(sig.drone, t, a as usize)] += g * c,
                }
            }
        }
        PredFn::Norm {
            drone,
            target,
            sign,
            planar,
            ..
        } => {
            let (d, n) = norm_parts(target, *planar, s, layout, *drone, t);
            let Some(ga) = kernels::norm_gradient(d, n, g * sign) else {
                return;
            };
            let i = layout.index(*drone, t, 0);
            let j = match target {
                NormTarget::Drone(e) => Some(layout.index(*e, t, 0)),
                NormTarget::Point(_) => None,
            };
            // A planar norm has no z gradient (generated code adds nothing there either).
            let axes = if *planar { 2 } else { 3 };
            for (a, da) in ga.into_iter().enumerate().take(axes) {
                grad.pos[i + a] += da;
                if let Some(j) = j {
                    grad.pos[j + a] -= da;
                }
            }
        }
    }
}

impl Clone for IrEvaluator {
    fn clone(&self) -> Self {
        IrEvaluator {
            ir: Arc::clone(&self.ir),
            sched: Arc::clone(&self.sched),
            leaves: Arc::clone(&self.leaves),
            buf: Buffers::for_schedule(&self.sched),
            required: self.required,
            horizon_seconds: self.horizon_seconds,
            what: self.what,
            drones: self.drones,
            conjuncts: Arc::clone(&self.conjuncts),
            sign: sign::Scratch::default(),
        }
    }
}

/// The reference implementation of [`Specification`] for a compiled mission. Clones share the
/// mission data and formulas and own their scratch ([`IrEvaluator`]).
#[derive(Clone, Debug)]
pub struct Evaluator {
    info: Arc<MissionInfo>,
    phi: IrEvaluator,
    phi_s: IrEvaluator,
}

impl Evaluator {
    /// Evaluators for φ and φ_s of a compiled mission.
    pub fn new(c: &Compiled) -> Evaluator {
        let d = c.info.drones.len();
        Evaluator {
            info: Arc::new(c.info.clone()),
            phi: IrEvaluator::new(c.phi.clone(), d).named("the formula"),
            phi_s: IrEvaluator::new(c.phi_s.clone(), d).named("the strictified formula"),
        }
    }
    /// The mission data the evaluator reports through [`Specification::info`].
    pub fn info(&self) -> &MissionInfo {
        &self.info
    }
    /// Samples per drone a trace needs for every method: max(hrz(φ), hrz(φ_s)) + 1, since the
    /// certificate reads φ_s's widened windows (`docs/semantics.md` §6).
    pub fn required_samples(&self) -> usize {
        self.phi.required_samples().max(self.phi_s.required_samples())
    }
    /// ρ(φ) on a trace of `samples` samples per drone.
    pub fn robustness_on(&mut self, s: Samples<'_>, samples: usize) -> Result<f64, EvalError> {
        self.phi.exact(s, samples)
    }
    /// ρ(φ_s) on a trace of `samples` samples per drone.
    pub fn strict_robustness_on(&mut self, s: Samples<'_>, samples: usize) -> Result<f64, EvalError> {
        self.phi_s.exact(s, samples)
    }
    /// ρ̃_k(φ_s) in the mission's smoothing mode.
    pub fn smooth_on(&mut self, s: Samples<'_>, samples: usize, k: f64) -> Result<f64, EvalError> {
        self.phi_s.smooth(s, samples, k, self.info.smoothing.kind)
    }
    pub(crate) fn smooth_gradient_on(
        &mut self,
        s: Samples<'_>,
        samples: usize,
        k: f64,
        grad: SampleGradient<'_>,
    ) -> Result<f64, EvalError> {
        let kind = self.info.smoothing.kind;
        self.phi_s.smooth_gradient(s, samples, k, kind, grad)
    }
    /// Where ρ(φ) is decided.
    pub fn attribution_on(&mut self, s: Samples<'_>, samples: usize) -> Result<Attribution, EvalError> {
        self.phi.attribution(s, samples)
    }
    /// Where ρ(φ_s) is decided.
    pub(crate) fn strict_attribution_on(&mut self, s: Samples<'_>, samples: usize) -> Result<Attribution, EvalError> {
        self.phi_s.attribution(s, samples)
    }
}

fn or_panic<T>(r: Result<T, EvalError>) -> T {
    r.unwrap_or_else(|e| panic!("stlc reference evaluator: {e}"))
}

/// The trait's methods panic on slices of the wrong length, as the trait documents; the
/// `*_on` methods return the error instead.
impl Specification for Evaluator {
    fn info(&self) -> &MissionInfo {
        &self.info
    }
    fn robustness(&mut self, samples: Samples<'_>) -> f64 {
        let n = self.info.samples();
        or_panic(self.robustness_on(samples, n))
    }
    fn strict_robustness(&mut self, samples: Samples<'_>) -> f64 {
        let n = self.info.samples();
        or_panic(self.strict_robustness_on(samples, n))
    }
    fn strict_robustness_if_positive(&mut self, samples: Samples<'_>) -> Option<f64> {
        let n = self.info.samples();
        or_panic(self.phi_s.exact_if_positive(samples, n))
    }
    fn smooth_robustness(&mut self, samples: Samples<'_>, k: f64) -> f64 {
        let n = self.info.samples();
        or_panic(self.smooth_on(samples, n, k))
    }
    fn smooth_gradient(&mut self, samples: Samples<'_>, k: f64, grad: SampleGradient<'_>) -> f64 {
        let n = self.info.samples();
        or_panic(self.smooth_gradient_on(samples, n, k, grad))
    }
    fn smooth_robustness_as(&mut self, samples: Samples<'_>, k: f64, kind: SmoothingKind) -> f64 {
        let n = self.info.samples();
        or_panic(self.phi_s.smooth(samples, n, k, kind))
    }
    fn smooth_gradient_as(
        &mut self,
        samples: Samples<'_>,
        k: f64,
        kind: SmoothingKind,
        grad: SampleGradient<'_>,
    ) -> f64 {
        let n = self.info.samples();
        or_panic(self.phi_s.smooth_gradient(samples, n, k, kind, grad))
    }
}
