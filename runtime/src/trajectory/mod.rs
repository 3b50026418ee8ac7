//! Minimum-jerk splines, feasibility (Theorems 4.1/4.2) and the waypoint-to-sample map L.
//!
//! The equations are those of `docs/trajectories.md`, which corrects the paper's eqs. (4), (6),
//! (7c) and (8) (its §10 lists every departure from the printed equations).
//!
//! # Decision layout
//!
//! One vector `x` for the whole fleet, in drone-major blocks so that L and the constraint
//! matrix are block-diagonal across drones. Within drone d's block (waypoints k = 1 … N, each
//! xyz-minor):
//!
//! - **free velocity**: `p_1 … p_N` then `v_1 … v_N`, 6N entries:
//!   `p_k[a]` at `d·6N + 3(k−1) + a`, `v_k[a]` at `d·6N + 3N + 3(k−1) + a`;
//! - **stop-and-go**: `p_1 … p_N`, 3N entries: `p_k[a]` at `d·3N + 3(k−1) + a`
//!   (waypoint velocities are zero and not variables).
//!
//! The initial state (p₀, v₀) of each drone is data ([`InitialState`]), never a variable, so
//! the samples are affine in `x`: `samples = L·x + offset(p₀, v₀)`. [`Layout`] computes the
//! indices; past waypoints in shrinking-horizon replanning are fixed by
//! [`LinearConstraints::pin`] rather than removed, so the vector keeps its size.
//!
//! # Samples
//!
//! N·H + 1 samples per drone at t = i·dt', i = 0 … N·H, H = Tf/dt'; sample 0 is the initial
//! state. Output slices follow [`crate::spec::SampleLayout`]: `(drone·samples + i)·3 + axis`.
//!
//! # Pieces
//!
//! Segment k of a drone is one quintic [`Piece`] in local time, the form the Crazyflie
//! exporter uploads. [`SplineMap::trajectories`] builds them from the same `x` that L reads.

mod cones;
mod constants;
pub mod cost;
mod error;
mod feasibility;
mod layout;
mod map;
mod spline;

pub use cones::{Cone, ConeConstraints, ConeKind, ConeRow};
pub use constants::{FeasibilityConstants, Poly};
pub use error::TrajectoryError;
pub use feasibility::{FeasibilityOptions, LinearConstraints, Row, RowInfo, RowKind, Violation};
pub use layout::Layout;
pub use map::SplineMap;
pub use spline::{InitialState, Piece, State, Trajectory};
