//! Exact zero-order-hold discretisation of small fixed-size LTI filters, and the filter forms the
//! two MRAC structures share.
//!
//! Private to the MRAC laws: it runs once, at construction. `design::c2d_zoh` gives the
//! zero-order hold only; the laws also need the triangle-hold term for sampled smooth signals
//! (see [`Zoh`]), so the three integrals are computed together here by scaling and squaring,
//! which needs no inverse of `A` (the Λ-filters and the test plant have poles at or near zero).

use nalgebra::{SMatrix, SVector};

/// Terms of the Taylor series of φ₁ after scaling: with ‖X‖ ≤ 1/4 the 18th term is below 1e-27.
const PHI1_TAYLOR_TERMS: usize = 18;

/// A filter `ẋ = A x + B v` discretised exactly for two holds of its input over a sample:
/// - zero-order hold (the input is constant, as the applied command is):
///   `x[k+1] = ad·x[k] + bd·v[k]`;
/// - triangle hold (the input moves linearly from `v[k]` to `v[k+1]`, as a sampled smooth signal
///   such as the measured position or the reference does): `x[k+1] = ad·x[k] + bd·v[k] +
///   slope·(v[k+1] − v[k])`. A ZOH on such a signal would delay it by half a sample, which at 2 Hz
///   shifts the reference model by ≈ 0.3 mm of the 50 mm sine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Zoh<const N: usize> {
    pub ad: SMatrix<f64, N, N>,
    pub bd: SVector<f64, N>,
    /// `∫₀^dt e^{A(dt−τ)} B τ/dt dτ`.
    pub slope: SVector<f64, N>,
}

impl<const N: usize> Zoh<N> {
    /// One sample with the input held at `v`.
    pub fn step_held(&self, x: &SVector<f64, N>, v: f64) -> SVector<f64, N> {
        self.ad * x + self.bd * v
    }

    /// One sample with the input moving linearly from `v_then` to `v_now`.
    pub fn step_ramp(&self, x: &SVector<f64, N>, v_then: f64, v_now: f64) -> SVector<f64, N> {
        self.ad * x + self.bd * v_then + self.slope * (v_now - v_then)
    }
}

/// Exact discretisation of `ẋ = A x + B u` with sample period `dt_s`, for both holds.
///
/// With `E(h) = e^{Ah}`, `G0(h) = ∫₀^h e^{Aσ} dσ`, `G1(h) = ∫₀^h e^{Aσ}(h − σ) dσ`, the doubling
/// rules `E(2h) = E²`, `G0(2h) = (I + E)·G0`, `G1(2h) = h·G0 + (I + E)·G1` (split the integral at
/// h) take a short Taylor series at a small `h` up to `dt`.
pub(crate) fn zoh<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    dt_s: f64,
) -> Zoh<N> {
    // Scale h = dt/2^s down until ‖A h‖ ≤ 1/4 so the short Taylor series is exact to rounding.
    let norm = (a * dt_s).norm();
    let squarings = if norm > 0.25 { (norm / 0.25).log2().ceil() as i32 } else { 0 };
    let mut h = dt_s / 2f64.powi(squarings);
    let y = a * h;
    let identity = SMatrix::<f64, N, N>::identity();
    // φ1 = Σ Y^j/(j+1)!, φ2 = Σ Y^j/(j+2)!; G0 = h·φ1, G1 = h²·φ2, E = I + Y·φ1.
    let mut term = identity;
    let mut phi1 = identity;
    let mut phi2 = identity * 0.5;
    for j in 1..PHI1_TAYLOR_TERMS {
        term = term * y / (j as f64 + 1.0); // Y^j/(j+1)!
        phi1 += term;
        phi2 += term / (j as f64 + 2.0);
    }
    let mut e = identity + y * phi1;
    let mut g0 = phi1 * h;
    let mut g1 = phi2 * (h * h);
    for _ in 0..squarings {
        let i_plus_e = identity + e;
        g1 = g0 * h + i_plus_e * g1;
        g0 = i_plus_e * g0;
        e = e * e;
        h *= 2.0;
    }
    Zoh { ad: e, bd: g0 * b, slope: g1 * b / dt_s }
}

/// The unity-DC-gain low-pass `c₀ / (sᴺ + c_{N−1} s^{N−1} + … + c₀)` in phase-variable form
/// whose states are the output and its derivatives, `x = [y, ẏ, ÿ, …]`. That choice lets `align`
/// put a filter (or the reference model) exactly on the plant's position, velocity and
/// acceleration, and a constant input `v` has the steady state `[v, 0, 0, …]`.
///
/// `den` holds `[c₀, c₁, …, c_{N−1}]` (ascending powers, leading 1 implied).
pub(crate) fn unity_dc_lowpass<const N: usize>(den: [f64; N], dt_s: f64) -> Zoh<N> {
    let mut a = SMatrix::<f64, N, N>::zeros();
    for i in 0..N - 1 {
        a[(i, i + 1)] = 1.0;
    }
    for (j, c) in den.iter().enumerate() {
        a[(N - 1, j)] = -c;
    }
    let mut b = SVector::<f64, N>::zeros();
    b[N - 1] = den[0];
    zoh(&a, &b, dt_s)
}

/// `(s + p₁)(s + p₂)…` expanded into ascending coefficients without the leading 1.
pub(crate) fn poly_from_real_poles<const N: usize>(poles: [f64; N]) -> [f64; N] {
    // full[k] is the coefficient of s^k; start from the constant polynomial 1.
    let mut full = [0.0; 8];
    full[0] = 1.0;
    for (degree, p) in poles.iter().enumerate() {
        for k in (0..=degree + 1).rev() {
            let shifted = if k > 0 { full[k - 1] } else { 0.0 };
            full[k] = shifted + p * full[k];
        }
    }
    let mut out = [0.0; N];
    out.copy_from_slice(&full[..N]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Vector1, Vector2};

    #[test]
    fn first_order_lag_matches_closed_form() {
        for (lambda, dt) in [(300.0, 1e-3), (10.0, 1e-3), (5000.0, 2e-3)] {
            let d = zoh(&Matrix1::new(-lambda), &Vector1::new(10.0), dt);
            let e = (-lambda * dt).exp();
            assert!((d.ad[0] - e).abs() < 1e-15);
            assert!((d.bd[0] - 10.0 * (1.0 - e) / lambda).abs() < 1e-15);
            // ∫₀^dt e^{−λ(dt−τ)}·10·τ/dt dτ = 10/λ − 10(1 − e)/(λ²dt)
            let slope = 10.0 / lambda - 10.0 * (1.0 - e) / (lambda * lambda * dt);
            assert!((d.slope[0] - slope).abs() < 1e-14, "{} vs {slope}", d.slope[0]);
        }
    }

    #[test]
    fn double_integrator_is_exact_despite_singular_a() {
        let dt = 0.37;
        let d = zoh(&Matrix2::new(0.0, 1.0, 0.0, 0.0), &Vector2::new(0.0, 1.0), dt);
        assert!((d.ad - Matrix2::new(1.0, dt, 0.0, 1.0)).norm() < 1e-14);
        assert!((d.bd - Vector2::new(dt * dt / 2.0, dt)).norm() < 1e-14);
        // A unit ramp input over one sample: velocity dt/2, position dt²/6.
        assert!((d.slope - Vector2::new(dt * dt / 6.0, dt / 2.0)).norm() < 1e-14);
    }

    #[test]
    fn lowpass_has_unit_dc_gain_and_derivative_states() {
        // A constant input is a fixed point [v, 0, 0] of the discrete filter.
        let f = unity_dc_lowpass(poly_from_real_poles([1000.0, 300.0, 300.0]), 1e-3);
        let x = SVector::<f64, 3>::new(2.5, 0.0, 0.0);
        let next = f.step_held(&x, 2.5);
        // The states span 1e0 (position) to 1e6 (acceleration) in scale: compare relatively.
        assert!((next[0] - 2.5).abs() < 1e-9 && next[1].abs() < 1e-6 && next[2].abs() < 1e-3, "{next}");
    }

    #[test]
    fn agrees_with_design_c2d_zoh_on_the_plant() {
        // The position plant Gv(s)/s at 1 kHz: two independent algorithms (Padé/Van Loan there).
        let a = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -35_284.37, -67.3);
        let b = nalgebra::Vector3::new(0.0, 0.0, 7_021_589.65);
        let mine = zoh(&a, &b, 1e-3);
        let (phi, gamma) = crate::design::c2d_zoh::<3, 1, 4>(&a, &b, 1e-3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert!((mine.ad[(i, j)] - phi[(i, j)]).abs() <= 1e-11 * phi[(i, j)].abs().max(1.0));
            }
            assert!((mine.bd[i] - gamma[i]).abs() <= 1e-11 * gamma[i].abs().max(1.0), "{} vs {}", mine.bd[i], gamma[i]);
        }
    }

    #[test]
    fn poles_expand_to_polynomial() {
        // (s+1)(s+2)(s+3) = s³ + 6s² + 11s + 6
        assert_eq!(poly_from_real_poles([1.0, 2.0, 3.0]), [6.0, 11.0, 6.0]);
    }
}
