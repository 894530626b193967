//! Metrics on series built here, with hand-checkable answers.

use feed_report::{Metrics, MetricsOptions, ReportError, Sample, Series};

const DT_S: f64 = 1e-3;

/// A sine run: r = a sin(ωt), y lags so that r − y = e_amp sin(ωt), model error decays
/// exponentially from `model0_m` with time constant `tau_s` (NaN when `model0_m` is None).
fn sine_series(duration_s: f64, e_amp_m: f64, model0_m: Option<f64>, tau_s: f64) -> Series {
    let steps = (duration_s / DT_S).round() as usize;
    let mut series = Series::with_capacity(steps + 1, 2, 10.0).unwrap();
    let w = 4.0 * std::f64::consts::PI;
    for i in 0..=steps {
        let t = i as f64 / 1000.0; // exact at whole milliseconds, so the window starts at 18 s
        let r = 0.05 * (w * t).sin();
        let y = r - e_amp_m * (w * t).sin();
        let mut s = Sample::without_model(t, r, y, 12.0 * (w * t).cos().clamp(-10.0 / 12.0, 10.0 / 12.0));
        if let Some(e0) = model0_m {
            s = s.with_reference_model(y - e0 * (-t / tau_s).exp());
            s.theta[0] = 1.0 - (-t).exp();
            s.theta[1] = -t;
        }
        series.push(s).unwrap();
    }
    series
}

#[test]
fn sine_tracking_error_peak_and_rms_over_the_last_window() {
    let series = sine_series(20.0, 0.00483, None, 1.0);
    let m = Metrics::compute(&series, 2.0).unwrap();
    // 2 s of a 2 Hz sine: exactly 4 periods sampled at 1 kHz, plus one sample at t = 18 s.
    assert!((m.tracking_error_m.peak_last_2s - 0.00483).abs() < 1e-9);
    // 2000 samples of a full-period sine (mean square a²/2) plus one zero sample at t = 18 s.
    let rms = 0.00483 / 2f64.sqrt() * (2000.0f64 / 2001.0).sqrt();
    assert!((m.tracking_error_m.rms_last_2s - rms).abs() < 1e-12, "{}", m.tracking_error_m.rms_last_2s);
    assert!((m.window_start_s - 18.0).abs() < 1e-9);
    // r − y crosses zero at t = 20 s, below 0.1 mm for the last 2 ms only: not converged.
    assert_eq!(m.tracking_error_m.converged_s, None);
    assert!(m.model_error_m.is_none(), "pole placement has no model error");
}

#[test]
fn model_error_last_above_and_convergence() {
    // e0(t) = 1 mm · exp(−t/0.5 s) falls below 0.1 mm at t = 0.5 ln 10 = 1.1513 s.
    let series = sine_series(20.0, 0.00346, Some(1e-3), 0.5);
    let m = Metrics::compute(&series, 2.0).unwrap();
    let model = m.model_error_m.expect("MRAC run has a model error");
    let crossing_s = 0.5 * 10f64.ln();
    assert!(model.last_above_1e_4_s <= crossing_s && model.last_above_1e_4_s > crossing_s - DT_S, "{}", model.last_above_1e_4_s);
    let converged = model.converged_s.unwrap();
    assert!((converged - model.last_above_1e_4_s - DT_S).abs() < 1e-12);
    assert!((model.peak_last_2s - 1e-3 * (-18.0f64 / 0.5).exp()).abs() < 1e-18);
    assert!(model.rms_last_2s < model.peak_last_2s);
}

#[test]
fn model_error_never_below_gives_the_duration_and_never_above_gives_zero() {
    let stuck = sine_series(3.0, 0.001, Some(2e-3), 1e9);
    let m = Metrics::compute(&stuck, 2.0).unwrap().model_error_m.unwrap();
    assert_eq!(m.last_above_1e_4_s, 3.0);
    assert_eq!(m.converged_s, None);

    let tiny = sine_series(3.0, 0.001, Some(5e-5), 1.0);
    let m = Metrics::compute(&tiny, 2.0).unwrap().model_error_m.unwrap();
    assert_eq!(m.last_above_1e_4_s, 0.0);
    assert_eq!(m.converged_s, Some(0.0));
}

#[test]
fn command_peak_and_saturated_time() {
    // u = 12 cos(ωt) clamped to ±10 V: saturated while |cos| ≥ 10/12, i.e. a fraction
    // 4·acos(10/12)/(2π) of the time.
    let series = sine_series(10.0, 0.001, None, 1.0);
    let m = Metrics::compute(&series, 2.0).unwrap();
    assert_eq!(m.command_v.peak, 10.0);
    assert_eq!(m.command_v.limit_v, 10.0);
    let expected_s = 10.0 * 4.0 * (10.0f64 / 12.0).acos() / (2.0 * std::f64::consts::PI);
    assert!((m.command_v.saturated_time_s - expected_s).abs() < 0.03, "{} vs {}", m.command_v.saturated_time_s, expected_s);
}

#[test]
fn per_segment_errors_follow_controller_change_points() {
    let mut series = Series::with_capacity(20, 0, 10.0).unwrap();
    series.note_controller(0.0, "pole_placement").unwrap();
    for i in 0..10 {
        series.push(Sample::without_model(i as f64 * 0.1, 0.0, -0.002, 0.0)).unwrap();
    }
    series.note_controller(1.0, "mrac").unwrap();
    for i in 10..20 {
        series.push(Sample::without_model(i as f64 * 0.1, 0.0, 0.001, 0.0).with_reference_model(0.0015)).unwrap();
    }
    let m = Metrics::compute(&series, 0.5).unwrap();
    assert_eq!(m.segments.len(), 2);
    let pp = &m.segments[0];
    assert_eq!((pp.controller.as_str(), pp.samples), ("pole_placement", 10));
    assert!((pp.tracking_error_m.peak - 0.002).abs() < 1e-15 && (pp.tracking_error_m.rms - 0.002).abs() < 1e-15);
    assert!(pp.model_error_m.is_none());
    let mrac = &m.segments[1];
    assert_eq!((mrac.controller.as_str(), mrac.samples, mrac.start_s), ("mrac", 10, 1.0));
    assert!((mrac.end_s - 1.9).abs() < 1e-12);
    assert!((mrac.model_error_m.unwrap().peak - 0.0005).abs() < 1e-15);
    // The run as a whole has a model error (from the MRAC phase), NaNs of the PP phase skipped.
    assert!((m.model_error_m.unwrap().peak_last_2s - 0.0005).abs() < 1e-15);
}

#[test]
fn latency_percentiles_nearest_rank() {
    let mut series = sine_series(1.0, 0.001, None, 1.0);
    assert!(Metrics::compute(&series, 2.0).unwrap().latency_s.is_none());
    // 1..=200 µs, pushed in reverse: median = 100 µs, p99 = 198 µs, max = 200 µs.
    for k in (1..=200).rev() {
        series.push_latency(k as f64 * 1e-6).unwrap();
    }
    let l = Metrics::compute(&series, 2.0).unwrap().latency_s.unwrap();
    assert_eq!(l.samples, 200);
    assert_eq!(l.median_s, 100.0 * 1e-6);
    assert_eq!(l.p99_s, 198.0 * 1e-6);
    assert_eq!(l.max_s, 200.0 * 1e-6);
}

#[test]
fn bad_input_is_a_clear_error() {
    let empty = Series::with_capacity(0, 0, 10.0).unwrap();
    assert!(matches!(Metrics::compute(&empty, 2.0), Err(ReportError::EmptySeries)));
    let series = sine_series(1.0, 0.001, None, 1.0);
    for window in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = Metrics::compute(&series, window).unwrap_err();
        assert!(matches!(err, ReportError::InvalidWindow { .. }), "{err}");
    }
    let mut options = MetricsOptions::with_window(2.0);
    options.model_converge_threshold_m = 0.0;
    assert!(matches!(Metrics::compute_with(&series, &options), Err(ReportError::InvalidThreshold { .. })));
}

#[test]
fn json_has_the_interface_field_names() {
    let series = sine_series(3.0, 0.001, Some(1e-3), 0.5);
    let value = serde_json::to_value(Metrics::compute(&series, 2.0).unwrap()).unwrap();
    for key in ["peak_last_2s", "rms_last_2s"] {
        assert!(value["tracking_error_m"][key].is_f64(), "tracking_error_m.{key}");
        assert!(value["model_error_m"][key].is_f64(), "model_error_m.{key}");
    }
    assert!(value["model_error_m"]["last_above_1e-4_s"].is_f64());
    assert!(value["command_v"]["peak"].is_f64());
    let pp = serde_json::to_value(Metrics::compute(&sine_series(3.0, 0.001, None, 1.0), 2.0).unwrap()).unwrap();
    assert!(pp["model_error_m"].is_null(), "model_error_m must be null for pole placement");
}

#[test]
fn identical_columns_give_bit_identical_metrics_and_json() {
    let a = sine_series(5.0, 0.00483, Some(1e-3), 0.7);
    // Rebuild from the columns, as a bag reader would.
    let mut b = Series::with_capacity(0, 2, 10.0).unwrap();
    for i in 0..a.len() {
        let mut s = Sample::without_model(a.time_s()[i], a.reference_m()[i], a.position_m()[i], a.command_v()[i]);
        s.tracking_error_m = a.tracking_error_m()[i];
        s.model_error_m = a.model_error_m()[i];
        s.reference_model_m = a.reference_model_m()[i];
        s.theta[0] = a.theta(0).unwrap()[i];
        s.theta[1] = a.theta(1).unwrap()[i];
        b.push(s).unwrap();
    }
    let (ma, mb) = (Metrics::compute(&a, 2.0).unwrap(), Metrics::compute(&b, 2.0).unwrap());
    assert_eq!(ma.tracking_error_m.rms_last_2s.to_bits(), mb.tracking_error_m.rms_last_2s.to_bits());
    assert_eq!(serde_json::to_string(&ma).unwrap(), serde_json::to_string(&mb).unwrap());
}

#[test]
fn convergence_needs_the_hold_time_before_the_end() {
    // e0 falls below 0.1 mm at 1.15 s; the run ends at 3 s, so 1.85 s of hold remain.
    let series = sine_series(3.0, 0.001, Some(1e-3), 0.5);
    let with_hold = |hold_s: f64| {
        let options = MetricsOptions { converge_hold_s: hold_s, ..MetricsOptions::with_window(2.0) };
        Metrics::compute_with(&series, &options).unwrap().model_error_m.unwrap().converged_s
    };
    assert!(with_hold(1.8).is_some_and(|t| (t - 1.152).abs() < 1e-9), "{:?}", with_hold(1.8));
    assert_eq!(with_hold(1.9), None);
    assert_eq!(with_hold(2.0), Metrics::compute(&series, 2.0).unwrap().model_error_m.unwrap().converged_s);
    let bad = MetricsOptions { converge_hold_s: -1.0, ..MetricsOptions::with_window(2.0) };
    assert!(matches!(Metrics::compute_with(&series, &bad), Err(ReportError::InvalidHold { .. })));
}
