//! Exact discretisation of linear time-invariant systems, in the manner of python-control's
//! `expm`/`c2d`: the matrix exponential ([`expm`]), zero-order hold ([`c2d_zoh`]) and
//! first-order (triangle) hold ([`c2d_foh`]), with the linear solve ([`solve`]) and numerical
//! rank ([`numerical_rank`]) the design needs.
//!
//! The numerics are nalgebra's own: `Matrix::exp` (Al-Mohy & Higham's scaling and squaring with
//! Padé degrees 3…13, as SciPy's `expm`), `lu()` (partial pivoting) and `full_piv_lu()`; this crate
//! adds the checks (finite inputs, sample period, near-singular pivots, overflow) and the Van Loan
//! block matrices. Everything is nalgebra fixed-size (`SMatrix`), so nothing allocates; the
//! augmented sizes are const parameters checked at compile time (`c2d_zoh::<3, 1, 4>`), since
//! stable Rust cannot write `N + M` in a type. Every failure is an [`LtiError`].

use nalgebra::{Const, DimMin, SMatrix, SVector};

/// The fixed sizes nalgebra's LU and exponential take: every square `Const<N>`. Generic code over
/// `const N: usize` must say so (`where Const<N>: SquareDim`); concrete sizes need nothing.
pub trait SquareDim: DimMin<Self, Output = Self> {}
impl<D: DimMin<D, Output = D>> SquareDim for D {}

mod rk4;
pub use rk4::simulate_rk4;

/// Why a matrix exponential or discretisation could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LtiError {
    #[error("{what} must be finite, got {value}")]
    NonFinite { what: &'static str, value: f64 },
    #[error("sample period must be finite and > 0 s, got {dt_s} s")]
    BadSampleTime { dt_s: f64 },
    /// `‖A‖₁` so large that the exponential's norm estimates (`‖A^10‖`) would overflow; no real
    /// `A·dt` comes near it.
    #[error("the matrix exponential's argument is too large (1-norm {norm:e}, at most {MAX_EXPM_NORM:e})")]
    TooLarge { norm: f64 },
}

/// Largest `‖A‖₁` [`expm`] accepts: nalgebra estimates `‖A^10‖₁^{1/10}`, which overflows past
/// ≈ 1e30 and would then ask for 2⁶⁴ squarings.
pub const MAX_EXPM_NORM: f64 = 1e30;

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

/// `e^A`, by nalgebra's `Matrix::exp`, with the checks it lacks.
///
/// Errors: [`LtiError::NonFinite`] for a NaN/Inf in `A` or an overflowing result (`e^A` beyond
/// f64), [`LtiError::TooLarge`] for `‖A‖₁ > MAX_EXPM_NORM`.
///
/// ```
/// use nalgebra::Matrix2;
/// use feed_lti::expm;
/// // e^[[0, t], [−t, 0]] is a rotation by −t.
/// let t = 0.7_f64;
/// let e = expm(&Matrix2::new(0.0, t, -t, 0.0)).unwrap();
/// assert!((e - Matrix2::new(t.cos(), t.sin(), -t.sin(), t.cos())).amax() < 1e-15);
/// ```
pub fn expm<const S: usize>(a: &SMatrix<f64, S, S>) -> Result<SMatrix<f64, S, S>, LtiError>
where
    Const<S>: SquareDim,
{
    for v in a.iter() {
        finite("matrix exponential argument", *v)?;
    }
    let norm = a.column_iter().map(|c| c.lp_norm(1)).fold(0.0, f64::max);
    if norm > MAX_EXPM_NORM {
        return Err(LtiError::TooLarge { norm });
    }
    let e = a.exp();
    for v in e.iter() {
        finite("matrix exponential (overflow)", *v)?;
    }
    Ok(e)
}

/// `m·x = rhs` by nalgebra's LU with partial pivoting (fixed size, no allocation). `None` if `m` is
/// singular to working precision (a pivot at most `N·ε` of `m`'s largest entry: nalgebra itself
/// refuses only an exact zero) or the solution is not finite.
pub fn solve<const N: usize>(m: &SMatrix<f64, N, N>, rhs: &SVector<f64, N>) -> Option<SVector<f64, N>>
where
    Const<N>: SquareDim,
{
    let scale = m.amax();
    if !scale.is_finite() || scale <= 0.0 {
        return None;
    }
    let lu = m.lu();
    if lu.u().diagonal().iter().any(|p| p.abs() <= scale * f64::EPSILON * N as f64) {
        return None;
    }
    let x = lu.solve(rhs)?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Numerical rank of a square matrix: nalgebra's LU with full pivoting after scaling every column
/// to unit length (the feed plant's controllability matrix spans eleven decades, so a plain absolute
/// tolerance would call it rank-deficient); pivots, largest first, are counted while above `16·N·ε`.
pub fn numerical_rank<const N: usize>(m: &SMatrix<f64, N, N>) -> usize
where
    Const<N>: SquareDim,
{
    let mut w = *m;
    for mut col in w.column_iter_mut() {
        let norm = col.norm();
        if norm > 0.0 && norm.is_finite() {
            col.unscale_mut(norm);
        }
    }
    let tol = N as f64 * f64::EPSILON * 16.0;
    let u = w.full_piv_lu().u();
    u.diagonal().iter().take_while(|p| p.abs() > tol).count()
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
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>), LtiError>
where
    Const<S>: SquareDim,
{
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
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>, SMatrix<f64, N, M>), LtiError>
where
    Const<S>: SquareDim,
{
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
