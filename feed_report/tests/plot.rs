//! The plot: a real PNG of the requested size, fast on a 60 s 1 kHz run, with every trace drawn
//! where and when its data says (found by colour in the image read back).

mod png_traces;

use std::path::PathBuf;
use std::time::Instant;

use feed_report::plot::{COLOR_COMMAND, COLOR_MODEL, COLOR_MODEL_ERROR, COLOR_POSITION, COLOR_REFERENCE, COLOR_TRACKING_ERROR, THETA_COLORS};
use feed_report::{plot_png, plot_png_sized, ReportError, Sample, Series};
use png_traces::{read_png, span};

/// Sign changes of a trace's row about its median: two per period of a sine.
fn crossings(trace: &[Option<f64>]) -> usize {
    let mut rows: Vec<f64> = trace.iter().flatten().copied().collect();
    rows.sort_by(f64::total_cmp);
    let median = rows[rows.len() / 2];
    let signs: Vec<bool> = trace.iter().flatten().filter(|r| (**r - median).abs() > 1.0).map(|r| *r > median).collect();
    signs.windows(2).filter(|w| w[0] != w[1]).count()
}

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

    // Four panels (position, errors, command, θ), every trace across the 60 s where it has data.
    let image = read_png(&path);
    let panel = |k| image.panel_rows(k, 4);
    let tracking = image.trace(COLOR_TRACKING_ERROR, panel(1));
    let (first, last, drawn) = span(&tracking);
    let columns = last - first + 1;
    assert!(columns > 1200 && drawn as f64 > 0.95 * columns as f64, "r − y drawn in {drawn} of {columns} columns");
    // x of time t on the shared axis (first..last are t = 0..60 s).
    let column_of = |t_s: f64| (first as f64 + t_s / 59.999 * (columns - 1) as f64).round() as usize;
    let covered = |trace: &[Option<f64>], from: usize, to: usize| trace[from..=to].iter().filter(|v| v.is_some()).count() as f64 / (to - from + 1) as f64;
    // r − y and u are 2 Hz sines: 2 crossings of their median per period, 240 in 60 s.
    for (what, trace) in [("r − y", tracking.clone()), ("u", image.trace(COLOR_COMMAND, panel(2)))] {
        let n = crossings(&trace);
        assert!((220..=250).contains(&n), "{what}: {n} crossings of its median, want ≈ 240");
    }
    // y until the switch at 10 s; from there on ym, 2 mm from y at most, is drawn over it.
    let (position, model) = (image.trace(COLOR_POSITION, panel(0)), image.trace(COLOR_MODEL, panel(0)));
    // (About 80 % of the columns show them: r is drawn last, on top, and on the steep flanks of
    // an 11-pixel period it covers the 2-pixel line in some columns.)
    assert!(covered(&position, first, column_of(10.0) - 1) > 0.7, "y not drawn over 0..10 s");
    assert!(covered(&model, column_of(10.0) + 1, last) > 0.7, "ym not drawn over 10..60 s");
    // ym and y − ym exist from the switch at 10 s only.
    for (what, trace) in [("ym", model), ("y − ym", image.trace(COLOR_MODEL_ERROR, panel(1)))] {
        let (start, _, _) = span(&trace);
        assert!(start.abs_diff(column_of(10.0)) <= 3, "{what} starts at column {start}, t = 10 s is {}", column_of(10.0));
    }
    // θ1…θ6 in the fourth panel, to the end; all are 0 before 10 s, where θ6, drawn last, hides
    // the others, which show from the switch on.
    for (k, color) in THETA_COLORS.iter().take(6).enumerate() {
        let (start, end, _) = span(&image.trace(*color, panel(3)));
        let want_start = if k == 5 { first } else { column_of(10.0) };
        assert!(start.abs_diff(want_start) <= 3 && end + 4 >= last, "θ{} drawn over columns {start}..{end}, want {want_start}..{last}", k + 1);
    }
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

    // Three panels; r − y = 10·e^(−50 t) mm falls from the top of its panel to a flat line at 0
    // within the first tenth of the 2 s (e^(−10) ≈ 0), and stays there.
    let image = read_png(&path);
    let rows = image.panel_rows(1, 3);
    let error = image.trace(COLOR_TRACKING_ERROR, rows.clone());
    let (first, last, _) = span(&error);
    let settled: Vec<u32> = image
        .pixels(COLOR_TRACKING_ERROR, rows.clone())
        .into_iter()
        .filter(|&(x, _)| x as usize > first + (last - first) / 5)
        .map(|(_, y)| y)
        .collect();
    let mut sorted = settled.clone();
    sorted.sort();
    let zero_row = sorted[sorted.len() / 2];
    let flat = settled.iter().filter(|y| y.abs_diff(zero_row) <= 2).count();
    assert!(flat as f64 > 0.9 * settled.len() as f64, "{flat} of {} settled pixels on the zero line", settled.len());
    let top = image.pixels(COLOR_TRACKING_ERROR, rows.clone()).into_iter().filter(|&(x, _)| (x as usize) < first + 5).map(|(_, y)| y).min().unwrap();
    let height = rows.end - rows.start;
    assert!(zero_row - top > height / 2, "the error starts {} px above its zero line of a {height} px panel", zero_row - top);
    // y rises to r = 10 mm: once settled, the position trace lies on the reference's row.
    // (Black is also the axes' colour, so r is looked for on y's row only.)
    let x = first + (last - first) / 2;
    let y_row = image.trace(COLOR_POSITION, image.panel_rows(0, 3))[x].expect("y drawn at mid-run");
    let r_on_y = image.pixels(COLOR_REFERENCE, image.panel_rows(0, 3)).into_iter().any(|(px, py)| px as usize == x && (py as f64 - y_row).abs() <= 2.0);
    assert!(r_on_y, "at mid-run r is not drawn on y's row {y_row}");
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
