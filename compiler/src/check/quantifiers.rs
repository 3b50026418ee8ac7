//! Quantifiers: `forall` and `exists` over fleets, groups and region arrays and sets,
//! unrolled at compile time.
//!
//! Several variables range over distinct members, in lexicographic order; a filter must be
//! decidable at compile time (`d < e`, `d in couriers`, `r != door`, `r in lit`). This module owns the rules for binding (`duplicate-name`), the
//! case limit, and how an empty quantifier folds (`forall` to true, `exists` to false).

use super::context::{Checker, Env, formula};
use super::formula::FormulaKind;
use super::value::Val;
use crate::diag::{Code, Diagnostic};
use crate::syntax::ast::{self, Quantifier};

impl Checker<'_> {
    /// `q vars in domain, filter: body`: one case per assignment of distinct members, joined
    /// by `&&` (forall) or `||` (exists).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn eval_quant(
        &mut self,
        env: &Env,
        e: &ast::Expr,
        q: Quantifier,
        vars: &[ast::Ident],
        domain: &ast::Expr,
        filter: Option<&ast::Expr>,
        body: &ast::Expr,
    ) -> Val {
        let members: Vec<Val> = match self.eval(env, domain) {
            Val::Group(g) => g.into_iter().map(Val::Drone).collect(),
            Val::Drone(d) => vec![Val::Drone(d)],
            Val::Regions(s) => s.members.into_iter().map(Val::Region).collect(),
            Val::Error => return Val::Error,
            other => {
                let mut d = Diagnostic::error(
                    Code::WrongType,
                    format!(
                        "quantifiers range over fleets, groups and region sets, found {}",
                        other.type_name()
                    ),
                )
                .primary(domain.span, "not a fleet, group or region set");
                if matches!(other, Val::Region(_) | Val::AnyOf(_)) {
                    d = d.help("quantify over an array or set of regions: `exists r in stones: ...`");
                }
                return self.err(d);
            }
        };
        for (i, v) in vars.iter().enumerate() {
            if vars[..i].iter().any(|w| w.name == v.name) {
                return self.err(
                    Diagnostic::error(Code::DuplicateName, format!("`{}` is bound twice", v.name))
                        .primary(v.span, "bound again here"),
                );
            }
        }
        // Assignments of distinct members to the variables, in lexicographic order.
        let k = vars.len();
        let n = members.len();
        let count = (0..k).fold(1f64, |acc, i| acc * (n.saturating_sub(i)) as f64);
        let limit = self.limits.formula_nodes;
        if count > limit as f64 {
            return self.err(
                Diagnostic::error(
                    Code::FormulaTooLarge,
                    format!("this quantifier expands to {count:.0} cases"),
                )
                .primary(e.span, "too many cases")
                .help("reduce the fleet sizes or the number of quantified variables")
                .note(format!("the limit is `--limit nodes={limit}`")),
            );
        }
        let mut parts = Vec::new();
        let mut idx = vec![0usize; k];
        let mut failed = false;
        'outer: loop {
            let distinct = (0..k).all(|i| (0..i).all(|j| idx[i] != idx[j]));
            if distinct && k > 0 && n > 0 {
                let mut inner = env.clone();
                for (v, &i) in vars.iter().zip(&idx) {
                    inner = inner.with(&v.name, members[i].clone());
                }
                let keep = match filter {
                    None => true,
                    Some(f) => match self.eval(&inner, f) {
                        Val::Bool(b) => b,
                        Val::Error => {
                            failed = true;
                            break 'outer;
                        }
                        other => {
                            self.err(
                                Diagnostic::error(Code::WrongType, format!("a quantifier filter must be decidable at compile time, found {}", other.type_name()))
                                    .primary(f.span, "not a compile-time condition")
                                    .help("filters compare drones (`d < e`, `d != e`) or regions (`r != door`), or test membership (`d in couriers`, `r in targets`)"),
                            );
                            failed = true;
                            break 'outer;
                        }
                    },
                };
                if keep {
                    match self.eval(&inner, body) {
                        Val::Formula(f) => parts.push(f),
                        Val::Bool(b) => parts.push(formula(
                            if b { FormulaKind::True } else { FormulaKind::False },
                            body.span,
                        )),
                        Val::Error => {
                            failed = true;
                            break 'outer;
                        }
                        other => {
                            self.expected_formula(&other, body.span, "a quantifier body");
                            failed = true;
                            break 'outer;
                        }
                    }
                }
            }
            // Next index tuple.
            let mut pos = k;
            loop {
                if pos == 0 {
                    break 'outer;
                }
                pos -= 1;
                idx[pos] += 1;
                if idx[pos] < n {
                    break;
                }
                idx[pos] = 0;
            }
        }
        if failed {
            return Val::Error;
        }
        if !self.count_node(e.span) {
            return Val::Error;
        }
        let kind = match (q, parts.is_empty()) {
            (Quantifier::Forall, true) => FormulaKind::True,
            (Quantifier::Exists, true) => FormulaKind::False,
            (Quantifier::Forall, false) => FormulaKind::And(parts),
            (Quantifier::Exists, false) => FormulaKind::Or(parts),
        };
        Val::Formula(formula(kind, e.span))
    }
}
