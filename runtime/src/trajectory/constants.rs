//! The normalised basis polynomials of both motion kinds and the feasibility constants
//! K₁*, K₂*, K₃(Tf), t', K₄(t') derived from them (`docs/trajectories.md` §1, §3).
//!
//! Every K function is a basis derivative scaled by a power of 1/Tf, e.g. K₁(t) = S'(t/Tf)/Tf,
//! so the constants are the extrema of a polynomial on s ∈ [0, 1]. They are computed here from
//! the roots of the derivative in closed form rather than typed in, so that a wrong coefficient
//! in a basis polynomial cannot silently disagree with the constants the constraints use.

/// A polynomial in s with ascending coefficients.
pub type Poly = [f64; 6];

/// Stop-and-go position basis S(s) = 10s³ − 15s⁴ + 6s⁵: p = p₀ + Δ·S(s), Δ = p_f − p₀.
pub(crate) const STOP_AND_GO_BASIS: Poly = [0.0, 0.0, 0.0, 10.0, -15.0, 6.0];

/// Free-velocity position basis P(s) = 2.5s³ − 1.875s⁴ + 0.375s⁵:
/// p = p₀ + v₀t + Δ·P(s), Δ = p_f − p₀ − v₀Tf.
pub(crate) const FREE_VELOCITY_BASIS: Poly = [0.0, 0.0, 0.0, 2.5, -1.875, 0.375];

/// The derivative of `p` with respect to s.
pub(crate) const fn derivative(p: &Poly) -> Poly {
    [p[1], 2.0 * p[2], 3.0 * p[3], 4.0 * p[4], 5.0 * p[5], 0.0]
}

/// `p(s)` by Horner's rule.
#[inline]
pub(crate) fn eval(p: &Poly, s: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, &c| acc * s + c)
}

/// Real roots in [0, 1] of `p`, which after dividing out its power of s must be at most
/// quadratic. That holds for every derivative used here (S'', S''', P'', P'''), and is why
/// the roots are closed-form.
fn unit_roots(p: &Poly) -> Vec<f64> {
    let lowest = p.iter().position(|&c| c != 0.0);
    let Some(lowest) = lowest else {
        return Vec::new();
    };
    let mut roots = Vec::new();
    if lowest > 0 {
        roots.push(0.0);
    }
    let rest = &p[lowest..];
    let degree = rest.iter().rposition(|&c| c != 0.0).unwrap_or(0);
    assert!(degree <= 2, "closed-form roots need a quadratic after factoring out s");
    match degree {
        1 => roots.push(-rest[0] / rest[1]),
        2 => {
            let (c, b, a) = (rest[0], rest[1], rest[2]);
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                // The numerically stable pair: no cancellation between −b and √disc.
                let q = -0.5 * (b + b.signum() * disc.sqrt());
                roots.push(q / a);
                if q != 0.0 {
                    roots.push(c / q);
                }
            }
        }
        _ => {}
    }
    roots.retain(|s| (0.0..=1.0).contains(s));
    roots
}

/// The maximum of `sign·p(s)` over s ∈ [0, 1] and its argmax, from the end points and the
/// stationary points.
fn extremum(p: &Poly, sign: f64) -> (f64, f64) {
    let mut candidates = unit_roots(&derivative(p));
    candidates.extend([0.0, 1.0]);
    candidates
        .into_iter()
        .map(|s| (sign * eval(p, s), s))
        .fold((f64::NEG_INFINITY, 0.0), |best, c| if c.0 > best.0 { c } else { best })
}

/// The maximum of |p(s)| on [0, 1], and the argmax of the positive peak: for the
/// antisymmetric K₂ the two peaks tie up to rounding, and the earlier (positive) one is the
/// documented argmax.
fn max_abs(p: &Poly) -> (f64, f64) {
    let hi = extremum(p, 1.0);
    let lo = extremum(p, -1.0);
    (hi.0.max(lo.0), hi.1)
}

/// Normalised (Tf = 1) extrema; the per-period constants scale them by powers of 1/Tf.
struct Unit {
    k1: (f64, f64),
    k2: (f64, f64),
    k3_end: f64,
    k3_max: f64,
    k4: (f64, f64),
}

fn unit() -> Unit {
    let s1 = derivative(&STOP_AND_GO_BASIS);
    let s2 = derivative(&s1);
    let p1 = derivative(&FREE_VELOCITY_BASIS);
    let p2 = derivative(&p1);
    Unit {
        k1: extremum(&s1, 1.0),
        k2: max_abs(&s2),
        k3_end: eval(&p1, 1.0),
        k3_max: extremum(&p1, 1.0).0,
        k4: extremum(&p2, 1.0),
    }
}

/// The feasibility constants of Theorems 4.1 and 4.2 for one waypoint period Tf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeasibilityConstants {
    /// Tf, seconds.
    pub tf: f64,
    /// K₁* = max K₁ = 1.875/Tf (1/s).
    pub k1_star: f64,
    /// Where K₁ peaks (Tf/2).
    pub k1_argmax: f64,
    /// K₂* = max |K₂| = 10/(√3·Tf²) (1/s²).
    pub k2_star: f64,
    /// Where K₂ peaks positively, (1/2 − √3/6)·Tf; the negative peak is at Tf minus this.
    pub k2_argmax: f64,
    /// K₃(Tf) = 1.875/Tf (1/s): the end-velocity gain, also max K₃ since K₃ is non-decreasing.
    pub k3_end: f64,
    /// 1 − Tf·K₃(Tf) = −0.875: the weight of v₀ in the end velocity.
    pub v0_end_gain: f64,
    /// t' = (1 − 1/√3)·Tf, where K₄ peaks.
    pub t_prime: f64,
    /// K₄(t') = max K₄ = 5/(√3·Tf²) (1/s²).
    pub k4_star: f64,
}

impl FeasibilityConstants {
    /// The constants for period `tf`, which the caller has checked to be positive and finite.
    pub fn new(tf: f64) -> Self {
        let u = unit();
        // K₃ being non-decreasing is what lets Theorem 4.2 use K₃(Tf) as its maximum; if the
        // basis ever changed so that this failed, the velocity rows would be unsound.
        debug_assert!((u.k3_max - u.k3_end).abs() <= 1e-12 * u.k3_end);
        Self {
            tf,
            k1_star: u.k1.0 / tf,
            k1_argmax: u.k1.1 * tf,
            k2_star: u.k2.0 / (tf * tf),
            k2_argmax: u.k2.1 * tf,
            k3_end: u.k3_end / tf,
            v0_end_gain: 1.0 - u.k3_end,
            t_prime: u.k4.1 * tf,
            k4_star: u.k4.0 / (tf * tf),
        }
    }

    /// Stop-and-go step bound σ = min(v̄/K₁*, ā/K₂*): |p_k − p_{k−1}| ≤ σ per axis.
    pub fn stop_and_go_step(&self, vmax: f64, amax: f64) -> f64 {
        (vmax / self.k1_star).min(amax / self.k2_star)
    }

    /// Free-velocity bound on |Δ_k| = |p_k − p_{k−1} − Tf·v_{k−1}| from the acceleration.
    pub fn free_velocity_deviation(&self, amax: f64) -> f64 {
        amax / self.k4_star
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_constants_match_their_closed_forms() {
        let c = FeasibilityConstants::new(1.0);
        let r3 = 3f64.sqrt();
        assert!((c.k1_star - 1.875).abs() < 1e-15);
        assert!((c.k1_argmax - 0.5).abs() < 1e-15);
        assert!((c.k2_star - 10.0 / r3).abs() < 1e-13);
        assert!((c.k2_argmax - (0.5 - r3 / 6.0)).abs() < 1e-15);
        assert!((c.k3_end - 1.875).abs() < 1e-15);
        assert!((c.v0_end_gain + 0.875).abs() < 1e-15);
        assert!((c.t_prime - (1.0 - 1.0 / r3)).abs() < 1e-15);
        assert!((c.k4_star - 5.0 / r3).abs() < 1e-13);
    }

    #[test]
    fn k3_is_non_decreasing_so_its_end_value_is_its_maximum() {
        let u = unit();
        assert_eq!(u.k3_max, u.k3_end);
    }

    #[test]
    fn constants_scale_with_the_period() {
        let a = FeasibilityConstants::new(1.0);
        let b = FeasibilityConstants::new(2.5);
        assert!((b.k1_star * 2.5 - a.k1_star).abs() < 1e-14);
        assert!((b.k2_star * 6.25 - a.k2_star).abs() < 1e-13);
        assert!((b.k4_star * 6.25 - a.k4_star).abs() < 1e-13);
        assert!((b.t_prime - 2.5 * a.t_prime).abs() < 1e-14);
    }
}
