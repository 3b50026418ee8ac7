//! The exact value at t = 0 when it is positive, and nothing more when it is not: the Boolean
//! planner's certificate test after every accepted step, where a failing iterate needs no value.
//!
//! The root's ∧-tree (the root ∧ and every ∧ below it, down to the first node that is not an
//! ungrouped ∧) is split into its leaves, the conjuncts. ρ = min over the conjuncts, so ρ > 0
//! exactly when every conjunct is positive: the conjuncts are evaluated one at a time, each with
//! the nodes below it (a node shared by two is evaluated once per pass), and the test stops at
//! the first conjunct that is not positive. The one that stopped the last test goes first: an
//! SQP step seldom fixes the conjunct that failed the step before. When every conjunct is
//! positive their minimum is the root's exact value, the very bits a whole pass gives (the exact
//! min returns one of its arguments, and no argument is a signed zero).

use crate::ir::{Ir, NodeKind};
use crate::passes::schedule::Schedule;

/// The root's conjuncts and the nodes each needs, built once per formula.
#[derive(Debug)]
pub(super) struct Conjuncts {
    /// Each conjunct's node and the nodes below it (itself included), ascending: children
    /// before parents, as the IR is ordered.
    cones: Vec<(usize, Vec<usize>)>,
}

/// The cones may hold at most this many node entries per IR node: a formula whose conjuncts
/// share most of their nodes would spend more on the bookkeeping than the early stop saves.
const MAX_CONE_ENTRIES_PER_NODE: usize = 4;

impl Conjuncts {
    /// The split of `ir`'s root, `None` when the root is not an ∧ of at least two conjuncts
    /// (the whole pass is then as cheap) or the conjuncts share too much.
    pub(super) fn of(ir: &Ir, sched: &Schedule) -> Option<Conjuncts> {
        let root = ir.root();
        let splittable = |id: usize| matches!(ir.node(id).kind, NodeKind::And(_)) && !sched.group[id];
        if !splittable(root) {
            return None;
        }
        let mut leaves = Vec::new();
        let mut open = vec![root];
        while let Some(id) = open.pop() {
            for &c in ir.node(id).children().iter().rev() {
                if splittable(c) {
                    open.push(c);
                } else {
                    leaves.push(c);
                }
            }
        }
        if leaves.len() < 2 {
            return None;
        }
        let budget = MAX_CONE_ENTRIES_PER_NODE * ir.len();
        let mut seen = vec![usize::MAX; ir.len()];
        let mut cones = Vec::with_capacity(leaves.len());
        let mut entries = 0;
        for (i, &leaf) in leaves.iter().enumerate() {
            let mut cone = Vec::new();
            let mut open = vec![leaf];
            seen[leaf] = i;
            while let Some(id) = open.pop() {
                cone.push(id);
                for &c in ir.node(id).children() {
                    if seen[c] != i {
                        seen[c] = i;
                        open.push(c);
                    }
                }
            }
            cone.sort_unstable();
            entries += cone.len();
            if entries > budget {
                return None;
            }
            cones.push((leaf, cone));
        }
        Some(Conjuncts { cones })
    }

    /// Number of conjuncts.
    pub(super) fn len(&self) -> usize {
        self.cones.len()
    }

    /// Conjunct `i`'s node and the nodes it needs.
    pub(super) fn get(&self, i: usize) -> (usize, &[usize]) {
        let (leaf, cone) = &self.cones[i];
        (*leaf, cone)
    }
}

/// Per-evaluator state of the test.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    /// The pass in which each node was last evaluated.
    pub(super) stamp: Vec<u32>,
    /// The current pass (never 0 once a pass ran, so a fresh `stamp` means "not evaluated").
    pub(super) pass: u32,
    /// The conjunct that stopped the last test: the next test starts there.
    pub(super) first: usize,
    /// The nodes of one conjunct not yet evaluated in this pass.
    pub(super) todo: Vec<usize>,
}

impl Scratch {
    /// Starts a pass over a formula of `nodes` nodes.
    pub(super) fn begin(&mut self, nodes: usize) {
        if self.stamp.len() != nodes || self.pass == u32::MAX {
            self.stamp.clear();
            self.stamp.resize(nodes, 0);
            self.pass = 0;
        }
        self.pass += 1;
    }

    /// The nodes of `cone` this pass has not evaluated yet, now marked as evaluated.
    pub(super) fn take_new(&mut self, cone: &[usize]) -> Vec<usize> {
        let mut todo = std::mem::take(&mut self.todo);
        todo.clear();
        for &id in cone {
            if self.stamp[id] != self.pass {
                self.stamp[id] = self.pass;
                todo.push(id);
            }
        }
        todo
    }
}
