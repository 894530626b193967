//! The drill cycle a robot cell calls (the `DrillCycle` action's core, no DDS): goal validation,
//! the phases approach → feed (optionally in pecks: peck_retract, peck_return) → dwell → retract,
//! each phase's reference a move of the one trajectory generator, feedback values, the result's
//! figures, cancel as a controlled retract, and the faults that abort it.
//!
//! The [`crate::supervisor::Supervisor`] runs it: `start_cycle`, `cancel_cycle`, `cycle_feedback`,
//! `take_cycle_result`; each `update` hands the cycle that sample's [`ControllerOutput`], and the
//! cycle commands the moves of the next samples. Positions along the axis [m], positive = into
//! the work, as in the action's interface.
//!
//! What the figures measure:
//! - `depth_reached`: the measured position at the end of the dwell − `surface_position`.
//! - `max_overshoot`: the largest excursion of the measured position beyond `surface + depth`
//!   over the whole cycle (≥ 0).
//! - `feed_rate_ripple`: the peak |10 ms mean of the measured feed rate − `feed_rate`| while
//!   cutting: in a feed phase, inside the material, with the reference cruising at the feed rate
//!   over the whole 10 ms (the jerk-limited start and stop of a feed are motion, not ripple).
//! - `cycle_time`: the first sample of the cycle → at `retract_position` (reference there, and
//!   |r − y| ≤ `drill.in_position_m`, or at rest there for `drill.settle_timeout_s`).

mod cycle;
mod goal;

pub use cycle::{DrillCycle, DrillFeedback, DrillResult, Outcome};
pub use goal::{DrillConfig, DrillGoal, GoalRejection};

use std::fmt;

/// The phases, named as the feedback's `phase` field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Phase {
    Approach,
    Feed,
    PeckRetract,
    PeckReturn,
    Dwell,
    Retract,
}

impl Phase {
    pub const NAMES: [&'static str; 6] = ["approach", "feed", "peck_retract", "peck_return", "dwell", "retract"];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Approach => "approach",
            Phase::Feed => "feed",
            Phase::PeckRetract => "peck_retract",
            Phase::PeckReturn => "peck_return",
            Phase::Dwell => "dwell",
            Phase::Retract => "retract",
        }
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a running cycle was aborted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AbortReason {
    /// No valid measurement: the drive is at 0 V, nothing can be retracted.
    MeasurementTimeout,
    InvalidMeasurement,
    /// |thrust estimate| beyond `drill.max_thrust_v` [V].
    Thrust { estimate_v: f64, limit_v: f64 },
    /// |r − y| beyond `drill.max_following_error_m` [m].
    FollowingError { error_m: f64, limit_m: f64 },
    /// The command saturated longer than `drill.max_saturation_s` [s].
    Saturation { duration_s: f64, limit_s: f64 },
    /// A new goal took over (`drill.preempt`).
    Preempted,
}

impl AbortReason {
    /// Whether the axis can still be driven back to the retract position.
    pub fn retracts(self) -> bool {
        !matches!(self, AbortReason::MeasurementTimeout | AbortReason::InvalidMeasurement | AbortReason::Preempted)
    }
}

impl fmt::Display for AbortReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AbortReason::MeasurementTimeout => write!(f, "measurement timeout: no position measurement, the drive is at 0 V and the axis was not retracted"),
            AbortReason::InvalidMeasurement => write!(f, "invalid (non-finite) position measurement: the drive is at 0 V and the axis was not retracted"),
            AbortReason::Thrust { estimate_v, limit_v } => write!(f, "thrust estimate {estimate_v:.3} V beyond drill.max_thrust_v = {limit_v} V (jammed or broken bit?); retracted"),
            AbortReason::FollowingError { error_m, limit_m } => write!(f, "following error {error_m:.6} m beyond drill.max_following_error_m = {limit_m} m; retracted"),
            AbortReason::Saturation { duration_s, limit_s } => write!(f, "command saturated for {duration_s:.4} s, longer than drill.max_saturation_s = {limit_s} s; retracted"),
            AbortReason::Preempted => write!(f, "preempted by a new goal (drill.preempt = true)"),
        }
    }
}
