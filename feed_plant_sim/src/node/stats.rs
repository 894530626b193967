//! Run statistics of the node: counts, wake-up jitter and round-trip latency.
//!
//! Durations go into a [`Histogram`] with log-spaced bins (2 % wide, 1 ns to 100 s), so a run of
//! any length needs a fixed 10 KiB and recording never allocates. Percentiles are therefore
//! accurate to about 1 % (the bin's geometric centre, clipped to the exact min and max); the maximum
//! is exact.

use serde::Serialize;

const BINS: usize = 1280;
/// Bin ratio: bin i holds [R^i, R^(i+1)) ns.
const RATIO: f64 = 1.02;

/// A log-binned histogram of non-negative durations in nanoseconds.
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u64; BINS]>,
    n: u64,
    min_ns: i64,
    max_ns: i64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram::new()
    }
}

impl std::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Histogram {{ n: {}, summary: {:?} }}", self.n, self.summary())
    }
}

/// p50, p99 and max of a histogram, in seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub samples: u64,
}

impl Histogram {
    pub fn new() -> Histogram {
        Histogram { counts: Box::new([0; BINS]), n: 0, min_ns: i64::MAX, max_ns: i64::MIN }
    }

    fn bin(ns: i64) -> usize {
        if ns <= 1 {
            return 0;
        }
        ((ns as f64).ln() / RATIO.ln()).floor().clamp(0.0, (BINS - 1) as f64) as usize
    }

    /// Records one duration; negative values count as 0.
    pub fn record(&mut self, ns: i64) {
        let ns = ns.max(0);
        self.counts[Self::bin(ns)] += 1;
        self.n += 1;
        self.min_ns = self.min_ns.min(ns);
        self.max_ns = self.max_ns.max(ns);
    }

    pub fn len(&self) -> u64 {
        self.n
    }
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Adds another histogram's samples.
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.counts.iter_mut().zip(other.counts.iter()) {
            *a += b;
        }
        self.n += other.n;
        self.min_ns = self.min_ns.min(other.min_ns);
        self.max_ns = self.max_ns.max(other.max_ns);
    }

    /// The q-quantile (0..=1) in ns, `None` when empty.
    pub fn quantile_ns(&self, q: f64) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        let rank = ((q * self.n as f64).ceil() as u64).clamp(1, self.n);
        let mut seen = 0;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let centre = match i {
                    0 => 0.0,
                    // The top bin also holds everything beyond 100 s.
                    i if i == BINS - 1 => self.max_ns as f64,
                    i => RATIO.powf(i as f64 + 0.5),
                };
                return Some(centre.clamp(self.min_ns as f64, self.max_ns as f64));
            }
        }
        Some(self.max_ns as f64)
    }

    pub fn summary(&self) -> Option<Summary> {
        Some(Summary {
            p50: self.quantile_ns(0.5)? * 1e-9,
            p99: self.quantile_ns(0.99)? * 1e-9,
            max: self.max_ns as f64 * 1e-9,
            samples: self.n,
        })
    }
}

/// What the node reports at exit (and, in realtime mode, every 5 s). `jitter_s` is null in
/// lockstep mode (no deadlines) and either summary is null when nothing was measured.
#[derive(Clone, Debug, Serialize)]
pub struct RunStats {
    pub mode: &'static str,
    pub rate_hz: f64,
    /// Plant steps taken.
    pub cycles: u64,
    /// realtime: periods at whose start the command answering the previous sample had not arrived
    /// (counted only while commands flow, not before the first or during a timeout); lockstep:
    /// samples that had to be re-published because their command did not come in time.
    pub missed_cycles: u64,
    /// Wake-up time minus deadline (realtime only).
    pub jitter_s: Option<Summary>,
    /// Sample publish → receipt of the command carrying its stamp.
    pub latency_s: Option<Summary>,
    /// Plant steps per second of wall time.
    pub steps_per_s: f64,
    /// Valid commands received (refused ones not included).
    pub commands_received: u64,
    /// Times the command stream went silent for longer than command_timeout_s (realtime).
    pub command_timeouts: u64,
    /// Commands refused (non-finite voltage, undecodable).
    pub refused_commands: u64,
    /// lockstep: samples published again (every duplicate counts).
    pub resends: u64,
    pub plant_time_s: f64,
    pub wall_time_s: f64,
}

impl RunStats {
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\": \"cannot serialise stats: {e}\"}}"))
    }

    /// One human-readable line for the log.
    pub fn log_line(&self) -> String {
        let us = |s: Option<Summary>| match s {
            Some(s) => format!("p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs", s.p50 * 1e6, s.p99 * 1e6, s.max * 1e6),
            None => "n/a".to_string(),
        };
        format!(
            "{} stats: {} cycles ({:.3} s plant time, {:.0} steps/s), {} missed, jitter {}, latency {}, \
             {} commands received, {} refused, {} timeouts, {} resends",
            self.mode,
            self.cycles,
            self.plant_time_s,
            self.steps_per_s,
            self.missed_cycles,
            us(self.jitter_s),
            us(self.latency_s),
            self.commands_received,
            self.refused_commands,
            self.command_timeouts,
            self.resends
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_within_two_percent_and_max_exact() {
        let mut h = Histogram::new();
        assert!(h.summary().is_none());
        for v in 1..=1000i64 {
            h.record(v * 1000); // 1 µs .. 1 ms
        }
        let p50 = h.quantile_ns(0.5).unwrap();
        let p99 = h.quantile_ns(0.99).unwrap();
        assert!((p50 / 500_000.0 - 1.0).abs() < 0.02, "{p50}");
        assert!((p99 / 990_000.0 - 1.0).abs() < 0.02, "{p99}");
        let s = h.summary().unwrap();
        assert_eq!(s.max, 1e-3);
        assert_eq!(s.samples, 1000);
    }

    #[test]
    fn negative_and_huge_values_are_kept_in_range() {
        let mut h = Histogram::new();
        h.record(-5);
        assert_eq!(h.quantile_ns(0.5), Some(0.0));
        h.record(i64::MAX / 2);
        assert_eq!(h.quantile_ns(1.0), Some((i64::MAX / 2) as f64));
        let mut g = Histogram::new();
        g.record(10);
        g.merge(&h);
        assert_eq!(g.len(), 3);
    }

    #[test]
    fn json_has_the_documented_keys() {
        let mut h = Histogram::new();
        h.record(1500);
        let s = RunStats {
            mode: "lockstep",
            rate_hz: 1000.0,
            cycles: 3,
            missed_cycles: 0,
            jitter_s: None,
            latency_s: h.summary(),
            steps_per_s: 10.0,
            commands_received: 3,
            command_timeouts: 0,
            refused_commands: 0,
            resends: 0,
            plant_time_s: 0.003,
            wall_time_s: 0.3,
        };
        let v: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
        for key in ["mode", "cycles", "missed_cycles", "jitter_s", "latency_s", "steps_per_s", "commands_received", "command_timeouts"] {
            assert!(v.get(key).is_some(), "{key}");
        }
        assert!(v["jitter_s"].is_null());
        assert_eq!(v["latency_s"]["max"], 1.5e-6);
        assert!(s.log_line().contains("3 cycles"));
    }
}
