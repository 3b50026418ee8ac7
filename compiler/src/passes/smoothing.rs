//! Smoothing: error bounds of the smooth robustness, and the choice of the sharpness k.
//!
//! Two modes (`docs/semantics.md` §7):
//! - **sound** (default): after NNF every min is SMIN_k and every max is log-mean-exp LME_k, so
//!   ρ − L/k ≤ ρ̃ ≤ ρ: smooth positivity certifies exact positivity.
//! - **lse** (the paper's): LSE_k for max and SMIN_k for min, with a two-sided error
//!   ρ − L/k ≤ ρ̃ ≤ ρ + U/k.
//!
//! Bounds scale as 1/k, so every node carries path sums (L·k, U·k) from the recursion of
//! `docs/semantics.md` §7: an n-ary smooth node over m arguments adds ln m on the side its
//! operator errs on, and takes the worst child otherwise. The root's pair is what
//! [`stlc_runtime::mission::SmoothingInfo`] stores.

use crate::ir::{Ir, NodeId, NodeKind};
use serde::Serialize;
use stlc_runtime::mission::SmoothingKind;

/// Path sums: with sharpness k, ρ − lower/k ≤ ρ̃ ≤ ρ + upper/k.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PathBound {
    /// Σ over the path of the lower errors: how far below ρ the smoothed value can be, times k.
    pub lower: f64,
    /// Σ over the path of the upper errors: how far above ρ it can be, times k.
    pub upper: f64,
}

impl PathBound {
    fn max(self, o: PathBound) -> PathBound {
        PathBound {
            lower: self.lower.max(o.lower),
            upper: self.upper.max(o.upper),
        }
    }
}

/// The error target when the mission leaves k open: the under-approximation L stays below 2 cm.
pub(crate) const ERROR_TARGET: f64 = 0.02;
pub(crate) const K_MIN: f64 = 10.0;
pub(crate) const K_MAX: f64 = 1e4;

fn ln(m: usize) -> f64 {
    (m.max(1) as f64).ln()
}

/// The bound of one node from its children's (`docs/semantics.md` §7, "Bounds").
pub(crate) fn node_bound(kind: &NodeKind, child: impl Fn(NodeId) -> PathBound, mode: SmoothingKind) -> PathBound {
    let worst = |ids: &[NodeId]| ids.iter().fold(PathBound::default(), |acc, &c| acc.max(child(c)));
    let min_node = |b: PathBound, m: usize| PathBound {
        lower: b.lower + ln(m),
        upper: b.upper,
    };
    let max_node = |b: PathBound, m: usize| match mode {
        SmoothingKind::Sound => PathBound {
            lower: b.lower + ln(m),
            upper: b.upper,
        },
        SmoothingKind::LogSumExp => PathBound {
            lower: b.lower,
            upper: b.upper + ln(m),
        },
    };
    match kind {
        NodeKind::Pred(_) => PathBound::default(),
        NodeKind::And(k) => min_node(worst(k), k.len()),
        NodeKind::Or(k) => max_node(worst(k), k.len()),
        NodeKind::Always(w, c) => min_node(child(*c), w.count()),
        NodeKind::Eventually(w, c) => max_node(child(*c), w.count()),
        // Inner set for the largest offset: rhs plus hi (+1 when closed) lhs samples.
        NodeKind::Until { window, inner, pair } => {
            let inner_m = window.hi + 1 + inner.extra();
            max_node(min_node(worst(pair), inner_m), window.count())
        }
        NodeKind::Release { window, inner, pair } => {
            let inner_m = window.hi + 1 + inner.extra();
            min_node(max_node(worst(pair), inner_m), window.count())
        }
    }
}

/// Path sums of every node, in node order.
pub fn path_bounds(ir: &Ir, mode: SmoothingKind) -> Vec<PathBound> {
    let mut out: Vec<PathBound> = Vec::with_capacity(ir.len());
    for node in &ir.nodes {
        let b = node_bound(&node.kind, |c| out[c], mode);
        out.push(b);
    }
    out
}

/// k = clamp(path / 2 cm, 10, 1e4), with path the lower sum (sound) or the larger of the two
/// sums (lse, so that both sides meet the target).
pub(crate) fn choose_k(bound: PathBound, mode: SmoothingKind) -> f64 {
    let path = match mode {
        SmoothingKind::Sound => bound.lower,
        SmoothingKind::LogSumExp => bound.lower.max(bound.upper),
    };
    (path / ERROR_TARGET).clamp(K_MIN, K_MAX)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Inner, Interval, PredFn, PredKind, Predicate, Signal, SignalKind, Window};
    use crate::source::Span;

    fn pred() -> NodeKind {
        NodeKind::Pred(Predicate {
            func: PredFn::Affine {
                terms: vec![(
                    Signal {
                        drone: 0,
                        kind: SignalKind::Pos(0),
                    },
                    1.0,
                )],
                constant: 0.0,
            },
            kind: PredKind::BoxFace,
            rate: 1.0,
            margin: 0.0,
            description: String::new(),
        })
    }
    fn w(lo: usize, hi: usize) -> Window {
        Window {
            lo,
            hi,
            clip: None,
            interval: Interval {
                lo: lo as f64 * 0.05,
                hi: hi as f64 * 0.05,
                lo_open: false,
                hi_open: false,
                span: Span::default(),
            },
        }
    }

    #[test]
    fn reach_avoid_path_sum_matches_semantics_worked_numbers() {
        // Root min of 2 terms, ◇ over 121 samples, face-min over 6: ln 2 + ln 121 + ln 6 = 7.28.
        let faces = PathBound::default();
        let face_min = node_bound(&NodeKind::And(vec![0, 1, 2, 3, 4, 5]), |_| faces, SmoothingKind::Sound);
        let ev = node_bound(&NodeKind::Eventually(w(0, 120), 6), |_| face_min, SmoothingKind::Sound);
        let root = node_bound(&NodeKind::And(vec![7, 8]), |_| ev, SmoothingKind::Sound);
        assert!((root.lower - 7.28).abs() < 0.01, "{root:?}");
        assert_eq!(root.upper, 0.0);
        assert!((choose_k(root, SmoothingKind::Sound) - 364.0).abs() < 1.0);
        // Paper mode: goal term L = ln 6, U = ln 121.
        let face_min = node_bound(
            &NodeKind::And(vec![0, 1, 2, 3, 4, 5]),
            |_| faces,
            SmoothingKind::LogSumExp,
        );
        let ev = node_bound(
            &NodeKind::Eventually(w(0, 120), 6),
            |_| face_min,
            SmoothingKind::LogSumExp,
        );
        assert!((ev.lower - 6f64.ln()).abs() < 1e-12 && (ev.upper - 121f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn until_and_release_bounds_use_inner_and_outer_counts() {
        let b = |_| PathBound { lower: 1.0, upper: 0.5 };
        let u = NodeKind::Until {
            window: w(2, 9),
            inner: Inner::Open,
            pair: [0, 1],
        };
        let s = node_bound(&u, b, SmoothingKind::Sound);
        assert!((s.lower - (1.0 + 10f64.ln() + 8f64.ln())).abs() < 1e-12);
        let l = node_bound(&u, b, SmoothingKind::LogSumExp);
        assert!((l.lower - (1.0 + 10f64.ln())).abs() < 1e-12 && (l.upper - (0.5 + 8f64.ln())).abs() < 1e-12);
        let r = NodeKind::Release {
            window: w(0, 4),
            inner: Inner::Closed,
            pair: [0, 1],
        };
        let l = node_bound(&r, b, SmoothingKind::LogSumExp);
        assert!((l.lower - (1.0 + 5f64.ln())).abs() < 1e-12 && (l.upper - (0.5 + 6f64.ln())).abs() < 1e-12);
        assert_eq!(node_bound(&pred(), b, SmoothingKind::Sound), PathBound::default());
    }

    #[test]
    fn k_is_clamped() {
        assert_eq!(choose_k(PathBound::default(), SmoothingKind::Sound), K_MIN);
        assert_eq!(
            choose_k(PathBound { lower: 1e6, upper: 0.0 }, SmoothingKind::Sound),
            K_MAX
        );
        assert_eq!(
            choose_k(PathBound { lower: 1.0, upper: 4.0 }, SmoothingKind::LogSumExp),
            200.0
        );
    }
}
