//! Measurements checked before they are believed (issue 13): every `feed/joint_states` sample
//! passes [`SampleGate::check`] before a law sees it.
//!
//! What is accepted:
//! - **Position** inside the stroke widened by `plausibility.position_margin_m`; a sample outside
//!   is refused, always (1e300 m or ten times the stroke is no position an axis can have).
//! - **Motion**: the step from the last accepted sample implies neither a speed above
//!   `plausibility.velocity_max_m_s` nor a deviation from the constant-velocity prediction that
//!   needs an acceleration above `plausibility.acceleration_max_m_s2` (both widened by the
//!   position noise `plausibility.position_noise_m`). The defaults are what the model can reach at
//!   all: the command limit times the L1 norm of the speed loop's impulse response
//!   ([`reachable_motion`]); no input within ±10 V drives the axis faster.
//! - **Stamps**: newer than the last accepted one, and not running ahead of the receipt clock:
//!   `received − stamp` (transport latency plus the clocks' offset) may not fall more than
//!   `plausibility.stamp_lead_max_s` below its floor, the smallest value accepted samples showed
//!   (the floor rises by at most 1 ms per second so two clocks may drift). A stamp 1000 s in the
//!   future is refused (and does not become the reference for later ones); a plant that paused
//!   5 s and resumes with stamps 5 s on, or samples queued while this process was stopped (late,
//!   so above the floor), are accepted.
//! - **Resync**: `plausibility.resync_samples` refused samples in a row that agree with each other
//!   (stamps increasing within the same bounds, motion plausible between them) are a new truth:
//!   a source whose clock stepped back, or an axis that really is where the refused samples say.
//!   The newest of them is accepted and the controller's timeline continues from where it was
//!   (one nominal period later), so a clock step never moves the reference. The run must also
//!   span half its nominal duration on the receipt clock: a burst of stale queued samples,
//!   delivered within a millisecond, is no new truth. A sample outside the stroke never counts
//!   towards a resync.
//!
//! The gate only judges; the node counts the refusals, holds the last command (it sends none for
//! a refused sample, so the drive keeps the previous one until its watchdog) and after
//! `measurement_timeout_s` without an accepted sample the supervisor commands 0 V.

use crate::design::PlantModel;
use crate::reference::Stroke;
use feed_model::{LengthUnit, Millimetre};
use feed_msgs::builtin_interfaces::Time;

/// The bounds a sample is checked against (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleLimits {
    pub position_min_m: f64,
    pub position_max_m: f64,
    pub velocity_max_m_s: f64,
    pub acceleration_max_m_s2: f64,
    /// Measurement noise and quantisation the motion checks tolerate [m].
    pub position_noise_m: f64,
    /// How much further a stamp may advance than the receipt clock did [s].
    pub stamp_lead_max_s: f64,
    /// Consistent refused samples in a row that resynchronise the gate.
    pub resync_samples: u32,

    /// The controller's nominal period: the timeline's step at a resync [s].
    pub period_s: f64,
}

impl SampleLimits {
    /// The limits for `stroke` widened by `margin_m`, with the other bounds as given.
    pub fn for_stroke(stroke: &Stroke, margin_m: f64) -> (f64, f64) {
        (stroke.min_m - margin_m, stroke.max_m + margin_m)
    }
}

/// The fastest speed [m/s] and acceleration [m/s²] the model's axis can reach under any command
/// within its limit: `command_limit_v · ∫|g(t)| dt` for the speed loop's impulse responses `g` to
/// velocity and to acceleration (the supremum over bounded inputs is exactly the L1 norm).
pub fn reachable_motion(model: &PlantModel) -> (f64, f64) {
    // Speed loop v̈ + a1·v̇ + a0·v = gain·u, states (v, v̇), impulse response from (0, gain).
    let (a1, a0, gain) = (model.a1, model.a0, model.gain);
    // Slowest decay rate of the two poles, for how long the response lasts.
    let disc = a1 * a1 - 4.0 * a0;
    let decay = if disc < 0.0 { 0.5 * a1 } else { 0.5 * (a1 - disc.sqrt()) };
    let omega = if disc < 0.0 { 0.5 * (-disc).sqrt() } else { 0.0 };
    let horizon_s = 40.0 / decay;
    // Fine enough for the oscillation and the decay: ≥ 200 steps per period, ≥ 20000 in all.
    let h = (horizon_s / 20_000.0).min(if omega > 0.0 { std::f64::consts::TAU / omega / 200.0 } else { f64::INFINITY });
    // An undamped or unstable speed loop (a1 ≤ 0, or a0 ≤ 0) reaches any speed: no bound. One
    // damped so lightly that the sum would take more than a million steps (a1 = 1e-12 asked for
    // 10^18 and hung the parameter service) is bounded by nothing this check could use either.
    if !(decay > 0.0 && a0 > 0.0 && horizon_s / h <= 1e6) {
        return (f64::INFINITY, f64::INFINITY);
    }
    let a = nalgebra::Matrix2::new(0.0, 1.0, -a0, -a1);
    let step = match feed_lti::expm(&(a * h)) {
        Ok(m) => m,
        Err(_) => return (f64::INFINITY, f64::INFINITY),
    };
    let mut x = nalgebra::Vector2::new(0.0, gain);
    let (mut l1_v, mut l1_a) = (0.0, 0.0);
    let n = (horizon_s / h).ceil() as usize;
    for _ in 0..n {
        let next = step * x;
        // Trapezoid on |g|: a sign change inside a step costs at most h·|g| of one step.
        l1_v += 0.5 * h * (x[0].abs() + next[0].abs());
        l1_a += 0.5 * h * (x[1].abs() + next[1].abs());
        x = next;
    }
    let u = model.command_limit_v;
    (Millimetre::to_metres(u * l1_v), Millimetre::to_metres(u * l1_a))
}

/// Why a sample was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refusal {
    /// Outside the stroke plus the margin.
    OutsideStroke { position_m: f64 },
    /// Faster than the axis can move since the last accepted sample.
    TooFast { velocity_m_s: f64 },
    /// A change of speed the axis cannot make.
    TooSudden { acceleration_m_s2: f64 },
    /// Not newer than the last accepted sample (`step_s` ≤ 0).
    StampNotNewer { step_s: f64 },
    /// Further ahead of the last accepted stamp than the receipt clock moved.
    StampAhead { lead_s: f64 },

}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::OutsideStroke { position_m } => write!(f, "position {position_m} m is outside the stroke plus plausibility.position_margin_m"),
            Refusal::TooFast { velocity_m_s } => write!(f, "implies {velocity_m_s:.4} m/s, above plausibility.velocity_max_m_s"),
            Refusal::TooSudden { acceleration_m_s2 } => write!(f, "implies {acceleration_m_s2:.1} m/s², above plausibility.acceleration_max_m_s2"),
            Refusal::StampNotNewer { step_s } => write!(f, "stamp is {:.6} s older than the last accepted sample's", -step_s),
            Refusal::StampAhead { lead_s } => write!(f, "stamp runs {lead_s:.6} s ahead of the receipt clock (plausibility.stamp_lead_max_s)"),

        }
    }
}

/// The gate's verdict on one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Believe it: run the cycle at `time_s` of the controller's timeline, `interval_s` after the
    /// previous accepted sample (the nominal period for the first and at a resync).
    Accepted { time_s: f64, interval_s: f64, resynced: bool },
    Refused(Refusal),
}

/// How fast the floor of `received − stamp` may rise (the source's clock running slow) [s/s].
const CLOCK_DRIFT_MAX: f64 = 1e-3;

#[derive(Clone, Copy, Debug)]
struct Seen {
    stamp_s: f64,
    received_s: f64,
    position_m: f64,
    /// From the step before it; NaN when unknown.
    velocity_m_s: f64,
    interval_s: f64,
}

/// Seconds on one clock, counted from the first time given, in whole nanoseconds.
///
/// The system clock's stamps are 1.8·10⁹ s: as f64 seconds they resolve only 0.24 µs. A
/// real-time loop's reference then moved by up to 0.15 µm on the paper's sine, and its times
/// differed from feed_sim's (whose stamps count from 0) in the last bits, which the encoder's
/// 1 µm steps amplify into another trajectory: feed_sim replaying the loop's own command timing
/// could not reproduce precision.yaml's µm. Counted from the first sample, the node's times are
/// feed_sim's to the bit. The gate only ever compares times of one clock, or the difference of
/// two clocks with its learnt latency, so each clock's origin is its own.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timeline {
    origin_ns: Option<i64>,
}

impl Timeline {
    /// `nanos` [ns on the clock] in seconds since the first time this timeline was given.
    pub fn seconds(&mut self, nanos: i64) -> f64 {
        let origin_ns = *self.origin_ns.get_or_insert(nanos);
        Time::from_nanos(nanos.saturating_sub(origin_ns)).to_secs_f64()
    }
}

/// The plausibility check's state: the last accepted sample and a run of consistent refusals.
#[derive(Clone, Debug)]
pub struct SampleGate {
    limits: SampleLimits,
    last: Option<Seen>,
    /// The controller's timeline is `stamp + offset`; the offset changes only at a resync.
    offset_s: f64,
    last_time_s: f64,
    /// Consistent refused samples: the newest, how many, the first one's receipt time.
    run: Option<(Seen, u32, f64)>,
    /// The floor of `received − stamp` over accepted samples [s]: a stamp ahead of it is refused.
    latency_floor_s: f64,
    /// The usual `received − stamp` [s]: the floor, or higher after
    /// [`SampleGate::rebase_usual_latency_on`]. Lateness is judged against it, never a refusal: a
    /// sample fresher than the usual is welcome (after a stall the first answered sample may
    /// still have been a stale one of the backlog).
    usual_latency_s: f64,
}

impl SampleGate {
    pub fn new(limits: SampleLimits) -> SampleGate {
        SampleGate { limits, last: None, offset_s: 0.0, last_time_s: f64::NAN, run: None, latency_floor_s: f64::NAN, usual_latency_s: f64::NAN }
    }

    pub fn limits(&self) -> &SampleLimits {
        &self.limits
    }

    /// New limits between two cycles; what was seen stays.
    pub fn set_limits(&mut self, limits: SampleLimits) {
        self.limits = limits;
    }

    /// How much later than usual a sample stamped `stamp_s` arrives at `received_s`: its
    /// `received − stamp` above the floor [s] (0 before the first accepted sample).
    pub fn lateness_s(&self, stamp_s: f64, received_s: f64) -> f64 {
        match self.last {
            Some(last) => (received_s - stamp_s) - (self.usual_latency_s + (received_s - last.received_s) * CLOCK_DRIFT_MAX),
            None => 0.0,
        }
    }

    /// The `received − stamp` of a sample stamped `stamp_s`, received at `received_s`, becomes
    /// the usual latency: it came late and no fresher one followed (the source's latency or its
    /// clock's offset has grown: a lockstep plant on its own clock that ran slower than real time,
    /// a longer network path), or it came at its source's own pace however late, accepted or not
    /// ([`BacklogPace`]: a source whose clock stepped back, whose samples then reach the resync
    /// without a wait each). The floor stays: a fresher sample that follows after all is accepted,
    /// not "ahead" (a fresh-clone CI run refused 79 samples after a 2 s stall when the floor moved
    /// with it).
    pub fn rebase_usual_latency_on(&mut self, stamp_s: f64, received_s: f64) {
        if self.last.is_some() {
            self.usual_latency_s = received_s - stamp_s;
        }
    }

    /// Stamp [s] of the last accepted sample.
    pub fn last_stamp_s(&self) -> Option<f64> {
        self.last.map(|s| s.stamp_s)
    }

    /// Judges a sample stamped `stamp_s`, received at `received_s` (the node's clock) at
    /// `position_m` (finite).
    pub fn check(&mut self, stamp_s: f64, received_s: f64, position_m: f64) -> Verdict {
        let l = self.limits;
        if !(position_m >= l.position_min_m && position_m <= l.position_max_m) {
            return Verdict::Refused(Refusal::OutsideStroke { position_m });
        }
        let seen = Seen { stamp_s, received_s, position_m, velocity_m_s: f64::NAN, interval_s: f64::NAN };
        let Some(last) = self.last else {
            return self.accept(seen, l.period_s, false);
        };
        let lead = self.latency_floor_s + (received_s - last.received_s) * CLOCK_DRIFT_MAX - (received_s - stamp_s);
        let checked = if lead > l.stamp_lead_max_s { Err(Refusal::StampAhead { lead_s: lead }) } else { self.follows(&last, &seen) };
        match checked {
            Ok(seen) => {
                let interval = seen.interval_s;
                self.run = None;
                self.accept(seen, interval, false)
            }
            Err(refusal) => {
                let run = match self.run {
                    Some((prev, n, first)) => match self.follows(&prev, &seen) {
                        Ok(s) => (s, n + 1, first),
                        Err(_) => (seen, 1, received_s),
                    },
                    None => (seen, 1, received_s),
                };
                let n = l.resync_samples.max(1);
                if run.1 >= n && received_s - run.2 >= 0.5 * f64::from(n - 1) * l.period_s {
                    self.run = None;
                    // The timeline continues one period after the last accepted cycle.
                    self.offset_s = self.last_time_s + l.period_s - stamp_s;
                    return self.accept(run.0, l.period_s, true);
                }
                self.run = Some(run);
                Verdict::Refused(refusal)
            }
        }
    }

    /// Whether `next` may follow `prev`: a newer stamp, then motion. On success `next` with its
    /// velocity and interval filled in.
    fn follows(&self, prev: &Seen, next: &Seen) -> Result<Seen, Refusal> {
        let l = &self.limits;
        let step = next.stamp_s - prev.stamp_s;
        if !(step > 0.0) {
            return Err(Refusal::StampNotNewer { step_s: step });
        }
        let dy = next.position_m - prev.position_m;
        if dy.abs() > l.velocity_max_m_s * step + l.position_noise_m {
            return Err(Refusal::TooFast { velocity_m_s: dy / step });
        }
        if prev.velocity_m_s.is_finite() {
            // The previous velocity is the mean over its own interval, i.e. the velocity half
            // that interval before `prev`: under an acceleration a the deviation from the
            // prediction is a·step·(step + prev.interval)/2.
            let deviation = dy - prev.velocity_m_s * step;
            let lever = 0.5 * step * (step + prev.interval_s);
            // The previous velocity carries the noise of two positions over its own interval.
            let noise = l.position_noise_m * (1.0 + 2.0 * step / prev.interval_s);
            if deviation.abs() > l.acceleration_max_m_s2 * lever + noise {
                return Err(Refusal::TooSudden { acceleration_m_s2: deviation / lever });
            }
        }
        Ok(Seen { velocity_m_s: dy / step, interval_s: step, ..*next })
    }

    fn accept(&mut self, seen: Seen, interval_s: f64, resynced: bool) -> Verdict {
        let latency = seen.received_s - seen.stamp_s;
        let drifted = |floor: f64| match self.last {
            Some(last) if !resynced => latency.min(floor + (seen.received_s - last.received_s) * CLOCK_DRIFT_MAX),
            _ => latency,
        };
        (self.latency_floor_s, self.usual_latency_s) = (drifted(self.latency_floor_s), drifted(self.usual_latency_s));
        self.last = Some(seen);
        let time_s = seen.stamp_s + self.offset_s;
        self.last_time_s = time_s;
        Verdict::Accepted { time_s, interval_s, resynced }
    }
}

/// Whether late samples still come out of a backlog (the node stood still, the samples of that
/// time queued) or at their source's own pace: the node waits for the newest of a backlog, but a
/// source whose clock stepped back is "late" for good and its samples are as fresh as it gets.
/// A backlog is handed over faster than it was taken, so its newest sample gets less late; the
/// pace is judged over `span_s` of stamps, so a pause inside a backlog followed by one sample
/// is not taken for it.
#[derive(Clone, Copy, Debug)]
pub struct BacklogPace {
    span_s: f64,
    /// Lateness and stamp of the sample the current span starts at [s].
    from: (f64, f64),
    /// Stamp of the newest sample seen [s].
    newest_stamp_s: f64,
}

impl BacklogPace {
    pub fn new(lateness_s: f64, stamp_s: f64, span_s: f64) -> BacklogPace {
        BacklogPace { span_s, from: (lateness_s, stamp_s), newest_stamp_s: stamp_s }
    }

    /// A sample `lateness_s` late and stamped `stamp_s` is the newest now: `false` once the
    /// samples come at the source's pace (they got fresher by less than half their stamps'
    /// advance over the span).
    pub fn still_backlog(&mut self, lateness_s: f64, stamp_s: f64) -> bool {
        if stamp_s <= self.newest_stamp_s {
            return true;
        }
        self.newest_stamp_s = stamp_s;
        let (from_lateness_s, from_stamp_s) = self.from;
        let advance_s = stamp_s - from_stamp_s;
        if advance_s < self.span_s {
            return true;
        }
        self.from = (lateness_s, stamp_s);
        from_lateness_s - lateness_s >= 0.5 * advance_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ControllerConfig;

    const DT: f64 = 1e-3;

    #[test]
    fn epoch_stamps_become_the_times_feed_sim_counts_from_zero() {
        // A run started at an epoch time: as f64 seconds its stamps are 0.24 µs apart at best.
        let start_ns = 1_797_000_000_123_456_789_i64;
        let mut timeline = Timeline::default();
        let mut worst_epoch_error_s = 0.0f64;
        for k in 0..20_000_i64 {
            let stamp_ns = start_ns + k * 1_000_000;
            let sim_s = Time::from_nanos(k * 1_000_000).to_secs_f64();
            assert_eq!(timeline.seconds(stamp_ns).to_bits(), sim_s.to_bits(), "sample {k}");
            let epoch_s = Time::from_nanos(stamp_ns).to_secs_f64() - Time::from_nanos(start_ns).to_secs_f64();
            worst_epoch_error_s = worst_epoch_error_s.max((epoch_s - sim_s).abs());
        }
        assert!(worst_epoch_error_s > 5e-8, "the epoch seconds were exact to {worst_epoch_error_s} s: the test shows nothing");
        // Earlier times (a clock stepped back) are negative, not wrapped.
        assert!((timeline.seconds(start_ns - 2_000_000) + 2e-3).abs() < 1e-15);
    }

    fn limits() -> SampleLimits {
        let cfg = ControllerConfig::paper_defaults();
        cfg.sample_limits
    }

    /// Feeds samples of a sine (1 kHz, stamps = receipt) and returns the gate.
    fn running(n: usize) -> SampleGate {
        let mut g = SampleGate::new(limits());
        for k in 0..n {
            let t = k as f64 * DT;
            assert!(matches!(g.check(t, t, y(t)), Verdict::Accepted { .. }), "sample {k}");
        }
        g
    }

    fn y(t: f64) -> f64 {
        0.05 * (4.0 * std::f64::consts::PI * t).sin()
    }

    #[test]
    fn reachable_motion_bounds_the_step_response_and_matches_the_closed_form() {
        let model = ControllerConfig::paper_defaults().model;
        let (v, a) = reachable_motion(&model);
        // ∫|e^{−σt} sin ωt| dt = ω/(σ²+ω²)·coth(πσ/2ω): the velocity bound in closed form.
        let (sigma, omega) = (0.5 * model.a1, (model.a0 - 0.25 * model.a1 * model.a1).sqrt());
        let closed = model.command_limit_v * model.gain / omega * omega / (sigma * sigma + omega * omega)
            / (std::f64::consts::PI * sigma / (2.0 * omega)).tanh();
        assert!((v - closed / 1000.0).abs() < 1e-4 * v, "{v} vs {}", closed / 1000.0);
        // Above the 10 V step's peak speed: DC 1.99 m/s with 56 % overshoot (ζ = 0.179).
        let dc = model.command_limit_v * model.gain / model.a0 / 1000.0;
        let zeta = sigma / model.a0.sqrt();
        let step_peak = dc * (1.0 + (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp());
        assert!(v > step_peak && v < 3.0 * step_peak, "{v} m/s vs step peak {step_peak}");
        // The acceleration bound exceeds the step's initial slope of acceleration over a half cycle.
        assert!(a > 100.0 && a < 2000.0, "{a} m/s²");
        eprintln!("reachable: {v} m/s, {a} m/s²");
    }

    #[test]
    fn reachable_motion_of_a_barely_damped_model_is_unbounded_and_quick() {
        let paper = ControllerConfig::paper_defaults().model;
        // (a1 ≤ 0 does not pass the model's validation; a vanishing one does.)
        for a1 in [1e-12, 1e-6] {
            let started = std::time::Instant::now();
            let model = PlantModel::new(paper.gain, a1, paper.a0, paper.command_limit_v).unwrap();
            assert_eq!(reachable_motion(&model), (f64::INFINITY, f64::INFINITY), "a1 = {a1}");
            assert!(started.elapsed() < std::time::Duration::from_millis(100), "a1 = {a1}: {:?}", started.elapsed());
        }
    }

    #[test]
    fn absurd_positions_are_refused_and_change_nothing() {
        let mut g = running(100);
        let t = 100.0 * DT;
        for bad in [1e300, -1e300, 1.0, -0.5] {
            assert!(matches!(g.check(t, t, bad), Verdict::Refused(Refusal::OutsideStroke { .. })), "{bad}");
        }
        // Inside the stroke but 20 mm away from 0.1 ms of motion: too fast.
        assert!(matches!(g.check(t, t, y(t) + 0.02), Verdict::Refused(Refusal::TooFast { .. })));
        // 2 mm off in 1 ms: a speed the axis has (2 m/s), an acceleration it does not (2000 m/s²).
        assert!(matches!(g.check(t, t, y(t) + 0.002), Verdict::Refused(Refusal::TooSudden { .. })));
        // The true sample is accepted after all of them.
        assert!(matches!(g.check(t, t, y(t)), Verdict::Accepted { time_s, .. } if time_s == t));
    }

    #[test]
    fn quantisation_noise_at_the_fastest_rate_is_not_refused() {
        let mut l = limits();
        l.period_s = 1.0 / 20_000.0;
        let mut g = SampleGate::new(l);
        for k in 0..2000 {
            let t = k as f64 * l.period_s;
            // 1 µm quantisation of the sine, plus a ±1 µm dither.
            let q = (y(t) * 1e6).round() / 1e6 + if k % 2 == 0 { 1e-6 } else { -1e-6 };
            assert!(matches!(g.check(t, t, q), Verdict::Accepted { .. }), "sample {k}");
        }
    }

    #[test]
    fn a_future_stamp_is_refused_and_does_not_latch() {
        let mut g = running(100);
        let t = 100.0 * DT;
        assert!(matches!(g.check(t + 1000.0, t, y(t)), Verdict::Refused(Refusal::StampAhead { .. })));
        for k in 100..120 {
            let t = k as f64 * DT;
            let v = g.check(t, t, y(t));
            assert!(matches!(v, Verdict::Accepted { time_s, resynced: false, .. } if time_s == t), "sample {k}: {v:?}");
        }
    }

    #[test]
    fn samples_queued_while_this_process_was_stopped_are_accepted_and_do_not_resync() {
        let mut g = running(100);
        // Stopped 0.75 s: the samples of that time arrive together within a millisecond, late,
        // in order (the node answers only the newest of those it finds queued).
        for k in 100..850 {
            let t = k as f64 * DT;
            let v = g.check(t, 0.85 + (k - 100) as f64 * 1e-6, y(t));
            assert!(matches!(v, Verdict::Accepted { resynced: false, .. }), "{k}: {v:?}");
        }
    }

    #[test]
    fn a_backlog_is_drained_and_a_stepped_back_source_is_not_waited_for() {
        let span = 5.0 * DT;
        // A 2 s backlog handed over at 10 samples per 0.2 ms poll, then live samples.
        let mut p = BacklogPace::new(2.0, 0.0, span);
        let mut received = 2.0;
        for k in 1..=1990 {
            let stamp = k as f64 * DT;
            if k % 10 == 0 {
                received += 2e-4;
            }
            assert!(p.still_backlog(received - stamp, stamp), "backlog sample {k}");
        }
        // A pause of 3 ms inside it, then one sample: still a backlog.
        assert!(p.still_backlog(received + 3e-3 - 1.991, 1.991));
        // A source 0.2 s behind for good: at its pace, judged after the span.
        let mut p = BacklogPace::new(0.2, 10.0, span);
        let first_paced = (1..=10).find(|&k| !p.still_backlog(0.2, 10.0 + k as f64 * DT));
        assert_eq!(first_paced, Some(5));
        // Older samples (repairs) change nothing.
        let mut p = BacklogPace::new(0.2, 10.0, span);
        assert!(p.still_backlog(0.3, 9.0));
    }

    #[test]
    fn a_stale_sample_taken_for_the_newest_does_not_make_fresh_ones_ahead() {
        let mut g = running(100);
        // Stopped 2 s; the node took a sample of the backlog, 0.65 s old, for the newest (the
        // burst paused) and rebased the usual latency on it. The fresh samples that follow are
        // accepted at once, and are not late.
        let stale = 1.45;
        assert!(matches!(g.check(stale, 2.1, y(stale)), Verdict::Accepted { .. }));
        assert!(g.lateness_s(stale, 2.1) > 0.6);
        g.rebase_usual_latency_on(stale, 2.1);
        assert!(g.lateness_s(stale, 2.1).abs() < 1e-9);
        for k in 0..20 {
            let t = 2.1 + k as f64 * DT;
            let v = g.check(t, t, y(stale)); // the axis stood while the controller was stopped
            assert!(matches!(v, Verdict::Accepted { resynced: false, .. }), "fresh sample {k}: {v:?}");
            assert!(g.lateness_s(t, t) <= 1e-9, "fresh sample {k} judged late");
        }
    }

    #[test]
    fn a_burst_of_consistent_refused_samples_does_not_resync() {
        let mut g = running(100);
        // 50 samples with a stepped-back clock, all received within 50 µs: no new truth yet.
        for i in 0..50u32 {
            let v = g.check(-1.0 + f64::from(i) * DT, 0.1 + f64::from(i) * 1e-6, y(0.1));
            assert!(matches!(v, Verdict::Refused(Refusal::StampNotNewer { .. })), "{i}: {v:?}");
        }
    }

    #[test]
    fn a_source_paused_for_seconds_resumes_at_once() {
        let mut g = running(100);
        // 5 s without samples, then the stamps 5 s on, received 5 s later.
        let t = 5.1;
        assert!(matches!(g.check(t, t, y(t).clamp(-0.02, 0.02)), Verdict::Accepted { resynced: false, .. }));
    }

    #[test]
    fn a_clock_stepping_back_resyncs_after_n_samples_and_the_timeline_goes_on() {
        let mut g = running(100);
        let n = g.limits().resync_samples;
        let last_time = 99.0 * DT;
        // The source's clock steps back 10 s; the axis keeps moving.
        for i in 0..n {
            let recv = (100 + i) as f64 * DT;
            let v = g.check(recv - 10.0, recv, y(recv));
            if i + 1 < n {
                assert!(matches!(v, Verdict::Refused(Refusal::StampNotNewer { .. })), "{i}: {v:?}");
            } else {
                assert!(
                    matches!(v, Verdict::Accepted { time_s, interval_s, resynced: true } if (time_s - (last_time + DT)).abs() < 1e-12 && interval_s == DT),
                    "{v:?}"
                );
            }
        }
        // After it, the new clock's samples run on the continued timeline.
        let recv = (100 + n) as f64 * DT;
        match g.check(recv - 10.0, recv, y(recv)) {
            Verdict::Accepted { time_s, interval_s, resynced: false } => {
                assert!((time_s - (last_time + 2.0 * DT)).abs() < 1e-9, "{time_s}");
                assert!((interval_s - DT).abs() < 1e-9);
            }
            v => panic!("{v:?}"),
        }
    }

    #[test]
    fn samples_outside_the_stroke_never_resync() {
        let mut g = running(10);
        for k in 10..100 {
            let t = k as f64 * DT;
            assert!(matches!(g.check(t, t, 1.0), Verdict::Refused(_)), "{k}");
        }
    }
}
