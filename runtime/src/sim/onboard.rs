//! What the drone's commander does with the packets it receives: the model of the firmware
//! that turns a flight script into the controller's setpoint.
//!
//! - **High-level commander**, evaluated at 100 Hz and held between ticks: take-off, go-to and
//!   land plan a rest-to-rest quintic from the current setpoint to the target (the firmware
//!   uses a 7th-order rest-to-rest polynomial; both stop with zero velocity and acceleration);
//!   START_TRAJECTORY plays the trajectory *decoded from the uploaded memory bytes*: raw
//!   pieces by Horner's rule on their f32 coefficients, compressed pieces by converting each
//!   Bézier (chained from the previous piece's end) back to a polynomial, as the firmware
//!   does. After the end the last point is held.
//! - **Streamed setpoints** pre-empt the high-level commander; the last full state is held
//!   until the next one arrives (the firmware does not interpolate).
//! - **Notify-setpoint-stop** hands control back: the high-level commander is idle (a null
//!   setpoint, motors off) until its next command. **STOP** turns the motors off.

use nalgebra::Vector3;

use super::SimError;
use super::controller::Reference;
use crate::crazyflie::crtp::port;
use crate::crazyflie::generic::{Meta, Setpoint};
use crate::crazyflie::hl::{HlCommand, TrajectoryKind};
use crate::crazyflie::memory::{MemoryWrite, TRAJECTORY_MEMORY_SIZE, decode_compressed, decode_raw};
use crate::crazyflie::script::{Action, Step, flatness_rates};
use crate::mission::Motion;
use crate::trajectory::{InitialState, Piece};

/// The high-level commander's rate, Hz.
pub(crate) const HL_RATE: f64 = 100.0;

/// One polynomial piece as the drone evaluates it: per axis ascending coefficients.
#[derive(Clone, Debug)]
struct OnboardPiece {
    duration: f64,
    coeffs: [Vec<f64>; 3],
}

fn eval_poly(c: &[f64], t: f64) -> [f64; 4] {
    // Value and first three derivatives by Horner's rule.
    let mut out = [0.0; 4];
    for (d, slot) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for j in (d..c.len()).rev() {
            let falling: f64 = (0..d).map(|i| (j - i) as f64).product();
            acc = acc * t + falling * c[j];
        }
        *slot = acc;
    }
    out
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Monomial coefficients (local time) of the Bézier curve with control points `b` on [0, T].
fn bezier_to_monomial(b: &[f64], duration: f64) -> Vec<f64> {
    let n = b.len() - 1;
    (0..=n)
        .map(|j| {
            let s: f64 = (0..=j)
                .map(|i| {
                    let sign = if (j - i) % 2 == 0 { 1.0 } else { -1.0 };
                    sign * binomial(j, i) * b[i]
                })
                .sum();
            binomial(n, j) * s / duration.powi(j as i32)
        })
        .collect()
}

fn eval_pieces(pieces: &[OnboardPiece], t: f64) -> Reference {
    let mut t = t.max(0.0);
    let mut k = 0;
    while k + 1 < pieces.len() && t > pieces[k].duration {
        t -= pieces[k].duration;
        k += 1;
    }
    let hold = t >= pieces[k].duration;
    let t = t.min(pieces[k].duration);
    let r: [[f64; 4]; 3] = std::array::from_fn(|a| eval_poly(&pieces[k].coeffs[a], t));
    let pos = Vector3::new(r[0][0], r[1][0], r[2][0]);
    if hold && k + 1 == pieces.len() {
        return Reference {
            pos,
            vel: Vector3::zeros(),
            acc: Vector3::zeros(),
            rates: Vector3::zeros(),
        };
    }
    let acc = [r[0][2], r[1][2], r[2][2]];
    let jerk = [r[0][3], r[1][3], r[2][3]];
    Reference {
        pos,
        vel: Vector3::new(r[0][1], r[1][1], r[2][1]),
        acc: Vector3::from(acc),
        rates: Vector3::from(flatness_rates(acc, jerk)),
    }
}

#[derive(Clone, Debug)]
enum Mode {
    /// No setpoint: motors off (before take-off, after notify-stop until the next HL command).
    Idle,
    /// An HL plan (take-off, go-to, land, trajectory) started at `start`.
    Plan { pieces: Vec<OnboardPiece>, start: f64 },
    /// A held streamed setpoint.
    Stream(Reference),
    /// Motors stopped.
    Off,
}

/// The commander of one drone.
#[derive(Clone, Debug)]
pub(crate) struct Onboard {
    mode: Mode,
    memory: Vec<u8>,
    definitions: Vec<Option<(TrajectoryKind, u32, u8)>>,
    /// The high-level output of the last 100 Hz tick, and its tick index.
    hl_hold: Option<(i64, Reference)>,
    /// The last setpoint the controller received.
    last: Option<Reference>,
}

impl Default for Onboard {
    fn default() -> Self {
        Self {
            mode: Mode::Idle,
            memory: vec![0; TRAJECTORY_MEMORY_SIZE],
            definitions: vec![None; 32],
            hl_hold: None,
            last: None,
        }
    }
}

fn rest_to_rest(from: Vector3<f64>, to: Vector3<f64>, duration: f64) -> OnboardPiece {
    let p = Piece::segment(
        Motion::StopAndGo,
        &InitialState::at_rest(from.into()),
        to.into(),
        duration,
    );
    OnboardPiece {
        duration,
        coeffs: p.coeffs.map(|c| c.to_vec()),
    }
}

impl Onboard {
    /// Where the high-level commander plans from: its last setpoint, else the estimate.
    fn origin(&self, estimate: Vector3<f64>) -> Vector3<f64> {
        self.last.map(|r| r.pos).unwrap_or(estimate)
    }

    /// Receives one step of the script at time `t`.
    pub(crate) fn receive(&mut self, step: &Step, t: f64, estimate: Vector3<f64>) -> Result<(), SimError> {
        if let Action::Upload(image) = &step.action {
            // As the live sender does: the image in 24-byte memory writes.
            for w in MemoryWrite::chunks(0, image.offset, &image.bytes)? {
                let w = MemoryWrite::decode(&w.encode()?)?;
                let at = w.addr as usize;
                if at + w.data.len() > TRAJECTORY_MEMORY_SIZE {
                    return Err(SimError::Firmware(format!("memory write at {at} is past 4096 bytes")));
                }
                self.memory[at..at + w.data.len()].copy_from_slice(&w.data);
            }
            return Ok(());
        }
        let Some(packet) = &step.packet else {
            return Ok(());
        };
        match (packet.port, packet.channel) {
            (port::HIGH_LEVEL_COMMANDER, 0) => self.high_level(HlCommand::decode(packet)?, t, estimate),
            (port::GENERIC_COMMANDER, 0) => {
                match Setpoint::decode(packet)? {
                    Setpoint::FullState {
                        pos, vel, acc, rates, ..
                    } => {
                        let r = Reference {
                            pos: pos.into(),
                            vel: vel.into(),
                            acc: acc.into(),
                            rates: rates.into(),
                        };
                        self.mode = Mode::Stream(r);
                    }
                    Setpoint::Position { pos, .. } => {
                        let r = Reference {
                            pos: Vector3::new(f64::from(pos[0]), f64::from(pos[1]), f64::from(pos[2])),
                            vel: Vector3::zeros(),
                            acc: Vector3::zeros(),
                            rates: Vector3::zeros(),
                        };
                        self.mode = Mode::Stream(r);
                    }
                    Setpoint::Stop => self.mode = Mode::Off,
                }
                Ok(())
            }
            (port::GENERIC_COMMANDER, 1) => {
                let Meta::NotifySetpointStop { .. } = Meta::decode(packet)?;
                self.mode = Mode::Idle;
                self.hl_hold = None;
                Ok(())
            }
            (p, c) => Err(SimError::Firmware(format!("no model for port {p} channel {c}"))),
        }
    }

    fn high_level(&mut self, c: HlCommand, t: f64, estimate: Vector3<f64>) -> Result<(), SimError> {
        let origin = self.origin(estimate);
        let plan = |pieces| Mode::Plan { pieces, start: t };
        self.hl_hold = None;
        match c {
            HlCommand::Stop { .. } => self.mode = Mode::Off,
            HlCommand::DefineTrajectory {
                id,
                kind,
                offset,
                pieces,
            } => {
                self.definitions[usize::from(id)] = Some((kind, offset, pieces));
            }
            HlCommand::Takeoff { height, duration, .. } | HlCommand::Land { height, duration, .. } => {
                let to = Vector3::new(origin.x, origin.y, f64::from(height));
                self.mode = plan(vec![rest_to_rest(origin, to, f64::from(duration))]);
            }
            HlCommand::GoTo {
                relative,
                pos,
                duration,
                ..
            } => {
                let target = Vector3::new(f64::from(pos[0]), f64::from(pos[1]), f64::from(pos[2]));
                let to = if relative { origin + target } else { target };
                self.mode = plan(vec![rest_to_rest(origin, to, f64::from(duration))]);
            }
            HlCommand::StartTrajectory {
                id,
                relative_position,
                timescale,
                reversed,
                ..
            } => {
                let Some((kind, offset, n)) = self.definitions.get(usize::from(id)).copied().flatten() else {
                    // The firmware silently ignores an undefined id.
                    return Ok(());
                };
                if relative_position || reversed || timescale != 1.0 {
                    return Err(SimError::Firmware(
                        "the simulator plays trajectories absolute, forward, at timescale 1".into(),
                    ));
                }
                let mem = &self.memory[offset as usize..];
                let pieces = match kind {
                    TrajectoryKind::Raw => decode_raw(&mem[..132 * usize::from(n)])?
                        .into_iter()
                        .map(|p| OnboardPiece {
                            duration: f64::from(p.duration),
                            coeffs: std::array::from_fn(|a| p.coeffs[a].iter().map(|c| f64::from(*c)).collect()),
                        })
                        .collect(),
                    TrajectoryKind::Compressed => {
                        let c = decode_compressed(mem)?;
                        let mut last = [c.start[0], c.start[1], c.start[2]];
                        c.pieces
                            .iter()
                            .map(|p| {
                                let duration = f64::from(p.duration_ms) / 1000.0;
                                let coeffs = std::array::from_fn(|a| {
                                    if p.points[a].is_empty() {
                                        vec![last[a]]
                                    } else {
                                        let b: Vec<f64> =
                                            std::iter::once(last[a]).chain(p.points[a].iter().copied()).collect();
                                        last[a] = *b.last().expect("control points");
                                        bezier_to_monomial(&b, duration)
                                    }
                                });
                                OnboardPiece { duration, coeffs }
                            })
                            .collect()
                    }
                };
                self.mode = plan(pieces);
            }
        }
        Ok(())
    }

    /// The controller's setpoint at time `t`; `None` when the motors are off.
    pub(crate) fn setpoint(&mut self, t: f64) -> Option<Reference> {
        let r = match &self.mode {
            Mode::Idle | Mode::Off => None,
            Mode::Stream(r) => Some(*r),
            Mode::Plan { pieces, start } => {
                let tick = ((t - start) * HL_RATE + 1e-9).floor() as i64;
                match self.hl_hold {
                    Some((held, r)) if held == tick => Some(r),
                    _ => {
                        let r = eval_pieces(pieces, tick as f64 / HL_RATE);
                        self.hl_hold = Some((tick, r));
                        Some(r)
                    }
                }
            }
        };
        if r.is_some() {
            self.last = r;
        }
        r
    }
}
