//! feedctl's typed errors and the exit code each maps to.

use std::time::Duration;

/// Exit codes (also listed in `feedctl --help`).
pub mod exit {
    pub const OK: i32 = 0;
    /// The node refused the request (e.g. a parameter set failed) or a middleware failure.
    pub const FAILED: i32 = 1;
    /// Bad command line or environment (clap uses 2 too).
    pub const USAGE: i32 = 2;
    /// No node or peer answered within `--timeout`.
    pub const NO_PEER: i32 = 3;
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input on the command line or in the environment.
    #[error("{0}")]
    Usage(String),
    /// Nothing answered: no matched subscriber, no service, no message.
    #[error("timed out after {:.1} s waiting for {what}", timeout.as_secs_f64())]
    Timeout { what: String, timeout: Duration },
    /// The node answered and refused, or answered "not set".
    #[error("{0}")]
    Refused(String),
    /// A DDS entity could not be created or written.
    #[error("DDS: {0}")]
    Dds(String),
    /// stdout closed (e.g. `feedctl echo state | head`): not an error for the user.
    #[error("output closed")]
    OutputClosed,
}

impl Error {
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Usage(_) => exit::USAGE,
            Error::Timeout { .. } => exit::NO_PEER,
            Error::Refused(_) | Error::Dds(_) => exit::FAILED,
            Error::OutputClosed => exit::OK,
        }
    }
    /// A closure for `map_err`: "DDS: <what>: <error>".
    pub fn dds<E: std::fmt::Display>(what: &str) -> impl FnOnce(E) -> Error + '_ {
        move |e| Error::Dds(format!("{what}: {e}"))
    }
}

impl From<feed_ros::NameError> for Error {
    fn from(e: feed_ros::NameError) -> Self {
        Error::Usage(e.0)
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            Error::OutputClosed
        } else {
            Error::Dds(format!("writing output: {e}"))
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
