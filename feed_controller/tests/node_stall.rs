//! Stalls (issue 13): the controller process stopped by SIGSTOP for 0.2, 0.75, 2 and 5 s while a
//! real-time plant (the test, stepping the paper's plant at 1 kHz on the wall clock with the
//! latest command, 0 V once none came for the drive watchdog's 0.1 s) keeps publishing; and the
//! plant pausing as long. After each, the loop must come back: commands answer samples again, no
//! burst of saturated cycles, tracking error back to what it was before.
//!
//! Real time on a shared machine: the assertions are loose (see the margins below), and where
//! this process may (root, as in CI) the loop runs as the real one does: the controller and this
//! process under SCHED_FIFO 50, the plant's thread one above (a descheduled test plant put 17 mm
//! into a 0.5 s window that no stall had touched).

mod node_support;

use feed_msgs::builtin_interfaces::Time;
use std::time::{Duration, Instant};

use node_support::*;

/// The drive's watchdog: 0 V when no command came for this long.
const WATCHDOG: Duration = Duration::from_millis(100);
const PERIOD: Duration = Duration::from_millis(1);

/// What one stretch of real-time running saw.
#[derive(Default)]
struct Stretch {
    cycles: u64,
    /// Cycles whose latest command answered a sample of the last 20 ms.
    answered: u64,
    saturated: u64,
    /// Of those, in the first 200 cycles: where a stall's own burst comes (the catch-up at full
    /// voltage that the restart from the measurement replaced came at once).
    saturated_at_first: u64,
    /// Peak |tracking error| the controller reported (its reference, its measurement).
    peak_error_m: f64,
    /// |tracking error| of every state, for its median.
    errors_m: Vec<f64>,
    states: u64,
    /// Commands answering a sample published while the controller was stopped and older than
    /// the measurement timeout (with a margin for the round trip) when they came: computed on
    /// an axis long gone.
    stale_answers: u64,
}

/// The controller's `measurement_timeout_s` plus a round trip's margin.
const STALE: Duration = Duration::from_millis(150);

/// The figures, not every error (a failure's message stays readable).
impl std::fmt::Debug for Stretch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} cycles, {} answered, {} saturated ({} in the first 200), peak error {:.3} mm, median {:.3} mm, {} states, {} stale answers",
            self.cycles,
            self.answered,
            self.saturated,
            self.saturated_at_first,
            self.peak_error_m * 1e3,
            self.median_error_m() * 1e3,
            self.states,
            self.stale_answers
        )
    }
}

impl Stretch {
    fn median_error_m(&self) -> f64 {
        let mut e = self.errors_m.clone();
        e.sort_by(f64::total_cmp);
        e.get(e.len() / 2).copied().unwrap_or(f64::NAN)
    }
}

/// The test's real-time plant: the paper's linear plant stepped on the wall clock.
struct RealtimePlant {
    plant: feed_plant_sim::Plant,
    start: Instant,
    k: u64,
    command_v: f64,
    command_at: Instant,
    command_stamp_ns: i64,
    /// Stamp of the first sample published after the controller was last stopped.
    stopped_at_ns: i64,
    /// Added to every stamp from now on: a measurement source whose clock stepped.
    stamp_offset_ns: i64,
}

impl RealtimePlant {
    fn new() -> RealtimePlant {
        let now = Instant::now();
        RealtimePlant {
            plant: paper_plant(),
            start: now,
            k: 0,
            command_v: 0.0,
            command_at: now,
            command_stamp_ns: -1,
            stopped_at_ns: i64::MAX,
            stamp_offset_ns: 0,
        }
    }

    /// The source's clock steps by `step_ns` (negative: back): stamps from now on carry it; the
    /// drive maps answers back to its own periods (it knows what it published).
    fn step_clock(&mut self, step_ns: i64) {
        self.stamp_offset_ns += step_ns;
    }

    /// Runs for `d` of wall time; `publish` false plays a plant that is stopped itself (its
    /// clock still runs, so the stamps jump when it resumes). A thread of its own, sleeping to
    /// each period's deadline (tokio's timer has 1 ms granularity).
    fn run(&mut self, peer: &Peer, d: Duration, publish: bool) -> Stretch {
        tokio::task::block_in_place(|| self.run_blocking(peer, d, publish))
    }

    fn run_blocking(&mut self, peer: &Peer, d: Duration, publish: bool) -> Stretch {
        // Refused without CAP_SYS_NICE: then on the default policy, said once by `start`.
        let _ = feed_ros::scheduling::set_current_thread_fifo(FIFO_PRIORITY + 1);
        let end = Instant::now() + d;
        let mut s = Stretch::default();
        let period_ns = PERIOD.as_nanos() as i64;
        while Instant::now() < end {
            // Commands that came in: the newest one applies (it answers the newest sample).
            while let Ok(Some((c, _))) = peer.command.take() {
                let ns = c.header.stamp.to_nanos() - self.stamp_offset_ns;
                if ns > self.k as i64 * PERIOD.as_nanos() as i64 {
                    // Stamped with the controller's clock, answering no sample (its 0 V of a
                    // measurement timeout): applied, but it orders nothing.
                    self.command_v = c.voltage;
                    self.command_at = Instant::now();
                } else if ns >= self.command_stamp_ns {
                    let age_ns = self.k as i64 * PERIOD.as_nanos() as i64 - ns;
                    if ns >= self.stopped_at_ns && age_ns > STALE.as_nanos() as i64 {
                        s.stale_answers += 1;
                    }
                    // As feed_plant_sim's authority: an answer to a sample older than the
                    // watchdog is refused (the one in flight when the controller was stopped).
                    if age_ns > WATCHDOG.as_nanos() as i64 {
                        continue;
                    }
                    self.command_stamp_ns = ns;
                    self.command_v = c.voltage;
                    self.command_at = Instant::now();
                }
            }
            while let Ok(Some((st, _))) = peer.state.take() {
                s.states += 1;
                s.peak_error_m = s.peak_error_m.max(st.tracking_error.abs());
                s.errors_m.push(st.tracking_error.abs());
            }
            let due = (self.start.elapsed().as_nanos() / PERIOD.as_nanos()) as u64;
            while self.k < due {
                let u = if self.command_at.elapsed() > WATCHDOG { 0.0 } else { self.command_v };
                self.plant.step(u);
                self.k += 1;
                s.cycles += 1;
                if publish {
                    let fresh = self.k as i64 * period_ns - self.command_stamp_ns < 20_000_000;
                    s.answered += u64::from(fresh && self.command_at.elapsed() <= WATCHDOG);
                    s.saturated += u64::from(u.abs() >= 9.999);
                    s.saturated_at_first += u64::from(u.abs() >= 9.999 && s.cycles <= 200);
                    let stamp = Time::from_nanos(stamp(self.k, period_ns).to_nanos() + self.stamp_offset_ns);
                    peer.publish_sample(stamp, self.plant.measured_position_m());
                }
            }
            let next = self.start + PERIOD * (self.k as u32 + 1);
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
        s
    }
}

/// SCHED_FIFO priority of the controller and this process (the plant's thread: one above).
const FIFO_PRIORITY: i32 = 50;

/// Starts the controller on the paper sine with the peer as its real-time plant and runs 2 s.
async fn start(domain: u16) -> (ControllerProcess, Peer, RealtimePlant, Stretch) {
    let priority = format!("thread_priority:={FIFO_PRIORITY}");
    let mut args = PAPER_SINE_ARGS.to_vec();
    args.extend(["-p", &priority]);
    let controller = ControllerProcess::start(domain, &args);
    let peer = Peer::new(domain);
    match feed_ros::scheduling::apply(None, Some(FIFO_PRIORITY)) {
        Ok(a) if a.priority_refused.is_none() => {}
        Ok(a) => eprintln!("SCHED_FIFO refused ({}): running on the default policy", a.priority_refused.unwrap_or_default()),
        Err(e) => eprintln!("scheduling: {e}"),
    }
    peer.wait_for_controller().await;
    let mut plant = RealtimePlant::new();
    let before = plant.run(&peer, Duration::from_secs(2), true);
    (controller, peer, plant, before)
}

/// The checks after one stall: the loop answers again, no saturation burst, error back to normal.
fn assert_recovered(what: &str, before: &Stretch, after: &Stretch, settled: &Stretch, log: &str) {
    eprintln!("{what}: before {before:?}\n  after {after:?}\n  settled {settled:?}");
    assert!(before.answered as f64 > 0.5 * before.cycles as f64, "{what}: the loop did not run before the stall: {before:?}\n{log}");
    assert!(
        settled.answered as f64 > 0.5 * settled.cycles as f64,
        "{what}: the loop did not come back: {} of {} cycles answered\n{log}",
        settled.answered,
        settled.cycles
    );
    // Before the restart from the measurement, a catch-up at full voltage after 0.75 s of a
    // 2 Hz sine was ~40 saturated cycles, at once; a ramp within the motion limits saturates
    // none. Judged over the first 200 ms after the stall, where that burst came (ten allowed
    // for a descheduled moment): later in the stretch, on this 2-core machine, DDS now and then
    // delivers the commands in bunches several ms apart and the paper's loop, which tolerates
    // no such delay, rings for a while; the 2 s before the stall see that too.
    assert!(
        after.saturated_at_first <= 10 + before.saturated,
        "{what}: {} saturated cycles in the first 200 ms after the stall ({} in the 2 s before it)\n{log}",
        after.saturated_at_first,
        before.saturated
    );
    // After this process was stopped, the samples of the stop come out of its socket seconds
    // old: answering them drove the present axis on the past (a 5 s stop: 32 saturated cycles).
    assert_eq!(after.stale_answers, 0, "{what}: commands answered samples older than {STALE:?}\n{log}");
    // The median |r − y| once settled against the one before: a lost loop costs tens of mm
    // (the sine runs on, the axis does not), a descheduled moment or a ring of the kind above
    // moves the peak but not the median.
    let (m_settled, m_before) = (settled.median_error_m(), before.median_error_m());
    assert!(
        m_settled < 2.0 * m_before.max(0.002),
        "{what}: median tracking error {m_settled} m once settled, {m_before} m before (peaks {} and {} m)",
        settled.peak_error_m,
        before.peak_error_m
    );
}

/// The two tests one after the other: each is a real-time loop of its own on a 2-core machine.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_loop_comes_back_after_the_controller_is_stopped() {
    const DOMAIN: u16 = 86;
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (controller, peer, mut plant, before) = start(DOMAIN).await;
    for stall in [0.2, 0.75, 2.0, 5.0] {
        plant.stopped_at_ns = (plant.k as i64 + 1) * PERIOD.as_nanos() as i64;
        controller.signal(libc::SIGSTOP);
        plant.run(&peer, Duration::from_secs_f64(stall), true);
        controller.signal(libc::SIGCONT);
        let after = plant.run(&peer, Duration::from_millis(1000), true);
        let settled = plant.run(&peer, Duration::from_millis(500), true);
        assert_recovered(&format!("controller stopped {stall} s"), &before, &after, &settled, &controller.log_text());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_loop_comes_back_after_the_plant_pauses() {
    const DOMAIN: u16 = 87;
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (controller, peer, mut plant, before) = start(DOMAIN).await;
    for stall in [0.2, 0.75, 2.0, 5.0] {
        plant.run(&peer, Duration::from_secs_f64(stall), false);
        let after = plant.run(&peer, Duration::from_millis(1000), true);
        let settled = plant.run(&peer, Duration::from_millis(500), true);
        assert_recovered(&format!("plant paused {stall} s"), &before, &after, &settled, &controller.log_text());
    }
}

/// A source whose clock steps back 0.2 s while it runs on in real time (issue 13: a backward
/// step must not latch the controller). Its samples are refused until `plausibility.resync_samples`
/// of them agree, then followed on the new clock. Each of them also arrives 0.2 s "late" against the
/// usual latency, and the controller's wait for the rest of a backlog must not take it for one:
/// samples that come at the source's own pace are as fresh as that source gets.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_loop_follows_a_source_clock_that_steps_back() {
    const DOMAIN: u16 = 89;
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (controller, peer, mut plant, before) = start(DOMAIN).await;
    plant.step_clock(-200_000_000);
    let after = plant.run(&peer, Duration::from_millis(1000), true);
    let settled = plant.run(&peer, Duration::from_millis(500), true);
    let log = controller.log_text();
    assert_recovered("source clock stepped back 0.2 s", &before, &after, &settled, &log);
    // Ten refused samples, then every one answered: the resync takes tens of ms, not the
    // measurement timeout's 0.1 s once per refused sample.
    assert!(after.answered + 100 >= after.cycles, "only {} of {} cycles answered after the step\n{log}", after.answered, after.cycles);
    assert!(log.contains("resynchronised on 10 consistent samples"), "{log}");
}

