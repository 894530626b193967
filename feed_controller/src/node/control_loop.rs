//! The loop: one control cycle per `feed/joint_states` sample, references and parameter sets
//! between cycles, the measurement timeout on a tick.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::drill_action::{self, FromLoop, ToLoop};
use super::io::{command, Inputs, Outputs};
use super::params::{changes, tick_period};
use crate::drill::{AbortReason, DrillResult, Outcome};
use crate::messages::{self, CycleInfo};
use crate::params::{initial_profile, ControllerConfig};
use crate::sample_gate::{BacklogPace, SampleGate, Timeline, Verdict};
use crate::supervisor::{Fault, Supervisor, MAX_BRIDGED_PERIODS};
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{DriveCommand, ReferenceProfile};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Float64;
use feed_msgs::topics::{JOINT_STATES, REFERENCE_PROFILE, SETPOINT};
use feed_params::ParamSet;
use feed_ros::{Logger, NodeClock, Signal};
use futures::StreamExt;
use ros2_client::action::GoalId;
use tokio::sync::{mpsc, watch};

/// The last sample answered.
struct LastSample {
    stamp: Time,
    /// On the controller's timeline (the stamp, continued across a resync of the gate).
    time_s: f64,
    position_m: f64,
    /// Node-clock time of receipt [s].
    received_s: f64,
    command: DriveCommand,
}

/// The action goal the supervisor's drill cycle runs for.
struct ActionGoal {
    id: GoalId,
    /// Sample time at which the next feedback is due [s].
    next_feedback_s: f64,
}

/// Refusals per input topic, and the loop's interruptions.
#[derive(Default)]
struct Counters {
    refused_joint_states: u64,
    /// Refusals since the last accepted sample (one warning per burst).
    refused_burst: u64,
    refused_setpoints: u64,
    refused_reference_profiles: u64,
    stalls: u64,
    last_stall_duration_s: f64,
    /// Queued samples skipped for a newer one (answering the newest only).
    skipped_stale: u64,
}

/// The loop's side of the drill action: feedback and results to the action task, and whether a
/// cycle runs to the parameter service, whose commit gate a goal's acceptance holds.
pub struct DrillLink {
    pub events: mpsc::UnboundedSender<FromLoop>,
    pub cycle_running: Arc<AtomicBool>,
    pub commit_gate: feed_ros::CommitGate,
}

/// The loop's state: the supervisor, the configuration in force and the counters.
pub struct Node {
    supervisor: Supervisor,
    params: ParamSet,
    config: ControllerConfig,
    clock: NodeClock,
    log: Logger,
    out: Outputs,
    last: Option<LastSample>,
    cycle: u64,
    rejected_references: u64,
    counters: Counters,
    gate: SampleGate,
    /// The samples' stamps and the node's clock, each in seconds from its first reading.
    stamps: Timeline,
    node_time: Timeline,
    /// A timeout was signalled since the last sample.
    timed_out: bool,
    /// What /rosout was last told about the sample spacing and the MRAC guard.
    period_mismatch: bool,
    guard_trips: u64,
    /// To the `feed/drill_cycle` action task: feedback and results.
    drill_events: mpsc::UnboundedSender<FromLoop>,
    drill_goal: Option<ActionGoal>,
    /// Whether a drill cycle runs, for the parameter service's check (`params::validate`).
    cycle_running: Arc<AtomicBool>,
    commit_gate: feed_ros::CommitGate,
}

impl Node {
    pub fn new(
        supervisor: Supervisor,
        params: ParamSet,
        config: ControllerConfig,
        clock: NodeClock,
        log: Logger,
        out: Outputs,
        drill: DrillLink,
    ) -> Node {
        let gate = SampleGate::new(config.sample_limits);
        Node {
            supervisor,
            params,
            config,
            clock,
            log,
            out,
            last: None,
            cycle: 0,
            rejected_references: 0,
            counters: Counters::default(),
            gate,
            stamps: Timeline::default(),
            node_time: Timeline::default(),
            timed_out: false,
            period_mismatch: false,
            guard_trips: 0,
            drill_events: drill.events,
            drill_goal: None,
            cycle_running: drill.cycle_running,
            commit_gate: drill.commit_gate,
        }
    }

    /// The node's clock now, on its timeline [s].
    fn now_s(&mut self) -> f64 {
        let now = self.clock.now();
        self.node_time.seconds(now.to_nanos())
    }

    /// Tells /rosout when the sample spacing starts or stops disagreeing with rate_hz, and when
    /// the MRAC divergence guard trips (the state message carries both every cycle).
    fn report_changes(&mut self, out: &crate::supervisor::ControllerOutput) {
        if out.sample_period_mismatch != self.period_mismatch {
            self.period_mismatch = out.sample_period_mismatch;
            if out.sample_period_mismatch {
                self.log.warn(&format!(
                    "{} arrive every {:.6} s on average, more than 5 % off rate_hz = {} ({:.6} s): the laws are discretised for rate_hz",
                    JOINT_STATES.name, out.measured_period_s, self.config.rate_hz, self.config.period_s
                ));
            } else {
                self.log.info(&format!("sample spacing {:.6} s agrees with rate_hz again", out.measured_period_s));
            }
        }
        if out.mrac_guard_trips > self.guard_trips {
            self.guard_trips = out.mrac_guard_trips;
            self.log.warn(&format!(
                "MRAC divergence guard tripped ({} times since start): |y − ym| passed mrac.guard.model_error_max_m = {} m; fell back to {}",
                out.mrac_guard_trips,
                self.config.mrac_rd3.guard_model_error_max_mm / 1000.0,
                self.config.mrac_rd3.guard_fallback.name()
            ));
        }
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Control cycles run so far.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    fn info(&self, compute_time_s: f64, loop_latency_s: f64) -> CycleInfo {
        let c = &self.counters;
        CycleInfo {
            cycle: self.cycle,
            rejected_references: self.rejected_references,
            compute_time_s,
            loop_latency_s,
            refused_joint_states: c.refused_joint_states,
            refused_setpoints: c.refused_setpoints,
            refused_reference_profiles: c.refused_reference_profiles,
            stalls: c.stalls,
            last_stall_duration_s: c.last_stall_duration_s,
        }
    }

    /// One `feed/joint_states` sample.
    fn on_sample(&mut self, msg: JointState, received: Instant) {
        let position_m = match messages::joint_position(&msg) {
            Ok(y) => y,
            Err(e) => return self.refuse_sample(&e.to_string()),
        };
        let stamp = msg.header.stamp;
        let stamp_s = self.stamps.seconds(stamp.to_nanos());
        let received_s = self.now_s();
        if let Some(last) = &self.last {
            if stamp == last.stamp && !self.timed_out {
                // The lockstep plant re-sends when it waited too long: answer again, same command.
                let cmd = last.command.clone();
                self.out.publish_command(cmd);
                return;
            }
        }
        let late = self.gate.lateness_s(stamp_s, received_s) > self.late_after_s();
        let (time_s, period_s) = match self.gate.check(stamp_s, received_s, position_m) {
            Verdict::Accepted { time_s, interval_s, resynced } => {
                if resynced {
                    self.supervisor.restart_from_measurement();
                    self.log.warn(&format!(
                        "{} resynchronised on {} consistent samples the plausibility check had refused (a source clock that stepped, or an axis that really moved): continuing from stamp {}.{:09} s, the laws restarting from the measurement",
                        JOINT_STATES.name, self.config.sample_limits.resync_samples, stamp.sec, stamp.nanosec
                    ));
                }
                (time_s, interval_s)
            }
            Verdict::Refused(why) => return self.refuse_sample(&why.to_string()),
        };
        if late {
            // The freshest there is (the loop waited for a newer one): the usual latency now.
            self.gate.rebase_usual_latency_on(stamp_s, received_s);
            self.log.debug(&format!("{} sample came late and none newer followed: its latency is the usual one now", JOINT_STATES.name));
        }
        if self.counters.refused_burst > 0 {
            self.log.info(&format!(
                "samples valid again after {} refused ({} since start)",
                self.counters.refused_burst, self.counters.refused_joint_states
            ));
            self.counters.refused_burst = 0;
        }
        self.note_interruption(received_s);
        let t0 = Instant::now();
        let out = self.supervisor.update(time_s, period_s, position_m);
        let compute_time_s = t0.elapsed().as_secs_f64();
        self.report_changes(&out);
        let command = messages::drive_command(stamp, &out);
        self.out.publish_command(command.clone());
        let loop_latency_s = received.elapsed().as_secs_f64();
        let info = self.info(compute_time_s, loop_latency_s);
        self.out.publish_state(stamp, &out, &info, self.drill_phase());
        self.last = Some(LastSample { stamp, time_s, position_m, received_s, command });
        self.cycle += 1;
        self.after_drill_step(time_s);
    }

    /// The running drill cycle's phase name, empty when none runs.
    fn drill_phase(&self) -> &'static str {
        self.supervisor.cycle().filter(|c| !c.finished()).map_or("", |c| c.phase().name())
    }

    /// A `feed/drill_cycle` goal or cancel, between two cycles: the supervisor decides.
    fn on_drill_request(&mut self, request: ToLoop) {
        match request {
            ToLoop::Goal { id, goal, reply } => match self.supervisor.start_cycle(&messages::drill_goal(&goal)) {
                Ok(()) => {
                    if let Some(old) = self.drill_goal.take() {
                        // start_cycle ended it as preempted and forgot it: its figures are gone
                        let r = DrillResult {
                            outcome: Outcome::Aborted(AbortReason::Preempted),
                            depth_reached_m: f64::NAN,
                            depth_error_m: f64::NAN,
                            max_overshoot_m: f64::NAN,
                            feed_rate_ripple_m_s: f64::NAN,
                            cycle_time_s: f64::NAN,
                        };
                        self.finish_drill_goal(old.id, &r);
                    }
                    self.log.info(&format!(
                        "drill cycle {id:?} accepted after the sample of t = {:.9} s: surface {} m, depth {} m at {} m/s, dwell {} s, retract to {} m, peck {} m",
                        self.last.as_ref().map_or(f64::NAN, |l| l.time_s),
                        goal.surface_position, goal.depth, goal.feed_rate, goal.dwell_time, goal.retract_position, goal.peck_depth
                    ));
                    self.drill_goal = Some(ActionGoal { id, next_feedback_s: f64::NEG_INFINITY });
                    self.cycle_running.store(true, Ordering::Relaxed);
                    let _ = reply.send(Ok(()));
                }
                Err(e) => {
                    let _ = reply.send(Err(e.to_string()));
                }
            },
            ToLoop::Cancel { id } => {
                if self.drill_goal.as_ref().is_some_and(|g| g.id == id) && self.supervisor.cancel_cycle() {
                    self.log.info(&format!("drill cycle {id:?} cancelled: retracting to its retract_position"));
                }
            }
        }
    }

    /// After a cycle of the loop: the goal's feedback when due (on the samples' clock, so a
    /// lockstep run gives the same feedback every time), its result once the cycle has ended.
    fn after_drill_step(&mut self, time_s: f64) {
        self.cycle_running.store(self.supervisor.cycle_running(), Ordering::Relaxed);
        let Some(goal) = &mut self.drill_goal else { return };
        if time_s >= goal.next_feedback_s {
            if let Some(f) = self.supervisor.cycle_feedback() {
                let period_s = 1.0 / self.config.drill.feedback_rate_hz;
                // on the grid from the first feedback; after a gap, from now
                goal.next_feedback_s = match goal.next_feedback_s + period_s {
                    next if next > time_s => next,
                    _ => time_s + period_s,
                };
                let _ = self.drill_events.send(FromLoop::Feedback { id: goal.id, feedback: messages::drill_feedback(&f) });
            }
        }
        if let Some(r) = self.supervisor.take_cycle_result() {
            let id = goal.id;
            self.drill_goal = None;
            self.finish_drill_goal(id, &r);
        }
    }

    fn finish_drill_goal(&mut self, id: GoalId, r: &DrillResult) {
        let (status, result) = drill_action::result_msg(r);
        let text = format!(
            "drill cycle {id:?} {status:?}{}{}: depth reached {} m (error {} m), overshoot {} m, feed-rate ripple {} m/s, cycle time {} s",
            if result.message.is_empty() { "" } else { ": " },
            result.message,
            result.depth_reached,
            result.depth_error,
            result.max_overshoot,
            result.feed_rate_ripple,
            result.cycle_time
        );
        match r.outcome {
            Outcome::Aborted(_) => self.log.warn(&text),
            _ => self.log.info(&text),
        }
        let _ = self.drill_events.send(FromLoop::Finished { id, status, result });
    }

    /// An accepted sample after more than `measurement_timeout_s` without one: the loop was
    /// interrupted (this process stopped, the source stalled, the link was down). Counted, its
    /// length in the state message, said on /rosout.
    fn note_interruption(&mut self, received_s: f64) {
        let Some(last) = &self.last else { return };
        let gap_s = received_s - last.received_s;
        if gap_s <= self.config.measurement_timeout_s && !self.timed_out {
            return;
        }
        self.counters.stalls += 1;
        self.counters.last_stall_duration_s = gap_s;
        self.timed_out = false;
        self.log.warn(&format!(
            "{} samples resumed after {gap_s:.3} s without an accepted one (interruption {} since start; {} stale queued samples skipped so far): the laws restart from the measured position, from 0 V",
            JOINT_STATES.name, self.counters.stalls, self.counters.skipped_stale
        ));
    }

    /// A sample judged on its own is refused: counted, no command answers it (the drive holds the
    /// last one until its watchdog, the measurement timeout commands 0 V after that).
    fn refuse_sample(&mut self, reason: &str) {
        self.counters.refused_joint_states += 1;
        self.counters.refused_burst += 1;
        if self.counters.refused_burst == 1 {
            self.log.warn(&format!(
                "{} sample refused: {reason} (further refusals are counted until a valid sample)",
                JOINT_STATES.name
            ));
        }
    }

    /// Beyond this lateness a sample was queued while this process (or the network) stood
    /// still: the gap the laws can bridge, `MAX_BRIDGED_PERIODS` periods.
    fn late_after_s(&self) -> f64 {
        f64::from(MAX_BRIDGED_PERIODS) * self.config.period_s
    }

    /// When `msg` arrives so late that newer samples of the same burst may be on their way: how
    /// long nothing newer must come before it is taken for the newest. A sample late by L from a
    /// source that ran on stands for L/T newer ones, and RustDDS hands a backlog over with pauses
    /// of milliseconds (after a 2 s stop a fresh-clone CI run took a sample 0.65 s old for the
    /// newest after a 0.5 ms pause); a lockstep source sends nothing newer until answered, so
    /// the wait is what its falling behind costs: a twentieth of the lateness, at least
    /// [`BURST_QUIET`], at most half the measurement timeout.
    fn burst_quiet(&self, lateness_s: f64) -> Duration {
        let longest_s = (0.5 * self.config.measurement_timeout_s).max(BURST_QUIET.as_secs_f64());
        Duration::from_secs_f64((lateness_s / 20.0).clamp(BURST_QUIET.as_secs_f64(), longest_s))
    }

    /// `msg`'s lateness [s] when it is late enough that newer samples of a backlog may follow
    /// (more than the laws bridge), and its stamp [s].
    fn late_sample(&mut self, msg: &JointState) -> Option<(f64, f64)> {
        let stamp_s = self.stamps.seconds(msg.header.stamp.to_nanos());
        let received_s = self.now_s();
        let lateness_s = self.gate.lateness_s(stamp_s, received_s);
        (messages::joint_position(msg).is_ok() && lateness_s > self.late_after_s()).then_some((lateness_s, stamp_s))
    }

    /// Late samples stamped up to `stamp_s` came at their source's pace: that lateness is the
    /// usual one now, so the next ones are judged at once.
    fn came_at_its_pace(&mut self, stamp_s: f64) {
        let received_s = self.now_s();
        self.gate.rebase_usual_latency_on(stamp_s, received_s);
        self.log.debug(&format!("{} samples come late at their source's own pace: that latency is the usual one now", JOINT_STATES.name));
    }

    /// `n` queued samples were passed over for a newer one.
    fn skipped(&mut self, n: u64) {
        self.counters.skipped_stale += n;
    }

    /// The periodic measurement check.
    fn on_tick(&mut self) {
        let now_s = self.now_s();
        let Some(last) = &self.last else { return };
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
        let stamp = self.clock.now();
        self.out.publish_command(command(stamp, out.command_v));
        self.counters.last_stall_duration_s = age_s;
        let info = self.info(0.0, 0.0);
        self.out.publish_state(stamp, &out, &info, self.drill_phase());
        self.after_drill_step(time_s);
        if !self.timed_out {
            self.timed_out = true;
            self.log.warn(&format!(
                "no {} sample for {age_s:.3} s (measurement_timeout_s = {}): commanding 0 V",
                JOINT_STATES.name, self.config.measurement_timeout_s
            ));
        }
    }

    fn on_reference(&mut self, msg: ReferenceProfile) {
        let result = messages::reference_profile(&msg).and_then(|p| self.supervisor.set_profile(&p).map(|()| p));
        match result {
            Ok(p) => self.log.info(&format!(
                "following reference profile {} (amplitude {} m, frequency {} Hz, offset {} m, phase {} rad, duration {} s)",
                p.waveform, p.amplitude_m, p.frequency_hz, p.offset_m, p.phase_rad, p.duration_s
            )),
            Err(e) => {
                self.counters.refused_reference_profiles += 1;
                self.refuse_reference(REFERENCE_PROFILE.name, &e.to_string())
            }
        }
    }

    fn on_setpoint(&mut self, msg: Float64) {
        match self.supervisor.set_setpoint(msg.data) {
            Ok(()) => self.log.debug(&format!("setpoint {} m", msg.data)),
            Err(e) => {
                self.counters.refused_setpoints += 1;
                self.refuse_reference(SETPOINT.name, &e.to_string())
            }
        }
    }

    fn refuse_profile_undecodable(&mut self, e: &str) {
        self.counters.refused_reference_profiles += 1;
        self.refuse_reference(REFERENCE_PROFILE.name, &format!("cannot decode: {e}"));
    }

    fn refuse_setpoint_undecodable(&mut self, e: &str) {
        self.counters.refused_setpoints += 1;
        self.refuse_reference(SETPOINT.name, &format!("cannot decode: {e}"));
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
        self.gate.set_limits(config.sample_limits);
        let old = std::mem::replace(&mut self.config, config);
        let changed = changes(&self.params, &params);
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

    /// Follows the `reference.*` profile of the parameters, if they give one.
    pub fn apply_initial_profile(&mut self) {
        match initial_profile(&self.params, &self.config.stroke, &self.config.limits) {
            Ok(Some(p)) => match self.supervisor.set_profile(&p) {
                Ok(()) => self.log.info(&format!("following the reference.* profile: {} ({p:?})", p.waveform)),
                Err(e) => self.refuse_reference("reference.*", &e.to_string()),
            },
            Ok(None) => self.log.info("reference.waveform is empty: keeping the current reference"),
            Err(e) => self.refuse_reference("reference.*", &e.to_string()),
        }
    }

    /// The last command, 0 V (and 0 V planned), answering `msg` when it is a valid sample newer
    /// than the last one answered. A command answers a measurement: a drive refuses any other
    /// stamp, as feed_plant_sim does (a 0 V stamped with the node's clock was refused, and logged
    /// as such, at every shutdown).
    fn stop_on(&mut self, msg: &JointState) -> bool {
        let newer = self.last.as_ref().is_none_or(|last| msg.header.stamp.to_nanos() > last.stamp.to_nanos());
        if !newer || messages::joint_position(msg).is_err() {
            return false;
        }
        self.out.publish_command(DriveCommand { planned_voltage: vec![0.0], ..command(msg.header.stamp, 0.0) });
        true
    }
}

/// How long the last command waits for a sample to answer [periods]: the next one is due within one.
const STOP_WAIT_PERIODS: f64 = 3.0;

/// After the loop: the last command, 0 V, answering the newest sample queued or the next to come
/// within [`STOP_WAIT_PERIODS`] periods. Returns the stamp answered; None when no sample came (the
/// plant or drive is gone or silent: its command timeout holds it at 0 V).
pub async fn stop_the_drive(node: &mut Node, inputs: &Inputs) -> Option<Time> {
    let deadline = tokio::time::Instant::now() + Duration::from_secs_f64(node.config.period_s * STOP_WAIT_PERIODS);
    let joints = inputs.samples.async_stream();
    tokio::pin!(joints);
    while let Ok(Some(m)) = tokio::time::timeout_at(deadline, joints.next()).await {
        let Ok((mut msg, _)) = m else { continue };
        while let Ok(Some((newer, _))) = inputs.samples.take() {
            if supersedes(&newer, &msg) {
                msg = newer;
            }
        }
        if node.stop_on(&msg) {
            return Some(msg.header.stamp);
        }
    }
    None
}

/// Whether queued sample `newer` replaces `kept` as the one to answer: a later stamp (a
/// sample without a valid joint position never replaces a valid one).
fn supersedes(newer: &JointState, kept: &JointState) -> bool {
    match (messages::joint_position(newer).is_ok(), messages::joint_position(kept).is_ok()) {
        (true, false) => true,
        (false, true) => false,
        _ => newer.header.stamp.to_nanos() > kept.header.stamp.to_nanos(),
    }
}

/// A queued burst has ended when nothing newer came for at least this long (RustDDS hands over
/// most samples of a backlog some microseconds apart); longer the later the sample is.
const BURST_QUIET: Duration = Duration::from_micros(500);
/// How often a late sample's wait looks for newer ones.
const BURST_POLL: Duration = Duration::from_micros(200);
/// Over how many periods of stamps the wait judges whether late samples still come out of a
/// backlog or at their source's pace ([`BacklogPace`]).
const PACE_SPAN_PERIODS: f64 = 5.0;

type SampleResult = Result<(JointState, ros2_client::MessageInfo), ros2_client::ReadError>;

fn ticker(config: &ControllerConfig) -> tokio::time::Interval {
    let mut i = tokio::time::interval(tick_period(config));
    i.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    i
}

/// Applies the latest accepted parameter set; a new rate restarts the tick.
fn apply_params(node: &mut Node, updates: &mut watch::Receiver<ParamSet>, tick: &mut tokio::time::Interval) {
    let p = updates.borrow_and_update().clone();
    let old_period = tick_period(&node.config);
    node.on_params(p);
    if tick_period(&node.config) != old_period {
        *tick = ticker(&node.config);
    }
}

/// Runs the loop until `shutdown` resolves; returns the signal that stopped it.
pub async fn run(
    node: &mut Node,
    inputs: &Inputs,
    drill_requests: &mut mpsc::Receiver<ToLoop>,
    mut updates: watch::Receiver<ParamSet>,
    shutdown: impl std::future::Future<Output = Signal>,
) -> Signal {
    updates.mark_unchanged();
    let mut tick = ticker(&node.config);
    let joints = inputs.samples.async_stream();
    let references = inputs.references.async_stream();
    let setpoints = inputs.setpoints.async_stream();
    tokio::pin!(shutdown, joints, references, setpoints);
    loop {
        tokio::select! {
            biased;
            sig = &mut shutdown => break sig,
            Some(m) = joints.next() => {
                let received = Instant::now();
                // Answer the newest sample only: after a stall of this process the older ones
                // queued meanwhile describe an axis that has moved on. Newest by stamp, not by
                // queue position: a sample repaired after a loss (reliable QoS) or overtaken on
                // the network comes after newer ones, and answering it would be refused (older
                // than the last answered), leaving the whole burst unanswered.
                let (mut m, mut skipped) = (m, 0);
                let mut take_queued = |m: &mut SampleResult| {
                    let mut any = false;
                    while let Ok(Some(newer)) = inputs.samples.take() {
                        if m.as_ref().is_err() || m.as_ref().is_ok_and(|(kept, _)| supersedes(&newer.0, kept)) {
                            *m = Ok(newer);
                        }
                        skipped += 1;
                        any = true;
                    }
                    any
                };
                take_queued(&mut m);
                // After this process stood still (SIGSTOP, a long deschedule) the samples of
                // that time come out of its socket one by one, seconds old: answered as they
                // come, each command drove the present axis on the past's measurement (a 5 s
                // stop: 32 saturated cycles). A late sample waits until the burst stops coming
                // (nothing newer for a while, `burst_quiet`), and the newest is answered.
                let (waited_since, mut newest_since) = (Instant::now(), Instant::now());
                let mut late = m.as_ref().ok().and_then(|(msg, _)| node.late_sample(msg));
                let mut pace = late.map(|(l, s)| BacklogPace::new(l, s, PACE_SPAN_PERIODS * node.config.period_s));
                while let (Some((lateness_s, stamp_s)), Some(p)) = (late, pace.as_mut()) {
                    if newest_since.elapsed() >= node.burst_quiet(lateness_s)
                        || waited_since.elapsed() >= Duration::from_secs_f64(node.config.measurement_timeout_s)
                    {
                        break;
                    }
                    std::thread::sleep(BURST_POLL);
                    if !take_queued(&mut m) {
                        continue;
                    }
                    late = m.as_ref().ok().and_then(|(msg, _)| node.late_sample(msg));
                    match late {
                        Some((_, s)) if s <= stamp_s => {} // only older samples came (repairs)
                        Some((l, s)) if !p.still_backlog(l, s) => {
                            node.came_at_its_pace(s);
                            break;
                        }
                        _ => newest_since = Instant::now(),
                    }
                }
                let received = if skipped > 0 { Instant::now() } else { received };
                node.skipped(skipped);
                match m {
                    Ok((msg, _)) => node.on_sample(msg, received),
                    Err(e) => node.refuse_sample(&format!("cannot decode: {e}")),
                }
            }
            Ok(()) = updates.changed() => apply_params(node, &mut updates, &mut tick),
            Some(request) = drill_requests.recv() => {
                // A goal is judged under the parameters the service last accepted, not those this
                // loop last applied: under the gate no set is between its check against "no cycle
                // runs" and its delivery, and one delivered before is applied first. Otherwise a
                // switch to MRAC accepted just before a goal would be refused by the loop after
                // the service had answered success.
                let gate = Arc::clone(&node.commit_gate);
                let _held = gate.lock().unwrap_or_else(|p| p.into_inner());
                if updates.has_changed().unwrap_or(false) {
                    apply_params(node, &mut updates, &mut tick);
                }
                node.on_drill_request(request);
            }
            Some(m) = references.next() => match m {
                Ok((msg, _)) => node.on_reference(msg),
                Err(e) => node.refuse_profile_undecodable(&e.to_string()),
            },
            Some(m) = setpoints.next() => match m {
                Ok((msg, _)) => node.on_setpoint(msg),
                Err(e) => node.refuse_setpoint_undecodable(&e.to_string()),
            },
            _ = tick.tick() => node.on_tick(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(ns: i64, position: f64) -> JointState {
        feed_msgs::topics::feed_joint_state(Time::from_nanos(ns), position)
    }

    #[test]
    fn the_newest_queued_sample_is_the_latest_stamp_not_the_last_in_the_queue() {
        // A burst after a stall: 5, 6, 7 ms, then sample 3 ms repaired after its loss.
        let queue = [sample(5_000_000, 0.01), sample(6_000_000, 0.011), sample(7_000_000, 0.012), sample(3_000_000, 0.009)];
        let mut kept = &queue[0];
        for s in &queue[1..] {
            if supersedes(s, kept) {
                kept = s;
            }
        }
        assert_eq!(kept.header.stamp.to_nanos(), 7_000_000);
        // A malformed sample never displaces a valid one, whatever its stamp.
        let mut bad = sample(9_000_000, 0.0);
        bad.name = vec!["other".to_string()];
        assert!(!supersedes(&bad, &queue[2]));
        assert!(supersedes(&queue[3], &bad));
    }
}
