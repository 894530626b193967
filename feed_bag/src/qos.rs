//! QoS profiles as rosbag2 stores them: a YAML list in a string, version-9 style
//! (enum values as words, durations as `{sec, nsec}`).
use crate::BagError;
use std::fmt::Write as _;

/// A duration as rmw writes it; `INFINITE` is rmw's "no limit" (`RMW_DURATION_INFINITE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosDuration {
    pub sec: u64,
    pub nsec: u64,
}

impl QosDuration {
    /// rosbag2 writes an unset deadline/lifespan/lease as this value (i64::MAX ns).
    pub const INFINITE: QosDuration = QosDuration { sec: 9_223_372_036, nsec: 854_775_807 };
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    SystemDefault,
    KeepLast,
    KeepAll,
    Unknown,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    SystemDefault,
    Reliable,
    BestEffort,
    Unknown,
    BestAvailable,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    SystemDefault,
    TransientLocal,
    Volatile,
    Unknown,
    BestAvailable,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveliness {
    SystemDefault,
    Automatic,
    ManualByTopic,
    Unknown,
    BestAvailable,
}

/// The QoS a publisher offered. `Default` is rclpy's default profile (reliable, keep last 10,
/// volatile), which is what every topic of the feed axis uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosProfile {
    pub history: History,
    pub depth: u32,
    pub reliability: Reliability,
    pub durability: Durability,
    pub deadline: QosDuration,
    pub lifespan: QosDuration,
    pub liveliness: Liveliness,
    pub liveliness_lease_duration: QosDuration,
    pub avoid_ros_namespace_conventions: bool,
}

impl Default for QosProfile {
    fn default() -> Self {
        QosProfile {
            history: History::KeepLast,
            depth: 10,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: QosDuration::INFINITE,
            lifespan: QosDuration::INFINITE,
            liveliness: Liveliness::Automatic,
            liveliness_lease_duration: QosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

/// The interface's plain-data QoS (`feed_msgs::topics`) as rosbag2 stores it.
impl From<feed_msgs::topics::Qos> for QosProfile {
    fn from(q: feed_msgs::topics::Qos) -> QosProfile {
        use feed_msgs::topics::{Durability as D, Reliability as R};
        let lifespan = q.lifespan.map_or(QosDuration::INFINITE, |l| QosDuration { sec: l.as_secs(), nsec: l.subsec_nanos() as u64 });
        QosProfile {
            history: History::KeepLast,
            depth: q.depth,
            reliability: match q.reliability {
                R::Reliable => Reliability::Reliable,
                R::BestEffort => Reliability::BestEffort,
            },
            durability: match q.durability {
                D::Volatile => Durability::Volatile,
                D::TransientLocal => Durability::TransientLocal,
            },
            lifespan,
            ..QosProfile::default()
        }
    }
}

// Word tables shared by rendering and parsing; the integers are rmw's enum values, which
// metadata version <= 8 used instead of words.
const HISTORY: &[(History, &str, i64)] = &[
    (History::SystemDefault, "system_default", 0),
    (History::KeepLast, "keep_last", 1),
    (History::KeepAll, "keep_all", 2),
    (History::Unknown, "unknown", 3),
];
const RELIABILITY: &[(Reliability, &str, i64)] = &[
    (Reliability::SystemDefault, "system_default", 0),
    (Reliability::Reliable, "reliable", 1),
    (Reliability::BestEffort, "best_effort", 2),
    (Reliability::Unknown, "unknown", 3),
    (Reliability::BestAvailable, "best_available", 4),
];
const DURABILITY: &[(Durability, &str, i64)] = &[
    (Durability::SystemDefault, "system_default", 0),
    (Durability::TransientLocal, "transient_local", 1),
    (Durability::Volatile, "volatile", 2),
    (Durability::Unknown, "unknown", 3),
    (Durability::BestAvailable, "best_available", 4),
];
const LIVELINESS: &[(Liveliness, &str, i64)] = &[
    (Liveliness::SystemDefault, "system_default", 0),
    (Liveliness::Automatic, "automatic", 1),
    (Liveliness::ManualByTopic, "manual_by_topic", 3),
    (Liveliness::Unknown, "unknown", 4),
    (Liveliness::BestAvailable, "best_available", 5),
];

fn word<T: PartialEq + Copy>(table: &[(T, &'static str, i64)], v: T) -> &'static str {
    table.iter().find(|(t, _, _)| *t == v).map(|(_, w, _)| *w).unwrap_or("unknown")
}

fn lookup<T: Copy>(
    table: &[(T, &'static str, i64)],
    key: &str,
    v: Option<&serde_yaml_ng::Value>,
) -> Result<T, BagError> {
    let v = v.ok_or_else(|| BagError::BadQos { reason: format!("missing `{key}`") })?;
    let found = match v {
        serde_yaml_ng::Value::String(s) => table.iter().find(|(_, w, _)| w == s),
        serde_yaml_ng::Value::Number(n) => table.iter().find(|(_, _, i)| Some(*i) == n.as_i64()),
        _ => None,
    };
    found.map(|(t, _, _)| *t).ok_or_else(|| BagError::BadQos {
        reason: format!("`{key}` has unknown value {v:?}"),
    })
}

fn duration(key: &str, v: Option<&serde_yaml_ng::Value>) -> Result<QosDuration, BagError> {
    let bad = || BagError::BadQos { reason: format!("`{key}` must be {{sec, nsec}}") };
    let v = v.ok_or_else(bad)?;
    let sec = v.get("sec").and_then(|x| x.as_u64()).ok_or_else(bad)?;
    let nsec = v.get("nsec").and_then(|x| x.as_u64()).ok_or_else(bad)?;
    Ok(QosDuration { sec, nsec })
}

impl QosProfile {
    /// Renders one profile as one item of rosbag2's YAML list (yaml-cpp block style).
    fn render_item(&self, out: &mut String) {
        let dur = |out: &mut String, key: &str, d: QosDuration| {
            let _ = write!(out, "  {key}:\n    sec: {}\n    nsec: {}\n", d.sec, d.nsec);
        };
        let _ = write!(out, "- history: {}\n", word(HISTORY, self.history));
        let _ = write!(out, "  depth: {}\n", self.depth);
        let _ = write!(out, "  reliability: {}\n", word(RELIABILITY, self.reliability));
        let _ = write!(out, "  durability: {}\n", word(DURABILITY, self.durability));
        dur(out, "deadline", self.deadline);
        dur(out, "lifespan", self.lifespan);
        let _ = write!(out, "  liveliness: {}\n", word(LIVELINESS, self.liveliness));
        dur(out, "liveliness_lease_duration", self.liveliness_lease_duration);
        let _ = write!(
            out,
            "  avoid_ros_namespace_conventions: {}",
            self.avoid_ros_namespace_conventions
        );
    }

    fn from_value(v: &serde_yaml_ng::Value) -> Result<QosProfile, BagError> {
        let depth = v
            .get("depth")
            .and_then(|d| d.as_u64())
            .and_then(|d| u32::try_from(d).ok())
            .ok_or_else(|| BagError::BadQos { reason: "`depth` must be a u32".into() })?;
        Ok(QosProfile {
            history: lookup(HISTORY, "history", v.get("history"))?,
            depth,
            reliability: lookup(RELIABILITY, "reliability", v.get("reliability"))?,
            durability: lookup(DURABILITY, "durability", v.get("durability"))?,
            deadline: duration("deadline", v.get("deadline"))?,
            lifespan: duration("lifespan", v.get("lifespan"))?,
            liveliness: lookup(LIVELINESS, "liveliness", v.get("liveliness"))?,
            liveliness_lease_duration: duration(
                "liveliness_lease_duration",
                v.get("liveliness_lease_duration"),
            )?,
            avoid_ros_namespace_conventions: v
                .get("avoid_ros_namespace_conventions")
                .and_then(|b| b.as_bool())
                .unwrap_or(false),
        })
    }
}

/// Renders a list of offered profiles as the YAML string rosbag2 puts in the channel metadata
/// `offered_qos_profiles` and in metadata.yaml (no trailing newline, as yaml-cpp emits it).
pub fn qos_profiles_to_yaml(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return "[]".to_string();
    }
    let mut out = String::with_capacity(400 * profiles.len());
    for (i, p) in profiles.iter().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        p.render_item(&mut out);
    }
    out
}

/// Parses rosbag2's `offered_qos_profiles` string, version 9 (words) or older (integers).
/// An empty string is an empty list (rosbag2 writes that when it knows no publisher).
pub fn qos_profiles_from_yaml(text: &str) -> Result<Vec<QosProfile>, BagError> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    let v: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(text).map_err(|e| BagError::BadQos { reason: e.to_string() })?;
    qos_profiles_from_value(&v)
}

/// As [`qos_profiles_from_yaml`], from an already parsed YAML list.
pub(crate) fn qos_profiles_from_value(v: &serde_yaml_ng::Value) -> Result<Vec<QosProfile>, BagError> {
    let seq = v
        .as_sequence()
        .ok_or_else(|| BagError::BadQos { reason: "expected a YAML list of profiles".into() })?;
    seq.iter().map(QosProfile::from_value).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_renders_as_rosbag2_and_parses_back() {
        let text = qos_profiles_to_yaml(&[QosProfile::default()]);
        assert!(text.starts_with("- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n"));
        assert!(text.contains("  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"));
        assert_eq!(qos_profiles_from_yaml(&text).unwrap(), vec![QosProfile::default()]);
    }

    #[test]
    fn parses_version_8_integer_enums() {
        let text = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false";
        let p = &qos_profiles_from_yaml(text).unwrap()[0];
        assert_eq!(p.depth, 5);
        assert_eq!(p.reliability, Reliability::BestEffort);
        assert_eq!(p.durability, Durability::TransientLocal);
    }

    #[test]
    fn rejects_garbage() {
        assert!(qos_profiles_from_yaml("- history: sometimes\n  depth: 1").is_err());
        assert!(qos_profiles_from_yaml("just text").is_err());
    }
}
