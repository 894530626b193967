//! Eq. 3's friction, input-referred (volts taken off the drive command), with a Karnopp stick model.
//!
//! Sliding: f(v) = sgn(v) · (Fc + Fs · exp(−(v/v_s)²)), Coulomb plus a Stribeck hump that is Fs at
//! rest and decays with the Stribeck velocity v_s. (Viscous friction is linear and is folded into the
//! plant matrices, where it is exact; see `Plant`.)
//!
//! Sticking (Karnopp): with the axis at rest, i.e. its speed inside a small band, or its velocity just
//! reversed, static friction balances whatever net drive there is up to the breakaway level Fc + Fs.
//! Below breakaway the axis is held: velocity and acceleration are zero and stay exactly zero, so a
//! constant command below breakaway cannot make it chatter. Above breakaway it slips with the full
//! breakaway friction against the drive.

/// The friction parameters, in volts and m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Friction {
    pub coulomb_v: f64,
    pub stribeck_v: f64,
    pub stribeck_velocity_m_s: f64,
    /// Speeds at or below this count as "at rest".
    pub stick_velocity_m_s: f64,
}

/// What friction does over one sub-step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrictionPhase {
    /// Held at rest; static friction equals the net drive.
    Stuck { friction_v: f64 },
    /// Moving (or breaking away); the friction to subtract from the net drive.
    Slipping { friction_v: f64 },
}

impl Friction {
    /// The static friction the drive must exceed to start the axis moving.
    pub fn breakaway_v(&self) -> f64 {
        self.coulomb_v + self.stribeck_v
    }

    /// Whether the axis counts as at rest at this speed.
    pub fn is_at_rest(&self, velocity_m_s: f64) -> bool {
        velocity_m_s.abs() <= self.stick_velocity_m_s
    }

    /// Whether a net drive (command − disturbance) this large can break the axis away from rest.
    pub fn can_break_away(&self, net_drive_v: f64) -> bool {
        net_drive_v.abs() > self.breakaway_v()
    }

    /// Coulomb + Stribeck friction while sliding, signed with the velocity.
    pub fn sliding_friction_v(&self, velocity_m_s: f64) -> f64 {
        let ratio = velocity_m_s / self.stribeck_velocity_m_s;
        (self.coulomb_v + self.stribeck_v * (-ratio * ratio).exp()).copysign(velocity_m_s)
    }

    /// The Karnopp decision at the start of a sub-step.
    pub fn phase(&self, velocity_m_s: f64, net_drive_v: f64) -> FrictionPhase {
        if !self.is_at_rest(velocity_m_s) {
            return FrictionPhase::Slipping { friction_v: self.sliding_friction_v(velocity_m_s) };
        }
        if self.can_break_away(net_drive_v) {
            FrictionPhase::Slipping { friction_v: self.breakaway_v().copysign(net_drive_v) }
        } else {
            FrictionPhase::Stuck { friction_v: net_drive_v }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER_SET: Friction =
        Friction { coulomb_v: 0.2, stribeck_v: 0.1, stribeck_velocity_m_s: 0.005, stick_velocity_m_s: 1e-5 };

    #[test]
    fn sliding_friction_falls_from_breakaway_to_coulomb() {
        assert!((PAPER_SET.sliding_friction_v(1e-9) - 0.3).abs() < 1e-9);
        assert!((PAPER_SET.sliding_friction_v(-0.005) + 0.2 + 0.1 * (-1.0f64).exp()).abs() < 1e-15);
        assert!((PAPER_SET.sliding_friction_v(0.1) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn at_rest_below_breakaway_sticks_and_balances_the_drive() {
        assert_eq!(PAPER_SET.phase(0.0, 0.25), FrictionPhase::Stuck { friction_v: 0.25 });
        assert_eq!(PAPER_SET.phase(5e-6, -0.3), FrictionPhase::Stuck { friction_v: -0.3 });
    }

    #[test]
    fn at_rest_above_breakaway_slips_against_the_drive() {
        let breakaway = PAPER_SET.breakaway_v();
        assert!((breakaway - 0.3).abs() < 1e-15);
        assert_eq!(PAPER_SET.phase(0.0, 0.31), FrictionPhase::Slipping { friction_v: breakaway });
        assert_eq!(PAPER_SET.phase(0.0, -2.0), FrictionPhase::Slipping { friction_v: -breakaway });
    }

    #[test]
    fn moving_slips_against_the_motion_whatever_the_drive() {
        match PAPER_SET.phase(0.01, -0.1) {
            FrictionPhase::Slipping { friction_v } => assert!(friction_v > 0.2 && friction_v < 0.3),
            other => panic!("{other:?}"),
        }
    }
}
