//! What each named region is for in the mission: reached, avoided, or something else.
//!
//! A region is *reached* when some occurrence of `d in region` must hold (it is under an even
//! number of negations and not one alternative of a disjunction), *avoided* when every
//! occurrence must fail in that sense, and *other* otherwise (conditions such as
//! `(d in corridor) -> ...`, alternatives, unused regions).

use crate::check::formula::{Formula, FormulaKind, Mission, Predicate};
use serde::Serialize;

/// What a region is for in the mission.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Some occurrence of `d in region` must hold.
    Reached,
    /// Every occurrence must fail.
    Avoided,
    /// Conditions, alternatives, or unused.
    Other,
}

#[derive(Default, Clone, Copy)]
struct Uses {
    must_hold: bool,
    must_fail: bool,
    other: bool,
}

fn walk(f: &Formula, neg: bool, alternative: bool, uses: &mut dyn FnMut(&str, Uses)) {
    match &f.kind {
        FormulaKind::True | FormulaKind::False => {}
        FormulaKind::Pred(Predicate::In { region, .. }) => {
            if let Some(name) = &region.name {
                let u = match (alternative, neg) {
                    (true, _) => Uses {
                        other: true,
                        ..Uses::default()
                    },
                    (false, false) => Uses {
                        must_hold: true,
                        ..Uses::default()
                    },
                    (false, true) => Uses {
                        must_fail: true,
                        ..Uses::default()
                    },
                };
                uses(name, u);
            }
        }
        FormulaKind::Pred(_) => {}
        FormulaKind::Not(a) => walk(a, !neg, alternative, uses),
        FormulaKind::And(v) | FormulaKind::Or(v) => {
            // After pushing negations in, ∧ under ¬ is a disjunction and ∨ under ¬ a conjunction.
            let disjunction = matches!(f.kind, FormulaKind::Or(_)) != neg && v.len() > 1;
            v.iter().for_each(|a| walk(a, neg, alternative || disjunction, uses));
        }
        FormulaKind::Implies(a, b) => {
            // ¬a ∨ b; under ¬ it is a ∧ ¬b.
            walk(a, !neg, alternative || !neg, uses);
            walk(b, neg, alternative || !neg, uses);
        }
        FormulaKind::Always(_, a) | FormulaKind::Eventually(_, a) => walk(a, neg, alternative, uses),
        FormulaKind::Until(_, a, b) => {
            walk(a, neg, alternative, uses);
            walk(b, neg, alternative, uses);
        }
    }
}

/// The role of every named region, in declaration order.
pub fn region_roles(mission: &Mission) -> Vec<Role> {
    let names: Vec<&str> = mission.regions.iter().map(|r| r.name.as_str()).collect();
    let mut acc = vec![Uses::default(); names.len()];
    walk(&mission.spec, false, false, &mut |name, u| {
        if let Some(i) = names.iter().position(|n| *n == name) {
            acc[i].must_hold |= u.must_hold;
            acc[i].must_fail |= u.must_fail;
            acc[i].other |= u.other;
        }
    });
    acc.iter()
        .map(|u| match (u.must_hold, u.must_fail) {
            (true, _) => Role::Reached,
            (false, true) if !u.other => Role::Avoided,
            _ => Role::Other,
        })
        .collect()
}
