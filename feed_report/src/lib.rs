//! feed_report: run metrics (tracking and model error, command, latency) and the run plot,
//! shared by `feed_sim` (the offline closed loop) and by `feed_report BAG`.
//!
//! ```
//! use feed_report::{Metrics, Sample, Series};
//! let mut series = Series::with_capacity(3000, 0, 10.0).unwrap();
//! series.note_controller(0.0, "pole_placement").unwrap();
//! for i in 0..3000 {
//!     let t = i as f64 * 1e-3;
//!     series.push(Sample::without_model(t, 0.05, 0.05 - 0.01 * (-t).exp(), 1.0)).unwrap();
//! }
//! let metrics = Metrics::compute(&series, 2.0).unwrap();
//! assert!(metrics.model_error_m.is_none());
//! assert!((metrics.tracking_error_m.peak_last_2s - 0.01 * (-1.0f64).exp()).abs() < 1e-12);
//! ```

#[cfg(feature = "bag")]
pub mod bag;
pub mod drill;
pub mod error;
pub mod metrics;
pub mod plot;
pub mod series;

pub use drill::DrillCycleMetrics;
pub use error::ReportError;
pub use metrics::{
    CommandMetrics, ErrorStats, LatencyMetrics, Metrics, MetricsOptions, ModelErrorMetrics,
    SegmentMetrics, TrackingErrorMetrics, DEFAULT_WINDOW_S, MODEL_ERROR_LEVEL_M,
};
pub use plot::{plot_png, plot_png_sized, PLOT_HEIGHT_PX, PLOT_WIDTH_PX};
pub use series::{PhaseMark, Sample, Segment, Series, MAX_THETA};
