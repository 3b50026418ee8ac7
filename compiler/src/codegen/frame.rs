//! Which sample times each node is evaluated at, and where its values live.
//!
//! This is the reference evaluator's frame (`crate::eval`), computed the same way, so that the
//! generated code evaluates exactly the same (node, time) pairs and reads the same samples.

use crate::ir::{Ir, NodeKind};

#[derive(Clone, Debug)]
pub(super) struct Frame {
    /// Needed evaluation times `lo ..= hi` per node (`None`: never evaluated).
    pub range: Vec<Option<(usize, usize)>>,
    /// Offset of each node's first value in the value buffer.
    pub base: Vec<usize>,
    /// Length of the value buffer.
    pub total: usize,
    /// Samples read: the largest predicate time + 1.
    pub reads: usize,
    /// Prefix-buffer length for Until/Release: the largest window end + 2.
    pub longest: usize,
    /// Predicates computed in registers inside their only parent, an ∧/∨ of such predicates
    /// (a box's faces): they have a range but no place in the value buffer.
    pub fused: Vec<bool>,
    /// ∧/∨ nodes whose children are all fused.
    pub group: Vec<bool>,
}

impl Frame {
    pub fn new(ir: &Ir) -> Frame {
        let n = ir.len();
        let range = ir.needed_ranges();
        // A predicate referenced once, by an ∧/∨ all of whose children are such predicates.
        let mut refs = vec![0usize; n];
        for node in &ir.nodes {
            for &c in node.children() {
                refs[c] += 1;
            }
        }
        let single_pred = |c: usize| refs[c] == 1 && matches!(ir.node(c).kind, NodeKind::Pred(_));
        let mut fused = vec![false; n];
        let mut group = vec![false; n];
        for (id, node) in ir.nodes.iter().enumerate() {
            if let NodeKind::And(k) | NodeKind::Or(k) = &node.kind
                && range[id].is_some()
                && k.iter().all(|&c| single_pred(c))
            {
                group[id] = true;
                k.iter().for_each(|&c| fused[c] = true);
            }
        }
        let mut base = Vec::with_capacity(n);
        let (mut total, mut reads, mut longest) = (0, 0, 0);
        for (id, node) in ir.nodes.iter().enumerate() {
            base.push(total);
            if let Some((lo, hi)) = range[id] {
                if !fused[id] {
                    total += hi - lo + 1;
                }
                if matches!(node.kind, NodeKind::Pred(_)) {
                    reads = reads.max(hi + 1);
                }
            }
            if let Some(w) = node.window() {
                longest = longest.max(w.hi + 2);
            }
        }
        Frame {
            range,
            base,
            total,
            reads,
            longest,
            fused,
            group,
        }
    }
}
