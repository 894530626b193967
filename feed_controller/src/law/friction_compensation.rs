//! Friction compensation for every law (`friction_compensation.mode`): the command gets
//! `s·(F̂c + Fs·e^{−(v_ref/vs)²})` with `s` the direction the axis must move in the coming period.
//!
//! Why the sign comes from the reference one sample ahead (`t + δ + Ts`): on a sine whose velocity
//! reversals fall on the sampling grid, a compensation of the old sign in the sample where the
//! axis reaches v = 0 holds it in static friction and it loses 0.03–0.09 mm rebuilding its
//! acceleration. A tie at v_ref = 0 is broken by the sign of the reference acceleration (the way
//! the axis is about to go); with both 0 (a hold) no compensation is given and the observer or
//! integral takes the static part.
//!
//! `adaptive` learns the Coulomb amplitude online, bounded to `[0, max_v]`: `F̂c' = γ·σ·s_now`,
//! driven by the pole-placement ESO's residual disturbance `σ = d̂` when it runs, else by the
//! tracking (or model-following) error scaled to volts by the position gain, `σ = k1·(r − y)`.
//! Stribeck is scaled with the learnt amplitude in the ratio the configuration gives.
//! Units: V, mm/s, s (the paper's).

/// `friction_compensation.mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrictionCompensationMode {
    Off,
    Fixed,
    Adaptive,
}

impl FrictionCompensationMode {
    pub fn name(self) -> &'static str {
        match self {
            FrictionCompensationMode::Off => "off",
            FrictionCompensationMode::Fixed => "fixed",
            FrictionCompensationMode::Adaptive => "adaptive",
        }
    }
    pub fn from_name(name: &str) -> Option<FrictionCompensationMode> {
        match name {
            "off" => Some(FrictionCompensationMode::Off),
            "fixed" => Some(FrictionCompensationMode::Fixed),
            "adaptive" => Some(FrictionCompensationMode::Adaptive),
            _ => None,
        }
    }
}

/// Validated settings (names of the node's parameters in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionCompensationConfig {
    pub mode: FrictionCompensationMode,
    /// [friction_compensation.coulomb_v] nominal Coulomb amplitude; the adaptive start value.
    pub coulomb_v: f64,
    /// [friction_compensation.stribeck_v] Stribeck excess at rest.
    pub stribeck_v: f64,
    /// [friction_compensation.stribeck_velocity_m_s], here in mm/s.
    pub stribeck_velocity_mm_s: f64,
    /// [friction_compensation.adaptation_rate] γ [1/s].
    pub adaptation_rate: f64,
    /// [friction_compensation.max_v] bound of the learnt Coulomb amplitude.
    pub max_v: f64,
    /// [friction_compensation.reversal_kick] the jerk pulse at a velocity reversal, in multiples
    /// of the compensated breakaway (0 = off; see [`crate::law::reversal_kick`]).
    pub reversal_kick: f64,
}

impl Default for FrictionCompensationConfig {
    fn default() -> Self {
        FrictionCompensationConfig {
            mode: FrictionCompensationMode::Off,
            coulomb_v: 0.2,
            stribeck_v: 0.1,
            stribeck_velocity_mm_s: 5.0,
            adaptation_rate: 20.0,
            max_v: 2.0,
            reversal_kick: 0.0,
        }
    }
}

/// The direction of motion the reference asks for: sgn(v), ties at v = 0 broken by sgn(a).
pub fn motion_sign(velocity: f64, acceleration: f64) -> f64 {
    if velocity > 0.0 {
        1.0
    } else if velocity < 0.0 {
        -1.0
    } else if acceleration > 0.0 {
        1.0
    } else if acceleration < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The running compensation: its learnt amplitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionCompensator {
    config: FrictionCompensationConfig,
    coulomb_estimate_v: f64,
}

impl FrictionCompensator {
    pub fn new(config: &FrictionCompensationConfig) -> FrictionCompensator {
        FrictionCompensator { config: *config, coulomb_estimate_v: config.coulomb_v.clamp(0.0, config.max_v) }
    }

    /// A new configuration; a learnt amplitude carries over into `adaptive`.
    pub fn reconfigure(&mut self, config: &FrictionCompensationConfig) {
        let keep = self.config.mode == FrictionCompensationMode::Adaptive && config.mode == FrictionCompensationMode::Adaptive;
        let estimate = if keep { self.coulomb_estimate_v } else { config.coulomb_v };
        self.config = *config;
        self.coulomb_estimate_v = estimate.clamp(0.0, config.max_v);
    }

    pub fn config(&self) -> &FrictionCompensationConfig {
        &self.config
    }

    /// The Coulomb amplitude in use [V] (0 when off).
    pub fn coulomb_v(&self) -> f64 {
        match self.config.mode {
            FrictionCompensationMode::Off => 0.0,
            FrictionCompensationMode::Fixed => self.config.coulomb_v,
            FrictionCompensationMode::Adaptive => self.coulomb_estimate_v,
        }
    }

    /// The compensation [V] for the reference velocity and acceleration ahead (mm/s, mm/s²).
    pub fn command_v(&self, velocity_ahead: f64, acceleration_ahead: f64) -> f64 {
        let c = &self.config;
        if c.mode == FrictionCompensationMode::Off {
            return 0.0;
        }
        let sign = motion_sign(velocity_ahead, acceleration_ahead);
        let coulomb = self.coulomb_v();
        let stribeck = if c.coulomb_v > 0.0 { c.stribeck_v * coulomb / c.coulomb_v } else { c.stribeck_v };
        let ratio = velocity_ahead / c.stribeck_velocity_mm_s;
        sign * (coulomb + stribeck * (-ratio * ratio).exp())
    }

    /// The breakaway level the compensation assumes [V]: Coulomb plus the whole Stribeck excess
    /// (0 when off).
    pub fn breakaway_v(&self) -> f64 {
        self.command_v(0.0, 1.0)
    }

    /// The compensation for a command period whose reference moves with `(velocity, acceleration)`
    /// at its start and at its end (mm/s, mm/s²): where the direction reverses inside it, the
    /// friction the axis meets on average over the period (the old direction's up to the
    /// crossing, linearly interpolated, the new one's after); otherwise `command_v` at its end.
    /// For a period a [`crate::law::reversal_kick`] carries through the reversal: without one, a
    /// compensation below breakaway there lets the axis stick.
    pub fn period_average_v(&self, start: (f64, f64), end: (f64, f64)) -> f64 {
        let at_end = self.command_v(end.0, end.1);
        let (from, to) = (motion_sign(start.0, start.1), motion_sign(end.0, end.1));
        if from == 0.0 || to == 0.0 || from == to {
            return at_end;
        }
        let before = (start.0 / (start.0 - end.0)).clamp(0.0, 1.0);
        before * self.command_v(start.0, start.1) + (1.0 - before) * at_end
    }

    /// The part of `command_v` (a compensation this compensator gave) beyond what the configured
    /// amplitudes would give: what adaptation learnt beyond the nominal friction (0 unless
    /// adaptive). While drilling it is thrust the adaptation took for friction, since both oppose
    /// the feed.
    pub fn learnt_excess_v(&self, command_v: f64) -> f64 {
        let c = &self.config;
        if c.mode != FrictionCompensationMode::Adaptive || command_v == 0.0 {
            return 0.0;
        }
        if c.coulomb_v > 0.0 {
            // Coulomb and Stribeck both scale with the learnt amplitude.
            command_v * (1.0 - c.coulomb_v / self.coulomb_estimate_v)
        } else {
            command_v.signum() * self.coulomb_estimate_v
        }
    }

    /// One adaptation step over `dt_s` with the driving signal `sigma_v` [V] and the present
    /// direction `sign_now` (adaptive mode only; a non-finite signal is ignored).
    pub fn adapt(&mut self, sigma_v: f64, sign_now: f64, dt_s: f64) {
        if self.config.mode != FrictionCompensationMode::Adaptive || !sigma_v.is_finite() || !dt_s.is_finite() {
            return;
        }
        let next = self.coulomb_estimate_v + self.config.adaptation_rate * sigma_v * sign_now * dt_s;
        self.coulomb_estimate_v = next.clamp(0.0, self.config.max_v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_learnt_excess_is_what_adaptation_added_to_the_nominal_compensation() {
        let config = FrictionCompensationConfig { mode: FrictionCompensationMode::Adaptive, ..FrictionCompensationConfig::default() };
        let mut f = FrictionCompensator::new(&config);
        assert_eq!(f.learnt_excess_v(f.command_v(2.0, 0.0)), 0.0);
        // 1.5 V of thrust against the feed, learnt as Coulomb friction.
        f.coulomb_estimate_v = config.coulomb_v + 1.5;
        let nominal = FrictionCompensator::new(&config).command_v(2.0, 0.0);
        let u = f.command_v(2.0, 0.0);
        assert!((f.learnt_excess_v(u) - (u - nominal)).abs() < 1e-12, "{} vs {}", f.learnt_excess_v(u), u - nominal);
        assert!(f.learnt_excess_v(u) > 1.5, "Stribeck scales with it");
        let fixed = FrictionCompensator::new(&FrictionCompensationConfig { mode: FrictionCompensationMode::Fixed, ..config });
        assert_eq!(fixed.learnt_excess_v(fixed.command_v(2.0, 0.0)), 0.0);
    }

    #[test]
    fn a_period_holding_a_reversal_gets_the_average_friction_of_its_two_parts() {
        let c = FrictionCompensator::new(&FrictionCompensationConfig { mode: FrictionCompensationMode::Fixed, stribeck_v: 0.0, ..Default::default() });
        // 3 mm/s forward at the start, 1 mm/s backward at the end: forward for ¾ of it.
        assert!((c.period_average_v((3.0, -4000.0), (-1.0, -4000.0)) - 0.2 * (0.75 - 0.25)).abs() < 1e-12);
        assert_eq!(c.period_average_v((3.0, -4000.0), (1.0, -4000.0)), 0.2, "no reversal: the end's");
        assert_eq!(c.period_average_v((0.0, 0.0), (-1.0, 0.0)), -0.2, "from rest: the end's");
        assert!((c.breakaway_v() - 0.2).abs() < 1e-15);
        assert_eq!(FrictionCompensator::new(&FrictionCompensationConfig::default()).breakaway_v(), 0.0);
    }

    #[test]
    fn sign_ties_broken_by_acceleration() {
        assert_eq!(motion_sign(1e-9, -5.0), 1.0);
        assert_eq!(motion_sign(0.0, -5.0), -1.0);
        assert_eq!(motion_sign(0.0, 2.0), 1.0);
        assert_eq!(motion_sign(0.0, 0.0), 0.0);
    }

    #[test]
    fn fixed_is_coulomb_plus_stribeck_and_adaptive_is_bounded() {
        let cfg = FrictionCompensationConfig { mode: FrictionCompensationMode::Fixed, ..Default::default() };
        let c = FrictionCompensator::new(&cfg);
        assert!((c.command_v(0.0, -1.0) + 0.3).abs() < 1e-12);
        assert!((c.command_v(1000.0, 0.0) - 0.2).abs() < 1e-12);
        let cfg = FrictionCompensationConfig { mode: FrictionCompensationMode::Adaptive, max_v: 0.5, ..Default::default() };
        let mut c = FrictionCompensator::new(&cfg);
        for _ in 0..10_000 {
            c.adapt(1.0, 1.0, 1e-3);
        }
        assert_eq!(c.coulomb_v(), 0.5);
        for _ in 0..10_000 {
            c.adapt(1.0, -1.0, 1e-3);
        }
        assert_eq!(c.coulomb_v(), 0.0);
        c.adapt(f64::NAN, 1.0, 1e-3);
        assert_eq!(c.coulomb_v(), 0.0);
        let off = FrictionCompensator::new(&FrictionCompensationConfig::default());
        assert_eq!(off.command_v(10.0, 0.0), 0.0);
    }
}
