//! The workpiece and the drilling thrust, input-referred in volts (a disturbance the drive
//! must overcome, like friction): what a depth controller holds against, and the breakthrough
//! lunge a through hole gives it.
//!
//! With the tool tip at `x`, the surface at `s`, thickness `h` and the drill point's length `Lp`:
//!
//! `F = F_nom · (c / c_nom)^n · φ(x) · (1 + ε(x))`, `c` the chip each cutting lip cuts (its depth
//! beyond the bottom the previous lip left at the same angle, one lip pitch earlier: [`Chip`],
//! the regenerative chip model), `c_nom = v_nom · pitch`; `F = 0` where the tip is withdrawn
//! behind that bottom (pecking, standing back) or outside the material.
//!
//! - `(c / c_nom)^n`: the classical drilling thrust relation, thrust ∝ feed^n (Shaw and Oxford,
//!   "On the drilling of metals 2 — the torque and thrust in drilling", Trans. ASME 79, 1957:
//!   thrust ∝ f^0.8·d^0.8 + K·d² for feed per revolution f and diameter d), the feed per lip
//!   taken as the chip the lip actually cuts. A steady feed `v` cuts `c = v · pitch`, so the
//!   thrust is `F_nom · (v / v_nom)^n`. The diameter is fixed and the chisel-edge term K·d² is
//!   folded into `F_nom`; `drilling.feed_exponent` is n (0.8, Shaw's); the pitch is one
//!   revolution at `drilling.spindle_speed_rpm` over `drilling.cutting_lips`.
//! - Because the chip is cut from the surface one pitch old, a tip that withdraws a few µm
//!   still cuts (a thinner chip), a standing tip sparks out within one pitch (the thrust fades
//!   in a dwell), and a vibration of the feed returns one pitch later (regenerative chatter: at
//!   600 rpm the chip's stiffness n·F/c is 12 V/mm, more than the paper's position gain of 5 V/mm).
//! - `φ(x) = clamp(min(x − s, Lp, s + h + Lp − x) / Lp, 0, 1)`: the cutting lips engage linearly
//!   as the conical point enters (0 at the surface, full after `Lp`) and disengage linearly as it
//!   leaves the far side at `s + h` (breakthrough: the thrust falls to 0 over `Lp`). A linear
//!   engagement is the first-order approximation of a cone whose lips cut along their length.
//! - `ε(x)`: optional hard spots, a seeded random field along the depth (`drilling.variation`
//!   its amplitude as a fraction, piecewise linear between knots every
//!   `drilling.variation_length_m`, knot values uniform in [−1, 1] from `drilling.variation_seed`):
//!   the same seed gives the same material, bit for bit.
//!
//! `h = 0` (the default) means no workpiece.

/// The workpiece and thrust parameters [SI; thrust in V].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Workpiece {
    pub surface_m: f64,
    pub thickness_m: f64,
    pub thrust_v: f64,
    pub nominal_feed_m_s: f64,
    pub feed_exponent: f64,
    pub point_length_m: f64,
    pub variation: f64,
    pub variation_length_m: f64,
    pub variation_seed: u64,
    /// One spindle revolution [s].
    pub revolution_s: f64,
    /// Cutting lips (2 for a twist drill): each cuts the chip the previous one left, one pitch
    /// (`revolution_s / cutting_lips`) earlier.
    pub cutting_lips: u32,
}

pub use feed_model::chip::Chip;

impl Workpiece {
    /// Whether there is a workpiece at all (`thickness_m > 0`).
    pub fn present(&self) -> bool {
        self.thickness_m > 0.0
    }

    /// The far side (a feed beyond it breaks through).
    pub fn far_side_m(&self) -> f64 {
        self.surface_m + self.thickness_m
    }

    /// The engaged fraction of the drill point at tip position `x_m`.
    pub fn engagement(&self, x_m: f64) -> f64 {
        if !self.present() {
            return 0.0;
        }
        let lp = self.point_length_m;
        let into = x_m - self.surface_m;
        let out = self.far_side_m() + lp - x_m;
        (into.min(lp).min(out) / lp).clamp(0.0, 1.0)
    }

    /// The time one lip takes to reach where the previous one cut [s].
    pub fn lip_period_s(&self) -> f64 {
        self.revolution_s / self.cutting_lips as f64
    }

    /// The hole of an undrilled workpiece: its flat surface.
    pub fn undrilled(&self) -> Chip {
        Chip::flat(self.surface_m)
    }

    /// The thrust [V] with the tip at `x_m` in the hole `chip`: the chip it cuts, as the feed
    /// rate that cuts it steadily.
    pub fn thrust_in_v(&self, chip: &Chip, x_m: f64) -> f64 {
        self.thrust_v(x_m, chip.thickness(x_m) / self.lip_period_s())
    }

    /// The thrust [V] at tip position `x_m` cutting the chip of a steady feed `feed_m_s`.
    pub fn thrust_v(&self, x_m: f64, feed_m_s: f64) -> f64 {
        if !(feed_m_s > 0.0) {
            return 0.0;
        }
        let phi = self.engagement(x_m);
        if phi == 0.0 {
            return 0.0;
        }
        let feed = (feed_m_s / self.nominal_feed_m_s).powf(self.feed_exponent);
        self.thrust_v * feed * phi * (1.0 + self.variation * self.hard_spot(x_m - self.surface_m))
    }

    /// ε/variation at depth `depth_m` below the surface: in [−1, 1].
    fn hard_spot(&self, depth_m: f64) -> f64 {
        if self.variation == 0.0 {
            return 0.0;
        }
        let u = (depth_m / self.variation_length_m).max(0.0);
        let k = u.floor();
        let f = u - k;
        let (a, b) = (knot(self.variation_seed, k as u64), knot(self.variation_seed, k as u64 + 1));
        a + (b - a) * f
    }
}

/// A knot value uniform in [−1, 1] from (seed, index): splitmix64, so no state and no table.
fn knot(seed: u64, index: u64) -> f64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ index.wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: Workpiece = Workpiece {
        surface_m: 0.02,
        thickness_m: 0.005,
        thrust_v: 1.5,
        nominal_feed_m_s: 0.002,
        feed_exponent: 0.8,
        point_length_m: 0.0015,
        variation: 0.0,
        variation_length_m: 0.001,
        variation_seed: 1,
        revolution_s: 0.02,
        cutting_lips: 2,
    };

    #[test]
    fn thrust_is_zero_outside_rises_on_entry_falls_at_breakthrough() {
        let v = 0.002;
        assert_eq!(W.thrust_v(0.019, v), 0.0, "before the surface");
        assert!((W.thrust_v(0.02075, v) - 0.75).abs() < 1e-12, "half the point in");
        assert_eq!(W.thrust_v(0.022, v), 1.5, "fully engaged, nominal feed");
        assert!((W.thrust_v(0.02575, v) - 0.75).abs() < 1e-12, "half the point through the far side");
        assert_eq!(W.thrust_v(0.0266, v), 0.0, "broken through");
        assert_eq!(W.thrust_v(0.022, 0.0), 0.0, "standing still");
        assert_eq!(Workpiece { thickness_m: 0.0, ..W }.thrust_v(0.022, v), 0.0, "no workpiece");
    }

    #[test]
    fn a_steady_feed_in_the_hole_gives_the_thrust_of_its_feed_rate() {
        let w = Workpiece { thickness_m: 0.05, ..W };
        let mut chip = w.undrilled();
        let dt = 1e-4;
        let mut x = 0.02;
        assert_eq!(w.thrust_in_v(&chip, x), 0.0, "at the surface");
        for _ in 0..20_000 {
            x += 0.002 * dt;
            chip.turn(x, dt, w.lip_period_s());
        }
        // 4 mm in, the point fully engaged: 1.5 V, within the chip's resolution of one step's
        // feed (a step crosses 5 bins here, all cut at its end): n·F·dt/pitch = 0.012 V.
        let f = w.thrust_in_v(&chip, x);
        assert!((f - 1.5).abs() < 0.015, "{f}");
        // Withdrawn 1 µm of the 20 µm chip (W: 3000 rpm, 2 lips): still cutting, (19/20)^0.8 of it.
        assert!((w.thrust_in_v(&chip, x - 1e-6) / f - 0.95f64.powf(0.8)).abs() < 0.01, "withdrawn 1 µm");
        assert_eq!(w.thrust_in_v(&chip, x - 1e-3), 0.0, "withdrawn behind the bottom");
    }

    #[test]
    fn thrust_follows_the_feed_to_the_power_n() {
        let ratio = W.thrust_v(0.022, 0.004) / W.thrust_v(0.022, 0.002);
        assert!((ratio - 2f64.powf(0.8)).abs() < 1e-12, "{ratio}");
    }

    #[test]
    fn hard_spots_are_seeded_bounded_and_continuous() {
        let w = Workpiece { variation: 0.3, thickness_m: 0.05, ..W };
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        let mut prev = w.thrust_v(0.0215, 0.002);
        for i in 0..10_000 {
            let x = 0.0215 + i as f64 * 2e-6;
            let f = w.thrust_v(x, 0.002);
            // The steepest slope: 1.5 V · 0.3 · 2 per knot spacing of 1 mm, times the 2 µm step.
            assert!((f - prev).abs() <= 1.5 * 0.3 * 2.0 / 0.001 * 2e-6 + 1e-12, "continuous at {x}");
            prev = f;
            lo = lo.min(f);
            hi = hi.max(f);
        }
        assert!(lo >= 1.5 * 0.7 - 1e-12 && hi <= 1.5 * 1.3 + 1e-12 && hi - lo > 0.3, "[{lo}, {hi}]");
        assert_eq!(w.thrust_v(0.03, 0.002), Workpiece { variation: 0.3, thickness_m: 0.05, ..W }.thrust_v(0.03, 0.002));
        assert_ne!(w.thrust_v(0.03, 0.002), Workpiece { variation_seed: 2, ..w }.thrust_v(0.03, 0.002));
    }
}
