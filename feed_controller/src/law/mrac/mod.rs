//! Model reference adaptive control (Section 3), in two structures.
//!
//! - [`MracPaper`] (`mrac.structure = paper`): Eq. 17–22 as written. Narendra's structure for a
//!   plant of order n = 2: filters `w1 = bλ/(s+λ)·u`, `w2 = bλ/(s+λ)·y`, regressor
//!   `w = [r, w1, y, w2]`, command `u = θᵀw`, `θ = [c0, c1, d0, d1]`. The reference model
//!   M(s) = a0/(s² + a1 s + a0) has relative degree 2, so it is not SPR; the paper multiplies it by
//!   L(s) = s + a (Eq. 18/19: `N = M·L` is SPR for 0 < a < a1) and adapts with the regressor
//!   filtered by 1/L(s): `θ̇ = −g·e0·L⁻¹w` (Eq. 22), `e0 = y − ym`. The real position plant has
//!   relative degree 3, so no exact matching θ exists; with the errata's λ = bλ = 10, a = 300,
//!   g = 0.3 it settles on a low-gain point that matches M at the excitation frequency only.
//! - [`MracRd3`] (`mrac.structure = relative_degree_3`): a correct direct MRAC for the position
//!   plant (Ioannou & Sun, normalised gradient with a bilinear parametric model): reference model
//!   `Wm = M(s)·pm/(s+pm)`, filter `Λ = (s+pf)²`, regressor filters `[pf·s, pf²]/Λ` on u and y,
//!   `ω = [r, ω1, y, ω2]`, `u = θᵀω`, `φ = −Wm·ω`, `uf = Wm·u`, `ξ = θᵀφ + uf`,
//!   `m² = 1 + φᵀφ + uf²`, `ε = (e0 − ρ·ξ)/m²`, `θ̇ = Γ·ε·φ` (sgn kp = +1), `ρ̇ = γ·ε·ξ`.
//!
//! Discretisation: every filter (reference model, regressor filters, 1/L, Wm on the regressor) is
//! discretised exactly with the matrix exponential at the law's sample period, for the hold its
//! input really has: the applied command is held (zero-order hold); sampled smooth signals (r, y
//! and the regressor) ramp linearly between samples (triangle hold). A ZOH on those would delay
//! them by half a sample and shift the 2 Hz model by ≈ 0.3 mm, so the tracking errors would not be
//! the 50·|1 − M(j4π)| = 3.46 mm (paper) and 50·|1 − Wm(j4π)| = 4.09 mm (rd3) any law that
//! follows its model must show. θ is integrated with forward Euler over the sample period. The
//! u-filters are fed the *applied* command (after saturation or while another law is in charge),
//! so they describe the plant's true input.
//!
//! Robustness (the choice made here, both structures alike):
//! - **No wind-up under saturation**: adaptation is frozen for every sample whose command
//!   saturated (`applied(u, saturated = true)`). A saturated sample says nothing about θ: the
//!   model error then grows because the drive is at its limit, not because θ is wrong, and the
//!   paper's unnormalised law would integrate that error into ever larger gains.
//! - **Bounded θ**: after each step θ (and ρ) is projected onto the ball ‖θ‖ ≤ `theta_norm_max`
//!   (radial scaling, which keeps the direction of θ). The default radius (1000) is far above any
//!   value the nominal runs reach (‖θ*‖ ≈ 140 for rd3, ‖θ‖ < 5 for the paper scheme), so it never
//!   binds there; it only stops drift under disturbances the laws were not designed for. A
//!   σ-modification `θ̇ = … − σ·Γ·θ` (`leakage`, default 0) is available as well: it biases θ
//!   towards 0 in proportion to σ, which costs model-following accuracy, so it is off by default.
//!
//! Units are the paper's: position in mm, command in V, time in s.

pub mod least_squares;
mod paper;
mod rd3;
mod zoh;

pub use least_squares::LeastSquaresConfig;
pub use paper::{MracPaper, MracPaperConfig};
pub use rd3::{rd3_matching_parameters, AdaptationLaw, GuardFallback, MatchingParameters, MracRd3, MracRd3Config};

/// Capacity of the fixed-size `theta_initial` array of both configurations (rd3 has 6 values,
/// the paper scheme 4). `theta_initial_len = 0` means "all zeros".
pub const MRAC_THETA_CAPACITY: usize = 6;

/// Default radius of the θ projection (see the module documentation for why it never binds in
/// the nominal runs).
pub const DEFAULT_THETA_NORM_MAX: f64 = 1000.0;

/// Pole of the third-order state-variable filter (s + p)³ that gives the velocity and
/// acceleration a law reports (for a bumpless switch to a law that needs them). 1000 rad/s keeps
/// the lag at 3 ms while 1 µm quantisation steps stay below ≈ 1 mm/s of velocity noise.
const DERIVATIVE_FILTER_POLE_RAD_S: f64 = 1000.0;

/// Why an MRAC configuration was rejected. Each variant names the parameter (as the node calls it)
/// and what is allowed; a rejected configuration changes nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MracConfigError {
    #[error("{name} = {value}: {allowed}")]
    Invalid { name: &'static str, value: f64, allowed: &'static str },
    #[error("mrac.theta_initial has {len} values; the {structure} structure needs {expected} (or none for zeros)")]
    ThetaInitialLength { structure: &'static str, len: usize, expected: usize },
    #[error("mrac.theta_initial has norm {norm}, above mrac.theta_norm_max = {max}")]
    ThetaInitialOutsideBound { norm: f64, max: f64 },
    #[error("sample period must be finite and > 0 s, got {0} s")]
    SamplePeriod(f64),
    #[error("the matching equation is singular for this plant and filter (the plant and Λ share a root?)")]
    SingularMatching,
    /// A filter could not be discretised (only for a sample period or coefficient that the checks
    /// above let through but the matrix exponential cannot take).
    #[error("a filter cannot be discretised: {0}")]
    Discretisation(#[from] feed_lti::LtiError),
}

/// The settings both structures share, checked once.
fn check(name: &'static str, value: f64, ok: bool, allowed: &'static str) -> Result<(), MracConfigError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(MracConfigError::Invalid { name, value, allowed })
    }
}

/// Checks reference model, leakage, projection radius and θ(0), which both structures share.
#[allow(clippy::too_many_arguments)]
fn validate_common(
    structure: &'static str,
    a1: f64,
    a0: f64,
    leakage: f64,
    theta_norm_max: f64,
    theta_initial: &[f64; MRAC_THETA_CAPACITY],
    theta_initial_len: usize,
    expected_len: usize,
) -> Result<(), MracConfigError> {
    check("mrac.reference_model.a1", a1, a1 > 0.0, "must be > 0 (a stable reference model)")?;
    check("mrac.reference_model.a0", a0, a0 > 0.0, "must be > 0 (a stable reference model)")?;
    check("mrac.leakage", leakage, leakage >= 0.0, "must be ≥ 0 (σ-modification; 0 = off)")?;
    if theta_norm_max.is_nan() || theta_norm_max <= 0.0 {
        return Err(MracConfigError::Invalid {
            name: "mrac.theta_norm_max",
            value: theta_norm_max,
            allowed: "must be > 0 (infinity switches the projection off)",
        });
    }
    if theta_initial_len != 0 && theta_initial_len != expected_len {
        return Err(MracConfigError::ThetaInitialLength {
            structure,
            len: theta_initial_len,
            expected: expected_len,
        });
    }
    for &v in &theta_initial[..theta_initial_len] {
        check("mrac.theta_initial", v, true, "every value must be finite")?;
    }
    let norm = theta_initial[..theta_initial_len].iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > theta_norm_max {
        return Err(MracConfigError::ThetaInitialOutsideBound { norm, max: theta_norm_max });
    }
    Ok(())
}

fn check_period(dt_s: f64) -> Result<(), MracConfigError> {
    if dt_s.is_finite() && dt_s > 0.0 {
        Ok(())
    } else {
        Err(MracConfigError::SamplePeriod(dt_s))
    }
}

/// θ(0) from the fixed-size configuration array: the first `len` values, or zeros when `len = 0`.
fn initial_theta<const N: usize>(values: &[f64; MRAC_THETA_CAPACITY], len: usize) -> [f64; N] {
    let mut theta = [0.0; N];
    if len == N {
        theta.copy_from_slice(&values[..N]);
    }
    theta
}

/// Radial projection onto the ball ‖θ‖ ≤ radius (a no-op inside the ball).
fn project_onto_ball(theta: &mut [f64], radius: f64) {
    let norm = theta.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > radius {
        let scale = radius / norm;
        theta.iter_mut().for_each(|v| *v *= scale);
    }
}

/// Third-order state-variable filter of the measured position: states `[y_f, ẏ_f, ÿ_f]`.
#[derive(Clone, Copy, Debug)]
struct DerivativeFilter {
    filter: zoh::Zoh<3>,
    state: nalgebra::Vector3<f64>,
}

impl DerivativeFilter {
    fn new(dt_s: f64) -> Result<Self, feed_lti::LtiError> {
        let p = DERIVATIVE_FILTER_POLE_RAD_S;
        let filter = zoh::unity_dc_lowpass(zoh::poly_from_real_poles([p, p, p]), dt_s)?;
        Ok(DerivativeFilter { filter, state: nalgebra::Vector3::zeros() })
    }

    fn velocity_mm_s(&self) -> f64 {
        self.state[1]
    }

    fn acceleration_mm_s2(&self) -> f64 {
        self.state[2]
    }

    /// One sample, the position ramping from `y_then_mm` to `y_now_mm`.
    fn step(&mut self, y_then_mm: f64, y_now_mm: f64) {
        self.state = self.filter.step_ramp(&self.state, y_then_mm, y_now_mm);
    }

    fn align(&mut self, y_mm: f64, velocity_mm_s: f64, acceleration_mm_s2: f64) {
        self.state = nalgebra::Vector3::new(y_mm, velocity_mm_s, acceleration_mm_s2);
    }
}

#[cfg(test)]
mod test_plant;
