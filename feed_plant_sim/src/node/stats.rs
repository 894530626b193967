//! Run statistics of the node: counts, wake-up jitter and round-trip latency.
//!
//! Durations go into an HdrHistogram (the `hdrhistogram` crate) from 1 ns to 100 s at two
//! significant digits: a fixed 31 KiB (3968 counters) allocated once, so a run of any length records without
//! allocating. Percentiles are accurate to 1 % (HdrHistogram's bucket width at two digits, clipped to
//! the exact min and max, which this wrapper keeps); the maximum is exact.

use super::authority::Refusals;
use serde::Serialize;

/// Largest duration told apart, 100 s; longer ones count as 100 s (the exact maximum is kept).
const HIGHEST_NS: u64 = 100_000_000_000;
/// Two significant digits: buckets 1 % wide.
const SIGNIFICANT_DIGITS: u8 = 2;

/// A histogram of non-negative durations in nanoseconds.
#[derive(Clone)]
pub struct Histogram {
    counts: hdrhistogram::Histogram<u64>,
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
        write!(f, "Histogram {{ n: {}, summary: {:?} }}", self.len(), self.summary())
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
        let counts = hdrhistogram::Histogram::new_with_bounds(1, HIGHEST_NS, SIGNIFICANT_DIGITS)
            .expect("constant bounds are valid");
        Histogram { counts, min_ns: i64::MAX, max_ns: i64::MIN }
    }

    /// Records one duration; negative values count as 0.
    pub fn record(&mut self, ns: i64) {
        let ns = ns.max(0);
        self.counts.saturating_record(ns as u64);
        self.min_ns = self.min_ns.min(ns);
        self.max_ns = self.max_ns.max(ns);
    }

    pub fn len(&self) -> u64 {
        self.counts.len()
    }
    pub fn is_empty(&self) -> bool {
        self.counts.is_empty()
    }

    /// Adds another histogram's samples.
    pub fn merge(&mut self, other: &Histogram) {
        self.counts.add(&other.counts).expect("histograms of one range always add");
        self.min_ns = self.min_ns.min(other.min_ns);
        self.max_ns = self.max_ns.max(other.max_ns);
    }

    /// The q-quantile (0..=1) in ns, `None` when empty.
    pub fn quantile_ns(&self, q: f64) -> Option<f64> {
        if self.is_empty() {
            return None;
        }
        let v = self.counts.value_at_quantile(q.clamp(0.0, 1.0));
        if self.counts.equivalent(v, HIGHEST_NS) {
            // The top bucket also holds everything beyond 100 s.
            return Some(self.max_ns as f64);
        }
        // The bucket's midpoint, so the error is at most half a bucket either way.
        let v = self.counts.median_equivalent(v);
        Some((v as f64).clamp(self.min_ns as f64, self.max_ns as f64))
    }

    pub fn summary(&self) -> Option<Summary> {
        Some(Summary {
            p50: self.quantile_ns(0.5)? * 1e-9,
            p99: self.quantile_ns(0.99)? * 1e-9,
            max: self.max_ns as f64 * 1e-9,
            samples: self.len(),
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
    /// realtime: periods skipped (not stepped, not published) after stalls longer than the bounded
    /// catch-up (`realtime::CATCH_UP_MAX_PERIODS`).
    pub skipped_cycles: u64,
    /// realtime: periods that applied the last command's plan for them (`planned_voltage`: its
    /// successor did not come in time).
    pub planned_cycles: u64,
    /// realtime: samples not published because the publishing thread was 256 behind.
    pub dropped_samples: u64,
    /// realtime: late wake-ups of `realtime::STALL_REPORT_PERIODS` (10) periods or more.
    pub stalls: u64,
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
    /// Commands refused, all kinds (`refusals` has them by kind).
    pub refused_commands: u64,
    /// Refused commands by kind: non-finite or out-of-range voltage, a second publisher, a stamp
    /// that answers no published sample, an older or duplicate stamp, undecodable.
    pub refusals: Refusals,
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
            "{} stats: {} cycles ({:.3} s plant time, {:.0} steps/s), {} missed, {} on the plan, {} skipped, jitter {}, latency {}, \
             {} commands received, {} refused ({:?}), {} timeouts, {} resends",
            self.mode,
            self.cycles,
            self.plant_time_s,
            self.steps_per_s,
            self.missed_cycles,
            self.planned_cycles,
            self.skipped_cycles,
            us(self.jitter_s),
            us(self.latency_s),
            self.commands_received,
            self.refused_commands,
            self.refusals,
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
    fn the_counters_are_allocated_once() {
        let mut h = Histogram::new();
        let counters = h.counts.distinct_values();
        assert!(counters * 8 <= 32 * 1024, "{counters} counters");
        for e in 0..=11 {
            h.record(10i64.pow(e));
        }
        h.record(i64::MAX);
        assert_eq!(h.counts.distinct_values(), counters, "recording never grows the histogram");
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
            skipped_cycles: 0,
            planned_cycles: 0,
            dropped_samples: 0,
            stalls: 0,
            jitter_s: None,
            latency_s: h.summary(),
            steps_per_s: 10.0,
            commands_received: 3,
            command_timeouts: 0,
            refused_commands: 0,
            refusals: Refusals::default(),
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
