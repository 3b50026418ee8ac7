//! Calls and the built-in functions: `box`, `ball`, `polytope`, `dist`, `sound` and `lse`.
//!
//! A call names a template (expanded by `templates`) or a built-in. This module owns the
//! argument rules of the built-ins (named arguments, their forms, missing and duplicate ones),
//! the rules for a region to have volume, and `dist`'s rule against a drone's distance to
//! itself.

use super::context::{Checker, Env};
use super::formula::{Aabb, DistTarget, Region, Shape, Smoothing, SmoothingKind};
use super::units::Dimension;
use super::value::{Lin, Term, Val, describe, fmt_num};
use crate::diag::{Code, Diagnostic, closest_name};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind};
use std::collections::HashMap;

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

    fn named_args<'a>(
        &mut self,
        call: &str,
        args: &'a [ast::Arg],
        allowed: &[&str],
    ) -> Option<HashMap<String, &'a ast::Arg>> {
        let mut out = HashMap::new();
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

    fn length_range(&mut self, env: &Env, a: &ast::Arg) -> Option<(f64, f64)> {
        match self.eval(env, &a.value) {
            Val::Range { lo, hi, dim } if dim.is_none() || dim == Some(Dimension::LENGTH) => {
                if hi < lo {
                    self.diags.push(
                        Diagnostic::error(Code::InvertedRange, format!("the range [{lo}, {hi}] is inverted"))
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
                        Code::WrongType,
                        format!("expected a range of lengths, found {}", other.type_name()),
                    )
                    .primary(a.value.span, "expected `[lo, hi]` in metres"),
                );
                None
            }
        }
    }

    fn builtin_box(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        let named = match self.named_args("box", args, &["x", "y", "z", "center", "half", "lo", "hi"]) {
            Some(n) => n,
            None => return Val::Error,
        };
        let has = |k: &str| named.contains_key(k);
        let (lo, hi) = if has("x") || has("y") || has("z") {
            if has("center") || has("half") || has("lo") || has("hi") {
                return self.err(
                    Diagnostic::error(Code::WrongArity, "mix of box forms")
                        .primary(e.span, "use either x/y/z ranges, center/half, or lo/hi"),
                );
            }
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for (a, k) in ["x", "y", "z"].iter().enumerate() {
                let Some(arg) = named.get(*k) else {
                    return self.err(
                        Diagnostic::error(Code::MissingArgument, format!("`box` needs a `{k}` range"))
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
                    Diagnostic::error(
                        Code::MissingArgument,
                        "`box(center: ..)` needs both `center` and `half`",
                    )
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
                            Code::WrongType,
                            format!("a half-width is a length, found {}", other.type_name()),
                        )
                        .primary(h.value.span, "expected a length"),
                    );
                }
            };
            if half.iter().any(|h| *h < 0.0) {
                return self.err(
                    Diagnostic::error(Code::InvertedRange, "a half-width is negative")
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
                    Diagnostic::error(Code::MissingArgument, "`box(lo: .., hi: ..)` needs both corners")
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
                    Diagnostic::error(Code::InvertedRange, "the box's `hi` corner is below its `lo` corner")
                        .primary(e.span, "inverted box"),
                );
            }
            (lo, hi)
        } else {
            return self.err(
                Diagnostic::error(Code::MissingArgument, "`box` needs its extent")
                    .primary(e.span, "no arguments")
                    .help("write `box(x: [..], y: [..], z: [..])` or `box(center: (..), half: ..)`"),
            );
        };
        if (0..3).any(|a| hi[a] <= lo[a]) {
            let axis = (0..3).find(|a| hi[*a] <= lo[*a]).unwrap_or(0);
            return self.err(
                Diagnostic::error(Code::EmptyRegion, "this box has zero volume")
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
        let Some(named) = self.named_args("ball", args, &["center", "radius"]) else {
            return Val::Error;
        };
        let (Some(c), Some(r)) = (named.get("center"), named.get("radius")) else {
            return self.err(
                Diagnostic::error(Code::MissingArgument, "`ball` needs `center` and `radius`")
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
                        Diagnostic::error(Code::EmptyRegion, format!("a ball of radius {v} has no volume"))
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
                    Code::UnitMismatch,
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
                    Diagnostic::error(
                        Code::UnknownArgument,
                        "`polytope` takes inequalities, not named arguments",
                    )
                    .primary(n.span, "unexpected name"),
                );
            }
            match self.eval(&inner, &a.value) {
                Val::HalfSpace { normal, offset } => {
                    if normal.iter().all(|c| *c == 0.0) {
                        return self.err(
                            Diagnostic::error(Code::WrongType, "this inequality does not mention x, y or z")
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
                            Code::WrongType,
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
                Diagnostic::error(Code::MissingArgument, "`polytope` needs at least one inequality")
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

    /// A point `(x, y, z)` of lengths.
    pub(super) fn as_point(&mut self, v: Val, span: Span, what: &str) -> Option<[f64; 3]> {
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
