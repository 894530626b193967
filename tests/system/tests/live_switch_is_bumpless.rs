//! A live switch pole_placement → mrac through the controller's parameter service, on the paper sine
//! with the plant in lockstep at 1 kHz (exact stamps, so the check sees the switch and nothing else —
//! a realtime plant that falls behind under load publishes catch-up bursts whose commands jump by
//! volts with no switch at all): feed/command has no step-to-step jump above 0.5 V within ±0.25 s
//! of the switch, and feed/controller_state shows mrac from then on. Domain 12.

use feed_msgs::msg::{ControllerState, DriveCommand};
use feed_system_tests::peer::Peer;
use feed_msgs::topics::{COMMAND, CONTROLLER_STATE};
use feed_system_tests::{rig, scratch_dir};
use ros2_client::ParameterValue;
use std::time::Duration;

const DOMAIN: u16 = 12;
const MAX_JUMP_V: f64 = 0.5;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_switch_is_bumpless() {
    let dir = scratch_dir("live_switch_is_bumpless");
    let mut peer = Peer::new(DOMAIN, "switch_test");
    let mut controller = rig::controller(DOMAIN, &dir, rig::PAPER_SINE_PARAMS);
    let deep = feed_ros::qos::reliable_depth(30_000);
    let states = peer
        .record::<ControllerState>(&CONTROLLER_STATE.absolute(), &deep, 1)
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    let commands = peer.record::<DriveCommand>(&COMMAND.absolute(), &deep, 1).await.unwrap();
    let params = peer.param_client("/feed_controller");
    params.wait_for_services(&peer.node).await.unwrap();
    assert_eq!(params.get("controller").await, ParameterValue::String("pole_placement".into()));

    let mut plant = rig::plant(DOMAIN, &dir, &[("mode", "lockstep"), ("rate_hz", "1000.0"), ("duration_s", "600")]);
    // 2 s of pole placement (past the start-up transient), then the switch.
    states
        .wait_for(2000, Duration::from_secs(30))
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}\n{}", controller.log_tail(30), plant.log_tail(30)));
    plant.assert_running();
    let r = params.set("controller", ParameterValue::String("mrac".into())).await;
    assert!(r.successful, "switch to mrac refused: {}", r.reason);
    assert_eq!(params.get("controller").await, ParameterValue::String("mrac".into()));
    // 1 s of MRAC after the first MRAC state.
    states
        .wait_until("1 s of mrac states", Duration::from_secs(30), |v| {
            let first = v.iter().position(|(s, _)| s.controller == "mrac");
            first.is_some_and(|i| v.len() - i >= 1000)
        })
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    drop(plant);

    let states = states.messages();
    let switch = states.iter().position(|s| s.controller == "mrac").unwrap();
    let switch_stamp = states[switch].header.stamp.to_nanos();
    assert!(states[..switch].iter().all(|s| s.controller == "pole_placement"), "a state before the switch is not pole_placement");
    let after: Vec<&ControllerState> = states[switch..].iter().filter(|s| s.header.stamp.to_nanos() >= switch_stamp).collect();
    assert!(after.iter().all(|s| s.controller == "mrac"), "a state after the switch does not show mrac");
    assert!(after.iter().any(|s| s.model_error.is_finite()), "mrac states carry no model error");

    // feed/command in stamp order; consecutive samples (one period apart) within ±0.25 s of the switch.
    let mut cmds: Vec<(i64, f64)> = commands.messages().iter().map(|c| (c.header.stamp.to_nanos(), c.voltage)).collect();
    cmds.sort_by_key(|c| c.0);
    cmds.dedup_by_key(|c| c.0);
    let period_ns = 1_000_000i64;
    let near = |t: i64| (t - switch_stamp).abs() <= 250 * period_ns;
    let mut pairs = 0;
    let (mut worst, mut worst_at) = (0.0f64, 0i64);
    let mut worst_elsewhere = 0.0f64;
    for w in cmds.windows(2) {
        let ((t0, u0), (t1, u1)) = (w[0], w[1]);
        if t1 - t0 > period_ns + period_ns / 2 {
            continue; // a gap (a sample the controller did not answer): not a step-to-step change
        }
        let jump = (u1 - u0).abs();
        if near(t1) {
            pairs += 1;
            if jump > worst {
                worst = jump;
                worst_at = t1;
            }
        } else {
            worst_elsewhere = worst_elsewhere.max(jump);
        }
    }
    assert!(pairs >= 400, "only {pairs} consecutive command pairs within ±0.25 s of the switch");
    eprintln!(
        "live_switch_is_bumpless: switch at state {switch} (stamp {:.3} s); largest step-to-step command change within ±0.25 s: \
         {worst:.4} V at {:+.1} ms from the switch ({pairs} pairs); largest elsewhere: {worst_elsewhere:.4} V",
        switch_stamp as f64 * 1e-9,
        (worst_at - switch_stamp) as f64 * 1e-6
    );
    let csv: String = cmds.iter().map(|(t, u)| format!("{},{u}\n", t - switch_stamp)).collect();
    let csv_path = dir.join("commands_around_switch.csv");
    std::fs::write(&csv_path, csv).unwrap();
    let at = cmds.iter().position(|c| c.0 == worst_at).unwrap();
    let context: Vec<String> = cmds[at.saturating_sub(5)..(at + 5).min(cmds.len())]
        .iter()
        .map(|(t, u)| format!("{:+.3} ms: {u:+.4} V", (t - switch_stamp) as f64 * 1e-6))
        .collect();
    eprintln!("around the largest change:\n  {}\n(all commands: {})", context.join("\n  "), csv_path.display());
    assert!(worst <= MAX_JUMP_V, "command jumped {worst} V at {} ns (switch at {switch_stamp} ns)", worst_at);
    controller.assert_running();
}
