//! The secondary costs of a plan, quadratic in the decision vector.
//!
//! - **effort** = Σ_drones ∫₀ᵀ ‖j(t)‖² dt, the integrated squared jerk that minimum-jerk splines
//!   minimise piece by piece (m²/s⁵);
//! - **distance** = Σ_drones ∫₀ᵀ ‖v(t)‖² dt (m²/s). Path length itself is not quadratic; by
//!   Cauchy–Schwarz, (length)² ≤ T·∫‖v‖² dt with equality at constant speed, so minimising it
//!   shortens paths and evens out speeds.
//!
//! On one piece and axis, with s = t/Tf (`docs/trajectories.md` §1):
//! - free velocity: Δ = p_k − p_{k−1} − Tf·v_{k−1}, j = Δ·P'''(s)/Tf³ and v = v_{k−1} +
//!   Δ·P'(s)/Tf, so ∫j² = 45·Δ²/Tf⁵ and ∫v² = Tf·v_{k−1}² + 2·v_{k−1}·Δ + (10/7)·Δ²/Tf
//!   (∫₀¹P''' ² = 45, ∫₀¹P' = 1, ∫₀¹P'² = 10/7);
//! - stop-and-go: Δ = p_k − p_{k−1}, ∫j² = 720·Δ²/Tf⁵ and ∫v² = (10/7)·Δ²/Tf
//!   (∫₀¹S''' ² = 720, ∫₀¹S'² = 10/7).
//!
//! [`of_pieces`] integrates any polynomial pieces exactly instead, for plans read from a file.

use super::TrajectoryError;
use super::layout::{Layout, expect_len};
use super::spline::{InitialState, Piece};
use crate::mission::{Cost, Motion};

const FREE_JERK: f64 = 45.0;
const STOP_JERK: f64 = 720.0;
const SPEED: f64 = 10.0 / 7.0;

/// The cost of decision vector `x`, and its gradient added into `grad` when given.
pub fn value(
    cost: Cost,
    layout: &Layout,
    init: &[InitialState],
    x: &[f64],
    mut grad: Option<&mut [f64]>,
) -> Result<f64, TrajectoryError> {
    layout.check_x(x.len())?;
    layout.check_init(init)?;
    if let Some(g) = grad.as_deref() {
        expect_len("cost gradient", layout.len(), g.len())?;
    }
    let tf = layout.waypoint_period();
    let free = layout.motion() == Motion::FreeVelocity;
    let tf5 = tf.powi(5);
    let mut total = 0.0;
    for (d, start) in init.iter().enumerate().take(layout.drones()) {
        for k in 1..=layout.segments() {
            for a in 0..3 {
                let (p0, v0, i_p0, i_v0) = if k == 1 {
                    (start.pos[a], if free { start.vel[a] } else { 0.0 }, None, None)
                } else {
                    let ip = layout.pos(d, k - 1, a);
                    let iv = layout.vel(d, k - 1, a);
                    (x[ip], iv.map_or(0.0, |i| x[i]), Some(ip), iv)
                };
                let i_p1 = layout.pos(d, k, a);
                let delta = x[i_p1] - p0 - if free { tf * v0 } else { 0.0 };
                // The piece's cost c(Δ, v₀) and its partial derivatives.
                let (c, dc_delta, dc_v0) = match (cost, free) {
                    (Cost::Effort, true) => (FREE_JERK * delta * delta / tf5, 2.0 * FREE_JERK * delta / tf5, 0.0),
                    (Cost::Effort, false) => (STOP_JERK * delta * delta / tf5, 2.0 * STOP_JERK * delta / tf5, 0.0),
                    (Cost::Distance, true) => (
                        tf * v0 * v0 + 2.0 * v0 * delta + SPEED * delta * delta / tf,
                        2.0 * v0 + 2.0 * SPEED * delta / tf,
                        2.0 * tf * v0 + 2.0 * delta,
                    ),
                    (Cost::Distance, false) => (SPEED * delta * delta / tf, 2.0 * SPEED * delta / tf, 0.0),
                };
                total += c;
                if let Some(g) = grad.as_deref_mut() {
                    g[i_p1] += dc_delta;
                    if let Some(i) = i_p0 {
                        g[i] -= dc_delta;
                    }
                    if let Some(i) = i_v0 {
                        g[i] += dc_v0 - tf * dc_delta;
                    }
                }
            }
        }
    }
    Ok(total)
}

/// ∫₀ᵀ p(t)² dt of a polynomial with monomial coefficients `c` (c₀ + c₁t + …).
fn integral_of_square(c: &[f64], t: f64) -> f64 {
    let mut total = 0.0;
    for (i, a) in c.iter().enumerate() {
        for (j, b) in c.iter().enumerate() {
            total += a * b * t.powi((i + j + 1) as i32) / (i + j + 1) as f64;
        }
    }
    total
}

/// The cost of one drone's pieces, integrated exactly from their coefficients.
pub fn of_pieces(cost: Cost, pieces: &[Piece]) -> f64 {
    pieces
        .iter()
        .map(|p| {
            p.coeffs
                .iter()
                .map(|c| {
                    let deriv: Vec<f64> = match cost {
                        // j = 6c₃ + 24c₄t + 60c₅t²
                        Cost::Effort => vec![6.0 * c[3], 24.0 * c[4], 60.0 * c[5]],
                        // v = c₁ + 2c₂t + 3c₃t² + 4c₄t³ + 5c₅t⁴
                        Cost::Distance => (1..6).map(|i| i as f64 * c[i]).collect(),
                    };
                    integral_of_square(&deriv, p.duration)
                })
                .sum::<f64>()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::SplineMap;

    fn plan(motion: Motion) -> (Layout, Vec<InitialState>, Vec<f64>) {
        let layout = Layout::new(2, 3, motion, 0.7, 0.05).unwrap();
        let free = motion == Motion::FreeVelocity;
        let init = vec![
            InitialState {
                pos: [0.0, 0.5, 1.0],
                vel: if free { [0.2, -0.1, 0.0] } else { [0.0; 3] },
            },
            InitialState::at_rest([1.0, -1.0, 0.5]),
        ];
        let x: Vec<f64> = (0..layout.len()).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.13).collect();
        (layout, init, x)
    }

    #[test]
    fn the_closed_forms_match_the_pieces_and_their_gradient_finite_differences() {
        for motion in [Motion::FreeVelocity, Motion::StopAndGo] {
            let (layout, init, x) = plan(motion);
            let map = SplineMap::new(layout);
            for cost in [Cost::Effort, Cost::Distance] {
                let mut g = vec![0.0; x.len()];
                let v = value(cost, &layout, &init, &x, Some(&mut g)).unwrap();
                let exact: f64 = map
                    .trajectories(&x, &init)
                    .unwrap()
                    .iter()
                    .map(|t| of_pieces(cost, t.pieces()))
                    .sum();
                assert!(
                    (v - exact).abs() < 1e-9 * exact.max(1.0),
                    "{cost:?} {motion:?}: {v} vs {exact}"
                );
                for i in 0..x.len() {
                    let h = 1e-6;
                    let (mut a, mut b) = (x.clone(), x.clone());
                    a[i] += h;
                    b[i] -= h;
                    let fd = (value(cost, &layout, &init, &a, None).unwrap()
                        - value(cost, &layout, &init, &b, None).unwrap())
                        / (2.0 * h);
                    assert!(
                        (fd - g[i]).abs() < 1e-5 * fd.abs().max(1.0),
                        "{cost:?} {motion:?} x[{i}]: {fd} vs {}",
                        g[i]
                    );
                }
            }
        }
    }
}
