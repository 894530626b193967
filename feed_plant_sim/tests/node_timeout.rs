//! The command timeout: when the controller goes silent for longer than command_timeout_s the node
//! applies 0 V (the axis stops: friction holds it), warns once, and says when commands resume;
//! after a stop command (0 V, 0 V planned) the same timeout is said at INFO, not warned.
//! The test's controller holds a constant drive that would keep the axis moving if the node kept
//! applying the last command.
#![cfg(feature = "node")]

mod node_common;

use feed_msgs::sensor_msgs::JointState;
use futures::StreamExt;
use node_common::{read_stats, scratch, Peer, PlantProcess};
use std::time::Duration;

const DOMAIN: u16 = 63;
type Sample = Result<(JointState, ros2_client::MessageInfo), ros2_client::ReadError>;

async fn next(samples: &mut (impl futures::Stream<Item = Sample> + Unpin), what: &str) -> JointState {
    match tokio::time::timeout(Duration::from_secs(30), samples.next()).await {
        Ok(Some(Ok((js, _)))) => js,
        other => panic!("{what}: no sample ({:?})", other.err()),
    }
}

const DRIVE_V: f64 = 0.6; // above the 0.3 V breakaway: about 60 mm/s

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silence_applies_zero_volts_and_resumption_is_logged() {
    let dir = scratch("timeout");
    let stats_file = dir.join("stats.json");
    let peer = Peer::new(DOMAIN);
    let stats_param = format!("stats_file:={}", stats_file.display());
    let mut plant = PlantProcess::start(
        DOMAIN,
        &dir,
        &["rate_hz:=500.0", "command_timeout_s:=0.05", "stroke.max_m:=1.0", "stroke.min_m:=-1.0", &stats_param],
    );
    let samples = peer.joint_states.async_stream();
    futures::pin_mut!(samples);
    // Phase 1: drive. The axis moves.
    let first = next(&mut samples, "first sample").await;
    let start_y = first.position[0];
    peer.send(first.header.stamp, DRIVE_V);
    let mut y = start_y;
    for _ in 0..150 {
        let js = next(&mut samples, "driving").await;
        y = js.position[0];
        peer.send(js.header.stamp, DRIVE_V);
    }
    assert!(y - start_y > 1e-3, "a {DRIVE_V} V drive should move the axis: {start_y} -> {y}");

    // Phase 2: silence. The node times out, applies 0 V, and the position stops changing.
    plant.wait_log("applying 0 V", Duration::from_secs(10)).await;
    let mut still = 0;
    let mut last = f64::NAN;
    let mut seen = 0;
    while still < 100 {
        let js = next(&mut samples, "silence").await;
        seen += 1;
        assert!(seen < 2000, "the position never settled after the timeout (last {last})");
        still = if js.position[0] == last { still + 1 } else { 0 };
        last = js.position[0];
    }
    assert!(last > y, "the axis coasts a little after the last command, never back: {y} -> {last}");
    assert_eq!(plant.stderr_text().matches("applying 0 V").count(), 1, "warn once:\n{}", plant.stderr_text());

    // Phase 3: commands resume (negative drive). The node says so and the axis moves again.
    let mut moved = false;
    for _ in 0..200 {
        let js = next(&mut samples, "resumed").await;
        peer.send(js.header.stamp, -DRIVE_V);
        if js.position[0] < last - 1e-4 {
            moved = true;
            break;
        }
    }
    assert!(moved, "the axis did not move after commands resumed");
    plant.wait_log("resumed after", Duration::from_secs(10)).await;

    // Phase 4: a stop (0 V, 0 V planned: feed_controller's last command), then silence: the
    // timeout applies 0 V as before, said at INFO (the silence is expected), not warned.
    let js = next(&mut samples, "the stop's sample").await;
    peer.send_planned(js.header.stamp, 0.0, &[0.0]);
    plant.wait_log("after the commander's stop", Duration::from_secs(10)).await;
    let text = plant.stderr_text();
    let line = text.lines().find(|l| l.contains("after the commander's stop")).unwrap();
    assert!(line.starts_with("[INFO]"), "{line}");
    assert_eq!(text.lines().filter(|l| l.starts_with("[WARN]") && l.contains("applying 0 V")).count(), 1, "{text}");

    plant.signal(libc::SIGINT);
    let status = plant.wait_exit(Duration::from_secs(10)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());
    let stats = read_stats(&stats_file);
    assert!(stats["command_timeouts"].as_u64().unwrap() >= 1, "{stats}");
    assert!(stats["commands_received"].as_u64().unwrap() >= 150, "{stats}");
}
