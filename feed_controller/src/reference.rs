//! The reference generator: the waveforms of a `ReferenceProfile` (hold, step, ramp, sine) with
//! analytic first and second derivatives, and the streamed setpoint. SI units (m, m/s, m/s², s).
//!
//! A profile is validated whole before it replaces the running one (finite fields, a known
//! waveform, frequency ≥ 0, the whole trajectory inside the stroke); a rejected profile changes
//! nothing. Its time starts at the first sample after it was accepted.

use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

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

    fn check(&self, lowest_m: f64, highest_m: f64) -> Result<(), ReferenceError> {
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

    /// Checks the profile on its own and against the stroke.
    pub fn validate(&self, stroke: &Stroke) -> Result<(), ReferenceError> {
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
        stroke.check(lowest, highest)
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
    /// A profile; `start_s` is set at the first sample after it was accepted.
    Profile { profile: ReferenceProfile, start_s: Option<f64> },
    /// A streamed setpoint: hold it.
    Setpoint { position_m: f64 },
}

/// Produces the reference each sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceGenerator {
    stroke: Stroke,
    source: ReferenceSource,
}

impl ReferenceGenerator {
    pub fn new(stroke: Stroke) -> ReferenceGenerator {
        ReferenceGenerator { stroke, source: ReferenceSource::HoldMeasured { latched_m: None } }
    }

    pub fn stroke(&self) -> Stroke {
        self.stroke
    }

    /// A new stroke for profiles accepted from now on (the running one keeps going).
    pub fn set_stroke(&mut self, stroke: Stroke) {
        self.stroke = stroke;
    }

    pub fn source(&self) -> ReferenceSource {
        self.source
    }

    /// Replaces the running reference with `profile` if it is valid; otherwise changes nothing.
    pub fn set_profile(&mut self, profile: ReferenceProfile) -> Result<(), ReferenceError> {
        profile.validate(&self.stroke)?;
        self.source = ReferenceSource::Profile { profile, start_s: None };
        Ok(())
    }

    /// Replaces the running reference with a hold at `position_m` if it is finite and inside the
    /// stroke; otherwise changes nothing.
    pub fn set_setpoint(&mut self, position_m: f64) -> Result<(), ReferenceError> {
        if !position_m.is_finite() {
            return Err(ReferenceError::NonFinite { field: "setpoint", value: position_m });
        }
        self.stroke.check(position_m, position_m)?;
        self.source = ReferenceSource::Setpoint { position_m };
        Ok(())
    }

    /// The reference at time `time_s`. `measured_m` is used only while no reference was given:
    /// the first finite one is held.
    pub fn sample(&mut self, time_s: f64, measured_m: f64) -> ReferenceSample {
        match &mut self.source {
            ReferenceSource::HoldMeasured { latched_m } => {
                if latched_m.is_none() && measured_m.is_finite() {
                    *latched_m = Some(measured_m.clamp(self.stroke.min_m, self.stroke.max_m));
                }
                ReferenceSample::hold(latched_m.unwrap_or(f64::NAN))
            }
            ReferenceSource::Profile { profile, start_s } => {
                let start = *start_s.get_or_insert(time_s);
                profile.sample(time_s - start)
            }
            ReferenceSource::Setpoint { position_m } => ReferenceSample::hold(*position_m),
        }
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
        let mut g = ReferenceGenerator::new(stroke());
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
        let mut g = ReferenceGenerator::new(stroke());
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
            assert_eq!(g.source(), ReferenceSource::Setpoint { position_m: 0.02 });
        }
        assert!(matches!(g.set_setpoint(0.5), Err(ReferenceError::OutsideStroke { .. })));
        assert!(matches!(g.set_setpoint(f64::NAN), Err(ReferenceError::NonFinite { .. })));
        assert_eq!(g.source(), ReferenceSource::Setpoint { position_m: 0.02 });
        assert!(matches!("square".parse::<Waveform>(), Err(ReferenceError::UnknownWaveform(_))));
        assert!(Stroke::new(0.1, -0.1).is_err());
    }
}
