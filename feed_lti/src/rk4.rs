//! A reference to check the discretisations against: `ẋ = A x + B u(t)` integrated by classical
//! Runge–Kutta in many small steps. It shares nothing with [`crate::expm`] (no exponential, no
//! Padé, no augmented matrix), so agreement with it is evidence, not a restatement.

use nalgebra::{SMatrix, SVector};

/// `x(duration_s)` of `ẋ = A x + B u(t)` from `x(0) = x0`, by classical fourth-order Runge–Kutta
/// in `steps` equal steps (the error falls as `(|λ|·duration_s / steps)⁴`). For tests and design
/// checks, not a loop: it takes `4·steps` evaluations of `u`.
///
/// ```
/// use nalgebra::{Matrix1, Vector1};
/// // ẋ = −x from 1 over 1 s: e^{-1}.
/// let x = feed_lti::simulate_rk4(&Matrix1::new(-1.0), &Vector1::new(0.0), Vector1::new(1.0), |_| 0.0, 1.0, 100);
/// assert!((x[0] - (-1.0f64).exp()).abs() < 1e-9);
/// ```
pub fn simulate_rk4<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    x0: SVector<f64, N>,
    u: impl Fn(f64) -> f64,
    duration_s: f64,
    steps: usize,
) -> SVector<f64, N> {
    let f = |x: &SVector<f64, N>, t: f64| a * x + b * u(t);
    let h = duration_s / steps as f64;
    let mut x = x0;
    for i in 0..steps {
        let t = i as f64 * h;
        let k1 = f(&x, t);
        let k2 = f(&(x + k1 * (h / 2.0)), t + h / 2.0);
        let k3 = f(&(x + k2 * (h / 2.0)), t + h / 2.0);
        let k4 = f(&(x + k3 * h), t + h);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    x
}
