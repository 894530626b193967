//! Designs beyond the paper for pole placement: the extended-state observer (ESO) and the gains of
//! integral action (the team's `beyond-the-paper.md` explains why both are needed below 0.1 mm).
//!
//! **ESO.** The paper's reduced-order observer assumes the drive gets exactly the command; any
//! unmodelled input (Coulomb friction, thrust, a gain error) biases its velocity and acceleration
//! estimates, and the loop settles at ≈ 3 mm per volt of such input. The ESO adds a constant input
//! disturbance `d` to the model, `ȧ = −a0·v − a1·a + b0·(u − d)`, `ḋ = 0`, and estimates
//! `x2 = [v, a, d]` from the measured position with a third-order reduced-order observer
//! (discrete, see [`ExtendedObserver`]). The law adds `d̂`, which cancels the disturbance.

use nalgebra::{Complex, Matrix3, Matrix4, RowVector3, SMatrix, Vector3, Vector4};

use super::placement::acker;
use super::{DesignError, PlantModel};

/// The ESO, designed in discrete time on the exactly discretised plant (zero-order hold on the
/// command, which is exact: the drive holds it). A continuous design discretised with a hold
/// assumption on `y` is not good enough at these gains: the curvature of `y` between samples,
/// amplified by an observer at 1500 rad/s, biased the estimates by 0.17 mm on the paper's sine.
///
/// Measured `y`, hidden `x_b = [v, a, d]`, `x[k+1] = Φ·x[k] + Γ·u[k] + Γ_prev·u[k−1] − Γ_full·d`
/// (`u[k−1]` holds for the delay δ at the period's start). The observer, once `y[k+1]` is in:
/// `x̂_b⁺ = Φbb·x̂_b + Φba·y + Γb·u + Γb_prev·u_prev + L·(y⁺ − Φaa·y − Φab·x̂_b − Γa·u − Γa_prev·u_prev)`,
/// error dynamics `Φbb − L·Φab` with eigenvalues `e^{p·Ts}` of the requested poles `p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtendedObserver {
    pub phi_aa: f64,
    pub phi_ab: RowVector3<f64>,
    pub phi_ba: Vector3<f64>,
    pub phi_bb: Matrix3<f64>,
    pub gamma_a: f64,
    pub gamma_b: Vector3<f64>,
    pub gamma_a_prev: f64,
    pub gamma_b_prev: Vector3<f64>,
    pub l: Vector3<f64>,
}

/// The discrete extended-state observer of `model` at sample period `dt_s` with a command delay
/// `delay_s` (0 ≤ δ < dt), `poles` in rad/s (three, conjugate pairs), mapped to `z = e^{p·Ts}`.
///
/// ```
/// use feed_controller::design::{extended_state_observer, PlantModel};
/// use nalgebra::Complex;
/// let eso = extended_state_observer(&PlantModel::PAPER, &[Complex::from(-1500.0); 3], 1e-3, 0.0).unwrap();
/// // (z − e^{−1.5})³: the trace of Φbb − L·Φab is 3·e^{−1.5}.
/// assert!(((eso.phi_bb - eso.l * eso.phi_ab).trace() - 3.0 * (-1.5f64).exp()).abs() < 1e-9);
/// ```
pub fn extended_state_observer(model: &PlantModel, poles: &[Complex<f64>], dt_s: f64, delay_s: f64) -> Result<ExtendedObserver, DesignError> {
    if poles.len() != 3 {
        return Err(DesignError::PoleCount { what: "extended-state observer poles", expected: 3, got: poles.len() });
    }
    let ss = model.state_space();
    // [y, v, a, d]: d enters like the command, with the opposite sign.
    let mut a = Matrix4::zeros();
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&ss.a);
    a[(2, 3)] = -ss.b[2];
    let b = Vector4::new(0.0, 0.0, ss.b[2], 0.0);
    let (phi, gamma_full) = super::c2d_zoh::<4, 1, 5>(&a, &b, dt_s)?;
    let (gamma, gamma_prev) = if delay_s > 0.0 {
        let (late_phi, late) = super::c2d_zoh::<4, 1, 5>(&a, &b, dt_s - delay_s)?;
        let (_, early) = super::c2d_zoh::<4, 1, 5>(&a, &b, delay_s)?;
        (late, late_phi * early)
    } else {
        (gamma_full, SMatrix::<f64, 4, 1>::zeros())
    };
    let phi_bb: Matrix3<f64> = phi.fixed_view::<3, 3>(1, 1).into_owned();
    let phi_ab: RowVector3<f64> = phi.fixed_view::<1, 3>(0, 1).into_owned();
    let z: [Complex<f64>; 3] = std::array::from_fn(|i| (poles[i] * dt_s).exp());
    let l: Vector3<f64> = acker(&phi_bb.transpose(), &phi_ab.transpose(), &z)
        .map_err(|e| match e {
            DesignError::NotControllable { rank } => DesignError::NotObservable { rank },
            other => other,
        })?
        .transpose();
    Ok(ExtendedObserver {
        phi_aa: phi[(0, 0)],
        phi_ab,
        phi_ba: phi.fixed_view::<3, 1>(1, 0).into_owned(),
        phi_bb,
        gamma_a: gamma[0],
        gamma_b: gamma.fixed_view::<3, 1>(1, 0).into_owned(),
        gamma_a_prev: gamma_prev[0],
        gamma_b_prev: gamma_prev.fixed_view::<3, 1>(1, 0).into_owned(),
        l,
    })
}

impl ExtendedObserver {
    /// One observer step: from `x̂_b` at `y` (sample k) to sample k+1 with its measurement.
    pub fn step(&self, x_b: &Vector3<f64>, y: f64, u: f64, u_prev: f64, y_next: f64) -> Vector3<f64> {
        let predicted_y = self.phi_aa * y + (self.phi_ab * x_b)[0] + self.gamma_a * u + self.gamma_a_prev * u_prev;
        self.phi_bb * x_b + self.phi_ba * y + self.gamma_b * u + self.gamma_b_prev * u_prev + self.l * (y_next - predicted_y)
    }

    /// One step without a measurement (a lost sample): the state at sample k+1 and the position
    /// the observer's model predicts there, i.e. [`ExtendedObserver::step`] with `y_next` equal
    /// to that prediction (no correction; the disturbance estimate holds).
    pub fn predict(&self, x_b: &Vector3<f64>, y: f64, u: f64, u_prev: f64) -> (Vector3<f64>, f64) {
        let predicted_y = self.phi_aa * y + (self.phi_ab * x_b)[0] + self.gamma_a * u + self.gamma_a_prev * u_prev;
        (self.phi_bb * x_b + self.phi_ba * y + self.gamma_b * u + self.gamma_b_prev * u_prev, predicted_y)
    }
}

/// Gains of pole placement with integral action: the plant augmented with `ξ̇ = y` (the loop
/// integrates `y − r`), `u = −K·x − k_i·ξ`, so that the closed loop of the four states has the
/// three given poles plus `integral_pole` (real, < 0). Returns `(K, k_i)`.
///
/// ```
/// use feed_controller::design::{integral_gains, PlantModel};
/// use nalgebra::Complex;
/// let poles = [Complex::new(-150.0, 157.35), Complex::new(-150.0, -157.35), Complex::from(-750.0)];
/// let (k, ki) = integral_gains(&PlantModel::PAPER, &poles, -100.0).unwrap();
/// assert!(ki > 0.0 && k[0] > 5.0);
/// ```
pub fn integral_gains(model: &PlantModel, poles: &[Complex<f64>; 3], integral_pole: f64) -> Result<(RowVector3<f64>, f64), DesignError> {
    if !(integral_pole < 0.0) {
        return Err(DesignError::NonFinite { what: "integral pole (must be < 0)", value: integral_pole });
    }
    let ss = model.state_space();
    let mut a = Matrix4::zeros();
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&ss.a);
    a[(3, 0)] = 1.0;
    let b = Vector4::new(ss.b[0], ss.b[1], ss.b[2], 0.0);
    let poles4 = [poles[0], poles[1], poles[2], Complex::from(integral_pole)];
    let k = acker(&a, &b, &poles4)?;
    Ok((RowVector3::new(k[0], k[1], k[2]), k[3]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eso_has_the_requested_poles() {
        let eso = extended_state_observer(&PlantModel::PAPER, &[Complex::from(-1500.0); 3], 1e-3, 0.0).unwrap();
        let f = eso.phi_bb - eso.l * eso.phi_ab;
        let z = (-1.5f64).exp();
        // Characteristic polynomial (λ − z)³ from trace and determinant.
        assert!((f.trace() - 3.0 * z).abs() < 1e-9);
        assert!((f.determinant() - z.powi(3)).abs() < 1e-9);
    }

    #[test]
    fn eso_estimates_a_constant_disturbance_at_rest() {
        // At rest under u = d (the drive just balances the disturbance) the estimate converges to d.
        let m = PlantModel::PAPER;
        for delay in [0.0, 2e-4] {
            let eso = extended_state_observer(&m, &[Complex::from(-1500.0); 3], 1e-3, delay).unwrap();
            let (y, d) = (3.0, 0.7);
            let mut x = Vector3::zeros();
            for _ in 0..100 {
                x = eso.step(&x, y, d, d, y);
            }
            assert!(x[0].abs() < 1e-9 && x[1].abs() < 1e-6 && (x[2] - d).abs() < 1e-9, "{x}");
        }
    }

    #[test]
    fn integral_gains_place_four_poles() {
        let m = PlantModel::PAPER;
        let poles = [Complex::new(-150.0, 157.35), Complex::new(-150.0, -157.35), Complex::from(-750.0)];
        let (k, ki) = integral_gains(&m, &poles, -100.0).unwrap();
        let ss = m.state_space();
        let mut a = Matrix4::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&(ss.a - ss.b * k));
        a[(3, 0)] = 1.0;
        for i in 0..3 {
            a[(i, 3)] = -ss.b[i] * ki;
        }
        let mut eig: Vec<f64> = a.complex_eigenvalues().iter().map(|e| e.re).collect();
        eig.sort_by(f64::total_cmp);
        let want = [-750.0, -150.0, -150.0, -100.0];
        for (e, w) in eig.iter().zip(want) {
            assert!((e - w).abs() < 1e-4 * w.abs(), "{eig:?}");
        }
        assert!(integral_gains(&m, &poles, 0.0).is_err());
    }
}
