//! `Series`: the columns of one run over time (structure of arrays), filled one `Sample` at a time.

use crate::error::ReportError;

/// The most adaptive parameters (θ) a sample can carry.
pub const MAX_THETA: usize = 8;

/// One control cycle, as published on feed/controller_state. Units: SI (m, V, s).
///
/// `Copy`, so the closed loop can build it on the stack every step without allocating.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time of the measurement this cycle used [s].
    pub time_s: f64,
    /// Reference r [m].
    pub reference_m: f64,
    /// Measured position y [m].
    pub position_m: f64,
    /// Tracking error r − y [m].
    pub tracking_error_m: f64,
    /// Model error y − ym [m]; NaN when the controller has no reference model (pole placement).
    pub model_error_m: f64,
    /// Reference-model output ym [m]; NaN when there is none.
    pub reference_model_m: f64,
    /// Drive command u [V] (after saturation).
    pub command_v: f64,
    /// Adaptive parameters; only the first `Series::theta_count()` are stored.
    pub theta: [f64; MAX_THETA],
}

impl Sample {
    /// A sample without a reference model and without θ: tracking error = r − y, model error NaN.
    pub fn without_model(time_s: f64, reference_m: f64, position_m: f64, command_v: f64) -> Sample {
        Sample {
            time_s,
            reference_m,
            position_m,
            tracking_error_m: reference_m - position_m,
            model_error_m: f64::NAN,
            reference_model_m: f64::NAN,
            command_v,
            theta: [f64::NAN; MAX_THETA],
        }
    }

    /// The same sample with a reference-model output ym: model error = y − ym.
    pub fn with_reference_model(mut self, reference_model_m: f64) -> Sample {
        self.reference_model_m = reference_model_m;
        self.model_error_m = self.position_m - reference_model_m;
        self
    }
}

/// A controller phase: from `start_s` on (until the next segment's start) `controller` ran.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Segment {
    pub start_s: f64,
    pub controller: String,
}

/// A drill-cycle phase: from `start_s` on (until the next mark) the cycle was in `phase`; an
/// empty `phase` marks the end of a cycle.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PhaseMark {
    pub start_s: f64,
    pub phase: String,
}

/// Columns over time of one run (SoA). Every column has `len()` entries, except `latency_s`,
/// which has one entry per matched command (it may be empty: no latency known).
#[derive(Clone, Debug)]
pub struct Series {
    time_s: Vec<f64>,
    reference_m: Vec<f64>,
    position_m: Vec<f64>,
    tracking_error_m: Vec<f64>,
    model_error_m: Vec<f64>,
    reference_model_m: Vec<f64>,
    command_v: Vec<f64>,
    theta: Vec<Vec<f64>>,
    segments: Vec<Segment>,
    drill_phases: Vec<PhaseMark>,
    latency_s: Vec<f64>,
    command_limit_v: f64,
}

impl Series {
    /// An empty series with room for `capacity` samples, `theta_count` θ columns (0..=8) and the
    /// drive's saturation limit `command_limit_v` [V] (used for the saturated time).
    pub fn with_capacity(
        capacity: usize,
        theta_count: usize,
        command_limit_v: f64,
    ) -> Result<Series, ReportError> {
        if theta_count > MAX_THETA {
            return Err(ReportError::TooManyTheta { count: theta_count, max: MAX_THETA });
        }
        if !(command_limit_v.is_finite() && command_limit_v > 0.0) {
            return Err(ReportError::InvalidCommandLimit { value: command_limit_v });
        }
        let column = || Vec::with_capacity(capacity);
        Ok(Series {
            time_s: column(),
            reference_m: column(),
            position_m: column(),
            tracking_error_m: column(),
            model_error_m: column(),
            reference_model_m: column(),
            command_v: column(),
            theta: (0..theta_count).map(|_| column()).collect(),
            segments: Vec::new(),
            drill_phases: Vec::new(),
            latency_s: Vec::new(),
            command_limit_v,
        })
    }

    /// Appends one sample. Time must be finite and must not decrease.
    pub fn push(&mut self, sample: Sample) -> Result<(), ReportError> {
        let index = self.time_s.len();
        if !sample.time_s.is_finite() {
            return Err(ReportError::NonFiniteTime { index, time_s: sample.time_s });
        }
        if let Some(&previous_s) = self.time_s.last() {
            if sample.time_s < previous_s {
                return Err(ReportError::TimeNotMonotonic { index, time_s: sample.time_s, previous_s });
            }
        }
        self.time_s.push(sample.time_s);
        self.reference_m.push(sample.reference_m);
        self.position_m.push(sample.position_m);
        self.tracking_error_m.push(sample.tracking_error_m);
        self.model_error_m.push(sample.model_error_m);
        self.reference_model_m.push(sample.reference_model_m);
        self.command_v.push(sample.command_v);
        for (column, &value) in self.theta.iter_mut().zip(sample.theta.iter()) {
            column.push(value);
        }
        Ok(())
    }

    /// Records that `controller` runs from `time_s` on. Does nothing (returns false) when it is
    /// already the current controller, so it can be called every cycle.
    pub fn note_controller(&mut self, time_s: f64, controller: &str) -> Result<bool, ReportError> {
        if self.segments.last().is_some_and(|s| s.controller == controller) {
            return Ok(false);
        }
        if controller.is_empty() {
            return Err(ReportError::EmptyControllerName { time_s });
        }
        if !time_s.is_finite() {
            return Err(ReportError::NonFiniteTime { index: self.time_s.len(), time_s });
        }
        self.segments.push(Segment { start_s: time_s, controller: controller.to_owned() });
        Ok(true)
    }

    /// Appends one measured loop latency [s] (measurement received → command sent).
    pub fn push_latency(&mut self, latency_s: f64) -> Result<(), ReportError> {
        if !(latency_s.is_finite() && latency_s >= 0.0) {
            return Err(ReportError::InvalidLatency { value: latency_s });
        }
        self.latency_s.push(latency_s);
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
    pub fn theta_count(&self) -> usize {
        self.theta.len()
    }
    pub fn command_limit_v(&self) -> f64 {
        self.command_limit_v
    }
    pub fn time_s(&self) -> &[f64] {
        &self.time_s
    }
    pub fn reference_m(&self) -> &[f64] {
        &self.reference_m
    }
    pub fn position_m(&self) -> &[f64] {
        &self.position_m
    }
    pub fn tracking_error_m(&self) -> &[f64] {
        &self.tracking_error_m
    }
    pub fn model_error_m(&self) -> &[f64] {
        &self.model_error_m
    }
    pub fn reference_model_m(&self) -> &[f64] {
        &self.reference_model_m
    }
    pub fn command_v(&self) -> &[f64] {
        &self.command_v
    }
    /// θ column `index` (0-based); None past `theta_count()`.
    pub fn theta(&self, index: usize) -> Option<&[f64]> {
        self.theta.get(index).map(Vec::as_slice)
    }
    /// Controller change points, in time order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Notes the drill cycle's phase at `time_s` ("" = none); a mark only when it changes, and
    /// none while no cycle has run. Returns whether it marked.
    pub fn note_drill_phase(&mut self, time_s: f64, phase: &str) -> Result<bool, ReportError> {
        let last = self.drill_phases.last().map_or("", |m| m.phase.as_str());
        if last == phase {
            return Ok(false);
        }
        if !time_s.is_finite() {
            return Err(ReportError::NonFiniteTime { index: self.time_s.len(), time_s });
        }
        self.drill_phases.push(PhaseMark { start_s: time_s, phase: phase.to_owned() });
        Ok(true)
    }

    /// The drill-cycle phase marks, in time order.
    pub fn drill_phases(&self) -> &[PhaseMark] {
        &self.drill_phases
    }
    /// Measured latencies [s]; empty when none are known.
    pub fn latency_s(&self) -> &[f64] {
        &self.latency_s
    }
    /// Time of the last sample [s] (the run's duration when it starts at 0).
    pub fn end_s(&self) -> Option<f64> {
        self.time_s.last().copied()
    }
    /// Whether any sample has a finite model error (false for a pure pole-placement run).
    pub fn has_model_error(&self) -> bool {
        self.model_error_m.iter().any(|e| e.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_at(time_s: f64) -> Sample {
        Sample::without_model(time_s, 0.01, 0.008, 1.5)
    }

    #[test]
    fn push_keeps_columns_aligned_and_theta_truncated_to_count() {
        let mut series = Series::with_capacity(4, 2, 10.0).unwrap();
        let mut s = sample_at(0.0).with_reference_model(0.007);
        s.theta = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        series.push(s).unwrap();
        series.push(sample_at(0.001)).unwrap();
        assert_eq!(series.len(), 2);
        assert_eq!(series.theta(0).unwrap()[0], 1.0);
        assert!(series.theta(0).unwrap()[1].is_nan());
        assert_eq!(series.theta(1).unwrap()[0], 2.0);
        assert!(series.theta(2).is_none());
        assert!((series.tracking_error_m()[0] - 0.002).abs() < 1e-15);
        assert!((series.model_error_m()[0] - 0.001).abs() < 1e-15);
        assert!(series.model_error_m()[1].is_nan());
        assert!(series.has_model_error());
    }

    #[test]
    fn push_rejects_time_going_backwards_and_nan_time() {
        let mut series = Series::with_capacity(4, 0, 10.0).unwrap();
        series.push(sample_at(1.0)).unwrap();
        assert!(matches!(series.push(sample_at(0.5)), Err(ReportError::TimeNotMonotonic { index: 1, .. })));
        assert!(matches!(series.push(sample_at(f64::NAN)), Err(ReportError::NonFiniteTime { .. })));
        assert_eq!(series.len(), 1);
    }

    #[test]
    fn with_capacity_rejects_bad_theta_count_and_limit() {
        assert!(matches!(Series::with_capacity(1, 9, 10.0), Err(ReportError::TooManyTheta { count: 9, .. })));
        assert!(matches!(Series::with_capacity(1, 0, 0.0), Err(ReportError::InvalidCommandLimit { .. })));
        assert!(matches!(Series::with_capacity(1, 0, f64::NAN), Err(ReportError::InvalidCommandLimit { .. })));
    }

    #[test]
    fn note_controller_records_only_changes() {
        let mut series = Series::with_capacity(1, 0, 10.0).unwrap();
        assert!(series.note_controller(0.0, "pole_placement").unwrap());
        assert!(!series.note_controller(0.001, "pole_placement").unwrap());
        assert!(series.note_controller(5.0, "mrac").unwrap());
        assert_eq!(series.segments().len(), 2);
        assert_eq!(series.segments()[1], Segment { start_s: 5.0, controller: "mrac".into() });
        assert!(series.note_controller(6.0, "").is_err());
    }

    #[test]
    fn push_latency_rejects_negative() {
        let mut series = Series::with_capacity(1, 0, 10.0).unwrap();
        series.push_latency(1e-4).unwrap();
        assert!(series.push_latency(-1e-6).is_err());
        assert_eq!(series.latency_s(), &[1e-4]);
    }
}
