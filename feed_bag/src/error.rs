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
    /// An MCAP error; its I/O errors become [`BagError::Io`], so the message says what the
    /// system said ("No space left on device") instead of the mcap crate's "I/O error from
    /// writing, or reading a compression stream".
    pub(crate) fn mcap(path: impl Into<PathBuf>, source: mcap::McapError) -> Self {
        match source {
            mcap::McapError::Io(e) => BagError::Io { path: path.into(), source: e },
            source => BagError::Mcap { path: path.into(), source },
        }
    }

    /// The file system is full (ENOSPC) or over quota (EDQUOT): the path it happened on.
    pub fn no_space(&self) -> Option<&std::path::Path> {
        match self {
            BagError::Io { path, source } if matches!(source.raw_os_error(), Some(libc_enospc::ENOSPC | libc_enospc::EDQUOT)) => {
                Some(path)
            }
            _ => None,
        }
    }
}

/// The two errno values of a full file system (Linux numbering; libc is only a node dependency).
mod libc_enospc {
    pub const ENOSPC: i32 = 28;
    pub const EDQUOT: i32 = 122;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_errors_inside_mcap_say_what_the_system_said() {
        let e = BagError::mcap("/b/x.mcap", mcap::McapError::Io(std::io::Error::from_raw_os_error(28)));
        assert!(e.to_string().starts_with("/b/x.mcap: No space left on device"), "{e}");
        assert_eq!(e.no_space(), Some(std::path::Path::new("/b/x.mcap")));
        assert_eq!(BagError::io("/b", std::io::Error::from_raw_os_error(13)).no_space(), None);
    }
}
