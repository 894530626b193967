//! mode=realtime: the plant steps on its own monotonic clock at rate_hz.
//!
//! A dedicated thread sleeps to absolute CLOCK_MONOTONIC deadlines (`t0 + k·period`, so errors do
//! not accumulate), optionally spinning the last `spin_s`. Each period it takes the latest command
//! from the [`CommandSlot`] — waiting up to 0.9 of a period for the answer to the sample it just
//! published, so a command acts from its sample's instant as in feed_sim — (0 V once none came
//! for `command_timeout_s`), steps the plant and
//! publishes the measurement stamped with its sampling instant: the node clock at the start plus
//! k periods (with use_sim_time, the /clock time). A late wake-up therefore shows as latency, not
//! as an irregular period the controller would have to absorb. When the thread wakes more than a
//! period late it steps the plant through the periods it missed under the held command (the
//! physics keeps real time) and still publishes each of those samples, stamped at its own instant:
//! a controller's observer fed only the newest one would see the position jump by several periods
//! and answer with a saturated command (seen: ±10 V spikes), whereas with every sample it stays
//! consistent and only the commands it computed for the missed periods were not applied. The subscription task validates
//! commands, writes the slot and measures the round trip against the [`SampleRing`]. Nothing the
//! thread does waits on the tokio side: logging goes through a bounded channel it never blocks on.

use super::slot::{CommandSlot, SampleRing};
use super::stats::{Histogram, RunStats, Summary};
use super::{check_command, config_of, joint_state, log_refusal, Endpoints, Settings, COMMAND_TOPIC};
use crate::{Plant, PlantConfig, ANSWER_WAIT_FRACTION};
use feed_msgs::sensor_msgs::JointState;
use feed_ros::scheduling::{self, monotonic_ns, sleep_until};
use feed_ros::{Logger, NodeClock, NodeShell, Publisher};
use futures::StreamExt;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::{mpsc, oneshot, watch};

/// How often the loop reports its stats while running.
const REPORT_EVERY_NS: i64 = 5_000_000_000;

/// State shared by the loop thread and the tokio tasks.
struct Shared {
    stop: AtomicBool,
    slot: CommandSlot,
    ring: SampleRing,
    pending: Mutex<Option<PlantConfig>>,
    has_pending: AtomicBool,
    commands: AtomicU64,
    refused: AtomicU64,
    latency: Mutex<Histogram>,
    /// The loop thread, woken when a command arrives (it parks while it waits for one).
    loop_thread: std::sync::OnceLock<std::thread::Thread>,
}

/// What the loop thread reports to the tokio side.
#[derive(Debug)]
enum Event {
    TimedOut { silent_s: f64 },
    Resumed { silent_s: f64 },
    Reconfigured,
    ReconfigureFailed(String),
    PublishFailed { count: u64, reason: String },
    Progress(LoopStats),
    /// The loop thread's own priority: Ok(priority) or the reason it was refused.
    LoopPriority(Result<i32, String>),
}

/// The loop's own counters.
#[derive(Clone, Copy, Debug, Default)]
struct LoopStats {
    cycles: u64,
    missed: u64,
    timeouts: u64,
    jitter: Option<Summary>,
    plant_time_s: f64,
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

struct LoopThread {
    plant: Plant,
    publisher: Publisher<JointState>,
    clock: NodeClock,
    shared: Arc<Shared>,
    events: mpsc::Sender<Event>,
    period_ns: i64,
    spin_ns: i64,
    steps: Option<u64>,
    /// SCHED_FIFO priority of the loop thread (None: as the rest of the node).
    loop_priority: Option<i32>,
}

impl LoopThread {
    fn publish(&self, stamp_ns: i64, y: f64, publish_failures: &mut u64) -> i64 {
        let stamp_ns = if self.clock.use_sim_time() { self.clock.now().to_nanos() } else { stamp_ns };
        let msg = joint_state(stamp_ns, y);
        // Record first: a fast answer may arrive before publish returns.
        self.shared.ring.push(stamp_ns, monotonic_ns());
        if let Err(e) = self.publisher.publish(msg) {
            *publish_failures += 1;
            if publish_failures.is_power_of_two() {
                let _ = self.events.try_send(Event::PublishFailed { count: *publish_failures, reason: e.to_string() });
            }
        }
        stamp_ns
    }

    fn run(mut self) -> (LoopStats, Histogram) {
        // Linux lets a sleeping thread wake up to 50 µs late by default (timer slack), half the
        // jitter budget of a 1 kHz loop: ask for the tightest wake-ups for this thread.
        // SAFETY: PR_SET_TIMERSLACK takes one integer argument and affects only the calling thread.
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
        if let Some(p) = self.loop_priority {
            let _ = self.events.try_send(Event::LoopPriority(scheduling::set_current_thread_fifo(p).map(|()| p)));
        }
        let _ = self.shared.loop_thread.set(std::thread::current());
        let mut jitter = Histogram::new();
        let mut stats = LoopStats::default();
        let mut publish_failures = 0u64;
        let mut timeout_ns = secs_to_ns(self.plant.config().command_timeout_s);
        let t0 = monotonic_ns();
        let stamp0 = self.clock.now().to_nanos();
        let mut last_stamp = self.publish(stamp0, self.plant.measured_position_m(), &mut publish_failures);
        let mut last_seq = 0u64;
        let mut last_command_ns = t0;
        let mut flowing = false; // commands arrive and have not timed out
        let mut timed_out = false;
        let mut next_report = t0 + REPORT_EVERY_NS;
        let mut k: i64 = 0;
        let answer_wait_ns = (self.period_ns as f64 * ANSWER_WAIT_FRACTION) as i64;
        loop {
            if self.steps.is_some_and(|n| stats.cycles >= n) || self.shared.stop.load(Ordering::Acquire) {
                break;
            }
            // The command answering the sample just published is applied from that sample's instant
            // on, as in an ideal sampled-data loop (and in feed_sim): wait for it a bounded part of the
            // period. Without the wait every command would act one period late, a delay the loop
            // was not designed for (≈ +20 % tracking error on the paper's sine).
            wait_for_answer(&self.shared.slot, last_stamp, t0 + k * self.period_ns + answer_wait_ns);

            if self.shared.has_pending.swap(false, Ordering::AcqRel) {
                let pending = self.shared.pending.lock().map(|mut p| p.take()).unwrap_or(None);
                if let Some(cfg) = pending {
                    let event = match self.plant.reconfigure(&cfg) {
                        Ok(()) => {
                            timeout_ns = secs_to_ns(cfg.command_timeout_s);
                            Event::Reconfigured
                        }
                        Err(e) => Event::ReconfigureFailed(e.to_string()),
                    };
                    let _ = self.events.try_send(event);
                }
            }

            let command = self.shared.slot.read();
            if let Some(c) = command {
                if c.seq != last_seq {
                    last_seq = c.seq;
                    if timed_out {
                        timed_out = false;
                        let silent_s = (c.received_ns - last_command_ns) as f64 * 1e-9;
                        let _ = self.events.try_send(Event::Resumed { silent_s });
                    }
                    last_command_ns = c.received_ns;
                    flowing = true;
                }
                // Not answered in time: the previous command holds for this period.
                if flowing && c.stamp_ns != last_stamp {
                    stats.missed += 1;
                }
            }
            let silent_ns = monotonic_ns() - last_command_ns;
            // Armed by the first command: before it the plant holds 0 V anyway.
            if timeout_ns > 0 && last_seq > 0 && silent_ns > timeout_ns && !timed_out {
                timed_out = true;
                flowing = false;
                stats.timeouts += 1;
                let _ = self.events.try_send(Event::TimedOut { silent_s: silent_ns as f64 * 1e-9 });
            }
            let u = match command {
                Some(c) if !timed_out => c.voltage_v,
                _ => 0.0,
            };
            let mut state = self.plant.step(u);
            stats.cycles += 1;

            k += 1;
            let deadline = t0 + k * self.period_ns;
            let woke = sleep_until(deadline, self.spin_ns);
            jitter.record(woke - deadline);
            // Woke more than a period late: catch the physics up under the held command, publishing
            // every sample on the way (see the module doc).
            let behind = (woke - deadline) / self.period_ns;
            for _ in 0..behind {
                if self.steps.is_some_and(|n| stats.cycles >= n) {
                    break;
                }
                self.publish(stamp0 + k * self.period_ns, self.plant.measured_position_m(), &mut publish_failures);
                state = self.plant.step(u);
                stats.cycles += 1;
                stats.missed += 1;
                k += 1;
            }
            stats.plant_time_s = state.time_s;
            last_stamp = self.publish(stamp0 + k * self.period_ns, self.plant.measured_position_m(), &mut publish_failures);

            if woke >= next_report {
                next_report += REPORT_EVERY_NS;
                stats.jitter = jitter.summary();
                let _ = self.events.try_send(Event::Progress(stats));
            }
        }
        stats.jitter = jitter.summary();
        (stats, jitter)
    }
}

fn secs_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

/// Validates each command and hands it to the loop; measures the round trip.
async fn receive(endpoints_command: feed_ros::Subscription<feed_msgs::msg::DriveCommand>, shared: Arc<Shared>, log: Logger) {
    let stream = endpoints_command.async_stream();
    futures::pin_mut!(stream);
    while let Some(msg) = stream.next().await {
        let received_ns = monotonic_ns();
        match msg {
            Ok((cmd, _)) => match check_command(&cmd) {
                Ok((stamp_ns, voltage_v)) => {
                    shared.slot.write(stamp_ns, voltage_v, received_ns);
                    if let Some(t) = shared.loop_thread.get() {
                        t.unpark();
                    }
                    shared.commands.fetch_add(1, Ordering::Relaxed);
                    if let Some(sent_ns) = shared.ring.published_at(stamp_ns) {
                        if let Ok(mut h) = shared.latency.lock() {
                            h.record(received_ns - sent_ns);
                        }
                    }
                }
                Err(e) => {
                    let n = shared.refused.fetch_add(1, Ordering::Relaxed) + 1;
                    log_refusal(&log, n, &e.to_string());
                }
            },
            Err(e) => {
                let n = shared.refused.fetch_add(1, Ordering::Relaxed) + 1;
                log_refusal(&log, n, &format!("cannot decode: {e}"));
            }
        }
    }
}

fn run_stats(rate_hz: f64, loop_stats: &LoopStats, shared: &Shared, wall_s: f64) -> RunStats {
    RunStats {
        mode: "realtime",
        rate_hz,
        cycles: loop_stats.cycles,
        missed_cycles: loop_stats.missed,
        jitter_s: loop_stats.jitter,
        latency_s: shared.latency.lock().ok().and_then(|h| h.summary()),
        steps_per_s: if wall_s > 0.0 { loop_stats.cycles as f64 / wall_s } else { 0.0 },
        commands_received: shared.commands.load(Ordering::Relaxed),
        command_timeouts: loop_stats.timeouts,
        refused_commands: shared.refused.load(Ordering::Relaxed),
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
        pending: Mutex::new(None),
        has_pending: AtomicBool::new(false),
        commands: AtomicU64::new(0),
        refused: AtomicU64::new(0),
        latency: Mutex::new(Histogram::new()),
        loop_thread: std::sync::OnceLock::new(),
    });
    let receiver = tokio::spawn(receive(endpoints.command, Arc::clone(&shared), log.clone()));
    let (events_tx, mut events) = mpsc::channel::<Event>(64);
    let (done_tx, mut done) = oneshot::channel();
    let timeout_s = plant.config().command_timeout_s;
    let lp = LoopThread {
        plant,
        publisher: endpoints.joint_states,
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
        shell.resolve(COMMAND_TOPIC).unwrap_or_default(),
        shell.resolve(super::JOINT_STATES_TOPIC).unwrap_or_default(),
        match settings.steps(period_ns) {
            Some(n) => format!("; stopping after {n} steps ({} s)", settings.duration_s),
            None => String::new(),
        }
    ));
    let started = std::time::Instant::now();
    let mut updates = shell.param_updates();
    let mut stopping = false;
    let (loop_stats, _jitter) = loop {
        tokio::select! {
            r = &mut done => match r {
                Ok(out) => break out,
                Err(_) => return Err("the loop thread ended without a result (panicked?)".into()),
            },
            Some(ev) = events.recv() => match ev {
                Event::TimedOut { silent_s } => log.warn(&format!(
                    "no command on {COMMAND_TOPIC} for {silent_s:.3} s (> command_timeout_s = {} s): applying 0 V",
                    shell.params().f64("command_timeout_s"))),
                Event::Resumed { silent_s } => log.info(&format!("commands on {COMMAND_TOPIC} resumed after {silent_s:.3} s")),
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
    receiver.abort();
    Ok(run_stats(rate_hz, &loop_stats, &shared, wall_s))
}
