//! Elaboration: resolve names, check types and units, expand templates and quantifiers.
//!
//! Type checking and elaboration are one walk: every expression evaluates to a [`Val`] whose
//! variant is its type. Declarations are order-independent and evaluated on demand (with cycle
//! detection), templates are expanded at their call sites in the scope of the module that
//! defines them, and quantifiers are unrolled over the members of their fleet or group.

use super::formula::*;
use super::stdlib;
use super::units::{Dimension, KNOWN_UNITS, parse_unit};
use super::value::{Lin, TemplateRef, Term, Val};
use crate::diag::{Diagnostic, Diagnostics, closest_name};
use crate::source::{FileId, SourceMap, Span};
use crate::syntax::ast::{self, BinOp, ExprKind, ItemKind, Quantifier, TemporalOp, UnOp};
use std::collections::HashMap;
use std::rc::Rc;

/// A parameter override from the command line or the library API: `--set NAME=VALUE`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Override {
    pub name: String,
    pub value: String,
}

impl Override {
    /// Parses `NAME=VALUE`.
    pub fn parse(text: &str) -> Result<Override, String> {
        match text.split_once('=') {
            Some((n, v)) if !n.trim().is_empty() => Ok(Override {
                name: n.trim().to_string(),
                value: v.trim().to_string(),
            }),
            _ => Err(format!("expected NAME=VALUE, found `{text}`")),
        }
    }
}

/// The largest fleet (and fleet total) the compiler accepts; larger missions are rejected
/// before any expansion so that `--set D=100000` cannot hang the compiler.
pub const MAX_DRONES: usize = 1024;
/// Upper bound on elaborated formula nodes.
pub const MAX_FORMULA_NODES: usize = 2_000_000;
/// Upper bound on nested template expansion.
const MAX_TEMPLATE_DEPTH: usize = 64;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GlobalKind {
    Param,
    Let,
    Region,
    Fleet,
    Group,
    Def,
}

#[derive(Clone, Copy, Debug)]
struct Global {
    kind: GlobalKind,
    item: usize,
    name_span: Span,
}

struct ModuleScope {
    ast: Rc<ast::Module>,
    globals: HashMap<String, Global>,
    /// `use` imports: name → template defined elsewhere.
    imports: HashMap<String, TemplateRef>,
}

#[derive(Clone, Default)]
struct Env {
    module: usize,
    locals: Vec<(String, Val)>,
}

impl Env {
    fn with(&self, name: &str, val: Val) -> Env {
        let mut e = self.clone();
        e.locals.push((name.to_string(), val));
        e
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Memo {
    InProgress,
}

/// Checks and elaborates the module in `file` (already parsed into `module`).
pub fn elaborate(
    sources: &mut SourceMap,
    file: FileId,
    module: ast::Module,
    overrides: &[Override],
) -> (Option<Mission>, Diagnostics) {
    let mut cx = Checker {
        sources,
        modules: Vec::new(),
        diags: Diagnostics::default(),
        values: HashMap::new(),
        in_progress: HashMap::new(),
        drones: Vec::new(),
        fleets: Vec::new(),
        fleet_of_item: HashMap::new(),
        overrides: overrides.to_vec(),
        template_stack: Vec::new(),
        nodes: 0,
        too_large_reported: false,
        stdlib_loaded: HashMap::new(),
        broken_items: Vec::new(),
        used: std::collections::HashSet::new(),
    };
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
    (mission, diags)
}

struct Checker<'s> {
    sources: &'s mut SourceMap,
    modules: Vec<ModuleScope>,
    diags: Diagnostics,
    values: HashMap<(usize, usize), Val>,
    in_progress: HashMap<(usize, usize), Memo>,
    drones: Vec<Drone>,
    fleets: Vec<Fleet>,
    fleet_of_item: HashMap<usize, usize>,
    overrides: Vec<Override>,
    template_stack: Vec<TemplateRef>,
    nodes: usize,
    too_large_reported: bool,
    stdlib_loaded: HashMap<String, usize>,
    /// Source text of declarations lost to syntax errors: names they declare are not
    /// reported as unknown again.
    broken_items: Vec<String>,
    /// Declarations of the mission file that some expression referred to.
    used: std::collections::HashSet<usize>,
}

fn formula(kind: FormulaKind, span: Span) -> Formula {
    Formula { kind, span, call: None }
}

impl Checker<'_> {
    fn err(&mut self, d: Diagnostic) -> Val {
        self.diags.push(d);
        Val::Error
    }

    fn run(&mut self, file: FileId, module: ast::Module) -> Option<Mission> {
        let main = self.add_module(file, Rc::new(module));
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
                            Diagnostic::error("duplicate-item", "the mission is named twice")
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
                    Diagnostic::error("duplicate-item", format!("`{what}` is declared twice"))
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
        // Evaluate every declaration, so errors in unused ones are reported too.
        for (i, item) in ast.items.iter().enumerate() {
            match &item.kind {
                ItemKind::Param { .. } | ItemKind::Let { .. } | ItemKind::Region { .. } | ItemKind::Group { .. } => {
                    self.global_value(main, i);
                }
                _ => {}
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

        let world_box = match world {
            Some(item) => {
                let ItemKind::World(e) = &item.kind else { unreachable!() };
                match self.eval(
                    &Env {
                        module: main,
                        locals: vec![],
                    },
                    e,
                ) {
                    Val::Region(Region {
                        shape: Shape::Box(b), ..
                    }) => Some((b, e.span)),
                    Val::Error => None,
                    other => {
                        self.err(
                            Diagnostic::error(
                                "wrong-type",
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
                    Diagnostic::error("missing-item", "the mission has no `world`")
                        .primary(file_span, "expected a `world box(...)` declaration")
                        .help("add `world box(x: [-2, 2], y: [-2, 2], z: [0, 2])`"),
                );
                None
            }
        };

        let mut regions = Vec::new();
        for (i, item) in ast.items.iter().enumerate() {
            if let ItemKind::Region { name, .. } = &item.kind
                && let Val::Region(r) = self.global_value(main, i)
            {
                if let Some((w, wspan)) = world_box {
                    self.check_region_in_world(&r.shape, &w, item.span, wspan);
                }
                regions.push(NamedRegion {
                    name: name.name.clone(),
                    shape: r.shape,
                    span: item.span,
                });
            }
        }

        let plan_settings = self.plan_settings(main, plan, mission_name_span(&ast).unwrap_or(file_span));

        let spec_formula = match spec {
            Some(item) => {
                let ItemKind::Spec(e) = &item.kind else { unreachable!() };
                let v = self.eval(
                    &Env {
                        module: main,
                        locals: vec![],
                    },
                    e,
                );
                self.as_formula(v, e.span, "the specification")
            }
            None if had_syntax_errors => None,
            None => {
                self.diags.push(
                    Diagnostic::error("missing-item", "the mission has no `spec`")
                        .primary(file_span, "expected a `spec = ...` declaration")
                        .help("add e.g. `spec = forall d in drones: eventually[0, 5] (d in goal)`"),
                );
                None
            }
        };

        if self.drones.is_empty() && !self.diags.has_errors() && !had_syntax_errors {
            self.diags.push(
                Diagnostic::error("missing-item", "the mission declares no drones")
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
            let segments = (formula_horizon(&spec) / plan.waypoint_period - 1e-9).ceil().max(1.0);
            plan.horizon = segments * plan.waypoint_period;
        }
        Some(Mission {
            name,
            file,
            params,
            world,
            world_span,
            regions,
            drones: self.drones.clone(),
            fleets: self.fleets.clone(),
            plan,
            spec,
        })
    }

    /// Declarations the specification never reaches are usually mistakes (a misspelt use
    /// resolves elsewhere, or a constraint was forgotten).
    fn warn_unused(&mut self, main: usize) {
        let ast = self.modules[main].ast.clone();
        for (i, item) in ast.items.iter().enumerate() {
            if self.used.contains(&i) {
                continue;
            }
            let (what, name) = match &item.kind {
                ItemKind::Param { name, .. } => ("parameter", name),
                ItemKind::Let { name, .. } => ("constant", name),
                ItemKind::Region { name, .. } => ("region", name),
                ItemKind::Group { name, .. } => ("group", name),
                ItemKind::Def { name, .. } => ("template", name),
                ItemKind::Fleet { name, .. } => {
                    self.diags.push(
                        Diagnostic::warning(
                            "unused-declaration",
                            format!("fleet `{}` is not mentioned by the spec", name.name),
                        )
                        .primary(name.span, "its drones are planned without any constraint")
                        .help("quantify over it (`forall d in ...`) or remove it"),
                    );
                    continue;
                }
                _ => continue,
            };
            self.diags.push(
                Diagnostic::warning("unused-declaration", format!("{what} `{}` is never used", name.name))
                    .primary(name.span, "declared here")
                    .help("remove it, or refer to it where it was meant to be used"),
            );
        }
    }

    fn add_module(&mut self, file: FileId, ast: Rc<ast::Module>) -> usize {
        let id = self.modules.len();
        let mut globals: HashMap<String, Global> = HashMap::new();
        for (i, item) in ast.items.iter().enumerate() {
            let (kind, name) = match &item.kind {
                ItemKind::Param { name, .. } => (GlobalKind::Param, name),
                ItemKind::Let { name, .. } => (GlobalKind::Let, name),
                ItemKind::Region { name, .. } => (GlobalKind::Region, name),
                ItemKind::Fleet { name, .. } => (GlobalKind::Fleet, name),
                ItemKind::Group { name, .. } => (GlobalKind::Group, name),
                ItemKind::Def { name, .. } => (GlobalKind::Def, name),
                _ => continue,
            };
            if let Some(prev) = globals.get(&name.name) {
                self.diags.push(
                    Diagnostic::error("duplicate-name", format!("`{}` is declared twice", name.name))
                        .primary(name.span, "declared again here")
                        .secondary(prev.name_span, "first declared here"),
                );
                continue;
            }
            if is_builtin(&name.name) {
                self.diags.push(
                    Diagnostic::error("reserved-name", format!("`{}` is a built-in name", name.name))
                        .primary(name.span, "cannot be redeclared")
                        .help("choose another name"),
                );
                continue;
            }
            globals.insert(
                name.name.clone(),
                Global {
                    kind,
                    item: i,
                    name_span: name.span,
                },
            );
        }
        self.modules.push(ModuleScope {
            ast: ast.clone(),
            globals,
            imports: HashMap::new(),
        });
        let _ = file;
        // Imports are resolved after the module is registered so stdlib modules can import
        // each other.
        for item in &ast.items {
            if let ItemKind::Use(path) = &item.kind {
                self.resolve_use(id, path, item.span);
            }
        }
        id
    }

    fn resolve_use(&mut self, module: usize, path: &[ast::Ident], span: Span) {
        let Some(first) = path.first() else { return };
        if first.name != "std" {
            self.diags.push(
                Diagnostic::error("unknown-module", format!("unknown module `{}`", first.name))
                    .primary(first.span, "only the standard library can be imported")
                    .help(format!(
                        "the standard library modules are: {}",
                        stdlib::module_names().join(", ")
                    )),
            );
            return;
        }
        let Some(modname) = path.get(1) else {
            self.diags.push(
                Diagnostic::error("unknown-module", "`use std` needs a module name")
                    .primary(span, "e.g. `use std::reach_avoid`")
                    .help(format!(
                        "the standard library modules are: {}",
                        stdlib::module_names().join(", ")
                    )),
            );
            return;
        };
        let Some(lib) = self.load_stdlib(&modname.name, modname.span) else {
            return;
        };
        let lib_scope = &self.modules[lib];
        let mut defs: Vec<(String, TemplateRef)> = lib_scope
            .globals
            .iter()
            .filter(|(_, g)| g.kind == GlobalKind::Def)
            .map(|(n, g)| {
                (
                    n.clone(),
                    TemplateRef {
                        module: lib,
                        item: g.item,
                    },
                )
            })
            .collect();
        defs.sort_by(|a, b| a.0.cmp(&b.0));
        let chosen: Vec<(String, TemplateRef)> = match path.get(2) {
            None => defs,
            Some(item) => match defs.iter().find(|(n, _)| *n == item.name) {
                Some(d) => vec![d.clone()],
                None => {
                    let names: Vec<&str> = defs.iter().map(|(n, _)| n.as_str()).collect();
                    let mut d = Diagnostic::error(
                        "unknown-name",
                        format!("`std::{}` has no template `{}`", modname.name, item.name),
                    )
                    .primary(item.span, "not found in this module");
                    if let Some(c) = closest_name(&item.name, names.iter().copied()) {
                        d = d.help(format!("did you mean `{c}`?"));
                    }
                    self.diags
                        .push(d.note(format!("`std::{}` defines: {}", modname.name, names.join(", "))));
                    return;
                }
            },
        };
        if path.len() > 3 {
            self.diags.push(
                Diagnostic::error("unknown-module", "import paths have at most three segments")
                    .primary(span, "e.g. `use std::patrol::patrol`"),
            );
        }
        for (n, t) in chosen {
            self.modules[module].imports.insert(n, t);
        }
    }

    fn load_stdlib(&mut self, name: &str, span: Span) -> Option<usize> {
        if let Some(id) = self.stdlib_loaded.get(name) {
            return Some(*id);
        }
        let Some(text) = stdlib::source(name) else {
            let names = stdlib::module_names();
            let mut d = Diagnostic::error("unknown-module", format!("the standard library has no module `{name}`"))
                .primary(span, "not found");
            if let Some(c) = closest_name(name, names.iter().copied()) {
                d = d.help(format!("did you mean `std::{c}`?"));
            }
            self.diags
                .push(d.note(format!("the standard library modules are: {}", names.join(", "))));
            return None;
        };
        let file = self.sources.add(format!("<std>/{name}.fbl"), text);
        let (module, parse_diags) = crate::syntax::parse_module(file, text);
        self.diags.extend(parse_diags);
        // Register before resolving its imports to stop import cycles.
        let id = self.modules.len();
        self.stdlib_loaded.insert(name.to_string(), id);
        let got = self.add_module(file, Rc::new(module));
        debug_assert_eq!(got, id);
        Some(id)
    }

    // ---------------------------------------------------------------- parameters

    fn check_overrides(&mut self, main: usize) {
        let params: Vec<String> = self.modules[main]
            .globals
            .iter()
            .filter(|(_, g)| g.kind == GlobalKind::Param)
            .map(|(n, _)| n.clone())
            .collect();
        for o in self.overrides.clone() {
            if !params.contains(&o.name) {
                let mut d = Diagnostic::error(
                    "unknown-parameter",
                    format!("`--set {}={}` names no parameter of this mission", o.name, o.value),
                );
                if let Some(c) = closest_name(&o.name, params.iter().map(String::as_str)) {
                    d = d.help(format!("did you mean `{c}`?"));
                }
                if params.is_empty() {
                    d = d.note("this mission declares no parameters");
                } else {
                    let mut sorted = params.clone();
                    sorted.sort();
                    d = d.note(format!("its parameters are: {}", sorted.join(", ")));
                }
                self.diags.push(d);
            }
        }
    }

    fn param_values(&mut self, main: usize) -> Vec<ParamValue> {
        let ast = self.modules[main].ast.clone();
        let mut out = Vec::new();
        for (i, item) in ast.items.iter().enumerate() {
            let ItemKind::Param { name, .. } = &item.kind else {
                continue;
            };
            let value = match self.global_value(main, i) {
                Val::Num {
                    v,
                    int: true,
                    dim: None,
                } => Value::Int(v as i64),
                Val::Num { v, dim, .. } => Value::Real(v, dim.and_then(Dimension::known).unwrap_or(Dim::Dimensionless)),
                Val::Bool(b) => Value::Bool(b),
                _ => continue,
            };
            let overridden = self.overrides.iter().any(|o| o.name == name.name);
            out.push(ParamValue {
                name: name.name.clone(),
                value,
                overridden,
            });
        }
        out
    }

    fn eval_param(&mut self, module: usize, item: &ast::Item) -> Val {
        let ItemKind::Param { name, ty, default } = &item.kind else {
            unreachable!()
        };
        let env = Env { module, locals: vec![] };
        let declared = ty.as_ref().map(|t| (param_type(&t.name), t));
        if let Some((None, t)) = &declared {
            return self.err(
                Diagnostic::error("unknown-type", format!("unknown parameter type `{}`", t.name))
                    .primary(t.span, "not a type")
                    .help("parameter types are: int, real, time, length, speed, acceleration, bool"),
            );
        }
        let expected = declared.and_then(|(t, _)| t);
        let over = if module == 0 {
            self.overrides.iter().find(|o| o.name == name.name).cloned()
        } else {
            None
        };
        let (val, span) = match &over {
            Some(o) => {
                match parse_override_value(&o.value) {
                    Some(v) => (v, None),
                    None => {
                        return self.err(
                        Diagnostic::error("invalid-override", format!("cannot read `{}` as a value for parameter `{}`", o.value, o.name))
                            .secondary(name.span, "parameter declared here")
                            .help(format!("write a number with an optional unit ({KNOWN_UNITS}), or true/false, e.g. `--set {}=4`", o.name)),
                    );
                    }
                }
            }
            None => (self.eval(&env, default), Some(default.span)),
        };
        if matches!(val, Val::Error) {
            return Val::Error;
        }
        let Some(expected) = expected else {
            return match val {
                Val::Num { .. } | Val::Bool(_) => val,
                other => self.err(
                    Diagnostic::error(
                        "wrong-type",
                        format!("a parameter must be a number or a bool, found {}", other.type_name()),
                    )
                    .primary(span.unwrap_or(name.span), "not a number")
                    .help("use `let` for other values"),
                ),
            };
        };
        match coerce_param(&val, expected) {
            Some(v) => v,
            None => {
                let what = format!(
                    "parameter `{}` is declared `{}`, found {}",
                    name.name,
                    expected.name(),
                    val.type_name()
                );
                let mut d = Diagnostic::error(
                    if over.is_some() {
                        "invalid-override"
                    } else {
                        "wrong-type"
                    },
                    what,
                );
                d = match span {
                    Some(s) => d
                        .primary(s, format!("expected {}", expected.name()))
                        .secondary(ty.as_ref().map_or(name.span, |t| t.span), "declared type"),
                    None => d.secondary(name.span, "parameter declared here"),
                };
                self.err(d)
            }
        }
    }

    // ---------------------------------------------------------------- globals

    fn global_value(&mut self, module: usize, item: usize) -> Val {
        if let Some(v) = self.values.get(&(module, item)) {
            return v.clone();
        }
        let ast = self.modules[module].ast.clone();
        let it = &ast.items[item];
        if self.in_progress.contains_key(&(module, item)) {
            let name = item_name(it).unwrap_or("?");
            return self.err(
                Diagnostic::error("cyclic-definition", format!("`{name}` is defined in terms of itself"))
                    .primary(it.span, "this definition refers back to itself")
                    .help("break the cycle by writing one of the values directly"),
            );
        }
        self.in_progress.insert((module, item), Memo::InProgress);
        let env = Env { module, locals: vec![] };
        let v = match &it.kind {
            ItemKind::Param { .. } => self.eval_param(module, it),
            ItemKind::Let { value, .. } => self.eval(&env, value),
            ItemKind::Region { name, shape } => match self.eval(&env, shape) {
                Val::Region(mut r) => {
                    r.name = Some(name.name.clone());
                    Val::Region(r)
                }
                Val::Error => Val::Error,
                other => self.err(
                    Diagnostic::error(
                        "wrong-type",
                        format!("a region must be a shape, found {}", other.type_name()),
                    )
                    .primary(shape.span, "expected `box(...)`, `ball(...)` or `polytope(...)`"),
                ),
            },
            ItemKind::Fleet { .. } => match self.fleet_of_item.get(&item) {
                Some(&f) if module == 0 => {
                    let fl = &self.fleets[f];
                    // A fleet declared without a size is one drone, usable as `solo.x`.
                    if fl.indexed {
                        Val::Group((fl.first..fl.first + fl.count).collect())
                    } else {
                        Val::Drone(fl.first)
                    }
                }
                // The declaration itself was already reported.
                None if module == 0 => Val::Error,
                _ => self.err(
                    Diagnostic::error("misplaced-item", "fleets can only be declared in the mission file")
                        .primary(it.span, "not allowed in a library module"),
                ),
            },
            ItemKind::Group { members, .. } => match self.eval(&env, members) {
                Val::Group(g) => Val::Group(g),
                Val::Drone(d) => Val::Group(vec![d]),
                Val::Error => Val::Error,
                other => self.err(
                    Diagnostic::error(
                        "wrong-type",
                        format!("a group is made of fleets and drones, found {}", other.type_name()),
                    )
                    .primary(members.span, "expected e.g. `couriers + scouts`"),
                ),
            },
            ItemKind::Def { .. } => Val::Template(TemplateRef { module, item }),
            _ => Val::Error,
        };
        self.in_progress.remove(&(module, item));
        self.values.insert((module, item), v.clone());
        v
    }

    fn declare_fleet(&mut self, module: usize, item: usize) {
        let ast = self.modules[module].ast.clone();
        let it = &ast.items[item];
        let ItemKind::Fleet { name, size, props } = &it.kind else {
            return;
        };
        let env = Env { module, locals: vec![] };
        let count = match size {
            None => Some(1),
            Some(e) => match self.eval(&env, e) {
                Val::Num {
                    v,
                    dim: None,
                    int: true,
                } => {
                    if v < 1.0 {
                        self.diags.push(
                            Diagnostic::error("empty-fleet", format!("fleet `{}` has {} drones", name.name, v))
                                .primary(e.span, "a fleet needs at least one drone")
                                .help("check the parameter the size is computed from"),
                        );
                        None
                    } else if v as usize + self.drones.len() > MAX_DRONES {
                        self.diags.push(
                            Diagnostic::error("fleet-too-large", format!("fleet `{}` has {} drones", name.name, v))
                                .primary(e.span, format!("stlc plans at most {MAX_DRONES} drones in one mission"))
                                .help("split the mission, or lower the fleet size"),
                        );
                        None
                    } else {
                        Some(v as usize)
                    }
                }
                Val::Error => None,
                other => {
                    self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!("a fleet size must be a whole number, found {}", describe(&other)),
                        )
                        .primary(e.span, "expected an integer")
                        .help("fleet sizes are integers, e.g. `fleet drones[D]` with `param D: int = 4`"),
                    );
                    None
                }
            },
        };
        let mut vmax = None;
        let mut amax = None;
        let mut start = None;
        for p in props {
            match p.name.name.as_str() {
                "vmax" => vmax = self.per_axis(&env, &p.value, Dimension::SPEED, "vmax"),
                "amax" => amax = self.per_axis(&env, &p.value, Dimension::ACCELERATION, "amax"),
                "start" => {
                    let v = self.eval(&env, &p.value);
                    start = self.as_point(v, p.value.span, "a start position");
                    if start.is_some() && count != Some(1) {
                        self.diags.push(
                            Diagnostic::error("wrong-type", "`start` is only allowed on a fleet of one drone")
                                .primary(p.span, "this fleet has several drones")
                                .help("starts of larger fleets come at plan time: `stlc plan --starts FILE`"),
                        );
                    }
                }
                other => {
                    let mut d = Diagnostic::error("unknown-property", format!("fleets have no property `{other}`"))
                        .primary(p.name.span, "unknown property");
                    if let Some(c) = closest_name(other, ["vmax", "amax", "start"]) {
                        d = d.help(format!("did you mean `{c}`?"));
                    }
                    self.diags.push(d.note("fleet properties are: vmax, amax, start"));
                }
            }
        }
        for (prop, val, example) in [("vmax", &vmax, "vmax = 1 m/s"), ("amax", &amax, "amax = 2 m/s^2")] {
            if val.is_none() && !props.iter().any(|p| p.name.name == prop) {
                self.diags.push(
                    Diagnostic::error(
                        "missing-property",
                        format!("fleet `{}` does not declare `{prop}`", name.name),
                    )
                    .primary(name.span, format!("`{prop}` missing"))
                    .help(format!(
                        "add `{example}` inside the braces: the per-axis bound the planner guarantees"
                    )),
                );
            }
        }
        let (Some(count), Some(vmax), Some(amax)) = (count, vmax, amax) else {
            return;
        };
        let fleet = self.fleets.len();
        let first = self.drones.len();
        for i in 0..count {
            let dname = if size.is_some() {
                format!("{}[{i}]", name.name)
            } else {
                name.name.clone()
            };
            self.drones.push(Drone {
                name: dname,
                fleet,
                vmax,
                amax,
                start,
            });
        }
        self.fleets.push(Fleet {
            name: name.name.clone(),
            first,
            count,
            indexed: size.is_some(),
            span: it.span,
        });
        self.fleet_of_item.insert(item, fleet);
    }

    /// A per-axis bound: a positive scalar for all axes or a 3-tuple.
    fn per_axis(&mut self, env: &Env, e: &ast::Expr, dim: Dimension, what: &str) -> Option<[f64; 3]> {
        let v = self.eval(env, e);
        let items = match v {
            Val::Tuple(items) if items.len() == 3 => items,
            Val::Error => return None,
            other => vec![other.clone(), other.clone(), other],
        };
        let mut out = [0.0; 3];
        for (a, item) in items.into_iter().enumerate() {
            match item {
                Val::Num { v, dim: d, .. } if d.is_none() || d == Some(dim) => {
                    if !(v > 0.0 && v.is_finite()) {
                        self.diags.push(
                            Diagnostic::error("invalid-bound", format!("`{what}` must be positive, found {v}"))
                                .primary(e.span, "not a positive bound")
                                .help("bounds are magnitudes, applied in both directions of each axis"),
                        );
                        return None;
                    }
                    out[a] = v;
                }
                Val::Error => return None,
                other => {
                    self.diags.push(
                        Diagnostic::error(
                            "unit-mismatch",
                            format!("`{what}` must be {}, found {}", dim, other.type_name()),
                        )
                        .primary(e.span, format!("expected {dim}"))
                        .help(if dim == Dimension::SPEED {
                            "write e.g. `vmax = 1 m/s`"
                        } else {
                            "write e.g. `amax = 2 m/s^2`"
                        }),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    // ---------------------------------------------------------------- plan

    fn plan_settings(&mut self, main: usize, plan: Option<&ast::Item>, fallback_span: Span) -> Option<PlanSettings> {
        let env = Env {
            module: main,
            locals: vec![],
        };
        let mut s = PlanSettings {
            horizon: f64::NAN,
            horizon_span: plan.map_or(fallback_span, |p| p.span),
            waypoint_period: 1.0,
            sample_period: 0.05,
            motion: Motion::FreeVelocity,
            smoothing: Smoothing {
                kind: SmoothingKind::Sound,
                k: None,
            },
            terminal_velocity_zero: false,
            span: plan.map_or(fallback_span, |p| p.span),
        };
        let mut ok = true;
        let mut tf_span = s.span;
        let mut dt_span = s.span;
        if let Some(ItemKind::Plan(props)) = plan.map(|p| &p.kind) {
            let mut seen: HashMap<&str, Span> = HashMap::new();
            for p in props {
                if let Some(first) = seen.insert(&p.name.name, p.span) {
                    self.diags.push(
                        Diagnostic::error("duplicate-property", format!("`{}` is set twice", p.name.name))
                            .primary(p.span, "set again here")
                            .secondary(first, "first set here"),
                    );
                    ok = false;
                    continue;
                }
                let v = self.eval_setting(&env, &p.value);
                match p.name.name.as_str() {
                    "horizon" => match self.positive_time(v, p.value.span, "horizon") {
                        Some(t) => {
                            s.horizon = t;
                            s.horizon_span = p.value.span;
                        }
                        None => ok = false,
                    },
                    "waypoint_period" => match self.positive_time(v, p.value.span, "waypoint_period") {
                        Some(t) => {
                            s.waypoint_period = t;
                            tf_span = p.value.span;
                        }
                        None => ok = false,
                    },
                    "sample_period" => match self.positive_time(v, p.value.span, "sample_period") {
                        Some(t) => {
                            s.sample_period = t;
                            dt_span = p.value.span;
                        }
                        None => ok = false,
                    },
                    "motion" => match v {
                        Val::Symbol(m) if m == "free_velocity" => s.motion = Motion::FreeVelocity,
                        Val::Symbol(m) if m == "stop_and_go" => s.motion = Motion::StopAndGo,
                        Val::Error => ok = false,
                        other => {
                            ok = false;
                            self.bad_choice(&other, p.value.span, "motion", &["free_velocity", "stop_and_go"]);
                        }
                    },
                    "smoothing" => match v {
                        Val::Smoothing(sm) => s.smoothing = sm,
                        Val::Symbol(m) if m == "sound" => {
                            s.smoothing = Smoothing {
                                kind: SmoothingKind::Sound,
                                k: None,
                            }
                        }
                        Val::Symbol(m) if m == "lse" => {
                            s.smoothing = Smoothing {
                                kind: SmoothingKind::LogSumExp,
                                k: None,
                            }
                        }
                        Val::Error => ok = false,
                        other => {
                            ok = false;
                            self.bad_choice(
                                &other,
                                p.value.span,
                                "smoothing",
                                &["sound", "sound(k: 200)", "lse(k: 50)"],
                            );
                        }
                    },
                    "terminal_velocity" => match v {
                        Val::Symbol(m) if m == "zero" => s.terminal_velocity_zero = true,
                        Val::Symbol(m) if m == "free" => s.terminal_velocity_zero = false,
                        Val::Error => ok = false,
                        other => {
                            ok = false;
                            self.bad_choice(&other, p.value.span, "terminal_velocity", &["zero", "free"]);
                        }
                    },
                    other => {
                        ok = false;
                        let mut d = Diagnostic::error("unknown-property", format!("plans have no setting `{other}`"))
                            .primary(p.name.span, "unknown setting");
                        if let Some(c) = closest_name(other, PLAN_SETTINGS.iter().copied()) {
                            d = d.help(format!("did you mean `{c}`?"));
                        }
                        self.diags
                            .push(d.note(format!("plan settings are: {}", PLAN_SETTINGS.join(", "))));
                    }
                }
            }
        }
        if !ok {
            return None;
        }
        let ratio = s.waypoint_period / s.sample_period;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) || ratio.round() < 1.0 {
            self.diags.push(
                Diagnostic::error(
                    "sample-period-mismatch",
                    format!(
                        "sample_period ({} s) does not divide waypoint_period ({} s)",
                        s.sample_period, s.waypoint_period
                    ),
                )
                .primary(dt_span, "must divide the waypoint period")
                .secondary(tf_span, "waypoint period")
                .help("choose e.g. 50 ms for a 1 s waypoint period"),
            );
            return None;
        }
        if ratio.round() > 10_000.0 {
            self.diags.push(
                Diagnostic::error(
                    "sample-period-mismatch",
                    format!("{} samples per waypoint period is too many", ratio.round()),
                )
                .primary(dt_span, "too small")
                .help("use at most 10000 samples per segment"),
            );
            return None;
        }
        if !s.horizon.is_nan() {
            let n = s.horizon / s.waypoint_period;
            if (n - n.round()).abs() > 1e-9 * n.max(1.0) {
                self.diags.push(
                    Diagnostic::error(
                        "horizon-mismatch",
                        format!(
                            "the horizon ({} s) is not a whole number of waypoint periods ({} s)",
                            s.horizon, s.waypoint_period
                        ),
                    )
                    .primary(s.horizon_span, "not a multiple of the waypoint period")
                    .secondary(tf_span, "waypoint period")
                    .help(format!(
                        "use {} s or {} s",
                        n.floor().max(1.0) * s.waypoint_period,
                        n.ceil() * s.waypoint_period
                    )),
                );
                return None;
            }
            if n.round() > 100_000.0 || (n.round() * ratio.round()) > 1e7 {
                self.diags.push(
                    Diagnostic::error(
                        "horizon-mismatch",
                        format!("a horizon of {} s gives too many samples", s.horizon),
                    )
                    .primary(s.horizon_span, "too long")
                    .help("shorten the horizon or lengthen the sample period"),
                );
                return None;
            }
        }
        Some(s)
    }

    fn bad_choice(&mut self, v: &Val, span: Span, what: &str, choices: &[&str]) {
        let mut d = Diagnostic::error("invalid-setting", format!("`{what}` cannot be {}", v.type_name()))
            .primary(span, "not one of the choices");
        if let Val::Symbol(s) = v
            && let Some(c) = closest_name(s, choices.iter().copied())
        {
            d = d.help(format!("did you mean `{c}`?"));
        }
        self.diags
            .push(d.note(format!("`{what}` is one of: {}", choices.join(", "))));
    }

    fn positive_time(&mut self, v: Val, span: Span, what: &str) -> Option<f64> {
        match v {
            Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::TIME) => {
                if v > 0.0 && v.is_finite() {
                    Some(v)
                } else {
                    self.diags.push(
                        Diagnostic::error("invalid-setting", format!("`{what}` must be positive, found {v}"))
                            .primary(span, "not a positive duration"),
                    );
                    None
                }
            }
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        "unit-mismatch",
                        format!("`{what}` must be a time, found {}", other.type_name()),
                    )
                    .primary(span, "expected a time")
                    .help("write e.g. `1 s` or `50 ms`"),
                );
                None
            }
        }
    }

    /// Plan settings may name choices with bare words (`motion = stop_and_go`).
    fn eval_setting(&mut self, env: &Env, e: &ast::Expr) -> Val {
        if let ExprKind::Name(id) = &e.kind
            && self.lookup(env, &id.name).is_none()
        {
            return Val::Symbol(id.name.clone());
        }
        self.eval(env, e)
    }

    // ---------------------------------------------------------------- regions

    fn check_region_in_world(&mut self, shape: &Shape, world: &Aabb, span: Span, world_span: Span) {
        let Some(bb) = bounding_box(shape) else { return };
        let disjoint = (0..3).any(|a| bb.hi[a] <= world.lo[a] || bb.lo[a] >= world.hi[a]);
        if disjoint {
            self.diags.push(
                Diagnostic::error("region-outside-world", "this region lies outside the world")
                    .primary(span, "no point of it is inside the world box")
                    .secondary(world_span, "the world")
                    .help("move the region, or enlarge the world"),
            );
        }
    }

    // ---------------------------------------------------------------- expressions

    fn lookup(&mut self, env: &Env, name: &str) -> Option<Val> {
        if let Some((_, v)) = env.locals.iter().rev().find(|(n, _)| n == name) {
            return Some(v.clone());
        }
        if let Some(g) = self.modules[env.module].globals.get(name).copied() {
            if env.module == 0 {
                self.used.insert(g.item);
            }
            return Some(self.global_value(env.module, g.item));
        }
        if let Some(t) = self.modules[env.module].imports.get(name).copied() {
            return Some(Val::Template(t));
        }
        None
    }

    fn unknown_name(&mut self, env: &Env, id: &ast::Ident) -> Val {
        let declared_in_broken_item = self.broken_items.iter().any(|text| {
            text.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .take(3)
                .any(|w| w == id.name)
        });
        if declared_in_broken_item {
            return Val::Error;
        }
        let mut names: Vec<String> = env.locals.iter().map(|(n, _)| n.clone()).collect();
        names.extend(self.modules[env.module].globals.keys().cloned());
        names.extend(self.modules[env.module].imports.keys().cloned());
        names.extend(BUILTINS.iter().map(|s| s.to_string()));
        let mut d = Diagnostic::error("unknown-name", format!("cannot find `{}` in this scope", id.name))
            .primary(id.span, "not found");
        if let Some(c) = closest_name(&id.name, names.iter().map(String::as_str)) {
            d = d.help(format!("did you mean `{c}`?"));
        } else if stdlib::defines(&id.name).is_some() {
            d = d.help(format!(
                "`{}` is in the standard library: add `use std::{}`",
                id.name,
                stdlib::defines(&id.name).unwrap_or_default()
            ));
        }
        self.err(d)
    }

    fn count_node(&mut self, span: Span) -> bool {
        self.nodes += 1;
        if self.nodes > MAX_FORMULA_NODES {
            if !self.too_large_reported {
                self.too_large_reported = true;
                self.diags.push(
                    Diagnostic::error(
                        "formula-too-large",
                        format!("the elaborated formula has more than {MAX_FORMULA_NODES} nodes"),
                    )
                    .primary(span, "expanding this exceeds the limit")
                    .help("reduce the fleet sizes or the number of quantified pairs"),
                );
            }
            return false;
        }
        true
    }

    fn eval(&mut self, env: &Env, e: &ast::Expr) -> Val {
        if self.too_large_reported {
            return Val::Error;
        }
        match &e.kind {
            ExprKind::Error => Val::Error,
            ExprKind::Number { value, is_int, unit } => match unit {
                None => Val::Num {
                    v: *value,
                    dim: None,
                    int: *is_int,
                },
                Some(u) => match parse_unit(&u.text) {
                    Some((scale, dim)) => Val::Num {
                        v: value * scale,
                        dim: Some(dim),
                        int: false,
                    },
                    None => self.err(
                        Diagnostic::error("unknown-unit", format!("unknown unit `{}`", u.text))
                            .primary(u.span, "not a unit stlc knows")
                            .note(format!("units are: {KNOWN_UNITS}")),
                    ),
                },
            },
            ExprKind::Bool(b) => Val::Bool(*b),
            ExprKind::Name(id) => match self.lookup(env, &id.name) {
                Some(v) => v,
                None => self.unknown_name(env, id),
            },
            ExprKind::Paren(inner) => self.eval(env, inner),
            ExprKind::Tuple(items) => Val::Tuple(items.iter().map(|i| self.eval(env, i)).collect()),
            ExprKind::Range(lo, hi) => {
                let l = self.eval(env, lo);
                let h = self.eval(env, hi);
                match (l, h) {
                    (Val::Num { v: a, dim: da, .. }, Val::Num { v: b, dim: db, .. }) => match unify_dim(da, db) {
                        Ok(dim) => Val::Range { lo: a, hi: b, dim },
                        Err(()) => self.err(self.mismatch(e.span, da, db)),
                    },
                    (Val::Error, _) | (_, Val::Error) => Val::Error,
                    (a, b) => self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!(
                                "a range needs two numbers, found {} and {}",
                                a.type_name(),
                                b.type_name()
                            ),
                        )
                        .primary(e.span, "expected `[lo, hi]` of numbers"),
                    ),
                }
            }
            ExprKind::Unary(op, inner) => {
                let v = self.eval(env, inner);
                match (op, v) {
                    (_, Val::Error) => Val::Error,
                    (UnOp::Neg, Val::Num { v, dim, int }) => Val::Num { v: -v, dim, int },
                    (UnOp::Neg, Val::Lin(l)) => Val::Lin(l.scale(-1.0)),
                    (UnOp::Not, Val::Bool(b)) => Val::Bool(!b),
                    (UnOp::Not, Val::Formula(f)) => {
                        if !self.count_node(e.span) {
                            return Val::Error;
                        }
                        Val::Formula(formula(FormulaKind::Not(Box::new(f)), e.span))
                    }
                    (UnOp::Not, other) => self.expected_formula(&other, inner.span, "`!`"),
                    (UnOp::Neg, other) => self.err(
                        Diagnostic::error("wrong-type", format!("cannot negate {}", other.type_name()))
                            .primary(inner.span, "expected a number or a signal"),
                    ),
                }
            }
            ExprKind::Binary(op, l, r) => self.eval_binary(env, e, *op, l, r),
            ExprKind::In(l, r) => {
                let lv = self.eval(env, l);
                let rv = self.eval(env, r);
                match (lv, rv) {
                    (Val::Error, _) | (_, Val::Error) => Val::Error,
                    (Val::Drone(d), Val::Region(region)) => {
                        if !self.count_node(e.span) {
                            return Val::Error;
                        }
                        Val::Formula(formula(FormulaKind::Pred(Predicate::In { drone: d, region }), e.span))
                    }
                    (Val::Drone(d), Val::Group(g)) => Val::Bool(g.contains(&d)),
                    (Val::Drone(_), other) => self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!("expected a region after `in`, found {}", other.type_name()),
                        )
                        .primary(r.span, "not a region")
                        .help("declare one with `region goal = box(...)`"),
                    ),
                    (other, _) => self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!("expected a drone before `in`, found {}", other.type_name()),
                        )
                        .primary(l.span, "not a drone")
                        .help("quantify over a fleet: `forall d in drones: d in goal`"),
                    ),
                }
            }
            ExprKind::Field(base, field) => {
                let b = self.eval(env, base);
                self.field(b, base.span, field)
            }
            ExprKind::Index(base, idx) => {
                let b = self.eval(env, base);
                let i = self.eval(env, idx);
                match (b, i) {
                    (Val::Error, _) | (_, Val::Error) => Val::Error,
                    (
                        Val::Group(g),
                        Val::Num {
                            v,
                            dim: None,
                            int: true,
                        },
                    ) => {
                        if v >= 0.0 && (v as usize) < g.len() {
                            Val::Drone(g[v as usize])
                        } else {
                            self.err(
                                Diagnostic::error(
                                    "index-out-of-range",
                                    format!("index {v} is out of range for a group of {} drones", g.len()),
                                )
                                .primary(
                                    idx.span,
                                    format!("valid indices are 0 to {}", g.len().saturating_sub(1)),
                                ),
                            )
                        }
                    }
                    (Val::Group(_), other) => self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!("a drone index must be an integer, found {}", describe(&other)),
                        )
                        .primary(idx.span, "expected an integer"),
                    ),
                    (other, _) => self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!("only fleets and groups can be indexed, found {}", other.type_name()),
                        )
                        .primary(base.span, "not a fleet or group"),
                    ),
                }
            }
            ExprKind::Call(name, args) => self.eval_call(env, e, name, args),
            ExprKind::Temporal(op, interval, body) => {
                let iv = self.interval(env, interval);
                let b = self.eval(env, body);
                let bf = self.as_formula(b, body.span, "a temporal operator");
                let (Some(iv), Some(bf)) = (iv, bf) else {
                    return Val::Error;
                };
                if !self.count_node(e.span) {
                    return Val::Error;
                }
                let kind = match op {
                    TemporalOp::Always => FormulaKind::Always(iv, Box::new(bf)),
                    TemporalOp::Eventually => FormulaKind::Eventually(iv, Box::new(bf)),
                };
                Val::Formula(formula(kind, e.span))
            }
            ExprKind::Until(l, interval, r) => {
                let lv = self.eval(env, l);
                let iv = self.interval(env, interval);
                let rv = self.eval(env, r);
                let lf = self.as_formula(lv, l.span, "`until`");
                let rf = self.as_formula(rv, r.span, "`until`");
                let (Some(iv), Some(lf), Some(rf)) = (iv, lf, rf) else {
                    return Val::Error;
                };
                if !self.count_node(e.span) {
                    return Val::Error;
                }
                Val::Formula(formula(FormulaKind::Until(iv, Box::new(lf), Box::new(rf)), e.span))
            }
            ExprKind::Quant {
                q,
                vars,
                domain,
                filter,
                body,
            } => self.eval_quant(env, e, *q, vars, domain, filter.as_deref(), body),
        }
    }

    fn mismatch(&self, span: Span, a: Option<Dimension>, b: Option<Dimension>) -> Diagnostic {
        let name = |d: Option<Dimension>| d.map_or("a number".to_string(), |d| d.to_string());
        Diagnostic::error(
            "unit-mismatch",
            format!("mismatched units: {} and {}", name(a), name(b)),
        )
        .primary(span, "these quantities cannot be combined")
        .help("write both sides in compatible units")
    }

    fn expected_formula(&mut self, v: &Val, span: Span, ctx: &str) -> Val {
        self.err(
            Diagnostic::error("wrong-type", format!("{ctx} needs a formula, found {}", v.type_name()))
                .primary(span, "not a formula")
                .help("formulas are comparisons (`d.z >= 1 m`), region tests (`d in goal`) and their combinations"),
        )
    }

    /// Converts a formula-like value into a formula (`true`/`false` become constants).
    fn as_formula(&mut self, v: Val, span: Span, ctx: &str) -> Option<Formula> {
        match v {
            Val::Formula(f) => Some(f),
            Val::Bool(true) => Some(formula(FormulaKind::True, span)),
            Val::Bool(false) => Some(formula(FormulaKind::False, span)),
            Val::Error => None,
            other => {
                self.expected_formula(&other, span, ctx);
                None
            }
        }
    }

    fn interval(&mut self, env: &Env, iv: &ast::Interval) -> Option<Interval> {
        let lo = self.eval(env, &iv.lo);
        let hi = self.eval(env, &iv.hi);
        let time = |cx: &mut Self, v: Val, span: Span| -> Option<f64> {
            match v {
                Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::TIME) => {
                    if v.is_finite() {
                        Some(v)
                    } else {
                        cx.diags.push(
                            Diagnostic::error("unbounded-interval", "interval bounds must be finite")
                                .primary(span, "not finite"),
                        );
                        None
                    }
                }
                Val::Error => None,
                other => {
                    cx.diags.push(
                        Diagnostic::error(
                            "unit-mismatch",
                            format!("interval bounds are times, found {}", other.type_name()),
                        )
                        .primary(span, "expected a time")
                        .help("write seconds (`[0, 5]`, `[0, 5 s]`) or milliseconds (`[0, 500 ms]`)"),
                    );
                    None
                }
            }
        };
        let lo_v = time(self, lo, iv.lo.span);
        let hi_v = time(self, hi, iv.hi.span);
        let (lo_v, hi_v) = (lo_v?, hi_v?);
        if lo_v < 0.0 {
            self.diags.push(
                Diagnostic::error(
                    "negative-interval",
                    format!("the interval starts at {lo_v} s, before now"),
                )
                .primary(iv.lo.span, "must be at least 0")
                .help("STL intervals look forward from the current time: use `[0, ...]`"),
            );
            return None;
        }
        if hi_v < lo_v {
            self.diags.push(
                Diagnostic::error(
                    "inverted-interval",
                    format!("the interval ends ({hi_v} s) before it starts ({lo_v} s)"),
                )
                .primary(iv.span, "inverted interval")
                .help(format!("did you mean `[{}, {}]`?", fmt_num(hi_v), fmt_num(lo_v))),
            );
            return None;
        }
        if hi_v == lo_v {
            self.diags.push(
                Diagnostic::error(
                    "empty-interval",
                    format!("the interval [{lo_v}, {hi_v}] is a single instant"),
                )
                .primary(iv.span, "has no length")
                .help("temporal operators need a non-singleton interval `[a, b]` with a < b"),
            );
            return None;
        }
        Some(Interval {
            lo: lo_v,
            hi: hi_v,
            lo_open: iv.lo_open,
            hi_open: iv.hi_open,
            span: iv.span,
        })
    }

    fn field(&mut self, b: Val, span: Span, field: &ast::Ident) -> Val {
        let axis = |c: char| match c {
            'x' => Some(0u8),
            'y' => Some(1),
            'z' => Some(2),
            _ => None,
        };
        match b {
            Val::Error => Val::Error,
            Val::Drone(d) => {
                let f = field.name.as_str();
                let pos = |a: u8| {
                    Val::Lin(Lin::term(
                        Term::Signal(Signal {
                            drone: d,
                            kind: SignalKind::Pos(a),
                        }),
                        Dimension::LENGTH,
                    ))
                };
                let vel = |a: u8| {
                    Val::Lin(Lin::term(
                        Term::Signal(Signal {
                            drone: d,
                            kind: SignalKind::Vel(a),
                        }),
                        Dimension::SPEED,
                    ))
                };
                match f {
                    "x" | "y" | "z" => pos(axis(f.chars().next().unwrap_or('x')).unwrap_or(0)),
                    "vx" | "vy" | "vz" => vel(axis(f.chars().nth(1).unwrap_or('x')).unwrap_or(0)),
                    "pos" => Val::Tuple((0..3).map(pos).collect()),
                    "vel" => Val::Tuple((0..3).map(vel).collect()),
                    _ => {
                        let mut d = Diagnostic::error("unknown-field", format!("drones have no signal `{f}`"))
                            .primary(field.span, "unknown signal");
                        if let Some(c) = closest_name(f, DRONE_FIELDS.iter().copied()) {
                            d = d.help(format!("did you mean `{c}`?"));
                        }
                        self.err(d.note(format!("drone signals are: {}", DRONE_FIELDS.join(", "))))
                    }
                }
            }
            Val::Tuple(items) if items.len() == 3 => match field.name.as_str() {
                "x" => items[0].clone(),
                "y" => items[1].clone(),
                "z" => items[2].clone(),
                other => self.err(
                    Diagnostic::error("unknown-field", format!("points have no component `{other}`"))
                        .primary(field.span, "expected x, y or z"),
                ),
            },
            other => self.err(
                Diagnostic::error(
                    "unknown-field",
                    format!("{} has no field `{}`", other.type_name(), field.name),
                )
                .primary(span.to(field.span), "fields exist on drones (`d.x`, `d.vz`) and points"),
            ),
        }
    }

    fn eval_binary(&mut self, env: &Env, e: &ast::Expr, op: BinOp, l: &ast::Expr, r: &ast::Expr) -> Val {
        // Flatten chains of the same logical operator iteratively: long `&&` chains are common
        // in generated missions and must not recurse once per operand.
        if matches!(op, BinOp::And | BinOp::Or) {
            let mut operands = Vec::new();
            let mut stack = vec![r, l];
            while let Some(x) = stack.pop() {
                match &x.kind {
                    ExprKind::Binary(o, a, b) if *o == op => {
                        stack.push(b);
                        stack.push(a);
                    }
                    _ => operands.push(x),
                }
            }
            let mut bools = Vec::new();
            let mut forms = Vec::new();
            let mut failed = false;
            for x in operands {
                match self.eval(env, x) {
                    Val::Bool(b) => bools.push(b),
                    Val::Formula(f) => forms.push(f),
                    Val::Error => failed = true,
                    other => {
                        self.expected_formula(&other, x.span, &format!("`{}`", op.as_str()));
                        failed = true;
                    }
                }
            }
            if failed {
                return Val::Error;
            }
            let is_and = op == BinOp::And;
            if forms.is_empty() {
                return Val::Bool(if is_and {
                    bools.iter().all(|b| *b)
                } else {
                    bools.iter().any(|b| *b)
                });
            }
            for b in bools {
                forms.push(formula(if b { FormulaKind::True } else { FormulaKind::False }, e.span));
            }
            if !self.count_node(e.span) {
                return Val::Error;
            }
            return Val::Formula(formula(
                if is_and {
                    FormulaKind::And(forms)
                } else {
                    FormulaKind::Or(forms)
                },
                e.span,
            ));
        }
        let lv = self.eval(env, l);
        let rv = self.eval(env, r);
        if matches!(lv, Val::Error) || matches!(rv, Val::Error) {
            return Val::Error;
        }
        match op {
            BinOp::Implies => match (lv, rv) {
                (Val::Bool(a), Val::Bool(b)) => Val::Bool(!a || b),
                (a, b) => {
                    let af = self.as_formula(a, l.span, "`->`");
                    let bf = self.as_formula(b, r.span, "`->`");
                    let (Some(af), Some(bf)) = (af, bf) else {
                        return Val::Error;
                    };
                    if !self.count_node(e.span) {
                        return Val::Error;
                    }
                    Val::Formula(formula(FormulaKind::Implies(Box::new(af), Box::new(bf)), e.span))
                }
            },
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => self.arith(e, op, lv, l.span, rv, r.span),
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => {
                self.compare(e, op, lv, l.span, rv, r.span)
            }
            BinOp::And | BinOp::Or => unreachable!("handled above"),
        }
    }

    fn arith(&mut self, e: &ast::Expr, op: BinOp, lv: Val, ls: Span, rv: Val, rs: Span) -> Val {
        use Val::*;
        match (op, lv, rv) {
            (BinOp::Add | BinOp::Sub, Num { v: a, dim: da, int: ia }, Num { v: b, dim: db, int: ib }) => {
                match unify_dim(da, db) {
                    Ok(dim) => Num {
                        v: if op == BinOp::Add { a + b } else { a - b },
                        dim,
                        int: ia && ib,
                    },
                    Err(()) => self.err(self.mismatch(e.span, da, db)),
                }
            }
            (BinOp::Mul, Num { v: a, dim: da, int: ia }, Num { v: b, dim: db, int: ib }) => Num {
                v: a * b,
                dim: mul_dim(da, db),
                int: ia && ib,
            },
            (BinOp::Div, Num { v: a, dim: da, int: ia }, Num { v: b, dim: db, int: ib }) => {
                if b == 0.0 {
                    return self
                        .err(Diagnostic::error("division-by-zero", "division by zero").primary(rs, "this is zero"));
                }
                let q = a / b;
                let dim = match (da, db) {
                    (None, None) => None,
                    (a, b) => Some(a.unwrap_or(Dimension::NONE).per(b.unwrap_or(Dimension::NONE))),
                };
                Num {
                    v: q,
                    dim,
                    int: ia && ib && q.fract() == 0.0,
                }
            }
            (BinOp::Add | BinOp::Sub, Lin(a), Lin(b)) => {
                if a.dim != b.dim {
                    return self.err(self.mismatch(e.span, Some(a.dim), Some(b.dim)));
                }
                Lin(a.add_scaled(&b, if op == BinOp::Add { 1.0 } else { -1.0 }))
            }
            (BinOp::Add | BinOp::Sub, Lin(a), Num { v, dim, .. }) => {
                if dim.is_some_and(|d| d != a.dim) {
                    return self.err(self.mismatch(e.span, Some(a.dim), dim));
                }
                let mut a = a;
                a.constant += if op == BinOp::Add { v } else { -v };
                Lin(a)
            }
            (BinOp::Add | BinOp::Sub, Num { v, dim, .. }, Lin(b)) => {
                if dim.is_some_and(|d| d != b.dim) {
                    return self.err(self.mismatch(e.span, dim, Some(b.dim)));
                }
                let mut b = if op == BinOp::Sub { b.scale(-1.0) } else { b };
                b.constant += v;
                Lin(b)
            }
            (BinOp::Mul, Lin(a), Num { v, dim, .. }) | (BinOp::Mul, Num { v, dim, .. }, Lin(a)) => {
                let d = a.dim.times(dim.unwrap_or(Dimension::NONE));
                let mut s = a.scale(v);
                s.dim = d;
                Lin(s)
            }
            (BinOp::Div, Lin(a), Num { v, dim, .. }) => {
                if v == 0.0 {
                    return self
                        .err(Diagnostic::error("division-by-zero", "division by zero").primary(rs, "this is zero"));
                }
                let d = a.dim.per(dim.unwrap_or(Dimension::NONE));
                let mut s = a.scale(1.0 / v);
                s.dim = d;
                Lin(s)
            }
            (BinOp::Mul | BinOp::Div, Lin(_), Lin(_)) | (BinOp::Div, Num { .. }, Lin(_)) => self.err(
                Diagnostic::error("nonlinear-signal", "signals can only be combined affinely")
                    .primary(e.span, "this product of signals is not affine")
                    .help("predicates are affine in positions and velocities; use `dist(a, b)` for distances"),
            ),
            (BinOp::Add, Group(a), Group(b)) => {
                let mut g = a;
                for d in b {
                    if !g.contains(&d) {
                        g.push(d);
                    }
                }
                Group(g)
            }
            (BinOp::Add, Group(a), Drone(d)) | (BinOp::Add, Drone(d), Group(a)) => {
                let mut g = a;
                if !g.contains(&d) {
                    g.push(d);
                }
                Group(g)
            }
            (BinOp::Add, Drone(a), Drone(b)) => Group(if a == b { vec![a] } else { vec![a, b] }),
            (BinOp::Sub, Group(a), Group(b)) => Group(a.into_iter().filter(|d| !b.contains(d)).collect()),
            (BinOp::Sub, Group(a), Drone(d)) => Group(a.into_iter().filter(|x| *x != d).collect()),
            (BinOp::Add | BinOp::Sub, Tuple(a), Tuple(b)) if a.len() == b.len() => {
                let mut out = Vec::new();
                for (x, y) in a.into_iter().zip(b) {
                    out.push(self.arith(e, op, x, ls, y, rs));
                }
                Tuple(out)
            }
            (_, a, b) => self.err(
                Diagnostic::error(
                    "wrong-type",
                    format!(
                        "cannot apply `{}` to {} and {}",
                        op.as_str(),
                        a.type_name(),
                        b.type_name()
                    ),
                )
                .primary(e.span, "unsupported operands")
                .secondary(ls, a.type_name())
                .secondary(rs, b.type_name()),
            ),
        }
    }

    fn compare(&mut self, e: &ast::Expr, op: BinOp, lv: Val, ls: Span, rv: Val, rs: Span) -> Val {
        use Val::*;
        let ge = matches!(op, BinOp::Gt | BinOp::Ge);
        let le = matches!(op, BinOp::Lt | BinOp::Le);
        match (lv, rv) {
            (Num { v: a, dim: da, .. }, Num { v: b, dim: db, .. }) => {
                if unify_dim(da, db).is_err() {
                    return self.err(self.mismatch(e.span, da, db));
                }
                Bool(cmp_f64(op, a, b))
            }
            (Drone(a), Drone(b)) => Bool(cmp_f64(op, a as f64, b as f64)),
            (Bool(a), Bool(b)) if matches!(op, BinOp::Eq | BinOp::Ne) => Bool((a == b) == (op == BinOp::Eq)),
            (a, b)
                if (ge || le)
                    && (matches!(a, Lin(_)) || matches!(b, Lin(_)))
                    && matches!(a, Num { .. } | Lin(_))
                    && matches!(b, Num { .. } | Lin(_)) =>
            {
                let dim = match (&a, &b) {
                    (Lin(x), _) | (_, Lin(x)) => x.dim,
                    _ => Dimension::NONE,
                };
                let (a, b) = match (lin_of(a, dim), lin_of(b, dim)) {
                    (Ok(a), Ok(b)) => (a, b),
                    (Err(d), _) | (_, Err(d)) => return self.err(self.mismatch(e.span, Some(dim), d)),
                };
                // Normalise `lhs op rhs` to `expr >= 0`.
                let diff = if ge {
                    a.add_scaled(&b, -1.0)
                } else {
                    b.add_scaled(&a, -1.0)
                };
                self.affine_pred(e.span, diff)
            }
            (a @ (Dist { .. } | Num { .. }), b @ (Dist { .. } | Num { .. }))
                if (ge || le) && (matches!(a, Dist { .. }) != matches!(b, Dist { .. })) =>
            {
                let dist_on_left = matches!(a, Dist { .. });
                let (Dist { drone, target }, Num { v, dim, .. }) = (if dist_on_left { (a, b) } else { (b, a) }) else {
                    unreachable!()
                };
                if dim.is_some_and(|d| d != Dimension::LENGTH) {
                    return self.err(self.mismatch(e.span, Some(Dimension::LENGTH), dim));
                }
                let at_least = ge == dist_on_left;
                if v < 0.0 {
                    return self.err(
                        Diagnostic::error(
                            "invalid-bound",
                            format!("a distance bound must not be negative, found {v}"),
                        )
                        .primary(if dist_on_left { rs } else { ls }, "negative distance"),
                    );
                }
                if !self.count_node(e.span) {
                    return Val::Error;
                }
                Formula(formula(
                    FormulaKind::Pred(Predicate::Dist {
                        drone,
                        target,
                        op: if at_least { DistOp::AtLeast } else { DistOp::AtMost },
                        bound: v,
                    }),
                    e.span,
                ))
            }
            (Lin(_), _) | (_, Lin(_)) | (Dist { .. }, _) | (_, Dist { .. }) if matches!(op, BinOp::Eq | BinOp::Ne) => {
                self.err(
                    Diagnostic::error(
                        "equality-on-signal",
                        format!("`{}` on a signal has no useful robustness", op.as_str()),
                    )
                    .primary(e.span, "signals are compared with `<=`, `>=`, `<` or `>`")
                    .help("to stay near a value, bound it on both sides: `x >= a && x <= b`"),
                )
            }
            (a, b) => self.err(
                Diagnostic::error(
                    "wrong-type",
                    format!("cannot compare {} with {}", a.type_name(), b.type_name()),
                )
                .primary(e.span, format!("unsupported comparison `{}`", op.as_str()))
                .secondary(ls, a.type_name())
                .secondary(rs, b.type_name()),
            ),
        }
    }

    /// Builds an affine predicate, or a half-space when the terms are polytope coordinates.
    fn affine_pred(&mut self, span: Span, diff: Lin) -> Val {
        let coords = diff.terms.iter().any(|(t, _)| matches!(t, Term::Coord(_)));
        let signals = diff.terms.iter().any(|(t, _)| matches!(t, Term::Signal(_)));
        if coords && signals {
            return self.err(
                Diagnostic::error("wrong-type", "a half-space cannot mention drone signals")
                    .primary(span, "mixes coordinates and signals"),
            );
        }
        if coords {
            // diff = c·p + b ≥ 0  ⇔  (−c)·p ≤ b
            let mut normal = [0.0; 3];
            for (t, v) in &diff.terms {
                if let Term::Coord(a) = t {
                    normal[*a as usize] = -v;
                }
            }
            return Val::HalfSpace {
                normal,
                offset: diff.constant,
            };
        }
        if diff.terms.is_empty() {
            return Val::Bool(diff.constant >= 0.0);
        }
        let Some(dim) = diff.dim.known() else {
            return self.err(
                Diagnostic::error("unit-mismatch", format!("a predicate in {} is not supported", diff.dim))
                    .primary(span, "expected lengths or speeds"),
            );
        };
        if !self.count_node(span) {
            return Val::Error;
        }
        let terms = diff
            .terms
            .iter()
            .filter_map(|(t, v)| match t {
                Term::Signal(s) => Some((*s, *v)),
                Term::Coord(_) => None,
            })
            .collect();
        Val::Formula(formula(
            FormulaKind::Pred(Predicate::Affine(Affine {
                terms,
                constant: diff.constant,
                dim,
            })),
            span,
        ))
    }

    fn eval_call(&mut self, env: &Env, e: &ast::Expr, name: &ast::Ident, args: &[ast::Arg]) -> Val {
        if args.iter().any(|a| matches!(a.value.kind, ExprKind::Error)) {
            return Val::Error;
        }
        if let Some(v) = self.lookup(env, &name.name) {
            return match v {
                Val::Template(t) => self.expand(env, e, name, t, args),
                Val::Error => Val::Error,
                other => self.err(
                    Diagnostic::error(
                        "not-callable",
                        format!("`{}` is {}, not a template", name.name, other.type_name()),
                    )
                    .primary(name.span, "cannot be called"),
                ),
            };
        }
        match name.name.as_str() {
            "box" => self.builtin_box(env, e, args),
            "ball" => self.builtin_ball(env, e, args),
            "polytope" => self.builtin_polytope(env, e, args),
            "dist" => self.builtin_dist(env, e, args),
            "sound" | "lse" => {
                let kind = if name.name == "sound" {
                    SmoothingKind::Sound
                } else {
                    SmoothingKind::LogSumExp
                };
                let mut k = None;
                for a in args {
                    if a.name.as_ref().is_some_and(|n| n.name != "k") {
                        let n = a.name.as_ref().map(|n| n.name.clone()).unwrap_or_default();
                        return self.err(
                            Diagnostic::error("unknown-argument", format!("`{}` takes only `k`, not `{n}`", name.name))
                                .primary(a.span, "unknown argument"),
                        );
                    }
                    match self.eval(env, &a.value) {
                        Val::Num { v, dim: None, .. } if v > 0.0 && v <= 1e4 => k = Some(v),
                        Val::Error => return Val::Error,
                        other => {
                            return self.err(
                                Diagnostic::error(
                                    "invalid-setting",
                                    format!(
                                        "the sharpness k must be a number in (0, 10000], found {}",
                                        describe(&other)
                                    ),
                                )
                                .primary(a.value.span, "invalid sharpness")
                                .help("typical values are 20 to 500"),
                            );
                        }
                    }
                }
                if args.len() > 1 {
                    return self.err(
                        Diagnostic::error("wrong-arity", format!("`{}` takes one argument", name.name))
                            .primary(e.span, "too many arguments"),
                    );
                }
                Val::Smoothing(Smoothing { kind, k })
            }
            _ => self.unknown_name(env, name),
        }
    }

    fn named_args<'a>(
        &mut self,
        call: &str,
        e: &ast::Expr,
        args: &'a [ast::Arg],
        allowed: &[&str],
    ) -> Option<HashMap<String, &'a ast::Arg>> {
        let mut out = HashMap::new();
        for a in args {
            let Some(n) = &a.name else {
                self.diags.push(
                    Diagnostic::error("wrong-arity", format!("`{call}` takes named arguments"))
                        .primary(a.span, "name this argument")
                        .help(format!("`{call}` takes: {}", allowed.join(", "))),
                );
                return None;
            };
            if !allowed.contains(&n.name.as_str()) {
                let mut d = Diagnostic::error("unknown-argument", format!("`{call}` has no argument `{}`", n.name))
                    .primary(n.span, "unknown argument");
                if let Some(c) = closest_name(&n.name, allowed.iter().copied()) {
                    d = d.help(format!("did you mean `{c}`?"));
                }
                self.diags
                    .push(d.note(format!("`{call}` takes: {}", allowed.join(", "))));
                return None;
            }
            if out.insert(n.name.clone(), a).is_some() {
                self.diags.push(
                    Diagnostic::error("duplicate-argument", format!("argument `{}` is given twice", n.name))
                        .primary(a.span, "given again here"),
                );
                return None;
            }
        }
        let _ = e;
        Some(out)
    }

    fn length_range(&mut self, env: &Env, a: &ast::Arg) -> Option<(f64, f64)> {
        match self.eval(env, &a.value) {
            Val::Range { lo, hi, dim } if dim.is_none() || dim == Some(Dimension::LENGTH) => {
                if hi < lo {
                    self.diags.push(
                        Diagnostic::error("inverted-range", format!("the range [{lo}, {hi}] is inverted"))
                            .primary(a.value.span, "lower bound above upper bound")
                            .help(format!("did you mean `[{}, {}]`?", fmt_num(hi), fmt_num(lo))),
                    );
                    return None;
                }
                Some((lo, hi))
            }
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        "wrong-type",
                        format!("expected a range of lengths, found {}", other.type_name()),
                    )
                    .primary(a.value.span, "expected `[lo, hi]` in metres"),
                );
                None
            }
        }
    }

    fn builtin_box(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let named = match self.named_args("box", e, args, &["x", "y", "z", "center", "half", "lo", "hi"]) {
            Some(n) => n,
            None => return Val::Error,
        };
        let has = |k: &str| named.contains_key(k);
        let (lo, hi) = if has("x") || has("y") || has("z") {
            if has("center") || has("half") || has("lo") || has("hi") {
                return self.err(
                    Diagnostic::error("wrong-arity", "mix of box forms")
                        .primary(e.span, "use either x/y/z ranges, center/half, or lo/hi"),
                );
            }
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for (a, k) in ["x", "y", "z"].iter().enumerate() {
                let Some(arg) = named.get(*k) else {
                    return self.err(
                        Diagnostic::error("missing-argument", format!("`box` needs a `{k}` range"))
                            .primary(e.span, format!("`{k}` missing"))
                            .help("write `box(x: [..], y: [..], z: [..])`"),
                    );
                };
                let Some((l, h)) = self.length_range(env, arg) else {
                    return Val::Error;
                };
                lo[a] = l;
                hi[a] = h;
            }
            (lo, hi)
        } else if has("center") || has("half") {
            let (Some(c), Some(h)) = (named.get("center"), named.get("half")) else {
                return self.err(
                    Diagnostic::error("missing-argument", "`box(center: ..)` needs both `center` and `half`")
                        .primary(e.span, "incomplete box"),
                );
            };
            let cv = self.eval(env, &c.value);
            let Some(center) = self.as_point(cv, c.value.span, "a box centre") else {
                return Val::Error;
            };
            let hv = self.eval(env, &h.value);
            let half = match hv {
                Val::Tuple(_) => match self.as_point(hv, h.value.span, "box half-widths") {
                    Some(p) => p,
                    None => return Val::Error,
                },
                Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::LENGTH) => [v; 3],
                Val::Error => return Val::Error,
                other => {
                    return self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!("a half-width is a length, found {}", other.type_name()),
                        )
                        .primary(h.value.span, "expected a length"),
                    );
                }
            };
            if half.iter().any(|h| *h < 0.0) {
                return self.err(
                    Diagnostic::error("inverted-range", "a half-width is negative")
                        .primary(h.value.span, "must be positive"),
                );
            }
            (
                [center[0] - half[0], center[1] - half[1], center[2] - half[2]],
                [center[0] + half[0], center[1] + half[1], center[2] + half[2]],
            )
        } else if has("lo") || has("hi") {
            let (Some(l), Some(h)) = (named.get("lo"), named.get("hi")) else {
                return self.err(
                    Diagnostic::error("missing-argument", "`box(lo: .., hi: ..)` needs both corners")
                        .primary(e.span, "incomplete box"),
                );
            };
            let lv = self.eval(env, &l.value);
            let hv = self.eval(env, &h.value);
            let (Some(lo), Some(hi)) = (
                self.as_point(lv, l.value.span, "a corner"),
                self.as_point(hv, h.value.span, "a corner"),
            ) else {
                return Val::Error;
            };
            if (0..3).any(|a| hi[a] < lo[a]) {
                return self.err(
                    Diagnostic::error("inverted-range", "the box's `hi` corner is below its `lo` corner")
                        .primary(e.span, "inverted box"),
                );
            }
            (lo, hi)
        } else {
            return self.err(
                Diagnostic::error("missing-argument", "`box` needs its extent")
                    .primary(e.span, "no arguments")
                    .help("write `box(x: [..], y: [..], z: [..])` or `box(center: (..), half: ..)`"),
            );
        };
        if (0..3).any(|a| hi[a] <= lo[a]) {
            let axis = (0..3).find(|a| hi[*a] <= lo[*a]).unwrap_or(0);
            return self.err(
                Diagnostic::error("empty-region", "this box has zero volume")
                    .primary(e.span, format!("its {} extent is empty", ["x", "y", "z"][axis]))
                    .help("a region needs a positive extent on every axis"),
            );
        }
        Val::Region(Region {
            name: None,
            shape: Shape::Box(Aabb { lo, hi }),
        })
    }

    fn builtin_ball(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let Some(named) = self.named_args("ball", e, args, &["center", "radius"]) else {
            return Val::Error;
        };
        let (Some(c), Some(r)) = (named.get("center"), named.get("radius")) else {
            return self.err(
                Diagnostic::error("missing-argument", "`ball` needs `center` and `radius`")
                    .primary(e.span, "incomplete ball")
                    .help("write `ball(center: (0, 0, 1), radius: 0.5 m)`"),
            );
        };
        let cv = self.eval(env, &c.value);
        let Some(center) = self.as_point(cv, c.value.span, "a ball centre") else {
            return Val::Error;
        };
        match self.eval(env, &r.value) {
            Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::LENGTH) => {
                if v <= 0.0 || !v.is_finite() {
                    return self.err(
                        Diagnostic::error("empty-region", format!("a ball of radius {v} has no volume"))
                            .primary(r.value.span, "radius must be positive"),
                    );
                }
                Val::Region(Region {
                    name: None,
                    shape: Shape::Ball { center, radius: v },
                })
            }
            Val::Error => Val::Error,
            other => self.err(
                Diagnostic::error(
                    "unit-mismatch",
                    format!("a radius is a length, found {}", other.type_name()),
                )
                .primary(r.value.span, "expected a length"),
            ),
        }
    }

    fn builtin_polytope(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let mut inner = env.clone();
        for (a, n) in ["x", "y", "z"].iter().enumerate() {
            inner = inner.with(n, Val::Lin(Lin::term(Term::Coord(a as u8), Dimension::LENGTH)));
        }
        let mut normals = Vec::new();
        let mut offsets = Vec::new();
        for a in args {
            if let Some(n) = &a.name {
                return self.err(
                    Diagnostic::error("unknown-argument", "`polytope` takes inequalities, not named arguments")
                        .primary(n.span, "unexpected name"),
                );
            }
            match self.eval(&inner, &a.value) {
                Val::HalfSpace { normal, offset } => {
                    if normal.iter().all(|c| *c == 0.0) {
                        return self.err(
                            Diagnostic::error("wrong-type", "this inequality does not mention x, y or z")
                                .primary(a.value.span, "not a half-space"),
                        );
                    }
                    normals.push(normal);
                    offsets.push(offset);
                }
                Val::Error => return Val::Error,
                other => {
                    return self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!(
                                "`polytope` takes linear inequalities in x, y, z, found {}",
                                other.type_name()
                            ),
                        )
                        .primary(a.value.span, "expected e.g. `x + y <= 1`"),
                    );
                }
            }
        }
        if normals.is_empty() {
            return self.err(
                Diagnostic::error("missing-argument", "`polytope` needs at least one inequality")
                    .primary(e.span, "e.g. `polytope(x + y <= 1, z <= 2)`"),
            );
        }
        Val::Region(Region {
            name: None,
            shape: Shape::Polytope { normals, offsets },
        })
    }

    fn builtin_dist(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        if args.len() != 2 || args.iter().any(|a| a.name.is_some()) {
            return self.err(
                Diagnostic::error(
                    "wrong-arity",
                    format!("`dist` takes two arguments, found {}", args.len()),
                )
                .primary(e.span, "expected `dist(drone, drone)` or `dist(drone, point)`"),
            );
        }
        let a = self.eval(env, &args[0].value);
        let b = self.eval(env, &args[1].value);
        match (a, b) {
            (Val::Error, _) | (_, Val::Error) => Val::Error,
            (Val::Drone(d), Val::Drone(o)) if d == o => self.err(
                Diagnostic::error(
                    "self-distance",
                    format!("`dist` of `{}` to itself is always 0", self.drones[d].name),
                )
                .primary(e.span, "both arguments are the same drone")
                .help("pair quantifiers range over distinct drones: `forall d, e in drones, d < e: ...`"),
            ),
            (Val::Drone(d), Val::Drone(o)) => Val::Dist {
                drone: d,
                target: DistTarget::Drone(o),
            },
            (Val::Drone(d), p @ Val::Tuple(_)) | (p @ Val::Tuple(_), Val::Drone(d)) => {
                match self.as_point(p, args[1].value.span, "a point") {
                    Some(pt) => Val::Dist {
                        drone: d,
                        target: DistTarget::Point(pt),
                    },
                    None => Val::Error,
                }
            }
            (a, b) => self.err(
                Diagnostic::error(
                    "wrong-type",
                    format!(
                        "`dist` measures drones and points, found {} and {}",
                        a.type_name(),
                        b.type_name()
                    ),
                )
                .primary(e.span, "expected `dist(drone, drone)` or `dist(drone, point)`"),
            ),
        }
    }

    fn as_point(&mut self, v: Val, span: Span, what: &str) -> Option<[f64; 3]> {
        match v {
            Val::Tuple(items) if items.len() == 3 => {
                let mut out = [0.0; 3];
                for (a, it) in items.into_iter().enumerate() {
                    match it {
                        Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::LENGTH) => out[a] = v,
                        Val::Error => return None,
                        other => {
                            self.diags.push(
                                Diagnostic::error(
                                    "unit-mismatch",
                                    format!("{what} has coordinates in metres, found {}", other.type_name()),
                                )
                                .primary(span, "expected lengths"),
                            );
                            return None;
                        }
                    }
                }
                Some(out)
            }
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        "wrong-type",
                        format!("{what} is a point `(x, y, z)`, found {}", other.type_name()),
                    )
                    .primary(span, "expected `(x, y, z)`"),
                );
                None
            }
        }
    }

    fn expand(&mut self, env: &Env, e: &ast::Expr, name: &ast::Ident, t: TemplateRef, args: &[ast::Arg]) -> Val {
        let ast = self.modules[t.module].ast.clone();
        let ItemKind::Def {
            name: dname,
            params,
            body,
        } = &ast.items[t.item].kind
        else {
            return Val::Error;
        };
        if self.template_stack.contains(&t) {
            return self.err(
                Diagnostic::error(
                    "recursive-template",
                    format!("template `{}` expands into itself", dname.name),
                )
                .primary(name.span, "recursive call")
                .secondary(dname.span, "template defined here")
                .help("templates are expanded at compile time and cannot recurse"),
            );
        }
        if self.template_stack.len() >= MAX_TEMPLATE_DEPTH {
            return self.err(
                Diagnostic::error("recursive-template", "templates are nested too deeply")
                    .primary(name.span, format!("more than {MAX_TEMPLATE_DEPTH} nested expansions")),
            );
        }
        if args.len() != params.len() {
            let sig: Vec<String> = params
                .iter()
                .map(|p| format!("{}: {}", p.name.name, p.ty.name))
                .collect();
            return self.err(
                Diagnostic::error(
                    "wrong-arity",
                    format!(
                        "`{}` takes {} arguments, found {}",
                        dname.name,
                        params.len(),
                        args.len()
                    ),
                )
                .primary(e.span, "wrong number of arguments")
                .secondary(dname.span, format!("defined as `{}({})`", dname.name, sig.join(", "))),
            );
        }
        let mut inner = Env {
            module: t.module,
            locals: vec![],
        };
        let mut bound: Vec<Option<Val>> = vec![None; params.len()];
        let mut shown: Vec<String> = Vec::with_capacity(args.len());
        for (i, a) in args.iter().enumerate() {
            let slot = match &a.name {
                None => i,
                Some(n) => match params.iter().position(|p| p.name.name == n.name) {
                    Some(p) => p,
                    None => {
                        return self.err(
                            Diagnostic::error(
                                "unknown-argument",
                                format!("`{}` has no parameter `{}`", dname.name, n.name),
                            )
                            .primary(n.span, "unknown parameter")
                            .secondary(dname.span, "template defined here"),
                        );
                    }
                },
            };
            let v = self.eval(env, &a.value);
            if matches!(v, Val::Error) {
                return Val::Error;
            }
            let text = match &v {
                Val::Drone(d) => self.drones.get(*d).map(|d| d.name.clone()),
                _ => None,
            };
            let text = text.unwrap_or_else(|| self.sources.snippet(a.value.span).to_string());
            shown.push(match &a.name {
                Some(n) => format!("{}: {text}", n.name),
                None => text,
            });
            let p = &params[slot];
            match coerce_arg(&v, &p.ty.name) {
                Ok(v) => bound[slot] = Some(v),
                Err(None) => {
                    return self.err(
                        Diagnostic::error("unknown-type", format!("unknown parameter type `{}`", p.ty.name))
                            .primary(p.ty.span, "not a type")
                            .note("template parameter types are: drone, group, region, time, length, speed, acceleration, int, real, formula, point"),
                    );
                }
                Err(Some(expected)) => {
                    return self.err(
                        Diagnostic::error(
                            "wrong-type",
                            format!(
                                "argument `{}` of `{}` must be {expected}, found {}",
                                p.name.name,
                                dname.name,
                                v.type_name()
                            ),
                        )
                        .primary(a.value.span, format!("expected {expected}"))
                        .secondary(p.span, "parameter declared here"),
                    );
                }
            }
        }
        for (p, v) in params.iter().zip(bound) {
            match v {
                Some(v) => inner = inner.with(&p.name.name, v),
                None => {
                    return self.err(
                        Diagnostic::error(
                            "missing-argument",
                            format!("argument `{}` of `{}` is missing", p.name.name, dname.name),
                        )
                        .primary(e.span, "incomplete call"),
                    );
                }
            }
        }
        self.template_stack.push(t);
        let before = self.diags.len();
        let mut v = self.eval(&inner, body);
        self.template_stack.pop();
        // Formulas remember the outermost call they came from (margins name conjuncts by it).
        if let (true, Val::Formula(f)) = (self.template_stack.is_empty(), &mut v) {
            f.set_call(&std::sync::Arc::new(TemplateCall {
                template: dname.name.clone(),
                text: format!("{}({})", name.name, shown.join(", ")),
                span: e.span,
            }));
        }
        // Errors inside a template body point into the template; say where it was used.
        for d in &mut self.diags.0[before..] {
            if !d.labels.iter().any(|l| l.span == name.span) {
                d.labels.push(crate::diag::Label {
                    span: e.span,
                    message: format!("in this use of `{}`", dname.name),
                    primary: false,
                });
            }
        }
        v
    }

    #[allow(clippy::too_many_arguments)]
    fn eval_quant(
        &mut self,
        env: &Env,
        e: &ast::Expr,
        q: Quantifier,
        vars: &[ast::Ident],
        domain: &ast::Expr,
        filter: Option<&ast::Expr>,
        body: &ast::Expr,
    ) -> Val {
        let members = match self.eval(env, domain) {
            Val::Group(g) => g,
            Val::Drone(d) => vec![d],
            Val::Error => return Val::Error,
            other => {
                return self.err(
                    Diagnostic::error(
                        "wrong-type",
                        format!("quantifiers range over fleets and groups, found {}", other.type_name()),
                    )
                    .primary(domain.span, "not a fleet or group"),
                );
            }
        };
        for (i, v) in vars.iter().enumerate() {
            if vars[..i].iter().any(|w| w.name == v.name) {
                return self.err(
                    Diagnostic::error("duplicate-name", format!("`{}` is bound twice", v.name))
                        .primary(v.span, "bound again here"),
                );
            }
        }
        // Assignments of distinct members to the variables, in lexicographic order.
        let k = vars.len();
        let n = members.len();
        let count = (0..k).fold(1f64, |acc, i| acc * (n.saturating_sub(i)) as f64);
        if count > MAX_FORMULA_NODES as f64 {
            return self.err(
                Diagnostic::error(
                    "formula-too-large",
                    format!("this quantifier expands to {count:.0} cases"),
                )
                .primary(e.span, "too many cases")
                .help("reduce the fleet sizes or the number of quantified variables"),
            );
        }
        let mut parts = Vec::new();
        let mut idx = vec![0usize; k];
        let mut failed = false;
        'outer: loop {
            let distinct = (0..k).all(|i| (0..i).all(|j| idx[i] != idx[j]));
            if distinct && k > 0 && n > 0 {
                let mut inner = env.clone();
                for (v, &i) in vars.iter().zip(&idx) {
                    inner = inner.with(&v.name, Val::Drone(members[i]));
                }
                let keep = match filter {
                    None => true,
                    Some(f) => match self.eval(&inner, f) {
                        Val::Bool(b) => b,
                        Val::Error => {
                            failed = true;
                            break 'outer;
                        }
                        other => {
                            self.err(
                                Diagnostic::error("wrong-type", format!("a quantifier filter must be decidable at compile time, found {}", other.type_name()))
                                    .primary(f.span, "not a compile-time condition")
                                    .help("filters compare drones (`d < e`, `d != e`) or test group membership (`d in couriers`)"),
                            );
                            failed = true;
                            break 'outer;
                        }
                    },
                };
                if keep {
                    match self.eval(&inner, body) {
                        Val::Formula(f) => parts.push(f),
                        Val::Bool(b) => parts.push(formula(
                            if b { FormulaKind::True } else { FormulaKind::False },
                            body.span,
                        )),
                        Val::Error => {
                            failed = true;
                            break 'outer;
                        }
                        other => {
                            self.expected_formula(&other, body.span, "a quantifier body");
                            failed = true;
                            break 'outer;
                        }
                    }
                }
            }
            // Next index tuple.
            let mut pos = k;
            loop {
                if pos == 0 {
                    break 'outer;
                }
                pos -= 1;
                idx[pos] += 1;
                if idx[pos] < n {
                    break;
                }
                idx[pos] = 0;
            }
        }
        if failed {
            return Val::Error;
        }
        if !self.count_node(e.span) {
            return Val::Error;
        }
        let kind = match (q, parts.is_empty()) {
            (Quantifier::Forall, true) => FormulaKind::True,
            (Quantifier::Exists, true) => FormulaKind::False,
            (Quantifier::Forall, false) => FormulaKind::And(parts),
            (Quantifier::Exists, false) => FormulaKind::Or(parts),
        };
        Val::Formula(formula(kind, e.span))
    }
}

const PLAN_SETTINGS: &[&str] = &[
    "horizon",
    "waypoint_period",
    "sample_period",
    "motion",
    "smoothing",
    "terminal_velocity",
];
const DRONE_FIELDS: &[&str] = &["x", "y", "z", "vx", "vy", "vz", "pos", "vel"];
const BUILTINS: &[&str] = &["box", "ball", "polytope", "dist", "sound", "lse"];

fn is_builtin(name: &str) -> bool {
    BUILTINS.contains(&name)
}

fn mission_name_span(m: &ast::Module) -> Option<Span> {
    m.items
        .iter()
        .find(|i| matches!(i.kind, ItemKind::Mission(_)))
        .map(|i| i.span)
}

fn item_name(it: &ast::Item) -> Option<&str> {
    match &it.kind {
        ItemKind::Param { name, .. }
        | ItemKind::Let { name, .. }
        | ItemKind::Region { name, .. }
        | ItemKind::Fleet { name, .. }
        | ItemKind::Group { name, .. }
        | ItemKind::Def { name, .. } => Some(&name.name),
        _ => None,
    }
}

fn unify_dim(a: Option<Dimension>, b: Option<Dimension>) -> Result<Option<Dimension>, ()> {
    match (a, b) {
        (None, x) | (x, None) => Ok(x),
        (Some(x), Some(y)) if x == y => Ok(Some(x)),
        _ => Err(()),
    }
}

fn mul_dim(a: Option<Dimension>, b: Option<Dimension>) -> Option<Dimension> {
    match (a, b) {
        (None, None) => None,
        (a, b) => Some(a.unwrap_or(Dimension::NONE).times(b.unwrap_or(Dimension::NONE))),
    }
}

fn cmp_f64(op: BinOp, a: f64, b: f64) -> bool {
    match op {
        BinOp::Lt => a < b,
        BinOp::Le => a <= b,
        BinOp::Gt => a > b,
        BinOp::Ge => a >= b,
        BinOp::Eq => a == b,
        BinOp::Ne => a != b,
        _ => false,
    }
}

fn fmt_num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

fn describe(v: &Val) -> String {
    match v {
        Val::Num { v, dim: None, .. } => format!("the number {}", fmt_num(*v)),
        other => other.type_name(),
    }
}

#[derive(Clone, Copy)]
enum ParamType {
    Int,
    Real(Option<Dimension>),
    Bool,
}

impl ParamType {
    fn name(self) -> &'static str {
        match self {
            ParamType::Int => "int",
            ParamType::Bool => "bool",
            ParamType::Real(None) => "real",
            ParamType::Real(Some(d)) => match d.known() {
                Some(Dim::Time) => "time",
                Some(Dim::Length) => "length",
                Some(Dim::Speed) => "speed",
                Some(Dim::Acceleration) => "acceleration",
                _ => "real",
            },
        }
    }
}

fn param_type(name: &str) -> Option<ParamType> {
    Some(match name {
        "int" => ParamType::Int,
        "real" | "number" => ParamType::Real(None),
        "time" => ParamType::Real(Some(Dimension::TIME)),
        "length" => ParamType::Real(Some(Dimension::LENGTH)),
        "speed" => ParamType::Real(Some(Dimension::SPEED)),
        "acceleration" => ParamType::Real(Some(Dimension::ACCELERATION)),
        "bool" => ParamType::Bool,
        _ => return None,
    })
}

fn coerce_param(v: &Val, t: ParamType) -> Option<Val> {
    match (t, v) {
        (
            ParamType::Int,
            Val::Num {
                v,
                dim: None,
                int: true,
            },
        ) => Some(Val::Num {
            v: *v,
            dim: None,
            int: true,
        }),
        (ParamType::Real(None), Val::Num { v, dim: None, .. }) => Some(Val::Num {
            v: *v,
            dim: None,
            int: false,
        }),
        (ParamType::Real(Some(d)), Val::Num { v, dim, .. }) if dim.is_none() || *dim == Some(d) => Some(Val::Num {
            v: *v,
            dim: Some(d),
            int: false,
        }),
        (ParamType::Bool, Val::Bool(b)) => Some(Val::Bool(*b)),
        _ => None,
    }
}

/// Checks a template argument against its declared type. `Err(None)`: unknown type name.
fn coerce_arg(v: &Val, ty: &str) -> Result<Val, Option<&'static str>> {
    let dimmed = |d: Dimension, what: &'static str| match v {
        Val::Num { v, dim, .. } if dim.is_none() || *dim == Some(d) => Ok(Val::Num {
            v: *v,
            dim: Some(d),
            int: false,
        }),
        _ => Err(Some(what)),
    };
    match ty {
        "drone" => matches!(v, Val::Drone(_)).then(|| v.clone()).ok_or(Some("a drone")),
        "group" | "fleet" => match v {
            Val::Group(_) => Ok(v.clone()),
            Val::Drone(d) => Ok(Val::Group(vec![*d])),
            _ => Err(Some("a fleet or group")),
        },
        "region" => matches!(v, Val::Region(_)).then(|| v.clone()).ok_or(Some("a region")),
        "time" => dimmed(Dimension::TIME, "a time"),
        "length" => dimmed(Dimension::LENGTH, "a length"),
        "speed" => dimmed(Dimension::SPEED, "a speed"),
        "acceleration" => dimmed(Dimension::ACCELERATION, "an acceleration"),
        "int" => matches!(
            v,
            Val::Num {
                int: true,
                dim: None,
                ..
            }
        )
        .then(|| v.clone())
        .ok_or(Some("an integer")),
        "real" | "number" => matches!(v, Val::Num { dim: None, .. })
            .then(|| v.clone())
            .ok_or(Some("a number")),
        "formula" | "bool" => matches!(v, Val::Formula(_) | Val::Bool(_))
            .then(|| v.clone())
            .ok_or(Some("a formula")),
        "point" => match v {
            Val::Tuple(items)
                if items.len() == 3
                    && items.iter().all(|i| {
                        matches!(
                            i,
                            Val::Num { dim: None, .. }
                                | Val::Num {
                                    dim: Some(Dimension::LENGTH),
                                    ..
                                }
                        )
                    }) =>
            {
                Ok(v.clone())
            }
            _ => Err(Some("a point `(x, y, z)`")),
        },
        _ => Err(None),
    }
}

/// hrz(φ) in seconds (`semantics.md` §4).
fn formula_horizon(f: &Formula) -> f64 {
    match &f.kind {
        FormulaKind::True | FormulaKind::False | FormulaKind::Pred(_) => 0.0,
        FormulaKind::Not(a) => formula_horizon(a),
        FormulaKind::And(v) | FormulaKind::Or(v) => v.iter().map(formula_horizon).fold(0.0, f64::max),
        FormulaKind::Implies(a, b) => formula_horizon(a).max(formula_horizon(b)),
        FormulaKind::Always(i, a) | FormulaKind::Eventually(i, a) => i.hi + formula_horizon(a),
        FormulaKind::Until(i, a, b) => i.hi + formula_horizon(a).max(formula_horizon(b)),
    }
}

fn lin_of(v: Val, dim: Dimension) -> Result<Lin, Option<Dimension>> {
    match v {
        Val::Lin(x) if x.dim == dim => Ok(x),
        Val::Lin(x) => Err(Some(x.dim)),
        Val::Num { v, dim: d, .. } if d.is_none() || d == Some(dim) => Ok(Lin {
            terms: vec![],
            constant: v,
            dim,
        }),
        Val::Num { dim: d, .. } => Err(d),
        _ => Err(None),
    }
}

/// Reads a `--set` value: a number with an optional unit, or `true`/`false`.
fn parse_override_value(text: &str) -> Option<Val> {
    let t = text.trim();
    match t {
        "true" => return Some(Val::Bool(true)),
        "false" => return Some(Val::Bool(false)),
        _ => {}
    }
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    // An exponent marker followed by a unit letter ("5em") is not a number; back off.
    let (mut num, mut unit) = t.split_at(split);
    while num.ends_with(['e', 'E']) {
        num = &t[..num.len() - 1];
        unit = &t[num.len()..];
    }
    let unit = unit.trim();
    let is_int = !num.contains(['.', 'e', 'E']);
    let v: f64 = num.parse().ok()?;
    if !v.is_finite() {
        return None;
    }
    if unit.is_empty() {
        if is_int && v.abs() < 9e15 {
            return Some(Val::Num {
                v,
                dim: None,
                int: true,
            });
        }
        return Some(Val::Num {
            v,
            dim: None,
            int: false,
        });
    }
    let (scale, dim) = parse_unit(unit)?;
    Some(Val::Num {
        v: v * scale,
        dim: Some(dim),
        int: false,
    })
}

fn bounding_box(shape: &Shape) -> Option<Aabb> {
    match shape {
        Shape::Box(b) => Some(*b),
        Shape::Ball { center, radius } => Some(Aabb {
            lo: center.map(|c| c - radius),
            hi: center.map(|c| c + radius),
        }),
        Shape::Polytope { .. } => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn override_values_parse_with_units() {
        assert_eq!(
            parse_override_value("16"),
            Some(Val::Num {
                v: 16.0,
                dim: None,
                int: true
            })
        );
        assert_eq!(
            parse_override_value("0.2 m"),
            Some(Val::Num {
                v: 0.2,
                dim: Some(Dimension::LENGTH),
                int: false
            })
        );
        assert_eq!(
            parse_override_value("50ms"),
            Some(Val::Num {
                v: 0.05,
                dim: Some(Dimension::TIME),
                int: false
            })
        );
        assert_eq!(parse_override_value("true"), Some(Val::Bool(true)));
        assert_eq!(parse_override_value("abc"), None);
        assert_eq!(parse_override_value("1e999"), None);
        assert_eq!(parse_override_value("3 parsecs"), None);
    }
}
