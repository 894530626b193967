//! Exact zero-order-hold discretisation of a linear system, through the matrix exponential.
//!
//! For ẋ = A x + B u with u held over [t, t + h], the exact discrete system is
//! x⁺ = Ad x + Bd u with Ad = e^{A h} and Bd = ∫₀ʰ e^{A s} ds · B. Both come out of one exponential
//! of the augmented matrix [[A h, B h], [0, 0]] (Van Loan), whose top row block is [Ad, Bd].
//!
//! The exponential uses scaling and squaring with a diagonal [6/6] Padé approximant: the matrix is
//! halved until its 1-norm is ≤ 0.5, where the [6/6] Padé error is below 1e-16 relative, then squared
//! back. Fixed-size nalgebra matrices: nothing allocates.

use nalgebra::{Const, DimMin, SMatrix, SVector};

/// A discretisation that cannot be carried out.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DiscretizeError {
    #[error("the sample time must be positive and finite, got {h_s} s")]
    BadSampleTime { h_s: f64 },
    #[error("the continuous-time matrices contain a non-finite entry")]
    NonFinite,
    /// The Padé denominator could not be inverted (only possible for non-finite or absurd input).
    #[error("the matrix exponential's Padé denominator is singular")]
    SingularPade,
}

/// [6/6] Padé coefficients c_k = (2q−k)! q! / ((2q)! k! (q−k)!) for q = 6.
const PADE6: [f64; 7] = [1.0, 0.5, 5.0 / 44.0, 1.0 / 66.0, 1.0 / 792.0, 1.0 / 15840.0, 1.0 / 665280.0];

/// The 1-norm below which the [6/6] approximant is used unscaled.
const PADE6_NORM_LIMIT: f64 = 0.5;

fn norm_1<const N: usize>(m: &SMatrix<f64, N, N>) -> f64 {
    m.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// e^M by scaling and squaring with a [6/6] Padé approximant.
pub fn expm<const N: usize>(m: &SMatrix<f64, N, N>) -> Result<SMatrix<f64, N, N>, DiscretizeError>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    if m.iter().any(|x| !x.is_finite()) {
        return Err(DiscretizeError::NonFinite);
    }
    let norm = norm_1(m);
    // Number of halvings that bring the norm under the Padé limit.
    let squarings = if norm > PADE6_NORM_LIMIT { (norm / PADE6_NORM_LIMIT).log2().ceil() as i32 } else { 0 };
    let x = m * 2f64.powi(-squarings);

    // Numerator N(X) = Σ c_k X^k, denominator D(X) = Σ (−1)^k c_k X^k: even powers shared, odd flip.
    let identity = SMatrix::<f64, N, N>::identity();
    let mut even = identity * PADE6[0];
    let mut odd = SMatrix::<f64, N, N>::zeros();
    let mut power = identity;
    for (k, c) in PADE6.iter().enumerate().skip(1) {
        power *= x;
        if k % 2 == 0 {
            even += power * *c;
        } else {
            odd += power * *c;
        }
    }
    let numerator = even + odd;
    let denominator = even - odd;
    let mut result = denominator.lu().solve(&numerator).ok_or(DiscretizeError::SingularPade)?;
    for _ in 0..squarings {
        result = result * result;
    }
    if result.iter().any(|x| !x.is_finite()) {
        return Err(DiscretizeError::NonFinite);
    }
    Ok(result)
}

/// The exact ZOH discretisation (Ad, Bd) of ẋ = A x + B u over a hold of `h_s` seconds.
pub fn zoh_discretize(
    a: &SMatrix<f64, 3, 3>,
    b: &SVector<f64, 3>,
    h_s: f64,
) -> Result<(SMatrix<f64, 3, 3>, SVector<f64, 3>), DiscretizeError> {
    if !(h_s.is_finite() && h_s > 0.0) {
        return Err(DiscretizeError::BadSampleTime { h_s });
    }
    let mut augmented = SMatrix::<f64, 4, 4>::zeros();
    augmented.fixed_view_mut::<3, 3>(0, 0).copy_from(&(a * h_s));
    augmented.fixed_view_mut::<3, 1>(0, 3).copy_from(&(b * h_s));
    let e = expm(&augmented)?;
    Ok((e.fixed_view::<3, 3>(0, 0).into_owned(), e.fixed_view::<3, 1>(0, 3).into_owned()))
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

    fn plant_a(a1: f64, a0: f64) -> SMatrix<f64, 3, 3> {
        SMatrix::<f64, 3, 3>::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -a0, -a1)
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
            augmented.fixed_view_mut::<3, 3>(0, 0).copy_from(&(plant_a(67.3, 35284.37) * h));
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
        let a = plant_a(67.3, 35284.37);
        let b = SVector::<f64, 3>::new(0.0, 0.0, 1.0);
        for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            assert!(matches!(zoh_discretize(&a, &b, h), Err(DiscretizeError::BadSampleTime { .. })));
        }
        let mut bad = a;
        bad[(2, 1)] = f64::NAN;
        assert_eq!(zoh_discretize(&bad, &b, 1e-3), Err(DiscretizeError::NonFinite));
    }
}
