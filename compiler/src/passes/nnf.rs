//! Lowering the elaborated [`Formula`] to the IR: negation normal form, predicates, folding.
//!
//! - **NNF** (`docs/semantics.md` §5): negations are pushed into predicates, ¬◇ = □¬, ¬(φ U ψ) =
//!   (¬φ) R (¬ψ), φ → ψ = ¬φ ∨ ψ, and ¬(d in region) becomes the region's "outside" predicate.
//!   Exact robustness is unchanged; smooth robustness in sound mode needs it.
//! - **Predicates** become their robustness functions: a box is an ∧ of six face margins
//!   (signed L∞ depth), outside a box an ∨ of six negated faces, a box unbounded in z the same
//!   with its four x and y faces, a polytope an ∧ of normalised rows, a prism an ∧ of its
//!   normalised edge rows (in x and y) and its two z faces if it has a z range, a cylinder its
//!   side r − ‖p_xy − c‖₂ (∧ the z faces), balls/points/separations a Euclidean norm (not
//!   squared). Outside, every ∧ becomes an ∨ of the negated parts.
//! - **Folding**: ⊤ and ⊥ disappear. Folds with a constant operand of Until/Release use identities
//!   that hold in both the sampled and the continuous semantics (so they are also valid inside
//!   the strictified formula): ⊤ U_I ψ = ◇_I ψ; φ U_I ⊤ = `□_{[0,a)} φ` (`[0,a]` if I is open at a);
//!   ⊥ U_I ψ = ψ if 0 ∈ I else ⊥; and their duals for Release.
//! - **Windows** are the exact W(I) of each interval, and keep the interval itself, from which
//!   [`super::strictify`] recomputes them.
//!
//! The result is the NNF formula as written: flattening and the removal of windows that hold
//! only offset 0 are `super::flatten`'s, done separately on φ and on φ_s because the best shape
//! depends on the windows.

use crate::check::formula::{
    Affine, DistOp, DistTarget, Formula, FormulaKind, Interval, Mission, Predicate as SrcPred, Region, Shape, Signal,
    SignalKind,
};
use crate::diag::{Code, Diagnostic};
use crate::ir::{
    Inner, Ir, IrBuilder, NodeId, NodeKind, NormTarget, PredFn, PredKind, Predicate, Window, WindowError,
    contains_zero, exact_window, fmt_interval, fmt_secs, render_affine,
};
use crate::source::Span;
use stlc_runtime::mission::polygon_edges;

/// A lowered subformula: folded to a constant, or a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Low {
    Top,
    Bot,
    Node(NodeId),
}

/// The outcome of lowering a whole formula.
#[derive(Clone, Debug, PartialEq)]
pub enum Lowered {
    /// The formula in negation normal form.
    Ir(Ir),
    /// The formula folded to ⊤ (every trajectory satisfies it).
    Vacuous,
    /// The formula folded to ⊥ (no trajectory satisfies it).
    Unsatisfiable,
}

pub(crate) struct Lowerer<'m> {
    mission: &'m Mission,
    h: f64,
    b: IrBuilder,
    pub(crate) diags: Vec<Diagnostic>,
    failed: bool,
}

/// Lowers `formula` of `mission` to the NNF IR. Errors are diagnostics; a formula that folds to
/// a constant is reported as [`Lowered::Vacuous`] / [`Lowered::Unsatisfiable`] for the caller
/// to diagnose.
pub fn lower(mission: &Mission, formula: &Formula) -> Result<Lowered, Vec<Diagnostic>> {
    let mut l = Lowerer {
        mission,
        h: mission.plan.sample_period,
        b: IrBuilder::new(),
        diags: Vec::new(),
        failed: false,
    };
    let root = l.lower(formula, false);
    if l.failed {
        return Err(l.diags);
    }
    let names = mission.drones.iter().map(|d| d.name.clone()).collect();
    Ok(match root {
        Low::Top => Lowered::Vacuous,
        Low::Bot => Lowered::Unsatisfiable,
        Low::Node(id) => {
            let ir = l.b.finish(id, l.h, names);
            ir.debug_validate("NNF lowering");
            Lowered::Ir(ir)
        }
    })
}

/// Checks every interval of `formula` against the sample grid: intervals without a sample are
/// errors, endpoints off the grid get a warning saying how they were rounded.
pub(crate) fn check_intervals(formula: &Formula, h: f64, out: &mut Vec<Diagnostic>) {
    let mut seen = Vec::new();
    visit_intervals(formula, &mut |iv| {
        if seen.contains(&(iv.span, iv.lo.to_bits(), iv.hi.to_bits())) {
            return;
        }
        seen.push((iv.span, iv.lo.to_bits(), iv.hi.to_bits()));
        match exact_window(iv, h) {
            Err(WindowError::NoSamples) => out.push(
                Diagnostic::error(
                    Code::IntervalWithoutSamples,
                    format!(
                        "interval {} contains no sample time (dt' = {} s)",
                        fmt_interval(iv),
                        fmt_secs(h)
                    ),
                )
                .primary(iv.span, "no multiple of the sample period lies in here")
                .help(format!(
                    "widen it to contain a multiple of {} s, or reduce sample_period",
                    fmt_secs(h)
                )),
            ),
            Err(WindowError::TooLong | WindowError::EmptyAfterStrictification) => out.push(
                Diagnostic::error(
                    Code::IntervalTooLong,
                    format!("interval {} is too long to sample", fmt_interval(iv)),
                )
                .primary(iv.span, format!("more than 10^9 samples at dt' = {} s", fmt_secs(h))),
            ),
            Ok(o) => {
                let mut parts = Vec::new();
                if !o.lo_aligned {
                    parts.push(format!(
                        "the lower end {} s rounds up to the sample at {} s (offset {})",
                        fmt_secs(iv.lo),
                        fmt_secs(o.lo as f64 * h),
                        o.lo
                    ));
                }
                if !o.hi_aligned {
                    parts.push(format!(
                        "the upper end {} s rounds down to the sample at {} s (offset {})",
                        fmt_secs(iv.hi),
                        fmt_secs(o.hi as f64 * h),
                        o.hi
                    ));
                }
                if !parts.is_empty() {
                    out.push(
                        Diagnostic::warning(
                            Code::MisalignedInterval,
                            format!(
                                "interval {} is not aligned with the sample period ({} s)",
                                fmt_interval(iv),
                                fmt_secs(h)
                            ),
                        )
                        .primary(iv.span, parts.join("; "))
                        .note("windows contain exactly the sample times inside the interval: W(I) = {j : j·dt' ∈ I}")
                        .help(format!(
                            "use multiples of {} s to make the window explicit",
                            fmt_secs(h)
                        )),
                    );
                }
            }
        }
    });
}

fn visit_intervals(f: &Formula, g: &mut impl FnMut(&Interval)) {
    match &f.kind {
        FormulaKind::True | FormulaKind::False | FormulaKind::Pred(_) => {}
        FormulaKind::Not(a) => visit_intervals(a, g),
        FormulaKind::And(fs) | FormulaKind::Or(fs) => fs.iter().for_each(|a| visit_intervals(a, g)),
        FormulaKind::Implies(a, b) => {
            visit_intervals(a, g);
            visit_intervals(b, g);
        }
        FormulaKind::Always(iv, a) | FormulaKind::Eventually(iv, a) => {
            g(iv);
            visit_intervals(a, g);
        }
        FormulaKind::Until(iv, a, b) => {
            g(iv);
            visit_intervals(a, g);
            visit_intervals(b, g);
        }
    }
}

impl Lowerer<'_> {
    fn add(&mut self, kind: NodeKind, span: Span) -> NodeId {
        self.b.add(kind, span)
    }

    fn push_unique(&mut self, d: Diagnostic) {
        let dup = self
            .diags
            .iter()
            .any(|e| e.code == d.code && e.primary_span() == d.primary_span());
        if !dup {
            self.diags.push(d);
        }
    }

    fn lower(&mut self, f: &Formula, neg: bool) -> Low {
        let span = f.span;
        match &f.kind {
            FormulaKind::True => constant(!neg),
            FormulaKind::False => constant(neg),
            FormulaKind::Pred(p) => self.pred(p, neg, span),
            FormulaKind::Not(a) => self.lower(a, !neg),
            FormulaKind::And(fs) | FormulaKind::Or(fs) => {
                let parts: Vec<Low> = fs.iter().map(|a| self.lower(a, neg)).collect();
                let is_and = matches!(f.kind, FormulaKind::And(_)) != neg;
                self.junction(is_and, parts, span, None)
            }
            FormulaKind::Implies(a, b) => {
                let parts = vec![self.lower(a, !neg), self.lower(b, neg)];
                self.junction(neg, parts, span, None)
            }
            FormulaKind::Always(iv, a) | FormulaKind::Eventually(iv, a) => {
                let c = self.lower(a, neg);
                let universal = matches!(f.kind, FormulaKind::Always(..)) != neg;
                if universal {
                    self.always(iv, c, span)
                } else {
                    self.eventually(iv, c, span)
                }
            }
            FormulaKind::Until(iv, a, b) => {
                let (la, lb) = (self.lower(a, neg), self.lower(b, neg));
                if neg {
                    self.release(iv, la, lb, span)
                } else {
                    self.until(iv, la, lb, span)
                }
            }
        }
    }

    /// ∧ (`is_and`) or ∨ of `parts`, folded.
    fn junction(&mut self, is_and: bool, parts: Vec<Low>, span: Span, label: Option<String>) -> Low {
        let (absorbing, neutral) = if is_and {
            (Low::Bot, Low::Top)
        } else {
            (Low::Top, Low::Bot)
        };
        let mut kids = Vec::with_capacity(parts.len());
        for p in parts {
            match p {
                Low::Node(n) => kids.push(n),
                p if p == absorbing => return absorbing,
                _ => {}
            }
        }
        kids.sort_unstable();
        kids.dedup();
        match kids.len() {
            0 => return neutral,
            1 => return Low::Node(kids[0]),
            _ => {}
        }
        let id = self.add(
            if is_and {
                NodeKind::And(kids)
            } else {
                NodeKind::Or(kids)
            },
            span,
        );
        if let Some(l) = label {
            self.b.set_label(id, l);
        }
        Low::Node(id)
    }

    fn window(&mut self, iv: &Interval) -> Option<Window> {
        match exact_window(iv, self.h) {
            Ok(o) => Some(Window {
                lo: o.lo,
                hi: o.hi,
                clip: None,
                interval: *iv,
            }),
            Err(e) => {
                // Reported by `check_intervals`; keep a diagnostic in case the caller skipped it.
                let (code, what) = match e {
                    WindowError::TooLong => (Code::IntervalTooLong, "is too long to sample"),
                    _ => (Code::IntervalWithoutSamples, "contains no sample time"),
                };
                self.push_unique(
                    Diagnostic::error(code, format!("interval {} {what}", fmt_interval(iv)))
                        .primary(iv.span, format!("dt' = {} s", fmt_secs(self.h))),
                );
                self.failed = true;
                None
            }
        }
    }

    fn temporal(&mut self, universal: bool, iv: &Interval, c: Low, span: Span) -> Low {
        let Low::Node(c) = c else { return c };
        let Some(w) = self.window(iv) else {
            return Low::Node(c);
        };
        Low::Node(self.add(
            if universal {
                NodeKind::Always(w, c)
            } else {
                NodeKind::Eventually(w, c)
            },
            span,
        ))
    }
    fn always(&mut self, iv: &Interval, c: Low, span: Span) -> Low {
        self.temporal(true, iv, c, span)
    }
    fn eventually(&mut self, iv: &Interval, c: Low, span: Span) -> Low {
        self.temporal(false, iv, c, span)
    }

    fn until(&mut self, iv: &Interval, a: Low, b: Low, span: Span) -> Low {
        let zero = contains_zero(iv, self.h);
        match (a, b) {
            (_, Low::Bot) => Low::Bot,
            (Low::Bot, b) => {
                if zero {
                    b
                } else {
                    Low::Bot
                }
            }
            (Low::Top, b) => self.eventually(iv, b, span),
            (a, Low::Top) => {
                if zero {
                    Low::Top
                } else {
                    self.always(&prefix(iv), a, span)
                }
            }
            (Low::Node(a), Low::Node(b)) => {
                let Some(window) = self.window(iv) else {
                    return Low::Node(b);
                };
                Low::Node(self.add(
                    NodeKind::Until {
                        window,
                        inner: Inner::Open,
                        pair: [a, b],
                    },
                    span,
                ))
            }
        }
    }

    fn release(&mut self, iv: &Interval, a: Low, b: Low, span: Span) -> Low {
        let zero = contains_zero(iv, self.h);
        match (a, b) {
            (_, Low::Top) => Low::Top,
            (Low::Top, b) => {
                if zero {
                    b
                } else {
                    Low::Top
                }
            }
            (Low::Bot, b) => self.always(iv, b, span),
            (a, Low::Bot) => {
                if zero {
                    Low::Bot
                } else {
                    self.eventually(&prefix(iv), a, span)
                }
            }
            (Low::Node(a), Low::Node(b)) => {
                let Some(window) = self.window(iv) else {
                    return Low::Node(b);
                };
                Low::Node(self.add(
                    NodeKind::Release {
                        window,
                        inner: Inner::Open,
                        pair: [a, b],
                    },
                    span,
                ))
            }
        }
    }

    fn drone_ok(&mut self, d: usize, span: Span) -> bool {
        if d < self.mission.drones.len() {
            return true;
        }
        self.push_unique(
            Diagnostic::error(
                Code::UnknownDroneIndex,
                format!("predicate refers to drone #{d}, which does not exist"),
            )
            .primary(span, "here")
            .note("this is a bug in the checker's elaboration"),
        );
        self.failed = true;
        false
    }

    fn name(&self, d: usize) -> &str {
        &self.mission.drones[d].name
    }

    /// A predicate node; `describe` runs only when the node is new (a predicate met again, as
    /// in every pair's separation, keeps its first description, as [`IrBuilder::add`] does).
    fn leaf(
        &mut self,
        func: PredFn,
        kind: PredKind,
        rate: f64,
        span: Span,
        describe: impl FnOnce(&PredFn) -> String,
    ) -> NodeId {
        self.b.add_described(
            NodeKind::Pred(Predicate {
                func,
                kind,
                rate,
                margin: 0.0,
                description: String::new(),
            }),
            span,
            describe,
        )
    }

    fn pred(&mut self, p: &SrcPred, neg: bool, span: Span) -> Low {
        match p {
            SrcPred::In { drone, region } => {
                if !self.drone_ok(*drone, span) {
                    return Low::Top;
                }
                self.region(*drone, region, neg, span)
            }
            SrcPred::Affine(a) => self.affine(a, neg, span),
            SrcPred::Dist {
                drone,
                target,
                op,
                bound,
            } => {
                if !self.drone_ok(*drone, span) {
                    return Low::Top;
                }
                if let DistTarget::Drone(e) = target
                    && !self.drone_ok(*e, span)
                {
                    return Low::Top;
                }
                // ‖·‖ − bound for `>=`; bound − ‖·‖ for `<=`; negation flips both.
                let at_least = (*op == DistOp::AtLeast) != neg;
                let sign = if at_least { 1.0 } else { -1.0 };
                let offset = -sign * bound;
                let vd = self.mission.drones[*drone].rate_vmax();
                let (first, target_ir, kind, rate, other) = match target {
                    DistTarget::Drone(e) => {
                        // Unordered pair: dist(d, e) and dist(e, d) are one node.
                        let (a, b) = if drone <= e { (*drone, *e) } else { (*e, *drone) };
                        let ve = self.mission.drones[*e].rate_vmax();
                        let rate = norm3([vd[0] + ve[0], vd[1] + ve[1], vd[2] + ve[2]]);
                        (
                            a,
                            NormTarget::Drone(b),
                            PredKind::Separation,
                            rate,
                            self.name(b).to_string(),
                        )
                    }
                    DistTarget::Point(q) => (
                        *drone,
                        NormTarget::Point(*q),
                        PredKind::PointDistance,
                        norm3(vd),
                        fmt_point(q),
                    ),
                };
                let cmp = match (*op, neg) {
                    (DistOp::AtLeast, false) => ">=",
                    (DistOp::AtLeast, true) => "<",
                    (DistOp::AtMost, false) => "<=",
                    (DistOp::AtMost, true) => ">",
                };
                let mission = self.mission;
                let bound = *bound;
                let desc =
                    move |_: &PredFn| format!("dist({}, {other}) {cmp} {}", mission.drones[first].name, fmt_num(bound));
                Low::Node(self.leaf(
                    PredFn::Norm {
                        drone: first,
                        target: target_ir,
                        sign,
                        offset,
                        planar: false,
                    },
                    kind,
                    rate,
                    span,
                    desc,
                ))
            }
        }
    }

    fn region(&mut self, drone: usize, region: &Region, neg: bool, span: Span) -> Low {
        let rname = region_name(region);
        let dname = self.name(drone).to_string();
        let group = format!("{dname} {} {rname}", if neg { "outside" } else { "in" });
        let vmax = self.mission.drones[drone].rate_vmax();
        let sig = |a: usize| Signal {
            drone,
            kind: SignalKind::Pos(a as u8),
        };
        match &region.shape {
            Shape::Box(b) => {
                let axes: Vec<(usize, f64, f64)> = (0..3).map(|a| (a, b.lo[a], b.hi[a])).collect();
                let kinds = (PredKind::BoxFace, PredKind::OutsideBoxFace);
                let faces = self.faces(drone, &axes, neg, &group, kinds, span);
                self.junction(!neg, faces, span, Some(group))
            }
            // Only the x and y faces: a planar box has no z face to enter its robustness.
            Shape::PlanarBox { lo, hi } => {
                let axes = [(0, lo[0], hi[0]), (1, lo[1], hi[1])];
                let kinds = (PredKind::BoxFace, PredKind::OutsideBoxFace);
                let faces = self.faces(drone, &axes, neg, &group, kinds, span);
                self.junction(!neg, faces, span, Some(group))
            }
            Shape::Cylinder { center, radius, z } => {
                let (sign, kind) = if neg {
                    (1.0, PredKind::OutsideCylinder)
                } else {
                    (-1.0, PredKind::Cylinder)
                };
                // The side: ±(‖p_xy − c‖₂ − r), changing at most at ‖(v̄_x, v̄_y)‖₂.
                let func = PredFn::Norm {
                    drone,
                    target: NormTarget::Point([center[0], center[1], 0.0]),
                    sign,
                    offset: -sign * radius,
                    planar: true,
                };
                let rate = vmax[0].hypot(vmax[1]);
                let side = self.leaf(func, kind, rate, span, |_| format!("{group} (side)"));
                let mut parts = vec![Low::Node(side)];
                if let Some([lo, hi]) = z {
                    let kinds = (PredKind::CapFace, PredKind::OutsideCapFace);
                    parts.extend(self.faces(drone, &[(2, *lo, *hi)], neg, &group, kinds, span));
                }
                self.junction(!neg, parts, span, Some(group))
            }
            Shape::Prism { points, z } => {
                let mut parts = Vec::with_capacity(points.len() + 2);
                for (j, (n, off)) in polygon_edges(points).into_iter().enumerate() {
                    let len = n[0].hypot(n[1]);
                    if !(len > 0.0 && len.is_finite() && off.is_finite()) {
                        self.push_unique(
                            Diagnostic::error(
                                Code::DegeneratePolytope,
                                format!("edge {j} of region {rname} has zero or non-finite length"),
                            )
                            .primary(span, "used here"),
                        );
                        self.failed = true;
                        return Low::Top;
                    }
                    // (b − n·p_xy)/‖n‖: the signed distance to the edge's line, inside positive.
                    let s = if neg { -1.0 } else { 1.0 };
                    let terms = (0..2)
                        .filter(|&a| n[a] != 0.0)
                        .map(|a| (sig(a), -s * n[a] / len))
                        .collect();
                    let rate = (n[0].abs() * vmax[0] + n[1].abs() * vmax[1]) / len;
                    let kind = if neg {
                        PredKind::OutsidePrismEdge
                    } else {
                        PredKind::PrismEdge
                    };
                    let func = PredFn::Affine {
                        terms,
                        constant: s * off / len,
                    };
                    parts.push(Low::Node(
                        self.leaf(func, kind, rate, span, |_| format!("{group} (edge {j})")),
                    ));
                }
                if let Some([lo, hi]) = z {
                    let kinds = (PredKind::CapFace, PredKind::OutsideCapFace);
                    parts.extend(self.faces(drone, &[(2, *lo, *hi)], neg, &group, kinds, span));
                }
                self.junction(!neg, parts, span, Some(group))
            }
            Shape::Ball { center, radius } => {
                let (sign, kind) = if neg {
                    (1.0, PredKind::OutsideBall)
                } else {
                    (-1.0, PredKind::Ball)
                };
                let func = PredFn::Norm {
                    drone,
                    target: NormTarget::Point(*center),
                    sign,
                    offset: -sign * radius,
                    planar: false,
                };
                Low::Node(self.leaf(func, kind, norm3(vmax), span, move |_| group))
            }
            Shape::Polytope { normals, offsets } => {
                let mut rows = Vec::with_capacity(normals.len());
                for (j, (n, off)) in normals.iter().zip(offsets).enumerate() {
                    let len = norm3(*n);
                    if !(len > 0.0 && len.is_finite() && off.is_finite()) {
                        self.push_unique(
                            Diagnostic::error(
                                Code::DegeneratePolytope,
                                format!("row {j} of region {rname} has a zero or non-finite normal"),
                            )
                            .primary(span, "used here"),
                        );
                        self.failed = true;
                        return Low::Top;
                    }
                    // Normalised: (b − n·p)/‖n‖ is a Euclidean distance to the row's plane.
                    let s = if neg { -1.0 } else { 1.0 };
                    let terms = (0..3)
                        .filter(|&a| n[a] != 0.0)
                        .map(|a| (sig(a), -s * n[a] / len))
                        .collect();
                    let rate: f64 = (0..3).map(|a| n[a].abs() / len * vmax[a]).sum();
                    let kind = if neg {
                        PredKind::OutsidePolytopeRow
                    } else {
                        PredKind::PolytopeRow
                    };
                    rows.push(Low::Node(self.leaf(
                        PredFn::Affine {
                            terms,
                            constant: s * off / len,
                        },
                        kind,
                        rate,
                        span,
                        |_| format!("{group} (row {j})"),
                    )));
                }
                self.junction(!neg, rows, span, Some(group))
            }
        }
    }

    /// The faces `lo_a ≤ p_a ≤ hi_a` of the given axes, as predicates p_a − lo_a and
    /// hi_a − p_a (inside, `kinds.0`) or their negations (outside, `kinds.1`); the rate bound
    /// of a face on axis a is v̄_a.
    fn faces(
        &mut self,
        drone: usize,
        axes: &[(usize, f64, f64)],
        neg: bool,
        group: &str,
        kinds: (PredKind, PredKind),
        span: Span,
    ) -> Vec<Low> {
        let vmax = self.mission.drones[drone].rate_vmax();
        let mut faces = Vec::with_capacity(2 * axes.len());
        for &(a, lo, hi) in axes {
            let axis = ["x", "y", "z"][a];
            // Inside: p_a − lo_a ≥ 0 and hi_a − p_a ≥ 0; outside negates each.
            for (coef, constant, bound, inside_cmp, outside_cmp) in
                [(1.0, -lo, lo, ">=", "<="), (-1.0, hi, hi, "<=", ">=")]
            {
                let (c, k, cmp, kind) = if neg {
                    (-coef, -constant, outside_cmp, kinds.1)
                } else {
                    (coef, constant, inside_cmp, kinds.0)
                };
                let desc = |_: &PredFn| format!("{group} (face {axis} {cmp} {})", fmt_num(bound));
                let func = PredFn::Affine {
                    terms: vec![(
                        Signal {
                            drone,
                            kind: SignalKind::Pos(a as u8),
                        },
                        c,
                    )],
                    constant: k,
                };
                faces.push(Low::Node(self.leaf(func, kind, vmax[a], span, desc)));
            }
        }
        faces
    }

    fn affine(&mut self, a: &Affine, neg: bool, span: Span) -> Low {
        let s = if neg { -1.0 } else { 1.0 };
        let mut terms: Vec<(Signal, f64)> = Vec::with_capacity(a.terms.len());
        for (sig, c) in &a.terms {
            if !self.drone_ok(sig.drone, span) {
                return Low::Top;
            }
            match terms.iter_mut().find(|(t, _)| t == sig) {
                Some((_, acc)) => *acc += s * c,
                None => terms.push((*sig, s * c)),
            }
        }
        terms.retain(|(_, c)| *c != 0.0);
        terms.sort_by_key(|x| x.0);
        let constant = s * a.constant;
        let mut rate = 0.0;
        let mut velocity = false;
        for (sig, c) in &terms {
            let d = &self.mission.drones[sig.drone];
            rate += c.abs()
                * match sig.kind {
                    SignalKind::Pos(ax) => d.rate_vmax()[(ax as usize).min(2)],
                    SignalKind::Vel(ax) => {
                        velocity = true;
                        d.rate_amax()[(ax as usize).min(2)]
                    }
                };
        }
        let mission = self.mission;
        let desc = move |f: &PredFn| {
            let names: Vec<String> = mission.drones.iter().map(|d| d.name.clone()).collect();
            match f {
                PredFn::Affine { terms, constant } => format!("{} >= 0", render_affine(terms, *constant, &names)),
                // Not reached: `leaf` passes the affine function built above.
                PredFn::Norm { .. } => String::new(),
            }
        };
        let kind = if velocity {
            PredKind::AffineVelocity
        } else {
            PredKind::Affine
        };
        Low::Node(self.leaf(PredFn::Affine { terms, constant }, kind, rate, span, desc))
    }
}

fn constant(top: bool) -> Low {
    if top { Low::Top } else { Low::Bot }
}

/// [0, a) for a closed lower end a, [0, a] for an open one: the offsets l < j for every j ∈ W(I).
fn prefix(iv: &Interval) -> Interval {
    Interval {
        lo: 0.0,
        hi: iv.lo,
        lo_open: false,
        hi_open: !iv.lo_open,
        span: iv.span,
    }
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn fmt_num(x: f64) -> String {
    fmt_secs(x)
}

fn fmt_point(p: &[f64; 3]) -> String {
    format!("({}, {}, {})", fmt_num(p[0]), fmt_num(p[1]), fmt_num(p[2]))
}

fn region_name(r: &Region) -> String {
    if let Some(n) = &r.name {
        return n.clone();
    }
    match &r.shape {
        Shape::Box(b) => format!("box({}, {})", fmt_point(&b.lo), fmt_point(&b.hi)),
        Shape::PlanarBox { lo, hi } => format!(
            "box(x: [{}, {}], y: [{}, {}])",
            fmt_num(lo[0]),
            fmt_num(hi[0]),
            fmt_num(lo[1]),
            fmt_num(hi[1])
        ),
        Shape::Ball { center, radius } => format!("ball({}, {})", fmt_point(center), fmt_num(*radius)),
        Shape::Cylinder { center, radius, .. } => format!(
            "cylinder(({}, {}), {})",
            fmt_num(center[0]),
            fmt_num(center[1]),
            fmt_num(*radius)
        ),
        Shape::Prism { points, .. } => format!("prism({} points)", points.len()),
        Shape::Polytope { normals, .. } => format!("polytope({} rows)", normals.len()),
    }
}
