//! A flight simulator for plans: every drone flies its flight script — the same packets
//! `stlc export` writes and the live sender sends — through a model of the firmware's
//! commander, a geometric tracking controller and the quadrotor dynamics of the paper's
//! eq. (17). It measures how closely the drones follow the plan (the paper's Assumption 4.1:
//! dynamically feasible plans are tracked almost perfectly) and returns the flown trajectories
//! so that their robustness can be computed against the mission.
//!
//! - `dynamics`: eq. (17) with rate and thrust lags, drag toward the wind, the ground;
//! - `controller`: Lee et al. (2010) / Mellinger & Kumar (2011) geometric control;
//! - `onboard`: the commander model (high-level commander at 100 Hz playing the uploaded
//!   memory image, held streamed setpoints, notify-stop, stop).
//!
//! Rates: physics at 1 kHz, controller at 500 Hz (the firmware's attitude rate), high-level
//! commander at 100 Hz, streamed setpoints at the script's rate (20 Hz by default). Wind (a
//! mean plus an Ornstein–Uhlenbeck gust) and white sensor noise on the position and velocity
//! estimates are optional and seeded.

pub(crate) mod controller;
pub(crate) mod dynamics;
pub(crate) mod onboard;

use nalgebra::Vector3;
use thiserror::Error;

use crate::crazyflie::WireError;
use crate::crazyflie::script::{ScriptError, ScriptOptions, Via, script};
use crate::plan::Plan;
use crate::spec::SampleLayout;
use crate::trace::Trace;
use crate::trajectory::TrajectoryError;
pub(crate) use controller::Controller;
pub use controller::Gains;
pub use dynamics::Airframe;
pub(crate) use dynamics::Body;
pub(crate) use onboard::Onboard;

/// Why a plan could not be flown in the simulator.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimError {
    /// The flight script could not be built.
    #[error(transparent)]
    Script(#[from] ScriptError),
    /// A command could not be encoded or decoded.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// A plan piece is not a valid trajectory.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// The simulated firmware rejected a command (the message says why).
    #[error("firmware model: {0}")]
    Firmware(String),
    /// A simulator option out of range.
    #[error("invalid simulator option {name}: {reason}")]
    Option {
        /// The option.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

/// Wind: a mean velocity plus gusts.
#[derive(Clone, Debug, PartialEq)]
pub struct Wind {
    /// Mean air velocity, m/s.
    pub mean: [f64; 3],
    /// Standard deviation of each gust component, m/s (an Ornstein–Uhlenbeck process).
    pub gust: f64,
    /// Correlation time of the gusts, s.
    pub gust_time: f64,
    /// Linear drag per unit mass toward the air velocity, 1/s.
    pub drag: f64,
}

impl Default for Wind {
    fn default() -> Self {
        Self {
            mean: [0.0; 3],
            gust: 0.0,
            gust_time: 2.0,
            drag: 0.3,
        }
    }
}

/// White noise on the state estimate the controller sees.
#[derive(Clone, Debug, PartialEq)]
pub struct Noise {
    /// Position standard deviation per axis, m.
    pub position: f64,
    /// Velocity standard deviation per axis, m/s.
    pub velocity: f64,
}

/// How the simulator flies a plan: command path, rates, airframe, controller, disturbances.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// High-level commander or streamed setpoints.
    pub via: Via,
    /// The flight script's timeline and firmware.
    pub script: ScriptOptions,
    /// Physics steps per second.
    pub physics_rate: f64,
    /// Controller updates per second; divides the physics rate.
    pub control_rate: f64,
    /// Mass, inertia and motor model of the simulated quadrotor.
    pub airframe: Airframe,
    /// The onboard controller's gains.
    pub gains: Gains,
    /// A constant or gusting wind, if any.
    pub wind: Option<Wind>,
    /// Sensor noise on the state estimate, if any.
    pub noise: Option<Noise>,
    /// Seed of the noise and gusts.
    pub seed: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            via: Via::Stream,
            script: ScriptOptions::default(),
            physics_rate: 1000.0,
            control_rate: 500.0,
            airframe: Airframe::default(),
            gains: Gains::default(),
            wind: None,
            noise: None,
            seed: 0,
        }
    }
}

/// Tracking error over the mission window, against the plan at the same instant.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TrackingError {
    /// m.
    pub position_max: f64,
    /// Mission time of the largest position error, s.
    pub position_max_at: f64,
    /// RMS position error, m.
    pub position_rms: f64,
    /// m/s.
    pub velocity_max: f64,
    /// RMS velocity error, m/s.
    pub velocity_rms: f64,
}

/// One drone's flight: its tracking error and flown trace.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DroneFlight {
    /// The drone's name.
    pub name: String,
    /// How far it flew from the plan.
    pub tracking: TrackingError,
    /// Whether the drone ended on the ground with its motors off.
    pub landed: bool,
}

/// The result of flying a plan.
#[derive(Clone, Debug)]
pub struct Flight {
    /// Every drone's flight, in plan order.
    pub drones: Vec<DroneFlight>,
    /// The flown positions and velocities at the plan's sample period, mission time 0 first:
    /// the trace to evaluate against the mission.
    pub flown: Trace,
}

/// SplitMix64 with Box–Muller normals: seeded, dependency-free noise.
struct Normal {
    state: u64,
}

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sample(&mut self) -> f64 {
        let u = self.uniform().max(f64::MIN_POSITIVE);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
    fn vector(&mut self) -> Vector3<f64> {
        Vector3::new(self.sample(), self.sample(), self.sample())
    }
}

impl SimOptions {
    fn control_every(&self) -> Result<usize, SimError> {
        let bad = |name, reason: String| Err(SimError::Option { name, reason });
        for (name, v) in [("physics_rate", self.physics_rate), ("control_rate", self.control_rate)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be positive and finite, got {v}"));
            }
        }
        let ratio = self.physics_rate / self.control_rate;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio.round() < 1.0 {
            return bad(
                "control_rate",
                format!("{} Hz must divide the physics rate", self.control_rate),
            );
        }
        if let Some(w) = &self.wind
            && !(w.gust.is_finite()
                && w.gust >= 0.0
                && w.gust_time.is_finite()
                && w.gust_time > 0.0
                && w.drag.is_finite()
                && w.drag >= 0.0
                && w.mean.iter().all(|c| c.is_finite()))
        {
            return bad(
                "wind",
                "needs a finite mean, gust ≥ 0, gust time > 0 and drag ≥ 0".into(),
            );
        }
        if let Some(n) = &self.noise
            && !(n.position.is_finite() && n.position >= 0.0 && n.velocity.is_finite() && n.velocity >= 0.0)
        {
            return bad("noise", "standard deviations must be finite and ≥ 0".into());
        }
        Ok(ratio.round() as usize)
    }
}

/// Flies every drone of `plan` and measures the tracking.
pub fn fly(plan: &Plan, options: &SimOptions) -> Result<Flight, SimError> {
    let every = options.control_every()?;
    let dt = 1.0 / options.physics_rate;
    let samples = plan.sample_count(plan.sample_period)?;
    let layout = SampleLayout {
        drones: plan.drones.len(),
        samples,
    };
    let mut pos = vec![0.0; layout.len()];
    let mut vel = vec![0.0; layout.len()];
    let mut drones = Vec::with_capacity(plan.drones.len());
    for (d, drone) in plan.drones.iter().enumerate() {
        let script = script(plan, d, options.via, &options.script)?;
        let trajectory = drone.trajectory()?;
        let mut rng = Normal {
            state: options.seed ^ (d as u64).wrapping_mul(0xA076_1D64_78BD_642F),
        };
        let mut body = Body::landed(Vector3::new(drone.start[0], drone.start[1], 0.0));
        let mut onboard = Onboard::default();
        let mut controller = Controller::default();
        let mut gust = Vector3::zeros();
        let (mut thrust, mut rates) = (0.0, Vector3::zeros());
        let mut next_step = 0;
        let t0 = script.mission_start;
        let t1 = t0 + plan.horizon;
        let (mut e_max, mut e_sq, mut ev_max, mut ev_sq, mut n) = (0.0f64, 0.0, 0.0f64, 0.0, 0usize);
        let mut e_max_at = 0.0;
        // Every physics state in the mission window, for the flown trace.
        let first = (t0 / dt).floor() as usize;
        let mut window: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        let total = ((script.end + 1.0) / dt).ceil() as usize;
        for k in 0..=total {
            let t = k as f64 * dt;
            while next_step < script.steps.len() && script.steps[next_step].t <= t + 1e-9 {
                onboard.receive(&script.steps[next_step], t, body.pos)?;
                next_step += 1;
            }
            if k % every == 0 {
                let (mut p_est, mut v_est) = (body.pos, body.vel);
                if let Some(noise) = &options.noise {
                    p_est += rng.vector() * noise.position;
                    v_est += rng.vector() * noise.velocity;
                }
                (thrust, rates) = match onboard.setpoint(t) {
                    Some(r) => controller.update(&options.gains, &r, p_est, v_est, &body.attitude, dt * every as f64),
                    None => (0.0, Vector3::zeros()),
                };
                if (t0 - 1e-9..=t1 + 1e-9).contains(&t) {
                    let want = trajectory.eval((t - t0).clamp(0.0, plan.horizon))?;
                    let e = (body.pos - Vector3::from(want.pos)).norm();
                    let ev = (body.vel - Vector3::from(want.vel)).norm();
                    if e > e_max {
                        e_max = e;
                        e_max_at = t - t0;
                    }
                    ev_max = ev_max.max(ev);
                    e_sq += e * e;
                    ev_sq += ev * ev;
                    n += 1;
                }
            }
            if k >= first && window.len() < ((t1 - t0) / dt).ceil() as usize + 2 {
                window.push((body.pos, body.vel));
            }
            let mut air = None;
            if let Some(w) = &options.wind {
                gust += -gust * (dt / w.gust_time) + rng.vector() * (w.gust * (2.0 * dt / w.gust_time).sqrt());
                air = Some((w.drag, Vector3::from(w.mean) + gust));
            }
            body.step(&options.airframe, thrust, rates, air, dt);
        }
        for i in 0..samples {
            let t = t0 + i as f64 * plan.sample_period;
            let x = t / dt - first as f64;
            let j = (x.floor().max(0.0) as usize).min(window.len() - 2);
            let f = (x - j as f64).clamp(0.0, 1.0);
            let p = window[j].0 * (1.0 - f) + window[j + 1].0 * f;
            let v = window[j].1 * (1.0 - f) + window[j + 1].1 * f;
            for a in 0..3 {
                pos[layout.index(d, i, a)] = p[a];
                vel[layout.index(d, i, a)] = v[a];
            }
        }
        let n = n.max(1) as f64;
        drones.push(DroneFlight {
            name: drone.name.clone(),
            tracking: TrackingError {
                position_max: e_max,
                position_max_at: e_max_at,
                position_rms: (e_sq / n).sqrt(),
                velocity_max: ev_max,
                velocity_rms: (ev_sq / n).sqrt(),
            },
            landed: body.pos.z < 0.02 && body.thrust < 1e-3,
        });
    }
    Ok(Flight {
        drones,
        flown: Trace {
            layout,
            sample_period: plan.sample_period,
            pos,
            vel,
        },
    })
}
