//! Lock-free hand-over between the DDS receive task and the realtime loop.
//!
//! [`CommandSlot`] is a latest-value slot (a seqlock over atomics: one writer, any readers, no
//! torn reads, never blocks either side). [`SampleRing`] remembers when the last samples were
//! published, so the receive task can measure the round trip of the command that answers one.

use std::sync::atomic::{fence, AtomicI64, AtomicU64, Ordering};

/// A command as the loop sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// How many commands were written so far (1 for the first): changes on every write.
    pub seq: u64,
    /// `header.stamp` in ns: the stamp of the sample it answers.
    pub stamp_ns: i64,
    pub voltage_v: f64,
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
    received_ns: AtomicI64,
}

impl CommandSlot {
    pub fn new() -> CommandSlot {
        CommandSlot::default()
    }

    /// Stores a command. Must only be called from one thread at a time.
    pub fn write(&self, stamp_ns: i64, voltage_v: f64, received_ns: i64) {
        let v = self.version.load(Ordering::Relaxed);
        self.version.store(v + 1, Ordering::Relaxed);
        fence(Ordering::Release);
        self.stamp_ns.store(stamp_ns, Ordering::Relaxed);
        self.voltage_bits.store(voltage_v.to_bits(), Ordering::Relaxed);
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
            let received_ns = self.received_ns.load(Ordering::Relaxed);
            fence(Ordering::Acquire);
            if self.version.load(Ordering::Relaxed) == before {
                return (before > 0).then_some(Command { seq: before / 2, stamp_ns, voltage_v, received_ns });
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn slot_starts_empty_and_keeps_the_latest() {
        let s = CommandSlot::new();
        assert_eq!(s.read(), None);
        s.write(10, 1.5, 100);
        s.write(20, -2.0, 200);
        assert_eq!(s.read(), Some(Command { seq: 2, stamp_ns: 20, voltage_v: -2.0, received_ns: 200 }));
    }

    #[test]
    fn concurrent_reads_are_never_torn() {
        let s = Arc::new(CommandSlot::new());
        let w = Arc::clone(&s);
        let writer = std::thread::spawn(move || {
            for i in 1..=200_000i64 {
                w.write(i, i as f64, -i);
            }
        });
        let mut last = 0;
        while last < 200_000 {
            if let Some(c) = s.read() {
                assert_eq!(c.voltage_v, c.stamp_ns as f64);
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
}
