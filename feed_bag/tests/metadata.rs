//! metadata.yaml and the MCAP records are what rosbag2 writes.
mod common;
use common::*;
use feed_bag::{qos_profiles_from_yaml, BagReader, BagWriter, QosProfile};
use mcap::records::Record;

#[test]
fn metadata_yaml_parses_and_counts_match_the_messages() {
    let dir = fresh("meta");
    let mut w = BagWriter::create(&dir, small_chunks()).unwrap();
    let t = add_topics(&mut w);
    write_rounds(&mut w, &t, 1_000, 777);
    w.finish().unwrap();

    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let y: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).unwrap();
    let info = &y["rosbag2_bagfile_information"];
    assert_eq!(info["version"].as_u64(), Some(9));
    assert_eq!(info["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(info["ros_distro"].as_str(), Some("kilted"));
    assert_eq!(info["relative_file_paths"][0].as_str(), Some("meta_0.mcap"));

    let r = BagReader::open(&dir).unwrap();
    let msgs: Vec<_> = r.messages().unwrap().map(|m| m.unwrap()).collect();
    assert_eq!(info["message_count"].as_u64(), Some(msgs.len() as u64));
    assert_eq!(info["starting_time"]["nanoseconds_since_epoch"].as_u64(), Some(msgs[0].log_time_ns));
    assert_eq!(
        info["duration"]["nanoseconds"].as_u64(),
        Some(msgs.last().unwrap().log_time_ns - msgs[0].log_time_ns)
    );
    let topics = info["topics_with_message_count"].as_sequence().unwrap();
    assert_eq!(topics.len(), 4);
    for t in topics {
        let name = t["topic_metadata"]["name"].as_str().unwrap();
        let n = msgs.iter().filter(|m| &*m.topic == name).count() as u64;
        assert_eq!(t["message_count"].as_u64(), Some(n), "{name}");
        assert_eq!(t["topic_metadata"]["serialization_format"].as_str(), Some("cdr"));
        // Version 9: the QoS list itself, with words for enums (as rosbag2's yaml.hpp
        // encodes it for version >= 9).
        let qos = &t["topic_metadata"]["offered_qos_profiles"];
        assert_eq!(qos[0]["reliability"].as_str(), Some("reliable"));
        assert_eq!(qos[0]["history"].as_str(), Some("keep_last"));
        assert_eq!(qos[0]["depth"].as_u64(), Some(10));
        let text = serde_yaml_ng::to_string(qos).unwrap();
        assert_eq!(qos_profiles_from_yaml(&text).unwrap(), vec![QosProfile::default()]);
    }
    assert!(topics[0]["topic_metadata"]["type_description_hash"].as_str().unwrap().starts_with("RIHS01_"));
    assert_eq!(info["files"][0]["message_count"].as_u64(), Some(msgs.len() as u64));
}

#[test]
fn mcap_records_follow_the_ros2_profile() {
    let dir = fresh("prof");
    let mut w = BagWriter::create(&dir, small_chunks()).unwrap();
    let t = add_topics(&mut w);
    let n = write_rounds(&mut w, &t, 5, 300);
    w.finish().unwrap();
    let bytes = std::fs::read(dir.join("prof_0.mcap")).unwrap();

    let mut saw_header = false;
    let mut rosbag2_meta = None;
    let mut chunks = 0;
    for rec in mcap::read::LinearReader::new(&bytes).unwrap() {
        match rec.unwrap() {
            Record::Header(h) => {
                assert_eq!(h.profile, "ros2");
                saw_header = true;
            }
            Record::Chunk { header, .. } => {
                assert_eq!(header.compression, "zstd");
                chunks += 1;
            }
            Record::Metadata(m) if m.name == "rosbag2" => rosbag2_meta = Some(m),
            _ => {}
        }
    }
    assert!(saw_header);
    assert!(chunks >= 3, "300 ms of log time in 100 ms chunks");
    let m = rosbag2_meta.expect("rosbag2 metadata record");
    assert!(m.metadata["serialized_metadata"].contains("version: 9"));

    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count, n);
    assert_eq!(stats.channel_count, 4);
    for c in summary.channels.values() {
        // In the channel metadata it stays a string, words for enums.
        let q = &c.metadata["offered_qos_profiles"];
        assert_eq!(qos_profiles_from_yaml(q).unwrap(), vec![QosProfile::default()]);
        assert_eq!(c.message_encoding, "cdr");
        assert_eq!(c.schema.as_ref().unwrap().encoding, "ros2msg");
        assert!(c.metadata.contains_key("offered_qos_profiles"));
        assert!(c.metadata.contains_key("topic_type_hash"));
    }
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        assert_eq!(msg.sequence, 0);
        assert_eq!(msg.publish_time, msg.log_time);
        assert_eq!(&msg.data[..4], &[0, 1, 0, 0]);
    }
}
