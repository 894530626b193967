//! The node's fail-safes: on SIGTERM/SIGINT the next sample answered with 0 V (then exit 0), 0 V
//! with measurement_timed_out when samples stop, and malformed samples refused without a command.

mod node_support;

use std::time::{Duration, Instant};

use node_support::*;

/// Runs `n` lockstep cycles towards a 10 mm step; returns the peak |command| (far from 0 V).
async fn drive(peer: &Peer, plant: &mut feed_plant_sim::Plant, n: u64) -> f64 {
    drive_from(peer, plant, 0, n, 0).await
}

const STEP_ARGS: [&str; 4] = ["-p", "reference.waveform:=step", "-p", "reference.amplitude:=0.01"];

/// A controller on `domain` (`args`), its peer, and a plant it has driven `n` lockstep cycles
/// towards the step; the peak |command| of those.
async fn started(domain: u16, args: &[&str], n: u64) -> (ControllerProcess, Peer, feed_plant_sim::Plant, f64) {
    let controller = ControllerProcess::start(domain, args);
    let peer = Peer::new(domain);
    peer.wait_for_controller().await;
    let mut plant = paper_plant();
    let peak = drive(&peer, &mut plant, n).await;
    (controller, peer, plant, peak)
}

/// After `sig`, the plant's next samples (1 ms apart from stamp `k0`, as a lockstep plant
/// sends them): the law answers those the loop still ran on, then one is answered with 0 V and
/// 0 V planned, the node's last command. Returns that sample's index.
async fn stop_with(controller: &ControllerProcess, peer: &Peer, plant: &mut feed_plant_sim::Plant, k0: u64, sig: libc::c_int) -> u64 {
    peer.drain();
    controller.signal(sig);
    for k in k0..k0 + 2_000 {
        let cmd = peer.exchange(stamp(k, 1_000_000), plant.measured_position_m()).await;
        if cmd.voltage == 0.0 && cmd.planned_voltage == [0.0] {
            return k;
        }
        plant.step(cmd.voltage);
    }
    panic!("no 0 V answer within 2,000 samples of the signal\n{}", controller.log_text());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_answers_the_next_sample_with_zero_volts_then_exits_zero() {
    let (mut controller, peer, mut plant, peak) = started(74, &STEP_ARGS, 20).await;
    assert!(peak > 0.5, "the step must drive the axis ({peak} V)");
    let k = stop_with(&controller, &peer, &mut plant, 20, libc::SIGTERM).await;
    let status = controller.wait_exit(Duration::from_secs(10)).await;
    assert_eq!(status.code(), Some(0), "{}", controller.log_text());
    // A sample's stamp: the drive admits it (one stamped with the node's clock it refuses).
    let said = format!("answered the sample of 0.{:09} s with 0 V", k * 1_000_000);
    assert!(controller.log_text().contains(&said), "{said}:\n{}", controller.log_text());
    assert!(peer.command_where_now(|c| c.header.stamp != stamp(k, 1_000_000)).is_none(), "a command after the last one");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigint_answers_the_next_sample_with_zero_volts_then_exits_zero() {
    let (mut controller, peer, mut plant, _) = started(75, &STEP_ARGS, 5).await;
    stop_with(&controller, &peer, &mut plant, 5, libc::SIGINT).await;
    assert_eq!(controller.wait_exit(Duration::from_secs(10)).await.code(), Some(0));
}

/// No sample after the signal (the plant is gone): nothing to answer, no command stamped with
/// anything else; the node says so and exits 0 at once.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigint_without_a_sample_to_answer_sends_nothing_and_exits_zero() {
    let (mut controller, peer, _, _) = started(79, &STEP_ARGS, 5).await;
    peer.drain();
    controller.signal(libc::SIGINT);
    assert_eq!(controller.wait_exit(Duration::from_secs(10)).await.code(), Some(0));
    let log = controller.log_text();
    assert!(log.contains("no sample came to answer with 0 V"), "{log}");
    assert!(peer.command_where_now(|_| true).is_none(), "a command after the signal, with no sample to answer");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn zero_volts_and_timed_out_when_samples_stop_then_recovery() {
    let mut args = STEP_ARGS.to_vec();
    args.extend(["-p", "measurement_timeout_s:=0.2"]);
    let (controller, peer, plant, peak) = started(76, &args, 30).await;
    let stopped = Instant::now();
    assert!(peak > 0.5, "the step must drive the axis ({peak} V)");
    let state = peer.state_where("measurement_timed_out", |s| s.measurement_timed_out).await;
    let after = stopped.elapsed();
    assert_eq!(state.command, 0.0);
    let cmd = peer.command_where("0 V", |c| c.voltage == 0.0).await;
    assert!(cmd.header.stamp.sec > 1_000_000_000, "stamped now: {:?}", cmd.header.stamp);
    eprintln!("timed out {after:?} after the last sample (timeout 0.2 s, check every 0.05 s)");
    assert!(after >= Duration::from_millis(200), "too early: {after:?}");
    assert!(after < Duration::from_millis(1000), "too late: {after:?}");

    // Samples resume: the loop runs again, from 0 V without a jump.
    peer.drain();
    let y = plant.measured_position_m();
    let resumed = peer.exchange(stamp(30, 1_000_000), y).await;
    assert!(resumed.voltage.abs() < 0.5, "ramps in from 0 V, got {} V", resumed.voltage);
    let s = peer.state_where("the resumed cycle", |s| s.cycle == 30).await;
    assert!(!s.measurement_timed_out);
    let log = controller.log_text();
    assert_eq!(log.matches("no feed/joint_states sample for").count(), 1, "warned once:\n{log}");
    assert!(log.contains("samples resumed"), "{log}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_samples_get_no_command_and_are_logged_once_per_burst() {
    const DOMAIN: u16 = 77;
    let controller = ControllerProcess::start(DOMAIN, &STEP_ARGS);
    let peer = Peer::new(DOMAIN);
    peer.wait_for_controller().await;
    let mut plant = paper_plant();
    drive(&peer, &mut plant, 3).await;
    // Three bad samples, then a good one: only the good one is answered.
    let bad_stamp = stamp(100, 1_000_000);
    for (names, positions) in [(vec!["other".to_string()], vec![0.0]), (vec![], vec![]), (vec![], vec![f64::NAN])] {
        let msg = feed_msgs::sensor_msgs::JointState {
            header: feed_msgs::std_msgs::Header { stamp: bad_stamp, frame_id: String::new() },
            name: names,
            position: positions,
            ..Default::default()
        };
        peer.joints.publish(msg).unwrap();
    }
    // The loop answers the newest queued sample only: had the good one come in the same batch,
    // the bad ones would be passed over unjudged. The newest of them is judged in any case.
    controller.log_contains("feed/joint_states sample refused").await;
    let y = plant.measured_position_m();
    let good = peer.exchange(stamp(3, 1_000_000), y).await;
    assert!(good.voltage.is_finite());
    // No command was ever sent for the bad stamp; the cycle counter skipped the bad samples.
    while let Ok(Some((c, _))) = peer.command.take() {
        assert_ne!(c.header.stamp, bad_stamp);
    }
    peer.state_where("cycle 3", |s| s.cycle == 3).await;
    let log = controller.log_text();
    assert_eq!(log.matches("feed/joint_states sample refused").count(), 1, "{log}");
    // 1 to 3 of them, as the three came in one batch or one by one.
    assert!(["1", "2", "3"].iter().any(|n| log.contains(&format!("samples valid again after {n} refused"))), "{log}");
}
