//! The surface syntax tree of a `.fbl` file, with byte spans on every node.
//!
//! The parser produces it and never interprets it: names, units and types are resolved by
//! `check`. Syntax errors that the parser recovered from leave `Item::Error` / `ExprKind::Error`
//! nodes behind; later passes skip them silently so one mistake is reported once.

use crate::source::Span;

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A whole source file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Module {
    pub items: Vec<Item>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub kind: ItemKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    /// `mission NAME`
    Mission(Ident),
    /// `use std::a::b`, `use arena`, `use lib::arena` — the path after `use`.
    Use(UsePath),
    /// `param NAME: TYPE = DEFAULT` (the type is optional).
    Param {
        name: Ident,
        ty: Option<Ident>,
        default: Expr,
    },
    /// `let NAME = EXPR`
    Let { name: Ident, value: Expr },
    /// `world EXPR`
    World(Expr),
    /// `region NAME = EXPR` (a shape, or an array or set of regions)
    Region { name: Ident, shape: Expr },
    /// `regions NAME = EXPR` (an array `[a, b]` or a set `{a, b}` of regions)
    Regions { name: Ident, members: Expr },
    /// `fleet NAME[SIZE] { PROPS }`; without `[SIZE]` the fleet is one drone named NAME.
    Fleet {
        name: Ident,
        size: Option<Expr>,
        props: Vec<Prop>,
    },
    /// `group NAME = EXPR` (e.g. `couriers + scouts`).
    Group { name: Ident, members: Expr },
    /// `plan { PROPS }`
    Plan(Vec<Prop>),
    /// `def NAME(PARAMS) = BODY`
    Def {
        name: Ident,
        params: Vec<DefParam>,
        body: Expr,
    },
    /// `spec = FORMULA`
    Spec(Expr),
    /// `minimize COST` or `minimize WEIGHT * COST` (a secondary objective).
    Minimize(Expr),
    /// `via FORMULA`: a hint that shapes the planner's initial guess, not part of φ.
    Via(Expr),
    /// A declaration the parser could not read; already reported.
    Error,
}

/// The path of a `use`, as written. Module paths are names separated by `::`; the parser also
/// reads the file-system spellings people try (`..`, `.`, a leading `/` or `::`, `/` between
/// segments) so that the checker can reject them with a located message.
#[derive(Clone, Debug, PartialEq)]
pub struct UsePath {
    /// The segments; a segment written `..` or `.` keeps that text as its name.
    pub segments: Vec<Ident>,
    /// A leading `/` or `::` (an absolute path).
    pub rooted: Option<Span>,
    /// Every `/` written between segments.
    pub slashes: Vec<Span>,
}

/// `NAME = EXPR` inside `fleet { }` or `plan { }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Prop {
    pub name: Ident,
    /// Written `name <= value` (a bound: `speed <= 1 m/s`) rather than `name = value`.
    pub at_most: bool,
    pub value: Expr,
    pub span: Span,
}

/// `NAME: TYPE` in a `def` parameter list.
#[derive(Clone, Debug, PartialEq)]
pub struct DefParam {
    pub name: Ident,
    pub ty: Ident,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

/// A unit written after a number: `s`, `ms`, `m/s`, `m/s^2`.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitExpr {
    /// The unit as written, e.g. `m/s^2` (whitespace removed).
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    And,
    Or,
    Implies,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl BinOp {
    pub fn as_str(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::And => "&&",
            BinOp::Or => "||",
            BinOp::Implies => "->",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnOp {
    /// `!`
    Not,
    /// unary `-`
    Neg,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TemporalOp {
    /// `always` / `G`
    Always,
    /// `eventually` / `F`
    Eventually,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantifier {
    Forall,
    Exists,
}

/// `[a, b]`, `(a, b]`, `[a, b)` or `(a, b)` after a temporal operator.
#[derive(Clone, Debug, PartialEq)]
pub struct Interval {
    pub lo: Box<Expr>,
    pub hi: Box<Expr>,
    pub lo_open: bool,
    pub hi_open: bool,
    pub span: Span,
}

/// One argument of a call; `name` is set for `name: value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A numeric literal as written, with its optional unit: `4`, `0.1 m`, `2 m/s^2`.
    Number {
        value: f64,
        is_int: bool,
        unit: Option<UnitExpr>,
    },
    Bool(bool),
    /// A name: a parameter, `let`, region, fleet, group, bound drone, or template parameter.
    Name(Ident),
    /// `( a, b, c )` with two or more elements: a point or vector.
    Tuple(Vec<Expr>),
    /// `[a, b]` outside a temporal operator: a closed range, as in `box(x: [-2, 2], ...)`, or
    /// an array of two elements (`[goal, base]`); the checker decides by the elements.
    Range(Box<Expr>, Box<Expr>),
    /// `[a]`, `[a, b, c, ...]`, `[]` or `[a, b,]`: an array (of regions, or of a prism's points).
    List(Vec<Expr>),
    /// `{a, b, c}`: a set of regions.
    Set(Vec<Expr>),
    /// `( e )`, kept so that spans and pretty-printing follow the source.
    Paren(Box<Expr>),
    Unary(UnOp, Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `d in R`
    In(Box<Expr>, Box<Expr>),
    /// `e.field` (`d.x`, `d.vz`, `d.pos`)
    Field(Box<Expr>, Ident),
    /// `e[i]` (`drones[3]`)
    Index(Box<Expr>, Box<Expr>),
    /// `f(args)`: a built-in (`box`, `ball`, `polytope`, `dist`, `lse`, ...) or a template.
    Call(Ident, Vec<Arg>),
    /// `always I φ`, `eventually I φ`
    Temporal(TemporalOp, Interval, Box<Expr>),
    /// `φ until I ψ`
    Until(Box<Expr>, Interval, Box<Expr>),
    /// `forall d, e in G, FILTER: φ` — binders, the fleet/group, an optional filter, the body.
    Quant {
        q: Quantifier,
        vars: Vec<Ident>,
        domain: Box<Expr>,
        filter: Option<Box<Expr>>,
        body: Box<Expr>,
    },
    /// An expression the parser could not read; already reported.
    Error,
}
