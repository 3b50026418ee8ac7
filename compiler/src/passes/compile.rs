//! The compile entry point: elaborated mission → IR of φ and φ_s, horizons, margins, smoothing
//! bounds and the runtime's [`MissionInfo`].

use super::flatten::flatten;
use super::horizon::{self, Horizon};
use super::nnf::{self, Lowered};
use super::smoothing::{self, PathBound};
use super::strictify::{self, Strictness};
use crate::check::formula::{DistOp, DistTarget, Formula, FormulaKind, Mission, Predicate as SrcPred};
use crate::check::{GridSpans, grid_diagnostic};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::ir::{Ir, NodeId, PredKind, fmt_secs};
use crate::source::SourceMap;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;
use stlc_runtime::mission::{DroneInfo, Guarantee, MissionInfo, RegionInfo, SampleGrid, SmoothingInfo, SmoothingKind};

/// Strictification margins of one predicate kind.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KindMargin {
    /// The predicate kind.
    pub kind: PredKind,
    pub(crate) name: &'static str,
    /// Predicate nodes of this kind in φ_s.
    pub(crate) count: usize,
    /// Largest rate bound R_μ (unit/s).
    pub rate: f64,
    /// Largest margin c_μ.
    pub margin: f64,
    pub(crate) unit: &'static str,
}

/// The smoothing of φ_s and its error bounds at the mission's k.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SmoothingReport {
    /// Sound or log-sum-exp.
    pub kind: SmoothingKind,
    /// The sharpness k the planner uses.
    pub k: f64,
    /// Whether stlc chose k (the mission left it open).
    pub k_chosen: bool,
    /// Path sums: ρ − lower_path/k ≤ ρ̃ ≤ ρ + upper_path/k.
    pub path: PathBound,
    /// L at k, metres.
    pub(crate) lower: f64,
    /// U at k, metres (0 in sound mode).
    pub(crate) upper: f64,
}

/// Everything later stages need about a compiled mission.
#[derive(Clone, Debug)]
pub struct Compiled {
    /// The mission data generated code and the planner read (drones, grid, regions, smoothing).
    pub info: MissionInfo,
    /// φ in NNF.
    pub phi: Ir,
    /// φ_s, the strictified formula, in NNF.
    pub phi_s: Ir,
    /// For each node of φ_s, the node of φ whose value is the unstrictified value of the
    /// subformula the φ_s node stands for: the node it strictifies, or, for a temporal operator
    /// whose exact window holds only offset 0 (φ keeps just its operand), that operand. `None`
    /// where φ and φ_s were flattened into different shapes and φ has no such node.
    pub strict_origin: Vec<Option<NodeId>>,
    /// The horizon of φ: how many samples past t it reads.
    pub horizon: Horizon,
    /// The horizon of φ_s (at least φ's: strictification widens windows).
    pub strict_horizon: Horizon,
    pub(crate) strictness: Strictness,
    /// The margins per predicate kind, in [`PredKind`] order.
    pub margins: Vec<KindMargin>,
    /// The smoothing of φ_s and its error bounds.
    pub smoothing: SmoothingReport,
    /// Warnings (e.g. misaligned intervals); compilation succeeded despite them.
    pub warnings: Diagnostics,
}

impl Compiled {
    /// N·H, the index of the last plan sample.
    pub(crate) fn plan_last(&self) -> usize {
        self.info.samples() - 1
    }
    /// The figures `stlc check` prints.
    pub fn summary(&self) -> Summary {
        let info = &self.info;
        let sampled = info.guarantee == Guarantee::Samples;
        let mut conditions = Vec::new();
        if sampled {
            conditions.push(
                "the samples are the spline at t_i = i·dt' (nothing is claimed between them: φ_s = φ, no margins, no window changes)"
                    .to_string(),
            );
        } else {
            conditions.push(
                "every axis velocity stays within the drone's vmax on the whole spline (the planner's feasibility rows)"
                    .to_string(),
            );
            if info.drones.iter().any(|d| d.couples_axes() || d.is_planar()) {
                conditions.push(
                    "‖v‖ and ‖a‖ stay within `speed` and `accel`, and a planar drone's z at its altitude, on the whole spline (the planner's cones and its fixed z)"
                        .to_string(),
                );
            }
            conditions.push(format!(
                "hrz(φ) = {} s ≤ plan {} s, and samples are the spline at t_i = i·dt'",
                fmt_secs(self.horizon.seconds),
                fmt_secs(info.horizon())
            ));
            if info.uses_velocity {
                conditions.push("every axis acceleration stays within the drone's amax (velocity predicates)".into());
            }
            let refinements = self.strictness.describe();
            conditions.push(if refinements.is_empty() {
                "strictification: baseline S1–S5".into()
            } else {
                format!("strictification: S1–S5 with {}", refinements.join(", "))
            });
        }
        conditions.push(match self.smoothing.kind {
            SmoothingKind::Sound => "smooth certificate: ρ̃_k(φ_s) > 0 ⇒ ρ(φ_s) > 0".into(),
            SmoothingKind::LogSumExp => {
                format!(
                    "smooth certificate: ρ̃_k(φ_s) > U = {:.4} m ⇒ ρ(φ_s) > 0",
                    self.smoothing.upper
                )
            }
        });
        let guarantee = match info.guarantee.warning() {
            Some(w) => format!("{w}\nsampled-only guarantee: sampled ρ(φ) > 0 ⇒ φ holds at the samples t_i"),
            None => "continuous-time guarantee: sampled ρ(φ_s) > 0 ⇒ spline ⊨ φ".into(),
        };
        Summary {
            mission: info.name.clone(),
            drones: info.drones.iter().map(|d| d.name.clone()).collect(),
            predicates: self.phi.predicates().count(),
            formula_size: self.phi.len(),
            strict_formula_size: self.phi_s.len(),
            horizon: self.horizon.clone(),
            strict_horizon: self.strict_horizon.clone(),
            plan_seconds: info.horizon(),
            segments: info.grid.segments(),
            samples: info.samples(),
            sample_period: info.grid.sample_period(),
            margins: self.margins.clone(),
            guarantee_kind: info.guarantee,
            guarantee,
            conditions,
            smoothing: self.smoothing.clone(),
        }
    }
}

/// What `stlc FILE --emit ir --json` prints: both formulas, the φ_s → φ map, and the files
/// that spans (`file`, byte `start`..`end`) refer to.
#[derive(Clone, Debug, Serialize)]
pub struct IrDocument<'a> {
    /// The document's format version; bumped when the IR's serialised form changes.
    pub(crate) version: u32,
    pub(crate) files: Vec<&'a str>,
    pub(crate) phi: &'a Ir,
    pub(crate) phi_s: &'a Ir,
    /// For each φ_s node, the φ node it stands for ([`Compiled::strict_origin`]).
    pub strict_origin: &'a [Option<NodeId>],
}

/// The version [`IrDocument::version`] carries.
pub(crate) const IR_DOCUMENT_VERSION: u32 = 1;

impl Compiled {
    /// The IR as a document for tools; `sources` names the files spans refer to.
    pub fn ir_document<'a>(&'a self, sources: &'a SourceMap) -> IrDocument<'a> {
        IrDocument {
            version: IR_DOCUMENT_VERSION,
            files: sources.names(),
            phi: &self.phi,
            phi_s: &self.phi_s,
            strict_origin: &self.strict_origin,
        }
    }
}

/// What `stlc check` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub(crate) mission: String,
    pub(crate) drones: Vec<String>,
    /// Predicate nodes of φ (after hash-consing; a box counts its six faces).
    pub(crate) predicates: usize,
    /// IR nodes of φ and φ_s.
    pub(crate) formula_size: usize,
    pub(crate) strict_formula_size: usize,
    /// The horizon of φ.
    pub horizon: Horizon,
    /// The horizon of φ_s.
    pub strict_horizon: Horizon,
    pub(crate) plan_seconds: f64,
    pub(crate) segments: usize,
    pub(crate) samples: usize,
    pub(crate) sample_period: f64,
    /// The margins per predicate kind.
    pub margins: Vec<KindMargin>,
    /// `continuous` or `samples` (the plan setting).
    pub(crate) guarantee_kind: Guarantee,
    pub(crate) guarantee: String,
    pub(crate) conditions: Vec<String>,
    /// The smoothing of φ_s and its error bounds.
    pub smoothing: SmoothingReport,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let drones = if self.drones.len() <= 8 {
            self.drones.join(", ")
        } else {
            format!(
                "{}, …, {}",
                self.drones[..3].join(", "),
                self.drones[self.drones.len() - 1]
            )
        };
        writeln!(
            f,
            "mission {}: {} drone{} ({drones})",
            self.mission,
            self.drones.len(),
            plural(self.drones.len())
        )?;
        writeln!(
            f,
            "formula: {} predicates, {} nodes (φ), {} nodes (φ_s)",
            self.predicates, self.formula_size, self.strict_formula_size
        )?;
        writeln!(
            f,
            "horizon: φ {} s ({} samples), φ_s {} s ({} samples)",
            fmt_secs(self.horizon.seconds),
            self.horizon.samples,
            fmt_secs(self.strict_horizon.seconds),
            self.strict_horizon.samples
        )?;
        writeln!(
            f,
            "plan: {} s = N {} segments, {} samples per drone at dt' = {} s",
            fmt_secs(self.plan_seconds),
            self.segments,
            self.samples,
            fmt_secs(self.sample_period)
        )?;
        if self.guarantee_kind == Guarantee::Samples {
            writeln!(f, "strictification: none (guarantee = samples, φ_s = φ)")?;
        } else {
            writeln!(f, "strictification margins:")?;
        }
        for m in &self.margins {
            writeln!(
                f,
                "  {:<22} {:>4} × c = {:.4} {} (R = {:.4} {}/s)",
                m.name, m.count, m.margin, m.unit, m.rate, m.unit
            )?;
        }
        writeln!(f, "{}", self.guarantee)?;
        for c in &self.conditions {
            writeln!(f, "  if {c}")?;
        }
        let s = &self.smoothing;
        let how = if s.k_chosen {
            " (chosen so that L ≤ 0.02 m)"
        } else {
            ""
        };
        match s.kind {
            SmoothingKind::Sound => writeln!(
                f,
                "smoothing: sound (SMIN / log-mean-exp), k = {:.1}{how}: ρ − {:.4} m ≤ ρ̃ ≤ ρ",
                s.k, s.lower
            ),
            SmoothingKind::LogSumExp => writeln!(
                f,
                "smoothing: lse (paper), k = {:.1}{how}: ρ − {:.4} m ≤ ρ̃ ≤ ρ + {:.4} m",
                s.k, s.lower, s.upper
            ),
        }
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Compiles with the default strictification refinements ([`Strictness::DEFAULT`]).
pub fn compile(mission: &Mission) -> Result<Compiled, Diagnostics> {
    compile_with(mission, Strictness::DEFAULT)
}

/// Compiles with an explicit choice of strictification refinements.
pub fn compile_with(mission: &Mission, strictness: Strictness) -> Result<Compiled, Diagnostics> {
    let mut diags = Diagnostics::default();
    let plan = &mission.plan;
    let (h, tf, t) = (plan.sample_period, plan.waypoint_period, plan.horizon);
    // The checker built this grid already for a mission it elaborated; a mission built by other
    // means (or a horizon derived from the formula) meets the same rule and diagnostic here.
    let grid = match SampleGrid::new(tf, h, t) {
        Ok(g) => g,
        Err(e) => {
            diags.push(grid_diagnostic(
                &e,
                GridSpans {
                    sample_period: plan.span,
                    waypoint_period: plan.span,
                    horizon: plan.horizon_span,
                },
            ));
            return Err(diags);
        }
    };
    let plan_last = grid.last_sample();
    let plan_seconds = grid.horizon();
    if let Some(k) = plan.smoothing.k
        && !(k.is_finite() && k > 0.0)
    {
        diags.push(
            Diagnostic::error(
                Code::InvalidSetting,
                format!("smoothing sharpness k = {k} must be positive"),
            )
            .primary(plan.span, "in this plan"),
        );
    }

    let mut found = Vec::new();
    nnf::check_intervals(&mission.spec, h, &mut found);
    diags.extend(found);
    if diags.has_errors() {
        return Err(diags);
    }
    let kind = plan.smoothing.kind;
    let nnf = match nnf::lower(mission, &mission.spec) {
        Ok(l) => constant_diagnostic(l, &mission.spec, &mut diags),
        Err(e) => {
            diags.extend(e);
            None
        }
    };
    let Some(nnf) = nnf else { return Err(diags) };
    let phi = flatten(&nnf, kind);
    let intervals = horizon::intervals(&mission.spec);
    let hz = horizon::horizon(&phi.ir);
    if hz.samples > plan_last {
        diags.push(horizon::exceeds_plan(
            &phi.ir,
            &hz,
            plan_seconds,
            tf,
            plan.horizon_span,
            false,
            &intervals,
        ));
        return Err(diags);
    }
    // φ_s: the strictified formula, or, under `guarantee = samples`, φ itself.
    let (phi, phi_s, strict_origin) = if plan.guarantee == Guarantee::Samples {
        let origin = (0..phi.ir.len()).map(Some).collect();
        (phi.ir.clone(), phi.ir, origin)
    } else {
        let strict = match strictify::strictify(&nnf, plan_last, strictness) {
            Ok(s) => s,
            Err(e) => {
                diags.extend(e);
                return Err(diags);
            }
        };
        let phi_s = flatten(&strict.ir, kind);
        // φ_s node → its unflattened node → the NNF node it strictifies → that node's place in φ.
        let mut unflattened = vec![usize::MAX; phi_s.ir.len()];
        for (from, to) in phi_s.image.iter().enumerate().rev() {
            if let Some(to) = to {
                unflattened[*to] = from;
            }
        }
        let strict_origin: Vec<Option<NodeId>> = unflattened.iter().map(|&u| phi.image[strict.origin[u]]).collect();
        (phi.ir, phi_s.ir, strict_origin)
    };
    let shz = horizon::horizon(&phi_s);
    if shz.samples > plan_last {
        let mut d = horizon::exceeds_plan(&phi_s, &shz, plan_seconds, tf, plan.horizon_span, true, &intervals);
        if !strictness.clip_plan_end {
            d = d.help("or enable plan-end clipping of universal windows");
        }
        diags.push(d);
        return Err(diags);
    }
    if diags.has_errors() {
        return Err(diags);
    }

    let bounds = smoothing::path_bounds(&phi_s, kind);
    let path = bounds[phi_s.root()];
    let (k, k_chosen) = match plan.smoothing.k {
        Some(k) => (k, false),
        None => (smoothing::choose_k(path, kind), true),
    };
    let smoothing = SmoothingReport {
        kind,
        k,
        k_chosen,
        path,
        lower: path.lower / k,
        upper: path.upper / k,
    };

    let mut by_kind: BTreeMap<PredKind, KindMargin> = BTreeMap::new();
    let strictified = plan.guarantee == Guarantee::Continuous;
    for (_, p) in phi_s.predicates().filter(|_| strictified) {
        let e = by_kind.entry(p.kind).or_insert(KindMargin {
            kind: p.kind,
            name: p.kind.name(),
            count: 0,
            rate: 0.0,
            margin: 0.0,
            unit: p.kind.unit(),
        });
        e.count += 1;
        e.rate = e.rate.max(p.rate);
        e.margin = e.margin.max(p.margin);
    }

    let drones = mission
        .drones
        .iter()
        .map(|d| {
            DroneInfo::new(d.name.clone(), d.vmax, d.amax)
                .with_start(d.start)
                .with_speed(d.speed)
                .with_accel(d.accel)
                .with_altitude(d.altitude)
        })
        .collect();
    let smoothing_info = SmoothingInfo {
        kind,
        k,
        lower_path: path.lower,
        upper_path: path.upper,
    };
    let info = MissionInfo::new(
        mission.name.clone(),
        drones,
        mission.world,
        grid,
        plan.motion,
        smoothing_info,
    )
    .with_uses_velocity(phi.uses_velocity() || phi_s.uses_velocity())
    .with_regions(
        mission
            .regions
            .iter()
            .map(|r| RegionInfo {
                name: r.name.clone(),
                shape: r.shape.clone(),
            })
            .collect(),
    )
    .with_max_separation(max_separation(&mission.spec, false))
    .with_terminal_velocity_zero(plan.terminal_velocity_zero)
    .with_structure(super::structure::extract(mission))
    .with_guarantee(plan.guarantee)
    .with_objective(mission.objective);
    Ok(Compiled {
        info,
        phi,
        phi_s,
        strict_origin,
        horizon: hz,
        strict_horizon: shz,
        strictness,
        margins: by_kind.into_values().collect(),
        smoothing,
        warnings: diags,
    })
}

fn constant_diagnostic(l: Lowered, spec: &Formula, diags: &mut Diagnostics) -> Option<Ir> {
    match l {
        Lowered::Ir(ir) => return Some(ir),
        Lowered::Vacuous => diags.push(
            Diagnostic::error(
                Code::VacuousFormula,
                "the specification is always true: it folds to `true`",
            )
            .primary(spec.span, "every trajectory satisfies this")
            .note("robustness would be +∞, which neither the planner nor generated code can use")
            .help("check for a `true` operand or an implication whose premise is `false`"),
        ),
        Lowered::Unsatisfiable => diags.push(
            Diagnostic::error(
                Code::UnsatisfiableFormula,
                "the specification is always false: it folds to `false`",
            )
            .primary(spec.span, "no trajectory satisfies this")
            .help("check for a `false` operand, or an `until` whose right side is `false`"),
        ),
    }
    None
}

/// The largest bound of a drone–drone `dist >= δ` that the formula requires (under an even
/// number of negations; a negated `<=` counts too).
fn max_separation(f: &Formula, neg: bool) -> f64 {
    match &f.kind {
        FormulaKind::True | FormulaKind::False => 0.0,
        FormulaKind::Pred(SrcPred::Dist {
            target: DistTarget::Drone(_),
            op,
            bound,
            ..
        }) => {
            if (*op == DistOp::AtLeast) != neg {
                *bound
            } else {
                0.0
            }
        }
        FormulaKind::Pred(_) => 0.0,
        FormulaKind::Not(a) => max_separation(a, !neg),
        FormulaKind::And(fs) | FormulaKind::Or(fs) => fs.iter().map(|a| max_separation(a, neg)).fold(0.0, f64::max),
        FormulaKind::Implies(a, b) => max_separation(a, !neg).max(max_separation(b, neg)),
        FormulaKind::Always(_, a) | FormulaKind::Eventually(_, a) => max_separation(a, neg),
        FormulaKind::Until(_, a, b) => max_separation(a, neg).max(max_separation(b, neg)),
    }
}
