//! Write several topics, read them back: topics, order, bytes and decoded values.
mod common;
use common::*;
use feed_bag::{BagError, BagOptions, BagReader, BagWriter, QosProfile, TopicInfo};
use feed_msgs::msg::DriveCommand;
use feed_msgs::sensor_msgs::JointState;
use feed_msgs::std_msgs::Float64;
use feed_msgs::RosMessage;

#[test]
fn round_trip_several_topics() {
    let dir = fresh("rt");
    let mut w = BagWriter::create(&dir, small_chunks()).unwrap();
    let t = add_topics(&mut w);
    let n = write_rounds(&mut w, &t, 1_700_000_000_000_000_000, 1000);
    let meta = w.finish().unwrap();
    assert_eq!(meta.message_count, n);

    assert!(dir.join("rt_0.mcap").is_file());
    assert!(dir.join("metadata.yaml").is_file());
    let r = BagReader::open(&dir).unwrap();
    assert!(!r.needs_repair());
    assert_eq!(r.message_count(), n);
    let names: Vec<&str> = r.topics().iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["/feed/joint_states", "/feed/setpoint", "/feed/command", "/test/pair"]);
    let js = &r.topics()[0];
    assert_eq!(js.type_name, "sensor_msgs/msg/JointState");
    assert_eq!(js.schema_encoding, "ros2msg");
    assert_eq!(js.schema_text, JointState::schema_text());
    assert_eq!(js.type_hash, JointState::type_hash());
    assert_eq!(js.qos, vec![QosProfile::default()]);
    assert_eq!(js.message_count, 1000);
    assert_eq!(r.topics()[3].schema_text, CUSTOM_SCHEMA);
    assert_eq!(r.topics()[3].message_count, 100);

    let msgs: Vec<_> = r.messages().unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(msgs.len() as u64, n);
    assert!(msgs.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    let joints: Vec<JointState> =
        msgs.iter().filter(|m| &*m.topic == "/feed/joint_states").map(|m| m.decode().unwrap()).collect();
    assert_eq!(joints.len(), 1000);
    for (i, j) in joints.iter().enumerate() {
        assert_eq!(*j, joint_state(i as u64));
    }
    let cmds: Vec<DriveCommand> =
        msgs.iter().filter(|m| &*m.topic == "/feed/command").map(|m| m.decode().unwrap()).collect();
    assert_eq!(cmds[7].voltage, 14.0 * 0.01);
    let sp: Vec<Float64> = msgs.iter().filter(|m| &*m.topic == "/feed/setpoint").map(|m| m.decode().unwrap()).collect();
    assert_eq!(sp[3].data, 15.0);
    let pairs: Vec<&Vec<u8>> = msgs.iter().filter(|m| &*m.topic == "/test/pair").map(|m| &m.data).collect();
    assert_eq!(*pairs[4], custom_cdr(40, -40.0));
    // Decoding with the wrong type is a typed error, not garbage.
    let first_pair = msgs.iter().find(|m| &*m.topic == "/test/pair").unwrap();
    assert!(matches!(first_pair.decode::<Float64>(), Err(BagError::TypeMismatch { .. })));

    // The bare file reads the same.
    let bare = BagReader::open(&dir.join("rt_0.mcap")).unwrap();
    assert_eq!(bare.topics(), r.topics());
    let bare_msgs: Vec<_> = bare.messages().unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(bare_msgs, msgs);
}

#[test]
fn intact_files_are_read_in_log_time_order() {
    let dir = fresh("order");
    let mut w = BagWriter::create(&dir, BagOptions::default()).unwrap();
    let t = w.add_topic_for::<Float64>("/x", QosProfile::default()).unwrap();
    for time in [5u64, 1, 4, 2, 3] {
        w.write_msg(t, time, &Float64 { data: time as f64 }).unwrap();
    }
    w.finish().unwrap();
    let times: Vec<u64> = BagReader::open(&dir).unwrap().messages().unwrap().map(|m| m.unwrap().log_time_ns).collect();
    assert_eq!(times, [1, 2, 3, 4, 5]);
}

#[test]
fn refuses_to_overwrite_a_bag() {
    let dir = fresh("once");
    BagWriter::create(&dir, BagOptions::default()).unwrap().finish().unwrap();
    let before = std::fs::read(dir.join("once_0.mcap")).unwrap();
    let err = BagWriter::create(&dir, BagOptions::default()).err().expect("must refuse");
    assert!(matches!(err, BagError::AlreadyExists { .. }), "{err}");
    assert!(err.to_string().contains("refusing to overwrite"));
    assert_eq!(std::fs::read(dir.join("once_0.mcap")).unwrap(), before);
    // An existing empty directory is fine.
    let empty = fresh("empty");
    std::fs::create_dir(&empty).unwrap();
    BagWriter::create(&empty, BagOptions::default()).unwrap().finish().unwrap();
}

#[test]
fn bad_input_is_rejected_and_writes_nothing() {
    let dir = fresh("bad");
    let mut w = BagWriter::create(&dir, BagOptions::default()).unwrap();
    let bad_name = TopicInfo { name: "no_slash".into(), ..custom_topic() };
    assert!(matches!(w.add_topic(bad_name), Err(BagError::InvalidTopic { .. })));
    let bad_type = TopicInfo { type_name: "Pair".into(), ..custom_topic() };
    assert!(matches!(w.add_topic(bad_type), Err(BagError::InvalidTopic { .. })));
    let t = w.add_topic(custom_topic()).unwrap();
    assert_eq!(w.add_topic(custom_topic()).unwrap(), t, "same topic twice is the same id");
    let other = TopicInfo { schema_text: "int64 a\n".into(), ..custom_topic() };
    assert!(matches!(w.add_topic(other), Err(BagError::ConflictingTopic { .. })));
    assert!(matches!(w.write(t, 1, &[1, 2]), Err(BagError::NotCdr { .. })));
    assert!(matches!(w.write(t, 1, &[1, 0, 0, 0, 5]), Err(BagError::NotCdr { .. })));
    let js = w.add_topic_for::<JointState>("/j", QosProfile::default()).unwrap();
    assert!(matches!(w.write_msg(js, 1, &Float64 { data: 1.0 }), Err(BagError::TypeMismatch { .. })));
    assert_eq!(w.message_count(), 0);
    let meta = w.finish().unwrap();
    assert_eq!(meta.message_count, 0);
    assert_eq!(BagReader::open(&dir).unwrap().messages().unwrap().count(), 0);
    assert!(matches!(
        BagWriter::create(&fresh("o"), BagOptions { chunk_size: 0, ..Default::default() }),
        Err(BagError::BadOptions { .. })
    ));
}

#[test]
fn drop_without_finish_still_closes_the_bag() {
    let dir = fresh("dropped");
    {
        let mut w = BagWriter::create(&dir, BagOptions::default()).unwrap();
        let t = add_topics(&mut w);
        write_rounds(&mut w, &t, 0, 50);
    }
    let r = BagReader::open(&dir).unwrap();
    assert!(!r.needs_repair());
    assert_eq!(r.message_count(), 50 + 25 + 10 + 5);
    assert_eq!(r.metadata().unwrap().message_count, 90);
}

#[test]
fn not_a_bag_is_a_clear_error() {
    let p = fresh("junk.mcap");
    std::fs::write(&p, b"this is not an mcap file at all").unwrap();
    assert!(matches!(BagReader::open(&p), Err(BagError::NotMcap { .. })));
    let d = fresh("nodir");
    std::fs::create_dir(&d).unwrap();
    assert!(matches!(BagReader::open(&d), Err(BagError::NoFiles { .. })));
}
