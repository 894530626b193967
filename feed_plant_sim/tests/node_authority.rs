//! Command authority over DDS: while the commanding controller holds the axis at 0 V, a second
//! publisher sends +10 V answers to the same samples, and the controller itself sends 1e308 V, a
//! +10 V command for a stamp the plant never published, and +10 V reordered answers to older
//! samples. None of them may move the axis; each kind is refused and counted, and the second
//! publisher is warned about once.
#![cfg(feature = "node")]

mod node_common;

use feed_msgs::builtin_interfaces::Time;
use feed_msgs::sensor_msgs::JointState;
use futures::StreamExt;
use node_common::{read_stats, scratch, Peer, PlantProcess};
use std::time::{Duration, Instant};

const DOMAIN: u16 = 97;
type Sample = Result<(JointState, ros2_client::MessageInfo), ros2_client::ReadError>;

async fn next(samples: &mut (impl futures::Stream<Item = Sample> + Unpin)) -> JointState {
    match tokio::time::timeout(Duration::from_secs(30), samples.next()).await {
        Ok(Some(Ok((js, _)))) => js,
        other => panic!("no sample ({:?})", other.err()),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_commanding_publishers_in_range_in_order_answers_drive_the_axis() {
    let dir = scratch("authority");
    let stats_file = dir.join("stats.json");
    let stats_param = format!("stats_file:={}", stats_file.display());
    let controller = Peer::new(DOMAIN);
    let mut plant = PlantProcess::start(DOMAIN, &dir, &["rate_hz:=500.0", "command_timeout_s:=0.5", &stats_param]);
    let samples = controller.joint_states.async_stream();
    futures::pin_mut!(samples);
    let first = next(&mut samples).await;
    let start_y = first.position[0];
    controller.send(first.header.stamp, 0.0);
    // The controller must hold the axis before the intruder appears: the plant's samples come
    // whether or not it hears us, so our first answers may precede its match of our writer, and
    // an intruder matched first would be the first valid commander (it failed so once in a
    // fresh-clone run). Our writer matched to its reader, and 0.2 s more of answers, for the
    // plant's side of the match.
    tokio::time::timeout(Duration::from_secs(30), controller.command.wait_for_subscription(&controller.node))
        .await
        .expect("the plant's command reader never matched");
    for _ in 0..100 {
        let js = next(&mut samples).await;
        controller.send(js.header.stamp, 0.0);
    }
    let intruder = Peer::new(DOMAIN);
    let mut previous = first.header.stamp;
    let mut after_warning = None;
    let deadline = Instant::now() + Duration::from_secs(60);
    // Until the plant has warned about the intruder (it needs discovery first), then 200 more cycles.
    while after_warning.is_none_or(|n| n < 200) {
        assert!(Instant::now() < deadline, "no warning about the second publisher:\n{}", plant.stderr_text());
        let js = next(&mut samples).await;
        let stamp = js.header.stamp;
        assert_eq!(js.position[0], start_y, "a refused command moved the axis");
        intruder.send(stamp, 10.0);
        controller.send(stamp, 0.0);
        controller.send(previous, 10.0); // reordered: older than the answer just sent
        controller.send(stamp, 1e308);
        controller.send(Time::from_nanos(stamp.to_nanos() + 1), 10.0); // no such sample
        previous = stamp;
        match after_warning.as_mut() {
            Some(n) => *n += 1,
            None if plant.stderr_text().contains("a second publisher commands") => after_warning = Some(0),
            None => {}
        }
    }
    plant.signal(libc::SIGINT);
    let status = plant.wait_exit(Duration::from_secs(10)).await;
    assert_eq!(status.code(), Some(0), "stderr:\n{}", plant.stderr_text());
    let log = plant.stderr_text();
    assert_eq!(log.matches("a second publisher commands").count(), 1, "warned once:\n{log}");
    let stats = read_stats(&stats_file);
    let refusals = &stats["refusals"];
    for kind in ["other_publisher", "out_of_range", "unknown_stamp", "stale"] {
        assert!(refusals[kind].as_u64().unwrap_or(0) >= 1, "{kind}: {stats}");
    }
    assert_eq!(refusals["non_finite"], 0, "{stats}");
    assert!(stats["commands_received"].as_u64().unwrap() >= 200, "{stats}");
    assert_eq!(stats["refused_commands"].as_u64().unwrap(), ["other_publisher", "out_of_range", "unknown_stamp", "stale"]
        .iter()
        .map(|k| refusals[k].as_u64().unwrap())
        .sum::<u64>());
}
