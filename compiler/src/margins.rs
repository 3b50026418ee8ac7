//! Margins: the robustness of each top-level conjunct and each drone, where it is decided and
//! which predicate decides it — what limits a plan's robustness, or why it fails.
//!
//! The conjuncts are those of the elaborated formula after quantifier and template expansion
//! (nested ∧ flattened), each named by its source location and, when a template produced it,
//! by the call (`reach_avoid(drones[2], goal, unsafe, T)` at the mission's line). Each conjunct is
//! lowered on its own, so its figures do not depend on how the whole formula's IR was
//! flattened; φ's robustness is the minimum over the rows, because min is associative.

use crate::check::formula::{Formula, FormulaKind, Mission};
use crate::eval::{IrEvaluator, SpanRef};
use crate::ir::{Ir, fmt_secs};
use crate::passes::Compiled;
use crate::passes::flatten::flatten;
use crate::passes::nnf::{self, Lowered};
use crate::passes::strictify;
use crate::source::SourceMap;
use crate::verify::{self, Fleet, Options, Verdict, VerifyError};
use serde::Serialize;
use std::fmt::Write as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use stlc_runtime::mission::Guarantee;
use stlc_runtime::spec::Samples;
use thiserror::Error;

/// Why the per-conjunct margins table could not be computed.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum MarginsError {
    /// A top-level conjunct folds to `false` or fails to lower when taken alone.
    #[error("conjunct {index} does not lower on its own: {message}")]
    Lowering {
        /// 0-based index of the conjunct.
        index: usize,
        /// Why (the first lowering diagnostic's message).
        message: String,
    },
    /// Evaluating a conjunct on the plan's samples failed.
    #[error(transparent)]
    Eval(#[from] crate::eval::EvalError),
    /// The dense-time verification of a conjunct failed.
    #[error(transparent)]
    Verify(#[from] VerifyError),
}

/// One top-level conjunct of φ, lowered on its own.
#[derive(Clone, Debug)]
pub struct Conjunct {
    /// The conjunct rendered from its IR, e.g. `always[0, 6] drones[1] outside unsafe`.
    pub(crate) text: String,
    /// The template call it was expanded from.
    pub(crate) call: Option<String>,
    /// Where the conjunct is written (inside the template for an expansion).
    pub(crate) site: SpanRef,
    /// Where the template was called.
    pub(crate) call_site: Option<SpanRef>,
    pub(crate) drones: Vec<usize>,
    pub(crate) phi: Arc<Ir>,
    /// The same `Arc` as `phi` when the formula is not strictified (`guarantee = samples`).
    pub(crate) phi_s: Arc<Ir>,
}

impl Conjunct {
    /// Exact ρ of the conjunct on `samples` samples of `s`.
    fn sampled(&self, drones: usize, s: Samples<'_>, samples: usize) -> Result<f64, MarginsError> {
        Ok(IrEvaluator::shared(Arc::clone(&self.phi), drones).exact(s, samples)?)
    }

    /// Exact ρ of its strictification there, given the conjunct's own (`sampled`).
    fn strict(&self, sampled: f64, drones: usize, s: Samples<'_>, samples: usize) -> Result<f64, MarginsError> {
        // Without strictification φ_s is φ: the same evaluation, the same figure.
        if Arc::ptr_eq(&self.phi, &self.phi_s) {
            return Ok(sampled);
        }
        Ok(IrEvaluator::shared(Arc::clone(&self.phi_s), drones).exact(s, samples)?)
    }
}

/// The members of nested top-level ∧s.
fn top_level(f: &Formula, out: &mut Vec<Formula>) {
    match &f.kind {
        FormulaKind::And(v) => v.iter().for_each(|a| top_level(a, out)),
        _ => out.push(f.clone()),
    }
}

/// The top-level conjuncts of the mission's formula (those that fold to ⊤ are left out),
/// lowered on one thread per core.
pub fn conjuncts(
    mission: &Mission,
    compiled: &Compiled,
    sources: Option<&SourceMap>,
) -> Result<Vec<Conjunct>, MarginsError> {
    conjuncts_on(mission, compiled, sources, Options::default().threads())
}

/// [`conjuncts`], lowered on up to `threads` threads at once: each conjunct is lowered on its
/// own, so the list (and the first error in conjunct order) is the same on any number.
pub(crate) fn conjuncts_on(
    mission: &Mission,
    compiled: &Compiled,
    sources: Option<&SourceMap>,
    threads: usize,
) -> Result<Vec<Conjunct>, MarginsError> {
    let mut parts = Vec::new();
    top_level(&mission.spec, &mut parts);
    let mut out = Vec::with_capacity(parts.len());
    for c in in_parallel(parts.len(), threads, |index| {
        lower_conjunct(index, &parts[index], mission, compiled, sources)
    }) {
        out.extend(c?);
    }
    Ok(out)
}

/// Top-level conjunct number `index` (0-based) lowered on its own; `None` when it folds to ⊤.
fn lower_conjunct(
    index: usize,
    f: &Formula,
    mission: &Mission,
    compiled: &Compiled,
    sources: Option<&SourceMap>,
) -> Result<Option<Conjunct>, MarginsError> {
    let kind = compiled.info.smoothing.kind;
    let last = compiled.plan_last();
    let failed = |message: String| MarginsError::Lowering { index, message };
    let first = |d: Vec<crate::diag::Diagnostic>| failed(d.first().map(|d| d.message.clone()).unwrap_or_default());
    // The same passes as the whole formula's: NNF, then flattening; str(φ) of the NNF.
    let nnf = match nnf::lower(mission, f).map_err(first)? {
        Lowered::Ir(ir) => ir,
        Lowered::Vacuous => return Ok(None),
        Lowered::Unsatisfiable => return Err(failed("it folds to `false`".into())),
    };
    let phi = Arc::new(flatten(&nnf, kind).ir);
    // With `guarantee = samples` the whole formula is not strictified (φ_s = φ), and
    // neither are its conjuncts.
    let phi_s = match compiled.info.guarantee {
        Guarantee::Continuous => {
            let strict = strictify::strictify(&nnf, last, compiled.strictness).map_err(first)?;
            Arc::new(flatten(&strict.ir, kind).ir)
        }
        Guarantee::Samples => Arc::clone(&phi),
    };
    let resolve = |span| {
        let mut r = SpanRef::new(span);
        if let Some(s) = sources {
            r.resolve(s);
        }
        r
    };
    Ok(Some(Conjunct {
        text: phi.render(phi.root(), 100),
        call: f.call.as_ref().map(|c| c.text.clone()),
        site: resolve(f.span),
        call_site: f.call.as_ref().map(|c| resolve(c.span)),
        drones: verify::dense::drones_under(&phi, phi.root()),
        phi,
        phi_s,
    }))
}

/// The margin of one conjunct.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConjunctMargin {
    /// 1-based number of the conjunct.
    pub(crate) conjunct: usize,
    pub(crate) text: String,
    pub(crate) call: Option<String>,
    pub(crate) site: SpanRef,
    pub(crate) call_site: Option<SpanRef>,
    pub(crate) drones: Vec<String>,
    /// The row's figure (see `Margins::measure`); `null` in JSON when unbounded below.
    pub robustness: f64,
    /// Exact ρ of the conjunct on the samples.
    pub(crate) sampled: f64,
    /// Exact ρ of its strictification on the samples.
    pub(crate) strict: f64,
    /// Where the figure is decided: [t, t] for an instant, [lo, hi] for a grid cell.
    pub(crate) decided_at: [f64; 2],
    /// The predicate that decides it.
    pub(crate) predicate: String,
    /// Dense-time verdict (plans only).
    pub(crate) verdict: Option<Verdict>,
    /// First violating instant (plans only, when violated).
    pub(crate) violation_time: Option<f64>,
}

/// The margin of one drone: its lowest conjunct.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DroneMargin {
    pub(crate) drone: String,
    pub(crate) robustness: f64,
    /// The 1-based conjunct that sets it.
    pub(crate) conjunct: usize,
}

/// Margins of a trace or a plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Margins {
    /// What `robustness` measures: `sampled` (ρ(φ) on the samples of a trace) or
    /// `continuous_lower_bound` (the certified bound on the plan's continuous robustness).
    pub(crate) measure: &'static str,
    /// In conjunct order.
    pub conjuncts: Vec<ConjunctMargin>,
    /// In drone order.
    pub drones: Vec<DroneMargin>,
}

fn drone_rows(rows: &[ConjunctMargin], names: &[String]) -> Vec<DroneMargin> {
    names
        .iter()
        .filter_map(|n| {
            rows.iter()
                .filter(|r| r.drones.contains(n))
                .min_by(|a, b| a.robustness.total_cmp(&b.robustness))
                .map(|r| DroneMargin {
                    drone: n.clone(),
                    robustness: r.robustness,
                    conjunct: r.conjunct,
                })
        })
        .collect()
}

fn names(c: &Conjunct, all: &[String]) -> Vec<String> {
    c.drones.iter().map(|&d| all[d].clone()).collect()
}

/// Margins of a sampled trace (`samples` per drone at the mission's dt').
pub(crate) fn trace_margins(
    conjuncts: &[Conjunct],
    drone_names: &[String],
    s: Samples<'_>,
    samples: usize,
) -> Result<Margins, MarginsError> {
    let h = conjuncts.first().map_or(0.0, |c| c.phi.sample_period);
    let mut rows = Vec::with_capacity(conjuncts.len());
    for (i, c) in conjuncts.iter().enumerate() {
        let mut ev = IrEvaluator::shared(Arc::clone(&c.phi), drone_names.len());
        let sampled = ev.exact(s, samples)?;
        let at = ev.attribution(s, samples)?;
        let strict = c.strict(sampled, drone_names.len(), s, samples)?;
        rows.push(ConjunctMargin {
            conjunct: i + 1,
            text: c.text.clone(),
            call: c.call.clone(),
            site: c.site.clone(),
            call_site: c.call_site.clone(),
            drones: names(c, drone_names),
            robustness: sampled,
            sampled,
            strict,
            decided_at: [at.sample as f64 * h, at.sample as f64 * h],
            predicate: at.predicate,
            verdict: None,
            violation_time: None,
        });
    }
    Ok(Margins {
        measure: "sampled",
        drones: drone_rows(&rows, drone_names),
        conjuncts: rows,
    })
}

/// A plan's margins: its conjuncts ([`conjuncts`]), each verified on the pieces (verdict,
/// certified bound and its witness) with sampled figures on the plan's samples for comparison,
/// and the verifications.
pub(crate) struct PlanMargins {
    pub(crate) conjuncts: Vec<Conjunct>,
    pub(crate) margins: Margins,
    pub(crate) checks: Vec<verify::Verification>,
}

/// Below this many formula nodes × plan segments (φ's IR, a proxy for the verification's
/// work, a few µs each), a plan's conjuncts are lowered and verified on the caller's thread
/// when the thread count is left to the machine (`threads` = 0): starting a worker — its
/// stack, its allocator arena, and first the core count, which on Linux reads the scheduler
/// affinity and cgroup files — costs about 0.3 ms of CPU, more than sharing such a
/// verification saves (docs/benchmarks.md, "Verification and margins in `stlc plan`").
pub(crate) const PARALLEL_WORK: usize = 150;

/// The threads to lower and verify the conjuncts of `compiled` on, for a plan of `segments`
/// segments: `threads`, or when it is 0, one per core (one for a small verification, see
/// [`PARALLEL_WORK`]).
pub(crate) fn plan_threads(compiled: &Compiled, segments: usize, threads: usize) -> usize {
    match threads {
        0 if compiled.phi.len().saturating_mul(segments) < PARALLEL_WORK => 1,
        t => Options::default().with_threads(t).threads(),
    }
}

/// Margins of a plan: the mission's top-level conjuncts, each lowered on its own
/// ([`conjuncts`]) and verified on the pieces, with its sampled figures on `samples` (the
/// plan's samples, or why they could not be taken).
///
/// The conjuncts are independent, so each is lowered and verified in one go on up to
/// `threads` threads at once (see [`plan_threads`]); each row is computed exactly as it would
/// be alone and put in its place, so the result does not depend on the number of threads. The
/// error returned is the one the steps give in order on one thread: the first conjunct (in
/// order) that does not lower, else the samples' error, else the first conjunct whose
/// verification fails.
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_margins(
    mission: &Mission,
    compiled: &Compiled,
    sources: Option<&SourceMap>,
    drone_names: &[String],
    fleet: &Fleet,
    samples: Result<Samples<'_>, VerifyError>,
    n: usize,
    opts: &Options,
    threads: usize,
) -> Result<PlanMargins, MarginsError> {
    let mut parts = Vec::new();
    top_level(&mission.spec, &mut parts);
    let one = |index: usize| {
        let c = lower_conjunct(index, &parts[index], mission, compiled, sources)?;
        Ok::<_, MarginsError>(c.map(|c| {
            let row = match &samples {
                Ok(s) => plan_row(&c, drone_names, fleet, *s, n, opts),
                Err(e) => Err(e.clone().into()),
            };
            (c, row)
        }))
    };
    let done: Vec<_> = in_parallel(parts.len(), threads, one)
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    samples?;
    let mut conjuncts = Vec::with_capacity(done.len());
    let mut rows = Vec::with_capacity(done.len());
    let mut checks = Vec::with_capacity(done.len());
    for (i, (c, row)) in done.into_iter().enumerate() {
        let (mut m, v) = row?;
        m.conjunct = i + 1;
        conjuncts.push(c);
        rows.push(m);
        checks.push(v);
    }
    Ok(PlanMargins {
        conjuncts,
        margins: Margins {
            measure: "continuous_lower_bound",
            drones: drone_rows(&rows, drone_names),
            conjuncts: rows,
        },
        checks,
    })
}

/// The margins row of conjunct `c` on the plan (numbered by the caller), and its verification.
fn plan_row(
    c: &Conjunct,
    drone_names: &[String],
    fleet: &Fleet,
    s: Samples<'_>,
    samples: usize,
    opts: &Options,
) -> Result<(ConjunctMargin, verify::Verification), MarginsError> {
    let v = verify::verify(&c.phi, fleet, opts)?;
    let sampled = c.sampled(drone_names.len(), s, samples)?;
    let strict = c.strict(sampled, drone_names.len(), s, samples)?;
    let w = &v.bound_witness;
    let predicate = match &c.phi.node(w.node).kind {
        crate::ir::NodeKind::Pred(p) => p.description.clone(),
        _ => c.phi.render(w.node, 80),
    };
    let row = ConjunctMargin {
        conjunct: 0,
        text: c.text.clone(),
        call: c.call.clone(),
        site: c.site.clone(),
        call_site: c.call_site.clone(),
        drones: names(c, drone_names),
        robustness: v.lower_bound,
        sampled,
        strict,
        decided_at: [w.time.0, w.time.1],
        predicate,
        verdict: Some(v.verdict),
        violation_time: v.violation.as_ref().map(|x| x.time),
    };
    Ok((row, v))
}

/// Stack of each worker thread: as much as the compiler's own thread has (`stlc`'s main), since
/// templates and quantifiers can build deep formulas and some passes recurse over them.
const WORKER_STACK: usize = 256 << 20;

/// `f(0), …, f(n − 1)` in order, computed on up to `threads` threads (the caller's among them),
/// which take the next index as they finish the last; on one thread, or when a worker thread
/// cannot be started, in a plain loop on the caller's.
fn in_parallel<T: Send>(n: usize, threads: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let workers = threads.min(n);
    if workers <= 1 {
        return (0..n).map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let work = || {
        let mut done = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                return done;
            }
            done.push((i, f(i)));
        }
    };
    let mut slots: Vec<Option<T>> = (0..n).map(|_| None).collect();
    std::thread::scope(|scope| {
        let helpers: Vec<_> = (1..workers)
            .filter_map(|_| {
                std::thread::Builder::new()
                    .stack_size(WORKER_STACK)
                    .spawn_scoped(scope, work)
                    .ok()
            })
            .collect();
        let mut all = work();
        for h in helpers {
            // A worker that panicked re-raises its panic here, as a loop on one thread would.
            match h.join() {
                Ok(done) => all.extend(done),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
        for (i, v) in all {
            slots[i] = Some(v);
        }
    });
    // Every index was taken by exactly one thread, each of which ran to the end.
    slots.into_iter().flatten().collect()
}

fn fmt_rho(x: f64) -> String {
    if x.is_finite() {
        format!("{x:+.4}")
    } else if x < 0.0 {
        "-inf".into()
    } else {
        "+inf".into()
    }
}

fn fmt_site(s: &SpanRef, sources: Option<&SourceMap>) -> String {
    match (sources, s.line, s.column) {
        (Some(src), Some(l), Some(c)) => format!("{}:{l}:{c}", src.name(s.file)),
        (None, Some(l), Some(c)) => format!("line {l}:{c}"),
        _ => format!("bytes {}..{}", s.start, s.end),
    }
}

impl Margins {
    /// The conjunct rows, lowest robustness first, at most `limit` of them.
    pub(crate) fn lowest(&self, limit: usize) -> Vec<&ConjunctMargin> {
        let mut v: Vec<&ConjunctMargin> = self.conjuncts.iter().collect();
        v.sort_by(|a, b| a.robustness.total_cmp(&b.robustness));
        v.truncate(limit);
        v
    }

    /// The two tables as text, conjuncts lowest first (at most `limit` rows each).
    pub fn table(&self, limit: usize, sources: Option<&SourceMap>) -> String {
        let what = if self.measure == "sampled" {
            "ρ on the samples"
        } else {
            "certified lower bound on continuous-time ρ"
        };
        let mut out = String::new();
        let mut drones: Vec<&DroneMargin> = self.drones.iter().collect();
        drones.sort_by(|a, b| a.robustness.total_cmp(&b.robustness));
        let _ = writeln!(out, "margins per drone ({what}), lowest first:");
        for d in drones.iter().take(limit) {
            let _ = writeln!(
                out,
                "  {:<16} {:>9}  conjunct #{}",
                d.drone,
                fmt_rho(d.robustness),
                d.conjunct
            );
        }
        if drones.len() > limit {
            let _ = writeln!(out, "  … {} more", drones.len() - limit);
        }
        let _ = writeln!(out, "margins per conjunct ({what}), lowest first:");
        let rows = self.lowest(limit);
        for r in &rows {
            let at = if r.decided_at[0] == r.decided_at[1] {
                format!("t = {} s", fmt_secs(r.decided_at[0]))
            } else {
                format!("t ∈ [{}, {}] s", fmt_secs(r.decided_at[0]), fmt_secs(r.decided_at[1]))
            };
            let verdict = match (r.verdict, r.violation_time) {
                (Some(Verdict::Violated), Some(t)) => format!("  VIOLATED from t = {:.9} s", t),
                (Some(Verdict::Undecided), _) => "  undecided (ρ ≈ 0)".into(),
                _ => String::new(),
            };
            let _ = writeln!(
                out,
                "  #{:<3} {:>9}  {}{verdict}",
                r.conjunct,
                fmt_rho(r.robustness),
                r.text
            );
            let _ = writeln!(out, "        decided at {at} by {}", r.predicate);
            let origin = match (&r.call, &r.call_site) {
                (Some(call), Some(cs)) => format!(
                    "{call} at {} (body at {})",
                    fmt_site(cs, sources),
                    fmt_site(&r.site, sources)
                ),
                _ => fmt_site(&r.site, sources),
            };
            let _ = writeln!(out, "        from {origin}");
        }
        if self.conjuncts.len() > rows.len() {
            let _ = writeln!(out, "  … {} more", self.conjuncts.len() - rows.len());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn compiled(file: &str) -> Compiled {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples").join(file);
        let mut front = crate::driver::check_path(&path, &[]).expect("the example loads");
        front.compile().expect("the example compiles")
    }

    /// A small verification stays on the caller's thread when the count is left to the
    /// machine; a large one, or an explicit count, gets the threads asked for.
    #[test]
    fn small_verifications_run_on_the_callers_thread() {
        let c = compiled("reach_avoid.fbl");
        let nodes = c.phi.len();
        let small = (PARALLEL_WORK - 1) / nodes;
        assert!(small >= 1, "reach_avoid has {nodes} nodes, too many for the test");
        assert_eq!(plan_threads(&c, small, 0), 1);
        assert_eq!(plan_threads(&c, small, 3), 3);
        let large = PARALLEL_WORK.div_ceil(nodes);
        assert_eq!(plan_threads(&c, large, 0), Options::default().threads());
        assert_eq!(plan_threads(&c, large, 2), 2);
    }
}
