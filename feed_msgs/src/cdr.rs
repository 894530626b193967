//! CDR as rclpy's `serialize_message` writes it: a 4-byte encapsulation header (`00 01 00 00`,
//! CDR little endian) followed by the plain (XCDR1) CDR payload, aligned from the payload's start.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};
use thiserror::Error;

/// Encapsulation identifier of big-endian plain CDR (`00 00`).
pub const ENCAPSULATION_CDR_BE: [u8; 2] = [0x00, 0x00];
/// Encapsulation identifier of little-endian plain CDR (`00 01`), what ROS 2 writes.
pub const ENCAPSULATION_CDR_LE: [u8; 2] = [0x00, 0x01];

/// Why bytes could not be decoded as a message.
#[derive(Debug, Error)]
pub enum CdrError {
    #[error("CDR data of {len} bytes is shorter than the 4-byte encapsulation header")]
    MissingHeader { len: usize },
    #[error("unsupported CDR encapsulation {found:02x?} (expected 00 01 = CDR_LE or 00 00 = CDR_BE)")]
    UnsupportedEncapsulation { found: [u8; 2] },
    #[error("CDR payload of {payload_len} bytes is truncated: {type_name} needs more bytes")]
    Truncated { type_name: &'static str, payload_len: usize },
    #[error("{count} unexpected bytes after a complete {type_name} (payload {payload_len} bytes)")]
    TrailingBytes { type_name: &'static str, count: usize, payload_len: usize },
    #[error("invalid CDR for {type_name}: {source}")]
    Invalid {
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
    #[error("cannot serialize {type_name}: {source}")]
    Serialize {
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
}

/// Serialises `msg` (header `00 01 00 00` + little-endian CDR), as rclpy's `serialize_message`.
pub fn to_cdr<T: Serialize>(msg: &T) -> Vec<u8> {
    let mut buf = Vec::with_capacity(64);
    to_cdr_into(msg, &mut buf);
    buf
}

/// As [`to_cdr`], into `buf` (cleared first; its capacity is reused, so a buffer kept across
/// calls stops allocating once it is large enough).
pub fn to_cdr_into<T: Serialize>(msg: &T, buf: &mut Vec<u8>) {
    if let Err(e) = try_to_cdr_into(msg, buf) {
        // Writing into a Vec cannot fail, and serde-derived structs of sized fields always
        // know their sequence lengths; only a hand-written Serialize impl can get here.
        panic!("{e}");
    }
}

/// As [`to_cdr_into`], returning an error for `Serialize` impls CDR cannot represent
/// (sequences of unknown length, custom errors).
pub fn try_to_cdr_into<T: Serialize>(msg: &T, buf: &mut Vec<u8>) -> Result<(), CdrError> {
    buf.clear();
    buf.extend_from_slice(&ENCAPSULATION_CDR_LE);
    buf.extend_from_slice(&[0, 0]);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut *buf, msg)
        .map_err(|source| CdrError::Serialize { type_name: std::any::type_name::<T>(), source })
}

/// Decodes a message from its encapsulated CDR bytes (little- or big-endian plain CDR).
///
/// Bytes after the complete message are ignored: rclpy's `serialize_message` (rmw_fastrtps)
/// sizes its output by an estimate and leaves a few unwritten bytes at the end (seen: 4 to 8,
/// e.g. after an empty trailing sequence), and rosbag2 records them as they are. Use
/// [`from_cdr_exact`] to refuse them. Truncated or invalid data is an error.
pub fn from_cdr<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    from_cdr_prefix(bytes).map(|(v, _)| v)
}

/// As [`from_cdr`], but bytes after the message are an error ([`CdrError::TrailingBytes`]),
/// except the padding the options field declares (XTypes: its low two bits).
pub fn from_cdr_exact<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    let (value, used) = from_cdr_prefix::<T>(bytes)?;
    let declared_padding = (bytes[3] & 0x03) as usize;
    let rest = bytes.len() - used;
    if rest > declared_padding {
        return Err(CdrError::TrailingBytes {
            type_name: std::any::type_name::<T>(),
            count: rest,
            payload_len: bytes.len() - 4,
        });
    }
    Ok(value)
}

/// Decodes the message at the start of `bytes`; returns it and the number of bytes it used
/// (header included).
pub fn from_cdr_prefix<T: DeserializeOwned>(bytes: &[u8]) -> Result<(T, usize), CdrError> {
    let type_name = std::any::type_name::<T>();
    if bytes.len() < 4 {
        return Err(CdrError::MissingHeader { len: bytes.len() });
    }
    let payload = &bytes[4..];
    let result = match [bytes[0], bytes[1]] {
        ENCAPSULATION_CDR_LE => cdr_encoding::from_bytes::<T, LittleEndian>(payload),
        ENCAPSULATION_CDR_BE => cdr_encoding::from_bytes::<T, BigEndian>(payload),
        found => return Err(CdrError::UnsupportedEncapsulation { found }),
    };
    let (value, used) = result.map_err(|source| match source {
        cdr_encoding::Error::Eof => CdrError::Truncated { type_name, payload_len: payload.len() },
        source => CdrError::Invalid { type_name, source },
    })?;
    Ok((value, used + 4))
}
