//! `stlc-runtime`: what generated mission code and planners link against.
//!
//! - [`kernels`]: the one copy of evaluation arithmetic (smooth min/max, weights, the
//!   Until/Release prefix, norms, window clipping), called by generated code and the compiler's
//!   reference evaluator alike;
//! - [`spec`]: the [`Specification`](spec::Specification) trait that generated code and the
//!   compiler's reference evaluator implement;
//! - [`mission`]: plain data about a mission (drones, bounds, grid, smoothing);
//! - [`trajectory`]: minimum-jerk splines, dynamic feasibility rows, and the linear map L from
//!   waypoints to samples.

mod include;
pub mod kernels;
pub mod mission;
#[cfg(feature = "planner")]
pub mod optimize;
pub mod spec;
pub mod trace;
pub mod trajectory;
