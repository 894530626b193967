//! /rosout logging (and the same line on stderr, as rcl's console output does), for the node's
//! own [`Logger`] and, through [`install_library_logger`], for everything ros2-client and RustDDS
//! say through the `log` crate.
//!
//! Levels follow rcutils: every `--log-level` is either `LEVEL` (the default of every logger) or
//! `name:=LEVEL` (that logger and the ones below it, `name.*`; the nearest named ancestor wins).
//! A `log` record's logger name is its target with `::` as `.` (`rustdds::rtps::writer` is
//! `rustdds.rtps.writer`, below `rustdds`). The libraries' loggers default to WARN, whatever the
//! default level: their INFO narrates every discovery step. `--log-level rustdds:=info` opens it.
//!
//! A library record is printed on stderr in the calling thread, but never published from it: the
//! caller may be a DDS thread holding RustDDS's own locks, and publishing /rosout from inside a
//! DDS log call could deadlock or recurse (the publish logs, that log publishes, ...). The
//! record goes through a bounded queue (full: dropped for /rosout, still on stderr) to a task that
//! publishes it at no more than [`ROSOUT_LIBRARY_BURST`] records at once and
//! [`ROSOUT_LIBRARY_RATE_HZ`] a second on average, and says how many it left out; records logged
//! while that task publishes go to stderr only.

use crate::clock::NodeClock;
use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};
use std::cell::Cell;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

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
    /// Parses `debug`, `INFO`, … (also `name:=level`, taking the level; see [`LogLevels`] for
    /// what the name means).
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
    fn from_log(level: log::Level) -> Level {
        match level {
            log::Level::Error => Level::Error,
            log::Level::Warn => Level::Warn,
            log::Level::Info => Level::Info,
            log::Level::Debug | log::Level::Trace => Level::Debug,
        }
    }
    /// The most verbose `log` filter that still passes records of this level and above.
    fn log_filter(self) -> log::LevelFilter {
        match self {
            Level::Debug => log::LevelFilter::Trace,
            Level::Info => log::LevelFilter::Info,
            Level::Warn => log::LevelFilter::Warn,
            Level::Error | Level::Fatal => log::LevelFilter::Error,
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
///
/// Repeated warnings and errors are rate-limited per call site ([`RepeatLimiter`]: a burst of
/// [`REPEAT_BURST`], then [`REPEAT_RATE_HZ`] per second); the first record a site may write again
/// says how many of its records were left out. A flood of bad input (10,000 NaN setpoints a
/// second) writes a handful of lines a second, not one per message.
#[derive(Clone)]
pub struct Logger {
    handle: Arc<NodeLoggingHandle>,
    name: Arc<str>,
    clock: NodeClock,
    threshold: Level,
    repeats: Arc<Mutex<RepeatLimiter>>,
}

/// Records one call site may write at once, and per second after that.
pub const REPEAT_BURST: u32 = 10;
pub const REPEAT_RATE_HZ: f64 = 1.0;

/// What the limiter says about one record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Admit {
    /// Write it; `left_out` records of the same site were dropped before it.
    Write { left_out: u64 },
    /// Drop it (counted).
    Drop,
}

/// Per call site (file, line): a token bucket and the count of records it dropped.
#[derive(Debug, Default)]
pub struct RepeatLimiter {
    sites: std::collections::HashMap<(&'static str, u32), (TokenBucket, u64)>,
}

impl RepeatLimiter {
    pub fn admit(&mut self, file: &'static str, line: u32, now: Instant) -> Admit {
        let (bucket, dropped) =
            self.sites.entry((file, line)).or_insert_with(|| (TokenBucket::new(REPEAT_BURST, REPEAT_RATE_HZ, now), 0));
        if bucket.take(now) {
            Admit::Write { left_out: std::mem::take(dropped) }
        } else {
            *dropped += 1;
            Admit::Drop
        }
    }
}

impl Logger {
    pub(crate) fn new(handle: NodeLoggingHandle, name: String, clock: NodeClock, threshold: Level) -> Logger {
        Logger { handle: Arc::new(handle), name: name.into(), clock, threshold, repeats: Arc::default() }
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
        // Warnings and errors are what bad input floods; info and debug say what was done.
        let admit = match level >= Level::Warn {
            true => self.repeats.lock().unwrap_or_else(|e| e.into_inner()).admit(at.file(), at.line(), Instant::now()),
            false => Admit::Write { left_out: 0 },
        };
        let noted;
        let msg = match admit {
            Admit::Drop => return,
            Admit::Write { left_out: 0 } => msg,
            Admit::Write { left_out } => {
                noted = format!("{msg} ({left_out} similar records left out before this one: more than {REPEAT_RATE_HZ}/s)");
                &noted
            }
        };
        let stamp = self.clock.now();
        eprintln!("[{}] [{:.9}] [{}]: {msg}", level.tag(), stamp.to_nanos() as f64 * 1e-9, self.name);
        self.handle.rosout_raw(crate::clock::to_ros2_client(stamp), level.ros(), &self.name, msg, at.file(), "", at.line());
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

/// Every `--log-level` of the command line, in order (a later one wins for the same name).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogLevels {
    default: Option<Level>,
    named: Vec<(String, Level)>,
}

/// The top-level loggers of the libraries the shell bridges, which default to WARN.
const LIBRARIES: [&str; 2] = ["rustdds", "ros2_client"];

/// Library loggers quieter by default, unless a `--log-level` names them or an ancestor.
/// ros2-client warns at every start that `ROS_DISTRO` is not set, which is the normal case for
/// these nodes (no ROS installation needed); a distribution it was not built for is still an
/// ERROR there, and shown.
const QUIET_LIBRARY_LOGGERS: [(&str, Level); 1] = [("ros2_client.distributions", Level::Error)];

impl LogLevels {
    /// `args` are the values of `--log-level`: `LEVEL` or `name:=LEVEL`.
    pub fn parse<S: AsRef<str>>(args: &[S]) -> Result<LogLevels, String> {
        let mut out = LogLevels::default();
        for arg in args {
            let arg = arg.as_ref();
            let level = Level::parse(arg).ok_or_else(|| arg.to_string())?;
            match arg.rsplit_once(":=") {
                Some((name, _)) if !name.is_empty() => {
                    out.named.retain(|(n, _)| n != name);
                    out.named.push((name.to_string(), level));
                }
                Some(_) => return Err(arg.to_string()),
                None => out.default = Some(level),
            }
        }
        Ok(out)
    }

    fn named_level(&self, name: &str) -> Option<Level> {
        // The nearest named ancestor: `a.b.c`, then `a.b`, then `a`.
        let mut n = name;
        loop {
            if let Some((_, l)) = self.named.iter().find(|(k, _)| k == n) {
                return Some(*l);
            }
            n = n.rsplit_once('.')?.0;
        }
    }

    /// The threshold of logger `name` (the node's own loggers: INFO unless told).
    pub fn level(&self, name: &str) -> Level {
        let root = name.split('.').next().unwrap_or(name);
        let fallback = if LIBRARIES.contains(&root) {
            self.default.unwrap_or(Level::Info).max(Level::Warn)
        } else {
            self.default.unwrap_or(Level::Info)
        };
        let quiet = || {
            QUIET_LIBRARY_LOGGERS
                .iter()
                .find(|(q, _)| name.strip_prefix(q).is_some_and(|rest| rest.is_empty() || rest.starts_with('.')))
                .map(|&(_, l)| l.max(fallback))
        };
        self.named_level(name).or_else(quiet).unwrap_or(fallback)
    }

    /// The most verbose level any `log` record can pass (`log`'s global filter, so that
    /// disabled `debug!`/`trace!` calls in RustDDS's hot paths cost one comparison): the
    /// libraries' levels and every named one except `own` (the node's logger) and its ancestors.
    fn library_max(&self, own: &str) -> Level {
        let own_or_ancestor = |n: &str| own == n || own.starts_with(&format!("{n}."));
        let named = self.named.iter().filter(|(n, _)| !own_or_ancestor(n)).map(|(_, l)| *l);
        LIBRARIES.iter().map(|l| self.level(l)).chain(named).min().unwrap_or(Level::Warn)
    }
}

/// How many library records may go to /rosout at once, and on average per second.
pub const ROSOUT_LIBRARY_BURST: u32 = 20;
pub const ROSOUT_LIBRARY_RATE_HZ: f64 = 5.0;
const QUEUE: usize = 256;

/// A library record on its way to /rosout.
struct Record {
    level: Level,
    name: String,
    msg: String,
    file: String,
    line: u32,
}

thread_local! {
    /// Set while this thread publishes a library record on /rosout.
    static PUBLISHING: Cell<bool> = const { Cell::new(false) };
}

struct Bridge {
    levels: Mutex<LogLevels>,
    clock: Mutex<Option<NodeClock>>,
    rosout: Mutex<Option<tokio::sync::mpsc::Sender<Record>>>,
}

static BRIDGE: OnceLock<Bridge> = OnceLock::new();

fn bridge() -> &'static Bridge {
    BRIDGE.get_or_init(|| Bridge { levels: Mutex::new(LogLevels::default()), clock: Mutex::new(None), rosout: Mutex::new(None) })
}

fn logger_name(target: &str) -> String {
    target.replace("::", ".")
}

impl log::Log for Bridge {
    fn enabled(&self, meta: &log::Metadata) -> bool {
        let levels = self.levels.lock().unwrap_or_else(|e| e.into_inner());
        Level::from_log(meta.level()) >= levels.level(&logger_name(meta.target()))
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let level = Level::from_log(record.level());
        let name = logger_name(record.target());
        let stamp = self.clock.lock().unwrap_or_else(|e| e.into_inner()).as_ref().map_or_else(crate::clock::system_now, NodeClock::now);
        let msg = record.args().to_string();
        eprintln!("[{}] [{:.9}] [{}]: {msg}", level.tag(), stamp.to_nanos() as f64 * 1e-9, name);
        if PUBLISHING.with(Cell::get) {
            return;
        }
        if let Some(tx) = self.rosout.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
            let file = record.file().unwrap_or("").to_string();
            // Full: this one stays on stderr only (never block a DDS thread).
            let _ = tx.try_send(Record { level, name, msg, file, line: record.line().unwrap_or(0) });
        }
    }

    fn flush(&self) {}
}

/// Installs the process's `log` logger (once; a later call re-targets it) with `levels`,
/// printing to stderr from now on; `own` is the node's logger name. Call it before the
/// participant exists, so RustDDS's start-up is heard too.
pub(crate) fn install_library_logger(levels: &LogLevels, own: &str) {
    let bridge = bridge();
    *bridge.levels.lock().unwrap_or_else(|e| e.into_inner()) = levels.clone();
    // Fails only when another logger was installed first; then that one stays in charge.
    let _ = log::set_logger(bridge);
    log::set_max_level(levels.library_max(own).log_filter());
}

/// From now on library records also go to /rosout through `logger`'s handle, published by the
/// task this returns (spawned on `runtime`), stamped by `logger`'s clock.
pub(crate) fn forward_library_logs(logger: &Logger, runtime: &tokio::runtime::Handle) -> tokio::task::JoinHandle<()> {
    let (tx, mut rx) = tokio::sync::mpsc::channel::<Record>(QUEUE);
    let bridge = bridge();
    *bridge.clock.lock().unwrap_or_else(|e| e.into_inner()) = Some(logger.clock.clone());
    *bridge.rosout.lock().unwrap_or_else(|e| e.into_inner()) = Some(tx);
    let logger = logger.clone();
    runtime.spawn(async move {
        let mut bucket = TokenBucket::new(ROSOUT_LIBRARY_BURST, ROSOUT_LIBRARY_RATE_HZ, Instant::now());
        let mut left_out: u64 = 0;
        let publish = |level: Level, name: &str, msg: &str, file: &str, line: u32| {
            PUBLISHING.with(|p| p.set(true));
            logger.handle.rosout_raw(crate::clock::to_ros2_client(logger.clock.now()), level.ros(), name, msg, file, "", line);
            PUBLISHING.with(|p| p.set(false));
        };
        loop {
            // With records left out, also wake when the bucket has a token for the note.
            let next = if left_out > 0 {
                tokio::select! {
                    r = rx.recv() => r,
                    _ = tokio::time::sleep(Duration::from_secs_f64(1.0 / ROSOUT_LIBRARY_RATE_HZ)) => {
                        if bucket.take(Instant::now()) {
                            let note = format!("{left_out} records of the DDS libraries were not forwarded to /rosout (more than {ROSOUT_LIBRARY_RATE_HZ}/s); stderr has them all");
                            publish(Level::Warn, &logger.name, &note, file!(), line!());
                            left_out = 0;
                        }
                        continue;
                    }
                }
            } else {
                rx.recv().await
            };
            let Some(r) = next else { break };
            if !bucket.take(Instant::now()) {
                left_out += 1;
            } else if left_out > 0 {
                // The first token after a flood says what was lost (this record is counted in).
                let note = format!("{} records of the DDS libraries were not forwarded to /rosout (more than {ROSOUT_LIBRARY_RATE_HZ}/s); stderr has them all", left_out + 1);
                publish(Level::Warn, &logger.name, &note, file!(), line!());
                left_out = 0;
            } else {
                publish(r.level, &r.name, &r.msg, &r.file, r.line);
            }
        }
    })
}

/// At most `burst` at once, refilled at `rate_hz`.
#[derive(Debug)]
pub struct TokenBucket {
    tokens: f64,
    burst: f64,
    rate_hz: f64,
    last: Instant,
}

impl TokenBucket {
    fn new(burst: u32, rate_hz: f64, now: Instant) -> TokenBucket {
        TokenBucket { tokens: burst as f64, burst: burst as f64, rate_hz, last: now }
    }
    fn take(&mut self, now: Instant) -> bool {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + dt * self.rate_hz).min(self.burst);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_default_named_and_nearest_ancestor() {
        let l = LogLevels::parse(&["debug", "rustdds.rtps:=error", "feed_controller:=warn"]).unwrap();
        assert_eq!(l.level("arm1.feed_controller"), Level::Debug, "a name is not a suffix match");
        assert_eq!(l.level("feed_controller"), Level::Warn);
        assert_eq!(l.level("rustdds.rtps.writer"), Level::Error, "nearest named ancestor");
        assert_eq!(l.level("rustdds.discovery"), Level::Warn, "libraries stay at WARN under a debug default");
        let none = LogLevels::parse::<&str>(&[]).unwrap();
        assert_eq!((none.level("feed_plant_sim"), none.level("ros2_client.node")), (Level::Info, Level::Warn));
        let quiet = LogLevels::parse(&["ERROR", "ros2_client:=debug"]).unwrap();
        assert_eq!((quiet.level("rustdds"), quiet.level("ros2_client.node")), (Level::Error, Level::Debug));
        assert_eq!(quiet.library_max("feed_controller"), Level::Debug);
        assert_eq!(none.library_max("feed_controller"), Level::Warn);
        assert_eq!(l.library_max("feed_controller"), Level::Warn, "the node's own level does not open the libraries'");
        // ROS_DISTRO unset is not worth a warning at every start; naming the logger opens it
        assert_eq!(none.level("ros2_client.distributions"), Level::Error);
        assert_eq!(none.level("ros2_client.distributions_x"), Level::Warn, "a prefix of a name is not an ancestor");
        let open = LogLevels::parse(&["ros2_client:=info"]).unwrap();
        assert_eq!(open.level("ros2_client.distributions"), Level::Info);
    }

    #[test]
    fn a_later_level_for_the_same_name_wins_and_bad_ones_are_refused() {
        let l = LogLevels::parse(&["rustdds:=debug", "rustdds:=error"]).unwrap();
        assert_eq!(l.level("rustdds.x"), Level::Error);
        assert_eq!(LogLevels::parse(&["loud"]), Err("loud".to_string()));
        assert_eq!(LogLevels::parse(&[":=info"]), Err(":=info".to_string()));
        assert_eq!(LogLevels::parse(&["rustdds:=chatty"]), Err("rustdds:=chatty".to_string()));
    }

    #[test]
    fn a_flood_from_one_site_writes_the_burst_then_the_rate_and_counts_the_rest() {
        let t0 = Instant::now();
        let mut l = RepeatLimiter::default();
        // 10,000 records a second for 5 s from one site (the NaN setpoint flood), and one other.
        let mut written = 0;
        let mut left_out_said = 0;
        for i in 0..50_000u64 {
            let now = t0 + Duration::from_micros(i * 100);
            if let Admit::Write { left_out } = l.admit("flood.rs", 7, now) {
                written += 1;
                left_out_said += left_out;
            }
        }
        assert_eq!(written, REPEAT_BURST as u64 + 4, "the burst, then one a second");
        // Every dropped record is said with the next written one; only the last second's wait.
        let unsaid = 50_000 - written - left_out_said;
        assert!(unsaid <= 10_000, "{left_out_said} said left out, {unsaid} not yet");
        // Another site is not held back by the flood.
        assert_eq!(l.admit("other.rs", 1, t0 + Duration::from_secs(5)), Admit::Write { left_out: 0 });
    }

    #[test]
    fn the_bucket_lets_a_burst_through_then_the_rate() {
        let t0 = Instant::now();
        let mut b = TokenBucket::new(3, 2.0, t0);
        assert_eq!((0..5).filter(|_| b.take(t0)).count(), 3);
        assert!(!b.take(t0 + Duration::from_millis(400)));
        assert!(b.take(t0 + Duration::from_millis(500)), "0.5 s at 2/s refills one");
        assert_eq!((0..10).filter(|_| b.take(t0 + Duration::from_secs(60))).count(), 3, "never above the burst");
    }
}
