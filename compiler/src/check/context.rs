//! The checker's shared state: what every part of the check needs.
//!
//! [`Checker`] holds the loaded modules and their scopes, the memoised values of declarations,
//! the drones and fleets declared so far, the `--set` overrides, the template expansion stack,
//! the formula-size budget and the diagnostics. Each concern of the check is an `impl Checker`
//! block in its own module; [`Env`] is the lexical environment an expression is evaluated in.

use super::formula::{Drone, Fleet, Formula, FormulaKind};
use super::params::Override;
use super::search::ModuleSearch;
use super::value::{TemplateRef, Val};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::limits::Limits;
use crate::source::{SourceMap, Span};
use crate::syntax::ast;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::rc::Rc;

/// What a module-level name declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum GlobalKind {
    Param,
    Let,
    Region,
    Fleet,
    Group,
    Def,
    /// `regions NAME = ...`
    Regions,
}

/// A module-level declaration: its kind, its item index in the module and where it is named.
#[derive(Clone, Copy, Debug)]
pub(super) struct Global {
    pub(super) kind: GlobalKind,
    pub(super) item: usize,
    pub(super) name_span: Span,
}

/// A declaration imported by `use`: the module that declares it and its item index there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Import {
    pub(super) module: usize,
    pub(super) item: usize,
    pub(super) kind: GlobalKind,
}

/// One loaded module (the mission file is module 0) and the names it declares and imports.
pub(super) struct ModuleScope {
    pub(super) ast: Rc<ast::Module>,
    pub(super) globals: HashMap<String, Global>,
    /// `use` imports: name → declaration of another module.
    pub(super) imports: HashMap<String, Import>,
    /// The imported names in the order their `use` items bring them in.
    pub(super) import_order: Vec<String>,
    /// `world` items of the modules this module imports whole: (module, item).
    pub(super) imported_worlds: Vec<(usize, usize)>,
    /// A local module (read from a file), as opposed to the mission or a standard module.
    pub(super) local: bool,
}

/// The lexical environment of an expression: its module and the local bindings (template
/// parameters, quantified variables, `polytope` coordinates).
#[derive(Clone, Default)]
pub(super) struct Env {
    pub(super) module: usize,
    pub(super) locals: Locals,
}

impl Env {
    /// The environment of a module's top level: no local bindings.
    pub(super) fn top(module: usize) -> Env {
        Env {
            module,
            locals: Locals::default(),
        }
    }

    /// This environment with one more local binding (shadowing earlier ones).
    pub(super) fn with(&self, name: &str, val: Val) -> Env {
        Env {
            module: self.module,
            locals: Locals(Some(Rc::new(Local {
                name: name.to_string(),
                val,
                outer: self.locals.clone(),
            }))),
        }
    }
}

/// Local bindings as a shared list, innermost first: adding one copies none of the others
/// (a quantifier over a fleet binds each drone inside a template whose parameters hold the
/// fleet and formulas, and copying those for every binding was most of checking a large fleet).
#[derive(Clone, Default)]
pub(super) struct Locals(Option<Rc<Local>>);

struct Local {
    name: String,
    val: Val,
    outer: Locals,
}

impl Locals {
    /// The innermost binding of `name`.
    pub(super) fn get(&self, name: &str) -> Option<&Val> {
        let mut at = &self.0;
        while let Some(l) = at {
            if l.name == name {
                return Some(&l.val);
            }
            at = &l.outer.0;
        }
        None
    }

    /// Every bound name, outermost first (shadowed ones too).
    pub(super) fn names(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut at = &self.0;
        while let Some(l) = at {
            out.push(l.name.clone());
            at = &l.outer.0;
        }
        out.reverse();
        out
    }
}

/// The state of one check, shared by every part of it.
pub(super) struct Checker<'s> {
    /// Where standard-library modules are added as they are loaded.
    pub(super) sources: &'s mut SourceMap,
    pub(super) modules: Vec<ModuleScope>,
    pub(super) diags: Diagnostics,
    /// Memoised values of declarations, by (module, item).
    pub(super) values: HashMap<(usize, usize), Val>,
    /// Declarations being evaluated: reaching one again is a cycle.
    pub(super) in_progress: HashSet<(usize, usize)>,
    pub(super) drones: Vec<Drone>,
    pub(super) fleets: Vec<Fleet>,
    /// Item index of a `fleet` in the mission file → its index in `fleets`.
    pub(super) fleet_of_item: HashMap<usize, usize>,
    pub(super) overrides: Vec<Override>,
    /// Templates being expanded, outermost first.
    pub(super) template_stack: Vec<TemplateRef>,
    /// The limits of this run: formula nodes, samples and segments are checked here.
    pub(super) limits: Limits,
    /// Formula nodes built so far, against `limits.formula_nodes`.
    pub(super) nodes: usize,
    pub(super) too_large_reported: bool,
    /// Standard-library module name → its index in `modules`.
    pub(super) stdlib_loaded: HashMap<String, usize>,
    /// Source text of declarations lost to syntax errors: names they declare are not
    /// reported as unknown again.
    pub(super) broken_items: Vec<String>,
    /// Declarations of the mission file that some expression referred to.
    pub(super) used: HashSet<usize>,
    /// Where local modules are looked up.
    pub(super) search: ModuleSearch,
    /// Local module file (links resolved) → its index in `modules`.
    pub(super) local_loaded: HashMap<PathBuf, usize>,
    /// Local modules being loaded, outermost first (the mission file first when it has a
    /// path): reaching one of them again is a cycle. (file, as displayed)
    pub(super) loading: Vec<(PathBuf, String)>,
    /// The mission file's entry in `loading` is its path as given, not yet canonical (see
    /// `load_local`).
    pub(super) mission_path_pending: bool,
    /// Every local module file read, in the order first read.
    pub(super) imported_files: Vec<PathBuf>,
    /// Planar fleets: (fleet index, altitude, its span), checked against the world once known.
    pub(super) altitudes: Vec<(usize, f64, Span)>,
    /// Where each drone declared with a `start` got it.
    pub(super) start_spans: BTreeMap<usize, Span>,
}

/// A formula node with its source span.
pub(super) fn formula(kind: FormulaKind, span: Span) -> Formula {
    Formula { kind, span, call: None }
}

impl<'s> Checker<'s> {
    /// A fresh check of a mission with the given `--set` overrides, module search and limits.
    pub(super) fn new(
        sources: &'s mut SourceMap,
        overrides: &[Override],
        search: &ModuleSearch,
        limits: Limits,
    ) -> Checker<'s> {
        Checker {
            sources,
            modules: Vec::new(),
            diags: Diagnostics::default(),
            values: HashMap::default(),
            in_progress: HashSet::default(),
            drones: Vec::new(),
            fleets: Vec::new(),
            fleet_of_item: HashMap::default(),
            overrides: overrides.to_vec(),
            template_stack: Vec::new(),
            limits,
            nodes: 0,
            too_large_reported: false,
            stdlib_loaded: HashMap::default(),
            broken_items: Vec::new(),
            used: HashSet::default(),
            search: search.clone(),
            local_loaded: HashMap::default(),
            altitudes: Vec::new(),
            loading: Vec::new(),
            mission_path_pending: false,
            imported_files: Vec::new(),
            start_spans: BTreeMap::new(),
        }
    }

    /// Records `d` and returns the error value, so a failed expression is reported once.
    pub(super) fn err(&mut self, d: Diagnostic) -> Val {
        self.diags.push(d);
        Val::Error
    }

    /// Counts one formula node against the budget; false (reported once) when it is spent.
    pub(super) fn count_node(&mut self, span: Span) -> bool {
        self.nodes += 1;
        let limit = self.limits.formula_nodes;
        if self.nodes > limit {
            if !self.too_large_reported {
                self.too_large_reported = true;
                self.diags.push(
                    Diagnostic::error(
                        Code::FormulaTooLarge,
                        format!("the elaborated formula has more than {limit} nodes"),
                    )
                    .primary(span, "expanding this exceeds the limit")
                    .help("reduce the fleet sizes or the number of quantified pairs")
                    .note(format!(
                        "the limit is `--limit nodes={limit}`; raise it if the mission really is this large"
                    )),
                );
            }
            return false;
        }
        true
    }
}
