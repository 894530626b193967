//! /rosout logging (and the same line on stderr, as rcl's console output does).

use crate::clock::NodeClock;
use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};
use std::sync::Arc;

/// Severity threshold, from `--log-level`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Debug = 10,
    Info = 20,
    Warn = 30,
    Error = 40,
    Fatal = 50,
}

impl Level {
    /// Parses `debug`, `INFO`, … (also `name:=level`, taking the level).
    pub fn parse(s: &str) -> Option<Level> {
        let level = s.rsplit_once(":=").map_or(s, |(_, l)| l);
        match level.to_ascii_lowercase().as_str() {
            "debug" => Some(Level::Debug),
            "info" => Some(Level::Info),
            "warn" | "warning" => Some(Level::Warn),
            "error" => Some(Level::Error),
            "fatal" => Some(Level::Fatal),
            _ => None,
        }
    }
    fn ros(self) -> LogLevel {
        match self {
            Level::Debug => LogLevel::Debug,
            Level::Info => LogLevel::Info,
            Level::Warn => LogLevel::Warn,
            Level::Error => LogLevel::Error,
            Level::Fatal => LogLevel::Fatal,
        }
    }
    fn tag(self) -> &'static str {
        match self {
            Level::Debug => "DEBUG",
            Level::Info => "INFO",
            Level::Warn => "WARN",
            Level::Error => "ERROR",
            Level::Fatal => "FATAL",
        }
    }
}

/// A cloneable, `Send` logger for the node: each record below the threshold is dropped, the others
/// go to /rosout (stamped with the node's ROS time) and to stderr as `[LEVEL] [time] [name]: msg`.
/// Meant for start-up, configuration changes and warnings, not for the per-cycle path.
#[derive(Clone)]
pub struct Logger {
    handle: Arc<NodeLoggingHandle>,
    name: Arc<str>,
    clock: NodeClock,
    threshold: Level,
}

impl Logger {
    pub(crate) fn new(handle: NodeLoggingHandle, name: String, clock: NodeClock, threshold: Level) -> Logger {
        Logger { handle: Arc::new(handle), name: name.into(), clock, threshold }
    }

    /// The rcl logger name, e.g. `arm1.feed_controller`.
    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn threshold(&self) -> Level {
        self.threshold
    }

    #[track_caller]
    pub fn log(&self, level: Level, msg: &str) {
        if level < self.threshold {
            return;
        }
        let at = std::panic::Location::caller();
        let stamp = self.clock.now();
        eprintln!("[{}] [{:.9}] [{}]: {msg}", level.tag(), stamp.to_nanos() as f64 * 1e-9, self.name);
        self.handle.rosout_raw(stamp, level.ros(), &self.name, msg, at.file(), "", at.line());
    }
    #[track_caller]
    pub fn debug(&self, msg: &str) {
        self.log(Level::Debug, msg)
    }
    #[track_caller]
    pub fn info(&self, msg: &str) {
        self.log(Level::Info, msg)
    }
    #[track_caller]
    pub fn warn(&self, msg: &str) {
        self.log(Level::Warn, msg)
    }
    #[track_caller]
    pub fn error(&self, msg: &str) {
        self.log(Level::Error, msg)
    }
}
