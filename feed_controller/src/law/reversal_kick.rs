//! The breakaway kick at a velocity reversal (`friction_compensation.reversal_kick`).
//!
//! Why. With Karnopp friction an axis passing through v = 0 is held unless the drive exceeds the
//! breakaway level at that instant, and a held axis loses its acceleration (the drive's speed loop
//! starts again from rest). On the paper's 2 Hz sine the command that tracks exactly is only
//! `a1·r̈/gain + Fc + Fs` ≈ 0.38 V at the reversal, 0.08 V above the 0.3 V breakaway, while the
//! extended-state observer's answer to the encoder's 1 µm steps moves the command ±0.3–0.5 V from
//! sample to sample. So about a third of the reversals stuck, each cost 20–30 µm once the axis
//! broke away, and which ones was chaotic: a µs more delay, another set, ±7 % on a minute's RMS.
//!
//! What. The command period in which the reference reverses gets a jerk pulse in the new
//! direction, framed as the third difference (−⅓, 1, −1, ⅓) over four periods: the reference the
//! law tracks gets `Δr⃛ = J·tap` per period. The taps' moments of order 0, 1 and 2 vanish, so the
//! added acceleration, velocity and position are exactly zero again after the fourth period; on
//! the way the position moves by up to 0.22·J·Ts³ (4.7 µm at 1 kHz for a 3 V pulse, 0.6 µm at
//! 2 kHz), but the law tracks it, so the axis moves where the reference would have. The law's plant-inverse
//! feed-forward turns the pulse into `J/gain` volts in that period, so the drive passes the
//! reversal with several times the breakaway, whatever the chatter. `J = kick · breakaway · gain`
//! with the compensation's own (learnt) breakaway, so an axis without friction, where the
//! adaptive amplitude falls to 0, gets no kick.
//!
//! The friction compensation of that period is then the friction the axis meets on average over
//! it ([`crate::law::friction_compensation::FrictionCompensator::period_average_v`]): without the
//! kick it has to be the new direction's throughout (the reversal would stick otherwise), which
//! pushes 0.6 V too hard for the part of the period the axis still moves the old way: 10 µm after
//! every reversal.
//!
//! Plain arithmetic on the reference (SI) and the command grid: no allocation, no state.

use crate::law::friction_compensation::motion_sign;
use crate::reference::ReferenceSample;

/// The jerk pattern over the four periods, in units of the kick's jerk.
pub const TAPS: [f64; 4] = [-1.0 / 3.0, 1.0, -1.0, 1.0 / 3.0];

/// A velocity within this many seconds of its zero crossing counts as the crossing itself (the
/// sign then comes from the acceleration): a sine's reversal that falls on a sample evaluates to
/// ±1e-17 m/s there, and the last bit must not decide which period is kicked.
const TIE_S: f64 = 1e-9;

/// One kick: four periods from `start_s` on the command grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kick {
    /// Start of the first of the four periods [s, the supervisor's clock].
    pub start_s: f64,
    pub period_s: f64,
    /// The middle pulse's jerk, signed with the new direction of motion [m/s³].
    pub jerk_m_s3: f64,
}

impl Kick {
    /// The kick for a reversal of `peek`'s reference near the command period that starts at
    /// `boundary_s`: the grid `boundary_s + i·period_s` is scanned for the one period (i in −2..=1)
    /// whose ends move in opposite directions; the kick's pulse is that period. `None` without a
    /// reversal there, or with more than one (a reference that turns every other period is not
    /// a reversal under friction but a vibration, and gets no kick).
    pub fn find(peek: impl Fn(f64) -> ReferenceSample, boundary_s: f64, period_s: f64, jerk_m_s3: f64) -> Option<Kick> {
        if !(jerk_m_s3 > 0.0 && period_s > 0.0 && boundary_s.is_finite()) {
            return None;
        }
        let mut found = None;
        let mut before = direction(&peek(boundary_s - 2.0 * period_s));
        for i in -2..=1 {
            let period_start_s = boundary_s + f64::from(i) * period_s;
            let after = direction(&peek(period_start_s + period_s));
            if before != 0.0 && after != 0.0 && before != after {
                if found.is_some() {
                    return None;
                }
                found = Some(Kick { start_s: period_start_s - period_s, period_s, jerk_m_s3: jerk_m_s3 * after });
            }
            before = after;
        }
        found
    }

    /// What the kick adds to the reference at `time_s`: position, velocity and acceleration.
    pub fn offset(&self, time_s: f64) -> ReferenceSample {
        let (mut x, mut v, mut a) = (0.0, 0.0, 0.0);
        let mut t0 = self.start_s;
        for tap in TAPS {
            if !(time_s > t0) {
                break;
            }
            let s = (time_s - t0).min(self.period_s);
            let j = self.jerk_m_s3 * tap;
            x += v * s + a * s * s / 2.0 + j * s * s * s / 6.0;
            v += a * s + j * s * s / 2.0;
            a += j * s;
            t0 += self.period_s;
        }
        ReferenceSample { position_m: x, velocity_m_s: v, acceleration_m_s2: a }
    }

    /// `reference` at `time_s` with the kick added.
    pub fn shape(&self, reference: ReferenceSample, time_s: f64) -> ReferenceSample {
        let o = self.offset(time_s);
        ReferenceSample {
            position_m: reference.position_m + o.position_m,
            velocity_m_s: reference.velocity_m_s + o.velocity_m_s,
            acceleration_m_s2: reference.acceleration_m_s2 + o.acceleration_m_s2,
        }
    }
}

/// The reference's direction of motion ([`motion_sign`]), a velocity within [`TIE_S`] of its
/// zero crossing counting as the tie there.
fn direction(s: &ReferenceSample) -> f64 {
    let (v, a) = (s.velocity_m_s, s.acceleration_m_s2);
    motion_sign(if v.abs() <= a.abs() * TIE_S { 0.0 } else { v }, a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The paper's sine, 50 mm at 2 Hz, shifted by `phase` seconds.
    fn sine(shift_s: f64) -> impl Fn(f64) -> ReferenceSample {
        move |t: f64| {
            let w = 4.0 * PI;
            let (s, c) = (w * (t + shift_s)).sin_cos();
            ReferenceSample { position_m: 0.05 * s, velocity_m_s: 0.05 * w * c, acceleration_m_s2: -0.05 * w * w * s }
        }
    }

    #[test]
    fn the_kick_leaves_no_trace_after_its_four_periods() {
        let k = Kick { start_s: 1.0, period_s: 1e-3, jerk_m_s3: 16_850.0 };
        let after = k.offset(1.004);
        assert!(after.position_m.abs() < 1e-18 && after.velocity_m_s.abs() < 1e-15 && after.acceleration_m_s2.abs() < 1e-12, "{after:?}");
        assert_eq!(k.offset(1.0), ReferenceSample::default());
        assert_eq!(k.offset(0.5), ReferenceSample::default());
        assert_eq!(k.offset(1.01), after, "nothing changes after it");
        let peak = (0..=400).map(|i| k.offset(1.0 + i as f64 * 1e-5).position_m.abs()).fold(0.0, f64::max);
        assert!(peak > 0.2 * k.jerk_m_s3 * 1e-9 && peak < 0.25 * k.jerk_m_s3 * 1e-9, "{peak} m");
    }

    #[test]
    fn the_offsets_are_each_others_derivatives() {
        let k = Kick { start_s: 0.0, period_s: 1e-3, jerk_m_s3: -20_000.0 };
        let h = 1e-7;
        for i in 1..40 {
            let t = i as f64 * 1e-4 + 3e-5;
            let (lo, hi, mid) = (k.offset(t - h), k.offset(t + h), k.offset(t));
            assert!(((hi.position_m - lo.position_m) / (2.0 * h) - mid.velocity_m_s).abs() < 1e-8, "v at {t}");
            assert!(((hi.velocity_m_s - lo.velocity_m_s) / (2.0 * h) - mid.acceleration_m_s2).abs() < 1e-4, "a at {t}");
        }
        // The middle period's jerk is the kick's, in its direction.
        let jerk = (k.offset(1.9e-3).acceleration_m_s2 - k.offset(1.1e-3).acceleration_m_s2) / 0.8e-3;
        assert!((jerk - k.jerk_m_s3).abs() < 1e-6 * k.jerk_m_s3.abs(), "{jerk}");
    }

    #[test]
    fn the_pulse_is_the_period_holding_the_reversal_wherever_it_falls() {
        let period = 1e-3;
        // The sine's crest at t = 0.125 s (velocity to negative), moved by fractions of a period.
        for eighth in 0..8 {
            let shift = eighth as f64 * period / 8.0;
            let crest = 0.125 - shift;
            for boundary in [0.123, 0.124, 0.125, 0.126] {
                let k = Kick::find(sine(shift), boundary, period, 1000.0);
                let pulse = (crest / period - 1e-6).floor() * period;
                let expected = (pulse - period - 1e-12..=pulse + 2.0 * period + 1e-12).contains(&boundary);
                match k {
                    Some(k) => {
                        assert!(expected, "kick at {boundary} for the crest at {crest}: {k:?}");
                        assert!((k.start_s + period - pulse).abs() < 1e-12, "pulse at {} for the crest at {crest}", k.start_s + period);
                        assert_eq!(k.jerk_m_s3, -1000.0, "toward the new direction");
                    }
                    None => assert!(!expected, "no kick at {boundary} for the crest at {crest}"),
                }
            }
        }
    }

    #[test]
    fn no_kick_without_a_reversal_or_at_rest_or_when_off() {
        let ramp = |t: f64| ReferenceSample { position_m: 0.01 * t, velocity_m_s: 0.01, acceleration_m_s2: 0.0 };
        assert_eq!(Kick::find(ramp, 1.0, 1e-3, 1000.0), None);
        assert_eq!(Kick::find(|_| ReferenceSample::hold(0.02), 1.0, 1e-3, 1000.0), None);
        // A move that comes to rest and one that leaves it the other way: v = 0 between, no reversal.
        let stop_go = |t: f64| ReferenceSample { position_m: 0.0, velocity_m_s: if t < 1.0 { 0.01 } else if t > 1.002 { -0.01 } else { 0.0 }, acceleration_m_s2: 0.0 };
        assert_eq!(Kick::find(stop_go, 1.0, 1e-3, 1000.0), None);
        assert_eq!(Kick::find(sine(0.0), 0.125, 1e-3, 0.0), None);
        assert_eq!(Kick::find(sine(0.0), f64::NAN, 1e-3, 1000.0), None);
        // A vibration turning every period: no kick.
        let buzz = |t: f64| ReferenceSample { position_m: 0.0, velocity_m_s: (2.0 * PI * 500.0 * t).sin() * 1e-3 + 1e-6 * (2.0 * PI * 500.0 * t).cos(), acceleration_m_s2: 0.0 };
        assert_eq!(Kick::find(buzz, 1.0003, 1e-3, 1000.0), None);
    }
}
