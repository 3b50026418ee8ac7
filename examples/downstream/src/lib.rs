//! A downstream crate: two missions compiled at build time by `stlc::build` (see `build.rs`),
//! used here through the runtime's `Specification` trait with no other dependency.

#![forbid(unsafe_code)]

stlc_runtime::include_mission!("reach_avoid_small");
stlc_runtime::include_mission!("patrol_pair");

pub use patrol_pair::Mission as PatrolPair;
pub use reach_avoid_small::Mission as ReachAvoid;
