//! Issue 11: the real-time DDS loop in the one-CPU setup (both nodes on CPU 1 under SCHED_FIFO 50,
//! the plant spinning the last 0.1 ms, discovery on LOCALHOST; see benches/dds_realtime.rs) tracks
//! like feed_sim whose plant applies each command `command_delay_s` = the loop's median latency
//! measured in the same run: RMS of r − y over the last 2 s of 6 s within 10 %, for pole placement
//! as in the paper and with precision.yaml (whose few µm of RMS also feel the latency's spread: see
//! `judge`).
//!
//! On a shared 2-core machine a real-time run can be disturbed (another process on the CPU, a late
//! wake-up): the plant reports missed cycles and its latency tail. A disturbed run is said so on
//! stderr and judged only loosely (RMS within a factor of two, which a broken loop or a delay the
//! plant does not apply still fails; precision.yaml at most a twentieth of the paper design's RMS,
//! see `judge`), never failed on noise. Domain 71.

use feed_msgs::msg::ControllerState;
use feed_msgs::topics::CONTROLLER_STATE;
use feed_system_tests::peer::Peer;
use feed_system_tests::process::NodeProcess;
use feed_system_tests::{bins, rig, scratch_dir};
use std::path::PathBuf;
use std::time::Duration;

const DOMAIN: u16 = 71;
const DURATION_S: f64 = 6.0;
const WINDOW_S: f64 = 2.0;
const ONE_CPU: &[(&str, &str)] = &[("cpu_affinity", "1"), ("thread_priority", "50")];
const ENV: &[(&str, &str)] = &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")];

fn precision_yaml() -> PathBuf {
    feed_system_tests::workspace_root().join("launch_scripts/params/precision.yaml")
}

/// `--ros-args --params-file paper.yaml [--params-file extra] -p …`.
fn args(extra_params_file: Option<&PathBuf>, overrides: &[(&str, &str)]) -> Vec<String> {
    let mut a = rig::ros_args(&[]);
    if let Some(f) = extra_params_file {
        a.push("--params-file".into());
        a.push(f.display().to_string());
    }
    for (k, v) in overrides {
        a.push("-p".into());
        a.push(format!("{k}:={v}"));
    }
    a
}

struct Outcome {
    dds_rms_m: f64,
    /// feed_sim replaying the run's own command timing (`--delay-trace`).
    replay_rms_m: f64,
    /// feed_sim with command_delay_s = the median latency, and = its p99.
    sim_rms_m: f64,
    sim_rms_p99_m: f64,
    latency_p50_s: f64,
    latency_p99_s: f64,
    disturbed: Option<String>,
}

/// RMS of r − y over the last WINDOW_S of feed_sim's run with `command_delay_s` [m], or
/// replaying a run's `delay_trace`: from the sample its first command answered, for as long as
/// it goes, so that the window covers the DDS run's last periods.
fn sim_rms(controller_params: Option<&PathBuf>, command_delay_s: f64, delay_trace: Option<&PathBuf>) -> f64 {
    let duration_s = delay_trace.map_or(DURATION_S, |path| {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let trace: feed_plant_sim::command_timing::CommandTiming = serde_json::from_str(&text).unwrap();
        trace.from_first_answer().1.len() as f64 * trace.period_s
    });
    assert!(duration_s > WINDOW_S, "the replayed run is {duration_s} s long");
    let sim_args = feed_sim::SimArgs {
        params_files: controller_params.into_iter().cloned().collect(),
        sets: vec![format!("feed_plant_sim.command_delay_s={command_delay_s}")],
        reference_yaml: Some(rig::PAPER_SINE_YAML.to_string()),
        duration_s: Some(duration_s),
        delay_trace: delay_trace.cloned(),
        ..feed_sim::SimArgs::default()
    };
    let setup = feed_sim::SimSetup::from_args(&sim_args).unwrap_or_else(|e| panic!("feed_sim setup: {e}"));
    let (mut sq, mut n) = (0.0f64, 0usize);
    feed_sim::run(&setup, |r| {
        if feed_sim::stamp_seconds(r.stamp_ns) >= duration_s - WINDOW_S - 1e-9 {
            sq += r.output.tracking_error_m * r.output.tracking_error_m;
            n += 1;
        }
    })
    .expect("feed_sim run");
    (sq / n as f64).sqrt()
}

async fn run(label: &str, controller_params: Option<PathBuf>) -> Outcome {
    let dir = scratch_dir(&format!("realtime_with_delay_{label}"));
    let mut peer = Peer::new(DOMAIN, &format!("realtime_delay_recorder_{label}"));
    let mut controller_overrides = rig::PAPER_SINE_PARAMS.to_vec();
    controller_overrides.extend_from_slice(ONE_CPU);
    let exe = bins::require("feed_controller");
    let mut controller =
        NodeProcess::start_with_env(&exe, "feed_controller", DOMAIN, &args(controller_params.as_ref(), &controller_overrides), &dir, ENV);
    let states = peer
        .record::<ControllerState>(&CONTROLLER_STATE.absolute(), &feed_ros::qos::reliable_depth(20_000), 1)
        .await
        .unwrap_or_else(|e| panic!("{label}: {e}\n{}", controller.log_tail(30)));
    let stats_path = dir.join("plant_stats.json");
    let trace_path = dir.join("delay_trace.json");
    let (stats_arg, duration) = (stats_path.display().to_string(), DURATION_S.to_string());
    let trace_arg = trace_path.display().to_string();
    let mut plant_overrides = vec![
        ("mode", "realtime"),
        ("rate_hz", "1000.0"),
        ("duration_s", duration.as_str()),
        ("stats_file", stats_arg.as_str()),
        ("delay_trace_file", trace_arg.as_str()),
        ("spin_s", "0.0001"),
    ];
    plant_overrides.extend_from_slice(ONE_CPU);
    let mut plant =
        NodeProcess::start_with_env(&bins::require("feed_plant_sim"), "feed_plant_sim", DOMAIN, &args(None, &plant_overrides), &dir, ENV);
    let status = plant
        .wait_exit(Duration::from_secs_f64(DURATION_S + 60.0))
        .unwrap_or_else(|e| panic!("{label}: {e}\n{}", controller.log_tail(30)));
    assert!(status.success(), "{label}: feed_plant_sim exited with {status}\n{}", plant.log_tail(30));
    controller.assert_running();
    let _ = states
        .wait_until("states near the end of the run", Duration::from_secs(2), |v| v.len() as f64 >= (DURATION_S - 0.5) * 1000.0)
        .await;
    let got: Vec<ControllerState> = states.messages().into_iter().filter(|s| !s.measurement_timed_out).collect();
    assert!(got.len() as f64 >= (DURATION_S - 1.0) * 1000.0, "{label}: only {} controller states", got.len());
    let last_stamp = got.iter().map(|s| s.header.stamp.to_secs_f64()).fold(f64::NEG_INFINITY, f64::max);
    let window: Vec<&ControllerState> = got.iter().filter(|s| s.header.stamp.to_secs_f64() > last_stamp - WINDOW_S).collect();
    assert!(window.len() >= 1800, "{label}: only {} states in the last {WINDOW_S} s", window.len());
    let dds_rms_m = (window.iter().map(|s| s.tracking_error * s.tracking_error).sum::<f64>() / window.len() as f64).sqrt();

    let stats = feed_system_tests::stats::PlantStats::read(&stats_path).unwrap();
    let latency = stats.latency_s.unwrap_or_else(|| panic!("{label}: the plant measured no latency"));
    // Disturbed: more than 0.5 % of the cycles missed, or a latency tail beyond half a period
    // (the loop then ran with a delay other than its median for a noticeable share of samples).
    let missed_share = stats.missed_cycles as f64 / stats.cycles.max(1) as f64;
    let disturbed = (missed_share > 0.005 || latency.p99 > 0.5e-3).then(|| {
        format!("{} of {} cycles missed, latency p50 {:.0} µs p99 {:.0} µs", stats.missed_cycles, stats.cycles, latency.p50 * 1e6, latency.p99 * 1e6)
    });

    // feed_sim's command_delay_s must stay below one period (1 ms here); a loop whose latency
    // reaches it was disturbed anyway (above: p99 beyond half a period), and is judged loosely.
    let below_period = |d: f64| d.min(0.9e-3);
    let sim_rms_m = sim_rms(controller_params.as_ref(), below_period(latency.p50), None);
    let sim_rms_p99_m = sim_rms(controller_params.as_ref(), below_period(latency.p99), None);
    let replay_rms_m = sim_rms(controller_params.as_ref(), 0.0, Some(&trace_path));
    Outcome { dds_rms_m, replay_rms_m, sim_rms_m, sim_rms_p99_m, latency_p50_s: latency.p50, latency_p99_s: latency.p99, disturbed }
}

/// Within 10 % of feed_sim at the median latency. Where the loop's error is a few µm
/// (precision.yaml: 2–3 µm RMS, the encoder's 1 µm steps and the latency's spread from sample to
/// sample as large as its median), feed_sim's figure moves by a third between runs whose median
/// latency differs by 10 µs, and measured runs came out 1.1–1.5× feed_sim at the median and
/// 0.9–1.1× at the p99; there the DDS RMS must lie within [0.5×, 2×] of the band feed_sim gives
/// between the two: still three orders of magnitude below the paper's 3.95 mm, and a delay the plant
/// did not apply, or one applied twice, falls outside.
///
/// Replaying the run's own command timing (`delay_trace_file`, `feed_sim --delay-trace`) does
/// not bring precision.yaml closer (measured 0.80–1.19): its µm are chaotic. The loop is the same
/// in both for the first samples (positions equal to the µm), then the encoder's 1 µm steps
/// amplify differences of 0.1 µm (the node's reference is computed at epoch-based stamps, whose
/// f64 seconds resolve 0.24 µs) into different trajectories with the same statistics. So at that
/// level one run can only be compared within a band, never to 10 %.
///
/// A disturbed run is judged within a factor of two; for precision.yaml, whose extended-state
/// observer bridges a missed plant period by prediction alone (issue 13: 60 missed periods of
/// 6,000 took its RMS from 2 µm to 88 µm in one run), within `disturbed_ceiling_m` instead when
/// that is larger: still far below the paper's design, which a broken loop is not.
fn judge(label: &str, o: &Outcome, band: bool, disturbed_ceiling_m: f64) {
    let ratio = o.dds_rms_m / o.sim_rms_m;
    let replay_ratio = o.dds_rms_m / o.replay_rms_m;
    eprintln!(
        "{label}: RMS r − y over the last {WINDOW_S} s: DDS {:.4} mm; feed_sim with command_delay_s = median latency {:.0} µs: {:.4} mm \
         (ratio {ratio:.3}), = p99 {:.0} µs: {:.4} mm; replaying the run's command timing: {:.4} mm (ratio {:.3}){}",
        o.dds_rms_m * 1e3,
        o.latency_p50_s * 1e6,
        o.sim_rms_m * 1e3,
        o.latency_p99_s * 1e6,
        o.sim_rms_p99_m * 1e3,
        o.replay_rms_m * 1e3,
        replay_ratio,
        o.disturbed.as_ref().map_or(String::new(), |d| format!("; DISTURBED run ({d}): judged within a factor of two only")),
    );
    if !band {
        // The paper's design is not chaotic at its mm of error: replaying the run's own command
        // timing (late answers and missed periods included) reproduces its RMS, disturbed or not
        // (measured: 1.0000–1.0005).
        assert!((replay_ratio - 1.0).abs() <= 0.01, "{label}: DDS RMS {} m vs feed_sim replaying its timing {} m", o.dds_rms_m, o.replay_rms_m);
    }
    if o.disturbed.is_some() {
        assert!(
            ratio >= 0.5 && (ratio <= 2.0 || o.dds_rms_m <= disturbed_ceiling_m),
            "{label}: DDS RMS {} m vs feed_sim {} m (disturbed run; ceiling {} m)",
            o.dds_rms_m,
            o.sim_rms_m,
            disturbed_ceiling_m
        );
        return;
    }
    let (low, high, tolerance) = if band {
        (o.sim_rms_m.min(o.sim_rms_p99_m), o.sim_rms_m.max(o.sim_rms_p99_m), 2.0)
    } else {
        (o.sim_rms_m, o.sim_rms_m, 1.1)
    };
    assert!(
        o.dds_rms_m >= low / tolerance && o.dds_rms_m <= tolerance * high,
        "{label}: DDS RMS {} m vs feed_sim {} m (median latency) / {} m (p99): outside by more than ×{tolerance}",
        o.dds_rms_m,
        o.sim_rms_m,
        o.sim_rms_p99_m
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn realtime_with_the_measured_delay_tracks_like_feed_sim() {
    let paper = run("paper", None).await;
    judge("pole placement as in the paper", &paper, false, 0.0);
    let precision = run("precision", Some(precision_yaml())).await;
    judge("precision.yaml", &precision, true, paper.dds_rms_m / 20.0);
}
