//! Issue 11: the real-time DDS loop in the one-CPU setup (both nodes on CPU 1 under SCHED_FIFO 50,
//! the plant spinning the last 0.1 ms, discovery on LOCALHOST; see benches/dds_realtime.rs) tracks
//! like feed_sim. Replaying the run's own command timing, feed_sim is the run to the bit, for pole
//! placement as in the paper and with precision.yaml. With `command_delay_s` = the loop's median
//! latency measured in the same run, the RMS of r − y (over the last 2 s of 6 s; precision.yaml's
//! few µm over the last 20 s of 22 s) is within 10 % for the paper's design; precision.yaml's µm
//! also feel the latency's spread, which the exact replay includes and a constant delay does not
//! (see `judge`).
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
/// How long a run lasts, and over which last part of it the RMS is taken.
#[derive(Clone, Copy)]
struct Span {
    duration_s: f64,
    window_s: f64,
}

/// The paper's design: mm of lag, the same in every period; 2 s judge it exactly.
const PAPER_SPAN: Span = Span { duration_s: 6.0, window_s: 2.0 };

/// precision.yaml's few µm of RMS come from the four velocity reversals a second on the 2 Hz
/// sine, where friction acts and whose µm are chaotic (stick-slip under the encoder's 1 µm
/// steps: a µs more or less of delay is another trajectory with the same statistics). Over 2 s
/// one feed_sim run's RMS scatters by ±17 % with the delay's last µs (1.7–3.5 µm between 100 and
/// 140 µs), over 20 s by ±3.5 %.
const PRECISION_SPAN: Span = Span { duration_s: 22.0, window_s: 20.0 };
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
    span: Span,
    dds_rms_m: f64,
    /// feed_sim replaying the run's own command timing (`--delay-trace`), and where it first
    /// differs from the run in any bit of position, reference or command (of `compared` samples).
    replay_rms_m: f64,
    replay_mismatch: Option<String>,
    compared: usize,
    /// The replay with every answer's delay set to the median latency.
    replay_at_median_rms_m: f64,
    /// The plant's periods skipped after a stall (a replay's timeline then slips).
    skipped_cycles: u64,
    /// feed_sim with command_delay_s = the median latency, and = its p99.
    sim_rms_m: f64,
    sim_rms_p99_m: f64,
    latency_p50_s: f64,
    latency_p99_s: f64,
    disturbed: Option<String>,
}

/// A real-time run's command timing (`delay_trace_file`), to replay from the controller's first
/// sample: its first answers may have gone out before the drive's subscription matched.
struct Replay {
    trace: PathBuf,
    from_ns: i64,
}

/// What the loop showed at one sample: the measured position, the reference and the command
/// (a DDS run's ControllerState, a feed_sim cycle's output).
type Seen = [f64; 3];

/// RMS of r − y over the last `span.window_s` of feed_sim's run with `command_delay_s` [m], or
/// replaying a run's command timing: from the controller's first sample, for as long as the
/// trace goes, so that the window covers the DDS run's last periods. With a replay, also what
/// each answered sample showed, by its time since the first one [ns].
fn sim_rms(controller_params: Option<&PathBuf>, span: Span, command_delay_s: f64, replay: Option<&Replay>) -> (f64, Vec<(i64, Seen)>) {
    let duration_s = replay.map_or(span.duration_s, |Replay { trace: path, from_ns }| {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let trace: feed_plant_sim::command_timing::CommandTiming = serde_json::from_str(&text).unwrap();
        trace.from_stamp(*from_ns).expect("the controller's first sample is one of the trace's periods").1.len() as f64 * trace.period_s
    });
    assert!(duration_s > span.window_s, "the replayed run is {duration_s} s long");
    let sim_args = feed_sim::SimArgs {
        params_files: controller_params.into_iter().cloned().collect(),
        sets: vec![format!("feed_plant_sim.command_delay_s={command_delay_s}")],
        reference_yaml: Some(rig::PAPER_SINE_YAML.to_string()),
        duration_s: Some(duration_s),
        delay_trace: replay.map(|r| r.trace.clone()),
        delay_trace_from_ns: replay.map(|r| r.from_ns),
        ..feed_sim::SimArgs::default()
    };
    let setup = feed_sim::SimSetup::from_args(&sim_args).unwrap_or_else(|e| panic!("feed_sim setup: {e}"));
    let (mut sq, mut n, mut seen) = (0.0f64, 0usize, Vec::new());
    feed_sim::run(&setup, |r| {
        if !r.answered {
            return;
        }
        if replay.is_some() {
            seen.push((r.stamp_ns, [r.measured_m, r.output.reference_m, r.output.command_v]));
        }
        if feed_sim::stamp_seconds(r.stamp_ns) >= duration_s - span.window_s - 1e-9 {
            sq += r.output.tracking_error_m * r.output.tracking_error_m;
            n += 1;
        }
    })
    .expect("feed_sim run");
    ((sq / n as f64).sqrt(), seen)
}

/// feed_sim's RMS at `command_delay_s`, pooled over nine runs 1 µs apart around it: a measured
/// median is no finer than that, and where the error is chaotic (precision.yaml) one run's RMS
/// scatters with the delay's last µs; nine bring the estimate's own scatter to about 1 %.
fn sim_rms_around(controller_params: Option<&PathBuf>, span: Span, command_delay_s: f64) -> f64 {
    let squares: Vec<f64> = (-4..=4)
        .map(|k| sim_rms(controller_params, span, (command_delay_s + k as f64 * 1e-6).max(0.0), None).0.powi(2))
        .collect();
    (squares.iter().sum::<f64>() / squares.len() as f64).sqrt()
}

async fn run(label: &str, controller_params: Option<PathBuf>, span: Span) -> Outcome {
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
    let (stats_arg, duration) = (stats_path.display().to_string(), span.duration_s.to_string());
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
        .wait_exit(Duration::from_secs_f64(span.duration_s + 60.0))
        .unwrap_or_else(|e| panic!("{label}: {e}\n{}", controller.log_tail(30)));
    assert!(status.success(), "{label}: feed_plant_sim exited with {status}\n{}", plant.log_tail(30));
    controller.assert_running();
    let _ = states
        .wait_until("states near the end of the run", Duration::from_secs(2), |v| v.len() as f64 >= (span.duration_s - 0.5) * 1000.0)
        .await;
    let all = states.messages();
    let first_sample_ns = all.first().map(|s| s.header.stamp.to_nanos()).unwrap_or_else(|| panic!("{label}: no controller state"));
    let answered_ns: Vec<i64> = all.iter().filter(|s| !s.measurement_timed_out).map(|s| s.header.stamp.to_nanos()).collect();
    let got: Vec<ControllerState> = all.into_iter().filter(|s| !s.measurement_timed_out).collect();
    assert!(got.len() as f64 >= (span.duration_s - 1.0) * 1000.0, "{label}: only {} controller states", got.len());
    let last_stamp = got.iter().map(|s| s.header.stamp.to_secs_f64()).fold(f64::NEG_INFINITY, f64::max);
    let window: Vec<&ControllerState> = got.iter().filter(|s| s.header.stamp.to_secs_f64() > last_stamp - span.window_s).collect();
    assert!(window.len() as f64 >= 0.9 * span.window_s * 1000.0, "{label}: only {} states in the last {} s", window.len(), span.window_s);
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
    let sim_rms_m = sim_rms_around(controller_params.as_ref(), span, below_period(latency.p50));
    let sim_rms_p99_m = sim_rms_around(controller_params.as_ref(), span, below_period(latency.p99));
    // Which samples the controller ran on, from its own states: the drive's best-effort
    // subscription keeps the newest command of a burst only, so to the plant a dropped answer
    // looks like none.
    let mut trace: feed_plant_sim::command_timing::CommandTiming =
        serde_json::from_str(&std::fs::read_to_string(&trace_path).unwrap()).unwrap();
    trace.mark_unanswered(&answered_ns);
    let controller_trace = dir.join("delay_trace_as_answered.json");
    std::fs::write(&controller_trace, serde_json::to_string(&trace).unwrap()).unwrap();
    let replay = Replay { trace: controller_trace, from_ns: first_sample_ns };
    let (replay_rms_m, replayed) = sim_rms(controller_params.as_ref(), span, 0.0, Some(&replay));
    // The same periods, late answers, plans and unanswered samples, every answer's delay the
    // median: what is left between this and the run is the latency's spread (said, not judged).
    for p in trace.periods.iter_mut().filter(|p| p.lag >= 0 && p.delay_s > 0.0) {
        p.delay_s = latency.p50.min(0.9e-3);
    }
    let median_trace = dir.join("delay_trace_at_the_median.json");
    std::fs::write(&median_trace, serde_json::to_string(&trace).unwrap()).unwrap();
    let at_the_median = Replay { trace: median_trace, from_ns: first_sample_ns };
    let replay_at_median_rms_m = sim_rms(controller_params.as_ref(), span, 0.0, Some(&at_the_median)).0;
    let dds: Vec<(i64, Seen)> = got.iter().map(|s| (s.header.stamp.to_nanos() - first_sample_ns, [s.position, s.reference, s.command])).collect();
    let replay_mismatch = first_mismatch(&dds, &replayed);
    Outcome {
        span,
        dds_rms_m,
        replay_rms_m,
        replay_at_median_rms_m,
        compared: dds.len().min(replayed.len()),
        replay_mismatch,
        skipped_cycles: stats.skipped_cycles,
        sim_rms_m,
        sim_rms_p99_m,
        latency_p50_s: latency.p50,
        latency_p99_s: latency.p99,
        disturbed,
    }
}

/// The first sample both saw where a DDS run and its replay differ in any bit, and how.
fn first_mismatch(dds: &[(i64, Seen)], replayed: &[(i64, Seen)]) -> Option<String> {
    let sim: std::collections::HashMap<i64, Seen> = replayed.iter().copied().collect();
    let missing = dds.iter().filter(|(t, _)| !sim.contains_key(t)).count();
    // The run's last sample may come after the trace's last period.
    if missing > 1 {
        return Some(format!("{missing} of the run's {} samples not in the replay", dds.len()));
    }
    dds.iter().find_map(|(t, d)| {
        let s = sim.get(t)?;
        (d.map(f64::to_bits) != s.map(f64::to_bits)).then(|| format!("at {:.3} s: DDS [y, r, u] = {d:?}, replay {s:?}", *t as f64 * 1e-9))
    })
}

/// First, feed_sim replaying the run's own command timing (`delay_trace_file`, `feed_sim
/// --delay-trace`, from the controller's first sample, skipping the samples it never answered)
/// is the run: every bit of position, reference and command at every sample, for both designs,
/// disturbed or not. (Unless the plant skipped periods after a stall: the replay's timeline then
/// slips, and is not judged.) That holds since the node counts its times from its first sample
/// in whole ns (`sample_gate::Timeline`): on epoch-based f64 seconds, 0.24 µs apart, the two
/// parted within the first second and precision.yaml's replay came out 0.80–1.19× the run.
///
/// Then, within 10 % of feed_sim at the median latency. For precision.yaml that is not what the
/// loop does, and the exact replay shows why: its 3 µm feel the latency's spread (p50 ≈ 0.2 ms,
/// p99 ≈ 0.5 ms here) and the odd missed period, which a constant delay does not have; measured
/// 1.18–1.45× feed_sim at the median (over 20 s, feed_sim pooled over nine delays 1 µs apart; at
/// the p99 feed_sim gives 1.7–100× the run, the delay being past what the design tolerates).
/// There the run's RMS must lie within [0.5×, 2×] of the band between the two: still three
/// orders of magnitude below the paper's 3.95 mm, and a delay the plant did not apply, or one
/// applied twice, falls outside.
///
/// A disturbed run is judged within a factor of two; for precision.yaml, whose extended-state
/// observer bridges a missed plant period by prediction alone (issue 13: 60 missed periods of
/// 6,000 took its RMS from 2 µm to 88 µm in one run), within `disturbed_ceiling_m` instead when
/// that is larger: still far below the paper's design, which a broken loop is not.
fn judge(label: &str, o: &Outcome, band: bool, disturbed_ceiling_m: f64) {
    let ratio = o.dds_rms_m / o.sim_rms_m;
    let replay_ratio = o.dds_rms_m / o.replay_rms_m;
    eprintln!(
        "{label}: RMS r − y over the last {} s: DDS {:.4} mm; feed_sim with command_delay_s = median latency {:.0} µs: {:.4} mm \
         (ratio {ratio:.3}), = p99 {:.0} µs: {:.4} mm; replaying the run's command timing: {:.4} mm (ratio {:.3}), \
         the same with every delay the median: {:.4} mm{}",
        o.span.window_s,
        o.dds_rms_m * 1e3,
        o.latency_p50_s * 1e6,
        o.sim_rms_m * 1e3,
        o.latency_p99_s * 1e6,
        o.sim_rms_p99_m * 1e3,
        o.replay_rms_m * 1e3,
        replay_ratio,
        o.replay_at_median_rms_m * 1e3,
        o.disturbed.as_ref().map_or(String::new(), |d| format!("; DISTURBED run ({d}): judged within a factor of two only")),
    );
    if o.skipped_cycles == 0 {
        assert!(o.compared as f64 >= (o.span.duration_s - 1.0) * 1000.0, "{label}: only {} samples compared with the replay", o.compared);
        if let Some(m) = &o.replay_mismatch {
            panic!("{label}: feed_sim replaying the run's command timing is not the run: {m}");
        }
        eprintln!("{label}: feed_sim replaying the run's command timing equals it to the bit at all {} samples", o.compared);
    } else {
        eprintln!("{label}: the plant skipped {} periods after a stall: the replay is not compared", o.skipped_cycles);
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
    let paper = run("paper", None, PAPER_SPAN).await;
    judge("pole placement as in the paper", &paper, false, 0.0);
    let precision = run("precision", Some(precision_yaml()), PRECISION_SPAN).await;
    judge("precision.yaml", &precision, true, paper.dds_rms_m / 20.0);
}
