//! The one codec of the wire: a 6-byte envelope (magic, protocol version, message kind) and a bincode body.
//!
//! ```text
//! | 'C' 'C' | version: u16 LE | kind: u8 | reserved: u8 = 0 | bincode (standard config) body |
//! ```

use crate::validate::{Validate, ValidationError};
use serde::Serialize;
use serde::de::DeserializeOwned;
use thiserror::Error;

/// Bumped on every incompatible change of any message.
pub const PROTOCOL_VERSION: u16 = 2;

const MAGIC: [u8; 2] = *b"CC";
const HEADER_LEN: usize = 6;

/// Hard ceiling for any payload, before the per-kind limit: a 1024×1024 RGB + depth frame plus headroom.
pub const MAX_PAYLOAD_BYTES: usize = 8 * 1024 * 1024;

/// Which message a payload holds; one value per message type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MessageKind {
    SensorFrame = 1,
    UavState = 2,
    Tick = 3,
    PoseCommand = 4,
    SpawnRequest = 5,
    DespawnRequest = 6,
    DetectionReport = 7,
    StepContributions = 8,
    GroundTruth = 9,
    PeerFootprint = 10,
    PeerStatus = 11,
    StepCameras = 12,
}

/// A type that travels on the wire.
pub trait Message: Serialize + DeserializeOwned + Validate {
    const KIND: MessageKind;
    /// Largest encoded size accepted for this kind, header included.
    const MAX_BYTES: usize;
}

/// Why a payload was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DecodeError {
    #[error("payload of {0} bytes is shorter than the {HEADER_LEN}-byte header")]
    TooShort(usize),
    #[error("payload does not start with the ConvCAO magic bytes")]
    BadMagic,
    #[error("protocol version {got}, this build speaks {PROTOCOL_VERSION}")]
    Version { got: u16 },
    #[error("payload holds message kind {got}, expected {expected:?}")]
    WrongKind { got: u8, expected: MessageKind },
    #[error("payload of {len} bytes exceeds the {max}-byte limit for {kind:?}")]
    Oversized { len: usize, max: usize, kind: MessageKind },
    #[error("body does not decode: {0}")]
    Malformed(String),
    #[error("{0} trailing bytes after the body")]
    TrailingBytes(usize),
    #[error("invalid content: {0}")]
    Invalid(#[from] ValidationError),
}

impl DecodeError {
    /// A short stable label for counters and logs.
    pub fn label(&self) -> &'static str {
        match self {
            Self::TooShort(_) => "too_short",
            Self::BadMagic => "bad_magic",
            Self::Version { .. } => "version",
            Self::WrongKind { .. } => "wrong_kind",
            Self::Oversized { .. } => "oversized",
            Self::Malformed(_) => "malformed",
            Self::TrailingBytes(_) => "trailing_bytes",
            Self::Invalid(_) => "invalid",
        }
    }
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_PAYLOAD_BYTES>()
}

/// Encodes a message with its envelope.
///
/// Encoding of the project's own types cannot fail; a failure would be a bug, so it panics with the reason.
pub fn encode<M: Message>(message: &M) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    out.push(M::KIND as u8);
    out.push(0);
    bincode::serde::encode_into_std_write(message, &mut out, config())
        .unwrap_or_else(|e| panic!("encoding {:?} failed: {e}", M::KIND));
    out
}

/// Decodes and validates an untrusted payload. Never panics.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::TooShort(bytes.len()));
    }
    if bytes[0..2] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let version = u16::from_le_bytes([bytes[2], bytes[3]]);
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::Version { got: version });
    }
    if bytes[4] != M::KIND as u8 {
        return Err(DecodeError::WrongKind { got: bytes[4], expected: M::KIND });
    }
    if bytes.len() > M::MAX_BYTES {
        return Err(DecodeError::Oversized { len: bytes.len(), max: M::MAX_BYTES, kind: M::KIND });
    }
    let body = &bytes[HEADER_LEN..];
    let (message, read): (M, usize) =
        bincode::serde::decode_from_slice(body, config()).map_err(|e| DecodeError::Malformed(e.to_string()))?;
    if read != body.len() {
        return Err(DecodeError::TrailingBytes(body.len() - read));
    }
    message.validate()?;
    Ok(message)
}
