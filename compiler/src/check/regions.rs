//! Region arrays and sets, `any`, and membership (`d in R`).
//!
//! `[a, b, c]` is a region array and `{a, b, c}` a region set (nested sets and arrays flatten
//! into a set, repeats are dropped); both are indexed from 0 (`stones[2]`) and combine with
//! `+` (union) and `-` (difference). A declared array names its unnamed members after itself
//! (`stones[0]`, …), so the elaborated formula and `--emit ast` name every region. `any(S)` is
//! the union of S as the right side of `in`: `d in any(S)` elaborates to
//! `d in S[0] || d in S[1] || …`, exactly as `exists r in S: d in r` does. This module owns
//! those rules, `in` itself (region tests, group and set membership), and the comparison of
//! regions in quantifier filters (`r != door`).

use super::context::{Checker, Env, formula};
use super::formula::{FormulaKind, Predicate, Region};
use super::value::{RegionSet, Val};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, BinOp};

/// `S + T` (union, `add`) or `S - T` (difference) of regions or region sets, as a set.
pub(super) fn region_arith(add: bool, a: Val, b: Val) -> Val {
    let members = |v: Val| match v {
        Val::Regions(s) => s.members,
        Val::Region(r) => vec![r],
        _ => Vec::new(),
    };
    let (x, y) = (members(a), members(b));
    if add {
        Val::Regions(RegionSet::set_of(x.into_iter().chain(y)))
    } else {
        Val::Regions(RegionSet::set_of(x.into_iter().filter(|r| !y.contains(r))))
    }
}

impl Checker<'_> {
    /// The value of `[..]`: a region array when every element is a region, otherwise a list
    /// (a prism's points are a list of 2-tuples).
    pub(super) fn list_value(&mut self, items: Vec<Val>) -> Val {
        if items.iter().any(|v| matches!(v, Val::Error)) {
            return Val::Error;
        }
        if !items.is_empty() && items.iter().all(|v| matches!(v, Val::Region(_))) {
            let members = items
                .into_iter()
                .filter_map(|v| match v {
                    Val::Region(r) => Some(r),
                    _ => None,
                })
                .collect();
            return Val::Regions(RegionSet { members, set: false });
        }
        Val::List(items)
    }

    /// The value of `{..}`: the regions, arrays and sets it lists, as one set.
    pub(super) fn set_value(&mut self, env: &Env, items: &[ast::Expr]) -> Val {
        let mut members = Vec::new();
        for it in items {
            match self.eval(env, it) {
                Val::Region(r) => members.push(r),
                Val::Regions(s) => members.extend(s.members),
                Val::Error => return Val::Error,
                other => {
                    return self.err(
                        Diagnostic::error(
                            Code::WrongType,
                            format!("a set `{{..}}` holds regions, found {}", other.type_name()),
                        )
                        .primary(it.span, "not a region")
                        .help("sets list regions, region arrays or other sets: `{goal, base}`, `{stones, goal}`"),
                    );
                }
            }
        }
        Val::Regions(RegionSet::set_of(members))
    }

    /// A region array or set where one is needed; a single region is a set of one.
    pub(super) fn as_region_set(&mut self, v: Val, span: Span, what: &str) -> Option<RegionSet> {
        match v {
            Val::Regions(s) => Some(s),
            Val::Region(r) => Some(RegionSet {
                members: vec![r],
                set: true,
            }),
            Val::List(items) if items.is_empty() => Some(RegionSet {
                members: vec![],
                set: false,
            }),
            Val::Error => None,
            other => {
                self.diags.push(
                    Diagnostic::error(
                        Code::WrongType,
                        format!("{what} needs regions, found {}", other.type_name()),
                    )
                    .primary(span, "not a region array or set")
                    .help("write an array `[box(...), ...]` or a set `{a, b}` of regions"),
                );
                None
            }
        }
    }

    /// A declared `region NAME = [..]` or `regions NAME = {..}`: unnamed members are named
    /// `NAME[i]`; an empty one is `empty-region-set`.
    pub(super) fn declared_set(&mut self, name: &str, set: RegionSet, span: Span) -> Val {
        if set.members.is_empty() {
            return self.err(
                Diagnostic::error(Code::EmptyRegionSet, format!("`{name}` has no regions"))
                    .primary(span, "an empty array or set")
                    .help("list at least one region; quantifiers over an empty set fold to `true` (forall) or `false` (exists)"),
            );
        }
        let members = set
            .members
            .into_iter()
            .enumerate()
            .map(|(i, r)| Region {
                name: Some(r.name.unwrap_or_else(|| format!("{name}[{i}]"))),
                shape: r.shape,
            })
            .collect();
        Val::Regions(RegionSet { members, set: set.set })
    }

    /// `any(S)`: the union of the regions of S, as the right side of `in`.
    pub(super) fn builtin_any(&mut self, env: &Env, e: &ast::Expr, args: &[ast::Arg]) -> Val {
        if args.len() != 1 || args[0].name.is_some() {
            return self.err(
                Diagnostic::error(
                    Code::WrongArity,
                    format!("`any` takes one region array or set, found {} arguments", args.len()),
                )
                .primary(e.span, "expected `any(stones)`"),
            );
        }
        let v = self.eval(env, &args[0].value);
        match self.as_region_set(v, args[0].value.span, "`any`") {
            Some(s) => Val::AnyOf(s.members),
            None => Val::Error,
        }
    }

    /// `stones[i]`.
    pub(super) fn region_index(&mut self, set: RegionSet, i: f64, idx_span: Span) -> Val {
        if i >= 0.0 && (i as usize) < set.members.len() {
            return Val::Region(set.members[i as usize].clone());
        }
        let n = set.members.len();
        self.err(
            Diagnostic::error(
                Code::IndexOutOfRange,
                format!("index {i} is out of range for {n} regions"),
            )
            .primary(idx_span, format!("valid indices are 0 to {}", n.saturating_sub(1))),
        )
    }

    /// `r == s`, `r != s` between regions (same name and shape); other comparisons of regions
    /// are errors. `None` when the operands are not both regions.
    pub(super) fn region_compare(&mut self, e: &ast::Expr, op: BinOp, a: &Val, b: &Val) -> Option<Val> {
        let (Val::Region(x), Val::Region(y)) = (a, b) else {
            return None;
        };
        Some(match op {
            BinOp::Eq => Val::Bool(x == y),
            BinOp::Ne => Val::Bool(x != y),
            _ => self.err(
                Diagnostic::error(
                    Code::WrongType,
                    format!("regions are not ordered: `{}` cannot compare them", op.as_str()),
                )
                .primary(e.span, "unsupported comparison")
                .help("compare regions with `==` or `!=`, or test membership with `r in some_set`"),
            ),
        })
    }

    /// `l in r`: a drone in a region (a predicate) or in `any(S)` (their disjunction), a drone
    /// in a group or a region in a set (compile-time tests).
    pub(super) fn membership(&mut self, e: &ast::Expr, l: &ast::Expr, lv: Val, r: &ast::Expr, rv: Val) -> Val {
        match (lv, rv) {
            (Val::Error, _) | (_, Val::Error) => Val::Error,
            (Val::Drone(d), Val::Region(region)) => {
                if !self.count_node(e.span) {
                    return Val::Error;
                }
                Val::Formula(formula(FormulaKind::Pred(Predicate::In { drone: d, region }), e.span))
            }
            (Val::Drone(d), Val::AnyOf(regions)) => {
                let mut parts = Vec::with_capacity(regions.len());
                for region in regions {
                    if !self.count_node(e.span) {
                        return Val::Error;
                    }
                    parts.push(formula(FormulaKind::Pred(Predicate::In { drone: d, region }), e.span));
                }
                match parts.len() {
                    0 => Val::Bool(false),
                    1 => Val::Formula(parts.remove(0)),
                    _ => {
                        if !self.count_node(e.span) {
                            return Val::Error;
                        }
                        Val::Formula(formula(FormulaKind::Or(parts), e.span))
                    }
                }
            }
            (Val::Drone(d), Val::Group(g)) => Val::Bool(g.contains(&d)),
            (Val::Drone(_), s @ Val::Regions(_)) => self.err(
                Diagnostic::error(
                    Code::WrongType,
                    format!("`in` tests one region, found {}", s.type_name()),
                )
                .primary(r.span, "several regions")
                .help("for \"in one of them\" write `d in any(...)`, or quantify: `exists r in ...: d in r`"),
            ),
            (Val::Drone(_), other) => self.err(
                Diagnostic::error(
                    Code::WrongType,
                    format!("expected a region after `in`, found {}", other.type_name()),
                )
                .primary(r.span, "not a region")
                .help("declare one with `region goal = box(...)`"),
            ),
            (Val::Region(x), Val::Regions(s)) => Val::Bool(s.members.contains(&x)),
            (Val::Region(x), Val::AnyOf(s)) => Val::Bool(s.contains(&x)),
            (Val::Region(_), other) if !matches!(other, Val::Drone(_)) => self.err(
                Diagnostic::error(
                    Code::WrongType,
                    format!(
                        "a region is tested against a region array or set, found {}",
                        other.type_name()
                    ),
                )
                .primary(r.span, "not a set of regions"),
            ),
            (other, _) => self.err(
                Diagnostic::error(
                    Code::WrongType,
                    format!("expected a drone before `in`, found {}", other.type_name()),
                )
                .primary(l.span, "not a drone")
                .help("quantify over a fleet: `forall d in drones: d in goal`"),
            ),
        }
    }
}
