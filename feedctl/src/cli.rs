//! The command line.

use clap::{Args, Parser, Subcommand, ValueEnum};

const AFTER_HELP: &str = "\
Environment:
  ROS_DOMAIN_ID   DDS domain (0-101, 215-232; default 0)
  ROS_AUTOMATIC_DISCOVERY_RANGE  SUBNET (default) or LOCALHOST
  ROS_STATIC_PEERS  semicolon-separated hosts to discover by unicast (where multicast is blocked)

Exit codes:
  0  ok
  1  refused or failed (e.g. \"Setting parameter failed: <reason>\", parameter not set)
  2  usage error (bad arguments, bad ROS_DOMAIN_ID or namespace)
  3  no node or peer answered within --timeout

Examples:
  feedctl reference sine --amplitude 0.05 --frequency 2
  feedctl setpoint 0.01
  feedctl param set controller mrac
  feedctl param get /feed_plant_sim mode
  feedctl echo state --count 3 --json
  feedctl drill \"{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2}\"
  feedctl status";

/// Drive and inspect the feed axis nodes over DDS, from a machine without ROS.
#[derive(Debug, Parser)]
#[command(name = "feedctl", version, after_help = AFTER_HELP, allow_negative_numbers = true)]
pub struct Cli {
    /// Namespace the feed nodes run in; relative topic and node names resolve under it.
    #[arg(long, global = true, default_value = "/", value_name = "NS")]
    pub namespace: String,
    /// Seconds to wait for a node or peer before giving up with exit code 3.
    #[arg(long, global = true, default_value_t = 5.0, value_name = "S", value_parser = positive_seconds)]
    pub timeout: f64,
    #[command(subcommand)]
    pub command: Command,
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number of seconds"))?;
    if v.is_finite() && v > 0.0 && v <= 86_400.0 {
        Ok(v)
    } else {
        Err(format!("{s}: must be > 0 and at most 86400 s"))
    }
}

fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s}: must be finite"))
    }
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Publish one feed_msgs/msg/ReferenceProfile on feed/reference_profile (SI units).
    Reference(ReferenceArgs),
    /// Publish one std_msgs/msg/Float64 position setpoint [m] on feed/setpoint.
    #[command(allow_negative_numbers = true)]
    Setpoint {
        /// Position [m].
        #[arg(value_parser = finite, allow_negative_numbers = true)]
        position: f64,
    },
    /// List, get, set or describe a node's parameters (like `ros2 param`).
    #[command(subcommand)]
    Param(ParamCommand),
    /// Print messages of feed/controller_state or feed/joint_states (like `ros2 topic echo`).
    Echo(EchoArgs),
    /// Run one drilling cycle on feed/drill_cycle (like `ros2 action send_goal --feedback`):
    /// progress lines, then the result; Ctrl-C cancels (the axis retracts).
    Drill(DrillArgs),
    /// Nodes up, loop rate, latency, missed cycles, active controller, recent warnings.
    Status {
        /// Seconds to sample feed/controller_state and /rosout after the first state arrives.
        #[arg(long, default_value_t = 1.0, value_name = "S", value_parser = positive_seconds)]
        window: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Waveform {
    Hold,
    Step,
    Ramp,
    Sine,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct ReferenceArgs {
    /// r(t) = offset (hold), offset + amplitude (step), offset + amplitude·min(t/duration, 1)
    /// (ramp), offset + amplitude·sin(2π·frequency·t + phase) (sine).
    #[arg(value_enum)]
    pub waveform: Waveform,
    /// [m] step height, ramp travel, sine amplitude (step, ramp, sine).
    #[arg(long, value_parser = finite, value_name = "M")]
    pub amplitude: Option<f64>,
    /// [Hz] (sine only; > 0).
    #[arg(long, value_parser = finite, value_name = "HZ")]
    pub frequency: Option<f64>,
    /// [m] added to the waveform (all waveforms; default 0).
    #[arg(long, value_parser = finite, value_name = "M")]
    pub offset: Option<f64>,
    /// [rad] phase at t = 0 (sine only; default 0).
    #[arg(long, value_parser = finite, value_name = "RAD")]
    pub phase: Option<f64>,
    /// [s] time the ramp takes to travel its amplitude (ramp only; > 0).
    #[arg(long, value_parser = finite, value_name = "S")]
    pub duration: Option<f64>,
}

#[derive(Debug, Subcommand)]
#[command(allow_negative_numbers = true)]
pub enum ParamCommand {
    /// list [NODE]: parameter names of NODE (default feed_controller).
    List {
        #[arg(value_name = "NODE")]
        node: Option<String>,
    },
    /// get [NODE] NAME
    Get {
        #[arg(value_name = "[NODE] NAME", num_args = 1..=2, required = true)]
        args: Vec<String>,
    },
    /// set [NODE] NAME VALUE: VALUE is YAML as for `ros2 param set` (1000 integer, 1000.0 double,
    /// [1, 2] double array, true, text).
    #[command(allow_negative_numbers = true)]
    Set {
        #[arg(value_name = "[NODE] NAME VALUE", num_args = 2..=3, required = true, allow_negative_numbers = true)]
        args: Vec<String>,
    },
    /// describe [NODE] NAME: type, description, read-only flag and ranges.
    Describe {
        #[arg(value_name = "[NODE] NAME", num_args = 1..=2, required = true)]
        args: Vec<String>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EchoTopic {
    /// feed/controller_state (feed_msgs/msg/ControllerState)
    State,
    /// feed/joint_states (sensor_msgs/msg/JointState)
    #[value(name = "joint_states", alias = "joint-states")]
    JointStates,
}

#[derive(Debug, Args)]
pub struct EchoArgs {
    #[arg(value_enum)]
    pub topic: EchoTopic,
    /// Stop after N messages (default: until interrupted).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub count: Option<u64>,
    /// One JSON object per line instead of YAML documents (NaN and infinities print as null).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct DrillArgs {
    /// The goal as `ros2 action send_goal` takes it, e.g. "{surface_position: 0.02, depth: 0.01,
    /// feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}" (SI units; fields left out are 0).
    #[arg(value_name = "GOAL")]
    pub goal: String,
    /// Seconds between progress lines within a phase (each phase change prints one too).
    #[arg(long, default_value_t = 0.5, value_name = "S", value_parser = positive_seconds)]
    pub every: f64,
    /// Print the result as one JSON object (with the status and the latencies) instead of YAML.
    #[arg(long)]
    pub json: bool,
}

pub const DEFAULT_NODE: &str = "feed_controller";
