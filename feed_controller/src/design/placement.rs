//! State-feedback pole placement: controllability, characteristic polynomials, Ackermann's formula
//! and the reference gain (Section 2.1).

use nalgebra::{SMatrix, SVector};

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

/// Numerical rank of a square matrix, by Gaussian elimination with full pivoting after scaling
/// every column to unit length (the plant's columns span eleven decades, a plain absolute tolerance
/// would call it rank-deficient). A pivot below `N·ε` of the largest is counted as zero.
pub fn numerical_rank<const N: usize>(m: &SMatrix<f64, N, N>) -> usize {
    let mut w = *m;
    for j in 0..N {
        let norm = w.column(j).norm();
        if norm > 0.0 && norm.is_finite() {
            w.column_mut(j).unscale_mut(norm);
        }
    }
    let tol = N as f64 * f64::EPSILON * 16.0;
    let mut rank = 0;
    for k in 0..N {
        // Largest remaining entry as pivot.
        let (mut pi, mut pj, mut best) = (k, k, 0.0);
        for i in k..N {
            for j in k..N {
                if w[(i, j)].abs() > best {
                    best = w[(i, j)].abs();
                    pi = i;
                    pj = j;
                }
            }
        }
        if !(best > tol) {
            break;
        }
        w.swap_rows(k, pi);
        w.swap_columns(k, pj);
        for i in k + 1..N {
            let f = w[(i, k)] / w[(k, k)];
            for j in k..N {
                w[(i, j)] -= f * w[(k, j)];
            }
        }
        rank += 1;
    }
    rank
}

/// Rank of the controllability matrix of `(A, B)`.
pub fn controllability_rank<const N: usize>(a: &SMatrix<f64, N, N>, b: &SVector<f64, N>) -> usize {
    numerical_rank(&controllability_matrix(a, b))
}

/// Coefficients `[c0, c1, …, c_{N−1}]` of the monic polynomial
/// `λ^N + c_{N−1}·λ^{N−1} + … + c0 = Π (λ − p_i)` whose roots are the poles `re[i] + j·im[i]`.
///
/// Complex poles must come in conjugate pairs (`im = 0` exactly marks a real pole), so the
/// coefficients are real. `what` names the pole set in errors.
///
/// ```
/// use feed_controller::design::characteristic_polynomial;
/// // (λ+200)² = λ² + 400 λ + 40000
/// let c = characteristic_polynomial::<2>("observer", &[-200.0, -200.0], &[0.0, 0.0]).unwrap();
/// assert_eq!((c[0], c[1]), (40000.0, 400.0));
/// ```
pub fn characteristic_polynomial<const N: usize>(
    what: &'static str,
    re: &[f64],
    im: &[f64],
) -> Result<SVector<f64, N>, DesignError> {
    if re.len() != N || im.len() != N {
        return Err(DesignError::PoleCount { what, expected: N, got: re.len(), got_imag: im.len() });
    }
    for (&r, &i) in re.iter().zip(im) {
        finite(what, r)?;
        finite(what, i)?;
    }
    // Factors: (λ − p) for real poles, λ² − 2 Re p λ + |p|² for each conjugate pair.
    let mut poly: Vec<f64> = vec![1.0]; // highest power first
    let mut used = vec![false; N];
    for k in 0..N {
        if used[k] {
            continue;
        }
        used[k] = true;
        if im[k] == 0.0 {
            poly = multiply(&poly, &[1.0, -re[k]]);
            continue;
        }
        let scale = re[k].abs().max(im[k].abs()).max(1.0);
        let partner = (0..N).find(|&m| {
            !used[m] && (re[m] - re[k]).abs() <= 1e-9 * scale && (im[m] + im[k]).abs() <= 1e-9 * scale
        });
        let Some(m) = partner else {
            return Err(DesignError::NotConjugate { what, re: re[k], im: im[k] });
        };
        used[m] = true;
        let r = 0.5 * (re[k] + re[m]);
        let i = 0.5 * (im[k] - im[m]);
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

/// Ackermann's formula: the gain row `K` such that `A − B·K` has the eigenvalues
/// `re[i] + j·im[i]` (any poles; complex ones in conjugate pairs).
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
/// let ss = PlantModel::PAPER.state_space();
/// let k = acker(&ss.a, &ss.b, &[-150.0, -150.0, -750.0], &[157.35, -157.35, 0.0]).unwrap();
/// let mut eig: Vec<_> = (ss.a - ss.b * k).complex_eigenvalues().iter().map(|e| e.re).collect();
/// eig.sort_by(f64::total_cmp);
/// assert!((eig[0] + 750.0).abs() < 1e-6 && (eig[2] + 150.0).abs() < 1e-6);
/// ```
pub fn acker<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    re: &[f64],
    im: &[f64],
) -> Result<SMatrix<f64, 1, N>, DesignError> {
    for v in a.iter().chain(b.iter()) {
        finite("system matrix entry", *v)?;
    }
    let wc = controllability_matrix(a, b);
    let rank = numerical_rank(&wc);
    if rank < N {
        return Err(DesignError::NotControllable { rank });
    }
    let coeffs = characteristic_polynomial::<N>("poles", re, im)?;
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
) -> Result<f64, DesignError> {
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
