//! CRTP packets: one header byte (`port << 4 | channel`) and at most 30 payload bytes.

use super::WireError;

/// The largest payload of one packet.
pub(crate) const MAX_PAYLOAD: usize = 30;

/// The ports this module speaks.
pub mod port {
    /// Parameters.
    pub const PARAM: u8 = 2;
    /// Memory access (trajectory uploads).
    pub const MEMORY: u8 = 4;
    /// Logging.
    pub const LOG: u8 = 5;
    /// Generic commander: setpoints on channel 0, meta-commands on channel 1.
    pub const GENERIC_COMMANDER: u8 = 7;
    /// High-level commander (channel 0).
    pub const HIGH_LEVEL_COMMANDER: u8 = 8;
    /// Platform services (protocol version on channel 1).
    pub const PLATFORM: u8 = 13;
}

/// One CRTP packet.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Packet {
    /// The port (0–15), e.g. [`port::HIGH_LEVEL_COMMANDER`].
    pub port: u8,
    /// The channel (0–3).
    pub channel: u8,
    /// At most 30 payload bytes.
    pub payload: Vec<u8>,
}

impl Packet {
    /// A packet, range-checked: port < 16, channel < 4, payload ≤ 30 bytes.
    pub fn new(port: u8, channel: u8, payload: Vec<u8>) -> Result<Self, WireError> {
        if port > 15 {
            return Err(WireError::Range {
                field: "port",
                value: f64::from(port),
                range: "0..=15",
            });
        }
        if channel > 3 {
            return Err(WireError::Range {
                field: "channel",
                value: f64::from(channel),
                range: "0..=3",
            });
        }
        if payload.len() > MAX_PAYLOAD {
            return Err(WireError::PayloadTooLong { len: payload.len() });
        }
        Ok(Self { port, channel, payload })
    }

    /// The header byte. stlc leaves the link-layer bits 2–3 clear, as crazyflie-lib does
    /// (cflib sets them; the firmware ignores them).
    pub fn header(&self) -> u8 {
        (self.port << 4) | self.channel
    }

    /// Header then payload: what goes on the link.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(1 + self.payload.len());
        v.push(self.header());
        v.extend_from_slice(&self.payload);
        v
    }

    /// Reads header + payload; the link-layer bits of the header may be set or clear.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, WireError> {
        let (&header, payload) = bytes.split_first().ok_or(WireError::Length {
            what: "CRTP packet",
            expected: 1,
            found: 0,
        })?;
        Self::new(header >> 4, header & 0x03, payload.to_vec())
    }
}

/// Little-endian field readers for the decoders.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        out.copy_from_slice(&self.bytes[self.at..self.at + N]);
        self.at += N;
        out
    }
    pub(crate) fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    pub(crate) fn bool(&mut self) -> bool {
        self.u8() != 0
    }
    pub(crate) fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.take())
    }
    pub(crate) fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    pub(crate) fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
}

/// Checks an exact payload length before a decoder reads it.
pub(crate) fn expect_len(what: &'static str, payload: &[u8], expected: usize) -> Result<(), WireError> {
    if payload.len() == expected {
        Ok(())
    } else {
        Err(WireError::Length {
            what,
            expected,
            found: payload.len(),
        })
    }
}
