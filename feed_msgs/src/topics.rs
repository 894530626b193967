//! The feed axis's topics: the one place that names each topic, its message type, the QoS its
//! publisher offers and its loop subscriber asks for, who publishes and who reads it, and what it
//! carries. The nodes, feed_recorder, feedctl, feed_report, feed_sim's bags and the README's
//! topic table all read these; no other code spells a topic name.
//!
//! QoS is plain data here (this crate has no DDS dependency); `feed_ros::qos::profile` turns a
//! [`Qos`] into ros2-client's profile, and feed_bag stores it as rosbag2's offered QoS.
//!
//! ```
//! use feed_msgs::topics::{self, Reliability};
//! assert_eq!(topics::COMMAND.name, "feed/command");
//! assert_eq!(topics::COMMAND.type_name, "feed_msgs/msg/DriveCommand");
//! assert_eq!(topics::COMMAND.subscriber_qos.reliability, Reliability::BestEffort);
//! assert_eq!(topics::CONTROLLER_STATE.namespace_in("/arm1/feed/controller_state"), Some("/arm1"));
//! ```

use std::marker::PhantomData;
use std::ops::Deref;
use std::time::Duration;

use crate::builtin_interfaces::Time;
use crate::msg::{ControllerState, DriveCommand, ReferenceProfile};
use crate::rcl_interfaces::{Log, ParameterEvent};
use crate::rosgraph_msgs::Clock;
use crate::sensor_msgs::JointState;
use crate::std_msgs::{Float64, Header};
use crate::{split_type_name, RosMessage};

/// The joint the plant (or a real drive) reports on [`JOINT_STATES`] and the controller reads.
pub const FEED_JOINT: &str = "feed_joint";

/// The [`JOINT_STATES`] sample of one measurement: [`FEED_JOINT`] at `position_m`, stamped.
pub fn feed_joint_state(stamp: Time, position_m: f64) -> JointState {
    JointState {
        header: Header { stamp, frame_id: String::new() },
        name: vec![FEED_JOINT.to_string()],
        position: vec![position_m],
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reliability {
    /// Every sample acknowledged; a publish never blocks (it fails when the send window is full).
    Reliable,
    BestEffort,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

/// A QoS profile, keep-last `depth`. Deadline, liveliness and the rest stay at the DDS
/// defaults, as rclpy leaves them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    pub depth: u32,
    /// None: samples never expire.
    pub lifespan: Option<Duration>,
}

impl Qos {
    /// Reliable, keep last `depth`, volatile.
    pub const fn reliable(depth: u32) -> Qos {
        Qos { reliability: Reliability::Reliable, durability: Durability::Volatile, depth, lifespan: None }
    }
    /// Best-effort, keep last `depth`, volatile: matches reliable and best-effort publishers alike.
    pub const fn best_effort(depth: u32) -> Qos {
        Qos { reliability: Reliability::BestEffort, ..Qos::reliable(depth) }
    }
    /// rclpy's default, `QoSProfile(depth=10)`: reliable, keep last 10, volatile.
    pub const RCLPY_DEFAULT: Qos = Qos::reliable(10);

    /// In words, e.g. `reliable, keep last 10, volatile (rclpy's default)`.
    pub fn describe(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best-effort",
        };
        let durability = match self.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient local",
        };
        let mut s = format!("{reliability}, keep last {}, {durability}", self.depth);
        if let Some(l) = self.lifespan {
            s += &format!(", lifespan {} s", l.as_secs_f64());
        }
        if *self == Qos::RCLPY_DEFAULT {
            s += " (rclpy's default)";
        }
        s
    }
}

/// One topic, untyped: what every list of topics (the README, the recorder's defaults) holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TopicSpec {
    /// As the nodes name it: relative names resolve in the node's namespace (`/feed/...` in the
    /// root namespace); absolute ones, like `/clock`, do not.
    pub name: &'static str,
    /// `pkg/msg/Type`, the message type's own [`RosMessage::TYPE_NAME`].
    pub type_name: &'static str,
    /// Who publishes it.
    pub publisher: &'static str,
    /// Who reads it.
    pub subscribers: &'static str,
    /// What it carries (SI units).
    pub content: &'static str,
    /// What the publisher offers.
    pub publisher_qos: Qos,
    /// What the feed node that reads it subscribes with.
    pub subscriber_qos: Qos,
    /// Why the QoS is what it is, when that is not rclpy's default on both sides ("" = nothing to say).
    pub qos_note: &'static str,
}

impl TopicSpec {
    /// The name in the root namespace, e.g. `/feed/command`.
    pub fn absolute(&self) -> String {
        self.in_namespace("/")
    }

    /// The name as it resolves in namespace `ns` (`/arm1` → `/arm1/feed/command`); absolute
    /// names stay as they are.
    pub fn in_namespace(&self, ns: &str) -> String {
        if self.name.starts_with('/') {
            self.name.to_string()
        } else {
            format!("{}/{}", ns.trim_end_matches('/'), self.name)
        }
    }

    /// If `name` is this topic, bare or under a namespace (`/arm1/feed/command`, `feed/command`,
    /// `~/feed/command`; `/arm1/clock` for `/clock`), the namespace in front of it (`/arm1`, or
    /// "" for none); otherwise None.
    pub fn namespace_in<'a>(&self, name: &'a str) -> Option<&'a str> {
        let own = self.name.trim_start_matches('/');
        match name.strip_suffix(own)? {
            "" | "/" | "~" | "~/" => Some(""),
            rest => rest.strip_suffix('/').filter(|ns| !ns.is_empty()),
        }
    }

    /// The package and the type's name, as DDS type names and ros2-client's `MessageTypeName` take them.
    pub fn package_and_type(&self) -> (&'static str, &'static str) {
        let t = split_type_name(self.type_name).expect("TYPE_NAME of a RosMessage is pkg/msg/Type");
        (t.package, t.name)
    }
}

/// A topic carrying message type `M`: endpoints made from it cannot get the type wrong.
/// Dereferences to its [`TopicSpec`].
#[derive(Debug)]
pub struct Topic<M> {
    spec: TopicSpec,
    message: PhantomData<fn() -> M>,
}

impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Topic<M> {}

impl<M: RosMessage> Topic<M> {
    const fn new(
        name: &'static str,
        (publisher, subscribers): (&'static str, &'static str),
        content: &'static str,
        (publisher_qos, subscriber_qos): (Qos, Qos),
        qos_note: &'static str,
    ) -> Topic<M> {
        let spec = TopicSpec { name, type_name: M::TYPE_NAME, publisher, subscribers, content, publisher_qos, subscriber_qos, qos_note };
        Topic { spec, message: PhantomData }
    }
}

impl<M> Topic<M> {
    pub const fn spec(&self) -> TopicSpec {
        self.spec
    }
}

impl<M> Deref for Topic<M> {
    type Target = TopicSpec;
    fn deref(&self) -> &TopicSpec {
        &self.spec
    }
}

const DEFAULT: (Qos, Qos) = (Qos::RCLPY_DEFAULT, Qos::RCLPY_DEFAULT);
/// A loop's per-period input: published as rclpy does, read best-effort by the loop.
const LOOP_INPUT: (Qos, Qos) = (Qos::RCLPY_DEFAULT, Qos::best_effort(10));
/// A sample repaired by a retransmission would come after the next one anyway; reliability would
/// cost an acknowledgement per sample on the loop's critical path.
const LOOP_INPUT_NOTE: &str = "the loop reads best-effort, as SensorDataQoS: no acknowledgement per sample on its critical path";

pub const REFERENCE_PROFILE: Topic<ReferenceProfile> = Topic::new(
    "feed/reference_profile",
    ("user", "feed_controller"),
    "waveform to follow (`hold`, `step`, `ramp`, `sine`), generated by the controller at its loop rate: amplitude, offset [m], frequency [Hz], phase [rad], duration [s]",
    DEFAULT,
    "",
);
pub const SETPOINT: Topic<Float64> = Topic::new(
    "feed/setpoint",
    ("user or robot stack", "feed_controller"),
    "streamed position setpoint [m]; the latest one replaces any profile",
    DEFAULT,
    "",
);
pub const JOINT_STATES: Topic<JointState> = Topic::new(
    "feed/joint_states",
    ("feed_plant_sim (or a real drive)", "feed_controller, feed_recorder"),
    "`name: [feed_joint]`, measured `position` [m], stamped with the sample time",
    LOOP_INPUT,
    LOOP_INPUT_NOTE,
);
pub const COMMAND: Topic<DriveCommand> = Topic::new(
    "feed/command",
    ("feed_controller", "feed_plant_sim (or a real drive), feed_recorder"),
    "`voltage` [V], stamped with the stamp of the measurement it was computed from; `planned_voltage` [V]: the command planned for the next period, which the drive applies when that period's answer does not come",
    LOOP_INPUT,
    LOOP_INPUT_NOTE,
);
pub const CONTROLLER_STATE: Topic<ControllerState> = Topic::new(
    "feed/controller_state",
    ("feed_controller", "anyone, feed_recorder"),
    "every cycle: controller, reference, position, tracking error (reference − position), model error (position − reference-model output; NaN for pole placement), command [V], θ, timing",
    DEFAULT,
    "",
);
pub const CLOCK: Topic<Clock> = Topic::new(
    "/clock",
    ("feed_plant_sim in lockstep mode", "nodes with use_sim_time"),
    "simulated time",
    (Qos::reliable(1), Qos::best_effort(1)),
    "subscribed as rclpy's time source does; the reliable publisher matches best-effort and reliable subscribers",
);
/// rclcpp's /rosout publisher: reliable, keep last 1000, transient local, 10 s lifespan.
pub const ROSOUT: Topic<Log> = Topic::new(
    "/rosout",
    ("every node", "feedctl status, feed_recorder"),
    "log messages",
    (
        Qos { durability: Durability::TransientLocal, lifespan: Some(Duration::from_secs(10)), ..Qos::reliable(1000) },
        Qos::reliable(1000),
    ),
    "",
);
/// rclcpp's /parameter_events publisher: reliable, keep last 1000, volatile.
pub const PARAMETER_EVENTS: Topic<ParameterEvent> = Topic::new(
    "/parameter_events",
    ("every node", "feed_recorder"),
    "every accepted parameter change",
    (Qos::reliable(1000), Qos::reliable(1000)),
    "",
);

/// The feed axis's own topics (the interface's table), in the README's order.
pub const FEED_TOPICS: [TopicSpec; 6] =
    [REFERENCE_PROFILE.spec(), SETPOINT.spec(), JOINT_STATES.spec(), COMMAND.spec(), CONTROLLER_STATE.spec(), CLOCK.spec()];

/// Every topic named here: the feed topics, then ROS 2's /rosout and /parameter_events.
pub const ALL: [TopicSpec; 8] = [
    REFERENCE_PROFILE.spec(),
    SETPOINT.spec(),
    JOINT_STATES.spec(),
    COMMAND.spec(),
    CONTROLLER_STATE.spec(),
    CLOCK.spec(),
    ROSOUT.spec(),
    PARAMETER_EVENTS.spec(),
];

/// The topic of [`ALL`] called `name` (bare or under a namespace), if any.
pub fn find(name: &str) -> Option<&'static TopicSpec> {
    ALL.iter().find(|t| t.namespace_in(name).is_some())
}

/// The QoS a publisher of `type_name` offers: that of the topic of [`ALL`] carrying it, else rclpy's
/// default. (Each type travels on one topic here.)
pub fn offered_qos(type_name: &str) -> Qos {
    ALL.iter().find(|t| t.type_name == type_name).map_or(Qos::RCLPY_DEFAULT, |t| t.publisher_qos)
}

/// The topics table in Markdown, for the README: [`FEED_TOPICS`] with their QoS in words.
pub fn markdown() -> String {
    let mut out = String::from("| topic | type | publisher → subscribers | content | QoS |\n|---|---|---|---|---|\n");
    for t in &FEED_TOPICS {
        let qos = if t.publisher_qos == t.subscriber_qos {
            t.publisher_qos.describe()
        } else {
            format!("published {}; subscribed {}", t.publisher_qos.describe(), t.subscriber_qos.describe())
        };
        let note = if t.qos_note.is_empty() { String::new() } else { format!(": {}", t.qos_note) };
        out += &format!("| `{}` | `{}` | {} → {} | {} | {qos}{note} |\n", t.name, t.type_name, t.publisher, t.subscribers, t.content);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_types_come_from_the_messages() {
        assert_eq!(JOINT_STATES.type_name, JointState::TYPE_NAME);
        assert_eq!(CLOCK.package_and_type(), ("rosgraph_msgs", "Clock"));
        assert_eq!(COMMAND.absolute(), "/feed/command");
        assert_eq!(COMMAND.in_namespace("/arm1/"), "/arm1/feed/command");
        assert_eq!(CLOCK.in_namespace("/arm1"), "/clock");
        let mut names: Vec<&str> = ALL.iter().map(|t| t.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), ALL.len(), "a name twice");
    }

    #[test]
    fn namespace_in_finds_the_topic_under_any_namespace_only() {
        assert_eq!(COMMAND.namespace_in("feed/command"), Some(""));
        assert_eq!(COMMAND.namespace_in("/feed/command"), Some(""));
        assert_eq!(COMMAND.namespace_in("~/feed/command"), Some(""));
        assert_eq!(COMMAND.namespace_in("/a/b/feed/command"), Some("/a/b"));
        assert_eq!(COMMAND.namespace_in("/xfeed/command"), None);
        assert_eq!(COMMAND.namespace_in("/feed/command2"), None);
        assert_eq!(CLOCK.namespace_in("clock"), Some(""));
        assert_eq!(CLOCK.namespace_in("/arm1/clock"), Some("/arm1"));
        assert_eq!(find("/arm1/feed/joint_states").map(|t| t.type_name), Some(JointState::TYPE_NAME));
        assert!(find("/my/odd_topic").is_none());
    }

    #[test]
    fn qos_in_words_and_offered_per_type() {
        assert_eq!(Qos::RCLPY_DEFAULT.describe(), "reliable, keep last 10, volatile (rclpy's default)");
        assert_eq!(Qos::best_effort(1).describe(), "best-effort, keep last 1, volatile");
        assert_eq!(ROSOUT.publisher_qos.describe(), "reliable, keep last 1000, transient local, lifespan 10 s");
        assert_eq!(offered_qos(Clock::TYPE_NAME).depth, 1);
        assert_eq!(offered_qos("my_msgs/msg/Odd"), Qos::RCLPY_DEFAULT);
        let md = markdown();
        for t in &FEED_TOPICS {
            assert!(md.contains(&format!("| `{}` | `{}` |", t.name, t.type_name)), "{}:\n{md}", t.name);
        }
        assert_eq!(md.lines().count(), 2 + FEED_TOPICS.len());
    }
}

/// An action of the interface: its relative name, type and the QoS of its endpoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActionSpec {
    pub name: &'static str,
    /// `pkg/action/Name`.
    pub type_name: &'static str,
    pub server: &'static str,
    pub content: &'static str,
}

impl ActionSpec {
    /// `(package, type)` of the action, e.g. `("feed_msgs", "DrillCycle")`.
    pub fn package_and_type(&self) -> (&'static str, &'static str) {
        let t = split_type_name(self.type_name).expect("the action table's type names are valid");
        (t.package, t.name)
    }
}

/// rcl_action's QoS (and so rclpy's `ActionClient`'s): the three services and the feedback as
/// services and topics default to (reliable, volatile, keep last 10); the status topic reliable,
/// transient local, keep last 1, so a late client still gets every goal's last status.
pub const ACTION_SERVICE_QOS: Qos = Qos::RCLPY_DEFAULT;
pub const ACTION_FEEDBACK_QOS: Qos = Qos::RCLPY_DEFAULT;
pub const ACTION_STATUS_QOS: Qos = Qos { durability: Durability::TransientLocal, ..Qos::reliable(1) };

pub const DRILL_CYCLE: ActionSpec = ActionSpec {
    name: "feed/drill_cycle",
    type_name: crate::action::DRILL_CYCLE_TYPE,
    server: "feed_controller",
    content: "one drilling cycle: approach, feed (in pecks), dwell, retract; feedback at drill.feedback_rate_hz; cancel retracts",
};
