//! The generic commander, port 7: setpoints on channel 0 (`[type, data…]`), meta-commands on
//! channel 1.
//!
//! | type | setpoint | payload bytes |
//! |---|---|---|
//! | 0 | stop (motors off) | 1 |
//! | 6 | full state: int16 mm, mm/s, mm/s² (gravity excluded), compressed quaternion, int16 mrad/s | 29 |
//! | 7 | position: f32 m, yaw f32 in degrees | 17 |
//!
//! Meta-command 0 on channel 1 is notify-setpoint-stop, `[0, remain_valid_ms u32]` (5 bytes):
//! it hands control back to the high-level commander.
//!
//! Quantised fields are rounded to the nearest count (both client libraries truncate toward
//! zero, so they can differ from us by one count).

use super::crtp::{Packet, Reader, expect_len, port};
use super::{WireError, finite, quantise_i16};

const SETPOINT_STOP: u8 = 0;
const FULL_STATE: u8 = 6;
const POSITION: u8 = 7;
const NOTIFY_SETPOINT_STOP: u8 = 0;

/// One setpoint of channel 0.
#[derive(Clone, Debug, PartialEq)]
pub enum Setpoint {
    /// Motors off, controllers disabled.
    Stop,
    /// Position (m), velocity (m/s), acceleration (m/s², gravity excluded), attitude quaternion
    /// `[x, y, z, w]` and body rates (rad/s).
    FullState {
        /// Position, m.
        pos: [f64; 3],
        /// Velocity, m/s.
        vel: [f64; 3],
        /// Acceleration, m/s² (gravity excluded).
        acc: [f64; 3],
        /// Attitude quaternion `[x, y, z, w]`.
        quat: [f64; 4],
        /// Body rates, rad/s.
        rates: [f64; 3],
    },
    /// Absolute position (m) and yaw (degrees).
    Position {
        /// Position, m.
        pos: [f32; 3],
        /// Yaw, degrees.
        yaw_deg: f32,
    },
}

/// A meta-command of channel 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Meta {
    /// Lower the streaming priority so the high-level commander takes over again.
    NotifySetpointStop {
        /// How long the last streamed setpoint stays valid, milliseconds.
        remain_valid_ms: u32,
    },
}

/// "Smallest three" compression of a unit quaternion `[x, y, z, w]` (the firmware's
/// `quatcompress`): the index of the largest component in the top 2 bits, then three 10-bit
/// fields (sign, 9-bit magnitude round(511·|q|·√2)) for the others in index order.
pub fn compress_quaternion(q: [f64; 4]) -> Result<u32, WireError> {
    if q.iter().any(|c| !c.is_finite()) {
        return Err(WireError::NotFinite { field: "quaternion" });
    }
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= 1e-9 {
        return Err(WireError::Range {
            field: "quaternion norm",
            value: norm,
            range: "> 0",
        });
    }
    let q = q.map(|c| c / norm);
    let largest = (0..4).max_by(|&a, &b| q[a].abs().total_cmp(&q[b].abs())).unwrap_or(3);
    let negate = q[largest] < 0.0;
    let mut packed = largest as u32;
    for (i, c) in q.iter().enumerate() {
        if i == largest {
            continue;
        }
        let sign = u32::from((*c < 0.0) != negate);
        let magnitude = (511.0 * c.abs() * std::f64::consts::SQRT_2).round() as u32;
        packed = (packed << 10) | (sign << 9) | magnitude.min(511);
    }
    Ok(packed)
}

/// The inverse of [`compress_quaternion`] (up to the 9-bit quantisation and the sign of q).
pub fn decompress_quaternion(packed: u32) -> [f64; 4] {
    let largest = (packed >> 30) as usize;
    let mut q = [0.0; 4];
    let mut rest = packed;
    let mut squares = 0.0;
    for i in (0..4).rev() {
        if i == largest {
            continue;
        }
        let magnitude = f64::from(rest & 511) / 511.0 / std::f64::consts::SQRT_2;
        let negative = (rest >> 9) & 1 == 1;
        rest >>= 10;
        q[i] = if negative { -magnitude } else { magnitude };
        squares += magnitude * magnitude;
    }
    q[largest] = (1.0 - squares).max(0.0).sqrt();
    q
}

impl Setpoint {
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Setpoint::Stop => "setpoint_stop",
            Setpoint::FullState { .. } => "full_state",
            Setpoint::Position { .. } => "position",
        }
    }

    /// The setpoint as a CRTP packet.
    pub fn encode(&self) -> Result<Packet, WireError> {
        let mut p = Vec::with_capacity(29);
        match self {
            Setpoint::Stop => p.push(SETPOINT_STOP),
            Setpoint::FullState {
                pos,
                vel,
                acc,
                quat,
                rates,
            } => {
                p.push(FULL_STATE);
                for (field, v) in [("position", pos), ("velocity", vel), ("acceleration", acc)] {
                    for x in v {
                        p.extend(quantise_i16(field, *x, 1000.0)?.to_le_bytes());
                    }
                }
                p.extend(compress_quaternion(*quat)?.to_le_bytes());
                for x in rates {
                    p.extend(quantise_i16("body rate", *x, 1000.0)?.to_le_bytes());
                }
            }
            Setpoint::Position { pos, yaw_deg } => {
                p.push(POSITION);
                for (field, v) in [("x", pos[0]), ("y", pos[1]), ("z", pos[2]), ("yaw", *yaw_deg)] {
                    p.extend(finite(field, v)?.to_le_bytes());
                }
            }
        }
        Packet::new(port::GENERIC_COMMANDER, 0, p)
    }

    /// Reads a setpoint with the firmware's exact length checks; quantised fields come back in
    /// SI units (the full state's `quat` normalised).
    pub fn decode(packet: &Packet) -> Result<Self, WireError> {
        expect_channel(packet, 0)?;
        let b = &packet.payload;
        let kind = *b.first().ok_or(WireError::Length {
            what: "setpoint",
            expected: 1,
            found: 0,
        })?;
        let mut r = Reader::new(&b[1..]);
        Ok(match kind {
            SETPOINT_STOP => {
                expect_len("setpoint stop", b, 1)?;
                Setpoint::Stop
            }
            FULL_STATE => {
                expect_len("full-state setpoint", b, 29)?;
                let v3 = |r: &mut Reader| [r.i16(), r.i16(), r.i16()].map(|c| f64::from(c) / 1000.0);
                let pos = v3(&mut r);
                let vel = v3(&mut r);
                let acc = v3(&mut r);
                let quat = decompress_quaternion(r.u32());
                let rates = v3(&mut r);
                Setpoint::FullState {
                    pos,
                    vel,
                    acc,
                    quat,
                    rates,
                }
            }
            POSITION => {
                expect_len("position setpoint", b, 17)?;
                Setpoint::Position {
                    pos: [r.f32(), r.f32(), r.f32()],
                    yaw_deg: r.f32(),
                }
            }
            value => {
                return Err(WireError::Unknown {
                    what: "setpoint type",
                    value,
                });
            }
        })
    }
}

fn expect_channel(packet: &Packet, channel: u8) -> Result<(), WireError> {
    if packet.port == port::GENERIC_COMMANDER && packet.channel == channel {
        Ok(())
    } else {
        Err(WireError::WrongPort {
            expected_port: port::GENERIC_COMMANDER,
            expected_channel: channel,
            port: packet.port,
            channel: packet.channel,
        })
    }
}

impl Meta {
    pub(crate) fn name(&self) -> &'static str {
        "notify_setpoint_stop"
    }

    /// The meta-command as a CRTP packet.
    pub fn encode(&self) -> Result<Packet, WireError> {
        let Meta::NotifySetpointStop { remain_valid_ms } = *self;
        let mut p = vec![NOTIFY_SETPOINT_STOP];
        p.extend(remain_valid_ms.to_le_bytes());
        Packet::new(port::GENERIC_COMMANDER, 1, p)
    }

    /// Reads a meta-command back from its packet.
    pub fn decode(packet: &Packet) -> Result<Self, WireError> {
        expect_channel(packet, 1)?;
        let b = &packet.payload;
        match b.first() {
            Some(&NOTIFY_SETPOINT_STOP) => {
                expect_len("notify-setpoint-stop", b, 5)?;
                Ok(Meta::NotifySetpointStop {
                    remain_valid_ms: Reader::new(&b[1..]).u32(),
                })
            }
            Some(&value) => Err(WireError::Unknown {
                what: "meta-command",
                value,
            }),
            None => Err(WireError::Length {
                what: "meta-command",
                expected: 5,
                found: 0,
            }),
        }
    }
}
