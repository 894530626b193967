//! One error type for the whole crate, with the path or topic that caused it.
use std::path::PathBuf;

/// Everything that can go wrong while writing, reading or repairing a bag.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("bag directory {path} already exists and is not empty; refusing to overwrite it")]
    AlreadyExists { path: PathBuf },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: MCAP error: {source}")]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{path} is not an MCAP file ({reason})")]
    NotMcap { path: PathBuf, reason: String },
    #[error("{path} has no .mcap files")]
    NoFiles { path: PathBuf },
    #[error("{path} is listed in metadata.yaml but does not exist")]
    MissingFile { path: PathBuf },
    #[error("{path}: metadata.yaml is malformed: {reason}")]
    BadMetadata { path: PathBuf, reason: String },
    #[error("invalid topic {topic:?}: {reason}")]
    InvalidTopic { topic: String, reason: String },
    #[error("topic {topic:?} was already added with a different type, schema, hash or QoS")]
    ConflictingTopic { topic: String },
    #[error("unknown topic id {0}")]
    UnknownTopic(usize),
    #[error("message on {topic:?} is not CDR: it must start with the 4-byte encapsulation header (00 01 00 00 for little-endian), got {len} byte(s)")]
    NotCdr { topic: String, len: usize },
    #[error("invalid QoS profile text: {reason}")]
    BadQos { reason: String },
    #[error("invalid bag options: {reason}")]
    BadOptions { reason: String },
    #[error("topic {topic:?} carries {expected}, not {got}")]
    TypeMismatch { topic: String, expected: String, got: &'static str },
    #[error("cannot encode a message for {topic:?}: {reason}")]
    Encode { topic: String, reason: String },
    #[error("cannot decode a message of {topic:?}: {reason}")]
    Decode { topic: String, reason: String },
    #[error("the writer already finished; no more writes")]
    Closed,
}

impl BagError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        BagError::Io { path: path.into(), source }
    }
    pub(crate) fn mcap(path: impl Into<PathBuf>, source: mcap::McapError) -> Self {
        BagError::Mcap { path: path.into(), source }
    }
}
