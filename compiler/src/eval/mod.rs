//! The reference evaluator: exact robustness of φ and φ_s, smooth robustness of φ_s and its
//! gradient, on sampled fleet signals.
//!
//! - Each node is evaluated only at the sample times its parents need: the needed ranges are
//!   propagated from the root (t = 0) once, at construction, and every node's values live in one
//!   flat buffer that is reused across calls (no allocation per evaluation).
//! - ◇/□ cost O(w) per evaluation time, Until/Release O(w + j_max): the inner min over
//!   [t, t + j) is a running prefix (exact min, or SMIN/LSE combined pairwise, which is exact
//!   because LSE is associative), never a nested loop.
//! - The gradient is reverse mode: one forward sweep storing node values, one backward sweep
//!   adding softmax-weighted adjoints into children, recomputing weights from stored values.
//! - Smooth operators are max-shifted ([`ops`]), so any k up to 1e4 and any magnitude is safe.

mod attribution;
pub mod motion;
pub mod ops;
pub mod report;

pub use attribution::{Attribution, SpanRef};
pub use motion::MotionCheck;
pub use report::{EvalReport, ReportError, eval_report};

use crate::check::formula::SignalKind;
use crate::ir::{Inner, Ir, NodeKind, NormTarget, PredFn, Predicate};
use crate::passes::Compiled;
use crate::passes::horizon;
use stlc_runtime::mission::{MissionInfo, SmoothingKind};
use stlc_runtime::spec::{SampleGradient, SampleLayout, Samples, Specification};
use thiserror::Error;

/// Why an evaluation could not run.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum EvalError {
    #[error(
        "the trace has {have} samples per drone, but {what} needs at least {need} (its horizon is {horizon_seconds} s at dt' = {sample_period} s, plus t = 0)"
    )]
    TooFewSamples {
        what: &'static str,
        have: usize,
        need: usize,
        horizon_seconds: f64,
        sample_period: f64,
    },
    #[error("{what} has {got} values, expected {expected} ({drones} drones × {samples} samples × 3 axes)")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
        drones: usize,
        samples: usize,
    },
    #[error("the mission reads velocities, but the trace has none")]
    MissingVelocity,
    #[error("the smoothing sharpness must be positive and finite, got {0}")]
    InvalidSharpness(f64),
}

#[derive(Clone, Copy, Debug)]
enum Sem {
    Exact,
    Smooth { k: f64, kind: SmoothingKind },
}

impl Sem {
    #[inline]
    fn min(self, a: &[f64]) -> f64 {
        match self {
            Sem::Exact => a.iter().copied().fold(f64::INFINITY, f64::min),
            Sem::Smooth { k, .. } => ops::smin(k, a),
        }
    }
    #[inline]
    fn max(self, a: &[f64]) -> f64 {
        match self {
            Sem::Exact => a.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Sem::Smooth {
                k,
                kind: SmoothingKind::Sound,
            } => ops::lme(k, a),
            Sem::Smooth {
                k,
                kind: SmoothingKind::LogSumExp,
            } => ops::lse(k, a),
        }
    }
    #[inline]
    fn min2(self, a: f64, b: f64) -> f64 {
        match self {
            Sem::Exact => a.min(b),
            Sem::Smooth { k, .. } => ops::smin2(k, a, b),
        }
    }
    /// Binary max without LME's offset (the offset depends on the final count, applied later).
    #[inline]
    fn max2(self, a: f64, b: f64) -> f64 {
        match self {
            Sem::Exact => a.max(b),
            Sem::Smooth { k, .. } => ops::lse2(k, a, b),
        }
    }
    /// LME's −ln(m)/k; zero for exact and paper mode.
    #[inline]
    fn max_offset(self, m: usize) -> f64 {
        match self {
            Sem::Smooth {
                k,
                kind: SmoothingKind::Sound,
            } => (m as f64).ln() / k,
            _ => 0.0,
        }
    }
}

/// Where each node's values live: needed evaluation times `lo ..= hi` and the buffer offset.
#[derive(Clone, Debug)]
struct Frame {
    range: Vec<Option<(usize, usize)>>,
    base: Vec<usize>,
    /// Where the smooth forward sweep stores the softmax weights of an ∧/∨/□/◇ node (one row
    /// of `stride` per evaluation time), so that the backward sweep needs no exponentials.
    woff: Vec<usize>,
    stride: Vec<usize>,
}

/// Weight caching is skipped above this many floats (deeply nested long windows).
const WEIGHT_BUDGET: usize = 1 << 24;

impl Frame {
    #[inline]
    fn idx(&self, n: usize, t: usize) -> usize {
        debug_assert!(
            self.range[n].is_some_and(|(l, h)| l <= t && t <= h),
            "node {n} read at {t} outside {:?}",
            self.range[n]
        );
        self.base[n] + t - self.range[n].map_or(0, |r| r.0)
    }
}

/// Scratch space, sized once at construction.
#[derive(Clone, Debug)]
struct Buffers {
    vals: Vec<f64>,
    adj: Vec<f64>,
    args: Vec<f64>,
    prefix: Vec<f64>,
    prefix_adj: Vec<f64>,
    inner: Vec<f64>,
    weights: Vec<f64>,
}

/// An evaluator of one IR formula at t = 0.
#[derive(Clone, Debug)]
pub struct IrEvaluator {
    ir: Ir,
    frame: Frame,
    buf: Buffers,
    /// Samples the evaluator reads (max needed predicate time + 1).
    reads: usize,
    /// Samples a trace must have: hrz + 1 (table form, `semantics.md` §4).
    required: usize,
    horizon_seconds: f64,
    what: &'static str,
    drones: usize,
}

impl IrEvaluator {
    /// An evaluator of `ir` for a fleet of `drones` drones.
    pub fn new(ir: Ir, drones: usize) -> IrEvaluator {
        let n = ir.len();
        let hz = horizon::horizon(&ir);
        let range = ir.needed_ranges();
        let mut base = Vec::with_capacity(n);
        let (mut woff, mut stride) = (vec![usize::MAX; n], vec![0; n]);
        let mut wtotal = 0usize;
        let mut total = 0;
        let (mut fan, mut longest, mut reads) = (1usize, 0usize, 0usize);
        for (id, node) in ir.nodes.iter().enumerate() {
            base.push(total);
            if let Some((lo, hi)) = range[id] {
                total += hi - lo + 1;
                if matches!(node.kind, NodeKind::Pred(_)) {
                    reads = reads.max(hi + 1);
                }
            }
            if let NodeKind::And(k) | NodeKind::Or(k) = &node.kind {
                fan = fan.max(k.len());
            }
            if let Some(w) = node.window() {
                longest = longest.max(w.hi + 2);
            }
            let row = match &node.kind {
                NodeKind::And(k) | NodeKind::Or(k) => k.len(),
                NodeKind::Always(w, _) | NodeKind::Eventually(w, _) => w.count(),
                _ => 0,
            };
            if let (Some((lo, hi)), true) = (range[id], row > 0) {
                woff[id] = wtotal;
                stride[id] = row;
                wtotal = wtotal.saturating_add(row.saturating_mul(hi - lo + 1));
            }
        }
        if wtotal > WEIGHT_BUDGET {
            woff.fill(usize::MAX);
            wtotal = 0;
        }
        IrEvaluator {
            frame: Frame {
                range,
                base,
                woff,
                stride,
            },
            buf: Buffers {
                vals: vec![0.0; total],
                adj: vec![0.0; total],
                args: vec![0.0; fan],
                prefix: vec![0.0; longest + 1],
                prefix_adj: vec![0.0; longest + 1],
                inner: vec![0.0; longest + 1],
                weights: vec![0.0; wtotal],
            },
            reads,
            required: hz.samples + 1,
            horizon_seconds: hz.seconds,
            what: "the formula",
            ir,
            drones,
        }
    }

    fn named(mut self, what: &'static str) -> Self {
        self.what = what;
        self
    }

    pub fn ir(&self) -> &Ir {
        &self.ir
    }

    /// Samples per drone a trace needs: hrz + 1.
    pub fn required_samples(&self) -> usize {
        self.required.max(self.reads)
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
        self.forward(Sem::Exact, &s, layout);
        Ok(self.root_value())
    }

    /// Smooth robustness at t = 0.
    pub fn smooth(&mut self, s: Samples<'_>, samples: usize, k: f64, kind: SmoothingKind) -> Result<f64, EvalError> {
        let layout = self.check(&s, samples)?;
        if !(k.is_finite() && k > 0.0) {
            return Err(EvalError::InvalidSharpness(k));
        }
        self.forward(Sem::Smooth { k, kind }, &s, layout);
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
        self.forward(Sem::Smooth { k, kind }, &s, layout);
        grad.pos.fill(0.0);
        grad.vel.fill(0.0);
        self.backward(k, kind, &s, layout, &mut grad);
        Ok(self.root_value())
    }

    /// The exact value's critical predicate (the argmin/argmax chain from the root).
    pub fn attribution(&mut self, s: Samples<'_>, samples: usize) -> Result<Attribution, EvalError> {
        let layout = self.check(&s, samples)?;
        self.forward(Sem::Exact, &s, layout);
        Ok(attribution::trace_back(&self.ir, &self.frame, &mut self.buf))
    }

    fn root_value(&self) -> f64 {
        self.buf.vals[self.frame.base[self.ir.root()]]
    }

    fn forward(&mut self, sem: Sem, s: &Samples<'_>, layout: SampleLayout) {
        let (ir, fr, buf) = (&self.ir, &self.frame, &mut self.buf);
        for (id, node) in ir.nodes.iter().enumerate() {
            let Some((lo, hi)) = fr.range[id] else { continue };
            if let NodeKind::Pred(p) = &node.kind {
                // The hot loop of every evaluation: one predicate over its needed times.
                let out = &mut buf.vals[fr.base[id]..][..hi - lo + 1];
                for (t, v) in (lo..=hi).zip(out) {
                    *v = pred_value(p, s, layout, t);
                }
                continue;
            }
            for t in lo..=hi {
                let v = match &node.kind {
                    NodeKind::Pred(_) => continue,
                    NodeKind::And(k) | NodeKind::Or(k) => {
                        for (slot, &c) in buf.args.iter_mut().zip(k) {
                            *slot = buf.vals[fr.idx(c, t)];
                        }
                        let a = &buf.args[..k.len()];
                        let is_min = matches!(node.kind, NodeKind::And(_));
                        match (sem, fr.woff[id]) {
                            (Sem::Smooth { k, kind }, off) if off != usize::MAX => {
                                let w = &mut buf.weights[off + (t - lo) * fr.stride[id]..][..a.len()];
                                smooth_weighted(k, kind, is_min, a, w)
                            }
                            _ if is_min => sem.min(a),
                            _ => sem.max(a),
                        }
                    }
                    NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                        let (jlo, jhi) = w.at(t);
                        let a = &buf.vals[fr.idx(*c, t + jlo)..=fr.idx(*c, t + jhi)];
                        let is_min = matches!(node.kind, NodeKind::Always(..));
                        match (sem, fr.woff[id]) {
                            (Sem::Smooth { k, kind }, off) if off != usize::MAX => {
                                let w = &mut buf.weights[off + (t - lo) * fr.stride[id]..][..a.len()];
                                smooth_weighted(k, kind, is_min, a, w)
                            }
                            _ if is_min => sem.min(a),
                            _ => sem.max(a),
                        }
                    }
                    NodeKind::Until { window, inner, pair } => {
                        let m = chain(sem, fr, buf, true, window.at(t), *inner, *pair, t);
                        sem.max(&buf.inner[..m])
                    }
                    NodeKind::Release { window, inner, pair } => {
                        let m = chain(sem, fr, buf, false, window.at(t), *inner, *pair, t);
                        sem.min(&buf.inner[..m])
                    }
                };
                debug_assert!(
                    !v.is_nan() || s.pos.iter().chain(s.vel).any(|x| x.is_nan()),
                    "NaN at node {id}, t = {t}"
                );
                buf.vals[fr.idx(id, t)] = v;
            }
        }
    }

    fn backward(
        &mut self,
        k: f64,
        kind: SmoothingKind,
        s: &Samples<'_>,
        layout: SampleLayout,
        grad: &mut SampleGradient<'_>,
    ) {
        let sem = Sem::Smooth { k, kind };
        let (ir, fr, buf) = (&self.ir, &self.frame, &mut self.buf);
        buf.adj.fill(0.0);
        buf.adj[fr.idx(ir.root(), 0)] = 1.0;
        // Weights from stored values: SMIN's is e^{−k(a − v)}, LSE's e^{k(a − v)}; an LME value
        // is first turned back into its LSE value by adding ln(m)/k.
        let wmin = |a: f64, v: f64| ops::smin_weight(k, a, v);
        let wmax = |a: f64, v: f64| ops::lse_weight(k, a, v);
        let lme_off = |m: usize| {
            if kind == SmoothingKind::Sound {
                (m as f64).ln() / k
            } else {
                0.0
            }
        };
        for (id, node) in ir.nodes.iter().enumerate().rev() {
            let Some((lo, hi)) = fr.range[id] else { continue };
            for t in lo..=hi {
                let g = buf.adj[fr.idx(id, t)];
                if g == 0.0 {
                    continue;
                }
                let v = buf.vals[fr.idx(id, t)];
                let cached = fr.woff[id] != usize::MAX;
                match &node.kind {
                    NodeKind::Pred(p) => pred_grad(p, s, layout, t, g, grad),
                    NodeKind::And(kids) | NodeKind::Or(kids) if cached => {
                        let row = fr.woff[id] + (t - lo) * fr.stride[id];
                        for (i, &c) in kids.iter().enumerate() {
                            let ci = fr.idx(c, t);
                            buf.adj[ci] += g * buf.weights[row + i];
                        }
                    }
                    NodeKind::Always(w, c) | NodeKind::Eventually(w, c) if cached => {
                        let (jlo, jhi) = w.at(t);
                        let i0 = fr.idx(*c, t + jlo);
                        let row = fr.woff[id] + (t - lo) * fr.stride[id];
                        for j in 0..=(jhi - jlo) {
                            buf.adj[i0 + j] += g * buf.weights[row + j];
                        }
                    }
                    NodeKind::And(kids) => {
                        for &c in kids {
                            let i = fr.idx(c, t);
                            buf.adj[i] += g * wmin(buf.vals[i], v);
                        }
                    }
                    NodeKind::Or(kids) => {
                        let v = v + lme_off(kids.len());
                        for &c in kids {
                            let i = fr.idx(c, t);
                            buf.adj[i] += g * wmax(buf.vals[i], v);
                        }
                    }
                    NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                        let (jlo, jhi) = w.at(t);
                        let (i0, i1) = (fr.idx(*c, t + jlo), fr.idx(*c, t + jhi));
                        if matches!(node.kind, NodeKind::Always(..)) {
                            for i in i0..=i1 {
                                buf.adj[i] += g * wmin(buf.vals[i], v);
                            }
                        } else {
                            let v = v + lme_off(i1 - i0 + 1);
                            for i in i0..=i1 {
                                buf.adj[i] += g * wmax(buf.vals[i], v);
                            }
                        }
                    }
                    NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                        let until = matches!(node.kind, NodeKind::Until { .. });
                        let (jlo, jhi) = window.at(t);
                        let m = chain(sem, fr, buf, until, (jlo, jhi), *inner, *pair, t);
                        let [lhs, rhs] = *pair;
                        let outer = if until { v + lme_off(m) } else { v };
                        let n_lhs = jhi + inner.extra();
                        buf.prefix_adj[..=n_lhs].fill(0.0);
                        for j in jlo..=jhi {
                            let cnt = j + inner.extra();
                            let iv = buf.inner[j - jlo];
                            let gj = g * if until { wmax(iv, outer) } else { wmin(iv, outer) };
                            let ri = fr.idx(rhs, t + j);
                            if cnt == 0 {
                                buf.adj[ri] += gj;
                                continue;
                            }
                            let (r, p) = (buf.vals[ri], buf.prefix[cnt]);
                            if until {
                                buf.adj[ri] += gj * wmin(r, iv);
                                buf.prefix_adj[cnt] += gj * wmin(p, iv);
                            } else {
                                let free = iv + lme_off(cnt + 1);
                                buf.adj[ri] += gj * wmax(r, free);
                                buf.prefix_adj[cnt] += gj * wmax(p, free);
                            }
                        }
                        for n in (1..=n_lhs).rev() {
                            let pa = buf.prefix_adj[n];
                            if pa == 0.0 {
                                continue;
                            }
                            let li = fr.idx(lhs, t + n - 1);
                            if n == 1 {
                                buf.adj[li] += pa;
                                continue;
                            }
                            let (x, out, prev) = (buf.vals[li], buf.prefix[n], buf.prefix[n - 1]);
                            let (wx, wp) = if until {
                                (wmin(x, out), wmin(prev, out))
                            } else {
                                (wmax(x, out), wmax(prev, out))
                            };
                            buf.adj[li] += pa * wx;
                            buf.prefix_adj[n - 1] += pa * wp;
                        }
                    }
                }
            }
        }
    }
}

#[inline]
fn smooth_weighted(k: f64, kind: SmoothingKind, is_min: bool, a: &[f64], w: &mut [f64]) -> f64 {
    if is_min {
        ops::smin_weights(k, a, w)
    } else {
        let v = ops::lse_weights(k, a, w);
        match kind {
            SmoothingKind::Sound => v - (a.len() as f64).ln() / k,
            SmoothingKind::LogSumExp => v,
        }
    }
}

/// Fills `prefix[n]` (running min (Until) or offset-free max (Release) of the first n lhs
/// samples from t) and `inner[j − jlo]` (the inner value at outer offset j); returns the number
/// of outer offsets. O(j_max) per call: each prefix extends the previous one by one sample.
#[allow(clippy::too_many_arguments)]
fn chain(
    sem: Sem,
    fr: &Frame,
    buf: &mut Buffers,
    until: bool,
    (jlo, jhi): (usize, usize),
    inner: Inner,
    [lhs, rhs]: [usize; 2],
    t: usize,
) -> usize {
    let n_lhs = jhi + inner.extra();
    for n in 1..=n_lhs {
        let x = buf.vals[fr.idx(lhs, t + n - 1)];
        buf.prefix[n] = if n == 1 {
            x
        } else if until {
            sem.min2(buf.prefix[n - 1], x)
        } else {
            sem.max2(buf.prefix[n - 1], x)
        };
    }
    for j in jlo..=jhi {
        let cnt = j + inner.extra();
        let r = buf.vals[fr.idx(rhs, t + j)];
        buf.inner[j - jlo] = if cnt == 0 {
            r
        } else if until {
            sem.min2(buf.prefix[cnt], r)
        } else {
            sem.max2(buf.prefix[cnt], r) - sem.max_offset(cnt + 1)
        };
    }
    jhi - jlo + 1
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

#[inline]
fn norm_parts(target: &NormTarget, s: &Samples<'_>, layout: SampleLayout, drone: usize, t: usize) -> ([f64; 3], f64) {
    let p = position(s, layout, drone, t);
    let q = match target {
        NormTarget::Drone(e) => position(s, layout, *e, t),
        NormTarget::Point(q) => *q,
    };
    let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    (d, (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
}

/// Below this distance the norm's gradient is undefined; the zero subgradient is used.
const NORM_GUARD: f64 = 1e-12;

pub(crate) fn pred_value(p: &Predicate, s: &Samples<'_>, layout: SampleLayout, t: usize) -> f64 {
    match &p.func {
        PredFn::Affine { terms, constant } => match terms.as_slice() {
            [(sig, c)] => c * signal(s, layout, sig.drone, t, sig.kind) + (constant - p.margin),
            _ => {
                terms
                    .iter()
                    .map(|(sig, c)| c * signal(s, layout, sig.drone, t, sig.kind))
                    .sum::<f64>()
                    + constant
                    - p.margin
            }
        },
        PredFn::Norm {
            drone,
            target,
            sign,
            offset,
        } => {
            let (_, n) = norm_parts(target, s, layout, *drone, t);
            sign * n + offset - p.margin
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
            drone, target, sign, ..
        } => {
            let (d, n) = norm_parts(target, s, layout, *drone, t);
            if n < NORM_GUARD {
                return;
            }
            let i = layout.index(*drone, t, 0);
            let j = match target {
                NormTarget::Drone(e) => Some(layout.index(*e, t, 0)),
                NormTarget::Point(_) => None,
            };
            for (a, da) in d.iter().enumerate() {
                let da = g * sign * da / n;
                grad.pos[i + a] += da;
                if let Some(j) = j {
                    grad.pos[j + a] -= da;
                }
            }
        }
    }
}

/// The reference implementation of [`Specification`] for a compiled mission.
#[derive(Clone, Debug)]
pub struct Evaluator {
    info: MissionInfo,
    phi: IrEvaluator,
    phi_s: IrEvaluator,
}

impl Evaluator {
    pub fn new(c: &Compiled) -> Evaluator {
        let d = c.info.drones.len();
        Evaluator {
            info: c.info.clone(),
            phi: IrEvaluator::new(c.phi.clone(), d).named("the formula"),
            phi_s: IrEvaluator::new(c.phi_s.clone(), d).named("the strictified formula"),
        }
    }
    pub fn info(&self) -> &MissionInfo {
        &self.info
    }
    /// Samples per drone a trace needs for every method: hrz(φ_s) + 1 (φ_s reads at least as
    /// far as φ only up to the plan end).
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
    pub fn smooth_gradient_on(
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
    pub fn strict_attribution_on(&mut self, s: Samples<'_>, samples: usize) -> Result<Attribution, EvalError> {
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
    fn smooth_robustness(&mut self, samples: Samples<'_>, k: f64) -> f64 {
        let n = self.info.samples();
        or_panic(self.smooth_on(samples, n, k))
    }
    fn smooth_gradient(&mut self, samples: Samples<'_>, k: f64, grad: SampleGradient<'_>) -> f64 {
        let n = self.info.samples();
        or_panic(self.smooth_gradient_on(samples, n, k, grad))
    }
}
