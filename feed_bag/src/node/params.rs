//! The recorder's parameter table and the configuration checked as a whole from it: which
//! topics (the `topics` syntax), where the bag goes, how it is chunked and split.

use super::io::KNOWN_TYPES;
use super::RecorderError;
use crate::BagOptions;
use feed_msgs::topics::{self, TopicSpec};
use feed_params::spec::integer_start_only;
use feed_params::{ParamSet, ParamSpec, ParamTable, Range, Value};
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The parameter table of the `feed_recorder` node. Every row is read at start-up only.
pub static PARAMS: ParamTable = ParamTable {
    node: "feed_recorder",
    params: &[
        ParamSpec {
            name: "topics",
            default: Value::String(Cow::Borrowed("")),
            range: Range::Any,
            unit: "",
            description: "Comma-separated topics to record. Each is `name` (a feed topic, clock, parameter_events or rosout: their types are known) or `name:pkg/msg/Type` (one of the feed_msgs types). Relative names resolve in the node's namespace. Empty: every feed topic, /clock, /parameter_events and /rosout.",
            runtime: false,
        },
        ParamSpec {
            name: "output",
            default: Value::String(Cow::Borrowed("")),
            range: Range::Any,
            unit: "",
            description: "Bag directory to create (it must not exist, or be empty). Empty: bags/feed_YYYYMMDD_HHMMSS (local time) under the current directory.",
            runtime: false,
        },
        ParamSpec {
            name: "chunk_max_duration_s",
            default: Value::Double(1.0),
            // Below 1 ms the receive timer (a quarter of it) would round to zero (tokio's interval
            // panics on 0, seen with 4 ns), and every chunk costs an fsync.
            range: Range::Double { min: 0.001, max: 3600.0 },
            unit: "s",
            description: "A chunk is closed, written and fsynced once it spans this long, or once the topics are quiet this long: a killed recorder (or a power cut) loses at most this much. At least 1 ms.",
            runtime: false,
        },
        integer_start_only("split_max_bytes", 0, 0, i64::MAX, "B", "Start a new .mcap file once the current one holds this many bytes (checked at chunk boundaries); 0 = never split by size."),
        ParamSpec {
            name: "split_max_duration_s",
            default: Value::Double(0.0),
            range: Range::Double { min: 0.0, max: 1e7 },
            unit: "s",
            description: "Start a new .mcap file once the current one spans this much log time; 0 = never split by time.",
            runtime: false,
        },
        feed_params::scheduling::CPU_AFFINITY,
        feed_params::scheduling::THREAD_PRIORITY,
    ],
};

/// The topics recorded when `topics` is empty: every topic of the interface. Relative names
/// resolve in the node's namespace.
pub const DEFAULT_TOPICS: [TopicSpec; 8] = [
    topics::JOINT_STATES.spec(),
    topics::COMMAND.spec(),
    topics::CONTROLLER_STATE.spec(),
    topics::REFERENCE_PROFILE.spec(),
    topics::SETPOINT.spec(),
    topics::CLOCK.spec(),
    topics::PARAMETER_EVENTS.spec(),
    topics::ROSOUT.spec(),
];

/// One topic to record: the name as configured (not yet resolved) and its type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedTopic {
    pub name: String,
    pub type_name: &'static str,
}

/// The recorder's configuration, checked as a whole.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    pub topics: Vec<RecordedTopic>,
    /// None: a fresh `bags/feed_YYYYMMDD_HHMMSS`.
    pub output: Option<PathBuf>,
    pub options: BagOptions,
}

fn check_name_syntax(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("empty topic name".into());
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '~'))) {
        return Err(format!("'{c}' is not allowed in a topic name (use letters, digits, _ and /)"));
    }
    if name.contains("//") || name.ends_with('/') {
        return Err("a topic name has no empty segments and does not end in '/'".into());
    }
    Ok(())
}

/// The known type of an untyped entry: a default topic, possibly under a namespace
/// (`/arm1/feed/command` is a DriveCommand like `feed/command`).
fn known_type_of(name: &str) -> Option<&'static str> {
    DEFAULT_TOPICS.iter().find(|t| t.namespace_in(name).is_some()).map(|t| t.type_name)
}

/// Parses the `topics` parameter ("" = [`DEFAULT_TOPICS`]).
pub fn parse_topics(text: &str) -> Result<Vec<RecordedTopic>, RecorderError> {
    let bad = |reason: String| RecorderError::Config { name: "topics", reason };
    if text.trim().is_empty() {
        return Ok(DEFAULT_TOPICS.iter().map(|t| RecordedTopic { name: t.name.to_string(), type_name: t.type_name }).collect());
    }
    let mut out: Vec<RecordedTopic> = Vec::new();
    for entry in text.split(',').map(str::trim) {
        if entry.is_empty() {
            return Err(bad(format!("empty entry in '{text}' (a stray comma?)")));
        }
        let (name, type_name) = match entry.split_once(':') {
            Some((n, t)) => {
                let t = t.trim();
                let known = KNOWN_TYPES.iter().find(|k| **k == t).ok_or_else(|| {
                    bad(format!("'{entry}': type '{t}' is not one the recorder knows; use one of {}", KNOWN_TYPES.join(", ")))
                })?;
                (n.trim(), *known)
            }
            None => {
                let t = known_type_of(entry).ok_or_else(|| {
                    bad(format!(
                        "'{entry}': its type is not known; give it as {entry}:pkg/msg/Type with one of {}",
                        KNOWN_TYPES.join(", ")
                    ))
                })?;
                (entry, t)
            }
        };
        check_name_syntax(name).map_err(|r| bad(format!("'{entry}': {r}")))?;
        if out.iter().any(|s| s.name == name) {
            return Err(bad(format!("'{name}' is listed twice")));
        }
        out.push(RecordedTopic { name: name.to_string(), type_name });
    }
    Ok(out)
}

/// The start-up check of a whole parameter set (the recorder changes nothing at run time).
pub fn validate(p: &ParamSet) -> Result<(), String> {
    RecorderConfig::from_params(p).map(|_| ()).map_err(|e| e.to_string())
}

impl RecorderConfig {
    /// Builds and checks the configuration from the node's parameters.
    pub fn from_params(p: &ParamSet) -> Result<RecorderConfig, RecorderError> {
        if p.table().node != PARAMS.node {
            return Err(RecorderError::Config {
                name: "parameters",
                reason: format!("parameter set of node '{}' given to feed_recorder", p.table().node),
            });
        }
        let topics = parse_topics(p.str("topics"))?;
        let output = match p.str("output").trim() {
            "" => None,
            o => Some(PathBuf::from(o)),
        };
        let split_bytes = p.i64("split_max_bytes");
        let split_s = p.f64("split_max_duration_s");
        let options = BagOptions {
            chunk_max_duration: Duration::from_secs_f64(p.f64("chunk_max_duration_s")),
            split_max_bytes: (split_bytes > 0).then_some(split_bytes as u64),
            split_max_duration: (split_s > 0.0).then(|| Duration::from_secs_f64(split_s)),
            ..BagOptions::default()
        };
        Ok(RecorderConfig { topics, output, options })
    }
}

/// `feed_YYYYMMDD_HHMMSS` in local time.
pub fn default_bag_name(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0) as libc::time_t;
    // SAFETY: localtime_r only writes the tm we hand it.
    let mut tm: libc::tm = unsafe { std::mem::zeroed() };
    let ok = unsafe { !libc::localtime_r(&secs, &mut tm).is_null() };
    if !ok {
        return format!("feed_{secs}");
    }
    format!(
        "feed_{:04}{:02}{:02}_{:02}{:02}{:02}",
        tm.tm_year + 1900,
        tm.tm_mon + 1,
        tm.tm_mday,
        tm.tm_hour,
        tm.tm_min,
        tm.tm_sec
    )
}

/// A fresh bag directory under `parent/bags`: `feed_<time>`, or `feed_<time>_2`, … if a bag
/// of the same second exists.
pub fn default_bag_dir(parent: &Path, t: SystemTime) -> PathBuf {
    let base = parent.join("bags").join(default_bag_name(t));
    let mut dir = base.clone();
    let mut n = 2;
    while dir.exists() {
        dir = PathBuf::from(format!("{}_{n}", base.display()));
        n += 1;
    }
    dir
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_topic_is_known_by_its_name() {
        for t in &DEFAULT_TOPICS {
            assert_eq!(known_type_of(t.name), Some(t.type_name), "{}", t.name);
            assert!(KNOWN_TYPES.contains(&t.type_name), "{}", t.type_name);
        }
    }

    #[test]
    fn default_bag_name_has_date_and_time() {
        let name = default_bag_name(SystemTime::now());
        let digits: Vec<&str> = name.strip_prefix("feed_").unwrap().split('_').collect();
        assert_eq!(digits.len(), 2, "{name}");
        assert_eq!(digits[0].len(), 8, "{name}");
        assert_eq!(digits[1].len(), 6, "{name}");
        assert!(digits.iter().all(|d| d.chars().all(|c| c.is_ascii_digit())), "{name}");
    }
}
