//! The `feed_plant_sim` ROS 2 node: a thin shell around [`crate::Plant`].
//!
//! Topics (relative, so `__ns` and remaps apply): it publishes `feed/joint_states`
//! (`sensor_msgs/JointState`, `name: [feed_joint]`, `position: [measured position]`, stamped) and
//! subscribes `feed/command` (`feed_msgs/DriveCommand`): the publisher reliable keep-last 10
//! volatile (rclpy's default), the subscription best-effort (`feed_ros::qos::loop_input`, matches
//! any publisher). In lockstep mode it also publishes `/clock`.
//!
//! - [`realtime`]: the plant steps in its own thread at absolute CLOCK_MONOTONIC deadlines; the
//!   subscription task hands the latest command over through a lock-free slot.
//! - [`lockstep`]: simulated time from 0; sample k is stamped k·period_ns, the plant steps when the
//!   command carrying that stamp arrives, in the order `feed_sim` uses (bit-identical runs).
//!
//! Parameters come from [`crate::PARAMS`] through `feed_ros::NodeShell`; every set is validated by
//! [`PlantConfig::from_params`] and accepted run-time changes reach the plant between two periods
//! through [`Plant::reconfigure`]. At exit (duration reached, SIGINT or SIGTERM) the node logs its
//! [`stats::RunStats`] and writes them to `stats_file`.

pub mod lockstep;
pub mod realtime;
pub mod slot;
pub mod stats;

use crate::{Plant, PlantConfig, PlantMode, PARAMS};
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::DriveCommand;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;
use feed_params::ParamSet;
use feed_ros::{qos, Logger, NodeShell, Publisher, Subscription};
use tokio::sync::watch;

/// The joint name in every JointState.
pub const JOINT_NAME: &str = "feed_joint";
pub const JOINT_STATES_TOPIC: &str = "feed/joint_states";
pub const COMMAND_TOPIC: &str = "feed/command";

/// Process exit codes.
pub const EXIT_OK: i32 = 0;
/// Bad arguments or parameters.
pub const EXIT_USAGE: i32 = 2;
/// Middleware or I/O failure.
pub const EXIT_FAILURE: i32 = 1;

/// The node's own settings, beside the plant's configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// 0 = until stopped.
    pub duration_s: f64,
    pub lockstep_resend_s: f64,
    pub spin_s: f64,
    /// The node's SCHED_FIFO priority (0 = normal scheduling).
    pub thread_priority: i64,
    /// "" = none.
    pub stats_file: String,
}

impl Settings {
    /// Reads the node rows of a set already checked against the table.
    pub fn from_params(p: &ParamSet) -> Settings {
        Settings {
            duration_s: p.f64("duration_s"),
            lockstep_resend_s: p.f64("lockstep_resend_s"),
            spin_s: p.f64("spin_s"),
            thread_priority: p.i64(feed_params::scheduling::THREAD_PRIORITY.name),
            stats_file: p.str("stats_file").to_string(),
        }
    }

    /// Plant steps in `duration_s` (rounded as feed_sim does), `None` for an unlimited run.
    pub fn steps(&self, period_ns: i64) -> Option<u64> {
        (self.duration_s > 0.0).then(|| (self.duration_s * 1e9 / period_ns as f64).round() as u64)
    }
}

/// One period in integer nanoseconds, as stamps are kept (the same rounding as `feed_sim`).
pub fn period_ns(rate_hz: f64) -> i64 {
    (1e9 / rate_hz).round() as i64
}

/// Why a received command is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("voltage must be a finite number, got {0}")]
    NonFiniteVoltage(f64),
}

/// Checks a command: returns its stamp (ns) and voltage.
pub fn check_command(cmd: &DriveCommand) -> Result<(i64, f64), CommandError> {
    if !cmd.voltage.is_finite() {
        return Err(CommandError::NonFiniteVoltage(cmd.voltage));
    }
    Ok((cmd.header.stamp.to_nanos(), cmd.voltage))
}

/// The sample message for one measurement.
pub fn joint_state(stamp_ns: i64, position_m: f64) -> JointState {
    JointState {
        header: Header { stamp: Time::from_nanos(stamp_ns), frame_id: String::new() },
        name: vec![JOINT_NAME.to_string()],
        position: vec![position_m],
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}

/// Logs refused commands without flooding: the 1st, 2nd, 4th, 8th, ... refusal.
pub(crate) fn log_refusal(log: &Logger, count: u64, what: &str) {
    if count.is_power_of_two() {
        log.warn(&format!("refused command on {COMMAND_TOPIC}: {what} (nothing applied; {count} refused so far)"));
    }
}

/// The node's ROS endpoints.
pub struct Endpoints {
    pub joint_states: Publisher<JointState>,
    pub command: Subscription<DriveCommand>,
}

fn validate(p: &ParamSet) -> Result<(), String> {
    PlantConfig::from_params(p).map(|_| ()).map_err(|e| e.to_string())
}

/// Builds the new plant configuration from an accepted parameter set (the shell already validated
/// it with the same builder, so an error here is a bug worth a log line, not a crash).
pub(crate) fn config_of(p: &ParamSet) -> Result<PlantConfig, String> {
    PlantConfig::from_params(p).map_err(|e| e.to_string())
}

/// Resolves at SIGINT/SIGTERM: a watch channel every loop can select on.
fn stop_channel(log: &Logger) -> std::io::Result<watch::Receiver<bool>> {
    let signal = feed_ros::shutdown_signal()?;
    let (tx, rx) = watch::channel(false);
    let log = log.clone();
    tokio::spawn(async move {
        let s = signal.await;
        log.info(&format!("{s:?}: stopping"));
        let _ = tx.send(true);
        // Keep the sender alive so receivers never see a closed channel as a stop.
        std::future::pending::<()>().await;
    });
    Ok(rx)
}

/// Runs the node with `argv` (program name first) and returns the process exit code.
/// Must be called inside a multi-threaded tokio runtime.
pub async fn run(argv: impl IntoIterator<Item = String>) -> i32 {
    let mut shell = match NodeShell::start(&PARAMS, argv, validate) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return e.exit_code();
        }
    };
    let log = shell.logger();
    if !shell.rest_args().is_empty() {
        log.error(&format!(
            "unexpected arguments {:?}: feed_plant_sim takes only ROS arguments after --ros-args",
            shell.rest_args()
        ));
        return EXIT_USAGE;
    }
    let params = shell.params();
    let (config, settings) = match config_of(&params) {
        Ok(c) => (c, Settings::from_params(&params)),
        Err(e) => {
            log.error(&format!("invalid configuration: {e}"));
            return EXIT_USAGE;
        }
    };
    let plant = match Plant::new(&config) {
        Ok(p) => p,
        Err(e) => {
            log.error(&format!("cannot build the plant: {e}"));
            return EXIT_USAGE;
        }
    };
    let stop = match stop_channel(&log) {
        Ok(s) => s,
        Err(e) => {
            log.error(&format!("cannot install signal handlers: {e}"));
            return EXIT_FAILURE;
        }
    };
    let endpoints = match endpoints(&mut shell) {
        Ok(e) => e,
        Err(e) => {
            log.error(&e);
            return EXIT_FAILURE;
        }
    };
    let result = match config.mode {
        PlantMode::Realtime => realtime::run(&shell, endpoints, plant, &settings, stop).await,
        PlantMode::Lockstep => lockstep::run(&mut shell, endpoints, plant, &settings, stop).await,
    };
    let stats = match result {
        Ok(s) => s,
        Err(e) => {
            log.error(&e);
            return EXIT_FAILURE;
        }
    };
    finish(&log, &settings, &stats)
}

fn endpoints(shell: &mut NodeShell) -> Result<Endpoints, String> {
    let joint_states = shell
        .publisher::<JointState>(JOINT_STATES_TOPIC, "sensor_msgs", "JointState", &qos::reliable())
        .map_err(|e| e.to_string())?;
    let command = shell
        .subscription::<DriveCommand>(COMMAND_TOPIC, "feed_msgs", "DriveCommand", &qos::loop_input())
        .map_err(|e| e.to_string())?;
    Ok(Endpoints { joint_states, command })
}

/// Logs the final stats (rosout/stderr and stdout as JSON) and writes the stats file.
fn finish(log: &Logger, settings: &Settings, stats: &stats::RunStats) -> i32 {
    log.info(&stats.log_line());
    let json = stats.to_json();
    println!("{json}");
    if !settings.stats_file.is_empty() {
        if let Err(e) = std::fs::write(&settings.stats_file, format!("{json}\n")) {
            log.error(&format!("cannot write stats_file '{}': {e}", settings.stats_file));
            return EXIT_FAILURE;
        }
    }
    EXIT_OK
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_with_non_finite_voltage_are_refused() {
        let mut c = DriveCommand { header: Header { stamp: Time::from_nanos(5_000_000), frame_id: String::new() }, voltage: 1.5 };
        assert_eq!(check_command(&c), Ok((5_000_000, 1.5)));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            c.voltage = bad;
            assert!(check_command(&c).unwrap_err().to_string().contains("finite"));
        }
    }

    #[test]
    fn settings_and_steps() {
        let mut p = ParamSet::defaults(&PARAMS);
        let s = Settings::from_params(&p);
        assert_eq!((s.duration_s, s.lockstep_resend_s, s.spin_s, s.stats_file.as_str()), (0.0, 0.5, 0.0, ""));
        assert_eq!(s.steps(1_000_000), None);
        p.set("duration_s", &feed_params::Value::Double(0.25)).unwrap();
        assert_eq!(Settings::from_params(&p).steps(period_ns(1000.0)), Some(250));
        assert_eq!(period_ns(3000.0), 333_333);
        let js = joint_state(1_500_000_000, 0.01);
        assert_eq!((js.header.stamp.sec, js.header.stamp.nanosec), (1, 500_000_000));
        assert_eq!(js.name, vec!["feed_joint"]);
        assert!(js.velocity.is_empty() && js.effort.is_empty());
    }
}
