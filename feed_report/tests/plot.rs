//! The plot: a real PNG of the requested size, fast on a 60 s 1 kHz run.

use std::path::PathBuf;
use std::time::Instant;

use feed_report::{plot_png, plot_png_sized, ReportError, Sample, Series};

fn out_path(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    dir.join(name)
}

/// 60 s at 1 kHz: pole placement for 10 s, then MRAC with a decaying model error and 6 θ.
fn long_run() -> Series {
    let n = 60_000;
    let mut series = Series::with_capacity(n, 6, 10.0).unwrap();
    let w = 4.0 * std::f64::consts::PI;
    for i in 0..n {
        let t = i as f64 / 1000.0;
        let controller = if t < 10.0 { "pole_placement" } else { "mrac" };
        series.note_controller(t, controller).unwrap();
        let r = 0.05 * (w * t).sin();
        let y = 0.05 * 0.93 * (w * t - 0.35).sin();
        let u = (11.0 * (w * t).cos()).clamp(-10.0, 10.0);
        let mut s = Sample::without_model(t, r, y, u);
        if t >= 10.0 {
            s = s.with_reference_model(y - 0.002 * (-(t - 10.0) / 1.5).exp() * (w * t).cos());
            for k in 0..6 {
                s.theta[k] = (k as f64 - 2.5) * (1.0 - (-(t - 10.0) / (1.0 + k as f64)).exp());
            }
        } else {
            s.theta = [0.0; 8];
        }
        series.push(s).unwrap();
    }
    series
}

fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

#[test]
fn plot_of_a_long_run_is_a_1600x1200_png_made_quickly() {
    let series = long_run();
    let path = out_path("long_run.png");
    let started = Instant::now();
    plot_png(&series, &path, "feed axis: PP → MRAC, r = 50 sin(4πt) mm").unwrap();
    let elapsed_s = started.elapsed().as_secs_f64();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(png_size(&bytes), (1600, 1200));
    // Debug builds are slow; the bound is for release (`cargo test --release`) with headroom.
    let limit_s = if cfg!(debug_assertions) { 10.0 } else { 1.0 };
    assert!(elapsed_s < limit_s, "plotting took {elapsed_s:.3} s");
}

#[test]
fn plot_of_a_pole_placement_run_without_theta() {
    let mut series = Series::with_capacity(2000, 0, 10.0).unwrap();
    series.note_controller(0.0, "pole_placement").unwrap();
    for i in 0..2000 {
        let t = i as f64 / 1000.0;
        series.push(Sample::without_model(t, 0.01, 0.01 * (1.0 - (-t * 50.0).exp()), 10.0 * (-t * 50.0).exp())).unwrap();
    }
    let path = out_path("step_pp.png");
    plot_png_sized(&series, &path, "step, pole placement", (800, 600)).unwrap();
    assert_eq!(png_size(&std::fs::read(&path).unwrap()), (800, 600));
}

#[test]
fn plot_rejects_empty_series_tiny_size_and_bad_path() {
    let empty = Series::with_capacity(0, 0, 10.0).unwrap();
    assert!(matches!(plot_png(&empty, &out_path("empty.png"), "x"), Err(ReportError::EmptySeries)));
    let mut one = Series::with_capacity(1, 0, 10.0).unwrap();
    one.push(Sample::without_model(0.0, 0.0, 0.0, 0.0)).unwrap();
    assert!(matches!(plot_png_sized(&one, &out_path("tiny.png"), "x", (10, 10)), Err(ReportError::PlotTooSmall { .. })));
    let err = plot_png(&one, &PathBuf::from("/nonexistent-dir/x.png"), "x").unwrap_err();
    assert!(matches!(err, ReportError::Plot { .. }), "{err}");
}
