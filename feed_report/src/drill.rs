//! Per-phase metrics of a drill cycle, from the `drill_phase` each ControllerState carries (or
//! feed_sim's records): how long each phase took, and the cycle's figures as the bag shows them.
//!
//! - `approach_time_s`, `retract_time_s`: total time in those phases.
//! - `feed_rate_ripple_m_s`: peak |10 ms mean of the measured feed rate − the reference's| over
//!   the feed phases (windows wholly inside one), the bag's counterpart of the result's ripple
//!   (which compares with the goal's feed rate while cruising).
//! - `depth_error_m`: y − r at the end of the (last) dwell, r holding the hole's bottom there.
//! - `overshoot_m`: the largest y beyond that bottom over the cycle (≥ 0).
//! - `breakthrough_lead_m`: the largest y − r in the feed phases: how far the axis ran ahead of the
//!   reference, which at a through hole's breakthrough is the lunge.

use serde::{Deserialize, Serialize};

use crate::series::Series;

/// The mean feed rate is taken over this long.
pub const FEED_RATE_WINDOW_S: f64 = 0.01;

/// One phase of the cycle as the series shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseSpan {
    pub phase: String,
    pub start_s: f64,
    pub duration_s: f64,
}

/// The cycle's metrics (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrillCycleMetrics {
    pub phases: Vec<PhaseSpan>,
    pub approach_time_s: f64,
    pub retract_time_s: f64,
    pub feed_rate_ripple_m_s: Option<f64>,
    pub depth_error_m: Option<f64>,
    pub overshoot_m: Option<f64>,
    pub breakthrough_lead_m: Option<f64>,
}

/// Index ranges [start, end) of each non-empty phase.
fn spans(series: &Series) -> Vec<(&str, usize, usize)> {
    let time_s = series.time_s();
    let marks = series.drill_phases();
    let mut out = Vec::new();
    for (k, mark) in marks.iter().enumerate() {
        if mark.phase.is_empty() {
            continue;
        }
        let start = time_s.partition_point(|&t| t < mark.start_s);
        let end = marks.get(k + 1).map_or(time_s.len(), |next| time_s.partition_point(|&t| t < next.start_s));
        if end > start {
            out.push((mark.phase.as_str(), start, end));
        }
    }
    out
}

/// The spans split into cycles: each cycle starts with its approach.
fn cycles<'a>(spans: &[(&'a str, usize, usize)]) -> Vec<Vec<(&'a str, usize, usize)>> {
    let mut out: Vec<Vec<(&str, usize, usize)>> = Vec::new();
    for &span in spans {
        match out.last_mut() {
            Some(cycle) if span.0 != "approach" => cycle.push(span),
            _ => out.push(vec![span]),
        }
    }
    out
}

impl DrillCycleMetrics {
    /// The last cycle's metrics; None when the series has no drill phase.
    pub fn compute(series: &Series) -> Option<DrillCycleMetrics> {
        DrillCycleMetrics::compute_each(series).pop()
    }

    /// One set of metrics per cycle the series holds (a bag of a cell's shift has many), in order.
    pub fn compute_each(series: &Series) -> Vec<DrillCycleMetrics> {
        cycles(&spans(series)).iter().map(|c| DrillCycleMetrics::of_cycle(series, c)).collect()
    }

    fn of_cycle(series: &Series, spans: &[(&str, usize, usize)]) -> DrillCycleMetrics {
        let (t, y, r) = (series.time_s(), series.position_m(), series.reference_m());
        // A phase lasts until the next sample after its last one (or its own last sample).
        let end_time = |end: usize| t[end.min(t.len() - 1)];
        let phases: Vec<PhaseSpan> = spans
            .iter()
            .map(|&(phase, start, end)| PhaseSpan { phase: phase.to_string(), start_s: t[start], duration_s: end_time(end) - t[start] })
            .collect();
        let total = |name: &str| phases.iter().filter(|p| p.phase == name).map(|p| p.duration_s).sum();
        let feeds = || spans.iter().filter(|s| s.0 == "feed");
        let mut ripple: Option<f64> = None;
        for &(_, start, end) in feeds() {
            let mut j = start;
            for i in start..end {
                while j < i && t[i] - t[j + 1] >= FEED_RATE_WINDOW_S - 1e-9 {
                    j += 1;
                }
                if t[i] - t[j] >= FEED_RATE_WINDOW_S - 1e-9 {
                    let dt = t[i] - t[j];
                    let v = ((y[i] - y[j]) - (r[i] - r[j])) / dt;
                    ripple = Some(ripple.unwrap_or(0.0).max(v.abs()));
                }
            }
        }
        let lead = feeds().flat_map(|&(_, s, e)| s..e).map(|i| y[i] - r[i]).fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))));
        let dwell_end = spans.iter().rev().find(|s| s.0 == "dwell").map(|s| s.2 - 1);
        let first = spans[0].1;
        let last = spans[spans.len() - 1].2;
        let (depth_error_m, overshoot_m) = match dwell_end {
            Some(i) => {
                let bottom = r[i];
                let peak = y[first..last].iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
                (Some(y[i] - bottom), Some((peak - bottom).max(0.0)))
            }
            None => (None, None),
        };
        DrillCycleMetrics {
            approach_time_s: total("approach"),
            retract_time_s: total("retract"),
            feed_rate_ripple_m_s: ripple,
            depth_error_m,
            overshoot_m,
            breakthrough_lead_m: lead,
            phases,
        }
    }
}

impl std::fmt::Display for DrillCycleMetrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.4} mm", v * 1e3));
        writeln!(f, "drill cycle: approach {:.3} s, retract {:.3} s", self.approach_time_s, self.retract_time_s)?;
        writeln!(
            f,
            "  depth error {}  overshoot {}  lead in the feed (breakthrough) {}  feed-rate ripple {}",
            mm(self.depth_error_m),
            mm(self.overshoot_m),
            mm(self.breakthrough_lead_m),
            self.feed_rate_ripple_m_s.map_or("-".to_string(), |v| format!("{:.3} mm/s", v * 1e3))
        )?;
        for p in &self.phases {
            writeln!(f, "  {:<13} from {:>8.3} s for {:>7.3} s", p.phase, p.start_s, p.duration_s)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::series::Sample;

    /// Two holes in one series, 1 ms apart: 10 mm deep from 20 mm, then 8 mm; each cycle's
    /// figures are its own (the second's overshoot is not the first's deeper bottom).
    #[test]
    fn each_cycle_of_a_series_gets_its_own_metrics() {
        let mut s = Series::with_capacity(1000, 0, 10.0).unwrap();
        let mut t = 0.0;
        let mut run = |s: &mut Series, phase: &str, n: usize, r: &dyn Fn(usize) -> f64| {
            s.note_drill_phase(t, phase).unwrap();
            for k in 0..n {
                s.push(Sample::without_model(t, r(k), r(k), 0.0)).unwrap();
                t += 1e-3;
            }
        };
        for bottom in [0.03, 0.028] {
            run(&mut s, "approach", 20, &|k| 0.019 * k as f64 / 19.0);
            run(&mut s, "feed", 100, &|k| 0.019 + (bottom - 0.019) * k as f64 / 99.0);
            run(&mut s, "dwell", 20, &|_| bottom);
            run(&mut s, "retract", 20, &|k| bottom * (1.0 - k as f64 / 19.0));
            run(&mut s, "", 10, &|_| 0.0);
        }
        let each = DrillCycleMetrics::compute_each(&s);
        assert_eq!(each.len(), 2);
        for m in &each {
            assert_eq!(m.phases.iter().map(|p| p.phase.as_str()).collect::<Vec<_>>(), ["approach", "feed", "dwell", "retract"]);
            assert!(m.overshoot_m.unwrap().abs() < 1e-12 && m.depth_error_m.unwrap().abs() < 1e-12, "{m:?}");
        }
        assert_eq!(DrillCycleMetrics::compute(&s), each.last().cloned());
    }
}
