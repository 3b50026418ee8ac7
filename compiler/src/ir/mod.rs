//! The core STL IR: an explicit formula DAG over named drones in negation normal form.
//!
//! - Negation appears only inside predicates (their robustness functions are negated), and
//!   Release exists because a negated Until needs it (`docs/semantics.md` §5).
//! - ∧ and ∨ are n-ary; ⊤ and ⊥ never appear (they are folded away by lowering).
//! - Time windows are inclusive ranges of integer sample offsets at dt'. The evaluator never
//!   compares floats to decide window membership.
//! - Nodes are hash-consed: structurally equal subformulas (the same predicate on the same drone,
//!   the same window over the same child) are one node, evaluated once.
//! - Nodes are stored in topological order: every child index is smaller than its parent's, and
//!   the root is the last node. A code generator can walk `nodes` front to back.
//!
//! The IR is an artifact of its own: its types depend on no other stage (the checker's
//! elaborated formula uses [`Signal`] and [`Interval`] from here), [`Ir::validate`] checks every
//! invariant above, every pass validates its output in debug builds, and the IR round-trips
//! through serde (`stlc FILE --emit ir --json`), validated again on the way in.

mod validate;
mod window;

pub use validate::IrError;
pub(crate) use window::{ALIGN_TOL, contains_zero, strict_window};
pub use window::{Offsets, Role, WindowError, exact_window};

use crate::source::{SourceMap, Span};
use rustc_hash::FxHashMap as FastMap;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Index of a node in [`Ir::nodes`].
pub type NodeId = usize;

/// A signal of one drone: a position or velocity coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Signal {
    /// The drone, by index into the mission's drones.
    pub drone: usize,
    /// Which coordinate of the drone.
    pub kind: SignalKind,
}

/// Which coordinate of a drone a [`Signal`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignalKind {
    /// Position on axis 0 = x, 1 = y, 2 = z.
    Pos(u8),
    /// Velocity on axis 0 = x, 1 = y, 2 = z.
    Vel(u8),
}

impl SignalKind {
    /// The axis, 0 = x, 1 = y, 2 = z.
    pub(crate) fn axis(self) -> u8 {
        match self {
            SignalKind::Pos(a) | SignalKind::Vel(a) => a,
        }
    }
}

/// A bounded time interval in seconds, 0 ≤ lo < hi < ∞ (validated by the checker).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower end in seconds.
    pub lo: f64,
    /// Upper end in seconds.
    pub hi: f64,
    /// Whether `lo` is excluded.
    pub lo_open: bool,
    /// Whether `hi` is excluded.
    pub hi_open: bool,
    /// The interval in the source.
    pub span: Span,
}

/// What a predicate measures; strictification margins are reported per kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PredKind {
    /// One face of a box (inside), e.g. `p.x − 1.5 ≥ 0`.
    BoxFace,
    /// One negated face of a box (outside).
    OutsideBoxFace,
    /// Inside a ball: radius − distance to the centre.
    Ball,
    /// Outside a ball: distance to the centre − radius.
    OutsideBall,
    /// The side of a vertical cylinder (inside): r − ‖p_xy − c‖₂.
    Cylinder,
    /// The side of a vertical cylinder (outside): ‖p_xy − c‖₂ − r.
    OutsideCylinder,
    /// One normalised edge row of a prism's polygon (inside), in x and y only.
    PrismEdge,
    /// One negated normalised edge row of a prism's polygon (outside).
    OutsidePrismEdge,
    /// A z face (cap) of a cylinder or prism with a z range (inside).
    CapFace,
    /// A negated z face of a cylinder or prism (outside).
    OutsideCapFace,
    /// One normalised row of a polytope (inside).
    PolytopeRow,
    /// One negated normalised row (outside).
    OutsidePolytopeRow,
    /// Distance between a drone and a fixed point.
    PointDistance,
    /// Distance between two drones.
    Separation,
    /// Affine comparison of positions.
    Affine,
    /// Affine comparison involving velocities (rate bound from the acceleration bound).
    AffineVelocity,
}

impl PredKind {
    pub(crate) fn name(self) -> &'static str {
        match self {
            PredKind::BoxFace => "box face",
            PredKind::OutsideBoxFace => "outside-box face",
            PredKind::Ball => "ball",
            PredKind::OutsideBall => "outside ball",
            PredKind::Cylinder => "cylinder side",
            PredKind::OutsideCylinder => "outside-cylinder side",
            PredKind::PrismEdge => "prism edge",
            PredKind::OutsidePrismEdge => "outside-prism edge",
            PredKind::CapFace => "cap (z face)",
            PredKind::OutsideCapFace => "outside cap (z face)",
            PredKind::PolytopeRow => "polytope row",
            PredKind::OutsidePolytopeRow => "outside-polytope row",
            PredKind::PointDistance => "point distance",
            PredKind::Separation => "separation",
            PredKind::Affine => "affine (position)",
            PredKind::AffineVelocity => "affine (velocity)",
        }
    }
    /// The unit of the robustness value.
    pub(crate) fn unit(self) -> &'static str {
        match self {
            PredKind::AffineVelocity => "m/s",
            _ => "m",
        }
    }
}

/// The other end of a distance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormTarget {
    /// Another drone, by index.
    Drone(usize),
    /// A fixed point in world coordinates.
    Point([f64; 3]),
}

/// A predicate's robustness function μ(x_t).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PredFn {
    /// Σ cᵢ·sᵢ + constant.
    Affine {
        /// The signals sᵢ with their coefficients cᵢ.
        terms: Vec<(Signal, f64)>,
        /// The constant term.
        constant: f64,
    },
    /// sign·‖p_drone − target‖₂ + offset, with sign = ±1; with `planar`, the distance in x
    /// and y only (the z components are left out: a vertical cylinder's side).
    Norm {
        /// The drone whose position is measured.
        drone: usize,
        /// What the distance is measured to.
        target: NormTarget,
        /// +1 for "at least" (distance − bound), −1 for "at most" (bound − distance).
        sign: f64,
        /// The constant added after the signed norm.
        offset: f64,
        /// Whether the norm is over x and y only.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        planar: bool,
    },
}

/// An atomic predicate: robustness μ(x_t) − margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Predicate {
    /// The robustness function μ before the margin.
    pub func: PredFn,
    /// What the predicate measures (its strictification margins are reported per kind).
    pub kind: PredKind,
    /// R_μ: a bound on |dμ/dt| along any feasible trajectory (`docs/semantics.md` §4).
    pub rate: f64,
    /// The strictification margin c_μ subtracted from μ (0 in the unstrictified formula).
    pub margin: f64,
    /// E.g. `drones[2] in goal (face x <= 2)` or `dist(drones[0], drones[3]) >= 0.1`.
    pub(crate) description: String,
}

impl Predicate {
    /// The drones whose signals the predicate reads, in increasing order.
    pub(crate) fn drones(&self) -> Vec<usize> {
        let mut ds = match &self.func {
            PredFn::Affine { terms, .. } => terms.iter().map(|(s, _)| s.drone).collect(),
            PredFn::Norm {
                drone,
                target: NormTarget::Drone(e),
                ..
            } => vec![*drone, *e],
            PredFn::Norm { drone, .. } => vec![*drone],
        };
        ds.sort_unstable();
        ds.dedup();
        ds
    }
    pub(crate) fn uses_velocity(&self) -> bool {
        matches!(&self.func, PredFn::Affine { terms, .. } if terms.iter().any(|(s, _)| matches!(s.kind, SignalKind::Vel(_))))
    }
}

/// A window of sample offsets `lo ..= hi`, never empty.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// First offset, in samples after t.
    pub lo: usize,
    /// Last offset (inclusive).
    pub hi: usize,
    /// Refinement 3 (plan-end clipping): offsets that would read past this absolute sample
    /// index are dropped at evaluation time. Only widened universal windows of φ_s carry it.
    pub(crate) clip: Option<usize>,
    /// The interval in seconds the offsets were computed from: strictification recomputes the
    /// window from it (open ends and misaligned ends matter there), messages print it.
    pub interval: Interval,
}

impl Window {
    /// The offsets used at evaluation time `t`: `lo_eff ..= hi_eff`
    /// ([`stlc_runtime::kernels::clipped_window`] when clipped).
    #[inline]
    pub(crate) fn at(&self, t: usize) -> (usize, usize) {
        match self.clip {
            Some(last) => stlc_runtime::kernels::clipped_window(t, self.lo, self.hi, last),
            None => (self.lo, self.hi),
        }
    }
    /// Number of offsets before clipping.
    pub(crate) fn count(&self) -> usize {
        self.hi - self.lo + 1
    }
    /// The interval in the source.
    pub(crate) fn span(&self) -> Span {
        self.interval.span
    }
}

/// Which φ₁ samples an Until or Release reads for outer offset j.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Inner {
    /// 0 ≤ l < j: the paper's [t, t').
    Open,
    /// 0 ≤ l ≤ j: the strictified Until's widened inner window (S4).
    Closed,
}

impl Inner {
    /// How many φ₁ samples follow offset j: j (open) or j + 1 (closed).
    #[inline]
    pub(crate) fn extra(self) -> usize {
        match self {
            Inner::Open => 0,
            Inner::Closed => 1,
        }
    }
}

/// The operators of the IR; children are [`NodeId`]s of earlier nodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeKind {
    /// An atomic predicate, the only leaf.
    Pred(Predicate),
    /// n ≥ 2 children, sorted and distinct.
    And(Vec<NodeId>),
    /// n ≥ 2 children, sorted and distinct.
    Or(Vec<NodeId>),
    /// `□_w φ`: the minimum of φ over the window.
    Always(Window, NodeId),
    /// `◇_w φ`: the maximum of φ over the window.
    Eventually(Window, NodeId),
    /// `pair = [lhs, rhs]`: max over j of min(rhs(t+j), min over the inner l of lhs(t+l)).
    Until {
        /// The outer offsets j.
        window: Window,
        /// Which φ₁ samples are read for each j.
        inner: Inner,
        /// `[lhs, rhs]`.
        pair: [NodeId; 2],
    },
    /// `pair = [lhs, rhs]`: min over j of max(rhs(t+j), max over the inner l of lhs(t+l)).
    Release {
        /// The outer offsets j.
        window: Window,
        /// Which φ₁ samples are read for each j.
        inner: Inner,
        /// `[lhs, rhs]`.
        pair: [NodeId; 2],
    },
}

/// One node of the DAG with its provenance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// The operator and its operands.
    pub kind: NodeKind,
    /// The source of the (first) formula that produced the node.
    pub(crate) span: Span,
    /// A short name for composite nodes built from one source predicate (a box membership is
    /// an ∧ of faces), e.g. `drones[0] in goal`.
    pub label: Option<String>,
}

impl Node {
    /// The children in operand order (`[lhs, rhs]` for Until and Release).
    pub fn children(&self) -> &[NodeId] {
        match &self.kind {
            NodeKind::Pred(_) => &[],
            NodeKind::And(k) | NodeKind::Or(k) => k,
            NodeKind::Always(_, c) | NodeKind::Eventually(_, c) => std::slice::from_ref(c),
            NodeKind::Until { pair, .. } | NodeKind::Release { pair, .. } => pair,
        }
    }
    /// The time window of a temporal node; `None` for predicates, ∧ and ∨.
    pub fn window(&self) -> Option<&Window> {
        match &self.kind {
            NodeKind::Always(w, _) | NodeKind::Eventually(w, _) => Some(w),
            NodeKind::Until { window, .. } | NodeKind::Release { window, .. } => Some(window),
            _ => None,
        }
    }
    /// The operator's lowercase name (`pred`, `and`, `until`, ...), as printed by `--emit ir`.
    pub fn kind_name(&self) -> &'static str {
        match &self.kind {
            NodeKind::Pred(_) => "pred",
            NodeKind::And(_) => "and",
            NodeKind::Or(_) => "or",
            NodeKind::Always(..) => "always",
            NodeKind::Eventually(..) => "eventually",
            NodeKind::Until { .. } => "until",
            NodeKind::Release { .. } => "release",
        }
    }
}

/// A formula in IR form. Deserialising validates it ([`Ir::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "IrFields")]
pub struct Ir {
    /// Topological order; the root is the last node.
    pub nodes: Vec<Node>,
    /// dt' in seconds, to print windows in seconds.
    pub(crate) sample_period: f64,
    /// Drone names, indexed by the drone numbers of [`Signal`] and [`PredFn::Norm`].
    pub(crate) drone_names: Vec<String>,
}

/// What an IR deserialises from, before validation.
#[derive(Deserialize)]
struct IrFields {
    nodes: Vec<Node>,
    sample_period: f64,
    drone_names: Vec<String>,
}

impl TryFrom<IrFields> for Ir {
    type Error = IrError;
    fn try_from(f: IrFields) -> Result<Ir, IrError> {
        let ir = Ir {
            nodes: f.nodes,
            sample_period: f.sample_period,
            drone_names: f.drone_names,
        };
        ir.validate()?;
        Ok(ir)
    }
}

impl Ir {
    /// The root node: the last one.
    pub fn root(&self) -> NodeId {
        self.nodes.len() - 1
    }
    /// The node with index `id`.
    pub fn node(&self, id: NodeId) -> &Node {
        &self.nodes[id]
    }
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    /// Whether the IR has no nodes (never true of a validated IR).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    /// Every predicate node with its index, in topological order.
    pub fn predicates(&self) -> impl Iterator<Item = (NodeId, &Predicate)> {
        self.nodes.iter().enumerate().filter_map(|(i, n)| match &n.kind {
            NodeKind::Pred(p) => Some((i, p)),
            _ => None,
        })
    }
    pub(crate) fn uses_velocity(&self) -> bool {
        self.predicates().any(|(_, p)| p.uses_velocity())
    }
    /// The top-level conjuncts: the root's children if the root is an ∧, else the root.
    pub(crate) fn conjuncts(&self) -> Vec<NodeId> {
        match &self.node(self.root()).kind {
            NodeKind::And(k) => k.clone(),
            _ => vec![self.root()],
        }
    }
    /// A compact, human-readable rendering of a subformula, cut at `max_len` characters.
    pub(crate) fn render(&self, id: NodeId, max_len: usize) -> String {
        let mut out = String::new();
        self.render_into(id, &mut out, max_len);
        if out.chars().count() > max_len {
            out = out.chars().take(max_len.saturating_sub(1)).collect();
            out.push('…');
        }
        out
    }
    fn render_into(&self, id: NodeId, out: &mut String, max_len: usize) {
        if out.len() > max_len * 4 {
            return;
        }
        let node = self.node(id);
        if let Some(l) = &node.label {
            out.push_str(l);
            return;
        }
        let h = self.sample_period;
        let win = |w: &Window| format!("[{}, {}]", fmt_secs(w.lo as f64 * h), fmt_secs(w.hi as f64 * h));
        match &node.kind {
            NodeKind::Pred(p) => out.push_str(&p.description),
            NodeKind::And(k) | NodeKind::Or(k) => {
                let op = if matches!(node.kind, NodeKind::And(_)) {
                    " and "
                } else {
                    " or "
                };
                out.push('(');
                for (i, c) in k.iter().enumerate() {
                    if i > 0 {
                        out.push_str(op);
                    }
                    self.render_into(*c, out, max_len);
                }
                out.push(')');
            }
            NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                out.push_str(if matches!(node.kind, NodeKind::Always(..)) {
                    "always"
                } else {
                    "eventually"
                });
                out.push_str(&win(w));
                out.push(' ');
                self.render_into(*c, out, max_len);
            }
            NodeKind::Until { window, pair, .. } | NodeKind::Release { window, pair, .. } => {
                let op = if matches!(node.kind, NodeKind::Until { .. }) {
                    "until"
                } else {
                    "release"
                };
                out.push('(');
                self.render_into(pair[0], out, max_len);
                out.push_str(&format!(" {op}{} ", win(window)));
                self.render_into(pair[1], out, max_len);
                out.push(')');
            }
        }
    }
    /// The `--emit ir` printer; with sources, spans print as line numbers.
    pub fn display<'a>(&'a self, sources: Option<&'a SourceMap>) -> IrDisplay<'a> {
        IrDisplay { ir: self, sources }
    }
}

impl fmt::Display for Ir {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.display(None).fmt(f)
    }
}

/// The `--emit ir` rendering of an [`Ir`], from [`Ir::display`].
pub struct IrDisplay<'a> {
    ir: &'a Ir,
    sources: Option<&'a SourceMap>,
}

/// Seconds without trailing noise: 6, 0.05, 6.05.
pub fn fmt_secs(s: f64) -> String {
    let r = (s * 1e9).round() / 1e9;
    format!("{r}")
}

/// An interval as written: `[0, 6]`, `(10, 20)`.
pub(crate) fn fmt_interval(iv: &Interval) -> String {
    format!(
        "{}{}, {}{}",
        if iv.lo_open { "(" } else { "[" },
        fmt_secs(iv.lo),
        fmt_secs(iv.hi),
        if iv.hi_open { ")" } else { "]" }
    )
}

fn fmt_num(x: f64) -> String {
    let r = (x * 1e9).round() / 1e9;
    format!("{r}")
}

impl fmt::Display for IrDisplay<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ir = self.ir;
        let h = ir.sample_period;
        writeln!(f, "; {} nodes, root %{}, dt' = {} s", ir.len(), ir.root(), fmt_secs(h))?;
        for (id, node) in ir.nodes.iter().enumerate() {
            let mut line = format!("%{id:<4} {:<10}", node.kind_name());
            let args = |k: &[NodeId]| k.iter().map(|c| format!("%{c}")).collect::<Vec<_>>().join(" ");
            let win = |w: &Window| {
                let mut s = format!(
                    "[{}..{}] = [{}, {}] s",
                    w.lo,
                    w.hi,
                    fmt_secs(w.lo as f64 * h),
                    fmt_secs(w.hi as f64 * h)
                );
                if let Some(c) = w.clip {
                    s.push_str(&format!(" clip@{c}"));
                }
                s
            };
            match &node.kind {
                NodeKind::Pred(p) => {
                    line.push_str(&format!(
                        "{}  μ = {}",
                        p.description,
                        render_fn(&p.func, &ir.drone_names)
                    ));
                    line.push_str(&format!("  R = {} {}/s", fmt_num(p.rate), p.kind.unit()));
                    if p.margin != 0.0 {
                        line.push_str(&format!("  margin {} {}", fmt_num(p.margin), p.kind.unit()));
                    }
                }
                NodeKind::And(k) | NodeKind::Or(k) => line.push_str(&args(k)),
                NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                    line.push_str(&format!("{} %{c}", win(w)));
                }
                NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                    let inner = match inner {
                        Inner::Open => "l<j",
                        Inner::Closed => "l<=j",
                    };
                    line.push_str(&format!("{} inner {inner} %{} %{}", win(window), pair[0], pair[1]));
                }
            }
            if let Some(l) = &node.label {
                line.push_str(&format!("  ; {l}"));
            }
            match self.sources {
                Some(s) if node.span != Span::default() => {
                    let (l, c) = s.line_col(node.span.file, node.span.start as usize);
                    line.push_str(&format!("  @ {}:{l}:{c}", s.name(node.span.file)));
                }
                _ => line.push_str(&format!("  @ {}..{}", node.span.start, node.span.end)),
            }
            writeln!(f, "{line}")?;
        }
        Ok(())
    }
}

fn signal_name(s: &Signal, names: &[String]) -> String {
    let d = names.get(s.drone).map(String::as_str).unwrap_or("?");
    let (v, a) = match s.kind {
        SignalKind::Pos(a) => ("", a),
        SignalKind::Vel(a) => ("v", a),
    };
    format!("{d}.{v}{}", ["x", "y", "z"].get(a as usize).copied().unwrap_or("?"))
}

/// `2·drones[0].x − drones[1].vz + 0.5`.
pub(crate) fn render_affine(terms: &[(Signal, f64)], constant: f64, names: &[String]) -> String {
    let mut s = String::new();
    for (i, (sig, c)) in terms.iter().enumerate() {
        let (neg, mag) = (*c < 0.0, c.abs());
        if i == 0 {
            if neg {
                s.push('-');
            }
        } else {
            s.push_str(if neg { " - " } else { " + " });
        }
        if mag != 1.0 {
            s.push_str(&format!("{}*", fmt_num(mag)));
        }
        s.push_str(&signal_name(sig, names));
    }
    if constant != 0.0 || terms.is_empty() {
        if terms.is_empty() {
            s.push_str(&fmt_num(constant));
        } else {
            s.push_str(&format!(
                " {} {}",
                if constant < 0.0 { "-" } else { "+" },
                fmt_num(constant.abs())
            ));
        }
    }
    s
}

fn render_fn(f: &PredFn, names: &[String]) -> String {
    match f {
        PredFn::Affine { terms, constant } => render_affine(terms, *constant, names),
        PredFn::Norm {
            drone,
            target,
            sign,
            offset,
            planar,
        } => {
            let d = names.get(*drone).map(String::as_str).unwrap_or("?");
            let t = match target {
                NormTarget::Drone(e) => names.get(*e).cloned().unwrap_or_else(|| "?".into()),
                NormTarget::Point(p) => format!("({}, {}, {})", fmt_num(p[0]), fmt_num(p[1]), fmt_num(p[2])),
            };
            let sgn = if *sign < 0.0 { "-" } else { "" };
            let off = if *offset < 0.0 {
                format!(" - {}", fmt_num(-offset))
            } else {
                format!(" + {}", fmt_num(*offset))
            };
            let xy = if *planar { "_xy" } else { "" };
            format!("{sgn}|{d} - {t}|{xy}{off}")
        }
    }
}

/// Builds an [`Ir`] with hash-consing. Nodes are appended in creation order, which is
/// topological because children exist before their parents.
#[derive(Debug)]
pub(crate) struct IrBuilder {
    nodes: Vec<Node>,
    index: FastMap<Vec<u64>, NodeId>,
    /// The key of the node being added, reused: adding a node that is already there (every
    /// second lowering of a shared subformula) allocates nothing.
    key: Vec<u64>,
}

impl Default for IrBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl IrBuilder {
    pub(crate) fn new() -> IrBuilder {
        IrBuilder {
            nodes: Vec::new(),
            index: FastMap::default(),
            key: Vec::new(),
        }
    }
    /// A builder with room for `n` nodes: a pass over an IR of `n` nodes builds about as many,
    /// and growing a vector of nodes copies them all.
    pub(crate) fn with_capacity(n: usize) -> IrBuilder {
        let mut index = FastMap::default();
        index.reserve(n);
        IrBuilder {
            nodes: Vec::with_capacity(n),
            index,
            key: Vec::new(),
        }
    }
    /// Adds a node, or returns the existing structurally equal one (keeping its span).
    /// Children of ∧/∨ are sorted and deduplicated here.
    pub(crate) fn add(&mut self, mut kind: NodeKind, span: Span) -> NodeId {
        if let NodeKind::And(k) | NodeKind::Or(k) = &mut kind {
            k.sort_unstable();
            k.dedup();
        }
        let mut key = std::mem::take(&mut self.key);
        key.clear();
        node_key(&kind, &mut key);
        let found = self.index.get(key.as_slice()).copied();
        if let Some(id) = found {
            self.key = key;
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(Node {
            kind,
            span,
            label: None,
        });
        self.index.insert(key.clone(), id);
        self.key = key;
        id
    }
    /// [`IrBuilder::add`] for a predicate whose description is built only when the node is new
    /// (the formatting was a large part of lowering a fleet's pairwise separations).
    pub(crate) fn add_described(
        &mut self,
        kind: NodeKind,
        span: Span,
        describe: impl FnOnce(&PredFn) -> String,
    ) -> NodeId {
        let fresh = self.nodes.len();
        let id = self.add(kind, span);
        if id == fresh
            && let NodeKind::Pred(p) = &mut self.nodes[id].kind
        {
            p.description = describe(&p.func);
        }
        id
    }
    pub(crate) fn node(&self, id: NodeId) -> &Node {
        &self.nodes[id]
    }
    pub(crate) fn set_label(&mut self, id: NodeId, label: String) {
        let n = &mut self.nodes[id];
        if n.label.is_none() {
            n.label = Some(label);
        }
    }
    /// The IR of the nodes reachable from `root`, renumbered so that the root is last.
    pub(crate) fn finish(self, root: NodeId, sample_period: f64, drone_names: Vec<String>) -> Ir {
        self.finish_mapped(root, sample_period, drone_names).0
    }

    /// [`IrBuilder::finish`], plus where each builder node went (`None`: unreachable, dropped).
    pub(crate) fn finish_mapped(
        self,
        root: NodeId,
        sample_period: f64,
        drone_names: Vec<String>,
    ) -> (Ir, Vec<Option<NodeId>>) {
        let mut reach = vec![false; self.nodes.len()];
        reach[root] = true;
        for id in (0..=root).rev() {
            if reach[id] {
                for &c in self.nodes[id].children() {
                    reach[c] = true;
                }
            }
        }
        let mut map = vec![None; self.nodes.len()];
        let mut nodes = Vec::with_capacity(reach.iter().filter(|&&r| r).count());
        let renumber =
            |map: &[Option<NodeId>], c: &mut NodeId| *c = map[*c].expect("children of reachable nodes are reachable");
        for (id, node) in self.nodes.into_iter().enumerate().take(root + 1) {
            if !reach[id] {
                continue;
            }
            map[id] = Some(nodes.len());
            let mut node = node;
            match &mut node.kind {
                NodeKind::Pred(_) => {}
                NodeKind::And(k) | NodeKind::Or(k) => k.iter_mut().for_each(|c| renumber(&map, c)),
                NodeKind::Always(_, c) | NodeKind::Eventually(_, c) => renumber(&map, c),
                NodeKind::Until { pair, .. } | NodeKind::Release { pair, .. } => {
                    pair.iter_mut().for_each(|c| renumber(&map, c))
                }
            }
            nodes.push(node);
        }
        let ir = Ir {
            nodes,
            sample_period,
            drone_names,
        };
        (ir, map)
    }
}

/// Appends the structural identity of a node to `k`: everything but span and label. Floats compare by bits,
/// so only bit-identical coefficients merge (exact, never approximate).
fn node_key(kind: &NodeKind, k: &mut Vec<u64>) {
    // The source interval is part of a window's identity: two intervals with the same offsets
    // at dt' (say (10, 20) and [10.001, 19.999]) strictify to different windows.
    let win = |k: &mut Vec<u64>, w: &Window| {
        k.push(w.lo as u64);
        k.push(w.hi as u64);
        k.push(w.clip.map_or(u64::MAX, |c| c as u64));
        k.push(w.interval.lo.to_bits());
        k.push(w.interval.hi.to_bits());
        k.push(u64::from(w.interval.lo_open) | u64::from(w.interval.hi_open) << 1);
    };
    match kind {
        NodeKind::Pred(p) => {
            k.push(0);
            k.push(p.kind as u64);
            k.push(p.margin.to_bits());
            k.push(p.rate.to_bits());
            match &p.func {
                PredFn::Affine { terms, constant } => {
                    k.push(0);
                    k.push(terms.len() as u64);
                    for (s, c) in terms {
                        k.push(s.drone as u64);
                        k.push(match s.kind {
                            SignalKind::Pos(a) => a as u64,
                            SignalKind::Vel(a) => 3 + a as u64,
                        });
                        k.push(c.to_bits());
                    }
                    k.push(constant.to_bits());
                }
                PredFn::Norm {
                    drone,
                    target,
                    sign,
                    offset,
                    planar,
                } => {
                    k.push(if *planar { 2 } else { 1 });
                    k.push(*drone as u64);
                    match target {
                        NormTarget::Drone(e) => {
                            k.push(0);
                            k.push(*e as u64);
                        }
                        NormTarget::Point(p) => {
                            k.push(1);
                            k.extend(p.iter().map(|x| x.to_bits()));
                        }
                    }
                    k.push(sign.to_bits());
                    k.push(offset.to_bits());
                }
            }
        }
        NodeKind::And(c) | NodeKind::Or(c) => {
            k.push(if matches!(kind, NodeKind::And(_)) { 1 } else { 2 });
            k.extend(c.iter().map(|&c| c as u64));
        }
        NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
            k.push(if matches!(kind, NodeKind::Always(..)) { 3 } else { 4 });
            win(k, w);
            k.push(*c as u64);
        }
        NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
            k.push(if matches!(kind, NodeKind::Until { .. }) { 5 } else { 6 });
            win(k, window);
            k.push(*inner as u64);
            k.extend(pair.iter().map(|&c| c as u64));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interval(lo: f64, hi: f64) -> Interval {
        Interval {
            lo,
            hi,
            lo_open: false,
            hi_open: false,
            span: Span::default(),
        }
    }

    fn face(c: f64) -> NodeKind {
        NodeKind::Pred(Predicate {
            func: PredFn::Affine {
                terms: vec![(
                    Signal {
                        drone: 0,
                        kind: SignalKind::Pos(0),
                    },
                    1.0,
                )],
                constant: c,
            },
            kind: PredKind::BoxFace,
            rate: 1.0,
            margin: 0.0,
            description: format!("face {c}"),
        })
    }

    #[test]
    fn hash_consing_merges_equal_nodes_and_sorts_children() {
        let mut b = IrBuilder::new();
        let a = b.add(face(1.0), Span::default());
        let a2 = b.add(face(1.0), Span::new(0, 5, 9));
        assert_eq!(a, a2);
        let c = b.add(face(2.0), Span::default());
        assert_ne!(a, c);
        let x = b.add(NodeKind::And(vec![c, a]), Span::default());
        let y = b.add(NodeKind::And(vec![a, c, a]), Span::default());
        assert_eq!(x, y);
        assert_eq!(b.node(x).children(), &[a, c]);
        let or = b.add(NodeKind::Or(vec![a, c]), Span::default());
        assert_ne!(or, x);
    }

    #[test]
    fn finish_drops_unreachable_nodes_and_keeps_topological_order() {
        let mut b = IrBuilder::new();
        let dead = b.add(face(5.0), Span::default());
        let a = b.add(face(1.0), Span::default());
        let c = b.add(face(2.0), Span::default());
        let w = Window {
            lo: 0,
            hi: 3,
            clip: None,
            interval: interval(0.0, 0.15),
        };
        let al = b.add(NodeKind::Always(w, a), Span::default());
        let root = b.add(NodeKind::And(vec![al, c]), Span::default());
        let ir = b.finish(root, 0.05, vec!["drones[0]".into()]);
        assert_eq!(ir.len(), 4);
        assert!(dead < a);
        for (id, n) in ir.nodes.iter().enumerate() {
            assert!(n.children().iter().all(|&c| c < id));
        }
        let text = ir.to_string();
        assert!(text.contains("always"), "{text}");
        assert!(text.contains("[0..3] = [0, 0.15] s"), "{text}");
    }

    #[test]
    fn clipped_window_never_reads_past_the_plan_end() {
        let w = Window {
            lo: 0,
            hi: 121,
            clip: Some(120),
            interval: interval(0.0, 6.0),
        };
        assert_eq!(w.at(0), (0, 120));
        assert_eq!(w.at(100), (0, 20));
        assert_eq!(w.at(120), (0, 0));
        let w = Window {
            lo: 5,
            hi: 10,
            clip: Some(120),
            interval: interval(0.25, 0.5),
        };
        assert_eq!(w.at(118), (2, 2));
        assert_eq!(w.at(10), (5, 10));
    }
}
