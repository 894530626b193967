//! The design functions: properties over seeded random systems, and the paper's numbers
//! (including the proof that its printed K and observer polynomial are misprints).

use feed_controller::design::{
    acker, c2d_zoh, characteristic_polynomial, controllability_matrix, controllability_rank,
    observer_gains, reference_gain, DesignError, PlantModel,
};
use nalgebra::{Complex, Matrix2, Matrix3, RowVector3, Vector2, Vector3};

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

/// Section 2.1: −150 ± 157.35j, −750.
const PAPER_POLES: [Complex<f64>; 3] = [Complex::new(-150.0, 157.35), Complex::new(-150.0, -157.35), Complex::new(-750.0, 0.0)];
/// Section 2.2: (λ + 200)².
const PAPER_OBSERVER_POLES: [Complex<f64>; 2] = [Complex::new(-200.0, 0.0); 2];

/// Real poles.
fn real<const N: usize>(re: [f64; N]) -> [Complex<f64>; N] {
    re.map(Complex::from)
}

fn sorted(mut v: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

/// Every requested pole has an eigenvalue within `tol` (relative to the pole's size).
fn assert_same_poles(eig: &[Complex<f64>], poles: &[Complex<f64>], tol: f64) {
    let want = sorted(poles.to_vec());
    let got = sorted(eig.to_vec());
    for (w, g) in want.iter().zip(&got) {
        assert!((w - g).norm() <= tol * w.norm().max(1.0), "wanted {want:?}, got {got:?}");
    }
}

#[test]
fn paper_plant_is_controllable_and_ab_a2b_match_the_paper() {
    let ss = PlantModel::PAPER.state_space();
    let wc = controllability_matrix(&ss.a, &ss.b);
    assert_eq!(controllability_rank(&ss.a, &ss.b), 3);
    // Section 2.1: AB = [0, 7021589.65, −472552983.4]ᵀ, A²B ≈ [0.0001, −0.0047, −2.1595]ᵀ·10¹¹.
    assert!((wc[(1, 1)] - 7_021_589.65).abs() < 1e-6);
    assert!((wc[(2, 1)] + 472_552_983.4).abs() < 1.0);
    assert!((wc[(0, 2)] / 1e11 - 0.0000702).abs() < 1e-7, "the printed 0.0001 is 0.0000702 rounded");
    assert!((wc[(1, 2)] / 1e11 + 0.0047).abs() < 1e-4);
    assert!((wc[(2, 2)] / 1e11 + 2.1595).abs() < 1e-3);
}

#[test]
fn ackermann_recovers_the_papers_gain() {
    let ss = PlantModel::PAPER.state_space();
    let k = acker(&ss.a, &ss.b, &PAPER_POLES).unwrap();
    assert!((k[0] - 5.0479).abs() < 5e-5, "k1 = {}", k[0]);
    assert!((k[1] - 0.033749).abs() < 5e-7, "k2 = {}", k[1]);
    assert!((k[2] - 1.3995e-4).abs() < 5e-8, "k3 = {}", k[2]);
    // Desired polynomial s³ + 1050 s² + 272259.02 s + 35444266.9 (errata).
    let c = characteristic_polynomial::<3>("poles", &PAPER_POLES).unwrap();
    assert!((c[2] - 1050.0).abs() < 1e-9 && (c[1] - 272_259.0225).abs() < 1e-6 && (c[0] - 35_444_266.875).abs() < 1e-3);
    // N = k1 for this plant (an integrator in the loop).
    let n = reference_gain(&ss.a, &ss.b, &ss.c, &k).unwrap();
    assert!((n - k[0]).abs() < 1e-9 * k[0], "N = {n}, k1 = {}", k[0]);
}

#[test]
fn the_printed_gain_is_a_misprint() {
    // The paper prints K = [5.0479 0.0337 0.0001]: k3 is 29 % low and moves the poles.
    let ss = PlantModel::PAPER.state_space();
    let k = acker(&ss.a, &ss.b, &PAPER_POLES).unwrap();
    assert!(((k[2] - 1e-4) / k[2] - 0.285).abs() < 0.01);
    let printed = RowVector3::new(5.0479, 0.0337, 0.0001);
    let eig: Vec<_> = (ss.a - ss.b * printed).complex_eigenvalues().iter().copied().collect();
    assert_same_poles(&eig, &[Complex::new(-260.2, 273.1), Complex::new(-260.2, -273.1), Complex::from(-249.1)], 1e-3);
}

#[test]
fn acker_places_any_poles_on_random_systems() {
    let mut rng = Rng(0x5EED_0001);
    for trial in 0..200 {
        let a = Matrix3::from_fn(|_, _| 3.0 * rng.next());
        let b = Vector3::from_fn(|_, _| rng.next());
        let re = [-0.5 - 3.0 * rng.next().abs(), -0.5 - 3.0 * rng.next().abs(), -0.5 - 3.0 * rng.next().abs()];
        // Every other trial: one conjugate pair.
        let poles = if trial % 2 == 0 {
            real(re)
        } else {
            let w = 2.0 * rng.next().abs() + 0.1;
            [Complex::new(re[0], w), Complex::new(re[0], -w), Complex::from(re[2])]
        };
        let k = acker(&a, &b, &poles).unwrap();
        let eig: Vec<_> = (a - b * k).complex_eigenvalues().iter().copied().collect();
        assert_same_poles(&eig, &poles, 1e-6);
    }
    // And 2-state systems (the observer's size).
    for _ in 0..100 {
        let a = Matrix2::from_fn(|_, _| 3.0 * rng.next());
        let b = Vector2::from_fn(|_, _| rng.next());
        let poles = real([-1.0 - rng.next().abs(), -1.0 - rng.next().abs()]);
        let k = acker(&a, &b, &poles).unwrap();
        let eig: Vec<_> = (a - b * k).complex_eigenvalues().iter().copied().collect();
        assert_same_poles(&eig, &poles, 1e-7);
    }
}

#[test]
fn uncontrollable_systems_and_bad_pole_sets_are_rejected_before_any_arithmetic() {
    // A decoupled state the input cannot reach.
    let a = Matrix3::new(-1.0, 0.0, 0.0, 0.0, -2.0, 1.0, 0.0, 0.0, -3.0);
    let b = Vector3::new(0.0, 1.0, 1.0);
    assert_eq!(acker(&a, &b, &real([-1.0; 3])), Err(DesignError::NotControllable { rank: 2 }));
    let ss = PlantModel::PAPER.state_space();
    assert!(matches!(
        acker(&ss.a, &ss.b, &[Complex::new(-1.0, 1.0), Complex::from(-2.0), Complex::from(-3.0)]),
        Err(DesignError::NotConjugate { re, im, .. }) if re == -1.0 && im == 1.0
    ));
    assert!(matches!(acker(&ss.a, &ss.b, &real([-1.0, -2.0])), Err(DesignError::PoleCount { expected: 3, got: 2, .. })));
    assert!(matches!(acker(&ss.a, &ss.b, &real([-1.0, f64::NAN, -3.0])), Err(DesignError::NonFinite { .. })));
    // Same imaginary sign twice is not a conjugate pair.
    assert!(matches!(
        acker(&ss.a, &ss.b, &[Complex::new(-1.0, 2.0), Complex::new(-1.0, 2.0), Complex::from(-3.0)]),
        Err(DesignError::NotConjugate { .. })
    ));
}

#[test]
fn observer_gains_recover_the_papers_and_show_its_polynomial_is_a_misprint() {
    let ss = PlantModel::PAPER.state_space();
    let obs = observer_gains(&ss, &PAPER_OBSERVER_POLES).unwrap();
    assert!((obs.g[0] + 17_675.08).abs() < 1e-6, "ē1 = {}", obs.g[0]);
    assert!((obs.g[1] - 332.7).abs() < 1e-9, "ē2 = {}", obs.g[1]);
    // Eq. 9: T⁻¹ is the paper's permutation; Ā11 = [[−67.3, −35284.37], [1, 0]], B̄1 = [b0, 0].
    assert_eq!(obs.t_inv, Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0));
    assert_eq!(obs.a11, Matrix2::new(-67.3, -35_284.37, 1.0, 0.0));
    assert_eq!(obs.a12, Vector2::zeros());
    assert_eq!((obs.a21[0], obs.a21[1], obs.a22, obs.b2), (0.0, 1.0, 0.0, 0.0));
    assert_eq!(obs.b1, Vector2::new(7_021_589.65, 0.0));
    // Eq. 12–15 in closed form for this plant (Ā12 = 0, Ā22 = 0, Ā21 = [0 1]): with the observer
    // polynomial λ² + c1 λ + c0, ē2 = c1 − a1, ē1 = c0 − a0 − a1·ē2, F = [[−a1, −a0 − ē1], [1, −ē2]],
    // h_u = B̄1 and h_y = F·Ḡ. Derived from the model, then compared with the paper's print.
    let PlantModel { gain, a1, a0, .. } = PlantModel::PAPER;
    let (c1, c0) = (400.0, 40_000.0);
    let e2 = c1 - a1;
    let e1 = c0 - a0 - a1 * e2;
    assert!((obs.g - Vector2::new(e1, e2)).amax() < 1e-9 * e1.abs());
    let f = Matrix2::new(-a1, -a0 - e1, 1.0, -e2);
    assert!((obs.f - f).amax() < 1e-9 * f.amax(), "{}", obs.f);
    assert_eq!(obs.h_u, Vector2::new(gain, 0.0));
    let h_y = Vector2::new(-a1 * e1 - (a0 + e1) * e2, e1 - e2 * e2);
    assert!((obs.h_y - h_y).amax() < 1e-9 * h_y.amax(), "{} vs {h_y}", obs.h_y);
    // The paper's Eq. 15 (its −68 is −67.30 mis-rounded, 333 is 332.70).
    assert!((obs.f - Matrix2::new(-67.3, -17_609.29, 1.0, -332.7)).amax() < 1e-6);
    assert!((obs.h_y[0] + 4_669_077.9).abs() < 0.1 && (obs.h_y[1] + 128_364.37).abs() < 0.01, "{}", obs.h_y);
    // Eq. 16: x̂ = [[0,0,1],[0,1,ē2],[1,0,ē1]]·[w; y].
    assert_eq!(obs.out_w, nalgebra::Matrix3x2::new(0.0, 0.0, 0.0, 1.0, 1.0, 0.0));
    assert!((obs.out_y - Vector3::new(1.0, 332.7, -17_675.08)).amax() < 1e-6);
    // Eq. 13 with the printed λ² + 400 λ + 4000 (Eq. 11) would need ē1 = −53675.08 …
    let printed_c0: f64 = 4000.0;
    let e2: f64 = 400.0 - 67.3;
    let e1_printed = printed_c0 - 35_284.37 - 67.3 * e2;
    assert!((e1_printed + 53_675.08).abs() < 1e-6);
    // … and the printed gains really realise (λ + 200)²:
    let eig = obs.f.complex_eigenvalues();
    for e in eig.iter() {
        assert!((e - Complex::new(-200.0, 0.0)).norm() < 0.01, "{e}");
    }
    // With the printed polynomial the observer would have a slow pole at ≈ −10.3.
    let poly: [f64; 3] = [1.0, 400.0, 4000.0];
    let slow = (-poly[1] + (poly[1] * poly[1] - 4.0 * poly[2]).sqrt()) / 2.0;
    assert!((slow + 10.3).abs() < 0.05);
    let obs_printed = observer_gains(&ss, &real([slow, -400.0 - slow])).unwrap();
    assert!((obs_printed.g[0] + 53_675.08).abs() < 1e-3, "{}", obs_printed.g[0]);
}

#[test]
fn observer_places_any_pole_pair_and_reconstructs_the_state() {
    let ss = PlantModel::PAPER.state_space();
    let mut rng = Rng(0x5EED_0002);
    for i in 0..50 {
        let poles = if i % 2 == 0 {
            real([-50.0 - 500.0 * rng.next().abs(), -50.0 - 500.0 * rng.next().abs()])
        } else {
            let (r, w) = (-50.0 - 500.0 * rng.next().abs(), 300.0 * rng.next().abs() + 1.0);
            [Complex::new(r, w), Complex::new(r, -w)]
        };
        let obs = observer_gains(&ss, &poles).unwrap();
        let eig: Vec<_> = obs.f.complex_eigenvalues().iter().copied().collect();
        assert_same_poles(&eig, &poles, 1e-8);
        // w_for_state is the inverse of the output map.
        let x = Vector3::new(rng.next(), 100.0 * rng.next(), 1e4 * rng.next());
        let back = obs.estimate(&obs.w_for_state(&x), x[0]);
        assert!((back - x).amax() < 1e-9 * x.amax().max(1.0));
    }
}

#[test]
fn observer_error_obeys_the_designed_dynamics() {
    // ẇ from Eq. 14 with the true y, u: the estimation error e = x̂1 − x̄1 must satisfy ė = F e,
    // i.e. d/dt(x̂1 − x̄1) − F(x̂1 − x̄1) = 0 for any state and input.
    let ss = PlantModel::PAPER.state_space();
    let obs = observer_gains(&ss, &PAPER_OBSERVER_POLES).unwrap();
    let mut rng = Rng(7);
    for _ in 0..20 {
        let x = Vector3::new(rng.next(), 100.0 * rng.next(), 1e4 * rng.next());
        let w = Vector2::new(1e4 * rng.next(), 100.0 * rng.next());
        let u = rng.next();
        let y = x[0];
        let x_dot = ss.a * x + ss.b * u;
        let w_dot = obs.f * w + obs.h_u * u + obs.h_y * y;
        let x1 = Vector2::new(x[2], x[1]);
        let x1_dot = Vector2::new(x_dot[2], x_dot[1]);
        let x1_hat = w + obs.g * y;
        let x1_hat_dot = w_dot + obs.g * x_dot[0];
        let residual = (x1_hat_dot - x1_dot) - obs.f * (x1_hat - x1);
        assert!(residual.amax() < 1e-6 * x_dot.amax().max(1.0), "{residual}");
    }
}

// expm and the zero-/first-order holds on textbook systems: feed_lti/tests/discretisation.rs.
// Here: the design re-exports on the paper's plant and observer.

#[test]
fn zoh_of_the_plant_matches_a_fine_integration() {
    // The plant driven by a constant input over one period, integrated with RK4 at dt/1000.
    let ss = PlantModel::PAPER.state_space();
    let dt = 1e-3;
    let (phi, gamma) = c2d_zoh::<3, 1, 4>(&ss.a, &ss.b, dt).unwrap();
    let x0 = Vector3::new(1.0, -20.0, 3000.0);
    let u = 0.7;
    let x = feed_lti::simulate_rk4(&ss.a, &ss.b, x0, |_| u, dt, 1000);
    let zoh = phi * x0 + gamma * u;
    assert!((zoh - x).amax() < 1e-9 * x.amax(), "{zoh} vs {x}");
}

#[test]
fn foh_is_exact_for_a_ramp_input_and_reduces_to_zoh_for_a_held_one() {
    use feed_controller::design::c2d_foh;
    // The observer's own dynamics and y-input, driven by y(t) = y0 + s·t over one period.
    let obs = observer_gains(&PlantModel::PAPER.state_space(), &PAPER_OBSERVER_POLES).unwrap();
    let dt = 1e-3;
    let (phi, g0, g1) = c2d_foh::<2, 1, 4>(&obs.f, &obs.h_y, dt).unwrap();
    let (phi_z, g_z) = c2d_zoh::<2, 1, 3>(&obs.f, &obs.h_y, dt).unwrap();
    assert!((phi - phi_z).amax() < 1e-14);
    assert!((g0 + g1 - g_z).amax() < 1e-9 * g_z.amax(), "a held input sees Γ0 + Γ1 = Γ_zoh");
    let (w0, y0, slope) = (Vector2::new(3.0e4, -20.0), 1.5, 600.0);
    let w = feed_lti::simulate_rk4(&obs.f, &obs.h_y, w0, |t| y0 + slope * t, dt, 2000);
    let foh = phi * w0 + g0 * y0 + g1 * (y0 + slope * dt);
    assert!((foh - w).amax() < 1e-8 * w.amax(), "{foh} vs {w}");
    let zoh = phi_z * w0 + g_z * y0;
    assert!((zoh - w).amax() > 1e3 * (foh - w).amax(), "the hold matters for this input");
}

#[test]
fn discretisation_errors_convert_into_design_errors() {
    use feed_controller::design::LtiError;
    let ss = PlantModel::PAPER.state_space();
    let err: DesignError = c2d_zoh::<3, 1, 4>(&ss.a, &ss.b, 0.0).unwrap_err().into();
    assert!(matches!(err, DesignError::Lti(LtiError::BadSampleTime { .. })), "{err}");
    assert_eq!(err.to_string(), "sample period must be finite and > 0 s, got 0 s");
}
