// Public items say what they are, and every type a public signature mentions can be named.
#![deny(missing_docs, unnameable_types)]
//! `stlc-runtime`: what generated mission code and planners link against.
//!
//! - [`kernels`]: the one copy of evaluation arithmetic (smooth min/max, weights, the
//!   Until/Release prefix, norms, window clipping), called by generated code and the compiler's
//!   reference evaluator alike;
//! - [`spec`]: the [`Specification`](spec::Specification) trait that generated code and the
//!   compiler's reference evaluator implement;
//! - [`mission`]: plain data about a mission (drones, bounds, grid, smoothing);
//! - [`structure`]: the formula's task tree (reach, hold, avoid, order, alternatives) for the
//!   planner's initialiser;
//! - [`plan`]: the plan file format (`PLAN.json`), read back with validation;
//! - [`trajectory`]: minimum-jerk splines, dynamic feasibility rows, and the linear map L from
//!   waypoints to samples;
//! - [`crazyflie`]: the Crazyflie command stream (byte-exact encoders and decoders, trajectory
//!   memory images, flight scripts, Crazyswarm CSV);
//! - `sim` (feature `sim`): a quadrotor flight simulator that flies plans through those
//!   commands;
//! - `live` (feature `crazyflie`): live flight through crazyflie-lib.

pub mod crazyflie;
mod include;
pub mod kernels;
#[cfg(feature = "crazyflie")]
pub mod live;
pub mod mission;
#[cfg(feature = "planner")]
pub mod optimize;
pub mod plan;
#[cfg(feature = "sim")]
pub mod sim;
pub mod spec;
pub mod structure;
pub mod trace;
pub mod trajectory;
