//! A killed writer: the last file lacks summary and footer. The reader reads every closed
//! chunk and stops cleanly at the tear; repair makes the file whole.
mod common;
use common::*;
use feed_bag::{repair, BagError, BagMessage, BagMetadata, BagOptions, BagReader, BagWriter};
use std::path::Path;

fn read_all(p: &Path) -> Vec<BagMessage> {
    BagReader::open(p).unwrap().messages().unwrap().collect::<Result<_, _>>().unwrap()
}

/// Writes 2.55 s of rounds with 100 ms chunks, then "dies": nothing after the last closed chunk
/// reaches the disk, exactly as with SIGKILL.
fn killed_bag(name: &str) -> (std::path::PathBuf, u64) {
    let dir = fresh(name);
    let mut w = BagWriter::create(&dir, small_chunks()).unwrap();
    let t = add_topics(&mut w);
    let total = write_rounds(&mut w, &t, 0, 2550);
    std::mem::forget(w);
    (dir, total)
}

/// Messages of the first 2500 rounds: the chunk holding 2500..2549 ms was still open.
const SURVIVING: u64 = 2500 + 1250 + 500 + 250;

#[test]
fn killed_writer_is_readable_up_to_the_last_closed_chunk() {
    let (dir, total) = killed_bag("killed");
    assert!(total > SURVIVING);
    assert!(!dir.join("metadata.yaml").exists());
    let r = BagReader::open(&dir).unwrap();
    assert!(r.needs_repair());
    let f = r.files()[0].clone();
    assert!(!f.intact);
    assert!(f.tear.is_some());
    assert_eq!(r.message_count(), SURVIVING);
    assert_eq!(r.topics().len(), 4);
    let msgs = read_all(&dir);
    assert_eq!(msgs.len() as u64, SURVIVING);
    assert_eq!(msgs.last().unwrap().log_time_ns, 2_499_000_000);
    // The bare file too.
    assert_eq!(read_all(&dir.join("killed_0.mcap")).len() as u64, SURVIVING);

    let report = repair(&dir).unwrap();
    assert_eq!(report.repaired_files.len(), 1);
    assert_eq!(report.repaired_files[0].messages_recovered, SURVIVING);
    assert!(report.metadata_written);
    let fixed = BagReader::open(&dir).unwrap();
    assert!(!fixed.needs_repair());
    assert_eq!(fixed.topics(), r.topics());
    assert_eq!(read_all(&dir), msgs, "repair keeps every intact message, bytes and order");
    let meta = BagMetadata::read_dir(&dir).unwrap().unwrap();
    assert_eq!(meta.message_count, SURVIVING);
    assert_eq!(meta.topics[0].message_count, 2500);
    assert_eq!(meta.files[0].message_count, SURVIVING);
    // A second repair has nothing to do.
    assert!(repair(&dir).unwrap().nothing_to_do());
}

#[test]
fn killed_after_a_split_keeps_the_closed_files() {
    let dir = fresh("killsplit");
    let opts = BagOptions { split_max_duration: Some(std::time::Duration::from_secs(1)), ..small_chunks() };
    let mut w = BagWriter::create(&dir, opts).unwrap();
    let t = add_topics(&mut w);
    write_rounds(&mut w, &t, 0, 2550);
    std::mem::forget(w);
    let r = BagReader::open(&dir).unwrap();
    let intact: Vec<bool> = r.files().iter().map(|f| f.intact).collect();
    assert_eq!(intact, [true, true, false]);
    assert_eq!(r.message_count(), SURVIVING);
    let before = read_all(&dir);
    let report = repair(&dir).unwrap();
    assert_eq!(report.repaired_files.len(), 1);
    assert!(report.repaired_files[0].path.ends_with("killsplit_2.mcap"));
    assert_eq!(read_all(&dir), before);
    let meta = BagMetadata::read_dir(&dir).unwrap().unwrap();
    assert_eq!(meta.files.len(), 3);
    assert_eq!(meta.message_count, SURVIVING);
}

#[test]
fn truncated_copies_read_whole_chunks_and_repair() {
    let dir = fresh("whole");
    let mut w = BagWriter::create(&dir, small_chunks()).unwrap();
    let t = add_topics(&mut w);
    let total = write_rounds(&mut w, &t, 0, 1000);
    w.finish().unwrap();
    let bytes = std::fs::read(dir.join("whole_0.mcap")).unwrap();
    let all = read_all(&dir);
    let mut last = 0;
    for cut in (0..bytes.len()).step_by(bytes.len() / 37) {
        let p = fresh("cut.mcap");
        std::fs::write(&p, &bytes[..cut]).unwrap();
        if cut < 8 {
            assert!(matches!(BagReader::open(&p), Err(BagError::NotMcap { .. })));
            assert!(repair(&p).is_err());
            assert_eq!(std::fs::read(&p).unwrap(), &bytes[..cut], "bad input changes nothing");
            continue;
        }
        let got = read_all(&p);
        assert!(got.len() >= last, "a longer prefix never yields fewer messages");
        assert!(got.len() as u64 <= total);
        assert_eq!(got[..], all[..got.len()], "what is read is a prefix of the messages");
        last = got.len();
        repair(&p).unwrap();
        let fixed = BagReader::open(&p).unwrap();
        assert!(!fixed.needs_repair(), "cut at {cut}");
        assert_eq!(read_all(&p), got);
    }
    assert!(last > 0);
}

/// Regression: the record length limit once equalled the file size, and a torn file whose
/// closed chunk decompressed to more than the whole file read as empty.
#[test]
fn torn_file_smaller_than_its_decompressed_chunk() {
    let dir = fresh("tiny");
    let mut w = BagWriter::create(&dir, small_chunks()).unwrap();
    let t = w.add_topic(custom_topic()).unwrap();
    for i in 0..1000u64 {
        w.write(t, i * 100_000, &custom_cdr(0, 0.0)).unwrap(); // 0..99.9 ms: one chunk
    }
    w.write(t, 100_000_000, &custom_cdr(1, 1.0)).unwrap(); // closes it, opens the next
    std::mem::forget(w);
    let file = dir.join("tiny_0.mcap");
    let size = std::fs::metadata(&file).unwrap().len();
    assert!(size < 1000 * 47, "the chunk compresses: {size} bytes");
    assert_eq!(read_all(&dir).len(), 1000);
    assert_eq!(repair(&dir).unwrap().repaired_files[0].messages_recovered, 1000);
    assert_eq!(read_all(&dir).len(), 1000);
}
