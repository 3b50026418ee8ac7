//! A recursive-descent parser for files without syntax errors, tried before the lalrpop parser.
//!
//! lalrpop's tables cost most of a small run's front end: a token goes through a dozen
//! reductions (`Atom` → `Postfix` → … → `Expr`), each moving a ~190-byte symbol on and off its
//! stack. This parser reads the same grammar (`grammar.lalrpop`) directly and builds the same
//! tree with the same actions ([`Ctx`]), but it has no error recovery and no messages: at the
//! first thing it does not expect — a syntax error, a lexical error, an expression nested more
//! than [`MAX_NESTING`] deep, or a rarely written form such as a `use` path with `/` — it gives up, and
//! `parse_module` runs the lalrpop parser, which reports. So it only has to agree with lalrpop
//! on files that lalrpop reads without a diagnostic; `syntax::tests` checks that on every
//! `.fbl` file of the repository and on mutations of them.

use super::actions::{Ctx, DExpr};
use super::ast::{
    Arg, BinOp, DefParam, ExprKind, Ident, Interval, Item, ItemKind, Module, Prop, Quantifier, TemporalOp, UnOp,
    UsePath,
};
use super::lexer::{LexReport, Lexer, Tok};
use crate::source::FileId;
use std::mem::discriminant;

type Token = (usize, Tok, usize);

/// The deepest nesting read here; deeper files (up to `MAX_EXPR_DEPTH`, 200) go to lalrpop,
/// whose stack is on the heap. A level costs a dozen frames of this parser (`expr` → `implies`
/// → … → `atom` → `expr`), a few KiB in a debug build, and tests run on 2 MiB stacks.
const MAX_NESTING: u32 = 48;

/// Gave up: the lalrpop parser is to read the file.
struct Bail;

type R<T> = Result<T, Bail>;

/// The module, when the file lexes without a diagnostic and parses without an error.
pub(super) fn parse(file: FileId, text: &str) -> Option<Module> {
    let mut report = LexReport::default();
    // About one token per four bytes in the examples; a guess, so the vector rarely regrows.
    let mut toks: Vec<Token> = Vec::with_capacity(text.len() / 4 + 16);
    for t in Lexer::new(file, text, &mut report) {
        toks.push(t.ok()?);
    }
    if !report.diags.is_empty() {
        return None;
    }
    let mut ctx = Ctx::new(file);
    let mut p = Parser {
        toks,
        pos: 0,
        prev_end: 0,
        nesting: 0,
        ctx: &mut ctx,
    };
    let module = p.module().ok()?;
    // The actions report expressions nested too deeply; lalrpop's run reports them in order.
    (ctx.diags.is_empty() && ctx.errors.is_empty()).then_some(module)
}

struct Parser<'c> {
    toks: Vec<Token>,
    pos: usize,
    /// The end of the last token taken: what lalrpop's `@R` is after it.
    prev_end: usize,
    /// Recursive descents open: one per level of the tree, at most [`MAX_NESTING`].
    nesting: u32,
    ctx: &'c mut Ctx,
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|t| &t.1)
    }

    fn peek_at(&self, k: usize) -> Option<&Tok> {
        self.toks.get(self.pos + k).map(|t| &t.1)
    }

    /// Whether the next token is `want` (payloads ignored).
    fn at(&self, want: &Tok) -> bool {
        self.peek().is_some_and(|t| discriminant(t) == discriminant(want))
    }

    /// The start of the next token: lalrpop's `@L` before it.
    fn start(&self) -> R<usize> {
        self.toks.get(self.pos).map(|t| t.0).ok_or(Bail)
    }

    fn bump(&mut self) -> R<Token> {
        let slot = self.toks.get_mut(self.pos).ok_or(Bail)?;
        let t = std::mem::replace(slot, (0, Tok::Error, 0));
        self.pos += 1;
        self.prev_end = t.2;
        Ok(t)
    }

    fn eat(&mut self, want: &Tok) -> bool {
        if self.at(want) {
            self.pos += 1;
            self.prev_end = self.toks[self.pos - 1].2;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, want: &Tok) -> R<()> {
        if self.eat(want) { Ok(()) } else { Err(Bail) }
    }

    /// One level deeper in the tree being built: every recursive call goes through here.
    fn nested<T>(&mut self, f: impl FnOnce(&mut Self) -> R<T>) -> R<T> {
        if self.nesting >= MAX_NESTING {
            return Err(Bail);
        }
        self.nesting += 1;
        let out = f(self);
        self.nesting -= 1;
        out
    }

    fn name(&mut self) -> R<Ident> {
        if !matches!(self.peek(), Some(Tok::Ident(_))) {
            return Err(Bail);
        }
        let (l, Tok::Ident(name), r) = self.bump()? else {
            return Err(Bail);
        };
        Ok(self.ctx.ident(l, name, r))
    }

    /// `Comma<T>` up to (not including) `close`: items separated by `,`, a trailing one allowed.
    fn comma<T>(&mut self, close: &Tok, mut item: impl FnMut(&mut Self) -> R<T>) -> R<Vec<T>> {
        let mut v = Vec::new();
        while !self.at(close) {
            v.push(item(self)?);
            if !self.eat(&Tok::Comma) {
                break;
            }
        }
        Ok(v)
    }

    fn module(&mut self) -> R<Module> {
        let mut items = Vec::new();
        while self.pos < self.toks.len() {
            let l = self.start()?;
            let kind = self.item_kind()?;
            items.push(Item {
                kind,
                span: self.ctx.span(l, self.prev_end),
            });
            self.eat(&Tok::Semi);
        }
        Ok(Module { items })
    }

    fn item_kind(&mut self) -> R<ItemKind> {
        let (_, kw, _) = self.bump()?;
        Ok(match kw {
            Tok::Mission => ItemKind::Mission(self.name()?),
            Tok::Use => ItemKind::Use(self.use_path()?),
            Tok::Param => {
                let name = self.name()?;
                let ty = if self.eat(&Tok::Colon) {
                    Some(self.type_name()?)
                } else {
                    None
                };
                self.expect(&Tok::Eq)?;
                let default = self.expr()?.expr;
                ItemKind::Param { name, ty, default }
            }
            Tok::Let => {
                let name = self.name()?;
                self.expect(&Tok::Eq)?;
                let value = self.expr()?.expr;
                ItemKind::Let { name, value }
            }
            Tok::World => ItemKind::World(self.expr()?.expr),
            Tok::Region => {
                let name = self.name()?;
                self.expect(&Tok::Eq)?;
                let shape = self.expr()?.expr;
                ItemKind::Region { name, shape }
            }
            Tok::Regions => {
                let name = self.name()?;
                self.expect(&Tok::Eq)?;
                let members = self.expr()?.expr;
                ItemKind::Regions { name, members }
            }
            Tok::Fleet => {
                let name = self.name()?;
                let size = if self.eat(&Tok::LBracket) {
                    let e = self.expr()?;
                    self.expect(&Tok::RBracket)?;
                    Some(e.expr)
                } else {
                    None
                };
                let props = if self.eat(&Tok::LBrace) {
                    let p = self.props()?;
                    self.expect(&Tok::RBrace)?;
                    p
                } else {
                    Vec::new()
                };
                ItemKind::Fleet { name, size, props }
            }
            Tok::Group => {
                let name = self.name()?;
                self.expect(&Tok::Eq)?;
                let members = self.expr()?.expr;
                ItemKind::Group { name, members }
            }
            Tok::Plan => {
                self.expect(&Tok::LBrace)?;
                let props = self.props()?;
                self.expect(&Tok::RBrace)?;
                ItemKind::Plan(props)
            }
            Tok::Def => {
                let name = self.name()?;
                self.expect(&Tok::LParen)?;
                let params = self.comma(&Tok::RParen, Self::def_param)?;
                self.expect(&Tok::RParen)?;
                self.expect(&Tok::Eq)?;
                let body = self.expr()?.expr;
                ItemKind::Def { name, params, body }
            }
            Tok::Spec => {
                self.expect(&Tok::Eq)?;
                ItemKind::Spec(self.expr()?.expr)
            }
            Tok::Minimize => ItemKind::Minimize(self.expr()?.expr),
            Tok::Via => ItemKind::Via(self.expr()?.expr),
            _ => return Err(Bail),
        })
    }

    /// `a::b::c` only; the file-system spellings (`/`, `.`, a leading `::`) are left to
    /// lalrpop, whose tree records them for the checker's messages.
    fn use_path(&mut self) -> R<UsePath> {
        let mut segments = vec![self.name()?];
        while self.eat(&Tok::ColonColon) {
            segments.push(self.name()?);
        }
        if matches!(self.peek(), Some(Tok::Slash | Tok::Dot)) {
            return Err(Bail);
        }
        Ok(UsePath {
            segments,
            rooted: None,
            slashes: Vec::new(),
        })
    }

    fn type_name(&mut self) -> R<Ident> {
        let word = match self.peek() {
            Some(Tok::Ident(_)) => return self.name(),
            Some(Tok::Region) => "region",
            Some(Tok::Fleet) => "fleet",
            Some(Tok::Group) => "group",
            Some(Tok::Regions) => "regions",
            _ => return Err(Bail),
        };
        let (l, _, r) = self.bump()?;
        Ok(self.ctx.ident(l, word.to_string(), r))
    }

    fn def_param(&mut self) -> R<DefParam> {
        let l = self.start()?;
        let name = self.name()?;
        self.expect(&Tok::Colon)?;
        let ty = self.type_name()?;
        Ok(DefParam {
            name,
            ty,
            span: self.ctx.span(l, self.prev_end),
        })
    }

    /// `Prop*`: `name = value` or `name <= value`, each followed by an optional `,` or `;`.
    fn props(&mut self) -> R<Vec<Prop>> {
        let mut props = Vec::new();
        while matches!(self.peek(), Some(Tok::Ident(_))) {
            let l = self.start()?;
            let name = self.name()?;
            let at_most = match self.bump()?.1 {
                Tok::Eq => false,
                Tok::Le => true,
                _ => return Err(Bail),
            };
            let value = self.expr()?.expr;
            props.push(Prop {
                name,
                at_most,
                value,
                span: self.ctx.span(l, self.prev_end),
            });
            if !self.eat(&Tok::Comma) {
                self.eat(&Tok::Semi);
            }
        }
        Ok(props)
    }

    fn expr(&mut self) -> R<DExpr> {
        match self.peek() {
            Some(Tok::Forall | Tok::Exists) => self.quant(),
            _ => self.implies(),
        }
    }

    fn quant(&mut self) -> R<DExpr> {
        let (l, kw, _) = self.bump()?;
        let q = match kw {
            Tok::Forall => Quantifier::Forall,
            _ => Quantifier::Exists,
        };
        let mut vars = vec![self.name()?];
        while self.eat(&Tok::Comma) {
            vars.push(self.name()?);
        }
        self.expect(&Tok::In)?;
        let domain = self.sum()?;
        let filter = if self.eat(&Tok::Comma) { Some(self.or()?) } else { None };
        self.expect(&Tok::Colon)?;
        let body = self.nested(Self::expr)?;
        Ok(self.ctx.quant(l, self.prev_end, q, vars, domain, filter, body))
    }

    /// `a -> b`, right-associative.
    fn implies(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let a = self.or()?;
        if !self.eat(&Tok::Arrow) {
            return Ok(a);
        }
        let b = self.nested(Self::implies)?;
        Ok(self.ctx.binary(l, self.prev_end, BinOp::Implies, a, b))
    }

    fn or(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let mut a = self.and()?;
        while self.eat(&Tok::OrOr) {
            let b = self.and()?;
            a = self.ctx.binary(l, self.prev_end, BinOp::Or, a, b);
        }
        Ok(a)
    }

    fn and(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let mut a = self.until()?;
        while self.eat(&Tok::AndAnd) {
            let b = self.until()?;
            a = self.ctx.binary(l, self.prev_end, BinOp::And, a, b);
        }
        Ok(a)
    }

    /// `a until I b` with unary operands; not associative.
    fn until(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let a = self.unary()?;
        if !self.eat(&Tok::Until) {
            return Ok(a);
        }
        let i = self.interval()?;
        let b = self.unary()?;
        Ok(self.ctx.until(l, self.prev_end, a, i, b))
    }

    fn unary(&mut self) -> R<DExpr> {
        let op = match self.peek() {
            Some(Tok::Bang) => None,
            Some(Tok::Always) => Some(TemporalOp::Always),
            Some(Tok::Eventually) => Some(TemporalOp::Eventually),
            _ => return self.cmp(),
        };
        let l = self.bump()?.0;
        match op {
            None => {
                let e = self.nested(Self::unary)?;
                Ok(self.ctx.unary(l, self.prev_end, UnOp::Not, e))
            }
            Some(op) => {
                let i = self.interval()?;
                let e = self.nested(Self::unary)?;
                Ok(self.ctx.temporal(l, self.prev_end, op, i, e))
            }
        }
    }

    fn interval(&mut self) -> R<(Interval, u32)> {
        let l = self.start()?;
        let lo_open = match self.bump()?.1 {
            Tok::LBracket => false,
            Tok::LParen => true,
            _ => return Err(Bail),
        };
        let lo = self.nested(Self::expr)?;
        self.expect(&Tok::Comma)?;
        let hi = self.nested(Self::expr)?;
        let hi_open = match self.bump()?.1 {
            Tok::RBracket => false,
            Tok::RParen => true,
            _ => return Err(Bail),
        };
        Ok(self.ctx.interval(l, self.prev_end, lo_open, lo, hi, hi_open))
    }

    /// `a OP b` for a comparison or `in`; not associative.
    fn cmp(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let a = self.sum()?;
        let op = match self.peek() {
            Some(Tok::Lt) => Some(BinOp::Lt),
            Some(Tok::Le) => Some(BinOp::Le),
            Some(Tok::Gt) => Some(BinOp::Gt),
            Some(Tok::Ge) => Some(BinOp::Ge),
            Some(Tok::EqEq) => Some(BinOp::Eq),
            Some(Tok::Ne) => Some(BinOp::Ne),
            Some(Tok::In) => None,
            _ => return Ok(a),
        };
        self.bump()?;
        let b = self.sum()?;
        Ok(match op {
            Some(op) => self.ctx.binary(l, self.prev_end, op, a, b),
            None => self.ctx.is_in(l, self.prev_end, a, b),
        })
    }

    fn sum(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let mut a = self.prod()?;
        loop {
            let op = match self.peek() {
                Some(Tok::Plus) => BinOp::Add,
                Some(Tok::Minus) => BinOp::Sub,
                _ => return Ok(a),
            };
            self.bump()?;
            let b = self.prod()?;
            a = self.ctx.binary(l, self.prev_end, op, a, b);
        }
    }

    fn prod(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let mut a = self.neg()?;
        loop {
            let op = match self.peek() {
                Some(Tok::Star) => BinOp::Mul,
                Some(Tok::Slash) => BinOp::Div,
                _ => return Ok(a),
            };
            self.bump()?;
            let b = self.neg()?;
            a = self.ctx.binary(l, self.prev_end, op, a, b);
        }
    }

    fn neg(&mut self) -> R<DExpr> {
        if !self.at(&Tok::Minus) {
            return self.postfix();
        }
        let l = self.bump()?.0;
        let e = self.nested(Self::neg)?;
        Ok(self.ctx.unary(l, self.prev_end, UnOp::Neg, e))
    }

    /// An atom followed by `.field` and `[index]` in any order.
    fn postfix(&mut self) -> R<DExpr> {
        let l = self.start()?;
        let mut e = self.atom()?;
        loop {
            if self.eat(&Tok::Dot) {
                let f = self.name()?;
                e = self.ctx.field(l, self.prev_end, e, f);
            } else if self.eat(&Tok::LBracket) {
                let i = self.nested(Self::expr)?;
                self.expect(&Tok::RBracket)?;
                e = self.ctx.index(l, self.prev_end, e, i);
            } else {
                return Ok(e);
            }
        }
    }

    fn atom(&mut self) -> R<DExpr> {
        match self.peek() {
            Some(Tok::Number(_)) => {
                let (l, Tok::Number(n), r) = self.bump()? else {
                    return Err(Bail);
                };
                Ok(self.ctx.number(l, r, n))
            }
            Some(Tok::True | Tok::False) => {
                let (l, t, r) = self.bump()?;
                Ok(self.ctx.leaf(l, r, ExprKind::Bool(matches!(t, Tok::True))))
            }
            Some(Tok::Ident(_)) => {
                let l = self.start()?;
                let f = self.name()?;
                if !self.eat(&Tok::LParen) {
                    return Ok(self.ctx.leaf(l, self.prev_end, ExprKind::Name(f)));
                }
                let args = self.comma(&Tok::RParen, Self::arg)?;
                self.expect(&Tok::RParen)?;
                Ok(self.ctx.call(l, self.prev_end, f, args))
            }
            Some(Tok::LParen) => {
                let l = self.bump()?.0;
                let first = self.nested(Self::expr)?;
                if self.eat(&Tok::RParen) {
                    return Ok(self.ctx.paren(l, self.prev_end, first));
                }
                let mut elems = vec![first];
                while self.eat(&Tok::Comma) {
                    // `(a, b,)`; `(a,)` is no tuple.
                    if elems.len() >= 2 && self.at(&Tok::RParen) {
                        break;
                    }
                    elems.push(self.nested(Self::expr)?);
                }
                if elems.len() < 2 {
                    return Err(Bail);
                }
                self.expect(&Tok::RParen)?;
                Ok(self.ctx.tuple(l, self.prev_end, elems))
            }
            Some(Tok::LBracket) => self.bracket(),
            Some(Tok::LBrace) => {
                let l = self.bump()?.0;
                let elems = self.comma(&Tok::RBrace, |p| p.nested(Self::expr))?;
                self.expect(&Tok::RBrace)?;
                Ok(self.ctx.list(l, self.prev_end, elems, true))
            }
            _ => Err(Bail),
        }
    }

    /// `[]`, `[a]`, `[a,]`, the range `[a, b]`, and the lists `[a, b, …]` (three or more, or
    /// a trailing comma after the second).
    fn bracket(&mut self) -> R<DExpr> {
        let l = self.bump()?.0;
        if self.eat(&Tok::RBracket) {
            return Ok(self.ctx.list(l, self.prev_end, Vec::new(), false));
        }
        let a = self.nested(Self::expr)?;
        if self.eat(&Tok::RBracket) {
            return Ok(self.ctx.list(l, self.prev_end, vec![a], false));
        }
        self.expect(&Tok::Comma)?;
        if self.eat(&Tok::RBracket) {
            return Ok(self.ctx.list(l, self.prev_end, vec![a], false));
        }
        let b = self.nested(Self::expr)?;
        if self.eat(&Tok::RBracket) {
            return Ok(self.ctx.range(l, self.prev_end, a, b));
        }
        self.expect(&Tok::Comma)?;
        let mut v = vec![a, b];
        v.extend(self.comma(&Tok::RBracket, |p| p.nested(Self::expr))?);
        self.expect(&Tok::RBracket)?;
        Ok(self.ctx.list(l, self.prev_end, v, false))
    }

    /// `value` or `name: value`.
    fn arg(&mut self) -> R<(Arg, u32)> {
        let l = self.start()?;
        let name = if matches!(self.peek(), Some(Tok::Ident(_))) && matches!(self.peek_at(1), Some(Tok::Colon)) {
            let n = self.name()?;
            self.bump()?;
            Some(n)
        } else {
            None
        };
        let value = self.nested(Self::expr)?;
        Ok(self.ctx.arg(l, self.prev_end, name, value))
    }
}
