//! Euclidean speed and acceleration bounds as second-order cones over the decision vector.
//!
//! The minimum-jerk generator drives the three axes of a piece with one scalar profile, so the
//! Euclidean norm of a piece's velocity or acceleration peaks where the profile does, and each
//! bound is *one exact* cone per segment (`docs/trajectories.md` §1 and §3 give the profiles,
//! §7 the cones):
//!
//! - **free velocity, speed**: v(t) = v_{k−1} + K₃(t)·Δ_k with K₃ non-decreasing from 0 to
//!   K₃(Tf) = 1.875/Tf, so v(t) runs along the straight segment from v_{k−1} to the end
//!   velocity v_k = K₃(Tf)(p_k − p_{k−1}) + (1 − Tf·K₃(Tf))·v_{k−1}. A norm ball is convex, so
//!   ‖v(t)‖ ≤ s̄ on the whole piece iff ‖v_k‖ ≤ s̄ (given ‖v_{k−1}‖ ≤ s̄, the previous segment's
//!   cone or the initial state). One cone per segment on the end velocity.
//! - **free velocity, acceleration**: a(t) = K₄(t)·Δ_k with 0 ≤ K₄ ≤ K₄(t'), so
//!   max_t ‖a(t)‖ = K₄(t')·‖Δ_k‖: the cone ‖Δ_k‖ ≤ ā_E / K₄(t').
//! - **stop-and-go**: v = Δ·S'(s)/Tf and a = Δ·S''(s)/Tf² with Δ = p_k − p_{k−1}, so
//!   ‖v‖ ≤ K₁*·‖Δ‖ and ‖a‖ ≤ K₂*·‖Δ‖ with equality at their peaks: one cone
//!   ‖Δ_k‖ ≤ min(s̄/K₁*, ā_E/K₂*).
//!
//! The cones are exact (neither conservative nor loose), unlike a bound on Bernstein control
//! points, which would only be sufficient. They sit next to the per-axis rows of
//! [`LinearConstraints`](super::LinearConstraints); a per-axis row that a cone implies
//! (v̄_a ≥ s̄) is not built there.

use super::constants::FeasibilityConstants;
use super::error::TrajectoryError;
use super::layout::Layout;
use super::spline::InitialState;
use crate::mission::{DroneInfo, MissionInfo, Motion};

/// Which bound a cone enforces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ConeKind {
    /// Free velocity: ‖end velocity of segment k‖ ≤ speed.
    Speed,
    /// Free velocity: ‖Δ_k‖ ≤ accel / K₄(t').
    Acceleration,
    /// Stop-and-go: ‖p_k − p_{k−1}‖ ≤ min(speed/K₁*, accel/K₂*).
    Step,
}

impl ConeKind {
    /// The bound's name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            ConeKind::Speed => "Euclidean speed bound",
            ConeKind::Acceleration => "Euclidean acceleration bound",
            ConeKind::Step => "Euclidean step bound",
        }
    }
}

/// One affine component a·x + c of a cone's vector.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConeRow {
    /// Columns of x.
    pub cols: Vec<usize>,
    /// Their coefficients.
    pub vals: Vec<f64>,
    /// The constant term (from the initial state).
    pub constant: f64,
}

impl ConeRow {
    /// a·x + c.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant + self.cols.iter().zip(&self.vals).map(|(&c, &v)| v * x[c]).sum::<f64>()
    }
    fn add(&mut self, layout_col: Option<usize>, data: f64, coef: f64) {
        match layout_col {
            Some(c) => {
                self.cols.push(c);
                self.vals.push(coef);
            }
            None => self.constant += coef * data,
        }
    }
}

/// ‖(r₀·x, r₁·x, r₂·x)‖₂ ≤ bound for the rows r₀, r₁, r₂: the x, y and z components of one
/// vector.
#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    /// Which bound it enforces.
    pub kind: ConeKind,
    /// The drone's index.
    pub drone: usize,
    /// Segment k, 1 … N.
    pub k: usize,
    /// The radius of the ball the vector stays in.
    pub bound: f64,
    /// The vector's x, y and z components.
    pub rows: [ConeRow; 3],
}

impl Cone {
    /// The norm of the cone's vector at `x`.
    pub fn norm(&self, x: &[f64]) -> f64 {
        self.rows.iter().map(|r| r.eval(x).powi(2)).sum::<f64>().sqrt()
    }
}

impl std::fmt::Display for Cone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "drone {}: {} of segment {}", self.drone, self.kind.name(), self.k)
    }
}

/// Every cone of a fleet.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConeConstraints {
    cones: Vec<Cone>,
}

/// The Euclidean step bound of stop-and-go from optional speed and acceleration bounds.
fn step_bound(c: &FeasibilityConstants, speed: Option<f64>, accel: Option<f64>) -> f64 {
    let v = speed.map_or(f64::INFINITY, |s| s / c.k1_star);
    let a = accel.map_or(f64::INFINITY, |s| s / c.k2_star);
    v.min(a)
}

impl ConeConstraints {
    /// The cones of every drone with a Euclidean bound, from initial states `init`.
    pub fn new(layout: &Layout, drones: &[DroneInfo], init: &[InitialState]) -> Result<Self, TrajectoryError> {
        super::layout::expect_len("drones", layout.drones(), drones.len())?;
        layout.check_init(init)?;
        let c = FeasibilityConstants::new(layout.waypoint_period());
        let tf = layout.waypoint_period();
        let free = layout.motion() == Motion::FreeVelocity;
        let mut cones = Vec::new();
        for (d, drone) in drones.iter().enumerate() {
            for (what, v) in [("speed", drone.speed), ("accel", drone.accel)] {
                if let Some(v) = v
                    && !(v.is_finite() && v > 0.0)
                {
                    return Err(TrajectoryError::InvalidNormBound {
                        drone: d,
                        name: drone.name.clone(),
                        what,
                        value: v,
                    });
                }
            }
            if let Some(s) = drone.speed {
                let v0 = init[d].vel;
                let norm = (v0[0] * v0[0] + v0[1] * v0[1] + v0[2] * v0[2]).sqrt();
                if free && norm > s * (1.0 + 1e-12) {
                    return Err(TrajectoryError::InitialSpeedExceedsBound {
                        drone: d,
                        name: drone.name.clone(),
                        value: norm,
                        bound: s,
                    });
                }
            }
            let p = |k: usize, a: usize| if k == 0 { None } else { Some(layout.pos(d, k, a)) };
            let v = |k: usize, a: usize| if k == 0 { None } else { layout.vel(d, k, a) };
            let p0 = init[d].pos;
            let v0 = if free { init[d].vel } else { [0.0; 3] };
            let mut push = |kind, k, bound, build: &dyn Fn(&mut ConeRow, usize)| {
                let rows = std::array::from_fn(|a| {
                    let mut r = ConeRow::default();
                    build(&mut r, a);
                    r
                });
                cones.push(Cone {
                    kind,
                    drone: d,
                    k,
                    bound,
                    rows,
                });
            };
            for k in 1..=layout.segments() {
                if free {
                    if let Some(s) = drone.speed {
                        push(ConeKind::Speed, k, s, &|r, a| {
                            r.add(p(k, a), 0.0, c.k3_end);
                            r.add(p(k - 1, a), p0[a], -c.k3_end);
                            r.add(v(k - 1, a), v0[a], c.v0_end_gain);
                        });
                    }
                    if let Some(acc) = drone.accel {
                        push(ConeKind::Acceleration, k, c.free_velocity_deviation(acc), &|r, a| {
                            r.add(p(k, a), 0.0, 1.0);
                            r.add(p(k - 1, a), p0[a], -1.0);
                            r.add(v(k - 1, a), v0[a], -tf);
                        });
                    }
                } else if drone.couples_axes() {
                    push(ConeKind::Step, k, step_bound(&c, drone.speed, drone.accel), &|r, a| {
                        r.add(p(k, a), 0.0, 1.0);
                        r.add(p(k - 1, a), p0[a], -1.0);
                    });
                }
            }
        }
        Ok(Self { cones })
    }

    /// The cones of a mission's drones.
    pub fn from_mission(info: &MissionInfo, init: &[InitialState]) -> Result<Self, TrajectoryError> {
        Self::new(&Layout::from_mission(info)?, &info.drones, init)
    }

    /// The cones of segments after `k` only (a shrinking-horizon re-plan's).
    pub fn after(&self, k: usize) -> Self {
        Self {
            cones: self.cones.iter().filter(|c| c.k > k).cloned().collect(),
        }
    }

    /// Every cone, by drone and segment.
    pub fn cones(&self) -> &[Cone] {
        &self.cones
    }
    /// How many cones there are.
    pub fn len(&self) -> usize {
        self.cones.len()
    }
    /// Whether no drone has a Euclidean bound.
    pub fn is_empty(&self) -> bool {
        self.cones.is_empty()
    }

    /// The cones `x` violates by more than `tol` (in the bound's unit), with the amount.
    pub fn check(&self, x: &[f64], tol: f64) -> Vec<(usize, f64)> {
        self.cones
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                let over = c.norm(x) - c.bound;
                (over > tol || over.is_nan()).then_some((i, over))
            })
            .collect()
    }
}

/// Whether the per-axis bound `per_axis` is implied by the Euclidean `norm` (|w_a| ≤ ‖w‖).
pub(crate) fn implied(per_axis: f64, norm: Option<f64>) -> bool {
    norm.is_some_and(|n| per_axis >= n)
}

/// Whether stop-and-go's per-axis step σ_a is implied by the drone's Euclidean step cone.
pub(crate) fn step_implied(c: &FeasibilityConstants, drone: &DroneInfo, per_axis_step: f64) -> bool {
    drone.couples_axes() && per_axis_step >= step_bound(c, drone.speed, drone.accel)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::SplineMap;

    /// The largest ‖v‖ and ‖a‖ of each piece on a dense grid against the cones' values: equal,
    /// so the cones are exact, not merely sufficient.
    #[test]
    fn cones_are_the_exact_maxima_of_speed_and_acceleration() {
        let tf = 0.8;
        let c = FeasibilityConstants::new(tf);
        let pts = [[0.5, 0.1, 1.2], [0.2, 0.7, 0.9], [-0.4, 0.6, 1.1], [-0.3, 0.0, 1.0]];
        for motion in [Motion::FreeVelocity, Motion::StopAndGo] {
            let free = motion == Motion::FreeVelocity;
            let layout = Layout::new(1, pts.len(), motion, tf, 0.05).unwrap();
            let drone = DroneInfo::new("d", [9.0; 3], [9.0; 3])
                .with_speed(Some(1.0))
                .with_accel(Some(2.0));
            let v0 = if free { [0.3, -0.2, 0.1] } else { [0.0; 3] };
            let init = [InitialState {
                pos: [0.1, -0.2, 1.0],
                vel: v0,
            }];
            let mut x = vec![0.0; layout.len()];
            let (mut pp, mut vp) = (init[0].pos, v0);
            for (k, p) in pts.iter().enumerate() {
                for a in 0..3 {
                    x[layout.pos(0, k + 1, a)] = p[a];
                    if free {
                        // Velocities from the consistency recursion, so that the pieces join.
                        vp[a] = c.k3_end * (p[a] - pp[a]) + c.v0_end_gain * vp[a];
                        x[layout.vel(0, k + 1, a).unwrap()] = vp[a];
                    }
                }
                pp = *p;
            }
            let cones = ConeConstraints::new(&layout, &[drone], &init).unwrap();
            assert_eq!(cones.len(), if free { 2 * pts.len() } else { pts.len() });
            let traj = &SplineMap::new(layout).trajectories(&x, &init).unwrap()[0];
            let norm = |v: [f64; 3]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
            let of = |kind: ConeKind, k: usize| {
                cones
                    .cones()
                    .iter()
                    .find(|cn| cn.kind == kind && cn.k == k)
                    .map(|cn| cn.norm(&x))
            };
            for k in 1..=pts.len() {
                let t0 = (k - 1) as f64 * tf;
                let (mut vm, mut am) = (0.0f64, 0.0f64);
                for i in 0..=8000 {
                    let s = traj.eval(t0 + tf * i as f64 / 8000.0).unwrap();
                    vm = vm.max(norm(s.vel));
                    am = am.max(norm(s.acc));
                }
                let (v_peak, a_peak) = if free {
                    let start = if k == 1 {
                        norm(v0)
                    } else {
                        of(ConeKind::Speed, k - 1).unwrap()
                    };
                    (
                        start.max(of(ConeKind::Speed, k).unwrap()),
                        of(ConeKind::Acceleration, k).unwrap() * c.k4_star,
                    )
                } else {
                    let step = of(ConeKind::Step, k).unwrap();
                    (step * c.k1_star, step * c.k2_star)
                };
                assert!(
                    (v_peak - vm).abs() < 1e-6,
                    "{motion:?} segment {k}: speed {v_peak} vs {vm}"
                );
                assert!(
                    (a_peak - am).abs() < 1e-6,
                    "{motion:?} segment {k}: accel {a_peak} vs {am}"
                );
            }
        }
    }

    #[test]
    fn an_initial_speed_over_the_bound_is_refused() {
        let layout = Layout::new(1, 2, Motion::FreeVelocity, 1.0, 0.1).unwrap();
        let drone = DroneInfo::new("d", [1.0; 3], [2.0; 3]).with_speed(Some(1.0));
        // 0.8 m/s per axis is inside the per-axis bound but 1.39 m/s in norm.
        let init = [InitialState {
            pos: [0.0; 3],
            vel: [0.8, 0.8, 0.8],
        }];
        assert!(matches!(
            ConeConstraints::new(&layout, &[drone], &init),
            Err(TrajectoryError::InitialSpeedExceedsBound { .. })
        ));
    }
}
