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
    pub name: String,
    /// The file the mission was read from.
    pub file: FileId,
    /// Parameter values after defaults and overrides, in declaration order.
    pub params: Vec<ParamValue>,
    pub world: Aabb,
    pub world_span: Span,
    /// Named regions in declaration order (the mission's, then imported ones); the members
    /// of region arrays and sets are here too, named `stones[0]`, … unless named already.
    pub regions: Vec<NamedRegion>,
    /// Declared region arrays and sets, by the names of their members.
    pub region_sets: Vec<NamedRegionSet>,
    /// Every drone, fleets in declaration order, members in index order.
    pub drones: Vec<Drone>,
    pub fleets: Vec<Fleet>,
    pub plan: PlanSettings,
    pub spec: Formula,
    /// `minimize`: the secondary objective, if any.
    pub objective: Option<stlc_runtime::mission::Objective>,
    /// `via` hints, in declaration order: formulas the planner's initial guess is routed for,
    /// which are not part of φ.
    pub hints: Vec<Formula>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ParamValue {
    pub name: String,
    pub value: Value,
    /// Set by `--set` (or the library API) rather than the default.
    pub overridden: bool,
}

/// A compile-time value (parameters and `let` constants).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Int(i64),
    /// A real number in SI units with its dimension.
    Real(f64, Dim),
    Bool(bool),
}

/// Physical dimension of a real value, for unit checking.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dim {
    Dimensionless,
    Time,
    Length,
    Speed,
    Acceleration,
}

impl Dim {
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

#[derive(Clone, Debug, PartialEq)]
pub struct NamedRegion {
    pub name: String,
    pub shape: Shape,
    pub span: Span,
}

/// `region stones = [...]` or `regions targets = {a, b}`: its members' names, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedRegionSet {
    pub name: String,
    pub members: Vec<String>,
    /// Declared as a set `{..}` (printing only).
    pub set: bool,
    pub span: Span,
}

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
    pub start: Option<[f64; 3]>,
    /// Euclidean speed bound ‖v‖ ≤ speed (m/s), `speed <= ...` on the fleet.
    pub speed: Option<f64>,
    /// Euclidean acceleration bound ‖a‖ ≤ accel (m/s²).
    pub accel: Option<f64>,
    /// A planar drone's fixed altitude (m): z is no decision variable.
    pub altitude: Option<f64>,
}

impl Drone {
    /// The bound on |v_a| the rate bounds use (`semantics.md` §4): min(v̄_a, speed), and 0 on z
    /// for a planar drone (its z is constant).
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

#[derive(Clone, Debug, PartialEq)]
pub struct Fleet {
    pub name: String,
    /// Index of the first member in [`Mission::drones`]; members are contiguous.
    pub first: usize,
    pub count: usize,
    /// Whether it was declared with `[SIZE]` (members print as `name[i]`).
    pub indexed: bool,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanSettings {
    /// T_plan in seconds (N·Tf).
    pub horizon: f64,
    pub horizon_span: Span,
    /// Tf in seconds.
    pub waypoint_period: f64,
    /// dt' in seconds.
    pub sample_period: f64,
    pub motion: Motion,
    pub smoothing: Smoothing,
    /// `terminal_velocity = zero`: the plan ends at rest.
    pub terminal_velocity_zero: bool,
    /// `guarantee = samples`: plan and certify at the samples only, without strictification.
    pub guarantee: Guarantee,
    /// Span of the `plan { }` block (or of the mission name when there is none).
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothing {
    pub kind: SmoothingKind,
    /// Sharpness; `None` lets the compiler choose it from the error target.
    pub k: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Formula {
    pub kind: FormulaKind,
    pub span: Span,
    /// The outermost template call this formula was expanded from (`None` outside templates).
    pub call: Option<Arc<TemplateCall>>,
}

/// A template call, as margins and reports name the formulas it produced.
#[derive(Clone, Debug, PartialEq)]
pub struct TemplateCall {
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

#[derive(Clone, Debug, PartialEq)]
pub enum FormulaKind {
    True,
    False,
    Pred(Predicate),
    Not(Box<Formula>),
    /// n-ary, as written or expanded from a `forall` (never empty: an empty `forall` is `True`).
    And(Vec<Formula>),
    /// n-ary (never empty: an empty `exists` is `False`).
    Or(Vec<Formula>),
    Implies(Box<Formula>, Box<Formula>),
    Always(Interval, Box<Formula>),
    Eventually(Interval, Box<Formula>),
    /// `lhs until[I] rhs`: rhs at some t' ∈ t+I, lhs on [t, t').
    Until(Interval, Box<Formula>, Box<Formula>),
}

/// An atomic predicate μ(x) ≥ 0 with its robustness function.
#[derive(Clone, Debug, PartialEq)]
pub enum Predicate {
    /// Drone position inside a region; robustness is the signed depth (L∞ for boxes).
    In { drone: usize, region: Region },
    /// Σ cᵢ·sᵢ + constant ≥ 0; `<=`/`<` comparisons are flipped into this form.
    Affine(Affine),
    /// Distance between a drone and another drone or a point compared with a bound.
    Dist {
        drone: usize,
        target: DistTarget,
        op: DistOp,
        bound: f64,
    },
}

/// A region as used in a predicate: its name (if it was named) and its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub name: Option<String>,
    pub shape: Shape,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    pub terms: Vec<(Signal, f64)>,
    pub constant: f64,
    /// Dimension of the compared quantity (length or speed).
    pub dim: Dim,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DistTarget {
    Drone(usize),
    Point([f64; 3]),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DistOp {
    /// `dist(..) >= bound`: robustness ‖·‖ − bound.
    AtLeast,
    /// `dist(..) <= bound`: robustness bound − ‖·‖.
    AtMost,
}
