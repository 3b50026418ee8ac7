//! Compile-time values: what an expression evaluates to during elaboration.

use super::formula::{DistTarget, Formula, Region, Signal, Smoothing};
use super::units::Dimension;

/// A variable of an affine expression: a drone signal, or a coordinate inside `polytope(...)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Term {
    Signal(Signal),
    Coord(u8),
}

/// Σ cᵢ·termᵢ + constant, with the dimension of the whole expression.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Lin {
    pub(crate) terms: Vec<(Term, f64)>,
    pub(crate) constant: f64,
    pub(crate) dim: Dimension,
}

impl Lin {
    pub(crate) fn term(t: Term, dim: Dimension) -> Lin {
        Lin {
            terms: vec![(t, 1.0)],
            constant: 0.0,
            dim,
        }
    }
    pub(crate) fn scale(mut self, c: f64) -> Lin {
        for t in &mut self.terms {
            t.1 *= c;
        }
        self.constant *= c;
        self
    }
    /// self + c·other (dimensions already checked).
    pub(crate) fn add_scaled(mut self, other: &Lin, c: f64) -> Lin {
        for (t, v) in &other.terms {
            match self.terms.iter_mut().find(|(u, _)| u == t) {
                Some(slot) => slot.1 += c * v,
                None => self.terms.push((*t, c * v)),
            }
        }
        self.constant += c * other.constant;
        self.terms.retain(|(_, v)| *v != 0.0);
        self.terms.sort_by_key(|t| t.0);
        self
    }
}

/// The members of a region array or set. Arrays keep what they are given, in order; sets
/// (`{..}`) drop repeated members. Both are indexed from 0.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RegionSet {
    pub(crate) members: Vec<Region>,
    /// Written as a set `{..}` rather than an array `[..]` (printing only).
    pub(crate) set: bool,
}

impl RegionSet {
    /// A set of `members` with repeats removed (first occurrence kept).
    pub(crate) fn set_of(members: impl IntoIterator<Item = Region>) -> RegionSet {
        let mut out: Vec<Region> = Vec::new();
        for m in members {
            if !out.contains(&m) {
                out.push(m);
            }
        }
        RegionSet {
            members: out,
            set: true,
        }
    }
}

/// A template (`def`): the module it was defined in and its item index there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TemplateRef {
    pub(crate) module: usize,
    pub(crate) item: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Val {
    /// A number in SI units; `dim: None` is a unit-less literal that adopts the expected unit.
    Num {
        v: f64,
        dim: Option<Dimension>,
        int: bool,
    },
    Bool(bool),
    /// `[lo, hi]`
    Range {
        lo: f64,
        hi: f64,
        dim: Option<Dimension>,
    },
    Tuple(Vec<Val>),
    /// `[a, b, c]` whose elements are not all regions (a prism's points); region arrays are
    /// [`Val::Regions`].
    List(Vec<Val>),
    Region(Region),
    /// A region array `[a, b]` or set `{a, b}`: distinct regions, in order.
    Regions(RegionSet),
    /// `any(S)`: the union of a set of regions, as the right side of `in`.
    AnyOf(Vec<Region>),
    Drone(usize),
    /// A fleet or group: drone indices in order.
    Group(Vec<usize>),
    Lin(Lin),
    Dist {
        drone: usize,
        target: DistTarget,
    },
    HalfSpace {
        normal: [f64; 3],
        offset: f64,
    },
    Formula(Formula),
    /// A bare word in a plan setting (`free_velocity`, `sound`).
    Symbol(String),
    Smoothing(Smoothing),
    Template(TemplateRef),
    /// Already reported; suppresses follow-up errors.
    Error,
}

impl Val {
    /// The type name used in messages.
    pub(crate) fn type_name(&self) -> String {
        match self {
            Val::Num {
                dim: None, int: true, ..
            } => "integer".into(),
            Val::Num { dim: None, .. } => "number".into(),
            Val::Num { dim: Some(d), .. } => d.to_string(),
            Val::Bool(_) => "bool".into(),
            Val::Range { .. } => "range".into(),
            Val::Tuple(v) => format!("{}-tuple", v.len()),
            Val::List(_) => "list".into(),
            Val::Region(_) => "region".into(),
            Val::Regions(s) if s.set => "region set".into(),
            Val::Regions(_) => "region array".into(),
            Val::AnyOf(_) => "union of regions (`any`)".into(),
            Val::Drone(_) => "drone".into(),
            Val::Group(_) => "group of drones".into(),
            Val::Lin(l) => format!("signal ({})", l.dim),
            Val::Dist { .. } => "distance signal".into(),
            Val::HalfSpace { .. } => "half-space".into(),
            Val::Formula(_) => "formula".into(),
            Val::Symbol(s) => format!("`{s}`"),
            Val::Smoothing(_) => "smoothing".into(),
            Val::Template(_) => "template".into(),
            Val::Error => "<error>".into(),
        }
    }
}

/// A number as written in a message: integers without a fractional part.
pub(super) fn fmt_num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

/// A value for a message: its type, or the number itself when it is a plain number.
pub(super) fn describe(v: &Val) -> String {
    match v {
        Val::Num { v, dim: None, .. } => format!("the number {}", fmt_num(*v)),
        other => other.type_name(),
    }
}
