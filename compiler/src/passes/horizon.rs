//! The horizon hrz(φ) in sample offsets (`docs/semantics.md` §6): the last sample index any
//! predicate is read at when the formula is evaluated at t = 0.
//!
//! Table form: ∧/∨ take the max of their children, ◇/□ add max W(I), U/R add max W(I) to both
//! operands (for the Until's φ₁ this is a safe upper bound). With plan-end clipping a clipped
//! window never reaches past its clip index. The seconds form (offset·dt') is for messages.

use crate::diag::{Code, Diagnostic};
use crate::ir::{Interval, Ir, NodeId, fmt_interval, fmt_secs};
use crate::source::Span;
use serde::Serialize;

/// hrz(φ): how far past t a formula reads, in samples and seconds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Horizon {
    /// hrz in sample offsets: the formula reads samples 0 ..= `samples`.
    pub samples: usize,
    /// hrz in seconds (`samples`·dt').
    pub seconds: f64,
    /// The temporal operators along the path that reaches the horizon, outermost first.
    #[serde(skip)]
    pub(crate) chain: Vec<NodeId>,
}

/// The horizon of `ir`.
pub(crate) fn horizon(ir: &Ir) -> Horizon {
    let n = ir.len();
    // Latest evaluation time of each node and the parent that set it.
    let mut latest = vec![0usize; n];
    let mut via = vec![usize::MAX; n];
    let mut reached = vec![false; n];
    reached[ir.root()] = true;
    for id in (0..n).rev() {
        if !reached[id] {
            continue;
        }
        let node = ir.node(id);
        let t = latest[id];
        let t_child = match node.window() {
            None => t,
            Some(w) => t + w.at(t).1,
        };
        for &c in node.children() {
            if !reached[c] || t_child > latest[c] {
                latest[c] = t_child;
                via[c] = id;
            }
            reached[c] = true;
        }
    }
    let (deepest, samples) = latest
        .iter()
        .copied()
        .enumerate()
        .filter(|&(i, _)| reached[i])
        .max_by_key(|&(i, t)| (t, usize::MAX - i))
        .unwrap_or((0, 0));
    let mut chain = Vec::new();
    let mut cur = deepest;
    while via[cur] != usize::MAX {
        cur = via[cur];
        if ir.node(cur).window().is_some_and(|w| w.hi > 0) {
            chain.push(cur);
        }
    }
    chain.reverse();
    Horizon {
        samples,
        seconds: samples as f64 * ir.sample_period,
        chain,
    }
}

/// The diagnostic for a horizon beyond the plan's last sample, labelled on the operator chain.
pub(crate) fn exceeds_plan(
    ir: &Ir,
    hz: &Horizon,
    plan_seconds: f64,
    waypoint_period: f64,
    plan_span: Span,
    strict: bool,
    intervals: &[Interval],
) -> Diagnostic {
    let what = if strict {
        "the strictified formula"
    } else {
        "the formula"
    };
    let mut d = Diagnostic::error(
        Code::HorizonExceedsPlan,
        format!(
            "horizon of {what} ({} s) exceeds the plan ({} s)",
            fmt_secs(hz.seconds),
            fmt_secs(plan_seconds)
        ),
    );
    let h = ir.sample_period;
    for (i, &id) in hz.chain.iter().enumerate() {
        let node = ir.node(id);
        let Some(w) = node.window() else { continue };
        let src = intervals.iter().find(|iv| iv.span == w.span()).map(fmt_interval);
        let msg = match src {
            Some(s) if strict => format!(
                "{s} reads up to {} s after its start once widened",
                fmt_secs(w.hi as f64 * h)
            ),
            Some(s) => format!("{s} reads up to {} s after its start", fmt_secs(w.hi as f64 * h)),
            None => format!("reads up to {} s after its start", fmt_secs(w.hi as f64 * h)),
        };
        let span = if w.span() == Span::default() {
            node.span
        } else {
            w.span()
        };
        d = if i == 0 {
            d.primary(span, msg)
        } else {
            d.secondary(span, msg)
        };
    }
    d = d.secondary(plan_span, format!("the plan lasts {} s", fmt_secs(plan_seconds)));
    // A plan is whole waypoint periods: suggest the shortest one that covers the horizon.
    let periods = (hz.seconds / waypoint_period - 1e-9).ceil().max(1.0);
    d = d.help(format!(
        "lengthen the plan to {} s ({periods} waypoint periods of {} s), or shorten the windows on this chain",
        fmt_secs(periods * waypoint_period),
        fmt_secs(waypoint_period)
    ));
    if strict {
        d = d.note(
            "strictification widens every universal window by one sample at each end; \
             the continuous-time guarantee needs those samples inside the plan",
        );
    }
    d
}

/// Every interval of a formula, to name them in messages.
pub(crate) fn intervals(f: &crate::check::formula::Formula) -> Vec<Interval> {
    use crate::check::formula::FormulaKind as K;
    let mut out = Vec::new();
    let mut stack = vec![f];
    while let Some(f) = stack.pop() {
        match &f.kind {
            K::True | K::False | K::Pred(_) => {}
            K::Not(a) => stack.push(a),
            K::And(fs) | K::Or(fs) => stack.extend(fs.iter()),
            K::Implies(a, b) => stack.extend([a.as_ref(), b.as_ref()]),
            K::Always(iv, a) | K::Eventually(iv, a) => {
                out.push(*iv);
                stack.push(a);
            }
            K::Until(iv, a, b) => {
                out.push(*iv);
                stack.extend([a.as_ref(), b.as_ref()]);
            }
        }
    }
    out
}
