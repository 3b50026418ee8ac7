//! Flight scripts: what one drone is sent, and when, to fly its part of a plan.
//!
//! Two ways to fly (`Via`):
//!
//! - **`hl`, upload and run onboard.** At t = 0: the trajectory memory image (raw `poly4d`
//!   when the pieces fit, compressed otherwise), the define-trajectory command and a take-off to
//!   the start's height; then a go-to the start, a hover, START_TRAJECTORY (absolute
//!   coordinates, timescale 1) at the mission start, LAND at its end and STOP when landed. The
//!   high-level commander evaluates the pieces at 100 Hz onboard.
//! - **`stream`, the paper's architecture.** Take-off, go-to and hover as above, then one
//!   full-state setpoint (position, velocity, acceleration, yaw-0 attitude and the body rates
//!   of differential flatness) every 1/rate seconds of mission time, then notify-setpoint-stop
//!   followed by LAND at the same instant (after notify-stop alone the high-level commander
//!   outputs a null setpoint and the motors stop), and STOP when landed. Streamed packets are
//!   never 500 ms or more apart (the firmware's watchdog levels the drone at 500 ms and cuts
//!   the motors at 2 s).
//!
//! Every drone of a plan gets the same timeline, so mission time 0 is the same instant for the
//! whole fleet. A script renders as JSON lines ([`Script::to_jsonl`]), the format
//! `stlc export` writes and `docs/flight.md` documents.

use serde::Serialize;
use thiserror::Error;

use super::generic::{Meta, Setpoint};
use super::hl::HlCommand;
use super::memory::TrajectoryImage;
use super::{Firmware, Packet, WireError, to_hex};
use crate::plan::Plan;
use crate::trajectory::{Piece, Trajectory, TrajectoryError};

/// Standard gravity, m/s².
pub(crate) const GRAVITY: f64 = 9.81;

/// The longest gap between streamed setpoints: the firmware levels the drone at 500 ms.
pub(crate) const MAX_STREAM_GAP: f64 = 0.5;

/// How a plan is flown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Via {
    /// Upload the pieces, run them with the high-level commander.
    Hl,
    /// Stream full-state setpoints.
    Stream,
}

impl Via {
    /// `hl` or `stream`, as `--via` spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            Via::Hl => "hl",
            Via::Stream => "stream",
        }
    }
}

/// The timeline and firmware options of a script.
#[derive(Clone, Debug, PartialEq)]
pub struct ScriptOptions {
    /// The firmware the packets are encoded for.
    pub firmware: Firmware,
    /// Trajectory id of the upload (`hl`).
    pub trajectory_id: u8,
    /// Byte offset of the upload in trajectory memory.
    pub offset: u32,
    /// High-level group mask of every command (0: every drone).
    pub group_mask: u8,
    /// Seconds for the take-off to the start's height.
    pub takeoff_duration: f64,
    /// Seconds for the go-to from the take-off point to the start.
    pub goto_duration: f64,
    /// Seconds of hover at the start before mission time 0.
    pub hover: f64,
    /// Seconds for the landing.
    pub land_duration: f64,
    /// Setpoints per second (`stream`).
    pub stream_rate: f64,
}

impl Default for ScriptOptions {
    fn default() -> Self {
        Self {
            firmware: Firmware::Current,
            trajectory_id: 1,
            offset: 0,
            group_mask: 0,
            takeoff_duration: 2.0,
            goto_duration: 2.0,
            hover: 1.0,
            land_duration: 2.0,
            stream_rate: 20.0,
        }
    }
}

impl ScriptOptions {
    /// Script time of mission time 0.
    pub(crate) fn mission_start(&self) -> f64 {
        self.takeoff_duration + self.goto_duration + self.hover
    }

    fn validate(&self) -> Result<(), ScriptError> {
        for (name, v) in [
            ("takeoff_duration", self.takeoff_duration),
            ("goto_duration", self.goto_duration),
            ("land_duration", self.land_duration),
            ("stream_rate", self.stream_rate),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ScriptError::Option {
                    name,
                    reason: format!("must be positive and finite, got {v}"),
                });
            }
        }
        if !(self.hover.is_finite() && self.hover >= 0.0) {
            return Err(ScriptError::Option {
                name: "hover",
                reason: format!("must be non-negative, got {}", self.hover),
            });
        }
        if 1.0 / self.stream_rate >= MAX_STREAM_GAP {
            return Err(ScriptError::Option {
                name: "stream_rate",
                reason: format!(
                    "{} Hz leaves {} ms between setpoints; the firmware's watchdog needs less than 500 ms",
                    self.stream_rate,
                    1e3 / self.stream_rate
                ),
            });
        }
        Ok(())
    }
}

/// Why a flight script cannot be built.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ScriptError {
    /// An option out of range.
    #[error("invalid script option {name}: {reason}")]
    Option {
        /// The option.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// A command of one drone cannot be encoded.
    #[error("{drone}: {source}")]
    Wire {
        /// The drone.
        drone: String,
        /// The encoder's error.
        #[source]
        source: WireError,
    },
    /// A plan piece is not a valid trajectory.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// Streamed setpoints further apart than the firmware's watchdog allows.
    #[error("{drone}: streamed packets at {from} s and {to} s are {gap} s apart (the watchdog needs < 0.5 s)")]
    Gap {
        /// The drone.
        drone: String,
        /// Time of the earlier packet, seconds.
        from: f64,
        /// Time of the later packet, seconds.
        to: f64,
        /// Their distance, seconds.
        gap: f64,
    },
}

/// What one step does.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Action {
    /// Write the image into trajectory memory (the memory id is found at run time).
    Upload(TrajectoryImage),
    Hl(HlCommand),
    Setpoint {
        setpoint: Setpoint,
        /// The mission time the setpoint samples.
        plan_t: f64,
    },
    Meta(Meta),
}

impl Action {
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Action::Upload(_) => "upload",
            Action::Hl(c) => c.name(),
            Action::Setpoint { setpoint, .. } => setpoint.name(),
            Action::Meta(m) => m.name(),
        }
    }
}

/// One timed step and its encoded packet (none for an upload).
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Seconds from the start of the script.
    pub(crate) t: f64,
    pub(crate) action: Action,
    /// The encoded packet, `None` for a memory upload.
    pub packet: Option<Packet>,
}

/// Everything one drone is sent.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    pub(crate) drone: String,
    pub(crate) via: Via,
    /// Script time of mission time 0.
    pub(crate) mission_start: f64,
    /// Script time of the last step (the motors are off).
    pub end: f64,
    /// The steps in time order.
    pub steps: Vec<Step>,
}

/// Body rates (rad/s) that differential flatness gives for flying acceleration `acc` and jerk
/// `jerk` (world frame, gravity excluded) at yaw 0: with thrust axis z_b = (a + g e₃)/‖a + g e₃‖,
/// h = (j − (z_b·j) z_b)/‖a + g e₃‖, ω = (−h·y_b, h·x_b, 0) (Mellinger & Kumar 2011).
pub(crate) fn flatness_rates(acc: [f64; 3], jerk: [f64; 3]) -> [f64; 3] {
    let t = [acc[0], acc[1], acc[2] + GRAVITY];
    let norm = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    if norm.is_nan() || norm <= 1e-6 {
        return [0.0; 3];
    }
    let zb = t.map(|c| c / norm);
    // y_b ∝ z_b × x_c with x_c = (1, 0, 0) at yaw 0.
    let y = [0.0, zb[2], -zb[1]];
    let yn = (y[1] * y[1] + y[2] * y[2]).sqrt();
    let yb = y.map(|c| c / yn);
    let xb = [
        yb[1] * zb[2] - yb[2] * zb[1],
        yb[2] * zb[0] - yb[0] * zb[2],
        yb[0] * zb[1] - yb[1] * zb[0],
    ];
    let zj: f64 = (0..3).map(|i| zb[i] * jerk[i]).sum();
    let h: Vec<f64> = (0..3).map(|i| (jerk[i] - zj * zb[i]) / norm).collect();
    let dot = |u: &[f64; 3]| u[0] * h[0] + u[1] * h[1] + u[2] * h[2];
    [-dot(&yb), dot(&xb), 0.0]
}

/// The full-state setpoint of a trajectory at mission time `t`.
pub(crate) fn full_state_at(trajectory: &Trajectory, t: f64) -> Result<Setpoint, TrajectoryError> {
    let s = trajectory.eval(t)?;
    Ok(Setpoint::FullState {
        pos: s.pos,
        vel: s.vel,
        acc: s.acc,
        quat: [0.0, 0.0, 0.0, 1.0],
        rates: flatness_rates(s.acc, s.jerk),
    })
}

struct Builder<'a> {
    drone: &'a str,
    firmware: Firmware,
    steps: Vec<Step>,
}

impl Builder<'_> {
    fn push(&mut self, t: f64, action: Action) -> Result<(), ScriptError> {
        let wire = |source| ScriptError::Wire {
            drone: self.drone.to_string(),
            source,
        };
        let packet = match &action {
            Action::Upload(_) => None,
            Action::Hl(c) => Some(c.encode(self.firmware).map_err(wire)?),
            Action::Setpoint { setpoint, .. } => Some(setpoint.encode().map_err(wire)?),
            Action::Meta(m) => Some(m.encode().map_err(wire)?),
        };
        self.steps.push(Step { t, action, packet });
        Ok(())
    }
}

fn f32s(v: [f64; 3]) -> [f32; 3] {
    v.map(|c| c as f32)
}

/// The script of drone `index` of `plan`.
pub fn script(plan: &Plan, index: usize, via: Via, options: &ScriptOptions) -> Result<Script, ScriptError> {
    options.validate()?;
    let drone = &plan.drones[index];
    let trajectory = drone.trajectory()?;
    let mut b = Builder {
        drone: &drone.name,
        firmware: options.firmware,
        steps: Vec::new(),
    };
    let wire = |source| ScriptError::Wire {
        drone: drone.name.clone(),
        source,
    };
    let g = options.group_mask;
    let t_goto = options.takeoff_duration;
    let t0 = options.mission_start();
    let t_end = t0 + plan.horizon;
    let end = trajectory.eval(plan.horizon)?;
    if via == Via::Hl {
        let pieces: Vec<Piece> = trajectory.pieces().to_vec();
        let image = TrajectoryImage::fit(&pieces, options.offset).map_err(wire)?;
        let define = image.definition(options.trajectory_id).map_err(wire)?;
        b.push(0.0, Action::Upload(image))?;
        b.push(0.0, Action::Hl(define))?;
    }
    b.push(
        0.0,
        Action::Hl(HlCommand::Takeoff {
            group_mask: g,
            height: drone.start[2] as f32,
            yaw: Some(0.0),
            duration: options.takeoff_duration as f32,
        }),
    )?;
    b.push(
        t_goto,
        Action::Hl(HlCommand::GoTo {
            group_mask: g,
            relative: false,
            linear: false,
            pos: f32s(drone.start),
            yaw: 0.0,
            duration: options.goto_duration as f32,
        }),
    )?;
    let land = HlCommand::Land {
        group_mask: g,
        height: 0.0,
        yaw: Some(0.0),
        duration: options.land_duration as f32,
    };
    match via {
        Via::Hl => {
            b.push(
                t0,
                Action::Hl(HlCommand::StartTrajectory {
                    group_mask: g,
                    relative_position: false,
                    relative_yaw: false,
                    reversed: false,
                    id: options.trajectory_id,
                    timescale: 1.0,
                }),
            )?;
            b.push(t_end, Action::Hl(land))?;
        }
        Via::Stream => {
            let period = 1.0 / options.stream_rate;
            let count = (plan.horizon / period + 1e-9).floor() as usize;
            let mut times: Vec<f64> = (0..=count).map(|k| k as f64 * period).collect();
            if plan.horizon - times[count] > 1e-9 {
                times.push(plan.horizon);
            }
            let mut last = None;
            for plan_t in times {
                let t = t0 + plan_t;
                if let Some(prev) = last {
                    let gap: f64 = t - prev;
                    if gap >= MAX_STREAM_GAP {
                        return Err(ScriptError::Gap {
                            drone: drone.name.clone(),
                            from: prev,
                            to: t,
                            gap,
                        });
                    }
                }
                last = Some(t);
                let setpoint = full_state_at(&trajectory, plan_t)?;
                b.push(t, Action::Setpoint { setpoint, plan_t })?;
            }
            b.push(t_end, Action::Meta(Meta::NotifySetpointStop { remain_valid_ms: 0 }))?;
            b.push(t_end, Action::Hl(land))?;
        }
    }
    let t_stop = t_end + options.land_duration;
    b.push(t_stop, Action::Hl(HlCommand::Stop { group_mask: g }))?;
    debug_assert!(end.pos.iter().all(|c| c.is_finite()));
    Ok(Script {
        drone: drone.name.clone(),
        via,
        mission_start: t0,
        end: t_stop,
        steps: b.steps,
    })
}

/// Seconds rounded to the microsecond, so logs read `5.05`, not `5.050000000000001`.
fn micros(t: f64) -> f64 {
    (t * 1e6).round() / 1e6
}

impl Script {
    /// The trajectory image of an `hl` script.
    pub fn image(&self) -> Option<&TrajectoryImage> {
        self.steps.iter().find_map(|s| match &s.action {
            Action::Upload(i) => Some(i),
            _ => None,
        })
    }

    /// JSON lines: a header record, then one record per step (see `docs/flight.md`).
    pub fn to_jsonl(&self, plan: &Plan) -> String {
        let mut out = String::new();
        let header = serde_json::json!({
            "t": 0.0,
            "drone": self.drone,
            "command": "script",
            "via": self.via.as_str(),
            "mission": plan.mission,
            "mission_hash": plan.mission_hash,
            "mission_start": micros(self.mission_start),
            "end": micros(self.end),
            "stlc_version": crate::plan::STLC_VERSION,
        });
        out.push_str(&header.to_string());
        out.push('\n');
        for s in &self.steps {
            let mut rec = serde_json::json!({
                "t": micros(s.t),
                "drone": self.drone,
                "command": s.action.name(),
            });
            let obj = rec.as_object_mut().expect("a JSON object");
            match &s.action {
                Action::Upload(image) => {
                    obj.insert("memory".into(), "trajectory".into());
                    obj.insert("kind".into(), serde_json::to_value(image.kind).expect("an enum"));
                    obj.insert("offset".into(), image.offset.into());
                    obj.insert("pieces".into(), image.pieces.into());
                    obj.insert("size".into(), image.bytes.len().into());
                    obj.insert("capacity".into(), super::memory::TRAJECTORY_MEMORY_SIZE.into());
                    obj.insert("image".into(), to_hex(&image.bytes).into());
                }
                Action::Setpoint { plan_t, .. } => {
                    obj.insert("plan_t".into(), micros(*plan_t).into());
                }
                Action::Hl(_) | Action::Meta(_) => {}
            }
            if let Some(p) = &s.packet {
                obj.insert("port".into(), p.port.into());
                obj.insert("channel".into(), p.channel.into());
                obj.insert("payload".into(), to_hex(&p.payload).into());
            }
            out.push_str(&rec.to_string());
            out.push('\n');
        }
        out
    }
}
