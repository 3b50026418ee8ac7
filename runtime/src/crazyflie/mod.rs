//! The Crazyflie command stream: byte-exact encoders and decoders, no I/O.
//!
//! - [`crtp`]: packets and header bytes;
//! - [`hl`]: the high-level commander (take-off, land, go-to, define/start trajectory, stop);
//! - [`generic`]: the generic commander (full-state and position setpoints with quaternion
//!   compression, stop, notify-setpoint-stop);
//! - [`memory`]: memory-write packets and trajectory memory images (raw `poly4d` and
//!   compressed Bézier), with decoders for both;
//! - [`script`]: per-drone flight scripts built from a [`Plan`](crate::plan::Plan), the
//!   timestamped command logs `stlc export` writes and the live sender replays;
//! - [`crazyswarm`]: uav_trajectories / Crazyswarm2 CSV.
//!
//! Every encoder range-checks every field, produces the exact payload length the firmware
//! expects (a wrong generic-commander length trips an assert that resets a drone in flight) and
//! returns errors as values. Firmware limits are enforced here: 4096 bytes of trajectory
//! memory, `offset + 132·n ≤ 4096` for raw trajectories at 4-byte aligned offsets, and
//! trajectory ids below the firmware's count ([`Firmware`]).
//!
//! Byte layouts follow the firmware's CRTP protocol version 12; all multi-byte fields are
//! little-endian and packed.

// Axis loops index several per-axis arrays at once; an index reads better than zips there.
#![allow(clippy::needless_range_loop)]

pub mod crazyswarm;
pub mod crtp;
pub mod generic;
pub mod hl;
pub mod memory;
pub mod script;

use thiserror::Error;

pub use crtp::Packet;

/// Which firmware the commands are for: only the number of trajectory definitions differs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Firmware {
    /// 2024.10 and later: 31 trajectory ids (0–30).
    #[default]
    Current,
    /// Before 2024.10: 10 trajectory ids (0–9); a start with a larger id silently flies nothing.
    Before2024_10,
}

impl Firmware {
    /// The number of trajectory definitions (`NUM_TRAJECTORY_DEFINITIONS`): ids are below it.
    pub fn trajectory_ids(self) -> u8 {
        match self {
            Firmware::Current => 31,
            Firmware::Before2024_10 => 10,
        }
    }
}

/// Why a command cannot be encoded or a payload cannot be decoded.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum WireError {
    /// A value outside what its wire field can encode.
    #[error("{field} = {value} is out of range {range}")]
    Range {
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// The range the field accepts, as text.
        range: &'static str,
    },
    /// A NaN or infinite value for a wire field.
    #[error("{field} is not finite")]
    NotFinite {
        /// The field.
        field: &'static str,
    },
    /// A payload longer than CRTP allows.
    #[error("a CRTP payload holds at most 30 bytes, got {len}")]
    PayloadTooLong {
        /// The payload's length.
        len: usize,
    },
    /// A packet or memory image of the wrong length for its kind.
    #[error("{what}: expected {expected} bytes, found {found}")]
    Length {
        /// What was being decoded.
        what: &'static str,
        /// Bytes it needs.
        expected: usize,
        /// Bytes given.
        found: usize,
    },
    #[error(
        "expected a packet on port {expected_port} channel {expected_channel}, found port {port} channel {channel}"
    )]
    /// A packet on another port or channel than the decoder reads.
    WrongPort {
        /// Port the decoder reads.
        expected_port: u8,
        /// Channel the decoder reads.
        expected_channel: u8,
        /// Port of the packet.
        port: u8,
        /// Channel of the packet.
        channel: u8,
    },
    /// An unknown command byte or enum value.
    #[error("unknown {what} {value}")]
    Unknown {
        /// Which kind of value.
        what: &'static str,
        /// The byte.
        value: u8,
    },
    /// A trajectory id the firmware has no slot for.
    #[error("trajectory id {id} is not below {limit} (the firmware's number of trajectory definitions)")]
    TrajectoryId {
        /// The id.
        id: u8,
        /// The number of trajectory definitions.
        limit: u8,
    },
    /// The trajectory memory image is inconsistent (the message says how).
    #[error("trajectory memory: {0}")]
    Memory(String),
    #[error(
        "{pieces} pieces do not fit in the 4096-byte trajectory memory at offset {offset}: raw needs {raw_bytes} bytes, compressed {compressed_bytes}"
    )]
    /// A trajectory too large for the trajectory memory in both encodings.
    DoesNotFit {
        /// Pieces in the trajectory.
        pieces: usize,
        /// Where the upload would start, bytes.
        offset: u32,
        /// Bytes the raw (uncompressed) encoding needs.
        raw_bytes: usize,
        /// Bytes the compressed encoding needs.
        compressed_bytes: usize,
    },
}

/// An f64 as the f32 a packet carries, rejecting non-finite values and overflow.
pub(crate) fn f32_field(field: &'static str, v: f64) -> Result<f32, WireError> {
    let f = v as f32;
    if v.is_finite() && f.is_finite() {
        Ok(f)
    } else {
        Err(WireError::NotFinite { field })
    }
}

/// A finite f32 field.
pub(crate) fn finite(field: &'static str, v: f32) -> Result<f32, WireError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(WireError::NotFinite { field })
    }
}

/// `round(v · scale)` as an int16, rejecting values outside its range.
pub(crate) fn quantise_i16(field: &'static str, v: f64, scale: f64) -> Result<i16, WireError> {
    if !v.is_finite() {
        return Err(WireError::NotFinite { field });
    }
    let q = (v * scale).round();
    if q < f64::from(i16::MIN) || q > f64::from(i16::MAX) {
        return Err(WireError::Range {
            field,
            value: v,
            range: "int16 after scaling (about ±32.767 m, m/s or m/s²)",
        });
    }
    Ok(q as i16)
}

/// Lower-case hex of `bytes`.
pub fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Bytes of a hex string (either case, no separators).
pub fn from_hex(text: &str) -> Result<Vec<u8>, WireError> {
    let bad = || WireError::Memory(format!("`{text}` is not an even number of hex digits"));
    if !text.len().is_multiple_of(2) || !text.is_ascii() {
        return Err(bad());
    }
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).map_err(|_| bad()))
        .collect()
}

/// Serde helper: bytes as a hex string.
pub(crate) mod hex_bytes {
    pub(crate) fn serialize<S: serde::Serializer>(bytes: &[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::to_hex(bytes))
    }
    pub(crate) fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        let text = <String as serde::Deserialize>::deserialize(d)?;
        super::from_hex(&text).map_err(serde::de::Error::custom)
    }
}
