//! The formula's predicates with their dispatch resolved and their constants folded once, when
//! the evaluator is built, for the hot loops of the forward and backward sweeps.
//!
//! A [`Predicate`] is read through two enums and a vector of terms on every evaluation
//! ([`pred_value`]); a box face is one coordinate times a coefficient, and the SQP's line
//! search evaluates every face at every sample time of every trial point. A [`Leaf`] holds
//! what the sweep needs, flat. The arithmetic is the very expression [`pred_value`] and
//! [`pred_grad`] compute, in the same order (the constant minus the margin is one rounding
//! either way), so the values and gradients are the same bits.

use super::{pred_grad, pred_value};
use crate::ir::{Ir, NodeId, NodeKind, NormTarget, PredFn, SignalKind};
use stlc_runtime::kernels;
use stlc_runtime::spec::{SampleGradient, SampleLayout, Samples};

/// One node's predicate, ready to evaluate.
#[derive(Clone, Copy, Debug)]
pub(super) enum Leaf {
    /// Not a predicate: never evaluated as one.
    None,
    /// c·s + k on one coordinate s of `drone` (a velocity when `vel`), k = constant − margin.
    Coord {
        vel: bool,
        drone: usize,
        axis: usize,
        c: f64,
        k: f64,
    },
    /// sign·‖p_drone − q‖ + k, k = offset − margin, to a fixed point or to another drone.
    Norm {
        drone: usize,
        target: Target,
        planar: bool,
        sign: f64,
        k: f64,
    },
    /// An affine predicate of several terms: [`pred_value`] itself.
    General(NodeId),
}

/// What a [`Leaf::Norm`] measures to.
#[derive(Clone, Copy, Debug)]
pub(super) enum Target {
    Point([f64; 3]),
    Drone(usize),
}

impl Leaf {
    /// The leaf of every node of `ir`, by node id.
    pub(super) fn all(ir: &Ir) -> Vec<Leaf> {
        (0..ir.len())
            .map(|id| match &ir.node(id).kind {
                NodeKind::Pred(p) => match &p.func {
                    PredFn::Affine { terms, constant } => match terms.as_slice() {
                        [(sig, c)] => {
                            let (vel, axis) = match sig.kind {
                                SignalKind::Pos(a) => (false, a as usize),
                                SignalKind::Vel(a) => (true, a as usize),
                            };
                            Leaf::Coord {
                                vel,
                                drone: sig.drone,
                                axis,
                                c: *c,
                                k: constant - p.margin,
                            }
                        }
                        _ => Leaf::General(id),
                    },
                    PredFn::Norm {
                        drone,
                        target,
                        sign,
                        offset,
                        planar,
                    } => Leaf::Norm {
                        drone: *drone,
                        target: match target {
                            NormTarget::Point(q) => Target::Point(*q),
                            NormTarget::Drone(e) => Target::Drone(*e),
                        },
                        planar: *planar,
                        sign: *sign,
                        k: offset - p.margin,
                    },
                },
                _ => Leaf::None,
            })
            .collect()
    }

    /// The difference vector and its length, as [`norm_parts`](super::norm_parts) computes them.
    #[inline(always)]
    fn parts(
        drone: usize,
        target: Target,
        planar: bool,
        s: &Samples<'_>,
        layout: SampleLayout,
        t: usize,
    ) -> ([f64; 3], f64) {
        let i = layout.index(drone, t, 0);
        let p = [s.pos[i], s.pos[i + 1], s.pos[i + 2]];
        let q = match target {
            Target::Point(q) => q,
            Target::Drone(e) => {
                let j = layout.index(e, t, 0);
                [s.pos[j], s.pos[j + 1], s.pos[j + 2]]
            }
        };
        let dz = if planar { 0.0 } else { p[2] - q[2] };
        let d = [p[0] - q[0], p[1] - q[1], dz];
        (d, kernels::norm(d))
    }

    /// μ(x_t) − margin: [`pred_value`]'s bits.
    #[inline(always)]
    pub(super) fn value(&self, ir: &Ir, s: &Samples<'_>, layout: SampleLayout, t: usize) -> f64 {
        match *self {
            Leaf::Coord { vel, drone, axis, c, k } => {
                let sig = if vel { s.vel } else { s.pos };
                c * sig[layout.index(drone, t, axis)] + k
            }
            Leaf::Norm {
                drone,
                target,
                planar,
                sign,
                k,
            } => sign * Self::parts(drone, target, planar, s, layout, t).1 + k,
            Leaf::General(id) => pred_value(super::leaf(ir, id), s, layout, t),
            Leaf::None => unreachable!("only predicates have leaves"),
        }
    }

    /// The values at times `lo, lo + 1, …` into `out`: [`value`](Self::value) at each, the
    /// dispatch made once.
    pub(super) fn fill(&self, ir: &Ir, s: &Samples<'_>, layout: SampleLayout, lo: usize, out: &mut [f64]) {
        match *self {
            Leaf::Coord { vel, drone, axis, c, k } => {
                let sig = if vel { s.vel } else { s.pos };
                // One coordinate of one drone at consecutive times: a stride of 3 from its first
                // time (the layout is drone, sample, axis). The slice holds every time the
                // schedule needs (checked against the layout before any pass).
                let first = layout.index(drone, lo, axis);
                let read = &sig[first..first + 3 * (out.len() - 1) + 1];
                for (v, x) in out.iter_mut().zip(read.iter().step_by(3)) {
                    *v = c * x + k;
                }
            }
            _ => {
                for (t, v) in (lo..).zip(out.iter_mut()) {
                    *v = self.value(ir, s, layout, t);
                }
            }
        }
    }

    /// Adds g·∂(μ − margin)/∂x at time t into `grad`: [`pred_grad`]'s bits.
    #[inline(always)]
    pub(super) fn grad(
        &self,
        ir: &Ir,
        s: &Samples<'_>,
        layout: SampleLayout,
        t: usize,
        g: f64,
        grad: &mut SampleGradient<'_>,
    ) {
        match *self {
            Leaf::Coord {
                vel, drone, axis, c, ..
            } => {
                let i = layout.index(drone, t, axis);
                if vel {
                    grad.vel[i] += g * c;
                } else {
                    grad.pos[i] += g * c;
                }
            }
            Leaf::Norm {
                drone,
                target,
                planar,
                sign,
                ..
            } => {
                let (d, n) = Self::parts(drone, target, planar, s, layout, t);
                Self::norm_grad(drone, target, planar, layout, t, d, n, g * sign, grad);
            }
            Leaf::General(id) => pred_grad(super::leaf(ir, id), s, layout, t, g, grad),
            Leaf::None => unreachable!("only predicates have leaves"),
        }
    }

    /// The value at t and, when `weight(value)` is non-zero, that adjoint's gradient into
    /// `grad`: [`value`](Self::value) then [`grad`](Self::grad), a norm's difference vector
    /// computed once for both.
    #[inline(always)]
    pub(super) fn adjoint(
        &self,
        ir: &Ir,
        s: &Samples<'_>,
        layout: SampleLayout,
        t: usize,
        weight: impl FnOnce(f64) -> f64,
        grad: &mut SampleGradient<'_>,
    ) {
        match *self {
            Leaf::Norm {
                drone,
                target,
                planar,
                sign,
                k,
            } => {
                let (d, n) = Self::parts(drone, target, planar, s, layout, t);
                let g = weight(sign * n + k);
                if g != 0.0 {
                    Self::norm_grad(drone, target, planar, layout, t, d, n, g * sign, grad);
                }
            }
            _ => {
                let g = weight(self.value(ir, s, layout, t));
                if g != 0.0 {
                    self.grad(ir, s, layout, t, g, grad);
                }
            }
        }
    }

    /// The norm's part of [`pred_grad`]: g·d/‖d‖ into the drone and, against it, the target
    /// drone; nothing below the norm guard; no z for a planar norm.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn norm_grad(
        drone: usize,
        target: Target,
        planar: bool,
        layout: SampleLayout,
        t: usize,
        d: [f64; 3],
        n: f64,
        g: f64,
        grad: &mut SampleGradient<'_>,
    ) {
        let Some(ga) = kernels::norm_gradient(d, n, g) else {
            return;
        };
        let i = layout.index(drone, t, 0);
        let j = match target {
            Target::Drone(e) => Some(layout.index(e, t, 0)),
            Target::Point(_) => None,
        };
        let axes = if planar { 2 } else { 3 };
        for (a, da) in ga.into_iter().enumerate().take(axes) {
            grad.pos[i + a] += da;
            if let Some(j) = j {
                grad.pos[j + a] -= da;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{IrBuilder, PredKind, Predicate, Signal};
    use crate::source::Span;

    fn one_predicate(func: PredFn) -> Ir {
        let mut b = IrBuilder::new();
        let p = Predicate {
            func,
            kind: PredKind::BoxFace,
            rate: 1.0,
            margin: 0.025,
            description: "p".into(),
        };
        let root = b.add(NodeKind::Pred(p), Span::default());
        b.finish(root, 0.05, vec!["d0".into(), "d1".into()])
    }

    #[test]
    fn leaves_compute_the_bits_of_the_predicates() {
        let layout = SampleLayout { drones: 2, samples: 4 };
        let pos: Vec<f64> = (0..layout.len()).map(|i| (i as f64 * 0.37).sin() * 3.1).collect();
        let vel: Vec<f64> = (0..layout.len()).map(|i| (i as f64 * 0.71).cos() * 0.9).collect();
        let s = Samples { pos: &pos, vel: &vel };
        let sig = |drone, kind| Signal { drone, kind };
        let funcs = vec![
            PredFn::Affine {
                terms: vec![(sig(1, SignalKind::Pos(2)), -1.0)],
                constant: 0.3,
            },
            PredFn::Affine {
                terms: vec![(sig(0, SignalKind::Vel(1)), 0.7)],
                constant: -0.1,
            },
            PredFn::Affine {
                terms: vec![(sig(0, SignalKind::Pos(0)), 0.5), (sig(1, SignalKind::Vel(1)), -0.25)],
                constant: 1.1,
            },
            PredFn::Norm {
                drone: 0,
                target: NormTarget::Drone(1),
                sign: 1.0,
                offset: -0.1,
                planar: false,
            },
            PredFn::Norm {
                drone: 1,
                target: NormTarget::Point([0.5, -0.2, 1.0]),
                sign: -1.0,
                offset: 0.4,
                planar: true,
            },
        ];
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for func in funcs {
            let ir = one_predicate(func);
            let leaf = Leaf::all(&ir)[ir.root()];
            let p = super::super::leaf(&ir, ir.root());
            let mut filled = [0.0; 3];
            leaf.fill(&ir, &s, layout, 1, &mut filled);
            for t in 0..layout.samples {
                let want = pred_value(p, &s, layout, t);
                assert_eq!(leaf.value(&ir, &s, layout, t).to_bits(), want.to_bits());
                if t >= 1 {
                    assert_eq!(filled[t - 1].to_bits(), want.to_bits());
                }
                let (mut gp, mut gv) = (vec![0.0; layout.len()], vec![0.0; layout.len()]);
                let (mut hp, mut hv) = (vec![0.0; layout.len()], vec![0.0; layout.len()]);
                let (mut jp, mut jv) = (vec![0.0; layout.len()], vec![0.0; layout.len()]);
                pred_grad(
                    p,
                    &s,
                    layout,
                    t,
                    0.8,
                    &mut SampleGradient {
                        pos: &mut gp,
                        vel: &mut gv,
                    },
                );
                leaf.grad(
                    &ir,
                    &s,
                    layout,
                    t,
                    0.8,
                    &mut SampleGradient {
                        pos: &mut hp,
                        vel: &mut hv,
                    },
                );
                let weight = |v: f64| {
                    assert_eq!(v.to_bits(), want.to_bits());
                    0.8
                };
                leaf.adjoint(
                    &ir,
                    &s,
                    layout,
                    t,
                    weight,
                    &mut SampleGradient {
                        pos: &mut jp,
                        vel: &mut jv,
                    },
                );
                assert_eq!((bits(&gp), bits(&gv)), (bits(&hp), bits(&hv)));
                assert_eq!((bits(&gp), bits(&gv)), (bits(&jp), bits(&jv)));
                assert!(gp.iter().chain(&gv).any(|&g| g != 0.0), "the gradient is not all zero");
            }
        }
    }
}
