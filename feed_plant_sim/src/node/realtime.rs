//! mode=realtime: the plant steps on its own monotonic clock at rate_hz.
//!
//! A dedicated thread sleeps to absolute CLOCK_MONOTONIC deadlines (`t0 + k·period`, so errors do
//! not accumulate), optionally spinning the last `spin_s`. Each period it takes the latest command
//! from the [`CommandSlot`] — waiting up to 0.9 of a period for the answer to the sample it just
//! published — (0 V once none came for `command_timeout_s`) and steps the plant with that command
//! acting from its *arrival* instant, the previous one holding until then, as a real drive applies
//! it ([`Plant::step_with_delay`]): transport and compute delay reach the simulated physics, so a
//! latency regression shows in the tracking, and feed_sim with `command_delay_s` set to the
//! measured latency reproduces the loop. It then hands the measurement, stamped with its sampling
//! instant (the node clock at the start plus k periods; with use_sim_time, the /clock time), to the
//! publishing thread through the lock-free [`Outbox`]: the deadline thread allocates nothing and
//! never takes a DDS lock ([`LoopCore`]'s cycle is checked by a counting allocator). A late
//! wake-up therefore shows as latency, not as an irregular period the controller would have to absorb.
//!
//! When the thread wakes more than a period late it steps the plant through the periods it missed
//! under the held command (the physics keeps real time) and hands over each of those samples,
//! stamped at its own instant: a controller's observer fed only the newest one would see the
//! position jump by several periods. The catch-up is bounded to [`CATCH_UP_MAX_PERIODS`]: after a
//! longer stall (the plant process stopped or descheduled) the simulated physics stays paused for
//! the rest, the loop skips to now (the next stamp is the current period's), counts the skipped
//! periods (`skipped_cycles`) and says so in the log. The subscription task admits commands through
//! the [`CommandAuthority`], writes the slot and measures the round trip against the
//! [`SampleRing`]. Nothing the thread does waits on the tokio side: logging goes through a bounded
//! channel it never blocks on.

use super::authority::{Admitted, CommandAuthority, Refusal, Refusals};
use super::slot::{Command, CommandSlot, Outbox, Sample, SampleRing};
use super::stats::{Histogram, RunStats, Summary};
use super::{config_of, joint_state, log_refusal, warn_second_publisher, Endpoints, Settings};
use crate::command_timing::{AppliedCommand, CommandTiming};
use crate::{Plant, PlantConfig, ANSWER_WAIT_FRACTION};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::topics::{COMMAND, JOINT_STATES};
use feed_params::ParamSet;
use feed_ros::scheduling::{self, monotonic_ns, sleep_until};
use feed_ros::{Logger, NodeClock, NodeShell, Publisher};
use futures::StreamExt;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::Thread;
use tokio::sync::{mpsc, oneshot, watch};

/// How often the loop reports its stats while running.
const REPORT_EVERY_NS: i64 = 5_000_000_000;

/// Missed periods the loop catches up after a late wake-up (stepping the physics and publishing
/// each sample); beyond this the rest is skipped (see the module doc). 50 samples in a burst is
/// what a controller's queue (keep-last, best-effort) and observer take without loss of sense.
pub const CATCH_UP_MAX_PERIODS: i64 = 50;

/// A late wake-up of this many periods or more is a stall the node reports (counted in
/// `stalls`; the log says the 1st, 2nd, 4th, ... of them).
pub const STALL_REPORT_PERIODS: i64 = 10;

/// How long the commanding publisher must be silent before another may take over: its command
/// timeout (a restarted controller takes over once the plant has timed the old one out), or 1 s
/// when the timeout is off.
fn takeover_ns(cfg: &PlantConfig) -> i64 {
    if cfg.command_timeout_s > 0.0 { secs_to_ns(cfg.command_timeout_s) } else { 1_000_000_000 }
}

/// State shared by the loop thread, the publishing thread and the tokio tasks.
struct Shared {
    stop: AtomicBool,
    slot: CommandSlot,
    ring: SampleRing,
    outbox: Outbox,
    pending: Mutex<Option<PlantConfig>>,
    has_pending: AtomicBool,
    commands: AtomicU64,
    refusals: Mutex<Refusals>,
    latency: Mutex<Histogram>,
    /// The loop thread, woken when a command arrives (it parks while it waits for one).
    loop_thread: std::sync::OnceLock<Thread>,
    /// With `delay_trace_file`: the stamps every command received answered, admitted or not
    /// (the trace's `unanswered` periods are the others).
    answered: Option<Mutex<Vec<i64>>>,
}

/// What the loop thread reports to the tokio side.
#[derive(Debug)]
enum Event {
    Loop(LoopEvent),
    Reconfigured,
    ReconfigureFailed(String),
    PublishFailed { count: u64, reason: String },
    Progress(LoopStats),
    /// The loop thread's own priority: Ok(priority) or the reason it was refused.
    LoopPriority(Result<i32, String>),
}

/// What one cycle of [`LoopCore`] has to say (plain data: the cycle allocates nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoopEvent {
    /// No command for longer than the timeout: 0 V from now. `after_stop`: the last command was
    /// a stop (0 V and 0 V planned, as feed_controller's last one), so the silence is expected.
    TimedOut { silent_s: f64, after_stop: bool },
    Resumed { silent_s: f64 },
    /// Woke `late_s` after the deadline: `caught_up` periods stepped, `skipped` periods skipped;
    /// the `count`-th such stall.
    Stalled { late_s: f64, caught_up: u64, skipped: u64, count: u64 },
    /// The outbox was full: `count` samples were not published so far.
    HandOverDropped { count: u64 },
}

/// The loop's own counters.
#[derive(Clone, Copy, Debug, Default)]
pub struct LoopStats {
    pub cycles: u64,
    pub missed: u64,
    pub timeouts: u64,
    /// Periods skipped after stalls longer than [`CATCH_UP_MAX_PERIODS`].
    pub skipped: u64,
    /// Periods that applied the last command's plan (its successor did not come in time).
    pub planned: u64,
    /// Samples the outbox had no room for.
    pub dropped_samples: u64,
    /// Late wake-ups of [`STALL_REPORT_PERIODS`] or more.
    pub stalls: u64,
    pub jitter: Option<Summary>,
    pub plant_time_s: f64,
}

/// Waits until the slot holds the answer to `stamp_ns` or the monotonic clock reaches `until_ns`.
/// The thread parks (the subscription task unparks it on every command): no polling, the
/// controller needs the core meanwhile on a small machine.
fn wait_for_answer(slot: &CommandSlot, stamp_ns: i64, until_ns: i64) {
    loop {
        if slot.read().map(|c| c.stamp_ns) == Some(stamp_ns) {
            return;
        }
        let left_ns = until_ns - monotonic_ns();
        if left_ns <= 0 {
            return;
        }
        std::thread::park_timeout(std::time::Duration::from_nanos(left_ns as u64));
    }
}

/// The deadline thread's work without its clock and threads: apply the command, step, catch up,
/// hand the samples over. No allocation, no lock, no DDS (test `no_alloc_realtime_cycle`).
pub struct LoopCore {
    plant: Plant,
    period_ns: i64,
    timeout_ns: i64,
    stats: LoopStats,
    jitter: Histogram,
    /// Stamp of the last sample handed over, and when (monotonic ns).
    last_stamp_ns: i64,
    sampled_ns: i64,
    last_seq: u64,
    last_command_ns: i64,
    /// Commands arrive and have not timed out.
    flowing: bool,
    /// The last new command was a stop: 0 V, and 0 V planned.
    stopped: bool,
    timed_out: bool,
    /// The command applied in the last cycle (held through a catch-up).
    held_v: f64,
    /// The last fresh command's plan for the next period, until a period applies it (NaN: none
    /// or used), and how long after its sample that command arrived (the plan acts as late).
    plan_v: f64,
    plan_delay_s: f64,
    /// Each period's applied command and its delay, when asked for (`delay_trace_file`): room
    /// for the whole run is made at the start, so recording allocates nothing.
    timing: Vec<AppliedCommand>,
    /// And the plant's true position at each recorded period's end (the same room).
    positions_m: Vec<f64>,
    /// The stamp of the first sample handed over (the first recorded period's).
    first_stamp_ns: Option<i64>,
    /// What the last period applied, relative to it (recorded or not).
    applied: AppliedCommand,
}

impl LoopCore {
    /// `now_ns`: the monotonic start (the command timeout counts from the first command on).
    pub fn new(plant: Plant, period_ns: i64, now_ns: i64) -> LoopCore {
        let timeout_ns = secs_to_ns(plant.config().command_timeout_s);
        LoopCore {
            plant,
            period_ns,
            timeout_ns,
            stats: LoopStats::default(),
            jitter: Histogram::new(),
            last_stamp_ns: i64::MIN,
            sampled_ns: now_ns,
            last_seq: 0,
            last_command_ns: now_ns,
            flowing: false,
            stopped: false,
            timed_out: false,
            held_v: 0.0,
            plan_v: f64::NAN,
            plan_delay_s: 0.0,
            timing: Vec::new(),
            positions_m: Vec::new(),
            first_stamp_ns: None,
            applied: AppliedCommand::NONE,
        }
    }

    /// Records the first `periods` periods' applied commands and positions
    /// ([`LoopCore::take_timing`]).
    pub fn record_timing(&mut self, periods: usize) {
        self.timing = Vec::with_capacity(periods);
        self.positions_m = Vec::with_capacity(periods);
    }

    /// What was recorded, in order.
    pub fn take_timing(&mut self) -> CommandTiming {
        CommandTiming {
            period_s: self.period_ns as f64 * 1e-9,
            first_stamp_ns: self.first_stamp_ns,
            periods: std::mem::take(&mut self.timing),
            unanswered: Vec::new(),
            positions_m: std::mem::take(&mut self.positions_m),
        }
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }
    pub fn stats(&self) -> LoopStats {
        self.stats
    }
    /// The stamp of the last sample handed over (the one the next command should answer).
    pub fn last_stamp_ns(&self) -> i64 {
        self.last_stamp_ns
    }

    /// Applies an accepted reconfiguration between two periods.
    pub fn reconfigure(&mut self, cfg: &PlantConfig) -> Result<(), crate::ConfigError> {
        self.plant.reconfigure(cfg)?;
        self.timeout_ns = secs_to_ns(cfg.command_timeout_s);
        Ok(())
    }

    /// One period: the latest command (a new one acting from its arrival if that was after the
    /// sample, or its plan if it answers the previous sample; when none came, the last one's plan
    /// for this period, acting as late after the sample as that one did, then held; 0 V after
    /// the timeout), one plant step.
    pub fn step(&mut self, command: Option<Command>, now_ns: i64, events: &mut impl FnMut(LoopEvent)) {
        // A command this period applies for the first time.
        let fresh = command.is_some_and(|c| c.seq != self.last_seq);
        if let Some(c) = command {
            if c.seq != self.last_seq {
                self.last_seq = c.seq;
                if self.timed_out {
                    self.timed_out = false;
                    events(LoopEvent::Resumed { silent_s: (c.received_ns - self.last_command_ns) as f64 * 1e-9 });
                }
                self.last_command_ns = c.received_ns;
                self.flowing = true;
                self.stopped = c.voltage_v == 0.0 && c.planned_v == 0.0;
            }
            // Not answered in time: the previous command holds for this period.
            if self.flowing && c.stamp_ns != self.last_stamp_ns {
                self.stats.missed += 1;
            }
        }
        let silent_ns = now_ns - self.last_command_ns;
        // Armed by the first command: before it the plant holds 0 V anyway.
        if self.timeout_ns > 0 && self.last_seq > 0 && silent_ns > self.timeout_ns && !self.timed_out {
            self.timed_out = true;
            self.flowing = false;
            self.stats.timeouts += 1;
            events(LoopEvent::TimedOut { silent_s: silent_ns as f64 * 1e-9, after_stop: self.stopped });
        }
        let (u, delay_s, lag, planned) = match command {
            // A new command acts from its arrival, the previous one holding until then: the answer
            // to this sample, and as well a late answer to an earlier one that came in after this
            // sample was taken (with jitter, the answer to sample k may arrive after sample k+1:
            // applied from k+1's instant it would act before it existed). One that arrived before
            // this sample, a held one and the timeout's 0 V act from the sample on.
            // When no new command came, the last one's plan for the period after its own: its
            // successor was lost (or its sample was), and holding the command would miss a
            // period's change of the law's feed-forward and friction compensation. Likewise a
            // plan comes before its command when that command came a period late.
            Some(c) if !self.timed_out => {
                let lag = (self.last_stamp_ns - c.stamp_ns) / self.period_ns.max(1);
                let lag = i32::try_from(lag.max(0)).unwrap_or(i32::MAX);
                let arrival_s = (c.received_ns - self.sampled_ns).max(0) as f64 * 1e-9;
                if fresh && lag == 1 && c.planned_v.is_finite() {
                    // The answer to the previous sample, late: its plan is this period's command
                    // (the command itself was the last period's).
                    self.plan_v = f64::NAN;
                    self.stats.planned += 1;
                    (c.planned_v, arrival_s, lag, true)
                } else if fresh {
                    // A plan is for the period after its command's own.
                    let plan_v = if lag == 0 { c.planned_v } else { f64::NAN };
                    (self.plan_v, self.plan_delay_s) = (plan_v, arrival_s);
                    (c.voltage_v, arrival_s, lag, false)
                } else if lag == 1 && self.plan_v.is_finite() {
                    self.stats.planned += 1;
                    (std::mem::replace(&mut self.plan_v, f64::NAN), self.plan_delay_s, lag, true)
                } else {
                    // Held: that command, or its plan when the plan was what the last period applied.
                    self.plan_v = f64::NAN;
                    (self.held_v, 0.0, lag, self.applied.planned)
                }
            }
            _ => {
                self.plan_v = f64::NAN;
                (0.0, 0.0, -1, false)
            }
        };
        self.record(AppliedCommand { lag, delay_s, planned });
        self.held_v = u;
        let after = self.plant.step_with_delay(u, delay_s);
        self.stepped(after);
    }

    /// One period's applied command: remembered, and recorded while there is room (made at the
    /// start: no allocation).
    fn record(&mut self, applied: AppliedCommand) {
        self.applied = applied;
        if self.timing.len() < self.timing.capacity() {
            self.timing.push(applied);
        }
    }

    /// A period stepped: counted, and its position recorded while there is room.
    fn stepped(&mut self, after: crate::PlantState) {
        self.stats.plant_time_s = after.time_s;
        self.stats.cycles += 1;
        if self.positions_m.len() < self.positions_m.capacity() {
            self.positions_m.push(after.position_m);
        }
    }

    /// After the wake-up at `woke_ns` for period `k` (deadline `deadline_ns`): records the jitter and,
    /// when more than a period late, catches up to [`CATCH_UP_MAX_PERIODS`] missed periods under the
    /// held command (each sample handed over with `stamp_of(k)`) and skips the rest. Returns the
    /// new period index.
    pub fn after_wake(
        &mut self,
        k: i64,
        deadline_ns: i64,
        woke_ns: i64,
        steps: Option<u64>,
        out: &mut impl FnMut(&mut LoopCore, i64),
        events: &mut impl FnMut(LoopEvent),
    ) -> i64 {
        let late_ns = woke_ns - deadline_ns;
        self.jitter.record(late_ns);
        let behind = late_ns / self.period_ns;
        if behind <= 0 {
            return k;
        }
        let mut k = k;
        let mut caught_up = 0u64;
        for _ in 0..behind.min(CATCH_UP_MAX_PERIODS) {
            if steps.is_some_and(|n| self.stats.cycles >= n) {
                break;
            }
            out(self, k);
            // The held command, one period older now, from the sample on.
            let last = self.applied;
            self.record(AppliedCommand { lag: if last.lag < 0 { last.lag } else { last.lag.saturating_add(1) }, delay_s: 0.0, planned: last.planned });
            let after = self.plant.step(self.held_v);
            self.stepped(after);
            self.stats.missed += 1;
            caught_up += 1;
            k += 1;
        }
        let skipped = (behind - CATCH_UP_MAX_PERIODS).max(0);
        self.stats.skipped += skipped as u64;
        k += skipped;
        // A few periods late is the shared machine's daily noise (counted as missed); a stall worth
        // a line is one of STALL_REPORT_PERIODS or more.
        if behind >= STALL_REPORT_PERIODS {
            self.stats.stalls += 1;
            events(LoopEvent::Stalled { late_s: late_ns as f64 * 1e-9, caught_up, skipped: skipped as u64, count: self.stats.stalls });
        }
        k
    }

    /// Hands the current measurement, stamped `stamp_ns`, to the publishing thread (and remembers
    /// when, for the round trip). `false` when the outbox was full.
    pub fn hand_over(&mut self, stamp_ns: i64, ring: &SampleRing, outbox: &Outbox, now_ns: i64, events: &mut impl FnMut(LoopEvent)) -> bool {
        // Record first: a fast answer may arrive before the sample is even on the wire.
        ring.push(stamp_ns, now_ns);
        self.first_stamp_ns.get_or_insert(stamp_ns);
        self.last_stamp_ns = stamp_ns;
        self.sampled_ns = now_ns;
        let queued = outbox.push(Sample { stamp_ns, position_m: self.plant.measured_position_m() });
        if !queued {
            self.stats.dropped_samples += 1;
            if self.stats.dropped_samples.is_power_of_two() {
                events(LoopEvent::HandOverDropped { count: self.stats.dropped_samples });
            }
        }
        queued
    }

    /// Records a wake-up's lateness (tests; [`LoopCore::after_wake`] does it in the node).
    pub fn jitter(&self) -> Option<Summary> {
        self.jitter.summary()
    }
}

struct LoopThread {
    core: LoopCore,
    clock: NodeClock,
    shared: Arc<Shared>,
    publisher_thread: Thread,
    events: mpsc::Sender<Event>,
    period_ns: i64,
    spin_ns: i64,
    steps: Option<u64>,
    /// SCHED_FIFO priority of the loop thread (None: as the rest of the node).
    loop_priority: Option<i32>,
}

impl LoopThread {
    fn stamp(&self, stamp_ns: i64) -> i64 {
        if self.clock.use_sim_time() { self.clock.now().to_nanos() } else { stamp_ns }
    }

    fn run(mut self) -> (LoopStats, CommandTiming) {
        // Linux lets a sleeping thread wake up to 50 µs late by default (timer slack), half the
        // jitter budget of a 1 kHz loop: ask for the tightest wake-ups for this thread.
        // SAFETY: PR_SET_TIMERSLACK takes one integer argument and affects only the calling thread.
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
        if let Some(p) = self.loop_priority {
            let _ = self.events.try_send(Event::LoopPriority(scheduling::set_current_thread_fifo(p).map(|()| p)));
        }
        let _ = self.shared.loop_thread.set(std::thread::current());
        let shared = Arc::clone(&self.shared);
        let events_tx = self.events.clone();
        let mut events = |e: LoopEvent| {
            let _ = events_tx.try_send(Event::Loop(e));
        };
        let t0 = monotonic_ns();
        let stamp0 = self.clock.now().to_nanos();
        let first = self.stamp(stamp0);
        self.core.hand_over(first, &shared.ring, &shared.outbox, monotonic_ns(), &mut events);
        self.publisher_thread.unpark();
        let mut next_report = t0 + REPORT_EVERY_NS;
        let mut k: i64 = 0;
        let answer_wait_ns = (self.period_ns as f64 * ANSWER_WAIT_FRACTION) as i64;
        loop {
            if self.steps.is_some_and(|n| self.core.stats.cycles >= n) || shared.stop.load(Ordering::Acquire) {
                break;
            }
            // The command answering the sample just published is applied from that sample's instant
            // on, as in an ideal sampled-data loop (and in feed_sim): wait for it a bounded part of the
            // period. Without the wait every command would act one period late, a delay the loop
            // was not designed for (+0.5 % peak tracking error on the paper's sine, test
            // a_command_one_period_late_costs_half_a_percent_of_tracking_error), and the run would
            // no longer be feed_sim's.
            wait_for_answer(&shared.slot, self.core.last_stamp_ns, t0 + k * self.period_ns + answer_wait_ns);

            if shared.has_pending.swap(false, Ordering::AcqRel) {
                let pending = shared.pending.lock().map(|mut p| p.take()).unwrap_or(None);
                if let Some(cfg) = pending {
                    let event = match self.core.reconfigure(&cfg) {
                        Ok(()) => Event::Reconfigured,
                        Err(e) => Event::ReconfigureFailed(e.to_string()),
                    };
                    let _ = self.events.try_send(event);
                }
            }

            self.core.step(shared.slot.read(), monotonic_ns(), &mut events);
            k += 1;
            let deadline = t0 + k * self.period_ns;
            let woke = sleep_until(deadline, self.spin_ns);
            let clock = &self.clock;
            let mut out = |core: &mut LoopCore, k: i64| {
                let stamp = if clock.use_sim_time() { clock.now().to_nanos() } else { stamp0 + k * core.period_ns };
                core.hand_over(stamp, &shared.ring, &shared.outbox, monotonic_ns(), &mut |e| {
                    let _ = events_tx.try_send(Event::Loop(e));
                });
            };
            k = self.core.after_wake(k, deadline, woke, self.steps, &mut out, &mut events);
            let stamp = self.stamp(stamp0 + k * self.period_ns);
            self.core.hand_over(stamp, &shared.ring, &shared.outbox, monotonic_ns(), &mut events);
            self.publisher_thread.unpark();

            if woke >= next_report {
                next_report += REPORT_EVERY_NS;
                let mut stats = self.core.stats;
                stats.jitter = self.core.jitter.summary();
                let _ = self.events.try_send(Event::Progress(stats));
            }
        }
        let mut stats = self.core.stats;
        stats.jitter = self.core.jitter.summary();
        (stats, self.core.take_timing())
    }
}

/// The publishing thread: takes the samples the loop handed over and publishes them on DDS (the
/// message allocation and the writer's locks live here, not on the deadline thread).
fn publish_samples(shared: Arc<Shared>, publisher: Publisher<JointState>, events: mpsc::Sender<Event>) {
    let mut failures = 0u64;
    loop {
        while let Some(s) = shared.outbox.pop() {
            if let Err(e) = publisher.publish(joint_state(s.stamp_ns, s.position_m)) {
                failures += 1;
                if failures.is_power_of_two() {
                    let _ = events.try_send(Event::PublishFailed { count: failures, reason: e.to_string() });
                }
            }
        }
        if shared.stop.load(Ordering::Acquire) {
            return;
        }
        // Woken by the loop after every hand-over; the timeout only bounds a lost wake-up.
        std::thread::park_timeout(std::time::Duration::from_millis(20));
    }
}

fn secs_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

/// Admits each command through the [`CommandAuthority`] and hands it to the loop; measures the
/// round trip.
async fn receive(
    command: feed_ros::Subscription<feed_msgs::msg::DriveCommand>,
    shared: Arc<Shared>,
    mut updates: watch::Receiver<ParamSet>,
    cfg: PlantConfig,
    log: Logger,
) {
    let mut authority = CommandAuthority::new(cfg.model.command_limit_v, takeover_ns(&cfg));
    let stream = command.async_stream();
    futures::pin_mut!(stream);
    loop {
        let msg = tokio::select! {
            m = stream.next() => match m { Some(m) => m, None => return },
            Ok(()) = updates.changed() => {
                if let Ok(cfg) = config_of(&updates.borrow_and_update()) {
                    authority.set_limits(cfg.model.command_limit_v, takeover_ns(&cfg));
                }
                continue;
            }
        };
        let received_ns = monotonic_ns();
        let verdict = match msg {
            Ok((cmd, info)) => {
                let stamp_ns = cmd.header.stamp.to_nanos();
                if let Some(Ok(mut answered)) = shared.answered.as_ref().map(Mutex::lock) {
                    answered.push(stamp_ns);
                }
                let sent_ns = shared.ring.published_at(stamp_ns);
                match authority.admit(info.publisher_gid(), stamp_ns, cmd.voltage, &cmd.planned_voltage, sent_ns, received_ns) {
                    Ok(admitted) => {
                        let planned_v = cmd.planned_voltage.first().copied().unwrap_or(f64::NAN);
                        shared.slot.write(stamp_ns, cmd.voltage, planned_v, received_ns);
                        if let Some(t) = shared.loop_thread.get() {
                            t.unpark();
                        }
                        shared.commands.fetch_add(1, Ordering::Relaxed);
                        if let (Some(sent_ns), Ok(mut h)) = (sent_ns, shared.latency.lock()) {
                            h.record(received_ns - sent_ns);
                        }
                        if admitted == Admitted::NewCommander && shared.commands.load(Ordering::Relaxed) > 1 {
                            log.warn(&format!("a new publisher took over {} (the previous one was silent)", COMMAND.name));
                        }
                        Ok(())
                    }
                    Err(r) => Err((r.to_string(), r)),
                }
            }
            Err(e) => {
                let n = authority.refuse_undecodable();
                log_refusal(&log, n, &format!("cannot decode: {e}"));
                Ok(())
            }
        };
        if let Err((what, refusal)) = verdict {
            if let Refusal::OtherPublisher { first_time: true } = refusal {
                warn_second_publisher(&log);
            }
            log_refusal(&log, authority.refusals().total(), &what);
        }
        if let Ok(mut r) = shared.refusals.lock() {
            *r = authority.refusals();
        }
    }
}

fn run_stats(rate_hz: f64, loop_stats: &LoopStats, shared: &Shared, wall_s: f64) -> RunStats {
    let refusals = shared.refusals.lock().map(|r| *r).unwrap_or_default();
    RunStats {
        mode: "realtime",
        rate_hz,
        cycles: loop_stats.cycles,
        missed_cycles: loop_stats.missed,
        skipped_cycles: loop_stats.skipped,
        planned_cycles: loop_stats.planned,
        stalls: loop_stats.stalls,
        dropped_samples: loop_stats.dropped_samples,
        jitter_s: loop_stats.jitter,
        latency_s: shared.latency.lock().ok().and_then(|h| h.summary()),
        steps_per_s: if wall_s > 0.0 { loop_stats.cycles as f64 / wall_s } else { 0.0 },
        commands_received: shared.commands.load(Ordering::Relaxed),
        command_timeouts: loop_stats.timeouts,
        refused_commands: refusals.total(),
        refusals,
        resends: 0,
        plant_time_s: loop_stats.plant_time_s,
        wall_time_s: wall_s,
    }
}

/// Runs until `duration_s` of plant time has passed or `stop` turns true.
pub async fn run(
    shell: &NodeShell,
    endpoints: Endpoints,
    plant: Plant,
    settings: &Settings,
    mut stop: watch::Receiver<bool>,
) -> Result<RunStats, String> {
    let log = shell.logger();
    let rate_hz = plant.config().rate_hz;
    let period_ns = super::period_ns(rate_hz);
    let shared = Arc::new(Shared {
        stop: AtomicBool::new(false),
        slot: CommandSlot::new(),
        ring: SampleRing::new(),
        outbox: Outbox::new(),
        pending: Mutex::new(None),
        has_pending: AtomicBool::new(false),
        commands: AtomicU64::new(0),
        refusals: Mutex::new(Refusals::default()),
        latency: Mutex::new(Histogram::new()),
        loop_thread: std::sync::OnceLock::new(),
        answered: (!settings.delay_trace_file.is_empty()).then(|| Mutex::new(Vec::new())),
    });
    let receiver = tokio::spawn(receive(endpoints.command, Arc::clone(&shared), shell.param_updates(), plant.config().clone(), log.clone()));
    let (events_tx, mut events) = mpsc::channel::<Event>(64);
    let (done_tx, mut done) = oneshot::channel();
    let timeout_s = plant.config().command_timeout_s;
    let publisher = {
        let (shared, events) = (Arc::clone(&shared), events_tx.clone());
        let joint_states = endpoints.joint_states;
        std::thread::Builder::new()
            .name("feed_plant_pub".into())
            .spawn(move || publish_samples(shared, joint_states, events))
            .map_err(|e| format!("cannot start the publishing thread: {e}"))?
    };
    let mut core = LoopCore::new(plant, period_ns, monotonic_ns());
    if !settings.delay_trace_file.is_empty() {
        // The run's periods, or ten minutes of them for a run until stopped.
        let periods = settings.steps(period_ns).unwrap_or((600.0 * rate_hz) as u64);
        core.record_timing(usize::try_from(periods).unwrap_or(usize::MAX).min(100_000_000));
    }
    let lp = LoopThread {
        core,
        publisher_thread: publisher.thread().clone(),
        clock: shell.clock(),
        shared: Arc::clone(&shared),
        events: events_tx,
        period_ns,
        spin_ns: secs_to_ns(settings.spin_s),
        steps: settings.steps(period_ns),
        // One above the node's other threads (thread_priority), so none of them, nor the
        // controller's at the same priority, can hold the CPU when a deadline comes.
        loop_priority: (settings.thread_priority > 0).then(|| (settings.thread_priority + 1).min(99) as i32),
    };
    let thread = std::thread::Builder::new()
        .name("feed_plant_loop".into())
        .spawn(move || {
            let _ = done_tx.send(lp.run());
        })
        .map_err(|e| format!("cannot start the loop thread: {e}"))?;
    log.info(&format!(
        "realtime: stepping at {rate_hz} Hz on {} -> {}; 0 V until the first command, command timeout {timeout_s} s{}",
        shell.resolve(COMMAND.name).unwrap_or_default(),
        shell.resolve(JOINT_STATES.name).unwrap_or_default(),
        match settings.steps(period_ns) {
            Some(n) => format!("; stopping after {n} steps ({} s)", settings.duration_s),
            None => String::new(),
        }
    ));
    let started = std::time::Instant::now();
    let mut updates = shell.param_updates();
    let mut stopping = false;
    let (loop_stats, mut trace) = loop {
        tokio::select! {
            r = &mut done => match r {
                Ok(out) => break out,
                Err(_) => return Err("the loop thread ended without a result (panicked?)".into()),
            },
            Some(ev) = events.recv() => match ev {
                // After a stop (a controller that left, as it does at shutdown) the silence is
                // expected: said, not warned.
                Event::Loop(LoopEvent::TimedOut { silent_s, after_stop: true }) => log.info(&format!(
                    "no command on {} for {silent_s:.3} s after the commander's stop (0 V, 0 V planned): applying 0 V",
                    COMMAND.name)),
                Event::Loop(LoopEvent::TimedOut { silent_s, after_stop: false }) => log.warn(&format!(
                    "no command on {} for {silent_s:.3} s (> command_timeout_s = {} s): applying 0 V",
                    COMMAND.name, shell.params().f64("command_timeout_s"))),
                Event::Loop(LoopEvent::Resumed { silent_s }) => log.info(&format!("commands on {} resumed after {silent_s:.3} s", COMMAND.name)),
                Event::Loop(LoopEvent::Stalled { late_s, caught_up, skipped, count }) if count.is_power_of_two() => log.warn(&format!(
                    "the plant loop woke {late_s:.3} s late: caught up {caught_up} periods{} (stall {count}; the 1st, 2nd, 4th, ... are logged)",
                    if skipped > 0 {
                        format!(", skipped {skipped} (more than {CATCH_UP_MAX_PERIODS}: the simulated axis paused for {:.3} s)", skipped as f64 * period_ns as f64 * 1e-9)
                    } else {
                        String::new()
                    })),
                Event::Loop(LoopEvent::Stalled { .. }) => {}
                Event::Loop(LoopEvent::HandOverDropped { count }) => log.warn(&format!(
                    "the publishing thread fell behind: {count} samples of {} not published", JOINT_STATES.name)),
                Event::Reconfigured => log.debug("new parameters applied to the plant"),
                Event::ReconfigureFailed(e) => log.error(&format!("plant reconfiguration failed, plant unchanged: {e}")),
                Event::PublishFailed { count, reason } => log.warn(&format!("cannot publish joint_states ({count} failures): {reason}")),
                Event::LoopPriority(Ok(p)) => log.info(&format!("realtime: loop thread under SCHED_FIFO {p}")),
                Event::LoopPriority(Err(e)) => log.warn(&format!("realtime: loop thread priority refused ({e}): it runs as the rest of the node")),
                Event::Progress(s) => log.info(&run_stats(rate_hz, &s, &shared, started.elapsed().as_secs_f64()).log_line()),
            },
            Ok(()) = updates.changed(), if !stopping => {
                let p = updates.borrow_and_update().clone();
                match config_of(&p) {
                    Ok(cfg) => {
                        if let Ok(mut slot) = shared.pending.lock() {
                            *slot = Some(cfg);
                            shared.has_pending.store(true, Ordering::Release);
                        }
                    }
                    Err(e) => log.error(&format!("accepted parameters do not build a plant (ignored): {e}")),
                }
            },
            Ok(()) = stop.changed(), if !stopping => {
                if *stop.borrow() {
                    stopping = true;
                    shared.stop.store(true, Ordering::Release);
                }
            },
        }
    };
    let wall_s = started.elapsed().as_secs_f64();
    let _ = thread.join();
    // The loop has stopped (shared.stop is set or its steps are done): the publisher drains and ends.
    shared.stop.store(true, Ordering::Release);
    publisher.thread().unpark();
    let _ = publisher.join();
    receiver.abort();
    if !settings.delay_trace_file.is_empty() {
        if let Some(Ok(answered)) = shared.answered.as_ref().map(Mutex::lock) {
            trace.mark_unanswered(&answered);
        }
        let written = serde_json::to_string(&trace).map_err(|e| e.to_string()).and_then(|json| {
            std::fs::write(&settings.delay_trace_file, json + "\n").map_err(|e| e.to_string())
        });
        match written {
            Ok(()) => log.info(&format!("{} periods' command timing written to '{}'", trace.periods.len(), settings.delay_trace_file)),
            Err(e) => log.error(&format!("cannot write delay_trace_file '{}': {e}", settings.delay_trace_file)),
        }
    }
    Ok(run_stats(rate_hz, &loop_stats, &shared, wall_s))
}
