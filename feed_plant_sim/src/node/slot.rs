//! Lock-free hand-over between the DDS receive task and the realtime loop.
//!
//! [`CommandSlot`] is a latest-value slot (a seqlock over atomics: one writer, any readers, no
//! torn reads, never blocks either side). [`SampleRing`] remembers when the last samples were
//! published, so the receive task can measure the round trip of the command that answers one.
//! [`Outbox`] carries the samples the other way, from the loop to the thread that publishes them
//! on DDS: a bounded single-producer single-consumer ring, so the deadline thread never allocates
//! a message nor takes a DDS lock.

use std::sync::atomic::{fence, AtomicI64, AtomicU64, AtomicUsize, Ordering};

/// A command as the loop sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// How many commands were written so far (1 for the first): changes on every write.
    pub seq: u64,
    /// `header.stamp` in ns: the stamp of the sample it answers.
    pub stamp_ns: i64,
    pub voltage_v: f64,
    /// The command planned for the next period [V], NaN for none: applied when that period's
    /// answer does not come.
    pub planned_v: f64,
    /// Monotonic receipt time ([`feed_ros::scheduling::monotonic_ns`]).
    pub received_ns: i64,
}

/// The latest valid command. Single writer (the subscription task).
#[derive(Debug, Default)]
pub struct CommandSlot {
    /// Twice the number of writes, plus one while a write is in progress.
    version: AtomicU64,
    stamp_ns: AtomicI64,
    voltage_bits: AtomicU64,
    planned_bits: AtomicU64,
    received_ns: AtomicI64,
}

impl CommandSlot {
    pub fn new() -> CommandSlot {
        CommandSlot::default()
    }

    /// Stores a command. Must only be called from one thread at a time.
    pub fn write(&self, stamp_ns: i64, voltage_v: f64, planned_v: f64, received_ns: i64) {
        let v = self.version.load(Ordering::Relaxed);
        self.version.store(v + 1, Ordering::Relaxed);
        fence(Ordering::Release);
        self.stamp_ns.store(stamp_ns, Ordering::Relaxed);
        self.voltage_bits.store(voltage_v.to_bits(), Ordering::Relaxed);
        self.planned_bits.store(planned_v.to_bits(), Ordering::Relaxed);
        self.received_ns.store(received_ns, Ordering::Relaxed);
        self.version.store(v + 2, Ordering::Release);
    }

    /// The latest command, `None` before the first write.
    pub fn read(&self) -> Option<Command> {
        loop {
            let before = self.version.load(Ordering::Acquire);
            if before % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let stamp_ns = self.stamp_ns.load(Ordering::Relaxed);
            let voltage_v = f64::from_bits(self.voltage_bits.load(Ordering::Relaxed));
            let planned_v = f64::from_bits(self.planned_bits.load(Ordering::Relaxed));
            let received_ns = self.received_ns.load(Ordering::Relaxed);
            fence(Ordering::Acquire);
            if self.version.load(Ordering::Relaxed) == before {
                return (before > 0).then_some(Command { seq: before / 2, stamp_ns, voltage_v, planned_v, received_ns });
            }
        }
    }
}

const RING: usize = 256;

/// Publish times of the last 256 samples, keyed by stamp. Single writer (the loop).
#[derive(Debug)]
pub struct SampleRing {
    next: AtomicU64,
    stamps: [AtomicI64; RING],
    published_ns: [AtomicI64; RING],
}

impl Default for SampleRing {
    fn default() -> Self {
        SampleRing {
            next: AtomicU64::new(0),
            stamps: std::array::from_fn(|_| AtomicI64::new(i64::MIN)),
            published_ns: std::array::from_fn(|_| AtomicI64::new(0)),
        }
    }
}

impl SampleRing {
    pub fn new() -> SampleRing {
        SampleRing::default()
    }

    /// Records that the sample stamped `stamp_ns` went out at monotonic `published_ns`.
    pub fn push(&self, stamp_ns: i64, published_ns: i64) {
        let i = (self.next.load(Ordering::Relaxed) % RING as u64) as usize;
        // Invalidate, write the time, then publish the stamp: a reader that sees the new stamp
        // sees the new time.
        self.stamps[i].store(i64::MIN, Ordering::Relaxed);
        fence(Ordering::Release);
        self.published_ns[i].store(published_ns, Ordering::Relaxed);
        self.stamps[i].store(stamp_ns, Ordering::Release);
        self.next.store(self.next.load(Ordering::Relaxed) + 1, Ordering::Release);
    }

    /// When the sample stamped `stamp_ns` was published (the latest, if stamps repeat).
    pub fn published_at(&self, stamp_ns: i64) -> Option<i64> {
        let n = self.next.load(Ordering::Acquire);
        for back in 1..=RING.min(n as usize) as u64 {
            let i = ((n - back) % RING as u64) as usize;
            if self.stamps[i].load(Ordering::Acquire) == stamp_ns {
                let t = self.published_ns[i].load(Ordering::Relaxed);
                fence(Ordering::Acquire);
                if self.stamps[i].load(Ordering::Relaxed) == stamp_ns {
                    return Some(t);
                }
            }
        }
        None
    }
}

/// Samples the outbox holds: 256 ms at 1 kHz, far more than a catch-up publishes at once.
pub const OUTBOX: usize = 256;

/// One sample to publish.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub stamp_ns: i64,
    pub position_m: f64,
}

/// Bounded SPSC ring from the loop (the only producer) to the publishing thread (the only consumer).
/// Neither side ever blocks: a full ring refuses the push (the caller counts the drop).
#[derive(Debug)]
pub struct Outbox {
    /// Samples pushed so far (written by the producer only).
    head: AtomicUsize,
    /// Samples popped so far (written by the consumer only).
    tail: AtomicUsize,
    stamps: [AtomicI64; OUTBOX],
    positions: [AtomicU64; OUTBOX],
}

impl Default for Outbox {
    fn default() -> Self {
        Outbox {
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
            stamps: std::array::from_fn(|_| AtomicI64::new(0)),
            positions: std::array::from_fn(|_| AtomicU64::new(0)),
        }
    }
}

impl Outbox {
    pub fn new() -> Outbox {
        Outbox::default()
    }

    /// Queues a sample; `false` when the ring is full (the publisher has fallen 256 samples behind).
    /// Producer side only.
    pub fn push(&self, sample: Sample) -> bool {
        let head = self.head.load(Ordering::Relaxed);
        if head - self.tail.load(Ordering::Acquire) >= OUTBOX {
            return false;
        }
        let i = head % OUTBOX;
        self.stamps[i].store(sample.stamp_ns, Ordering::Relaxed);
        self.positions[i].store(sample.position_m.to_bits(), Ordering::Relaxed);
        self.head.store(head + 1, Ordering::Release);
        true
    }

    /// The oldest queued sample. Consumer side only.
    pub fn pop(&self) -> Option<Sample> {
        let tail = self.tail.load(Ordering::Relaxed);
        if tail == self.head.load(Ordering::Acquire) {
            return None;
        }
        let i = tail % OUTBOX;
        let sample = Sample {
            stamp_ns: self.stamps[i].load(Ordering::Relaxed),
            position_m: f64::from_bits(self.positions[i].load(Ordering::Relaxed)),
        };
        self.tail.store(tail + 1, Ordering::Release);
        Some(sample)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn slot_starts_empty_and_keeps_the_latest() {
        let s = CommandSlot::new();
        assert_eq!(s.read(), None);
        s.write(10, 1.5, f64::NAN, 100);
        s.write(20, -2.0, -2.5, 200);
        assert_eq!(s.read(), Some(Command { seq: 2, stamp_ns: 20, voltage_v: -2.0, planned_v: -2.5, received_ns: 200 }));
    }

    #[test]
    fn concurrent_reads_are_never_torn() {
        let s = Arc::new(CommandSlot::new());
        let w = Arc::clone(&s);
        let writer = std::thread::spawn(move || {
            for i in 1..=200_000i64 {
                w.write(i, i as f64, 2.0 * i as f64, -i);
            }
        });
        let mut last = 0;
        while last < 200_000 {
            if let Some(c) = s.read() {
                assert_eq!(c.voltage_v, c.stamp_ns as f64);
                assert_eq!(c.planned_v, 2.0 * c.stamp_ns as f64);
                assert_eq!(c.received_ns, -c.stamp_ns);
                assert_eq!(c.seq as i64, c.stamp_ns);
                assert!(c.stamp_ns >= last);
                last = c.stamp_ns;
            }
        }
        writer.join().unwrap();
    }

    #[test]
    fn ring_finds_recent_samples_and_forgets_old_ones() {
        let r = SampleRing::new();
        assert_eq!(r.published_at(0), None);
        for k in 0..300i64 {
            r.push(k * 1000, k);
        }
        assert_eq!(r.published_at(299_000), Some(299));
        assert_eq!(r.published_at(44 * 1000), Some(44));
        assert_eq!(r.published_at(43 * 1000), None);
    }

    #[test]
    fn outbox_is_fifo_bounded_and_never_torn_across_threads() {
        let o = Outbox::new();
        assert_eq!(o.pop(), None);
        for k in 0..OUTBOX as i64 {
            assert!(o.push(Sample { stamp_ns: k, position_m: k as f64 }));
        }
        assert!(!o.push(Sample { stamp_ns: -1, position_m: 0.0 }), "full: refused, nothing overwritten");
        assert_eq!(o.pop(), Some(Sample { stamp_ns: 0, position_m: 0.0 }));
        while o.pop().is_some() {}

        let o = Arc::new(Outbox::new());
        let p = Arc::clone(&o);
        let producer = std::thread::spawn(move || {
            let mut k = 0i64;
            while k < 200_000 {
                if p.push(Sample { stamp_ns: k, position_m: k as f64 * 0.5 }) {
                    k += 1;
                }
            }
        });
        let mut expected = 0i64;
        while expected < 200_000 {
            if let Some(s) = o.pop() {
                assert_eq!(s, Sample { stamp_ns: expected, position_m: expected as f64 * 0.5 });
                expected += 1;
            }
        }
        producer.join().unwrap();
    }
}
