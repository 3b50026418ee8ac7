//! Binary operators, with units: logic, arithmetic and comparisons.
//!
//! Owns the rules that make a predicate: arithmetic keeps signals affine (`nonlinear-signal`)
//! and units consistent (`unit-mismatch`); a comparison of affine signal expressions becomes a
//! predicate `expr >= 0` (or, inside `polytope`, a half-space), a comparison of `dist` with a
//! length becomes a distance predicate, and `==`/`!=` on signals are rejected. Long `&&`/`||`
//! chains are flattened without recursion.

use super::context::{Checker, Env, formula};
use super::formula::{Affine, DistOp, FormulaKind, Predicate};
use super::regions::region_arith;
use super::units::{Dimension, mul_dim, unify_dim};
use super::value::{Lin, Term, Val};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, BinOp, ExprKind};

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

impl Checker<'_> {
    /// A binary operator: logic chains, arithmetic (`arith`) or a comparison (`compare`).
    pub(super) fn eval_binary(&mut self, env: &Env, e: &ast::Expr, op: BinOp, l: &ast::Expr, r: &ast::Expr) -> Val {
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
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => {
                let v = self.arith(e, op, lv, l.span, rv, r.span);
                self.finite(v, e.span)
            }
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => {
                self.compare(e, op, lv, l.span, rv, r.span)
            }
            BinOp::And | BinOp::Or => unreachable!("handled above"),
        }
    }

    /// Constant arithmetic must stay finite: an overflow to ±∞ (or ∞ − ∞) would reach the
    /// formula as a bound or coefficient no robustness can be computed with.
    pub(super) fn finite(&mut self, v: Val, span: Span) -> Val {
        let bad = match &v {
            Val::Num { v, .. } => Some(*v).filter(|x| !x.is_finite()),
            Val::Lin(l) => std::iter::once(l.constant)
                .chain(l.terms.iter().map(|(_, c)| *c))
                .find(|x| !x.is_finite()),
            _ => None,
        };
        let Some(bad) = bad else { return v };
        self.err(
            Diagnostic::error(
                Code::NonFiniteValue,
                format!("this value overflows to {bad}: it is not a finite number"),
            )
            .primary(span, "not finite")
            .note("numbers are 64-bit floats: magnitudes above about 1.8e308 overflow")
            .help("check the magnitudes and units of the operands"),
        )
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
                        .err(Diagnostic::error(Code::DivisionByZero, "division by zero").primary(rs, "this is zero"));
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
                        .err(Diagnostic::error(Code::DivisionByZero, "division by zero").primary(rs, "this is zero"));
                }
                let d = a.dim.per(dim.unwrap_or(Dimension::NONE));
                let mut s = a.scale(1.0 / v);
                s.dim = d;
                Lin(s)
            }
            (BinOp::Mul | BinOp::Div, Lin(_), Lin(_)) | (BinOp::Div, Num { .. }, Lin(_)) => self.err(
                Diagnostic::error(Code::NonlinearSignal, "signals can only be combined affinely")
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
            (BinOp::Add | BinOp::Sub, a @ (Region(_) | Regions(_)), b @ (Region(_) | Regions(_))) => {
                region_arith(op == BinOp::Add, a, b)
            }
            (BinOp::Add | BinOp::Sub, Tuple(a), Tuple(b)) if a.len() == b.len() => {
                let mut out = Vec::new();
                for (x, y) in a.into_iter().zip(b) {
                    out.push(self.arith(e, op, x, ls, y, rs));
                }
                Tuple(out)
            }
            (_, a, b) => self.err(
                Diagnostic::error(
                    Code::WrongType,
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
        if let Some(v) = self.region_compare(e, op, &lv, &rv) {
            return v;
        }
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
                            Code::InvalidBound,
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
                        Code::EqualityOnSignal,
                        format!("`{}` on a signal has no useful robustness", op.as_str()),
                    )
                    .primary(e.span, "signals are compared with `<=`, `>=`, `<` or `>`")
                    .help("to stay near a value, bound it on both sides: `x >= a && x <= b`"),
                )
            }
            (a, b) => self.err(
                Diagnostic::error(
                    Code::WrongType,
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
                Diagnostic::error(Code::WrongType, "a half-space cannot mention drone signals")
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
                Diagnostic::error(
                    Code::UnitMismatch,
                    format!("a predicate in {} is not supported", diff.dim),
                )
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
}
