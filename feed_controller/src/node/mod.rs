//! The `feed_controller` ROS 2 node (feature `node`): a thin shell around [`crate::Supervisor`].
//! Every number comes from the library; the node only moves messages and parameters.
//!
//! Every feed node is laid out the same way (`feed_plant_sim::node`, `feed_bag::node` too):
//! - [`run`] (this file): start the shell from the parameter table, build the configuration,
//!   create the endpoints, run the loop, stop cleanly; the binary only calls it.
//! - [`params`]: the whole-set check the shell runs on every parameter set, and what the node
//!   reads from a set besides the library's configuration.
//! - [`io`]: the endpoints, all on `feed_msgs::topics`, and the messages the node builds.
//! - the loop, [`control_loop`]: one control cycle per `feed/joint_states` sample, computed in the
//!   receiving task: `feed/command` (stamped with the sample's stamp) is published first, then
//!   `feed/controller_state`. A sample with the previous sample's stamp (a lockstep plant
//!   re-sending) is answered with the previous command, without another update. Only the
//!   newest queued sample is answered (after a stall the older ones describe an axis that has
//!   moved on). Every sample passes [`crate::sample_gate`] first: a refused one (implausible
//!   position or motion, stamp not newer or running ahead) gets no command and is counted per
//!   topic in `feed/controller_state`. An accepted sample after more than
//!   `measurement_timeout_s` without one is an interruption: counted, its length in the state,
//!   said on /rosout, and the laws restart from the measurement.
//!   `feed/reference_profile` and `feed/setpoint` are validated by the library; a refusal is
//!   logged, counted and changes nothing. Accepted parameter sets are swapped in between two
//!   cycles with `Supervisor::reconfigure` (bumpless). Measurement timeout on the node clock
//!   (use_sim_time honoured): 0 V and `measurement_timed_out` while no sample arrives.
//! - the action, [`drill_action`]: `feed/drill_cycle` served by a task of its own; its goals and
//!   cancels reach the loop between two cycles and the supervisor decides (`start_cycle` accepts
//!   or refuses with the reason, `cancel_cycle` retracts). After each cycle the loop sends the
//!   cycle's feedback when due (`drill.feedback_rate_hz` of sample time, so a lockstep run gives
//!   the same feedback every time) and its result once it has ended; `feed/controller_state`
//!   carries the phase (`drill_phase`). While a cycle runs the supervisor refuses profiles and
//!   setpoints, counted in `rejected_references` like any refusal.
//!
//! SIGINT/SIGTERM: a 0 V command stamped now, then exit 0.

pub mod control_loop;
pub mod drill_action;
pub mod io;
pub mod params;

use crate::params::{ControllerConfig, PARAMS};
use crate::supervisor::Supervisor;
use feed_ros::{exit, NodeShell};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// How long the node lingers after its last command (0 V) so the DDS writer can deliver it (and
/// answer a NACK) before the participant goes away.
const SHUTDOWN_LINGER: Duration = Duration::from_millis(150);

/// Runs the node with `argv` (program name first) until SIGINT/SIGTERM and returns the process
/// exit code. Must be called inside a multi-threaded tokio runtime.
pub async fn run(argv: impl IntoIterator<Item = String>) -> i32 {
    // The loop keeps it; the parameter service refuses a switch of law while a cycle runs.
    let cycle_running = Arc::new(AtomicBool::new(false));
    let running = cycle_running.clone();
    let validate = move |p: &feed_params::ParamSet| params::validate(p, running.load(Ordering::Relaxed));
    let mut shell = match NodeShell::start(&PARAMS, argv, validate) {
        Ok(s) => s,
        Err(e) => return e.report(),
    };
    let log = shell.logger();
    let shutdown = match feed_ros::shutdown_signal() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: cannot install signal handlers: {e}");
            return exit::FAILURE;
        }
    };
    let fail = |what: &str, e: &dyn std::fmt::Display| {
        log.error(&format!("{what}: {e}"));
        exit::FAILURE
    };
    // The shell validated the start-up set with the same builder: these cannot fail.
    let params = shell.params();
    let config = match ControllerConfig::from_params(&params) {
        Ok(c) => c,
        Err(e) => return fail("configuration", &e),
    };
    let supervisor = match Supervisor::new(&config) {
        Ok(s) => s,
        Err(e) => return fail("configuration", &e),
    };
    let (inputs, outputs) = match io::endpoints(&mut shell) {
        Ok(e) => e,
        Err(e) => return fail(&e.topic, &e.error),
    };
    let drill_action::LoopLink { requests: mut drill_requests, events: drill_events } =
        match drill_action::start(&mut shell, &feed_msgs::topics::DRILL_CYCLE) {
            Ok(link) => link,
            Err(e) => return fail(feed_msgs::topics::DRILL_CYCLE.name, &e),
        };
    let drill = control_loop::DrillLink { events: drill_events, cycle_running, commit_gate: shell.param_commit_gate() };
    let mut node = control_loop::Node::new(supervisor, params, config, shell.clock(), log.clone(), outputs, drill);
    node.apply_initial_profile();
    log.info(&format!(
        "{}: {} on {}, commands on {}, rate {} Hz",
        shell.identity().fully_qualified_name(),
        node.config().controller.name(),
        shell.resolve(feed_msgs::topics::JOINT_STATES.name).unwrap_or_default(),
        shell.resolve(feed_msgs::topics::COMMAND.name).unwrap_or_default(),
        node.config().rate_hz
    ));

    let signal = control_loop::run(&mut node, &inputs, &mut drill_requests, shell.param_updates(), shutdown).await;
    match control_loop::stop_the_drive(&mut node, &inputs).await {
        Some(stamp) => log.info(&format!(
            "{signal:?}: answered the sample of {}.{:09} s with 0 V, shutting down after {} cycles",
            stamp.sec,
            stamp.nanosec,
            node.cycles()
        )),
        None => log.info(&format!(
            "{signal:?}: no sample came to answer with 0 V (the drive's command timeout stops the axis), shutting down after {} cycles",
            node.cycles()
        )),
    }
    tokio::time::sleep(SHUTDOWN_LINGER).await;
    drop(node);
    drop(inputs);
    shell.shutdown().await;
    exit::OK
}
