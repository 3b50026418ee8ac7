//! The planner's entry points: one-shot multi-start planning and shrinking-horizon re-planning.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::bfgs::BlockBfgs;
use super::guess::{directed, sequenced};
use super::plan::{Plan, build};
use super::qp::project;
use super::reduce::{ReducedRows, Reduction};
use super::sqp::{Cancel, Evaluator, RunOutcome, run, stages};
use super::starts::SplitMix64;
use super::{PlanError, PlannerOptions, Status};
use crate::mission::{MissionInfo, Motion};
use crate::spec::Specification;
use crate::trajectory::{InitialState, Layout, LinearConstraints, RowKind, SplineMap, TrajectoryError};

/// Tolerance under which a guess counts as feasible and skips phase 1.
const GUESS_TOLERANCE: f64 = 1e-9;

/// Plans missions of one specification. Clone-per-thread: every start gets its own copy of
/// `S`, whose `&mut self` methods keep scratch space.
pub struct Planner<S> {
    spec: S,
    options: PlannerOptions,
    layout: Layout,
    map: SplineMap,
    pool: Option<rayon::ThreadPool>,
}

/// One start's result, ranked before the winner becomes a [`Plan`].
struct Candidate {
    index: usize,
    outcome: RunOutcome,
    certified: bool,
    strict: f64,
}

impl<S: Specification + Clone> Planner<S> {
    pub fn new(spec: S, options: PlannerOptions) -> Result<Self, PlanError> {
        options.validate()?;
        let info = spec.info();
        let layout = Layout::from_mission(info)?;
        let (want, found) = (layout.sample_layout(), spec.layout());
        if want != found {
            return Err(PlanError::LayoutMismatch {
                drones: want.drones,
                samples: want.samples,
                found_drones: found.drones,
                found_samples: found.samples,
            });
        }
        let k = info.smoothing.k;
        if !(k.is_finite() && k > 0.0) {
            return Err(PlanError::InvalidSharpness(k));
        }
        let pool = if options.starts > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(options.threads)
                    .build()
                    .map_err(|e| PlanError::ThreadPool(e.to_string()))?,
            )
        } else {
            None
        };
        Ok(Self {
            spec,
            options,
            layout,
            map: SplineMap::new(layout),
            pool,
        })
    }

    pub fn options(&self) -> &PlannerOptions {
        &self.options
    }
    pub fn info(&self) -> &MissionInfo {
        self.spec.info()
    }
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The default initial guess: every drone hovers at its start (clamped into the world box).
    pub fn hover_guess(&self, starts: &[InitialState]) -> Result<Vec<f64>, PlanError> {
        self.layout.check_init(starts)?;
        let world = self.info().world;
        let mut x = vec![0.0; self.layout.len()];
        for (d, s) in starts.iter().enumerate() {
            for k in 1..=self.layout.segments() {
                for a in 0..3 {
                    x[self.layout.pos(d, k, a)] = s.pos[a].clamp(world.lo[a], world.hi[a]);
                }
            }
        }
        Ok(x)
    }

    /// Validates the starts and builds the mission's feasibility rows for them.
    fn constraints(&self, starts: &[InitialState]) -> Result<LinearConstraints, PlanError> {
        self.layout.check_init(starts)?;
        let info = self.info();
        for (d, s) in starts.iter().enumerate() {
            if !info.world.contains(s.pos) {
                return Err(PlanError::StartOutsideWorld {
                    drone: d,
                    name: info.drones[d].name.clone(),
                    pos: s.pos,
                });
            }
        }
        Ok(LinearConstraints::from_mission(info, starts)?)
    }

    /// One-shot plan from the hover guess.
    pub fn plan(&self, starts: &[InitialState]) -> Result<Plan, PlanError> {
        self.plan_from(starts, None)
    }

    /// One-shot plan from `guess` (a decision vector; `None` for the hover guess).
    pub fn plan_from(&self, starts: &[InitialState], guess: Option<&[f64]>) -> Result<Plan, PlanError> {
        self.solve(starts, guess).map(|(plan, _)| plan)
    }

    fn solve(&self, starts: &[InitialState], guess: Option<&[f64]>) -> Result<(Plan, BlockBfgs), PlanError> {
        let t0 = Instant::now();
        let cons = self.constraints(starts)?;
        let guess_given = guess.is_some();
        let guess = match guess {
            Some(g) => {
                if g.len() != self.layout.len() || g.iter().any(|v| !v.is_finite()) {
                    return Err(PlanError::BadGuess {
                        expected: self.layout.len(),
                        found: g.len(),
                    });
                }
                g.to_vec()
            }
            None => self.hover_guess(starts)?,
        };
        let k_final = self.info().smoothing.k;
        let stages = stages(k_final, &self.options);
        let guess = match guess_given {
            false if self.options.directed_guess => {
                let mut ev = Evaluator::new(self.spec.clone(), self.map.clone(), starts.to_vec());
                directed(&mut ev, &self.layout, starts, guess, stages[0])
            }
            _ => guess,
        };
        let deadline = self.options.time_budget.map(|b| t0 + b);
        let best = AtomicUsize::new(usize::MAX);
        let n = self.options.starts;
        // Only Send is asked of S: each start owns its clone, and the closure borrows no S.
        let specs: Vec<(usize, S)> = (0..n).map(|i| (i, self.spec.clone())).collect();
        let (layout, map, options) = (&self.layout, &self.map, &self.options);
        let red = Reduction::new(self.layout, starts, 0, None);
        let zcons = red.constrain(&cons)?;
        let (red, zcons) = (&red, &zcons);
        let one = |base: &[f64], perturbed: bool, (i, spec): (usize, S)| -> Result<Candidate, PlanError> {
            let mut x = base.to_vec();
            if perturbed {
                perturb(layout, options, &mut x, i);
            }
            let z = feasible(zcons, red.reduce(&x, starts))?;
            let mut ev = Evaluator::new(spec, map.clone(), starts.to_vec());
            let hessian = BlockBfgs::new(layout.drones(), red.per_drone(), 1.0);
            let cancel = Some(Cancel { best: &best, index: i });
            let mut outcome = run(&mut ev, red, zcons, z, hessian, &stages, options, deadline, cancel)?;
            let mut x = vec![0.0; layout.len()];
            red.expand(&outcome.x, &mut x);
            outcome.x = x;
            if outcome.status == Status::Certified {
                best.fetch_min(i, Ordering::Relaxed);
            }
            let info = ev.spec.info();
            let threshold = info.smoothing.certificate_threshold(k_final);
            let smooth = ev.smooth(&outcome.x, k_final)?;
            let (_, strict) = ev.exact(&outcome.x)?;
            Ok(Candidate {
                index: i,
                certified: smooth > threshold && strict > 0.0,
                strict,
                outcome,
            })
        };
        let results: Vec<Result<Candidate, PlanError>> = match &self.pool {
            Some(pool) if n > 1 => pool.install(|| specs.into_par_iter().map(|s| one(&guess, s.0 > 0, s)).collect()),
            _ => specs.into_iter().map(|s| one(&guess, s.0 > 0, s)).collect(),
        };
        let mut chosen: Option<Candidate> = None;
        let mut tried = n;
        let mut results = results;
        let mut retry_guess: Option<Vec<f64>> = None;
        loop {
            for r in results {
                let c = r?;
                if c.outcome.status == Status::Cancelled {
                    continue;
                }
                let better = match &chosen {
                    None => true,
                    // Strictly better only, so ties keep the lower index.
                    Some(b) => (c.certified, c.strict) > (b.certified, b.strict),
                };
                if better {
                    chosen = Some(c);
                }
            }
            if chosen.as_ref().is_some_and(|c| c.certified)
                || tried >= n + self.options.retries
                || deadline.is_some_and(|d| Instant::now() >= d)
            {
                break;
            }
            // Retries start from the sequenced guess (unperturbed first) when it differs.
            if tried == n && !guess_given && self.options.directed_guess {
                let mut ev = Evaluator::new(self.spec.clone(), self.map.clone(), starts.to_vec());
                let seq = sequenced(&mut ev, &self.layout, starts, guess.clone());
                retry_guess = (seq != guess).then_some(seq);
            }
            results = vec![match &retry_guess {
                Some(g) => one(g, tried > n, (tried, self.spec.clone())),
                None => one(&guess, true, (tried, self.spec.clone())),
            }];
            tried += 1;
        }
        let c = chosen.expect("start 0 is never cancelled");
        let mut ev = Evaluator::new(self.spec.clone(), self.map.clone(), starts.to_vec());
        let mut plan = build(
            &mut ev,
            &cons,
            &c.outcome.x,
            self.options.mode,
            c.outcome.status,
            c.outcome.iterations,
            c.index,
            tried,
            self.options.feasibility_tolerance,
        )?;
        plan.solve_time_s = t0.elapsed().as_secs_f64();
        Ok((plan, c.outcome.hessian))
    }
}

/// Seeded uniform noise on the waypoint positions of start `index`.
fn perturb(layout: &Layout, options: &PlannerOptions, x: &mut [f64], index: usize) {
    let a = options.perturbation;
    let mut rng = SplitMix64::stream(options.seed, index as u64);
    for d in 0..layout.drones() {
        for k in 1..=layout.segments() {
            for axis in 0..3 {
                x[layout.pos(d, k, axis)] += rng.uniform(-a, a);
            }
        }
    }
}

/// `z` itself when it satisfies `cons`, otherwise its phase-1 projection.
fn feasible(cons: &ReducedRows, z: Vec<f64>) -> Result<Vec<f64>, PlanError> {
    if cons.holds(&z, GUESS_TOLERANCE) {
        Ok(z)
    } else {
        project(cons, &z)
    }
}

/// Shrinking-horizon re-planning (paper §V-C) for a control loop.
///
/// [`new`](Self::new) makes the one-shot plan. Then, each time the fleet reaches waypoint
/// time k·Tf, [`step`](Self::step) re-plans from the measured states: waypoints 1 … k−1 stay
/// pinned to the previous plan (they are the past), waypoint k is pinned to the measurement,
/// the rows of segments 1 … k are dropped (they describe the past, which a measurement may
/// have left), and the rest is re-optimised at the final k from the previous solution and
/// Hessian model. The plan still spans [0, N·Tf], so its robustness covers the whole mission.
/// Stop-and-go plans assume rest at waypoints and ignore measured velocities.
pub struct ShrinkingHorizon<S> {
    planner: Planner<S>,
    init: Vec<InitialState>,
    plan: Plan,
    hessian: BlockBfgs,
    last_k: usize,
}

impl<S: Specification + Clone> ShrinkingHorizon<S> {
    pub fn new(spec: S, options: PlannerOptions, starts: &[InitialState]) -> Result<Self, PlanError> {
        let planner = Planner::new(spec, options)?;
        let (plan, hessian) = planner.solve(starts, None)?;
        Ok(Self {
            planner,
            init: starts.to_vec(),
            plan,
            hessian,
            last_k: 0,
        })
    }

    /// The current plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }
    pub fn planner(&self) -> &Planner<S> {
        &self.planner
    }

    /// Re-plans at waypoint `k` (1 ≤ k < N, increasing between calls) from `measured`, one
    /// state per drone.
    pub fn step(&mut self, k: usize, measured: &[InitialState]) -> Result<Plan, PlanError> {
        let t0 = Instant::now();
        let layout = *self.planner.layout();
        let n = layout.segments();
        if k <= self.last_k || k >= n {
            return Err(PlanError::ReplanOutOfRange {
                k,
                min: self.last_k + 1,
                max: n.saturating_sub(1),
            });
        }
        layout.check_init(measured)?;
        let info = self.planner.info().clone();
        let free = layout.motion() == Motion::FreeVelocity;
        if free {
            for (d, (s, drone)) in measured.iter().zip(&info.drones).enumerate() {
                for axis in 0..3 {
                    if s.vel[axis].abs() > drone.vmax[axis] {
                        return Err(TrajectoryError::InitialVelocityExceedsBound {
                            drone: d,
                            name: drone.name.clone(),
                            axis,
                            value: s.vel[axis],
                            bound: drone.vmax[axis],
                        }
                        .into());
                    }
                }
            }
        }
        let full = LinearConstraints::from_mission(&info, &self.init)?;
        let mut cons = LinearConstraints::empty(layout);
        for row in full.rows() {
            let keep = match row.info.kind {
                RowKind::Pinned => true,
                _ => row.info.k > k,
            };
            if keep {
                cons.push(row.info, row.cols, row.vals, row.lower, row.upper)?;
            }
        }
        let prev = &self.plan.decision;
        let mut x = prev.clone();
        for d in 0..layout.drones() {
            for j in 1..k {
                let pos = std::array::from_fn(|a| prev[layout.pos(d, j, a)]);
                let vel = free.then(|| std::array::from_fn(|a| prev[layout.vel(d, j, a).expect("free velocity")]));
                cons.pin(d, j, pos, vel)?;
            }
            cons.pin(d, k, measured[d].pos, free.then_some(measured[d].vel))?;
            for a in 0..3 {
                x[layout.pos(d, k, a)] = measured[d].pos[a];
                if let Some(i) = layout.vel(d, k, a) {
                    x[i] = measured[d].vel[a];
                }
            }
        }
        let red = Reduction::new(layout, &self.init, k, Some(&x));
        let zcons = red.constrain(&cons)?;
        let z = feasible(&zcons, red.reduce(&x, &self.init))?;
        let planner = &self.planner;
        let k_final = info.smoothing.k;
        let mut ev = Evaluator::new(planner.spec.clone(), planner.map.clone(), self.init.clone());
        let deadline = planner.options.time_budget.map(|b| t0 + b);
        let hessian = self.hessian.trailing(3 * (k - self.last_k));
        let mut outcome = run(
            &mut ev,
            &red,
            &zcons,
            z,
            hessian,
            &[k_final],
            &planner.options,
            deadline,
            None,
        )?;
        let mut x = vec![0.0; layout.len()];
        red.expand(&outcome.x, &mut x);
        outcome.x = x;
        let mut plan = build(
            &mut ev,
            &cons,
            &outcome.x,
            planner.options.mode,
            outcome.status,
            outcome.iterations,
            0,
            1,
            planner.options.feasibility_tolerance,
        )?;
        plan.solve_time_s = t0.elapsed().as_secs_f64();
        self.hessian = outcome.hessian;
        self.plan = plan.clone();
        self.last_k = k;
        Ok(plan)
    }
}
