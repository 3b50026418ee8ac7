//! The evaluation schedule of one IR, computed once and read by both the reference evaluator
//! ([`crate::eval`]) and the code generator ([`crate::codegen`]), so that the two evaluate the
//! same (node, time) pairs, keep values at the same places and read the same samples:
//!
//! - **ranges**: the sample times each node is evaluated at, propagated from the root at t = 0;
//! - **frame**: where each node's values live in one flat value buffer;
//! - **fused groups**: predicates computed in registers inside their only parent, an ∧/∨ of such
//!   predicates (a box's faces), with no place in the buffer;
//! - **runs**: consecutive, structurally identical `always`/`eventually`-over-distance pairs (the
//!   D² separation constraints), which generated code evaluates as one loop over a table;
//! - **scratch sizes**: the Until/Release prefix buffers and the ∧/∨ argument array.

use crate::ir::{Ir, NodeId, NodeKind, NormTarget, PredFn};

/// A run of at least [`MIN_RUN`] pairs `start, start + 1, …, start + 2·len − 1`: node
/// `start + 2i` is a drone–drone distance read only by node `start + 2i + 1`, an `always` or
/// `eventually` with the same window, evaluation times and predicate sign as every other member.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Run {
    pub(crate) start: NodeId,
    pub(crate) len: usize,
}

impl Run {
    /// Whether node `id` belongs to the run.
    pub(crate) fn contains(&self, id: NodeId) -> bool {
        (self.start..self.start + 2 * self.len).contains(&id)
    }
    /// The predicate nodes of the members, in IR order.
    pub(crate) fn predicates(&self) -> impl DoubleEndedIterator<Item = NodeId> {
        (0..self.len).map(|i| self.start + 2 * i)
    }
}

/// Shorter runs keep the per-node code.
pub(crate) const MIN_RUN: usize = 2;

/// Where and when each node of one IR is evaluated.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Schedule {
    /// Needed evaluation times `lo ..= hi` per node (`None`: never evaluated).
    pub(crate) range: Vec<Option<(usize, usize)>>,
    /// Offset of each node's first value in the value buffer (meaningless for fused nodes).
    pub(crate) base: Vec<usize>,
    /// Length of the value buffer.
    pub(crate) total: usize,
    /// Samples read: the largest predicate time + 1.
    pub(crate) reads: usize,
    /// Length of the Until/Release prefix buffers: the largest window end + 2.
    pub(crate) longest: usize,
    /// The largest number of ∧/∨ children.
    pub(crate) fan: usize,
    /// Predicates computed inside their only parent (see the module docs).
    pub(crate) fused: Vec<bool>,
    /// ∧/∨ nodes whose children are all fused.
    pub(crate) group: Vec<bool>,
    /// The runs, in IR order.
    pub(crate) runs: Vec<Run>,
}

impl Schedule {
    pub(crate) fn new(ir: &Ir) -> Schedule {
        let n = ir.len();
        let range = needed_ranges(ir);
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
        let (mut total, mut reads, mut longest, mut fan) = (0, 0, 0, 1);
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
            if let NodeKind::And(k) | NodeKind::Or(k) = &node.kind {
                fan = fan.max(k.len());
            }
            if let Some(w) = node.window() {
                longest = longest.max(w.hi + 2);
            }
        }
        let mut s = Schedule {
            range,
            base,
            total,
            reads,
            longest,
            fan,
            fused,
            group,
            runs: Vec::new(),
        };
        s.runs = s.find_runs(ir, &refs);
        s
    }

    /// The buffer index of node `n`'s value at time `t`.
    #[inline]
    pub(crate) fn index(&self, n: NodeId, t: usize) -> usize {
        debug_assert!(
            !self.fused[n] && self.range[n].is_some_and(|(l, h)| l <= t && t <= h),
            "node {n} read at {t} outside {:?} (fused: {})",
            self.range[n],
            self.fused[n]
        );
        self.base[n] + t - self.range[n].map_or(0, |r| r.0)
    }

    /// `(base + t, first time)` of node `n`, for kernels that index `t + offset − first`
    /// (the operands of [`stlc_runtime::kernels::Chain`]); `(t, 0)` for a node never evaluated,
    /// which such a kernel then never reads.
    #[inline]
    pub(crate) fn origin(&self, n: NodeId, t: usize) -> (usize, usize) {
        match self.range[n] {
            Some((lo, _)) => (self.base[n] + t, lo),
            None => (t, 0),
        }
    }

    /// The run starting at node `id`.
    pub(crate) fn run_starting_at(&self, id: NodeId) -> Option<&Run> {
        self.runs.iter().find(|r| r.start == id)
    }

    /// The run ending at node `id` (its last temporal node).
    pub(crate) fn run_ending_at(&self, id: NodeId) -> Option<&Run> {
        self.runs.iter().find(|r| r.start + 2 * r.len - 1 == id)
    }

    /// Whether node `id` is a member of a run.
    pub(crate) fn in_run(&self, id: NodeId) -> bool {
        self.runs.iter().any(|r| r.contains(id))
    }

    /// What must agree between the members of a run, for the pair whose predicate is `id`.
    fn pair_key(&self, ir: &Ir, id: NodeId, refs: &[usize]) -> Option<PairKey> {
        let node = ir.nodes.get(id + 1)?;
        let (always, w, c) = match &node.kind {
            NodeKind::Always(w, c) => (true, w, *c),
            NodeKind::Eventually(w, c) => (false, w, *c),
            _ => return None,
        };
        if c != id || refs[id] != 1 || self.fused[id] {
            return None;
        }
        let NodeKind::Pred(p) = &ir.node(id).kind else {
            return None;
        };
        let PredFn::Norm {
            target: NormTarget::Drone(_),
            sign,
            planar: false,
            ..
        } = &p.func
        else {
            return None;
        };
        Some(PairKey {
            always,
            window: (w.lo, w.hi, w.clip),
            range: self.range[id + 1]?,
            pred_range: self.range[id]?,
            negative: *sign < 0.0,
        })
    }

    fn find_runs(&self, ir: &Ir, refs: &[usize]) -> Vec<Run> {
        let n = ir.len();
        let mut runs = Vec::new();
        let mut id = 0;
        while id < n {
            let Some(key) = self.pair_key(ir, id, refs) else {
                id += 1;
                continue;
            };
            let mut len = 1;
            while self.pair_key(ir, id + 2 * len, refs).as_ref() == Some(&key) {
                len += 1;
            }
            if len >= MIN_RUN {
                runs.push(Run { start: id, len });
                id += 2 * len;
            } else {
                id += 1;
            }
        }
        runs
    }
}

/// Everything that must agree between the members of a run.
#[derive(PartialEq)]
struct PairKey {
    always: bool,
    window: (usize, usize, Option<usize>),
    range: (usize, usize),
    pred_range: (usize, usize),
    negative: bool,
}

/// For every node, the range of sample times its parents read it at, starting from the root at
/// t = 0 (`None`: never read).
fn needed_ranges(ir: &Ir) -> Vec<Option<(usize, usize)>> {
    let n = ir.len();
    let mut range: Vec<Option<(usize, usize)>> = vec![None; n];
    if n > 0 {
        range[ir.root()] = Some((0, 0));
    }
    for id in (0..n).rev() {
        let Some((a, b)) = range[id] else { continue };
        let mut need = |c: usize, lo: usize, hi: usize| {
            range[c] = Some(match range[c] {
                None => (lo, hi),
                Some((l, h)) => (l.min(lo), h.max(hi)),
            });
        };
        match &ir.node(id).kind {
            NodeKind::Pred(_) => {}
            NodeKind::And(k) | NodeKind::Or(k) => k.iter().for_each(|&c| need(c, a, b)),
            NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => need(*c, a + w.at(a).0, b + w.at(b).1),
            NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                need(pair[1], a + window.at(a).0, b + window.at(b).1);
                let (mut lo, mut hi) = (usize::MAX, 0);
                for t in a..=b {
                    let count = window.at(t).1 + inner.extra();
                    if count > 0 {
                        lo = lo.min(t);
                        hi = hi.max(t + count - 1);
                    }
                }
                if lo <= hi {
                    need(pair[0], lo, hi);
                }
            }
        }
    }
    range
}
