//! Helpers for the grammar's semantic actions: spans, and the expression-depth cap.
//!
//! Every expression nonterminal yields a [`DExpr`], the expression plus its depth. A node that
//! would be deeper than [`MAX_EXPR_DEPTH`] becomes `ExprKind::Error` right where it is built,
//! so a deep tree never exists — not in the result, and not on lalrpop's stack, where error
//! recovery would otherwise drop it with the (recursive) `Box` destructor. Children of a node
//! being replaced are at most [`MAX_EXPR_DEPTH`] deep, so dropping them is cheap and shallow.

use super::ast::{Arg, BinOp, Expr, ExprKind, Ident, Interval, Quantifier, TemporalOp, UnOp, UnitExpr};
use super::lexer::{LexError, NumberLit, Tok};
use crate::diag::{Code, Diagnostic};
use crate::source::{FileId, Span};
use lalrpop_util::ErrorRecovery;

/// The deepest expression the parser builds; later passes may recurse this far.
pub const MAX_EXPR_DEPTH: u32 = 200;

/// The depth of an expression that was replaced by an error for being too deep. It is the
/// largest `u32`, so `max` propagates it and every enclosing node is replaced too (and
/// reported only once).
const TOO_DEEP: u32 = u32::MAX;

pub(crate) type Recovery = ErrorRecovery<usize, Tok, LexError>;

/// The grammar's parameter: the file being parsed and what the actions report.
pub(crate) struct Ctx {
    pub(crate) file: FileId,
    pub(crate) errors: Vec<Recovery>,
    pub(crate) diags: Vec<Diagnostic>,
}

/// An expression and its depth (a leaf has depth 1).
pub(crate) struct DExpr {
    pub(crate) expr: Expr,
    pub(crate) depth: u32,
}

impl Ctx {
    pub(crate) fn new(file: FileId) -> Ctx {
        Ctx {
            file,
            errors: Vec::new(),
            diags: Vec::new(),
        }
    }

    pub(crate) fn span(&self, l: usize, r: usize) -> Span {
        Span::new(self.file, l, r)
    }

    pub(crate) fn ident(&self, l: usize, name: String, r: usize) -> Ident {
        Ident {
            name,
            span: self.span(l, r),
        }
    }

    /// A node over children whose deepest has depth `below`.
    fn node(&mut self, l: usize, r: usize, below: u32, kind: ExprKind) -> DExpr {
        let span = self.span(l, r);
        if below == TOO_DEEP {
            return DExpr {
                expr: Expr {
                    kind: ExprKind::Error,
                    span,
                },
                depth: TOO_DEEP,
            };
        }
        let depth = below + 1;
        if depth > MAX_EXPR_DEPTH {
            self.diags.push(
                Diagnostic::error(Code::NestingTooDeep, "expression nested too deeply")
                    .primary(span, format!("this is more than {MAX_EXPR_DEPTH} levels deep"))
                    .help("name parts of it with `let` or `def`"),
            );
            return DExpr {
                expr: Expr {
                    kind: ExprKind::Error,
                    span,
                },
                depth: TOO_DEEP,
            };
        }
        DExpr {
            expr: Expr { kind, span },
            depth,
        }
    }

    pub(crate) fn leaf(&mut self, l: usize, r: usize, kind: ExprKind) -> DExpr {
        self.node(l, r, 0, kind)
    }

    /// The error node left where recovery skipped input; the recovery record is kept for the
    /// diagnostic.
    pub(crate) fn error(&mut self, l: usize, r: usize, recovery: Recovery) -> DExpr {
        self.errors.push(recovery);
        self.leaf(l, r, ExprKind::Error)
    }

    pub(crate) fn number(&mut self, l: usize, r: usize, n: NumberLit) -> DExpr {
        let unit = n.unit.map(|u| UnitExpr {
            text: u.text,
            span: self.span(u.start, u.end),
        });
        self.leaf(
            l,
            r,
            ExprKind::Number {
                value: n.value,
                is_int: n.is_int,
                unit,
            },
        )
    }

    pub(crate) fn binary(&mut self, l: usize, r: usize, op: BinOp, a: DExpr, b: DExpr) -> DExpr {
        self.node(
            l,
            r,
            a.depth.max(b.depth),
            ExprKind::Binary(op, Box::new(a.expr), Box::new(b.expr)),
        )
    }

    pub(crate) fn is_in(&mut self, l: usize, r: usize, a: DExpr, b: DExpr) -> DExpr {
        self.node(
            l,
            r,
            a.depth.max(b.depth),
            ExprKind::In(Box::new(a.expr), Box::new(b.expr)),
        )
    }

    pub(crate) fn range(&mut self, l: usize, r: usize, a: DExpr, b: DExpr) -> DExpr {
        self.node(
            l,
            r,
            a.depth.max(b.depth),
            ExprKind::Range(Box::new(a.expr), Box::new(b.expr)),
        )
    }

    /// `[..]` with other than exactly two elements (or a trailing comma), or `{..}`.
    pub(crate) fn list(&mut self, l: usize, r: usize, elems: Vec<DExpr>, set: bool) -> DExpr {
        let below = elems.iter().map(|e| e.depth).max().unwrap_or(0);
        let elems = elems.into_iter().map(|e| e.expr).collect();
        self.node(
            l,
            r,
            below,
            if set {
                ExprKind::Set(elems)
            } else {
                ExprKind::List(elems)
            },
        )
    }

    pub fn index(&mut self, l: usize, r: usize, a: DExpr, i: DExpr) -> DExpr {
        self.node(
            l,
            r,
            a.depth.max(i.depth),
            ExprKind::Index(Box::new(a.expr), Box::new(i.expr)),
        )
    }

    pub(crate) fn unary(&mut self, l: usize, r: usize, op: UnOp, e: DExpr) -> DExpr {
        self.node(l, r, e.depth, ExprKind::Unary(op, Box::new(e.expr)))
    }

    pub(crate) fn paren(&mut self, l: usize, r: usize, e: DExpr) -> DExpr {
        self.node(l, r, e.depth, ExprKind::Paren(Box::new(e.expr)))
    }

    pub(crate) fn field(&mut self, l: usize, r: usize, e: DExpr, name: Ident) -> DExpr {
        self.node(l, r, e.depth, ExprKind::Field(Box::new(e.expr), name))
    }

    pub(crate) fn tuple(&mut self, l: usize, r: usize, elems: Vec<DExpr>) -> DExpr {
        let below = elems.iter().map(|e| e.depth).max().unwrap_or(0);
        self.node(
            l,
            r,
            below,
            ExprKind::Tuple(elems.into_iter().map(|e| e.expr).collect()),
        )
    }

    pub(crate) fn call(&mut self, l: usize, r: usize, f: Ident, args: Vec<(Arg, u32)>) -> DExpr {
        let below = args.iter().map(|a| a.1).max().unwrap_or(0);
        self.node(l, r, below, ExprKind::Call(f, args.into_iter().map(|a| a.0).collect()))
    }

    pub(crate) fn arg(&self, l: usize, r: usize, name: Option<Ident>, value: DExpr) -> (Arg, u32) {
        (
            Arg {
                name,
                value: value.expr,
                span: self.span(l, r),
            },
            value.depth,
        )
    }

    pub(crate) fn interval(
        &self,
        l: usize,
        r: usize,
        lo_open: bool,
        lo: DExpr,
        hi: DExpr,
        hi_open: bool,
    ) -> (Interval, u32) {
        let depth = lo.depth.max(hi.depth);
        (
            Interval {
                lo: Box::new(lo.expr),
                hi: Box::new(hi.expr),
                lo_open,
                hi_open,
                span: self.span(l, r),
            },
            depth,
        )
    }

    pub(crate) fn temporal(&mut self, l: usize, r: usize, op: TemporalOp, i: (Interval, u32), e: DExpr) -> DExpr {
        self.node(l, r, i.1.max(e.depth), ExprKind::Temporal(op, i.0, Box::new(e.expr)))
    }

    pub(crate) fn until(&mut self, l: usize, r: usize, a: DExpr, i: (Interval, u32), b: DExpr) -> DExpr {
        self.node(
            l,
            r,
            a.depth.max(i.1).max(b.depth),
            ExprKind::Until(Box::new(a.expr), i.0, Box::new(b.expr)),
        )
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn quant(
        &mut self,
        l: usize,
        r: usize,
        q: Quantifier,
        vars: Vec<Ident>,
        domain: DExpr,
        filter: Option<DExpr>,
        body: DExpr,
    ) -> DExpr {
        let below = domain.depth.max(body.depth).max(filter.as_ref().map_or(0, |f| f.depth));
        let kind = ExprKind::Quant {
            q,
            vars,
            domain: Box::new(domain.expr),
            filter: filter.map(|f| Box::new(f.expr)),
            body: Box::new(body.expr),
        };
        self.node(l, r, below, kind)
    }
}

/// The depth of an expression (a leaf is 1), computed with an explicit stack so that it is safe
/// on any tree.
pub fn expr_depth(e: &Expr) -> usize {
    let mut max = 0;
    let mut stack = vec![(e, 1usize)];
    while let Some((e, d)) = stack.pop() {
        max = max.max(d);
        visit_children(e, &mut |c| stack.push((c, d + 1)));
    }
    max
}

fn visit_children<'e>(e: &'e Expr, f: &mut impl FnMut(&'e Expr)) {
    match &e.kind {
        ExprKind::Number { .. } | ExprKind::Bool(_) | ExprKind::Name(_) | ExprKind::Error => {}
        ExprKind::Tuple(es) | ExprKind::List(es) | ExprKind::Set(es) => es.iter().for_each(f),
        ExprKind::Range(a, b) | ExprKind::Binary(_, a, b) | ExprKind::In(a, b) | ExprKind::Index(a, b) => {
            f(a);
            f(b);
        }
        ExprKind::Paren(a) | ExprKind::Unary(_, a) | ExprKind::Field(a, _) => f(a),
        ExprKind::Call(_, args) => args.iter().for_each(|a| f(&a.value)),
        ExprKind::Temporal(_, i, a) => {
            f(&i.lo);
            f(&i.hi);
            f(a);
        }
        ExprKind::Until(a, i, b) => {
            f(a);
            f(&i.lo);
            f(&i.hi);
            f(b);
        }
        ExprKind::Quant {
            domain, filter, body, ..
        } => {
            f(domain);
            if let Some(filter) = filter {
                f(filter);
            }
            f(body);
        }
    }
}
