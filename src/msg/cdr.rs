//! CDR (XCDR1, as ROS 2 middlewares send it) with the 4-byte encapsulation header.

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;
use thiserror::Error;

/// Encapsulation header of plain CDR, little endian (`CDR_LE`).
pub const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why bytes do not decode as the expected message.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CdrError {
    #[error("{type_name}: {len} bytes is shorter than the 4-byte encapsulation header")]
    TooShort { type_name: String, len: usize },
    #[error(
        "{type_name}: unsupported encapsulation {id:02x}{:02x} (expected CDR_LE 0001 or CDR_BE 0000)",
        id2
    )]
    Encapsulation { type_name: String, id: u8, id2: u8 },
    #[error("{type_name}: payload does not decode: {reason}")]
    Payload { type_name: String, reason: String },
    #[error("{type_name}: {extra} bytes after the message (at most 3 bytes of padding allowed)")]
    TrailingBytes { type_name: String, extra: usize },
    #[error("{type_name}: {len} bytes exceeds the bound of {bound} bytes; not decoded")]
    TooLarge {
        type_name: String,
        len: usize,
        bound: usize,
    },
}

/// Encodes `value` as CDR little endian behind [`HEADER_LE`].
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    let mut out = HEADER_LE.to_vec();
    // Serialising our own message structs (plain fields, sequences, strings) cannot fail.
    let body = cdr_encoding::to_vec::<T, LittleEndian>(value).expect("CDR encodes message structs");
    out.extend_from_slice(&body);
    out
}

/// Decodes a CDR message of type `type_name` from `bytes` (header included).
pub fn decode<T: DeserializeOwned>(type_name: &str, bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::TooShort {
            type_name: type_name.to_owned(),
            len: bytes.len(),
        });
    }
    let body = &bytes[4..];
    let decoded = match (bytes[0], bytes[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (id, id2) => {
            return Err(CdrError::Encapsulation {
                type_name: type_name.to_owned(),
                id,
                id2,
            });
        }
    };
    let (value, used) = decoded.map_err(|e| CdrError::Payload {
        type_name: type_name.to_owned(),
        reason: e.to_string(),
    })?;
    let extra = body.len().saturating_sub(used);
    if extra > 3 {
        return Err(CdrError::TrailingBytes {
            type_name: type_name.to_owned(),
            extra,
        });
    }
    Ok(value)
}
