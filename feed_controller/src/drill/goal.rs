//! The goal and its validation, and the `drill.*` configuration.

use crate::reference::Stroke;
use crate::trajectory::Limits;

/// The fields of a `DrillCycle` goal [SI].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrillGoal {
    /// Where the tool meets the workpiece.
    pub surface_position_m: f64,
    /// Hole depth below the surface (> 0).
    pub depth_m: f64,
    /// Feed velocity while cutting (> 0).
    pub feed_rate_m_s: f64,
    /// The rapid approach ends this far before the surface (0 = `drill.approach_clearance_m`).
    pub approach_clearance_m: f64,
    /// Approach and retract velocity (0 = `limits.max_velocity_m_s`).
    pub rapid_velocity_m_s: f64,
    /// Time held at depth.
    pub dwell_time_s: f64,
    /// Where the axis goes after the dwell (not inside the material).
    pub retract_position_m: f64,
    /// 0 = one continuous feed; else clear chips every `peck_depth_m`.
    pub peck_depth_m: f64,
}

/// Why a goal was rejected; the message is the result's `message`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GoalRejection {
    #[error("{field} must be a finite number, got {value}")]
    NonFinite { field: &'static str, value: f64 },
    #[error("{field} must be > 0, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("{field} must be ≥ 0, got {value}")]
    Negative { field: &'static str, value: f64 },
    #[error("{field} = {value} m/s exceeds limits.max_velocity_m_s = {limit} m/s")]
    TooFast { field: &'static str, value: f64, limit: f64 },
    #[error("the {what} at {position_m} m is outside the stroke [{min_m} m, {max_m} m]")]
    OutsideStroke { what: &'static str, position_m: f64, min_m: f64, max_m: f64 },
    #[error("retract_position {retract_m} m is inside the material (the surface is at {surface_m} m)")]
    RetractInMaterial { retract_m: f64, surface_m: f64 },
    #[error("the axis is at {position_m} m, past the approach point {approach_m} m: a rapid approach from there would move inside the material")]
    StartsPastApproach { position_m: f64, approach_m: f64 },
    #[error("a drill cycle is running (drill.preempt = false): one goal at a time")]
    Busy,
    #[error("a drill cycle runs under pole placement, and controller is {controller}: {}", crate::supervisor::MRAC_DRILLS_OFF_COURSE)]
    NotUnderPolePlacement { controller: &'static str },
    #[error("the axis has no valid position measurement yet")]
    NoMeasurement,
}

/// The `drill.*` parameters, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrillConfig {
    pub approach_clearance_m: f64,
    pub max_thrust_v: f64,
    pub max_following_error_m: f64,
    pub max_saturation_s: f64,
    pub in_position_m: f64,
    /// After this long at rest at the retract position the cycle ends even if the axis stands
    /// outside `in_position_m` (held short by static friction) [s].
    pub settle_timeout_s: f64,
    pub preempt: bool,
    pub feedback_rate_hz: f64,
}

impl DrillConfig {
    /// The parameter table's defaults: a 1 mm clearance; 5 V of thrust (the blind-hole test's
    /// 1.5 V plus friction is about 2 V); 1 mm following error (a cycle tracks to a few µm);
    /// 0.1 s of saturation; in position within 0.05 mm, or at rest there for 0.5 s; no
    /// preemption; feedback at 20 Hz.
    pub const DEFAULT: DrillConfig = DrillConfig {
        approach_clearance_m: 0.001,
        max_thrust_v: 5.0,
        max_following_error_m: 0.001,
        max_saturation_s: 0.1,
        in_position_m: 5e-5,
        settle_timeout_s: 0.5,
        preempt: false,
        feedback_rate_hz: 20.0,
    };

    /// Every bound positive and finite: `(parameter, reason)` otherwise.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for (name, value) in [
            ("drill.approach_clearance_m", self.approach_clearance_m),
            ("drill.max_thrust_v", self.max_thrust_v),
            ("drill.max_following_error_m", self.max_following_error_m),
            ("drill.max_saturation_s", self.max_saturation_s),
            ("drill.in_position_m", self.in_position_m),
            ("drill.settle_timeout_s", self.settle_timeout_s),
            ("drill.feedback_rate_hz", self.feedback_rate_hz),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err((name, format!("must be a finite number > 0, got {value}")));
            }
        }
        Ok(())
    }
}

impl Default for DrillConfig {
    fn default() -> DrillConfig {
        DrillConfig::DEFAULT
    }
}

/// A goal with its defaults filled in and its positions worked out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Plan {
    pub goal: DrillGoal,
    pub approach_m: f64,
    pub bottom_m: f64,
    pub rapid_m_s: f64,
    pub clearance_m: f64,
}

impl DrillGoal {
    /// Checks the goal whole against the stroke, the motion limits and where the axis is now
    /// (`position_m`, the last measurement): the plan, or why it is rejected.
    pub(crate) fn plan(&self, config: &DrillConfig, stroke: &Stroke, limits: &Limits, position_m: f64) -> Result<Plan, GoalRejection> {
        let g = self;
        for (field, value) in [
            ("surface_position", g.surface_position_m),
            ("depth", g.depth_m),
            ("feed_rate", g.feed_rate_m_s),
            ("approach_clearance", g.approach_clearance_m),
            ("rapid_velocity", g.rapid_velocity_m_s),
            ("dwell_time", g.dwell_time_s),
            ("retract_position", g.retract_position_m),
            ("peck_depth", g.peck_depth_m),
        ] {
            if !value.is_finite() {
                return Err(GoalRejection::NonFinite { field, value });
            }
        }
        for (field, value) in [("depth", g.depth_m), ("feed_rate", g.feed_rate_m_s)] {
            if !(value > 0.0) {
                return Err(GoalRejection::NotPositive { field, value });
            }
        }
        for (field, value) in [
            ("approach_clearance", g.approach_clearance_m),
            ("rapid_velocity", g.rapid_velocity_m_s),
            ("dwell_time", g.dwell_time_s),
            ("peck_depth", g.peck_depth_m),
        ] {
            if value < 0.0 {
                return Err(GoalRejection::Negative { field, value });
            }
        }
        let vmax = limits.max_velocity_m_s;
        for (field, value) in [("feed_rate", g.feed_rate_m_s), ("rapid_velocity", g.rapid_velocity_m_s)] {
            if value > vmax {
                return Err(GoalRejection::TooFast { field, value, limit: vmax });
            }
        }
        let clearance_m = if g.approach_clearance_m > 0.0 { g.approach_clearance_m } else { config.approach_clearance_m };
        let approach_m = g.surface_position_m - clearance_m;
        let bottom_m = g.surface_position_m + g.depth_m;
        for (what, p) in [("approach point", approach_m), ("hole bottom", bottom_m), ("retract position", g.retract_position_m)] {
            if stroke.check(p, p).is_err() {
                return Err(GoalRejection::OutsideStroke { what, position_m: p, min_m: stroke.min_m, max_m: stroke.max_m });
            }
        }
        if g.retract_position_m > g.surface_position_m {
            return Err(GoalRejection::RetractInMaterial { retract_m: g.retract_position_m, surface_m: g.surface_position_m });
        }
        if !position_m.is_finite() {
            return Err(GoalRejection::NoMeasurement);
        }
        if position_m > approach_m {
            return Err(GoalRejection::StartsPastApproach { position_m, approach_m });
        }
        let rapid_m_s = if g.rapid_velocity_m_s > 0.0 { g.rapid_velocity_m_s } else { vmax };
        Ok(Plan { goal: *g, approach_m, bottom_m, rapid_m_s, clearance_m })
    }
}
