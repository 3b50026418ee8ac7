//! One SQP run: continuation on k, QP steps, Armijo backtracking, trust region, damped BFGS.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use super::bfgs::BlockBfgs;
use super::qp::Constraints;
use super::qp::{QpResult, StepQp};
use super::reduce::{ReducedRows, Reduction};
use super::{Control, Mode, PlanError, PlannerOptions, SearchSmoothing, Status};
use crate::mission::{Cost, SmoothingKind};
use crate::spec::{SampleGradient, Samples, Specification};
use crate::trajectory::{InitialState, SplineMap, cost};

/// A specification with the spline map and sample buffers it is evaluated through.
pub(crate) struct Evaluator<S> {
    pub(crate) spec: S,
    pub(crate) map: SplineMap,
    pub(crate) init: Vec<InitialState>,
    uses_velocity: bool,
    pos: Vec<f64>,
    vel: Vec<f64>,
    gpos: Vec<f64>,
    gvel: Vec<f64>,
    xbuf: Vec<f64>,
    gxbuf: Vec<f64>,
    memo: Memo,
}

/// What the last exact ρ(φ_s) and the last smooth value were, by the decision vector they were
/// computed at (bitwise): a specification is a function of the samples, and the samples of x,
/// so a figure asked for again at the same x is the one already computed, bit for bit. The
/// initialiser scores its guess, the first start tests the same point for its certificate, and
/// the plan reports ρ(φ_s) and ρ̃ at the final iterate the search last evaluated.
#[derive(Default)]
struct Memo {
    strict_x: Vec<f64>,
    strict: Option<Strict>,
    smooth_x: Vec<f64>,
    /// (k's bits, kind, value).
    smooth: Option<(u64, SmoothingKind, f64)>,
}

/// An exact ρ(φ_s) as far as it was computed.
#[derive(Clone, Copy)]
enum Strict {
    Value(f64),
    /// Zero, negative or NaN: the certificate test stops before the value.
    NotPositive,
}

impl Memo {
    fn strict_at(&self, x: &[f64]) -> Option<Strict> {
        self.strict.filter(|_| same_bits(&self.strict_x, x))
    }
    fn set_strict(&mut self, x: &[f64], v: Strict) {
        self.strict_x.clear();
        self.strict_x.extend_from_slice(x);
        self.strict = Some(v);
    }
    fn smooth_at(&self, x: &[f64], k: f64, kind: SmoothingKind) -> Option<f64> {
        match self.smooth {
            Some((kb, kd, v)) if kb == k.to_bits() && kd == kind && same_bits(&self.smooth_x, x) => Some(v),
            _ => None,
        }
    }
    fn set_smooth(&mut self, x: &[f64], k: f64, kind: SmoothingKind, v: f64) {
        self.smooth_x.clear();
        self.smooth_x.extend_from_slice(x);
        self.smooth = Some((k.to_bits(), kind, v));
    }
}

/// Equal bit for bit (so −0 ≠ +0, and a NaN matches only the same NaN).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
}

impl<S: Specification> Evaluator<S> {
    pub(crate) fn new(spec: S, map: SplineMap, init: Vec<InitialState>) -> Self {
        let n = map.output_len();
        let uses_velocity = spec.info().uses_velocity;
        let nv = if uses_velocity { n } else { 0 };
        Self {
            spec,
            map,
            init,
            uses_velocity,
            pos: vec![0.0; n],
            vel: vec![0.0; nv],
            gpos: vec![0.0; n],
            gvel: vec![0.0; nv],
            xbuf: Vec::new(),
            gxbuf: Vec::new(),
            memo: Memo::default(),
        }
    }

    fn sample(&mut self, x: &[f64]) -> Result<(), PlanError> {
        let vel = self.uses_velocity.then_some(&mut self.vel[..]);
        self.map.apply(x, &self.init, &mut self.pos, vel, None)?;
        Ok(())
    }

    /// ρ̃_k(φ_s)(L·x) in the mission's smoothing.
    pub(crate) fn smooth(&mut self, x: &[f64], k: f64) -> Result<f64, PlanError> {
        let kind = self.spec.info().smoothing.kind;
        self.smooth_as(x, k, kind)
    }

    /// ρ̃_k(φ_s)(L·x) in the smoothing `kind`.
    pub(crate) fn smooth_as(&mut self, x: &[f64], k: f64, kind: SmoothingKind) -> Result<f64, PlanError> {
        if let Some(v) = self.memo.smooth_at(x, k, kind) {
            return Ok(v);
        }
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        let v = self.spec.smooth_robustness_as(s, k, kind);
        self.memo.set_smooth(x, k, kind, v);
        Ok(v)
    }

    /// ρ̃_k and its gradient Lᵀ·∇ρ̃ with respect to x, written into `gx`.
    fn gradient(&mut self, x: &[f64], k: f64, kind: SmoothingKind, gx: &mut [f64]) -> Result<f64, PlanError> {
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        let g = SampleGradient {
            pos: &mut self.gpos,
            vel: &mut self.gvel,
        };
        let value = self.spec.smooth_gradient_as(s, k, kind, g);
        self.memo.set_smooth(x, k, kind, value);
        let gvel = self.uses_velocity.then_some(&self.gvel[..]);
        self.map.apply_transpose(&self.gpos, gvel, None, gx)?;
        Ok(value)
    }

    fn expand(&mut self, red: &Reduction, z: &[f64]) -> Vec<f64> {
        let mut x = std::mem::take(&mut self.xbuf);
        x.resize(red_len(self), 0.0);
        red.expand(z, &mut x);
        x
    }

    /// ρ̃_k at the reduced point z.
    pub(crate) fn smooth_z(
        &mut self,
        red: &Reduction,
        z: &[f64],
        k: f64,
        kind: SmoothingKind,
    ) -> Result<f64, PlanError> {
        let x = self.expand(red, z);
        let r = self.smooth_as(&x, k, kind);
        self.xbuf = x;
        r
    }

    /// Exact ρ(φ_s) at the reduced point z.
    pub(crate) fn strict_z(&mut self, red: &Reduction, z: &[f64]) -> Result<f64, PlanError> {
        let x = self.expand(red, z);
        let r = self.strict(&x);
        self.xbuf = x;
        r
    }

    /// Exact ρ(φ_s) at the reduced point z when it is positive (the certificate), `None` when
    /// it is not ([`Specification::strict_robustness_if_positive`]).
    pub(crate) fn strict_if_positive_z(&mut self, red: &Reduction, z: &[f64]) -> Result<Option<f64>, PlanError> {
        let x = self.expand(red, z);
        let r = self.strict_if_positive(&x);
        self.xbuf = x;
        r
    }

    /// Exact ρ(φ_s) at x when it is positive, `None` when it is not.
    pub(crate) fn strict_if_positive(&mut self, x: &[f64]) -> Result<Option<f64>, PlanError> {
        match self.memo.strict_at(x) {
            Some(Strict::Value(v)) => return Ok((v > 0.0).then_some(v)),
            Some(Strict::NotPositive) => return Ok(None),
            None => {}
        }
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        let r = self.spec.strict_robustness_if_positive(s);
        self.memo.set_strict(x, r.map_or(Strict::NotPositive, Strict::Value));
        Ok(r)
    }

    /// Boolean mode's certificate test at the reduced point z: exact ρ(φ_s) when positive, and
    /// recorded for `control`'s progress display; the value of an iterate that does not
    /// certify only when someone watches that display.
    pub(crate) fn certificate_z(
        &mut self,
        red: &Reduction,
        z: &[f64],
        control: &super::Control,
    ) -> Result<Option<f64>, PlanError> {
        if control.is_watched() {
            let v = self.strict_z(red, z)?;
            control.record_strict(v);
            return Ok((v > 0.0).then_some(v));
        }
        let strict = self.strict_if_positive_z(red, z)?;
        if let Some(v) = strict {
            control.record_strict(v);
        }
        Ok(strict)
    }

    /// ρ̃_k and its gradient with respect to z, written into `gz`.
    pub(crate) fn gradient_z(
        &mut self,
        red: &Reduction,
        z: &[f64],
        k: f64,
        kind: SmoothingKind,
        gz: &mut [f64],
    ) -> Result<f64, PlanError> {
        let x = self.expand(red, z);
        let mut gx = std::mem::take(&mut self.gxbuf);
        gx.resize(x.len(), 0.0);
        let r = self.gradient(&x, k, kind, &mut gx);
        red.pull_back(&gx, gz);
        self.xbuf = x;
        self.gxbuf = gx;
        r
    }

    /// The cost `cost` at the reduced point z, and its gradient with respect to z in `gz`.
    pub(crate) fn cost_z(
        &mut self,
        red: &Reduction,
        z: &[f64],
        cost: Cost,
        gz: Option<&mut [f64]>,
    ) -> Result<f64, PlanError> {
        let x = self.expand(red, z);
        let layout = *self.map.layout();
        let value = match gz {
            None => cost::value(cost, &layout, &self.init, &x, None),
            Some(gz) => {
                let mut gx = std::mem::take(&mut self.gxbuf);
                gx.clear();
                gx.resize(x.len(), 0.0);
                let v = cost::value(cost, &layout, &self.init, &x, Some(&mut gx));
                red.pull_back(&gx, gz);
                self.gxbuf = gx;
                v
            }
        };
        self.xbuf = x;
        Ok(value?)
    }

    /// Exact ρ(φ_s) on the samples: the certificate alone.
    pub(crate) fn strict(&mut self, x: &[f64]) -> Result<f64, PlanError> {
        if let Some(Strict::Value(v)) = self.memo.strict_at(x) {
            return Ok(v);
        }
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        let v = self.spec.strict_robustness(s);
        self.memo.set_strict(x, Strict::Value(v));
        Ok(v)
    }

    /// Exact (ρ(φ), ρ(φ_s)) on the samples.
    pub(crate) fn exact(&mut self, x: &[f64]) -> Result<(f64, f64), PlanError> {
        let known = match self.memo.strict_at(x) {
            Some(Strict::Value(v)) => Some(v),
            _ => None,
        };
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        let sampled = self.spec.robustness(s);
        let strict = match known {
            Some(v) => v,
            None => {
                let v = self.spec.strict_robustness(s);
                self.memo.set_strict(x, Strict::Value(v));
                v
            }
        };
        Ok((sampled, strict))
    }
}

fn red_len<S: Specification>(ev: &Evaluator<S>) -> usize {
    ev.map.layout().len()
}

/// The sharpness of every continuation stage, ending exactly at `k_final`.
pub(crate) fn stages(k_final: f64, options: &PlannerOptions) -> Vec<f64> {
    let c = &options.continuation;
    let mut k = c.k_start.unwrap_or(k_final / c.start_ratio).min(k_final);
    let mut out = Vec::new();
    while k < k_final / c.k_factor.sqrt() {
        out.push(k);
        k *= c.k_factor;
    }
    out.push(k_final);
    out
}

/// Robust mode measures exact ρ(φ_s) for the caller's progress display every this many
/// iterations (Boolean mode does on every accepted iterate, as its stopping test). Not an
/// option: the measurement only feeds [`Control::best_strict`](super::Control::best_strict),
/// so it changes neither the search nor the plan, and its cost (one exact evaluation per eight
/// iterations) is small next to the gradients.
const PROGRESS_EVERY: usize = 8;

/// What may stop a run from outside: the caller's [`Control`], the deadline, and (Boolean
/// multi-start) a start with a lower index that certified first. Only higher indices are
/// cancelled, so the lowest certifying index wins regardless of timing.
pub(crate) struct Stops<'a> {
    pub(crate) control: &'a Control,
    pub(crate) deadline: Option<Instant>,
    pub(crate) best: Option<&'a AtomicUsize>,
    pub(crate) index: usize,
}

impl Stops<'_> {
    pub(crate) fn check(&self) -> Option<Status> {
        if self.control.is_cancelled() {
            return Some(Status::Interrupted);
        }
        if let Some(b) = self.best
            && b.load(Ordering::Relaxed) < self.index
        {
            return Some(Status::Cancelled);
        }
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Some(Status::TimeBudget);
        }
        None
    }
}

/// The step QP on the solver `QpOptions::solver` names.
enum Step {
    Clarabel(Box<StepQp>),
    Ipm(super::qp_ipm::StepQp),
}

impl Step {
    fn new(
        cons: &Constraints,
        red: &Reduction,
        zset: Option<&ReducedRows>,
        hessian: &BlockBfgs,
        options: &PlannerOptions,
    ) -> Result<Self, PlanError> {
        Ok(match zset {
            Some(z) => Step::Ipm(super::qp_ipm::StepQp::new(
                z,
                hessian,
                &options.qp,
                options.threads != 1,
            )?),
            None => Step::Clarabel(Box::new(StepQp::new(cons, red, hessian, &options.qp)?)),
        })
    }
    fn solve(&mut self, z: &[f64], g: &[f64], hessian: &BlockBfgs, radius: f64) -> Result<QpResult, PlanError> {
        match self {
            Step::Clarabel(qp) => qp.solve(z, g, hessian, radius),
            Step::Ipm(qp) => qp.solve(z, g, hessian, radius),
        }
    }
    fn step(&self) -> &[f64] {
        match self {
            Step::Clarabel(qp) => &qp.d,
            Step::Ipm(qp) => &qp.d,
        }
    }
}

pub(crate) struct RunOutcome {
    pub(crate) x: Vec<f64>,
    pub(crate) hessian: BlockBfgs,
    pub(crate) status: Status,
    pub(crate) iterations: usize,
    /// Exact ρ(φ_s) at `x` when the run measured it there (a Boolean certificate).
    pub(crate) strict: Option<f64>,
}

/// Maximises ρ̃ from the feasible reduced point `x` (rows `cons`, map `red`) through the
/// `stages` of k.
///
/// In Boolean mode the certificate, exact ρ(φ_s) > 0 on the samples, is tested at the start and
/// on every accepted iterate of every stage, and the run stops at the first that has it: the
/// smooth robustness only drives the search.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<S: Specification>(
    ev: &mut Evaluator<S>,
    red: &Reduction,
    cons: &Constraints,
    zset: Option<&ReducedRows>,
    mut x: Vec<f64>,
    mut hessian: BlockBfgs,
    stages: &[f64],
    options: &PlannerOptions,
    stops: &Stops<'_>,
) -> Result<RunOutcome, PlanError> {
    let n = x.len();
    let (tr, ls, hs) = (&options.trust_region, &options.line_search, &options.hessian);
    let boolean = options.mode == Mode::Boolean;
    // Robust mode's progress measurement every few iterations.
    let certified = |ev: &mut Evaluator<S>, x: &[f64]| -> Result<bool, PlanError> {
        let strict = ev.strict_z(red, x)?;
        stops.control.record_strict(strict);
        Ok(strict > 0.0)
    };
    let done = |x: Vec<f64>, hessian, status, iterations, strict| {
        Ok(RunOutcome {
            x,
            hessian,
            status,
            iterations,
            strict,
        })
    };
    if boolean && let Some(v) = ev.certificate_z(red, &x, stops.control)? {
        return done(x, hessian, Status::Certified, 0, Some(v));
    }
    let mut strict = None;
    let mut qp = Step::new(cons, red, zset, &hessian, options)?;
    let (mut g, mut g_new, mut x_new, mut s, mut y) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    // `minimize W * COST`: f = −ρ̃ + W·cost throughout.
    let weighted = ev.spec.info().objective.and_then(|o| o.weight.map(|w| (o.cost, w)));
    let mut cost_g = vec![0.0; if weighted.is_some() { n } else { 0 }];
    let mut radius = tr.initial;
    let mut iterations = 0;
    let mut status = Status::Converged;
    'stages: for (stage, &k) in stages.iter().enumerate() {
        let last = stage + 1 == stages.len();
        let smoothing = search_smoothing(ev, options.search, last);
        // f = −ρ̃ (+ W·cost), minimised; g = ∇f.
        let mut f = objective_gradient(ev, red, &x, k, smoothing, weighted, &mut g, &mut cost_g)?;
        let mut reset_once = false;
        loop {
            if let Some(st) = stops.check() {
                status = st;
                break 'stages;
            }
            if iterations >= options.max_iterations {
                status = Status::MaxIterations;
                break 'stages;
            }
            iterations += 1;
            stops.control.iteration();
            match qp.solve(&x, &g, &hessian, radius)? {
                QpResult::Step => {}
                QpResult::Failed(st) => {
                    // A poor model is the usual cause: restart it once, smaller region.
                    if reset_once {
                        status = Status::QpFailure { solver_status: st };
                        break 'stages;
                    }
                    reset_once = true;
                    hessian.reset(hs.initial_scale);
                    radius = (radius * tr.shrink).max(tr.min);
                    continue;
                }
            }
            let d = qp.step();
            let dnorm = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let gd: f64 = g.iter().zip(d).map(|(a, b)| a * b).sum();
            let pred = -(gd + 0.5 * hessian.quad(d));
            // Intermediate stages only steer toward a basin: solving them loosely saves most of
            // the iterations, and the final stage is solved to the real tolerance.
            let tol = if last {
                options.tolerance
            } else {
                options.continuation.stage_tolerance
            };
            if pred <= tol || dnorm <= options.step_tolerance {
                if last {
                    status = Status::Converged;
                    break 'stages;
                }
                continue 'stages;
            }
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..ls.backtracks {
                for i in 0..n {
                    x_new[i] = x[i] + alpha * d[i];
                }
                let f_try = objective(ev, red, &x_new, k, smoothing, weighted)?;
                if f_try <= f + ls.armijo * alpha * gd {
                    accepted = Some(f_try);
                    break;
                }
                alpha *= ls.factor;
            }
            let Some(f_acc) = accepted else {
                // The model predicts a decrease the objective refuses at every tried length:
                // trust it less.
                radius = (tr.shrink * dnorm).max(tr.min);
                if radius <= tr.min {
                    status = Status::Stalled;
                    if last {
                        break 'stages;
                    }
                    continue 'stages;
                }
                continue;
            };
            let ratio = (f - f_acc) / pred;
            if alpha == 1.0 && ratio > tr.good_ratio && dnorm >= tr.boundary_fraction * radius {
                radius = (tr.grow * radius).min(tr.max);
            } else if alpha < 1.0 {
                radius = (alpha * dnorm).max(tr.min);
            }
            let f_new = objective_gradient(ev, red, &x_new, k, smoothing, weighted, &mut g_new, &mut cost_g)?;
            for i in 0..n {
                s[i] = x_new[i] - x[i];
                y[i] = g_new[i] - g[i];
            }
            hessian.update(&s, &y, hs);
            std::mem::swap(&mut x, &mut x_new);
            std::mem::swap(&mut g, &mut g_new);
            f = f_new;
            reset_once = false;
            if boolean {
                strict = ev.certificate_z(red, &x, stops.control)?;
                if strict.is_some() {
                    status = Status::Certified;
                    break 'stages;
                }
            } else if iterations % PROGRESS_EVERY == 0 {
                certified(ev, &x)?;
            }
        }
    }
    if !boolean {
        let v = ev.strict_z(red, &x)?;
        stops.control.record_strict(v);
        strict = Some(v);
    }
    done(x, hessian, status, iterations, strict)
}

/// `minimize COST` as a tie-breaker: from the certified reduced point `z`, descends the cost
/// by QP steps (a BFGS model of the cost, the same rows and cones, a trust region), accepting
/// a step only when it lowers the cost (Armijo) and keeps exact ρ(φ_s) at or above
/// (1 − slack)·ρ(φ_s)(z) > 0, so the plan stays certified. Returns the point and the
/// iterations spent; `z` itself when it is not certified.
#[allow(clippy::too_many_arguments)]
pub(crate) fn polish<S: Specification>(
    ev: &mut Evaluator<S>,
    red: &Reduction,
    cons: &Constraints,
    zset: Option<&ReducedRows>,
    mut z: Vec<f64>,
    cost: Cost,
    options: &PlannerOptions,
    stops: &Stops<'_>,
) -> Result<(Vec<f64>, usize), PlanError> {
    let (o, tr, ls) = (&options.objective, &options.trust_region, &options.line_search);
    let start = ev.strict_z(red, &z)?;
    if start.is_nan() || start <= 0.0 {
        return Ok((z, 0));
    }
    let floor = (1.0 - o.slack) * start;
    let n = z.len();
    let mut hessian = BlockBfgs::new(red.hessian_blocks(), red.per_axis(), options.hessian.initial_scale);
    let mut qp = Step::new(cons, red, zset, &hessian, options)?;
    let (mut g, mut g_new, mut z_new, mut s, mut y) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut f = ev.cost_z(red, &z, cost, Some(&mut g))?;
    let mut radius = tr.initial;
    let mut iterations = 0;
    while iterations < o.max_iterations && stops.check().is_none() {
        iterations += 1;
        if let QpResult::Failed(_) = qp.solve(&z, &g, &hessian, radius)? {
            break;
        }
        let d = qp.step();
        let dnorm = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let gd: f64 = g.iter().zip(d).map(|(a, b)| a * b).sum();
        let pred = -(gd + 0.5 * hessian.quad(d));
        if pred <= o.tolerance * f.abs() || dnorm <= options.step_tolerance {
            break;
        }
        let mut alpha = 1.0;
        let mut accepted = false;
        for _ in 0..ls.backtracks {
            for i in 0..n {
                z_new[i] = z[i] + alpha * d[i];
            }
            if ev.cost_z(red, &z_new, cost, None)? <= f + ls.armijo * alpha * gd && ev.strict_z(red, &z_new)? >= floor {
                accepted = true;
                break;
            }
            alpha *= ls.factor;
        }
        if !accepted {
            radius = (tr.shrink * dnorm).max(tr.min);
            if radius <= tr.min {
                break;
            }
            continue;
        }
        if alpha == 1.0 && dnorm >= tr.boundary_fraction * radius {
            radius = (tr.grow * radius).min(tr.max);
        } else if alpha < 1.0 {
            radius = (alpha * dnorm).max(tr.min);
        }
        let f_new = ev.cost_z(red, &z_new, cost, Some(&mut g_new))?;
        for i in 0..n {
            s[i] = z_new[i] - z[i];
            y[i] = g_new[i] - g[i];
        }
        hessian.update(&s, &y, &options.hessian);
        std::mem::swap(&mut z, &mut z_new);
        std::mem::swap(&mut g, &mut g_new);
        f = f_new;
    }
    Ok((z, iterations))
}

/// f = −ρ̃_k(z), plus W·cost(z) for a weighted secondary objective.
fn objective<S: Specification>(
    ev: &mut Evaluator<S>,
    red: &Reduction,
    z: &[f64],
    k: f64,
    kind: SmoothingKind,
    weighted: Option<(Cost, f64)>,
) -> Result<f64, PlanError> {
    let mut f = -ev.smooth_z(red, z, k, kind)?;
    if let Some((cost, w)) = weighted {
        f += w * ev.cost_z(red, z, cost, None)?;
    }
    Ok(f)
}

/// f as in [`objective`] and its gradient g (`cost_g`: scratch of z's length when weighted).
#[allow(clippy::too_many_arguments)]
fn objective_gradient<S: Specification>(
    ev: &mut Evaluator<S>,
    red: &Reduction,
    z: &[f64],
    k: f64,
    kind: SmoothingKind,
    weighted: Option<(Cost, f64)>,
    g: &mut [f64],
    cost_g: &mut [f64],
) -> Result<f64, PlanError> {
    let mut f = -ev.gradient_z(red, z, k, kind, g)?;
    g.iter_mut().for_each(|v| *v = -*v);
    if let Some((cost, w)) = weighted {
        f += w * ev.cost_z(red, z, cost, Some(cost_g))?;
        g.iter_mut().zip(cost_g.iter()).for_each(|(a, b)| *a += w * b);
    }
    Ok(f)
}

/// The smoothing of a stage: the mission's own in the final stage, and in the others the one
/// `search` asks for.
fn search_smoothing<S: Specification>(ev: &Evaluator<S>, search: SearchSmoothing, last: bool) -> SmoothingKind {
    match search {
        SearchSmoothing::LseStages if !last => SmoothingKind::LogSumExp,
        _ => ev.spec.info().smoothing.kind,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::{Aabb, DroneInfo, MissionInfo, Motion, SampleGrid, SmoothingInfo};
    use crate::trajectory::Layout;

    /// A specification whose figures are sums of the samples, counting its evaluations.
    struct Counting {
        info: MissionInfo,
        passes: usize,
    }

    impl Counting {
        fn figure(&mut self, s: Samples<'_>, scale: f64) -> f64 {
            self.passes += 1;
            scale * s.pos.iter().sum::<f64>()
        }
    }

    impl Specification for Counting {
        fn info(&self) -> &MissionInfo {
            &self.info
        }
        fn robustness(&mut self, s: Samples<'_>) -> f64 {
            self.figure(s, 1.0)
        }
        fn strict_robustness(&mut self, s: Samples<'_>) -> f64 {
            self.figure(s, 0.5)
        }
        fn smooth_robustness(&mut self, s: Samples<'_>, k: f64) -> f64 {
            self.figure(s, 0.25 / k)
        }
        fn smooth_gradient(&mut self, s: Samples<'_>, k: f64, grad: SampleGradient<'_>) -> f64 {
            grad.pos.fill(0.25 / k);
            grad.vel.fill(0.0);
            self.figure(s, 0.25 / k)
        }
    }

    fn evaluator() -> Evaluator<Counting> {
        let smoothing = SmoothingInfo {
            kind: SmoothingKind::Sound,
            k: 10.0,
            lower_path: 1.0,
            upper_path: 0.0,
        };
        let world = Aabb {
            lo: [-10.0; 3],
            hi: [10.0; 3],
        };
        let drones = vec![DroneInfo::new("d", [1.0; 3], [2.0; 3])];
        let grid = SampleGrid::new(1.0, 0.25, 3.0).unwrap();
        let info = MissionInfo::new("m", drones, world, grid, Motion::FreeVelocity, smoothing);
        let layout = Layout::from_mission(&info).unwrap();
        let init = vec![InitialState::at_rest([0.0; 3])];
        Evaluator::new(Counting { info, passes: 0 }, SplineMap::new(layout), init)
    }

    #[test]
    fn figures_asked_again_at_the_same_point_are_not_evaluated_again() {
        let mut ev = evaluator();
        let n = ev.map.layout().len();
        let x: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        let strict = ev.strict(&x).unwrap();
        assert!(strict > 0.0);
        assert_eq!(ev.spec.passes, 1);
        // The certificate test and the plan's figures at the same x reuse it.
        assert_eq!(ev.strict_if_positive(&x).unwrap(), Some(strict));
        let (sampled, again) = ev.exact(&x).unwrap();
        assert_eq!(again.to_bits(), strict.to_bits());
        assert_eq!(ev.spec.passes, 2, "only ρ(φ) is new");
        assert_eq!(sampled.to_bits(), (2.0 * strict).to_bits());
        // A smooth value after a gradient at the same point and sharpness.
        let mut g = vec![0.0; n];
        let v = ev.gradient(&x, 10.0, SmoothingKind::Sound, &mut g).unwrap();
        assert_eq!(
            ev.smooth_as(&x, 10.0, SmoothingKind::Sound).unwrap().to_bits(),
            v.to_bits()
        );
        assert_eq!(ev.spec.passes, 3);
        // Another sharpness, another kind, or another point is evaluated.
        ev.smooth_as(&x, 20.0, SmoothingKind::Sound).unwrap();
        ev.smooth_as(&x, 20.0, SmoothingKind::LogSumExp).unwrap();
        assert_eq!(ev.spec.passes, 5);
        let mut y = x.clone();
        y[0] = -0.0;
        assert_eq!(x[0].to_bits(), 0.0f64.to_bits());
        ev.strict(&y).unwrap();
        assert_eq!(ev.spec.passes, 6, "−0 is another point, bit for bit");
        ev.strict(&x).unwrap();
        assert_eq!(ev.spec.passes, 7, "only the last point is remembered");
    }

    #[test]
    fn a_certificate_test_that_failed_is_remembered_without_a_value() {
        let mut ev = evaluator();
        let n = ev.map.layout().len();
        let x = vec![-1.0; n];
        assert_eq!(ev.strict_if_positive(&x).unwrap(), None);
        assert_eq!(ev.strict_if_positive(&x).unwrap(), None);
        assert_eq!(ev.spec.passes, 1);
        // The value itself was not computed: asking for it evaluates.
        assert!(ev.strict(&x).unwrap() < 0.0);
        assert_eq!(ev.spec.passes, 2);
    }
}
