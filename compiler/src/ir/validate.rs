//! The IR's invariants as one check: what every pass must produce and every consumer (the
//! evaluator, the code generator, a tool reading `--emit ir --json`) may assume.

use super::{Ir, NodeId, NodeKind, NormTarget, PredFn, Window};
use thiserror::Error;

/// The first invariant an IR breaks.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum IrError {
    /// No nodes.
    #[error("the IR has no nodes")]
    Empty,
    /// dt' is zero, negative or not finite.
    #[error("the sample period must be positive and finite, got {0}")]
    SamplePeriod(f64),
    /// A node reads a child that does not come before it.
    #[error("node %{node} reads %{child}, which does not come before it")]
    NotTopological {
        /// The node that breaks it.
        node: NodeId,
        /// The child it reads.
        child: NodeId,
    },
    /// An ∧ or ∨ with fewer than two children.
    #[error("node %{node} ({kind}) has {found} children; an n-ary ∧/∨ needs at least 2")]
    Arity {
        /// The node that breaks it.
        node: NodeId,
        /// `and` or `or`.
        kind: &'static str,
        /// How many children it has.
        found: usize,
    },
    /// The children of an ∧ or ∨ are not sorted and distinct.
    #[error("the children of node %{node} are not sorted and distinct")]
    UnsortedChildren {
        /// The node that breaks it.
        node: NodeId,
    },
    /// A window with lo > hi.
    #[error("node %{node} has an empty window {lo}..{hi}")]
    EmptyWindow {
        /// The node that breaks it.
        node: NodeId,
        /// First offset.
        lo: usize,
        /// Last offset.
        hi: usize,
    },
    /// A window whose interval in seconds is not finite.
    #[error("node %{node}: the window's interval [{lo}, {hi}] s is not a finite interval")]
    BadInterval {
        /// The node that breaks it.
        node: NodeId,
        /// Lower end, seconds.
        lo: f64,
        /// Upper end, seconds.
        hi: f64,
    },
    /// A drone index past the IR's drone names.
    #[error("node %{node} refers to drone {drone}, but the IR names {drones} drones")]
    DroneOutOfRange {
        /// The node that breaks it.
        node: NodeId,
        /// The drone index.
        drone: usize,
        /// How many drones the IR names.
        drones: usize,
    },
    /// An axis index other than 0, 1 or 2.
    #[error("node %{node} reads axis {axis}, which is not x, y or z")]
    AxisOutOfRange {
        /// The node that breaks it.
        node: NodeId,
        /// The axis index.
        axis: u8,
    },
    /// A coefficient, constant, rate or margin that is NaN or infinite.
    #[error("node %{node}: {what} is {value}, which is not finite")]
    NonFinite {
        /// The node that breaks it.
        node: NodeId,
        /// Which number.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A rate or margin below zero.
    #[error("node %{node}: {what} is {value}, which is negative")]
    Negative {
        /// The node that breaks it.
        node: NodeId,
        /// Which number.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A norm predicate whose sign is not ±1.
    #[error("node %{node}: a norm's sign is {sign}, not 1 or -1")]
    NormSign {
        /// The node that breaks it.
        node: NodeId,
        /// The sign.
        sign: f64,
    },
}

impl Ir {
    /// Checks the invariants of the module docs: nodes in topological order (every child before
    /// its parent, the root last), ∧/∨ with at least two sorted, distinct children, non-empty
    /// windows over finite intervals, drone and axis indices in range, finite coefficients,
    /// non-negative rates and margins, norm signs ±1.
    pub fn validate(&self) -> Result<(), IrError> {
        if self.nodes.is_empty() {
            return Err(IrError::Empty);
        }
        if !(self.sample_period.is_finite() && self.sample_period > 0.0) {
            return Err(IrError::SamplePeriod(self.sample_period));
        }
        let drones = self.drone_names.len();
        for (node, n) in self.nodes.iter().enumerate() {
            if let Some(&child) = n.children().iter().find(|&&c| c >= node) {
                return Err(IrError::NotTopological { node, child });
            }
            match &n.kind {
                NodeKind::Pred(p) => {
                    let finite = |what: &'static str, value: f64| {
                        if value.is_finite() {
                            Ok(())
                        } else {
                            Err(IrError::NonFinite { node, what, value })
                        }
                    };
                    let drone = |d: usize| {
                        if d < drones {
                            Ok(())
                        } else {
                            Err(IrError::DroneOutOfRange { node, drone: d, drones })
                        }
                    };
                    for (what, value) in [("the rate bound", p.rate), ("the margin", p.margin)] {
                        finite(what, value)?;
                        if value < 0.0 {
                            return Err(IrError::Negative { node, what, value });
                        }
                    }
                    match &p.func {
                        PredFn::Affine { terms, constant } => {
                            finite("the constant", *constant)?;
                            for (s, c) in terms {
                                drone(s.drone)?;
                                if s.kind.axis() > 2 {
                                    return Err(IrError::AxisOutOfRange {
                                        node,
                                        axis: s.kind.axis(),
                                    });
                                }
                                finite("a coefficient", *c)?;
                            }
                        }
                        PredFn::Norm {
                            drone: d,
                            target,
                            sign,
                            offset,
                            ..
                        } => {
                            drone(*d)?;
                            match target {
                                NormTarget::Drone(e) => drone(*e)?,
                                NormTarget::Point(q) => q.iter().try_for_each(|&x| finite("a point coordinate", x))?,
                            }
                            finite("the offset", *offset)?;
                            if sign.abs() != 1.0 {
                                return Err(IrError::NormSign { node, sign: *sign });
                            }
                        }
                    }
                }
                NodeKind::And(k) | NodeKind::Or(k) => {
                    if k.len() < 2 {
                        return Err(IrError::Arity {
                            node,
                            kind: n.kind_name(),
                            found: k.len(),
                        });
                    }
                    if k.windows(2).any(|p| p[0] >= p[1]) {
                        return Err(IrError::UnsortedChildren { node });
                    }
                }
                NodeKind::Always(w, _)
                | NodeKind::Eventually(w, _)
                | NodeKind::Until { window: w, .. }
                | NodeKind::Release { window: w, .. } => window(node, w)?,
            }
        }
        Ok(())
    }

    /// [`Ir::validate`] in debug builds, after `pass` built this IR: a failure is a bug in the
    /// pass, reported with its name. Nothing in release builds.
    #[inline]
    pub(crate) fn debug_validate(&self, pass: &str) {
        if cfg!(debug_assertions)
            && let Err(e) = self.validate()
        {
            panic!("internal error: {pass} produced an invalid IR: {e}\n{self}");
        }
    }
}

fn window(node: NodeId, w: &Window) -> Result<(), IrError> {
    if w.lo > w.hi {
        return Err(IrError::EmptyWindow {
            node,
            lo: w.lo,
            hi: w.hi,
        });
    }
    let iv = &w.interval;
    if !(iv.lo.is_finite() && iv.hi.is_finite() && iv.lo <= iv.hi) {
        return Err(IrError::BadInterval {
            node,
            lo: iv.lo,
            hi: iv.hi,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Interval, IrBuilder, Node, PredKind, Predicate, Signal, SignalKind};
    use crate::source::Span;

    fn face(drone: usize, axis: u8, c: f64) -> NodeKind {
        NodeKind::Pred(Predicate {
            func: PredFn::Affine {
                terms: vec![(
                    Signal {
                        drone,
                        kind: SignalKind::Pos(axis),
                    },
                    1.0,
                )],
                constant: c,
            },
            kind: PredKind::BoxFace,
            rate: 1.0,
            margin: 0.0,
            description: "face".into(),
        })
    }

    fn sample() -> Ir {
        let mut b = IrBuilder::new();
        let a = b.add(face(0, 0, 1.0), Span::default());
        let c = b.add(face(1, 2, -1.0), Span::default());
        let w = Window {
            lo: 1,
            hi: 4,
            clip: None,
            interval: Interval {
                lo: 0.05,
                hi: 0.2,
                lo_open: false,
                hi_open: false,
                span: Span::default(),
            },
        };
        let e = b.add(NodeKind::Eventually(w, a), Span::default());
        let root = b.add(NodeKind::And(vec![e, c]), Span::default());
        b.finish(root, 0.05, vec!["d0".into(), "d1".into()])
    }

    #[test]
    fn a_built_ir_is_valid_and_round_trips_through_json() {
        let ir = sample();
        ir.validate().unwrap();
        let json = serde_json::to_string(&ir).unwrap();
        let back: Ir = serde_json::from_str(&json).unwrap();
        assert_eq!(back, ir);
    }

    #[test]
    fn every_broken_invariant_is_named() {
        let broken = |f: &dyn Fn(&mut Ir)| {
            let mut ir = sample();
            f(&mut ir);
            ir.validate().unwrap_err()
        };
        assert_eq!(broken(&|ir| ir.nodes.clear()), IrError::Empty);
        assert_eq!(broken(&|ir| ir.sample_period = 0.0), IrError::SamplePeriod(0.0));
        assert!(matches!(
            broken(&|ir| ir.nodes.swap(0, 3)),
            IrError::NotTopological { node: 0, .. }
        ));
        fn root(ir: &mut Ir) -> &mut Vec<NodeId> {
            let last = ir.nodes.len() - 1;
            match &mut ir.nodes[last].kind {
                NodeKind::And(k) => k,
                _ => unreachable!(),
            }
        }
        assert!(matches!(
            broken(&|ir| {
                root(ir).pop();
            }),
            IrError::Arity { found: 1, .. }
        ));
        assert!(matches!(
            broken(&|ir| root(ir).reverse()),
            IrError::UnsortedChildren { .. }
        ));
        fn window(ir: &mut Ir) -> &mut Window {
            match &mut ir.nodes[2].kind {
                NodeKind::Eventually(w, _) => w,
                _ => unreachable!(),
            }
        }
        assert!(matches!(
            broken(&|ir| window(ir).lo = 9),
            IrError::EmptyWindow { lo: 9, hi: 4, .. }
        ));
        assert!(matches!(
            broken(&|ir| window(ir).interval.hi = f64::NAN),
            IrError::BadInterval { .. }
        ));
        assert!(matches!(
            broken(&|ir| ir.drone_names.pop().map(drop).unwrap_or(())),
            IrError::DroneOutOfRange {
                drone: 1,
                drones: 1,
                ..
            }
        ));
        fn pred(ir: &mut Ir, i: usize) -> &mut Predicate {
            match &mut ir.nodes[i].kind {
                NodeKind::Pred(p) => p,
                _ => unreachable!(),
            }
        }
        assert!(matches!(
            broken(&|ir| pred(ir, 0).margin = -1.0),
            IrError::Negative { .. }
        ));
        assert!(matches!(
            broken(&|ir| pred(ir, 0).func = face(0, 3, 0.0).pred_fn()),
            IrError::AxisOutOfRange { axis: 3, .. }
        ));
        assert!(matches!(
            broken(&|ir| pred(ir, 0).func = face(0, 0, f64::INFINITY).pred_fn()),
            IrError::NonFinite {
                what: "the constant",
                ..
            }
        ));
        assert!(matches!(
            broken(&|ir| {
                pred(ir, 0).func = PredFn::Norm {
                    drone: 0,
                    target: NormTarget::Drone(1),
                    sign: 0.5,
                    offset: 0.0,
                    planar: false,
                }
            }),
            IrError::NormSign { .. }
        ));
    }

    #[test]
    fn deserialising_an_invalid_ir_fails() {
        let mut ir = sample();
        ir.nodes.push(Node {
            kind: NodeKind::Or(vec![3, 3]),
            span: Span::default(),
            label: None,
        });
        let json = serde_json::to_string(&ir).unwrap();
        let err = serde_json::from_str::<Ir>(&json).unwrap_err().to_string();
        assert!(err.contains("not sorted and distinct"), "{err}");
    }

    impl NodeKind {
        fn pred_fn(self) -> PredFn {
            match self {
                NodeKind::Pred(p) => p.func,
                _ => unreachable!(),
            }
        }
    }
}
