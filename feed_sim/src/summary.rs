//! The summary of a run: INTERFACE.md's `--summary` JSON (the metrics come from feed_report, the
//! same code `feed_report BAG` runs, so a bag of the run reproduces them exactly).

use feed_msgs::action::DrillCycleResult;
use feed_controller::supervisor::ControllerOutput;
use feed_report::{Metrics, Sample, MAX_THETA};
use serde::Serialize;

/// The `--summary` JSON. Every field but `wall_time_s` is a pure function of the inputs.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// The controller running at the end of the run.
    pub controller: String,
    pub mrac_structure: String,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub steps: u64,
    #[serde(flatten)]
    pub metrics: Metrics,
    /// Where the run ended: the last cycle's reference, position and r − y.
    #[serde(rename = "final")]
    pub end: EndState,
    /// With `--cycle`: the action's result message, field for field (SI).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycle: Option<DrillCycleResult>,
    pub wall_time_s: f64,
}

/// The last cycle of a run [m].
#[derive(Clone, Copy, Debug, Serialize)]
pub struct EndState {
    pub reference_m: f64,
    pub position_m: f64,
    pub tracking_error_m: f64,
}

/// The sample feed_report's metrics take, from one cycle's output (the fields a
/// `feed_msgs/msg/ControllerState` carries).
pub fn sample_of(time_s: f64, out: &ControllerOutput) -> Sample {
    let mut theta = [f64::NAN; MAX_THETA];
    for (slot, value) in theta.iter_mut().zip(out.theta()) {
        *slot = *value;
    }
    Sample {
        time_s,
        reference_m: out.reference_m,
        position_m: out.position_m,
        tracking_error_m: out.tracking_error_m,
        model_error_m: out.model_error_m,
        reference_model_m: out.reference_model_m,
        command_v: out.command_v,
        theta,
    }
}

impl Summary {
    /// The human table (mm), printed after every run.
    pub fn table(&self) -> String {
        let mut text = format!(
            "feed_sim: {} (mrac structure {}), {} Hz, {:.3} s, {} steps, {:.1} ms wall time\n{}",
            self.controller,
            self.mrac_structure,
            self.rate_hz,
            self.duration_s,
            self.steps,
            self.wall_time_s * 1e3,
            self.metrics
        );
        if let Some(c) = &self.cycle {
            let outcome = if c.success { "succeeded".to_string() } else { c.message.clone() };
            text.push_str(&format!(
                "drill cycle: {outcome}\n  depth reached {:.4} mm (error {:+.4} mm), max overshoot {:.4} mm, feed-rate ripple {:.4} mm/s, cycle time {:.3} s\n",
                c.depth_reached * 1e3,
                c.depth_error * 1e3,
                c.max_overshoot * 1e3,
                c.feed_rate_ripple * 1e3,
                c.cycle_time
            ));
        }
        text
    }
}
