//! The run plot: one PNG, panels over a shared time axis.
//!
//! Panels: reference, position (and reference-model output) [mm]; tracking and model error [mm];
//! command [V] with the saturation limits; θ (only when the series has θ columns). Controller
//! phases are shaded in every panel and named in the first. Long series are decimated per pixel
//! column (min and max of each bucket, so peaks survive).

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::ReportError;
use crate::series::Series;

/// DejaVu Sans (licence: assets/DejaVuSans-LICENSE.txt), so no system font library is needed.
static FONT_TTF: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FONT: &str = "sans-serif";

/// Image size of `plot_png` [px].
pub const PLOT_WIDTH_PX: u32 = 1600;
pub const PLOT_HEIGHT_PX: u32 = 1200;
const MIN_WIDTH_PX: u32 = 400;
const MIN_HEIGHT_PX: u32 = 300;
/// Buckets per line: two points (min, max) each, about one bucket per horizontal pixel.
const DECIMATION_BUCKETS: usize = 1500;

/// Trace colours, public so that the tests find each trace in the image.
pub const COLOR_REFERENCE: RGBColor = RGBColor(0, 0, 0);
pub const COLOR_POSITION: RGBColor = RGBColor(31, 119, 180);
pub const COLOR_MODEL: RGBColor = RGBColor(255, 127, 14);
pub const COLOR_TRACKING_ERROR: RGBColor = RGBColor(214, 39, 40);
pub const COLOR_MODEL_ERROR: RGBColor = RGBColor(44, 160, 44);
pub const COLOR_COMMAND: RGBColor = RGBColor(148, 103, 189);
pub const COLOR_LIMIT: RGBColor = RGBColor(120, 120, 120);
pub const THETA_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
// Controllers use the first two or three; a drill cycle's six phases all of them.
const PHASE_COLORS: [RGBColor; 6] = [
    RGBColor(70, 130, 220),
    RGBColor(240, 160, 40),
    RGBColor(120, 120, 120),
    RGBColor(60, 170, 90),
    RGBColor(200, 70, 160),
    RGBColor(190, 60, 50),
];

/// Draws the run into a 1600x1200 PNG at `path`.
pub fn plot_png(series: &Series, path: &Path, title: &str) -> Result<(), ReportError> {
    plot_png_sized(series, path, title, (PLOT_WIDTH_PX, PLOT_HEIGHT_PX))
}

/// `plot_png` with an explicit image size [px].
pub fn plot_png_sized(
    series: &Series,
    path: &Path,
    title: &str,
    (width, height): (u32, u32),
) -> Result<(), ReportError> {
    if series.is_empty() {
        return Err(ReportError::EmptySeries);
    }
    if width < MIN_WIDTH_PX || height < MIN_HEIGHT_PX {
        return Err(ReportError::PlotTooSmall { width, height, min_width: MIN_WIDTH_PX, min_height: MIN_HEIGHT_PX });
    }
    register_font()?;
    let plot_error = |e: &dyn std::fmt::Display| ReportError::Plot { path: path.to_owned(), reason: e.to_string() };
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(&e))?;
    let body = root.titled(title, (FONT, 30)).map_err(|e| plot_error(&e))?;
    let panels = panel_list(series);
    let areas = body.split_evenly((panels.len(), 1));
    let time_range = time_range_s(series);
    for (index, (panel, area)) in panels.iter().zip(areas.iter()).enumerate() {
        let is_last = index + 1 == panels.len();
        draw_panel(series, *panel, area, time_range.clone(), index == 0, is_last).map_err(|e| plot_error(&e))?;
    }
    root.present().map_err(|e| plot_error(&e))?;
    Ok(())
}

fn register_font() -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, FONT_TTF).is_ok());
    if ok { Ok(()) } else { Err(ReportError::Font) }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Panel {
    Position,
    Errors,
    Command,
    Theta,
}

fn panel_list(series: &Series) -> Vec<Panel> {
    let mut panels = vec![Panel::Position, Panel::Errors, Panel::Command];
    if series.theta_count() > 0 {
        panels.push(Panel::Theta);
    }
    panels
}

/// One named line of a panel, already scaled to the panel's unit.
struct Line<'a> {
    label: String,
    values: &'a [f64],
    scale: f64,
    color: RGBColor,
    width_px: u32,
}

fn panel_lines(series: &Series, panel: Panel) -> (Vec<Line<'_>>, &'static str) {
    let line = |label: &str, values, scale, color| Line { label: label.to_owned(), values, scale, color, width_px: 2 };
    match panel {
        Panel::Position => {
            let mut lines = vec![line("position y", series.position_m(), 1e3, COLOR_POSITION)];
            if series.reference_model_m().iter().any(|v| v.is_finite()) {
                lines.push(line("reference model ym", series.reference_model_m(), 1e3, COLOR_MODEL));
            }
            // Drawn last and thin, so it stays visible where y follows it closely.
            lines.push(Line { width_px: 1, ..line("reference r", series.reference_m(), 1e3, COLOR_REFERENCE) });
            (lines, "position [mm]")
        }
        Panel::Errors => {
            let mut lines = vec![line("tracking error r − y", series.tracking_error_m(), 1e3, COLOR_TRACKING_ERROR)];
            if series.has_model_error() {
                lines.push(line("model error y − ym", series.model_error_m(), 1e3, COLOR_MODEL_ERROR));
            }
            (lines, "error [mm]")
        }
        Panel::Command => (vec![line("command u", series.command_v(), 1.0, COLOR_COMMAND)], "command [V]"),
        Panel::Theta => {
            let lines = (0..series.theta_count())
                .filter_map(|k| series.theta(k).map(|values| (k, values)))
                .map(|(k, values)| line(&format!("θ{}", k + 1), values, 1.0, THETA_COLORS[k % THETA_COLORS.len()]))
                .collect();
            (lines, "θ [–]")
        }
    }
}

fn time_range_s(series: &Series) -> Range<f64> {
    let t = series.time_s();
    let (start, end) = (t[0], t[t.len() - 1]);
    if end > start { start..end } else { start - 0.5..start + 0.5 }
}

/// Min..max of the finite scaled values (and of `extra`), padded by 5 %; ±1 around a constant.
fn value_range(lines: &[Line<'_>], extra: &[f64]) -> Range<f64> {
    let scaled = lines.iter().flat_map(|l| l.values.iter().map(move |v| v * l.scale));
    let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in scaled.chain(extra.iter().copied()).filter(|v| v.is_finite()) {
        low = low.min(v);
        high = high.max(v);
    }
    if !low.is_finite() {
        return -1.0..1.0;
    }
    let pad = if high > low { 0.05 * (high - low) } else { 1.0_f64.max(low.abs() * 0.05) };
    low - pad..high + pad
}

/// Splits the finite points into contiguous runs (NaN makes a gap) and keeps, per time bucket,
/// the minimum and the maximum in time order. Returns polylines in panel units.
pub fn decimate_min_max(time_s: &[f64], values: &[f64], scale: f64, buckets: usize) -> Vec<Vec<(f64, f64)>> {
    let n = time_s.len().min(values.len());
    let per_bucket = n.div_ceil(buckets.max(1)).max(1);
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut start = 0;
    while start < n {
        let end = (start + per_bucket).min(n);
        let mut low: Option<usize> = None;
        let mut high: Option<usize> = None;
        for i in start..end {
            if !values[i].is_finite() {
                push_bucket(&mut current, time_s, values, scale, low.take(), high.take());
                if !current.is_empty() {
                    runs.push(std::mem::take(&mut current));
                }
                continue;
            }
            if low.is_none_or(|j| values[i] < values[j]) {
                low = Some(i);
            }
            if high.is_none_or(|j| values[i] > values[j]) {
                high = Some(i);
            }
        }
        push_bucket(&mut current, time_s, values, scale, low, high);
        start = end;
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

fn push_bucket(out: &mut Vec<(f64, f64)>, t: &[f64], v: &[f64], scale: f64, low: Option<usize>, high: Option<usize>) {
    let (Some(a), Some(b)) = (low, high) else { return };
    let (first, second) = if a <= b { (a, b) } else { (b, a) };
    out.push((t[first], v[first] * scale));
    if second != first {
        out.push((t[second], v[second] * scale));
    }
}

type Chart<'a> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

fn draw_panel<'a>(
    series: &Series,
    panel: Panel,
    area: &DrawingArea<BitMapBackend<'a>, Shift>,
    time_range: Range<f64>,
    name_phases: bool,
    show_time_label: bool,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>> {
    let (lines, y_label) = panel_lines(series, panel);
    let limits = if panel == Panel::Command { vec![-series.command_limit_v(), series.command_limit_v()] } else { Vec::new() };
    let y_range = value_range(&lines, &limits);
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(20)
        .margin_top(if name_phases { 28 } else { 8 })
        .x_label_area_size(if show_time_label { 48 } else { 28 })
        .y_label_area_size(95)
        .build_cartesian_2d(time_range.clone(), y_range.clone())?;
    shade_phases(&mut chart, series, &time_range, &y_range, name_phases.then_some(area))?;
    chart
        .configure_mesh()
        .x_desc(if show_time_label { "time [s]" } else { "" })
        .y_desc(y_label)
        .label_style((FONT, 17))
        .axis_desc_style((FONT, 19))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .y_label_formatter(&|v| format_tick(*v))
        .draw()?;
    for limit_v in &limits {
        let points = [(time_range.start, *limit_v), (time_range.end, *limit_v)];
        chart.draw_series(DashedLineSeries::new(points, 8, 6, COLOR_LIMIT.stroke_width(1)))?;
    }
    if !limits.is_empty() {
        chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
            .label(format!("limit ±{} V", series.command_limit_v()))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], COLOR_LIMIT.stroke_width(1)));
    }
    for line in &lines {
        draw_line(&mut chart, series.time_s(), line)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, 16))
        .draw()?;
    Ok(())
}

fn draw_line<'a>(
    chart: &mut Chart<'a>,
    time_s: &[f64],
    line: &Line<'_>,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>> {
    let style = line.color.stroke_width(line.width_px);
    let runs = decimate_min_max(time_s, line.values, line.scale, DECIMATION_BUCKETS);
    for (k, run) in runs.into_iter().enumerate() {
        let drawn = chart.draw_series(LineSeries::new(run, style))?;
        if k == 0 {
            let color = line.color;
            drawn.label(line.label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
        }
    }
    Ok(())
}

/// Shades each phase (colour per name, in order of appearance): the drill cycle's phases when the
/// series has them, else the controller phases; marks each change point with a vertical line;
/// names the phases above the chart in `name_area`.
fn shade_phases<'a>(
    chart: &mut Chart<'a>,
    series: &Series,
    time_range: &Range<f64>,
    y_range: &Range<f64>,
    name_area: Option<&DrawingArea<BitMapBackend<'a>, Shift>>,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>> {
    let segments: Vec<(f64, &str)> = if series.drill_phases().is_empty() {
        series.segments().iter().map(|s| (s.start_s, s.controller.as_str())).collect()
    } else {
        series.drill_phases().iter().map(|m| (m.start_s, m.phase.as_str())).collect()
    };
    let mut names: Vec<&str> = Vec::new();
    for (k, &(start_s, name)) in segments.iter().enumerate() {
        let start = start_s.max(time_range.start);
        let end = segments.get(k + 1).map_or(time_range.end, |next| next.0).min(time_range.end);
        if end <= start || name.is_empty() {
            continue;
        }
        let color_index = match names.iter().position(|n| *n == name) {
            Some(i) => i,
            None => {
                names.push(name);
                names.len() - 1
            }
        };
        let color = PHASE_COLORS[color_index.min(PHASE_COLORS.len() - 1)];
        chart.draw_series(std::iter::once(Rectangle::new(
            [(start, y_range.start), (end, y_range.end)],
            color.mix(0.10).filled(),
        )))?;
        if k > 0 {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(start, y_range.start), (start, y_range.end)],
                color.mix(0.8).stroke_width(2),
            )))?;
        }
        if let Some(area) = name_area {
            // In the strip above the plotting area, so no data line hides the name.
            let (x_px, _) = chart.backend_coord(&(start, y_range.end));
            let (base_x, _) = area.get_base_pixel();
            let style = (FONT, 18).into_font().color(&color).pos(Pos::new(HPos::Left, VPos::Top));
            area.draw_text(&format!("▌{name}"), &style, (x_px - base_x, 4))?;
        }
    }
    Ok(())
}

/// Tick labels without trailing noise: up to 4 significant decimals.
fn format_tick(value: f64) -> String {
    let text = format!("{value:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0".to_owned() } else { text.to_owned() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_peaks_and_bounds_point_count() {
        let n = 60_000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let mut v: Vec<f64> = t.iter().map(|t| (4.0 * std::f64::consts::PI * t).sin()).collect();
        v[31_234] = 5.0; // a one-sample spike must survive
        let runs = decimate_min_max(&t, &v, 1e3, 1500);
        assert_eq!(runs.len(), 1);
        let points = &runs[0];
        assert!(points.len() <= 3000, "{} points", points.len());
        assert!(points.iter().any(|&(_, y)| y == 5000.0));
        assert!(points.windows(2).all(|w| w[0].0 <= w[1].0), "time order kept");
    }

    #[test]
    fn decimation_breaks_lines_at_nan() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let v = [1.0, 2.0, f64::NAN, f64::NAN, 3.0, 4.0, 5.0, f64::NAN, 6.0, 7.0];
        let runs = decimate_min_max(&t, &v, 1.0, 100);
        assert_eq!(runs, vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(4.0, 3.0), (5.0, 4.0), (6.0, 5.0)], vec![(8.0, 6.0), (9.0, 7.0)]]);
    }

    #[test]
    fn tick_format_trims_zeros() {
        assert_eq!(format_tick(2.5), "2.5");
        assert_eq!(format_tick(-0.00001), "0");
        assert_eq!(format_tick(10.0), "10");
    }
}
