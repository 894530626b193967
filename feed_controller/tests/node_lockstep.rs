//! The real feed_controller binary in a closed loop over DDS with a lockstep plant played by the
//! test: it must equal feed_sim's offline loop, and a live controller switch must be feed_sim's
//! switch at the same sample (bumpless: at the switch the command is the one pole placement would
//! have sent; feed_sim's `live_switch` test checks the switch at every instant of the sine).

mod node_support;

use feed_params::Value;
use feed_sim::{ClosedLoop, ScheduledChange, SimArgs, SimSetup, CONTROLLER_NODE};
use node_support::*;
use ros2_client::ParameterValue;

fn paper_sine_setup() -> SimSetup {
    // feed_sim's default reference is the paper's sine; the node gets it as reference.* parameters.
    SimSetup::from_args(&SimArgs { duration_s: Some(2.0), ..SimArgs::default() }).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn closed_loop_over_dds_equals_feed_sim() {
    const DOMAIN: u16 = 70;
    let paper = paper_yaml();
    let mut args = vec!["--params-file", paper.as_str()];
    args.extend(PAPER_SINE_ARGS);
    let controller = ControllerProcess::start(DOMAIN, &args);
    let peer = Peer::new(DOMAIN);
    peer.wait_for_controller().await;

    let setup = paper_sine_setup();
    let mut offline = ClosedLoop::new(&setup).unwrap();
    let steps = offline.steps_for(setup.duration_s);
    assert_eq!(steps, 2000);
    let period_ns = offline.period_ns();
    // The same plant feed_sim closes its loop over (paper.yaml, with friction).
    let mut plant = feed_plant_sim::Plant::new(&feed_plant_sim::PlantConfig::from_params(&setup.plant_params).unwrap()).unwrap();

    let (mut max_dy, mut max_du, mut peak_u) = (0.0f64, 0.0f64, 0.0f64);
    let started = std::time::Instant::now();
    for k in 0..steps {
        let expected = offline.step();
        let y = plant.measured_position_m();
        let cmd = peer.exchange(stamp(k, period_ns), y).await;
        plant.step(cmd.voltage);
        let (dy, du) = ((y - expected.measured_m).abs(), (cmd.voltage - expected.output.command_v).abs());
        assert!(dy <= 1e-9, "step {k}: position {y} over DDS vs {} offline", expected.measured_m);
        max_dy = max_dy.max(dy);
        max_du = max_du.max(du);
        peak_u = peak_u.max(cmd.voltage.abs());
    }
    let wall = started.elapsed();
    // Every cycle published a state, numbered from 0, with the cycle's timing.
    let last = peer.state_where("the last cycle", |s| s.cycle == steps - 1).await;
    assert_eq!(last.controller, "pole_placement");
    assert!((last.tracking_error - (last.reference - last.position)).abs() < 1e-15);
    assert!(last.compute_time > 0.0 && last.loop_latency >= last.compute_time, "{last:?}");
    assert!(peak_u > 1.0, "the sine must drive the axis (peak {peak_u} V)");
    eprintln!(
        "{steps} lockstep cycles over DDS in {wall:?} ({:.0} µs each); max |Δy| = {max_dy:e} m, max |Δu| = {max_du:e} V; \
         last cycle in the node: update {:.1} µs, receipt→command {:.1} µs",
        wall.as_secs_f64() * 1e6 / steps as f64,
        last.compute_time * 1e6,
        last.loop_latency * 1e6
    );
    drop(controller);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_switch_to_mrac_through_the_parameter_service_is_bumpless() {
    const DOMAIN: u16 = 71;
    let paper = paper_yaml();
    let mut args = vec!["--params-file", paper.as_str()];
    args.extend(PAPER_SINE_ARGS);
    let controller = ControllerProcess::start(DOMAIN, &args);
    let peer = Peer::new(DOMAIN);
    peer.wait_for_controller().await;
    let setup = paper_sine_setup();
    let mut plant = feed_plant_sim::Plant::new(&feed_plant_sim::PlantConfig::from_params(&setup.plant_params).unwrap()).unwrap();
    let period_ns = feed_sim::period_ns(1000.0);

    let mut commands = Vec::new();
    let mut switched_at = None;
    for k in 0..1500u64 {
        if k == 600 {
            let r = peer.set_param("controller", ParameterValue::String("mrac".into())).await;
            assert!(r.successful, "{}", r.reason);
        }
        let y = plant.measured_position_m();
        let cmd = peer.exchange(stamp(k, period_ns), y).await;
        plant.step(cmd.voltage);
        commands.push(cmd.voltage);
        if switched_at.is_none() && k >= 600 {
            if let Ok(Some((s, _))) = peer.state.take() {
                // States arrive in order; find the first cycle run by MRAC.
                let mut s = s;
                loop {
                    if s.controller == "mrac" {
                        switched_at = Some(s.cycle);
                        break;
                    }
                    match peer.state.take() {
                        Ok(Some((next, _))) => s = next,
                        _ => break,
                    }
                }
            }
        } else if k < 600 {
            peer.drain();
        }
    }
    let switched_at = switched_at.expect("the controller never reported mrac") as usize;
    assert!((600..700).contains(&switched_at), "switched at cycle {switched_at}");
    let jumps: Vec<f64> = commands.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let around = &jumps[switched_at - 5..switched_at + 200];
    let max_jump = around.iter().cloned().fold(0.0, f64::max);
    let at = around.iter().position(|j| *j == max_jump).unwrap() + switched_at - 5;
    let before = jumps[100..590].iter().cloned().fold(0.0, f64::max);
    eprintln!("switch at cycle {switched_at}: max step-to-step command change {max_jump:.4} V after (at cycle {at}), {before:.4} V before");
    // feed_sim without the switch, and with it at the sample the node switched.
    let offline = |changes: Vec<ScheduledChange>| -> Vec<f64> {
        let mut setup = paper_sine_setup();
        setup.changes = changes;
        let mut sim = ClosedLoop::new(&setup).unwrap();
        (0..commands.len()).map(|_| sim.step().output.command_v).collect()
    };
    let unswitched = offline(vec![]);
    let at_s = feed_sim::stamp_seconds(switched_at as i64 * period_ns);
    let switched = offline(vec![ScheduledChange { at_s, node: CONTROLLER_NODE, name: "controller".into(), value: Value::string("mrac") }]);
    assert!(
        (commands[switched_at] - unswitched[switched_at]).abs() < 1e-9,
        "at the switch {} V, pole placement would have sent {} V",
        commands[switched_at],
        unswitched[switched_at]
    );
    for (k, (got, want)) in commands.iter().zip(&switched).enumerate() {
        assert_eq!(got.to_bits(), want.to_bits(), "cycle {k}: {got} V over DDS, {want} V in feed_sim switched at cycle {switched_at}");
    }
    assert_eq!(peer.get_param("controller").await, ParameterValue::String("mrac".into()));
    assert!(controller.log_text().contains("controller pole_placement -> mrac"), "{}", controller.log_text());
}
