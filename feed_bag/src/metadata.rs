//! metadata.yaml, the rosbag2 bag description (version 9), rendered the way rosbag2 writes it
//! and parsed leniently (older versions omit some keys).
use crate::BagError;
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::Path;

/// The metadata version rosbag2 Jazzy/Kilted writes: QoS enums as words.
pub const METADATA_VERSION: u32 = 9;
pub const ROS_DISTRO: &str = "kilted";
pub const METADATA_FILE: &str = "metadata.yaml";

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicMetadata {
    pub name: String,
    pub type_name: String,
    pub serialization_format: String,
    /// rosbag2's YAML string (see [`crate::qos_profiles_to_yaml`]).
    pub offered_qos_profiles: String,
    pub type_description_hash: String,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileMetadata {
    pub path: String,
    pub starting_time_ns: u64,
    pub duration_ns: u64,
    pub message_count: u64,
}

/// The content of metadata.yaml.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMetadata {
    pub version: u32,
    pub storage_identifier: String,
    pub starting_time_ns: u64,
    pub duration_ns: u64,
    pub message_count: u64,
    pub topics: Vec<TopicMetadata>,
    pub files: Vec<FileMetadata>,
    pub ros_distro: String,
}

/// A YAML scalar: plain when it is obviously safe, else double-quoted with escapes.
fn scalar(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || "_/.-".contains(c))
        && !s.starts_with(['-', '.']);
    if plain {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\x{:02x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

impl BagMetadata {
    /// Renders metadata.yaml in rosbag2's layout, so tools that diff or grep it see what they
    /// expect (offered_qos_profiles stays a quoted string, as rosbag2 writes it).
    pub fn to_yaml(&self) -> String {
        let mut y = String::with_capacity(1024 + 600 * self.topics.len());
        let _ = writeln!(y, "rosbag2_bagfile_information:");
        let _ = writeln!(y, "  version: {}", self.version);
        let _ = writeln!(y, "  storage_identifier: {}", scalar(&self.storage_identifier));
        let _ = writeln!(y, "  duration:\n    nanoseconds: {}", self.duration_ns);
        let _ = writeln!(y, "  starting_time:\n    nanoseconds_since_epoch: {}", self.starting_time_ns);
        let _ = writeln!(y, "  message_count: {}", self.message_count);
        if self.topics.is_empty() {
            let _ = writeln!(y, "  topics_with_message_count: []");
        } else {
            let _ = writeln!(y, "  topics_with_message_count:");
        }
        for t in &self.topics {
            let _ = writeln!(y, "    - topic_metadata:");
            let _ = writeln!(y, "        name: {}", scalar(&t.name));
            let _ = writeln!(y, "        type: {}", scalar(&t.type_name));
            let _ = writeln!(y, "        serialization_format: {}", scalar(&t.serialization_format));
            // Version 9 stores the list itself (rosbag2's yaml.hpp encodes a node for
            // version >= 9 and only older versions a string); the MCAP channel metadata keeps
            // the string form.
            let q = t.offered_qos_profiles.trim();
            if q.is_empty() || q == "[]" {
                let _ = writeln!(y, "        offered_qos_profiles: []");
            } else {
                let _ = writeln!(y, "        offered_qos_profiles:");
                for line in q.lines() {
                    let _ = writeln!(y, "          {line}");
                }
            }
            let _ = writeln!(y, "        type_description_hash: {}", scalar(&t.type_description_hash));
            let _ = writeln!(y, "      message_count: {}", t.message_count);
        }
        let _ = writeln!(y, "  compression_format: \"\"");
        let _ = writeln!(y, "  compression_mode: \"\"");
        if self.files.is_empty() {
            let _ = writeln!(y, "  relative_file_paths: []\n  files: []");
        } else {
            let _ = writeln!(y, "  relative_file_paths:");
            for f in &self.files {
                let _ = writeln!(y, "    - {}", scalar(&f.path));
            }
            let _ = writeln!(y, "  files:");
            for f in &self.files {
                let _ = writeln!(y, "    - path: {}", scalar(&f.path));
                let _ = writeln!(y, "      starting_time:\n        nanoseconds_since_epoch: {}", f.starting_time_ns);
                let _ = writeln!(y, "      duration:\n        nanoseconds: {}", f.duration_ns);
                let _ = writeln!(y, "      message_count: {}", f.message_count);
            }
        }
        let _ = writeln!(y, "  custom_data: ~");
        let _ = writeln!(y, "  ros_distro: {}", scalar(&self.ros_distro));
        y
    }

    /// Parses metadata.yaml text; `path` only names the file in errors.
    pub fn from_yaml(text: &str, path: &Path) -> Result<BagMetadata, BagError> {
        let bad = |reason: String| BagError::BadMetadata { path: path.to_path_buf(), reason };
        let doc: raw::Doc = serde_yaml_ng::from_str(text).map_err(|e| bad(e.to_string()))?;
        let b = doc.rosbag2_bagfile_information;
        let topics = b
            .topics_with_message_count
            .into_iter()
            .map(|t| Ok(TopicMetadata {
                name: t.topic_metadata.name,
                type_name: t.topic_metadata.type_name,
                serialization_format: t.topic_metadata.serialization_format,
                offered_qos_profiles: match t.topic_metadata.offered_qos_profiles {
                    None | Some(serde_yaml_ng::Value::Null) => String::new(),
                    // Version <= 8: a string holding the YAML list.
                    Some(serde_yaml_ng::Value::String(s)) => s,
                    // Version 9: the list itself. Keep it in the same canonical string form
                    // as the channel metadata, so both compare equal.
                    Some(v) => match crate::qos::qos_profiles_from_value(&v) {
                        Ok(p) => crate::qos_profiles_to_yaml(&p),
                        Err(e) => return Err(bad(format!("offered_qos_profiles: {e}"))),
                    },
                },
                type_description_hash: t.topic_metadata.type_description_hash.unwrap_or_default(),
                message_count: t.message_count,
            }))
            .collect::<Result<Vec<_>, BagError>>()?;
        let files = if b.files.is_empty() {
            b.relative_file_paths
                .into_iter()
                .map(|p| FileMetadata { path: p, starting_time_ns: 0, duration_ns: 0, message_count: 0 })
                .collect()
        } else {
            b.files
                .into_iter()
                .map(|f| FileMetadata {
                    path: f.path,
                    starting_time_ns: f.starting_time.nanoseconds_since_epoch,
                    duration_ns: f.duration.nanoseconds,
                    message_count: f.message_count,
                })
                .collect()
        };
        Ok(BagMetadata {
            version: b.version,
            storage_identifier: b.storage_identifier,
            starting_time_ns: b.starting_time.nanoseconds_since_epoch,
            duration_ns: b.duration.nanoseconds,
            message_count: b.message_count,
            topics,
            files,
            ros_distro: b.ros_distro.unwrap_or_default(),
        })
    }

    /// Reads and parses `<dir>/metadata.yaml`; `Ok(None)` when there is none.
    pub fn read_dir(dir: &Path) -> Result<Option<BagMetadata>, BagError> {
        let path = dir.join(METADATA_FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) => BagMetadata::from_yaml(&text, &path).map(Some),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(BagError::io(path, e)),
        }
    }

    /// Writes `<dir>/metadata.yaml` through a temporary file and a rename, so a crash never
    /// leaves a half-written description.
    pub fn write_dir(&self, dir: &Path) -> Result<(), BagError> {
        let path = dir.join(METADATA_FILE);
        let tmp = dir.join(".metadata.yaml.tmp");
        std::fs::write(&tmp, self.to_yaml()).map_err(|e| BagError::io(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| BagError::io(&path, e))
    }
}

mod raw {
    use super::Deserialize;

    #[derive(Deserialize)]
    pub struct Doc {
        pub rosbag2_bagfile_information: Info,
    }
    #[derive(Deserialize)]
    pub struct Info {
        pub version: u32,
        pub storage_identifier: String,
        pub duration: Duration,
        pub starting_time: Time,
        pub message_count: u64,
        #[serde(default)]
        pub topics_with_message_count: Vec<TopicCount>,
        #[serde(default)]
        pub relative_file_paths: Vec<String>,
        #[serde(default)]
        pub files: Vec<File>,
        #[serde(default)]
        pub ros_distro: Option<String>,
    }
    #[derive(Deserialize)]
    pub struct Duration {
        pub nanoseconds: u64,
    }
    #[derive(Deserialize)]
    pub struct Time {
        pub nanoseconds_since_epoch: u64,
    }
    #[derive(Deserialize)]
    pub struct TopicCount {
        pub topic_metadata: Topic,
        pub message_count: u64,
    }
    #[derive(Deserialize)]
    pub struct Topic {
        pub name: String,
        #[serde(rename = "type")]
        pub type_name: String,
        pub serialization_format: String,
        #[serde(default)]
        pub offered_qos_profiles: Option<serde_yaml_ng::Value>,
        #[serde(default)]
        pub type_description_hash: Option<String>,
    }
    #[derive(Deserialize)]
    pub struct File {
        pub path: String,
        pub starting_time: Time,
        pub duration: Duration,
        pub message_count: u64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> BagMetadata {
        BagMetadata {
            version: METADATA_VERSION,
            storage_identifier: "mcap".into(),
            starting_time_ns: 1_700_000_000_000_000_000,
            duration_ns: 2_500_000_000,
            message_count: 3,
            topics: vec![TopicMetadata {
                name: "/feed/setpoint".into(),
                type_name: "std_msgs/msg/Float64".into(),
                serialization_format: "cdr".into(),
                offered_qos_profiles: crate::qos_profiles_to_yaml(&[crate::QosProfile::default()]),
                type_description_hash: "RIHS01_abc".into(),
                message_count: 3,
            }],
            files: vec![FileMetadata {
                path: "b_0.mcap".into(),
                starting_time_ns: 1_700_000_000_000_000_000,
                duration_ns: 2_500_000_000,
                message_count: 3,
            }],
            ros_distro: ROS_DISTRO.into(),
        }
    }

    #[test]
    fn renders_and_parses_back() {
        let m = sample();
        let y = m.to_yaml();
        assert!(y.contains("        offered_qos_profiles:\n          - history: keep_last\n            depth: 10\n"), "{y}");
        assert_eq!(BagMetadata::from_yaml(&y, Path::new("x")).unwrap(), m);
    }

    #[test]
    fn malformed_is_an_error() {
        let e = BagMetadata::from_yaml("rosbag2_bagfile_information: {version: nine}", Path::new("m.yaml"));
        assert!(matches!(e, Err(BagError::BadMetadata { .. })));
    }
}
