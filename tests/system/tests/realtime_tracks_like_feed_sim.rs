//! feed_plant_sim in real time at 1 kHz + feed_controller (pole placement, paper sine) for 6 s of
//! plant time: the tracking error's RMS over the last 2 s is within 10 % of feed_sim's, its peak
//! within a factor of two (one descheduled moment on a shared machine can spike a peak). Domain 11.

use feed_msgs::msg::ControllerState;
use feed_system_tests::peer::Peer;
use feed_msgs::topics::CONTROLLER_STATE;
use feed_system_tests::{rig, scratch_dir};
use std::time::Duration;

const DOMAIN: u16 = 11;
const DURATION_S: f64 = 6.0;
const WINDOW_S: f64 = 2.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn realtime_tracks_like_feed_sim() {
    let dir = scratch_dir("realtime_tracks_like_feed_sim");
    let mut peer = Peer::new(DOMAIN, "realtime_recorder");
    let mut controller = rig::controller(DOMAIN, &dir, rig::PAPER_SINE_PARAMS);
    let states = peer
        .record::<ControllerState>(&CONTROLLER_STATE.absolute(), &feed_ros::qos::reliable_depth(20_000), 1)
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    let stats_path = dir.join("plant_stats.json");
    let stats_arg = stats_path.display().to_string();
    let duration = DURATION_S.to_string();
    let mut plant = rig::plant(
        DOMAIN,
        &dir,
        &[("mode", "realtime"), ("rate_hz", "1000.0"), ("duration_s", &duration), ("stats_file", &stats_arg)],
    );
    let status = plant
        .wait_exit(Duration::from_secs_f64(DURATION_S + 60.0))
        .unwrap_or_else(|e| panic!("{e}\n{}", controller.log_tail(30)));
    assert!(status.success(), "feed_plant_sim exited with {status}\n{}", plant.log_tail(30));
    controller.assert_running();
    // The last states can still be in flight when the plant exits.
    let _ = states
        .wait_until("states near the end of the run", Duration::from_secs(2), |v| v.len() as f64 >= (DURATION_S - 0.5) * 1000.0)
        .await;
    // After the plant stops, the controller reports measurement timeouts (stamped with its own clock,
    // later than every sample): they are not part of the run being judged.
    let got: Vec<ControllerState> = states.messages().into_iter().filter(|s| !s.measurement_timed_out).collect();
    assert!(got.len() as f64 >= (DURATION_S - 1.0) * 1000.0, "only {} controller states in {DURATION_S} s", got.len());
    let last_stamp = got.iter().map(|s| s.header.stamp.to_secs_f64()).fold(f64::NEG_INFINITY, f64::max);
    let first_stamp = got.iter().map(|s| s.header.stamp.to_secs_f64()).fold(f64::INFINITY, f64::min);
    assert!(last_stamp - first_stamp > DURATION_S - 1.0, "states span only {:.3} s", last_stamp - first_stamp);
    let window: Vec<&ControllerState> =
        got.iter().filter(|s| s.header.stamp.to_secs_f64() > last_stamp - WINDOW_S && s.controller == "pole_placement").collect();
    assert!(window.len() >= 1800, "only {} states in the last {WINDOW_S} s", window.len());
    let dds_peak = window.iter().map(|s| s.tracking_error.abs()).fold(0.0, f64::max);
    let dds_rms = (window.iter().map(|s| s.tracking_error * s.tracking_error).sum::<f64>() / window.len() as f64).sqrt();

    let sim_setup = rig::feed_sim_setup(&[], rig::PAPER_SINE_YAML, DURATION_S);
    let (mut sim_peak, mut sim_sq, mut sim_n) = (0.0f64, 0.0f64, 0usize);
    feed_sim::run(&sim_setup, |r| {
        if feed_sim::stamp_seconds(r.stamp_ns) >= DURATION_S - WINDOW_S {
            sim_peak = sim_peak.max(r.output.tracking_error_m.abs());
            sim_sq += r.output.tracking_error_m * r.output.tracking_error_m;
            sim_n += 1;
        }
    })
    .expect("feed_sim run");
    let sim_rms = (sim_sq / sim_n as f64).sqrt();

    let stats = feed_system_tests::stats::PlantStats::read(&stats_path).unwrap();
    let ratio = dds_rms / sim_rms;
    eprintln!(
        "realtime_tracks_like_feed_sim: |r − y| over the last {WINDOW_S} s: RMS DDS {:.3} mm, feed_sim {:.3} mm (ratio {ratio:.3}); \
         peak DDS {:.3} mm, feed_sim {:.3} mm; plant: {} cycles, {} missed, jitter p99 {}",
        dds_rms * 1e3,
        sim_rms * 1e3,
        dds_peak * 1e3,
        sim_peak * 1e3,
        stats.cycles,
        stats.missed_cycles,
        stats.jitter_s.map_or("n/a".into(), |j| format!("{:.1} µs", j.p99 * 1e6)),
    );
    assert!(sim_peak > 4e-3 && sim_peak < 6e-3, "feed_sim's pole-placement peak {sim_peak} m is not the paper's ≈ 5 mm");
    // The tracking error is judged by its RMS: on a shared 2-core machine one descheduled moment (a
    // latency spike of 10-20 ms, the plant holding its last command meanwhile) can put a spike on the
    // peak that says nothing about the loop; the peak still has to stay within a factor of two.
    assert!((ratio - 1.0).abs() <= 0.10, "DDS RMS {dds_rms} m vs feed_sim {sim_rms} m: more than 10 % apart");
    assert!(dds_peak < 2.0 * sim_peak, "DDS peak {dds_peak} m vs feed_sim {sim_peak} m");
}
