//! The trait that generated code and the reference evaluator both implement.
//!
//! A specification is evaluated on the sampled fleet signal: positions (and, when the mission
//! reads them, velocities) of every drone at t_i = i·dt', i = 0 … samples−1. Storage is one
//! flat `f64` slice, drone-major, then sample, then axis (x, y, z), so that the spline map L
//! can write it directly and gradients come back in the same shape.

use crate::mission::{MissionInfo, SmoothingKind};

/// Shape of the sampled signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleLayout {
    /// Number of drones.
    pub drones: usize,
    /// Samples per drone, t = 0 included.
    pub samples: usize,
}

impl SampleLayout {
    /// Length of one position (or velocity) slice.
    pub fn len(&self) -> usize {
        self.drones * self.samples * 3
    }
    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Flat index of `axis` of `drone` at sample `i`.
    #[inline]
    pub fn index(&self, drone: usize, i: usize, axis: usize) -> usize {
        (drone * self.samples + i) * 3 + axis
    }
}

/// A sampled fleet trajectory. `vel` is empty when the mission reads no velocity.
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    /// Positions, `(drone·samples + i)·3 + axis`.
    pub pos: &'a [f64],
    /// Velocities in the same layout, or empty.
    pub vel: &'a [f64],
}

/// Gradient of the smooth robustness with respect to every sample coordinate; same layout
/// as [`Samples`]. `vel` is empty when the mission reads no velocity.
#[derive(Debug)]
pub struct SampleGradient<'a> {
    /// ∂ρ/∂positions, in the layout of [`Samples::pos`].
    pub pos: &'a mut [f64],
    /// ∂ρ/∂velocities, or empty.
    pub vel: &'a mut [f64],
}

/// The exact and smooth robustness of a compiled mission, and the gradient of the latter.
///
/// φ is the user's formula, φ_s its strictification (`docs/semantics.md` §8), and ρ̃ the smooth
/// robustness of φ_s at sharpness `k`. The sharpness is a run-time argument rather than a
/// folded constant because the planner continues on k (`docs/semantics.md` §7,
/// "Continuation on k").
///
/// Methods take `&mut self` so that implementations can keep their scratch space inside and
/// never allocate per evaluation; planners clone one instance per thread.
///
/// # Panics
/// Implementations may panic when a slice does not have the length `layout()` implies; callers
/// check the layout once, up front.
pub trait Specification: Send {
    /// Drones, bounds, sampling grid and smoothing of the mission.
    fn info(&self) -> &MissionInfo;

    /// The sample layout the evaluation methods expect.
    fn layout(&self) -> SampleLayout {
        let info = self.info();
        SampleLayout {
            drones: info.drones.len(),
            samples: info.samples(),
        }
    }

    /// Exact robustness ρ(φ) at t = 0 on the samples.
    fn robustness(&mut self, samples: Samples<'_>) -> f64;

    /// Exact robustness ρ(φ_s) of the strictified formula at t = 0.
    fn strict_robustness(&mut self, samples: Samples<'_>) -> f64;

    /// [`strict_robustness`](Self::strict_robustness) when it is positive, `None` when it is
    /// not (zero, negative or NaN): the certificate test. Implementations may skip computing
    /// a value that is not positive; a positive one must be the very bits of
    /// `strict_robustness`.
    fn strict_robustness_if_positive(&mut self, samples: Samples<'_>) -> Option<f64> {
        let v = self.strict_robustness(samples);
        (v > 0.0).then_some(v)
    }

    /// Smooth robustness ρ̃_k(φ_s).
    fn smooth_robustness(&mut self, samples: Samples<'_>, k: f64) -> f64;

    /// Smooth robustness ρ̃_k(φ_s) and its gradient, written (not added) into `grad`.
    fn smooth_gradient(&mut self, samples: Samples<'_>, k: f64, grad: SampleGradient<'_>) -> f64;

    /// ρ̃_k(φ_s) with the smoothing `kind` instead of the mission's: the planner's search may
    /// climb another landscape than the one the mission names. Implementations that only know
    /// their mission's smoothing (the default) ignore `kind`.
    fn smooth_robustness_as(&mut self, samples: Samples<'_>, k: f64, kind: SmoothingKind) -> f64 {
        let _ = kind;
        self.smooth_robustness(samples, k)
    }

    /// [`smooth_gradient`](Self::smooth_gradient) with the smoothing `kind` (see
    /// [`smooth_robustness_as`](Self::smooth_robustness_as)).
    fn smooth_gradient_as(
        &mut self,
        samples: Samples<'_>,
        k: f64,
        kind: SmoothingKind,
        grad: SampleGradient<'_>,
    ) -> f64 {
        let _ = kind;
        self.smooth_gradient(samples, k, grad)
    }
}
