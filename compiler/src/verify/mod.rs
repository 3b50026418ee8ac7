//! Independent continuous-time verification of a plan against the user's formula φ.
//!
//! The planner's certificate is an argument about samples (strictification plus sound
//! smoothing). This module checks the plan itself, on its quintic pieces, without sampling:
//!
//! - `dense`: the exact dense-time Boolean semantics. Each predicate's satisfaction set is
//!   read off a certified root isolation of its polynomial on every piece (`roots`), and the
//!   Boolean and temporal operators act on unions of intervals with open and closed ends
//!   (`timeset`, Maler–Ničković, with the project's Until convention: φ₁ on [t, t')).
//!   Result: satisfied / violated / undecided, and for a violation the first violating
//!   instant, the subformula and its drones.
//! - `bound`: a certified lower bound on the continuous-time robustness ρ^c(φ, 0), from
//!   Bernstein enclosures of every predicate on a fine grid of cells, propagated through
//!   min/max and the windows. The precise enclosures are computed only on the elements that
//!   can change the root's bound (screened on coarser grids, `Bounds::at_root`), and a bound
//!   above `BOUND_DECIDES` proves the verdict without the satisfaction sets;
//!   [`Options::exhaustive`] turns both shortcuts off (same results, for tests).
//!
//! All arithmetic on coefficients is interval arithmetic (`interval`, `poly`), so both
//! results are statements about the real polynomials of the plan, not about their floating-
//! point evaluation.

pub(crate) mod bound;
pub(crate) mod dense;
pub(crate) mod interval;
pub(crate) mod poly;
pub(crate) mod report;
pub(crate) mod roots;
pub(crate) mod signal;
pub(crate) mod timeset;

pub(crate) use bound::{BoundWitness, Bounds, Grid};
pub use dense::{Satisfaction, Verdict, Violation};
pub use report::{FirstViolation, PlanVerification, verify_plan};
pub use signal::Fleet;

use crate::ir::Ir;
use thiserror::Error;

/// Tuning of the verifier; the defaults are what `stlc verify` uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Root enclosures are narrower than this many seconds.
    pub(crate) root_tolerance: f64,
    /// A predicate whose enclosure lies within ±`flat` of zero on a cell is not refined
    /// further there (its robustness is zero for every practical purpose).
    pub(crate) flat: f64,
    /// Cells of the lower-bound grid per sample period dt' (δ = dt' / this).
    pub(crate) cells_per_sample: usize,
    /// Evaluate the bound on every element and the satisfaction sets of every conjunct, even
    /// where the pruned evaluation already gives the same results (see [`Options::exhaustive`]).
    pub(crate) exhaustive: bool,
    /// Threads verifying conjuncts at once; 0: one per core.
    pub(crate) threads: usize,
}

impl Options {
    /// The default tuning without the shortcuts: the bound's precise predicate enclosures on
    /// every grid element (not only where they can change the root's bound), and the
    /// satisfaction sets even when the certified bound already proves φ. Same results, slower;
    /// tests use it to check that the shortcuts change nothing.
    pub fn exhaustive() -> Options {
        Options {
            exhaustive: true,
            ..Options::default()
        }
    }

    /// The same tuning, verifying conjuncts on `threads` threads at once (0, the default: one
    /// per core). The results do not depend on it.
    pub fn with_threads(self, threads: usize) -> Options {
        Options { threads, ..self }
    }

    /// The threads to use: `threads`, or one per core.
    pub(crate) fn threads(&self) -> usize {
        match self.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            t => t,
        }
    }
}

/// A certified bound above this proves the verdict `satisfied` without the satisfaction sets:
/// ρ^c(φ, 0) > 0 implies φ holds at 0, and the sets lose only what lies within rounding of zero
/// (unknown cells narrower than 10⁻¹² s, polynomials within 10⁻¹³ of zero), far below it.
pub(crate) const BOUND_DECIDES: f64 = 1e-6;

impl Default for Options {
    fn default() -> Options {
        Options {
            root_tolerance: 1e-12,
            flat: 1e-13,
            cells_per_sample: 5,
            exhaustive: false,
            threads: 0,
        }
    }
}

/// Why a plan could not be verified (as opposed to failing verification).
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum VerifyError {
    /// The plan has no drones.
    #[error("the plan has no drones")]
    NoDrones,
    /// Plan and mission disagree on the number of drones.
    #[error("the plan has {plan} drones, the mission {mission}")]
    DroneCount {
        /// Drones in the plan.
        plan: usize,
        /// Drones in the mission.
        mission: usize,
    },
    /// A drone's pieces start or end at other times than drone 0's.
    #[error("drone {drone}'s pieces do not line up with drone 0's: {detail}")]
    UnalignedPieces {
        /// The drone.
        drone: usize,
        /// Which piece differs and how.
        detail: String,
    },
    /// A trajectory piece with a NaN or infinite coefficient.
    #[error("drone {drone}, piece {piece}: a coefficient is not finite")]
    NonFinite {
        /// The drone.
        drone: usize,
        /// The piece.
        piece: usize,
    },
    /// A predicate reads a drone the plan does not have.
    #[error("a predicate reads drone {drone}, but the plan has {drones} drones")]
    MissingDrone {
        /// The drone the predicate reads.
        drone: usize,
        /// Drones in the plan.
        drones: usize,
    },
    /// The bound's grid needs every piece to be equally long.
    #[error("the robustness bound needs pieces of equal duration")]
    UnequalSegments,
    /// The formula reads past the plan's end.
    #[error("`{node}` reads past the end of the plan ({plan} s): the formula's horizon is longer than the plan")]
    ReadsPastPlan {
        /// The subformula, rendered.
        node: String,
        /// The plan's length, seconds.
        plan: f64,
    },
}

/// The result of verifying one formula on one fleet.
#[derive(Clone, Debug, PartialEq)]
pub struct Verification {
    /// Satisfied, violated, or undecided at t = 0.
    pub verdict: Verdict,
    /// A certified lower bound on ρ^c(φ, 0) (−∞ when the grid cannot see a witness).
    pub lower_bound: f64,
    pub(crate) bound_witness: BoundWitness,
    /// For a violated formula: where it first fails.
    pub violation: Option<Violation>,
    /// The grid of the bound.
    pub(crate) grid: Grid,
}

/// hrz(φ) in continuous time, from the windows' intervals in seconds: how long a plan must
/// be for the dense-time semantics at t = 0 (it can exceed the sampled horizon, which rounds
/// non-aligned ends inward).
pub fn horizon(ir: &Ir) -> f64 {
    let mut h = vec![0.0f64; ir.len()];
    for (id, node) in ir.nodes.iter().enumerate() {
        let below = node.children().iter().map(|&c| h[c]).fold(0.0, f64::max);
        h[id] = below + node.window().map_or(0.0, |w| w.interval.hi);
    }
    h[ir.root()]
}

/// Verifies `ir` (the user's φ, in NNF) on `fleet`.
pub fn verify(ir: &Ir, fleet: &Fleet, opts: &Options) -> Result<Verification, VerifyError> {
    let polys = signal::PredPolys::new(ir, fleet)?;
    let bounds = if opts.exhaustive {
        Bounds::of(ir, fleet, &polys, opts)?
    } else {
        Bounds::at_root(ir, fleet, &polys, opts)?
    };
    let lower_bound = bounds.root(ir);
    let (verdict, violation) = if !opts.exhaustive && lower_bound > BOUND_DECIDES {
        (Verdict::Satisfied, None)
    } else {
        let sat = Satisfaction::of(ir, fleet, &polys, opts);
        let verdict = sat.verdict(ir);
        (
            verdict,
            (verdict == Verdict::Violated).then(|| sat.diagnose(ir, ir.root(), 0.0)),
        )
    };
    Ok(Verification {
        verdict,
        lower_bound,
        bound_witness: bounds.witness(ir),
        violation,
        grid: bounds.grid,
    })
}
