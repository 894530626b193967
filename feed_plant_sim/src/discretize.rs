//! Exact zero-order-hold discretisation of the plant's linear part, through the matrix exponential.
//!
//! For ẋ = A x + B u with u held over [t, t + h], the exact discrete system is
//! x⁺ = Ad x + Bd u with Ad = e^{A h} and Bd = ∫₀ʰ e^{A s} ds · B. Both come out of one exponential
//! of the augmented matrix [[A h, B h], [0, 0]] (Van Loan), whose top row block is [Ad, Bd].
//!
//! The workspace's one implementation does the work: [`feed_lti::c2d_zoh`] and [`feed_lti::expm`]
//! (scaling and squaring with a diagonal [6/6] Padé approximant; fixed-size nalgebra matrices,
//! nothing allocates). This module keeps the plant's three-state form and the tests that check
//! the exponential independently on the plant's own matrices.

use nalgebra::{SMatrix, SVector};

pub use feed_lti::{expm, LtiError};

/// The exact ZOH discretisation (Ad, Bd) of ẋ = A x + B u over a hold of `h_s` seconds.
///
/// Errors: [`LtiError::BadSampleTime`] unless `h_s` is positive and finite,
/// [`LtiError::NonFinite`] for a non-finite entry of `A` or `B`.
pub fn zoh_discretize(
    a: &SMatrix<f64, 3, 3>,
    b: &SVector<f64, 3>,
    h_s: f64,
) -> Result<(SMatrix<f64, 3, 3>, SVector<f64, 3>), LtiError> {
    feed_lti::c2d_zoh::<3, 1, 4>(a, b, h_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// e^M by a plain Taylor series of M/2^k, multiplied back 2^k times (not squared), as an
    /// independent check. Subdividing keeps the terms small so the series does not cancel.
    fn expm_taylor_subdivided<const N: usize>(m: &SMatrix<f64, N, N>, pieces: u32) -> SMatrix<f64, N, N> {
        let x = m / pieces as f64;
        let mut sum = SMatrix::<f64, N, N>::identity();
        let mut term = SMatrix::<f64, N, N>::identity();
        for k in 1..60 {
            term = term * x / k as f64;
            sum += term;
        }
        let mut result = SMatrix::<f64, N, N>::identity();
        for _ in 0..pieces {
            result *= sum;
        }
        result
    }

    /// The identified plant's A (SI; A does not depend on the length unit).
    fn plant_a() -> SMatrix<f64, 3, 3> {
        feed_model::FeedModel::PAPER_SI.state_space().a
    }

    #[test]
    fn expm_of_zero_is_identity_and_of_diagonal_is_exp() {
        assert_eq!(expm(&SMatrix::<f64, 3, 3>::zeros()).unwrap(), SMatrix::<f64, 3, 3>::identity());
        let d = SMatrix::<f64, 2, 2>::new(-3.0, 0.0, 0.0, 7.5);
        let e = expm(&d).unwrap();
        assert!((e[(0, 0)] - (-3.0f64).exp()).abs() < 1e-15);
        assert!((e[(1, 1)] / 7.5f64.exp() - 1.0).abs() < 1e-13);
        assert_eq!(e[(0, 1)], 0.0);
    }

    #[test]
    fn expm_matches_subdivided_taylor_series_on_the_feed_plant() {
        for h in [1e-4, 1e-3, 5e-3] {
            let mut augmented = SMatrix::<f64, 4, 4>::zeros();
            augmented.fixed_view_mut::<3, 3>(0, 0).copy_from(&(plant_a() * h));
            augmented[(2, 3)] = h;
            let pade = expm(&augmented).unwrap();
            let taylor = expm_taylor_subdivided(&augmented, 256);
            for (p, t) in pade.iter().zip(taylor.iter()) {
                assert!((p - t).abs() <= 1e-12 * t.abs().max(1e-6), "h={h}: padé {p} vs taylor {t}");
            }
        }
    }

    #[test]
    fn zoh_of_a_double_integrator_is_the_textbook_result() {
        let a = SMatrix::<f64, 3, 3>::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let b = SVector::<f64, 3>::new(0.0, 1.0, 0.0);
        let h = 0.01;
        let (ad, bd) = zoh_discretize(&a, &b, h).unwrap();
        assert!((ad[(0, 1)] - h).abs() < 1e-16);
        assert!((bd[0] - h * h / 2.0).abs() < 1e-18);
        assert!((bd[1] - h).abs() < 1e-17);
    }

    #[test]
    fn bad_sample_times_are_refused() {
        let a = plant_a();
        let b = SVector::<f64, 3>::new(0.0, 0.0, 1.0);
        for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            assert!(matches!(zoh_discretize(&a, &b, h), Err(LtiError::BadSampleTime { .. })));
        }
        let mut bad = a;
        bad[(2, 1)] = f64::NAN;
        assert!(matches!(zoh_discretize(&bad, &b, 1e-3), Err(LtiError::NonFinite { .. })));
    }
}
