//! Templates (`def`): expansion at the call site.
//!
//! A template body is evaluated in the scope of the module that defines it, with its
//! parameters bound to the checked arguments. This module owns the argument rules (count,
//! names, declared types) and the rule that expansion terminates: no recursion, at most 64
//! nested expansions. Diagnostics raised inside a body gain a label at the use site.

use super::context::{Checker, Env};
use super::formula::TemplateCall;
use super::units::Dimension;
use super::value::{RegionSet, TemplateRef, Val};
use crate::diag::{Code, Diagnostic};
use crate::syntax::ast::{self, ItemKind};
use std::sync::Arc;

/// Upper bound on nested template expansion.
const MAX_TEMPLATE_DEPTH: usize = 64;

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
        "regions" => match v {
            Val::Regions(_) => Ok(v.clone()),
            Val::Region(r) => Ok(Val::Regions(RegionSet {
                members: vec![r.clone()],
                set: true,
            })),
            _ => Err(Some("a region array or set")),
        },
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

impl Checker<'_> {
    /// Expands template `t` at the call `e`: checks the arguments, then evaluates the body in
    /// the template's module with its parameters bound.
    pub(super) fn expand(
        &mut self,
        env: &Env,
        e: &ast::Expr,
        name: &ast::Ident,
        t: TemplateRef,
        args: &[ast::Arg],
    ) -> Val {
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
                    Code::RecursiveTemplate,
                    format!("template `{}` expands into itself", dname.name),
                )
                .primary(name.span, "recursive call")
                .secondary(dname.span, "template defined here")
                .help("templates are expanded at compile time and cannot recurse"),
            );
        }
        if self.template_stack.len() >= MAX_TEMPLATE_DEPTH {
            return self.err(
                Diagnostic::error(Code::RecursiveTemplate, "templates are nested too deeply")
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
                    Code::WrongArity,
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
        let mut inner = Env::top(t.module);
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
                                Code::UnknownArgument,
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
            // How the call is named in reports: drones by name, everything else as written.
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
                        Diagnostic::error(Code::UnknownType, format!("unknown parameter type `{}`", p.ty.name))
                            .primary(p.ty.span, "not a type")
                            .note("template parameter types are: drone, group, region, regions, time, length, speed, acceleration, int, real, formula, point"),
                    );
                }
                Err(Some(expected)) => {
                    return self.err(
                        Diagnostic::error(
                            Code::WrongType,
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
                            Code::MissingArgument,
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
            f.set_call(&Arc::new(TemplateCall {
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
}
