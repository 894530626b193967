//! Writes a small bag whose every value follows a formula, for the Python reader tests
//! (tests/bag/test_readers.py computes the same formulas and compares).
//!
//! usage: write_sample_bag OUT_DIR [--rounds N] [--split-bytes N] [--kill]
//!
//! Topics: /feed/joint_states (sensor_msgs/JointState, every round), /feed/command
//! (feed_msgs/DriveCommand, every 2nd), /feed/setpoint (std_msgs/Float64, every 4th) and
//! /test/sample (feed_test/msg/Sample, every 10th; a type known only by the schema text below,
//! written with the raw API). Round i is at T0 + i ms. `--kill` ends like a SIGKILL: no
//! summary, no metadata.yaml, the open chunk lost.
use feed_bag::{BagOptions, BagWriter, QosProfile, TopicInfo};
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::DriveCommand;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::{Float64, Header};
use std::path::PathBuf;
use std::process::ExitCode;

const T0: u64 = 1_700_000_000_000_000_000;

/// The custom type with a dependency, in rosbag2's schema layout.
const SAMPLE_SCHEMA: &str = "builtin_interfaces/Time stamp\nfloat64[] values\nstring label\n\
================================================================================\n\
MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// Hand-written little-endian CDR of `feed_test/msg/Sample`; alignment counts from the end of
/// the 4-byte encapsulation header.
fn sample_cdr(stamp: Time, values: &[f64], label: &str) -> Vec<u8> {
    let mut v = vec![0u8, 1, 0, 0];
    let align = |v: &mut Vec<u8>, n: usize| {
        while (v.len() - 4) % n != 0 {
            v.push(0);
        }
    };
    v.extend_from_slice(&stamp.sec.to_le_bytes());
    v.extend_from_slice(&stamp.nanosec.to_le_bytes());
    v.extend_from_slice(&(values.len() as u32).to_le_bytes());
    if !values.is_empty() {
        align(&mut v, 8);
    }
    for x in values {
        v.extend_from_slice(&x.to_le_bytes());
    }
    align(&mut v, 4);
    v.extend_from_slice(&(label.len() as u32 + 1).to_le_bytes());
    v.extend_from_slice(label.as_bytes());
    v.push(0);
    v
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut out: Option<PathBuf> = None;
    let (mut rounds, mut split, mut kill) = (200u64, None, false);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--rounds" => rounds = args.next().and_then(|s| s.parse().ok()).ok_or("--rounds N")?,
            "--split-bytes" => split = Some(args.next().and_then(|s| s.parse().ok()).ok_or("--split-bytes N")?),
            "--kill" => kill = true,
            s if !s.starts_with('-') && out.is_none() => out = Some(PathBuf::from(s)),
            s => return Err(format!("unknown argument {s}")),
        }
    }
    let out = out.ok_or("usage: write_sample_bag OUT_DIR [--rounds N] [--split-bytes N] [--kill]")?;
    let opts = BagOptions {
        chunk_max_duration: std::time::Duration::from_millis(50),
        chunk_size: if split.is_some() { 4096 } else { 1 << 20 },
        split_max_bytes: split,
        ..Default::default()
    };
    let mut w = BagWriter::create(&out, opts).map_err(|e| e.to_string())?;
    let e = |e: feed_bag::BagError| e.to_string();
    let qos = QosProfile::default();
    let joints = w.add_topic_for::<JointState>("/feed/joint_states", qos).map_err(e)?;
    let command = w.add_topic_for::<DriveCommand>("/feed/command", qos).map_err(e)?;
    let setpoint = w.add_topic_for::<Float64>("/feed/setpoint", qos).map_err(e)?;
    let sample = w
        .add_topic(TopicInfo {
            name: "/test/sample".into(),
            type_name: "feed_test/msg/Sample".into(),
            schema_text: SAMPLE_SCHEMA.into(),
            type_hash: String::new(),
            qos,
        })
        .map_err(e)?;
    for i in 0..rounds {
        let t = T0 + i * 1_000_000;
        let stamp = Time::from_nanos(t as i64);
        let js = JointState {
            header: Header { stamp, frame_id: String::new() },
            name: vec!["feed_joint".into()],
            position: vec![i as f64 * 1e-4],
            velocity: vec![i as f64 * 0.5],
            effort: vec![],
        };
        w.write_msg(joints, t, &js).map_err(e)?;
        if i % 2 == 0 {
            let c = DriveCommand { header: Header { stamp, frame_id: "feed".into() }, voltage: 0.05 * i as f64 - 3.0, ..Default::default() };
            w.write_msg(command, t, &c).map_err(e)?;
        }
        if i % 4 == 0 {
            w.write_msg(setpoint, t, &Float64 { data: 0.001 * i as f64 }).map_err(e)?;
        }
        if i % 10 == 0 {
            let cdr = sample_cdr(stamp, &[i as f64, i as f64 + 0.5], &format!("s{i}"));
            w.write(sample, t, &cdr).map_err(e)?;
        }
    }
    if kill {
        std::mem::forget(w);
        return Ok(());
    }
    let meta = w.finish().map_err(e)?;
    println!("{} messages in {} file(s) at {}", meta.message_count, meta.files.len(), out.display());
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("write_sample_bag: {e}");
            ExitCode::FAILURE
        }
    }
}
