//! `Metrics`: the numbers of one run, computed from the columns of a `Series` only.
//!
//! Determinism: every statistic is a single pass over the columns in index order (sums of squares
//! accumulated front to back, percentiles from a `total_cmp` sort), so a series from a live run
//! and the same series read back from a bag give bit-identical metrics.
//!
//! Non-finite values (NaN model error in a pole-placement phase, NaN tracking error before the
//! first reference) are skipped by every statistic.

use serde::{Deserialize, Serialize};

use crate::error::ReportError;
use crate::series::Series;

/// |model error| at or above this is "not yet converged" in `last_above_1e-4_s` [m] (0.1 mm).
pub const MODEL_ERROR_LEVEL_M: f64 = 1e-4;
/// Margin under the limit from which a command counts as saturated [V].
pub const SATURATION_MARGIN_V: f64 = 1e-9;
/// The default metrics window: "the last 2 s" [s].
pub const DEFAULT_WINDOW_S: f64 = 2.0;

/// What `Metrics::compute_with` is asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsOptions {
    /// Samples with time ≥ end − window_s form the final window [s].
    pub window_s: f64,
    /// |tracking error| below this counts as converged [m].
    pub tracking_converge_threshold_m: f64,
    /// |model error| below this counts as converged [m].
    pub model_converge_threshold_m: f64,
    /// An error counts as converged only if it then stays below its threshold for at least this
    /// long before the end of the run [s] (so a zero crossing at the end is no convergence).
    pub converge_hold_s: f64,
}

impl MetricsOptions {
    /// The given window with both convergence thresholds at 0.1 mm, held for one window.
    pub fn with_window(window_s: f64) -> MetricsOptions {
        MetricsOptions {
            window_s,
            converge_hold_s: window_s,
            tracking_converge_threshold_m: MODEL_ERROR_LEVEL_M,
            model_converge_threshold_m: MODEL_ERROR_LEVEL_M,
        }
    }

    fn validate(&self) -> Result<(), ReportError> {
        if !(self.window_s.is_finite() && self.window_s > 0.0) {
            return Err(ReportError::InvalidWindow { value: self.window_s });
        }
        for value in [self.tracking_converge_threshold_m, self.model_converge_threshold_m] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ReportError::InvalidThreshold { value });
            }
        }
        if !(self.converge_hold_s.is_finite() && self.converge_hold_s >= 0.0) {
            return Err(ReportError::InvalidHold { value: self.converge_hold_s });
        }
        Ok(())
    }
}

/// Peak |e| and RMS of e over a set of samples [m]. NaN when the set has no finite value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    pub peak: f64,
    pub rms: f64,
}

/// Tracking error r − y [m]. The key names are INTERFACE.md's (`peak_last_2s` is over the
/// metrics window, which is 2 s unless asked otherwise; see `Metrics::window_s`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackingErrorMetrics {
    pub peak_last_2s: f64,
    pub rms_last_2s: f64,
    /// First time after which |r − y| stays below the threshold to the end; None if it does not
    /// then stay below for at least `MetricsOptions::converge_hold_s` (default: one window).
    pub converged_s: Option<f64>,
    /// The threshold `converged_s` used [m].
    pub converge_threshold_m: f64,
}

/// Model error y − ym [m]; absent (null) for a run with no finite model error (pole placement).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelErrorMetrics {
    pub peak_last_2s: f64,
    pub rms_last_2s: f64,
    /// Last time |y − ym| ≥ 1e-4 m; 0 if never; the last sample's time if it never fell below.
    #[serde(rename = "last_above_1e-4_s")]
    pub last_above_1e_4_s: f64,
    /// First time after which |y − ym| stays below the threshold to the end; None if it does not
    /// then stay below for at least `MetricsOptions::converge_hold_s` (default: one window).
    pub converged_s: Option<f64>,
    /// The threshold `converged_s` used [m].
    pub converge_threshold_m: f64,
}

/// Drive command [V].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CommandMetrics {
    /// Peak |u| over the whole run [V].
    pub peak: f64,
    /// Total time with |u| ≥ limit − 1e-9 V [s] (each sample counts until the next one).
    pub saturated_time_s: f64,
    /// The saturation limit used [V].
    pub limit_v: f64,
}

/// Both errors over one controller phase.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentMetrics {
    pub controller: String,
    pub start_s: f64,
    /// Time of the phase's last sample [s].
    pub end_s: f64,
    pub samples: usize,
    pub tracking_error_m: ErrorStats,
    /// None when the phase has no finite model error.
    pub model_error_m: Option<ErrorStats>,
}

/// Loop latency percentiles (nearest-rank) [s].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatencyMetrics {
    pub samples: usize,
    pub median_s: f64,
    pub p99_s: f64,
    pub max_s: f64,
}

/// The metrics of one run. Serialises to the nested objects of INTERFACE.md's feed_sim summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub samples: usize,
    pub window_s: f64,
    /// Time of the first sample in the window [s].
    pub window_start_s: f64,
    /// Time of the last sample [s].
    pub end_s: f64,
    pub tracking_error_m: TrackingErrorMetrics,
    pub model_error_m: Option<ModelErrorMetrics>,
    pub command_v: CommandMetrics,
    pub segments: Vec<SegmentMetrics>,
    pub latency_s: Option<LatencyMetrics>,
    /// The (last) drill cycle's per-phase metrics, when the series has its phases.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drill_cycle: Option<crate::drill::DrillCycleMetrics>,
    /// Every drill cycle's, in order (the last is `drill_cycle`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub drill_cycles: Vec<crate::drill::DrillCycleMetrics>,
}

impl Metrics {
    /// Metrics over the window `window_s` [s] (the interface's "last 2 s" is `window_s = 2.0`),
    /// convergence at 0.1 mm for both errors.
    pub fn compute(series: &Series, window_s: f64) -> Result<Metrics, ReportError> {
        Metrics::compute_with(series, &MetricsOptions::with_window(window_s))
    }

    /// Metrics with explicit window and convergence thresholds.
    pub fn compute_with(series: &Series, options: &MetricsOptions) -> Result<Metrics, ReportError> {
        options.validate()?;
        let time_s = series.time_s();
        let end_s = series.end_s().ok_or(ReportError::EmptySeries)?;
        let window_start = window_start_index(time_s, end_s - options.window_s);
        let tracking = series.tracking_error_m();
        let model = series.model_error_m();
        let drill_cycles = crate::drill::DrillCycleMetrics::compute_each(series);

        let tracking_window = error_stats(&tracking[window_start..]);
        let tracking_error_m = TrackingErrorMetrics {
            peak_last_2s: tracking_window.peak,
            rms_last_2s: tracking_window.rms,
            converged_s: converged_time_s(time_s, tracking, options.tracking_converge_threshold_m)
                .filter(|&t| t <= end_s - options.converge_hold_s),
            converge_threshold_m: options.tracking_converge_threshold_m,
        };
        let model_error_m = series.has_model_error().then(|| {
            let window = error_stats(&model[window_start..]);
            ModelErrorMetrics {
                peak_last_2s: window.peak,
                rms_last_2s: window.rms,
                last_above_1e_4_s: last_time_at_or_above_s(time_s, model, MODEL_ERROR_LEVEL_M)
                    .unwrap_or(0.0),
                converged_s: converged_time_s(time_s, model, options.model_converge_threshold_m)
                    .filter(|&t| t <= end_s - options.converge_hold_s),
                converge_threshold_m: options.model_converge_threshold_m,
            }
        });
        Ok(Metrics {
            samples: series.len(),
            window_s: options.window_s,
            window_start_s: time_s[window_start],
            end_s,
            tracking_error_m,
            model_error_m,
            command_v: command_metrics(time_s, series.command_v(), series.command_limit_v()),
            segments: segment_metrics(series),
            latency_s: latency_metrics(series.latency_s()),
            drill_cycle: drill_cycles.last().cloned(),
            drill_cycles,
        })
    }
}

/// Index of the first sample with time ≥ `from_s` (time is non-decreasing).
fn window_start_index(time_s: &[f64], from_s: f64) -> usize {
    time_s.partition_point(|&t| t < from_s)
}

/// Peak |e| and RMS over the finite values, front to back.
fn error_stats(errors_m: &[f64]) -> ErrorStats {
    let mut peak = 0.0_f64;
    let mut sum_squares = 0.0_f64;
    let mut count = 0_usize;
    for &e in errors_m.iter().filter(|e| e.is_finite()) {
        peak = peak.max(e.abs());
        sum_squares += e * e;
        count += 1;
    }
    if count == 0 {
        return ErrorStats { peak: f64::NAN, rms: f64::NAN };
    }
    ErrorStats { peak, rms: (sum_squares / count as f64).sqrt() }
}

/// Index of the last sample with finite |e| ≥ level.
fn last_index_at_or_above(errors_m: &[f64], level_m: f64) -> Option<usize> {
    errors_m.iter().rposition(|e| e.is_finite() && e.abs() >= level_m)
}

/// Time of the last sample with |e| ≥ level; None if there is none.
fn last_time_at_or_above_s(time_s: &[f64], errors_m: &[f64], level_m: f64) -> Option<f64> {
    last_index_at_or_above(errors_m, level_m).map(|i| time_s[i])
}

/// First time after which |e| stays below `threshold_m`: the sample after the last one at or
/// above it; the first finite sample's time if it never was above; None if the run ends above it
/// or has no finite value.
fn converged_time_s(time_s: &[f64], errors_m: &[f64], threshold_m: f64) -> Option<f64> {
    match last_index_at_or_above(errors_m, threshold_m) {
        Some(i) => {
            let after = i + 1 + errors_m[i + 1..].iter().position(|e| e.is_finite())?;
            Some(time_s[after])
        }
        None => errors_m.iter().position(|e| e.is_finite()).map(|i| time_s[i]),
    }
}

/// Duration each sample stands for: until the next sample; the last one repeats the previous
/// interval (0 for a single sample).
fn sample_duration_s(time_s: &[f64], index: usize) -> f64 {
    match (time_s.get(index + 1), index.checked_sub(1)) {
        (Some(&next), _) => next - time_s[index],
        (None, Some(previous)) => time_s[index] - time_s[previous],
        (None, None) => 0.0,
    }
}

fn command_metrics(time_s: &[f64], command_v: &[f64], limit_v: f64) -> CommandMetrics {
    let mut peak = 0.0_f64;
    let mut saturated_time_s = 0.0_f64;
    for (index, &u) in command_v.iter().enumerate().filter(|(_, u)| u.is_finite()) {
        peak = peak.max(u.abs());
        if u.abs() >= limit_v - SATURATION_MARGIN_V {
            saturated_time_s += sample_duration_s(time_s, index);
        }
    }
    CommandMetrics { peak, saturated_time_s, limit_v }
}

/// Per controller phase; samples before the first change point belong to no phase.
fn segment_metrics(series: &Series) -> Vec<SegmentMetrics> {
    let time_s = series.time_s();
    let segments = series.segments();
    let starts: Vec<usize> = segments.iter().map(|s| window_start_index(time_s, s.start_s)).collect();
    segments
        .iter()
        .enumerate()
        .filter_map(|(k, segment)| {
            let begin = starts[k];
            let end = starts.get(k + 1).copied().unwrap_or(time_s.len());
            if begin >= end {
                return None;
            }
            let model = &series.model_error_m()[begin..end];
            Some(SegmentMetrics {
                controller: segment.controller.clone(),
                start_s: segment.start_s,
                end_s: time_s[end - 1],
                samples: end - begin,
                tracking_error_m: error_stats(&series.tracking_error_m()[begin..end]),
                model_error_m: model.iter().any(|e| e.is_finite()).then(|| error_stats(model)),
            })
        })
        .collect()
}

/// Nearest-rank percentile of sorted values: the smallest value with at least p % at or below it.
fn nearest_rank(sorted: &[f64], percent: f64) -> f64 {
    let rank = ((percent / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn latency_metrics(latency_s: &[f64]) -> Option<LatencyMetrics> {
    if latency_s.is_empty() {
        return None;
    }
    let mut sorted = latency_s.to_vec();
    sorted.sort_by(f64::total_cmp);
    Some(LatencyMetrics {
        samples: sorted.len(),
        median_s: nearest_rank(&sorted, 50.0),
        p99_s: nearest_rank(&sorted, 99.0),
        max_s: sorted[sorted.len() - 1],
    })
}

impl std::fmt::Display for Metrics {
    /// A human table in mm (errors), V and ms.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mm = |m: f64| m * 1e3;
        let opt_s = |t: Option<f64>| t.map_or("not settled".to_owned(), |t| format!("{t:.3} s"));
        writeln!(f, "samples {}  end {:.3} s  window [{:.3}, {:.3}] s", self.samples, self.end_s, self.window_start_s, self.end_s)?;
        writeln!(f, "{:<28} {:>12} {:>12} {:>16}", "", "peak", "rms", "settled from")?;
        let t = &self.tracking_error_m;
        writeln!(f, "{:<28} {:>9.4} mm {:>9.4} mm {:>16}", "tracking error r-y (window)", mm(t.peak_last_2s), mm(t.rms_last_2s), opt_s(t.converged_s))?;
        match &self.model_error_m {
            Some(m) => {
                writeln!(f, "{:<28} {:>9.4} mm {:>9.4} mm {:>16}", "model error y-ym (window)", mm(m.peak_last_2s), mm(m.rms_last_2s), opt_s(m.converged_s))?;
                writeln!(f, "{:<28} {:>12.3} s", "model error last >= 0.1 mm", m.last_above_1e_4_s)?;
            }
            None => writeln!(f, "{:<28} {:>12}", "model error y-ym", "none")?,
        }
        let c = &self.command_v;
        writeln!(f, "{:<28} {:>10.3} V  saturated {:.3} s at |u| >= {} V", "command", c.peak, c.saturated_time_s, c.limit_v)?;
        for s in &self.segments {
            let model = s.model_error_m.map_or("-".to_owned(), |m| format!("{:.4}/{:.4}", mm(m.peak), mm(m.rms)));
            writeln!(
                f,
                "phase {:<16} [{:>8.3}, {:>8.3}] s  r-y peak/rms {:.4}/{:.4} mm  y-ym {} mm",
                s.controller, s.start_s, s.end_s, mm(s.tracking_error_m.peak), mm(s.tracking_error_m.rms), model
            )?;
        }
        if let Some(l) = &self.latency_s {
            writeln!(f, "latency ({} commands)  median {:.3} ms  p99 {:.3} ms  max {:.3} ms", l.samples, l.median_s * 1e3, l.p99_s * 1e3, l.max_s * 1e3)?;
        }
        let n = self.drill_cycles.len();
        for (k, d) in self.drill_cycles.iter().enumerate() {
            if n > 1 {
                writeln!(f, "drill cycle {} of {n}:", k + 1)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}
