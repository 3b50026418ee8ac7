//! Vacuity and infeasibility: what the world, the fleet's bounds and the starts allow.
//!
//! After elaboration, every predicate is judged in the polarity the specification uses it
//! (a *literal*) against what any trajectory of the plan can do: positions stay in the world
//! box and each axis velocity within ±`vmax`. A literal *never holds* when its robustness is
//! at most 0 for every such position and velocity (`dist(d, p) <= 0`, `d.vx >= 2` with
//! `vmax = 1 m/s`, `d in R` for a region with no room in the world), and *always holds* when
//! it is positive for all of them (`d.z >= -1` in a world from z = 0). Both are judged over the
//! box of positions × velocities, which contains every reachable state, so both are sound.
//!
//! The verdicts combine through the formula (∧ with a never is never, ∨ with an always is
//! always, □/◇ keep their operand's, ¬ swaps them). A specification that can never hold is an
//! error on the literals that make it so (`never-holds`); a literal that never holds where an
//! alternative remains, or that always holds (`always-holds`), is a warning.
//!
//! The literals the specification requires at t = 0 ([`InitialConditions`]: those reached
//! through ∧, `forall` and temporal operators whose interval contains 0) are checked against
//! the starts: a declared `start` outside the world is `start-outside-world`, one that violates
//! such a literal is `start-violates-spec`. `stlc plan` checks its starts (given, declared or
//! random) the same way, and draws random starts inside the boxes these literals allow
//! ([`InitialConditions::start_boxes`]). Drones start at rest, so a velocity literal required
//! at t = 0 is judged with zero velocity.

use super::context::Checker;
use super::formula::{
    Aabb, DistOp, DistTarget, Formula, FormulaKind, Interval, Mission, Predicate, Region, Shape, SignalKind,
};
use super::geometry::{self, Room};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use rustc_hash::FxHashMap as HashMap;
use std::collections::BTreeMap;
use stlc_runtime::mission::{Guarantee, polygon_edges};

/// A predicate in the polarity the specification uses it: the predicate (or, when `negated`,
/// its negation) must be positive.
#[derive(Clone, Debug, PartialEq)]
pub struct Literal {
    pub(crate) pred: Predicate,
    pub(crate) negated: bool,
    pub(crate) span: Span,
}

impl Literal {
    /// The drones the literal reads.
    pub(crate) fn drones(&self) -> Vec<usize> {
        match &self.pred {
            Predicate::In { drone, .. } => vec![*drone],
            Predicate::Dist {
                drone,
                target: DistTarget::Drone(e),
                ..
            } => vec![*drone, *e],
            Predicate::Dist { drone, .. } => vec![*drone],
            Predicate::Affine(a) => {
                let mut v: Vec<usize> = a.terms.iter().map(|(s, _)| s.drone).collect();
                v.sort_unstable();
                v.dedup();
                v
            }
        }
    }

    /// The literal's robustness with every drone at rest at `positions[drone]` (velocity 0):
    /// positive when it holds there.
    pub fn value_at_rest(&self, positions: &[[f64; 3]]) -> f64 {
        let at = |d: usize| positions[d];
        let v = match &self.pred {
            Predicate::In { drone, region } => depth(&region.shape, at(*drone)),
            Predicate::Affine(a) => {
                a.constant
                    + a.terms
                        .iter()
                        .map(|(s, c)| match s.kind {
                            SignalKind::Pos(axis) => c * at(s.drone)[axis as usize],
                            SignalKind::Vel(_) => 0.0,
                        })
                        .sum::<f64>()
            }
            Predicate::Dist {
                drone,
                target,
                op,
                bound,
            } => {
                let q = match target {
                    DistTarget::Point(q) => *q,
                    DistTarget::Drone(e) => at(*e),
                };
                let d = (0..3).map(|a| (at(*drone)[a] - q[a]).powi(2)).sum::<f64>().sqrt();
                match op {
                    DistOp::AtLeast => d - bound,
                    DistOp::AtMost => bound - d,
                }
            }
        };
        if self.negated { -v } else { v }
    }
}

/// What a formula can do over every position in the world and velocity within the bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Truth {
    Never,
    Maybe,
    Always,
}

impl Truth {
    fn not(self) -> Truth {
        match self {
            Truth::Never => Truth::Always,
            Truth::Always => Truth::Never,
            Truth::Maybe => Truth::Maybe,
        }
    }
}

/// Signed depth of `p` in `shape` (positive inside), as the predicate `d in shape` measures it.
fn depth(shape: &Shape, p: [f64; 3]) -> f64 {
    match shape {
        Shape::Box(b) => (0..3)
            .map(|a| (p[a] - b.lo[a]).min(b.hi[a] - p[a]))
            .fold(f64::INFINITY, f64::min),
        Shape::Ball { center, radius } => radius - (0..3).map(|a| (p[a] - center[a]).powi(2)).sum::<f64>().sqrt(),
        Shape::Polytope { normals, offsets } => normals
            .iter()
            .zip(offsets)
            .map(|(n, b)| {
                let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                (b - (n[0] * p[0] + n[1] * p[1] + n[2] * p[2])) / l
            })
            .fold(f64::INFINITY, f64::min),
        Shape::PlanarBox { lo, hi } => (0..2)
            .map(|a| (p[a] - lo[a]).min(hi[a] - p[a]))
            .fold(f64::INFINITY, f64::min),
        Shape::Cylinder { center, radius, z } => {
            let side = radius - (p[0] - center[0]).hypot(p[1] - center[1]);
            side.min(z_depth(*z, p[2]))
        }
        Shape::Prism { points, z } => polygon_edges(points)
            .into_iter()
            .map(|(n, b)| (b - n[0] * p[0] - n[1] * p[1]) / n[0].hypot(n[1]))
            .fold(z_depth(*z, p[2]), f64::min),
    }
}

/// min(z − lo, hi − z) for a vertical range, +∞ without one.
fn z_depth(z: Option<[f64; 2]>, pz: f64) -> f64 {
    z.map_or(f64::INFINITY, |[lo, hi]| (pz - lo).min(hi - pz))
}

/// The literals the specification requires at t = 0, with what they allow of the starts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InitialConditions {
    /// Every literal that must hold at t = 0.
    pub literals: Vec<Literal>,
}

/// A start that violates a literal required at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation<'a> {
    pub(crate) literal: &'a Literal,
    /// The literal's robustness at the starts (≤ 0).
    pub(crate) value: f64,
}

impl InitialConditions {
    /// Collects the literals `m`'s specification requires at t = 0.
    pub fn of(m: &Mission) -> InitialConditions {
        let mut literals = Vec::new();
        required_at_zero(&m.spec, false, m.plan.sample_period, Windows::Exact, &mut literals);
        InitialConditions { literals }
    }

    /// The literals the certificate ρ(φ_s) > 0 needs at t = 0, a superset of [`Self::of`]'s:
    /// strictification moves every existential window off offset 0 (S2) and widens universal
    /// ones by a sample (S3), so `a until[0, T] b` needs `a` at t = 0 in φ_s even though φ is
    /// met by `b` there, and `always(0, T]` reads t = 0. A start that violates one of them
    /// may satisfy φ but can never be certified; random starts are drawn to meet these.
    /// Without strictification (`guarantee = samples`) they are those of [`Self::of`].
    pub fn for_certificate(m: &Mission) -> InitialConditions {
        let windows = match m.plan.guarantee {
            Guarantee::Continuous => Windows::Strict,
            Guarantee::Samples => Windows::Exact,
        };
        let mut literals = Vec::new();
        required_at_zero(&m.spec, false, m.plan.sample_period, windows, &mut literals);
        InitialConditions { literals }
    }

    /// The first literal that the starts (one per drone, at rest) violate.
    pub fn violation(&self, positions: &[[f64; 3]]) -> Option<Violation<'_>> {
        self.literals.iter().find_map(|l| {
            let v = l.value_at_rest(positions);
            (v <= 0.0 || v.is_nan()).then_some(Violation { literal: l, value: v })
        })
    }

    /// Whether drone `next` may start at `p` given the starts `placed` of the drones before it
    /// (drones are placed in order): every literal on these drones holds.
    #[cfg(feature = "cli")]
    pub(crate) fn admits(&self, placed: &[[f64; 3]], p: [f64; 3]) -> bool {
        let next = placed.len();
        let mut all = placed.to_vec();
        all.push(p);
        self.literals.iter().all(|l| {
            let ds = l.drones();
            !ds.contains(&next) || ds.iter().any(|&d| d > next) || l.value_at_rest(&all) > 0.0
        })
    }

    /// Per drone, the box its start must lie in by the single-axis position literals (`d.z >=
    /// 0.5`, `d in box(...)`) required at t = 0, shrunk by the strictification margin
    /// v̄_a·dt'/2 of each face so that the plan can be certified from there; `None` where no
    /// such literal constrains the drone. The box may be empty (no start satisfies them all).
    pub fn start_boxes(&self, m: &Mission) -> Vec<Option<Aabb>> {
        let h = m.plan.sample_period;
        let mut out: Vec<Option<Aabb>> = vec![None; m.drones.len()];
        let mut tighten = |d: usize, axis: usize, lo: f64, hi: f64| {
            let margin = m.drones[d].vmax[axis] * h / 2.0;
            let b = out[d].get_or_insert(Aabb {
                lo: [f64::NEG_INFINITY; 3],
                hi: [f64::INFINITY; 3],
            });
            b.lo[axis] = b.lo[axis].max(lo + margin);
            b.hi[axis] = b.hi[axis].min(hi - margin);
        };
        for l in &self.literals {
            match (&l.pred, l.negated) {
                (Predicate::In { drone, region }, false) => match &region.shape {
                    Shape::Box(b) => {
                        for a in 0..3 {
                            tighten(*drone, a, b.lo[a], b.hi[a]);
                        }
                    }
                    Shape::PlanarBox { lo, hi } => {
                        for a in 0..2 {
                            tighten(*drone, a, lo[a], hi[a]);
                        }
                    }
                    _ => {}
                },
                (Predicate::Affine(f), neg) if f.terms.len() == 1 => {
                    let (s, c) = f.terms[0];
                    let SignalKind::Pos(axis) = s.kind else { continue };
                    // ±(c·p + k) > 0 bounds p from one side.
                    let (c, k) = if neg { (-c, -f.constant) } else { (c, f.constant) };
                    let at = -k / c;
                    if c > 0.0 {
                        tighten(s.drone, axis as usize, at, f64::INFINITY);
                    } else if c < 0.0 {
                        tighten(s.drone, axis as usize, f64::NEG_INFINITY, at);
                    }
                }
                _ => {}
            }
        }
        out
    }
}

/// Which windows [`required_at_zero`] reads: φ's own, or φ_s's strictified ones.
#[derive(Clone, Copy, PartialEq)]
enum Windows {
    Exact,
    Strict,
}

/// Pushes the literals of `f` (negated when `neg`) that must hold at the time `f` is
/// evaluated at, in φ (`Exact`) or in φ_s (`Strict`).
fn required_at_zero(f: &Formula, neg: bool, h: f64, w: Windows, out: &mut Vec<Literal>) {
    // Whether a universal window (□, ¬◇, the outer window of ¬U) reads offset 0; S3 widens
    // it to { j ≥ 0 : a − h ≤ j·h }.
    let universal_at_zero = |iv: &Interval| match w {
        Windows::Exact => crate::ir::contains_zero(iv, h),
        Windows::Strict => crate::ir::strict_window(iv, h, crate::ir::Role::Universal).is_ok_and(|o| o.lo == 0),
    };
    match (&f.kind, neg) {
        (FormulaKind::True | FormulaKind::False, _) => {}
        (FormulaKind::Pred(p), _) => out.push(Literal {
            pred: p.clone(),
            negated: neg,
            span: f.span,
        }),
        (FormulaKind::Not(a), _) => required_at_zero(a, !neg, h, w, out),
        (FormulaKind::And(v), false) | (FormulaKind::Or(v), true) => {
            v.iter().for_each(|a| required_at_zero(a, neg, h, w, out));
        }
        (FormulaKind::And(v), true) | (FormulaKind::Or(v), false) => {
            if let [only] = v.as_slice() {
                required_at_zero(only, neg, h, w, out);
            }
        }
        // ¬(a → b) = a ∧ ¬b.
        (FormulaKind::Implies(a, b), true) => {
            required_at_zero(a, false, h, w, out);
            required_at_zero(b, true, h, w, out);
        }
        (FormulaKind::Implies(..), false) => {}
        // □ (or ¬◇) over an interval with offset 0 reads its operand at t.
        (FormulaKind::Always(iv, a), false) | (FormulaKind::Eventually(iv, a), true) => {
            if universal_at_zero(iv) {
                required_at_zero(a, neg, h, w, out);
            }
        }
        (FormulaKind::Always(..), true) | (FormulaKind::Eventually(..), false) => {}
        // a U_I b with 0 ∉ I needs a on [t, t'), so at t; in φ_s always, since S2 takes offset
        // 0 out of I and S4 reads a on [t, t']. ¬(a U_I b) = ¬a R_I ¬b needs ¬b at t when its
        // (universal) window holds offset 0.
        (FormulaKind::Until(iv, a, _), false) => {
            if w == Windows::Strict || !crate::ir::contains_zero(iv, h) {
                required_at_zero(a, false, h, w, out);
            }
        }
        (FormulaKind::Until(iv, _, b), true) => {
            if universal_at_zero(iv) {
                required_at_zero(b, true, h, w, out);
            }
        }
    }
}

/// A literal's verdict and, for never/always, why.
fn judge(m: &Mission, lit: &Literal) -> (Truth, String) {
    let w = &m.world;
    let maybe = (Truth::Maybe, String::new());
    match &lit.pred {
        Predicate::In { region, .. } => {
            let name = region
                .name
                .as_ref()
                .map_or("the region".to_string(), |n| format!("`{n}`"));
            let shape = &region.shape;
            if !lit.negated {
                if room(shape, w) != Room::Inside {
                    return (Truth::Never, format!("{name} has no interior point inside the world"));
                }
                if geometry::covers_strictly(shape, w) {
                    return (Truth::Always, format!("{name} contains the whole world"));
                }
            } else {
                if geometry::covers(shape, w) {
                    return (Truth::Never, format!("{name} contains the whole world"));
                }
                if geometry::disjoint(shape, w) {
                    return (Truth::Always, format!("{name} lies outside the world"));
                }
            }
            maybe
        }
        Predicate::Affine(a) => {
            // The range of Σ cᵢ·sᵢ + c₀ over positions in the world and velocities within ±vmax.
            let (mut lo, mut hi) = (a.constant, a.constant);
            for (s, c) in &a.terms {
                let (slo, shi) = match s.kind {
                    SignalKind::Pos(axis) => (w.lo[axis as usize], w.hi[axis as usize]),
                    SignalKind::Vel(axis) => {
                        let v = m.drones[s.drone].vmax[axis as usize];
                        (-v, v)
                    }
                };
                lo += (c * slo).min(c * shi);
                hi += (c * slo).max(c * shi);
            }
            let (lo, hi) = if lit.negated { (-hi, -lo) } else { (lo, hi) };
            let unit = a.dim.unit();
            let velocity = a.terms.iter().any(|(s, _)| matches!(s.kind, SignalKind::Vel(_)));
            let within = if velocity {
                "with positions in the world and speeds within `vmax`"
            } else {
                "with positions in the world"
            };
            if hi <= 0.0 {
                (
                    Truth::Never,
                    format!("{within}, its robustness is at most {} {unit}", short(hi)),
                )
            } else if lo > 0.0 {
                (
                    Truth::Always,
                    format!("{within}, its robustness is at least {} {unit}", short(lo)),
                )
            } else {
                maybe
            }
        }
        Predicate::Dist { target, op, bound, .. } => {
            // The range of the distance over the world.
            let (dmin, dmax, of) = match target {
                DistTarget::Point(q) => (
                    geometry::distance_to_box(*q, w),
                    geometry::farthest_in_box(*q, w),
                    "a drone in the world and the point",
                ),
                DistTarget::Drone(_) => (0.0, geometry::diagonal(w), "two drones in the world"),
            };
            // Robustness is d − δ (at least) or δ − d (at most), negated under ¬.
            let at_least = (*op == DistOp::AtLeast) != lit.negated;
            let between = format!(
                "the distance between {of} is between {} m and {} m",
                short(dmin),
                short(dmax)
            );
            if at_least {
                if dmax <= *bound {
                    return (Truth::Never, format!("{between}, never more than {} m", short(*bound)));
                }
                if dmin > *bound {
                    return (
                        Truth::Always,
                        format!("{between}, always more than {} m", short(*bound)),
                    );
                }
            } else {
                if dmin >= *bound {
                    return (Truth::Never, format!("{between}, never less than {} m", short(*bound)));
                }
                if dmax < *bound {
                    return (
                        Truth::Always,
                        format!("{between}, always less than {} m", short(*bound)),
                    );
                }
            }
            maybe
        }
    }
}

fn room(shape: &Shape, w: &Aabb) -> Room {
    geometry::room(shape, w)
}

/// A number for messages, with at most four decimals.
fn short(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The verdicts of one walk over the specification, in visiting order.
struct Verdicts<'m> {
    mission: &'m Mission,
    truths: Vec<Truth>,
    /// Every literal with a verdict other than maybe, with its reason.
    judged: Vec<(Literal, Truth, String)>,
    /// Verdicts on region literals by polarity, name and shape: a polytope's test enumerates
    /// vertices, and a quantifier repeats the same region for every drone.
    regions: HashMap<RegionKey, (Truth, String)>,
    /// Conjunctions that never hold because they put one drone in two regions with no point
    /// in common: the walk slot of the `&&`, its span, the drone and why.
    conflicts: Vec<(usize, Span, usize, String)>,
}

/// A region literal's polarity, the region's name and its shape's bits.
type RegionKey = (bool, Option<String>, Vec<u64>);

/// The bits of a shape, to recognise it again.
fn shape_key(shape: &Shape) -> Vec<u64> {
    let mut k = Vec::new();
    match shape {
        Shape::Box(b) => k.extend(b.lo.iter().chain(&b.hi).map(|x| x.to_bits())),
        Shape::Ball { center, radius } => {
            k.push(1);
            k.extend(center.iter().chain([radius]).map(|x| x.to_bits()));
        }
        Shape::Polytope { normals, offsets } => {
            k.push(2);
            for (n, b) in normals.iter().zip(offsets) {
                k.extend(n.iter().chain([b]).map(|x| x.to_bits()));
            }
        }
        Shape::PlanarBox { lo, hi } => {
            k.push(3);
            k.extend(lo.iter().chain(hi).map(|x| x.to_bits()));
        }
        Shape::Cylinder { center, radius, z } => {
            k.push(4);
            k.extend(
                center
                    .iter()
                    .chain([radius])
                    .chain(z.iter().flatten())
                    .map(|x| x.to_bits()),
            );
        }
        Shape::Prism { points, z } => {
            k.push(5);
            k.extend(points.iter().flatten().chain(z.iter().flatten()).map(|x| x.to_bits()));
        }
    }
    k
}

impl Verdicts<'_> {
    fn walk(&mut self, f: &Formula, neg: bool) -> Truth {
        let slot = self.truths.len();
        self.truths.push(Truth::Maybe);
        let t = match &f.kind {
            FormulaKind::True => Truth::Always,
            FormulaKind::False => Truth::Never,
            FormulaKind::Pred(p) => {
                let lit = Literal {
                    pred: p.clone(),
                    negated: neg,
                    span: f.span,
                };
                let (t, why) = match &lit.pred {
                    Predicate::In { region, .. } => {
                        let key = (neg, region.name.clone(), shape_key(&region.shape));
                        match self.regions.get(&key) {
                            Some(v) => v.clone(),
                            None => {
                                let v = judge(self.mission, &lit);
                                self.regions.insert(key, v.clone());
                                v
                            }
                        }
                    }
                    _ => judge(self.mission, &lit),
                };
                if t != Truth::Maybe {
                    self.judged.push((lit, t, why));
                }
                // The verdict of the predicate as written.
                if neg { t.not() } else { t }
            }
            FormulaKind::Not(a) => self.walk(a, !neg).not(),
            FormulaKind::And(v) => {
                let t = all(v.iter().map(|a| self.walk(a, neg)).collect());
                match (t, neg) {
                    (Truth::Maybe, false) => match self.disjoint_memberships(v) {
                        Some((drone, why)) => {
                            self.conflicts.push((slot, f.span, drone, why));
                            Truth::Never
                        }
                        None => t,
                    },
                    _ => t,
                }
            }
            FormulaKind::Or(v) => any(v.iter().map(|a| self.walk(a, neg)).collect()),
            FormulaKind::Implies(a, b) => {
                let ta = self.walk(a, !neg).not();
                any(vec![ta, self.walk(b, neg)])
            }
            FormulaKind::Always(_, a) | FormulaKind::Eventually(_, a) => self.walk(a, neg),
            FormulaKind::Until(iv, a, b) => {
                let ta = self.walk(a, neg);
                let tb = self.walk(b, neg);
                let h = self.mission.plan.sample_period;
                if tb == Truth::Never || (ta == Truth::Never && !crate::ir::contains_zero(iv, h)) {
                    Truth::Never
                } else if tb == Truth::Always && (ta == Truth::Always || crate::ir::contains_zero(iv, h)) {
                    Truth::Always
                } else {
                    Truth::Maybe
                }
            }
        };
        // Verdicts are of the formula as written; `neg` only gives literals their polarity.
        self.truths[slot] = t;
        t
    }

    /// Two operands of one `&&` that put the same drone in regions whose bounding boxes (within
    /// the world) do not overlap, e.g. `d in left && d in right` 8 m apart: at no instant
    /// can both hold (their depths are never both positive), whatever the time window around
    /// them. Polytopes, whose extent is not computed, are skipped.
    fn disjoint_memberships(&self, v: &[Formula]) -> Option<(usize, String)> {
        let world = &self.mission.world;
        let members: Vec<(usize, &Region, Aabb)> = v
            .iter()
            .filter_map(|a| match &a.kind {
                FormulaKind::Pred(Predicate::In { drone, region }) => {
                    Some((*drone, region, region.shape.bounds_within(world)?))
                }
                _ => None,
            })
            .collect();
        for (i, (d, ra, a)) in members.iter().enumerate() {
            for (e, rb, b) in &members[i + 1..] {
                if d != e {
                    continue;
                }
                // An empty box is the literal's own never-holds.
                if (0..3).any(|k| a.hi[k] < a.lo[k] || b.hi[k] < b.lo[k]) {
                    continue;
                }
                if let Some(k) = (0..3).find(|&k| a.hi[k] <= b.lo[k] || b.hi[k] <= a.lo[k]) {
                    let gap = (b.lo[k] - a.hi[k]).max(a.lo[k] - b.hi[k]);
                    let name = |r: &Region| r.name.as_ref().map_or("an inline region".into(), |n| format!("`{n}`"));
                    return Some((
                        *d,
                        format!(
                            "a drone cannot be in {} and in {} at once: they are {} m apart along {}",
                            name(ra),
                            name(rb),
                            short(gap),
                            ["x", "y", "z"][k]
                        ),
                    ));
                }
            }
        }
        None
    }

    /// The spans of the predicates that make a never-holding formula never hold, walking the
    /// formula in the same order as [`walk`](Self::walk) (`at` is the visiting index): below a
    /// blamed node, the children whose verdict alone explains the node's (never under ∧, always
    /// under ¬ of a never, …) are blamed in turn.
    fn blame(&self, f: &Formula, at: &mut usize, blamed: bool, out: &mut Vec<Span>) {
        let t = self.truths[*at];
        if blamed && self.conflicts.iter().any(|c| c.0 == *at) {
            out.push(f.span);
        }
        *at += 1;
        let h = self.mission.plan.sample_period;
        // Each child with the verdict that would explain this node's.
        let children: Vec<(&Formula, Truth)> = match &f.kind {
            FormulaKind::True | FormulaKind::False => vec![],
            FormulaKind::Pred(_) => {
                if blamed {
                    out.push(f.span);
                }
                vec![]
            }
            FormulaKind::Not(a) => vec![(a, t.not())],
            FormulaKind::And(v) | FormulaKind::Or(v) => v.iter().map(|a| (a, t)).collect(),
            FormulaKind::Implies(a, b) => vec![(a, t.not()), (b, t)],
            // `a until b` fails through b, or through a when a is needed at t itself.
            FormulaKind::Until(iv, a, b) => {
                let a_explains = if crate::ir::contains_zero(iv, h) {
                    Truth::Maybe
                } else {
                    t
                };
                vec![(a, a_explains), (b, t)]
            }
            FormulaKind::Always(_, a) | FormulaKind::Eventually(_, a) => vec![(a, t)],
        };
        for (c, explains) in children {
            let ct = self.truths[*at];
            self.blame(c, at, blamed && explains != Truth::Maybe && ct == explains, out);
        }
    }
}

fn all(ts: Vec<Truth>) -> Truth {
    if ts.contains(&Truth::Never) {
        Truth::Never
    } else if ts.iter().all(|t| *t == Truth::Always) {
        Truth::Always
    } else {
        Truth::Maybe
    }
}

fn any(ts: Vec<Truth>) -> Truth {
    all(ts.into_iter().map(Truth::not).collect()).not()
}

impl Checker<'_> {
    /// The checks of this module on an elaborated mission without errors; `start_spans` are
    /// the `start` properties of the fleets, by drone.
    pub(super) fn check_feasibility(&mut self, m: &Mission, start_spans: &BTreeMap<usize, Span>) {
        let mut v = Verdicts {
            mission: m,
            truths: Vec::new(),
            judged: Vec::new(),
            regions: HashMap::default(),
            conflicts: Vec::new(),
        };
        let root = v.walk(&m.spec, false);
        let mut blamed = Vec::new();
        if root == Truth::Never {
            v.blame(&m.spec, &mut 0, true, &mut blamed);
        }
        // One diagnostic per literal as written (a template's body counts once), listing the
        // drones it was instantiated for.
        let mut groups: BTreeMap<(Span, bool), (Truth, String, Vec<String>)> = BTreeMap::new();
        for (lit, t, why) in &v.judged {
            let names: Vec<String> = lit.drones().iter().map(|&d| m.drones[d].name.clone()).collect();
            let e = groups
                .entry((lit.span, lit.negated))
                .or_insert_with(|| (*t, why.clone(), Vec::new()));
            let names = names.join(" and ");
            if !e.2.contains(&names) {
                e.2.push(names);
            }
        }
        for ((span, negated), (t, why, instances)) in groups {
            let written = self.sources.snippet(span).to_string();
            let what = if negated {
                format!("the negation of `{written}`")
            } else {
                format!("`{written}`")
            };
            let instances = if instances.len() > 3 {
                format!("{}, … ({} instances)", instances[..3].join(", "), instances.len())
            } else {
                instances.join(", ")
            };
            let d = match t {
                Truth::Never if blamed.contains(&span) => {
                    Diagnostic::error(Code::NeverHolds, format!("{what} can never hold"))
                        .primary(span, why)
                        .note(format!("for {instances}"))
                        .note("the specification needs it, so no plan can satisfy the mission")
                        .help("check the bound against the world box and the fleet's `vmax`")
                }
                Truth::Never => Diagnostic::warning(Code::NeverHolds, format!("{what} can never hold"))
                    .primary(span, why)
                    .note(format!("for {instances}"))
                    .note("only the other alternatives of the `||` (or `exists`) around it can be satisfied"),
                _ => Diagnostic::warning(Code::AlwaysHolds, format!("{what} always holds"))
                    .primary(span, why)
                    .note(format!("for {instances}"))
                    .help("it constrains nothing: check the bound against the world box and the fleet's `vmax`"),
            };
            self.diags.push(d);
        }

        // A conjunction is reported once per place, for every drone a quantifier repeats it for.
        let mut places: BTreeMap<Span, (&String, Vec<String>)> = BTreeMap::new();
        for (_, span, drone, why) in &v.conflicts {
            let e = places.entry(*span).or_insert((why, Vec::new()));
            let name = &m.drones[*drone].name;
            if !e.1.contains(name) {
                e.1.push(name.clone());
            }
        }
        for (span, (why, drones)) in places {
            let d = if blamed.contains(&span) {
                Diagnostic::error(Code::NeverHolds, "this conjunction can never hold")
                    .primary(span, why.clone())
                    .note(format!("for {}", drones.join(", ")))
                    .note("the specification needs it, so no plan can satisfy the mission")
            } else {
                Diagnostic::warning(Code::NeverHolds, "this conjunction can never hold")
                    .primary(span, why.clone())
                    .note(format!("for {}", drones.join(", ")))
                    .note("only the other alternatives of the `||` (or `exists`) around it can be satisfied")
            };
            self.diags.push(d);
        }

        // Declared starts: inside the world, and satisfying what the specification needs at 0.
        for (&drone, &span) in start_spans {
            let Some(p) = m.drones[drone].start else { continue };
            if !m.world.contains(p) {
                self.diags.push(
                    Diagnostic::error(
                        Code::StartOutsideWorld,
                        format!("{} starts outside the world", m.drones[drone].name),
                    )
                    .primary(span, format!("({}, {}, {}) is not in the world box", p[0], p[1], p[2]))
                    .secondary(m.world_span, "the world"),
                );
            }
        }
        let init = InitialConditions::of(m);
        let declared: Vec<[f64; 3]> = m.drones.iter().map(|d| d.start.unwrap_or([f64::NAN; 3])).collect();
        let mut reported = Vec::new();
        for l in &init.literals {
            let ds = l.drones();
            if reported.contains(&l.span) {
                continue;
            }
            let velocity_only = matches!(&l.pred, Predicate::Affine(a) if a.terms.iter().all(|(s, _)| matches!(s.kind, SignalKind::Vel(_))));
            if velocity_only {
                if l.value_at_rest(&declared) <= 0.0 {
                    reported.push(l.span);
                    self.diags.push(
                        Diagnostic::warning(
                            Code::StartViolatesSpec,
                            "the specification requires this at t = 0, where every drone is at rest",
                        )
                        .primary(l.span, "not satisfied with zero velocity")
                        .help("planned drones start at rest: start the window later, e.g. `always[1, T]`"),
                    );
                }
                continue;
            }
            if !ds
                .iter()
                .all(|d| start_spans.contains_key(d) && m.drones[*d].start.is_some())
            {
                continue;
            }
            let v = l.value_at_rest(&declared);
            if v <= 0.0 {
                reported.push(l.span);
                let mut d = Diagnostic::error(
                    Code::StartViolatesSpec,
                    format!(
                        "the declared start{} violate{} the specification at t = 0",
                        if ds.len() > 1 { "s" } else { "" },
                        if ds.len() > 1 { "" } else { "s" }
                    ),
                )
                .primary(
                    l.span,
                    format!("required at t = 0, robustness {} at the start", short(v)),
                );
                for &dr in &ds {
                    let p = declared[dr];
                    d = d.secondary(
                        start_spans[&dr],
                        format!("{} starts at ({}, {}, {})", m.drones[dr].name, p[0], p[1], p[2]),
                    );
                }
                self.diags
                    .push(d.help("move the start, or start the window later than 0"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::formula::{Affine, Dim, Region, Signal};

    fn lit(pred: Predicate, negated: bool) -> Literal {
        Literal {
            pred,
            negated,
            span: Span::default(),
        }
    }

    #[test]
    fn values_at_rest_follow_the_predicates() {
        let z_at_most = |b: f64| {
            Predicate::Affine(Affine {
                terms: vec![(
                    Signal {
                        drone: 0,
                        kind: SignalKind::Pos(2),
                    },
                    -1.0,
                )],
                constant: b,
                dim: Dim::Length,
            })
        };
        let p = [[0.0, 0.0, 2.0], [0.0, 3.0, 2.0]];
        assert_eq!(lit(z_at_most(2.5), false).value_at_rest(&p), 0.5);
        assert_eq!(lit(z_at_most(2.5), true).value_at_rest(&p), -0.5);
        let sep = Predicate::Dist {
            drone: 0,
            target: DistTarget::Drone(1),
            op: DistOp::AtLeast,
            bound: 1.0,
        };
        assert_eq!(lit(sep, false).value_at_rest(&p), 2.0);
        let inside = Predicate::In {
            drone: 0,
            region: Region {
                name: None,
                shape: Shape::Box(Aabb {
                    lo: [-1.0, -1.0, 1.0],
                    hi: [1.0, 1.0, 2.5],
                }),
            },
        };
        assert_eq!(lit(inside, false).value_at_rest(&p), 0.5);
    }
}
