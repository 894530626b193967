//! The regenerative chip of a drill: the bottom of the hole as a surface over the spindle angle,
//! and the chip thickness each cutting lip takes from it.
//!
//! Each lip removes the material between the tip and the surface the previous lip left at the
//! same angle, one lip pitch (`revolution / lips`) earlier: that is the chip thickness `h`, the
//! feed per lip. This is the regenerative model of machining dynamics (Tobias and Tlusty's chip
//! thickness regeneration; for twist drills e.g. Roukema and Altintas, "Generalized modeling of
//! drilling vibrations", Int. J. Mach. Tools Manuf. 47, 2007). What follows from it:
//! - a tip that withdraws by less than `h` still cuts, a thinner chip; only a tip withdrawn behind
//!   the surface left behind is off the bottom (no contact relay at every reversal);
//! - a tip that stands still cuts the bottom flat within one pitch: the chip, and the thrust with
//!   it, fades over one pitch (spark-out in a dwell);
//! - the chip depends on the position one pitch ago: a vibration of the feed is copied into the
//!   surface and comes back one pitch later (regenerative chatter).
//!
//! The plant ([`feed_plant_sim`'s workpiece]) cuts its true position into it, the controller's
//! thrust compensation its measured one: the same model, as the observers share the plant model.

/// Angular resolution of the bottom: bins over one lip pitch. At 600 rpm with two lips a bin is
/// 0.1 ms of spindle travel, about one plant sub-step; the surface is interpolated between bins,
/// so the chip is continuous in time.
pub const BOTTOM_BINS: usize = 512;

/// The bottom of the hole over one lip pitch, and the lips' angle on it. Positions along the
/// axis, positive into the work, in any one length unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chip {
    /// The bottom's depth at each angle of the pitch, as the last lip to pass left it.
    surface: [f64; BOTTOM_BINS],
    /// The lips' angle within the pitch, in bins: [0, BOTTOM_BINS).
    angle_bins: f64,
    /// The deepest tip position while the lips cross their current bin (written on leaving it).
    deepest_in_bin: f64,
}

impl Chip {
    /// An undrilled workpiece: a flat surface at `surface`.
    pub fn flat(surface: f64) -> Chip {
        Chip { surface: [surface; BOTTOM_BINS], angle_bins: 0.0, deepest_in_bin: surface }
    }

    /// A fresh workpiece under the same spindle: a flat surface at `surface`, the lips at the
    /// angle they have (the spindle turns on; feed_sim and a node whose workpiece was replaced
    /// while running then cut alike).
    pub fn fresh_workpiece(&self, surface: f64) -> Chip {
        Chip { angle_bins: self.angle_bins, ..Chip::flat(surface) }
    }

    /// The chip thickness the lips cut with the tip at `x`: its depth beyond the surface the
    /// previous lip left at their angle (0 when withdrawn behind it).
    pub fn thickness(&self, x: f64) -> f64 {
        let bin = self.angle_bins as usize;
        let next = (bin + 1) % BOTTOM_BINS;
        let frac = self.angle_bins - bin as f64;
        // The current bin still holds the previous lip's surface: it is written on leaving.
        let surface = self.surface[bin] + (self.surface[next] - self.surface[bin]) * frac;
        (x - surface).max(0.0)
    }

    /// The deepest point of the bottom.
    pub fn deepest(&self) -> f64 {
        self.surface.iter().fold(self.deepest_in_bin, |a, &b| a.max(b))
    }

    /// Turns the lips by `dt_s` of spindle time (`lip_period_s` per pitch) that took the tip to
    /// `x`, cutting the bins they cross.
    pub fn turn(&mut self, x: f64, dt_s: f64, lip_period_s: f64) {
        self.deepest_in_bin = self.deepest_in_bin.max(x);
        let turned = self.angle_bins + dt_s / lip_period_s * BOTTOM_BINS as f64;
        if !turned.is_finite() {
            return;
        }
        let crossed = ((turned.floor() - self.angle_bins.floor()) as usize).min(BOTTOM_BINS);
        let mut bin = self.angle_bins as usize;
        for _ in 0..crossed {
            self.surface[bin] = self.surface[bin].max(self.deepest_in_bin);
            self.deepest_in_bin = x;
            bin = (bin + 1) % BOTTOM_BINS;
        }
        self.angle_bins = turned % BOTTOM_BINS as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIP_PERIOD_S: f64 = 0.05;
    const DT_S: f64 = 1e-4;
    /// The bins' resolution at 2 mm/s: a bin is written with the deepest tip while crossing it.
    const BIN_FEED: f64 = 0.002 * LIP_PERIOD_S / BOTTOM_BINS as f64 * 1.5;

    /// Feeds from `x` at `v` for `t_s`, returning the position and the last chip.
    fn feed(chip: &mut Chip, mut x: f64, v: f64, t_s: f64) -> (f64, f64) {
        let mut h = 0.0;
        for _ in 0..(t_s / DT_S).round() as usize {
            h = chip.thickness(x);
            x += v * DT_S;
            chip.turn(x, DT_S, LIP_PERIOD_S);
        }
        (x, h)
    }

    #[test]
    fn a_steady_feed_cuts_its_feed_per_lip() {
        let mut chip = Chip::flat(0.0);
        let (x, h) = feed(&mut chip, 0.0, 0.002, 0.3);
        assert!((h - 0.002 * LIP_PERIOD_S).abs() < BIN_FEED, "{h}");
        assert!((chip.deepest() - x).abs() < 0.002 * DT_S * 2.0);
    }

    #[test]
    fn entering_the_chip_grows_from_zero_over_one_pitch() {
        let mut chip = Chip::flat(0.0);
        let (_, h_half) = feed(&mut chip, 0.0, 0.002, LIP_PERIOD_S / 2.0);
        assert!((h_half - 0.002 * LIP_PERIOD_S / 2.0).abs() < BIN_FEED, "{h_half}");
    }

    #[test]
    fn a_tip_withdrawn_less_than_the_chip_still_cuts_a_thinner_one() {
        let mut chip = Chip::flat(0.0);
        let (x, h) = feed(&mut chip, 0.0, 0.002, 0.3);
        assert!((chip.thickness(x - 10e-6) - (h - 10e-6)).abs() < 1e-7);
        assert_eq!(chip.thickness(x - 2.0 * h), 0.0, "withdrawn behind the surface left");
        assert_eq!(chip.thickness(-1e-3), 0.0, "outside the material");
    }

    #[test]
    fn a_standing_tip_sparks_out_within_one_pitch() {
        let mut chip = Chip::flat(0.0);
        let (x, h) = feed(&mut chip, 0.0, 0.002, 0.3);
        let (_, h_half) = feed(&mut chip, x, 0.0, LIP_PERIOD_S / 2.0);
        assert!(h_half > 0.3 * h && h_half < 0.7 * h, "{h_half} of {h}");
        let (_, h_after) = feed(&mut chip, x, 0.0, LIP_PERIOD_S * 0.51);
        assert!(h_after < 1e-9, "{h_after}");
        assert!(chip.thickness(x) < 1e-9, "cut flat");
    }

    #[test]
    fn a_vibration_comes_back_one_pitch_later() {
        let mut chip = Chip::flat(0.0);
        let (x, _) = feed(&mut chip, 0.0, 0.002, 0.3);
        // A 5 µm jump forward, then the steady feed again: one pitch later the lips meet the
        // step they cut, and the chip is thinner by it.
        let x = x + 5e-6;
        chip.turn(x, DT_S, LIP_PERIOD_S);
        let (x, h_before) = feed(&mut chip, x, 0.002, LIP_PERIOD_S - 3.0 * DT_S);
        let (_, h_after) = feed(&mut chip, x, 0.002, 6.0 * DT_S);
        assert!(h_before - h_after > 4e-6, "{h_before} → {h_after}");
    }

    #[test]
    fn a_fresh_workpiece_is_flat_under_the_same_spindle_angle() {
        let mut chip = Chip::flat(0.0);
        let (x, _) = feed(&mut chip, 0.0, 0.002, 0.123);
        let fresh = chip.fresh_workpiece(0.01);
        assert_eq!(fresh.angle_bins, chip.angle_bins);
        assert_eq!(fresh.deepest(), 0.01);
        assert_eq!(fresh.thickness(x), 0.0, "the tip is before the new surface");
    }

    #[test]
    fn a_fast_spindle_crosses_several_bins_per_step() {
        // 10 bins per step: every bin is still cut, and the chip is the feed per lip.
        let mut chip = Chip::flat(0.0);
        let mut x = 0.0;
        let lip_period_s = BOTTOM_BINS as f64 * DT_S / 10.0;
        let mut h = 0.0;
        for _ in 0..2000 {
            h = chip.thickness(x);
            x += 0.002 * DT_S;
            chip.turn(x, DT_S, lip_period_s);
        }
        assert!((h - 0.002 * lip_period_s).abs() < 0.002 * DT_S * 1.01, "{h}");
    }
}
