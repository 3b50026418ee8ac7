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
pub enum TrajectoryError {
    #[error("{name} must be positive and finite, got {value}")]
    NonPositivePeriod { name: &'static str, value: f64 },

    #[error(
        "sample period {sample_period} s does not divide waypoint period {waypoint_period} s \
         (ratio {ratio})"
    )]
    SamplePeriodDoesNotDivide {
        waypoint_period: f64,
        sample_period: f64,
        ratio: f64,
    },

    #[error("a plan needs at least one segment (N = 0)")]
    NoSegments,

    /// A sample grid rule other than the three above (too many samples).
    #[error(transparent)]
    Grid(GridError),

    #[error("a plan needs at least one drone")]
    NoDrones,

    #[error("{what}: expected length {expected}, got {found}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },

    #[error("{what} {index} is out of range 1..={max}")]
    IndexOutOfRange {
        what: &'static str,
        index: usize,
        max: usize,
    },

    #[error("drone {drone} ({name}): {what} on axis {} must be positive and finite, got {value}",
            axis_name(*axis))]
    InvalidBound {
        drone: usize,
        name: String,
        axis: usize,
        what: &'static str,
        value: f64,
    },

    #[error("drone {drone} ({name}): initial velocity {value} m/s on axis {} exceeds the bound \
             {bound} m/s", axis_name(*axis))]
    InitialVelocityExceedsBound {
        drone: usize,
        name: String,
        axis: usize,
        value: f64,
        bound: f64,
    },

    #[error("drone {drone}: stop-and-go motion starts at rest, but the initial velocity on axis \
             {} is {value} m/s", axis_name(*axis))]
    NonZeroInitialVelocity { drone: usize, axis: usize, value: f64 },

    #[error("drone {drone}: the initial state is not finite")]
    NonFiniteInitialState { drone: usize },

    #[error("world box is empty or not finite on axis {}: [{lo}, {hi}]", axis_name(*axis))]
    InvalidWorld { axis: usize, lo: f64, hi: f64 },

    #[error("stop-and-go motion has no velocity variables to pin")]
    NoVelocityVariables,

    #[error("pinned value for drone {drone}, waypoint {k} is not finite")]
    NonFinitePin { drone: usize, k: usize },

    #[error("time {t} s is outside the trajectory [0, {duration}] s")]
    TimeOutOfRange { t: f64, duration: f64 },

    #[error("a trajectory needs at least one piece")]
    EmptyTrajectory,

    #[error("piece {index}: duration must be positive and finite, got {duration}")]
    InvalidPieceDuration { index: usize, duration: f64 },

    #[error("tolerance must be non-negative, got {0}")]
    InvalidTolerance(f64),
}
