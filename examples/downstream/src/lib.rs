//! A downstream crate: four missions compiled at build time by `stlc::build` (see `build.rs`),
//! used here through the runtime's `Specification` trait with no other dependency.

#![forbid(unsafe_code)]

stlc_runtime::include_mission!("reach_avoid_small");
stlc_runtime::include_mission!("patrol_pair");
stlc_runtime::include_mission!("arena_visit");
stlc_runtime::include_mission!("planar_pair");

pub use arena_visit::Mission as ArenaVisit;
pub use patrol_pair::Mission as PatrolPair;
pub use planar_pair::Mission as PlanarPair;
pub use reach_avoid_small::Mission as ReachAvoid;
