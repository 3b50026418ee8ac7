//! Expressions: the evaluator that is also the type checker.
//!
//! [`Checker::eval`] turns an expression into a [`Val`] whose variant is its type. This module
//! owns literals and their units, names, fields of drones and points (the signals), indexing,
//! intervals of temporal operators (finite, non-negative, not inverted or empty), and the
//! temporal operators themselves; binary operators are in `operators`, calls in `builtins` and
//! `templates`, quantifiers in `quantifiers`.

use super::context::{Checker, Env, formula};
use super::formula::{Formula, FormulaKind, Interval, Signal, SignalKind};
use super::units::{Dimension, KNOWN_UNITS, parse_unit, unify_dim};
use super::value::{Lin, Term, Val, describe, fmt_num};
use crate::diag::{Code, Diagnostic, closest_name};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind, TemporalOp, UnOp};

const DRONE_FIELDS: &[&str] = &["x", "y", "z", "vx", "vy", "vz", "pos", "vel"];

impl Checker<'_> {
    /// Evaluates (and so type-checks) `e` in `env`; errors are reported and give
    /// [`Val::Error`], which every caller passes on silently.
    pub(super) fn eval(&mut self, env: &Env, e: &ast::Expr) -> Val {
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
                    Some((scale, dim)) => {
                        let v = Val::Num {
                            v: value * scale,
                            dim: Some(dim),
                            int: false,
                        };
                        self.finite(v, e.span)
                    }
                    None => self.err(
                        Diagnostic::error(Code::UnknownUnit, format!("unknown unit `{}`", u.text))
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
                    (a @ Val::Num { .. }, b) | (a, b @ Val::Num { .. }) => self.err(
                        Diagnostic::error(
                            Code::WrongType,
                            format!(
                                "a range needs two numbers, found {} and {}",
                                a.type_name(),
                                b.type_name()
                            ),
                        )
                        .primary(e.span, "expected `[lo, hi]` of numbers"),
                    ),
                    // `[goal, base]`, `[(0, 0), (1, 1)]`: a two-element array.
                    (a, b) => self.list_value(vec![a, b]),
                }
            }
            ExprKind::List(items) => {
                let vals = items.iter().map(|i| self.eval(env, i)).collect();
                self.list_value(vals)
            }
            ExprKind::Set(items) => self.set_value(env, items),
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
                        Diagnostic::error(Code::WrongType, format!("cannot negate {}", other.type_name()))
                            .primary(inner.span, "expected a number or a signal"),
                    ),
                }
            }
            ExprKind::Binary(op, l, r) => self.eval_binary(env, e, *op, l, r),
            ExprKind::In(l, r) => {
                let lv = self.eval(env, l);
                let rv = self.eval(env, r);
                self.membership(e, l, lv, r, rv)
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
                                    Code::IndexOutOfRange,
                                    format!("index {v} is out of range for a group of {} drones", g.len()),
                                )
                                .primary(
                                    idx.span,
                                    format!("valid indices are 0 to {}", g.len().saturating_sub(1)),
                                ),
                            )
                        }
                    }
                    (
                        Val::Regions(set),
                        Val::Num {
                            v,
                            dim: None,
                            int: true,
                        },
                    ) => self.region_index(set, v, idx.span),
                    (Val::Group(_) | Val::Regions(_), other) => self.err(
                        Diagnostic::error(
                            Code::WrongType,
                            format!("an index must be an integer, found {}", describe(&other)),
                        )
                        .primary(idx.span, "expected an integer"),
                    ),
                    (other, _) => self.err(
                        Diagnostic::error(
                            Code::WrongType,
                            format!(
                                "only fleets, groups and region arrays can be indexed, found {}",
                                other.type_name()
                            ),
                        )
                        .primary(base.span, "not a fleet, group or region array"),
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

    /// The `unit-mismatch` diagnostic for two operands of dimensions `a` and `b`.
    pub(super) fn mismatch(&self, span: Span, a: Option<Dimension>, b: Option<Dimension>) -> Diagnostic {
        let name = |d: Option<Dimension>| d.map_or("a number".to_string(), |d| d.to_string());
        Diagnostic::error(
            Code::UnitMismatch,
            format!("mismatched units: {} and {}", name(a), name(b)),
        )
        .primary(span, "these quantities cannot be combined")
        .help("write both sides in compatible units")
    }

    /// Reports a non-formula where `ctx` needs a formula.
    pub(super) fn expected_formula(&mut self, v: &Val, span: Span, ctx: &str) -> Val {
        self.err(
            Diagnostic::error(
                Code::WrongType,
                format!("{ctx} needs a formula, found {}", v.type_name()),
            )
            .primary(span, "not a formula")
            .help("formulas are comparisons (`d.z >= 1 m`), region tests (`d in goal`) and their combinations"),
        )
    }

    /// Converts a formula-like value into a formula (`true`/`false` become constants).
    pub(super) fn as_formula(&mut self, v: Val, span: Span, ctx: &str) -> Option<Formula> {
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

    /// A temporal operator's interval in seconds: finite, from 0 on, not inverted or empty.
    pub(super) fn interval(&mut self, env: &Env, iv: &ast::Interval) -> Option<Interval> {
        let lo = self.eval(env, &iv.lo);
        let hi = self.eval(env, &iv.hi);
        let time = |cx: &mut Self, v: Val, span: Span| -> Option<f64> {
            match v {
                Val::Num { v, dim, .. } if dim.is_none() || dim == Some(Dimension::TIME) => {
                    if v.is_finite() {
                        Some(v)
                    } else {
                        cx.diags.push(
                            Diagnostic::error(Code::UnboundedInterval, "interval bounds must be finite")
                                .primary(span, "not finite"),
                        );
                        None
                    }
                }
                Val::Error => None,
                other => {
                    cx.diags.push(
                        Diagnostic::error(
                            Code::UnitMismatch,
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
                    Code::NegativeInterval,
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
                    Code::InvertedInterval,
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
                    Code::EmptyInterval,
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
                        let mut d = Diagnostic::error(Code::UnknownField, format!("drones have no signal `{f}`"))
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
                    Diagnostic::error(Code::UnknownField, format!("points have no component `{other}`"))
                        .primary(field.span, "expected x, y or z"),
                ),
            },
            other => self.err(
                Diagnostic::error(
                    Code::UnknownField,
                    format!("{} has no field `{}`", other.type_name(), field.name),
                )
                .primary(span.to(field.span), "fields exist on drones (`d.x`, `d.vz`) and points"),
            ),
        }
    }
}
