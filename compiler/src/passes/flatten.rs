//! IR → IR: the shape that gets evaluated (`docs/semantics.md` §5).
//!
//! - A temporal operator whose window holds only offset 0 is its child (□_{[0,0]} φ = φ).
//! - **Flattening**: a same-kind child of an n-ary ∧/∨ is merged into it only where that lowers
//!   the node's worst-path error sum; merging is never blind. In sound mode the shape changes
//!   the smooth value, so the decision uses the bounds of the formula being flattened: φ and φ_s
//!   (whose windows differ) are flattened separately, each from the NNF formula.
//!
//! Nodes are rebuilt in input order, so a flattened IR is exactly what lowering and flattening
//! in one recursive pass would build.

use super::smoothing::{PathBound, node_bound};
use crate::ir::{Ir, IrBuilder, NodeId, NodeKind};
use stlc_runtime::mission::SmoothingKind;

/// A flattened IR and where each input node went.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Flattened {
    pub(crate) ir: Ir,
    /// For each input node, the output node that computes its value (`None`: it was merged
    /// into its parents and exists on its own nowhere).
    pub(crate) image: Vec<Option<NodeId>>,
}

struct Flattener {
    smoothing: SmoothingKind,
    b: IrBuilder,
    bounds: Vec<PathBound>,
}

/// Flattens `ir` for smoothing mode `smoothing`.
pub(crate) fn flatten(ir: &Ir, smoothing: SmoothingKind) -> Flattened {
    let mut f = Flattener {
        smoothing,
        b: IrBuilder::with_capacity(ir.len()),
        bounds: Vec::new(),
    };
    let mut to: Vec<NodeId> = Vec::with_capacity(ir.len());
    for node in &ir.nodes {
        let id = match &node.kind {
            NodeKind::Pred(_) => f.add(node.kind.clone(), node),
            NodeKind::And(k) | NodeKind::Or(k) => {
                let is_and = matches!(node.kind, NodeKind::And(_));
                let mut kids: Vec<NodeId> = k.iter().map(|&c| to[c]).collect();
                kids.sort_unstable();
                kids.dedup();
                if kids.len() > 1 {
                    f.flatten(is_and, &mut kids);
                }
                match kids.as_slice() {
                    [only] => *only,
                    _ => f.add(
                        if is_and {
                            NodeKind::And(kids)
                        } else {
                            NodeKind::Or(kids)
                        },
                        node,
                    ),
                }
            }
            NodeKind::Always(w, c) | NodeKind::Eventually(w, c) if w.lo == 0 && w.hi == 0 => to[*c],
            NodeKind::Always(w, c) => f.add(NodeKind::Always(*w, to[*c]), node),
            NodeKind::Eventually(w, c) => f.add(NodeKind::Eventually(*w, to[*c]), node),
            NodeKind::Until { window, inner, pair } => f.add(
                NodeKind::Until {
                    window: *window,
                    inner: *inner,
                    pair: pair.map(|c| to[c]),
                },
                node,
            ),
            NodeKind::Release { window, inner, pair } => f.add(
                NodeKind::Release {
                    window: *window,
                    inner: *inner,
                    pair: pair.map(|c| to[c]),
                },
                node,
            ),
        };
        to.push(id);
    }
    let root = to[ir.root()];
    let (out, map) = f.b.finish_mapped(root, ir.sample_period, ir.drone_names.clone());
    out.debug_validate("flattening");
    Flattened {
        ir: out,
        image: to.iter().map(|&b| map[b]).collect(),
    }
}

impl Flattener {
    fn add(&mut self, kind: NodeKind, from: &crate::ir::Node) -> NodeId {
        let id = self.b.add(kind, from.span);
        if id == self.bounds.len() {
            let b = node_bound(&self.b.node(id).kind, |c| self.bounds[c], self.smoothing);
            self.bounds.push(b);
        }
        if let Some(l) = &from.label {
            self.b.set_label(id, l.clone());
        }
        id
    }

    /// The side of a bound the junction's operator adds to: L for ∧ (both modes) and for ∨ in
    /// sound mode, U for ∨ in paper mode. The other side is unchanged by merging a same-kind
    /// child.
    fn side(&self, is_and: bool, b: PathBound) -> f64 {
        if is_and || self.smoothing == SmoothingKind::Sound {
            b.lower
        } else {
            b.upper
        }
    }

    /// The path sum of a junction over `kids`.
    fn junction_metric(&self, is_and: bool, kids: &[NodeId]) -> f64 {
        let worst = kids
            .iter()
            .map(|&c| self.side(is_and, self.bounds[c]))
            .fold(0.0, f64::max);
        worst + (kids.len() as f64).ln()
    }

    /// Merges same-kind children where that strictly lowers the junction's bound. Children are
    /// tried in order of decreasing bound, as growing sets: merging one of several equally bad
    /// siblings never helps on its own (the max is unchanged), merging all of them may.
    fn flatten(&mut self, is_and: bool, kids: &mut Vec<NodeId>) {
        loop {
            let current = self.junction_metric(is_and, kids);
            let mut same: Vec<NodeId> = kids
                .iter()
                .copied()
                .filter(|&c| {
                    matches!(
                        (&self.b.node(c).kind, is_and),
                        (NodeKind::And(_), true) | (NodeKind::Or(_), false)
                    )
                })
                .collect();
            if same.is_empty() {
                return;
            }
            same.sort_by(|&x, &y| {
                self.side(is_and, self.bounds[y])
                    .total_cmp(&self.side(is_and, self.bounds[x]))
            });
            let mut best: Option<(f64, Vec<NodeId>)> = None;
            for r in 1..=same.len() {
                let merged_set = &same[..r];
                let mut merged: Vec<NodeId> = kids.iter().copied().filter(|k| !merged_set.contains(k)).collect();
                for &c in merged_set {
                    merged.extend_from_slice(self.b.node(c).children());
                }
                merged.sort_unstable();
                merged.dedup();
                let m = self.junction_metric(is_and, &merged);
                if m < current - 1e-12 && best.as_ref().is_none_or(|(bm, _)| m < *bm - 1e-12) {
                    best = Some((m, merged));
                }
            }
            match best {
                Some((_, merged)) => *kids = merged,
                None => return,
            }
        }
    }
}
