//! The one error type of `shoal-link`.

#[cfg(feature = "std")]
use std::string::String;

/// Every way an encode, a decode, a session or a transport can fail.
///
/// The frame-level variants (`Cobs` .. `Incomplete`) are what the streaming
/// decoder reports for a dropped frame; [`crate::DecoderStats`] counts each.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A physical value was NaN or infinite.
    #[error("{field} is not finite")]
    NotFinite {
        /// The field concerned.
        field: &'static str,
    },
    /// A physical value is outside the representable range of its field.
    #[error("{field} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The field concerned.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The smallest encodable value.
        min: f64,
        /// The largest encodable value.
        max: f64,
    },
    /// An integer field (id, flags) is outside its range.
    #[error("{field} = {value} is out of range (max {max})")]
    FieldRange {
        /// The field concerned.
        field: &'static str,
        /// The value given.
        value: u32,
        /// Its maximum.
        max: u32,
    },
    /// The output buffer is too small.
    #[error("output buffer too small: {needed} bytes needed")]
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
    },
    /// The bytes between two zero delimiters are not valid COBS.
    #[error("invalid COBS encoding")]
    Cobs,
    /// More bytes than the longest frame arrived without a delimiter.
    #[error("frame too long (no delimiter within {max} bytes)")]
    TooLong {
        /// The longest encoded frame.
        max: usize,
    },
    /// A frame shorter than header and CRC.
    #[error("frame too short ({len} bytes)")]
    TooShort {
        /// Decoded length.
        len: usize,
    },
    /// The protocol version nibble is not ours.
    #[error("unknown protocol version {0}")]
    BadVersion(u8),
    /// The message id is not defined.
    #[error("unknown message id {0}")]
    UnknownMessage(u8),
    /// The payload length does not match the message id.
    #[error("message {msg_id}: payload of {len} bytes, expected {expected}")]
    BadLength {
        /// The message id.
        msg_id: u8,
        /// Received payload length.
        len: usize,
        /// The fixed length of that message.
        expected: usize,
    },
    /// The CRC does not match.
    #[error("CRC mismatch: computed {computed:#06x}, received {received:#06x}")]
    Crc {
        /// CRC computed over the received bytes (with the message's CRC_EXTRA).
        computed: u16,
        /// CRC carried by the frame.
        received: u16,
    },
    /// A payload field holds an undefined value (an enumeration out of range).
    #[error("invalid value {value} in field {field}")]
    BadPayload {
        /// The field concerned.
        field: &'static str,
        /// The raw value.
        value: u8,
    },
    /// A single-frame decode found bytes after the frame.
    #[error("trailing bytes after the frame")]
    TrailingBytes,
    /// A single-frame decode ended before the frame's closing delimiter (cut off).
    #[error("truncated frame (no closing delimiter)")]
    Incomplete,
    /// An I/O error of a transport.
    #[cfg(feature = "std")]
    #[error("I/O error: {message}")]
    Io {
        /// The kind of I/O error.
        kind: std::io::ErrorKind,
        /// Its message.
        message: String,
    },
    /// A command was not acknowledged after all its tries, or a read timed out.
    #[cfg(feature = "std")]
    #[error("timed out: {0}")]
    Timeout(String),
    /// The peer acknowledged a command with a negative result.
    #[cfg(feature = "std")]
    #[error("command rejected by the peer: {0:?}")]
    Rejected(crate::AckResult),
    /// Invalid configuration or argument (session, radio, budget, JSON message).
    #[cfg(feature = "std")]
    #[error("invalid parameter: {0}")]
    Parameter(String),
    /// Writing an MCAP file failed.
    #[cfg(feature = "std")]
    #[error("MCAP: {0}")]
    Mcap(String),
}

#[cfg(feature = "std")]
impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io {
            kind: e.kind(),
            message: e.to_string(),
        }
    }
}

#[cfg(feature = "std")]
impl From<serialport::Error> for Error {
    fn from(e: serialport::Error) -> Self {
        let kind = match e.kind() {
            serialport::ErrorKind::Io(k) => k,
            serialport::ErrorKind::NoDevice => std::io::ErrorKind::NotFound,
            serialport::ErrorKind::InvalidInput => std::io::ErrorKind::InvalidInput,
            serialport::ErrorKind::Unknown => std::io::ErrorKind::Other,
        };
        Error::Io {
            kind,
            message: e.to_string(),
        }
    }
}

#[cfg(feature = "std")]
impl From<mcap::McapError> for Error {
    fn from(e: mcap::McapError) -> Self {
        Error::Mcap(e.to_string())
    }
}

#[cfg(feature = "std")]
impl From<foxglove::FoxgloveError> for Error {
    fn from(e: foxglove::FoxgloveError) -> Self {
        Error::Mcap(e.to_string())
    }
}

/// Result type of `shoal-link`.
pub type Result<T, E = Error> = core::result::Result<T, E>;
