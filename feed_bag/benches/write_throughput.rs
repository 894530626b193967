//! Messages per second written into a zstd bag, ~100-byte messages on 3 topics, one thread.
//! Run: cargo bench -p feed_bag --no-default-features --bench write_throughput [-- N]
use feed_bag::{BagOptions, BagReader, BagWriter, QosProfile, TopicInfo};
use std::time::Instant;

fn main() {
    let n: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(2_000_000);
    let dir = std::env::temp_dir().join(format!("feed_bag-bench-{}", std::process::id()));
    let mut w = BagWriter::create(&dir, BagOptions::default()).expect("create bag");
    let topics: Vec<_> = ["/feed/joint_states", "/feed/command", "/feed/controller_state"]
        .iter()
        .map(|name| {
            w.add_topic(TopicInfo {
                name: name.to_string(),
                type_name: "feed_test/msg/Blob".into(),
                schema_text: "uint8[] data\n".into(),
                type_hash: String::new(),
                qos: QosProfile::default(),
            })
            .expect("topic")
        })
        .collect();
    // A plausible payload: header, then slowly changing doubles (compresses like real data).
    let mut msg = vec![0u8; 100];
    msg[..4].copy_from_slice(&[0, 1, 0, 0]);
    let start = Instant::now();
    for i in 0..n {
        let t = 1_700_000_000_000_000_000 + i * 333_333; // 3 kHz total, 1 kHz per topic
        msg[8..16].copy_from_slice(&(i as f64 * 1e-6).to_le_bytes());
        msg[16..24].copy_from_slice(&((i as f64 * 1e-3).sin()).to_le_bytes());
        w.write(topics[(i % 3) as usize], t, &msg).expect("write");
    }
    let meta = w.finish().expect("finish");
    let secs = start.elapsed().as_secs_f64();
    let size: u64 = meta
        .files
        .iter()
        .map(|f| std::fs::metadata(dir.join(&f.path)).map(|m| m.len()).unwrap_or(0))
        .sum();
    println!(
        "wrote {n} messages of {} bytes in {secs:.3} s: {:.0} msg/s, {:.1} MB/s of payload; file {:.1} MB (zstd ratio {:.1})",
        msg.len(),
        n as f64 / secs,
        n as f64 * msg.len() as f64 / secs / 1e6,
        size as f64 / 1e6,
        (n as f64 * msg.len() as f64) / size as f64
    );
    // A bench that wrote garbage would be meaningless: check the count came back.
    let read = BagReader::open(&dir).expect("open").message_count();
    assert_eq!(read, n, "messages read back");
    let _ = std::fs::remove_dir_all(&dir);
}
