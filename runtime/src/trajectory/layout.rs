//! Where each waypoint quantity lives in the decision vector, on a given sampling grid.

use super::error::TrajectoryError;
use crate::mission::{MissionInfo, Motion, SampleGrid};
use crate::spec::SampleLayout;

/// The decision layout and sampling grid of a plan (see the module docs for the ordering).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    drones: usize,
    motion: Motion,
    grid: SampleGrid,
}

impl Layout {
    /// A layout for `drones` drones, `segments` = N segments of `waypoint_period` = Tf seconds,
    /// sampled every `sample_period` = dt' seconds; the grid must satisfy
    /// [`SampleGrid::new`]'s rules (dt' divides Tf, …).
    pub fn new(
        drones: usize,
        segments: usize,
        motion: Motion,
        waypoint_period: f64,
        sample_period: f64,
    ) -> Result<Self, TrajectoryError> {
        let grid = SampleGrid::new(waypoint_period, sample_period, segments as f64 * waypoint_period)?;
        Self::from_grid(drones, motion, grid)
    }

    /// A layout for `drones` drones on a grid that is valid by construction.
    pub(crate) fn from_grid(drones: usize, motion: Motion, grid: SampleGrid) -> Result<Self, TrajectoryError> {
        if drones == 0 {
            return Err(TrajectoryError::NoDrones);
        }
        Ok(Self { drones, motion, grid })
    }

    /// The layout of a mission's plan.
    pub fn from_mission(info: &MissionInfo) -> Result<Self, TrajectoryError> {
        Self::from_grid(info.drones.len(), info.motion, info.grid)
    }

    /// Number of drones.
    pub fn drones(&self) -> usize {
        self.drones
    }
    /// N, segments per drone; waypoints are k = 1 … N.
    pub fn segments(&self) -> usize {
        self.grid.segments()
    }
    /// Stop-and-go or free velocity.
    pub fn motion(&self) -> Motion {
        self.motion
    }
    /// The sampling grid.
    pub fn grid(&self) -> &SampleGrid {
        &self.grid
    }
    /// Tf, seconds.
    pub fn waypoint_period(&self) -> f64 {
        self.grid.waypoint_period()
    }
    /// dt', seconds, as given.
    pub fn sample_period(&self) -> f64 {
        self.grid.sample_period()
    }
    /// H = Tf/dt', samples per segment.
    pub fn samples_per_segment(&self) -> usize {
        self.grid.samples_per_segment()
    }
    /// N·H + 1, samples per drone with t = 0 included.
    pub fn samples(&self) -> usize {
        self.grid.samples()
    }
    /// N·Tf.
    pub fn horizon(&self) -> f64 {
        self.grid.horizon()
    }
    /// The sample layout the specification reads.
    pub fn sample_layout(&self) -> SampleLayout {
        SampleLayout {
            drones: self.drones,
            samples: self.samples(),
        }
    }

    /// Variables per waypoint: 3 (positions) or 6 (positions and velocities).
    pub(crate) fn per_waypoint(&self) -> usize {
        match self.motion {
            Motion::StopAndGo => 3,
            Motion::FreeVelocity => 6,
        }
    }
    /// Variables per drone block.
    pub(crate) fn per_drone(&self) -> usize {
        self.per_waypoint() * self.segments()
    }
    /// Length of the decision vector.
    pub fn len(&self) -> usize {
        self.drones * self.per_drone()
    }
    /// Never true: a layout has at least one drone and one segment.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of `p_k[axis]` of `drone`, k = 1 … N.
    ///
    /// # Panics
    /// If an index is out of range, like slice indexing.
    #[inline]
    pub fn pos(&self, drone: usize, k: usize, axis: usize) -> usize {
        self.check(drone, k, axis);
        drone * self.per_drone() + (k - 1) * 3 + axis
    }

    /// Index of `v_k[axis]` of `drone`, k = 1 … N; `None` for stop-and-go, whose waypoint
    /// velocities are zero and not variables.
    ///
    /// # Panics
    /// If an index is out of range, like slice indexing.
    #[inline]
    pub fn vel(&self, drone: usize, k: usize, axis: usize) -> Option<usize> {
        self.check(drone, k, axis);
        match self.motion {
            Motion::StopAndGo => None,
            Motion::FreeVelocity => Some(drone * self.per_drone() + (self.segments() + k - 1) * 3 + axis),
        }
    }

    #[inline]
    fn check(&self, drone: usize, k: usize, axis: usize) {
        assert!(
            drone < self.drones && (1..=self.segments()).contains(&k) && axis < 3,
            "waypoint index out of range: drone {drone} of {}, k = {k} of 1..={}, axis {axis}",
            self.drones,
            self.segments()
        );
    }

    /// The length check every entry point does on a decision vector.
    pub(crate) fn check_x(&self, found: usize) -> Result<(), TrajectoryError> {
        expect_len("decision vector", self.len(), found)
    }

    /// The check on initial states: one per drone, finite.
    pub(crate) fn check_init(&self, init: &[super::InitialState]) -> Result<(), TrajectoryError> {
        expect_len("initial states", self.drones, init.len())?;
        for (drone, s) in init.iter().enumerate() {
            if !s.pos.iter().chain(&s.vel).all(|v| v.is_finite()) {
                return Err(TrajectoryError::NonFiniteInitialState { drone });
            }
        }
        Ok(())
    }
}

pub(crate) fn expect_len(what: &'static str, expected: usize, found: usize) -> Result<(), TrajectoryError> {
    if expected == found {
        Ok(())
    } else {
        Err(TrajectoryError::LengthMismatch { what, expected, found })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_are_drone_major_positions_then_velocities() {
        let l = Layout::new(2, 3, Motion::FreeVelocity, 1.0, 0.05).unwrap();
        assert_eq!(l.samples_per_segment(), 20);
        assert_eq!(l.samples(), 61);
        assert_eq!(l.len(), 36);
        assert_eq!(l.pos(0, 1, 0), 0);
        assert_eq!(l.pos(0, 3, 2), 8);
        assert_eq!(l.vel(0, 1, 0), Some(9));
        assert_eq!(l.vel(0, 3, 2), Some(17));
        assert_eq!(l.pos(1, 1, 0), 18);
        assert_eq!(l.vel(1, 3, 2), Some(35));
        let s = Layout::new(2, 3, Motion::StopAndGo, 1.0, 0.05).unwrap();
        assert_eq!(s.len(), 18);
        assert_eq!(s.pos(1, 2, 1), 13);
        assert_eq!(s.vel(1, 2, 1), None);
    }

    #[test]
    fn all_indices_are_distinct_and_cover_the_vector() {
        for motion in [Motion::StopAndGo, Motion::FreeVelocity] {
            let l = Layout::new(3, 4, motion, 0.5, 0.1).unwrap();
            let mut seen = vec![false; l.len()];
            for d in 0..3 {
                for k in 1..=4 {
                    for a in 0..3 {
                        for i in [Some(l.pos(d, k, a)), l.vel(d, k, a)].into_iter().flatten() {
                            assert!(!seen[i]);
                            seen[i] = true;
                        }
                    }
                }
            }
            assert!(seen.iter().all(|&s| s));
        }
    }
}
