//! The quadrotor of the paper's eq. (17), with the actuators a real airframe has.
//!
//! Eq. (17) with z up: p̈ = R e₃ h − g e₃, Ṙ = R [ω]×, where h is the collective thrust per unit
//! mass along the body z axis and ω the body rates. (The paper prints `+ [0, 0, 9.81]'`,
//! which holds for a z-down frame; with z up, as in every stlc mission, gravity is −g e₃.)
//! The inputs are not instantaneous on a real Crazyflie: the onboard rate loop and the motors
//! answer with first-order lags `rate_lag` and `thrust_lag`. Wind adds linear drag toward
//! the air velocity (eq. (17) has no drag term, so without wind there is none). Integration is semi-implicit Euler with an exact rotation update
//! (exponential map of ω dt), at the physics rate.

use nalgebra::{UnitQuaternion, Vector3};

use crate::crazyflie::script::GRAVITY;

/// Airframe parameters of the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Airframe {
    /// Time constant of the body-rate response, s.
    pub(crate) rate_lag: f64,
    /// Time constant of the thrust response, s.
    pub(crate) thrust_lag: f64,
    /// Largest thrust per unit mass, m/s² (a Crazyflie 2.1 lifts about twice its weight).
    pub(crate) max_thrust: f64,
    /// Largest body rate the rate loop follows, rad/s.
    pub(crate) max_rate: f64,
}

impl Default for Airframe {
    fn default() -> Self {
        Self {
            rate_lag: 0.01,
            thrust_lag: 0.02,
            max_thrust: 2.0 * GRAVITY,
            max_rate: 20.0,
        }
    }
}

/// The full state of one quadrotor.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Body {
    pub(crate) pos: Vector3<f64>,
    pub(crate) vel: Vector3<f64>,
    /// Body to world.
    pub(crate) attitude: UnitQuaternion<f64>,
    /// Body rates, rad/s.
    pub(crate) rates: Vector3<f64>,
    /// Thrust per unit mass, m/s².
    pub(crate) thrust: f64,
}

impl Body {
    /// Sitting level on the ground at `pos`, motors off.
    pub(crate) fn landed(pos: Vector3<f64>) -> Self {
        Self {
            pos,
            vel: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rates: Vector3::zeros(),
            thrust: 0.0,
        }
    }

    /// One step of `dt` seconds toward the commanded thrust and rates; `air` is the drag
    /// (1/s) and the air velocity (m/s) of the wind, if any.
    pub(crate) fn step(
        &mut self,
        airframe: &Airframe,
        thrust_cmd: f64,
        rates_cmd: Vector3<f64>,
        air: Option<(f64, Vector3<f64>)>,
        dt: f64,
    ) {
        let thrust_cmd = thrust_cmd.clamp(0.0, airframe.max_thrust);
        let rates_cmd = rates_cmd.map(|w| w.clamp(-airframe.max_rate, airframe.max_rate));
        self.thrust += (thrust_cmd - self.thrust) * (dt / airframe.thrust_lag).min(1.0);
        self.rates += (rates_cmd - self.rates) * (dt / airframe.rate_lag).min(1.0);
        let drag = air.map(|(k, wind)| (wind - self.vel) * k).unwrap_or_default();
        let acc = self.attitude * Vector3::z() * self.thrust - Vector3::z() * GRAVITY + drag;
        self.vel += acc * dt;
        self.pos += self.vel * dt;
        self.attitude *= UnitQuaternion::from_scaled_axis(self.rates * dt);
        // The ground: no sinking, and a landed drone stays put.
        if self.pos.z <= 0.0 {
            self.pos.z = 0.0;
            if self.vel.z < 0.0 {
                self.vel = Vector3::zeros();
                self.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, self.attitude.euler_angles().2);
                self.rates = Vector3::zeros();
            }
        }
    }
}
