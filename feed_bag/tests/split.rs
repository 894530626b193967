//! Splitting by size and by duration: every file whole, listed, and read in order.
mod common;
use common::*;
use feed_bag::{BagMetadata, BagOptions, BagReader, BagWriter};
use std::time::Duration;

fn mcap_files(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    v.sort_by_key(|n| n.trim_end_matches(".mcap").rsplit('_').next().unwrap().parse::<u32>().unwrap());
    v
}

#[test]
fn split_by_size() {
    let dir = fresh("sized");
    let max = 32 * 1024;
    let opts = BagOptions { chunk_size: 8 * 1024, split_max_bytes: Some(max), ..Default::default() };
    let mut w = BagWriter::create(&dir, opts).unwrap();
    let t = add_topics(&mut w);
    let n = write_rounds(&mut w, &t, 1_000_000_000, 20_000);
    let meta = w.finish().unwrap();

    let files = mcap_files(&dir);
    assert!(files.len() >= 3, "expected several files, got {files:?}");
    assert_eq!(files[0], "sized_0.mcap");
    let listed: Vec<&str> = meta.files.iter().map(|f| f.path.as_str()).collect();
    assert_eq!(listed, files.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    for f in &files[..files.len() - 1] {
        let size = std::fs::metadata(dir.join(f)).unwrap().len();
        // Split at a chunk boundary once the size is reached: at most one chunk (compressed,
        // so less than chunk_size) plus the summary beyond it.
        assert!(size >= max && size < max + 8 * 1024 + 16 * 1024, "{f}: {size} bytes");
    }
    let r = BagReader::open(&dir).unwrap();
    assert_eq!(r.files().len(), files.len());
    assert!(r.files().iter().all(|f| f.intact));
    assert_eq!(r.message_count(), n);
    assert_eq!(r.files().iter().map(|f| f.message_count).sum::<u64>(), n);
    let times: Vec<u64> = r.messages().unwrap().map(|m| m.unwrap().log_time_ns).collect();
    assert_eq!(times.len() as u64, n);
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    // Every file carries every topic, so each opens on its own.
    for f in &files {
        assert_eq!(BagReader::open(&dir.join(f)).unwrap().topics().len(), 4);
    }
    let on_disk = BagMetadata::read_dir(&dir).unwrap().unwrap();
    assert_eq!(on_disk, meta);
    let file_sum: u64 = on_disk.files.iter().map(|f| f.message_count).sum();
    assert_eq!(file_sum, n);
}

#[test]
fn split_by_duration_rewrites_metadata_at_each_split() {
    let dir = fresh("timed");
    let opts = BagOptions { split_max_duration: Some(Duration::from_secs(1)), ..small_chunks() };
    let mut w = BagWriter::create(&dir, opts).unwrap();
    let t = add_topics(&mut w);
    write_rounds(&mut w, &t, 0, 2500); // 2.5 s
    // Two files closed so far, so metadata.yaml already lists them (and the open one).
    let mid = BagMetadata::read_dir(&dir).unwrap().unwrap();
    assert_eq!(mid.files.len(), 2);
    assert_eq!(mid.files[0].message_count, 1000 + 500 + 200 + 100);
    w.finish().unwrap();
    let meta = BagMetadata::read_dir(&dir).unwrap().unwrap();
    assert_eq!(meta.files.len(), 3);
    assert_eq!(meta.files[1].starting_time_ns, 1_000_000_000);
    assert_eq!(meta.files[2].duration_ns, 499_000_000);
    assert_eq!(meta.starting_time_ns, 0);
    assert_eq!(meta.duration_ns, 2_499_000_000);
}
