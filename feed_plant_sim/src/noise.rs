//! A small deterministic Gaussian generator for measurement noise: SplitMix64 for the bits and
//! Box–Muller for the shape. Same seed, same bits, on every platform (no library's algorithm can
//! change under us between versions).

/// Seeded standard-normal generator.
#[derive(Clone, Debug)]
pub struct GaussianNoise {
    state: u64,
    /// Box–Muller makes two samples at a time; the second waits here.
    spare: Option<f64>,
}

impl GaussianNoise {
    pub fn new(seed: u64) -> GaussianNoise {
        GaussianNoise { state: seed, spare: None }
    }

    /// SplitMix64 (Steele, Lea, Flood 2014): passes BigCrush, one add and three multiply-xorshifts.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1]: the top 53 bits, shifted off zero so the logarithm below stays finite.
    fn next_unit_open_below(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }

    /// One standard-normal sample.
    pub fn next_standard_normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = self.next_unit_open_below();
        let u2 = self.next_unit_open_below();
        let radius = (-2.0 * u1.ln()).sqrt();
        let angle = std::f64::consts::TAU * u2;
        self.spare = Some(radius * angle.sin());
        radius * angle.cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // First outputs of the reference SplitMix64 for seed 1234567.
        let mut g = GaussianNoise::new(1234567);
        assert_eq!(g.next_u64(), 6457827717110365317);
        assert_eq!(g.next_u64(), 3203168211198807973);
    }

    #[test]
    fn samples_have_unit_variance_and_zero_mean() {
        let mut g = GaussianNoise::new(1);
        let n = 200_000;
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for _ in 0..n {
            let z = g.next_standard_normal();
            sum += z;
            sum_sq += z * z;
        }
        let mean = sum / n as f64;
        let var = sum_sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
    }

    #[test]
    fn same_seed_same_bits_other_seed_other_bits() {
        let draw = |seed| {
            let mut g = GaussianNoise::new(seed);
            (0..64).map(|_| g.next_standard_normal().to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
    }
}
