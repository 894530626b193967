//! A live switch pole_placement → mrac through the controller's parameter service, on the paper sine
//! with the plant in lockstep at 1 kHz on simulated time (exact stamps, and no measurement timeout
//! on a loaded host, as in `lockstep_matches_feed_sim`): every command is feed_sim's, switched at
//! the sample the node switched, bit for bit; at the switch the command is the one pole placement
//! would have sent; feed/controller_state shows mrac from then on. Domain 12.
//!
//! After the switch the command moves as MRAC moves it: its c0 = 15.5 V/mm feeds the reference
//! through, so where pole placement left the axis stuck at a reversal while the reference ran on
//! (2.125–2.145 s) it ramps by up to 1.1 V a period, against 0.41 V for MRAC running alone. The
//! tracking that follows is no worse than either law's: feed_sim's `live_switch` test checks that
//! at every instant of the sine; this test checks the node does feed_sim's switch.

use feed_msgs::msg::{ControllerState, DriveCommand};
use feed_system_tests::peer::Peer;
use feed_msgs::topics::{COMMAND, CONTROLLER_STATE};
use feed_system_tests::{rig, scratch_dir};
use ros2_client::ParameterValue;
use std::time::Duration;

const DOMAIN: u16 = 12;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_switch_is_bumpless() {
    let dir = scratch_dir("live_switch_is_bumpless");
    let mut peer = Peer::new(DOMAIN, "switch_test");
    let sim_time = ("use_sim_time", "true");
    let mut controller = rig::controller(DOMAIN, &dir, &[rig::PAPER_SINE_PARAMS, &[sim_time]].concat());
    let deep = feed_ros::qos::reliable_depth(30_000);
    let states = peer
        .record::<ControllerState>(&CONTROLLER_STATE.absolute(), &deep, 1)
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    let commands = peer.record::<DriveCommand>(&COMMAND.absolute(), &deep, 1).await.unwrap();
    let params = peer.param_client("/feed_controller");
    params.wait_for_services(&peer.node).await.unwrap();
    assert_eq!(params.get("controller").await, ParameterValue::String("pole_placement".into()));

    let mut plant = rig::plant(DOMAIN, &dir, &[("mode", "lockstep"), ("rate_hz", "1000.0"), ("duration_s", "600"), sim_time]);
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
    let at = cmds.iter().position(|c| c.0 == worst_at).unwrap_or(0);
    let context: Vec<String> = cmds[at.saturating_sub(5)..(at + 5).min(cmds.len())]
        .iter()
        .map(|(t, u)| format!("{:+.3} ms: {u:+.4} V", (t - switch_stamp) as f64 * 1e-6))
        .collect();
    eprintln!("around the largest change:\n  {}\n(all commands: {})", context.join("\n  "), csv_path.display());
    // feed_sim without the switch, and with it at the node's switch sample.
    let last_stamp = cmds.last().unwrap().0;
    let offline = |changes: Vec<feed_sim::ScheduledChange>| -> Vec<f64> {
        let mut setup = rig::feed_sim_setup(&[], rig::PAPER_SINE_YAML, feed_sim::stamp_seconds(last_stamp) + 0.01);
        setup.changes = changes;
        let mut sim = feed_sim::ClosedLoop::new(&setup).unwrap();
        (0..=last_stamp / period_ns).map(|_| sim.step().output.command_v).collect()
    };
    let unswitched = offline(vec![]);
    let switch_change = feed_sim::ScheduledChange {
        at_s: feed_sim::stamp_seconds(switch_stamp),
        node: feed_sim::CONTROLLER_NODE,
        name: "controller".into(),
        value: feed_params::Value::string("mrac"),
    };
    let switched = offline(vec![switch_change]);
    let k_switch = (switch_stamp / period_ns) as usize;
    let at_switch = cmds.iter().find(|c| c.0 == switch_stamp).expect("no command stamped as the first mrac state");
    assert!(
        (at_switch.1 - unswitched[k_switch]).abs() < 1e-9,
        "at the switch {} V, pole placement would have sent {} V",
        at_switch.1,
        unswitched[k_switch]
    );
    assert!(cmds.len() as i64 > last_stamp / period_ns - 10, "only {} commands up to {last_stamp} ns", cmds.len());
    for (t, u) in &cmds {
        let want = switched[(t / period_ns) as usize];
        assert_eq!(u.to_bits(), want.to_bits(), "command at {:.3} s: {u} V over DDS, {want} V in feed_sim switched at {:.3} s", *t as f64 * 1e-9, switch_stamp as f64 * 1e-9);
    }
    eprintln!("live_switch_is_bumpless: {} commands equal feed_sim's switched at the same sample, bit for bit", cmds.len());
    controller.assert_running();
}
