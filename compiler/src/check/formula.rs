//! The elaborated mission: the checker's output and the IR's input.
//!
//! Everything here is explicit: parameters are substituted, units are converted to SI (metres,
//! seconds), quantifiers and templates are expanded, and drones are indices into
//! [`Mission::drones`] (named like `drones[3]`). Negation, implication and nesting are still as
//! the user wrote them; the IR turns this into negation normal form. Spans point at the source
//! that produced each node (inside a template body for expanded templates).

pub use crate::ir::{Interval, Signal, SignalKind};
use crate::source::{FileId, Span};
use std::sync::Arc;
pub use stlc_runtime::mission::{Aabb, Guarantee, Motion, Shape, SmoothingKind};

/// A fully elaborated mission.
#[derive(Clone, Debug, PartialEq)]
pub struct Mission {
    /// The mission's name, as declared after `mission`.
    pub name: String,
    /// The file the mission was read from.
    pub file: FileId,
    /// Parameter values after defaults and overrides, in declaration order.
    pub params: Vec<ParamValue>,
    /// The world box every drone must stay inside.
    pub world: Aabb,
    /// The `world` declaration, for diagnostics about the world box.
    pub world_span: Span,
    /// Named regions in declaration order (the mission's, then imported ones); the members
    /// of region arrays and sets are here too, named `stones[0]`, … unless named already.
    pub regions: Vec<NamedRegion>,
    /// Declared region arrays and sets, by the names of their members.
    pub region_sets: Vec<NamedRegionSet>,
    /// Every drone, fleets in declaration order, members in index order.
    pub drones: Vec<Drone>,
    /// Every fleet in declaration order; [`Drone::fleet`] indexes this.
    pub fleets: Vec<Fleet>,
    /// The `plan { }` settings: horizon, waypoint and sample periods, motion model, smoothing.
    pub plan: PlanSettings,
    /// The specification φ (`spec = ...`).
    pub spec: Formula,
    /// `minimize`: the secondary objective, if any.
    pub objective: Option<stlc_runtime::mission::Objective>,
    /// `via` hints, in declaration order: formulas the planner's initial guess is routed for,
    /// which are not part of φ.
    pub hints: Vec<Formula>,
}

/// A parameter after defaults and `--set` overrides, as `stlc check` reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamValue {
    /// The parameter's name.
    pub name: String,
    /// Its value in SI units.
    pub value: Value,
    /// Set by `--set` (or the library API) rather than the default.
    pub overridden: bool,
}

/// A compile-time value (parameters and `let` constants).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// An integer (counts, indices, fleet sizes).
    Int(i64),
    /// A real number in SI units with its dimension.
    Real(f64, Dim),
    /// A boolean flag.
    Bool(bool),
}

/// Physical dimension of a real value, for unit checking.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dim {
    /// A pure number.
    Dimensionless,
    /// Seconds.
    Time,
    /// Metres.
    Length,
    /// Metres per second.
    Speed,
    /// Metres per second squared.
    Acceleration,
}

impl Dim {
    /// The dimension's name as messages print it, e.g. `length`.
    pub fn name(self) -> &'static str {
        match self {
            Dim::Dimensionless => "dimensionless",
            Dim::Time => "time",
            Dim::Length => "length",
            Dim::Speed => "speed",
            Dim::Acceleration => "acceleration",
        }
    }
    /// The SI unit printed in messages.
    pub fn unit(self) -> &'static str {
        match self {
            Dim::Dimensionless => "",
            Dim::Time => "s",
            Dim::Length => "m",
            Dim::Speed => "m/s",
            Dim::Acceleration => "m/s^2",
        }
    }
}

/// A region declared with `region NAME = ...`.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedRegion {
    /// The declared name.
    pub name: String,
    /// The shape in world coordinates.
    pub shape: Shape,
    /// The declaration, for diagnostics.
    pub span: Span,
}

/// `region stones = [...]` or `regions targets = {a, b}`: its members' names, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedRegionSet {
    /// The declared name.
    pub name: String,
    /// The member regions' names, in order.
    pub members: Vec<String>,
    /// Declared as a set `{..}` (printing only).
    pub set: bool,
    /// The declaration, for diagnostics.
    pub span: Span,
}

/// One drone of the fleet, with its dynamic limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Drone {
    /// The printed name: `drones[3]`, or the fleet name for a fleet declared without a size.
    pub name: String,
    /// Index of its fleet in [`Mission::fleets`].
    pub fleet: usize,
    /// Per-axis speed bound v̄ (m/s).
    pub vmax: [f64; 3],
    /// Per-axis acceleration bound ā (m/s²).
    pub amax: [f64; 3],
    /// The fixed start position from the mission, or `None` when the planner chooses it.
    pub start: Option<[f64; 3]>,
    /// Euclidean speed bound ‖v‖ ≤ speed (m/s), `speed <= ...` on the fleet.
    pub speed: Option<f64>,
    /// Euclidean acceleration bound ‖a‖ ≤ accel (m/s²).
    pub accel: Option<f64>,
    /// A planar drone's fixed altitude (m): z is no decision variable.
    pub altitude: Option<f64>,
}

impl Drone {
    /// The bound on |v_a| the rate bounds use (`docs/semantics.md` §4): min(v̄_a, speed), and 0
    /// on z for a planar drone (its z is constant).
    pub fn rate_vmax(&self) -> [f64; 3] {
        self.limited(self.vmax, self.speed)
    }
    /// The same for |a_a|: min(ā_a, accel), 0 on z when planar.
    pub fn rate_amax(&self) -> [f64; 3] {
        self.limited(self.amax, self.accel)
    }
    fn limited(&self, per_axis: [f64; 3], norm: Option<f64>) -> [f64; 3] {
        std::array::from_fn(|a| {
            if a == 2 && self.altitude.is_some() {
                0.0
            } else {
                norm.map_or(per_axis[a], |n| per_axis[a].min(n))
            }
        })
    }
}

/// A `drone` declaration: one drone or an indexed group of them.
#[derive(Clone, Debug, PartialEq)]
pub struct Fleet {
    /// The declared name.
    pub name: String,
    /// Index of the first member in [`Mission::drones`]; members are contiguous.
    pub first: usize,
    /// How many drones it has (1 for a fleet declared without a size).
    pub count: usize,
    /// Whether it was declared with `[SIZE]` (members print as `name[i]`).
    pub indexed: bool,
    /// The declaration, for diagnostics.
    pub span: Span,
}

/// The planning grid and options of the `plan { }` block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanSettings {
    /// T_plan in seconds (N·Tf).
    pub horizon: f64,
    /// The `horizon` setting (or the block), for diagnostics about the grid.
    pub horizon_span: Span,
    /// Tf in seconds.
    pub waypoint_period: f64,
    /// dt' in seconds.
    pub sample_period: f64,
    /// How the trajectory moves between waypoints (stop-and-go or free velocity).
    pub motion: Motion,
    /// The smoothing of min/max used by the planner's robustness.
    pub smoothing: Smoothing,
    /// `terminal_velocity = zero`: the plan ends at rest.
    pub terminal_velocity_zero: bool,
    /// `guarantee = samples`: plan and certify at the samples only, without strictification.
    pub guarantee: Guarantee,
    /// Span of the `plan { }` block (or of the mission name when there is none).
    pub span: Span,
}

/// The smoothed robustness the planner maximises: which smooth min/max and how sharp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothing {
    /// Sound (under-approximating) or log-sum-exp smoothing.
    pub kind: SmoothingKind,
    /// Sharpness; `None` lets the compiler choose it from the error target.
    pub k: Option<f64>,
}

/// One node of the elaborated formula, with the source it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Formula {
    /// The operator or predicate.
    pub kind: FormulaKind,
    /// The source that produced this node.
    pub span: Span,
    /// The outermost template call this formula was expanded from (`None` outside templates).
    pub call: Option<Arc<TemplateCall>>,
}

/// A template call, as margins and reports name the formulas it produced.
#[derive(Clone, Debug, PartialEq)]
pub struct TemplateCall {
    /// The template's name.
    pub template: String,
    /// The call with drone arguments resolved, e.g. `reach_avoid(drones[2], goal, unsafe, T)`.
    pub text: String,
    /// The call expression.
    pub span: Span,
}

impl Formula {
    /// Marks this formula and every subformula without a call as expanded from `call`.
    pub fn set_call(&mut self, call: &Arc<TemplateCall>) {
        if self.call.is_none() {
            self.call = Some(call.clone());
        }
        match &mut self.kind {
            FormulaKind::True | FormulaKind::False | FormulaKind::Pred(_) => {}
            FormulaKind::Not(a) | FormulaKind::Always(_, a) | FormulaKind::Eventually(_, a) => a.set_call(call),
            FormulaKind::And(v) | FormulaKind::Or(v) => v.iter_mut().for_each(|a| a.set_call(call)),
            FormulaKind::Implies(a, b) | FormulaKind::Until(_, a, b) => {
                a.set_call(call);
                b.set_call(call);
            }
        }
    }
}

/// The operators of the elaborated formula, before negation normal form.
#[derive(Clone, Debug, PartialEq)]
pub enum FormulaKind {
    /// The constant true formula.
    True,
    /// The constant false formula.
    False,
    /// An atomic predicate.
    Pred(Predicate),
    /// Negation.
    Not(Box<Formula>),
    /// n-ary, as written or expanded from a `forall` (never empty: an empty `forall` is `True`).
    And(Vec<Formula>),
    /// n-ary (never empty: an empty `exists` is `False`).
    Or(Vec<Formula>),
    /// `lhs implies rhs`, kept until negation normal form rewrites it.
    Implies(Box<Formula>, Box<Formula>),
    /// `always[I] φ`: φ at every t' ∈ t+I.
    Always(Interval, Box<Formula>),
    /// `eventually[I] φ`: φ at some t' ∈ t+I.
    Eventually(Interval, Box<Formula>),
    /// `lhs until[I] rhs`: rhs at some t' ∈ t+I, lhs on [t, t').
    Until(Interval, Box<Formula>, Box<Formula>),
}

/// An atomic predicate μ(x) ≥ 0 with its robustness function.
#[derive(Clone, Debug, PartialEq)]
pub enum Predicate {
    /// Drone position inside a region; robustness is the signed depth (L∞ for boxes).
    In {
        /// The drone, by index into [`Mission::drones`].
        drone: usize,
        /// The region it must be in.
        region: Region,
    },
    /// Σ cᵢ·sᵢ + constant ≥ 0; `<=`/`<` comparisons are flipped into this form.
    Affine(Affine),
    /// Distance between a drone and another drone or a point compared with a bound.
    Dist {
        /// The drone whose position is measured.
        drone: usize,
        /// What the distance is measured to.
        target: DistTarget,
        /// Whether the distance must be at least or at most the bound.
        op: DistOp,
        /// The bound in metres.
        bound: f64,
    },
}

/// A region as used in a predicate: its name (if it was named) and its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// The region's declared name; `None` for a shape written inline.
    pub name: Option<String>,
    /// The shape in world coordinates.
    pub shape: Shape,
}

/// A linear predicate over signals: Σ cᵢ·sᵢ + constant ≥ 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    /// The signals sᵢ with their coefficients cᵢ.
    pub terms: Vec<(Signal, f64)>,
    /// The constant term.
    pub constant: f64,
    /// Dimension of the compared quantity (length or speed).
    pub dim: Dim,
}

/// What a `dist` predicate measures to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DistTarget {
    /// Another drone, by index into [`Mission::drones`].
    Drone(usize),
    /// A fixed point in world coordinates.
    Point([f64; 3]),
}

/// The comparison of a `dist` predicate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DistOp {
    /// `dist(..) >= bound`: robustness ‖·‖ − bound.
    AtLeast,
    /// `dist(..) <= bound`: robustness bound − ‖·‖.
    AtMost,
}
