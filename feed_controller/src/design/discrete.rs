//! The matrix exponential and zero-order-hold discretisation.

use nalgebra::SMatrix;

use super::placement::solve;
use super::{finite, DesignError};

/// Degree of the diagonal Padé approximant. With `‖A/2^s‖∞ ≤ 1/2`, the [6/6] approximant's relative
/// error bound is ≈ 3.4e-16 (Golub & Van Loan, Matrix Computations, Alg. 11.3.1): double precision.
const PADE_DEGREE: usize = 6;

/// `e^A` by scaling and squaring with a [6/6] Padé approximant (Golub & Van Loan Alg. 11.3.1).
///
/// Fixed size, so nothing allocates. Errors if `A` holds a NaN/Inf or the Padé denominator is
/// singular (it cannot be for a finite `A` after scaling; checked anyway).
///
/// ```
/// use nalgebra::Matrix2;
/// use feed_controller::design::expm;
/// // e^[[0, t], [−t, 0]] is a rotation by −t.
/// let t = 0.7_f64;
/// let e = expm(&Matrix2::new(0.0, t, -t, 0.0)).unwrap();
/// assert!((e - Matrix2::new(t.cos(), t.sin(), -t.sin(), t.cos())).amax() < 1e-15);
/// ```
pub fn expm<const S: usize>(a: &SMatrix<f64, S, S>) -> Result<SMatrix<f64, S, S>, DesignError> {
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
        let col = solve(&den, &num.column(j).into_owned()).ok_or(DesignError::Singular { what: "Padé denominator" })?;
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

/// Zero-order-hold discretisation of `ẋ = A·x + B·u` with sample period `dt_s`:
/// `x[k+1] = Φ·x[k] + Γ·u[k]`, `Φ = e^{A·dt}`, `Γ = ∫₀^dt e^{A·τ} dτ · B`, both read from the
/// exponential of the augmented matrix `[[A, B], [0, 0]]·dt` (Van Loan). `S` must be `N + M`
/// (checked at compile time): `c2d_zoh::<3, 1, 4>(&a, &b, dt)`.
///
/// `B`'s columns are scaled to unit length before the exponential and back after (exact, since
/// `Γ` is linear in `B`), which keeps the squaring phase short for the plant's 7·10⁶ input gain.
pub fn c2d_zoh<const N: usize, const M: usize, const S: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    dt_s: f64,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>), DesignError> {
    const { assert!(S == N + M, "c2d_zoh: S must equal N + M") };
    if !(dt_s > 0.0) || !dt_s.is_finite() {
        return Err(DesignError::BadPeriod(dt_s));
    }
    let mut scales = [1.0; M];
    let mut aug = SMatrix::<f64, S, S>::zeros();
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
    let e = expm(&aug)?;
    let phi = SMatrix::<f64, N, N>::from_fn(|i, j| e[(i, j)]);
    let gamma = SMatrix::<f64, N, M>::from_fn(|i, j| e[(i, N + j)] * scales[j]);
    Ok((phi, gamma))
}

/// First-order-hold (triangle-hold) discretisation of `ẋ = A·x + B·v` for an input `v` that moves
/// linearly from `v[k]` to `v[k+1]` over the period (a sampled measurement such as the position):
/// `x[k+1] = Φ·x[k] + Γ0·v[k] + Γ1·v[k+1]`, exact for piecewise-linear inputs. From the exponential
/// of `[[A, B, 0], [0, 0, I/dt], [0, 0, 0]]·dt` (Franklin, Powell & Workman, Digital Control, §6.3).
/// `S` must be `N + 2·M` (checked at compile time). Returns `(Φ, Γ0, Γ1)`.
///
/// Why it matters here: the reduced-order observer feeds `y` through a gain of ≈ 4.7·10⁶; a
/// zero-order hold on `y` treats a moving axis as standing still for a period, which biases the
/// acceleration estimate and costs 0.6 mm on the paper's sine (5.43 instead of 4.83 mm).
#[allow(clippy::type_complexity)]
pub fn c2d_foh<const N: usize, const M: usize, const S: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    dt_s: f64,
) -> Result<(SMatrix<f64, N, N>, SMatrix<f64, N, M>, SMatrix<f64, N, M>), DesignError> {
    const { assert!(S == N + 2 * M, "c2d_foh: S must equal N + 2·M") };
    if !(dt_s > 0.0) || !dt_s.is_finite() {
        return Err(DesignError::BadPeriod(dt_s));
    }
    let mut scales = [1.0; M];
    let mut aug = SMatrix::<f64, S, S>::zeros();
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
