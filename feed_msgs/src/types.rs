//! The message structs, one module per ROS package, fields in .msg order (CDR is positional).

use serde::{Deserialize, Serialize};

use crate::RosMessage;

macro_rules! ros_message {
    ($ty:ty, $name:literal, $path:literal) => {
        impl RosMessage for $ty {
            const TYPE_NAME: &'static str = $name;
            const DEFINITION: &'static str = include_str!($path);
        }
    };
}

/// `builtin_interfaces`.
pub mod builtin_interfaces {
    use super::*;

    /// `builtin_interfaces/msg/Time`: ROS time, seconds and nanoseconds (in [0, 1e9)).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize)]
    pub struct Time {
        pub sec: i32,
        pub nanosec: u32,
    }
    ros_message!(Time, "builtin_interfaces/msg/Time", "../ros/builtin_interfaces/msg/Time.msg");

    impl Time {
        /// The epoch (also ROS time before the first /clock message).
        pub const ZERO: Time = Time { sec: 0, nanosec: 0 };
        pub const fn new(sec: i32, nanosec: u32) -> Self {
            Time { sec, nanosec }
        }
        /// From nanoseconds since the epoch (negative times round towards −∞ in `sec`;
        /// seconds outside the i32 range saturate).
        pub fn from_nanos(nanos: i64) -> Self {
            let sec = nanos.div_euclid(1_000_000_000);
            let nanosec = nanos.rem_euclid(1_000_000_000) as u32;
            let sec = sec.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
            Time { sec, nanosec }
        }
        /// Nanoseconds since the epoch.
        pub fn to_nanos(&self) -> i64 {
            self.sec as i64 * 1_000_000_000 + self.nanosec as i64
        }
        /// From seconds (f64), rounded to the nearest nanosecond.
        pub fn from_secs_f64(secs: f64) -> Self {
            Self::from_nanos((secs * 1e9).round() as i64)
        }
        /// Seconds as f64.
        pub fn to_secs_f64(&self) -> f64 {
            self.sec as f64 + self.nanosec as f64 * 1e-9
        }
    }
}

/// `std_msgs`.
pub mod std_msgs {
    use super::*;
    use crate::builtin_interfaces::Time;

    /// `std_msgs/msg/Header`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Header {
        pub stamp: Time,
        pub frame_id: String,
    }
    ros_message!(Header, "std_msgs/msg/Header", "../ros/std_msgs/msg/Header.msg");

    /// `std_msgs/msg/Float64`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct Float64 {
        pub data: f64,
    }
    ros_message!(Float64, "std_msgs/msg/Float64", "../ros/std_msgs/msg/Float64.msg");
}

/// `sensor_msgs`.
pub mod sensor_msgs {
    use super::*;
    use crate::std_msgs::Header;

    /// `sensor_msgs/msg/JointState`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct JointState {
        pub header: Header,
        pub name: Vec<String>,
        pub position: Vec<f64>,
        pub velocity: Vec<f64>,
        pub effort: Vec<f64>,
    }
    ros_message!(JointState, "sensor_msgs/msg/JointState", "../ros/sensor_msgs/msg/JointState.msg");
}

/// `rosgraph_msgs`.
pub mod rosgraph_msgs {
    use super::*;
    use crate::builtin_interfaces::Time;

    /// `rosgraph_msgs/msg/Clock` (the `/clock` topic).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Clock {
        pub clock: Time,
    }
    ros_message!(Clock, "rosgraph_msgs/msg/Clock", "../ros/rosgraph_msgs/msg/Clock.msg");
}

/// `rcl_interfaces` (the `/rosout` and `/parameter_events` topics).
pub mod rcl_interfaces {
    use super::*;
    use crate::builtin_interfaces::Time;

    /// `rcl_interfaces/msg/Log` (the `/rosout` topic).
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    pub struct Log {
        pub stamp: Time,
        /// One of [`Log::DEBUG`] … [`Log::FATAL`].
        pub level: u8,
        pub name: String,
        pub msg: String,
        pub file: String,
        pub function: String,
        pub line: u32,
    }
    ros_message!(Log, "rcl_interfaces/msg/Log", "../ros/rcl_interfaces/msg/Log.msg");
    impl Log {
        pub const DEBUG: u8 = 10;
        pub const INFO: u8 = 20;
        pub const WARN: u8 = 30;
        pub const ERROR: u8 = 40;
        pub const FATAL: u8 = 50;
    }

    /// `rcl_interfaces/msg/ParameterEvent` (the `/parameter_events` topic).
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct ParameterEvent {
        pub stamp: Time,
        pub node: String,
        pub new_parameters: Vec<Parameter>,
        pub changed_parameters: Vec<Parameter>,
        pub deleted_parameters: Vec<Parameter>,
    }
    ros_message!(
        ParameterEvent,
        "rcl_interfaces/msg/ParameterEvent",
        "../ros/rcl_interfaces/msg/ParameterEvent.msg"
    );

    /// `rcl_interfaces/msg/Parameter`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Parameter {
        pub name: String,
        pub value: ParameterValue,
    }
    ros_message!(Parameter, "rcl_interfaces/msg/Parameter", "../ros/rcl_interfaces/msg/Parameter.msg");

    /// `rcl_interfaces/msg/ParameterValue`: `type` (one of the `PARAMETER_*` constants of
    /// `rcl_interfaces/msg/ParameterType`, here [`ParameterValue::NOT_SET`] …) selects the field.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct ParameterValue {
        #[serde(rename = "type")]
        pub r#type: u8,
        pub bool_value: bool,
        pub integer_value: i64,
        pub double_value: f64,
        pub string_value: String,
        pub byte_array_value: Vec<u8>,
        pub bool_array_value: Vec<bool>,
        pub integer_array_value: Vec<i64>,
        pub double_array_value: Vec<f64>,
        pub string_array_value: Vec<String>,
    }
    ros_message!(
        ParameterValue,
        "rcl_interfaces/msg/ParameterValue",
        "../ros/rcl_interfaces/msg/ParameterValue.msg"
    );
    impl ParameterValue {
        // rcl_interfaces/msg/ParameterType constants.
        pub const NOT_SET: u8 = 0;
        pub const BOOL: u8 = 1;
        pub const INTEGER: u8 = 2;
        pub const DOUBLE: u8 = 3;
        pub const STRING: u8 = 4;
        pub const BYTE_ARRAY: u8 = 5;
        pub const BOOL_ARRAY: u8 = 6;
        pub const INTEGER_ARRAY: u8 = 7;
        pub const DOUBLE_ARRAY: u8 = 8;
        pub const STRING_ARRAY: u8 = 9;
    }
}

/// The feed axis's own messages (`feed_msgs/msg/*`; definitions in `feed_msgs/msg/*.msg`).
pub mod msg {
    use super::*;
    use crate::std_msgs::Header;

    /// `feed_msgs/msg/ReferenceProfile`: a waveform for the controller to follow.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct ReferenceProfile {
        pub header: Header,
        /// `hold`, `step`, `ramp` or `sine`.
        pub waveform: String,
        /// [m]
        pub amplitude: f64,
        /// [Hz]
        pub frequency: f64,
        /// [m]
        pub offset: f64,
        /// [rad]
        pub phase: f64,
        /// Ramp time [s].
        pub duration: f64,
    }
    ros_message!(ReferenceProfile, "feed_msgs/msg/ReferenceProfile", "../msg/ReferenceProfile.msg");

    /// `feed_msgs/msg/DriveCommand`: the drive voltage; `header.stamp` is the stamp of the
    /// measurement it answers.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct DriveCommand {
        pub header: Header,
        /// [V]
        pub voltage: f64,
        /// The command planned for the next period [V], at most one (empty: none), for the drive
        /// to apply should that period's answer not come.
        pub planned_voltage: Vec<f64>,
    }
    ros_message!(DriveCommand, "feed_msgs/msg/DriveCommand", "../msg/DriveCommand.msg");

    /// `feed_msgs/msg/ControllerState`: published every control cycle.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct ControllerState {
        pub header: Header,
        /// `pole_placement` or `mrac`.
        pub controller: String,
        /// `paper` or `relative_degree_3`.
        pub mrac_structure: String,
        /// [m]
        pub reference: f64,
        /// [m/s]
        pub reference_velocity: f64,
        /// [m]
        pub position: f64,
        /// [m/s]
        pub velocity_estimate: f64,
        /// [m/s^2]
        pub acceleration_estimate: f64,
        /// reference − position [m]
        pub tracking_error: f64,
        /// [m]; NaN for pole placement.
        pub reference_model_output: f64,
        /// position − reference-model output [m]; NaN for pole placement.
        pub model_error: f64,
        /// Applied, after saturation [V].
        pub command: f64,
        /// [V]
        pub command_unsaturated: f64,
        pub saturated: bool,
        /// θ of the configured MRAC structure whatever law is active (4 values for paper, 6 for
        /// relative_degree_3; held, not adapting, under pole placement).
        pub theta: Vec<f64>,
        /// ρ of relative_degree_3 (held under pole placement); NaN for the paper structure.
        pub rho: f64,
        /// The active law adapts: mrac with mrac.adaptation_enabled; false under pole placement.
        pub adaptation_enabled: bool,
        pub measurement_timed_out: bool,
        pub rejected_references: u64,
        pub cycle: u64,
        /// [s]
        pub compute_time: f64,
        /// [s]
        pub loop_latency: f64,
        /// [V]
        pub friction_compensation: f64,
        /// [V]
        pub disturbance_estimate: f64,
        /// [s]
        pub measured_period: f64,
        pub sample_period_mismatch: bool,
        pub mrac_guard_trips: u64,
        pub mrac_fallback_active: bool,
        /// The running drill cycle's phase (`approach`, `feed`, …); empty when none runs.
        pub drill_phase: String,
        /// Measurements refused (implausible, stamp, malformed) since start.
        pub refused_joint_states: u64,
        pub refused_setpoints: u64,
        pub refused_reference_profiles: u64,
        /// Interruptions longer than measurement_timeout_s since start, and the last one's length [s].
        pub stalls: u64,
        pub last_stall_duration: f64,
    }
    ros_message!(ControllerState, "feed_msgs/msg/ControllerState", "../msg/ControllerState.msg");
}

/// Section `index` (0 = goal, 1 = result, 2 = feedback) of an .action text: the lines between
/// its `---` separators, as rosidl splits the file (the separator lines belong to no section).
pub(crate) const fn action_section(text: &'static str, index: usize) -> &'static str {
    let b = text.as_bytes();
    let (mut start, mut i, mut section) = (0, 0, 0);
    while i <= b.len() {
        // a line "---" (also the last line without a newline) ends a section
        let at_line_start = i == 0 || b[i - 1] == b'\n';
        let is_separator = at_line_start
            && i + 3 <= b.len()
            && b[i] == b'-'
            && b[i + 1] == b'-'
            && b[i + 2] == b'-'
            && (i + 3 == b.len() || b[i + 3] == b'\n');
        if is_separator || i == b.len() {
            if section == index {
                let (head, _) = b.split_at(i);
                let (_, body) = head.split_at(start);
                return match std::str::from_utf8(body) {
                    Ok(s) => s,
                    Err(_) => panic!("an .action section is not UTF-8"),
                };
            }
            if i == b.len() {
                break;
            }
            section += 1;
            start = if i + 4 <= b.len() { i + 4 } else { b.len() };
            i = start;
            continue;
        }
        i += 1;
    }
    panic!("an .action text has fewer sections than asked for")
}

/// The feed axis's actions (`feed_msgs/action/*`; definitions in `feed_msgs/action/*.action`).
/// Each action's goal, result and feedback are the message types rosidl generates as
/// `pkg/action/Name_Goal`, `_Result` and `_Feedback`; the service and topic wrappers around them
/// (goal id, status) are ros2-client's `action` types.
pub mod action {
    use super::*;

    const DRILL_CYCLE: &str = include_str!("../action/DrillCycle.action");

    /// `feed_msgs/action/DrillCycle_Goal`: one drilling cycle (positions [m] along the axis,
    /// positive into the work).
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct DrillCycleGoal {
        /// Where the tool meets the workpiece [m].
        pub surface_position: f64,
        /// Hole depth below the surface [m] (> 0).
        pub depth: f64,
        /// Feed velocity while cutting [m/s] (> 0).
        pub feed_rate: f64,
        /// The rapid approach ends this far before the surface [m] (0 = the controller's default).
        pub approach_clearance: f64,
        /// Approach and retract velocity [m/s] (0 = limits.max_velocity_m_s).
        pub rapid_velocity: f64,
        /// Time held at depth [s].
        pub dwell_time: f64,
        /// Where the axis goes after the dwell [m].
        pub retract_position: f64,
        /// 0 = one continuous feed; else clear chips every `peck_depth` [m].
        pub peck_depth: f64,
    }
    impl RosMessage for DrillCycleGoal {
        const TYPE_NAME: &'static str = "feed_msgs/action/DrillCycle_Goal";
        const DEFINITION: &'static str = action_section(DRILL_CYCLE, 0);
    }

    /// `feed_msgs/action/DrillCycle_Result`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct DrillCycleResult {
        pub success: bool,
        /// Why it failed, was rejected or cancelled.
        pub message: String,
        /// Position at the end of the dwell − surface_position [m].
        pub depth_reached: f64,
        /// depth_reached − depth [m].
        pub depth_error: f64,
        /// Largest excursion beyond surface_position + depth [m].
        pub max_overshoot: f64,
        /// Peak |measured feed rate − feed_rate| while cutting, 10 ms mean [m/s].
        pub feed_rate_ripple: f64,
        /// Goal accepted → at retract_position [s].
        pub cycle_time: f64,
    }
    impl RosMessage for DrillCycleResult {
        const TYPE_NAME: &'static str = "feed_msgs/action/DrillCycle_Result";
        const DEFINITION: &'static str = action_section(DRILL_CYCLE, 1);
    }

    /// `feed_msgs/action/DrillCycle_Feedback`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct DrillCycleFeedback {
        /// `approach`, `feed`, `peck_retract`, `peck_return`, `dwell`, `retract`.
        pub phase: String,
        /// [m]
        pub position: f64,
        /// [m]
        pub depth_remaining: f64,
        /// [m]
        pub tracking_error: f64,
        /// Measured [m/s].
        pub feed_rate: f64,
        /// Estimated input-referred disturbance [V].
        pub thrust_estimate: f64,
    }
    impl RosMessage for DrillCycleFeedback {
        const TYPE_NAME: &'static str = "feed_msgs/action/DrillCycle_Feedback";
        const DEFINITION: &'static str = action_section(DRILL_CYCLE, 2);
    }

    /// The action's type name, `feed_msgs/action/DrillCycle`.
    pub const DRILL_CYCLE_TYPE: &str = "feed_msgs/action/DrillCycle";
}
