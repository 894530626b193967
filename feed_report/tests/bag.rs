//! A Series from a bag written here with feed_bag: samples, segments, θ, latency, and the bin.

mod png_traces;

use std::path::{Path, PathBuf};
use std::process::Command;

use feed_bag::{BagOptions, BagWriter, QosProfile, TopicInfo};
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::{ControllerState, DriveCommand};
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Header;
use feed_msgs::{to_cdr, RosMessage};
use feed_report::bag::series_from_bag;
use feed_report::{Metrics, ReportError, Sample, Series};

const START_NS: i64 = 1_700_000_000_000_000_000;
const STEPS: i64 = 3000;
const LATENCY_NS: u64 = 150_000;

fn topic<T: RosMessage>(name: &str) -> TopicInfo {
    TopicInfo {
        name: name.to_owned(),
        type_name: T::TYPE_NAME.to_owned(),
        schema_text: T::schema_text(),
        type_hash: T::type_hash().to_owned(),
        qos: QosProfile::default(),
    }
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// 3 s at 1 kHz under `ns`: pole placement for 1 s, then MRAC with 6 θ; every command answers
/// its joint_states sample 150 µs later (except every 100th, whose measurement is not recorded).
fn state_at(k: i64) -> ControllerState {
    let t = k as f64 * 1e-3;
    let mrac = t >= 1.0;
    let reference = 0.05 * (4.0 * std::f64::consts::PI * t).sin();
    let position = reference - 0.004 * (4.0 * std::f64::consts::PI * t).cos();
    let reference_model_output = if mrac { position - 2e-4 * (-(t - 1.0) * 3.0).exp() } else { f64::NAN };
    ControllerState {
        header: Header { stamp: Time::from_nanos(START_NS + k * 1_000_000), frame_id: String::new() },
        controller: if mrac { "mrac" } else { "pole_placement" }.to_owned(),
        mrac_structure: "relative_degree_3".to_owned(),
        reference,
        position,
        tracking_error: reference - position,
        reference_model_output,
        model_error: position - reference_model_output,
        command: (12.0 * (4.0 * std::f64::consts::PI * t).cos()).clamp(-10.0, 10.0),
        theta: if mrac { (0..6).map(|i| i as f64 * t).collect() } else { Vec::new() },
        ..Default::default()
    }
}

fn write_bag(dir: &Path, ns: &str) {
    let mut writer = BagWriter::create(dir, BagOptions::default()).unwrap();
    let joint = writer.add_topic(topic::<JointState>(&format!("{ns}/feed/joint_states"))).unwrap();
    let command = writer.add_topic(topic::<DriveCommand>(&format!("{ns}/feed/command"))).unwrap();
    let state = writer.add_topic(topic::<ControllerState>(&format!("{ns}/feed/controller_state"))).unwrap();
    for k in 0..STEPS {
        let stamp = Time::from_nanos(START_NS + k * 1_000_000);
        let log_ns = (START_NS + k * 1_000_000) as u64 + 20_000;
        let s = state_at(k);
        if k % 100 != 99 {
            let js = JointState { header: Header { stamp, frame_id: String::new() }, name: vec!["feed_joint".into()], position: vec![s.position], ..Default::default() };
            writer.write(joint, log_ns, &to_cdr(&js)).unwrap();
        }
        let cmd = DriveCommand { header: Header { stamp, frame_id: String::new() }, voltage: s.command, ..Default::default() };
        writer.write(command, log_ns + LATENCY_NS, &to_cdr(&cmd)).unwrap();
        writer.write(state, log_ns + LATENCY_NS + 1_000, &to_cdr(&s)).unwrap();
    }
    writer.finish().unwrap();
}

#[test]
fn series_from_bag_has_samples_phases_theta_and_latency() {
    let dir = fresh_dir("bag_ns");
    write_bag(&dir, "/robot1");
    let run = series_from_bag(&dir, None, 10.0).unwrap();
    assert_eq!(run.state_topic, "/robot1/feed/controller_state");
    assert_eq!((run.controller.as_str(), run.mrac_structure.as_str()), ("mrac", "relative_degree_3"));
    let series = &run.series;
    assert_eq!(series.len(), STEPS as usize);
    assert_eq!(series.time_s()[0], 0.0);
    assert!((series.end_s().unwrap() - 2.999).abs() < 1e-12);
    assert_eq!(series.theta_count(), 6);
    assert!(series.theta(5).unwrap()[0].is_nan() && series.theta(5).unwrap()[2000] == 5.0 * 2.0);
    let names: Vec<_> = series.segments().iter().map(|s| (s.controller.as_str(), s.start_s)).collect();
    assert_eq!(names, vec![("pole_placement", 0.0), ("mrac", 1.0)]);
    assert_eq!((run.matched_commands, run.unmatched_commands), (2970, 30));
    let metrics = Metrics::compute(series, 2.0).unwrap();
    let latency = metrics.latency_s.unwrap();
    assert_eq!(latency.samples, 2970);
    assert!((latency.median_s - 150e-6).abs() < 1e-12 && (latency.max_s - 150e-6).abs() < 1e-12);
    assert!((metrics.tracking_error_m.peak_last_2s - 0.004).abs() < 1e-9);
    assert!(metrics.model_error_m.unwrap().last_above_1e_4_s > 1.2);
}

#[test]
fn metrics_from_the_bag_equal_metrics_from_the_same_columns_live() {
    let dir = fresh_dir("bag_live");
    write_bag(&dir, "");
    let from_bag = Metrics::compute(&series_from_bag(&dir, None, 10.0).unwrap().series, 2.0).unwrap();
    // The live side: the same states pushed directly, times computed as the bag reader does.
    let mut live = Series::with_capacity(STEPS as usize, 6, 10.0).unwrap();
    for k in 0..STEPS {
        let s = state_at(k);
        let time_s = (k * 1_000_000) as f64 * 1e-9;
        live.note_controller(time_s, &s.controller).unwrap();
        let mut sample = Sample::without_model(time_s, s.reference, s.position, s.command);
        sample.tracking_error_m = s.tracking_error;
        sample.model_error_m = s.model_error;
        sample.reference_model_m = s.reference_model_output;
        for (slot, v) in sample.theta.iter_mut().zip(&s.theta) {
            *slot = *v;
        }
        live.push(sample).unwrap();
    }
    let mut live_metrics = Metrics::compute(&live, 2.0).unwrap();
    live_metrics.latency_s = from_bag.latency_s; // latency only exists in the bag
    assert_eq!(serde_json::to_string(&live_metrics).unwrap(), serde_json::to_string(&from_bag).unwrap());
}

#[test]
fn states_received_out_of_order_or_twice_are_read_in_stamp_order_once() {
    let dir = fresh_dir("bag_reordered");
    let mut writer = BagWriter::create(&dir, BagOptions::default()).unwrap();
    let state = writer.add_topic(topic::<ControllerState>("/feed/controller_state")).unwrap();
    // A late-joining recorder: live samples 6..10 first, then the queued history 0..6, then a re-send.
    let order = [6, 7, 8, 9, 0, 1, 2, 3, 4, 5, 9];
    for (i, k) in order.into_iter().enumerate() {
        writer.write(state, START_NS as u64 + i as u64 * 1_000_000, &to_cdr(&state_at(k))).unwrap();
    }
    writer.finish().unwrap();
    let run = series_from_bag(&dir, None, 10.0).unwrap();
    assert_eq!(run.series.len(), 10);
    let expected: Vec<f64> = (0..10).map(|k| k as f64 * 1e-3).collect();
    for (t, e) in run.series.time_s().iter().zip(&expected) {
        assert!((t - e).abs() < 1e-12, "{t} vs {e}");
    }
}

#[test]
fn bag_without_controller_state_is_a_clear_error() {
    let dir = fresh_dir("bag_empty");
    let mut writer = BagWriter::create(&dir, BagOptions::default()).unwrap();
    let joint = writer.add_topic(topic::<JointState>("/feed/joint_states")).unwrap();
    writer.write(joint, 1, &to_cdr(&JointState::default())).unwrap();
    writer.finish().unwrap();
    let err = series_from_bag(&dir, None, 10.0).unwrap_err();
    assert!(matches!(err, ReportError::NoControllerState { .. }), "{err}");
    assert!(err.to_string().contains("/feed/joint_states"), "{err}");
}

#[test]
fn the_bin_prints_json_and_writes_plot_and_json_files() {
    let dir = fresh_dir("bag_bin");
    write_bag(&dir, "");
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let (plot, json) = (out.join("bag_bin.png"), out.join("bag_bin.json"));
    let output = Command::new(env!("CARGO_BIN_EXE_feed_report"))
        .arg(&dir)
        .args(["--plot", plot.to_str().unwrap(), "--json", json.to_str().unwrap(), "--window", "1.5"])
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let printed: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let written: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(printed, written);
    assert_eq!(printed["window_s"], 1.5);
    assert_eq!(printed["steps"], STEPS);
    assert!(printed["model_error_m"]["last_above_1e-4_s"].is_f64());
    assert!(String::from_utf8_lossy(&output.stderr).contains("mm"));
    // The plot shows the bag's run: y, r − y and u drawn across its 3 s, in their panels (of four: θ too).
    let image = png_traces::read_png(&plot);
    let (first, last, _) = png_traces::span(&image.trace(feed_report::plot::COLOR_POSITION, image.panel_rows(0, 4)));
    assert!(last - first > 1200, "y drawn over columns {first}..{last} only");
    for (what, color, panel) in [("r − y", feed_report::plot::COLOR_TRACKING_ERROR, 1), ("u", feed_report::plot::COLOR_COMMAND, 2)] {
        let (start, end, drawn) = png_traces::span(&image.trace(color, image.panel_rows(panel, 4)));
        assert!(start <= first + 2 && end + 2 >= last && drawn > (last - first) * 9 / 10, "{what} drawn over {start}..{end} ({drawn} columns)");
    }

    let missing = Command::new(env!("CARGO_BIN_EXE_feed_report")).arg(out.join("no-such-bag")).output().unwrap();
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no-such-bag"));
}

/// The bags under `bags/samples`, which bags/README.md tells users to read, decode with the
/// current messages: they had gone stale once, unnoticed, when `ControllerState` grew (remake
/// them with the `feed_sim` commands in bags/README.md when a message changes).
#[test]
fn the_sample_bags_read_with_the_current_messages() {
    for (name, controller) in [("pole_placement_sine", "pole_placement"), ("mrac_paper_sine", "mrac")] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bags/samples").join(name);
        let run = series_from_bag(&path, None, 10.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(run.series.len(), 20_000, "{name}");
        assert_eq!(run.controller, controller, "{name}");
        assert_eq!(run.matched_commands, 20_000, "{name}");
    }
}

/// A command recorded before `planned_voltage` existed (header and voltage only) still reads.
#[test]
fn a_command_without_a_plan_reads() {
    #[derive(serde::Serialize)]
    struct OldDriveCommand {
        header: Header,
        voltage: f64,
    }
    let old = to_cdr(&OldDriveCommand { header: Header { stamp: Time { sec: 3, nanosec: 4 }, frame_id: String::new() }, voltage: 1.0 });
    let header: Header = feed_msgs::from_cdr(&old).unwrap();
    assert_eq!(header.stamp, Time { sec: 3, nanosec: 4 });
    assert!(feed_msgs::from_cdr::<DriveCommand>(&old).is_err(), "the new layout needs the plan's length");
}
