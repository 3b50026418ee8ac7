//! A certified lower bound on the continuous-time robustness ρ^c(φ, 0) of a plan.
//!
//! Time [0, T_plan] is cut into a uniform grid of cells, δ = T_f / M, and the grid's
//! *elements* are its points {m·δ} and its open cells (m·δ, (m+1)·δ), ordered along time
//! (even index 2m: the point, odd index 2m + 1: the cell after it). For every node and every
//! element E the bound b(E) satisfies ρ^c(node, t) ≥ b(E) for all t ∈ E:
//!
//! - a predicate takes the lower end of a certified enclosure of μ over E (interval Horner at
//!   a point, Bernstein coefficients on a cell);
//! - ∧ / ∨ take min / max;
//! - ◇_I takes the max over the elements F contained in t + I for *every* t ∈ E (for a point
//!   that is t + I itself; for a cell (m, m+1) it is [m + 1 + a, m + b]);
//! - □_I takes the min over the elements F meeting t + I for *some* t ∈ E;
//! - U_I takes, for each witness F as for ◇, min(b_ψ(F), min of b_φ over the elements that
//!   meet some [t, t') with t ∈ E, t' ∈ F), then the max; R_I is its dual, with the inner sup
//!   taken only over elements inside every such [t, t').
//!
//! Each step follows from the continuous semantics by monotonicity, so the root's b at the
//! point 0 is a lower bound of ρ^c(φ, 0). Window ends within a relative 1e-9 of the grid count
//! as on it, as in the sampled semantics.

use super::interval::Iv;
use super::signal::{Fleet, NodePolys, PredPolys};
use super::{Options, VerifyError};
use crate::ir::{ALIGN_TOL, Interval, Ir, NodeId, NodeKind};
use std::collections::VecDeque;

/// The grid: `m_per_segment` cells per segment of `tf` seconds, `segments` segments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Grid {
    pub(crate) tf: f64,
    pub(crate) m_per_segment: usize,
    pub(crate) segments: usize,
}

impl Grid {
    /// Number of elements: K + 1 points and K cells.
    pub(crate) fn elements(&self) -> usize {
        2 * self.segments * self.m_per_segment + 1
    }
    pub(crate) fn delta(&self) -> f64 {
        self.tf / self.m_per_segment as f64
    }
    /// The element's time span [lo, hi] (lo = hi for a point).
    pub(crate) fn span(&self, e: usize) -> (f64, f64) {
        let d = self.delta();
        let m = e / 2;
        if e.is_multiple_of(2) {
            (m as f64 * d, m as f64 * d)
        } else {
            (m as f64 * d, (m + 1) as f64 * d)
        }
    }
}

/// A value of δ-units: an integer when the window end is on the grid.
#[derive(Clone, Copy, Debug)]
enum Units {
    On(i64),
    Off(f64),
}

fn units(x: f64, delta: f64) -> Units {
    let u = x / delta;
    let r = u.round();
    if (u - r).abs() <= ALIGN_TOL * r.abs().max(1.0) {
        Units::On(r as i64)
    } else {
        Units::Off(u)
    }
}

/// One end of a target interval in δ-units, offset from a grid point.
#[derive(Clone, Copy, Debug)]
struct End {
    at: Units,
    closed: bool,
}

impl End {
    fn plus(self, m: i64) -> End {
        End {
            at: match self.at {
                Units::On(n) => Units::On(n + m),
                Units::Off(x) => Units::Off(x + m as f64),
            },
            closed: self.closed,
        }
    }
}

/// Elements contained in ⟨lo, hi⟩ (`inside`) or meeting it (`!inside`), as an inclusive index
/// range; `None` when there are none. Indices may be negative or past the grid; the caller
/// clips and checks.
fn element_range(lo: End, hi: End, inside: bool) -> Option<(i64, i64)> {
    let first = match (lo.at, lo.closed, inside) {
        (Units::On(n), true, _) => 2 * n,
        (Units::On(n), false, _) => 2 * n + 1,
        (Units::Off(x), _, true) => 2 * x.ceil() as i64,
        (Units::Off(x), _, false) => 2 * x.floor() as i64 + 1,
    };
    let last = match (hi.at, hi.closed, inside) {
        (Units::On(n), true, _) => 2 * n,
        (Units::On(n), false, _) => 2 * n - 1,
        (Units::Off(x), _, true) => 2 * x.floor() as i64,
        (Units::Off(x), _, false) => 2 * x.floor() as i64 + 1,
    };
    (first <= last).then_some((first, last))
}

/// The window of one temporal node in δ-units.
#[derive(Clone, Copy, Debug)]
struct Win {
    a: End,
    b: End,
}

impl Win {
    fn new(s: &Interval, delta: f64) -> Win {
        Win {
            a: End {
                at: units(s.lo, delta),
                closed: !s.lo_open,
            },
            b: End {
                at: units(s.hi, delta),
                closed: !s.hi_open,
            },
        }
    }
    /// Witness elements: inside t + I for every t in element e.
    fn sup_range(&self, e: usize) -> Option<(i64, i64)> {
        let m = (e / 2) as i64;
        if e.is_multiple_of(2) {
            element_range(self.a.plus(m), self.b.plus(m), true)
        } else {
            let lo = End {
                closed: true,
                ..self.a.plus(m + 1)
            };
            let hi = End {
                closed: true,
                ..self.b.plus(m)
            };
            element_range(lo, hi, true)
        }
    }
    /// Elements meeting t + I for some t in element e.
    fn inf_range(&self, e: usize) -> Option<(i64, i64)> {
        let m = (e / 2) as i64;
        if e.is_multiple_of(2) {
            element_range(self.a.plus(m), self.b.plus(m), false)
        } else {
            let lo = End {
                closed: false,
                ..self.a.plus(m)
            };
            let hi = End {
                closed: false,
                ..self.b.plus(m + 1)
            };
            element_range(lo, hi, false)
        }
    }
}

/// Per node: the needed element range and the bounds there.
#[derive(Clone, Debug)]
pub(crate) struct Bounds {
    pub(crate) grid: Grid,
    range: Vec<Option<(usize, usize)>>,
    vals: Vec<Vec<f64>>,
    wins: Vec<Option<Win>>,
    /// Per node, the elements of its range its bound was computed on (`None`, or no entry:
    /// all of them); the others hold NaN and are never the extreme the root's bound reads.
    masks: Vec<Option<Runs>>,
}

/// Where the root's bound comes from: a predicate on an element.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BoundWitness {
    pub(crate) node: NodeId,
    pub(crate) element: usize,
    /// The element's time span (a point when lo = hi).
    pub(crate) time: (f64, f64),
    pub(crate) value: f64,
}

fn clip(r: Option<(i64, i64)>, last: usize) -> Result<Option<(usize, usize)>, ()> {
    match r {
        None => Ok(None),
        Some((lo, hi)) => {
            if hi > last as i64 {
                return Err(());
            }
            let lo = lo.max(0) as usize;
            Ok((lo as i64 <= hi).then_some((lo, hi as usize)))
        }
    }
}

fn merge(a: Option<(usize, usize)>, b: (usize, usize)) -> Option<(usize, usize)> {
    Some(match a {
        None => b,
        Some((l, h)) => (l.min(b.0), h.max(b.1)),
    })
}

/// Sliding min or max over monotone windows, O(1) amortised per output.
fn sliding(vals: &[f64], base: usize, windows: impl Iterator<Item = Option<(usize, usize)>>, max: bool) -> Vec<f64> {
    let better = |a: f64, b: f64| if max { a >= b } else { a <= b };
    let mut dq: VecDeque<usize> = VecDeque::new();
    let mut next = base;
    let mut out = Vec::new();
    for w in windows {
        let Some((lo, hi)) = w else {
            out.push(if max { f64::NEG_INFINITY } else { f64::INFINITY });
            continue;
        };
        while next <= hi {
            let v = vals[next - base];
            while dq.back().is_some_and(|&j| better(v, vals[j - base])) {
                dq.pop_back();
            }
            dq.push_back(next);
            next += 1;
        }
        while dq.front().is_some_and(|&j| j < lo) {
            dq.pop_front();
        }
        out.push(
            dq.front()
                .map_or(if max { f64::NEG_INFINITY } else { f64::INFINITY }, |&j| vals[j - base]),
        );
    }
    out
}

/// Disjoint inclusive ranges of grid elements, in order.
type Runs = Vec<(usize, usize)>;

/// [`sliding`] on the elements of `runs` only (NaN on the other elements of the node's range,
/// which starts at `lo`), reading only the child's elements of `child` (all for `None`):
/// `windows[e − lo]` is element e's window.
fn sliding_on(
    vals: &[f64],
    base: usize,
    child: Option<&[(usize, usize)]>,
    windows: &[Option<(usize, usize)>],
    lo: usize,
    runs: &[(usize, usize)],
    max: bool,
) -> Vec<f64> {
    let better = |a: f64, b: f64| if max { a >= b } else { a <= b };
    let none = if max { f64::NEG_INFINITY } else { f64::INFINITY };
    let mut dq: VecDeque<usize> = VecDeque::new();
    let mut next = base;
    // The child's run holding or following `next`.
    let mut run = 0;
    let mut out = vec![f64::NAN; windows.len()];
    for &(a, b) in runs {
        for e in a..=b {
            let Some((wlo, whi)) = windows[e - lo] else {
                out[e - lo] = none;
                continue;
            };
            while next <= whi {
                if let Some(cr) = child {
                    while run < cr.len() && cr[run].1 < next {
                        run += 1;
                    }
                    match cr.get(run) {
                        None => {
                            next = whi + 1;
                            break;
                        }
                        Some(&(s, _)) if s > next => {
                            next = s;
                            continue;
                        }
                        _ => {}
                    }
                }
                let v = vals[next - base];
                while dq.back().is_some_and(|&j| better(v, vals[j - base])) {
                    dq.pop_back();
                }
                dq.push_back(next);
                next += 1;
            }
            while dq.front().is_some_and(|&j| j < wlo) {
                dq.pop_front();
            }
            out[e - lo] = dq.front().map_or(none, |&j| vals[j - base]);
        }
    }
    out
}

/// The fine elements lo..=hi of a node that lie in needed coarse elements, or outside its
/// coarse range (from `base` on, `need` long): those [`Screen::held`] holds nothing for.
fn fine_runs(per: usize, base: usize, need: &[bool], lo: usize, hi: usize) -> Runs {
    // A coarse point is the fine point on it; a coarse cell holds the fine elements from the
    // one after its start point to the one before its end point.
    let first = |c: usize| {
        if c.is_multiple_of(2) {
            c * per
        } else {
            (c - 1) * per + 1
        }
    };
    let last = |c: usize| {
        if c.is_multiple_of(2) {
            c * per
        } else {
            (c + 1) * per - 1
        }
    };
    let mut runs: Runs = Vec::new();
    let mut push = |a: usize, b: usize| {
        let (a, b) = (a.max(lo), b.min(hi));
        if a > b {
            return;
        }
        match runs.last_mut() {
            Some(r) if r.1 + 1 >= a => r.1 = r.1.max(b),
            _ => runs.push((a, b)),
        }
    };
    if need.is_empty() {
        push(lo, hi);
        return runs;
    }
    if lo < first(base) {
        push(lo, first(base) - 1);
    }
    let mut i = 0;
    while i < need.len() {
        if !need[i] {
            i += 1;
            continue;
        }
        let j = need[i..].iter().position(|&x| !x).map_or(need.len(), |p| i + p);
        push(first(base + i), last(base + j - 1));
        i = j;
    }
    let end = last(base + need.len() - 1);
    if hi > end {
        push(end + 1, hi);
    }
    runs
}

/// The grid, the windows and every node's needed element range.
struct Layout {
    grid: Grid,
    range: Vec<Option<(usize, usize)>>,
    wins: Vec<Option<Win>>,
    /// Per temporal node and element of its range, clipped to the grid: the operand elements
    /// contained in t + I for every t in the element (◇'s and U's witnesses) …
    inside: Vec<Vec<Option<(usize, usize)>>>,
    /// … and those meeting t + I for some t in it (what □ and R read).
    meet: Vec<Vec<Option<(usize, usize)>>>,
}

/// The grid of `ir`'s bound on `fleet`: `cells_per_sample` cells per sample period.
fn grid_of(ir: &Ir, fleet: &Fleet, cells_per_sample: usize) -> Result<Grid, VerifyError> {
    let tf = fleet.segment_duration(0);
    for k in 1..fleet.segments() {
        if fleet.segment_duration(k) != tf {
            return Err(VerifyError::UnequalSegments);
        }
    }
    let per_segment = ((tf / ir.sample_period) - ALIGN_TOL).ceil().max(1.0) as usize;
    Ok(Grid {
        tf,
        m_per_segment: per_segment * cells_per_sample.max(1),
        segments: fleet.segments(),
    })
}

impl Layout {
    /// The layout on `grid`. With `wide`, every temporal operand's range is what the
    /// elements *meeting* the windows span (as the pruning pass's coarse grid needs); otherwise
    /// what the rule of each operator reads.
    fn of(ir: &Ir, fleet: &Fleet, grid: Grid, wide: bool) -> Result<Layout, VerifyError> {
        let delta = grid.delta();
        let last = grid.elements() - 1;
        let n = ir.len();
        let wins: Vec<Option<Win>> = ir
            .nodes
            .iter()
            .map(|nd| nd.window().map(|w| Win::new(&w.interval, delta)))
            .collect();
        // Needed ranges, from the root at the point 0 down.
        let mut range: Vec<Option<(usize, usize)>> = vec![None; n];
        range[ir.root()] = Some((0, 0));
        let past = |id: NodeId| VerifyError::ReadsPastPlan {
            node: ir.render(id, 80),
            plan: fleet.duration(),
        };
        for id in (0..n).rev() {
            let Some((lo, hi)) = range[id] else { continue };
            let node = ir.node(id);
            match &node.kind {
                NodeKind::Pred(_) => {}
                NodeKind::And(k) | NodeKind::Or(k) => {
                    for &c in k {
                        range[c] = merge(range[c], (lo, hi));
                    }
                }
                kind => {
                    let w = wins[id].expect("temporal nodes have windows");
                    let (c, sup) = match kind {
                        NodeKind::Eventually(_, c) => (*c, !wide),
                        NodeKind::Always(_, c) => (*c, false),
                        NodeKind::Until { pair, .. } => (pair[1], !wide),
                        NodeKind::Release { pair, .. } => (pair[1], false),
                        _ => unreachable!("handled above"),
                    };
                    let r = |e| if sup { w.sup_range(e) } else { w.inf_range(e) };
                    let (mut clo, mut chi) = (usize::MAX, 0usize);
                    for e in [lo, hi] {
                        if let Some((a, b)) = clip(r(e), last).map_err(|_| past(id))? {
                            clo = clo.min(a);
                            chi = chi.max(b);
                        }
                    }
                    if clo <= chi {
                        range[c] = merge(range[c], (clo, chi));
                        if let NodeKind::Until { pair, .. } | NodeKind::Release { pair, .. } = kind {
                            range[pair[0]] = merge(range[pair[0]], (lo, chi));
                        }
                    }
                }
            }
        }
        let spans = |sup: bool| -> Vec<Vec<Option<(usize, usize)>>> {
            (0..n)
                .map(|id| {
                    let (Some(w), Some((lo, hi))) = (wins[id], range[id]) else {
                        return Vec::new();
                    };
                    // Clipping only fails past the plan's end, which the ranges rule out for
                    // what each rule reads; an inside range is within the meeting one.
                    (lo..=hi)
                        .map(|e| {
                            clip(if sup { w.sup_range(e) } else { w.inf_range(e) }, last)
                                .ok()
                                .flatten()
                        })
                        .collect()
                })
                .collect()
        };
        Ok(Layout {
            grid,
            inside: spans(true),
            meet: spans(false),
            range,
            wins,
        })
    }

    /// First element of node `id`'s range (its arrays start there).
    fn base(&self, id: NodeId) -> usize {
        self.range[id].map_or(0, |r| r.0)
    }

    /// Fills the bounds of every non-predicate node from its children's, bottom-up; the
    /// predicates' entries of `vals` must be set. `upper` computes, on a coarse grid, an
    /// upper end for the bounds of a finer grid instead (see [`Bounds::at_root`]): ◇ takes the
    /// max over the elements meeting the window, □ the min over those inside it, U and R +∞.
    fn propagate(&self, ir: &Ir, vals: &mut [Vec<f64>], upper: bool) {
        for (id, node) in ir.nodes.iter().enumerate() {
            if self.range[id].is_none() || matches!(node.kind, NodeKind::Pred(_)) {
                continue;
            }
            vals[id] = self.node_bounds(ir, id, vals, upper);
        }
    }

    /// The bounds of non-predicate node `id` on its range, from its children's in `vals` (as
    /// [`Layout::propagate`] computes them).
    fn node_bounds(&self, ir: &Ir, id: NodeId, vals: &[Vec<f64>], upper: bool) -> Vec<f64> {
        let node = ir.node(id);
        let Some((lo, hi)) = self.range[id] else {
            return Vec::new();
        };
        let get = |vals: &[Vec<f64>], c: NodeId, e: usize| vals[c][e - self.base(c)];
        match &node.kind {
            NodeKind::Pred(_) => unreachable!("predicates are set by the caller"),
            NodeKind::And(k) | NodeKind::Or(k) => {
                let mut out = vec![0.0; hi - lo + 1];
                self.fold_children(matches!(node.kind, NodeKind::And(_)), k, vals, lo, &mut out);
                out
            }
            NodeKind::Eventually(_, c) | NodeKind::Always(_, c) => {
                let sup = matches!(node.kind, NodeKind::Eventually(..));
                let reads = if sup != upper { &self.inside[id] } else { &self.meet[id] };
                sliding(&vals[*c], self.base(*c), reads.iter().copied(), sup)
            }
            NodeKind::Until { .. } | NodeKind::Release { .. } if upper => vec![f64::INFINITY; hi - lo + 1],
            NodeKind::Until { pair: [a, b], .. } | NodeKind::Release { pair: [a, b], .. } => {
                let until = matches!(node.kind, NodeKind::Until { .. });
                let reads = if until { &self.inside[id] } else { &self.meet[id] };
                (lo..=hi)
                    .zip(reads)
                    .map(|(e, r)| {
                        let Some((flo, fhi)) = *r else {
                            return if until { f64::NEG_INFINITY } else { f64::INFINITY };
                        };
                        until_value(until, e, flo, fhi, |g| get(vals, *a, g), |f| get(vals, *b, f)).0
                    })
                    .collect()
            }
        }
    }

    /// The ∧ (`and`) or ∨ of children `k` on elements `a..a + out.len()`, written into `out`:
    /// the children folded in order, element-wise (as a fold per element would).
    fn fold_children(&self, and: bool, k: &[NodeId], vals: &[Vec<f64>], a: usize, out: &mut [f64]) {
        out.fill(if and { f64::INFINITY } else { f64::NEG_INFINITY });
        for &c in k {
            let cb = self.base(c);
            let n = out.len();
            for (o, &v) in out.iter_mut().zip(&vals[c][a - cb..a - cb + n]) {
                *o = if and { o.min(v) } else { o.max(v) };
            }
        }
    }

    /// [`Layout::propagate`] on the fine grid of [`Bounds::at_root`], computing each node only
    /// on the elements of its `masks` entry (all of them for `None`); the predicates' entries
    /// of `vals` must be set, with NaN on the elements left out.
    ///
    /// An element left out lies in a coarse element that [`Layout::needed`] found strictly
    /// dominated wherever a needed element reads it: above the minimum (below the maximum) of
    /// every needed parent element whose window or operand list holds it. So skipping it
    /// changes no needed element's value: ∧ and ∨ fold NaN away (`f64::min`/`max` return the
    /// other operand), □ and ◇ slide over the children's computed elements only. A node with
    /// `None` (U, R and everything below them) is computed everywhere from children that are
    /// too, exactly as by `propagate`.
    fn propagate_needed(&self, ir: &Ir, vals: &mut [Vec<f64>], masks: &[Option<Runs>]) {
        for (id, node) in ir.nodes.iter().enumerate() {
            let Some((lo, hi)) = self.range[id] else { continue };
            let Some(runs) = &masks[id] else {
                if !matches!(node.kind, NodeKind::Pred(_)) {
                    vals[id] = self.node_bounds(ir, id, vals, false);
                }
                continue;
            };
            let out: Vec<f64> = match &node.kind {
                NodeKind::Pred(_) => continue,
                NodeKind::And(k) | NodeKind::Or(k) => {
                    let and = matches!(node.kind, NodeKind::And(_));
                    let mut out = vec![f64::NAN; hi - lo + 1];
                    for &(a, b) in runs {
                        self.fold_children(and, k, vals, a, &mut out[a - lo..=b - lo]);
                    }
                    out
                }
                NodeKind::Eventually(_, c) | NodeKind::Always(_, c) => {
                    let sup = matches!(node.kind, NodeKind::Eventually(..));
                    let reads = if sup { &self.inside[id] } else { &self.meet[id] };
                    sliding_on(&vals[*c], self.base(*c), masks[*c].as_deref(), reads, lo, runs, sup)
                }
                NodeKind::Until { .. } | NodeKind::Release { .. } => {
                    unreachable!("U and R are evaluated on every element")
                }
            };
            vals[id] = out;
        }
    }

    /// On the coarse grid: which elements of which nodes can change the root's bound, given
    /// enclosures `lo ≤ b ≤ hi` of the fine grid's bounds of every node on every fine element
    /// inside each coarse one (see [`Bounds::at_root`]). An element is needed when its
    /// parent's element is and it can still be the parent's extreme: a child of a min (∧, □)
    /// whose lower end lies above the parent's upper end is not the minimum, a child of a max
    /// (∨, ◇) whose upper end lies below the parent's lower end is not the maximum. Windows
    /// are taken as the elements meeting them (a fine element inside a fine window lies in a
    /// coarse element meeting it). U and R need all their operands' elements there.
    fn needed(&self, ir: &Ir, lo: &[Vec<f64>], hi: &[Vec<f64>]) -> Vec<Vec<bool>> {
        let mut need: Vec<Vec<bool>> = self
            .range
            .iter()
            .map(|r| r.map_or(Vec::new(), |(a, b)| vec![false; b - a + 1]))
            .collect();
        need[ir.root()][0] = true;
        for id in (0..ir.len()).rev() {
            let Some((elo, ehi)) = self.range[id] else { continue };
            let (below, rest) = need.split_at_mut(id);
            let mine = &rest[0];
            if !mine.iter().any(|&x| x) {
                continue;
            }
            let at = |v: &[Vec<f64>], c: NodeId, e: usize| v[c][e - self.base(c)];
            let needed_elements = || (elo..=ehi).filter(|&e| mine[e - elo]);
            match &ir.node(id).kind {
                NodeKind::Pred(_) => {}
                NodeKind::And(k) | NodeKind::Or(k) => {
                    let and = matches!(ir.node(id).kind, NodeKind::And(_));
                    for e in needed_elements() {
                        for &c in k {
                            let keep = if and {
                                at(lo, c, e) <= at(hi, id, e)
                            } else {
                                at(hi, c, e) >= at(lo, id, e)
                            };
                            if keep {
                                below[c][e - self.base(c)] = true;
                            }
                        }
                    }
                }
                NodeKind::Eventually(_, c) | NodeKind::Always(_, c) => {
                    let sup = matches!(ir.node(id).kind, NodeKind::Eventually(..));
                    let windows: Vec<(usize, usize, f64)> = needed_elements()
                        .filter_map(|e| {
                            let thr = if sup { at(lo, id, e) } else { at(hi, id, e) };
                            self.meet[id][e - elo].map(|(a, b)| (a, b, thr))
                        })
                        .collect();
                    let base = self.base(*c);
                    // A ◇'s child can matter where it may exceed the least threshold of the
                    // windows holding it; a □'s where it may fall below the largest one.
                    let reach = spread(&windows, base, below[*c].len(), !sup);
                    for (i, t) in reach.iter().enumerate() {
                        let Some(t) = *t else { continue };
                        let v = if sup { hi[*c][i] } else { lo[*c][i] };
                        if (sup && v >= t) || (!sup && v <= t) {
                            below[*c][i] = true;
                        }
                    }
                }
                NodeKind::Until { pair: [a, b], .. } | NodeKind::Release { pair: [a, b], .. } => {
                    let (ba, bb) = (self.base(*a), self.base(*b));
                    let mut cover_a = vec![0i64; below[*a].len() + 1];
                    let mut cover_b = vec![0i64; below[*b].len() + 1];
                    for e in needed_elements() {
                        let Some((flo, fhi)) = self.meet[id][e - elo] else {
                            continue;
                        };
                        cover_b[flo - bb] += 1;
                        cover_b[fhi + 1 - bb] -= 1;
                        cover_a[e - ba] += 1;
                        cover_a[fhi + 1 - ba] -= 1;
                    }
                    for (c, cover) in [(*a, cover_a), (*b, cover_b)] {
                        let mut run = 0;
                        for (i, d) in cover.iter().take(below[c].len()).enumerate() {
                            run += d;
                            if run > 0 {
                                below[c][i] = true;
                            }
                        }
                    }
                }
            }
        }
        need
    }
}

/// For each element base..base + len of a child's range, the loosest threshold (the largest
/// when `max`) among the windows (first, last, threshold) that contain it, `None` outside them.
/// The windows of successive elements move monotonically (both ends non-decreasing), which
/// makes this one sweep with a monotone deque; otherwise each window is walked.
fn spread(windows: &[(usize, usize, f64)], base: usize, len: usize, max: bool) -> Vec<Option<f64>> {
    let looser = |a: f64, b: f64| if max { a >= b } else { a <= b };
    let mut out: Vec<Option<f64>> = vec![None; len];
    let monotone = windows.windows(2).all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1);
    if !monotone {
        for &(a, b, t) in windows {
            for slot in &mut out[a - base..=b - base] {
                if slot.is_none_or(|x| looser(t, x)) {
                    *slot = Some(t);
                }
            }
        }
        return out;
    }
    let mut dq: VecDeque<usize> = VecDeque::new();
    let mut next = 0;
    for (i, slot) in out.iter_mut().enumerate() {
        let f = base + i;
        while next < windows.len() && windows[next].0 <= f {
            let t = windows[next].2;
            while dq.back().is_some_and(|&j| looser(t, windows[j].2)) {
                dq.pop_back();
            }
            dq.push_back(next);
            next += 1;
        }
        while dq.front().is_some_and(|&j| windows[j].1 < f) {
            dq.pop_front();
        }
        *slot = dq.front().map(|&j| windows[j].2);
    }
    out
}

impl Bounds {
    /// The bounds of every node of `ir` on every element of its range; `polys` from
    /// [`PredPolys::new`]. (What plots of a bound over time read.)
    pub(crate) fn of(ir: &Ir, fleet: &Fleet, polys: &PredPolys<'_>, opts: &Options) -> Result<Bounds, VerifyError> {
        let lay = Layout::of(ir, fleet, grid_of(ir, fleet, opts.cells_per_sample)?, false)?;
        let mut vals: Vec<Vec<f64>> = vec![Vec::new(); ir.len()];
        for (id, node) in ir.nodes.iter().enumerate() {
            if let (NodeKind::Pred(_), Some((lo, hi))) = (&node.kind, lay.range[id]) {
                vals[id] = pred_bounds(polys.node(id), &lay.grid, lo, hi, None);
            }
        }
        lay.propagate(ir, &mut vals, false);
        Ok(Bounds::from_layout(lay, vals))
    }

    /// The same root bound and witness as [`Bounds::of`], with the precise predicate bounds
    /// computed only where they can change them.
    ///
    /// A first pass runs on the coarse grid of one cell per sample period (each coarse element
    /// a union of fine ones). Every predicate gets an enclosure per coarse cell
    /// (`PredPoly::enclosure_on`, two Horner evaluations), lowered by [`COARSE_SLACK`] so
    /// that it stays below the precise bound of each fine element inside. Both ends go up the
    /// formula: the lower ends by the bound's own rules (on any grid they bound the finer
    /// grid's bounds from below, since a coarse window's elements hold fine ones that the fine
    /// rule reads), the upper ends with ◇ reading the elements that meet its window and □
    /// those inside it (U and R: +∞), which bound the fine values from above.
    /// [`Layout::needed`] then marks the coarse elements that can still be an extreme on the
    /// way to the root. Only the fine elements inside those get the precise bound; the others
    /// keep the coarse lower end, itself a certified lower bound of μ, so every value stays
    /// certified, and on the needed elements — the root's and the witness chain's — the
    /// values equal the full evaluation's: an element left out is strictly dominated there by
    /// a needed one.
    pub(crate) fn at_root(
        ir: &Ir,
        fleet: &Fleet,
        polys: &PredPolys<'_>,
        opts: &Options,
    ) -> Result<Bounds, VerifyError> {
        let lay = Layout::of(ir, fleet, grid_of(ir, fleet, opts.cells_per_sample)?, false)?;
        // The coarse ranges are wider; where they would read past the plan, evaluate all.
        let Ok(coarse) = Layout::of(ir, fleet, grid_of(ir, fleet, 1)?, true) else {
            return Bounds::of(ir, fleet, polys, opts);
        };
        let n = ir.len();
        // Level 0, one cell per segment (Bernstein hulls of whole pieces), screens level 1:
        // its enclosures are computed only where level 0 needs them.
        let segment_grid = Grid {
            m_per_segment: 1,
            ..coarse.grid
        };
        let level0 = Layout::of(ir, fleet, segment_grid, true).ok().map(|l0| {
            let (mut lo0, mut hi0) = (vec![Vec::new(); n], vec![Vec::new(); n]);
            for (id, node) in ir.nodes.iter().enumerate() {
                if let (NodeKind::Pred(_), Some((a, b))) = (&node.kind, l0.range[id]) {
                    (lo0[id], hi0[id]) = pred_enclosures(polys.node(id), &l0.grid, a, b, true, None);
                }
            }
            l0.propagate(ir, &mut lo0, false);
            l0.propagate(ir, &mut hi0, true);
            let need0 = l0.needed(ir, &lo0, &hi0);
            (l0, lo0, hi0, need0)
        });
        let (mut lo, mut hi) = (vec![Vec::new(); n], vec![Vec::new(); n]);
        for (id, node) in ir.nodes.iter().enumerate() {
            if let (NodeKind::Pred(_), Some((a, b))) = (&node.kind, coarse.range[id]) {
                let outer = level0.as_ref().map(|(l0, lo0, hi0, need0)| Screen {
                    per: coarse.grid.m_per_segment,
                    base: l0.base(id),
                    need: &need0[id],
                    lo: &lo0[id],
                    hi: &hi0[id],
                });
                (lo[id], hi[id]) = pred_enclosures(polys.node(id), &coarse.grid, a, b, false, outer);
            }
        }
        coarse.propagate(ir, &mut lo, false);
        coarse.propagate(ir, &mut hi, true);
        let need = coarse.needed(ir, &lo, &hi);
        let per = opts.cells_per_sample.max(1);
        // The fine grid is evaluated only on the elements inside needed coarse elements (see
        // `Layout::propagate_needed`), except below a U or R, whose rule reads every operand
        // element of its windows: there every element is filled as the full evaluation would.
        let mut filled = vec![false; n];
        for id in (0..n).rev() {
            let below_until =
                filled[id] || matches!(ir.node(id).kind, NodeKind::Until { .. } | NodeKind::Release { .. });
            if below_until {
                filled[id] = true;
                for &c in ir.node(id).children() {
                    filled[c] = true;
                }
            }
        }
        let masks: Vec<Option<Runs>> = (0..n)
            .map(|id| match lay.range[id] {
                Some((a, b)) if !filled[id] => Some(fine_runs(per, coarse.base(id), &need[id], a, b)),
                _ => None,
            })
            .collect();
        let mut vals: Vec<Vec<f64>> = vec![Vec::new(); n];
        for (id, node) in ir.nodes.iter().enumerate() {
            let (NodeKind::Pred(_), Some((a, b))) = (&node.kind, lay.range[id]) else {
                continue;
            };
            // Fine elements outside the coarse range (never, the coarse ranges being wider)
            // get the precise bound.
            vals[id] = match &masks[id] {
                Some(runs) => pred_bounds_on(polys.node(id), &lay.grid, a, b, runs),
                None => {
                    let screen = Screen {
                        per,
                        base: coarse.base(id),
                        need: &need[id],
                        lo: &lo[id],
                        hi: &hi[id],
                    };
                    pred_bounds(polys.node(id), &lay.grid, a, b, Some(screen))
                }
            };
        }
        lay.propagate_needed(ir, &mut vals, &masks);
        let mut bounds = Bounds::from_layout(lay, vals);
        bounds.masks = masks;
        Ok(bounds)
    }

    fn from_layout(lay: Layout, vals: Vec<Vec<f64>>) -> Bounds {
        Bounds {
            grid: lay.grid,
            range: lay.range,
            vals,
            wins: lay.wins,
            masks: Vec::new(),
        }
    }

    /// The elements of lo..=hi node `id` has bounds on, as runs.
    fn spans_in(&self, id: NodeId, lo: usize, hi: usize) -> Runs {
        match self.masks.get(id) {
            Some(Some(runs)) => runs
                .iter()
                .filter_map(|&(a, b)| {
                    let (a, b) = (a.max(lo), b.min(hi));
                    (a <= b).then_some((a, b))
                })
                .collect(),
            _ => vec![(lo, hi)],
        }
    }

    /// Whether node `id` has a bound on element `e` (every element of its range, but for a
    /// node of [`Bounds::at_root`] evaluated only where needed).
    fn has(&self, id: NodeId, e: usize) -> bool {
        match self.masks.get(id) {
            Some(Some(runs)) => {
                let i = runs.partition_point(|r| r.1 < e);
                runs.get(i).is_some_and(|r| r.0 <= e)
            }
            _ => true,
        }
    }
    /// The bound at the root, at t = 0.
    pub(crate) fn root(&self, ir: &Ir) -> f64 {
        self.vals[ir.root()][0]
    }

    /// The bound of node `id` on every element it was evaluated on, in time order:
    /// (element start, element end, bound); start = end for a grid point.
    #[cfg(feature = "cli")]
    pub(crate) fn series(&self, id: NodeId) -> Vec<(f64, f64, f64)> {
        let Some((lo, _)) = self.range[id] else {
            return Vec::new();
        };
        self.vals[id]
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let (a, b) = self.grid.span(lo + i);
                (a, b, v)
            })
            .collect()
    }

    fn at(&self, id: NodeId, e: usize) -> f64 {
        self.vals[id][e - self.range[id].map_or(0, |r| r.0)]
    }

    /// The predicate and element that set the root's bound (argmin/argmax chain).
    pub(crate) fn witness(&self, ir: &Ir) -> BoundWitness {
        let last = self.grid.elements() - 1;
        let (mut id, mut e) = (ir.root(), 0usize);
        loop {
            let node = ir.node(id);
            let pick = |it: &mut dyn Iterator<Item = (NodeId, usize)>, max: bool| {
                let mut best: Option<(NodeId, usize, f64)> = None;
                for (c, f) in it {
                    if !self.has(c, f) {
                        continue;
                    }
                    let v = self.at(c, f);
                    if best.is_none_or(|(_, _, b)| if max { v > b } else { v < b }) {
                        best = Some((c, f, v));
                    }
                }
                best.map(|(c, f, _)| (c, f))
            };
            let next = match &node.kind {
                NodeKind::Pred(_) => None,
                NodeKind::And(k) => pick(&mut k.iter().map(|&c| (c, e)), false),
                NodeKind::Or(k) => pick(&mut k.iter().map(|&c| (c, e)), true),
                NodeKind::Eventually(_, c) | NodeKind::Always(_, c) => {
                    let sup = matches!(node.kind, NodeKind::Eventually(..));
                    let w = self.wins[id].expect("temporal nodes have windows");
                    let r = if sup { w.sup_range(e) } else { w.inf_range(e) };
                    clip(r, last).ok().flatten().and_then(|(lo, hi)| {
                        let spans = self.spans_in(*c, lo, hi);
                        pick(&mut spans.iter().flat_map(|&(a, b)| (a..=b).map(|f| (*c, f))), sup)
                    })
                }
                NodeKind::Until { pair: [a, b], .. } | NodeKind::Release { pair: [a, b], .. } => {
                    let until = matches!(node.kind, NodeKind::Until { .. });
                    let w = self.wins[id].expect("temporal nodes have windows");
                    let r = if until { w.sup_range(e) } else { w.inf_range(e) };
                    clip(r, last).ok().flatten().map(|(flo, fhi)| {
                        let (_, choice) = until_value(until, e, flo, fhi, |g| self.at(*a, g), |f| self.at(*b, f));
                        match choice {
                            Choice::Rhs(f) => (*b, f),
                            Choice::Lhs(g) => (*a, g),
                        }
                    })
                }
            };
            match next {
                Some((c, f)) => (id, e) = (c, f),
                None => {
                    return BoundWitness {
                        node: id,
                        element: e,
                        time: self.grid.span(e),
                        value: self.at(id, e),
                    };
                }
            }
        }
    }
}

enum Choice {
    Rhs(usize),
    Lhs(usize),
}

/// The Until (or Release) bound at element e over witnesses flo..=fhi, and which operand
/// element decides it.
fn until_value(
    until: bool,
    e: usize,
    flo: usize,
    fhi: usize,
    lhs: impl Fn(usize) -> f64,
    rhs: impl Fn(usize) -> f64,
) -> (f64, Choice) {
    // Until: inner elements e ..= f − 1 (F a point) or e ..= f (F a cell).
    // Release: inner elements from e (+1 for a cell E) to f − 1.
    let first = if until { e } else { e + e % 2 };
    let worst = if until { f64::NEG_INFINITY } else { f64::INFINITY };
    let mut best = (worst, Choice::Rhs(flo));
    // Running extreme of lhs over first ..= g, and where it is.
    let mut run: Option<(f64, usize)> = None;
    let mut upto = first;
    for f in flo..=fhi {
        let inner_last = if until && !f.is_multiple_of(2) {
            Some(f)
        } else {
            f.checked_sub(1)
        };
        if let Some(il) = inner_last {
            while upto <= il {
                let v = lhs(upto);
                if run.is_none_or(|(r, _)| if until { v < r } else { v > r }) {
                    run = Some((v, upto));
                }
                upto += 1;
            }
        }
        let r = rhs(f);
        let (v, c) = match run {
            Some((p, g)) if (until && p < r) || (!until && p > r) => (p, Choice::Lhs(g)),
            _ => (r, Choice::Rhs(f)),
        };
        if (until && v > best.0) || (!until && v < best.0) {
            best = (v, c);
        }
    }
    best
}

/// The precise bound of one predicate on fine elements, visited in increasing order (see
/// [`pred_bounds`]).
struct PrecisePred<'p> {
    polys: NodePolys<'p>,
    mps: usize,
    delta: Iv,
    /// The elements are visited in order and a cell reads the points at both its ends, so the
    /// last two points evaluated are all a later element can read again.
    recent: [(usize, f64); 2],
}

impl<'p> PrecisePred<'p> {
    fn new(polys: NodePolys<'p>, grid: &Grid) -> PrecisePred<'p> {
        let mps = grid.m_per_segment;
        PrecisePred {
            polys,
            mps,
            delta: cell_width(grid.tf, mps),
            recent: [(usize::MAX, 0.0f64); 2],
        }
    }

    fn local(&self, j: usize) -> Iv {
        Iv::point(j as f64) * self.delta
    }

    /// The bound at grid point m (the lower of both sides at a joint).
    fn point(&mut self, m: usize) -> f64 {
        if let Some(&(_, v)) = self.recent.iter().find(|r| r.0 == m) {
            return v;
        }
        let (k, j) = (m / self.mps, m % self.mps);
        let mut lb = f64::INFINITY;
        if k < self.polys.len() {
            lb = lb.min(self.polys.get(k).value_at(self.local(j)).lo);
        }
        if j == 0 && k > 0 {
            lb = lb.min(self.polys.get(k - 1).value_at(self.local(self.mps)).lo);
        }
        self.recent = [self.recent[1], (m, lb)];
        lb
    }

    /// The bound on element f.
    fn element(&mut self, f: usize) -> f64 {
        let m = f / 2;
        if f.is_multiple_of(2) {
            return self.point(m);
        }
        let (k, j) = (m / self.mps, m % self.mps);
        let poly = self.polys.get(k);
        if poly.monotone_on(self.local(j), self.delta) {
            self.point(m).min(self.point(m + 1))
        } else {
            poly.lower_on(self.local(j), self.delta)
        }
    }
}

/// The predicate's bounds on elements lo..=hi: the lower end of an enclosure of μ there. A
/// point at a segment joint belongs to both segments; both are enclosed. A cell on which μ is
/// certainly monotone takes the lower of its two end points (its minimum is there); other
/// cells take the refined Bernstein bound. With a `screen`, only the elements inside needed
/// coarse elements are computed; the others take their coarse element's lower end (one fill
/// per coarse element, so that the unneeded majority costs a copy each).
fn pred_bounds(polys: NodePolys<'_>, grid: &Grid, lo: usize, hi: usize, screen: Option<Screen<'_>>) -> Vec<f64> {
    let mut pred = PrecisePred::new(polys, grid);
    let mut out = Vec::with_capacity(hi - lo + 1);
    let mut e = lo;
    while e <= hi {
        let (end, skipped) = match &screen {
            None => (hi, None),
            Some(s) => {
                let (end, held) = s.held(e);
                (end.min(hi), held.map(|(l, _)| l))
            }
        };
        if let Some(v) = skipped {
            out.resize(out.len() + (end - e + 1), v);
            e = end + 1;
            continue;
        }
        for f in e..=end {
            out.push(pred.element(f));
        }
        e = end + 1;
    }
    out
}

/// [`pred_bounds`] on the elements of `runs`, NaN on the others of lo..=hi.
fn pred_bounds_on(polys: NodePolys<'_>, grid: &Grid, lo: usize, hi: usize, runs: &[(usize, usize)]) -> Vec<f64> {
    let mut pred = PrecisePred::new(polys, grid);
    let mut out = vec![f64::NAN; hi - lo + 1];
    for &(a, b) in runs {
        for f in a..=b {
            out[f - lo] = pred.element(f);
        }
    }
    out
}

/// How far the pruning pass lowers its block enclosures below their lower ends: a margin
/// for the precise bound's own looseness (a refined Bernstein bound on a cell may lie below μ's
/// minimum by about K·(δ/8)²/8, rounding and square roots by far less), so that a block's
/// lower end stays below the precise bound of every element in it.
const COARSE_SLACK: f64 = 1e-4;

/// On the coarse grid, enclosures [lo, hi] of the fine grid's precise predicate bounds on
/// the fine elements inside each of the elements lo..=hi, from one Taylor enclosure of μ per
/// coarse cell; lo is also a certified lower bound of μ there. A coarse point takes the cell
/// it starts (a segment's end point the cell before it; a joint of two segments the lower of
/// both sides, as the precise bound does).
fn pred_enclosures(
    polys: NodePolys<'_>,
    grid: &Grid,
    lo: usize,
    hi: usize,
    hull: bool,
    outer: Option<Screen<'_>>,
) -> (Vec<f64>, Vec<f64>) {
    let mps = grid.m_per_segment;
    let delta = cell_width(grid.tf, mps);
    let (m_lo, m_hi) = (lo / 2, hi / 2);
    // A joint's point reads the segment before it too.
    let k0 = (m_lo / mps).saturating_sub(1);
    let k1 = (m_hi / mps).min(polys.len() - 1);
    // Per cell, when first read: (lower end lowered by the slack, upper end), NaN read as
    // unbounded.
    let mut memo: Vec<Option<(f64, f64)>> = vec![None; (k1 - k0 + 1) * mps];
    let mut block = |k: usize, j: usize| {
        *memo[(k - k0) * mps + j].get_or_insert_with(|| {
            let x0 = Iv::point(j as f64) * delta;
            // A whole piece (the level of one cell per segment): a shared signal hull where
            // the predicate has one, which screens as well, being the same range up to
            // rounding.
            let enc = if hull {
                polys
                    .segment_enclosure(k)
                    .unwrap_or_else(|| polys.get(k).hull_on(x0, delta))
            } else {
                polys.get(k).enclosure_on(x0, delta)
            };
            let l = enc.lo - COARSE_SLACK * (1.0 + enc.lo.abs());
            (
                if l.is_nan() { f64::NEG_INFINITY } else { l },
                if enc.hi.is_nan() { f64::INFINITY } else { enc.hi },
            )
        })
    };
    let (mut los, mut his) = (Vec::with_capacity(hi - lo + 1), Vec::with_capacity(hi - lo + 1));
    let mut e = lo;
    while e <= hi {
        let (end, held) = match &outer {
            None => (hi, None),
            Some(o) => {
                let (end, held) = o.held(e);
                (end.min(hi), held)
            }
        };
        if let Some((l, h)) = held {
            los.resize(los.len() + (end - e + 1), l);
            his.resize(his.len() + (end - e + 1), h);
            e = end + 1;
            continue;
        }
        // Element 2m is the point m = k·M + j, 2m + 1 the cell after it.
        for f in e..=end {
            let m = f / 2;
            let (k, j) = (m / mps, m % mps);
            let (l, h) = if !f.is_multiple_of(2) || j != 0 || k == 0 {
                block(k, j)
            } else if k == polys.len() {
                block(k - 1, mps - 1)
            } else {
                let (a, b) = (block(k, 0), block(k - 1, mps - 1));
                (a.0.min(b.0), a.1.min(b.1))
            };
            los.push(l);
            his.push(h);
        }
        e = end + 1;
    }
    (los, his)
}

/// A coarser level's verdict on a predicate, for the next finer level ([`pred_enclosures`],
/// [`pred_bounds`]): per coarser element of the predicate's range (from `base` on), whether it
/// is needed and its enclosure, valid for every finer element inside, so that it stands in
/// where the element is not needed.
struct Screen<'a> {
    /// The finer grid has `per` times as many cells.
    per: usize,
    base: usize,
    need: &'a [bool],
    lo: &'a [f64],
    hi: &'a [f64],
}

impl Screen<'_> {
    /// For finer element `e`: the last finer element in the same coarser element, and that
    /// element's enclosure when it is in the range and not needed. A finer point on a coarser
    /// point is that point; everything else lies in the coarser cell around it, which holds
    /// the finer elements up to the one before its end point.
    fn held(&self, e: usize) -> (usize, Option<(f64, f64)>) {
        let m = e / 2;
        let (c, end) = if e.is_multiple_of(2) && m.is_multiple_of(self.per) {
            (2 * (m / self.per), e)
        } else {
            (2 * (m / self.per) + 1, 2 * (m / self.per + 1) * self.per - 1)
        };
        let held = c
            .checked_sub(self.base)
            .filter(|&i| i < self.need.len() && !self.need[i])
            .map(|i| (self.lo[i], self.hi[i]));
        (end, held)
    }
}

/// δ = tf / M as a certified interval (the division rounds to within half an ulp).
fn cell_width(tf: f64, m: usize) -> Iv {
    let d = tf / m as f64;
    Iv {
        lo: d.next_down(),
        hi: d.next_up(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The deque sweep agrees with walking every window, and elements no window holds get none.
    #[test]
    fn spread_sweep_matches_walking_each_window() {
        let windows = [(2, 5, 0.3), (3, 6, 0.1), (3, 9, 0.7), (8, 9, 0.2), (12, 14, -1.0)];
        for max in [true, false] {
            let swept = spread(&windows, 1, 15, max);
            for (i, got) in swept.iter().enumerate() {
                let f = 1 + i;
                let holding = windows.iter().filter(|w| w.0 <= f && f <= w.1).map(|w| w.2);
                let want = if max {
                    holding.reduce(f64::max)
                } else {
                    holding.reduce(f64::min)
                };
                assert_eq!(*got, want, "element {f}, max {max}");
            }
        }
        // Windows that do not move monotonically take the walking path, same answers.
        let unordered = [(5, 9, 0.4), (2, 3, 0.9)];
        assert_eq!(spread(&unordered, 2, 8, true)[0], Some(0.9));
        assert_eq!(spread(&unordered, 2, 8, true)[2], None);
        assert_eq!(spread(&unordered, 2, 8, true)[7], Some(0.4));
    }
}
