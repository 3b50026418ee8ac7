//! The high-level commander, port 8 channel 0: the first payload byte is the command.
//!
//! | cmd | command | payload bytes |
//! |---|---|---|
//! | 3 | stop (motors off) | 2 |
//! | 6 | define trajectory | 9 |
//! | 7 | take-off (TAKEOFF_2) | 15 |
//! | 8 | land (LAND_2) | 15 |
//! | 12 | go to (GO_TO_2) | 24 |
//! | 13 | start trajectory (START_TRAJECTORY_2) | 10 |
//!
//! A group mask of 0 addresses every drone. Heights and positions are metres (absolute),
//! yaw radians, durations seconds.

use super::crtp::{Packet, Reader, expect_len, port};
use super::{Firmware, WireError, finite};

const STOP: u8 = 3;
const DEFINE_TRAJECTORY: u8 = 6;
const TAKEOFF_2: u8 = 7;
const LAND_2: u8 = 8;
const GO_TO_2: u8 = 12;
const START_TRAJECTORY_2: u8 = 13;
/// `location` of a trajectory kept in trajectory memory (the only one a client can upload).
const LOCATION_MEMORY: u8 = 1;

/// The memory layout of an uploaded trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryKind {
    /// `poly4d`: 132 bytes per piece, f32 coefficients.
    Raw = 0,
    /// Compressed Bézier control points in mm and 0.1°.
    Compressed = 1,
}

/// One high-level command.
#[derive(Clone, Debug, PartialEq)]
pub enum HlCommand {
    /// Motors off.
    Stop {
        /// Bit mask of the groups that execute it (0 = every drone).
        group_mask: u8,
    },
    /// Points trajectory `id` at `offset` of trajectory memory (`pieces` is ignored by the
    /// firmware for compressed trajectories, which end at a zero-duration piece).
    DefineTrajectory {
        /// Trajectory id, below the firmware's number of definitions.
        id: u8,
        /// Raw or compressed layout.
        kind: TrajectoryKind,
        /// Byte offset in trajectory memory.
        offset: u32,
        /// Number of pieces (raw trajectories).
        pieces: u8,
    },
    /// Take off to the absolute `height`; `yaw: None` keeps the current yaw.
    Takeoff {
        /// Bit mask of the groups that execute it (0 = every drone).
        group_mask: u8,
        /// Target height, metres.
        height: f32,
        /// Target yaw, radians.
        yaw: Option<f32>,
        /// Seconds to reach it.
        duration: f32,
    },
    /// Land to the absolute `height`; `yaw: None` keeps the current yaw.
    Land {
        /// Bit mask of the groups that execute it (0 = every drone).
        group_mask: u8,
        /// Target height, metres.
        height: f32,
        /// Target yaw, radians.
        yaw: Option<f32>,
        /// Seconds to reach it.
        duration: f32,
    },
    /// Fly to `pos` with `yaw` in `duration` seconds (smooth unless `linear`).
    GoTo {
        /// Bit mask of the groups that execute it (0 = every drone).
        group_mask: u8,
        /// Whether `pos` and `yaw` are relative to the current setpoint.
        relative: bool,
        /// Linear rather than smooth interpolation.
        linear: bool,
        /// Target position, metres.
        pos: [f32; 3],
        /// Target yaw, radians.
        yaw: f32,
        /// Seconds to reach it.
        duration: f32,
    },
    /// Play trajectory `id`; `timescale` > 1 slows playback.
    StartTrajectory {
        /// Bit mask of the groups that execute it (0 = every drone).
        group_mask: u8,
        /// Whether positions are offsets from the current position.
        relative_position: bool,
        /// Whether yaw is an offset from the current yaw.
        relative_yaw: bool,
        /// Play the trajectory backwards.
        reversed: bool,
        /// Trajectory id.
        id: u8,
        /// Playback time scale (1 = as planned).
        timescale: f32,
    },
}

fn positive(field: &'static str, v: f32) -> Result<f32, WireError> {
    let v = finite(field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(WireError::Range {
            field,
            value: f64::from(v),
            range: "> 0",
        })
    }
}

fn check_id(id: u8, firmware: Firmware) -> Result<(), WireError> {
    let limit = firmware.trajectory_ids();
    if id < limit {
        Ok(())
    } else {
        Err(WireError::TrajectoryId { id, limit })
    }
}

impl HlCommand {
    /// The command's name in logs.
    pub fn name(&self) -> &'static str {
        match self {
            HlCommand::Stop { .. } => "stop",
            HlCommand::DefineTrajectory { .. } => "define_trajectory",
            HlCommand::Takeoff { .. } => "takeoff",
            HlCommand::Land { .. } => "land",
            HlCommand::GoTo { .. } => "go_to",
            HlCommand::StartTrajectory { .. } => "start_trajectory",
        }
    }

    /// The packet, after checking every field (`firmware` bounds trajectory ids).
    pub fn encode(&self, firmware: Firmware) -> Result<Packet, WireError> {
        let mut p = Vec::with_capacity(24);
        match *self {
            HlCommand::Stop { group_mask } => p.extend([STOP, group_mask]),
            HlCommand::DefineTrajectory {
                id,
                kind,
                offset,
                pieces,
            } => {
                check_id(id, firmware)?;
                super::memory::check_definition(kind, offset, pieces)?;
                p.extend([DEFINE_TRAJECTORY, id, LOCATION_MEMORY, kind as u8]);
                p.extend(offset.to_le_bytes());
                p.push(pieces);
            }
            HlCommand::Takeoff {
                group_mask,
                height,
                yaw,
                duration,
            }
            | HlCommand::Land {
                group_mask,
                height,
                yaw,
                duration,
            } => {
                let cmd = if matches!(self, HlCommand::Takeoff { .. }) {
                    TAKEOFF_2
                } else {
                    LAND_2
                };
                p.extend([cmd, group_mask]);
                p.extend(finite("height", height)?.to_le_bytes());
                p.extend(finite("yaw", yaw.unwrap_or(0.0))?.to_le_bytes());
                p.push(u8::from(yaw.is_none()));
                p.extend(positive("duration", duration)?.to_le_bytes());
            }
            HlCommand::GoTo {
                group_mask,
                relative,
                linear,
                pos,
                yaw,
                duration,
            } => {
                p.extend([GO_TO_2, group_mask, u8::from(relative), u8::from(linear)]);
                for (field, v) in [("x", pos[0]), ("y", pos[1]), ("z", pos[2]), ("yaw", yaw)] {
                    p.extend(finite(field, v)?.to_le_bytes());
                }
                p.extend(positive("duration", duration)?.to_le_bytes());
            }
            HlCommand::StartTrajectory {
                group_mask,
                relative_position,
                relative_yaw,
                reversed,
                id,
                timescale,
            } => {
                check_id(id, firmware)?;
                p.extend([
                    START_TRAJECTORY_2,
                    group_mask,
                    u8::from(relative_position),
                    u8::from(relative_yaw),
                    u8::from(reversed),
                    id,
                ]);
                p.extend(positive("timescale", timescale)?.to_le_bytes());
            }
        }
        Packet::new(port::HIGH_LEVEL_COMMANDER, 0, p)
    }

    /// Reads a high-level command, checking port, channel and the exact length.
    pub fn decode(packet: &Packet) -> Result<Self, WireError> {
        if packet.port != port::HIGH_LEVEL_COMMANDER || packet.channel != 0 {
            return Err(WireError::WrongPort {
                expected_port: port::HIGH_LEVEL_COMMANDER,
                expected_channel: 0,
                port: packet.port,
                channel: packet.channel,
            });
        }
        let b = &packet.payload;
        let cmd = *b.first().ok_or(WireError::Length {
            what: "high-level command",
            expected: 1,
            found: 0,
        })?;
        let mut r = Reader::new(&b[1..]);
        Ok(match cmd {
            STOP => {
                expect_len("stop", b, 2)?;
                HlCommand::Stop { group_mask: r.u8() }
            }
            DEFINE_TRAJECTORY => {
                expect_len("define trajectory", b, 9)?;
                let id = r.u8();
                let location = r.u8();
                if location != LOCATION_MEMORY {
                    return Err(WireError::Unknown {
                        what: "trajectory location",
                        value: location,
                    });
                }
                let kind = match r.u8() {
                    0 => TrajectoryKind::Raw,
                    1 => TrajectoryKind::Compressed,
                    value => {
                        return Err(WireError::Unknown {
                            what: "trajectory type",
                            value,
                        });
                    }
                };
                HlCommand::DefineTrajectory {
                    id,
                    kind,
                    offset: r.u32(),
                    pieces: r.u8(),
                }
            }
            TAKEOFF_2 | LAND_2 => {
                expect_len(if cmd == TAKEOFF_2 { "take-off" } else { "land" }, b, 15)?;
                let group_mask = r.u8();
                let height = r.f32();
                let yaw = r.f32();
                let current = r.bool();
                let duration = r.f32();
                let yaw = if current { None } else { Some(yaw) };
                if cmd == TAKEOFF_2 {
                    HlCommand::Takeoff {
                        group_mask,
                        height,
                        yaw,
                        duration,
                    }
                } else {
                    HlCommand::Land {
                        group_mask,
                        height,
                        yaw,
                        duration,
                    }
                }
            }
            GO_TO_2 => {
                expect_len("go to", b, 24)?;
                HlCommand::GoTo {
                    group_mask: r.u8(),
                    relative: r.bool(),
                    linear: r.bool(),
                    pos: [r.f32(), r.f32(), r.f32()],
                    yaw: r.f32(),
                    duration: r.f32(),
                }
            }
            START_TRAJECTORY_2 => {
                expect_len("start trajectory", b, 10)?;
                HlCommand::StartTrajectory {
                    group_mask: r.u8(),
                    relative_position: r.bool(),
                    relative_yaw: r.bool(),
                    reversed: r.bool(),
                    id: r.u8(),
                    timescale: r.f32(),
                }
            }
            value => {
                return Err(WireError::Unknown {
                    what: "high-level command",
                    value,
                });
            }
        })
    }
}
