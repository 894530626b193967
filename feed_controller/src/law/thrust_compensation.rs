//! Drilling thrust compensation for every law (`drill.thrust_compensation`): while a drill cycle
//! cuts, the command gets `F̂ · (c / c_nom)^n`, the thrust of the chip `c` the lips cut now.
//!
//! Why a model and not the extended-state observer alone: the thrust follows the chip, and the
//! chip is cut from the surface the previous lip left one lip pitch earlier (regenerative chip,
//! [`feed_model::chip`]). Its stiffness `n·F/c` (12 V/mm at 600 rpm, two lips, 1.5 V at 2 mm/s)
//! exceeds the paper's position gain (5 V/mm), so with the ESO's constant-disturbance model the
//! feed chatters at ≈ 95 Hz even without friction, and a command delay of 0.2 ms makes it worse.
//! The controller cuts its own copy of the bottom with the measured positions, starting from the
//! goal's flat surface, so it knows the chip as the plant does, one sample late at most.
//!
//! - `F̂` (the thrust at the nominal chip `c_nom = feed_rate · pitch`) is learnt while feeding,
//!   `F̂' = γ·d̂·(c/c_nom)^n` with the ESO's residual disturbance `d̂`, bounded to
//!   `[0, drill.max_thrust_v]`, and held in the dwell, where the chip (and with it the command)
//!   fades over one pitch exactly as the plant's thrust does.
//! - While it cuts, the friction compensation's adaptation is held: thrust and friction both
//!   oppose the feed, and a thrust learnt as friction vanishes at once when the feed stops
//!   (sign 0 at rest) instead of over the spark-out, which pulled the axis back 0.14 mm.
//! - Units: the chip in metres (positions are SI on the topics and in the goal), thrust in V.

use feed_model::chip::Chip;

/// Validated settings (names of the node's parameters in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustCompensationConfig {
    /// [drill.thrust_compensation]
    pub enabled: bool,
    /// One lip pitch [s]: 60 / [drill.spindle_speed_rpm] / [drill.cutting_lips].
    pub lip_period_s: f64,
    /// [drill.thrust_feed_exponent] n of thrust ∝ chip^n.
    pub feed_exponent: f64,
    /// [drill.thrust_adaptation_rate] γ [1/s].
    pub adaptation_rate: f64,
    /// Bound of the learnt thrust [V] ([drill.max_thrust_v]: beyond it the cycle aborts anyway).
    pub max_v: f64,
}

impl Default for ThrustCompensationConfig {
    fn default() -> Self {
        ThrustCompensationConfig { enabled: false, lip_period_s: 0.05, feed_exponent: 0.8, adaptation_rate: 20.0, max_v: 5.0 }
    }
}

/// The hole being drilled, as the controller knows it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Hole {
    bottom: Chip,
    /// The goal's feed rate: its chip per lip pitch is the nominal one.
    feed_rate_m_s: f64,
}

/// What one sample of the compensation gives the supervisor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustStep {
    /// The compensation for the coming period [V].
    pub command_v: f64,
    /// Whether the tip cuts (the friction adaptation is held then).
    pub cutting: bool,
}

/// The compensator: configuration, the hole of the running cycle and the learnt thrust.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrustCompensator {
    config: ThrustCompensationConfig,
    hole: Option<Hole>,
    thrust_v: f64,
}

impl ThrustCompensator {
    pub fn new(config: &ThrustCompensationConfig) -> ThrustCompensator {
        ThrustCompensator { config: *config, hole: None, thrust_v: 0.0 }
    }

    /// A new configuration; the hole being drilled and the learnt thrust stay (bumpless), unless
    /// the compensation is switched off.
    pub fn reconfigure(&mut self, config: &ThrustCompensationConfig) {
        self.config = *config;
        if !config.enabled {
            self.end_hole();
        }
        self.thrust_v = self.thrust_v.min(config.max_v);
    }

    /// A cycle starts a hole in an undrilled workpiece whose surface is at `surface_m`, fed at
    /// `feed_rate_m_s` (the goal's): nothing learnt yet.
    pub fn start_hole(&mut self, surface_m: f64, feed_rate_m_s: f64) {
        self.thrust_v = 0.0;
        self.hole = self.config.enabled.then(|| Hole { bottom: Chip::flat(surface_m), feed_rate_m_s });
    }

    /// The cycle left the hole (retract, abort, cancel): no compensation until the next.
    pub fn end_hole(&mut self) {
        self.hole = None;
        self.thrust_v = 0.0;
    }

    /// The learnt thrust at the nominal chip [V].
    pub fn thrust_v(&self) -> f64 {
        self.thrust_v
    }

    /// The chip's share of the nominal thrust with the tip at `position_m`, `(c / c_nom)^n`
    /// (0 outside a hole or withdrawn behind its bottom).
    fn engagement(&self, position_m: f64) -> f64 {
        let Some(h) = &self.hole else { return 0.0 };
        let nominal_chip_m = h.feed_rate_m_s * self.config.lip_period_s;
        let chip = h.bottom.thickness(position_m);
        if chip > 0.0 && nominal_chip_m > 0.0 { (chip / nominal_chip_m).powf(self.config.feed_exponent) } else { 0.0 }
    }

    /// The compensation for the coming period with the tip at `position_m` [V], nothing changed
    /// (the plan for the next period).
    pub fn command_v(&self, position_m: f64) -> f64 {
        self.thrust_v * self.engagement(position_m)
    }

    /// One sample with the tip measured at `position_m`: while feeding, one adaptation step over
    /// `period_s` on the ESO's residual (`feeding_residual_v`; a non-finite one is ignored); the
    /// compensation for the coming period; then the sample cut into the controller's copy of the
    /// bottom, the lips turning for `turn_s`.
    pub fn update(&mut self, position_m: f64, feeding_residual_v: Option<f64>, period_s: f64, turn_s: f64) -> ThrustStep {
        let share = self.engagement(position_m);
        if let Some(residual_v) = feeding_residual_v.filter(|r| r.is_finite()) {
            self.thrust_v = (self.thrust_v + self.config.adaptation_rate * period_s * residual_v * share).clamp(0.0, self.config.max_v);
        }
        let step = ThrustStep { command_v: self.thrust_v * share, cutting: share > 0.0 };
        let lip_period_s = self.config.lip_period_s;
        if let Some(h) = self.hole.as_mut() {
            if position_m.is_finite() && turn_s > 0.0 {
                h.bottom.turn(position_m, turn_s, lip_period_s);
            }
        }
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONFIG: ThrustCompensationConfig =
        ThrustCompensationConfig { enabled: true, lip_period_s: 0.05, feed_exponent: 0.8, adaptation_rate: 20.0, max_v: 5.0 };
    const DT: f64 = 1e-3;

    /// Feeds at 2 mm/s from the surface at 20 mm for `t_s`, adapting to a plant whose thrust is
    /// `true_v` at the nominal chip (the residual is what the compensation leaves of it).
    fn feed(c: &mut ThrustCompensator, mut x: f64, t_s: f64, true_v: f64) -> f64 {
        for _ in 0..(t_s / DT).round() as usize {
            let residual = true_v * c.engagement(x) - c.command_v(x);
            // The residual of this sample, the sample one feed step on cut into the bottom.
            c.update(x, Some(residual), DT, 0.0);
            x += 0.002 * DT;
            c.update(x, None, DT, DT);
        }
        x
    }

    #[test]
    fn it_learns_the_thrust_of_a_steady_feed_and_cancels_it() {
        let mut c = ThrustCompensator::new(&CONFIG);
        c.start_hole(0.02, 0.002);
        assert_eq!(c.command_v(0.0199), 0.0, "before the surface");
        let x = feed(&mut c, 0.0199, 1.0, 1.5);
        assert!((c.thrust_v() - 1.5).abs() < 0.01, "{}", c.thrust_v());
        // The chip a 1 kHz copy of the bottom sees is one sample's feed (2 %) short of the
        // plant's; the residual it leaves is what matters, and it is gone.
        assert!((c.engagement(x) - 1.0).abs() < 0.03, "{}", c.engagement(x));
        assert!((c.command_v(x) - 1.5 * c.engagement(x)).abs() < 0.01, "{}", c.command_v(x));
        assert!(c.update(x, None, DT, 0.0).cutting && !c.update(x - 1e-3, None, DT, 0.0).cutting);
    }

    #[test]
    fn in_the_dwell_it_fades_with_the_chip_over_one_pitch() {
        let mut c = ThrustCompensator::new(&CONFIG);
        c.start_hole(0.02, 0.002);
        let x = feed(&mut c, 0.0199, 1.0, 1.5);
        let learnt = c.thrust_v();
        for _ in 0..25 {
            c.update(x, None, DT, DT);
        }
        let half = c.command_v(x);
        assert!(half > 0.3 * learnt && half < 0.8 * learnt, "{half}");
        for _ in 0..26 {
            c.update(x, None, DT, DT);
        }
        assert!(c.command_v(x) < 1e-6, "sparked out: {}", c.command_v(x));
        assert_eq!(c.thrust_v(), learnt, "the dwell learns nothing (no residual given)");
    }

    #[test]
    fn it_is_bounded_off_and_outside_a_hole_gives_nothing() {
        let mut c = ThrustCompensator::new(&CONFIG);
        assert_eq!(c.command_v(0.025), 0.0, "no hole");
        c.start_hole(0.02, 0.002);
        let x = feed(&mut c, 0.0199, 2.0, 50.0);
        assert_eq!(c.thrust_v(), CONFIG.max_v);
        c.update(x, Some(f64::NAN), DT, 0.0);
        assert_eq!(c.thrust_v(), CONFIG.max_v);
        c.end_hole();
        assert_eq!((c.command_v(x), c.thrust_v()), (0.0, 0.0));
        let mut off = ThrustCompensator::new(&ThrustCompensationConfig { enabled: false, ..CONFIG });
        off.start_hole(0.02, 0.002);
        feed(&mut off, 0.0199, 1.0, 1.5);
        assert_eq!(off.thrust_v(), 0.0);
    }
}
