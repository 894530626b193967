//! The reference generator: the waveforms of a `ReferenceProfile` (hold, step, ramp, sine) with
//! analytic first and second derivatives, and moves to a position (the streamed setpoint, the
//! drill cycle's phases, a restart after a stall) through the jerk-limited trajectory generator
//! ([`crate::trajectory`]). SI units (m, m/s, m/s², s).
//!
//! A profile is validated whole before it replaces the running one (finite fields, a known
//! waveform, frequency ≥ 0, the whole trajectory inside the stroke, its own motion within the
//! `limits.*`: a sine's peak velocity A·ω, acceleration A·ω² and jerk A·ω³, a ramp's speed); a
//! rejected profile changes nothing. Its time starts at the first sample after it was accepted.
//! The step and hold waveforms and a profile's entry (a sine starts at velocity A·ω) stay the
//! test signals they are (the paper's step response); a setpoint is never jumped to: it is reached
//! by a [`Move`] from the present reference at the limits.

use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

use crate::trajectory::{LimitError, Limits, MotionState, Move};

/// The waveforms a `ReferenceProfile` may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Waveform {
    /// `r = offset`.
    Hold,
    /// `r = offset + amplitude` from the start of the profile.
    Step,
    /// From `offset` to `offset + amplitude` at constant speed over `duration`, then hold.
    Ramp,
    /// `r = offset + amplitude·sin(2π·frequency·t + phase)`; for `duration > 0` it then holds its
    /// value at `t = duration` (`duration = 0`: forever).
    Sine,
}

impl Waveform {
    pub const NAMES: [&'static str; 4] = ["hold", "step", "ramp", "sine"];

    pub fn name(self) -> &'static str {
        match self {
            Waveform::Hold => "hold",
            Waveform::Step => "step",
            Waveform::Ramp => "ramp",
            Waveform::Sine => "sine",
        }
    }
}

impl fmt::Display for Waveform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Waveform {
    type Err = ReferenceError;
    fn from_str(s: &str) -> Result<Waveform, ReferenceError> {
        match s {
            "hold" => Ok(Waveform::Hold),
            "step" => Ok(Waveform::Step),
            "ramp" => Ok(Waveform::Ramp),
            "sine" => Ok(Waveform::Sine),
            other => Err(ReferenceError::UnknownWaveform(other.to_string())),
        }
    }
}

/// Why a profile or setpoint was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    #[error("unknown waveform '{0}': use one of hold, step, ramp, sine")]
    UnknownWaveform(String),
    #[error("{field} must be a finite number, got {value}")]
    NonFinite { field: &'static str, value: f64 },
    #[error("frequency must be ≥ 0 Hz, got {0} Hz")]
    NegativeFrequency(f64),
    #[error("duration must be ≥ 0 s, got {0} s")]
    NegativeDuration(f64),
    #[error("a ramp needs a duration > 0 s (the time to go from offset to offset + amplitude)")]
    RampWithoutDuration,
    #[error("the trajectory spans [{lowest_m} m, {highest_m} m], outside the stroke [{min_m} m, {max_m} m]")]
    OutsideStroke { lowest_m: f64, highest_m: f64, min_m: f64, max_m: f64 },
    #[error("the stroke must satisfy min < max with finite ends, got [{min_m} m, {max_m} m]")]
    BadStroke { min_m: f64, max_m: f64 },
    #[error("a drill cycle is running: references are refused until it ends (cancel it first)")]
    CycleRunning,
    #[error("a {frequency_hz} Hz sine cannot be followed at rate_hz = {rate_hz}: at most {max_hz} Hz ({SAMPLES_PER_PERIOD_MIN} samples per period; faster aliases into a bang-bang command)")]
    TooFastForRate { frequency_hz: f64, rate_hz: f64, max_hz: f64 },
    #[error("the profile exceeds the motion limits: {0}")]
    Limits(#[from] LimitError),
}

/// The allowed travel [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stroke {
    pub min_m: f64,
    pub max_m: f64,
}

impl Stroke {
    pub fn new(min_m: f64, max_m: f64) -> Result<Stroke, ReferenceError> {
        if !(min_m.is_finite() && max_m.is_finite() && min_m < max_m) {
            return Err(ReferenceError::BadStroke { min_m, max_m });
        }
        Ok(Stroke { min_m, max_m })
    }

    pub fn check(&self, lowest_m: f64, highest_m: f64) -> Result<(), ReferenceError> {
        if lowest_m < self.min_m || highest_m > self.max_m {
            return Err(ReferenceError::OutsideStroke { lowest_m, highest_m, min_m: self.min_m, max_m: self.max_m });
        }
        Ok(())
    }
}

/// The fields of a `feed_msgs/msg/ReferenceProfile`, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceProfile {
    pub waveform: Waveform,
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub offset_m: f64,
    pub phase_rad: f64,
    pub duration_s: f64,
}

/// Samples per sine period below which a loop cannot follow it.
pub const SAMPLES_PER_PERIOD_MIN: f64 = 20.0;

/// Whether a loop at `rate_hz` can follow `profile`: a sine needs at least
/// [`SAMPLES_PER_PERIOD_MIN`] samples per period (the motion limits are checked by `validate`).
pub fn check_followable(profile: &ReferenceProfile, rate_hz: f64) -> Result<(), ReferenceError> {
    let max_hz = rate_hz / SAMPLES_PER_PERIOD_MIN;
    match profile.waveform {
        Waveform::Sine if !(profile.frequency_hz <= max_hz) => {
            Err(ReferenceError::TooFastForRate { frequency_hz: profile.frequency_hz, rate_hz, max_hz })
        }
        _ => Ok(()),
    }
}

impl ReferenceProfile {
    /// The paper's experiment: 50 mm, 2 Hz sine about 0.
    pub const PAPER_SINE: ReferenceProfile = ReferenceProfile {
        waveform: Waveform::Sine,
        amplitude_m: 0.05,
        frequency_hz: 2.0,
        offset_m: 0.0,
        phase_rad: 0.0,
        duration_s: 0.0,
    };

    /// A profile from a message's fields; the waveform by name.
    pub fn from_fields(
        waveform: &str,
        amplitude_m: f64,
        frequency_hz: f64,
        offset_m: f64,
        phase_rad: f64,
        duration_s: f64,
    ) -> Result<ReferenceProfile, ReferenceError> {
        Ok(ReferenceProfile { waveform: waveform.parse()?, amplitude_m, frequency_hz, offset_m, phase_rad, duration_s })
    }

    /// Checks the profile on its own, against the stroke and against the motion limits.
    pub fn validate(&self, stroke: &Stroke, limits: &Limits) -> Result<(), ReferenceError> {
        for (field, value) in [
            ("amplitude", self.amplitude_m),
            ("frequency", self.frequency_hz),
            ("offset", self.offset_m),
            ("phase", self.phase_rad),
            ("duration", self.duration_s),
        ] {
            if !value.is_finite() {
                return Err(ReferenceError::NonFinite { field, value });
            }
        }
        if self.frequency_hz < 0.0 {
            return Err(ReferenceError::NegativeFrequency(self.frequency_hz));
        }
        if self.duration_s < 0.0 {
            return Err(ReferenceError::NegativeDuration(self.duration_s));
        }
        if self.waveform == Waveform::Ramp && self.duration_s <= 0.0 {
            return Err(ReferenceError::RampWithoutDuration);
        }
        let (lowest, highest) = self.extent_m();
        stroke.check(lowest, highest)?;
        let (v, a, j) = self.peak_motion();
        limits.check(v, a, j)?;
        Ok(())
    }

    /// Peak |velocity|, |acceleration|, |jerk| of the waveform's own motion (entry jumps aside).
    pub fn peak_motion(&self) -> (f64, f64, f64) {
        let a = self.amplitude_m.abs();
        match self.waveform {
            Waveform::Hold | Waveform::Step => (0.0, 0.0, 0.0),
            Waveform::Ramp => (a / self.duration_s, 0.0, 0.0),
            Waveform::Sine => {
                let omega = TAU * self.frequency_hz;
                (a * omega, a * omega * omega, a * omega * omega * omega)
            }
        }
    }

    /// The lowest and highest position the trajectory visits [m] (for the sine, the full
    /// `offset ± |amplitude|`, whatever the phase and duration: a conservative bound).
    pub fn extent_m(&self) -> (f64, f64) {
        let (o, a) = (self.offset_m, self.amplitude_m);
        match self.waveform {
            Waveform::Hold => (o, o),
            Waveform::Step => (o + a, o + a),
            Waveform::Ramp => (o.min(o + a), o.max(o + a)),
            Waveform::Sine => (o - a.abs(), o + a.abs()),
        }
    }

    /// The reference at `t_s` seconds after the profile started (negative `t_s` counts as 0).
    /// A time of the profile's own clock at which it is at rest, for entering it without a
    /// velocity step: a sine's first crest or trough (whichever is nearer `position_m`; its end
    /// when it ends before), a ramp's start (its velocity step is the ramp itself), any time of
    /// a hold or step (0).
    pub fn rest_time_near_s(&self, position_m: f64) -> f64 {
        if self.waveform != Waveform::Sine {
            return 0.0;
        }
        let omega = TAU * self.frequency_hz;
        let first_at = |phase: f64| (phase - self.phase_rad).rem_euclid(TAU) / omega;
        let (crest_s, trough_s) = (first_at(0.25 * TAU), first_at(0.75 * TAU));
        let crest_nearer = (position_m - (self.offset_m + self.amplitude_m)).abs() <= (position_m - (self.offset_m - self.amplitude_m)).abs();
        let t = if crest_nearer { crest_s } else { trough_s };
        if self.duration_s > 0.0 { t.min(self.duration_s) } else { t }
    }

    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let t = t_s.max(0.0);
        let (o, a) = (self.offset_m, self.amplitude_m);
        match self.waveform {
            Waveform::Hold => ReferenceSample::hold(o),
            Waveform::Step => ReferenceSample::hold(o + a),
            Waveform::Ramp => {
                if t >= self.duration_s {
                    ReferenceSample::hold(o + a)
                } else {
                    let speed = a / self.duration_s;
                    ReferenceSample { position_m: o + speed * t, velocity_m_s: speed, acceleration_m_s2: 0.0 }
                }
            }
            Waveform::Sine => {
                let omega = TAU * self.frequency_hz;
                if self.duration_s > 0.0 && t >= self.duration_s {
                    return ReferenceSample::hold(o + a * (omega * self.duration_s + self.phase_rad).sin());
                }
                let (s, c) = (omega * t + self.phase_rad).sin_cos();
                ReferenceSample {
                    position_m: o + a * s,
                    velocity_m_s: a * omega * c,
                    acceleration_m_s2: -a * omega * omega * s,
                }
            }
        }
    }
}

/// The reference at one sample, SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceSample {
    pub position_m: f64,
    pub velocity_m_s: f64,
    pub acceleration_m_s2: f64,
}

impl ReferenceSample {
    pub fn hold(position_m: f64) -> ReferenceSample {
        ReferenceSample { position_m, velocity_m_s: 0.0, acceleration_m_s2: 0.0 }
    }
}

/// What the generator is following.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReferenceSource {
    /// Nothing given yet: hold the first measured position (a start never jumps).
    HoldMeasured { latched_m: Option<f64> },
    /// A profile; `start_s` is set at the first sample after it was accepted (after the lead-in,
    /// a move to the profile's state at `resume_at_s` of its own time, if a restart gave one).
    Profile { profile: ReferenceProfile, start_s: Option<f64>, lead_in: Option<Move>, from: Option<MotionState>, resume_at_s: f64 },
    /// A move to `position_m` at rest (a setpoint, a phase of the drill cycle), cruising at most
    /// at `cruise_m_s` (0 = the velocity limit); planned at the first sample after it was given,
    /// from `from` (a restart) or else from the reference as it was.
    Setpoint { position_m: f64, cruise_m_s: f64, plan: Option<Move>, from: Option<MotionState> },
}

/// Produces the reference each sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceGenerator {
    stroke: Stroke,
    limits: Limits,
    source: ReferenceSource,
    /// The reference at the last sample and its time (a new move starts from there).
    last: ReferenceSample,
    last_time_s: f64,
}

impl ReferenceGenerator {
    pub fn new(stroke: Stroke, limits: Limits) -> ReferenceGenerator {
        ReferenceGenerator {
            stroke,
            limits,
            source: ReferenceSource::HoldMeasured { latched_m: None },
            last: ReferenceSample::hold(f64::NAN),
            last_time_s: f64::NAN,
        }
    }

    pub fn stroke(&self) -> Stroke {
        self.stroke
    }

    /// A new stroke for profiles accepted from now on (the running one keeps going).
    pub fn set_stroke(&mut self, stroke: Stroke) {
        self.stroke = stroke;
    }

    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// New motion limits for moves planned and profiles accepted from now on (the running move
    /// keeps its plan: limits changed mid-move do not make it jump).
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    pub fn source(&self) -> ReferenceSource {
        self.source
    }

    /// Replaces the running reference with `profile` if it is valid; otherwise changes nothing.
    pub fn set_profile(&mut self, profile: ReferenceProfile) -> Result<(), ReferenceError> {
        profile.validate(&self.stroke, &self.limits)?;
        self.source = ReferenceSource::Profile { profile, start_s: None, lead_in: None, from: None, resume_at_s: 0.0 };
        Ok(())
    }

    /// Moves to `position_m` at the limits if it is finite and inside the stroke; otherwise
    /// changes nothing.
    pub fn set_setpoint(&mut self, position_m: f64) -> Result<(), ReferenceError> {
        self.move_to(position_m, 0.0)
    }

    /// Moves to `position_m` at rest, cruising at most at `cruise_m_s` (0 = the velocity limit),
    /// from the next sample on; refused (nothing changes) outside the stroke or for a non-finite
    /// or negative speed.
    pub fn move_to(&mut self, position_m: f64, cruise_m_s: f64) -> Result<(), ReferenceError> {
        if !position_m.is_finite() {
            return Err(ReferenceError::NonFinite { field: "setpoint", value: position_m });
        }
        if !(cruise_m_s.is_finite() && cruise_m_s >= 0.0) {
            return Err(ReferenceError::NonFinite { field: "cruise velocity (finite, ≥ 0)", value: cruise_m_s });
        }
        self.stroke.check(position_m, position_m)?;
        // A streamed setpoint repeats itself: the move already going there carries on.
        if let ReferenceSource::Setpoint { position_m: p, cruise_m_s: c, .. } = self.source {
            if p == position_m && c == cruise_m_s {
                return Ok(());
            }
        }
        self.source = ReferenceSource::Setpoint { position_m, cruise_m_s, plan: None, from: None };
        Ok(())
    }

    /// After a stall or fault: the reference starts again from the measured `position_m`,
    /// `velocity_m_s` and reaches what it was following within the limits — a move re-planned
    /// from there, a profile after a lead-in move to a state where it is at rest (its clock then runs on
    /// from there: [`ReferenceProfile::rest_time_near_s`]), a
    /// hold at the measured position when nothing was given. Non-finite values change nothing.
    pub fn restart_from(&mut self, position_m: f64, velocity_m_s: f64) {
        if !(position_m.is_finite() && velocity_m_s.is_finite()) {
            return;
        }
        let from = MotionState { position_m, velocity_m_s, acceleration_m_s2: 0.0 };
        match &mut self.source {
            ReferenceSource::HoldMeasured { latched_m } => {
                *latched_m = Some(position_m.clamp(self.stroke.min_m, self.stroke.max_m));
            }
            ReferenceSource::Profile { start_s, lead_in, from: start, .. } => {
                // The lead-in is planned at the next sample (its time is not known here).
                *lead_in = None;
                *start_s = None;
                *start = Some(from);
            }
            ReferenceSource::Setpoint { plan, from: start, .. } => {
                *plan = None;
                *start = Some(from);
            }
        }
    }

    /// Whether the running reference is at rest where it is going from `time_s` on (a move
    /// finished, a hold; a profile is never done).
    pub fn settled_at(&self, time_s: f64) -> bool {
        match &self.source {
            ReferenceSource::HoldMeasured { .. } => true,
            ReferenceSource::Profile { .. } => false,
            ReferenceSource::Setpoint { plan, .. } => plan.is_some_and(|m| m.finished_at(time_s)),
        }
    }

    /// The reference at another time `time_s` of the running source, without changing anything
    /// (for the feed-forward and the friction sign ahead of the present sample; call after
    /// [`ReferenceGenerator::sample`] of this cycle, which starts a new profile's clock).
    pub fn peek(&self, time_s: f64) -> ReferenceSample {
        match &self.source {
            ReferenceSource::HoldMeasured { latched_m } => ReferenceSample::hold(latched_m.unwrap_or(f64::NAN)),
            ReferenceSource::Profile { profile, start_s, lead_in, resume_at_s, .. } => match (lead_in, start_s) {
                (Some(m), _) if !m.finished_at(time_s) => m.sample(time_s).into(),
                (Some(m), None) => profile.sample(time_s - m.end_time_s() + resume_at_s),
                _ => profile.sample(time_s - start_s.unwrap_or(time_s - resume_at_s)),
            },
            ReferenceSource::Setpoint { position_m, plan, .. } => match plan {
                Some(m) => m.sample(time_s).into(),
                None => ReferenceSample::hold(*position_m),
            },
        }
    }

    /// The reference at time `time_s`. `measured_m` is used only while no reference was given
    /// (the first finite one is held) and for a move given before any reference was sampled.
    pub fn sample(&mut self, time_s: f64, measured_m: f64) -> ReferenceSample {
        let last = if self.last.position_m.is_finite() { Some((self.last_time_s, self.last)) } else { None };
        let limits = self.limits;
        let sample = match &mut self.source {
            ReferenceSource::HoldMeasured { latched_m } => {
                if latched_m.is_none() && measured_m.is_finite() {
                    *latched_m = Some(measured_m.clamp(self.stroke.min_m, self.stroke.max_m));
                }
                ReferenceSample::hold(latched_m.unwrap_or(f64::NAN))
            }
            ReferenceSource::Profile { profile, start_s, lead_in, from, resume_at_s } => {
                if let Some(s) = from.take() {
                    // Rejoin where the profile itself is at rest (a sine at the crest or trough
                    // nearer the axis): entering a sine at its start is a velocity step of
                    // A·ω (0.63 m/s for the paper's), tens of saturated cycles after every stall.
                    *resume_at_s = profile.rest_time_near_s(s.position_m);
                    let entry = profile.sample(*resume_at_s).position_m;
                    *lead_in = Some(Move::plan(time_s, s.position_m, s.velocity_m_s, entry, 0.0, &limits));
                }
                if let Some(m) = lead_in {
                    m.advance(time_s);
                    if !m.finished_at(time_s) {
                        let s = m.sample(time_s).into();
                        return self.remember(time_s, s);
                    }
                    *lead_in = None;
                }
                let start = *start_s.get_or_insert(time_s - *resume_at_s);
                profile.sample(time_s - start)
            }
            ReferenceSource::Setpoint { position_m, cruise_m_s, plan, from } => {
                let m = plan.get_or_insert_with(|| {
                    let (t0, s) = match (from.take(), last) {
                        (Some(s), _) => (time_s, s),
                        (None, Some((t, r))) => (t, MotionState { position_m: r.position_m, velocity_m_s: r.velocity_m_s, acceleration_m_s2: 0.0 }),
                        (None, None) => (time_s, MotionState { position_m: measured_m, velocity_m_s: 0.0, acceleration_m_s2: 0.0 }),
                    };
                    if s.position_m.is_finite() {
                        Move::plan(t0, s.position_m, s.velocity_m_s, *position_m, *cruise_m_s, &limits)
                    } else {
                        Move::plan(time_s, *position_m, 0.0, *position_m, *cruise_m_s, &limits)
                    }
                });
                m.advance(time_s);
                m.sample(time_s).into()
            }
        };
        self.remember(time_s, sample)
    }

    fn remember(&mut self, time_s: f64, sample: ReferenceSample) -> ReferenceSample {
        self.last = sample;
        self.last_time_s = time_s;
        sample
    }
}

impl From<MotionState> for ReferenceSample {
    fn from(s: MotionState) -> ReferenceSample {
        ReferenceSample { position_m: s.position_m, velocity_m_s: s.velocity_m_s, acceleration_m_s2: s.acceleration_m_s2 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke() -> Stroke {
        Stroke::new(-0.1, 0.1).unwrap()
    }

    fn profile(waveform: Waveform) -> ReferenceProfile {
        ReferenceProfile { waveform, amplitude_m: 0.02, frequency_hz: 3.0, offset_m: 0.01, phase_rad: 0.4, duration_s: 0.5 }
    }

    #[test]
    fn derivatives_are_the_derivatives() {
        // Central differences of the position and velocity agree with the analytic derivatives.
        for w in [Waveform::Hold, Waveform::Step, Waveform::Ramp, Waveform::Sine] {
            let mut p = profile(w);
            p.duration_s = if w == Waveform::Ramp { 0.5 } else { 0.0 };
            let h = 1e-6;
            for t in [0.013, 0.11, 0.37] {
                let (a, b, c) = (p.sample(t - h), p.sample(t), p.sample(t + h));
                let v = (c.position_m - a.position_m) / (2.0 * h);
                let acc = (c.velocity_m_s - a.velocity_m_s) / (2.0 * h);
                assert!((v - b.velocity_m_s).abs() < 1e-6, "{w} t={t}: {v} vs {}", b.velocity_m_s);
                assert!((acc - b.acceleration_m_s2).abs() < 1e-4, "{w} t={t}: {acc} vs {}", b.acceleration_m_s2);
            }
        }
    }

    #[test]
    fn ramp_goes_from_offset_to_offset_plus_amplitude_then_holds() {
        let p = profile(Waveform::Ramp);
        assert_eq!(p.sample(0.0).position_m, 0.01);
        assert!((p.sample(0.25).position_m - 0.02).abs() < 1e-15);
        assert_eq!(p.sample(0.5), ReferenceSample::hold(0.03));
        assert_eq!(p.sample(7.0), ReferenceSample::hold(0.03));
        assert!((p.sample(0.1).velocity_m_s - 0.04).abs() < 1e-15);
    }

    #[test]
    fn step_and_hold_levels() {
        assert_eq!(profile(Waveform::Step).sample(1.0), ReferenceSample::hold(0.03));
        assert_eq!(profile(Waveform::Hold).sample(1.0), ReferenceSample::hold(0.01));
    }

    #[test]
    fn sine_with_duration_holds_its_last_value() {
        let p = profile(Waveform::Sine);
        let end = p.sample(0.5 - 1e-12).position_m;
        let after = p.sample(2.0);
        assert!((after.position_m - end).abs() < 1e-9);
        assert_eq!(after.velocity_m_s, 0.0);
    }

    #[test]
    fn time_starts_when_the_profile_is_accepted() {
        let mut g = ReferenceGenerator::new(stroke(), Limits::DEFAULT);
        assert_eq!(g.sample(0.0, 0.004).position_m, 0.004, "no reference yet: hold the measured position");
        assert_eq!(g.sample(1.0, 0.05).position_m, 0.004, "latched once");
        g.set_profile(ReferenceProfile::PAPER_SINE).unwrap();
        let first = g.sample(10.0, 0.0);
        assert_eq!(first.position_m, 0.0);
        let later = g.sample(10.125, 0.0);
        assert!((later.position_m - 0.05).abs() < 1e-12, "quarter period of 2 Hz after the start");
    }

    #[test]
    fn invalid_profiles_are_refused_and_change_nothing() {
        let mut g = ReferenceGenerator::new(stroke(), Limits::DEFAULT);
        g.set_setpoint(0.02).unwrap();
        let cases = [
            (ReferenceProfile { amplitude_m: f64::NAN, ..ReferenceProfile::PAPER_SINE }, "finite"),
            (ReferenceProfile { frequency_hz: -1.0, ..ReferenceProfile::PAPER_SINE }, "frequency"),
            (ReferenceProfile { amplitude_m: 0.2, ..ReferenceProfile::PAPER_SINE }, "outside the stroke"),
            (ReferenceProfile { offset_m: 0.06, ..ReferenceProfile::PAPER_SINE }, "outside the stroke"),
            (ReferenceProfile { waveform: Waveform::Ramp, duration_s: 0.0, ..ReferenceProfile::PAPER_SINE }, "duration > 0"),
            (ReferenceProfile { duration_s: -1.0, ..ReferenceProfile::PAPER_SINE }, "duration"),
            (ReferenceProfile { phase_rad: f64::INFINITY, ..ReferenceProfile::PAPER_SINE }, "phase"),
        ];
        for (p, needle) in cases {
            let err = g.set_profile(p).unwrap_err().to_string();
            assert!(err.contains(needle), "{p:?}: {err}");
            assert!(matches!(g.source(), ReferenceSource::Setpoint { position_m, .. } if position_m == 0.02));
        }
        assert!(matches!(g.set_setpoint(0.5), Err(ReferenceError::OutsideStroke { .. })));
        assert!(matches!(g.set_setpoint(f64::NAN), Err(ReferenceError::NonFinite { .. })));
        assert!(matches!(g.source(), ReferenceSource::Setpoint { position_m, .. } if position_m == 0.02));
        assert!(matches!("square".parse::<Waveform>(), Err(ReferenceError::UnknownWaveform(_))));
        assert!(Stroke::new(0.1, -0.1).is_err());
    }

    #[test]
    fn a_restart_ramps_from_the_measured_state_into_the_reference_within_the_limits() {
        let limits = Limits::DEFAULT;
        let dt = 1e-3;
        // A setpoint: re-planned from where the axis was found (stalled 5 mm short).
        let mut g = ReferenceGenerator::new(stroke(), limits);
        g.set_setpoint(0.02).unwrap();
        for k in 0..10 {
            g.sample(k as f64 * dt, 0.0);
        }
        g.restart_from(0.015, 0.0);
        let first = g.sample(0.01, 0.015);
        assert!((first.position_m - 0.015).abs() < 1e-12 && first.velocity_m_s == 0.0, "{first:?}");
        let mut k = 11;
        while !g.settled_at(k as f64 * dt) {
            let s = g.sample(k as f64 * dt, f64::NAN);
            assert!(s.velocity_m_s.abs() <= limits.max_velocity_m_s && s.acceleration_m_s2.abs() <= limits.max_acceleration_m_s2 * (1.0 + 1e-9));
            k += 1;
            assert!(k < 1000, "never arrived");
        }
        assert_eq!(g.sample(k as f64 * dt, f64::NAN), ReferenceSample::hold(0.02));
        // A profile: a lead-in move to the sine's crest (nearer 30 mm than its trough), then the
        // sine from there, at rest: no velocity step.
        g.set_profile(ReferenceProfile::PAPER_SINE).unwrap();
        g.sample(1.0, 0.0);
        g.restart_from(0.03, 0.0);
        assert!((g.sample(1.001, 0.03).position_m - 0.03).abs() < 1e-12);
        let mut t = 1.001;
        while matches!(g.source(), ReferenceSource::Profile { lead_in: Some(_), .. }) {
            t += dt;
            g.sample(t, f64::NAN);
            assert!(t < 2.0);
        }
        let start = match g.source() {
            ReferenceSource::Profile { start_s: Some(s), .. } => s,
            other => panic!("{other:?}"),
        };
        let entry = g.sample(start + 0.125, f64::NAN);
        assert!((entry.position_m - 0.05).abs() < 1e-12 && entry.velocity_m_s.abs() < 1e-9, "the sine from its crest: {entry:?}");
        assert!((g.sample(start + 0.375, f64::NAN).position_m + 0.05).abs() < 1e-12, "then on as the sine");
        // From below the middle, the trough is nearer.
        g.restart_from(-0.02, 0.0);
        let mut t = start + 1.0;
        g.sample(t, -0.02);
        while matches!(g.source(), ReferenceSource::Profile { lead_in: Some(_), .. }) {
            t += dt;
            g.sample(t, f64::NAN);
        }
        let s = g.sample(t + dt, f64::NAN);
        // One sample after the trough: the velocity one sample of its 7.9 m/s² gives, no more.
        assert!((s.position_m + 0.05).abs() < 1e-5 && s.velocity_m_s.abs() <= 7.9 * dt * 1.01, "the trough: {s:?}");
        // Nothing measured: nothing changes.
        let before = g.source();
        g.restart_from(f64::NAN, 0.0);
        assert_eq!(g.source(), before);
    }
}
