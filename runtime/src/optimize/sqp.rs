//! One SQP run: continuation on k, QP steps, Armijo backtracking, trust region, damped BFGS.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use super::bfgs::BlockBfgs;
use super::qp::{QpResult, StepQp};
use super::reduce::{ReducedRows, Reduction};
use super::{Mode, PlanError, PlannerOptions, Status};
use crate::spec::{SampleGradient, Samples, Specification};
use crate::trajectory::{InitialState, SplineMap};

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
        }
    }

    fn sample(&mut self, x: &[f64]) -> Result<(), PlanError> {
        let vel = self.uses_velocity.then_some(&mut self.vel[..]);
        self.map.apply(x, &self.init, &mut self.pos, vel, None)?;
        Ok(())
    }

    /// ρ̃_k(φ_s)(L·x).
    pub(crate) fn smooth(&mut self, x: &[f64], k: f64) -> Result<f64, PlanError> {
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        Ok(self.spec.smooth_robustness(s, k))
    }

    /// ρ̃_k and its gradient Lᵀ·∇ρ̃ with respect to x, written into `gx`.
    pub(crate) fn gradient(&mut self, x: &[f64], k: f64, gx: &mut [f64]) -> Result<f64, PlanError> {
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        let g = SampleGradient {
            pos: &mut self.gpos,
            vel: &mut self.gvel,
        };
        let value = self.spec.smooth_gradient(s, k, g);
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
    pub(crate) fn smooth_z(&mut self, red: &Reduction, z: &[f64], k: f64) -> Result<f64, PlanError> {
        let x = self.expand(red, z);
        let r = self.smooth(&x, k);
        self.xbuf = x;
        r
    }

    /// ρ̃_k and its gradient with respect to z, written into `gz`.
    pub(crate) fn gradient_z(&mut self, red: &Reduction, z: &[f64], k: f64, gz: &mut [f64]) -> Result<f64, PlanError> {
        let x = self.expand(red, z);
        let mut gx = std::mem::take(&mut self.gxbuf);
        gx.resize(x.len(), 0.0);
        let r = self.gradient(&x, k, &mut gx);
        red.pull_back(&gx, gz);
        self.xbuf = x;
        self.gxbuf = gx;
        r
    }

    /// Exact (ρ(φ), ρ(φ_s)) on the samples.
    pub(crate) fn exact(&mut self, x: &[f64]) -> Result<(f64, f64), PlanError> {
        self.sample(x)?;
        let s = Samples {
            pos: &self.pos,
            vel: &self.vel,
        };
        Ok((self.spec.robustness(s), self.spec.strict_robustness(s)))
    }
}

fn red_len<S: Specification>(ev: &Evaluator<S>) -> usize {
    ev.map.layout().len()
}

/// The sharpness of every continuation stage, ending exactly at `k_final`.
pub(crate) fn stages(k_final: f64, options: &PlannerOptions) -> Vec<f64> {
    let mut k = options.k_start.unwrap_or(k_final / 25.0).min(k_final);
    let mut out = Vec::new();
    while k < k_final / options.k_factor.sqrt() {
        out.push(k);
        k *= options.k_factor;
    }
    out.push(k_final);
    out
}

/// Stops a run once a start with a lower index has certified (Boolean mode): only higher
/// indices are cancelled, so the lowest certifying index wins regardless of timing.
pub(crate) struct Cancel<'a> {
    pub(crate) best: &'a AtomicUsize,
    pub(crate) index: usize,
}

pub(crate) struct RunOutcome {
    pub(crate) x: Vec<f64>,
    pub(crate) hessian: BlockBfgs,
    pub(crate) status: Status,
    pub(crate) iterations: usize,
}

const ARMIJO: f64 = 1e-4;
const BACKTRACKS: usize = 8;
const RADIUS_MIN: f64 = 1e-7;

/// Maximises ρ̃ from the feasible reduced point `x` (rows `cons`, map `red`) through the
/// `stages` of k.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<S: Specification>(
    ev: &mut Evaluator<S>,
    red: &Reduction,
    cons: &ReducedRows,
    mut x: Vec<f64>,
    mut hessian: BlockBfgs,
    stages: &[f64],
    options: &PlannerOptions,
    deadline: Option<Instant>,
    cancel: Option<Cancel<'_>>,
) -> Result<RunOutcome, PlanError> {
    let n = x.len();
    let k_final = *stages.last().expect("at least one stage");
    let threshold = ev.spec.info().smoothing.certificate_threshold(k_final);
    let mut qp = StepQp::new(cons, &hessian)?;
    let (mut g, mut g_new, mut x_new, mut s, mut y) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut radius = options.trust_radius;
    let mut iterations = 0;
    let mut status = Status::Converged;
    'stages: for (stage, &k) in stages.iter().enumerate() {
        let last = stage + 1 == stages.len();
        // f = −ρ̃, minimised; g = ∇f.
        let mut f = -ev.gradient_z(red, &x, k, &mut g)?;
        g.iter_mut().for_each(|v| *v = -*v);
        let mut reset_once = false;
        loop {
            if options.mode == Mode::Boolean {
                let smooth_final = if last { -f } else { ev.smooth_z(red, &x, k_final)? };
                if smooth_final > threshold {
                    status = Status::Certified;
                    break 'stages;
                }
            }
            if let Some(c) = &cancel
                && c.best.load(Ordering::Relaxed) < c.index
            {
                status = Status::Cancelled;
                break 'stages;
            }
            if iterations >= options.max_iterations {
                status = Status::MaxIterations;
                break 'stages;
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                status = Status::TimeBudget;
                break 'stages;
            }
            iterations += 1;
            match qp.solve(&x, &g, &hessian, radius)? {
                QpResult::Step => {}
                QpResult::Failed(st) => {
                    // A poor model is the usual cause: restart it once, smaller region.
                    if reset_once {
                        status = Status::QpFailure {
                            solver_status: format!("{st:?}"),
                        };
                        break 'stages;
                    }
                    reset_once = true;
                    hessian.reset(1.0);
                    radius = (radius * 0.25).max(RADIUS_MIN);
                    continue;
                }
            }
            let d = &qp.d;
            let dnorm = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let gd: f64 = g.iter().zip(d).map(|(a, b)| a * b).sum();
            let pred = -(gd + 0.5 * hessian.quad(d));
            // Intermediate stages only steer toward a basin: solving them loosely saves most of
            // the iterations, and the final stage is solved to the real tolerance.
            let tol = if last {
                options.tolerance
            } else {
                options.stage_tolerance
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
            for _ in 0..BACKTRACKS {
                for i in 0..n {
                    x_new[i] = x[i] + alpha * d[i];
                }
                let f_try = -ev.smooth_z(red, &x_new, k)?;
                if f_try <= f + ARMIJO * alpha * gd {
                    accepted = Some(f_try);
                    break;
                }
                alpha *= 0.5;
            }
            let Some(f_acc) = accepted else {
                // The model predicts a decrease the objective refuses at every tried length:
                // trust it less.
                radius = (0.25 * dnorm).max(RADIUS_MIN);
                if radius <= RADIUS_MIN {
                    status = Status::Stalled;
                    if last {
                        break 'stages;
                    }
                    continue 'stages;
                }
                continue;
            };
            let ratio = (f - f_acc) / pred;
            if alpha == 1.0 && ratio > 0.75 && dnorm >= 0.9 * radius {
                radius = (2.0 * radius).min(options.max_trust_radius);
            } else if alpha < 1.0 {
                radius = (alpha * dnorm).max(options.step_tolerance * 10.0);
            }
            let f_new = -ev.gradient_z(red, &x_new, k, &mut g_new)?;
            g_new.iter_mut().for_each(|v| *v = -*v);
            for i in 0..n {
                s[i] = x_new[i] - x[i];
                y[i] = g_new[i] - g[i];
            }
            hessian.update(&s, &y);
            std::mem::swap(&mut x, &mut x_new);
            std::mem::swap(&mut g, &mut g_new);
            f = f_new;
            reset_once = false;
        }
    }
    Ok(RunOutcome {
        x,
        hessian,
        status,
        iterations,
    })
}
