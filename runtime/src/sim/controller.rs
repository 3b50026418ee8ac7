//! The geometric tracking controller of Lee, Leok & McClamroch (2010) in the form Mellinger
//! & Kumar (2011) use on the Crazyflie: a position loop that asks for a thrust vector, and an
//! attitude loop on SO(3) that turns the attitude error into body-rate commands for the
//! onboard rate loop.
//!
//! Position loop (per unit mass): a_cmd = a_d + g e₃ + K_p (p_d − p) + K_v (v_d − v) +
//! K_i ∫(p_d − p). The thrust is a_cmd projected on the current body z axis; the desired
//! attitude R_d has z_d = a_cmd/‖a_cmd‖ and yaw 0 (x_d in the plane of z_d and e₁).
//!
//! Attitude loop: e_R = ½ (R_dᵀR − RᵀR_d)^∨ and ω_cmd = ω_d − K_R e_R, with ω_d the setpoint's
//! body-rate feed-forward (differential flatness of the setpoint's jerk).
//!
//! Why this controller and not the paper's MPC: it is what flies the exported plans. The
//! Crazyflie's onboard Lee and Mellinger controllers are this geometric law, and both the
//! `hl` upload and the full-state stream feed it (position, velocity, acceleration and rate
//! feed-forward); the paper's MPC ran off board, in a ROS loop that stlc's exports do not use.
//! The position gains default to the firmware's Lee controller defaults (K_p = 7 s⁻²,
//! K_v = 4 s⁻¹ per axis, no integral term).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::crazyflie::script::GRAVITY;

/// Gains, per unit mass.
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    /// Position gain, s⁻².
    pub(crate) kp: [f64; 3],
    /// Velocity gain, s⁻¹.
    pub(crate) kv: [f64; 3],
    /// Integral gain, s⁻³ (0: off).
    pub(crate) ki: [f64; 3],
    /// Bound of each integral state, m·s.
    pub(crate) integral_limit: f64,
    /// Attitude gain, 1/s (rad/s of rate per rad of error).
    pub(crate) kr: [f64; 3],
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            kp: [7.0; 3],
            kv: [4.0; 3],
            ki: [0.0; 3],
            integral_limit: 2.0,
            kr: [30.0, 30.0, 10.0],
        }
    }
}

/// What the controller tracks: the commander's setpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Reference {
    pub(crate) pos: Vector3<f64>,
    pub(crate) vel: Vector3<f64>,
    /// Gravity excluded.
    pub(crate) acc: Vector3<f64>,
    /// Body-rate feed-forward, rad/s.
    pub(crate) rates: Vector3<f64>,
}

/// The controller's state (its integral).
#[derive(Clone, Debug, Default)]
pub(crate) struct Controller {
    integral: Vector3<f64>,
}

fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

impl Controller {
    /// Thrust per unit mass and body-rate command for the estimated state, every `dt` seconds.
    pub(crate) fn update(
        &mut self,
        gains: &Gains,
        reference: &Reference,
        pos: Vector3<f64>,
        vel: Vector3<f64>,
        attitude: &UnitQuaternion<f64>,
        dt: f64,
    ) -> (f64, Vector3<f64>) {
        let kp = Vector3::from(gains.kp);
        let kv = Vector3::from(gains.kv);
        let ki = Vector3::from(gains.ki);
        let e_p = reference.pos - pos;
        let e_v = reference.vel - vel;
        self.integral = (self.integral + e_p * dt).map(|c| c.clamp(-gains.integral_limit, gains.integral_limit));
        let a_cmd = reference.acc
            + Vector3::z() * GRAVITY
            + kp.component_mul(&e_p)
            + kv.component_mul(&e_v)
            + ki.component_mul(&self.integral);
        let r = attitude.to_rotation_matrix();
        let thrust = a_cmd.dot(&(r * Vector3::z()));
        let z_d = if a_cmd.norm() > 1e-6 {
            a_cmd.normalize()
        } else {
            Vector3::z()
        };
        let y_d = z_d.cross(&Vector3::x());
        let y_d = if y_d.norm() > 1e-6 {
            y_d.normalize()
        } else {
            Vector3::y()
        };
        let x_d = y_d.cross(&z_d);
        let r_d = Matrix3::from_columns(&[x_d, y_d, z_d]);
        let rm = *r.matrix();
        let e_r = 0.5 * vee(&(r_d.transpose() * rm - rm.transpose() * r_d));
        let rates = reference.rates - Vector3::from(gains.kr).component_mul(&e_r);
        (thrust, rates)
    }
}
