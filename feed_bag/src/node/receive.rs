//! The receive loop: every period it takes what each reader holds and hands the batch to the
//! writer thread, so receiving never waits for the disk.

use super::io::{now_ns, RawReader};
use super::writer_thread::Item;
use crate::TopicId;
use ros2_client::{Gid, MessageInfo};
use std::collections::HashMap;
use std::sync::mpsc;
use std::time::Duration;

/// One recorded topic: its resolved name, its bag topic and its reader.
pub struct Receiver {
    pub name: String,
    pub id: TopicId,
    pub reader: RawReader,
}

/// The longest the receive task waits between takes. Samples carry RustDDS's receive time, so
/// batching does not move log times; at 1 kHz a topic holds 50 samples per period, far below
/// [`SUBSCRIPTION_DEPTH`]. Each period wakes two threads (the receive task, the writer), and on a
/// VM a wake-up costs tens of µs: at 1 kHz × 3 topics the recorder's own threads took 3.8 % of a
/// core with a 10 ms period and 2.3 % with 50 ms (recorder_cost bench). Waking per sample (async
/// streams) cost several times more again.
pub const RECEIVE_PERIOD: Duration = Duration::from_millis(50);

/// The receive period for a chunk bound: [`RECEIVE_PERIOD`], or a quarter of the bound if that is
/// shorter, so that the batch in hand stays a small part of what a SIGKILL may lose.
pub fn receive_period(chunk_max_duration: Duration) -> Duration {
    RECEIVE_PERIOD.min(chunk_max_duration / 4)
}

/// Batches the channel to the writer holds: 2 s of data at the 50 ms receive period. When the
/// disk is slower than the topics for longer, batches are dropped (counted), not queued without
/// bound.
pub const WRITER_QUEUE_BATCHES: usize = 40;

/// The longest a stopping recorder waits for the streaming topics to deliver what was published
/// before the stop.
pub const CATCH_UP_LIMIT: Duration = Duration::from_secs(2);

/// Receive rounds in a row with samples that make a topic streaming (at the 50 ms period:
/// ≥ 20 Hz for 150 ms), so that a stop waits for it; sporadic topics (rosout, parameter events,
/// a reference sent once) are not waited for.
const STREAMING_ROUNDS: u32 = 3;

/// Whether a stopping recorder has what its streaming topics published up to the stop.
///
/// Samples reach the recorder late when its process is starved: on two cores beside two
/// SCHED_FIFO nodes, the demo's bags ended 0.3–0.4 s before the stop (the recorder received each
/// sample up to 0.34 s after its publisher's source timestamp), and the last drill cycle's retract
/// was missing from them. So a stop keeps taking until every streaming topic has delivered a
/// sample its publisher stamped at or after the stop, or [`CATCH_UP_LIMIT`] passed.
#[derive(Debug, Default, Clone)]
pub struct CatchUp {
    /// Per topic: receive rounds in a row with samples, and the newest source timestamp.
    rounds_with_samples: Vec<u32>,
    newest_source_ns: Vec<Option<i64>>,
}

impl CatchUp {
    pub fn new(topics: usize) -> CatchUp {
        CatchUp { rounds_with_samples: vec![0; topics], newest_source_ns: vec![None; topics] }
    }

    /// One receive round of topic `i`: how many samples it gave, the newest source timestamp.
    pub fn round(&mut self, i: usize, samples: u32, newest_source_ns: Option<i64>) {
        self.rounds_with_samples[i] = if samples > 0 { self.rounds_with_samples[i].saturating_add(1) } else { 0 };
        if newest_source_ns.is_some() {
            self.newest_source_ns[i] = newest_source_ns.max(self.newest_source_ns[i]);
        }
    }

    /// Whether every topic streaming at the stop (`streaming`, taken then) has a sample stamped
    /// at or after `stop_ns`. A topic without source timestamps counts as caught up.
    pub fn caught_up(&self, streaming: &[bool], stop_ns: i64) -> bool {
        streaming.iter().zip(&self.newest_source_ns).all(|(s, t)| !s || t.is_none_or(|t| t >= stop_ns))
    }

    /// The topics streaming now.
    pub fn streaming(&self) -> Vec<bool> {
        self.rounds_with_samples.iter().map(|&r| r >= STREAMING_ROUNDS).collect()
    }
}

/// What the receive task saw, per topic and in all.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReceiveReport {
    /// Per topic: samples that arrived but could not be taken (DDS errors).
    pub take_errors: Vec<(String, u64)>,
    /// Per topic: samples missing from a publisher's sequence (keep-last overwrites in the
    /// reader before it was taken, or samples lost on the way).
    pub sequence_gaps: Vec<(String, u64)>,
    /// Samples taken from DDS.
    pub taken: u64,
    /// Samples dropped because the writer's queue was full (the disk fell behind).
    pub dropped: u64,
    /// Samples taken but not handed over because the writer had stopped.
    pub not_handed_over: u64,
    /// How long the stop waited for the streaming topics to catch up, and whether they did.
    pub catch_up: Option<(Duration, bool)>,
}

/// Samples a publisher's sequence numbers skipped, per publisher (the first sample of each
/// publisher only starts its count).
#[derive(Debug, Default)]
pub struct SequenceGaps {
    last: HashMap<Gid, i64>,
    pub missing: u64,
}

impl SequenceGaps {
    pub fn see(&mut self, publisher: Gid, sequence: i64) {
        if let Some(last) = self.last.insert(publisher, sequence) {
            self.missing += (sequence - last - 1).max(0) as u64;
        }
    }
}

/// Every `period` takes all samples of every subscription and sends them to the
/// writer as one batch (dropping it, counted, when the writer's bounded queue is full); once
/// `stop` flips, goes on until the streaming topics delivered what was published up to then
/// ([`CatchUp`]) and says what it saw.
pub async fn receive(
    receivers: Vec<Receiver>,
    period: Duration,
    tx: mpsc::SyncSender<Vec<Item>>,
    mut stop: tokio::sync::watch::Receiver<bool>,
    logger: feed_ros::Logger,
) -> ReceiveReport {
    let mut errors = vec![0u64; receivers.len()];
    let mut gaps: Vec<SequenceGaps> = receivers.iter().map(|_| SequenceGaps::default()).collect();
    let mut report = ReceiveReport::default();
    let mut dropped_batches = 0u64;
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut batch: Vec<Item> = Vec::new();
    let mut catch_up = CatchUp::new(receivers.len());
    // Once stopping: the stop instant (epoch ns, as source timestamps), when, and what streamed.
    let mut stopped: Option<(i64, std::time::Instant, Vec<bool>)> = None;
    loop {
        if stopped.is_none() {
            let stop_now = tokio::select! {
                biased;
                _ = stop.changed() => true,
                _ = tick.tick() => false,
            };
            if stop_now {
                stopped = Some((now_ns() as i64, std::time::Instant::now(), catch_up.streaming()));
            }
        } else {
            tick.tick().await;
        }
        for (i, r) in receivers.iter().enumerate() {
            let (mut samples, mut newest_source_ns) = (0u32, None);
            loop {
                r.reader.drain_read_notifications();
                match r.reader.try_take_one() {
                    Ok(Some(sample)) => {
                        let info = MessageInfo::from(&sample);
                        gaps[i].see(info.publisher_gid(), info.sequence_number());
                        samples = samples.saturating_add(1);
                        newest_source_ns = info.source_timestamp().map(|t| t.to_nanos()).max(newest_source_ns);
                        report.taken += 1;
                        let log_time_ns = info
                            .received_timestamp()
                            .map(|t| t.to_nanos())
                            .filter(|t| *t > 0)
                            .map_or_else(now_ns, |t| t as u64);
                        batch.push(Item { topic: r.id, log_time_ns, data: sample.into_value().0 });
                    }
                    Ok(None) => break,
                    Err(e) => {
                        errors[i] += 1;
                        if errors[i].is_power_of_two() {
                            logger.warn(&format!("{}: cannot take a sample ({} so far): {e}", r.name, errors[i]));
                        }
                        break;
                    }
                }
            }
            catch_up.round(i, samples, newest_source_ns);
        }
        if !batch.is_empty() {
            let cap = batch.len().max(16);
            match tx.try_send(std::mem::replace(&mut batch, Vec::with_capacity(cap))) {
                Ok(()) => {}
                Err(mpsc::TrySendError::Full(b)) => {
                    report.dropped += b.len() as u64;
                    dropped_batches += 1;
                    // Said for the 1st, 2nd, 4th, ... dropped batch, not for each.
                    if dropped_batches.is_power_of_two() {
                        logger.warn(&format!(
                            "the bag writer is {WRITER_QUEUE_BATCHES} batches behind (disk too slow): {} samples dropped so far",
                            report.dropped
                        ));
                    }
                }
                Err(mpsc::TrySendError::Disconnected(b)) => {
                    report.not_handed_over += b.len() as u64;
                    break; // the writer stopped; record() reports why
                }
            }
        }
        if let Some((stop_ns, since, streaming)) = &stopped {
            let waited = since.elapsed();
            let done = catch_up.caught_up(streaming, *stop_ns);
            if done || waited >= CATCH_UP_LIMIT {
                report.catch_up = Some((waited, done));
                break;
            }
        }
    }
    report.not_handed_over += batch.len() as u64;
    for ((r, e), g) in receivers.into_iter().zip(errors).zip(gaps) {
        report.sequence_gaps.push((r.name.clone(), g.missing));
        report.take_errors.push((r.name, e));
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequence_gaps_count_what_a_publisher_skipped() {
        let (a, b) = (Gid::from([1u8; 16]), Gid::from([2u8; 16]));
        let mut g = SequenceGaps::default();
        for (p, s) in [(a, 5), (a, 6), (b, 1), (a, 9), (b, 2), (b, 4), (a, 9)] {
            g.see(p, s);
        }
        assert_eq!(g.missing, 2 + 1, "a joined at 5 (not a gap), skipped 7-8; b skipped 3; a duplicate is no gap");
    }

    #[test]
    fn a_stop_waits_for_the_streaming_topics_only() {
        let mut c = CatchUp::new(3);
        // Topic 0 streams, 1 gave one sample (sporadic), 2 streams without source timestamps.
        for round in 0..4 {
            c.round(0, 50, Some(1_000 + round));
            c.round(1, u32::from(round == 1), Some(500));
            c.round(2, 50, None);
        }
        let streaming = c.streaming();
        assert_eq!(streaming, [true, false, true]);
        assert!(!c.caught_up(&streaming, 2_000), "topic 0 has nothing stamped at the stop yet");
        c.round(0, 10, Some(1_999));
        assert!(!c.caught_up(&streaming, 2_000));
        c.round(0, 10, Some(2_001));
        assert!(c.caught_up(&streaming, 2_000));
        c.round(0, 0, None);
        assert!(c.caught_up(&streaming, 2_000), "what was seen stays seen");
    }

    #[test]
    fn receive_period_is_a_small_part_of_the_chunk_bound() {
        assert_eq!(receive_period(Duration::from_secs(1)), RECEIVE_PERIOD);
        assert_eq!(receive_period(Duration::from_millis(100)), Duration::from_millis(25));
        for ms in [1, 7, 199, 200, 201, 1000, 3_600_000] {
            let chunk = Duration::from_millis(ms);
            let p = receive_period(chunk);
            assert!(p > Duration::ZERO && p <= chunk / 4 && p <= RECEIVE_PERIOD, "{ms} ms: {p:?}");
        }
    }
}
