//! Minimum-jerk quintic segments (`docs/trajectories.md` §1–§2) and piecewise trajectories.

use serde::{Deserialize, Serialize};

use super::error::TrajectoryError;
use crate::mission::Motion;

/// Position, velocity, acceleration and jerk at one instant, per axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Position, m.
    pub pos: [f64; 3],
    /// Velocity, m/s.
    pub vel: [f64; 3],
    /// Acceleration, m/s².
    pub acc: [f64; 3],
    /// Jerk, m/s³.
    pub jerk: [f64; 3],
}

/// The start of a segment: position and velocity (acceleration is always zero at waypoints).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InitialState {
    /// Position, m.
    pub pos: [f64; 3],
    /// Velocity, m/s.
    pub vel: [f64; 3],
}

impl InitialState {
    /// At rest at `pos`.
    pub fn at_rest(pos: [f64; 3]) -> Self {
        Self { pos, vel: [0.0; 3] }
    }
}

/// One quintic piece: per axis, monomial coefficients c₀…c₅ in local time τ ∈ [0, duration],
/// p(τ) = Σ cᵢ τⁱ. With c₆ = c₇ = 0 this is one Crazyflie `poly4d` piece.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    /// Length of the piece, seconds.
    pub duration: f64,
    /// Per axis, the coefficients c₀…c₅ of local time τ.
    pub coeffs: [[f64; 6]; 3],
}

/// Coefficients c₀…c₅ of one axis of one segment (`docs/trajectories.md` §2).
///
/// Stop-and-go ignores `v0`: the segment starts and ends at rest by definition.
pub(crate) fn segment_coeffs(motion: Motion, p0: f64, v0: f64, pf: f64, tf: f64) -> [f64; 6] {
    let (t2, t3) = (tf * tf, tf * tf * tf);
    let (t4, t5) = (t2 * t2, t2 * t3);
    match motion {
        Motion::StopAndGo => {
            let d = pf - p0;
            [p0, 0.0, 0.0, 10.0 * d / t3, -15.0 * d / t4, 6.0 * d / t5]
        }
        Motion::FreeVelocity => {
            let d = pf - p0 - v0 * tf;
            [p0, v0, 0.0, 2.5 * d / t3, -1.875 * d / t4, 0.375 * d / t5]
        }
    }
}

impl Piece {
    /// The segment of `motion` from `start` to position `end` in `tf` seconds.
    pub fn segment(motion: Motion, start: &InitialState, end: [f64; 3], tf: f64) -> Self {
        let coeffs = std::array::from_fn(|a| segment_coeffs(motion, start.pos[a], start.vel[a], end[a], tf));
        Self { duration: tf, coeffs }
    }

    /// The state at local time `tau` by Horner's rule (not range-checked: callers clamp).
    pub fn eval(&self, tau: f64) -> State {
        let mut s = State::default();
        for (a, c) in self.coeffs.iter().enumerate() {
            s.pos[a] = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))));
            s.vel[a] = c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * (4.0 * c[4] + tau * 5.0 * c[5])));
            s.acc[a] = 2.0 * c[2] + tau * (6.0 * c[3] + tau * (12.0 * c[4] + tau * 20.0 * c[5]));
            s.jerk[a] = 6.0 * c[3] + tau * (24.0 * c[4] + tau * 60.0 * c[5]);
        }
        s
    }

    /// The state at the end of the piece: the next piece's start.
    pub fn end_state(&self) -> InitialState {
        let s = self.eval(self.duration);
        InitialState { pos: s.pos, vel: s.vel }
    }
}

/// How far outside [0, T] (relative to T) a time may be and still be clamped onto it: sample
/// times computed as i·dt' land one rounding error past T, and that must not be an error.
pub(crate) const TIME_CLAMP_TOLERANCE: f64 = 1e-9;

#[derive(Serialize, Deserialize)]
struct TrajectoryRepr {
    pieces: Vec<Piece>,
}

/// A drone's trajectory: pieces played back to back from t = 0.
///
/// Serialises as `{ "pieces": [...] }`; deserialising validates the pieces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TrajectoryRepr", into = "TrajectoryRepr")]
pub struct Trajectory {
    pieces: Vec<Piece>,
    /// Global start time of each piece, plus the total duration at the end.
    starts: Vec<f64>,
}

impl TryFrom<TrajectoryRepr> for Trajectory {
    type Error = TrajectoryError;
    fn try_from(r: TrajectoryRepr) -> Result<Self, Self::Error> {
        Trajectory::new(r.pieces)
    }
}

impl From<Trajectory> for TrajectoryRepr {
    fn from(t: Trajectory) -> Self {
        TrajectoryRepr { pieces: t.pieces }
    }
}

impl Trajectory {
    /// Joins `pieces`; each must have a positive finite duration.
    ///
    /// Continuity between pieces is not checked: a decision vector whose velocities violate
    /// the consistency rows gives a velocity jump, and the trajectory shows it faithfully.
    pub fn new(pieces: Vec<Piece>) -> Result<Self, TrajectoryError> {
        if pieces.is_empty() {
            return Err(TrajectoryError::EmptyTrajectory);
        }
        let mut starts = Vec::with_capacity(pieces.len() + 1);
        let mut t = 0.0;
        starts.push(t);
        for (index, p) in pieces.iter().enumerate() {
            if !(p.duration.is_finite() && p.duration > 0.0) {
                return Err(TrajectoryError::InvalidPieceDuration {
                    index,
                    duration: p.duration,
                });
            }
            t += p.duration;
            starts.push(t);
        }
        Ok(Self { pieces, starts })
    }

    /// The pieces in time order.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// Total duration T.
    pub fn duration(&self) -> f64 {
        self.starts[self.pieces.len()]
    }

    /// The exact state at global time `t`.
    ///
    /// Times within `TIME_CLAMP_TOLERANCE·T` outside [0, T] are clamped onto it; farther ones
    /// are an error. At a junction the later piece is used.
    pub fn eval(&self, t: f64) -> Result<State, TrajectoryError> {
        let duration = self.duration();
        let slack = TIME_CLAMP_TOLERANCE * duration;
        if !(t >= -slack && t <= duration + slack) {
            return Err(TrajectoryError::TimeOutOfRange { t, duration });
        }
        let t = t.clamp(0.0, duration);
        // The last start ≤ t, but never past the last piece.
        let k = self.starts[1..self.pieces.len()].partition_point(|&s| s <= t);
        let tau = (t - self.starts[k]).min(self.pieces[k].duration);
        Ok(self.pieces[k].eval(tau))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_rejects_times_outside_and_clamps_rounding() {
        let p = Piece::segment(Motion::FreeVelocity, &InitialState::default(), [1.0, 2.0, 3.0], 1.0);
        let t = Trajectory::new(vec![p, p]).unwrap();
        assert_eq!(t.duration(), 2.0);
        assert!(matches!(t.eval(2.1), Err(TrajectoryError::TimeOutOfRange { .. })));
        assert!(matches!(t.eval(-0.1), Err(TrajectoryError::TimeOutOfRange { .. })));
        assert!(t.eval(f64::NAN).is_err());
        let end = t.eval(2.0 + 1e-12).unwrap();
        assert_eq!(end, p.eval(1.0));
        // At the junction the second piece (local time 0) is used.
        assert_eq!(t.eval(1.0).unwrap(), p.eval(0.0));
    }

    #[test]
    fn bad_pieces_are_errors() {
        assert_eq!(Trajectory::new(vec![]), Err(TrajectoryError::EmptyTrajectory));
        let mut p = Piece::segment(Motion::StopAndGo, &InitialState::default(), [1.0; 3], 1.0);
        p.duration = 0.0;
        assert!(matches!(
            Trajectory::new(vec![p]),
            Err(TrajectoryError::InvalidPieceDuration { .. })
        ));
        p.duration = f64::NAN;
        assert!(Trajectory::new(vec![p]).is_err());
    }
}
