//! Which predicate decides the exact robustness: the argmin/argmax chain from the root, read
//! off the values an exact forward pass left, in linear time per step (an Until's inner values
//! come from the evaluator's own running prefix).

use super::{chain_at, leaf, pred_value};
use crate::ir::{Ir, NodeKind, PredKind};
use crate::passes::schedule::Schedule;
use crate::source::{SourceMap, Span};
use serde::Serialize;
use stlc_runtime::kernels::{self, ChainScratch, Exact};
use stlc_runtime::spec::{SampleLayout, Samples};

/// A source span, with line and column once a [`SourceMap`] is at hand.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpanRef {
    pub(crate) file: usize,
    pub(crate) start: u32,
    pub(crate) end: u32,
    /// 1-based line, once resolved against the sources.
    pub line: Option<usize>,
    /// 1-based column, once resolved.
    pub column: Option<usize>,
    /// The file's name as the diagnostics print it (`<std>/…` for the standard library), once
    /// resolved: a line and column alone do not say which of the mission's files they are in.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
}

impl SpanRef {
    pub(crate) fn new(span: Span) -> SpanRef {
        SpanRef {
            file: span.file,
            start: span.start,
            end: span.end,
            line: None,
            column: None,
            path: None,
        }
    }
    pub(crate) fn resolve(&mut self, sources: &SourceMap) {
        let (l, c) = sources.line_col(self.file, self.start as usize);
        self.line = Some(l);
        self.column = Some(c);
        self.path = Some(sources.name(self.file).to_string());
    }
    /// The span itself.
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
    /// Index of the deciding top-level conjunct (the root's children if it is an ∧).
    pub conjunct: usize,
    /// How many top-level conjuncts there are.
    pub conjuncts: usize,
    /// The conjunct, rendered compactly.
    pub conjunct_text: String,
    pub(crate) conjunct_span: SpanRef,
    /// E.g. `drones[2] in goal (face x <= 2)`.
    pub predicate: String,
    pub(crate) kind: PredKind,
    /// The drones the predicate reads, by name.
    pub drones: Vec<String>,
    /// The sample time at which the predicate decides, in seconds.
    pub time: f64,
    pub(crate) sample: usize,
    /// The predicate's value there (margin included for φ_s): equal to the robustness.
    pub value: f64,
    /// The predicate in the source.
    pub span: SpanRef,
}

impl Attribution {
    pub(crate) fn resolve(&mut self, sources: &SourceMap) {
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

/// Follows the exact values `vals` left by a forward sweep from the root at t = 0.
pub(super) fn trace_back(
    ir: &Ir,
    sc: &Schedule,
    vals: &[f64],
    scratch: &mut ChainScratch,
    s: &Samples<'_>,
    layout: SampleLayout,
) -> Attribution {
    let conjuncts = ir.conjuncts();
    let (mut id, mut t) = (ir.root(), 0usize);
    let mut conjunct = 0;
    // A fused predicate has no slot: its value is recomputed from the samples.
    let at = |n: usize, t: usize| {
        if sc.fused[n] {
            pred_value(leaf(ir, n), s, layout, t)
        } else {
            vals[sc.index(n, t)]
        }
    };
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
                    value: at(id, t),
                    span: SpanRef::new(node.span),
                };
            }
            NodeKind::And(k) | NodeKind::Or(k) => {
                let i = first_extreme(k.iter().map(|&c| at(c, t)), matches!(node.kind, NodeKind::And(_)));
                (k[i], t)
            }
            NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                let (jlo, jhi) = w.at(t);
                let j = first_extreme(
                    (jlo..=jhi).map(|j| at(*c, t + j)),
                    matches!(node.kind, NodeKind::Always(..)),
                );
                (*c, t + jlo + j)
            }
            NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                // inner(j) = min(rhs(t+j), min_{l < j+extra} lhs(t+l)) for Until, dual for Release:
                // the evaluator's running prefix, in exact semantics.
                let until = matches!(node.kind, NodeKind::Until { .. });
                let [lhs, rhs] = *pair;
                let (jlo, jhi) = window.at(t);
                let ch = chain_at(sc, until, false, (jlo, jhi), inner.extra(), *pair, t);
                let m = kernels::chain(&Exact, vals, &ch, scratch);
                let j = jlo + first_extreme(scratch.inner[..m].iter().copied(), !until);
                let cnt = j + inner.extra();
                let rhs_decides = cnt == 0 || {
                    let (r, p) = (at(rhs, t + j), scratch.prefix[cnt]);
                    if until { r <= p } else { r >= p }
                };
                if rhs_decides {
                    (rhs, t + j)
                } else {
                    (lhs, t + first_extreme((0..cnt).map(|l| at(lhs, t + l)), until))
                }
            }
        };
        if id == ir.root() && conjuncts.len() > 1 {
            conjunct = conjuncts.iter().position(|&c| c == next.0).unwrap_or(0);
        }
        (id, t) = next;
    }
}
