//! Which predicate decides the exact robustness: the argmin/argmax chain from the root.

use super::{Buffers, Frame};
use crate::ir::{Inner, Ir, NodeKind, PredKind};
use crate::source::{SourceMap, Span};
use serde::Serialize;

/// A source span, with line and column once a [`SourceMap`] is at hand.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpanRef {
    pub file: usize,
    pub start: u32,
    pub end: u32,
    pub line: Option<usize>,
    pub column: Option<usize>,
}

impl SpanRef {
    pub fn new(span: Span) -> SpanRef {
        SpanRef {
            file: span.file,
            start: span.start,
            end: span.end,
            line: None,
            column: None,
        }
    }
    pub fn resolve(&mut self, sources: &SourceMap) {
        let (l, c) = sources.line_col(self.file, self.start as usize);
        self.line = Some(l);
        self.column = Some(c);
    }
    pub fn span(&self) -> Span {
        Span {
            file: self.file,
            start: self.start,
            end: self.end,
        }
    }
}

/// The predicate, drones and time that set the exact robustness.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Attribution {
    /// Index of the deciding top-level conjunct among [`Ir::conjuncts`].
    pub conjunct: usize,
    pub conjuncts: usize,
    /// The conjunct, rendered compactly.
    pub conjunct_text: String,
    pub conjunct_span: SpanRef,
    /// E.g. `drones[2] in goal (face x <= 2)`.
    pub predicate: String,
    pub kind: PredKind,
    pub drones: Vec<String>,
    /// The sample time at which the predicate decides, in seconds.
    pub time: f64,
    pub sample: usize,
    /// The predicate's value there (margin included for φ_s): equal to the robustness.
    pub value: f64,
    pub span: SpanRef,
}

impl Attribution {
    pub fn resolve(&mut self, sources: &SourceMap) {
        self.conjunct_span.resolve(sources);
        self.span.resolve(sources);
    }
}

fn first_extreme(vals: impl Iterator<Item = f64>, want_min: bool) -> usize {
    let mut best = (0, if want_min { f64::INFINITY } else { f64::NEG_INFINITY });
    for (i, v) in vals.enumerate() {
        if (want_min && v < best.1) || (!want_min && v > best.1) {
            best = (i, v);
        }
    }
    best.0
}

/// Follows the exact values left in `buf` by a forward sweep from the root at t = 0.
pub(super) fn trace_back(ir: &Ir, fr: &Frame, buf: &mut Buffers) -> Attribution {
    let conjuncts = ir.conjuncts();
    let (mut id, mut t) = (ir.root(), 0usize);
    let mut conjunct = 0;
    let at = |buf: &Buffers, n: usize, t: usize| buf.vals[fr.idx(n, t)];
    loop {
        let node = ir.node(id);
        let next = match &node.kind {
            NodeKind::Pred(p) => {
                let c = conjuncts[conjunct];
                let mut names: Vec<String> = p.drones().into_iter().map(|d| ir.drone_names[d].clone()).collect();
                names.dedup();
                return Attribution {
                    conjunct,
                    conjuncts: conjuncts.len(),
                    conjunct_text: ir.render(c, 120),
                    conjunct_span: SpanRef::new(ir.node(c).span),
                    predicate: p.description.clone(),
                    kind: p.kind,
                    drones: names,
                    time: t as f64 * ir.sample_period,
                    sample: t,
                    value: at(buf, id, t),
                    span: SpanRef::new(node.span),
                };
            }
            NodeKind::And(k) | NodeKind::Or(k) => {
                let i = first_extreme(k.iter().map(|&c| at(buf, c, t)), matches!(node.kind, NodeKind::And(_)));
                (k[i], t)
            }
            NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                let (jlo, jhi) = w.at(t);
                let j = first_extreme(
                    (jlo..=jhi).map(|j| at(buf, *c, t + j)),
                    matches!(node.kind, NodeKind::Always(..)),
                );
                (*c, t + jlo + j)
            }
            NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                let until = matches!(node.kind, NodeKind::Until { .. });
                let (jlo, jhi) = window.at(t);
                let [lhs, rhs] = *pair;
                let extra = match inner {
                    Inner::Open => 0,
                    Inner::Closed => 1,
                };
                // inner(j) = min(rhs(t+j), min_{l < j+extra} lhs(t+l)) for Until, dual for Release.
                let lhs_ext = |cnt: usize| {
                    (0..cnt).map(|l| at(buf, lhs, t + l)).fold(
                        if until { f64::INFINITY } else { f64::NEG_INFINITY },
                        |a, b| {
                            if until { a.min(b) } else { a.max(b) }
                        },
                    )
                };
                let innerv = |j: usize| {
                    let (r, p) = (at(buf, rhs, t + j), lhs_ext(j + extra));
                    if until { r.min(p) } else { r.max(p) }
                };
                let j = jlo + first_extreme((jlo..=jhi).map(innerv), !until);
                let (r, p) = (at(buf, rhs, t + j), lhs_ext(j + extra));
                let rhs_decides = if until { r <= p } else { r >= p };
                if rhs_decides {
                    (rhs, t + j)
                } else {
                    let l = first_extreme((0..j + extra).map(|l| at(buf, lhs, t + l)), until);
                    (lhs, t + l)
                }
            }
        };
        if id == ir.root() && conjuncts.len() > 1 {
            conjunct = conjuncts.iter().position(|&c| c == next.0).unwrap_or(0);
        }
        (id, t) = next;
    }
}
