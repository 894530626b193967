//! ROS 2 message types of the feed axis: the Rust side of the `feed_msgs` interface package
//! (`feed_msgs/msg/*.msg`, embedded here with `include_str!`), the standard messages the nodes
//! use, their CDR encoding as rclpy/Fast DDS produce it, their rosbag2/MCAP `ros2msg` schemas and
//! their RIHS01 type hashes (REP 2011).
//!
//! ```
//! use feed_msgs::{msg::DriveCommand, from_cdr, to_cdr, RosMessage};
//! let cmd = DriveCommand { voltage: 1.5, ..Default::default() };
//! let bytes = to_cdr(&cmd);
//! assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
//! assert_eq!(from_cdr::<DriveCommand>(&bytes).unwrap(), cmd);
//! assert_eq!(DriveCommand::TYPE_NAME, "feed_msgs/msg/DriveCommand");
//! assert!(DriveCommand::type_hash().starts_with("RIHS01_"));
//! ```

mod cdr;
pub mod spec;
pub mod topics;
mod type_hash;
mod type_name;
mod types;

pub use cdr::{from_cdr, from_cdr_exact, from_cdr_prefix, to_cdr, to_cdr_into, try_to_cdr_into, CdrError, ENCAPSULATION_CDR_BE, ENCAPSULATION_CDR_LE};
pub use spec::{MsgSpec, SpecError};
pub use type_hash::{type_hash_of, TypeHashError};
pub use type_name::{split_type_name, TypeName, TypeNameError};
pub use types::{action, builtin_interfaces, msg, rcl_interfaces, rosgraph_msgs, sensor_msgs, std_msgs};

use serde::{de::DeserializeOwned, Serialize};

/// A ROS 2 message type: a serde struct with its fields in .msg order.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// Full type name, e.g. `"feed_msgs/msg/DriveCommand"`.
    const TYPE_NAME: &'static str;
    /// The type's .msg text, exactly as in its .msg file.
    const DEFINITION: &'static str;

    /// The rosbag2/MCAP `ros2msg` schema: the top-level text, then each dependency once (depth
    /// first, each type's dependencies in sorted order, as rosbag2 writes it), each preceded by a
    /// line of 80 `=` and a line `MSG: pkg/Type`.
    ///
    /// The dependencies are looked up among this crate's types ([`definition_of`]); a type
    /// outside this crate that depends on unknown types must override this method.
    fn schema_text() -> String {
        spec::schema_text(Self::TYPE_NAME, Self::DEFINITION, definition_of)
            .unwrap_or_else(|e| panic!("schema of {}: {e}", Self::TYPE_NAME))
    }

    /// The RIHS01 type hash (REP 2011), computed once from the .msg texts and cached.
    fn type_hash() -> &'static str {
        type_hash::cached_type_hash(Self::TYPE_NAME, Self::DEFINITION, definition_of)
            .unwrap_or_else(|e| panic!("type hash of {}: {e}", Self::TYPE_NAME))
    }
}

/// The .msg text of a message type this crate knows, by `pkg/msg/Type` or `pkg/Type` (or
/// `pkg/action/Name_Goal` etc.: that section of the .action file).
pub fn definition_of(type_name: &str) -> Option<&'static str> {
    use builtin_interfaces::*;
    use msg::*;
    use rcl_interfaces::*;
    use rosgraph_msgs::*;
    use sensor_msgs::*;
    use std_msgs::*;
    use action::*;
    let t = split_type_name(type_name).ok()?;
    macro_rules! find {
        ($($ty:ty),*) => {
            $( if split_type_name(<$ty>::TYPE_NAME).ok()?.same_type(&t) { return Some(<$ty>::DEFINITION); } )*
        };
    }
    find!(
        Time, Header, Float64, JointState, Clock, Log, ParameterEvent, Parameter, ParameterValue,
        ReferenceProfile, DriveCommand, ControllerState, DrillCycleGoal, DrillCycleResult, DrillCycleFeedback
    );
    None
}

/// Every message type name this crate defines (the actions' goal, result and feedback included).
pub const KNOWN_TYPES: &[&str] = &[
    "builtin_interfaces/msg/Time",
    "std_msgs/msg/Header",
    "std_msgs/msg/Float64",
    "sensor_msgs/msg/JointState",
    "rosgraph_msgs/msg/Clock",
    "rcl_interfaces/msg/Log",
    "rcl_interfaces/msg/ParameterEvent",
    "rcl_interfaces/msg/Parameter",
    "rcl_interfaces/msg/ParameterValue",
    "feed_msgs/msg/ReferenceProfile",
    "feed_msgs/msg/DriveCommand",
    "feed_msgs/msg/ControllerState",
    "feed_msgs/action/DrillCycle_Goal",
    "feed_msgs/action/DrillCycle_Result",
    "feed_msgs/action/DrillCycle_Feedback",
];
