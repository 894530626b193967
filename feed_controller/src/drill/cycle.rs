//! The running cycle: phases, figures, faults.

use super::goal::{DrillConfig, Plan};
use super::{AbortReason, Phase};
use crate::reference::ReferenceGenerator;
use crate::supervisor::{ControllerOutput, Fault};

/// The mean feed rate is taken over this long (the result's "10 ms mean").
pub const FEED_RATE_WINDOW_S: f64 = 0.01;
/// Samples the window holds at most (10 ms at up to 25 kHz).
const WINDOW_CAPACITY: usize = 256;

/// One sample's feedback [SI].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrillFeedback {
    pub phase: Phase,
    pub position_m: f64,
    /// `surface + depth − position`.
    pub depth_remaining_m: f64,
    /// `r − y`.
    pub tracking_error_m: f64,
    /// Measured feed rate, the 10 ms mean (the velocity estimate until 10 ms have passed).
    pub feed_rate_m_s: f64,
    /// The load beyond the nominal friction [V] (`ControllerOutput::thrust_estimate_v`; positive
    /// opposes the feed).
    pub thrust_estimate_v: f64,
}

/// How a cycle ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    Succeeded,
    /// Cancelled by the client: retracted to `retract_position`.
    Cancelled,
    Aborted(AbortReason),
}

/// The action's result [SI]; figures a cycle did not get to are NaN (e.g. `depth_reached` of a
/// cycle that ended before its dwell).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrillResult {
    pub outcome: Outcome,
    pub depth_reached_m: f64,
    pub depth_error_m: f64,
    pub max_overshoot_m: f64,
    pub feed_rate_ripple_m_s: f64,
    pub cycle_time_s: f64,
}

impl DrillResult {
    pub fn success(&self) -> bool {
        self.outcome == Outcome::Succeeded
    }

    /// The result's `message`: empty on success, else why it failed or was cancelled.
    pub fn message(&self) -> String {
        match self.outcome {
            Outcome::Succeeded => String::new(),
            Outcome::Cancelled => "cancelled: retracted to retract_position".to_string(),
            Outcome::Aborted(reason) => format!("aborted: {reason}"),
        }
    }
}

/// A cycle from acceptance to its result.
#[derive(Clone, Debug)]
pub struct DrillCycle {
    plan: Plan,
    config: DrillConfig,
    phase: Phase,
    started_s: Option<f64>,
    phase_since_s: f64,
    /// Where the present feed stops (the hole's bottom, or the present peck's).
    feed_bottom_m: f64,
    /// A cancel or abort that ends the cycle once the retract is done.
    ending: Option<Outcome>,
    result: Option<DrillResult>,
    depth_reached_m: f64,
    max_overshoot_m: f64,
    ripple_m_s: f64,
    saturated_since_s: Option<f64>,
    cruise_since_s: Option<f64>,
    /// When the retract's reference came to rest.
    settled_since_s: Option<f64>,
    /// The disturbance estimate's mean over about FEED_RATE_WINDOW_S (exponential), judged
    /// against drill.max_thrust_v.
    thrust_mean_v: f64,
    /// Ring of (time, measured position) over the last 10 ms.
    window: [(f64, f64); WINDOW_CAPACITY],
    window_samples: usize,
    window_filled: usize,
    window_head: usize,
    feedback: Option<DrillFeedback>,
}

impl DrillCycle {
    /// Starts the cycle from its validated plan: the rapid approach is commanded now.
    pub(crate) fn start(plan: Plan, config: &DrillConfig, period_s: f64, reference: &mut ReferenceGenerator) -> DrillCycle {
        let samples = ((FEED_RATE_WINDOW_S / period_s).round() as usize).clamp(1, WINDOW_CAPACITY - 1);
        let g = plan.goal;
        let feed_bottom_m = if g.peck_depth_m > 0.0 { (g.surface_position_m + g.peck_depth_m).min(plan.bottom_m) } else { plan.bottom_m };
        // The plan checked the approach point against the stroke, so the move is accepted.
        let _ = reference.move_to(plan.approach_m, plan.rapid_m_s);
        DrillCycle {
            plan,
            config: *config,
            phase: Phase::Approach,
            started_s: None,
            phase_since_s: f64::NAN,
            feed_bottom_m,
            ending: None,
            result: None,
            depth_reached_m: f64::NAN,
            max_overshoot_m: 0.0,
            ripple_m_s: 0.0,
            saturated_since_s: None,
            cruise_since_s: None,
            settled_since_s: None,
            thrust_mean_v: 0.0,
            window: [(f64::NAN, f64::NAN); WINDOW_CAPACITY],
            window_samples: samples,
            window_filled: 0,
            window_head: 0,
            feedback: None,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }
    /// The latest feedback (none before the first sample).
    pub fn feedback(&self) -> Option<DrillFeedback> {
        self.feedback
    }
    /// The result once the cycle has ended.
    pub fn result(&self) -> Option<DrillResult> {
        self.result
    }
    pub fn finished(&self) -> bool {
        self.result.is_some()
    }
    /// Retracting to end after a cancel or abort.
    pub fn ending(&self) -> Option<Outcome> {
        self.ending
    }

    /// A controlled retract to `retract_position` at rapid velocity, from wherever the reference
    /// is (never a stop in the material); the result is `Cancelled` once there. No effect on a
    /// cycle that is already ending.
    pub fn cancel(&mut self, reference: &mut ReferenceGenerator) {
        if self.result.is_none() && self.ending.is_none() {
            self.end_with_retract(Outcome::Cancelled, reference);
        }
    }

    /// Ends the cycle now, without a retract (preempted by a new goal).
    pub(crate) fn abort_now(&mut self, reason: AbortReason, time_s: f64) {
        if self.result.is_none() {
            self.finish(Outcome::Aborted(reason), time_s);
        }
    }

    fn end_with_retract(&mut self, outcome: Outcome, reference: &mut ReferenceGenerator) {
        self.ending = Some(outcome);
        self.enter(Phase::Retract, self.phase_since_s);
        let _ = reference.move_to(self.plan.goal.retract_position_m, self.plan.rapid_m_s);
    }

    fn enter(&mut self, phase: Phase, time_s: f64) {
        self.phase = phase;
        self.phase_since_s = time_s;
    }

    fn finish(&mut self, outcome: Outcome, time_s: f64) {
        self.result = Some(DrillResult {
            outcome,
            depth_reached_m: self.depth_reached_m,
            depth_error_m: self.depth_reached_m - self.plan.goal.depth_m,
            max_overshoot_m: self.max_overshoot_m,
            feed_rate_ripple_m_s: self.ripple_m_s,
            cycle_time_s: time_s - self.started_s.unwrap_or(time_s),
        });
    }

    /// The 10 ms mean feed rate after adding this sample (None until the window is full).
    fn mean_feed_rate(&mut self, time_s: f64, position_m: f64) -> Option<f64> {
        self.window[self.window_head] = (time_s, position_m);
        let n = self.window_samples;
        let oldest = (self.window_head + WINDOW_CAPACITY - n) % WINDOW_CAPACITY;
        self.window_head = (self.window_head + 1) % WINDOW_CAPACITY;
        self.window_filled = (self.window_filled + 1).min(n + 1);
        if self.window_filled <= n {
            return None;
        }
        let (t0, y0) = self.window[oldest];
        Some((position_m - y0) / (time_s - t0))
    }

    /// One sample: the cycle sees what the controller did at `out.time_s` and commands the moves
    /// of the samples to come.
    pub fn step(&mut self, out: &ControllerOutput, reference: &mut ReferenceGenerator) {
        if self.result.is_some() {
            return;
        }
        let t = out.time_s;
        let started = *self.started_s.get_or_insert(t);
        if self.phase_since_s.is_nan() {
            self.phase_since_s = started;
        }
        let (y, goal) = (out.position_m, self.plan.goal);
        if out.fault != Fault::None {
            let reason = match out.fault {
                Fault::MeasurementTimeout => AbortReason::MeasurementTimeout,
                _ => AbortReason::InvalidMeasurement,
            };
            // Nothing can be driven: hold the reference where it was going no further.
            if out.reference_m.is_finite() {
                let _ = reference.move_to(out.reference_m, 0.0);
            }
            self.finish(Outcome::Aborted(reason), t);
            return;
        }
        let mean = self.mean_feed_rate(t, y);
        self.max_overshoot_m = self.max_overshoot_m.max(y - self.plan.bottom_m);
        self.feedback = Some(DrillFeedback {
            phase: self.phase,
            position_m: y,
            depth_remaining_m: self.plan.bottom_m - y,
            tracking_error_m: out.tracking_error_m,
            feed_rate_m_s: mean.unwrap_or(out.velocity_estimate_m_s),
            thrust_estimate_v: out.thrust_estimate_v,
        });

        if self.ending.is_none() {
            if let Some(reason) = self.fault(out) {
                self.end_with_retract(Outcome::Aborted(reason), reference);
                return;
            }
        }
        self.measure_ripple(out, mean);

        let settled = reference.settled_at(t);
        match self.phase {
            Phase::Approach if settled => self.feed(t, reference),
            Phase::Feed if settled => {
                if self.feed_bottom_m >= self.plan.bottom_m {
                    self.enter(Phase::Dwell, t);
                } else {
                    self.enter(Phase::PeckRetract, t);
                    let _ = reference.move_to(self.plan.approach_m, self.plan.rapid_m_s);
                }
            }
            Phase::PeckRetract if settled => {
                self.enter(Phase::PeckReturn, t);
                let back_to = (self.feed_bottom_m - self.plan.clearance_m).max(self.plan.approach_m);
                let _ = reference.move_to(back_to, self.plan.rapid_m_s);
            }
            Phase::PeckReturn if settled => {
                self.feed_bottom_m = (self.feed_bottom_m + goal.peck_depth_m).min(self.plan.bottom_m);
                self.feed(t, reference);
            }
            // Half a sample of slack: the dwell ends on the sample nearest its time.
            Phase::Dwell if t - self.phase_since_s >= goal.dwell_time_s - 0.5 * (t - self.window_time_before()) => {
                self.depth_reached_m = y - goal.surface_position_m;
                self.enter(Phase::Retract, t);
                let _ = reference.move_to(goal.retract_position_m, self.plan.rapid_m_s);
            }
            Phase::Retract if settled => {
                let since = *self.settled_since_s.get_or_insert(t);
                let in_position = (goal.retract_position_m - y).abs() <= self.config.in_position_m;
                if in_position || t - since >= self.config.settle_timeout_s {
                    self.finish(self.ending.unwrap_or(Outcome::Succeeded), t);
                }
            }
            _ => {}
        }
    }

    /// The time of the sample before the present one (for the half-sample slack).
    fn window_time_before(&self) -> f64 {
        let prev = (self.window_head + WINDOW_CAPACITY - 2) % WINDOW_CAPACITY;
        let t = self.window[prev].0;
        if t.is_finite() {
            t
        } else {
            f64::NEG_INFINITY
        }
    }

    fn feed(&mut self, t: f64, reference: &mut ReferenceGenerator) {
        self.enter(Phase::Feed, t);
        let _ = reference.move_to(self.feed_bottom_m, self.plan.goal.feed_rate_m_s);
    }

    fn fault(&mut self, out: &ControllerOutput) -> Option<AbortReason> {
        let c = &self.config;
        // A jammed or broken bit shows while the tool can cut: feeding or dwelling. In the rapid
        // moves the estimate is the model's error at accelerations of up to 20 m/s² (with the
        // loop's transport delay, several volts for a few milliseconds), not thrust; and a
        // single late sample must not abort a hole, so the bound is on the 10 ms mean.
        let alpha = (1.0 / self.window_samples as f64).min(1.0);
        self.thrust_mean_v += alpha * (out.thrust_estimate_v - self.thrust_mean_v);
        let cutting = matches!(self.phase, Phase::Feed | Phase::Dwell);
        if cutting && self.thrust_mean_v.abs() > c.max_thrust_v {
            return Some(AbortReason::Thrust { estimate_v: self.thrust_mean_v, limit_v: c.max_thrust_v });
        }
        if out.tracking_error_m.abs() > c.max_following_error_m {
            return Some(AbortReason::FollowingError { error_m: out.tracking_error_m, limit_m: c.max_following_error_m });
        }
        if out.saturated {
            let since = *self.saturated_since_s.get_or_insert(out.time_s);
            if out.time_s - since > c.max_saturation_s {
                return Some(AbortReason::Saturation { duration_s: out.time_s - since, limit_s: c.max_saturation_s });
            }
        } else {
            self.saturated_since_s = None;
        }
        None
    }

    /// Ripple while cutting: feed phase, inside the material, the reference cruising at the feed
    /// rate over the whole window.
    fn measure_ripple(&mut self, out: &ControllerOutput, mean: Option<f64>) {
        let feed = self.plan.goal.feed_rate_m_s;
        let cruising = self.phase == Phase::Feed && (out.reference_velocity_m_s - feed).abs() <= 1e-9 * feed;
        if !cruising {
            self.cruise_since_s = None;
            return;
        }
        let since = *self.cruise_since_s.get_or_insert(out.time_s);
        let window_start = self.window[(self.window_head + WINDOW_CAPACITY - 1 - self.window_samples) % WINDOW_CAPACITY].0;
        let cutting = out.position_m > self.plan.goal.surface_position_m && window_start >= since;
        if let (true, Some(v)) = (cutting, mean) {
            self.ripple_m_s = self.ripple_m_s.max((v - feed).abs());
        }
    }
}
