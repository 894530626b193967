//! feed_bag: rosbag2-compatible MCAP bags for the feed axis.
//!
//! - [`BagWriter`]: raw CDR in, a bag directory (`<name>_N.mcap` + `metadata.yaml`) out, with
//!   chunks closed on a log-time bound so a killed recorder loses at most the open chunk.
//! - [`BagReader`]: a bag directory or bare .mcap, intact or torn, in log-time order.
//! - [`repair`]: rewrites torn files into valid, indexed ones and regenerates metadata.yaml.
//!
//! The layout follows rosbag2's MCAP storage plugin (profile `ros2`, schema encoding
//! `ros2msg`, message encoding `cdr`, QoS as version-9 YAML strings), so `ros2 bag`, the
//! `mcap` Python reader and `rosbags` open these bags.
mod error;
pub mod metadata;
/// The `feed_recorder` node (feature `node`).
#[cfg(feature = "node")]
pub mod node;
mod qos;
mod reader;
mod repair;
mod scan;
mod typed;
mod writer;

pub use error::BagError;
pub use metadata::{BagMetadata, FileMetadata, TopicMetadata};
pub use qos::{
    qos_profiles_from_yaml, qos_profiles_to_yaml, Durability, History, Liveliness, QosDuration,
    QosProfile, Reliability,
};
pub use reader::{BagMessage, BagReader, BagTopic, FileStatus, Messages};
pub use repair::{describe_saved, repair, RepairReport, RepairedFile};
pub use writer::{BagCompression, BagOptions, BagWriter, TopicId, TopicInfo};
