//! The surface syntax tree of a `.fbl` file, with byte spans on every node.
//!
//! The parser produces it and never interprets it: names, units and types are resolved by
//! `check`. Syntax errors that the parser recovered from leave `Item::Error` / `ExprKind::Error`
//! nodes behind; later passes skip them silently so one mistake is reported once.

use crate::source::Span;

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub(crate) name: String,
    pub(crate) span: Span,
}

/// A whole source file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Module {
    /// The declarations in source order.
    pub items: Vec<Item>,
}

/// One top-level declaration.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    /// Which declaration it is.
    pub kind: ItemKind,
    /// The whole declaration.
    pub span: Span,
}

/// The top-level declarations of the language.
#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    /// `mission NAME`
    Mission(Ident),
    /// `use std::a::b`, `use arena`, `use lib::arena` — the path after `use`.
    Use(UsePath),
    /// `param NAME: TYPE = DEFAULT` (the type is optional).
    Param {
        /// The parameter's name.
        name: Ident,
        /// The declared type, if written.
        ty: Option<Ident>,
        /// The default value.
        default: Expr,
    },
    /// `let NAME = EXPR`
    Let {
        /// The constant's name.
        name: Ident,
        /// Its value.
        value: Expr,
    },
    /// `world EXPR`
    World(Expr),
    /// `region NAME = EXPR` (a shape, or an array or set of regions)
    Region {
        /// The region's name.
        name: Ident,
        /// The shape (or array or set) expression.
        shape: Expr,
    },
    /// `regions NAME = EXPR` (an array `[a, b]` or a set `{a, b}` of regions)
    Regions {
        /// The name of the array or set.
        name: Ident,
        /// The array or set expression.
        members: Expr,
    },
    /// `fleet NAME[SIZE] { PROPS }`; without `[SIZE]` the fleet is one drone named NAME.
    Fleet {
        /// The fleet's name.
        name: Ident,
        /// The `[SIZE]` expression, if written.
        size: Option<Expr>,
        /// The `{ }` properties (speed and acceleration bounds, start).
        props: Vec<Prop>,
    },
    /// `group NAME = EXPR` (e.g. `couriers + scouts`).
    Group {
        /// The group's name.
        name: Ident,
        /// The fleets and groups it joins.
        members: Expr,
    },
    /// `plan { PROPS }`
    Plan(Vec<Prop>),
    /// `def NAME(PARAMS) = BODY`
    Def {
        /// The template's name.
        name: Ident,
        /// The declared parameters.
        params: Vec<DefParam>,
        /// The formula the template expands to.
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
    pub(crate) segments: Vec<Ident>,
    /// A leading `/` or `::` (an absolute path).
    pub(crate) rooted: Option<Span>,
    /// Every `/` written between segments.
    pub(crate) slashes: Vec<Span>,
}

/// `NAME = EXPR` inside `fleet { }` or `plan { }`.
#[derive(Clone, Debug, PartialEq)]
pub struct Prop {
    pub(crate) name: Ident,
    /// Written `name <= value` (a bound: `speed <= 1 m/s`) rather than `name = value`.
    pub(crate) at_most: bool,
    /// The value.
    pub value: Expr,
    /// The whole property.
    pub span: Span,
}

/// `NAME: TYPE` in a `def` parameter list.
#[derive(Clone, Debug, PartialEq)]
pub struct DefParam {
    pub(crate) name: Ident,
    pub(crate) ty: Ident,
    /// The whole parameter.
    pub span: Span,
}

/// An expression (numbers, names, calls, formulas: the grammar does not tell them apart).
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub(crate) kind: ExprKind,
    /// The whole expression.
    pub span: Span,
}

/// A unit written after a number: `s`, `ms`, `m/s`, `m/s^2`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct UnitExpr {
    /// The unit as written, e.g. `m/s^2` (whitespace removed).
    pub(crate) text: String,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum BinOp {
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
    pub(crate) fn as_str(self) -> &'static str {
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
pub(crate) enum UnOp {
    /// `!`
    Not,
    /// unary `-`
    Neg,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum TemporalOp {
    /// `always` / `G`
    Always,
    /// `eventually` / `F`
    Eventually,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Quantifier {
    Forall,
    Exists,
}

/// `[a, b]`, `(a, b]`, `[a, b)` or `(a, b)` after a temporal operator.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Interval {
    pub lo: Box<Expr>,
    pub hi: Box<Expr>,
    pub lo_open: bool,
    pub hi_open: bool,
    pub span: Span,
}

/// One argument of a call; `name` is set for `name: value`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Arg {
    pub(crate) name: Option<Ident>,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ExprKind {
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
