//! The node's endpoints, all on the interface's topics (`feed_msgs::topics`), and the messages it
//! publishes.

use crate::messages::{self, CycleInfo};
use crate::supervisor::ControllerOutput;
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, DriveCommand, ReferenceProfile};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::{Float64, Header};
use feed_msgs::topics::{COMMAND, CONTROLLER_STATE, JOINT_STATES, REFERENCE_PROFILE, SETPOINT};
use feed_ros::{Logger, NodeShell, Publisher, ShellError, Subscription};

/// What the loop reads.
pub struct Inputs {
    pub samples: Subscription<JointState>,
    pub references: Subscription<ReferenceProfile>,
    pub setpoints: Subscription<Float64>,
}

/// What the loop publishes, with the state message it reuses every cycle.
pub struct Outputs {
    command: Publisher<DriveCommand>,
    state_pub: Publisher<ControllerState>,
    state: ControllerState,
    log: Logger,
    publish_failures: u64,
}

/// An endpoint that could not be created.
pub struct EndpointError {
    pub topic: &'static str,
    pub error: ShellError,
}

/// Creates every endpoint of the node.
pub fn endpoints(shell: &mut NodeShell) -> Result<(Inputs, Outputs), EndpointError> {
    fn on(topic: &'static str) -> impl FnOnce(ShellError) -> EndpointError {
        move |error| EndpointError { topic, error }
    }
    let inputs = Inputs {
        samples: shell.subscribe(&JOINT_STATES).map_err(on(JOINT_STATES.name))?,
        references: shell.subscribe(&REFERENCE_PROFILE).map_err(on(REFERENCE_PROFILE.name))?,
        setpoints: shell.subscribe(&SETPOINT).map_err(on(SETPOINT.name))?,
    };
    let outputs = Outputs {
        command: shell.advertise(&COMMAND).map_err(on(COMMAND.name))?,
        state_pub: shell.advertise(&CONTROLLER_STATE).map_err(on(CONTROLLER_STATE.name))?,
        state: ControllerState::default(),
        log: shell.logger(),
        publish_failures: 0,
    };
    Ok((inputs, outputs))
}

/// A command of `voltage` stamped `stamp`, without a plan.
pub fn command(stamp: Time, voltage: f64) -> DriveCommand {
    DriveCommand { header: Header { stamp, frame_id: String::new() }, voltage, planned_voltage: Vec::new() }
}

impl Outputs {
    pub fn publish_command(&mut self, cmd: DriveCommand) {
        if let Err(e) = self.command.publish(cmd) {
            self.publish_failed(COMMAND.name, &e.to_string());
        }
    }

    /// `drill_phase`: the running drill cycle's phase name, empty when none runs.
    pub fn publish_state(&mut self, stamp: Time, out: &ControllerOutput, info: &CycleInfo, drill_phase: &str) {
        messages::fill_controller_state(&mut self.state, stamp, out, info);
        if self.state.drill_phase != drill_phase {
            self.state.drill_phase.clear();
            self.state.drill_phase.push_str(drill_phase);
        }
        if let Err(e) = self.state_pub.publish(self.state.clone()) {
            self.publish_failed(CONTROLLER_STATE.name, &e.to_string());
        }
    }

    fn publish_failed(&mut self, topic: &str, e: &str) {
        self.publish_failures += 1;
        if self.publish_failures.is_power_of_two() {
            self.log.warn(&format!("publish {topic} failed ({} failures so far): {e}", self.publish_failures));
        }
    }
}
