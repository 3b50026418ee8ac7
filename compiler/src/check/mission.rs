//! The check of one mission file, from its items to the elaborated [`Mission`].
//!
//! Type checking and elaboration are one walk: every expression evaluates to a [`Val`] whose
//! variant is its type. [`check`] drives it in a fixed order: modules and imports, the
//! `--set` overrides, fleets (quantifiers need every drone), every declaration (so errors in
//! unused ones are reported too), the world, regions, plan settings and finally the
//! specification. This module owns the rules about the file as a whole: one `mission`,
//! `world`, `plan` and `spec` each (`duplicate-item`), a world, a spec and drones present
//! (`missing-item`), a box world, and a plan as long as the formula needs when no horizon is
//! given. Each diagnostic is reported once, however many template expansions repeat it.

use super::context::{Checker, Env, GlobalKind};
use super::formula::{Formula, FormulaKind, Interval, Mission, NamedRegion, NamedRegionSet, Region, Shape};
use super::params::Override;
use super::plan::seconds;
use super::search::ModuleSearch;
use super::value::{Val, describe};
use crate::diag::{Code, Diagnostic, Diagnostics, closest_name};
use crate::limits::Limits;
use crate::limits::count;
use crate::source::{FileId, SourceMap, Span};
use crate::syntax::ast::{self, ExprKind, ItemKind};
use std::path::PathBuf;
use std::rc::Rc;
use stlc_runtime::mission::{Cost, Objective};

/// What [`check`] returns: the mission (when there are no errors), the diagnostics, and every
/// local module file it read (for build scripts' rerun directives, also when there are errors).
#[derive(Debug)]
pub(crate) struct Checked {
    pub(crate) mission: Option<Mission>,
    pub(crate) diagnostics: Diagnostics,
    pub(crate) imported_files: Vec<PathBuf>,
}

/// Checks and elaborates the module in `file` (already parsed into `module`); local modules
/// are looked up as `search` says.
pub fn check(
    sources: &mut SourceMap,
    file: FileId,
    module: ast::Module,
    overrides: &[Override],
    search: &ModuleSearch,
    limits: &Limits,
) -> Checked {
    let mut cx = Checker::new(sources, overrides, search, *limits);
    let mission = cx.run(file, module);
    let mut diags = Diagnostics::default();
    // Template expansion repeats errors once per call site; report each once.
    let mut seen = std::collections::HashSet::new();
    for d in cx.diags.0 {
        let key = (d.code, d.primary_span(), d.message.clone());
        if seen.insert(key) {
            diags.push(d);
        }
    }
    let mission = if diags.has_errors() { None } else { mission };
    Checked {
        mission,
        diagnostics: diags,
        imported_files: cx.imported_files,
    }
}

impl Checker<'_> {
    /// Checks the mission file in the fixed order described in the module docs.
    fn run(&mut self, file: FileId, module: ast::Module) -> Option<Mission> {
        if let Some(path) = self.search.mission.clone() {
            // A module importing the mission file is a cycle through it. The path is
            // canonicalised when a local module is first loaded (`load_local`): most missions
            // import none, and resolving the links of every folder on the way costs a system
            // call per path component in every process.
            let shown = self.sources.name(file).to_string();
            self.loading.push((path, shown));
            self.mission_path_pending = true;
        }
        let main = self.add_module(Rc::new(module), false);
        self.loading.clear();
        self.mission_path_pending = false;
        let ast = self.modules[main].ast.clone();
        let file_span = Span::new(file, 0, 0);
        // A declaration lost to a syntax error must not be reported as missing too.
        let had_syntax_errors = ast.items.iter().any(|i| matches!(i.kind, ItemKind::Error));
        for item in ast.items.iter().filter(|i| matches!(i.kind, ItemKind::Error)) {
            self.broken_items.push(self.sources.snippet(item.span).to_string());
        }

        // Single-occurrence items.
        let mut mission_name: Option<(String, Span)> = None;
        let mut world: Option<&ast::Item> = None;
        let mut plan: Option<&ast::Item> = None;
        let mut spec: Option<&ast::Item> = None;
        for item in &ast.items {
            let slot = match &item.kind {
                ItemKind::Mission(name) => {
                    if let Some((_, first)) = &mission_name {
                        let first = *first;
                        self.diags.push(
                            Diagnostic::error(Code::DuplicateItem, "the mission is named twice")
                                .primary(item.span, "second `mission`")
                                .secondary(first, "first named here"),
                        );
                    } else {
                        mission_name = Some((name.name.clone(), item.span));
                    }
                    continue;
                }
                ItemKind::World(_) => &mut world,
                ItemKind::Plan(_) => &mut plan,
                ItemKind::Spec(_) => &mut spec,
                _ => continue,
            };
            if let Some(first) = slot {
                let what = match &item.kind {
                    ItemKind::World(_) => "world",
                    ItemKind::Plan(_) => "plan",
                    _ => "spec",
                };
                let first_span = first.span;
                self.diags.push(
                    Diagnostic::error(Code::DuplicateItem, format!("`{what}` is declared twice"))
                        .primary(item.span, format!("second `{what}`"))
                        .secondary(first_span, "first declared here")
                        .help(format!("a mission has exactly one `{what}`")),
                );
            } else {
                *slot = Some(item);
            }
        }
        self.check_overrides(main);

        // Fleets first: quantifiers and drone names need the full fleet list.
        for (i, item) in ast.items.iter().enumerate() {
            if let ItemKind::Fleet { .. } = item.kind {
                self.declare_fleet(main, i);
            }
        }
        // Evaluate every declaration, so errors in unused ones are reported too; also those
        // of local modules, whose authors see their mistakes through any mission.
        for m in 0..self.modules.len() {
            if m != main && !self.modules[m].local {
                continue;
            }
            let items = self.modules[m].ast.clone();
            for (i, item) in items.items.iter().enumerate() {
                match &item.kind {
                    ItemKind::Param { .. }
                    | ItemKind::Let { .. }
                    | ItemKind::Region { .. }
                    | ItemKind::Regions { .. }
                    | ItemKind::Group { .. } => {
                        self.global_value(m, i);
                    }
                    ItemKind::Fleet { .. } if m != main => {
                        self.global_value(m, i);
                    }
                    ItemKind::Mission(_) | ItemKind::Plan(_) | ItemKind::Spec(_) if m != main => {
                        let what = match &item.kind {
                            ItemKind::Mission(_) => "mission",
                            ItemKind::Plan(_) => "plan",
                            _ => "spec",
                        };
                        self.diags.push(
                            Diagnostic::error(
                                Code::MisplacedItem,
                                format!("`{what}` belongs in the mission file, not in a module"),
                            )
                            .primary(item.span, "not allowed in a module")
                            .help("modules hold the world, regions, constants, parameters and templates"),
                        );
                    }
                    _ => {}
                }
            }
        }

        let name = mission_name.map(|(n, _)| n).unwrap_or_else(|| {
            let n = self.sources.name(file);
            std::path::Path::new(n)
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("mission")
                .to_string()
        });

        let imported_worlds = self.modules[main].imported_worlds.clone();
        if let (Some(own), Some(&(m, i))) = (world, imported_worlds.first()) {
            let other = self.modules[m].ast.items[i].span;
            self.diags.push(
                Diagnostic::error(Code::DuplicateItem, "`world` is declared twice")
                    .primary(own.span, "declared in the mission")
                    .secondary(other, "and in an imported module")
                    .help("a mission has exactly one `world`: remove one, or import the module's other declarations by name (`use MODULE::NAME`)"),
            );
        } else if imported_worlds.len() > 1 {
            let (m0, i0) = imported_worlds[0];
            let (m1, i1) = imported_worlds[1];
            let (first, second) = (self.modules[m0].ast.items[i0].span, self.modules[m1].ast.items[i1].span);
            self.diags.push(
                Diagnostic::error(Code::DuplicateItem, "`world` is declared twice")
                    .primary(second, "imported from this module")
                    .secondary(first, "and from this one")
                    .help("a mission has exactly one `world`: import the second module's declarations by name (`use lib::NAME`)"),
            );
        }
        // Where the world comes from: the mission's own item, or the first imported one.
        let world_src: Option<(usize, Rc<ast::Module>, usize)> = match world {
            Some(own) => ast
                .items
                .iter()
                .position(|i| std::ptr::eq(i, own))
                .map(|i| (main, ast.clone(), i)),
            None => imported_worlds
                .first()
                .map(|&(m, i)| (m, self.modules[m].ast.clone(), i)),
        };
        let world_box = match &world_src {
            Some((m, module_ast, i)) => {
                let ItemKind::World(e) = &module_ast.items[*i].kind else {
                    unreachable!()
                };
                match self.eval(&Env::top(*m), e) {
                    Val::Region(Region {
                        shape: Shape::Box(b), ..
                    }) => Some((b, e.span)),
                    Val::Region(Region {
                        shape: Shape::PlanarBox { .. },
                        ..
                    }) => {
                        self.err(
                            Diagnostic::error(Code::WrongType, "the world must be bounded in z")
                                .primary(e.span, "this box has no z range")
                                .help("give the world a z range: `world box(x: [-2, 2], y: [-2, 2], z: [0, 2])`"),
                        );
                        None
                    }
                    Val::Error => None,
                    other => {
                        self.err(
                            Diagnostic::error(
                                Code::WrongType,
                                format!("the world must be a box, found {}", other.type_name()),
                            )
                            .primary(e.span, "expected `box(...)`")
                            .help("write `world box(x: [-2, 2], y: [-2, 2], z: [0, 2])`"),
                        );
                        None
                    }
                }
            }
            None if had_syntax_errors => None,
            None => {
                self.diags.push(
                    Diagnostic::error(Code::MissingItem, "the mission has no `world`")
                        .primary(file_span, "expected a `world box(...)` declaration")
                        .help("add `world box(x: [-2, 2], y: [-2, 2], z: [0, 2])`"),
                );
                None
            }
        };

        if let Some((w, wspan)) = world_box {
            for &(_, h, span) in &self.altitudes.clone() {
                if !(h > w.lo[2] && h < w.hi[2]) {
                    self.diags.push(
                        Diagnostic::error(
                            Code::InvalidAltitude,
                            format!(
                                "altitude {h} m is outside the world's z range ({}, {})",
                                w.lo[2], w.hi[2]
                            ),
                        )
                        .primary(span, "not strictly inside the world")
                        .secondary(wspan, "the world")
                        .help("a planar fleet flies inside the world box: pick an altitude within its z range"),
                    );
                }
            }
        }

        // Named regions: the mission's own, then those it imports, each array and set
        // member once; every one must overlap the world.
        let mut sources: Vec<(usize, usize)> = Vec::new();
        for (i, item) in ast.items.iter().enumerate() {
            if matches!(item.kind, ItemKind::Region { .. } | ItemKind::Regions { .. }) {
                sources.push((main, i));
            }
        }
        for name in self.modules[main].import_order.clone() {
            let imp = self.modules[main].imports[&name];
            if matches!(imp.kind, GlobalKind::Region | GlobalKind::Regions) {
                sources.push((imp.module, imp.item));
            }
        }
        let mut regions: Vec<NamedRegion> = Vec::new();
        let mut region_sets = Vec::new();
        for (m, i) in sources {
            let item_ast = self.modules[m].ast.clone();
            let item = &item_ast.items[i];
            let (ItemKind::Region { name, .. } | ItemKind::Regions { name, .. }) = &item.kind else {
                continue;
            };
            let members = match self.global_value(m, i) {
                Val::Region(r) => vec![r],
                Val::Regions(set) => {
                    region_sets.push(NamedRegionSet {
                        name: name.name.clone(),
                        members: set.members.iter().filter_map(|r| r.name.clone()).collect(),
                        set: set.set,
                        span: item.span,
                    });
                    set.members
                }
                _ => continue,
            };
            for r in members {
                let Some(rname) = r.name.clone() else { continue };
                if regions.iter().any(|n| n.name == rname) {
                    continue;
                }
                if let Some((w, wspan)) = world_box {
                    self.check_region_in_world(&r.shape, &w, item.span, wspan);
                }
                regions.push(NamedRegion {
                    name: rname,
                    shape: r.shape,
                    span: item.span,
                });
            }
        }

        let plan_settings = self.plan_settings(main, plan, mission_name_span(&ast).unwrap_or(file_span));
        let objective = self.objective(main, &ast);
        let hints = self.hints(main, &ast);

        let spec_formula = match spec {
            Some(item) => {
                let ItemKind::Spec(e) = &item.kind else { unreachable!() };
                let v = self.eval(&Env::top(main), e);
                self.as_formula(v, e.span, "the specification")
            }
            None if had_syntax_errors => None,
            None => {
                self.diags.push(
                    Diagnostic::error(Code::MissingItem, "the mission has no `spec`")
                        .primary(file_span, "expected a `spec = ...` declaration")
                        .help("add e.g. `spec = forall d in drones: eventually[0, 5] (d in goal)`"),
                );
                None
            }
        };

        if self.drones.is_empty() && !self.diags.has_errors() && !had_syntax_errors {
            self.diags.push(
                Diagnostic::error(Code::MissingItem, "the mission declares no drones")
                    .primary(file_span, "expected a `fleet` declaration")
                    .help("add `fleet drones[2] { vmax = 1 m/s  amax = 2 m/s^2 }`"),
            );
        }

        if !had_syntax_errors && !self.diags.has_errors() {
            self.warn_unused(main);
        }
        let params = self.param_values(main);
        let (world, world_span) = world_box?;
        let mut plan = plan_settings?;
        let spec = spec_formula?;
        if plan.horizon.is_nan() {
            // No `horizon` setting: plan as long as the formula needs, in whole segments.
            let (needed, chain) = formula_horizon(&spec);
            let segments = (needed / plan.waypoint_period - 1e-9).ceil().max(1.0);
            let mut labels: Vec<(Span, String)> = chain
                .iter()
                .map(|iv| (iv.span, format!("reads up to {} s after its start", seconds(iv.hi))))
                .collect();
            if labels.is_empty() {
                labels.push((spec.span, "the specification".into()));
            }
            labels[0].1 = format!("makes the plan {} s long", seconds(segments * plan.waypoint_period));
            let note = format!(
                "without a `horizon` setting the plan is as long as the formula needs: {} s, {} segments of {} s sampled every {} s",
                seconds(needed),
                count(segments),
                seconds(plan.waypoint_period),
                seconds(plan.sample_period)
            );
            if !self.plan_within_limits(&plan, segments, labels, Some(note)) {
                return None;
            }
            plan.horizon = segments * plan.waypoint_period;
        }
        let mission = Mission {
            name,
            file,
            params,
            world,
            world_span,
            regions,
            region_sets,
            drones: self.drones.clone(),
            fleets: self.fleets.clone(),
            plan,
            spec,
            objective,
            hints,
        };
        if !self.diags.has_errors() {
            let starts = std::mem::take(&mut self.start_spans);
            self.check_feasibility(&mission, &starts);
        }
        Some(mission)
    }

    /// The `minimize` item: `minimize COST` (a tie-breaker among certified plans) or
    /// `minimize WEIGHT * COST` (weighted against robustness throughout the search).
    fn objective(&mut self, main: usize, ast: &ast::Module) -> Option<Objective> {
        let items: Vec<&ast::Item> = ast
            .items
            .iter()
            .filter(|i| matches!(i.kind, ItemKind::Minimize(_)))
            .collect();
        if let [first, second, ..] = items.as_slice() {
            self.diags.push(
                Diagnostic::error(Code::DuplicateItem, "`minimize` is declared twice")
                    .primary(second.span, "second `minimize`")
                    .secondary(first.span, "first declared here")
                    .help("a mission has at most one secondary objective"),
            );
        }
        // Every one is checked, so that its own mistakes are reported too.
        let objectives: Vec<Option<Objective>> = items
            .iter()
            .map(|it| match &it.kind {
                ItemKind::Minimize(e) => self.one_objective(main, e),
                _ => None,
            })
            .collect();
        objectives.into_iter().next().flatten()
    }

    /// `COST`, `WEIGHT * COST` or `COST * WEIGHT`.
    fn one_objective(&mut self, main: usize, e: &ast::Expr) -> Option<Objective> {
        fn bare(mut e: &ast::Expr) -> &ast::Expr {
            while let ExprKind::Paren(inner) = &e.kind {
                e = inner;
            }
            e
        }
        let is_name = |e: &ast::Expr| matches!(bare(e).kind, ExprKind::Name(_));
        // `W * COST` or `COST * W`.
        let (weight, cost) = match &bare(e).kind {
            ExprKind::Binary(ast::BinOp::Mul, a, b) if is_name(a) && !is_name(b) => (Some(&**b), bare(a)),
            ExprKind::Binary(ast::BinOp::Mul, w, c) => (Some(&**w), bare(c)),
            _ => (None, bare(e)),
        };
        let cost = match &cost.kind {
            ExprKind::Name(id) => match id.name.as_str() {
                "effort" => Some(Cost::Effort),
                "distance" => Some(Cost::Distance),
                other => {
                    let mut d = Diagnostic::error(Code::UnknownCost, format!("there is no cost `{other}`"))
                        .primary(id.span, "unknown cost");
                    if let Some(c) = closest_name(other, ["effort", "distance"]) {
                        d = d.help(format!("did you mean `{c}`?"));
                    }
                    self.diags
                        .push(d.note("costs are: effort (∫‖jerk‖² dt), distance (∫‖v‖² dt)"));
                    None
                }
            },
            _ => {
                self.diags.push(
                    Diagnostic::error(Code::UnknownCost, "`minimize` takes a cost, optionally weighted")
                        .primary(cost.span, "expected `effort` or `distance`")
                        .help("write `minimize effort`, or `minimize 0.01 * effort` to weigh it against robustness"),
                );
                None
            }
        }?;
        let weight = match weight {
            None => None,
            Some(w) => {
                let env = Env::top(main);
                match self.eval(&env, w) {
                    Val::Num { v, dim: None, .. } if v > 0.0 && v.is_finite() => Some(v),
                    Val::Error => return None,
                    other => {
                        self.diags.push(
                            Diagnostic::error(
                                Code::InvalidBound,
                                format!("a cost weight is a positive plain number, found {}", describe(&other)),
                            )
                            .primary(w.span, "expected a positive number")
                            .help("the weight is metres of robustness per unit of cost, written without a unit"),
                        );
                        return None;
                    }
                }
            }
        };
        Some(Objective { cost, weight })
    }

    /// The `via` items, each a formula.
    fn hints(&mut self, main: usize, ast: &ast::Module) -> Vec<Formula> {
        let mut out = Vec::new();
        for item in &ast.items {
            let ItemKind::Via(e) = &item.kind else { continue };
            let v = self.eval(&Env::top(main), e);
            if let Some(f) = self.as_formula(v, e.span, "a `via` hint") {
                out.push(f);
            }
        }
        out
    }
}

fn mission_name_span(m: &ast::Module) -> Option<Span> {
    m.items
        .iter()
        .find(|i| matches!(i.kind, ItemKind::Mission(_)))
        .map(|i| i.span)
}

/// hrz(φ) in seconds (`docs/semantics.md` §6), with the intervals of the chain of temporal
/// operators that reaches it, outermost first.
fn formula_horizon(f: &Formula) -> (f64, Vec<Interval>) {
    let longest = |fs: &mut dyn Iterator<Item = &Formula>| {
        fs.map(formula_horizon)
            .fold((0.0, Vec::new()), |best, h| if h.0 > best.0 { h } else { best })
    };
    let (own, (hz, mut chain)) = match &f.kind {
        FormulaKind::True | FormulaKind::False | FormulaKind::Pred(_) => return (0.0, Vec::new()),
        FormulaKind::Not(a) => return formula_horizon(a),
        FormulaKind::And(v) | FormulaKind::Or(v) => return longest(&mut v.iter()),
        FormulaKind::Implies(a, b) => return longest(&mut [a.as_ref(), b.as_ref()].into_iter()),
        FormulaKind::Always(i, a) | FormulaKind::Eventually(i, a) => (i, formula_horizon(a)),
        FormulaKind::Until(i, a, b) => (i, longest(&mut [a.as_ref(), b.as_ref()].into_iter())),
    };
    chain.insert(0, *own);
    (own.hi + hz, chain)
}
