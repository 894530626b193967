//! `feed_controller`: the ROS 2 node around [`feed_controller::Supervisor`]. A thin shell: every
//! number comes from the library; this file only moves messages.
//!
//! - `feed/joint_states` (sensor_msgs/JointState): one control cycle per sample, computed in the
//!   receiving task: `feed/command` (DriveCommand, stamped with the sample's stamp) is published
//!   first, then `feed/controller_state`. A sample with the previous sample's stamp (a lockstep
//!   plant re-sending) is answered with the previous command, without another update.
//! - `feed/reference_profile` (feed_msgs/ReferenceProfile) and `feed/setpoint` (std_msgs/Float64):
//!   validated by the library; a refusal is logged, counted and changes nothing.
//! - Parameters: validated whole by `ControllerConfig::from_params`, swapped in between two cycles
//!   with `Supervisor::reconfigure` (bumpless).
//! - Measurement timeout on the node clock (use_sim_time honoured): 0 V and
//!   `measurement_timed_out` while no sample arrives.
//! - SIGINT/SIGTERM: a 0 V command stamped now, then exit 0.
//!
//! `feed_controller --ros-args -p controller:=mrac -p reference.waveform:=sine -p reference.amplitude:=0.05 -p reference.frequency:=2.0`

use std::time::{Duration, Instant};

use feed_controller::messages::{self, CycleInfo};
use feed_controller::params::{initial_profile, ControllerConfig, PARAMS};
use feed_controller::supervisor::{ControllerOutput, Fault, Supervisor};
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, DriveCommand, ReferenceProfile as ReferenceProfileMsg};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::{Float64, Header};
use feed_params::ParamSet;
use feed_ros::{qos, Logger, NodeClock, NodeShell, Publisher};
use futures::StreamExt;

/// How long the node lingers after its last 0 V command so the DDS writer can deliver it (and
/// answer a NACK) before the participant goes away.
const SHUTDOWN_LINGER: Duration = Duration::from_millis(150);

/// The start-up and run-time check of a whole parameter set.
fn validate(p: &ParamSet) -> Result<(), String> {
    ControllerConfig::from_params(p).map(|_| ()).map_err(|e| e.to_string())
}

fn ros_time(t: feed_ros::Time) -> Time {
    Time::from_nanos(t.to_nanos())
}

/// The last sample answered.
struct LastSample {
    stamp: Time,
    time_s: f64,
    position_m: f64,
    /// Node-clock time of receipt [s].
    received_s: f64,
    command: DriveCommand,
}

struct Node {
    supervisor: Supervisor,
    params: ParamSet,
    config: ControllerConfig,
    clock: NodeClock,
    log: Logger,
    command_pub: Publisher<DriveCommand>,
    state_pub: Publisher<ControllerState>,
    state: ControllerState,
    last: Option<LastSample>,
    cycle: u64,
    rejected_references: u64,
    malformed_total: u64,
    malformed_burst: u64,
    /// A timeout was signalled since the last sample.
    timed_out: bool,
    publish_failures: u64,
}

impl Node {
    fn info(&self, compute_time_s: f64, loop_latency_s: f64) -> CycleInfo {
        CycleInfo {
            cycle: self.cycle,
            rejected_references: self.rejected_references,
            adaptation_enabled: self.adaptation_enabled(),
            compute_time_s,
            loop_latency_s,
        }
    }

    fn adaptation_enabled(&self) -> bool {
        use feed_controller::params::{ControllerKind, MracStructure};
        match (self.config.controller, self.config.mrac_structure) {
            (ControllerKind::PolePlacement, _) => false,
            (ControllerKind::Mrac, MracStructure::Paper) => self.config.mrac_paper.adaptation_enabled,
            (ControllerKind::Mrac, MracStructure::RelativeDegree3) => self.config.mrac_rd3.adaptation_enabled,
        }
    }

    fn publish_command(&mut self, cmd: DriveCommand) {
        if let Err(e) = self.command_pub.publish(cmd) {
            self.publish_failed("feed/command", &e.to_string());
        }
    }

    fn publish_state(&mut self, stamp: Time, out: &ControllerOutput, info: &CycleInfo) {
        messages::fill_controller_state(&mut self.state, stamp, out, info);
        if let Err(e) = self.state_pub.publish(self.state.clone()) {
            self.publish_failed("feed/controller_state", &e.to_string());
        }
    }

    fn publish_failed(&mut self, topic: &str, e: &str) {
        self.publish_failures += 1;
        if self.publish_failures.is_power_of_two() {
            self.log.warn(&format!("publish {topic} failed ({} failures so far): {e}", self.publish_failures));
        }
    }

    /// One `feed/joint_states` sample.
    fn on_sample(&mut self, msg: JointState, received: Instant) {
        let position_m = match messages::joint_position(&msg) {
            Ok(y) => y,
            Err(e) => return self.malformed(&e.to_string()),
        };
        let stamp = msg.header.stamp;
        let time_s = stamp.to_secs_f64();
        let received_s = self.clock.now_secs();
        let period_s = match &self.last {
            Some(last) if stamp == last.stamp && !self.timed_out => {
                // The lockstep plant re-sends when it waited too long: answer again, same command.
                let cmd = last.command.clone();
                self.publish_command(cmd);
                return;
            }
            Some(last) if stamp < last.stamp => {
                return self.malformed(&format!(
                    "stamp {}.{:09} s is older than the previous sample's {}.{:09} s",
                    stamp.sec, stamp.nanosec, last.stamp.sec, last.stamp.nanosec
                ));
            }
            Some(last) if stamp > last.stamp => time_s - last.time_s,
            _ => self.config.period_s,
        };
        if self.malformed_burst > 0 {
            self.log.info(&format!(
                "samples valid again after {} refused ({} since start)",
                self.malformed_burst, self.malformed_total
            ));
            self.malformed_burst = 0;
        }
        if self.timed_out {
            self.log.info("feed/joint_states samples resumed: control running again");
            self.timed_out = false;
        }
        let t0 = Instant::now();
        let out = self.supervisor.update(time_s, period_s, position_m);
        let compute_time_s = t0.elapsed().as_secs_f64();
        let command = DriveCommand { header: Header { stamp, frame_id: String::new() }, voltage: out.command_v };
        self.publish_command(command.clone());
        let loop_latency_s = received.elapsed().as_secs_f64();
        let info = self.info(compute_time_s, loop_latency_s);
        self.publish_state(stamp, &out, &info);
        self.last = Some(LastSample { stamp, time_s, position_m, received_s, command });
        self.cycle += 1;
    }

    fn malformed(&mut self, reason: &str) {
        self.malformed_total += 1;
        self.malformed_burst += 1;
        if self.malformed_burst == 1 {
            self.log.warn(&format!(
                "feed/joint_states sample refused: {reason} (further refusals are counted until a valid sample)"
            ));
        }
    }

    /// The periodic measurement check.
    fn on_tick(&mut self) {
        let Some(last) = &self.last else { return };
        let now_s = self.clock.now_secs();
        let age_s = now_s - last.received_s;
        if age_s <= self.config.measurement_timeout_s {
            return;
        }
        // The node decided the timeout on its own clock (the stamps may come from another one):
        // the supervisor is told the measurement is arbitrarily old, so it cannot round its way
        // into a normal cycle on the stale position.
        let (time_s, position_m) = (last.time_s + age_s, last.position_m);
        let out = self.supervisor.update_measured(time_s, self.config.period_s, position_m, f64::NEG_INFINITY);
        debug_assert_eq!(out.fault, Fault::MeasurementTimeout);
        let stamp = ros_time(self.clock.now());
        self.publish_command(DriveCommand { header: Header { stamp, frame_id: String::new() }, voltage: out.command_v });
        let info = self.info(0.0, 0.0);
        self.publish_state(stamp, &out, &info);
        if !self.timed_out {
            self.timed_out = true;
            self.log.warn(&format!(
                "no feed/joint_states sample for {age_s:.3} s (measurement_timeout_s = {}): commanding 0 V",
                self.config.measurement_timeout_s
            ));
        }
    }

    fn on_reference(&mut self, msg: ReferenceProfileMsg) {
        let result = messages::reference_profile(&msg).and_then(|p| self.supervisor.set_profile(&p).map(|()| p));
        match result {
            Ok(p) => self.log.info(&format!(
                "following reference profile {} (amplitude {} m, frequency {} Hz, offset {} m, phase {} rad, duration {} s)",
                p.waveform, p.amplitude_m, p.frequency_hz, p.offset_m, p.phase_rad, p.duration_s
            )),
            Err(e) => self.refuse_reference("feed/reference_profile", &e.to_string()),
        }
    }

    fn on_setpoint(&mut self, msg: Float64) {
        match self.supervisor.set_setpoint(msg.data) {
            Ok(()) => self.log.debug(&format!("setpoint {} m", msg.data)),
            Err(e) => self.refuse_reference("feed/setpoint", &e.to_string()),
        }
    }

    fn refuse_reference(&mut self, topic: &str, reason: &str) {
        self.rejected_references += 1;
        self.log.warn(&format!(
            "{topic} refused ({} refused since start), keeping the current reference: {reason}",
            self.rejected_references
        ));
    }

    /// An accepted parameter set (already validated by the shell with the same builder).
    fn on_params(&mut self, params: ParamSet) {
        let config = match ControllerConfig::from_params(&params) {
            Ok(c) => c,
            Err(e) => return self.log.error(&format!("accepted parameters do not design (nothing changed): {e}")),
        };
        if let Err(e) = self.supervisor.reconfigure(&config) {
            return self.log.error(&format!("reconfigure refused (nothing changed): {e}"));
        }
        let old = std::mem::replace(&mut self.config, config);
        let changed: Vec<String> = params
            .iter()
            .filter(|(spec, v)| self.params.get(spec.name) != Some(*v))
            .map(|(spec, v)| format!("{}={v}", spec.name))
            .collect();
        let reference_changed = changed.iter().any(|c| c.starts_with("reference."));
        self.params = params;
        self.log.info(&format!(
            "reconfigured between two cycles ({}): controller {} -> {}, mrac.structure {} -> {}",
            changed.join(", "),
            old.controller.name(),
            config.controller.name(),
            old.mrac_structure.name(),
            config.mrac_structure.name()
        ));
        if reference_changed {
            self.apply_initial_profile();
        }
    }

    fn apply_initial_profile(&mut self) {
        match initial_profile(&self.params, &self.config.stroke) {
            Ok(Some(p)) => match self.supervisor.set_profile(&p) {
                Ok(()) => self.log.info(&format!("following the reference.* profile: {} ({p:?})", p.waveform)),
                Err(e) => self.refuse_reference("reference.*", &e.to_string()),
            },
            Ok(None) => self.log.info("reference.waveform is empty: keeping the current reference"),
            Err(e) => self.refuse_reference("reference.*", &e.to_string()),
        }
    }

    fn on_shutdown(&mut self) {
        let stamp = ros_time(self.clock.now());
        self.publish_command(DriveCommand { header: Header { stamp, frame_id: String::new() }, voltage: 0.0 });
    }
}

fn tick_period(config: &ControllerConfig) -> Duration {
    Duration::from_secs_f64((config.measurement_timeout_s / 4.0).max(1e-3))
}

fn ticker(config: &ControllerConfig) -> tokio::time::Interval {
    let mut i = tokio::time::interval(tick_period(config));
    i.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    i
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let mut shell = NodeShell::start(&PARAMS, std::env::args(), validate).unwrap_or_else(|e| e.exit());
    let shutdown = feed_ros::shutdown_signal().unwrap_or_else(|e| {
        eprintln!("error: cannot install signal handlers: {e}");
        std::process::exit(1)
    });
    let log = shell.logger();
    let params = shell.params();
    let fail = |what: &str, e: &dyn std::fmt::Display| -> ! {
        log.error(&format!("{what}: {e}"));
        std::process::exit(1)
    };
    // The shell validated the start-up set with the same builder: these cannot fail.
    let config = ControllerConfig::from_params(&params).unwrap_or_else(|e| fail("configuration", &e));
    let supervisor = Supervisor::new(&config).unwrap_or_else(|e| fail("configuration", &e));
    let q = qos::reliable();
    let joint_sub = shell
        .subscription::<JointState>("feed/joint_states", "sensor_msgs", "JointState", &qos::loop_input())
        .unwrap_or_else(|e| fail("feed/joint_states", &e));
    let reference_sub = shell
        .subscription::<ReferenceProfileMsg>("feed/reference_profile", "feed_msgs", "ReferenceProfile", &q)
        .unwrap_or_else(|e| fail("feed/reference_profile", &e));
    let setpoint_sub =
        shell.subscription::<Float64>("feed/setpoint", "std_msgs", "Float64", &q).unwrap_or_else(|e| fail("feed/setpoint", &e));
    let command_pub =
        shell.publisher::<DriveCommand>("feed/command", "feed_msgs", "DriveCommand", &q).unwrap_or_else(|e| fail("feed/command", &e));
    let state_pub = shell
        .publisher::<ControllerState>("feed/controller_state", "feed_msgs", "ControllerState", &q)
        .unwrap_or_else(|e| fail("feed/controller_state", &e));

    let mut node = Node {
        supervisor,
        params,
        config,
        clock: shell.clock(),
        log: log.clone(),
        command_pub,
        state_pub,
        state: ControllerState::default(),
        last: None,
        cycle: 0,
        rejected_references: 0,
        malformed_total: 0,
        malformed_burst: 0,
        timed_out: false,
        publish_failures: 0,
    };
    node.apply_initial_profile();
    log.info(&format!(
        "{}: {} on {}, commands on {}, rate {} Hz",
        shell.identity().fully_qualified_name(),
        node.config.controller.name(),
        shell.resolve("feed/joint_states").unwrap_or_default(),
        shell.resolve("feed/command").unwrap_or_default(),
        node.config.rate_hz
    ));

    let mut updates = shell.param_updates();
    updates.mark_unchanged();
    let mut tick = ticker(&node.config);
    let joints = joint_sub.async_stream();
    let references = reference_sub.async_stream();
    let setpoints = setpoint_sub.async_stream();
    tokio::pin!(shutdown, joints, references, setpoints);
    let signal = loop {
        tokio::select! {
            biased;
            sig = &mut shutdown => break sig,
            Some(m) = joints.next() => {
                let received = Instant::now();
                match m {
                    Ok((msg, _)) => node.on_sample(msg, received),
                    Err(e) => node.malformed(&format!("cannot decode: {e}")),
                }
            }
            Ok(()) = updates.changed() => {
                let p = updates.borrow_and_update().clone();
                let old_period = tick_period(&node.config);
                node.on_params(p);
                if tick_period(&node.config) != old_period {
                    tick = ticker(&node.config);
                }
            }
            Some(m) = references.next() => match m {
                Ok((msg, _)) => node.on_reference(msg),
                Err(e) => node.refuse_reference("feed/reference_profile", &format!("cannot decode: {e}")),
            },
            Some(m) = setpoints.next() => match m {
                Ok((msg, _)) => node.on_setpoint(msg),
                Err(e) => node.refuse_reference("feed/setpoint", &format!("cannot decode: {e}")),
            },
            _ = tick.tick() => node.on_tick(),
        }
    };
    node.on_shutdown();
    log.info(&format!("{signal:?}: sent 0 V, shutting down after {} cycles", node.cycle));
    tokio::time::sleep(SHUTDOWN_LINGER).await;
    drop(node);
    drop(shell);
    std::process::exit(0);
}
