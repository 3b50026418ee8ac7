//! Exact dense-time satisfaction: the satisfaction set of every IR node over [0, T_plan].
//!
//! Predicates get their sets from certified sign cells of their polynomials (one isolation
//! per segment); ∧/∨ intersect and unite; □, ◇, U and R apply the interval-set operators of
//! [`super::timeset`], which read each window's interval in seconds with its open and closed
//! ends (never the sample offsets). Each node carries an inner and an outer set; φ holds at 0
//! when 0 is in the root's inner set, and fails when 0 is outside its outer set. Between the
//! two lies only what the arithmetic cannot resolve: robustness within rounding of zero.

use super::Options;
use super::roots::{Sign, sign_cells};
use super::signal::{Fleet, NodePolys, PredPolys, SignSource};
use super::timeset::{Dir, Span, TimeSet};
use crate::ir::{Ir, NodeId, NodeKind};
use serde::Serialize;

/// The satisfaction sets of every node of one IR.
#[derive(Clone, Debug)]
pub struct Satisfaction {
    pub(crate) inner: Vec<TimeSet>,
    pub(crate) outer: Vec<TimeSet>,
    pub(crate) domain: Span,
}

/// Whether φ holds at t = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// φ provably holds at t = 0 in continuous time.
    Satisfied,
    /// φ provably fails at t = 0 in continuous time.
    Violated,
    /// Robustness is zero up to rounding: the satisfaction set's boundary passes through 0.
    Undecided,
}

impl Verdict {
    /// `satisfied`, `violated` or `undecided`, as reports print it.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Satisfied => "satisfied",
            Verdict::Violated => "violated",
            Verdict::Undecided => "undecided",
        }
    }
}

/// Where the plan first breaks φ: the earliest violating instant of the deepest universal
/// operator, and the subformula that fails there.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// The universal operator (or predicate) that fails.
    pub node: NodeId,
    /// The earliest violating instant, seconds.
    pub time: f64,
    /// The drones the failing subformula reads.
    pub drones: Vec<usize>,
}

fn global(s0: f64, x: f64) -> f64 {
    s0 + x
}

fn pred_sets(polys: NodePolys<'_>, fleet: &Fleet, opts: &Options, domain: Span) -> (TimeSet, TimeSet) {
    let (mut pos, mut neg, mut unknown) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..polys.len() {
        let poly = polys.get(k);
        let (s0, s1) = (fleet.start(k), fleet.start(k + 1));
        let whole = Span::closed(s0, s1);
        match poly.sign_poly() {
            SignSource::Positive => pos.push(whole),
            SignSource::Negative => neg.push(whole),
            SignSource::Poly(q) => {
                let dur = fleet.segment_duration(k);
                for c in sign_cells(&q, dur, opts.root_tolerance, opts.flat) {
                    // Local → global time rounds: signed cells shrink by an ulp, unknown ones
                    // grow, except at the segment's own ends, which are exact.
                    let signed = c.sign != Sign::Unknown;
                    let lo = if c.lo == 0.0 {
                        s0
                    } else if signed {
                        global(s0, c.lo).next_up()
                    } else {
                        global(s0, c.lo).next_down()
                    };
                    let hi = if c.hi == dur {
                        s1
                    } else if signed {
                        global(s0, c.hi).next_down()
                    } else {
                        global(s0, c.hi).next_up()
                    };
                    let span = Span::closed(lo, hi);
                    match c.sign {
                        Sign::Pos => pos.push(span),
                        Sign::Neg => neg.push(span),
                        Sign::Unknown => unknown.push(span),
                    }
                }
            }
        }
    }
    let not_pos: Vec<Span> = unknown.iter().chain(&neg).copied().collect();
    let inner = TimeSet::from_spans(pos).intersect(&TimeSet::from_spans(not_pos).complement(domain));
    let outer = TimeSet::from_spans(neg).complement(domain);
    (inner, outer)
}

impl Satisfaction {
    /// The sets of every node of `ir`; `polys` from [`super::signal::PredPolys::new`].
    pub(crate) fn of(ir: &Ir, fleet: &Fleet, polys: &PredPolys<'_>, opts: &Options) -> Satisfaction {
        let domain = Span::closed(0.0, fleet.duration());
        let (mut inner, mut outer): (Vec<TimeSet>, Vec<TimeSet>) = (Vec::new(), Vec::new());
        for (id, node) in ir.nodes.iter().enumerate() {
            let (i, o) = match &node.kind {
                NodeKind::Pred(_) => pred_sets(polys.node(id), fleet, opts, domain),
                NodeKind::And(k) | NodeKind::Or(k) => {
                    let and = matches!(node.kind, NodeKind::And(_));
                    let fold = |sets: &[TimeSet]| {
                        let mut acc = sets[k[0]].clone();
                        for &c in &k[1..] {
                            acc = if and {
                                acc.intersect(&sets[c])
                            } else {
                                acc.union(&sets[c])
                            };
                        }
                        acc
                    };
                    (fold(&inner), fold(&outer))
                }
                NodeKind::Always(w, c) => (
                    inner[*c].always(&w.interval, Dir::Inner, domain),
                    outer[*c].always(&w.interval, Dir::Outer, domain),
                ),
                NodeKind::Eventually(w, c) => (
                    inner[*c].eventually(&w.interval, Dir::Inner),
                    outer[*c].eventually(&w.interval, Dir::Outer),
                ),
                NodeKind::Until {
                    window, pair: [a, b], ..
                } => (
                    inner[*a].until(&inner[*b], &window.interval, Dir::Inner),
                    outer[*a].until(&outer[*b], &window.interval, Dir::Outer),
                ),
                NodeKind::Release {
                    window, pair: [a, b], ..
                } => (
                    inner[*a].release(&inner[*b], &window.interval, Dir::Inner, domain),
                    outer[*a].release(&outer[*b], &window.interval, Dir::Outer, domain),
                ),
            };
            inner.push(i);
            outer.push(o);
        }
        Satisfaction { inner, outer, domain }
    }

    pub(crate) fn verdict(&self, ir: &Ir) -> Verdict {
        let r = ir.root();
        if self.inner[r].contains(0.0) {
            Verdict::Satisfied
        } else if !self.outer[r].contains(0.0) {
            Verdict::Violated
        } else {
            Verdict::Undecided
        }
    }

    /// Why node `id` fails at `t` (which must lie outside its outer set).
    pub(crate) fn diagnose(&self, ir: &Ir, id: NodeId, t: f64) -> Violation {
        let leaf = || Violation {
            node: id,
            time: t,
            drones: drones_under(ir, id),
        };
        match &ir.node(id).kind {
            NodeKind::And(k) => k
                .iter()
                .filter(|&&c| !self.outer[c].contains(t))
                .map(|&c| self.diagnose(ir, c, t))
                .min_by(|a, b| a.time.total_cmp(&b.time))
                .unwrap_or_else(leaf),
            NodeKind::Always(w, c) => {
                let s = &w.interval;
                let window = TimeSet::from_spans(vec![Span {
                    lo: t + s.lo,
                    hi: t + s.hi,
                    lo_closed: !s.lo_open,
                    hi_closed: !s.hi_open,
                }]);
                let bad = window.intersect(&self.outer[*c].complement(self.domain));
                let Some(first) = bad.spans().first().copied() else {
                    return leaf();
                };
                let probe = if first.lo_closed {
                    first.lo
                } else {
                    first.lo + ((first.hi - first.lo) / 2.0).min(1e-9)
                };
                let mut v = self.diagnose(ir, *c, probe);
                if v.time == probe {
                    v.time = first.lo;
                }
                v
            }
            _ => leaf(),
        }
    }
}

/// The drones whose signals the subformula reads, in increasing order.
pub(crate) fn drones_under(ir: &Ir, id: NodeId) -> Vec<usize> {
    let mut seen = vec![false; ir.len()];
    let mut stack = vec![id];
    let mut out = Vec::new();
    while let Some(n) = stack.pop() {
        if std::mem::replace(&mut seen[n], true) {
            continue;
        }
        if let NodeKind::Pred(p) = &ir.node(n).kind {
            out.extend(p.drones());
        }
        stack.extend_from_slice(ir.node(n).children());
    }
    out.sort_unstable();
    out.dedup();
    out
}
