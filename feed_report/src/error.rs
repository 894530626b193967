//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong while building a series, computing metrics, plotting or reading a bag.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A sample's time is NaN or infinite.
    #[error("sample {index}: time_s = {time_s} is not finite")]
    NonFiniteTime { index: usize, time_s: f64 },
    /// Time went backwards between two pushed samples.
    #[error("sample {index}: time_s = {time_s} s is earlier than the previous sample's {previous_s} s (time must not decrease)")]
    TimeNotMonotonic { index: usize, time_s: f64, previous_s: f64 },
    /// More θ columns asked for than a Sample can carry.
    #[error("theta_count = {count} exceeds the maximum of {max} θ columns")]
    TooManyTheta { count: usize, max: usize },
    /// The command limit must be a positive, finite voltage.
    #[error("command_limit_v = {value} V is invalid: it must be finite and > 0")]
    InvalidCommandLimit { value: f64 },
    /// The metrics window must be a positive, finite duration.
    #[error("window_s = {value} s is invalid: it must be finite and > 0")]
    InvalidWindow { value: f64 },
    /// A convergence threshold must be positive and finite.
    #[error("converge threshold = {value} m is invalid: it must be finite and > 0")]
    InvalidThreshold { value: f64 },
    /// The convergence hold time must be finite and non-negative.
    #[error("converge_hold_s = {value} s is invalid: it must be finite and >= 0")]
    InvalidHold { value: f64 },
    /// A latency value is NaN, infinite or negative.
    #[error("latency_s = {value} s is invalid: it must be finite and >= 0")]
    InvalidLatency { value: f64 },
    /// A controller name is empty.
    #[error("controller name at t = {time_s} s is empty")]
    EmptyControllerName { time_s: f64 },
    /// Metrics or a plot asked of a series with no samples.
    #[error("the series has no samples: nothing to report")]
    EmptySeries,
    /// The plot's image size is too small to draw the panels.
    #[error("plot size {width}x{height} px is too small (at least {min_width}x{min_height})")]
    PlotTooSmall { width: u32, height: u32, min_width: u32, min_height: u32 },
    /// The embedded font could not be registered with plotters.
    #[error("the embedded DejaVuSans font could not be registered with plotters")]
    Font,
    /// plotters failed while drawing or encoding.
    #[error("plotting {path}: {reason}")]
    Plot { path: PathBuf, reason: String },
    /// The bag could not be read.
    #[error("reading bag {path}: {reason}")]
    Bag { path: PathBuf, reason: String },
    /// A message in the bag could not be decoded.
    #[error("bag {path}: message on {topic} at log time {log_time_ns} ns: {reason}")]
    Decode { path: PathBuf, topic: String, log_time_ns: u64, reason: String },
    /// The bag has no controller_state messages.
    #[error("bag {path} has no message on a topic ending in feed/controller_state (topics: {topics})")]
    NoControllerState { path: PathBuf, topics: String },
    /// Writing an output file failed.
    #[error("writing {path}: {source}")]
    Io { path: PathBuf, #[source] source: std::io::Error },
}
