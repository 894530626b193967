//! Measurements checked before they are believed (issue 13), over DDS against the real binary:
//! a 1e300 m and a 1.0 m position, a stamp 1000 s in the future and a source clock stepping back
//! 0.2 s, each in the middle of a lockstep run on a 10 mm step. Before the check, 1e300 m drove the
//! axis into the end stop at −10 V, the future stamp latched the controller until restart.

mod node_support;

use feed_msgs::builtin_interfaces::Time;
use node_support::*;
use std::time::Duration;

const PERIOD_NS: i64 = 1_000_000;
const STEP_ARGS: [&str; 4] = ["-p", "reference.waveform:=step", "-p", "reference.amplitude:=0.01"];

/// Publishes `stamp` with `position_m` and returns the command answering it, if one comes
/// within `wait`.
async fn answer(peer: &Peer, stamp: Time, position_m: f64, wait: Duration) -> Option<f64> {
    peer.publish_sample(stamp, position_m);
    let f = async {
        loop {
            let (c, _) = peer.command.async_take().await.expect("feed/command");
            if c.header.stamp == stamp {
                return c.voltage;
            }
        }
    };
    tokio::time::timeout(wait, f).await.ok()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn absurd_positions_and_stamps_are_refused_counted_and_do_not_latch() {
    const DOMAIN: u16 = 88;
    let controller = ControllerProcess::start(DOMAIN, &STEP_ARGS);
    let peer = Peer::new(DOMAIN);
    peer.wait_for_controller().await;
    let mut plant = paper_plant();
    // Settle on the step: 300 cycles.
    drive_from(&peer, &mut plant, 0, 300, 0).await;
    let mut k = 300;

    // 1e300 m and 1.0 m (ten times the stroke), then a stamp 1000 s ahead: none is answered,
    // the next real samples are, gently.
    let y = plant.measured_position_m();
    for (bad_y, bad_stamp) in [(1e300, k), (1.0, k + 1), (y, k + 1_000_000)] {
        let got = answer(&peer, Time::from_nanos(bad_stamp as i64 * PERIOD_NS), bad_y, Duration::from_millis(300)).await;
        assert_eq!(got, None, "a sample at {bad_y} m stamped {bad_stamp} ms was answered\n{}", controller.log_text());
    }
    let peak = drive_from(&peer, &mut plant, k, 50, 0).await;
    k += 50;
    assert!(peak < 1.0, "after the refused samples the command reached {peak} V\n{}", controller.log_text());
    let s = peer.state_where("the refusals counted", |s| s.refused_joint_states >= 3).await;
    assert_eq!(s.refused_joint_states, 3);

    // The source's clock steps back 0.2 s: refused until they agree with each other, then the
    // loop continues on the new clock without a jump of its reference.
    let back_ns = -200_000_000;
    let mut refused = 0;
    let resync_command = loop {
        let stamp = Time::from_nanos(k as i64 * PERIOD_NS + back_ns);
        k += 1;
        match answer(&peer, stamp, plant.measured_position_m(), Duration::from_millis(30)).await {
            Some(u) => break u,
            None => refused += 1,
        }
        assert!(refused < 100, "the controller never resynchronised on the stepped clock\n{}", controller.log_text());
    };
    plant.step(resync_command);
    assert!(refused >= 9, "resynchronised after only {refused} samples");
    let peak = drive_from(&peer, &mut plant, k, 100, back_ns).await;
    assert!(resync_command.abs() < 1.0 && peak < 1.0, "{resync_command} V, then {peak} V");
    // Still on the step: within 0.1 mm of it.
    let last = Time::from_nanos((k + 99) as i64 * PERIOD_NS + back_ns);
    let s = peer.state_where("the last cycle on the new clock", |s| s.header.stamp == last).await;
    assert!(s.tracking_error.abs() < 1e-4, "tracking error {} m after the resync", s.tracking_error);
    let log = controller.log_text();
    assert!(log.contains("resynchronised on 10 consistent samples"), "{log}");
}

/// A flood of 10,000 NaN setpoints (the campaign: 49,490 warning lines, 8.5 MB of log):
/// every one refused and counted in the state, the log says so in a few lines.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_flood_of_nan_setpoints_is_counted_not_logged_line_by_line() {
    const DOMAIN: u16 = 89;
    let controller = ControllerProcess::start(DOMAIN, &STEP_ARGS);
    let peer = Peer::new(DOMAIN);
    peer.wait_for_controller().await;
    let mut plant = paper_plant();
    drive_from(&peer, &mut plant, 0, 20, 0).await;
    for _ in 0..10_000 {
        // A full send window refuses some: the flood is what gets through.
        let _ = peer.setpoint.publish(feed_msgs::std_msgs::Float64 { data: f64::NAN });
    }
    // The loop keeps answering during and after the flood; the state counts the refusals.
    let mut k = 20;
    let counted = loop {
        drive_from(&peer, &mut plant, k, 10, 0).await;
        k += 10;
        let last = Time::from_nanos((k - 1) as i64 * PERIOD_NS);
        let s = peer.state_where("the last cycle", |s| s.header.stamp == last).await;
        if s.refused_setpoints >= 100 || k > 5_000 {
            break s.refused_setpoints;
        }
    };
    assert!(counted >= 100, "only {counted} NaN setpoints reached the controller");
    let log = controller.log_text();
    let lines = log.lines().filter(|l| l.contains("feed/setpoint refused")).count();
    eprintln!("{counted} refused setpoints counted, {lines} log lines about them");
    assert!(lines <= 40, "{lines} log lines for {counted} refusals");
    assert!(lines >= 1);
}
