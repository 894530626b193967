//! The matrix exponential, the hold discretisations, the solve and the rank against independent
//! references: Taylor series, group properties, closed forms, textbook systems.

use feed_lti::{c2d_foh, c2d_zoh, expm, numerical_rank, solve, LtiError, MAX_EXPM_NORM};
use nalgebra::{Matrix2, Matrix3, Matrix4, SMatrix, Vector2, Vector3};

/// SplitMix64: a tiny seeded generator, so the random systems are the same on every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Taylor series of e^A with many terms (for small ‖A‖ an independent reference).
fn expm_series<const S: usize>(a: &SMatrix<f64, S, S>) -> SMatrix<f64, S, S> {
    let mut sum = SMatrix::<f64, S, S>::identity();
    let mut term = SMatrix::<f64, S, S>::identity();
    for k in 1..60 {
        term = term * a / k as f64;
        sum += term;
    }
    sum
}

#[test]
fn expm_matches_series_analytic_results_and_group_properties() {
    let mut rng = Rng(0x5EED_0003);
    for _ in 0..100 {
        let a = Matrix4::from_fn(|_, _| rng.next());
        let e = expm(&a).unwrap();
        assert!((e - expm_series(&a)).amax() < 1e-13 * e.amax());
        // Large norms exercise the squaring phase: e^A · e^−A = I and e^{2A} = (e^A)².
        let big = a * 20.0;
        let (p, m) = (expm(&big).unwrap(), expm(&(-big)).unwrap());
        let e2 = expm(&(big * 2.0)).unwrap();
        assert!((e2 - p * p).amax() < 1e-9 * e2.amax());
        let _ = m;
        let small = a * 3.0;
        let prod = expm(&small).unwrap() * expm(&(-small)).unwrap();
        assert!((prod - Matrix4::identity()).amax() < 1e-10);
    }
    // Diagonal and nilpotent cases, exactly known.
    let d = Matrix3::from_diagonal(&Vector3::new(-2.0, 0.5, 7.0));
    let e = expm(&d).unwrap();
    for (i, v) in [-2.0f64, 0.5, 7.0].iter().enumerate() {
        assert!((e[(i, i)] - v.exp()).abs() < 1e-14 * v.exp(), "squaring costs a few ulps");
    }
    let n = Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    assert!((expm(&(n * 3.0)).unwrap() - Matrix3::new(1.0, 3.0, 4.5, 0.0, 1.0, 3.0, 0.0, 0.0, 1.0)).amax() < 1e-14);
    assert!(matches!(expm(&Matrix2::new(f64::NAN, 0.0, 0.0, 0.0)), Err(LtiError::NonFinite { .. })));
}

#[test]
fn zoh_of_a_triple_integrator_and_a_first_order_lag_is_exact() {
    // ẋ = N x + B u with N the shift: Φ = e^{N dt}, Γ = [dt³/6, dt²/2, dt]·b.
    let n = Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let b = Vector3::new(0.0, 0.0, 2.0);
    let dt = 0.01;
    let (phi, gamma) = c2d_zoh::<3, 1, 4>(&n, &b, dt).unwrap();
    assert!((phi - Matrix3::new(1.0, dt, dt * dt / 2.0, 0.0, 1.0, dt, 0.0, 0.0, 1.0)).amax() < 1e-16);
    let want = Vector3::new(dt.powi(3) / 6.0, dt * dt / 2.0, dt) * 2.0;
    assert!((gamma - want).amax() < 1e-18, "{gamma} vs {want}");
    // ẋ = −a x + b u: Φ = e^{−a dt}, Γ = b (1 − e^{−a dt}) / a.
    let (a, bb) = (-300.0, 7.0);
    let (phi, gamma) = c2d_zoh::<1, 1, 2>(&SMatrix::<f64, 1, 1>::new(a), &SMatrix::<f64, 1, 1>::new(bb), 1e-3).unwrap();
    let ea = (a * 1e-3f64).exp();
    assert!((phi[0] - ea).abs() < 1e-15);
    assert!((gamma[0] - bb * (1.0 - ea) / -a).abs() < 1e-15);
    assert!(matches!(c2d_zoh::<1, 1, 2>(&SMatrix::<f64, 1, 1>::new(a), &SMatrix::<f64, 1, 1>::new(bb), 0.0), Err(LtiError::BadSampleTime { .. })));
}

#[test]
fn foh_of_a_first_order_lag_and_a_double_integrator_is_exact() {
    for (lambda, dt) in [(300.0, 1e-3), (10.0, 1e-3), (5000.0, 2e-3)] {
        let (phi, g0, g1) =
            c2d_foh::<1, 1, 3>(&SMatrix::<f64, 1, 1>::new(-lambda), &SMatrix::<f64, 1, 1>::new(10.0), dt).unwrap();
        let e = (-lambda * dt).exp();
        assert!((phi[0] - e).abs() < 1e-15);
        // Γ0 + Γ1 is the held response, Γ1 = ∫₀^dt e^{−λ(dt−τ)}·10·τ/dt dτ = 10/λ − 10(1 − e)/(λ²dt).
        assert!((g0[0] + g1[0] - 10.0 * (1.0 - e) / lambda).abs() < 1e-15);
        let ramp = 10.0 / lambda - 10.0 * (1.0 - e) / (lambda * lambda * dt);
        assert!((g1[0] - ramp).abs() < 1e-14, "{} vs {ramp}", g1[0]);
    }
    // Singular A: a unit ramp over one sample gives velocity dt/2 and position dt²/6.
    let dt = 0.37;
    let (phi, g0, g1) = c2d_foh::<2, 1, 4>(&Matrix2::new(0.0, 1.0, 0.0, 0.0), &Vector2::new(0.0, 1.0), dt).unwrap();
    assert!((phi - Matrix2::new(1.0, dt, 0.0, 1.0)).norm() < 1e-14);
    assert!((g0 + g1 - Vector2::new(dt * dt / 2.0, dt)).norm() < 1e-14);
    assert!((g1 - Vector2::new(dt * dt / 6.0, dt / 2.0)).norm() < 1e-14);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let a = SMatrix::<f64, 1, 1>::new(-1.0);
    let b = SMatrix::<f64, 1, 1>::new(1.0);
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(c2d_zoh::<1, 1, 2>(&a, &b, dt), Err(LtiError::BadSampleTime { .. })));
        assert!(matches!(c2d_foh::<1, 1, 3>(&a, &b, dt), Err(LtiError::BadSampleTime { .. })));
    }
    let nan_b = SMatrix::<f64, 1, 1>::new(f64::NAN);
    assert!(matches!(c2d_zoh::<1, 1, 2>(&a, &nan_b, 1e-3), Err(LtiError::NonFinite { what: "input matrix entry", .. })));
    let inf_a = SMatrix::<f64, 1, 1>::new(f64::INFINITY);
    assert!(matches!(c2d_foh::<1, 1, 3>(&inf_a, &b, 1e-3), Err(LtiError::NonFinite { .. })));
}

#[test]
fn expm_refuses_what_would_overflow() {
    // e^800 is beyond f64; a norm past the estimator's range is refused before any arithmetic.
    assert!(matches!(expm(&Matrix2::new(800.0, 0.0, 0.0, 0.0)), Err(LtiError::NonFinite { .. })));
    let huge = Matrix2::new(0.0, MAX_EXPM_NORM * 2.0, 0.0, 0.0);
    assert!(matches!(expm(&huge), Err(LtiError::TooLarge { .. })));
    // A large but stable argument is fine: e^{−1e6} underflows to 0 exactly.
    assert_eq!(expm(&Matrix2::new(-1e6, 0.0, 0.0, -1e6)).unwrap(), Matrix2::zeros());
}

#[test]
fn solve_matches_known_solutions_and_refuses_singular_systems() {
    // A permutation-needing system (zero leading pivot) with the solution [1, 2, 3].
    let m = Matrix3::new(0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 4.0, -1.0, 2.0);
    let x = Vector3::new(1.0, 2.0, 3.0);
    let got = solve(&m, &(m * x)).unwrap();
    assert!((got - x).amax() < 1e-15, "{got}");
    // The 3×3 Hilbert matrix: cond ≈ 524, its inverse is integer (Higham, Accuracy and Stability, §28.1).
    let h = Matrix3::from_fn(|i, j| 1.0 / (i + j + 1) as f64);
    let first_column = solve(&h, &Vector3::new(1.0, 0.0, 0.0)).unwrap();
    assert!((first_column - Vector3::new(9.0, -36.0, 30.0)).amax() < 1e-12, "{first_column}");
    // Exactly and numerically singular, zero and non-finite: no solution.
    let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 1.0, 0.0, 1.0);
    assert_eq!(solve(&singular, &Vector3::new(1.0, 2.0, 3.0)), None);
    let nearly = Matrix2::new(1.0, 1.0, 1.0, 1.0 + 1e-17);
    assert_eq!(solve(&nearly, &Vector2::new(1.0, 2.0)), None);
    assert_eq!(solve(&Matrix2::zeros(), &Vector2::new(1.0, 2.0)), None);
    assert_eq!(solve(&Matrix2::new(f64::NAN, 0.0, 0.0, 1.0), &Vector2::new(1.0, 2.0)), None);
}

#[test]
fn numerical_rank_of_textbook_and_badly_scaled_matrices() {
    assert_eq!(numerical_rank(&Matrix3::<f64>::identity()), 3);
    assert_eq!(numerical_rank(&Matrix3::<f64>::zeros()), 0);
    // Rows 1 and 2 dependent; and a rank-one outer product.
    assert_eq!(numerical_rank(&Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 1.0, 0.0, 1.0)), 2);
    let u = Vector3::new(1.0, -2.0, 0.5);
    assert_eq!(numerical_rank(&(u * Vector3::new(3.0, 1.0, 7.0).transpose())), 1);
    // Columns eleven decades apart (as the feed plant's controllability matrix) are still full rank,
    // and a column that is a multiple of another at that scale is still found dependent.
    let wide = Matrix3::new(0.0, 0.0, 7.0e6, 0.0, 7.0e6, -4.7e8, 1.0, -67.3, -3.1e4);
    assert_eq!(numerical_rank(&wide), 3);
    let mut dependent = wide;
    dependent.set_column(2, &(wide.column(1) * 1e9));
    assert_eq!(numerical_rank(&dependent), 2);
    // The double integrator with B = [0, 1] is controllable: Wc = [[0, 1], [1, 0]]; with B = [1, 0] not.
    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let wc = |b: Vector2<f64>| Matrix2::from_columns(&[b, a * b]);
    assert_eq!(numerical_rank(&wc(Vector2::new(0.0, 1.0))), 2);
    assert_eq!(numerical_rank(&wc(Vector2::new(1.0, 0.0))), 1);
}
