//! State-feedback pole placement: controllability, characteristic polynomials, Ackermann's formula
//! and the reference gain (Section 2.1).

use feed_lti::SquareDim;
use nalgebra::{Complex, Const, SMatrix, SVector};

use super::{finite, DesignError};

/// `Wc = [B, AB, A²B, …]` (Kalman's controllability matrix).
pub fn controllability_matrix<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
) -> SMatrix<f64, N, N> {
    let mut wc = SMatrix::<f64, N, N>::zeros();
    let mut col = *b;
    for j in 0..N {
        wc.set_column(j, &col);
        col = a * col;
    }
    wc
}

/// Numerical rank (one implementation, in feed_lti: full-pivot LU after column scaling).
pub use feed_lti::numerical_rank;

/// Rank of the controllability matrix of `(A, B)`.
pub fn controllability_rank<const N: usize>(a: &SMatrix<f64, N, N>, b: &SVector<f64, N>) -> usize
where
    Const<N>: SquareDim,
{
    numerical_rank(&controllability_matrix(a, b))
}

/// Coefficients `[c0, c1, …, c_{N−1}]` of the monic polynomial
/// `λ^N + c_{N−1}·λ^{N−1} + … + c0 = Π (λ − p_i)` whose roots are `poles`.
///
/// Complex poles must come in conjugate pairs (`im = 0` exactly marks a real pole), so the
/// coefficients are real. `what` names the pole set in errors.
///
/// ```
/// use feed_controller::design::characteristic_polynomial;
/// use nalgebra::Complex;
/// // (λ+200)² = λ² + 400 λ + 40000
/// let c = characteristic_polynomial::<2>("observer", &[Complex::from(-200.0); 2]).unwrap();
/// assert_eq!((c[0], c[1]), (40000.0, 400.0));
/// ```
pub fn characteristic_polynomial<const N: usize>(
    what: &'static str,
    poles: &[Complex<f64>],
) -> Result<SVector<f64, N>, DesignError> {
    if poles.len() != N {
        return Err(DesignError::PoleCount { what, expected: N, got: poles.len() });
    }
    for p in poles {
        finite(what, p.re)?;
        finite(what, p.im)?;
    }
    // Factors: (λ − p) for real poles, λ² − 2 Re p λ + |p|² for each conjugate pair.
    let mut poly: Vec<f64> = vec![1.0]; // highest power first
    let mut used = vec![false; N];
    for k in 0..N {
        if used[k] {
            continue;
        }
        used[k] = true;
        let p = poles[k];
        if p.im == 0.0 {
            poly = multiply(&poly, &[1.0, -p.re]);
            continue;
        }
        let scale = p.re.abs().max(p.im.abs()).max(1.0);
        let partner = (0..N).find(|&m| {
            let d = poles[m] - p.conj();
            !used[m] && d.re.abs() <= 1e-9 * scale && d.im.abs() <= 1e-9 * scale
        });
        let Some(m) = partner else {
            return Err(DesignError::NotConjugate { what, re: p.re, im: p.im });
        };
        used[m] = true;
        let r = 0.5 * (p.re + poles[m].re);
        let i = 0.5 * (p.im - poles[m].im);
        poly = multiply(&poly, &[1.0, -2.0 * r, r * r + i * i]);
    }
    // poly = [1, c_{N-1}, …, c0]
    Ok(SVector::<f64, N>::from_fn(|i, _| poly[N - i]))
}

fn multiply(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; p.len() + q.len() - 1];
    for (i, &a) in p.iter().enumerate() {
        for (j, &b) in q.iter().enumerate() {
            out[i + j] += a * b;
        }
    }
    out
}

/// Ackermann's formula, as python-control's `acker(A, B, poles)`: the gain row `K` such that
/// `A − B·K` has the eigenvalues `poles` (any poles; complex ones in conjugate pairs).
///
/// `K = [0 … 0 1]·Wc⁻¹·φ(A)` with `φ` the desired characteristic polynomial. Single input only;
/// like python-control's `acker`, it is numerically fine for the small, well-scaled systems here
/// but not for large ones (use a Schur-based `place` there).
///
/// Errors: [`DesignError::NotControllable`] before any arithmetic when `rank Wc < N`; pole-set
/// errors from [`characteristic_polynomial`].
///
/// ```
/// use feed_controller::design::{acker, PlantModel};
/// use nalgebra::Complex;
/// let ss = PlantModel::PAPER.state_space();
/// let poles = [Complex::new(-150.0, 157.35), Complex::new(-150.0, -157.35), Complex::from(-750.0)];
/// let k = acker(&ss.a, &ss.b, &poles).unwrap();
/// let mut eig: Vec<_> = (ss.a - ss.b * k).complex_eigenvalues().iter().map(|e| e.re).collect();
/// eig.sort_by(f64::total_cmp);
/// assert!((eig[0] + 750.0).abs() < 1e-6 && (eig[2] + 150.0).abs() < 1e-6);
/// ```
pub fn acker<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    poles: &[Complex<f64>],
) -> Result<SMatrix<f64, 1, N>, DesignError>
where
    Const<N>: SquareDim,
{
    for v in a.iter().chain(b.iter()) {
        finite("system matrix entry", *v)?;
    }
    let wc = controllability_matrix(a, b);
    let rank = numerical_rank(&wc);
    if rank < N {
        return Err(DesignError::NotControllable { rank });
    }
    let coeffs = characteristic_polynomial::<N>("poles", poles)?;
    // φ(A) by Horner: ((A + c_{N−1} I) A + c_{N−2} I) A + … + c0 I
    let eye = SMatrix::<f64, N, N>::identity();
    let mut phi = eye;
    for i in (0..N).rev() {
        phi = phi * a + eye * coeffs[i];
    }
    // K = zᵀ φ(A) with Wcᵀ z = e_N (a solve instead of an explicit inverse).
    let mut e_n = SVector::<f64, N>::zeros();
    e_n[N - 1] = 1.0;
    let z = solve(&wc.transpose(), &e_n).ok_or(DesignError::Singular { what: "controllability matrix" })?;
    Ok(z.transpose() * phi)
}

/// The reference gain `N` for zero steady-state error to a constant reference with `u = N·r − K·x`:
/// `N = 1 / (C·(B·K − A)⁻¹·B)`, the inverse of the closed loop's DC gain. For the paper's plant
/// (an integrator in the loop) it equals `k1`, as Section 2.1 uses.
pub fn reference_gain<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    c: &SMatrix<f64, 1, N>,
    k: &SMatrix<f64, 1, N>,
) -> Result<f64, DesignError>
where
    Const<N>: SquareDim,
{
    let closed = b * k - a;
    let x = solve(&closed, b).ok_or(DesignError::Singular { what: "closed-loop matrix A − B·K (a pole at 0?)" })?;
    let dc_gain = (c * x)[0];
    if !(dc_gain.abs() > 0.0) || !dc_gain.is_finite() {
        return Err(DesignError::Singular { what: "closed-loop DC gain" });
    }
    Ok(1.0 / dc_gain)
}

/// `m·x = rhs` by Gaussian elimination with partial pivoting (one implementation, in feed_lti).
pub(crate) use feed_lti::solve;
