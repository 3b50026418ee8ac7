//! Modules, imports and name resolution.
//!
//! The mission file is module 0; `use std::m` loads a standard-library module (parsed once,
//! registered before its own imports so import cycles stop) and `use a::b` a local module, a
//! `.fbl` file on the search path (`search`), read once per file. A `use` imports every
//! declaration of the module (and the `world` it declares), or the one it names
//! (`use arena::goal`). This module owns the rules for which names a module declares
//! (`duplicate-name`, `reserved-name`), which modules exist (`unknown-module`), how a `use`
//! path is spelled (`invalid-module-path`), where its file may be (`module-outside-search-path`),
//! import cycles between local modules (`module-cycle`, with the chain), and how a name is
//! looked up: local bindings, then the module's declarations, then its imports
//! (`unknown-name`, with a "did you mean" or the `use` that would bring it in).

use super::context::{Checker, Env, Global, GlobalKind, Import, ModuleScope};
use super::search::{self, SearchError};
use super::stdlib;
use super::value::Val;
use crate::diag::{Code, Diagnostic, closest_name};
use crate::source::Span;
use crate::syntax::ast::{self, ItemKind};
use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

const BUILTINS: &[&str] = &[
    "box", "ball", "polytope", "cylinder", "prism", "any", "dist", "sound", "lse",
];

fn is_builtin(name: &str) -> bool {
    BUILTINS.contains(&name)
}

impl Checker<'_> {
    /// Registers a parsed module and its declared names, then resolves its imports; returns
    /// its index. `local`: read from a file next to the mission or on the include path.
    pub(super) fn add_module(&mut self, ast: Rc<ast::Module>, local: bool) -> usize {
        let id = self.modules.len();
        let mut globals: HashMap<String, Global> = HashMap::default();
        for (i, item) in ast.items.iter().enumerate() {
            let (kind, name) = match &item.kind {
                ItemKind::Param { name, .. } => (GlobalKind::Param, name),
                ItemKind::Let { name, .. } => (GlobalKind::Let, name),
                ItemKind::Region { name, .. } => (GlobalKind::Region, name),
                ItemKind::Regions { name, .. } => (GlobalKind::Regions, name),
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
            imports: HashMap::default(),
            import_order: Vec::new(),
            imported_worlds: Vec::new(),
            local,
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

    /// A `use` path must be `name::name::…`: file-path spellings are rejected here, located.
    fn valid_use_path(&mut self, path: &ast::UsePath) -> bool {
        let help = "module paths are names separated by `::`, looked up next to the mission file and in the `-I` folders: `use arena`, `use lib::arena`";
        if let Some(span) = path.rooted {
            self.diags.push(
                Diagnostic::error(Code::InvalidModulePath, "module paths cannot be absolute")
                    .primary(span, "a path from the root of the file system")
                    .help(help),
            );
            return false;
        }
        if let Some(seg) = path.segments.iter().find(|s| s.name == ".." || s.name == ".") {
            self.diags.push(
                Diagnostic::error(
                    Code::InvalidModulePath,
                    format!(
                        "`{}` in a module path: modules cannot be read from outside the search path",
                        seg.name
                    ),
                )
                .primary(seg.span, "not a module name")
                .help(help)
                .note("to use a folder elsewhere, add it to the search path: `stlc -I DIR` or `Config::include(DIR)`"),
            );
            return false;
        }
        if let Some(span) = path.slashes.first() {
            self.diags.push(
                Diagnostic::error(Code::InvalidModulePath, "module paths are separated by `::`, not `/`")
                    .primary(*span, "write `::` here")
                    .help(help),
            );
            return false;
        }
        true
    }

    fn resolve_use(&mut self, module: usize, path: &ast::UsePath, span: Span) {
        if !self.valid_use_path(path) {
            return;
        }
        let segs = &path.segments;
        let Some(first) = segs.first() else { return };
        if first.name != "std" {
            self.resolve_local_use(module, segs, span);
            return;
        }
        let Some(modname) = segs.get(1) else {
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
        if segs.len() > 3 {
            self.diags.push(
                Diagnostic::error(Code::UnknownModule, "import paths have at most three segments")
                    .primary(span, "e.g. `use std::patrol::patrol`"),
            );
        }
        let module_name = format!("std::{}", modname.name);
        self.import_from(module, lib, segs.get(2), &module_name, span);
    }

    /// `use a::b`: a `.fbl` file on the search path (see [`super::search`]).
    fn resolve_local_use(&mut self, module: usize, segs: &[ast::Ident], span: Span) {
        let names: Vec<&str> = segs.iter().map(|s| s.name.as_str()).collect();
        let written = names.join("::");
        let path_span = segs[0].span.to(segs[segs.len() - 1].span);
        if self.search.roots.is_empty() {
            self.diags.push(
                Diagnostic::error(Code::UnknownModule, format!("cannot find module `{written}`"))
                    .primary(path_span, "no folder to look in")
                    .note("this mission was not read from a file, so local modules are looked up on the include path only, and it is empty")
                    .help("add a folder with `-I DIR` (or `Config::include`), or use the standard library (`use std::…`)"),
            );
            return;
        }
        let found = match search::resolve(&self.search, &names) {
            Ok(f) => f,
            Err(SearchError::NotFound { tried, suggestion }) => {
                let mut d = Diagnostic::error(Code::UnknownModule, format!("cannot find module `{written}`"))
                    .primary(path_span, "no such module")
                    .note(format!("looked for {}", tried.join(", ")));
                if let Some(s) = suggestion {
                    let mut v: Vec<&str> = names[..names.len().saturating_sub(1)].to_vec();
                    v.push(&s);
                    d = d.help(format!("a module `{s}` exists: did you mean `use {}`?", v.join("::")));
                } else {
                    d = d.help(format!(
                        "modules are looked up next to the mission file and in the `-I` folders; the standard library is `use std::…` ({})",
                        stdlib::module_names().join(", ")
                    ));
                }
                self.diags.push(d);
                return;
            }
            Err(SearchError::Outside {
                display,
                resolved,
                root,
            }) => {
                self.diags.push(
                    Diagnostic::error(
                        Code::ModuleOutsideSearchPath,
                        format!("module `{written}` resolves outside the search path"),
                    )
                    .primary(
                        path_span,
                        format!("`{display}` resolves to `{}` through a link", resolved.display()),
                    )
                    .note(format!(
                        "modules found in `{root}` must lie inside it once links are resolved"
                    ))
                    .help("copy the module into the folder, or add its own folder to the search path with `-I DIR`"),
                );
                return;
            }
        };
        let item = found.item.as_ref().map(|_| &segs[segs.len() - 1]);
        let Some(lib) = self.load_local(&found, path_span) else {
            return;
        };
        let module_name = match &found.item {
            Some(_) => names[..names.len() - 1].join("::"),
            None => written.clone(),
        };
        self.import_from(module, lib, item, &module_name, span);
    }

    /// Reads, parses and registers a local module once; a module already being loaded is a
    /// cycle, reported with the chain of imports.
    fn load_local(&mut self, found: &search::Found, at: Span) -> Option<usize> {
        if std::mem::take(&mut self.mission_path_pending)
            && let Some((path, _)) = self.loading.first_mut()
            && let Ok(canonical) = std::fs::canonicalize(&*path)
        {
            *path = canonical;
        }
        if let Some(i) = self.loading.iter().position(|(p, _)| *p == found.canonical) {
            let mut chain: Vec<&str> = self.loading[i..].iter().map(|(_, d)| d.as_str()).collect();
            chain.push(&found.display);
            let chain = chain.join(" → ");
            self.diags.push(
                Diagnostic::error(
                    Code::ModuleCycle,
                    format!("modules import each other in a cycle: {chain}"),
                )
                .primary(at, "this import closes the cycle")
                .help("move the shared declarations into a module that both import"),
            );
            return None;
        }
        if let Some(&id) = self.local_loaded.get(&found.canonical) {
            return Some(id);
        }
        let bytes = match std::fs::read(&found.path) {
            Ok(b) => b,
            Err(e) => {
                self.diags.push(
                    Diagnostic::error(
                        Code::UnknownModule,
                        format!("cannot read module `{}`: {e}", found.display),
                    )
                    .primary(at, "imported here"),
                );
                return None;
            }
        };
        self.imported_files.push(found.path.clone());
        let text = match String::from_utf8(bytes) {
            Ok(t) => t,
            Err(e) => {
                let at_byte = e.utf8_error().valid_up_to();
                let lossy = String::from_utf8_lossy(e.as_bytes()).into_owned();
                let file = self.sources.add(found.display.clone(), lossy);
                self.diags.push(
                    Diagnostic::error(Code::InvalidUtf8, "the module file is not valid UTF-8")
                        .primary(Span::new(file, at_byte, at_byte + 1), "invalid byte sequence here")
                        .secondary(at, "imported here")
                        .help("save the file as UTF-8"),
                );
                return None;
            }
        };
        let file = self.sources.add(found.display.clone(), text.clone());
        let (ast, parse_diags) = crate::syntax::parse_module(file, &text);
        self.diags.extend(parse_diags);
        self.loading.push((found.canonical.clone(), found.display.clone()));
        let id = self.add_module(Rc::new(ast), true);
        self.loading.pop();
        self.local_loaded.insert(found.canonical.clone(), id);
        Some(id)
    }

    /// Imports into `module` every declaration of `lib` (and its world), or only
    /// `item`; `shown` names `lib` in messages.
    fn import_from(&mut self, module: usize, lib: usize, item: Option<&ast::Ident>, shown: &str, span: Span) {
        let scope = &self.modules[lib];
        let mut decls: Vec<(String, Import)> = scope
            .globals
            .iter()
            .filter(|(_, g)| g.kind != GlobalKind::Fleet)
            .map(|(n, g)| {
                (
                    n.clone(),
                    Import {
                        module: lib,
                        item: g.item,
                        kind: g.kind,
                    },
                )
            })
            .collect();
        // What `lib` imports itself is not passed on: each module names what it uses.
        decls.sort_by_key(|(_, i)| i.item);
        let chosen: Vec<(String, Import)> = match item {
            None => {
                let own = self.modules[lib]
                    .ast
                    .items
                    .iter()
                    .position(|i| matches!(i.kind, ItemKind::World(_)));
                if let Some(w) = own
                    && !self.modules[module].imported_worlds.contains(&(lib, w))
                {
                    self.modules[module].imported_worlds.push((lib, w));
                }
                decls
            }
            Some(item) => match decls.iter().find(|(n, _)| *n == item.name) {
                Some(d) => vec![d.clone()],
                None => {
                    let names: Vec<&str> = decls.iter().map(|(n, _)| n.as_str()).collect();
                    let what = if shown.starts_with("std::") {
                        "template"
                    } else {
                        "declaration"
                    };
                    let mut d =
                        Diagnostic::error(Code::UnknownName, format!("`{shown}` has no {what} `{}`", item.name))
                            .primary(item.span, "not found in this module");
                    if let Some(c) = closest_name(&item.name, names.iter().copied()) {
                        d = d.help(format!("did you mean `{c}`?"));
                    }
                    self.diags
                        .push(d.note(format!("`{shown}` defines: {}", names.join(", "))));
                    return;
                }
            },
        };
        for (n, t) in chosen {
            match self.modules[module].imports.get(&n).copied() {
                Some(prev) if prev != t => {
                    let first = self.modules[prev.module].ast.items[prev.item].span;
                    self.diags.push(
                        Diagnostic::error(Code::DuplicateName, format!("`{n}` is imported twice"))
                            .primary(span, format!("`{shown}` declares another `{n}`"))
                            .secondary(first, "the first one")
                            .help(format!("import only what you need, e.g. `use {shown}::NAME`")),
                    );
                }
                Some(_) => {}
                None => {
                    let scope = &mut self.modules[module];
                    scope.imports.insert(n.clone(), t);
                    scope.import_order.push(n);
                }
            }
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
        let got = self.add_module(Rc::new(module), false);
        debug_assert_eq!(got, id);
        Some(id)
    }

    /// The value of `name` in `env`: a local binding, a declaration of the module, or an
    /// imported template. `None` when the name is not in scope.
    pub(super) fn lookup(&mut self, env: &Env, name: &str) -> Option<Val> {
        if let Some(v) = env.locals.get(name) {
            return Some(v.clone());
        }
        if let Some(g) = self.modules[env.module].globals.get(name).copied() {
            if env.module == 0 {
                self.used.insert(g.item);
            }
            return Some(self.global_value(env.module, g.item));
        }
        if let Some(t) = self.modules[env.module].imports.get(name).copied() {
            return Some(self.global_value(t.module, t.item));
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
        if is_builtin(&id.name) {
            let example = match id.name.as_str() {
                "any" => "`d in any(stones)` (or `z: any` inside a region)",
                "box" => "`box(x: [..], y: [..], z: [..])`",
                _ => "with its arguments in parentheses",
            };
            return self.err(
                Diagnostic::error(Code::WrongType, format!("`{}` is a built-in function", id.name))
                    .primary(id.span, "used without arguments")
                    .help(format!("call it: {example}")),
            );
        }
        let mut names: Vec<String> = env.locals.names();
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
