//! The writer thread: it owns the [`BagWriter`], writes every batch the receive loop sends and
//! closes chunks on time, so a killed recorder loses at most `chunk_max_duration_s`.

use crate::{BagError, BagMetadata, BagWriter, TopicId};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One received message on its way to the writer thread.
#[derive(Debug)]
pub struct Item {
    pub topic: TopicId,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// Runs `writer` on a thread of its own: every batch of [`Item`]s from `rx` is written; a chunk still
/// open `chunk_max_duration` after its first message is closed even if nothing else arrives.
/// When every sender is gone the bag is finished (summary, metadata.yaml) and its metadata
/// returned. A write error ends the thread (dropping `rx`, so senders see it).
pub fn spawn_writer(
    writer: BagWriter,
    rx: mpsc::Receiver<Vec<Item>>,
    chunk_max_duration: Duration,
) -> std::thread::JoinHandle<Result<BagMetadata, BagError>> {
    std::thread::Builder::new()
        .name("bag-writer".into())
        .spawn(move || write_loop(writer, rx, chunk_max_duration))
        .expect("spawn the bag writer thread")
}

fn write_loop(mut writer: BagWriter, rx: mpsc::Receiver<Vec<Item>>, chunk_max: Duration) -> Result<BagMetadata, BagError> {
    // When the open chunk got its first message, on the monotonic clock (log times may come
    // from another clock). The writer may close chunks earlier by itself (log-time span, size,
    // split); flushing an already closed chunk again does nothing.
    let mut chunk_opened: Option<Instant> = None;
    loop {
        let batch = match chunk_opened {
            None => match rx.recv() {
                Ok(i) => i,
                Err(_) => break,
            },
            Some(opened) => {
                let left = chunk_max.saturating_sub(opened.elapsed());
                if left.is_zero() {
                    writer.flush()?;
                    chunk_opened = None;
                    continue;
                }
                match rx.recv_timeout(left) {
                    Ok(i) => i,
                    Err(mpsc::RecvTimeoutError::Timeout) => continue,
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
        };
        for item in &batch {
            writer.write(item.topic, item.log_time_ns, &item.data)?;
        }
        if chunk_opened.is_none() && !batch.is_empty() {
            chunk_opened = Some(Instant::now());
        }
    }
    writer.finish()
}
