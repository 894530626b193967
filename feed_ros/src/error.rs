//! Typed errors of the shell.

/// A topic, service, node or namespace name that is not valid, with the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct NameError(pub String);

/// Why a node could not start. Everything the user typed wrong exits with code 2
/// ([`StartError::exit_code`]); DDS failures with 1.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error(transparent)]
    Args(#[from] feed_params::RosArgsError),
    #[error("--log-level: '{0}' is not a level (use debug, info, warn, error or fatal)")]
    LogLevel(String),
    #[error("ROS_DOMAIN_ID='{0}' is not valid: use 0-101 or 215-232")]
    DomainId(String),
    /// ROS_AUTOMATIC_DISCOVERY_RANGE / ROS_LOCALHOST_ONLY with a value the node cannot honour.
    #[error("{0}")]
    Discovery(String),
    /// `cpu_affinity` names a CPU this process may not use.
    #[error("{0}")]
    Scheduling(String),
    #[error("{0}")]
    Name(#[from] NameError),
    /// A params file that cannot be read or parsed, an unknown parameter or a bad value.
    #[error("{0}")]
    Params(String),
    /// The node's configuration builder rejected the start-up parameters.
    #[error("invalid configuration: {0}")]
    Invalid(String),
    #[error("NodeShell::start must be called inside a tokio runtime")]
    NoRuntime,
    #[error("DDS: {0}")]
    Dds(String),
}

impl StartError {
    /// 2 for bad arguments, parameters or environment; 1 for middleware failures.
    pub fn exit_code(&self) -> i32 {
        match self {
            StartError::Dds(_) | StartError::NoRuntime => crate::exit::FAILURE,
            _ => crate::exit::USAGE,
        }
    }

    /// Prints the error to stderr and returns [`StartError::exit_code`], for a node's `run`.
    pub fn report(&self) -> i32 {
        eprintln!("error: {self}");
        self.exit_code()
    }

    /// Prints the error to stderr and exits the process with [`StartError::exit_code`].
    pub fn exit(&self) -> ! {
        std::process::exit(self.report())
    }
}

/// Errors after start-up: creating topics, waiting for peers.
#[derive(Debug, thiserror::Error)]
pub enum ShellError {
    #[error("{0}")]
    Name(#[from] NameError),
    #[error("cannot create {what} '{topic}': {reason}")]
    Create { what: &'static str, topic: String, reason: String },
    #[error("timed out after {timeout:?} waiting for {wanted} matched {what} on {topic} (have {have})")]
    Timeout { what: &'static str, topic: String, wanted: usize, have: usize, timeout: std::time::Duration },
}
