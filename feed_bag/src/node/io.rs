//! The recorder's endpoints: one reader per topic that takes each sample as the bytes that
//! arrived ([`RawCdr`], through RustDDS's deserializer adapter, so nothing is decoded and
//! re-encoded), and the bag's description of each topic.

use crate::{QosProfile, TopicInfo};
use feed_msgs::msg::{ControllerState, DriveCommand, ReferenceProfile};
use feed_msgs::rcl_interfaces::{Log, ParameterEvent};
use feed_msgs::rosgraph_msgs::Clock;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Float64;
use feed_msgs::RosMessage;
use feed_ros::{NodeShell, ShellError};
use ros2_client::MessageTypeName;
use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter, SimpleDataReader};
use rustdds::RepresentationIdentifier;
use std::time::{SystemTime, UNIX_EPOCH};

/// Subscription history depth: as many samples as a RustDDS writer keeps for repair (8192, its
/// `DEFAULT_WRITER_MAX_SAMPLES`). A reliable reader that misses datagrams (its process starved or
/// stopped for a moment) withholds everything after the gap until the repair comes, then hands it
/// over at once, and keep-last drops what exceeds the depth before the next take: at 1000, a
/// recorder stopped 0.6 s during a lockstep run (~3,500 cycles/s) lost 9,964 samples, and one
/// starved ~0.2 s lost 343 controller_states in a fresh-clone CI run of test_departing_readers;
/// at 8192 the 0.6 s stop loses none. It costs ~16 MB more at most (peak RSS 19.5 → 35.9 MB in
/// that lockstep run); at 1 kHz it is 8 s of samples.
pub const SUBSCRIPTION_DEPTH: usize = 8192;

/// The message types the recorder can describe in a bag (schema text and type hash).
pub const KNOWN_TYPES: &[&str] = &[
    JointState::TYPE_NAME,
    DriveCommand::TYPE_NAME,
    ControllerState::TYPE_NAME,
    ReferenceProfile::TYPE_NAME,
    Float64::TYPE_NAME,
    Clock::TYPE_NAME,
    ParameterEvent::TYPE_NAME,
    Log::TYPE_NAME,
];

/// The bag's description of topic `name` carrying `type_name`, or None for an unknown type.
pub fn topic_info(name: &str, type_name: &str) -> Option<TopicInfo> {
    macro_rules! find {
        ($($ty:ty),*) => {
            $( if type_name == <$ty>::TYPE_NAME {
                return Some(TopicInfo::for_type::<$ty>(name, offered_qos(type_name)));
            } )*
        };
    }
    find!(JointState, DriveCommand, ControllerState, ReferenceProfile, Float64, Clock, ParameterEvent, Log);
    None
}

/// The QoS the publishers of a type offer, as stored for `ros2 bag play`: that of the
/// interface's topic carrying it (`feed_msgs::topics::offered_qos`: rclcpp's /rosout and
/// /parameter_events profiles, /clock keep-last 1, rclpy's default for the feed topics).
pub fn offered_qos(type_name: &str) -> QosProfile {
    feed_msgs::topics::offered_qos(type_name).into()
}

/// One message exactly as it arrived: the 4-byte encapsulation header, then the CDR payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCdr(pub Vec<u8>);

/// The representations a bag's `cdr` message encoding holds: plain CDR in either byte order.
const RECORDED_REPRESENTATIONS: [RepresentationIdentifier; 2] = [RepresentationIdentifier::CDR_LE, RepresentationIdentifier::CDR_BE];

/// RustDDS's deserializer adapter for [`RawCdr`]: it is handed each sample's payload and its
/// representation identifier (the byte order), and copies both. RustDDS does not pass the
/// encapsulation options on to adapters; they are written as 0, which is what XCDR1 writers send.
pub struct RawCdrAdapter;

/// The decoder of [`RawCdrAdapter`]; it cannot fail.
#[derive(Clone, Copy, Debug)]
pub struct RawCdrDecoder;

impl DeserializerAdapter<RawCdr> for RawCdrAdapter {
    type Error = std::convert::Infallible;
    type Decoded = RawCdr;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &RECORDED_REPRESENTATIONS
    }

    fn transform_decoded(decoded: RawCdr) -> RawCdr {
        decoded
    }
}

impl DefaultDecoder<RawCdr> for RawCdrAdapter {
    type Decoder = RawCdrDecoder;
    const DECODER: RawCdrDecoder = RawCdrDecoder;
}

impl<'de> Decode<'de, RawCdr> for RawCdrDecoder {
    type Error = std::convert::Infallible;

    fn decode_bytes(self, payload: &'de [u8], encoding: RepresentationIdentifier) -> Result<RawCdr, Self::Error> {
        let mut bytes = Vec::with_capacity(4 + payload.len());
        bytes.extend_from_slice(&encoding.to_bytes());
        bytes.extend_from_slice(&[0, 0]);
        bytes.extend_from_slice(payload);
        Ok(RawCdr(bytes))
    }
}

/// A reader that takes samples as [`RawCdr`].
pub type RawReader = SimpleDataReader<RawCdr, RawCdrAdapter>;

/// A raw reader on `topic` (resolved in the node's namespace) of type `pkg/msg/Type`, reliable
/// keep-last [`SUBSCRIPTION_DEPTH`], registered with the node like a subscription.
pub fn raw_reader(shell: &mut NodeShell, topic: &str, type_name: &str) -> Result<RawReader, ShellError> {
    let name = shell.identity().resolve_name(topic)?;
    let err = |reason: String| ShellError::Create { what: "subscription", topic: name.to_string(), reason };
    let t = feed_msgs::split_type_name(type_name).map_err(|e| err(e.to_string()))?;
    let qos = feed_ros::qos::reliable_depth(SUBSCRIPTION_DEPTH);
    let node = shell.node_mut();
    let dds_topic = node.create_topic(&name, MessageTypeName::new(t.package, t.name), &qos).map_err(|e| err(e.to_string()))?;
    node.create_simpledatareader::<RawCdr, RawCdrAdapter>(&dds_topic, Some(qos)).map_err(|e| err(e.to_string()))
}

/// Nanoseconds since the epoch on the system clock.
pub fn now_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use byteorder::BigEndian;
    use feed_msgs::builtin_interfaces::Time;
    use feed_msgs::std_msgs::Header;

    fn joint_state() -> JointState {
        JointState {
            header: Header { stamp: Time { sec: 12, nanosec: 345 }, frame_id: "base".into() },
            name: vec!["feed_joint".into()],
            position: vec![0.012345],
            velocity: vec![],
            effort: vec![],
        }
    }

    #[test]
    fn raw_cdr_keeps_every_byte_of_a_little_endian_payload() {
        let cdr = feed_msgs::to_cdr(&joint_state());
        let raw = RawCdrAdapter::from_bytes(&cdr[4..], RepresentationIdentifier::CDR_LE).unwrap();
        assert_eq!(raw.0, cdr);
        let back: JointState = feed_msgs::from_cdr(&raw.0).unwrap();
        assert_eq!(back, joint_state());
    }

    #[test]
    fn raw_cdr_marks_a_big_endian_payload_as_such() {
        let payload = cdr_encoding::to_vec::<_, BigEndian>(&joint_state()).unwrap();
        let raw = RawCdrAdapter::from_bytes(&payload, RepresentationIdentifier::CDR_BE).unwrap();
        assert_eq!(&raw.0[..4], &[0, 0, 0, 0]);
        assert_eq!(&raw.0[4..], &payload[..]);
        assert_eq!(feed_msgs::from_cdr::<JointState>(&raw.0).unwrap(), joint_state());
    }

    #[test]
    fn raw_cdr_of_an_empty_payload_is_the_header() {
        let raw = RawCdrAdapter::from_bytes(&[], RepresentationIdentifier::CDR_LE).unwrap();
        assert_eq!(raw.0, vec![0, 1, 0, 0]);
    }

    #[test]
    fn only_plain_cdr_is_taken() {
        let ids = RawCdrAdapter::supported_encodings();
        assert!(ids.contains(&RepresentationIdentifier::CDR_LE) && ids.contains(&RepresentationIdentifier::CDR_BE));
        assert!(!ids.contains(&RepresentationIdentifier::PL_CDR_LE));
    }

    #[test]
    fn every_known_type_has_a_schema() {
        for ty in KNOWN_TYPES {
            let info = topic_info("/t", ty).unwrap();
            assert!(info.type_hash.starts_with("RIHS01_"), "{ty}: {}", info.type_hash);
            assert!(!info.schema_text.is_empty());
        }
        assert!(topic_info("/t", "std_msgs/msg/String").is_none());
    }

    #[test]
    fn offered_qos_of_rosout_is_transient_local() {
        use crate::{Durability, QosDuration};
        let rosout = offered_qos(Log::TYPE_NAME);
        assert_eq!((rosout.durability, rosout.depth, rosout.lifespan), (Durability::TransientLocal, 1000, QosDuration { sec: 10, nsec: 0 }));
        assert_eq!(offered_qos(JointState::TYPE_NAME), QosProfile::default());
        assert_eq!(offered_qos(ParameterEvent::TYPE_NAME), QosProfile { depth: 1000, ..QosProfile::default() });
        assert_eq!(offered_qos(Clock::TYPE_NAME).depth, 1);
    }
}
