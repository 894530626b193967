//! feed_plant_sim (lockstep) + feed_controller over DDS reproduce feed_sim's library run of the same
//! setup bit for bit: every cycle's measured position, command and reference have the same f64 bits
//! (the same code in the same order, and CDR carries an f64 exactly).
//! Twice: as the launch file starts a lockstep pair (domain 10), and in the one-CPU setup of the
//! README (both nodes `cpu_affinity:=0`, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, best-effort loop
//! inputs), watched by a peer on the default range (domain 15).
//!
//! Both on simulated time (`use_sim_time:=true`, the plant's /clock), as the launch file runs
//! lockstep: on the wall clock a moment of 0.1 s in which a loaded host did not run the plant is a
//! measurement timeout (0 V, the laws restart), right for a real axis and what made a fresh-clone
//! CI run's exact comparison fail (a SIGSTOP of 0.3 s reproduces it). On sim time, time passes
//! only when the plant steps.

use feed_msgs::msg::ControllerState;
use feed_system_tests::peer::Peer;
use feed_msgs::topics::CONTROLLER_STATE;
use feed_system_tests::{rig, scratch_dir};
use std::collections::BTreeMap;
use std::time::Duration;

const DURATION_S: f64 = 2.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_matches_feed_sim() {
    check(10, "lockstep_matches_feed_sim", &[("use_sim_time", "true")], &[]).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lockstep_on_one_cpu_matches_feed_sim() {
    check(15, "lockstep_on_one_cpu_matches_feed_sim", &[("cpu_affinity", "0"), ("use_sim_time", "true")], &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")]).await;
}

/// A node's own overrides, then those of the setup.
fn with<'a>(own: &[(&'a str, &'a str)], both: &[(&'a str, &'a str)]) -> Vec<(&'a str, &'a str)> {
    own.iter().chain(both).copied().collect()
}

async fn check(domain: u16, name: &str, both: rig::Overrides<'_>, env: &[(&str, &str)]) {
    let dir = scratch_dir(name);
    let mut peer = Peer::new(domain, "lockstep_recorder");
    let mut controller = rig::start_with_env("feed_controller", domain, &dir, &with(rig::PAPER_SINE_PARAMS, both), env);
    // Reliable, deep history: 2 s at 1 kHz is 2001 states; the writer is reliable too.
    let states = peer
        .record::<ControllerState>(&CONTROLLER_STATE.absolute(), &feed_ros::qos::reliable_depth(10_000), 1)
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    let stats_path = dir.join("plant_stats.json");
    let duration = DURATION_S.to_string();
    let stats_arg = stats_path.display().to_string();
    let mut plant = rig::start_with_env(
        "feed_plant_sim",
        domain,
        &dir,
        &with(&[("mode", "lockstep"), ("duration_s", &duration), ("stats_file", &stats_arg)], both),
        env,
    );
    let status = plant.wait_exit(Duration::from_secs(120)).unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    assert!(status.success(), "feed_plant_sim exited with {status}\n{}", plant.log_tail(30));
    controller.assert_running();

    let sim_setup = rig::feed_sim_setup(&[], rig::PAPER_SINE_YAML, DURATION_S);
    let mut expected = Vec::new();
    let sim = feed_sim::run(&sim_setup, |r| expected.push(*r)).expect("feed_sim run");
    let steps = expected.len();
    assert_eq!(steps as u64, sim.summary.steps);
    let period_ns = feed_sim::period_ns(1000.0);

    // Every state the controller published for samples 0..steps (the plant also sends the final sample).
    states
        .wait_until("a controller state for every sample", Duration::from_secs(10), |v| {
            v.iter().filter(|(s, _)| s.header.stamp.to_nanos() < steps as i64 * period_ns).count() >= steps
        })
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}\n{}", controller.log_tail(30), plant.log_tail(30)));
    let mut by_stamp: BTreeMap<i64, ControllerState> = BTreeMap::new();
    for s in states.messages() {
        let t = s.header.stamp.to_nanos();
        if let Some(old) = by_stamp.insert(t, s.clone()) {
            assert_eq!(old.position, s.position, "two different states for the sample at {t} ns");
        }
    }

    for rec in &expected {
        let got = by_stamp
            .get(&rec.stamp_ns)
            .unwrap_or_else(|| panic!("no controller state stamped {} ns (sample {})", rec.stamp_ns, rec.stamp_ns / period_ns));
        let k = rec.stamp_ns / period_ns;
        let bits = |a: f64, b: f64| a.to_bits() == b.to_bits();
        assert!(
            bits(got.position, rec.measured_m) && bits(got.command, rec.output.command_v) && bits(got.reference, rec.output.reference_m),
            "sample {k} (t = {:.3} s) differs from feed_sim: position {:e} vs {:e} m, command {:e} vs {:e} V, reference {:e} vs {:e} m",
            rec.stamp_ns as f64 * 1e-9,
            got.position,
            rec.measured_m,
            got.command,
            rec.output.command_v,
            got.reference,
            rec.output.reference_m
        );
        assert_eq!(got.controller, "pole_placement");
    }
    // The run must have done something: the paper sine is being tracked with a few mm of error.
    let peak = expected.iter().map(|r| r.output.tracking_error_m.abs()).fold(0.0, f64::max);
    assert!(peak > 1e-3, "feed_sim's run does not move ({peak} m peak error): the comparison would be empty");

    let stats = feed_system_tests::stats::PlantStats::read(&stats_path).unwrap();
    assert_eq!(stats.mode, "lockstep");
    assert_eq!(stats.cycles, steps as u64, "plant cycles");
    eprintln!("{name}: {steps} samples bit-identical; {:.0} steps/s over DDS, {} resends", stats.steps_per_s, stats.resends);
}
