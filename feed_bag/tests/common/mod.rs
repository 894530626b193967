//! Shared fixtures: fresh directories and a few topics with known content.
#![allow(dead_code)]
use feed_bag::{BagOptions, BagWriter, QosProfile, TopicId, TopicInfo};
use feed_msgs::msg::DriveCommand;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Float64;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh path (not created) under the target's tmp dir, unique per call.
pub fn fresh(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("feed_bag-{}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed)));
    std::fs::create_dir_all(&base).unwrap();
    base.join(name)
}

/// A custom type given only by its schema text, written with the raw API.
pub const CUSTOM_TYPE: &str = "feed_test/msg/Pair";
pub const CUSTOM_SCHEMA: &str = "int32 a\nfloat64 b\n";

pub fn custom_topic() -> TopicInfo {
    TopicInfo {
        name: "/test/pair".into(),
        type_name: CUSTOM_TYPE.into(),
        schema_text: CUSTOM_SCHEMA.into(),
        type_hash: String::new(),
        qos: QosProfile::default(),
    }
}

/// CDR of `Pair { a, b }`: header, int32, 4 bytes padding to align the float64 to 8.
pub fn custom_cdr(a: i32, b: f64) -> Vec<u8> {
    let mut v = vec![0, 1, 0, 0];
    v.extend_from_slice(&a.to_le_bytes());
    v.extend_from_slice(&[0; 4]);
    v.extend_from_slice(&b.to_le_bytes());
    v
}

pub struct Topics {
    pub joints: TopicId,
    pub setpoint: TopicId,
    pub command: TopicId,
    pub pair: TopicId,
}

pub fn add_topics(w: &mut BagWriter) -> Topics {
    Topics {
        joints: w.add_topic_for::<JointState>("/feed/joint_states", QosProfile::default()).unwrap(),
        setpoint: w.add_topic_for::<Float64>("/feed/setpoint", QosProfile::default()).unwrap(),
        command: w.add_topic_for::<DriveCommand>("/feed/command", QosProfile::default()).unwrap(),
        pair: w.add_topic(custom_topic()).unwrap(),
    }
}

pub fn joint_state(i: u64) -> JointState {
    let mut m = JointState { name: vec!["feed_joint".into()], position: vec![i as f64 * 1e-5], ..Default::default() };
    m.header.stamp.sec = (i / 1000) as i32;
    m.header.stamp.nanosec = ((i % 1000) * 1_000_000) as u32;
    m
}

/// Writes `n` rounds, 1 ms apart from `t0`: every round a joint state, every 2nd a command,
/// every 5th a setpoint, every 10th a pair. Returns the message count.
pub fn write_rounds(w: &mut BagWriter, t: &Topics, t0: u64, n: u64) -> u64 {
    let mut count = 0;
    for i in 0..n {
        let time = t0 + i * 1_000_000;
        w.write_msg(t.joints, time, &joint_state(i)).unwrap();
        count += 1;
        if i % 2 == 0 {
            w.write_msg(t.command, time, &DriveCommand { voltage: i as f64 * 0.01, ..Default::default() }).unwrap();
            count += 1;
        }
        if i % 5 == 0 {
            w.write_msg(t.setpoint, time, &Float64 { data: i as f64 }).unwrap();
            count += 1;
        }
        if i % 10 == 0 {
            w.write(t.pair, time, &custom_cdr(i as i32, -(i as f64))).unwrap();
            count += 1;
        }
    }
    count
}

pub fn small_chunks() -> BagOptions {
    BagOptions { chunk_max_duration: std::time::Duration::from_millis(100), ..Default::default() }
}
