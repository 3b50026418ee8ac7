//! Calls and the built-in functions: `dist`, `sound`, `lse`, and the dispatch to the region
//! built-ins (`shapes`: `box`, `ball`, `polytope`, `cylinder`, `prism`) and `any` (`regions`).
//!
//! A call names a template (expanded by `templates`) or a built-in. This module owns named
//! arguments (unknown, missing and duplicate ones), points `(x, y, z)`, and `dist`'s rule
//! against a drone's distance to itself.

use super::context::{Checker, Env};
use super::formula::{DistTarget, Smoothing, SmoothingKind};
use super::units::Dimension;
use super::value::{Val, describe};
use crate::diag::{Code, Diagnostic, closest_name};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind};
use rustc_hash::FxHashMap as HashMap;

impl Checker<'_> {
    /// A call: a template in scope, else a built-in, else `unknown-name`.
    pub(super) fn eval_call(&mut self, env: &Env, e: &ast::Expr, name: &ast::Ident, args: &[ast::Arg]) -> Val {
        if args.iter().any(|a| matches!(a.value.kind, ExprKind::Error)) {
            return Val::Error;
        }
        if let Some(v) = self.lookup(env, &name.name) {
            return match v {
                Val::Template(t) => self.expand(env, e, name, t, args),
                Val::Error => Val::Error,
                other => self.err(
                    Diagnostic::error(
                        Code::NotCallable,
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
            "cylinder" => self.builtin_cylinder(env, e, args),
            "prism" => self.builtin_prism(env, e, args),
            "any" => self.builtin_any(env, e, args),
            "dist" => self.builtin_dist(env, e, args),
            "sound" | "lse" => self.builtin_smoothing(env, e, name, args),
            _ => self.unknown_name(env, name),
        }
    }

    /// `sound(k: ..)` and `lse(k: ..)`: a smoothing choice with an optional sharpness.
    fn builtin_smoothing(&mut self, env: &Env, e: &ast::Expr, name: &ast::Ident, args: &[ast::Arg]) -> Val {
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
                    Diagnostic::error(
                        Code::UnknownArgument,
                        format!("`{}` takes only `k`, not `{n}`", name.name),
                    )
                    .primary(a.span, "unknown argument"),
                );
            }
            match self.eval(env, &a.value) {
                Val::Num { v, dim: None, .. } if v > 0.0 && v <= 1e4 => k = Some(v),
                Val::Error => return Val::Error,
                other => {
                    return self.err(
                        Diagnostic::error(
                            Code::InvalidSetting,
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
                Diagnostic::error(Code::WrongArity, format!("`{}` takes one argument", name.name))
                    .primary(e.span, "too many arguments"),
            );
        }
        Val::Smoothing(Smoothing { kind, k })
    }

    pub(super) fn named_args<'a>(
        &mut self,
        call: &str,
        args: &'a [ast::Arg],
        allowed: &[&str],
    ) -> Option<HashMap<String, &'a ast::Arg>> {
        let mut out = HashMap::default();
        for a in args {
            let Some(n) = &a.name else {
                self.diags.push(
                    Diagnostic::error(Code::WrongArity, format!("`{call}` takes named arguments"))
                        .primary(a.span, "name this argument")
                        .help(format!("`{call}` takes: {}", allowed.join(", "))),
                );
                return None;
            };
            if !allowed.contains(&n.name.as_str()) {
                let mut d = Diagnostic::error(Code::UnknownArgument, format!("`{call}` has no argument `{}`", n.name))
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
                    Diagnostic::error(Code::DuplicateArgument, format!("argument `{}` is given twice", n.name))
                        .primary(a.span, "given again here"),
                );
                return None;
            }
        }
        Some(out)
    }

    fn builtin_dist(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        if args.len() != 2 || args.iter().any(|a| a.name.is_some()) {
            return self.err(
                Diagnostic::error(
                    Code::WrongArity,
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
                    Code::SelfDistance,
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
                    Code::WrongType,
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

    /// The coordinates of a tuple of `N` lengths (bare numbers take metres), or `None` after a
    /// diagnostic: shared by points in space and in the plane.
    pub(super) fn lengths<const N: usize>(&mut self, items: Vec<Val>, span: Span, what: &str) -> Option<[f64; N]> {
        let mut out = [0.0; N];
        for (a, it) in items.into_iter().enumerate() {
            match it {
                Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::LENGTH) => out[a] = v,
                Val::Error => return None,
                other => {
                    self.diags.push(
                        Diagnostic::error(
                            Code::UnitMismatch,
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

    /// A point `(x, y, z)` of lengths.
    pub(super) fn as_point(&mut self, v: Val, span: Span, what: &str) -> Option<[f64; 3]> {
        match v {
            Val::Tuple(items) if items.len() == 3 => self.lengths(items, span, what),
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        Code::WrongType,
                        format!("{what} is a point `(x, y, z)`, found {}", other.type_name()),
                    )
                    .primary(span, "expected `(x, y, z)`"),
                );
                None
            }
        }
    }
}
