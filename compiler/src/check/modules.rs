//! Modules, imports and name resolution.
//!
//! The mission file is module 0; `use std::m` loads a standard-library module (parsed once,
//! registered before its own imports so import cycles stop) and imports its templates. This
//! module owns the rules for which names a module declares (`duplicate-name`,
//! `reserved-name`), which modules exist (`unknown-module`) and how a name is looked up: local
//! bindings, then the module's declarations, then its imports (`unknown-name`, with a "did you
//! mean" or the `use` that would bring it in).

use super::context::{Checker, Env, Global, GlobalKind, ModuleScope};
use super::stdlib;
use super::value::{TemplateRef, Val};
use crate::diag::{Code, Diagnostic, closest_name};
use crate::source::Span;
use crate::syntax::ast::{self, ItemKind};
use std::collections::HashMap;
use std::rc::Rc;

const BUILTINS: &[&str] = &["box", "ball", "polytope", "dist", "sound", "lse"];

fn is_builtin(name: &str) -> bool {
    BUILTINS.contains(&name)
}

impl Checker<'_> {
    /// Registers a parsed module and its declared names, then resolves its imports; returns
    /// its index.
    pub(super) fn add_module(&mut self, ast: Rc<ast::Module>) -> usize {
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
                    Diagnostic::error(Code::DuplicateName, format!("`{}` is declared twice", name.name))
                        .primary(name.span, "declared again here")
                        .secondary(prev.name_span, "first declared here"),
                );
                continue;
            }
            if is_builtin(&name.name) {
                self.diags.push(
                    Diagnostic::error(Code::ReservedName, format!("`{}` is a built-in name", name.name))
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
                Diagnostic::error(Code::UnknownModule, format!("unknown module `{}`", first.name))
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
                Diagnostic::error(Code::UnknownModule, "`use std` needs a module name")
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
                        Code::UnknownName,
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
                Diagnostic::error(Code::UnknownModule, "import paths have at most three segments")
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
            let mut d = Diagnostic::error(
                Code::UnknownModule,
                format!("the standard library has no module `{name}`"),
            )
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
        let got = self.add_module(Rc::new(module));
        debug_assert_eq!(got, id);
        Some(id)
    }

    /// The value of `name` in `env`: a local binding, a declaration of the module, or an
    /// imported template. `None` when the name is not in scope.
    pub(super) fn lookup(&mut self, env: &Env, name: &str) -> Option<Val> {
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

    /// Reports `unknown-name` (unless the name was declared by an item lost to a syntax
    /// error), with the closest name in scope or the standard-library import that has it.
    pub(super) fn unknown_name(&mut self, env: &Env, id: &ast::Ident) -> Val {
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
        let mut d = Diagnostic::error(Code::UnknownName, format!("cannot find `{}` in this scope", id.name))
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
}
