//! The workpiece and the drilling thrust, input-referred in volts (a disturbance the drive
//! must overcome, like friction): what a depth controller holds against, and the breakthrough
//! lunge a through hole gives it.
//!
//! With the tool tip at `x`, the surface at `s`, thickness `h` and the drill point's length `Lp`,
//! while the tool advances (`v > 0`):
//!
//! `F = F_nom · (v̄ / v_nom)^n · φ(x) · (1 + ε(x))` while the tip is at the hole's bottom
//! (`x ≥ x_b`, the deepest point cut so far) and advancing; `F = 0` off the bottom (withdrawn,
//! pecking, standing back) or with `v̄ ≤ 0`.
//!
//! - `(v̄ / v_nom)^n`: the classical drilling thrust relation, thrust ∝ feed^n (Shaw and Oxford,
//!   "On the drilling of metals 2 — the torque and thrust in drilling", Trans. ASME 79, 1957:
//!   thrust ∝ f^0.8·d^0.8 + K·d² for feed per revolution f and diameter d). The feed per
//!   revolution is how far the bottom advanced over the last revolution, so `v̄` is the rate of
//!   the bottom `ẋ_b` averaged over one (a first-order mean, τ = one revolution at `drilling.spindle_speed_rpm`,
//!   [`Cut`]): the tool's instantaneous velocity would make the thrust an infinitely stiff damper
//!   at v → 0 (slope n·F/v) and a relay at every velocity reversal, which no drill is. The
//!   diameter is fixed and the chisel-edge term K·d² is folded into `F_nom`;
//!   `drilling.feed_exponent` is n (0.8, Shaw's).
//! - `φ(x) = clamp(min(x − s, Lp, s + h + Lp − x) / Lp, 0, 1)`: the cutting lips engage linearly
//!   as the conical point enters (0 at the surface, full after `Lp`) and disengage linearly as it
//!   leaves the far side at `s + h` (breakthrough: the thrust falls to 0 over `Lp`). A linear
//!   engagement is the first-order approximation of a cone whose lips cut along their length.
//! - `ε(x)`: optional hard spots, a seeded random field along the depth (`drilling.variation`
//!   its amplitude as a fraction, piecewise linear between knots every
//!   `drilling.variation_length_m`, knot values uniform in [−1, 1] from `drilling.variation_seed`):
//!   the same seed gives the same material, bit for bit.
//!
//! No thrust acts while the tool stands still or withdraws: the cutting lips only load the drill
//! while they remove material at the bottom of the hole. `h = 0` (the default) means no workpiece.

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
    /// One spindle revolution [s]: the feed per revolution is the mean feed rate over it.
    pub revolution_s: f64,
}

/// The state of the cut: the hole's bottom and its rate averaged over a revolution,
/// `v̄' = (ẋ_b − v̄)/τ` (stepped exactly for the rate held over a sub-step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    /// The deepest tip position so far, from the surface of a fresh workpiece on.
    pub bottom_m: f64,
    pub mean_feed_m_s: f64,
}

impl Cut {
    /// An undrilled workpiece.
    pub fn new(workpiece: &Workpiece) -> Cut {
        Cut { bottom_m: workpiece.surface_m, mean_feed_m_s: 0.0 }
    }

    /// Whether the tip at `x_m` is on the bottom (cutting if it advances).
    pub fn on_bottom(&self, x_m: f64) -> bool {
        x_m >= self.bottom_m
    }

    /// Advances the cut over a sub-step of `dt_s` that took the tip to `x_m`.
    pub fn step(&mut self, x_m: f64, dt_s: f64, revolution_s: f64) {
        let advance = (x_m - self.bottom_m).max(0.0);
        self.bottom_m = self.bottom_m.max(x_m);
        let rate = advance / dt_s;
        let decay = (-dt_s / revolution_s).exp();
        self.mean_feed_m_s = rate + (self.mean_feed_m_s - rate) * decay;
    }
}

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

    /// The thrust [V] at tip position `x_m` on the bottom of the hole (the caller checks
    /// [`Cut::on_bottom`]) with the bottom advancing at `mean_feed_m_s` over the last revolution.
    pub fn thrust_v(&self, x_m: f64, mean_feed_m_s: f64) -> f64 {
        if !(mean_feed_m_s > 0.0) {
            return 0.0;
        }
        let phi = self.engagement(x_m);
        if phi == 0.0 {
            return 0.0;
        }
        let feed = (mean_feed_m_s / self.nominal_feed_m_s).powf(self.feed_exponent);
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
    fn the_cut_follows_the_bottom_and_its_mean_feed_over_a_revolution() {
        let mut c = Cut::new(&Workpiece { surface_m: 0.0, ..W });
        assert!(!c.on_bottom(-1e-6) && c.on_bottom(0.0));
        let mut x = 0.0;
        for _ in 0..200 {
            x += 0.002 * 1e-4;
            assert!(c.on_bottom(x));
            c.step(x, 1e-4, 0.02);
        }
        // 0.02 s at 2 mm/s: the mean has risen by 1 − e⁻¹ of the way.
        assert!((c.mean_feed_m_s - 0.002 * (1.0 - (-1.0f64).exp())).abs() < 1e-9, "{}", c.mean_feed_m_s);
        assert!(!c.on_bottom(x - 1e-6), "withdrawn");
        c.step(x - 1e-3, 1.0, 0.02);
        assert!(c.mean_feed_m_s.abs() < 1e-12, "withdrawing cuts nothing: {}", c.mean_feed_m_s);
        assert_eq!(c.bottom_m, x);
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
