//! The planner's entry points: one-shot multi-start planning and shrinking-horizon re-planning.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::bfgs::{BlockBfgs, LONG_BLOCK};
use super::bound;
use super::guess::{directed, sequenced};
use super::plan::{Plan, build};
use super::qp::Constraints;
use super::qp::project;
use super::reduce::{ReducedRows, Reduction};
use super::route::{self, Effort, FirstRoutes};
use super::sqp::{Evaluator, RunOutcome, Stops, polish, run, stages};
use super::starts::SplitMix64;
use super::{Control, Mode, PlanError, PlannerOptions, QpSolver, Status};
use crate::mission::{MissionInfo, Motion};
use crate::spec::Specification;
use crate::trajectory::{
    ConeConstraints, InitialState, Layout, LinearConstraints, RowKind, SplineMap, TrajectoryError,
};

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
    /// A planner for `spec` after checking `options` ([`PlannerOptions::validate`]), the
    /// memory estimate against `max_memory_mb`, and that the specification's sample layout
    /// matches its mission; builds the multi-start thread pool once.
    pub fn new(spec: S, options: PlannerOptions) -> Result<Self, PlanError> {
        options.validate()?;
        let info = spec.info();
        let layout = Layout::from_mission(info)?;
        // With at most one start the core count cannot matter: do not ask for it (on Linux
        // that reads the scheduler affinity and cgroup files).
        let workers = match options.threads {
            _ if options.starts <= 1 => options.starts,
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            t => t,
        }
        .min(options.starts);
        let euclidean = info.drones.iter().any(|d| d.speed.is_some() || d.accel.is_some());
        let need = memory_estimate(&layout, workers, euclidean);
        if need > options.max_memory_mb.saturating_mul(1 << 20) {
            return Err(PlanError::TooLarge {
                megabytes: need >> 20,
                limit: options.max_memory_mb,
                segments: layout.segments(),
            });
        }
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

    /// The options it was built with.
    pub fn options(&self) -> &PlannerOptions {
        &self.options
    }
    /// The specification's mission.
    pub fn info(&self) -> &MissionInfo {
        self.spec.info()
    }
    /// Where each waypoint coordinate sits in a decision vector (for building guesses).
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

    /// A decision vector from `plan`, any plan of a fleet with the same drone names (another
    /// mission's too): each drone's trajectory sampled at this mission's waypoint times, held
    /// at its end past its horizon. Only positions are read: the planner derives velocities
    /// from them, and projects the guess onto the mission's feasible set before the search.
    pub fn guess_from_plan(&self, plan: &Plan) -> Result<Vec<f64>, PlanError> {
        let info = self.info();
        let layout = &self.layout;
        let mut x = vec![0.0; layout.len()];
        for (d, drone) in info.drones.iter().enumerate() {
            let Some(dp) = plan.drones.iter().find(|p| p.name == drone.name) else {
                return Err(PlanError::GuessFleet(format!(
                    "it has no drone `{}` (it plans {})",
                    drone.name,
                    plan.drone_names().join(", ")
                )));
            };
            let traj = dp.trajectory()?;
            let end = traj.duration();
            for k in 1..=layout.segments() {
                let t = (k as f64 * layout.waypoint_period()).min(end);
                let s = traj.eval(t)?;
                for a in 0..3 {
                    x[layout.pos(d, k, a)] = s.pos[a].clamp(info.world.lo[a], info.world.hi[a]);
                }
            }
        }
        Ok(x)
    }

    /// Validates the starts and builds the mission's feasibility rows and cones for them.
    fn constraints(&self, starts: &[InitialState]) -> Result<(LinearConstraints, ConeConstraints), PlanError> {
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
        Ok((
            LinearConstraints::from_mission(info, starts)?,
            ConeConstraints::from_mission(info, starts)?,
        ))
    }

    /// One-shot plan from the hover guess.
    pub fn plan(&self, starts: &[InitialState]) -> Result<Plan, PlanError> {
        self.plan_from(starts, None)
    }

    /// One-shot plan from `guess` (a decision vector, tried by the first start; the starts after
    /// it fly the initialiser's routes) or, with `None`, from the initialiser's routes alone.
    pub fn plan_from(&self, starts: &[InitialState], guess: Option<&[f64]>) -> Result<Plan, PlanError> {
        self.plan_with(starts, guess, &Control::new())
    }

    /// One-shot plan with a caller's [`Control`]: cancel it (e.g. on Ctrl-C) and the best plan
    /// so far comes back with status [`Status::Interrupted`]; read it for progress.
    pub fn plan_with(
        &self,
        starts: &[InitialState],
        guess: Option<&[f64]>,
        control: &Control,
    ) -> Result<Plan, PlanError> {
        self.solve(starts, guess, control).map(|(plan, _)| plan)
    }

    fn solve(
        &self,
        starts: &[InitialState],
        guess: Option<&[f64]>,
        control: &Control,
    ) -> Result<(Plan, BlockBfgs), PlanError> {
        let t0 = Instant::now();
        let options = &self.options;
        let deadline = options.time_budget.map(|b| t0 + b);
        let (cons, cones) = self.constraints(starts)?;
        let (layout, map, spec) = (&self.layout, &self.map, &self.spec);
        // Only Send is asked of S: workers clone it from behind a lock. Clones share the
        // specification's immutable parts, so a clone costs its scratch only.
        let template = std::sync::Mutex::new(spec.clone());
        let clone_spec = || template.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let fresh = || Evaluator::new(clone_spec(), map.clone(), starts.to_vec());
        // The evaluator of this thread: the initialiser's, the sequential starts', the
        // retries', the polish's and the plan's, so that its buffers are set up once.
        let mut ev = fresh();
        // The first routes `first_route` builds, which the full list of guesses goes on from
        // (built at most once, under `Guesses`' lock or right here).
        let mut first_routes = FirstRoutes::default();
        let guesses = match guess {
            Some(g) => {
                if g.len() != self.layout.len() || g.iter().any(|v| !v.is_finite()) {
                    return Err(PlanError::BadGuess {
                        expected: self.layout.len(),
                        found: g.len(),
                    });
                }
                // The caller's guess first; the initialiser's routes for the starts after it.
                Guesses::first(g.to_vec())
            }
            // A first route that certifies is the first start's guess in both modes; one that
            // does not is in Boolean mode (see `first_route`). Robust mode otherwise ranks
            // every route before its first start.
            None => match self.first_route(&mut ev, starts, deadline, &mut first_routes)? {
                Some((g, certified)) if certified || options.mode == Mode::Boolean => Guesses::first(g),
                _ => Guesses::all(Self::initial_guesses_in(
                    &mut ev,
                    layout,
                    options,
                    starts,
                    deadline,
                    &mut first_routes,
                )?),
            },
        };
        let first_routes = std::sync::Mutex::new(first_routes);
        let k_final = self.info().smoothing.k;
        let stages = stages(k_final, options);
        let best = AtomicUsize::new(usize::MAX);
        let n = options.starts;
        let red = Reduction::new(self.layout, &self.info().drones, starts, 0, None);
        let zcons = Constraints { rows: cons, cones };
        // The dense IPM's rows in z, built the first time a start needs them (a projection or
        // an SQP step): a Boolean start whose guess certifies at once needs neither.
        let zset_cell: std::sync::OnceLock<Option<ReducedRows>> = std::sync::OnceLock::new();
        let zset = || -> Result<Option<&ReducedRows>, PlanError> {
            if let Some(z) = zset_cell.get() {
                return Ok(z.as_ref());
            }
            let built = dense_ipm_set(options, &red, &zcons.rows, &zcons.cones)?;
            // Another worker may have built it meanwhile: the same rows, either copy will do.
            Ok(zset_cell.get_or_init(|| built).as_ref())
        };
        let boolean = options.mode == Mode::Boolean;
        let (red, zcons, guesses, stages) = (&red, &zcons, &guesses, &stages);
        // Start i flies guess i (distinct routes first), perturbed once the routes are used up.
        let one = |ev: &mut Evaluator<S>, i: usize| -> Result<Option<Candidate>, PlanError> {
            // Starts after the first are skipped outright once the run is over for them (a
            // deadline, a cancellation, a lower start certified): 100000 starts cost nothing
            // past the budget.
            let stops = Stops {
                control,
                deadline,
                best: Some(&best),
                index: i,
            };
            if i > 0 && stops.check().is_some() {
                return Ok(None);
            }
            control.start_begun();
            let (mut x, used_up) = guesses.get(i, || {
                // Only the one build locks it: no start waits on another here.
                let mut first = first_routes.lock().unwrap_or_else(|e| e.into_inner());
                Self::initial_guesses_in(ev, layout, options, starts, deadline, &mut first)
            })?;
            if used_up {
                perturb(layout, options, &mut x, i);
            }
            let z = feasible(zcons, zset, red, red.reduce(&x), options)?;
            // Boolean mode's first certificate test, as `run` makes it, before any QP is set
            // up: a start whose guess already certifies needs no step.
            let certified_at_once = if boolean {
                ev.certificate_z(red, &z, control)?
            } else {
                None
            };
            let hessian = BlockBfgs::new(red.hessian_blocks(), red.per_axis(), options.hessian.initial_scale);
            let (mut outcome, strict) = match certified_at_once {
                Some(strict) => (
                    RunOutcome {
                        x: z,
                        hessian,
                        status: Status::Certified,
                        iterations: 0,
                        strict: Some(strict),
                    },
                    Some(strict),
                ),
                None => {
                    // The run's last exact value is at its final iterate, the point expanded
                    // below.
                    let outcome = run(ev, red, zcons, zset()?, z, hessian, stages, options, &stops)?;
                    let strict = outcome.strict;
                    (outcome, strict)
                }
            };
            let mut x = vec![0.0; layout.len()];
            red.expand(&outcome.x, &mut x);
            outcome.x = x;
            if outcome.status == Status::Certified {
                best.fetch_min(i, Ordering::Relaxed);
            }
            let strict = match strict {
                Some(s) => s,
                None => ev.strict(&outcome.x)?,
            };
            control.start_done();
            Ok(Some(Candidate {
                index: i,
                certified: strict > 0.0,
                strict,
                outcome,
            }))
        };
        // One evaluator per worker, not per start, and only the best candidate is kept: memory
        // does not grow with the number of starts.
        let chosen = match &self.pool {
            Some(pool) if n > 1 => pool.install(|| {
                (0..n)
                    .into_par_iter()
                    .map_init(fresh, |ev, i| one(ev, i))
                    .reduce(|| Ok(None), pick)
            }),
            _ => (0..n).map(|i| one(&mut ev, i)).fold(Ok(None), pick),
        }?;
        let mut chosen = chosen;
        let mut tried = n;
        let retry_stop = options.retry_time_limit.map(|l| t0 + l);
        // Retrying a mission the reachability bound refutes only burns time.
        let proof = bound::unreachable(self.info(), starts);
        let retries = if proof.is_some() { 0 } else { options.retries };
        while !chosen.as_ref().is_some_and(|c| c.certified)
            && tried < n + retries
            && !control.is_cancelled()
            && deadline.is_none_or(|d| Instant::now() < d)
            && retry_stop.is_none_or(|d| Instant::now() < d)
        {
            chosen = pick(Ok(chosen), one(&mut ev, tried))?;
            tried += 1;
        }
        let mut c = chosen.expect("start 0 is never cancelled");
        // A search cut short by the caller or the budget says so, even when the plan kept is
        // one that ended on its own before the cut (an earlier start, a finished retry): the
        // starts and retries it did not run might have certified.
        let cut = if control.is_cancelled() {
            Some(Status::Interrupted)
        } else if deadline.is_some_and(|d| Instant::now() >= d) && tried < n + retries {
            Some(Status::TimeBudget)
        } else {
            None
        };
        if let Some(status) = cut
            && !c.certified
        {
            c.outcome.status = status;
        }
        // `minimize COST` without a weight: break the tie among certified plans.
        let mut polish_iterations = 0;
        if let Some(o) = self.info().objective
            && o.weight.is_none()
            && c.certified
        {
            let stops = Stops {
                control,
                deadline,
                best: None,
                index: 0,
            };
            let z = red.reduce(&c.outcome.x);
            let (z, its) = polish(&mut ev, red, zcons, zset()?, z, o.cost, options, &stops)?;
            red.expand(&z, &mut c.outcome.x);
            polish_iterations = its;
        }
        let mut plan = build(
            &mut ev,
            &zcons.rows,
            &zcons.cones,
            &c.outcome.x,
            options.mode,
            c.outcome.status,
            c.outcome.iterations + polish_iterations,
            c.index,
            tried,
            options.feasibility_tolerance,
        )?;
        plan.retries = tried - n;
        if !plan.certified() {
            plan.unreachable = proof;
        }
        plan.solve_time_s = t0.elapsed().as_secs_f64();
        Ok((plan, c.outcome.hessian))
    }

    /// The initialiser's first route of each choice, without alternative routes: the first
    /// whose exact ρ(φ_s) is already positive (`true`: a start from it certifies without an SQP
    /// iteration in Boolean mode), else the one of highest exact ρ(φ_s) (`false`); `None` when
    /// the structure gives nothing to route. Alternatives are only built when a start needs
    /// them: in Boolean mode the first start flies this guess either way, since ranking the
    /// alternatives costs more than the few SQP iterations from it (`route.rs`).
    fn first_route(
        &self,
        ev: &mut Evaluator<S>,
        starts: &[InitialState],
        deadline: Option<Instant>,
        first: &mut FirstRoutes,
    ) -> Result<Option<(Vec<f64>, bool)>, PlanError> {
        self.layout.check_init(starts)?;
        let options = &self.options;
        if !options.guess.routes {
            return Ok(None);
        }
        let k0 = stages(self.info().smoothing.k, options)[0];
        let found = route::guesses(
            ev,
            &self.layout,
            starts,
            &options.guess,
            k0,
            deadline,
            Effort::FirstCertified,
            timed_routes(options, starts.len()),
            first,
        );
        Ok(found.into_iter().next().map(|(g, strict)| (g, strict > 0.0)))
    }

    /// The starts' guesses without a caller's: the initialiser's routes (distinct homotopy
    /// classes, orders and choices, best first), else the directed guess, else hover; `ev`
    /// evaluates them (any evaluator of this planner's specification and starts); the routing
    /// goes on from the first routes `first_route` recorded in `first`, if any.
    fn initial_guesses_in(
        ev: &mut Evaluator<S>,
        layout: &Layout,
        options: &PlannerOptions,
        starts: &[InitialState],
        deadline: Option<Instant>,
        first: &mut FirstRoutes,
    ) -> Result<Vec<Vec<f64>>, PlanError> {
        layout.check_init(starts)?;
        let world = ev.spec.info().world;
        let mut hover = vec![0.0; layout.len()];
        for (d, s) in starts.iter().enumerate() {
            for k in 1..=layout.segments() {
                for a in 0..3 {
                    hover[layout.pos(d, k, a)] = s.pos[a].clamp(world.lo[a], world.hi[a]);
                }
            }
        }
        if !options.guess.routes {
            return Ok(vec![hover]);
        }
        let k0 = stages(ev.spec.info().smoothing.k, options)[0];
        let mut out: Vec<Vec<f64>> = route::guesses(
            ev,
            layout,
            starts,
            &options.guess,
            k0,
            deadline,
            Effort::All,
            timed_routes(options, starts.len()),
            first,
        )
        .into_iter()
        .map(|(g, _)| g)
        .collect();
        if out.is_empty() {
            out.push(directed(ev, layout, starts, hover.clone(), k0, &options.guess));
            let seq = sequenced(ev, layout, starts, hover, &options.guess);
            if seq != out[0] {
                out.push(seq);
            }
        }
        Ok(out)
    }
}

/// Whether the initialiser's first routes search for the corridor fastest to fly: in Robust
/// mode, for fleets of at most `GuessOptions::timed_route_drones` drones. Boolean mode keeps
/// the shortest corridors, whose first routes it was measured on (a certificate, not the
/// margin, is what it asks of them).
fn timed_routes(options: &PlannerOptions, drones: usize) -> bool {
    options.mode == Mode::Robust && drones <= options.guess.timed_route_drones
}

/// The better of two candidates: certified first, then the higher exact ρ(φ_s), then the lower
/// index (so the choice does not depend on timing); an error wins over any candidate.
fn pick(
    a: Result<Option<Candidate>, PlanError>,
    b: Result<Option<Candidate>, PlanError>,
) -> Result<Option<Candidate>, PlanError> {
    let (a, b) = (a?, b?);
    Ok(match (a, b) {
        (None, x) | (x, None) => x,
        (Some(a), Some(b)) => {
            let (a, b) = if a.index < b.index { (a, b) } else { (b, a) };
            if b.outcome.status == Status::Cancelled {
                Some(a)
            } else if a.outcome.status == Status::Cancelled || (b.certified, b.strict) > (a.certified, a.strict) {
                Some(b)
            } else {
                Some(a)
            }
        }
    })
}

/// The starts' initial guesses: start i flies guess i while there are guesses, then guess
/// i mod count, perturbed. A first guess known before the rest (the caller's, or a route
/// that already certifies) is followed by the initialiser's full list, built only when a
/// start after the first asks for it (most Boolean runs certify from the first).
struct Guesses {
    first: Option<Vec<f64>>,
    /// The initialiser's list (never empty: it ends in the directed guess or hover), once
    /// built.
    rest: std::sync::Mutex<Option<std::sync::Arc<Vec<Vec<f64>>>>>,
}

impl Guesses {
    fn first(g: Vec<f64>) -> Self {
        Self {
            first: Some(g),
            rest: std::sync::Mutex::new(None),
        }
    }
    fn all(list: Vec<Vec<f64>>) -> Self {
        Self {
            first: None,
            rest: std::sync::Mutex::new(Some(std::sync::Arc::new(list))),
        }
    }
    /// Guess `i` and whether the distinct guesses are used up (the start then perturbs it);
    /// `build` makes the initialiser's full list the first time a start needs it.
    fn get(
        &self,
        i: usize,
        build: impl FnOnce() -> Result<Vec<Vec<f64>>, PlanError>,
    ) -> Result<(Vec<f64>, bool), PlanError> {
        if i == 0
            && let Some(g) = &self.first
        {
            return Ok((g.clone(), false));
        }
        let rest = {
            // A poisoned lock only means another start panicked while building; the list
            // itself is either complete or absent.
            let mut slot = self.rest.lock().unwrap_or_else(|e| e.into_inner());
            match &*slot {
                Some(list) => list.clone(),
                None => {
                    let list = std::sync::Arc::new(build()?);
                    *slot = Some(list.clone());
                    list
                }
            }
        };
        // The first guess, then the list without it.
        let distinct: Vec<&Vec<f64>> = self
            .first
            .iter()
            .chain(rest.iter().filter(|g| Some(*g) != self.first.as_ref()))
            .collect();
        match distinct.get(i % distinct.len().max(1)) {
            Some(g) => Ok(((*g).clone(), i >= distinct.len())),
            None => Err(PlanError::BadGuess { expected: 1, found: 0 }),
        }
    }
}

/// Bytes the planner reserves, roughly, checked before anything is allocated.
///
/// Up to [`LONG_BLOCK`] waypoints per block (dense QPs): the feasibility rows in reduced form,
/// which grow with N² (a free-velocity waypoint's velocity depends on all waypoints before it),
/// and per worker the dense Hessian blocks, the QP blocks' dense rows and the sample buffers.
///
/// Longer blocks grow linearly: chain rows of O(1) entries, a limited-memory Hessian of a few
/// vectors per block, and the chain QPs' rows, Woodbury factors and interior-point vectors,
/// all O(n) per block; with Euclidean bounds (`euclidean`) Clarabel solves the QPs and forms
/// each block's Hessian densely, n² per block.
fn memory_estimate(layout: &Layout, workers: usize, euclidean: bool) -> u64 {
    let (d, n) = (layout.drones() as u64, layout.segments() as u64);
    let rows_per_axis = 6 * n;
    let blocks = 3 * d;
    let samples = (layout.samples() as u64) * d * 3;
    let (shared, per_worker) = if layout.segments() <= LONG_BLOCK {
        let shared = 16 * blocks * rows_per_axis * (n / 2 + 1);
        let per_worker = 8 * blocks * n * n + 2 * 8 * blocks * rows_per_axis * n + 8 * 6 * samples;
        (shared, per_worker)
    } else {
        // A chain row: block, segment, three coefficients and two bounds (56 bytes); in a QP
        // block its form, bounds and ‖a‖₁ (56), up to two signed copies for the step (80) and
        // the interior-point vectors of those copies (8 vectors of 8 bytes each, twice).
        let shared = 56 * blocks * rows_per_axis;
        let memory = 8;
        let hessian = 3 * memory * n * 8;
        let qp = rows_per_axis * (56 + 80 + 128) + n * (4 * memory * 8 + 200);
        let dense_hessian = if euclidean { 3 * 8 * n * n } else { 0 };
        (shared, blocks * (hessian + qp + dense_hessian) + 8 * 6 * samples)
    };
    shared + workers.max(1) as u64 * per_worker
}

/// Seeded uniform noise on the waypoint positions of start `index`.
fn perturb(layout: &Layout, options: &PlannerOptions, x: &mut [f64], index: usize) {
    let a = options.guess.perturbation;
    let mut rng = SplitMix64::stream(options.seed, index as u64);
    for d in 0..layout.drones() {
        for k in 1..=layout.segments() {
            for axis in 0..3 {
                x[layout.pos(d, k, axis)] += rng.uniform(-a, a);
            }
        }
    }
}

/// The rows in z for the dense IPM when the options choose it (`None` for Clarabel, which
/// reads the rows and cones directly). The dense IPM has no cones.
fn dense_ipm_set(
    options: &PlannerOptions,
    red: &Reduction,
    cons: &LinearConstraints,
    cones: &ConeConstraints,
) -> Result<Option<ReducedRows>, PlanError> {
    match options.qp.solver {
        QpSolver::Clarabel => Ok(None),
        QpSolver::Auto if !cones.is_empty() => Ok(None),
        QpSolver::Auto => Ok(Some(red.constrain(cons)?)),
        QpSolver::DenseIpm if !cones.is_empty() => Err(PlanError::Solver(
            "the dense IPM solves linear rows only: plan missions with Euclidean bounds with Clarabel".into(),
        )),
        QpSolver::DenseIpm => Ok(Some(red.constrain(cons)?)),
    }
}

/// `z` itself when it satisfies `cons`, otherwise its phase-1 projection (`zset` gives the
/// dense IPM's rows, asked for only then).
fn feasible<'a>(
    cons: &Constraints,
    zset: impl FnOnce() -> Result<Option<&'a ReducedRows>, PlanError>,
    red: &Reduction,
    z: Vec<f64>,
    options: &PlannerOptions,
) -> Result<Vec<f64>, PlanError> {
    let mut x = vec![0.0; cons.rows.ncols()];
    red.expand(&z, &mut x);
    if cons.holds(&x, options.qp.guess_tolerance)? {
        Ok(z)
    } else if let Some(zs) = zset()? {
        super::qp_ipm::project(zs, &z, red.per_axis(), &options.qp)
    } else {
        project(cons, red, &z, &options.qp)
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
    /// Builds the [`Planner`] and makes the one-shot plan from `starts`, keeping its Hessian
    /// model for the re-plans.
    pub fn new(spec: S, options: PlannerOptions, starts: &[InitialState]) -> Result<Self, PlanError> {
        let planner = Planner::new(spec, options)?;
        let (plan, hessian) = planner.solve(starts, None, &Control::new())?;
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
    /// The planner that re-plans (its mission, layout and options).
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
                if let Some(bound) = drone.speed {
                    let value = s.vel.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if value > bound {
                        return Err(TrajectoryError::InitialSpeedExceedsBound {
                            drone: d,
                            name: drone.name.clone(),
                            value,
                            bound,
                        }
                        .into());
                    }
                }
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
        // The cones of the segments still ahead.
        let cones = ConeConstraints::from_mission(&info, &self.init)?.after(k);
        let red = Reduction::new(layout, &info.drones, &self.init, k, Some(&x));
        let planner = &self.planner;
        let zset = dense_ipm_set(&planner.options, &red, &cons, &cones)?;
        let zcons = Constraints {
            rows: cons.clone(),
            cones: cones.clone(),
        };
        let z = feasible(&zcons, || Ok(zset.as_ref()), &red, red.reduce(&x), &planner.options)?;
        let k_final = info.smoothing.k;
        let mut ev = Evaluator::new(planner.spec.clone(), planner.map.clone(), self.init.clone());
        let deadline = planner.options.time_budget.map(|b| t0 + b);
        let hessian = self.hessian.trailing(k - self.last_k);
        let control = Control::new();
        let stops = Stops {
            control: &control,
            deadline,
            best: None,
            index: 0,
        };
        let mut outcome = run(
            &mut ev,
            &red,
            &zcons,
            zset.as_ref(),
            z,
            hessian,
            &[k_final],
            &planner.options,
            &stops,
        )?;
        let mut x = vec![0.0; layout.len()];
        red.expand(&outcome.x, &mut x);
        outcome.x = x;
        let mut plan = build(
            &mut ev,
            &cons,
            &cones,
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
