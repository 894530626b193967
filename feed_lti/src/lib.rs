//! Exact discretisation of linear time-invariant systems, in the manner of python-control's
//! `expm`/`c2d`: the matrix exponential ([`expm`]), zero-order hold ([`c2d_zoh`]) and
//! first-order (triangle) hold ([`c2d_foh`]).
//!
//! Everything is nalgebra fixed-size (`SMatrix`), so nothing allocates; the augmented sizes are
//! const parameters checked at compile time (`c2d_zoh::<3, 1, 4>`), since stable Rust cannot
//! write `N + M` in a type. Inputs are checked first and every failure is an [`LtiError`].

use nalgebra::{SMatrix, SVector};

/// Why a matrix exponential or discretisation could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LtiError {
    #[error("{what} must be finite, got {value}")]
    NonFinite { what: &'static str, value: f64 },
    #[error("sample period must be finite and > 0 s, got {dt_s} s")]
    BadSampleTime { dt_s: f64 },
    /// The Padé denominator could not be inverted (it cannot be for a finite argument after
    /// scaling; checked anyway).
    #[error("the matrix exponential's Padé denominator is singular")]
    SingularPade,
}

fn finite(what: &'static str, value: f64) -> Result<f64, LtiError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(LtiError::NonFinite { what, value })
    }
}

fn check_period(dt_s: f64) -> Result<(), LtiError> {
    if dt_s > 0.0 && dt_s.is_finite() {
        Ok(())
    } else {
        Err(LtiError::BadSampleTime { dt_s })
    }
}

/// Degree of the diagonal Padé approximant. With `‖A/2^s‖∞ ≤ 1/2`, the [6/6] approximant's relative
/// error bound is ≈ 3.4e-16 (Golub & Van Loan, Matrix Computations, Alg. 11.3.1): double precision.
const PADE_DEGREE: usize = 6;

/// `e^A` by scaling and squaring with a [6/6] Padé approximant (Golub & Van Loan Alg. 11.3.1).
///
/// Fixed size, so nothing allocates. Errors if `A` holds a NaN/Inf ([`LtiError::NonFinite`]) or
/// the Padé denominator is singular ([`LtiError::SingularPade`]).
///
/// ```
/// use nalgebra::Matrix2;
/// use feed_lti::expm;
/// // e^[[0, t], [−t, 0]] is a rotation by −t.
/// let t = 0.7_f64;
/// let e = expm(&Matrix2::new(0.0, t, -t, 0.0)).unwrap();
/// assert!((e - Matrix2::new(t.cos(), t.sin(), -t.sin(), t.cos())).amax() < 1e-15);
/// ```
pub fn expm<const S: usize>(a: &SMatrix<f64, S, S>) -> Result<SMatrix<f64, S, S>, LtiError> {
    for v in a.iter() {
        finite("matrix exponential argument", *v)?;
    }
    let norm = inf_norm(a);
    // Smallest s ≥ 0 with ‖A‖/2^s ≤ 1/2.
    let squarings = if norm > 0.5 { (norm.log2().floor() as i32 + 2).max(0) as u32 } else { 0 };
    let scaled = a / 2f64.powi(squarings as i32);

    let eye = SMatrix::<f64, S, S>::identity();
    let (mut num, mut den, mut power) = (eye, eye, eye);
    let mut c = 1.0;
    let q = PADE_DEGREE as f64;
    for k in 1..=PADE_DEGREE {
        let kf = k as f64;
        c *= (q - kf + 1.0) / ((2.0 * q - kf + 1.0) * kf);
        power = scaled * power;
        num += power * c;
        if k % 2 == 0 {
            den += power * c;
        } else {
            den -= power * c;
        }
    }
    let mut e = SMatrix::<f64, S, S>::zeros();
    for j in 0..S {
        let col = solve(&den, &num.column(j).into_owned()).ok_or(LtiError::SingularPade)?;
        e.set_column(j, &col);
    }
    for _ in 0..squarings {
        e = e * e;
    }
    Ok(e)
}

fn inf_norm<const S: usize>(a: &SMatrix<f64, S, S>) -> f64 {
    (0..S).map(|i| a.row(i).iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// `m·x = rhs` by Gaussian elimination with partial pivoting (fixed size, no allocation). `None`
/// if `m` is singular to working precision or the solution is not finite.
pub fn solve<const N: usize>(m: &SMatrix<f64, N, N>, rhs: &SVector<f64, N>) -> Option<SVector<f64, N>> {
    let mut a = *m;
    let mut x = *rhs;
    let scale = a.amax();
    if !scale.is_finite() || scale <= 0.0 {
        return None;
    }
    for k in 0..N {
        let p = (k..N).max_by(|&i, &j| a[(i, k)].abs().total_cmp(&a[(j, k)].abs()))?;
        if a[(p, k)].abs() <= scale * f64::EPSILON * N as f64 {
            return None;
        }
        a.swap_rows(k, p);
        x.swap_rows(k, p);
        for i in k + 1..N {
            let f = a[(i, k)] / a[(k, k)];
            for j in k..N {
                a[(i, j)] -= f * a[(k, j)];
            }
            x[i] -= f * x[k];
        }
    }
    for k in (0..N).rev() {
        let mut s = x[k];
        for j in k + 1..N {
            s -= a[(k, j)] * x[j];
        }
        x[k] = s / a[(k, k)];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Fills the top block rows `[A·dt, B/‖b_j‖·dt]` of an augmented matrix and returns the column
/// scales `‖b_j‖` (1 for a zero column).
fn augment<const N: usize, const M: usize, const S: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    dt_s: f64,
    aug: &mut SMatrix<f64, S, S>,
) -> Result<[f64; M], LtiError> {
    let mut scales = [1.0; M];
    for i in 0..N {
        for j in 0..N {
            aug[(i, j)] = a[(i, j)] * dt_s;
        }
    }
    for (j, scale) in scales.iter_mut().enumerate() {
        let norm = b.column(j).norm();
        finite("input matrix entry", norm)?;
        if norm > 0.0 {
            *scale = norm;
        }
        for i in 0..N {
            aug[(i, N + j)] = b[(i, j)] / *scale * dt_s;
        }
    }
    Ok(scales)
}

/// Zero-order-hold discretisation of `ẋ = A·x + B·u` with sample period `dt_s`:
/// `x[k+1] = Φ·x[k] + Γ·u[k]`, `Φ = e^{A·dt}`, `Γ = ∫₀^dt e^{A·τ} dτ · B`, both read from the
/// exponential of the augmented matrix `[[A, B], [0, 0]]·dt` (Van Loan). `S` must be `N + M`
/// (checked at compile time): `c2d_zoh::<3, 1, 4>(&a, &b, dt)`. Returns `(Φ, Γ)`.
///
/// `B`'s columns are scaled to unit length before the exponential and back after (exact, since
/// `Γ` is linear in `B`), which keeps the squaring phase short for a large input gain (the feed
/// plant's is 7·10⁶). No inverse of `A` is needed: integrators and poles at zero are fine.
///
/// Errors: [`LtiError::BadSampleTime`] unless `dt_s` is finite and > 0, [`LtiError::NonFinite`]
/// for a NaN/Inf in `A` or `B`.
///
/// ```
/// use nalgebra::{Matrix2, Vector2};
/// use feed_lti::c2d_zoh;
/// // The double integrator: Φ = [[1, dt], [0, 1]], Γ = [dt²/2, dt].
/// let dt = 0.01;
/// let (phi, gamma) = c2d_zoh::<2, 1, 3>(&Matrix2::new(0.0, 1.0, 0.0, 0.0), &Vector2::new(0.0, 1.0), dt).unwrap();
/// assert!((phi - Matrix2::new(1.0, dt, 0.0, 1.0)).amax() < 1e-16);
/// assert!((gamma - Vector2::new(dt * dt / 2.0, dt)).amax() < 1e-17);
/// ```
pub fn c2d_zoh<const N: usize, const M: usize, const S: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    dt_s: f64,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>), LtiError> {
    const { assert!(S == N + M, "c2d_zoh: S must equal N + M") };
    check_period(dt_s)?;
    let mut aug = SMatrix::<f64, S, S>::zeros();
    let scales = augment(a, b, dt_s, &mut aug)?;
    let e = expm(&aug)?;
    let phi = SMatrix::<f64, N, N>::from_fn(|i, j| e[(i, j)]);
    let gamma = SMatrix::<f64, N, M>::from_fn(|i, j| e[(i, N + j)] * scales[j]);
    Ok((phi, gamma))
}

/// First-order-hold (triangle-hold) discretisation of `ẋ = A·x + B·v` for an input `v` that moves
/// linearly from `v[k]` to `v[k+1]` over the period (a sampled smooth signal such as a measured
/// position or a reference): `x[k+1] = Φ·x[k] + Γ0·v[k] + Γ1·v[k+1]`, exact for piecewise-linear
/// inputs. From the exponential of `[[A, B, 0], [0, 0, I/dt], [0, 0, 0]]·dt` (Franklin, Powell &
/// Workman, Digital Control, §6.3). `S` must be `N + 2·M` (checked at compile time).
/// Returns `(Φ, Γ0, Γ1)`, with
/// - `Γ0 + Γ1 = ∫₀^dt e^{A·τ} dτ · B`, the zero-order-hold `Γ` (a held input, `v[k+1] = v[k]`);
/// - `Γ1 = ∫₀^dt e^{A(dt−τ)} B·τ/dt dτ`, the response to a unit ramp over the period.
///
/// Same errors as [`c2d_zoh`].
///
/// Why it matters: a zero-order hold on a moving signal treats it as standing still for a period,
/// i.e. delays it by half a sample. On the feed axis' reduced-order observer (gain ≈ 4.7·10⁶ on
/// `y`) that biases the acceleration estimate and costs 0.6 mm on the paper's sine.
#[allow(clippy::type_complexity)]
pub fn c2d_foh<const N: usize, const M: usize, const S: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    dt_s: f64,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>, SMatrix<f64, N, M>), LtiError> {
    const { assert!(S == N + 2 * M, "c2d_foh: S must equal N + 2·M") };
    check_period(dt_s)?;
    let mut aug = SMatrix::<f64, S, S>::zeros();
    let scales = augment(a, b, dt_s, &mut aug)?;
    for j in 0..M {
        // (I/dt)·dt
        aug[(N + j, N + M + j)] = 1.0;
    }
    let e = expm(&aug)?;
    let phi = SMatrix::<f64, N, N>::from_fn(|i, j| e[(i, j)]);
    let held = SMatrix::<f64, N, M>::from_fn(|i, j| e[(i, N + j)] * scales[j]);
    let ramp = SMatrix::<f64, N, M>::from_fn(|i, j| e[(i, N + M + j)] * scales[j]);
    // v(t) = v[k] + (v[k+1] − v[k])·t/dt  ⇒  Γ0 = held − ramp, Γ1 = ramp.
    Ok((phi, held - ramp, ramp))
}
