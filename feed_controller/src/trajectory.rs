//! The one trajectory generator every move of the axis goes through (setpoints, the drill cycle,
//! a restart after a stall): a jerk-limited S-curve from the present state to a target at rest,
//! with velocity, acceleration and jerk limits ([`Limits`], the `limits.*` parameters).
//!
//! A [`Move`] is planned once (a bisection over the cruise velocity, no allocation) into at most
//! seven segments of constant jerk (accelerate: +j, 0, −j; cruise; decelerate: −j, 0, +j), and then
//! sampled in closed form: position, velocity and acceleration are the exact polynomials, so the
//! feed-forward sees the analytic derivatives, and sampling at any time (the supervisor's look-ahead
//! at t + Ts/2) costs a handful of multiplications.
//!
//! A velocity change va → vb at zero acceleration at both ends takes `T = |Δv|/A + A/J` when
//! `|Δv| ≥ A²/J` (the acceleration reaches A), else `T = 2·√(|Δv|/J)`; its acceleration profile is
//! symmetric, so the distance is `(va + vb)/2 · T`. The plan picks the cruise velocity `vc` whose
//! acceleration and deceleration together cover the distance, cruising at the cap when they cover
//! less. A move starts with the acceleration it is given as zero: a re-plan while accelerating
//! (a new setpoint mid-move) steps the acceleration by at most `max_acceleration_m_s2`.
//! When the start is faster than the cap (a feed started at rapid speed), the move first stops
//! and is then planned again from rest ([`Move::sample`] does this by itself).

/// The motion limits of every reference [SI].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub max_velocity_m_s: f64,
    pub max_acceleration_m_s2: f64,
    pub max_jerk_m_s3: f64,
}

/// Why limits or a motion were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitError {
    #[error("{name} must be a finite number > 0, got {value}")]
    NotPositive { name: &'static str, value: f64 },
    #[error("the {quantity} peaks at {peak} {unit}, beyond {name} = {limit} {unit}")]
    Exceeded { quantity: &'static str, peak: f64, name: &'static str, limit: f64, unit: &'static str },
}

impl Limits {
    /// The defaults of the `limits.*` parameters: the paper's 50 mm, 2 Hz sine peaks at 0.63 m/s,
    /// 7.9 m/s² and 99 m/s³, inside these with room; a 10 V drive reaches about 2 m/s.
    pub const DEFAULT: Limits = Limits { max_velocity_m_s: 1.0, max_acceleration_m_s2: 20.0, max_jerk_m_s3: 1000.0 };

    pub fn new(max_velocity_m_s: f64, max_acceleration_m_s2: f64, max_jerk_m_s3: f64) -> Result<Limits, LimitError> {
        for (name, value) in [
            ("limits.max_velocity_m_s", max_velocity_m_s),
            ("limits.max_acceleration_m_s2", max_acceleration_m_s2),
            ("limits.max_jerk_m_s3", max_jerk_m_s3),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LimitError::NotPositive { name, value });
            }
        }
        Ok(Limits { max_velocity_m_s, max_acceleration_m_s2, max_jerk_m_s3 })
    }

    /// Checks peak velocity, acceleration and jerk of a motion against the limits.
    pub fn check(&self, peak_velocity: f64, peak_acceleration: f64, peak_jerk: f64) -> Result<(), LimitError> {
        for (quantity, peak, name, limit, unit) in [
            ("velocity", peak_velocity, "limits.max_velocity_m_s", self.max_velocity_m_s, "m/s"),
            ("acceleration", peak_acceleration, "limits.max_acceleration_m_s2", self.max_acceleration_m_s2, "m/s²"),
            ("jerk", peak_jerk, "limits.max_jerk_m_s3", self.max_jerk_m_s3, "m/s³"),
        ] {
            if !(peak.abs() <= limit) {
                return Err(LimitError::Exceeded { quantity, peak: peak.abs(), name, limit, unit });
            }
        }
        Ok(())
    }

    /// Duration of a velocity change of `delta_v` [m/s] (either sign) between two states at zero
    /// acceleration, and the jerk and constant-acceleration phase lengths [s].
    fn velocity_change(&self, delta_v: f64) -> (f64, f64, f64) {
        let (a, j) = (self.max_acceleration_m_s2, self.max_jerk_m_s3);
        let dv = delta_v.abs();
        if dv >= a * a / j {
            let tj = a / j;
            let tc = dv / a - tj;
            (2.0 * tj + tc, tj, tc)
        } else {
            let tj = (dv / j).sqrt();
            (2.0 * tj, tj, 0.0)
        }
    }

    /// Distance of va → vb at the limits.
    fn change_distance(&self, va: f64, vb: f64) -> f64 {
        0.5 * (va + vb) * self.velocity_change(vb - va).0
    }

    /// Distance of v0 → vc → 0 (no cruise).
    fn through_distance(&self, v0: f64, vc: f64) -> f64 {
        self.change_distance(v0, vc) + self.change_distance(vc, 0.0)
    }
}

impl Default for Limits {
    fn default() -> Limits {
        Limits::DEFAULT
    }
}

/// One constant-jerk piece: its start time (from the move's start) and state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Segment {
    start_s: f64,
    position_m: f64,
    velocity_m_s: f64,
    acceleration_m_s2: f64,
    jerk_m_s3: f64,
}

const MAX_SEGMENTS: usize = 7;

/// A planned point-to-point motion ending at rest at `target_m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Move {
    start_time_s: f64,
    segments: [Segment; MAX_SEGMENTS],
    len: usize,
    duration_s: f64,
    /// Where the planned segments end (= target unless the move had to stop first).
    end_m: f64,
    target_m: f64,
    cruise_cap_m_s: f64,
    limits: Limits,
}

/// A state of the reference [SI].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionState {
    pub position_m: f64,
    pub velocity_m_s: f64,
    pub acceleration_m_s2: f64,
}

impl Move {
    /// Plans from `position_m`, `velocity_m_s` (acceleration taken as 0) at `start_time_s` to rest
    /// at `target_m`, cruising at most at `cruise_m_s` (capped by the velocity limit; ≤ 0 or NaN =
    /// the velocity limit). Inputs are assumed finite (the generator checks them).
    pub fn plan(start_time_s: f64, position_m: f64, velocity_m_s: f64, target_m: f64, cruise_m_s: f64, limits: &Limits) -> Move {
        let cap = if cruise_m_s > 0.0 { cruise_m_s.min(limits.max_velocity_m_s) } else { limits.max_velocity_m_s };
        let mut m = Move {
            start_time_s,
            segments: [Segment::default(); MAX_SEGMENTS],
            len: 0,
            duration_s: 0.0,
            end_m: target_m,
            target_m,
            cruise_cap_m_s: cap,
            limits: *limits,
        };
        let v0 = velocity_m_s;
        let distance = target_m - position_m;
        let stop = limits.change_distance(v0, 0.0);
        // Forward (dir = +1) when the target lies beyond the direct stopping point.
        let dir = if distance >= stop { 1.0 } else { -1.0 };
        let (d, v) = (dir * distance, dir * v0);
        let hi = cap;
        let lo = v.max(0.0);
        let f = |vc: f64| limits.through_distance(v, vc);
        let (vc, cruise_s) = if lo > hi {
            // Faster than the cap: stop first, plan again from rest at the stop.
            m.end_m = position_m + dir * f(0.0);
            (0.0, 0.0)
        } else if d >= f(hi) {
            (hi, (d - f(hi)) / hi)
        } else {
            // f(lo) ≤ d < f(hi): f is continuous, bisect (60 halvings reach the last bit).
            let (mut a, mut b) = (lo, hi);
            for _ in 0..60 {
                let mid = 0.5 * (a + b);
                if f(mid) <= d {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            (a, 0.0)
        };
        m.build(position_m, dir, v, vc, cruise_s);
        m
    }

    /// Lays out the segments of v → vc, cruise, vc → 0 in the direction `dir`.
    fn build(&mut self, p0: f64, dir: f64, v: f64, vc: f64, cruise_s: f64) {
        let j = self.limits.max_jerk_m_s3;
        let mut pieces = [(0.0, 0.0); MAX_SEGMENTS];
        let mut n = 0;
        let mut push = |duration: f64, jerk: f64| {
            if duration > 0.0 {
                pieces[n] = (duration, jerk);
                n += 1;
            }
        };
        let (_, tj1, tc1) = self.limits.velocity_change(vc - v);
        let s1 = if vc >= v { 1.0 } else { -1.0 };
        push(tj1, dir * s1 * j);
        push(tc1, 0.0);
        push(tj1, -dir * s1 * j);
        push(cruise_s, 0.0);
        let (_, tj2, tc2) = self.limits.velocity_change(vc);
        let s2 = if vc >= 0.0 { -1.0 } else { 1.0 };
        push(tj2, dir * s2 * j);
        push(tc2, 0.0);
        push(tj2, -dir * s2 * j);
        let mut state = MotionState { position_m: p0, velocity_m_s: dir * v, acceleration_m_s2: 0.0 };
        let mut t = 0.0;
        for (i, (duration, jerk)) in pieces[..n].iter().enumerate() {
            self.segments[i] = Segment {
                start_s: t,
                position_m: state.position_m,
                velocity_m_s: state.velocity_m_s,
                acceleration_m_s2: state.acceleration_m_s2,
                jerk_m_s3: *jerk,
            };
            state = self.segments[i].at(*duration);
            t += duration;
        }
        self.len = n;
        self.duration_s = t;
    }

    /// The target the move ends at, at rest.
    pub fn target_m(&self) -> f64 {
        self.target_m
    }
    pub fn cruise_cap_m_s(&self) -> f64 {
        self.cruise_cap_m_s
    }
    pub fn start_time_s(&self) -> f64 {
        self.start_time_s
    }
    /// When the planned segments end (a move that had to stop first goes on after a re-plan).
    pub fn end_time_s(&self) -> f64 {
        self.start_time_s + self.duration_s
    }
    /// Whether the reference is at rest at the target from `time_s` on.
    pub fn finished_at(&self, time_s: f64) -> bool {
        time_s >= self.end_time_s() && self.end_m == self.target_m
    }

    /// The reference at `time_s` (before the start: the start state; after the end: at rest).
    /// A move that had to stop first re-plans from the stop (a copy: `&self` stays unchanged);
    /// [`Move::advance`] keeps that re-plan.
    pub fn sample(&self, time_s: f64) -> MotionState {
        if time_s >= self.end_time_s() && self.end_m != self.target_m {
            return self.continuation().sample(time_s);
        }
        self.sample_planned(time_s)
    }

    /// Replaces a move that had to stop first by its continuation once the stop is reached.
    pub fn advance(&mut self, time_s: f64) {
        if time_s >= self.end_time_s() && self.end_m != self.target_m {
            *self = self.continuation();
        }
    }

    fn continuation(&self) -> Move {
        Move::plan(self.end_time_s(), self.end_m, 0.0, self.target_m, self.cruise_cap_m_s, &self.limits)
    }

    fn sample_planned(&self, time_s: f64) -> MotionState {
        let t = time_s - self.start_time_s;
        if self.len == 0 {
            return MotionState { position_m: self.end_m, velocity_m_s: 0.0, acceleration_m_s2: 0.0 };
        }
        if !(t < self.duration_s) {
            return MotionState { position_m: self.end_m, velocity_m_s: 0.0, acceleration_m_s2: 0.0 };
        }
        let t = t.max(0.0);
        let mut k = 0;
        while k + 1 < self.len && self.segments[k + 1].start_s <= t {
            k += 1;
        }
        let seg = &self.segments[k];
        seg.at(t - seg.start_s)
    }
}

impl Segment {
    fn at(&self, tau: f64) -> MotionState {
        let (p, v, a, j) = (self.position_m, self.velocity_m_s, self.acceleration_m_s2, self.jerk_m_s3);
        MotionState {
            position_m: p + tau * (v + tau * (a / 2.0 + tau * j / 6.0)),
            velocity_m_s: v + tau * (a + tau * j / 2.0),
            acceleration_m_s2: a + tau * j,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: Limits = Limits::DEFAULT;

    /// Samples a move finely; returns peaks of |v|, |a|, |jerk| (by differences) and the end state.
    fn peaks(m: &Move, dt: f64) -> (f64, f64, f64, MotionState) {
        let (mut pv, mut pa, mut pj) = (0.0f64, 0.0f64, 0.0f64);
        let mut prev = m.sample(m.start_time_s());
        let mut t = m.start_time_s();
        let end = m.start_time_s() + 10.0;
        while t < end {
            t += dt;
            let s = m.sample(t);
            pv = pv.max(s.velocity_m_s.abs());
            pa = pa.max(s.acceleration_m_s2.abs());
            pj = pj.max(((s.acceleration_m_s2 - prev.acceleration_m_s2) / dt).abs());
            prev = s;
        }
        (pv, pa, pj, m.sample(end))
    }

    #[test]
    fn moves_reach_their_target_at_rest_within_the_limits() {
        let cases = [
            (0.0, 0.0, 0.2, 0.0),     // long: cruises at the velocity limit
            (0.0, 0.0, 1e-4, 0.0),    // short: never reaches the acceleration limit
            (0.01, 0.0, -0.05, 0.0),  // backwards
            (0.0, 0.5, 0.01, 0.0),    // moving towards a target too close to stop: overshoots, comes back
            (0.0, -0.5, 0.1, 0.0),    // moving away from it
            (0.0, 0.0, 0.01, 0.002),  // a feed at 2 mm/s
            (0.0, 0.8, 0.03, 0.002),  // faster than the cap: stops, then feeds
        ];
        for (p0, v0, target, cap) in cases {
            let mut m = Move::plan(1.0, p0, v0, target, cap, &L);
            let (pv, pa, pj, end) = peaks(&m, 1e-5);
            let vmax = if cap > 0.0 { cap.max(v0.abs()) } else { L.max_velocity_m_s };
            assert!(pv <= vmax * (1.0 + 1e-9), "{p0} {v0} {target}: v {pv}");
            assert!(pa <= L.max_acceleration_m_s2 * (1.0 + 1e-9), "a {pa}");
            assert!(pj <= L.max_jerk_m_s3 * (1.0 + 1e-6), "jerk {pj}");
            assert!((end.position_m - target).abs() < 1e-12, "{p0} {v0} {target}: ends at {}", end.position_m);
            assert_eq!((end.velocity_m_s, end.acceleration_m_s2), (0.0, 0.0));
            // Continuous position and velocity at every segment boundary.
            let s = m.sample(1.0);
            assert!((s.position_m - p0).abs() < 1e-15 && (s.velocity_m_s - v0).abs() < 1e-15);
            m.advance(10.0);
            assert!(m.finished_at(10.0));
        }
    }

    #[test]
    fn a_long_move_cruises_at_the_cap_and_takes_the_textbook_time() {
        let m = Move::plan(0.0, 0.0, 0.0, 0.2, 0.0, &L);
        // 0 → 1 m/s at A = 20, J = 1000: 0.05 + 0.02 s each way; the rest at 1 m/s.
        let ramp_s = 1.0 / 20.0 + 20.0 / 1000.0;
        let expected = 2.0 * ramp_s + (0.2 - ramp_s) / 1.0;
        assert!((m.end_time_s() - expected).abs() < 1e-12, "{} vs {expected}", m.end_time_s());
        assert!((m.sample(0.1).velocity_m_s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn derivatives_are_the_derivatives() {
        let m = Move::plan(0.0, 0.0, 0.1, 0.03, 0.0, &L);
        let h = 1e-7;
        let mut t = 0.001;
        while t < m.end_time_s() {
            let (a, b, c) = (m.sample(t - h), m.sample(t), m.sample(t + h));
            assert!(((c.position_m - a.position_m) / (2.0 * h) - b.velocity_m_s).abs() < 1e-6, "t {t}");
            assert!(((c.velocity_m_s - a.velocity_m_s) / (2.0 * h) - b.acceleration_m_s2).abs() < 1e-3, "t {t}");
            t += 0.0037;
        }
    }

    #[test]
    fn bad_limits_and_exceeded_motions_give_reasons() {
        assert!(Limits::new(f64::NAN, 1.0, 1.0).unwrap_err().to_string().contains("limits.max_velocity_m_s"));
        assert!(Limits::new(1.0, 0.0, 1.0).unwrap_err().to_string().contains("limits.max_acceleration_m_s2"));
        let e = L.check(0.5, 30.0, 10.0).unwrap_err().to_string();
        assert!(e.contains("acceleration") && e.contains("30"), "{e}");
        assert!(L.check(0.628, 7.9, 99.2).is_ok());
    }
}
