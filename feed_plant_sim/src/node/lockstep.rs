//! mode=lockstep: simulated time from 0, one plant step per answered sample.
//!
//! Sample k is stamped t_k = k·period_ns (integer ns). The node waits for the DriveCommand whose
//! `header.stamp` equals t_k (others are ignored), applies it, steps one period, publishes /clock
//! t_{k+1}, then sample k+1: per step `y = plant.measured_position_m(); u = controller(y at t_k);
//! plant.step(u)`, the order `feed_sim::ClosedLoop::step` takes, so both runs are bit-identical.
//! When the answer has not come within `lockstep_resend_s`, /clock t_k and the same sample are
//! published again.

use super::stats::{Histogram, RunStats};
use super::authority::{CommandAuthority, Refusal};
use super::{config_of, joint_state, log_refusal, warn_second_publisher, Endpoints, Settings};
use feed_msgs::topics::{COMMAND, JOINT_STATES};
use crate::Plant;
use feed_ros::{Clock, Logger, NodeShell, Time};
use futures::StreamExt;
use std::time::{Duration, Instant};
use tokio::sync::watch;

/// How often the node says what it is waiting for before the first sample.
const WAIT_LOG_EVERY: Duration = Duration::from_secs(2);
/// Re-sends of the final sample before the node stops without its answer.
const FINAL_RESENDS: u32 = 3;

enum Waited {
    Ready,
    Stopped,
}

/// Polls until joint_states has a matched subscriber and feed/command a matched publisher.
async fn wait_for_peers(shell: &NodeShell, ep: &Endpoints, stop: &mut watch::Receiver<bool>, log: &Logger) -> Waited {
    let node = shell.node();
    let started = Instant::now();
    let mut next_log = started;
    loop {
        let subs = ep.joint_states.get_subscription_count(node);
        let pubs = ep.command.get_publisher_count(node);
        if subs > 0 && pubs > 0 {
            log.info(&format!(
                "lockstep: {subs} subscriber(s) on {}, {pubs} publisher(s) on {} after {:.2} s: starting",
                JOINT_STATES.name,
                COMMAND.name,
                started.elapsed().as_secs_f64()
            ));
            return Waited::Ready;
        }
        if Instant::now() >= next_log {
            next_log += WAIT_LOG_EVERY;
            log.info(&format!(
                "lockstep: waiting for a subscriber on {} ({subs}) and a publisher on {} ({pubs})",
                shell.resolve(JOINT_STATES.name).unwrap_or_default(),
                shell.resolve(COMMAND.name).unwrap_or_default()
            ));
        }
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_millis(10)) => {}
            Ok(()) = stop.changed() => if *stop.borrow() { return Waited::Stopped },
        }
    }
}

/// Runs until `duration_s` of simulated time has passed or `stop` turns true.
pub async fn run(
    shell: &mut NodeShell,
    ep: Endpoints,
    mut plant: Plant,
    settings: &Settings,
    mut stop: watch::Receiver<bool>,
) -> Result<RunStats, String> {
    let log = shell.logger();
    let clock_pub = shell.clock_publisher().map_err(|e| e.to_string())?;
    let rate_hz = plant.config().rate_hz;
    let period_ns = super::period_ns(rate_hz);
    let steps = settings.steps(period_ns);
    let mut resend = Duration::from_secs_f64(settings.lockstep_resend_s);
    // Simulated time has no silence to time a commander out by: the first publisher keeps the axis
    // for the run (a takeover after a minute of wall-clock silence).
    let mut authority = CommandAuthority::new(plant.config().model.command_limit_v, 60_000_000_000);
    let mut updates = shell.param_updates();
    let mut latency = Histogram::new();
    let mut stats = RunStats {
        mode: "lockstep",
        rate_hz,
        cycles: 0,
        missed_cycles: 0,
        skipped_cycles: 0,
        planned_cycles: 0,
        dropped_samples: 0,
        stalls: 0,
        jitter_s: None,
        latency_s: None,
        steps_per_s: 0.0,
        commands_received: 0,
        command_timeouts: 0,
        refused_commands: 0,
        refusals: Default::default(),
        resends: 0,
        plant_time_s: 0.0,
        wall_time_s: 0.0,
    };
    if let Waited::Stopped = wait_for_peers(shell, &ep, &mut stop, &log).await {
        return Ok(stats);
    }
    let publish_clock = |t_ns: i64| {
        if let Err(e) = clock_pub.publish(Clock { clock: Time::from_nanos(t_ns) }) {
            log.warn(&format!("cannot publish /clock: {e}"));
        }
    };
    let publish_sample = |t_ns: i64, y: f64| {
        if let Err(e) = ep.joint_states.publish(joint_state(t_ns, y)) {
            log.warn(&format!("cannot publish {} at t = {t_ns} ns: {e}", JOINT_STATES.name));
        }
    };
    let commands = ep.command.async_stream();
    futures::pin_mut!(commands);
    let started = Instant::now();
    let mut k: u64 = 0;
    let mut ignored: u64 = 0;
    let mut wall_at_end: Option<Duration> = None;
    publish_clock(0);
    'run: loop {
        // Accepted parameter changes take effect here, between two periods.
        if updates.has_changed().unwrap_or(false) {
            let p = updates.borrow_and_update().clone();
            resend = Duration::from_secs_f64(p.f64("lockstep_resend_s"));
            match config_of(&p).and_then(|cfg| plant.reconfigure(&cfg).map_err(|e| e.to_string())) {
                Ok(()) => {
                    authority.set_limits(plant.config().model.command_limit_v, 60_000_000_000);
                    log.debug(&format!("new parameters applied at step {k}"))
                }
                Err(e) => log.error(&format!("plant reconfiguration failed, plant unchanged: {e}")),
            }
        }
        let t_k = k as i64 * period_ns;
        let y = plant.measured_position_m();
        publish_sample(t_k, y);
        // The final sample is waited for like any other (and re-sent), but its answer is not
        // applied: exiting at once could lose the last /clock and sample still in the writers'
        // queues, and the answer proves they arrived. A controller that has gone gets
        // FINAL_RESENDS tries.
        let last = steps.is_some_and(|n| k >= n);
        if last && wall_at_end.is_none() {
            wall_at_end = Some(started.elapsed());
        }
        let mut sent = Instant::now();
        let mut resent = 0u32;
        let u = loop {
            tokio::select! {
                biased;
                Ok(()) = stop.changed() => if *stop.borrow() { break 'run },
                msg = commands.next() => match msg {
                    Some(Ok((cmd, info))) => {
                        if cmd.header.stamp.to_nanos() != t_k {
                            ignored += 1;
                            if ignored.is_power_of_two() {
                                log.debug(&format!(
                                    "ignoring a command stamped {} ns while waiting for {t_k} ns ({ignored} ignored so far)",
                                    cmd.header.stamp.to_nanos()
                                ));
                            }
                            continue;
                        }
                        let now_ns = started.elapsed().as_nanos() as i64;
                        // (The plan is judged as the command is; lockstep waits for every answer, so never applies it.)
                        match authority.admit(info.publisher_gid(), t_k, cmd.voltage, &cmd.planned_voltage, Some(now_ns), now_ns) {
                            Ok(_) if last => break 'run,
                            Ok(_) => {
                                latency.record(sent.elapsed().as_nanos() as i64);
                                stats.commands_received += 1;
                                break cmd.voltage;
                            }
                            Err(e) => {
                                if let Refusal::OtherPublisher { first_time: true } = e {
                                    warn_second_publisher(&log);
                                }
                                stats.refusals = authority.refusals();
                                stats.refused_commands = stats.refusals.total();
                                log_refusal(&log, stats.refused_commands, &format!("{e} (for t = {t_k} ns)"));
                            }
                        }
                    }
                    Some(Err(e)) => {
                        stats.refused_commands = authority.refuse_undecodable();
                        stats.refusals = authority.refusals();
                        log_refusal(&log, stats.refused_commands, &format!("cannot decode: {e}"));
                    }
                    None => return Err(format!("the {} subscription ended", COMMAND.name)),
                },
                _ = tokio::time::sleep_until((sent + resend).into()) => {
                    if last && resent >= FINAL_RESENDS {
                        log.info(&format!("no answer to the final sample (t = {t_k} ns): stopping anyway"));
                        break 'run;
                    }
                    if resent == 0 && !last {
                        stats.missed_cycles += 1;
                    }
                    resent += 1;
                    stats.resends += 1;
                    if stats.resends.is_power_of_two() {
                        log.info(&format!(
                            "no command for t = {t_k} ns within {:.3} s: publishing the sample again ({} resends so far)",
                            resend.as_secs_f64(), stats.resends
                        ));
                    }
                    // /clock too (same time, never backwards): a sim-time controller may wait for it.
                    publish_clock(t_k);
                    publish_sample(t_k, y);
                    sent = Instant::now();
                },
            }
        };
        plant.step(u);
        k += 1;
        stats.cycles = k;
        publish_clock(k as i64 * period_ns);
    }
    let wall_s = wall_at_end.unwrap_or_else(|| started.elapsed()).as_secs_f64();
    stats.plant_time_s = plant.state().time_s;
    stats.latency_s = latency.summary();
    stats.wall_time_s = wall_s;
    stats.steps_per_s = if wall_s > 0.0 { stats.cycles as f64 / wall_s } else { 0.0 };
    Ok(stats)
}
