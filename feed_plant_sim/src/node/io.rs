//! The node's endpoints, on the interface's topics (`feed_msgs::topics`): it publishes
//! `feed/joint_states` and subscribes `feed/command` (best-effort, as every loop input); in
//! lockstep mode it also publishes `/clock` (`NodeShell::clock_publisher`).

use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::DriveCommand;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::topics::{self, COMMAND, JOINT_STATES};
use feed_ros::{Logger, NodeShell, Publisher, Subscription};

/// The node's ROS endpoints.
pub struct Endpoints {
    pub joint_states: Publisher<JointState>,
    pub command: Subscription<DriveCommand>,
}

impl Endpoints {
    pub fn create(shell: &mut NodeShell) -> Result<Endpoints, String> {
        let joint_states = shell.advertise(&JOINT_STATES).map_err(|e| e.to_string())?;
        let command = shell.subscribe(&COMMAND).map_err(|e| e.to_string())?;
        Ok(Endpoints { joint_states, command })
    }
}

/// The sample message for one measurement.
pub fn joint_state(stamp_ns: i64, position_m: f64) -> JointState {
    topics::feed_joint_state(Time::from_nanos(stamp_ns), position_m)
}

/// Logs refused commands without flooding: the 1st, 2nd, 4th, 8th, ... refusal.
pub(crate) fn log_refusal(log: &Logger, count: u64, what: &str) {
    if count.is_power_of_two() {
        log.warn(&format!("refused command on {}: {what} (nothing applied; {count} refused so far)", COMMAND.name));
    }
}

/// Said once per intruding publisher ([`super::Refusal::OtherPublisher`]'s `first_time`).
pub(crate) fn warn_second_publisher(log: &Logger) {
    log.warn(&format!("a second publisher commands {} while the commanding one is active: its commands are refused", COMMAND.name));
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn joint_state_carries_the_feed_joint_stamped() {
        let js = joint_state(1_500_000_000, 0.01);
        assert_eq!((js.header.stamp.sec, js.header.stamp.nanosec), (1, 500_000_000));
        assert_eq!(js.name, vec!["feed_joint"]);
        assert_eq!(js.position, vec![0.01]);
        assert!(js.velocity.is_empty() && js.effort.is_empty());
    }
}
