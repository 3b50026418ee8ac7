//! The one error type of the trajectory module.

use crate::mission::GridError;
use thiserror::Error;

/// Name of an axis index in messages.
pub(crate) fn axis_name(axis: usize) -> &'static str {
    match axis {
        0 => "x",
        1 => "y",
        2 => "z",
        _ => "?",
    }
}

/// The grid's errors keep the variants layouts reported before [`crate::mission::SampleGrid`]
/// existed where there is one.
impl From<GridError> for TrajectoryError {
    fn from(e: GridError) -> TrajectoryError {
        match e {
            GridError::NonPositive { name, value } => TrajectoryError::NonPositivePeriod { name, value },
            GridError::SamplePeriodDoesNotDivide {
                waypoint_period,
                sample_period,
                ratio,
            } => TrajectoryError::SamplePeriodDoesNotDivide {
                waypoint_period,
                sample_period,
                ratio,
            },
            GridError::NoSegments { .. } => TrajectoryError::NoSegments,
            other => TrajectoryError::Grid(other),
        }
    }
}

/// Everything that can go wrong when building layouts, maps, constraints or trajectories.
///
/// Bad input always surfaces as one of these; no function of the module panics on data.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// A waypoint or sample period that is zero, negative or not finite.
    #[error("{name} must be positive and finite, got {value}")]
    NonPositivePeriod {
        /// Which period.
        name: &'static str,
        /// Its value, seconds.
        value: f64,
    },

    #[error(
        "sample period {sample_period} s does not divide waypoint period {waypoint_period} s \
         (ratio {ratio})"
    )]
    /// The sample period is not an integer fraction of the waypoint period.
    SamplePeriodDoesNotDivide {
        /// Tf, seconds.
        waypoint_period: f64,
        /// dt', seconds.
        sample_period: f64,
        /// Tf / dt'.
        ratio: f64,
    },

    /// A plan of zero segments.
    #[error("a plan needs at least one segment (N = 0)")]
    NoSegments,

    /// A sample grid rule other than the three above (too many samples).
    #[error(transparent)]
    Grid(GridError),

    /// A plan for no drones.
    #[error("a plan needs at least one drone")]
    NoDrones,

    /// An array whose length does not match the layout.
    #[error("{what}: expected length {expected}, got {found}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// The length the layout needs.
        expected: usize,
        /// The length given.
        found: usize,
    },

    /// A 1-based index (waypoint, segment) past the end.
    #[error("{what} {index} is out of range 1..={max}")]
    IndexOutOfRange {
        /// What is indexed.
        what: &'static str,
        /// The index given.
        index: usize,
        /// The largest valid index.
        max: usize,
    },

    #[error("drone {drone} ({name}): {what} on axis {} must be positive and finite, got {value}",
            axis_name(*axis))]
    /// A speed or acceleration bound that is not positive and finite.
    InvalidBound {
        /// Drone index.
        drone: usize,
        /// Drone name.
        name: String,
        /// Axis, 0 = x.
        axis: usize,
        /// Which bound.
        what: &'static str,
        /// Its value.
        value: f64,
    },

    #[error("drone {drone} ({name}): initial velocity {value} m/s on axis {} exceeds the bound \
             {bound} m/s", axis_name(*axis))]
    /// The initial speed on an axis is above the drone's speed bound.
    InitialVelocityExceedsBound {
        /// Drone index.
        drone: usize,
        /// Drone name.
        name: String,
        /// Axis, 0 = x.
        axis: usize,
        /// Initial velocity, m/s.
        value: f64,
        /// Speed bound, m/s.
        bound: f64,
    },

    #[error("drone {drone} ({name}): the Euclidean {what} bound must be positive and finite, got {value}")]
    /// A Euclidean `speed` or `accel` bound that is not positive and finite.
    InvalidNormBound {
        /// Drone index.
        drone: usize,
        /// Drone name.
        name: String,
        /// Which bound (`speed` or `accel`).
        what: &'static str,
        /// Its value.
        value: f64,
    },

    #[error("drone {drone} ({name}): initial speed {value} m/s exceeds the Euclidean speed bound {bound} m/s")]
    /// The norm of the initial velocity is above the drone's Euclidean speed bound.
    InitialSpeedExceedsBound {
        /// Drone index.
        drone: usize,
        /// Drone name.
        name: String,
        /// ‖v₀‖, m/s.
        value: f64,
        /// Speed bound, m/s.
        bound: f64,
    },

    #[error(
        "drone {drone} ({name}) flies at altitude {altitude} m, but its start is at z = {z} m \
         (or it starts with a vertical velocity of {vz} m/s)"
    )]
    /// A planar drone whose initial state is off its altitude or moves vertically.
    StartOffAltitude {
        /// Drone index.
        drone: usize,
        /// Drone name.
        name: String,
        /// The drone's altitude, m.
        altitude: f64,
        /// The start's z, m.
        z: f64,
        /// The start's vertical velocity, m/s.
        vz: f64,
    },

    #[error("drone {drone}: stop-and-go motion starts at rest, but the initial velocity on axis \
             {} is {value} m/s", axis_name(*axis))]
    /// Stop-and-go motion with a non-zero initial velocity.
    NonZeroInitialVelocity {
        /// Drone index.
        drone: usize,
        /// Axis, 0 = x.
        axis: usize,
        /// Initial velocity, m/s.
        value: f64,
    },

    /// An initial position or velocity that is NaN or infinite.
    #[error("drone {drone}: the initial state is not finite")]
    NonFiniteInitialState {
        /// Drone index.
        drone: usize,
    },

    /// A world box that is empty or not finite on an axis.
    #[error("world box is empty or not finite on axis {}: [{lo}, {hi}]", axis_name(*axis))]
    InvalidWorld {
        /// Axis, 0 = x.
        axis: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },

    /// Pinning velocities of a stop-and-go plan, which has none.
    #[error("stop-and-go motion has no velocity variables to pin")]
    NoVelocityVariables,

    /// A pinned waypoint value that is NaN or infinite.
    #[error("pinned value for drone {drone}, waypoint {k} is not finite")]
    NonFinitePin {
        /// Drone index.
        drone: usize,
        /// Waypoint index.
        k: usize,
    },

    /// Evaluating a trajectory outside its time span.
    #[error("time {t} s is outside the trajectory [0, {duration}] s")]
    TimeOutOfRange {
        /// The time asked for, seconds.
        t: f64,
        /// The trajectory's length, seconds.
        duration: f64,
    },

    /// A trajectory of no pieces.
    #[error("a trajectory needs at least one piece")]
    EmptyTrajectory,

    /// A piece whose duration is not positive and finite.
    #[error("piece {index}: duration must be positive and finite, got {duration}")]
    InvalidPieceDuration {
        /// Piece index.
        index: usize,
        /// Its duration, seconds.
        duration: f64,
    },

    /// A negative feasibility tolerance.
    #[error("tolerance must be non-negative, got {0}")]
    InvalidTolerance(f64),
}
