//! Exact discretisation of small fixed-size LTI filters for the two holds the MRAC laws need, and
//! the filter forms the two MRAC structures share.
//!
//! Private to the MRAC laws: it runs once, at construction. The discretisation itself is
//! [`feed_lti`]'s (Padé/Van Loan, no inverse of `A`, so the Λ-filters and the test plant with poles
//! at or near zero are fine): [`feed_lti::c2d_zoh`] for the held input and [`feed_lti::c2d_foh`]'s
//! ramp term for sampled smooth signals (see [`Zoh`]).

use feed_lti::{c2d_foh, c2d_zoh, LtiError};
use nalgebra::{SMatrix, SVector};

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

/// The filter orders the MRAC laws use, with the augmented sizes `feed_lti` needs
/// (`N + 1` for the zero-order hold, `N + 2` for the first-order hold): stable Rust cannot write
/// `N + 1` in a type, so each order is listed once here.
pub(crate) trait Discretise<const N: usize>: Sized {
    /// Exact discretisation of `ẋ = A x + B v` with sample period `dt_s`, for both holds.
    fn discretise(a: &SMatrix<f64, N, N>, b: &SVector<f64, N>, dt_s: f64) -> Result<Self, LtiError>;
}

macro_rules! discretise_orders {
    ($($n:literal => $zoh_size:literal, $foh_size:literal;)*) => {$(
        impl Discretise<$n> for Zoh<$n> {
            fn discretise(a: &SMatrix<f64, $n, $n>, b: &SVector<f64, $n>, dt_s: f64) -> Result<Self, LtiError> {
                let (ad, bd) = c2d_zoh::<$n, 1, $zoh_size>(a, b, dt_s)?;
                // c2d_foh: x[k+1] = Φ x[k] + Γ0 v[k] + Γ1 v[k+1] with Γ0 + Γ1 the held response
                // and Γ1 = ∫₀^dt e^{A(dt−τ)} B τ/dt dτ. step_ramp writes the same update as
                // bd·v[k] + slope·(v[k+1] − v[k]), so slope = Γ1 (and bd = Γ0 + Γ1, taken from
                // c2d_zoh directly rather than as the difference and sum of two rounded terms).
                let (_, _, ramp) = c2d_foh::<$n, 1, $foh_size>(a, b, dt_s)?;
                Ok(Zoh { ad, bd, slope: ramp })
            }
        }
    )*};
}

discretise_orders! {
    1 => 2, 3;
    2 => 3, 4;
    3 => 4, 5;
}

/// Exact discretisation of `ẋ = A x + B u` with sample period `dt_s`, for both holds.
///
/// Errors: a non-positive or non-finite `dt_s`, or a non-finite `A` or `B` (the configuration
/// checks reject those first).
pub(crate) fn zoh<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    dt_s: f64,
) -> Result<Zoh<N>, LtiError>
where
    Zoh<N>: Discretise<N>,
{
    Zoh::discretise(a, b, dt_s)
}

/// The unity-DC-gain low-pass `c₀ / (sᴺ + c_{N−1} s^{N−1} + … + c₀)` in phase-variable form
/// whose states are the output and its derivatives, `x = [y, ẏ, ÿ, …]`. That choice lets `align`
/// put a filter (or the reference model) exactly on the plant's position, velocity and
/// acceleration, and a constant input `v` has the steady state `[v, 0, 0, …]`.
///
/// `den` holds `[c₀, c₁, …, c_{N−1}]` (ascending powers, leading 1 implied).
pub(crate) fn unity_dc_lowpass<const N: usize>(den: [f64; N], dt_s: f64) -> Result<Zoh<N>, LtiError>
where
    Zoh<N>: Discretise<N>,
{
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

    /// The three parts of `Zoh` are each a response over one sample, so each can be integrated
    /// (by feed_lti's Runge–Kutta reference, which shares nothing with the exponential they come from):
    /// column j of `ad` from the state `e_j` with no input, `bd` from rest with the input held at 1,
    /// `slope` from rest with the input ramping from 0 to 1. Entries are compared relative to the
    /// largest entry of their column (the states of one filter span many decades).
    fn assert_matches_integration<const N: usize>(what: &str, a: &SMatrix<f64, N, N>, b: &SVector<f64, N>, dt: f64, tol: f64)
    where
        Zoh<N>: Discretise<N>,
    {
        let d = zoh(a, b, dt).unwrap();
        let integrate = |x0, v: &dyn Fn(f64) -> f64, b: &SVector<f64, N>| feed_lti::simulate_rk4(a, b, x0, v, dt, 2000);
        let close = |got: SVector<f64, N>, want: SVector<f64, N>, part: &str| {
            let scale = want.amax().max(f64::MIN_POSITIVE);
            assert!((got - want).amax() <= tol * scale, "{what}, {part}: {got} vs integrated {want}");
        };
        for j in 0..N {
            let mut e_j = SVector::<f64, N>::zeros();
            e_j[j] = 1.0;
            let want = integrate(e_j, &|_| 0.0, &SVector::zeros());
            close(d.ad.column(j).into_owned(), want, &format!("ad column {j}"));
        }
        close(d.bd, integrate(SVector::zeros(), &|_| 1.0, b), "bd (held input)");
        close(d.slope, integrate(SVector::zeros(), &|t| t / dt, b), "slope (ramped input)");
    }

    #[test]
    fn every_filter_the_laws_use_matches_a_fine_integration() {
        // The filters at the default settings, 1 kHz: the test plant (Gv(s)/s), the rd3 reference
        // model Wm (its matrix spans 1e-7 … 5e4), 1/Λ, the paper's M(s) and its λ-lag. The hold
        // mapping (bd from c2d_zoh, slope = c2d_foh's Γ1) is what this checks, on feed_lti's
        // exponential, against an integration that does not use it.
        let dt = 1e-3;
        let plant = super::super::test_plant::PLANT.state_space();
        assert_matches_integration("plant", &plant.a, &plant.b, dt, 1e-10);

        let (a1, a0, pm) = (600.0, 108_900.0, 1000.0);
        let wm = unity_dc_lowpass([a0 * pm, a0 + a1 * pm, a1 + pm], dt).unwrap();
        let wm_a = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -a0 * pm, -(a0 + a1 * pm), -(a1 + pm));
        let wm_b = nalgebra::Vector3::new(0.0, 0.0, a0 * pm);
        assert_eq!(wm, zoh(&wm_a, &wm_b, dt).unwrap(), "unity_dc_lowpass is the phase-variable form");
        assert_matches_integration("Wm", &wm_a, &wm_b, dt, 1e-10);

        let [l0, l1] = poly_from_real_poles([300.0, 300.0]);
        assert_matches_integration("1/Λ", &Matrix2::new(0.0, 1.0, -l0, -l1), &Vector2::new(0.0, 1.0), dt, 1e-10);
        assert_matches_integration("M", &Matrix2::new(0.0, 1.0, -a0, -a1), &Vector2::new(0.0, a0), dt, 1e-10);
        assert_matches_integration("λ-lag", &Matrix1::new(-10.0), &Vector1::new(10.0), dt, 1e-12);
    }

    #[test]
    fn bad_periods_are_errors() {
        for dt in [0.0, -1e-3, f64::NAN] {
            assert!(matches!(zoh(&Matrix1::new(-1.0), &Vector1::new(1.0), dt), Err(LtiError::BadSampleTime { .. })));
        }
    }

    #[test]
    fn first_order_lag_matches_closed_form() {
        for (lambda, dt) in [(300.0, 1e-3), (10.0, 1e-3), (5000.0, 2e-3)] {
            let d = zoh(&Matrix1::new(-lambda), &Vector1::new(10.0), dt).unwrap();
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
        let d = zoh(&Matrix2::new(0.0, 1.0, 0.0, 0.0), &Vector2::new(0.0, 1.0), dt).unwrap();
        assert!((d.ad - Matrix2::new(1.0, dt, 0.0, 1.0)).norm() < 1e-14);
        assert!((d.bd - Vector2::new(dt * dt / 2.0, dt)).norm() < 1e-14);
        // A unit ramp input over one sample: velocity dt/2, position dt²/6.
        assert!((d.slope - Vector2::new(dt * dt / 6.0, dt / 2.0)).norm() < 1e-14);
    }

    #[test]
    fn lowpass_has_unit_dc_gain_and_derivative_states() {
        // A constant input is a fixed point [v, 0, 0] of the discrete filter.
        let f = unity_dc_lowpass(poly_from_real_poles([1000.0, 300.0, 300.0]), 1e-3).unwrap();
        let x = SVector::<f64, 3>::new(2.5, 0.0, 0.0);
        let next = f.step_held(&x, 2.5);
        // The states span 1e0 (position) to 1e6 (acceleration) in scale: compare relatively.
        assert!((next[0] - 2.5).abs() < 1e-9 && next[1].abs() < 1e-6 && next[2].abs() < 1e-3, "{next}");
    }

    #[test]
    fn poles_expand_to_polynomial() {
        // (s+1)(s+2)(s+3) = s³ + 6s² + 11s + 6
        assert_eq!(poly_from_real_poles([1.0, 2.0, 3.0]), [6.0, 11.0, 6.0]);
    }
}
