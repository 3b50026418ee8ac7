//! Memory writes (port 4 channel 2) and trajectory memory images.
//!
//! # Raw `poly4d` (type 0)
//!
//! 132 bytes per piece, all f32: x c₀…c₇, y c₀…c₇, z c₀…c₇, yaw c₀…c₇ (ascending powers of
//! local time), duration. Our quintics fill c₀…c₅ and pad with c₆ = c₇ = 0; yaw is 0.
//!
//! # Compressed (type 1)
//!
//! A start block of four int16 (x, y, z in mm, yaw in units of π/1800 rad, i.e. 0.1°), then
//! per piece a format byte (2 bits per axis from bit 0: x, y, z, yaw; 0 constant, 1 linear,
//! 2 cubic, 3 degree-7 Bézier), the duration as u16 milliseconds, and per axis the Bézier
//! control points without the first (the previous piece's end): 0, 1, 3 or 7 int16. The
//! firmware reads pieces until one has duration 0, so every image ends with three zero
//! bytes. A quintic is degree-elevated to 7 exactly; control points are then *rounded* to the
//! millimetre, and each piece starts from the previous piece's quantised end, so the error
//! never accumulates. Yaw is kept constant: firmware before 2026.08 decodes compressed yaw
//! with the wrong scale.
//!
//! # Limits
//!
//! Trajectory memory is 4096 bytes, shared by every trajectory id. Raw trajectories need
//! `offset + 132·n ≤ 4096` and a 4-byte aligned offset (the firmware reads them through a
//! struct pointer); compressed ones are byte-aligned.

use serde::{Deserialize, Serialize};

use super::crtp::{Packet, Reader, port};
use super::hl::{HlCommand, TrajectoryKind};
use super::{WireError, quantise_i16};
use crate::trajectory::Piece;

/// `TRAJECTORY_MEMORY_SIZE`, the same on every platform.
pub(crate) const TRAJECTORY_MEMORY_SIZE: usize = 4096;
/// `sizeof(struct poly4d)`.
pub(crate) const RAW_PIECE_BYTES: usize = 132;
/// Data bytes per memory-write packet, as both client libraries send them.
pub(crate) const WRITE_CHUNK: usize = 24;
/// The most data bytes the firmware accepts in one memory write.
pub(crate) const MAX_WRITE_DATA: usize = 25;
/// Bytes of the compressed start block.
const COMPRESSED_START_BYTES: usize = 8;
/// The zero-duration piece that ends a compressed image.
const COMPRESSED_TERMINATOR: [u8; 3] = [0, 0, 0];
/// Compressed yaw units per radian.
const YAW_SCALE: f64 = 1800.0 / std::f64::consts::PI;

/// One memory write: `[mem_id, addr u32, data…]` on port 4 channel 2.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemoryWrite {
    /// Memory id, as the drone's memory table numbers its memories.
    pub mem_id: u8,
    /// Byte address in that memory.
    pub addr: u32,
    /// The bytes to write.
    pub data: Vec<u8>,
}

impl MemoryWrite {
    /// The write as a CRTP packet.
    pub fn encode(&self) -> Result<Packet, WireError> {
        if self.data.is_empty() || self.data.len() > MAX_WRITE_DATA {
            return Err(WireError::Length {
                what: "memory write data (1 to 25 bytes)",
                expected: MAX_WRITE_DATA,
                found: self.data.len(),
            });
        }
        let mut p = vec![self.mem_id];
        p.extend(self.addr.to_le_bytes());
        p.extend(&self.data);
        Packet::new(port::MEMORY, 2, p)
    }

    /// Reads a write back from its packet.
    pub fn decode(packet: &Packet) -> Result<Self, WireError> {
        if packet.port != port::MEMORY || packet.channel != 2 {
            return Err(WireError::WrongPort {
                expected_port: port::MEMORY,
                expected_channel: 2,
                port: packet.port,
                channel: packet.channel,
            });
        }
        if packet.payload.len() < 6 {
            return Err(WireError::Length {
                what: "memory write",
                expected: 6,
                found: packet.payload.len(),
            });
        }
        let mut r = Reader::new(&packet.payload);
        Ok(Self {
            mem_id: r.u8(),
            addr: r.u32(),
            data: packet.payload[5..].to_vec(),
        })
    }

    /// The writes of `bytes` at `addr` of memory `mem_id`, in 24-byte chunks.
    pub fn chunks(mem_id: u8, addr: u32, bytes: &[u8]) -> Result<Vec<MemoryWrite>, WireError> {
        if u64::from(addr) + bytes.len() as u64 > u64::from(u32::MAX) {
            return Err(WireError::Memory(format!(
                "{} bytes at {addr} overflow the address space",
                bytes.len()
            )));
        }
        Ok(bytes
            .chunks(WRITE_CHUNK)
            .enumerate()
            .map(|(i, c)| MemoryWrite {
                mem_id,
                addr: addr + (i * WRITE_CHUNK) as u32,
                data: c.to_vec(),
            })
            .collect())
    }
}

/// The firmware's rules for a trajectory definition (it checks none of them itself and would
/// read past its 4096-byte array).
pub(crate) fn check_definition(kind: TrajectoryKind, offset: u32, pieces: u8) -> Result<(), WireError> {
    let offset = offset as usize;
    if offset >= TRAJECTORY_MEMORY_SIZE {
        return Err(WireError::Memory(format!(
            "offset {offset} is outside the 4096-byte memory"
        )));
    }
    if kind == TrajectoryKind::Raw {
        if !offset.is_multiple_of(4) {
            return Err(WireError::Memory(format!(
                "raw trajectories need a 4-byte aligned offset, got {offset}"
            )));
        }
        if pieces == 0 {
            return Err(WireError::Memory("a raw trajectory needs at least one piece".into()));
        }
        let end = offset + RAW_PIECE_BYTES * usize::from(pieces);
        if end > TRAJECTORY_MEMORY_SIZE {
            return Err(WireError::Memory(format!(
                "offset {offset} + 132·{pieces} = {end} exceeds 4096 bytes"
            )));
        }
    }
    Ok(())
}

/// A trajectory as it sits in the drone's trajectory memory: bytes to upload at `offset`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrajectoryImage {
    /// Raw or compressed layout.
    pub kind: TrajectoryKind,
    pub(crate) offset: u32,
    /// Pieces of the trajectory (the compressed terminator not counted).
    pub pieces: usize,
    /// The bytes, hex in JSON.
    #[serde(with = "super::hex_bytes")]
    pub bytes: Vec<u8>,
}

/// Binomial coefficient for n ≤ 7.
fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Degree-7 Bernstein control points of Σ cⱼ τʲ on [0, T] (exact degree elevation).
pub fn bezier_control_points(c: &[f64; 6], duration: f64) -> [f64; 8] {
    let mut b = [0.0; 8];
    for (k, slot) in b.iter_mut().enumerate() {
        *slot = (0..=k.min(5))
            .map(|j| binomial(k, j) / binomial(7, j) * c[j] * duration.powi(j as i32))
            .sum();
    }
    b
}

impl TrajectoryImage {
    /// Raw `poly4d` pieces at `offset`.
    pub fn raw(pieces: &[Piece], offset: u32) -> Result<Self, WireError> {
        let n = u8::try_from(pieces.len())
            .map_err(|_| WireError::Memory(format!("{} pieces: a definition counts at most 255", pieces.len())))?;
        check_definition(TrajectoryKind::Raw, offset, n)?;
        let mut bytes = Vec::with_capacity(pieces.len() * RAW_PIECE_BYTES);
        for p in pieces {
            for axis in &p.coeffs {
                for (j, c) in axis.iter().enumerate() {
                    bytes.extend(super::f32_field(COEFF_FIELDS[j], *c)?.to_le_bytes());
                }
                bytes.extend([0u8; 8]);
            }
            bytes.extend([0u8; 32]);
            let d = super::f32_field("duration", p.duration)?;
            if d <= 0.0 {
                return Err(WireError::Range {
                    field: "duration",
                    value: p.duration,
                    range: "> 0",
                });
            }
            bytes.extend(d.to_le_bytes());
        }
        Ok(Self {
            kind: TrajectoryKind::Raw,
            offset,
            pieces: pieces.len(),
            bytes,
        })
    }

    /// Compressed pieces at `offset`, ending with the zero-duration terminator.
    pub fn compressed(pieces: &[Piece], offset: u32) -> Result<Self, WireError> {
        let bytes = compressed_bytes(pieces)?;
        let end = offset as usize + bytes.len();
        if end > TRAJECTORY_MEMORY_SIZE {
            return Err(WireError::Memory(format!(
                "a compressed image of {} bytes at offset {offset} ends at {end}, past 4096 bytes",
                bytes.len()
            )));
        }
        Ok(Self {
            kind: TrajectoryKind::Compressed,
            offset,
            pieces: pieces.len(),
            bytes,
        })
    }

    /// Raw when it fits, compressed otherwise; [`WireError::DoesNotFit`] when neither does.
    pub fn fit(pieces: &[Piece], offset: u32) -> Result<Self, WireError> {
        let raw_bytes = pieces.len() * RAW_PIECE_BYTES;
        if offset as usize + raw_bytes <= TRAJECTORY_MEMORY_SIZE && offset.is_multiple_of(4) && pieces.len() <= 255 {
            return Self::raw(pieces, offset);
        }
        let compressed = compressed_bytes(pieces)?.len();
        if offset as usize + compressed > TRAJECTORY_MEMORY_SIZE {
            return Err(WireError::DoesNotFit {
                pieces: pieces.len(),
                offset,
                raw_bytes,
                compressed_bytes: compressed,
            });
        }
        Self::compressed(pieces, offset)
    }

    /// The define-trajectory command for this image under `id`.
    pub(crate) fn definition(&self, id: u8) -> Result<HlCommand, WireError> {
        let pieces = match self.kind {
            TrajectoryKind::Raw => {
                u8::try_from(self.pieces).map_err(|_| WireError::Memory("too many pieces".into()))?
            }
            // Ignored by the firmware: the image ends at its zero-duration piece.
            TrajectoryKind::Compressed => 0,
        };
        Ok(HlCommand::DefineTrajectory {
            id,
            kind: self.kind,
            offset: self.offset,
            pieces,
        })
    }
}

/// The compressed encoding of `pieces`, terminator included, whatever its size.
fn compressed_bytes(pieces: &[Piece]) -> Result<Vec<u8>, WireError> {
    let first = pieces.first().ok_or(WireError::Memory("no pieces".into()))?;
    let mut bytes = Vec::new();
    let mut prev = [0i16; 3];
    for (slot, axis) in prev.iter_mut().zip(&first.coeffs) {
        *slot = quantise_i16("start position", axis[0], 1000.0)?;
        bytes.extend(slot.to_le_bytes());
    }
    bytes.extend(0i16.to_le_bytes());
    for p in pieces {
        let ms = (p.duration * 1000.0).round();
        if !(p.duration.is_finite() && (1.0..=65535.0).contains(&ms)) {
            return Err(WireError::Range {
                field: "compressed piece duration",
                value: p.duration,
                range: "0.001 to 65.535 s",
            });
        }
        let mut format = 0u8;
        let mut points = Vec::new();
        for a in 0..3 {
            let b = bezier_control_points(&p.coeffs[a], p.duration);
            let q: Vec<i16> = b[1..]
                .iter()
                .map(|v| quantise_i16("control point", *v, 1000.0))
                .collect::<Result<_, _>>()?;
            if q.iter().any(|v| *v != prev[a]) {
                format |= 3 << (2 * a);
                points.extend(q.iter().flat_map(|v| v.to_le_bytes()));
                prev[a] = q[6];
            }
        }
        bytes.push(format);
        bytes.extend((ms as u16).to_le_bytes());
        bytes.extend(points);
    }
    bytes.extend(COMPRESSED_TERMINATOR);
    Ok(bytes)
}

const COEFF_FIELDS: [&str; 6] = [
    "coefficient c0",
    "coefficient c1",
    "coefficient c2",
    "coefficient c3",
    "coefficient c4",
    "coefficient c5",
];

/// One raw piece as the firmware reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct RawPiece {
    /// x, y, z, yaw; c₀…c₇ each.
    pub coeffs: [[f32; 8]; 4],
    /// Seconds.
    pub duration: f32,
}

/// Reads raw pieces back from image bytes.
pub fn decode_raw(bytes: &[u8]) -> Result<Vec<RawPiece>, WireError> {
    if bytes.is_empty() || !bytes.len().is_multiple_of(RAW_PIECE_BYTES) {
        return Err(WireError::Length {
            what: "raw image (a multiple of 132 bytes)",
            expected: RAW_PIECE_BYTES * bytes.len().div_ceil(RAW_PIECE_BYTES).max(1),
            found: bytes.len(),
        });
    }
    Ok(bytes
        .chunks(RAW_PIECE_BYTES)
        .map(|c| {
            let mut r = Reader::new(c);
            let coeffs = std::array::from_fn(|_| std::array::from_fn(|_| r.f32()));
            RawPiece {
                coeffs,
                duration: r.f32(),
            }
        })
        .collect())
}

/// One compressed piece: per axis (x, y, z, yaw) the control points after the first, in m
/// and rad (0, 1, 3 or 7 of them).
#[derive(Clone, Debug, PartialEq)]
pub struct CompressedPiece {
    /// Duration, milliseconds.
    pub duration_ms: u16,
    /// The control points per axis (x, y, z, yaw).
    pub points: [Vec<f64>; 4],
}

/// A decoded compressed image.
#[derive(Clone, Debug, PartialEq)]
pub struct CompressedTrajectory {
    /// Start x, y, z (m) and yaw (rad).
    pub start: [f64; 4],
    /// The pieces in order.
    pub pieces: Vec<CompressedPiece>,
}

/// Reads a compressed image up to its zero-duration piece, which must be present.
pub fn decode_compressed(bytes: &[u8]) -> Result<CompressedTrajectory, WireError> {
    let short = |needed: usize| WireError::Length {
        what: "compressed image",
        expected: needed,
        found: bytes.len(),
    };
    if bytes.len() < COMPRESSED_START_BYTES {
        return Err(short(COMPRESSED_START_BYTES));
    }
    let mut r = Reader::new(bytes);
    let start = [
        f64::from(r.i16()) / 1000.0,
        f64::from(r.i16()) / 1000.0,
        f64::from(r.i16()) / 1000.0,
        f64::from(r.i16()) / YAW_SCALE,
    ];
    let mut at = COMPRESSED_START_BYTES;
    let mut pieces = Vec::new();
    loop {
        if at + 3 > bytes.len() {
            return Err(WireError::Memory(
                "compressed image without its zero-duration terminator".into(),
            ));
        }
        let format = bytes[at];
        let duration_ms = u16::from_le_bytes([bytes[at + 1], bytes[at + 2]]);
        at += 3;
        if duration_ms == 0 {
            break;
        }
        let mut points: [Vec<f64>; 4] = Default::default();
        for (a, axis) in points.iter_mut().enumerate() {
            let count = [0, 1, 3, 7][usize::from((format >> (2 * a)) & 3)];
            if at + 2 * count > bytes.len() {
                return Err(short(at + 2 * count));
            }
            let scale = if a == 3 { YAW_SCALE } else { 1000.0 };
            let mut r = Reader::new(&bytes[at..at + 2 * count]);
            *axis = (0..count).map(|_| f64::from(r.i16()) / scale).collect();
            at += 2 * count;
        }
        pieces.push(CompressedPiece { duration_ms, points });
    }
    Ok(CompressedTrajectory { start, pieces })
}
